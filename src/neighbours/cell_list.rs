//! The general path of `cpu-grid`, for searches with extensions (a second point set,
//! per-particle radii, a periodic box): a plain cell list in integer lattice coordinates, with
//! cells at least as wide as the largest radius, so that a pair within its bound is at most
//! one cell apart along each axis. Along a periodic axis the box's `m` lattice steps are cut
//! into `n = m / width` cells and a coordinate `k` lies in cell `(k mod m) n / m`, so both
//! images of a point share a cell and the cells wrap; where a box holds fewer than three cells
//! the stencil visits each distinct cell once. Particles are sorted by cell key, each
//! searching particle visits the runs of its up to 27 cells (found in a table of every cell's
//! start, or by binary search where a sparse cloud's table would be large), reading positions
//! and radii copied into cell order, and every candidate is decided by the arithmetic of
//! [`SearchInput::pair_within`]. The tuned block scan of `cpu-grid` serves plain searches.

use rayon::prelude::*;

use super::{NeighbourLists, SearchInput};

/// One axis of the cell list.
#[derive(Debug, Clone, Copy)]
struct Axis {
    /// Cells along the axis.
    cells: u64,
    /// Lattice steps per cell (an open axis), at least the largest radius.
    width: u64,
    /// The lowest occupied cell (an open axis).
    low: u64,
    /// The box length in lattice steps (a periodic axis).
    period: Option<u64>,
}

impl Axis {
    #[inline(always)]
    fn cell(&self, steps: u64) -> u64 {
        match self.period {
            Some(period) => (steps % period) * self.cells / period,
            None => steps / self.width - self.low,
        }
    }

    /// The distinct cells next to `cell` (itself included), in `out`; returns how many.
    #[inline(always)]
    fn around(&self, cell: u64, out: &mut [u64; 3]) -> usize {
        let mut count = 0;
        let candidates: [Option<u64>; 3] = match self.period {
            Some(_) => [
                Some((cell + self.cells - 1) % self.cells),
                Some(cell),
                Some((cell + 1) % self.cells),
            ],
            None => [
                cell.checked_sub(1),
                Some(cell),
                Some(cell + 1).filter(|&c| c < self.cells),
            ],
        };
        for c in candidates.into_iter().flatten() {
            if !out[..count].contains(&c) {
                out[count] = c;
                count += 1;
            }
        }
        count
    }
}

/// Cell tables of at most this many cells per particle are dense (a run's start for every
/// cell, found in one load); larger ones, of sparse clouds, find runs by binary search.
const DENSE_CELLS_PER_PARTICLE: u64 = 8;

/// Particles sorted by cell.
struct CellList {
    axes: [Axis; 3],
    /// Every particle's lattice steps along each axis.
    steps: Vec<[u64; 3]>,
    /// Cell keys, ascending, one per particle of `order`.
    keys: Vec<u64>,
    /// Particle ids in key order.
    order: Vec<u32>,
    /// Their positions in key order, and their `h_i²` where radii differ: a run's candidates
    /// are read one after another.
    sorted_positions: Vec<[f32; 3]>,
    sorted_radii_squared: Option<Vec<f32>>,
    /// Where each cell's run of `order` begins, for every cell (and the end after the last),
    /// where the table is dense; `None` for a sparse one, whose runs are found in `keys`.
    starts: Option<Vec<u32>>,
}

impl CellList {
    fn of(input: &SearchInput) -> Self {
        Self::with_dense_limit(input, DENSE_CELLS_PER_PARTICLE)
    }

    /// The cell list, its table dense where it has at most `cells_per_particle` cells per
    /// particle (0: always sparse).
    fn with_dense_limit(input: &SearchInput, cells_per_particle: u64) -> Self {
        let inverse_spacing = 1.0 / input.lattice.spacing as f64;
        // Positions are non-negative multiples of q below 2^24 q: the steps are exact.
        let steps: Vec<[u64; 3]> = input
            .positions
            .par_iter()
            .map(|p| p.map(|v| (v as f64 * inverse_spacing) as u64))
            .collect();
        let width = ((input.support_radius as f64 * inverse_spacing).ceil() as u64).max(1);
        let axes: [Axis; 3] = std::array::from_fn(|axis| match input.periodic_box {
            Some(lengths) => {
                let period = ((lengths[axis] as f64 * inverse_spacing) as u64).max(1);
                Axis {
                    cells: (period / width).max(1),
                    width,
                    low: 0,
                    period: Some(period),
                }
            }
            None => {
                let (low, high) = steps.iter().fold((u64::MAX, 0), |(low, high), s| {
                    (low.min(s[axis] / width), high.max(s[axis] / width))
                });
                Axis {
                    cells: high.saturating_sub(low) + 1,
                    width,
                    low: low.min(high),
                    period: None,
                }
            }
        });
        let key_of = |s: &[u64; 3]| {
            let c: [u64; 3] = std::array::from_fn(|k| axes[k].cell(s[k]));
            (c[2] * axes[1].cells + c[1]) * axes[0].cells + c[0]
        };
        let mut keyed: Vec<(u64, u32)> = steps
            .par_iter()
            .enumerate()
            .map(|(i, s)| (key_of(s), i as u32))
            .collect();
        keyed.par_sort_unstable();
        let keys: Vec<u64> = keyed.iter().map(|&(key, _)| key).collect();
        let total_cells = axes.iter().map(|a| a.cells).product::<u64>();
        let starts =
            (total_cells <= cells_per_particle.saturating_mul(keys.len() as u64)).then(|| {
                let mut starts = vec![0u32; total_cells as usize + 1];
                for &key in &keys {
                    starts[key as usize + 1] += 1;
                }
                for cell in 0..total_cells as usize {
                    starts[cell + 1] += starts[cell];
                }
                starts
            });
        let order: Vec<u32> = keyed.iter().map(|&(_, id)| id).collect();
        let sorted_positions = order
            .par_iter()
            .map(|&id| input.positions[id as usize])
            .collect();
        let sorted_radii_squared = input
            .radii_squared
            .map(|radii| order.par_iter().map(|&id| radii[id as usize]).collect());
        Self {
            axes,
            steps,
            keys,
            order,
            sorted_positions,
            sorted_radii_squared,
            starts,
        }
    }

