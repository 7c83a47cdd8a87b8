//! `cpu-grid`: the paper's CPU solver, a uniform grid of cell size `h` with 27 cells per query,
//! built so that its speed does not depend on the order the ids come in.
//!
//! Cells are indexed in integers computed from the lattice coordinates (`x / q` is exact), so
//! a pair within `h` is never more than one cell apart, whatever the rounding. Particles are
//! counting-sorted into cells and their coordinates stored as packed arrays in cell order.
//! Queries then run cell by cell, not id by id: the candidates of a cell's 3×3×3 block are
//! its nine rows along x, each one run of consecutive slots, which every particle of the cell
//! scans in one tight loop, so the memory a query touches is the same whether ids are coherent
//! or shuffled. Each
//! particle's list is sorted, counted, and finally written to its id's place in the CSR lists
//! by a prefix sum over the counts. A dense cell (12 particles or more, as in a settled pool)
//! instead orders its block's candidates by id once, so its particles find their lists sorted;
//! the block is merged from its slices across x, each made once for a row of dense cells, and
//! each slice from its sticks of cells along z, each made once for the rows near it. Of the
//! block, only the candidates within `h` of the box around the cell's particles are kept (about
//! three quarters in an evenly filled cell), in one vector pass after the merge.
//! A dense cell table is used when the grid's bounding box is
//! small enough; otherwise occupied cells are kept sorted, so a sparse cloud spanning the whole
//! lattice costs memory in proportion to its particles, and each task finds its cells' rows
//! there by galloping on from where the last cell's rows lay.
//! Searches with extensions (a second point set, per-particle radii, a periodic box) go to the
//! plain cell list of `super::cell_list` instead.

use rayon::prelude::*;

use super::phases::PhaseClock;
use super::scan::{
    CellQueries, NearBox, Query, Scan, SortedParticles, TaskPool, exclusive_sums, lists_by_id,
    merge_into, prefetch, resize_for_overwrite,
};
use super::{NeighbourFinder, NeighbourLists, SearchInput};
use crate::error::Error;

/// How cell keys map to runs of sorted particles.
#[derive(Debug, Default)]
enum CellIndex {
    /// No particles.
    #[default]
    Empty,
    /// `start[key]..start[key + 1]` for every cell of the (padded) bounding box.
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

/// Cells holding at least this many particles order their block's candidates by id once, so
/// that their particles' lists need no sort of their own (see `CellQueries::ordered`). Above
/// the 8 that a cell of a lattice at SPH spacing holds at most. On the splash (1 thread,
/// against 16): 12 took 0.975 of the time, 10 and 9 the same as 12 within noise.
const SHARED_ORDER_CELL: usize = 12;

/// Cells of a dense table per parallel task of the scan for occupied cells.
const CELLS_PER_OCCUPANCY_TASK: usize = 16_384;

/// Occupied cells per parallel task of the query phase.
const CELLS_PER_TASK: usize = 256;

/// One occupied cell: its key and its run of sorted particles.
#[derive(Debug, Clone, Copy, Default)]
struct OccupiedCell {
    key: u64,
    begin: u32,
    end: u32,
}

/// The uniform-grid finder; keeps its buffers between calls.
#[derive(Debug, Default)]
pub struct UniformGrid {
    /// Cells per support radius (1: cells of side h, 27 per block); 0 reads as 1.
    cells_per_radius: u32,
    cell_keys: Vec<u64>,
    sorted: SortedParticles,
    index: CellIndex,
    cells: Vec<OccupiedCell>,
    tasks: TaskPool,
    clock: PhaseClock,
}

/// The grid's geometry: cell coordinates of a position, and keys of cells.
struct Geometry {
    low: [u32; 3],
    /// Cells along each axis, with `reach` empty layers on every side.
    dims: [u64; 3],
    /// Cells per support radius: a pair within `h` is at most this many cells apart.
    reach: u32,
    /// Lattice steps per unit of length: `x / q` as `x * inverse_spacing`.
    inverse_spacing: f32,
    /// Cell width in lattice steps.
    width: u32,
}

/// The cell of lattice coordinate `steps` (an exact integer below 2^24, as every coordinate
/// of a [`crate::lattice::Lattice`] is) in cells of `width` steps: `steps / width` in integers,
/// computed as one f32 division, which vectorizes where the integer one does not. It is
/// exact: the quotient `x = steps / width` is below `2^24 / width`, so rounding moves it by less
/// than `1 / width`, and so never across the next integer. The quotient is clamped to the
/// lattice's range (a negative or NaN coordinate, outside it, lands in cell 0) and converted
/// as a plain truncation, which vectorizes where Rust's saturating `as` does not.
#[inline(always)]
fn cell_along(steps: f32, width: u32) -> u32 {
    // `max` takes 0 for NaN.
    let quotient = (steps / width as f32)
        .max(0.0)
        .min(crate::lattice::MAX_EXTENT_STEPS as f32);
    // SAFETY: `quotient` is finite and in 0..=2^24, so it fits an i32.
    unsafe { quotient.to_int_unchecked::<i32>() as u32 }
}

/// Coordinates per task of [`coordinate_bounds`]: a multiple of 3, so that a task's
/// coordinate `k` lies along axis `k % 3`.
const COORDINATES_PER_TASK: usize = 3 * 8192;

/// Lanes of [`coordinate_bounds`]' running bounds: a multiple of 3 (lane `k` holds axis
/// `k % 3`) and of the vector width, so the loop over them vectorizes.
const BOUND_LANES: usize = 24;

/// The lowest and highest coordinate along each axis of `positions` (not empty), in one pass
/// over the coordinates as a flat array, in parallel.
fn coordinate_bounds(positions: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    positions
        .as_flattened()
        .par_chunks(COORDINATES_PER_TASK)
        .map(|coordinates| {
            let mut low = [f32::INFINITY; BOUND_LANES];
            let mut high = [f32::NEG_INFINITY; BOUND_LANES];
            let mut lanes = coordinates.chunks_exact(BOUND_LANES);
            for lane in &mut lanes {
                for k in 0..BOUND_LANES {
                    low[k] = if lane[k] < low[k] { lane[k] } else { low[k] };
                    high[k] = if lane[k] > high[k] { lane[k] } else { high[k] };
                }
            }
            for (k, &value) in lanes.remainder().iter().enumerate() {
                low[k] = low[k].min(value);
                high[k] = high[k].max(value);
            }
            let mut bounds = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            for k in 0..BOUND_LANES {
                bounds.0[k % 3] = bounds.0[k % 3].min(low[k]);
                bounds.1[k % 3] = bounds.1[k % 3].max(high[k]);
            }
            bounds
        })
        .reduce(
            || ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
            |a, b| {
                (
                    std::array::from_fn(|k| a.0[k].min(b.0[k])),
                    std::array::from_fn(|k| a.1[k].max(b.1[k])),
                )
            },
        )
}

impl Geometry {
    /// The grid of `input` (not empty): its cells' bounds are those of its positions, since
    /// a position's cell along an axis grows with its coordinate.
    fn of(input: &SearchInput, reach: u32) -> Self {
        // `x / q` is an exact integer, and so is `x * (1 / q)`: q is a power of two.
        let inverse_spacing = 1.0 / input.lattice.spacing;
        // Cell width in lattice steps: ceil(h / (q reach)), so |k_i - k_j| <= h / q <=
        // reach * width for any pair within h and their cells differ by at most `reach`.
        let width = (input.support_radius * inverse_spacing / reach as f32)
            .ceil()
            .max(1.0) as u32;
        let (low, high) = coordinate_bounds(input.positions);
        let cell = |value: f32| cell_along(value * inverse_spacing, width);
        let low: [u32; 3] = low.map(cell);
        let high: [u32; 3] = high.map(cell);
        Self {
            low,
            // `reach` empty layers of cells on every side, so queries need no bounds tests.
            dims: std::array::from_fn(|k| (high[k] - low[k]) as u64 + 1 + 2 * reach as u64),
            reach,
            inverse_spacing,
            width,
        }
    }

