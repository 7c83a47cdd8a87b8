//! The stackless walk (Section 3.2), written once on the CPU; its WGSL twin is
//! `shaders/tree_walk.wgsl`. From the root, each visited node is handed to the caller, who
//! says whether to descend (follow the hit link) or skip the node's subtree (follow the miss
//! link); at a leaf both links are the same, so the caller handles the leaf and either answer
//! moves on. The walk counts the nodes it visits: the paper's tree-quality measure.

use serde::{Deserialize, Serialize};

use super::{Links, TERMINAL};

/// Relative slack of every sphere-overlap test, on top of the absolute padding: rounding in
/// the test itself can only make it pass more often, never miss.
pub const OVERLAP_SLACK: f32 = 1e-5;

/// What a walk does after visiting a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraversalAction {
    /// Go below this node (its hit link).
    Descend,
    /// Leave this node's subtree (its miss link).
    Skip,
    /// End the walk here.
    Stop,
}

impl Links {
    /// Walks the tree from the root, calling `visit` on every node reached; returns the number
    /// of nodes visited.
    pub fn walk(&self, mut visit: impl FnMut(u32) -> TraversalAction) -> u32 {
        let mut visited = 0;
        let mut node = 0u32;
        while node != TERMINAL {
            visited += 1;
            node = match visit(node) {
                TraversalAction::Descend => self.hit[node as usize],
                TraversalAction::Skip => self.miss[node as usize],
                TraversalAction::Stop => TERMINAL,
            };
        }
        visited
    }
}

/// True when the ball of `radius` around `centre` may overlap `sphere` (inactive spheres,
/// with a negative radius, overlap nothing): `|centre − c|² <= ((radius + r)(1 + slack) +
/// padding)²`, the same test as `sphere_overlaps` in `shaders/tree_walk.wgsl`.
#[inline(always)]
pub fn sphere_overlaps(sphere: [f32; 4], centre: [f32; 3], radius: f32, padding: f32) -> bool {
    let offset: [f32; 3] = std::array::from_fn(|axis| centre[axis] - sphere[axis]);
    let reach = (radius + sphere[3]) * (1.0 + OVERLAP_SLACK) + padding;
    sphere[3] >= 0.0
        && offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2] <= reach * reach
}

/// Nodes visited per query over one pass: the paper's tree-quality measure (Fig. 4, bottom
/// right).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Visits {
    /// Most nodes any one query visited.
    pub max: u32,
    /// Mean nodes visited per query.
    pub mean: f64,
}

impl Visits {
    /// Statistics of per-query visit counts.
    pub fn from_counts(visits: &[u32]) -> Self {
        Self {
            max: visits.iter().copied().max().unwrap_or(0),
            mean: visits.iter().map(|&v| v as f64).sum::<f64>() / visits.len().max(1) as f64,
        }
    }
}
