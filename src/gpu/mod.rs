//! The GPU half of neighbench: the paper's solver and a modern grid baseline in wgpu compute
//! shaders. [`context`] opens one adapter and holds the helpers; [`shader`] assembles every kernel;
//! [`scan`], [`radix_sort`] and [`counting_sort`] are the portable GPU prefix sum, key-value
//! sort and sort by bucket; [`lists`]
//! turns counts into exact CSR lists (count, scan, fill in batches), timed on the device by
//! [`clock`]; [`image`] lays particles
//! out as the paper's N×N image in Morton order; [`particles`] are the buffers by slot that
//! every structure shares, and [`neighbour_pass`] the per-neighbour pass (density, forces,
//! lists) that every structure runs over its candidates; [`quadtree`] builds the bounding-sphere tree by
//! reduction and traverses it by hit and miss links; [`reorder`] keeps it tight by permuting the
//! image; [`grid`] is the uniform grid sorted by cell; [`finder`] exposes both as neighbour
//! finders; [`search`] gives the SPH step one view of either; [`sph`] runs the whole SPH step on
//! the GPU with no per-step read-back; [`mesh`] collides particles with obstacle meshes.

pub mod clock;
pub mod context;
pub mod counting_sort;
pub mod finder;
pub mod grid;
pub mod image;
pub mod lists;
pub mod mesh;
pub mod neighbour_pass;
pub mod particles;
pub mod quadtree;
pub mod radix_sort;
pub mod reorder;
pub mod scan;
pub mod search;
pub mod shader;
pub mod slot_texture;
pub mod sorting_network;
pub mod sph;

pub use context::{AdapterDescription, GpuContext};
pub use finder::QuadtreeFinder;
pub use sph::GpuSimulation;

/// Every kernel the pipelines load, with its libraries: the list lives here, at the folder's
/// hub, so that `shader` (which every kernel module uses) imports none of them.
pub const KERNELS: &[shader::Shader] = &[
    quadtree::build::SHADER,
    quadtree::traverse::SHADER,
    sph::SHADER,
    mesh::SHADER,
    reorder::random_swap::SHADER,
    reorder::bitonic::SHADER,
    reorder::extent::SHADER,
    reorder::sort::SHADER,
    reorder::pca::SHADER,
    scan::SHADER,
    radix_sort::SHADER,
    counting_sort::SHADER,
    grid::SHADER,
    lists::SHADER,
];