    /// The key of the cell holding `position`.
    #[inline(always)]
    fn key_of_position(&self, position: &[f32; 3]) -> u64 {
        self.key_of(std::array::from_fn(|axis| {
            cell_along(position[axis] * self.inverse_spacing, self.width)
        }))
    }

    /// The key of every position's cell into `keys` (its storage reused), in parallel. Where
    /// every key fits 32 bits (always, for a dense cell table), they are computed in 32-bit
    /// integers, in a loop compiled for AVX2 where it is present: 8 positions a vector, where
    /// the 64-bit multiplies and the f32 to u32 conversions otherwise run one position at a
    /// time (4.6–4.9 → 1.7–2.1 ms at 1M points on one thread).
    fn keys_into(&self, positions: &[[f32; 3]], keys: &mut Vec<u64>) {
        const POSITIONS_PER_TASK: usize = 16_384;
        resize_for_overwrite(keys, positions.len());
        let narrow = self.total_cells() <= u32::MAX as u64;
        let scan = Scan::detect();
        keys.par_chunks_mut(POSITIONS_PER_TASK)
            .zip(positions.par_chunks(POSITIONS_PER_TASK))
            .for_each(|(keys, positions)| {
                if !narrow {
                    for (key, position) in keys.iter_mut().zip(positions) {
                        *key = self.key_of_position(position);
                    }
                    return;
                }
                match scan {
                    // SAFETY: the vector scans are offered only where AVX2 is present.
                    #[cfg(target_arch = "x86_64")]
                    Scan::Avx2 | Scan::Avx512 => unsafe { self.narrow_keys_avx2(positions, keys) },
                    _ => self.narrow_keys(positions, keys),
                }
            });
    }

    /// [`Self::keys_into`]'s loop compiled for AVX2.
    ///
    /// # Safety
    /// AVX2 must be present.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn narrow_keys_avx2(&self, positions: &[[f32; 3]], keys: &mut [u64]) {
        self.narrow_keys(positions, keys);
    }

    /// The keys of `positions`, each below 2^32, computed in 32-bit integers: the same keys as
    /// [`Self::key_of_position`].
    #[inline(always)]
    fn narrow_keys(&self, positions: &[[f32; 3]], keys: &mut [u64]) {
        let low: [u32; 3] = std::array::from_fn(|k| self.low[k].wrapping_sub(self.reach));
        let (row, slab) = (self.dims[0] as u32, (self.dims[0] * self.dims[1]) as u32);
        for (key, position) in keys.iter_mut().zip(positions) {
            let c: [u32; 3] = std::array::from_fn(|axis| {
                cell_along(position[axis] * self.inverse_spacing, self.width)
                    .wrapping_sub(low[axis])
            });
            *key = (c[2] * slab + c[1] * row + c[0]) as u64;
        }
    }

    #[inline(always)]
    fn key_of(&self, c: [u32; 3]) -> u64 {
        let local: [u64; 3] =
            std::array::from_fn(|k| (c[k] - self.low[k]) as u64 + self.reach as u64);
        (local[2] * self.dims[1] + local[1]) * self.dims[0] + local[0]
    }

