//! Every finder neighbench knows, as typed entries in the shape of ann-benchmarks'
//! `definitions`: a name (as in configs and on the command line), where it runs, how to make
//! the finder alone (for `check`) and the whole solver (for `run`), and the parameters the
//! entry declares (`super::parameters`). `run` expands each entry over its own parameters and
//! nothing else; adding a finder is one file and one entry in [`FINDERS`].

use super::cpu::CpuSolver;
use super::gpu::GpuSolver;
use super::parameters::{Parameter, ParameterKind, ParameterValues};
use super::{Device, ReorderSettings, Solver, SolverSetup, Strategy};
use crate::error::{Error, InputError};
use crate::gpu::finder::GridFinder;
use crate::gpu::grid::Grid;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::reorder::{ReorderStrategy, SplitAxes};
use crate::gpu::{GpuContext, QuadtreeFinder};
use crate::neighbours::{BruteForce, KdTree, NeighbourFinder, Octree, UniformGrid, VerletList};
use crate::tree::ImageLayout;

/// Makes a registered finder alone with its parameter values, or says why it cannot run here.
pub type FinderConstructor = fn(&ParameterValues) -> Result<Box<dyn NeighbourFinder>, String>;

/// The largest GPU buffers of a solver at a number of particles: what each holds and its bytes.
pub type GpuBuffers = fn(usize) -> Vec<(&'static str, u64)>;

/// Makes a registered solver with its parameter values (one point of a run's sweep).
pub type SolverConstructor = fn(&SolverSetup, &ParameterValues) -> Result<Box<dyn Solver>, Error>;

/// One registered finder and the solver built on it.
pub struct SolverEntry {
    /// The name used in configs and on the command line.
    pub name: &'static str,
    /// One line for help texts.
    pub summary: &'static str,
    /// Where it runs.
    pub device: Device,
    /// The parameters it takes, in the order a run's sweep nests them.
    pub parameters: &'static [Parameter],
    /// The re-ordering strategy it records (`none`, `random-swap`, …); `None` for finders
    /// that keep no particle image.
    pub reorder: Option<Strategy>,
    /// Makes the finder alone, or says why it cannot run here.
    pub create: FinderConstructor,
    /// Makes the whole solver.
    pub solver: SolverConstructor,
    /// The largest GPU buffers it needs at a number of particles, each of which must fit one
    /// storage binding; `None` on the CPU.
    pub gpu_buffers: Option<GpuBuffers>,
    /// True when it searches every extension of a search (a second point set, per-particle
    /// radii, a periodic box); a finder that does not is refused such a search by name.
    pub extended_search: bool,
}

impl SolverEntry {
    /// The label of this entry with `values`, unique among a run's cases of one size: the
    /// name, then each parameter that has a value, as it declares (`every 0.25 s, 8 passes`),
    /// where a sweep or a spec chose it or the parameter is labelled at its default.
    pub fn label(&self, values: &ParameterValues) -> String {
        let fragments: Vec<String> = self
            .parameters
            .iter()
            .filter(|p| p.labelled_at_default || values.is_chosen(p.name))
            .filter_map(|p| values.get(p.name).map(|v| (p.label)(v)))
            .collect();
        if fragments.is_empty() {
            self.name.to_string()
        } else {
            format!("{} {}", self.name, fragments.join(", "))
        }
    }

    /// Every parameter at its default.
    pub fn defaults(&self) -> ParameterValues {
        ParameterValues::defaults(self.parameters)
    }

    /// Makes the finder alone at its defaults, or says why it cannot run here.
    pub fn create_default(&self) -> Result<Box<dyn NeighbourFinder>, String> {
        (self.create)(&self.defaults())
    }

    /// The values the oracle tests hold the finder to: its defaults, then each test value of
    /// each parameter a finder takes alone (not only runs), the others at their defaults.
    pub fn test_points(&self) -> Vec<ParameterValues> {
        let defaults = self.defaults();
        let mut points = vec![defaults.clone()];
        for parameter in self.parameters.iter().filter(|p| !p.runs_only) {
            for &value in parameter.test_values {
                let mut point = defaults.clone();
                point.set(parameter.name, value);
                if !points.contains(&point) {
                    points.push(point);
                }
            }
        }
        points
    }

    /// Its parameters' names, comma-separated (`none` when it takes none), for messages.
    pub fn parameter_names(&self) -> String {
        if self.parameters.is_empty() {
            return "none".into();
        }
        let names: Vec<&str> = self.parameters.iter().map(|p| p.name).collect();
        names.join(", ")
    }

    /// What a results file records of this entry's re-ordering with `values`.
    pub fn reorder_settings(&self, values: &ParameterValues) -> Option<ReorderSettings> {
        self.reorder.map(|strategy| ReorderSettings {
            strategy,
            every: values.real(REORDER_EVERY.name).unwrap_or(0.0),
            passes: values.whole(SWAP_PASSES.name).map(|p| p as u32),
            lag_steps: values.whole(PCA_LAG_STEPS.name).map(|l| l as usize),
        })
    }
}

/// The grid's cells per support radius.
pub const CELLS_PER_RADIUS: Parameter = Parameter {
    name: "cells_per_radius",
    kind: ParameterKind::Whole {
        min: 1,
        max: crate::neighbours::MAX_CELLS_PER_RADIUS as u64,
    },
    default: Some(1.0),
    doc: "cells of the uniform grid per support radius (1: cells of side h, 27 per query)",
    runs_only: false,
    test_values: &[2.0, 3.0],
    label: |cells| format!("{cells} cells per h"),
    labelled_at_default: false,
};

fn grid(values: &ParameterValues) -> UniformGrid {
    UniformGrid::with_cells_per_radius(values.whole(CELLS_PER_RADIUS.name).unwrap_or(1) as u32)
}

/// The octree's largest leaf, in particles.
pub const LEAF_SIZE: Parameter = Parameter {
    name: "leaf_size",
    kind: ParameterKind::Whole {
        min: 1,
        max: 65_536,
    },
    default: Some(crate::neighbours::DEFAULT_LEAF_SIZE as f64),
    doc: "the most particles an octree leaf holds",
    runs_only: false,
    test_values: &[1.0, 3.0, 32.0],
    label: |size| format!("leaves of {size}"),
    labelled_at_default: false,
};

fn octree(values: &ParameterValues) -> Octree {
    Octree::new(
        values
            .whole(LEAF_SIZE.name)
            .map_or(crate::neighbours::DEFAULT_LEAF_SIZE, |size| size as usize),
    )
}

/// The Verlet list's skin, in support radii.
pub const SKIN: Parameter = Parameter {
    name: "skin",
    kind: ParameterKind::Real { min: 0.0, max: 2.0 },
    default: Some(crate::neighbours::DEFAULT_SKIN),
    doc: "how far beyond h the Verlet candidates reach, in support radii",
    runs_only: false,
    test_values: &[0.0, 0.05, 1.0],
    label: |skin| format!("skin {skin} h"),
    labelled_at_default: false,
};

fn verlet(values: &ParameterValues) -> VerletList {
    VerletList::new(
        values
            .get(SKIN.name)
            .unwrap_or(crate::neighbours::DEFAULT_SKIN),
    )
}

/// Cells per support radius of `gpu-grid`.
pub const CELL_DIVISIONS: Parameter = Parameter {
    name: "cell_divisions",
    kind: ParameterKind::Whole { min: 1, max: 2 },
    default: Some(1.0),
    doc: "cells per support radius of gpu-grid: 2 gives cells of h / 2 where the box of them stays unfolded (cells of h where it would fold), 1 always cells of h",
    runs_only: false,
    test_values: &[1.0, 2.0],
    label: |divisions| format!("cells of h / {divisions}"),
    labelled_at_default: false,
};

fn cell_divisions(values: &ParameterValues) -> u32 {
    values.get(CELL_DIVISIONS.name).unwrap_or(1.0) as u32
}

/// Seconds of simulated time between re-orderings of a GPU quadtree solver.
pub const REORDER_EVERY: Parameter = Parameter {
    name: "reorder_every",
    kind: ParameterKind::Real { min: 0.0, max: 1e9 },
    default: Some(0.0),
    doc: "seconds of simulated time between re-orderings (0: every step)",
    runs_only: true,
    test_values: &[],
    label: |every| format!("every {} s", every as f32),
    labelled_at_default: true,
};

/// Random-swap passes per bisection region.
pub const SWAP_PASSES: Parameter = Parameter {
    name: "swap_passes",
    kind: ParameterKind::Whole { min: 1, max: 4096 },
    default: None,
    doc: "random-swap passes per bisection region (absent: lg(w·h))",
    runs_only: false,
    test_values: &[1.0, 8.0],
    label: |passes| format!("{passes} passes"),
    labelled_at_default: false,
};

/// Steps by which the PCA permutation is applied late.
pub const PCA_LAG_STEPS: Parameter = Parameter {
    name: "pca_lag_steps",
    kind: ParameterKind::Whole {
        min: 0,
        max: 100_000,
    },
    default: Some(0.0),
    doc: "steps by which the PCA permutation is applied late (0: synchronous)",
    runs_only: true,
    test_values: &[],
    label: |lag| {
        if lag == 0.0 {
            "sync".into()
        } else {
            format!("{lag} steps late")
        }
    },
    labelled_at_default: true,
};

/// The seed of a GPU re-ordering finder's random swaps in checks.
const CHECK_SEED: u64 = 1;

/// Every finder neighbench knows, by name.
pub const FINDERS: &[SolverEntry] = &[
    SolverEntry {
        name: "cpu-brute",
        summary: "all pairs, O(n²), in parallel: the oracle",
        device: Device::Cpu,
        parameters: &[],
        reorder: None,
        create: |_| Ok(Box::new(BruteForce)),
        solver: |setup, _| Ok(Box::new(CpuSolver::new(Box::new(BruteForce), setup))),
        gpu_buffers: None,
        extended_search: true,
    },
    SolverEntry {
        name: "cpu-grid",
        summary: "uniform grid of cell size h / cells_per_radius, counting-sorted, the (2 cells_per_radius + 1)³ cells around each query's",
        device: Device::Cpu,
        parameters: &[CELLS_PER_RADIUS],
        reorder: None,
        create: |values| Ok(Box::new(grid(values))),
        solver: |setup, values| Ok(Box::new(CpuSolver::new(Box::new(grid(values)), setup))),
        gpu_buffers: None,
        extended_search: true,
    },
    SolverEntry {
        name: "cpu-octree",
        summary: "adaptive octree on a Morton curve, leaves of at most leaf_size particles, stackless leaf-against-leaf candidates, 8-wide exact scans",
        device: Device::Cpu,
        parameters: &[LEAF_SIZE],
        reorder: None,
        create: |values| Ok(Box::new(octree(values))),
        solver: |setup, values| Ok(Box::new(CpuSolver::new(Box::new(octree(values)), setup))),
        gpu_buffers: None,
        extended_search: false,
    },
    SolverEntry {
        name: "cpu-verlet",
        summary: "Verlet list: cpu-grid candidates within h (1 + skin), filtered exactly each call, rebuilt when a particle moved past skin h / 2",
        device: Device::Cpu,
        parameters: &[SKIN],
        reorder: None,
        create: |values| Ok(Box::new(verlet(values))),
        solver: |setup, values| Ok(Box::new(CpuSolver::new(Box::new(verlet(values)), setup))),
        gpu_buffers: None,
        extended_search: false,
    },
    SolverEntry {
        name: "cpu-kdtree",
        summary: "kiddo 6 immutable kd-tree rebuilt per call, inclusive within queries",
        device: Device::Cpu,
        parameters: &[],
        reorder: None,
        create: |_| Ok(Box::new(KdTree)),
        solver: |setup, _| Ok(Box::new(CpuSolver::new(Box::new(KdTree), setup))),
        gpu_buffers: None,
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree",
        summary: "the paper's bounding-sphere quadtree on the GPU, stackless hit/miss traversal, no re-ordering",
        device: Device::Gpu,
        parameters: &[],
        reorder: Some(Strategy::None),
        create: |_| quadtree_finder("gpu-quadtree", ReorderStrategy::None),
        solver: |setup, values| {
            GpuSolver::quadtree("gpu-quadtree", setup, every(values), ReorderStrategy::None)
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-swap",
        summary: "gpu-quadtree after GPU random-swap re-ordering (lg(w·h) passes per region), axes cycling x, y, z as in the paper",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY, SWAP_PASSES],
        reorder: Some(Strategy::RandomSwap),
        create: |values| quadtree_finder("gpu-quadtree-swap", check_swap(values, SplitAxes::Cycle)),
        solver: |setup, values| {
            let strategy = swap(setup, values, SplitAxes::Cycle);
            GpuSolver::quadtree("gpu-quadtree-swap", setup, every(values), strategy)
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-swap-extent",
        summary: "gpu-quadtree after GPU random swap, each region split along its longest axis",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY, SWAP_PASSES],
        reorder: Some(Strategy::RandomSwapExtent),
        create: |values| {
            quadtree_finder(
                "gpu-quadtree-swap-extent",
                check_swap(values, SplitAxes::Extent),
            )
        },
        solver: |setup, values| {
            let strategy = swap(setup, values, SplitAxes::Extent);
            GpuSolver::quadtree("gpu-quadtree-swap-extent", setup, every(values), strategy)
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-bitonic",
        summary: "gpu-quadtree after GPU bitonic-sort re-ordering, axes cycling x, y, z as in the paper",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY],
        reorder: Some(Strategy::Bitonic),
        create: |_| quadtree_finder("gpu-quadtree-bitonic", bitonic(SplitAxes::Cycle)),
        solver: |setup, values| {
            GpuSolver::quadtree(
                "gpu-quadtree-bitonic",
                setup,
                every(values),
                bitonic(SplitAxes::Cycle),
            )
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-bitonic-extent",
        summary: "gpu-quadtree after GPU bitonic sort, each region split along its longest axis",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY],
        reorder: Some(Strategy::BitonicExtent),
        create: |_| quadtree_finder("gpu-quadtree-bitonic-extent", bitonic(SplitAxes::Extent)),
        solver: |setup, values| {
            GpuSolver::quadtree(
                "gpu-quadtree-bitonic-extent",
                setup,
                every(values),
                bitonic(SplitAxes::Extent),
            )
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-sort",
        summary: "gpu-quadtree after one GPU radix sort along a 3D Morton curve (longest axis first)",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY],
        reorder: Some(Strategy::Sort),
        create: |_| quadtree_finder("gpu-quadtree-sort", ReorderStrategy::Sort),
        solver: |setup, values| {
            GpuSolver::quadtree(
                "gpu-quadtree-sort",
                setup,
                every(values),
                ReorderStrategy::Sort,
            )
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-sort-split",
        summary: "gpu-quadtree-sort, then GPU bitonic median splits by extent within every run of 256 slots",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY],
        reorder: Some(Strategy::SortSplit),
        create: |_| quadtree_finder("gpu-quadtree-sort-split", ReorderStrategy::SortThenSplit),
        solver: |setup, values| {
            GpuSolver::quadtree(
                "gpu-quadtree-sort-split",
                setup,
                every(values),
                ReorderStrategy::SortThenSplit,
            )
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-quadtree-pca",
        summary: "gpu-quadtree after CPU PCA-bisection re-ordering",
        device: Device::Gpu,
        parameters: &[REORDER_EVERY, PCA_LAG_STEPS],
        reorder: Some(Strategy::Pca),
        create: |_| quadtree_finder("gpu-quadtree-pca", ReorderStrategy::Pca { lag_steps: 0 }),
        solver: |setup, values| {
            let strategy = ReorderStrategy::Pca {
                lag_steps: values.whole(PCA_LAG_STEPS.name).unwrap_or(0) as usize,
            };
            GpuSolver::quadtree("gpu-quadtree-pca", setup, every(values), strategy)
        },
        gpu_buffers: Some(quadtree_buffers),
        extended_search: false,
    },
    SolverEntry {
        name: "gpu-grid",
        summary: "uniform grid on the GPU, counting-sorted by cell, 27 cells of h per query (125 of h / 2 with cell_divisions=2): the modern baseline",
        device: Device::Gpu,
        parameters: &[CELL_DIVISIONS],
        reorder: None,
        create: |values| Ok(Box::new(GridFinder::new(cell_divisions(values))?)),
        solver: |setup, values| GpuSolver::grid("gpu-grid", setup, cell_divisions(values)),
        gpu_buffers: Some(Grid::largest_buffers),
        extended_search: false,
    },
];

/// Random swap for checks: the given passes, the check seed.
fn check_swap(values: &ParameterValues, axes: SplitAxes) -> ReorderStrategy {
    ReorderStrategy::RandomSwap {
        passes: passes(values),
        seed: CHECK_SEED,
        axes,
    }
}

/// Random swap at one sweep point of a run.
fn swap(setup: &SolverSetup, values: &ParameterValues, axes: SplitAxes) -> ReorderStrategy {
    ReorderStrategy::RandomSwap {
        passes: passes(values),
        seed: setup.seed,
        axes,
    }
}

/// The random-swap passes given, if any.
fn passes(values: &ParameterValues) -> Option<u32> {
    values.whole(SWAP_PASSES.name).map(|p| p as u32)
}

/// Seconds between re-orderings in a run.
fn every(values: &ParameterValues) -> f32 {
    values.real(REORDER_EVERY.name).unwrap_or(0.0)
}

fn bitonic(axes: SplitAxes) -> ReorderStrategy {
    ReorderStrategy::Bitonic { axes }
}

/// The quadtree's largest buffers for `particles` particles.
fn quadtree_buffers(particles: usize) -> Vec<(&'static str, u64)> {
    Quadtree::largest_buffers(&ImageLayout::for_particles(particles)).to_vec()
}

/// Why `entry` cannot run at `particles` particles on `context`: the first of its buffers that
/// is larger than one storage binding, named with its size and the limit. Checked before any
/// work.
pub fn exceeds_gpu_limits(
    entry: &SolverEntry,
    particles: usize,
    context: &GpuContext,
) -> Option<String> {
    let limit = context.largest_binding();
    let buffers = entry.gpu_buffers.map_or_else(Vec::new, |of| of(particles));
    buffers
        .into_iter()
        .find(|&(_, bytes)| bytes > limit)
        .map(|(what, bytes)| {
            format!(
                "finder {} cannot run at {particles} particles on {}: {what} needs {bytes} bytes, more than the adapter's largest storage binding ({limit} bytes)",
                entry.name, context.adapter.name
            )
        })
}

fn quadtree_finder(
    name: &'static str,
    strategy: ReorderStrategy,
) -> Result<Box<dyn NeighbourFinder>, String> {
    Ok(Box::new(QuadtreeFinder::new(name, strategy)?))
}

/// The width of the longest registered name: the first column of every table that lists
/// finders.
pub const NAME_WIDTH: usize = {
    let mut width = 0;
    let mut k = 0;
    while k < FINDERS.len() {
        if FINDERS[k].name.len() > width {
            width = FINDERS[k].name.len();
        }
        k += 1;
    }
    width
};

/// The registry entry called `name`.
pub fn describe(name: &str) -> Option<&'static SolverEntry> {
    all().into_iter().find(|finder| finder.name == name)
}

/// Finders other crates registered with [`register`], in the order they came.
static REGISTERED: std::sync::RwLock<Vec<&'static SolverEntry>> =
    std::sync::RwLock::new(Vec::new());

/// Adds a finder of another crate to the registry, so that `run`, `check` and `bench` take it
/// by name, in default lists too, and hold it to the oracle like every built-in one. Its name
/// must be new and made of lower-case letters, digits and `-` (it names results and files).
pub fn register(entry: &'static SolverEntry) -> Result<(), InputError> {
    let refuse = |message: String| InputError::new("register", entry.name, message);
    let well_formed = !entry.name.is_empty()
        && entry
            .name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if !well_formed {
        return Err(refuse(
            "a finder's name is lower-case letters, digits and `-`".into(),
        ));
    }
    let mut registered = REGISTERED.write().unwrap_or_else(|e| e.into_inner());
    let taken = FINDERS
        .iter()
        .chain(registered.iter().copied())
        .any(|f| f.name == entry.name);
    if taken {
        return Err(refuse("is already registered".into()));
    }
    registered.push(entry);
    Ok(())
}

/// Every finder: the built-in [`FINDERS`], then those registered by other crates.
pub fn all() -> Vec<&'static SolverEntry> {
    let registered = REGISTERED.read().unwrap_or_else(|e| e.into_inner());
    FINDERS.iter().chain(registered.iter().copied()).collect()
}

