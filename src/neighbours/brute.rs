//! `cpu-brute`: every pair tested, O(n²), in parallel over query particles. The oracle that
//! every other finder is compared with; it has no structure that could miss a pair. It searches
//! every extension of [`SearchInput`] (a second point set, per-particle radii, a periodic box).

use super::{NeighbourFinder, NeighbourLists, SearchInput, are_neighbours};
use crate::error::Error;

/// The all-pairs finder.
#[derive(Debug, Default, Clone, Copy)]
pub struct BruteForce;

impl NeighbourFinder for BruteForce {
    fn name(&self) -> &'static str {
        "cpu-brute"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        let positions = input.positions;
        if !input.is_plain() {
            // Every pair of a searching particle and any other, by the predicate with its
            // extensions (a second set, per-particle radii, a periodic box).
            return Ok(NeighbourLists::from_queries(input.searching, |i, out| {
                for j in 0..positions.len() {
                    if j != i && input.pair_within(i, j) {
                        out.push(j as u32);
                    }
                }
            }));
        }
        let radius_squared = input.radius_squared;
        Ok(NeighbourLists::from_queries(positions.len(), |i, out| {
            let p = positions[i];
            for (j, &other) in positions.iter().enumerate() {
                if j != i && are_neighbours(p, other, radius_squared) {
                    out.push(j as u32);
                }
            }
        }))
    }
}