    fn total_cells(&self) -> u64 {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

impl UniformGrid {
    /// A grid of cells of side `h / cells_per_radius` (1 to [`MAX_CELLS_PER_RADIUS`]), each
    /// query scanning the `(2 cells_per_radius + 1)³` cells around its own.
    pub fn with_cells_per_radius(cells_per_radius: u32) -> Self {
        Self {
            cells_per_radius: cells_per_radius.clamp(1, MAX_CELLS_PER_RADIUS),
            ..Self::default()
        }
    }

    fn reach(&self) -> u32 {
        self.cells_per_radius.clamp(1, MAX_CELLS_PER_RADIUS)
    }

    /// The number of ordered pairs `find` would return, counted without storing them: how a
    /// caller learns, in seconds, that the lists would not fit 32-bit offsets or memory.
    pub fn count_pairs(&mut self, input: &SearchInput) -> u64 {
        let n = input.positions.len();
        if n == 0 {
            return 0;
        }
        if !input.is_plain() {
            return super::cell_list::count_pairs(input);
        }
        let geometry = Geometry::of(input, self.reach());
        self.sort_into_cells(input, &geometry);
        let (sorted, index) = (&self.sorted, &self.index);
        let row = geometry.dims[0] as i64;
        let slab = (geometry.dims[0] * geometry.dims[1]) as i64;
        let scan = Scan::detect();
        self.cells
            .par_chunks(CELLS_PER_TASK)
            .map(|cells| {
                let mut scratch: Vec<u32> = Vec::new();
                let mut pairs = 0u64;
                let mut cursors = RowCursors::default();
                for cell in cells {
                    let runs = index.block_runs_in_order(
                        &mut cursors,
                        cell.key as i64,
                        row,
                        slab,
                        geometry.reach,
                    );
                    let candidates: usize = runs.iter().map(|(begin, end)| end - begin).sum();
                    scratch.reserve(candidates + Scan::OVERHANG);
                    for s in cell.begin as usize..cell.end as usize {
                        let query = Query {
                            position: [sorted.x[s], sorted.y[s], sorted.z[s]],
                            id: sorted.id[s],
                            radius_squared: input.radius_squared,
                        };
                        // SAFETY: `scratch` has room for every candidate and the overhang.
                        pairs += unsafe { scan.runs(sorted, &runs, &query, scratch.as_mut_ptr()) }
                            as u64;
                    }
                }
                pairs
            })
            .sum()
    }

    /// Sorts the particles into cells: `sorted` in cell order (ids ascending within a cell),
    /// the cell index, and the list of occupied cells.
    fn sort_into_cells(&mut self, input: &SearchInput, geometry: &Geometry) {
        let positions = input.positions;
        let n = positions.len();
        geometry.keys_into(positions, &mut self.cell_keys);
        let total_cells = geometry.total_cells();
        // The last call's ids by slot are this call's order buffer: no fresh allocation.
        let mut order = std::mem::take(&mut self.sorted.id);
        order.clear();
        if total_cells <= (n as u64 * DENSE_CELLS_PER_PARTICLE).max(1 << 16) {
            let mut start = match std::mem::take(&mut self.index) {
                CellIndex::Dense { start } => start,
                _ => Vec::new(),
            };
            counting_sort(
                &self.cell_keys,
                total_cells as usize,
                &mut start,
                &mut order,
            );
            self.index = CellIndex::Dense { start };
        } else {
            let cell_keys = &self.cell_keys;
            if total_cells <= u32::MAX as u64 {
                // Key and id in one integer: a sort of plain integers, with no load through the
                // id for every comparison.
                let mut packed: Vec<u64> = cell_keys
                    .par_iter()
                    .enumerate()
                    .map(|(id, &key)| key << 32 | id as u64)
                    .collect();
                packed.par_sort_unstable();
                order.par_extend(packed.par_iter().map(|&entry| entry as u32));
            } else {
                order.extend(0..n as u32);
                order.par_sort_unstable_by_key(|&id| (cell_keys[id as usize], id));
            }
            let mut keys = Vec::new();
            let mut start = Vec::new();
            for (slot, &id) in order.iter().enumerate() {
                let key = cell_keys[id as usize];
                if keys.last() != Some(&key) {
                    keys.push(key);
                    start.push(slot as u32);
                }
            }
            start.push(n as u32);
            self.index = CellIndex::Sparse { keys, start };
        }
        match &self.index {
            CellIndex::Dense { start } => occupied_cells(start, &mut self.cells),
            CellIndex::Sparse { keys, start } => {
                self.cells.clear();
                self.cells
                    .extend(
                        keys.iter()
                            .zip(start.windows(2))
                            .map(|(&key, run)| OccupiedCell {
                                key,
                                begin: run[0],
                                end: run[1],
                            }),
                    );
            }
            CellIndex::Empty => self.cells.clear(),
        }
        self.sorted.gather(positions, order);
    }
}

impl NeighbourFinder for UniformGrid {
    fn name(&self) -> &'static str {
        "cpu-grid"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        super::find_through_into(self, input)
    }

    fn find_into(&mut self, input: &SearchInput, lists: &mut NeighbourLists) -> Result<(), Error> {
        let n = input.positions.len();
        if n == 0 {
            self.clock.clear();
            lists.clear();
            return Ok(());
        }
        if !input.is_plain() {
            self.clock.clear();
            *lists = super::cell_list::find(input);
            return Ok(());
        }
        self.clock.start();
        let geometry = Geometry::of(input, self.reach());
        self.clock.end("bounds");
        self.sort_into_cells(input, &geometry);
        self.clock.end("sort");
        let sorted = &self.sorted;
        let index = &self.index;
        let row = geometry.dims[0] as i64;
        let slab = (geometry.dims[0] * geometry.dims[1]) as i64;
        let radius_squared = input.radius_squared;
        let scan = Scan::detect();
        let tasks = self.tasks.take(self.cells.len().div_ceil(CELLS_PER_TASK));
        self.cells
            .par_chunks(CELLS_PER_TASK)
            .zip(tasks.par_iter_mut())
            // Every task a job of its own that an idle thread can take. Rayon's adaptive split
            // otherwise stops at a few pieces per thread, and on an uneven cloud one piece
            // holds most of the work: on the splash, whose pool lies in the first quarter of
            // the cells, one of two threads did two thirds of the queries.
            .with_max_len(1)
            .for_each(|(cells, lists)| {
                lists.restart(cells[0].begin as usize);
                let mut by_id = SortedParticles::default();
                let mut block = SlicedBlock::default();
                let mut cursors = RowCursors::default();
                for cell in cells {
                    if (cell.end - cell.begin) as usize >= SHARED_ORDER_CELL {
                        // A dense cell: order its block's candidates by id once, and every
                        // particle of the cell finds its list already sorted.
                        let keys = block.by_id(index, sorted, &geometry, cell.key);
                        let queries = cell.begin as usize..cell.end as usize;
                        // Only candidates within reach of the cell's queries' box are kept.
                        let near = NearBox::of(sorted, queries.clone(), radius_squared);
                        let candidates = by_id.gather_merged(scan, sorted, keys, &near);
                        lists.push_cell(
                            scan,
                            &CellQueries {
                                queried: sorted,
                                searched: &by_id,
                                runs: &[(0, candidates)],
                                candidates,
                                ordered: true,
                                queries,
                                radius_squared,
                            },
                        );
                        continue;
                    }
                    let runs = index.block_runs_in_order(
                        &mut cursors,
                        cell.key as i64,
                        row,
                        slab,
                        geometry.reach,
                    );
                    let queries = cell.begin as usize..cell.end as usize;
                    lists.push_cell(
                        scan,
                        &CellQueries::in_runs(sorted, &runs, queries, radius_squared),
                    );
                }
            });
        self.clock.end("query");
        lists_by_id(tasks, &sorted.id[..n], lists);
        self.clock.end("lists by id");
        Ok(())
    }

    fn phases(&self) -> Vec<(&'static str, f64)> {
        self.clock.phases()
    }
}

/// The candidates of a dense cell's block in id order, as `id << 32 | slot` keys, built from
/// the block's slices across x: the `(2 reach + 1)²` cells at one x offset. The block of the
/// next cell along a row shares all its slices but one, so a row of dense cells makes each
/// slice once and merges, where sorting every block anew would sort each candidate
/// `2 reach + 1` times. The merge of a block's slices but its first is also the merge of the
/// next block's slices but its last, so along a row the slices are merged for every other
/// cell only. A slice is in turn merged from its sticks, the `2 reach + 1` cells along z at
/// each y offset (a cell's particles are already in id order), and a stick serves the slices
/// of `2 reach + 1` rows, so it is merged once for them all in place of a sort per slice.
#[derive(Debug, Default)]
struct SlicedBlock {
    /// The cell whose block `slices` hold.
    centre: Option<u64>,
    /// The block's slices from low x to high, each ascending and ended by `u64::MAX`.
    slices: std::collections::VecDeque<Vec<u64>>,
    /// The merge of some of the slices, ended by `u64::MAX`, and scratch for every merge.
    merged: Vec<u64>,
    spare: Vec<u64>,
    /// The cell whose block's slices but the first `merged` holds, if any.
    merged_after_first: Option<u64>,
    /// Sticks: the keys of the `2 reach + 1` cells along z around a cell, ascending and ended by
    /// `u64::MAX`, by that cell's key. A slice is the merge of its `2 reach + 1` sticks along y,
    /// and each stick serves the slices of `2 reach + 1` rows, so it is kept while the rows
    /// near it are built.
    sticks: std::collections::HashMap<u64, Vec<u64>, std::hash::BuildHasherDefault<KeyHasher>>,
    /// Storage of sticks no longer needed.
    free: Vec<Vec<u64>>,
    /// The keys of each cell of the stick being merged.
    cells: Vec<Vec<u64>>,
    /// The row of cells (`key / dims[0]`) the sticks were last kept for.
    sticks_row: Option<u64>,
}

impl SlicedBlock {
    /// The block of cell `key` as two ascending runs of keys, each ended by `u64::MAX`, whose
    /// merge is the block in id order (the caller's gather makes that final merge before it
    /// gathers, [`SortedParticles::gather_merged`]): the block's first slice and the merge of the
    /// others, or, one cell on from such a block, that same merge (now every slice but the
    /// last) and the last slice.
    fn by_id(
        &mut self,
        index: &CellIndex,
        sorted: &SortedParticles,
        geometry: &Geometry,
        key: u64,
    ) -> [&[u64]; 2] {
        let reach = geometry.reach as u64;
        let width = 2 * reach as usize + 1;
        let slid =
            self.centre.is_some_and(|centre| centre + 1 == key) && self.slices.len() == width;
        if slid {
            // One cell on along the row: the lowest slice leaves, a new highest one comes.
            let mut slice = self.slices.pop_front().expect("a full window");
            self.fill_slice(&mut slice, index, sorted, geometry, key + reach);
            self.slices.push_back(slice);
        } else {
            self.slices.resize_with(width, Vec::new);
            for offset in 0..width {
                let mut slice = std::mem::take(&mut self.slices[offset]);
                self.fill_slice(
                    &mut slice,
                    index,
                    sorted,
                    geometry,
                    key + offset as u64 - reach,
                );
                self.slices[offset] = slice;
            }
        }
        self.centre = Some(key);
        let slices = self.slices.make_contiguous();
        if slid && self.merged_after_first == Some(key - 1) {
            // The last block's slices but its first are this block's but its last.
            self.merged_after_first = None;
            let last = slices.last().expect("a slice at least");
            return [&self.merged, last];
        }
        let (first, others) = slices.split_first().expect("a slice at least");
        merge_slices(others, &mut self.merged, &mut self.spare);
        self.merged_after_first = Some(key);
        [first, &self.merged]
    }

