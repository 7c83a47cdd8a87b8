//! Every finder neighbench knows, as typed entries in the shape of ann-benchmarks'
//! `definitions`: a name (as in configs and on the command line), where it runs, how to make
//! the finder alone (for `check`) and the whole solver (for `run`), and the sweep axes the
//! entry accepts. `run` expands each entry over its own axes and nothing else; adding a finder
//! is one file and one entry in [`FINDERS`].

use super::cpu::CpuSolver;
use super::gpu::GpuSolver;
use super::{Device, ReorderSettings, Solver, SolverSetup, SweepPoint};
use crate::error::{Error, InputError};
use crate::gpu::finder::GridFinder;
use crate::gpu::grid::Grid;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::reorder::{ReorderStrategy, SplitAxes};
use crate::gpu::{GpuContext, QuadtreeFinder};
use crate::neighbours::{BruteForce, KdTree, NeighbourFinder, UniformGrid};
use crate::tree::ImageLayout;

/// A parameter that a solver can be swept over, named as the config field that lists it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepAxis {
    /// `reorder_every`: seconds of simulated time between re-orderings.
    ReorderEvery,
    /// `swap_passes`: random-swap passes per bisection region.
    SwapPasses,
    /// `pca_lag_steps`: steps by which the PCA permutation is applied late.
    PcaLagSteps,
}

/// Makes a registered finder alone, or says why it cannot run here.
pub type FinderConstructor = fn() -> Result<Box<dyn NeighbourFinder>, String>;

