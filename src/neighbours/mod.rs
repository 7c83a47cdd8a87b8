//! The neighbour-finder interface, the exact predicate, CSR lists and their comparison, and the
//! CPU finders.
//!
//! A finder takes lattice-snapped positions (docs/design.md contract 1) and returns CSR lists by id
//! (contract 2). It may use any conservative acceleration structure, but its final decision is
//! always [`are_neighbours`]. Finders are named and listed by the registry in
//! `crate::solvers`, above this module and the GPU finders alike.

mod brute;
mod cell_list;
mod grid;
#[cfg(feature = "full")]
mod kdtree;
mod lists;
mod octree;
mod phases;
mod problem;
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
pub use octree::{DEFAULT_LEAF_SIZE, Octree};
pub use problem::{SearchProblem, SnappedSearch};
pub use verlet::{DEFAULT_SKIN, VerletList};

use crate::error::Error;
use crate::lattice::{self, Lattice};

/// What every finder searches: positions on one lattice and one radius, and optionally a
/// second point set, per-particle radii or a periodic box (the *extensions*, which
/// `cpu-brute` and `cpu-grid` search; other finders refuse them by name, through
/// [`SearchInput::refuse_extensions`]).
#[derive(Debug, Clone, Copy)]
pub struct SearchInput<'a> {
    /// Particle positions by id, relative to the lattice origin, snapped.
    pub positions: &'a [[f32; 3]],
    /// The lattice the positions lie on.
    pub lattice: Lattice,
    /// The support radius `h`; with per-particle radii, the largest.
    pub support_radius: f32,
    /// `h * h` rounded to f32 once: the predicate's bound, the same bits for every finder.
    pub radius_squared: f32,
    /// How many particles, from the first, search: every one for one point set. The others
    /// (a second set, such as boundary particles) are found but do not search, and the lists
    /// hold a row for each searching particle only.
    pub searching: usize,
    /// Each particle's `h_i²`, rounded to f32 once as `radius_squared` is, where radii differ:
    /// `i` and `j` are neighbours when `d² <= max(h_i², h_j²)`, which is symmetric.
    pub radii_squared: Option<&'a [f32]>,
    /// The lengths of a periodic box along x, y and z (multiples of the lattice spacing, each
    /// above `2h`): distances are minimum images.
    pub periodic_box: Option<[f32; 3]>,
}

impl<'a> SearchInput<'a> {
    /// A search of `positions` (on `lattice`) with support radius `h`.
    pub fn new(positions: &'a [[f32; 3]], lattice: Lattice, support_radius: f32) -> Self {
        Self {
            positions,
            lattice,
            support_radius,
            radius_squared: lattice::radius_squared(support_radius),
            searching: positions.len(),
            radii_squared: None,
            periodic_box: None,
        }
    }

    /// True for one point set with one radius in an open box, which every finder searches.
    pub fn is_plain(&self) -> bool {
        self.searching == self.positions.len()
            && self.radii_squared.is_none()
            && self.periodic_box.is_none()
    }

    /// The extensions this search uses, named for messages.
    pub fn extensions(&self) -> Vec<&'static str> {
        extensions_named(
            self.searching != self.positions.len(),
            self.radii_squared.is_some(),
            self.periodic_box.is_some(),
        )
    }

    /// Refuses this search for `finder`, which searches plain inputs only, naming what it
    /// lacks; `Ok` for a plain search.
    pub fn refuse_extensions(&self, finder: &str) -> Result<(), Error> {
        if self.is_plain() {
            return Ok(());
        }
        Err(Error::Unavailable(format!(
            "{finder} searches one point set with one radius in an open box; this search has {} (cpu-brute and cpu-grid search it)",
            self.extensions().join(" and ")
        )))
    }

    /// `b - a` along `axis`, the minimum image in a periodic box: exact on the lattice, since
    /// both the difference and the box length are multiples of `q` below `2^24 q`.
    #[inline(always)]
    fn offset(&self, a: f32, b: f32, axis: usize) -> f32 {
        let d = b - a;
        match self.periodic_box {
            None => d,
            Some(lengths) => {
                let length = lengths[axis];
                if d > 0.5 * length {
                    d - length
                } else if d < -0.5 * length {
                    d + length
                } else {
                    d
                }
            }
        }
    }

    /// The squared distance of particles `i` and `j`, the minimum image in a periodic box.
    #[inline(always)]
    pub fn separation_squared(&self, i: usize, j: usize) -> f32 {
        self.separation_squared_of(self.positions[i], self.positions[j])
    }

    /// [`Self::separation_squared`] of two of the input's positions given by value, for a
    /// finder that reads them from its own copy: the same arithmetic.
    #[inline(always)]
    pub fn separation_squared_of(&self, a: [f32; 3], b: [f32; 3]) -> f32 {
        let dx = self.offset(a[0], b[0], 0);
        let dy = self.offset(a[1], b[1], 1);
        let dz = self.offset(a[2], b[2], 2);
        dx * dx + dy * dy + dz * dz
    }

    /// The bound on `d²` for the pair `i`, `j`: `h²`, or `max(h_i², h_j²)`.
    #[inline(always)]
    pub fn bound(&self, i: usize, j: usize) -> f32 {
        match self.radii_squared {
            None => self.radius_squared,
            Some(radii) => radii[i].max(radii[j]),
        }
    }

    /// The exact predicate with every extension, less the `j != i` test.
    #[inline(always)]
    pub fn pair_within(&self, i: usize, j: usize) -> bool {
        self.separation_squared(i, j) <= self.bound(i, j)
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
    /// What the last search took on a GPU, in milliseconds: its passes (a quadtree finder's
    /// re-ordering first, where it has one) through the lists by id, by the device's
    /// timestamps, without the host's uploads, waits and read-backs. `None` for a CPU finder, or where the adapter has no timestamp
    /// queries. Reading it may wait for the GPU, so callers read it after their own clock.
    fn device_ms(&mut self) -> Result<Option<f64>, Error> {
        Ok(None)
    }
    /// What each phase of the last search took, in milliseconds, in the order they ran
    /// (`cpu-grid`: `bounds`, `sort`, `query`, `lists by id`): where a finder's time goes.
    /// A CPU finder's are wall milliseconds. A finder with a device clock times them on it,
    /// read by [`NeighbourFinder::device_ms`], which a caller calls first, and they add up to
    /// its device time (`gpu-grid`: `sort`, `count`, `offsets`, `fill`, `lists by id`).
    /// Empty for a finder that does not time its phases, and after a search that took a path
    /// whose phases are not timed.
    fn phases(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}

/// The names of the extensions a search uses (a second point set, per-particle radii, a
/// periodic box), for messages: what [`SearchInput::extensions`] and
/// [`SearchProblem::extensions`] say.
pub(crate) fn extensions_named(
    second_set: bool,
    radii: bool,
    periodic_box: bool,
) -> Vec<&'static str> {
    [
        (second_set, "a second point set"),
        (radii, "per-particle radii"),
        (periodic_box, "a periodic box"),
    ]
    .into_iter()
    .filter_map(|(used, name)| used.then_some(name))
    .collect()
}