    /// Fills `slice` with the keys of the cells at x of `centre` within reach along y and z,
    /// ascending, ended by `u64::MAX`: the merge of its sticks, each made once for the rows
    /// that need it.
    fn fill_slice(
        &mut self,
        slice: &mut Vec<u64>,
        index: &CellIndex,
        sorted: &SortedParticles,
        geometry: &Geometry,
        centre: u64,
    ) {
        let reach = geometry.reach as u64;
        let row = geometry.dims[0];
        let slab = geometry.dims[0] * geometry.dims[1];
        // Cells come in key order: rows more than `reach` below this one are done with.
        let this_row = centre / row;
        if self.sticks_row != Some(this_row) {
            let free = &mut self.free;
            self.sticks.retain(|&stick, keys| {
                let kept = stick / row + reach >= this_row;
                if !kept {
                    free.push(std::mem::take(keys));
                }
                kept
            });
            self.sticks_row = Some(this_row);
        }
        for dy in 0..=2 * reach {
            let stick = centre + dy * row - reach * row;
            if self.sticks.contains_key(&stick) {
                continue;
            }
            let mut keys = self.free.pop().unwrap_or_default();
            self.cells.resize_with(2 * reach as usize + 1, Vec::new);
            for (dz, cell_keys) in self.cells.iter_mut().enumerate() {
                let cell = stick + dz as u64 * slab - reach * slab;
                let (begin, end) = index.run(cell, cell);
                cell_keys.clear();
                // A cell's particles are in id order: its keys ascend.
                cell_keys
                    .extend((begin..end).map(|slot| (sorted.id[slot] as u64) << 32 | slot as u64));
                cell_keys.push(u64::MAX);
            }
            merge_slices(&self.cells, &mut keys, &mut self.spare);
            self.sticks.insert(stick, keys);
        }
        let mut sticks = [&NO_KEYS; MAX_WIDTH];
        for (dy, stick) in sticks.iter_mut().enumerate().take(2 * reach as usize + 1) {
            *stick = &self.sticks[&(centre + dy as u64 * row - reach * row)];
        }
        merge_slices(&sticks[..2 * reach as usize + 1], slice, &mut self.spare);
    }
}

/// Merges ascending `slices` (each ended by `u64::MAX`) into `merged`, ended by `u64::MAX`
/// too: one branch-free two-way merge per slice after the first, into `spare` and back.
fn merge_slices<Run: AsRef<[u64]>>(slices: &[Run], merged: &mut Vec<u64>, spare: &mut Vec<u64>) {
    match slices {
        [] => {
            merged.clear();
            merged.push(u64::MAX);
        }
        [only] => {
            merged.clear();
            merged.extend_from_slice(only.as_ref());
        }
        [first, second, rest @ ..] => {
            merge_two(first.as_ref(), second.as_ref(), merged);
            for slice in rest {
                merge_two(merged, slice.as_ref(), spare);
                std::mem::swap(merged, spare);
            }
        }
    }
}

/// The most cells across a block: `2 reach + 1`.
const MAX_WIDTH: usize = 2 * MAX_CELLS_PER_RADIUS as usize + 1;

/// No keys: what the unused entries of a slice's fixed array of sticks point at.
static NO_KEYS: Vec<u64> = Vec::new();

/// A hasher for cell keys, which are distinct integers: one multiplication (Fibonacci
/// hashing), where the standard hasher's resistance to chosen keys buys nothing.
#[derive(Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 = (self.0.rotate_left(8) ^ byte as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        }
    }
    fn write_u64(&mut self, key: u64) {
        self.0 = key.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

/// `out` = the ascending merge of ascending `a` and `b`, each ended by `u64::MAX` (and so is
/// `out`), through [`merge_into`].
fn merge_two(a: &[u64], b: &[u64], out: &mut Vec<u64>) {
    let total = a.len() + b.len() - 2;
    resize_for_overwrite(out, total + 1);
    merge_into(a, b, &mut out[..total]);
    out[total] = u64::MAX;
}

/// The occupied cells of a dense cell table (`start`, the runs of every cell and then `n`) into
/// `cells` (its storage reused), in key order, in pieces of the table in parallel: each
/// piece's occupied cells counted, then each piece written to its place. On two threads this
/// took 0.66–0.72 ms on the splash (about three cells a particle) and 0.26–0.29 on the 1M
/// lattice, where one loop over the table took 1.0 and 0.45, and a parallel iterator extending
/// the vector (filter, then map) 2.6 and 2.1.
fn occupied_cells(start: &[u32], cells: &mut Vec<OccupiedCell>) {
    let table = start.len() - 1;
    // The occupied cells of the table's keys `keys` into `out`, which has room for them all.
    let fill = |keys: std::ops::Range<usize>, out: &mut [OccupiedCell]| {
        let mut written = 0;
        let mut begin = start[keys.start];
        for key in keys {
            let end = start[key + 1];
            if end > begin {
                out[written] = OccupiedCell {
                    key: key as u64,
                    begin,
                    end,
                };
                written += 1;
            }
            begin = end;
        }
        assert_eq!(written, out.len(), "every occupied cell written");
    };
    let pieces = table.div_ceil(CELLS_PER_OCCUPANCY_TASK);
    let piece_keys = |piece: usize| {
        piece * CELLS_PER_OCCUPANCY_TASK..((piece + 1) * CELLS_PER_OCCUPANCY_TASK).min(table)
    };
    let counts: Vec<usize> = (0..pieces)
        .into_par_iter()
        .map(|piece| {
            let keys = piece_keys(piece);
            start[keys.start..=keys.end]
                .windows(2)
                .filter(|run| run[1] > run[0])
                .count()
        })
        .collect();
    resize_for_overwrite(cells, counts.iter().sum());
    let mut parts = Vec::with_capacity(pieces);
    let mut rest = &mut cells[..];
    for &count in &counts {
        let (part, after) = rest.split_at_mut(count);
        parts.push(part);
        rest = after;
    }
    parts
        .into_par_iter()
        .enumerate()
        .for_each(|(piece, part)| fill(piece_keys(piece), part));
}

/// Particles per range of cells in [`counting_sort`], at the least.
const PARTICLES_PER_SORT_RANGE: usize = 65_536;

/// A stable counting sort of the particles by cell key, in parallel: `order` the ids in key
/// order (ids ascending within a cell) and `start` each cell's first slot, for keys below
/// `total_cells`. Where one histogram of every cell per thread is small, this is
/// [`counting_sort_by_chunks`]. Otherwise the keys are split into ranges of cells holding about
/// equal numbers of particles (read from a sample). Each range is counted by one task that reads every key and
/// keeps its own; then, from the ranges' totals, each task writes its cells' starts and
/// scatters its ids straight into its own part of `order` and `start`.
pub(super) fn counting_sort(
    keys: &[u64],
    total_cells: usize,
    start: &mut Vec<u32>,
    order: &mut Vec<u32>,
) {
    let n = keys.len();
    let threads = rayon::current_num_threads();
    let chunks = (n / PARTICLES_PER_SORT_RANGE).clamp(1, threads);
    if chunks > 1 && chunks * total_cells <= HISTOGRAM_CELLS_PER_PARTICLE * n {
        return counting_sort_by_chunks(keys, total_cells, start, order, chunks);
    }
    let ranges = (n / PARTICLES_PER_SORT_RANGE).clamp(1, threads.min(8));
    let mut sample: Vec<u64> = keys.iter().step_by(64).copied().collect();
    sample.sort_unstable();
    let mut bounds: Vec<u64> = (0..=ranges)
        .map(|r| match r {
            0 => 0,
            r if r == ranges => total_cells as u64,
            r => sample[r * sample.len() / ranges],
        })
        .collect();
    bounds.dedup();
    // Each range's cells counted, as first slots within the range, and its particles.
    let counted: Vec<(Vec<u32>, u32)> = bounds
        .par_windows(2)
        .map(|range| {
            let (low, high) = (range[0], range[1]);
            let width = (high - low) as usize;
            // One entry past the range's cells: where keys outside it count, with no branch
            // on the key (on shuffled ids, about every other key would be a mispredicted one).
            let mut firsts = vec![0u32; width + 1];
            for &key in keys {
                firsts[counter_in(key, low, width)] += 1;
            }
            firsts.pop();
            let mut running = 0u32;
            for first in &mut firsts {
                (*first, running) = (running, running + *first);
            }
            (firsts, running)
        })
        .collect();
    size_sort_outputs(start, order, total_cells, n);
    // The ranges' disjoint parts of `start` and `order`.
    let mut parts = Vec::with_capacity(counted.len());
    let (mut starts_left, mut order_left) = (&mut start[..total_cells], &mut order[..]);
    let mut base = 0u32;
    for (range, (firsts, particles)) in bounds.windows(2).zip(counted) {
        let (starts, rest) = starts_left.split_at_mut(firsts.len());
        starts_left = rest;
        let (ids, rest) = order_left.split_at_mut(particles as usize);
        order_left = rest;
        parts.push((range[0], range[1], firsts, base, starts, ids));
        base += particles;
    }
    parts
        .into_par_iter()
        .for_each(|(low, high, mut cursor, base, starts, ids)| {
            for (start, &first) in starts.iter_mut().zip(&cursor) {
                *start = first + base;
            }
            let width = (high - low) as usize;
            // The keys outside the range move a cursor of their own and write to a sink, so
            // that the loop has no branch on the key.
            cursor.push(0);
            let mut sink = 0u32;
            let (ids_length, ids) = (ids.len(), ids.as_mut_ptr());
            for (id, &key) in keys.iter().enumerate() {
                if let Some(&ahead) = keys.get(id + SCATTER_PREFETCH_AHEAD) {
                    let slot = cursor[counter_in(ahead, low, width)] as usize;
                    prefetch(ids.wrapping_add(slot));
                }
                let counter = counter_in(key, low, width);
                let slot = cursor[counter] as usize;
                let inside = counter < width;
                assert!(slot < ids_length || !inside);
                let target =
                    std::hint::select_unpredictable(inside, ids.wrapping_add(slot), &raw mut sink);
                // SAFETY: `target` is either `ids[slot]`, inside the range's ids (asserted),
                // or the sink; each slot of the range is written once, by this task.
                unsafe { target.write(id as u32) };
                cursor[counter] = slot as u32 + 1;
            }
        });
}

/// The counter of `key` in a range of `width` cells from `low`: its cell's, or `width` for a
/// key outside the range, chosen with no branch.
#[inline(always)]
fn counter_in(key: u64, low: u64, width: usize) -> usize {
    let offset = key.wrapping_sub(low);
    std::hint::select_unpredictable(offset < width as u64, offset as usize, width)
}

/// Sizes a counting sort's outputs, keeping their storage: `start` to `total_cells + 1`
/// entries (the last one `n`, the others written by the sort) and `order` to `n`.
fn size_sort_outputs(start: &mut Vec<u32>, order: &mut Vec<u32>, total_cells: usize, n: usize) {
    resize_for_overwrite(start, total_cells + 1);
    resize_for_overwrite(order, n);
    start[total_cells] = n as u32;
}

/// [`counting_sort`] by chunks of particles, where one histogram of every cell per chunk is
/// small (at most this many entries per particle in all): each key is then read twice in all,
/// whatever the number of threads, where the ranges of cells read every key each. On the
/// splash (about three cells a particle) on two threads, 8 in place of 2 took the sort from the
/// ranges to the chunks: 3.69 in place of 4.37 ms (medians of 6 alternating runs).
const HISTOGRAM_CELLS_PER_PARTICLE: usize = 8;

/// [`counting_sort`] as the textbook parallel one: `chunks` consecutive chunks of particles
/// each count their keys into a histogram of every cell; the histograms become, cell by cell
/// and chunk by chunk in order, where each chunk's particles of a cell go (a prefix sum over
/// ranges of cells in parallel); each chunk then scatters its ids there. Chunks in order, and
/// particles in order within a chunk, keep it stable.
fn counting_sort_by_chunks(
    keys: &[u64],
    total_cells: usize,
    start: &mut Vec<u32>,
    order: &mut Vec<u32>,
    chunks: usize,
) {
    let n = keys.len();
    let chunk_length = n.div_ceil(chunks);
    let mut histograms: Vec<Vec<u32>> = keys
        .par_chunks(chunk_length)
        .map(|chunk| {
            let mut histogram = vec![0u32; total_cells];
            for &key in chunk {
                histogram[key as usize] += 1;
            }
            histogram
        })
        .collect();
    size_sort_outputs(start, order, total_cells, n);
    // The prefix sum, over ranges of cells in parallel: each range's total, then from its
    // base each cell's start and each chunk's first slot in the cell (in place of its count).
    let cells_per_range = total_cells.div_ceil(chunks).max(1);
    let mut ranges: Vec<Vec<&mut [u32]>> = Vec::new();
    for histogram in histograms.iter_mut() {
        for (range, piece) in histogram.chunks_mut(cells_per_range).enumerate() {
            if ranges.len() <= range {
                ranges.push(Vec::with_capacity(chunks));
            }
            ranges[range].push(piece);
        }
    }
    let totals: Vec<u32> = ranges
        .par_iter()
        .map(|pieces| pieces.iter().map(|piece| piece.iter().sum::<u32>()).sum())
        .collect();
    let bases = exclusive_sums(totals.into_iter());
    ranges
        .into_par_iter()
        .zip(start[..total_cells].par_chunks_mut(cells_per_range))
        .zip(bases)
        .for_each(|((mut pieces, starts), mut running)| {
            for (cell, start) in starts.iter_mut().enumerate() {
                *start = running;
                for piece in pieces.iter_mut() {
                    (piece[cell], running) = (running, running + piece[cell]);
                }
            }
        });
    let destination = SharedIds(order.as_mut_ptr());
    keys.par_chunks(chunk_length)
        .zip(histograms.par_iter_mut())
        .enumerate()
        .for_each(|(chunk, (keys, cursor))| {
            let destination = &destination;
            for (k, &key) in keys.iter().enumerate() {
                if let Some(&ahead) = keys.get(k + SCATTER_PREFETCH_AHEAD) {
                    // Where that particle will go, give or take the particles of its cell
                    // before it: a hint, read before its cell's cursor moves on.
                    prefetch(destination.0.wrapping_add(cursor[ahead as usize] as usize));
                }
                let slot = &mut cursor[key as usize];
                // SAFETY: the cursors of all chunks and cells run over disjoint ranges of
                // slots that together are `0..n`, each slot taken once, so every write is
                // inside `order` (length n) and no two tasks write the same slot.
                unsafe {
                    destination
                        .0
                        .add(*slot as usize)
                        .write((chunk * chunk_length + k) as u32)
                };
                *slot += 1;
            }
        });
}

/// How many particles ahead the scatters of [`counting_sort`] ask for the slot their particle
/// will be written to.
const SCATTER_PREFETCH_AHEAD: usize = 16;

/// A raw pointer to ids that tasks write disjoint slots through.
struct SharedIds(*mut u32);

// SAFETY: the writers touch disjoint slots (see `counting_sort_by_chunks`).
unsafe impl Sync for SharedIds {}

/// The most cells per support radius a grid takes.
pub const MAX_CELLS_PER_RADIUS: u32 = 3;

/// Where each row of a block begins and ends among a sparse index's occupied cells, kept from
/// one cell to the next by a task that walks its cells in ascending key order: every row's
/// first and last keys then only grow, so each bound moves forward from where it was, by a
/// galloping search, in place of two binary searches over every occupied cell for each row of
/// each cell. A fresh one (all bounds 0) serves any first cell.
#[derive(Debug, Clone, Copy)]
struct RowCursors {
    /// Per row of the block, in [`block_runs`]' order: the first occupied cell at or after
    /// the row's first key, and the first after its last key.
    bounds: [(usize, usize); 49],
}

impl Default for RowCursors {
    fn default() -> Self {
        Self {
            bounds: [(0, 0); 49],
        }
    }
}

/// Steps [`gallop`] takes one at a time before it doubles them.
const LINEAR_GALLOP_STEPS: usize = 4;

/// The first index at or after `from` whose key is not before `target` (`<` it, or `<=` it
/// where `inclusive`), in ascending `keys` whose keys before `from` are all before `target`:
/// steps of 1, 2, 4, … until one lands past it, then a binary search within the last step.
#[inline(always)]
fn gallop(keys: &[u64], from: usize, target: u64, inclusive: bool) -> usize {
    let before = |key: u64| key < target || (inclusive && key == target);
    // Most calls move a few cells at most: those steps one at a time.
    let mut from = from;
    for _ in 0..LINEAR_GALLOP_STEPS {
        if from >= keys.len() || !before(keys[from]) {
            return from;
        }
        from += 1;
    }
    if from >= keys.len() || !before(keys[from]) {
        return from;
    }
    // `keys[low]` is before the target; the answer lies in `low + 1..=high`.
    let (mut low, mut step) = (from, 1);
    let mut high = from + 1;
    while high < keys.len() && before(keys[high]) {
        low = high;
        step *= 2;
        high = low + step;
    }
    let high = high.min(keys.len());
    low + 1 + keys[low + 1..high].partition_point(|&key| before(key))
}

impl CellIndex {
    /// [`block_runs`] for cells given in ascending key order with the same `cursors`: with
    /// a sparse index, each run's bounds are found from the last cell's by [`gallop`].
    #[inline(always)]
    fn block_runs_in_order(
        &self,
        cursors: &mut RowCursors,
        key: i64,
        row: i64,
        slab: i64,
        reach: u32,
    ) -> BlockRuns {
        let CellIndex::Sparse { keys, start } = self else {
            return block_runs(self, key, row, slab, reach);
        };
        let reach = reach as i64;
        let mut runs = BlockRuns {
            runs: [(0, 0); 49],
            count: 0,
        };
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                let centre = (key + dz * slab + dy * row) as u64;
                let (low, high) = &mut cursors.bounds[runs.count];
                *low = gallop(keys, *low, centre - reach as u64, false);
                *high = gallop(keys, (*high).max(*low), centre + reach as u64, true);
                runs.runs[runs.count] = (start[*low] as usize, start[*high] as usize);
                runs.count += 1;
            }
        }
        runs
    }
}

