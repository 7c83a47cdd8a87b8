//! The neighbour-finder interface, the exact predicate and the registry of finders by name.
//!
//! A finder takes lattice-snapped positions (DESIGN.md contract 1) and returns CSR lists by id
//! (contract 2). It may use any conservative acceleration structure, but its final decision is
//! always [`are_neighbours`]. The registry [`FINDERS`] maps the names used in `bench-configs/`
//! and on the command line to constructors: adding a finder is one file and one line there.

mod brute;
mod grid;
mod kdtree;
mod lists;

pub use brute::BruteForce;
pub use grid::UniformGrid;
pub use kdtree::KdTree;
pub use lists::{
    Comparison, MAX_REPORTED_DIFFERENCES, NeighbourLists, ParticleDifference, compare,
};

use crate::error::Error;
use crate::gpu::reorder::ReorderStrategy;
use crate::lattice::{self, Lattice};

/// What every finder searches: positions on one lattice and one radius.
#[derive(Debug, Clone, Copy)]
pub struct SearchInput<'a> {
    /// Particle positions by id, relative to the lattice origin, snapped.
    pub positions: &'a [[f32; 3]],
    /// The lattice the positions lie on.
    pub lattice: Lattice,
    /// The support radius `h`.
    pub support_radius: f32,
    /// `h * h` rounded to f32 once: the predicate's bound, the same bits for every finder.
    pub radius_squared: f32,
}

impl<'a> SearchInput<'a> {
    /// A search of `positions` (on `lattice`) with support radius `h`.
    pub fn new(positions: &'a [[f32; 3]], lattice: Lattice, support_radius: f32) -> Self {
        Self {
            positions,
            lattice,
            support_radius,
            radius_squared: lattice::radius_squared(support_radius),
        }
    }
}

/// Squared distance, summed `dx² + dy² + dz²`; exact for lattice points that can be neighbours.
#[inline(always)]
pub fn distance_squared(a: [f32; 3], b: [f32; 3]) -> f32 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// The exact neighbour predicate of contract 1, less the `j != i` test: `d² <= r2`.
#[inline(always)]
pub fn are_neighbours(a: [f32; 3], b: [f32; 3], radius_squared: f32) -> bool {
    distance_squared(a, b) <= radius_squared
}

/// A fixed-radius neighbour search.
pub trait NeighbourFinder: Send {
    /// The registry name, as in configs and on the command line.
    fn name(&self) -> &'static str;
    /// Every particle's neighbours, by id, sorted ascending.
    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error>;
}

/// Where a finder runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    /// On the CPU.
    Cpu,
    /// On a GPU adapter, which may be missing.
    Gpu,
}

/// A registry entry.
pub struct FinderDescription {
    /// The name used in configs and on the command line.
    pub name: &'static str,
    /// One line for help texts.
    pub summary: &'static str,
    /// Where it runs.
    pub device: Device,
    /// Makes the finder, or says why it cannot run here.
    pub create: fn() -> Result<Box<dyn NeighbourFinder>, String>,
}

/// Every finder neighbench knows, by name.
pub const FINDERS: &[FinderDescription] = &[
    FinderDescription {
        name: "cpu-brute",
        summary: "all pairs, O(n²), in parallel: the oracle",
        device: Device::Cpu,
        create: || Ok(Box::new(BruteForce)),
    },
    FinderDescription {
        name: "cpu-grid",
        summary: "uniform grid of cell size h, counting-sorted, 27 cells per query",
        device: Device::Cpu,
        create: || Ok(Box::new(UniformGrid::default())),
    },
    FinderDescription {
        name: "cpu-kdtree",
        summary: "kiddo 6 immutable kd-tree rebuilt per call, inclusive within queries",
        device: Device::Cpu,
        create: || Ok(Box::new(KdTree)),
    },
    FinderDescription {
        name: "gpu-quadtree",
        summary: "the paper's bounding-sphere quadtree on the GPU, stackless hit/miss traversal, no re-ordering",
        device: Device::Gpu,
        create: || gpu_finder("gpu-quadtree", ReorderStrategy::None),
    },
    FinderDescription {
        name: "gpu-quadtree-swap",
        summary: "gpu-quadtree after GPU random-swap re-ordering (lg(w·h) passes per region)",
        device: Device::Gpu,
        create: || {
            gpu_finder(
                "gpu-quadtree-swap",
                ReorderStrategy::RandomSwap {
                    passes: None,
                    seed: 1,
                },
            )
        },
    },
    FinderDescription {
        name: "gpu-quadtree-bitonic",
        summary: "gpu-quadtree after GPU bitonic-sort re-ordering",
        device: Device::Gpu,
        create: || gpu_finder("gpu-quadtree-bitonic", ReorderStrategy::Bitonic),
    },
    FinderDescription {
        name: "gpu-quadtree-pca",
        summary: "gpu-quadtree after CPU PCA-bisection re-ordering",
        device: Device::Gpu,
        create: || gpu_finder("gpu-quadtree-pca", ReorderStrategy::Pca { lag_steps: 0 }),
    },
];

fn gpu_finder(
    name: &'static str,
    strategy: ReorderStrategy,
) -> Result<Box<dyn NeighbourFinder>, String> {
    Ok(Box::new(crate::gpu::QuadtreeFinder::new(name, strategy)?))
}

/// The registry entry called `name`.
pub fn describe(name: &str) -> Option<&'static FinderDescription> {
    FINDERS.iter().find(|finder| finder.name == name)
}

/// Every registered name, comma-separated, for error messages.
pub fn known_names() -> String {
    FINDERS
        .iter()
        .map(|finder| finder.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The default reference finder for `particles` particles: `cpu-brute` up to 100,000,
/// `cpu-grid` above.
pub fn default_reference(particles: usize) -> &'static str {
    if particles <= 100_000 {
        "cpu-brute"
    } else {
        "cpu-grid"
    }
}
