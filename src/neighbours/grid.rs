//! `cpu-grid`: the paper's CPU solver, a uniform grid of cell size `h` with 27 cells per query,
//! built so that its speed does not depend on the order the ids come in.
//!
//! Cells are indexed in integers computed from the lattice coordinates (`x / q` is exact), so
//! a pair within `h` is never more than one cell apart, whatever the rounding. Particles are
//! counting-sorted into cells and their coordinates stored as packed arrays in cell order.
//! Queries then run cell by cell, not id by id: the candidates of a cell's 3×3×3 block are
//! gathered once into a small local array that every particle of the cell tests in one tight
//! loop, so the memory a query touches is the same whether ids are coherent or shuffled. Each
//! particle's list is sorted, counted, and finally written to its id's place in the CSR lists
//! by a prefix sum over the counts. A dense cell table is used when the grid's bounding box is
//! small enough; otherwise occupied cells are kept sorted and found by binary search, so a
//! sparse cloud spanning the whole lattice costs memory in proportion to its particles.

use rayon::prelude::*;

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

/// Occupied cells per parallel task of the query phase.
const CELLS_PER_TASK: usize = 256;

/// The particles in cell order: packed coordinates and ids.
#[derive(Debug, Default)]
struct SortedParticles {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    id: Vec<u32>,
}

/// One occupied cell: its key and its run of sorted particles.
#[derive(Debug, Clone, Copy)]
struct OccupiedCell {
    key: u64,
    begin: u32,
    end: u32,
}

/// The uniform-grid finder; keeps its buffers between calls.
#[derive(Debug, Default)]
pub struct UniformGrid {
    cell_of_particle: Vec<[u32; 3]>,
    cell_keys: Vec<u64>,
    sorted: SortedParticles,
    index: CellIndex,
    cells: Vec<OccupiedCell>,
}

/// The grid's geometry: cell coordinates of a position, and keys of cells.
struct Geometry {
    low: [u32; 3],
    /// Cells along each axis, with one empty layer on every side.
    dims: [u64; 3],
}

impl Geometry {
    /// The grid of `input`, and every particle's cell in `cells`.
    fn of(input: &SearchInput, cells: &mut Vec<[u32; 3]>) -> Self {
        // `x / q` is an exact integer, and so is `x * (1 / q)`: q is a power of two.
        let inverse_spacing = 1.0 / input.lattice.spacing;
        // Cell width in lattice steps: ceil(h / q) <= 2048, so |k_i - k_j| <= width for any
        // pair within h and their cells differ by at most one.
        let width = (input.support_radius * inverse_spacing).ceil().max(1.0) as u32;
        cells.clear();
        cells.par_extend(
            input
                .positions
                .par_iter()
                .map(|p| std::array::from_fn(|axis| (p[axis] * inverse_spacing) as u32 / width)),
        );
        let (low, high) = cells.par_iter().map(|&c| (c, c)).reduce(
            || ([u32::MAX; 3], [0; 3]),
            |a, b| {
                (
                    std::array::from_fn(|k| a.0[k].min(b.0[k])),
                    std::array::from_fn(|k| a.1[k].max(b.1[k])),
                )
            },
        );
        Self {
            low,
            // One empty layer of cells on every side, so queries need no bounds tests.
            dims: std::array::from_fn(|k| (high[k] - low[k]) as u64 + 3),
        }
    }

    #[inline(always)]
    fn key_of(&self, c: [u32; 3]) -> u64 {
        let local: [u64; 3] = std::array::from_fn(|k| (c[k] - self.low[k]) as u64 + 1);
        (local[2] * self.dims[1] + local[1]) * self.dims[0] + local[0]
    }