/// The runs of sorted particles in the cells within `reach` of `key` on every axis: one run
/// of `2 reach + 1` consecutive cells along x per (y, z) row, in ascending key order.
fn block_runs(index: &CellIndex, key: i64, row: i64, slab: i64, reach: u32) -> BlockRuns {
    let reach = reach as i64;
    let mut runs = BlockRuns {
        runs: [(0, 0); 49],
        count: 0,
    };
    for dz in -reach..=reach {
        for dy in -reach..=reach {
            let centre = (key + dz * slab + dy * row) as u64;
            runs.runs[runs.count] = index.run(centre - reach as u64, centre + reach as u64);
            runs.count += 1;
        }
    }
    runs
}

/// The runs of one cell's block: at most 7 × 7.
struct BlockRuns {
    runs: [(usize, usize); 49],
    count: usize,
}

impl std::ops::Deref for BlockRuns {
    type Target = [(usize, usize)];
    fn deref(&self) -> &Self::Target {
        &self.runs[..self.count]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;
    use crate::neighbours::BruteForce;
    use crate::rng::SplitMix64;

    /// The parallel counting sort equals a stable sort by key, by chunks (2 to 8) and by ranges
    /// of cells (1 and 3), with hot cells (whose sample bounds repeat) and buffers reused from
    /// a larger call.
    #[test]
    fn the_counting_sort_is_a_stable_sort_by_cell() {
        let mut random = SplitMix64::new(9);
        let (mut start, mut order) = (Vec::new(), Vec::new());
        for (threads, particles, total_cells) in [
            (8, 600_000, 90_000),
            (3, 200_000, 5_000),
            (4, 200_000, 1_500_000),
            (1, 1000, 70_000),
            (8, 140_000, 1),
        ] {
            let keys: Vec<u64> = (0..particles)
                .map(|_| match random.next_u64() % 4 {
                    // A quarter of the particles in three hot cells.
                    0 => {
                        random.next_u64() % 3 * (total_cells as u64 / 3).max(1) % total_cells as u64
                    }
                    _ => random.next_u64() % total_cells as u64,
                })
                .collect();
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| counting_sort(&keys, total_cells, &mut start, &mut order));
            let mut expected: Vec<u32> = (0..particles as u32).collect();
            expected.sort_by_key(|&id| keys[id as usize]);
            assert_eq!(order, expected, "{threads} threads, {particles} particles");
            let mut below = vec![0u32; total_cells + 1];
            for &key in &keys {
                below[key as usize + 1] += 1;
            }
            for cell in 0..total_cells {
                below[cell + 1] += below[cell];
            }
            assert_eq!(start, below, "{threads} threads, {particles} particles");
        }
    }

