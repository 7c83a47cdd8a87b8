//! Solvers: a neighbour finder and the SPH step that consumes it, and the registry that names
//! them. This layer sits above the CPU finders, the SPH model, the mesh code and the GPU
//! kernels, and below the commands: `check` asks it for finders by name, `run` for solvers
//! and the parameters each one takes, and neither knows which finders exist. A CPU solver
//! ([`cpu`]) is a CPU finder with the CPU SPH step and the obstacle pass, written once; a GPU
//! solver ([`gpu`]) keeps every particle on the GPU. Each entry declares its parameters
//! ([`parameters`]), which runs sweep and specs set. Adding a finder is one file and one entry
//! in [`registry::FINDERS`].

pub mod choice;
pub mod cpu;
pub mod gpu;
pub mod parameters;
pub mod registry;
pub mod select;
pub mod stepping;

use serde::{Deserialize, Serialize};

pub use choice::FinderChoice;
pub use parameters::{Parameter, ParameterKind, ParameterValues};
pub use registry::{FINDERS, SolverEntry, all, describe, known_names, named, register};
pub use select::{BASELINE, ORACLE, default_reference};

use crate::error::Error;
use crate::mesh::Obstacle;
use crate::neighbours::NeighbourLists;
use crate::sph::{ParticleState, SphParameters};
use crate::tree::Visits;

/// Where a finder runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    /// On the CPU.
    Cpu,
    /// On a GPU adapter, which may be missing.
    Gpu,
}

impl Device {
    /// `cpu` or `gpu`, as in records and listings.
    pub fn name(self) -> &'static str {
        match self {
            Device::Cpu => "cpu",
            Device::Gpu => "gpu",
        }
    }
}

/// Refuses a value of neighbench's environment variables that it does not know, naming the
/// variable, so that `NEIGHBENCH_REQUIRE_GPU=true` is an error rather than silently off.
pub fn check_environment() -> Result<(), crate::error::InputError> {
    let refuse = |name: &str, value: &str, allowed: &str| {
        crate::error::InputError::new(
            name,
            "",
            format!("`{value}` is not a value it takes: {allowed}"),
        )
    };
    if let Ok(value) = std::env::var("NEIGHBENCH_REQUIRE_GPU")
        && !matches!(value.as_str(), "" | "0" | "1" | "hardware")
    {
        return Err(refuse(
            "NEIGHBENCH_REQUIRE_GPU",
            &value,
            "0 or empty (GPU finders may be skipped), 1 (every GPU finder must run), or hardware (and not on a software adapter)",
        ));
    }
    if let Ok(value) = std::env::var("NEIGHBENCH_GPU_BINDING_LIMIT")
        && value.trim().parse::<u64>().is_err()
    {
        return Err(refuse(
            "NEIGHBENCH_GPU_BINDING_LIMIT",
            &value,
            "a whole number of bytes",
        ));
    }
    Ok(())
}

/// True when `NEIGHBENCH_REQUIRE_GPU` is `1` or `hardware`: every GPU finder must run, none
/// may be skipped (with `hardware`, the GPU context also refuses a software adapter).
pub fn gpu_required() -> bool {
    std::env::var("NEIGHBENCH_REQUIRE_GPU").is_ok_and(|v| v == "1" || v == "hardware")
}

/// What a solver starts from.
#[derive(Debug, Clone, Copy)]
pub struct SolverSetup<'a> {
    /// The initial state.
    pub state: &'a ParticleState,
    /// The SPH parameters, time step included.
    pub parameters: &'a SphParameters,
    /// Obstacles the particles collide with.
    pub obstacles: &'a [Obstacle],
    /// The run's seed, for random re-orderings.
    pub seed: u64,
}

/// Times of one step's phases, milliseconds; a phase a solver does not have is absent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Phases {
    /// Re-ordering the particle image, the host's wall time (GPU solvers with a strategy, on
    /// steps that re-order).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reorder: Option<f64>,
    /// The same re-ordering on the GPU's clock (timestamps), from its first submission
    /// starting to its last ending; PCA's includes the time the GPU waits for the CPU.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reorder_device: Option<f64>,
    /// Building the acceleration structure (GPU: the quadtree reduction, timestamps).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub build: Option<f64>,
    /// Neighbour search (CPU solvers: the finder, build included).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub search: Option<f64>,
    /// Density and forces (GPU: the two traversals, search included, timestamps).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sph: Option<f64>,
    /// Integration, walls and snap (GPU: with the copies the step makes after the forces).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub integrate: Option<f64>,
    /// Obstacle collisions: mesh-tree build, segment queries and response.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub collide: Option<f64>,
    /// Wall time of the whole step, always present: synchronised for CPU solvers; for the
    /// pipelined GPU solvers, the wall time of the batch of steps between two host waits
    /// divided among its steps ([`StepBatch`]).
    pub total: f64,
}

