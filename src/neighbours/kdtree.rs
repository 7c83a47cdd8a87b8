//! `cpu-kdtree`: a kiddo 6 immutable kd-tree, rebuilt on every call (the mutable tree refuses
//! many particles sharing a coordinate, as lattice initial states have), queried in parallel
//! with inclusive `within` queries visited without a result vector per query. Kiddo's radius
//! is padded slightly and every candidate is then decided by the exact predicate, so kiddo's
//! own arithmetic can never decide a tie. Kiddo's default tree (Eytzinger stems, buckets of
//! 32) was as fast as buckets of 8, 16 or 64 and Donnelly stems on settled-water clouds.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::{NeighbourFinder, NeighbourLists, SearchInput, are_neighbours};
use crate::error::Error;
use crate::tree::OVERLAP_SLACK;

/// The kiddo kd-tree finder.
#[derive(Debug, Default, Clone, Copy)]
pub struct KdTree;

impl NeighbourFinder for KdTree {
    fn name(&self) -> &'static str {
        "cpu-kdtree"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        input.refuse_extensions(self.name())?;
        let positions = input.positions;
        if positions.is_empty() {
            return Ok(NeighbourLists::from_queries(0, |_, _| {}));
        }
        let tree: ImmutableKdTree<f32, 3> =
            ImmutableKdTree::new_from_slice(positions).map_err(|error| Error::Finder {
                finder: self.name().into(),
                reason: format!("kd-tree construction failed: {error:?}"),
            })?;
        let radius_squared = input.radius_squared;
        // kiddo sums squares in its own order; the slack covers its rounding, the exact
        // predicate below decides.
        let padded = radius_squared * (1.0 + OVERLAP_SLACK);
        Ok(NeighbourLists::from_queries(positions.len(), |i, out| {
            let p = positions[i];
            // `visit` hands each hit over without a result vector per query.
            tree.query(&p)
                .within::<SquaredEuclidean<f32>>(padded)
                .unsorted()
                .visit(|hit| {
                    let j = hit.item;
                    if j as usize != i && are_neighbours(p, positions[j as usize], radius_squared) {
                        out.push(j);
                    }
                });
        }))
    }
}