    /// Every block that the sliding slices give, walking the occupied cells in key order (so
    /// that rows of neighbouring cells slide and gaps rebuild), holds exactly the block's
    /// candidates in id order, at every reach.
    #[test]
    fn sliced_blocks_are_the_blocks_sorted_by_id() {
        let h = 0.05f32;
        let mut random = SplitMix64::new(5);
        let mut points: Vec<[f64; 3]> = (0..3000)
            .map(|_| std::array::from_fn(|_| random.next_f64() * 0.3))
            .collect();
        for i in (1..points.len()).rev() {
            points.swap(i, (random.next_u64() % (i as u64 + 1)) as usize);
        }
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let input = SearchInput::new(&positions, lattice, h);
        for reach in 1..=MAX_CELLS_PER_RADIUS {
            let mut grid = UniformGrid::with_cells_per_radius(reach);
            let geometry = Geometry::of(&input, grid.reach());
            grid.sort_into_cells(&input, &geometry);
            let row = geometry.dims[0] as i64;
            let slab = (geometry.dims[0] * geometry.dims[1]) as i64;
            let mut block = SlicedBlock::default();
            let mut slid = 0;
            for (k, cell) in grid.cells.iter().enumerate() {
                slid += usize::from(k > 0 && grid.cells[k - 1].key + 1 == cell.key);
                let runs = block_runs(&grid.index, cell.key as i64, row, slab, reach);
                let mut expected: Vec<u64> = runs
                    .iter()
                    .flat_map(|&(begin, end)| begin..end)
                    .map(|slot| (grid.sorted.id[slot] as u64) << 32 | slot as u64)
                    .collect();
                expected.sort_unstable();
                let [merged, last] = block.by_id(&grid.index, &grid.sorted, &geometry, cell.key);
                let mut found = Vec::new();
                merge_two(merged, last, &mut found);
                found.pop();
                assert_eq!(found, expected, "reach {reach}, cell {}", cell.key);
            }
            // Both paths are taken: slides along rows, and rebuilds after gaps.
            let rebuilt = grid.cells.len() - slid;
            assert!(
                slid >= 100 && rebuilt >= 10,
                "reach {reach}: {slid} slides, {rebuilt} rebuilds"
            );
        }
    }