    fn total_cells(&self) -> u64 {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

impl UniformGrid {
    /// The number of ordered pairs `find` would return, counted without storing them: how a
    /// caller learns, in seconds, that the lists would not fit 32-bit offsets or memory.
    pub fn count_pairs(&mut self, input: &SearchInput) -> u64 {
        let n = input.positions.len();
        if n == 0 {
            return 0;
        }
        let geometry = Geometry::of(input, &mut self.cell_of_particle);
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
                for cell in cells {
                    let runs = block_runs(index, cell.key as i64, row, slab);
                    let longest = runs
                        .iter()
                        .map(|(begin, end)| end - begin)
                        .max()
                        .unwrap_or(0);
                    scratch.reserve(longest + Scan::OVERHANG);
                    for s in cell.begin as usize..cell.end as usize {
                        let query = Query {
                            position: [sorted.x[s], sorted.y[s], sorted.z[s]],
                            id: sorted.id[s],
                            radius_squared: input.radius_squared,
                        };
                        for &(begin, end) in &runs {
                            // SAFETY: `scratch` has room for the longest run and the overhang.
                            pairs += unsafe {
                                scan.run(sorted, begin..end, &query, scratch.as_mut_ptr())
                            } as u64;
                        }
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
        self.cell_keys.clear();
        self.cell_keys.par_extend(
            self.cell_of_particle
                .par_iter()
                .map(|&c| geometry.key_of(c)),
        );
        let total_cells = geometry.total_cells();
        let mut order = vec![0u32; n];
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
            for (id, &key) in self.cell_keys.iter().enumerate() {
                let slot = &mut cursor[key as usize];
                order[*slot as usize] = id as u32;
                *slot += 1;
            }
            self.index = CellIndex::Dense { start };
        } else {
            order
                .iter_mut()
                .enumerate()
                .for_each(|(slot, id)| *id = slot as u32);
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
            }
            start.push(n as u32);
            self.index = CellIndex::Sparse { keys, start };
        }
        let sorted = &mut self.sorted;
        sorted.x.clear();
        sorted.y.clear();
        sorted.z.clear();
        sorted
            .x
            .par_extend(order.par_iter().map(|&id| positions[id as usize][0]));
        sorted
            .y
            .par_extend(order.par_iter().map(|&id| positions[id as usize][1]));
        sorted
            .z
            .par_extend(order.par_iter().map(|&id| positions[id as usize][2]));
        // Vector loads may read a whole vector past the last particle: pad with far points.
        let far = f32::INFINITY;
        for axis in [&mut sorted.x, &mut sorted.y, &mut sorted.z] {
            axis.extend_from_slice(&[far; Scan::OVERHANG]);
        }
        let cell_keys = &self.cell_keys;
        self.cells.clear();
        let mut begin = 0usize;
        while begin < n {
            let key = cell_keys[order[begin] as usize];
            let mut end = begin + 1;
            while end < n && cell_keys[order[end] as usize] == key {
                end += 1;
            }
            self.cells.push(OccupiedCell {
                key,
                begin: begin as u32,
                end: end as u32,
            });
            begin = end;
        }
        order.extend_from_slice(&[u32::MAX; Scan::OVERHANG]);
        sorted.id = order;
    }
}

/// What one task of the query phase found, in cell order.
struct TaskLists {
    /// The first sorted slot of the task.
    first_slot: usize,
    /// Neighbours of each slot of the task, in order.
    counts: Vec<u32>,
    /// Every slot's neighbours, sorted ascending per slot.
    ids: Vec<u32>,
}

impl NeighbourFinder for UniformGrid {
    fn name(&self) -> &'static str {
        "cpu-grid"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        let n = input.positions.len();
        if n == 0 {
            return Ok(NeighbourLists::from_queries(0, |_, _| {}));
        }
        let geometry = Geometry::of(input, &mut self.cell_of_particle);
        self.sort_into_cells(input, &geometry);
        let sorted = &self.sorted;
        let index = &self.index;
        let row = geometry.dims[0] as i64;
        let slab = (geometry.dims[0] * geometry.dims[1]) as i64;
        let radius_squared = input.radius_squared;
        let scan = Scan::detect();
        let tasks: Vec<TaskLists> = self
            .cells
            .par_chunks(CELLS_PER_TASK)
            .map(|cells| {
                let first_slot = cells[0].begin as usize;
                let last_slot = cells[cells.len() - 1].end as usize;
                let mut lists = TaskLists {
                    first_slot,
                    counts: Vec::with_capacity(last_slot - first_slot),
                    ids: Vec::with_capacity((last_slot - first_slot) * 32),
                };
                for cell in cells {
                    let runs = block_runs(index, cell.key as i64, row, slab);
                    let candidates: usize = runs.iter().map(|(begin, end)| end - begin).sum();
                    for s in cell.begin as usize..cell.end as usize {
                        let query = Query {
                            position: [sorted.x[s], sorted.y[s], sorted.z[s]],
                            id: sorted.id[s],
                            radius_squared,
                        };
                        let before = lists.ids.len();
                        lists.ids.reserve(candidates + Scan::OVERHANG);
                        let mut found = 0;
                        for &(begin, end) in &runs {
                            // SAFETY: `ids` has room for every candidate of the block past
                            // `before`, plus the overhang a vector store may write.
                            found += unsafe {
                                scan.run(
                                    sorted,
                                    begin..end,
                                    &query,
                                    lists.ids.as_mut_ptr().add(before + found),
                                )
                            };
                        }
                        // SAFETY: the scan wrote `found` ids past `before`, within capacity.
                        unsafe { lists.ids.set_len(before + found) };
                        lists.ids[before..].sort_unstable();
                        lists.counts.push(found as u32);
                    }
                }
                lists
            })
            .collect();
        Ok(lists_by_id(&tasks, &sorted.id[..n]))
    }
}

/// The runs of sorted particles in the 27 cells around `key`: nine runs of three consecutive
/// cells along x, in ascending key order.
fn block_runs(index: &CellIndex, key: i64, row: i64, slab: i64) -> [(usize, usize); 9] {
    let mut runs = [(0, 0); 9];
    let mut r = 0;
    for dz in [-1i64, 0, 1] {
        for dy in [-1i64, 0, 1] {
            let centre = (key + dz * slab + dy * row) as u64;
            runs[r] = index.run(centre - 1, centre + 1);
            r += 1;
        }
    }
    runs
}

/// The lists of every task, found in cell order, as CSR lists by id: counts by id, a prefix
/// sum, then each slot's run copied to its id's place.
fn lists_by_id(tasks: &[TaskLists], id_of_slot: &[u32]) -> NeighbourLists {
    let n = id_of_slot.len();
    let mut counts_by_id = vec![0u32; n];
    for task in tasks {
        for (k, &count) in task.counts.iter().enumerate() {
            counts_by_id[id_of_slot[task.first_slot + k] as usize] = count;
        }
    }
    let total: u64 = counts_by_id.iter().map(|&c| c as u64).sum();
    assert!(
        total <= u32::MAX as u64,
        "{total} neighbour pairs do not fit 32-bit offsets"
    );
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    let mut running = 0u32;
    for &count in &counts_by_id {
        running += count;
        offsets.push(running);
    }
    let mut ids: Vec<u32> = Vec::with_capacity(total as usize);
    let destination = SharedSlice(ids.as_mut_ptr());
    tasks.par_iter().for_each(|task| {
        let destination = &destination;
        let mut read = 0usize;
        for (k, &count) in task.counts.iter().enumerate() {
            let id = id_of_slot[task.first_slot + k] as usize;
            let count = count as usize;
            let source = &task.ids[read..read + count];
            // SAFETY: every id appears in exactly one slot of one task, so the ranges
            // `offsets[id]..offsets[id] + count` written here are disjoint, and each lies
            // inside `ids`, whose length is the sum of all counts.
            unsafe {
                std::ptr::copy_nonoverlapping(
                    source.as_ptr(),
                    destination.0.add(offsets[id] as usize),
                    count,
                );
            }
            read += count;
        }
    });
    // SAFETY: every one of the `total` ids was written above, each range by its one task.
    unsafe { ids.set_len(total as usize) };
    NeighbourLists { offsets, ids }
}

/// A raw pointer that tasks write disjoint ranges through.
struct SharedSlice(*mut u32);

// SAFETY: the writers touch disjoint ranges (see `lists_by_id`).
unsafe impl Sync for SharedSlice {}

/// One query of the scan: the particle, its id and the predicate's bound.
struct Query {
    position: [f32; 3],
    id: u32,
    radius_squared: f32,
}

/// How a run of candidates is scanned: eight at a time with AVX2 where the processor has it,
/// one at a time otherwise. Both evaluate the same f32 operations in the same order, so both
/// decide exactly as [`super::are_neighbours`] does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scan {
    /// One candidate at a time.
    Scalar,
    /// Eight at a time (x86-64 with AVX2).
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Scan {
    /// How many ids past the found ones a scan may write (a whole vector store).
    const OVERHANG: usize = 8;

    /// The fastest scan this processor runs.
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Scan::Avx2;
        }
        Scan::Scalar
    }

    /// Writes the ids of the candidates in `slots` that are neighbours of `query` to `out`,
    /// in slot order, and returns how many.
    ///
    /// # Safety
    /// `out` must be valid for writes of `slots.len() + Scan::OVERHANG` ids.
    #[inline(always)]
    unsafe fn run(
        self,
        sorted: &SortedParticles,
        slots: std::ops::Range<usize>,
        query: &Query,
        out: *mut u32,
    ) -> usize {
        let (x, y, z, id) = (
            &sorted.x[slots.start..],
            &sorted.y[slots.start..],
            &sorted.z[slots.start..],
            &sorted.id[slots.start..],
        );
        let length = slots.len();
        match self {
            // SAFETY: the caller's guarantee on `out`.
            Scan::Scalar => unsafe {
                scan_scalar(
                    &x[..length],
                    &y[..length],
                    &z[..length],
                    &id[..length],
                    query,
                    out,
                )
            },
            // SAFETY: `detect` chose this only where AVX2 is present; the caller's guarantee
            // on `out`.
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 => unsafe { scan_avx2(x, y, z, id, length, query, out) },
        }
    }
}

