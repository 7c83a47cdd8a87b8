//! `cpu-verlet`: a Verlet list, the worked example of a finder with a parameter. It keeps the
//! candidate pairs within `h (1 + skin)` of the positions it was last built on (found by the
//! uniform grid at that wider radius) and, on every call, filters them by the exact predicate,
//! so its lists are identical to every other finder's. It rebuilds only when some particle has
//! moved more than `skin h / 2` since the build: until then any pair within `h` now was within
//! `h + skin h` then, by the triangle inequality. A skin of 0 rebuilds whenever anything moved.
//! `skin` is a fraction of the support radius, so one value means the same at every resolution.

use rayon::prelude::*;

use super::{NeighbourFinder, NeighbourLists, SearchInput, UniformGrid, are_neighbours};
use crate::error::Error;
use crate::lattice::Lattice;

/// The candidate radius is widened by this relative margin over `h (1 + skin)`, so that f32
/// rounding in the build's distance tests can never drop a pair the skin guarantees.
const ROUNDING_MARGIN: f64 = 1e-5;

/// What the candidates were built on.
struct Build {
    positions: Vec<[f32; 3]>,
    lattice: Lattice,
    support_radius: f32,
    candidates: NeighbourLists,
}

/// A Verlet list with a skin of `skin` support radii.
pub struct VerletList {
    skin: f64,
    grid: UniformGrid,
    build: Option<Build>,
    rebuilds: u64,
    calls: u64,
}

/// The skin of `cpu-verlet` at its defaults, in support radii. The registry's `skin` and the
/// Python module's Verlet list both take it.
pub const DEFAULT_SKIN: f64 = 0.25;

impl VerletList {
    /// A list whose candidates reach `skin` support radii beyond `h` (`skin >= 0`).
    pub fn new(skin: f64) -> Self {
        Self {
            skin: skin.max(0.0),
            grid: UniformGrid::default(),
            build: None,
            rebuilds: 0,
            calls: 0,
        }
    }

    /// The skin, in support radii.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Times the candidates were built, the first build included.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Whether the candidates of the last build still hold every pair of `input`.
    fn still_valid(&self, input: &SearchInput) -> bool {
        let Some(build) = &self.build else {
            return false;
        };
        if build.positions.len() != input.positions.len()
            || build.lattice != input.lattice
            || build.support_radius != input.support_radius
        {
            return false;
        }
        // Differences of f32 are exact in f64, and so are their squares' sum to well within
        // the margin: the test is on the true displacement.
        let half_skin = self.skin * input.support_radius as f64 / 2.0;
        let bound = half_skin * half_skin;
        build
            .positions
            .par_iter()
            .zip(input.positions.par_iter())
            .all(|(then, now)| {
                let moved: f64 = (0..3)
                    .map(|k| {
                        let d = now[k] as f64 - then[k] as f64;
                        d * d
                    })
                    .sum();
                moved <= bound
            })
    }

    /// Builds the candidates of `input`: every pair within the widened radius.
    fn rebuild(&mut self, input: &SearchInput) -> Result<(), Error> {
        let reach = input.support_radius as f64 * (1.0 + self.skin) * (1.0 + ROUNDING_MARGIN);
        let wide = SearchInput::new(input.positions, input.lattice, reach as f32);
        let candidates = self.grid.find(&wide)?;
        self.build = Some(Build {
            positions: input.positions.to_vec(),
            lattice: input.lattice,
            support_radius: input.support_radius,
            candidates,
        });
        self.rebuilds += 1;
        Ok(())
    }
}