    /// A dense pool under a sparse spray, with shuffled ids: the pool's cells take the shared
    /// order by id, the spray's the per-list sort, and both give the oracle's lists.
    /// The 32-bit keys (scalar and AVX2) equal the 64-bit ones, at both cell sizes, on
    /// points that reach the lattice's far corner and its origin, and `cell_along` is the
    /// quotient in integers on every lattice coordinate it meets.
    #[test]
    fn narrow_keys_are_the_cells_keys() {
        let h = 0.05f32;
        let mut random = SplitMix64::new(5);
        let mut points: Vec<[f64; 3]> = (0..3000)
            .map(|_| std::array::from_fn(|axis| random.next_f64() * [1.0, 7.0, 3.0][axis]))
            .collect();
        points.push([0.0; 3]);
        points.push([1.0, 7.0, 3.0]);
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let input = SearchInput::new(&positions, lattice, h);
        for reach in [1, 2] {
            let geometry = Geometry::of(&input, reach);
            for p in &positions {
                for coordinate in p {
                    let steps = coordinate * geometry.inverse_spacing;
                    assert_eq!(
                        cell_along(steps, geometry.width),
                        steps as u32 / geometry.width
                    );
                }
            }
            let wide: Vec<u64> = positions
                .iter()
                .map(|p| geometry.key_of_position(p))
                .collect();
            let mut keys = vec![u64::MAX; 7];
            geometry.keys_into(&positions, &mut keys);
            assert_eq!(keys, wide);
            let mut scalar = vec![0u64; positions.len()];
            geometry.narrow_keys(&positions, &mut scalar);
            assert_eq!(scalar, wide);
        }
        assert_eq!(cell_along(-3.0, 2), 0);
        assert_eq!(cell_along(f32::NAN, 2), 0);
    }

