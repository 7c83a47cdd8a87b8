//! Hit and miss links (Fig. 1 of the paper): the precomputed order of a stackless traversal.
//!
//! At every node the traversal follows the hit link when the query overlaps the node's sphere
//! and the miss link otherwise. An internal node's hit link is its first child; a node's miss
//! link is its next sibling, or, for a last child, its parent's miss link; the root's is
//! [`TERMINAL`]. A link into the leaf range marks a leaf: the traversal processes the item
//! there and follows the leaf's miss link (leaves store it as their hit link too). The links
//! depend only on the tree's size, so they are computed once per size, stored in two arrays
//! that mirror the node array, and uploaded.

use super::ImageLayout;

/// The link that ends a traversal.
pub const TERMINAL: u32 = u32::MAX;

/// Hit and miss links for every node of one layout, indexed like the node array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Links {
    /// Followed on overlap: the first child (for a leaf, the same as its miss link).
    pub hit: Vec<u32>,
    /// Followed on no overlap: the next node in traversal order that is not below this one.
    pub miss: Vec<u32>,
}

impl Links {
    /// The links of `layout`'s tree.
    pub fn new(layout: &ImageLayout) -> Self {
        let count = layout.node_count() as usize;
        let mut hit = vec![TERMINAL; count];
        let mut miss = vec![TERMINAL; count];
        for level in (0..layout.levels).rev() {
            let base = layout.level_base(level);
            let parent_base = layout.level_base(level + 1);
            for j in 0..layout.level_size(level) {
                let node = (base + j) as usize;
                miss[node] = if j % 4 != 3 {
                    base + j + 1
                } else {
                    miss[(parent_base + j / 4) as usize]
                };
            }
        }
        for level in 1..=layout.levels {
            let base = layout.level_base(level);
            let child_base = layout.level_base(level - 1);
            for j in 0..layout.level_size(level) {
                hit[(base + j) as usize] = child_base + 4 * j;
            }
        }
        let leaf_base = layout.leaf_base() as usize;
        hit[leaf_base..].copy_from_slice(&miss[leaf_base..]);
        Self { hit, miss }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::TraversalAction;

    #[test]
    fn a_traversal_that_always_hits_visits_every_node_once_in_depth_first_order() {
        for particles in [1usize, 2, 4, 5, 16, 17, 64, 300] {
            let layout = ImageLayout::for_particles(particles);
            let links = Links::new(&layout);
            let mut order = Vec::new();
            links.walk(|node| {
                order.push(node);
                TraversalAction::Descend
            });
            assert_eq!(order.len(), layout.node_count() as usize, "n={particles}");
            let leaves: Vec<u32> = order
                .iter()
                .filter(|&&n| n >= layout.leaf_base())
                .map(|&n| n - layout.leaf_base())
                .collect();
            assert_eq!(leaves, (0..layout.slots()).collect::<Vec<_>>());
            // Missing at the root ends at once.
            assert_eq!(links.miss[0], TERMINAL);
            assert_eq!(links.walk(|_| TraversalAction::Skip), 1);
        }
    }
}