/// The re-ordering strategy of a GPU quadtree solver, serialised as its kebab-case name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// The initial Morton order, never re-ordered.
    None,
    /// GPU random swap, split axes cycling x, y, z.
    RandomSwap,
    /// GPU random swap, each region split along its longest axis.
    RandomSwapExtent,
    /// GPU bitonic sort, split axes cycling.
    Bitonic,
    /// GPU bitonic sort along each region's longest axis.
    BitonicExtent,
    /// CPU bisection along principal axes.
    Pca,
    /// One GPU radix sort along a Morton curve.
    Sort,
    /// The curve sort, then bitonic median splits within runs of 256 slots.
    SortSplit,
}

impl Strategy {
    /// The name written in results files.
    pub fn as_str(self) -> &'static str {
        match self {
            Strategy::None => "none",
            Strategy::RandomSwap => "random-swap",
            Strategy::RandomSwapExtent => "random-swap-extent",
            Strategy::Bitonic => "bitonic",
            Strategy::BitonicExtent => "bitonic-extent",
            Strategy::Pca => "pca",
            Strategy::Sort => "sort",
            Strategy::SortSplit => "sort-split",
        }
    }
}

/// How a solver re-orders its particle image, as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReorderSettings {
    /// `none`, `random-swap`, `random-swap-extent`, `bitonic`, `bitonic-extent`, `pca`,
    /// `sort` or `sort-split`.
    pub strategy: Strategy,
    /// Seconds of simulated time between re-orderings (0 = every step).
    pub every: f32,
    /// Random-swap passes per region (absent: `lg(w·h)`).
    pub passes: Option<u32>,
    /// PCA: steps between reading positions and applying the permutation.
    pub lag_steps: Option<usize>,
}

/// What one solver step measured.
#[derive(Debug, Clone, Default)]
pub struct StepOutcome {
    /// Phase times.
    pub phases: Phases,
    /// Node visits of the search, where the solver walks a tree (record steps).
    pub visits: Option<Visits>,
    /// Ordered neighbour pairs found.
    pub pairs: Option<u64>,
    /// Mean `|ρ − ρ0| / ρ0` (record steps).
    pub density_error: Option<f64>,
    /// Steps by which a permutation applied this step was late.
    pub reorder_lag: Option<usize>,
    /// Mesh-tree nodes visited per particle by the collision queries, with obstacles.
    pub collision_visits: Option<Visits>,
    /// What a pipelined solver learned during this step of the steps before it (and of this
    /// one, where it waited here).
    pub arrived: Arrived,
}

/// Steps that ran between two host waits of a pipelined solver, and their wall time: each
/// step's `total` is the batch's wall time over its steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepBatch {
    /// Steps in the batch, the last of them the one that waited.
    pub steps: usize,
    /// Wall time from the batch's first step starting to the wait for its last ending.
    pub wall_ms: f64,
}

/// What a pipelined solver (the GPU's: it submits a step and goes on without waiting) learns
/// after the steps it concerns have been returned: the batch that a host wait ended, and GPU
/// pass times that arrived, each with its step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Arrived {
    /// The batch that ended with a host wait, where the solver waited.
    pub batch: Option<StepBatch>,
    /// Device phases (`build`, `sph`, `integrate`, `collide`) of earlier steps, or of this
    /// one, by step.
    pub pass_phases: Vec<(usize, Phases)>,
}

/// A finder plus the SPH step that consumes it.
pub trait Solver {
    /// Advances one step; `record` asks for the read-backs of a record step.
    fn step(&mut self, record: bool) -> Result<StepOutcome, Error>;
    /// The current state, by id.
    fn state(&mut self) -> Result<ParticleState, Error>;
    /// The solver's own neighbour lists of its current positions.
    fn own_lists(&mut self) -> Result<NeighbourLists, Error>;
    /// Densities by id of the last step (for VTK output).
    fn densities(&mut self) -> Result<Vec<f32>, Error>;
    /// Waits for every step submitted so far, ending the current batch of a pipelined solver
    /// (what the harness calls before it reads the state, and at the end of a run). Solvers
    /// that finish each step before returning have nothing to report (the default).
    fn finish_steps(&mut self) -> Result<Arrived, Error> {
        Ok(Arrived::default())
    }
    /// Counts its finder kept so far (`rebuilds`), by name; none by default.
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
}

/// Mean `|ρ − ρ0| / ρ0` over every particle.
pub fn mean_density_error(density: &[f32], rest_density: f32) -> f64 {
    density
        .iter()
        .map(|&rho| ((rho - rest_density) / rest_density).abs() as f64)
        .sum::<f64>()
        / density.len().max(1) as f64
}