    #[test]
    fn gallop_finds_the_partition_point_from_any_start_before_it() {
        let mut random = SplitMix64::new(33);
        for length in [0usize, 1, 2, 3, 7, 64, 1000] {
            let mut keys: Vec<u64> = (0..length).map(|_| random.next_u64() % 3000).collect();
            keys.sort_unstable();
            keys.dedup();
            for _ in 0..200 {
                let target = random.next_u64() % 3100;
                for inclusive in [false, true] {
                    let answer =
                        keys.partition_point(|&k| k < target || (inclusive && k == target));
                    let from = (random.next_u64() as usize) % (answer + 1);
                    assert_eq!(
                        gallop(&keys, from, target, inclusive),
                        answer,
                        "{length} keys, target {target}, inclusive {inclusive}, from {from}"
                    );
                }
            }
        }
    }

    #[test]
    fn row_cursors_give_every_cells_block_runs_in_a_sparse_index() {
        let h = 0.01f32;
        let mut random = SplitMix64::new(34);
        // Clumps of a few points far apart: a bounding box of far more cells than particles.
        let mut points: Vec<[f64; 3]> = Vec::new();
        for _ in 0..300 {
            let centre: [f64; 3] = std::array::from_fn(|_| random.next_f64());
            for _ in 0..1 + random.next_u64() % 6 {
                points.push(std::array::from_fn(|k| {
                    centre[k] + random.next_f64() * 0.02
                }));
            }
        }
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let input = SearchInput::new(&positions, lattice, h);
        for reach in 1..=MAX_CELLS_PER_RADIUS {
            let mut grid = UniformGrid::with_cells_per_radius(reach);
            let geometry = Geometry::of(&input, grid.reach());
            grid.sort_into_cells(&input, &geometry);
            assert!(
                matches!(grid.index, CellIndex::Sparse { .. }),
                "a sparse index"
            );
            let row = geometry.dims[0] as i64;
            let slab = (geometry.dims[0] * geometry.dims[1]) as i64;
            let mut cursors = RowCursors::default();
            let mut occupied_runs = 0;
            for (k, cell) in grid.cells.iter().enumerate() {
                if k % 97 == 0 {
                    // A task's first cell: fresh cursors.
                    cursors = RowCursors::default();
                }
                let key = cell.key as i64;
                let expected = block_runs(&grid.index, key, row, slab, reach);
                let found = grid
                    .index
                    .block_runs_in_order(&mut cursors, key, row, slab, reach);
                assert_eq!(*found, *expected, "reach {reach}, cell {k}");
                occupied_runs += expected.iter().filter(|(b, e)| e > b).count();
            }
            // Each cell's own row at least, and rows of its clump's other cells.
            assert!(
                occupied_runs > grid.cells.len(),
                "{occupied_runs} occupied runs"
            );
        }
    }

    #[test]
    fn dense_and_sparse_cells_give_the_oracles_lists() {
        let h = 0.05f32;
        let mut random = SplitMix64::new(21);
        let mut points: Vec<[f64; 3]> = (0..4000)
            .map(|_| std::array::from_fn(|_| 0.2 + random.next_f64() * 0.15))
            .collect();
        points.extend((0..1500).map(|_| std::array::from_fn(|_| random.next_f64())));
        // Shuffle, so that ids follow no spatial order.
        for i in (1..points.len()).rev() {
            points.swap(i, (random.next_u64() % (i as u64 + 1)) as usize);
        }
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let input = SearchInput::new(&positions, lattice, h);
        let expected = BruteForce.find(&input).unwrap();
        let mut grid = UniformGrid::default();
        assert_eq!(grid.find(&input).unwrap(), expected);
        let sizes = grid.cells.iter().map(|c| (c.end - c.begin) as usize);
        let dense = sizes.clone().filter(|&s| s >= SHARED_ORDER_CELL).count();
        let sparse = sizes.filter(|&s| s < SHARED_ORDER_CELL).count();
        assert!(
            dense >= 10 && sparse >= 100,
            "{dense} dense, {sparse} sparse cells"
        );
    }
}
