//! The sphere hierarchy that both of the paper's trees share, with no GPU in it: the particle
//! quadtree (Section 3, built and walked on the GPU) and the obstacle mesh tree (Section 4,
//! on the CPU and the GPU). It holds the topology of a `2^L × 2^L` image in Morton order
//! ([`ImageLayout`]), the hit and miss links of the stackless traversal ([`Links`]), the one
//! CPU walk over them ([`Links::walk`], twin of `shaders/tree_walk.wgsl`), the reduction that
//! builds every level above the leaves ([`reduce_levels`], twin of the `reduce` shader), and
//! the structural self-check ([`SphereTree::assert_well_formed`]). The modules are private
//! and re-exported flat, as parry's BVH is.

mod tree_layout;
mod tree_links;
mod tree_reduce;
mod tree_traverse;
mod tree_validation;

pub use tree_layout::{ImageLayout, block_of_slot, morton_slot};
pub use tree_links::{Links, TERMINAL};
pub use tree_reduce::{
    ABSOLUTE_PADDING_STEPS, INACTIVE, RELATIVE_PADDING, enclosing_sphere, reduce_levels,
};
pub use tree_traverse::{OVERLAP_SLACK, TraversalAction, Visits, sphere_overlaps};

/// One built tree: its layout, its node spheres `[x, y, z, radius]` (root first; a negative
/// radius is inactive) and its links.
#[derive(Debug, Clone, Copy)]
pub struct SphereTree<'a> {
    /// The sizes of the tree.
    pub layout: &'a ImageLayout,
    /// Node spheres, root first.
    pub nodes: &'a [[f32; 4]],
    /// Hit and miss links.
    pub links: &'a Links,
}

impl<'a> SphereTree<'a> {
    /// The tree of `nodes` over `layout`, walked by `links`.
    pub fn new(layout: &'a ImageLayout, nodes: &'a [[f32; 4]], links: &'a Links) -> Self {
        Self {
            layout,
            nodes,
            links,
        }
    }
}
