//! The neighbour-finder interface, the exact predicate, CSR lists and their comparison, and the
//! CPU finders.
//!
//! A finder takes lattice-snapped positions (docs/design.md contract 1) and returns CSR lists by id
//! (contract 2). It may use any conservative acceleration structure, but its final decision is
//! always [`are_neighbours`]. Finders are named and listed by the registry in
//! `crate::solvers`, above this module and the GPU finders alike.

mod brute;
mod grid;
#[cfg(feature = "full")]
mod kdtree;
mod lists;
mod octree;
mod scan;
mod verlet;

pub use brute::BruteForce;
pub use grid::{MAX_CELLS_PER_RADIUS, UniformGrid};
#[cfg(feature = "full")]
pub use kdtree::KdTree;
pub use lists::{
    Comparison, MAX_PAIRS, MAX_REPORTED_DIFFERENCES, NeighbourLists, PairBounds,
    ParticleDifference, compare, refuse_too_many_pairs, sorted_difference,
};
pub use octree::Octree;
pub use verlet::VerletList;

use crate::error::Error;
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

/// `finder.find` through its `find_into`, for finders whose own work is `find_into`.
fn find_through_into<F: NeighbourFinder + ?Sized>(
    finder: &mut F,
    input: &SearchInput,
) -> Result<NeighbourLists, Error> {
    let mut lists = NeighbourLists::default();
    finder.find_into(input, &mut lists)?;
    Ok(lists)
}

/// A fixed-radius neighbour search.
pub trait NeighbourFinder: Send {
    /// The registry name, as in configs and on the command line.
    fn name(&self) -> &'static str;
    /// Every particle's neighbours, by id, sorted ascending.
    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error>;
    /// [`find`](Self::find) into `lists`, whose storage a finder may reuse: a caller that
    /// searches every step keeps one `lists` and stops paying fresh allocations. The lists
    /// are the same as `find`'s, whatever `lists` held before.
    fn find_into(&mut self, input: &SearchInput, lists: &mut NeighbourLists) -> Result<(), Error> {
        *lists = self.find(input)?;
        Ok(())
    }
    /// Counts the finder keeps over its calls, by name (`rebuilds` of a Verlet list); none
    /// by default.
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
}
