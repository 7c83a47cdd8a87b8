//! `cpu-grid`: the paper's CPU solver, a uniform grid of cell size `h` with 27 cells per query.
//!
//! Cells are indexed in integers computed from the lattice coordinates (`x / q` is exact), so
//! a pair within `h` is never more than one cell apart, whatever the rounding. Particles are
//! counting-sorted into cells, so each query reads nine contiguous runs (three cells along x
//! at a time) of packed positions. A dense cell table is used when the grid's bounding box is
//! small enough; otherwise occupied cells are kept sorted and found by binary search, so a
//! sparse cloud spanning the whole lattice costs memory in proportion to its particles.

use super::{NeighbourFinder, NeighbourLists, SearchInput, are_neighbours};
use crate::error::Error;
use rayon::prelude::*;

/// A particle as the grid stores it: position and id, packed in 16 bytes.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C)]
struct GridParticle {
    position: [f32; 3],
    id: u32,
}

/// How cell keys map to runs of sorted particles.
#[derive(Debug, Default)]
enum CellIndex {
    /// `start[key]..start[key + 1]` for every cell of the bounding box.
    #[default]
    Empty,
    /// A table over every cell of the (padded) bounding box.
    Dense { start: Vec<u32> },
    /// Occupied cells only: `keys` ascending, `start[c]..start[c + 1]` for `keys[c]`.
    Sparse { keys: Vec<u64>, start: Vec<u32> },
}

impl CellIndex {
    /// The run of sorted particles in cells `first..=last` (consecutive keys).
    #[inline(always)]
    fn run(&self, first: u64, last: u64) -> (usize, usize) {
        match self {
            CellIndex::Dense { start } => (
                start[first as usize] as usize,
                start[last as usize + 1] as usize,
            ),
            CellIndex::Sparse { keys, start } => {
                let low = keys.partition_point(|&k| k < first);
                let high = keys.partition_point(|&k| k <= last);
                (start[low] as usize, start[high] as usize)
            }
            CellIndex::Empty => (0, 0),
        }
    }
}

/// Bounding boxes with more cells than this many per particle use the sparse index.
const DENSE_CELLS_PER_PARTICLE: u64 = 8;

/// The uniform-grid finder; keeps its buffers between calls.
#[derive(Debug, Default)]
pub struct UniformGrid {
    sorted: Vec<GridParticle>,
    cell_keys: Vec<u64>,
    index: CellIndex,
}

impl NeighbourFinder for UniformGrid {
    fn name(&self) -> &'static str {
        "cpu-grid"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        let positions = input.positions;
        let n = positions.len();
        if n == 0 {
            return Ok(NeighbourLists::from_queries(0, |_, _| {}));
        }
        let spacing = input.lattice.spacing;
        // Cell width in lattice steps: ceil(h / q) <= 2048, so |k_i - k_j| <= width for any
        // pair within h and their cells differ by at most one.
        let width = (input.support_radius / spacing).ceil().max(1.0) as u32;
        let cell_of = |p: [f32; 3]| -> [u32; 3] {
            std::array::from_fn(|axis| (p[axis] / spacing) as u32 / width)
        };
        let (low, high) = positions
            .par_iter()
            .map(|&p| {
                let c = cell_of(p);
                (c, c)
            })
            .reduce(
                || ([u32::MAX; 3], [0; 3]),
                |a, b| {
                    (
                        std::array::from_fn(|k| a.0[k].min(b.0[k])),
                        std::array::from_fn(|k| a.1[k].max(b.1[k])),
                    )
                },
            );
        // One empty layer of cells on every side, so queries need no bounds tests.
        let dims: [u64; 3] = std::array::from_fn(|k| (high[k] - low[k]) as u64 + 3);
        let key_of = |c: [u32; 3]| -> u64 {
            let local: [u64; 3] = std::array::from_fn(|k| (c[k] - low[k]) as u64 + 1);
            (local[2] * dims[1] + local[1]) * dims[0] + local[0]
        };
        let total_cells = dims[0] * dims[1] * dims[2];
        self.cell_keys.clear();
        self.cell_keys
            .par_extend(positions.par_iter().map(|&p| key_of(cell_of(p))));
        self.sorted.clear();
        self.sorted.resize(n, GridParticle::default());

        if total_cells <= (n as u64 * DENSE_CELLS_PER_PARTICLE).max(1 << 16) {
            let mut start = match std::mem::take(&mut self.index) {
                CellIndex::Dense { start } => start,
                _ => Vec::new(),
            };
            start.clear();
            start.resize(total_cells as usize + 1, 0);
            for &key in &self.cell_keys {
                start[key as usize + 1] += 1;
            }
            for c in 0..total_cells as usize {
                start[c + 1] += start[c];
            }
            let mut cursor = start.clone();
            for (id, (&key, &position)) in self.cell_keys.iter().zip(positions).enumerate() {
                let slot = &mut cursor[key as usize];
                self.sorted[*slot as usize] = GridParticle {
                    position,
                    id: id as u32,
                };
                *slot += 1;
            }
            self.index = CellIndex::Dense { start };
        } else {
            let mut order: Vec<u32> = (0..n as u32).collect();
            let cell_keys = &self.cell_keys;
            order.par_sort_unstable_by_key(|&id| (cell_keys[id as usize], id));
            let mut keys = Vec::new();
            let mut start = Vec::new();
            for (slot, &id) in order.iter().enumerate() {
                let key = cell_keys[id as usize];
                if keys.last() != Some(&key) {
                    keys.push(key);
                    start.push(slot as u32);
                }
                self.sorted[slot] = GridParticle {
                    position: positions[id as usize],
                    id,
                };
            }
            start.push(n as u32);
            self.index = CellIndex::Sparse { keys, start };
        }

        let sorted = &self.sorted;
        let index = &self.index;
        let cell_keys = &self.cell_keys;
        let row = dims[0];
        let slab = dims[0] * dims[1];
        let radius_squared = input.radius_squared;
        Ok(NeighbourLists::from_queries(n, |i, out| {
            let p = positions[i];
            let key = cell_keys[i];
            for dz in [-1i64, 0, 1] {
                for dy in [-1i64, 0, 1] {
                    let centre = (key as i64 + dz * slab as i64 + dy * row as i64) as u64;
                    let (begin, end) = index.run(centre - 1, centre + 1);
                    for other in &sorted[begin..end] {
                        if are_neighbours(p, other.position, radius_squared)
                            && other.id as usize != i
                        {
                            out.push(other.id);
                        }
                    }
                }
            }
        }))
    }
}