/// The registry entry called `name`, or an error about `field` of `source` naming the known
/// finders.
pub fn named(name: &str, source: &str, field: &str) -> Result<&'static SolverEntry, InputError> {
    describe(name).ok_or_else(|| {
        InputError::new(
            source,
            field,
            format!("unknown finder `{name}`; known: {}", known_names()),
        )
    })
}

/// Every parameter some registered finder declares, each once, comma-separated.
pub fn parameter_names() -> String {
    let mut names: Vec<&str> = Vec::new();
    for entry in all() {
        for parameter in entry.parameters {
            if !names.contains(&parameter.name) {
                names.push(parameter.name);
            }
        }
    }
    names.join(", ")
}

/// Every registered name, comma-separated, for error messages.
pub fn known_names() -> String {
    all()
        .iter()
        .map(|finder| finder.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// `neighbench finders`: every registered finder, where it runs, what it is, and each of its
/// parameters with its type, default and doc.
pub fn listing() -> String {
    let width = NAME_WIDTH;
    let mut out = String::new();
    for finder in super::all() {
        out.push_str(&format!(
            "{:<width$} {}  {}\n",
            finder.name,
            finder.device.name(),
            finder.summary
        ));
        for parameter in finder.parameters {
            let default = parameter
                .default
                .map_or_else(|| "chosen by the finder".into(), |v| v.to_string());
            let runs_only = if parameter.runs_only {
                ", runs only"
            } else {
                ""
            };
            out.push_str(&format!(
                "{:<width$}      {} ({}, default {default}{runs_only}): {}\n",
                "",
                parameter.name,
                parameter.describe_kind(),
                parameter.doc
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_records_follow_the_parameters() {
        let swap = describe("gpu-quadtree-swap").unwrap();
        let mut values = swap.defaults();
        values.set("reorder_every", 0.25);
        values.set("swap_passes", 8.0);
        assert_eq!(
            swap.label(&values),
            "gpu-quadtree-swap every 0.25 s, 8 passes"
        );
        let record = swap.reorder_settings(&values).unwrap();
        assert_eq!(
            (record.strategy, record.every, record.passes),
            (Strategy::RandomSwap, 0.25, Some(8))
        );
        let pca = describe("gpu-quadtree-pca").unwrap();
        let mut late = pca.defaults();
        assert_eq!(pca.label(&late), "gpu-quadtree-pca every 0 s, sync");
        late.set("pca_lag_steps", 3.0);
        assert_eq!(pca.label(&late), "gpu-quadtree-pca every 0 s, 3 steps late");
        let grid = describe("cpu-grid").unwrap();
        let none = grid.defaults();
        assert_eq!(grid.label(&none), "cpu-grid");
        assert!(grid.reorder_settings(&none).is_none());
        let plain = describe("gpu-quadtree").unwrap();
        let defaults = plain.defaults();
        assert_eq!(plain.reorder_settings(&defaults).unwrap().every, 0.0);
    }
}