impl NeighbourFinder for VerletList {
    fn name(&self) -> &'static str {
        "cpu-verlet"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        input.refuse_extensions(self.name())?;
        self.calls += 1;
        if !self.still_valid(input) {
            self.rebuild(input)?;
        }
        let candidates = &self.build.as_ref().expect("built above").candidates;
        let positions = input.positions;
        let radius_squared = input.radius_squared;
        // The candidates are sorted by id, and filtering keeps their order.
        Ok(NeighbourLists::from_queries(positions.len(), |i, out| {
            let p = positions[i];
            out.extend(
                candidates
                    .neighbours(i)
                    .iter()
                    .copied()
                    .filter(|&j| are_neighbours(p, positions[j as usize], radius_squared)),
            );
        }))
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![("rebuilds", self.rebuilds), ("calls", self.calls)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::BruteForce;

    /// Two particles `gap` apart along x, at `h = 1`, and the search of their positions.
    fn pair(lattice: &Lattice, gap: f32) -> Vec<[f32; 3]> {
        vec![
            lattice.snap_point([4.0, 4.0, 4.0]),
            lattice.snap_point([4.0 + gap, 4.0, 4.0]),
        ]
    }

    #[test]
    fn it_reuses_its_candidates_while_they_hold_and_rebuilds_when_they_may_not() {
        let (h, skin) = (1.0f32, 0.25f64);
        let lattice = Lattice::for_support_radius(h).unwrap();
        let q = lattice.spacing;
        fn search_of(p: &[[f32; 3]], lattice: Lattice, h: f32) -> SearchInput<'_> {
            SearchInput::new(p, lattice, h)
        }
        let mut verlet = VerletList::new(skin);
        // 0.8 skin beyond h: a candidate, not a neighbour.
        let mut positions = pair(&lattice, h * (1.0 + 0.8 * skin as f32));
        assert_eq!(
            verlet
                .find(&search_of(&positions, lattice, h))
                .unwrap()
                .pairs(),
            0
        );
        // Each moves 0.45 skin h towards the other (under the half skin): now neighbours,
        // found from the kept candidates without a rebuild.
        let step = lattice.snap(0.45 * skin as f32 * h);
        positions[0][0] += step;
        positions[1][0] -= step;
        let lists = verlet.find(&search_of(&positions, lattice, h)).unwrap();
        assert_eq!(
            lists,
            BruteForce.find(&search_of(&positions, lattice, h)).unwrap()
        );
        assert_eq!((lists.pairs(), verlet.rebuilds()), (2, 1));
        // 1.5 skin beyond h: not even a candidate. Each moves 0.75 skin h towards the other,
        // past the half skin: a list kept on would miss the pair, so it rebuilds.
        let mut verlet = VerletList::new(skin);
        let mut positions = pair(&lattice, h * (1.0 + 1.5 * skin as f32));
        assert_eq!(
            verlet
                .find(&search_of(&positions, lattice, h))
                .unwrap()
                .pairs(),
            0
        );
        let step = lattice.snap(0.75 * skin as f32 * h) + q;
        positions[0][0] += step;
        positions[1][0] -= step;
        let lists = verlet.find(&search_of(&positions, lattice, h)).unwrap();
        assert_eq!(
            lists,
            BruteForce.find(&search_of(&positions, lattice, h)).unwrap()
        );
        assert_eq!((lists.pairs(), verlet.rebuilds()), (2, 2));
        // A new radius or a new number of points rebuilds too.
        verlet
            .find(&SearchInput::new(&positions, lattice, 0.5))
            .unwrap();
        verlet
            .find(&search_of(&positions[..1], lattice, h))
            .unwrap();
        assert_eq!(verlet.rebuilds(), 4);
    }

    #[test]
    fn a_skin_of_zero_rebuilds_whenever_anything_moved() {
        let h = 1.0f32;
        let lattice = Lattice::for_support_radius(h).unwrap();
        let mut positions = pair(&lattice, 0.5);
        let mut verlet = VerletList::new(0.0);
        fn search_of(p: &[[f32; 3]], lattice: Lattice, h: f32) -> SearchInput<'_> {
            SearchInput::new(p, lattice, h)
        }
        verlet.find(&search_of(&positions, lattice, h)).unwrap();
        verlet.find(&search_of(&positions, lattice, h)).unwrap();
        assert_eq!(verlet.rebuilds(), 1);
        positions[0][1] += lattice.spacing;
        verlet.find(&search_of(&positions, lattice, h)).unwrap();
        assert_eq!(verlet.rebuilds(), 2);
    }
}