/// The largest GPU buffers of a solver at a number of particles: what each holds and its bytes.
pub type GpuBuffers = fn(usize) -> Vec<(&'static str, u64)>;

/// Makes a registered solver at one sweep point.
pub type SolverConstructor = fn(&SolverSetup, &SweepPoint) -> Result<Box<dyn Solver>, Error>;

/// One registered finder and the solver built on it.
pub struct SolverEntry {
    /// The name used in configs and on the command line.
    pub name: &'static str,
    /// One line for help texts.
    pub summary: &'static str,
    /// Where it runs.
    pub device: Device,
    /// The sweep axes it accepts, in the order they nest.
    pub axes: &'static [SweepAxis],
    /// The re-ordering strategy it records (`none`, `random-swap`, …); `None` for finders
    /// that keep no particle image.
    pub reorder: Option<&'static str>,
    /// Makes the finder alone (default settings), or says why it cannot run here.
    pub create: FinderConstructor,
    /// Makes the whole solver at one sweep point.
    pub solver: SolverConstructor,
    /// The largest GPU buffers it needs at a number of particles, each of which must fit one
    /// storage binding; `None` on the CPU.
    pub gpu_buffers: Option<GpuBuffers>,
}

impl SolverEntry {
    /// The label of this entry at `point`, unique among a run's cases of one size.
    pub fn label(&self, point: &SweepPoint) -> String {
        if self.axes.is_empty() {
            return self.name.to_string();
        }
        let mut label = self.name.to_string();
        if let Some(every) = point.reorder_every {
            label.push_str(&format!(" every {every} s"));
        }
        if let Some(passes) = point.swap_passes {
            label.push_str(&format!(", {passes} passes"));
        }
        match point.pca_lag_steps {
            Some(0) => label.push_str(", sync"),
            Some(lag) => label.push_str(&format!(", {lag} steps late")),
            None => {}
        }
        label
    }

    /// What a results file records of this entry's re-ordering at `point`.
    pub fn reorder_settings(&self, point: &SweepPoint) -> Option<ReorderSettings> {
        self.reorder.map(|strategy| ReorderSettings {
            strategy: strategy.to_string(),
            every: point.reorder_every.unwrap_or(0.0),
            passes: point.swap_passes,
            lag_steps: point.pca_lag_steps,
        })
    }
}

/// The seed of a GPU re-ordering finder's random swaps in checks.
const CHECK_SEED: u64 = 1;

/// Every finder neighbench knows, by name.
pub const FINDERS: &[SolverEntry] = &[
    SolverEntry {
        name: "cpu-brute",
        summary: "all pairs, O(n²), in parallel: the oracle",
        device: Device::Cpu,
        axes: &[],
        reorder: None,
        create: || Ok(Box::new(BruteForce)),
        solver: |setup, _| Ok(Box::new(CpuSolver::new(Box::new(BruteForce), setup))),
        gpu_buffers: None,
    },
    SolverEntry {
        name: "cpu-grid",
        summary: "uniform grid of cell size h, counting-sorted, 27 cells per query",
        device: Device::Cpu,
        axes: &[],
        reorder: None,
        create: || Ok(Box::new(UniformGrid::default())),
        solver: |setup, _| {
            Ok(Box::new(CpuSolver::new(
                Box::new(UniformGrid::default()),
                setup,
            )))
        },
        gpu_buffers: None,
    },
    SolverEntry {
        name: "cpu-kdtree",
        summary: "kiddo 6 immutable kd-tree rebuilt per call, inclusive within queries",
        device: Device::Cpu,
        axes: &[],
        reorder: None,
        create: || Ok(Box::new(KdTree)),
        solver: |setup, _| Ok(Box::new(CpuSolver::new(Box::new(KdTree), setup))),
        gpu_buffers: None,
    },
    SolverEntry {
        name: "gpu-quadtree",
        summary: "the paper's bounding-sphere quadtree on the GPU, stackless hit/miss traversal, no re-ordering",
        device: Device::Gpu,
        axes: &[],
        reorder: Some("none"),
        create: || quadtree_finder("gpu-quadtree", ReorderStrategy::None),
        solver: |setup, point| {
            GpuSolver::quadtree("gpu-quadtree", setup, point, ReorderStrategy::None)
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-swap",
        summary: "gpu-quadtree after GPU random-swap re-ordering (lg(w·h) passes per region), axes cycling x, y, z as in the paper",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery, SweepAxis::SwapPasses],
        reorder: Some("random-swap"),
        create: || quadtree_finder("gpu-quadtree-swap", check_swap(SplitAxes::Cycle)),
        solver: |setup, point| {
            let strategy = swap(setup, point, SplitAxes::Cycle);
            GpuSolver::quadtree("gpu-quadtree-swap", setup, point, strategy)
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-swap-extent",
        summary: "gpu-quadtree after GPU random swap, each region split along its longest axis",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery, SweepAxis::SwapPasses],
        reorder: Some("random-swap-extent"),
        create: || quadtree_finder("gpu-quadtree-swap-extent", check_swap(SplitAxes::Extent)),
        solver: |setup, point| {
            let strategy = swap(setup, point, SplitAxes::Extent);
            GpuSolver::quadtree("gpu-quadtree-swap-extent", setup, point, strategy)
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-bitonic",
        summary: "gpu-quadtree after GPU bitonic-sort re-ordering, axes cycling x, y, z as in the paper",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery],
        reorder: Some("bitonic"),
        create: || quadtree_finder("gpu-quadtree-bitonic", bitonic(SplitAxes::Cycle)),
        solver: |setup, point| {
            GpuSolver::quadtree(
                "gpu-quadtree-bitonic",
                setup,
                point,
                bitonic(SplitAxes::Cycle),
            )
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-bitonic-extent",
        summary: "gpu-quadtree after GPU bitonic sort, each region split along its longest axis",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery],
        reorder: Some("bitonic-extent"),
        create: || quadtree_finder("gpu-quadtree-bitonic-extent", bitonic(SplitAxes::Extent)),
        solver: |setup, point| {
            GpuSolver::quadtree(
                "gpu-quadtree-bitonic-extent",
                setup,
                point,
                bitonic(SplitAxes::Extent),
            )
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-sort",
        summary: "gpu-quadtree after one GPU radix sort along a 3D Morton curve (longest axis first)",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery],
        reorder: Some("sort"),
        create: || quadtree_finder("gpu-quadtree-sort", ReorderStrategy::Sort),
        solver: |setup, point| {
            GpuSolver::quadtree("gpu-quadtree-sort", setup, point, ReorderStrategy::Sort)
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-sort-split",
        summary: "gpu-quadtree-sort, then GPU bitonic median splits by extent within every run of 256 slots",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery],
        reorder: Some("sort-split"),
        create: || quadtree_finder("gpu-quadtree-sort-split", ReorderStrategy::SortThenSplit),
        solver: |setup, point| {
            GpuSolver::quadtree(
                "gpu-quadtree-sort-split",
                setup,
                point,
                ReorderStrategy::SortThenSplit,
            )
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-quadtree-pca",
        summary: "gpu-quadtree after CPU PCA-bisection re-ordering",
        device: Device::Gpu,
        axes: &[SweepAxis::ReorderEvery, SweepAxis::PcaLagSteps],
        reorder: Some("pca"),
        create: || quadtree_finder("gpu-quadtree-pca", ReorderStrategy::Pca { lag_steps: 0 }),
        solver: |setup, point| {
            let strategy = ReorderStrategy::Pca {
                lag_steps: point.pca_lag_steps.unwrap_or(0),
            };
            GpuSolver::quadtree("gpu-quadtree-pca", setup, point, strategy)
        },
        gpu_buffers: Some(quadtree_buffers),
    },
    SolverEntry {
        name: "gpu-grid",
        summary: "uniform grid of cell size h on the GPU, radix-sorted by cell, 27 cells per query: the modern baseline",
        device: Device::Gpu,
        axes: &[],
        reorder: None,
        create: || Ok(Box::new(GridFinder::new()?)),
        solver: |setup, _| GpuSolver::grid("gpu-grid", setup),
        gpu_buffers: Some(Grid::largest_buffers),
    },
];

/// Random swap for checks: default passes, the check seed.
fn check_swap(axes: SplitAxes) -> ReorderStrategy {
    ReorderStrategy::RandomSwap {
        passes: None,
        seed: CHECK_SEED,
        axes,
    }
}

/// Random swap at one sweep point of a run.
fn swap(setup: &SolverSetup, point: &SweepPoint, axes: SplitAxes) -> ReorderStrategy {
    ReorderStrategy::RandomSwap {
        passes: point.swap_passes,
        seed: setup.seed,
        axes,
    }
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

/// Every registered name, comma-separated, for error messages.
pub fn known_names() -> String {
    all()
        .iter()
        .map(|finder| finder.name)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_records_follow_the_axes() {
        let swap = describe("gpu-quadtree-swap").unwrap();
        let point = SweepPoint {
            reorder_every: Some(0.25),
            swap_passes: Some(8),
            pca_lag_steps: None,
        };
        assert_eq!(
            swap.label(&point),
            "gpu-quadtree-swap every 0.25 s, 8 passes"
        );
        let record = swap.reorder_settings(&point).unwrap();
        assert_eq!(
            (record.strategy.as_str(), record.every),
            ("random-swap", 0.25)
        );
        let pca = describe("gpu-quadtree-pca").unwrap();
        let late = SweepPoint {
            reorder_every: Some(0.0),
            swap_passes: None,
            pca_lag_steps: Some(3),
        };
        assert_eq!(pca.label(&late), "gpu-quadtree-pca every 0 s, 3 steps late");
        let grid = describe("cpu-grid").unwrap();
        assert_eq!(grid.label(&SweepPoint::default()), "cpu-grid");
        assert!(grid.reorder_settings(&SweepPoint::default()).is_none());
        assert_eq!(
            describe("gpu-quadtree")
                .unwrap()
                .reorder_settings(&SweepPoint::default())
                .unwrap()
                .every,
            0.0
        );
    }
}