    /// The run of `order` in cell `key`.
    #[inline(always)]
    fn run(&self, key: u64) -> (usize, usize) {
        match &self.starts {
            Some(starts) => (
                starts[key as usize] as usize,
                starts[key as usize + 1] as usize,
            ),
            None => {
                let begin = self.keys.partition_point(|&k| k < key);
                (
                    begin,
                    begin + self.keys[begin..].partition_point(|&k| k == key),
                )
            }
        }
    }

    /// Appends every neighbour `j` of searching particle `i` to `out`, in cell order. Each
    /// candidate is written and kept or not by the predicate's outcome, with no branch on it:
    /// about one in seven candidates is a neighbour, in no order a branch predictor follows.
    #[inline]
    fn visit(&self, input: &SearchInput, i: usize, out: &mut Vec<u32>) {
        let cell: [u64; 3] = std::array::from_fn(|k| self.axes[k].cell(self.steps[i][k]));
        let position = input.positions[i];
        let bound_i = input.radii_squared.map(|radii| radii[i]);
        let mut around = [[0u64; 3]; 3];
        let counts: [usize; 3] =
            std::array::from_fn(|k| self.axes[k].around(cell[k], &mut around[k]));
        for &z in &around[2][..counts[2]] {
            for &y in &around[1][..counts[1]] {
                for &x in &around[0][..counts[0]] {
                    let key = (z * self.axes[1].cells + y) * self.axes[0].cells + x;
                    let (begin, end) = self.run(key);
                    out.reserve(end - begin);
                    let mut kept = out.len();
                    let free = out.spare_capacity_mut().as_mut_ptr();
                    for k in begin..end {
                        let j = self.order[k];
                        let bound = match (&self.sorted_radii_squared, bound_i) {
                            (Some(radii), Some(bound_i)) => bound_i.max(radii[k]),
                            _ => input.radius_squared,
                        };
                        // The predicate of `SearchInput::pair_within`, on the copied position.
                        let within = input
                            .separation_squared_of(position, self.sorted_positions[k])
                            <= bound;
                        // SAFETY: at most `end - begin` ids are written past the length, into
                        // the capacity reserved above.
                        unsafe {
                            free.add(kept - out.len())
                                .write(std::mem::MaybeUninit::new(j))
                        };
                        kept += (within && j as usize != i) as usize;
                    }
                    // SAFETY: the first `kept` entries are initialised: the old ones, then the
                    // kept ids, each written before `kept` passed it.
                    unsafe { out.set_len(kept) };
                }
            }
        }
    }
}

/// The lists of every searching particle of `input`.
pub(super) fn find(input: &SearchInput) -> NeighbourLists {
    lists_of(input, &CellList::of(input))
}

/// The lists of every searching particle of `input`, from its cell list `cells`.
fn lists_of(input: &SearchInput, cells: &CellList) -> NeighbourLists {
    NeighbourLists::from_queries(input.searching, |i, out| cells.visit(input, i, out))
}

/// The number of ordered pairs [`find`] would return, counted without storing them.
pub(super) fn count_pairs(input: &SearchInput) -> u64 {
    let cells = CellList::of(input);
    (0..input.searching)
        .into_par_iter()
        .map_init(Vec::new, |scratch, i| {
            scratch.clear();
            cells.visit(input, i, scratch);
            scratch.len() as u64
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{self, Lattice};
    use crate::neighbours::{BruteForce, NeighbourFinder};
    use crate::rng::SplitMix64;

    /// The dense table of cell starts and the binary search of a sparse one find the same
    /// runs, so the same lists as the oracle, in an open box with a second set and radii and in
    /// a periodic box.
    #[test]
    fn dense_and_sparse_tables_give_the_oracles_lists() {
        let h = 0.08f32;
        let mut random = SplitMix64::new(5);
        let points: Vec<[f64; 3]> = (0..3000)
            .map(|_| std::array::from_fn(|_| random.next_f64()))
            .collect();
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let radii: Vec<f32> = (0..points.len())
            .map(|_| lattice::radius_squared(h * (0.5 + 0.5 * random.next_f64() as f32)))
            .collect();
        let mut open = SearchInput::new(&positions, lattice, h);
        open.searching = 2000;
        open.radii_squared = Some(&radii);
        let mut periodic = SearchInput::new(&positions, lattice, h);
        let length = lattice.spacing * (1.25 / lattice.spacing).ceil();
        periodic.periodic_box = Some([length; 3]);
        for input in [open, periodic] {
            let expected = BruteForce.find(&input).unwrap();
            let dense = CellList::of(&input);
            assert!(dense.starts.is_some());
            assert_eq!(lists_of(&input, &dense), expected);
            let sparse = CellList::with_dense_limit(&input, 0);
            assert!(sparse.starts.is_none());
            assert_eq!(lists_of(&input, &sparse), expected);
            assert!(expected.pairs() > 5_000, "{} pairs", expected.pairs());
        }
    }
}
