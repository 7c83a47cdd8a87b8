//! The GPU half of neighbench: the paper's solver in wgpu compute shaders.
//!
//! [`context`] opens one adapter and holds the helpers; [`image`] lays particles out as the
//! paper's N×N image in Morton order; [`quadtree`] builds the bounding-sphere tree by reduction
//! and traverses it by hit and miss links; [`finder`] exposes it as the `gpu-quadtree`
//! neighbour finder; [`mesh`] collides particles with obstacle meshes; [`reorder`] keeps the tree tight by permuting the image; [`sph`] runs the whole SPH step on the GPU with no per-step read-back.

pub mod context;
pub mod finder;
pub mod grid;
pub mod image;
pub mod lists;
pub mod mesh;
pub mod quadtree;
pub mod radix_sort;
pub mod reorder;
pub mod scan;
pub mod search;
pub mod shader;
pub mod sph;

pub use context::{AdapterDescription, GpuContext};
pub use finder::QuadtreeFinder;
pub use sph::GpuSimulation;