/// The scalar scan: branch-free compaction, one candidate at a time.
///
/// # Safety
/// `out` must be valid for writes of `x.len()` ids; the slices have equal lengths.
#[inline(always)]
unsafe fn scan_scalar(
    x: &[f32],
    y: &[f32],
    z: &[f32],
    id: &[u32],
    query: &Query,
    out: *mut u32,
) -> usize {
    let [px, py, pz] = query.position;
    let n = x.len();
    let (y, z, id) = (&y[..n], &z[..n], &id[..n]);
    let mut found = 0;
    for k in 0..n {
        let dx = px - x[k];
        let dy = py - y[k];
        let dz = pz - z[k];
        let inside = dx * dx + dy * dy + dz * dz <= query.radius_squared;
        // SAFETY: found <= k < n, within the caller's guarantee.
        unsafe { out.add(found).write(id[k]) };
        found += (inside & (id[k] != query.id)) as usize;
    }
    found
}

/// For each 8-bit mask, the lanes whose bit is set, first: the permutation that packs the
/// selected ids of a vector to its front.
#[cfg(target_arch = "x86_64")]
const LEFT_PACK: [[u32; 8]; 256] = {
    let mut table = [[0u32; 8]; 256];
    let mut mask = 0;
    while mask < 256 {
        let mut lane = 0;
        let mut next = 0;
        while lane < 8 {
            if mask & (1 << lane) != 0 {
                table[mask][next] = lane as u32;
                next += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
};

/// Lane numbers, for the mask of a partial vector.
#[cfg(target_arch = "x86_64")]
const LANES: [i32; 8] = [0, 1, 2, 3, 4, 5, 6, 7];

/// The AVX2 scan: eight distances at once, their mask (lanes past the run masked off), and the
/// selected ids packed to the front of one vector store.
///
/// # Safety
/// AVX2 must be present; the slices hold at least `length` rounded up to a multiple of 8
/// values (the sorted arrays are padded); `out` must be valid for writes of
/// `length + Scan::OVERHANG` ids.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn scan_avx2(
    x: &[f32],
    y: &[f32],
    z: &[f32],
    id: &[u32],
    length: usize,
    query: &Query,
    out: *mut u32,
) -> usize {
    use std::arch::x86_64::*;
    let [px, py, pz] = query.position;
    let (vx, vy, vz) = (_mm256_set1_ps(px), _mm256_set1_ps(py), _mm256_set1_ps(pz));
    let bound = _mm256_set1_ps(query.radius_squared);
    let me = _mm256_set1_epi32(query.id as i32);
    // SAFETY: eight lane numbers.
    let lanes = unsafe { _mm256_loadu_si256(LANES.as_ptr() as *const __m256i) };
    let mut found = 0;
    let mut k = 0;
    while k < length {
        let chunk = length.min(k + 8);
        assert!(k + 8 <= x.len() && k + 8 <= y.len() && k + 8 <= z.len() && k + 8 <= id.len());
        // SAFETY: lanes k..k + 8 lie inside the (padded) slices, as just checked; `out` has
        // room for found + 8 since found <= k.
        unsafe {
            let dx = _mm256_sub_ps(vx, _mm256_loadu_ps(x.as_ptr().add(k)));
            let dy = _mm256_sub_ps(vy, _mm256_loadu_ps(y.as_ptr().add(k)));
            let dz = _mm256_sub_ps(vz, _mm256_loadu_ps(z.as_ptr().add(k)));
            let squared = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            let inside = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(squared, bound));
            let in_run = _mm256_cmpgt_epi32(_mm256_set1_epi32((chunk - k) as i32), lanes);
            let ids = _mm256_loadu_si256(id.as_ptr().add(k) as *const __m256i);
            let other = _mm256_andnot_si256(_mm256_cmpeq_epi32(ids, me), inside);
            let selected = _mm256_and_si256(other, in_run);
            let mask = _mm256_movemask_ps(_mm256_castsi256_ps(selected)) as usize;
            let pack = _mm256_loadu_si256(LEFT_PACK[mask].as_ptr() as *const __m256i);
            _mm256_storeu_si256(
                out.add(found) as *mut __m256i,
                _mm256_permutevar8x32_epi32(ids, pack),
            );
            found += mask.count_ones() as usize;
        }
        k += 8;
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Every scan this processor has decides exactly as the predicate, on runs of every
    /// length with ties at the bound and the query itself among the candidates.
    #[test]
    fn every_scan_agrees_with_the_predicate() {
        let mut random = SplitMix64::new(9);
        let q = 1.0 / 64.0;
        let mut scans = vec![Scan::Scalar];
        if Scan::detect() != Scan::Scalar {
            scans.push(Scan::detect());
        }
        for length in 0..40usize {
            let lattice = |r: &mut SplitMix64| ((r.next_f64() * 16.0).floor() * q) as f32;
            // Padded as the grid pads its arrays; the padding must never be selected.
            let pad = |mut values: Vec<f32>| {
                values.extend_from_slice(&[f32::INFINITY; Scan::OVERHANG]);
                values
            };
            let mut ids: Vec<u32> = (0..length as u32).map(|i| i * 3).collect();
            ids.extend_from_slice(&[u32::MAX; Scan::OVERHANG]);
            let sorted = SortedParticles {
                x: pad((0..length).map(|_| lattice(&mut random)).collect()),
                y: pad((0..length).map(|_| lattice(&mut random)).collect()),
                z: pad((0..length).map(|_| lattice(&mut random)).collect()),
                id: ids,
            };
            let query = Query {
                position: [0.125, 0.125, 0.125],
                id: 6,
                radius_squared: 0.0078125, // (5/64)² + ... ties on the lattice
            };
            let expected: Vec<u32> = (0..length)
                .filter(|&k| {
                    super::super::are_neighbours(
                        query.position,
                        [sorted.x[k], sorted.y[k], sorted.z[k]],
                        query.radius_squared,
                    ) && sorted.id[k] != query.id
                })
                .map(|k| sorted.id[k])
                .collect();
            for &scan in &scans {
                let mut out = vec![0u32; length + Scan::OVERHANG];
                // SAFETY: `out` has room for the run and the overhang.
                let found = unsafe { scan.run(&sorted, 0..length, &query, out.as_mut_ptr()) };
                assert_eq!(&out[..found], &expected[..], "{scan:?}, length {length}");
            }
        }
    }
}
