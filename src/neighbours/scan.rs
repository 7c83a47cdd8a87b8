//! The candidate scan that the CPU grid and octree share: particles packed in the finder's
//! order ([`SortedParticles`]), runs of consecutive slots tested against one query sixteen at
//! a time with AVX-512 or eight at a time with AVX2 where the processor has them (the same f32
//! operations in the same order as [`super::are_neighbours`], so every finder decides alike;
//! with AVX2, the particles of a grid cell two queries at a time), each list sorted with no
//! branch on its ids (up to 32 by a sorting network in registers, up to 128 by rank:
//! [`Scan::sort_distinct`]), and the assembly of lists found in slot order into CSR lists by
//! id ([`lists_by_id`]).

use rayon::prelude::*;

use super::NeighbourLists;

/// The particles in a finder's order (cells, or a curve): packed coordinates and ids, each
/// array padded by [`Scan::OVERHANG`] far points so that vector loads may run past the end.
#[derive(Debug, Default)]
pub(super) struct SortedParticles {
    pub(super) x: Vec<f32>,
    pub(super) y: Vec<f32>,
    pub(super) z: Vec<f32>,
    pub(super) id: Vec<u32>,
    /// Scratch of [`SortedParticles::gather_merged`]: the merged keys.
    keys: Vec<u64>,
}

impl SortedParticles {
    /// Fills the arrays with the particles of `source` named by the merge of `a` and `b`:
    /// ascending keys `id << 32 | slot`, distinct, each run ended by `u64::MAX`. The keys are
    /// merged first ([`merge_into`], into scratch), then the particles gathered in their order,
    /// each step independent of the last. Then only
    /// those that may lie within the support radius of a point of `near` are kept, in order
    /// ([`SortedParticles::keep_near`]). Padded; returns how many were kept.
    pub(super) fn gather_merged(
        &mut self,
        scan: Scan,
        source: &SortedParticles,
        [a, b]: [&[u64]; 2],
        near: &NearBox,
    ) -> usize {
        assert!(a.last() == Some(&u64::MAX) && b.last() == Some(&u64::MAX));
        let count = a.len() + b.len() - 2;
        for values in [&mut self.x, &mut self.y, &mut self.z] {
            resize_for_overwrite(values, count + Scan::OVERHANG);
        }
        resize_for_overwrite(&mut self.id, count + Scan::OVERHANG);
        resize_for_overwrite(&mut self.keys, count);
        let (x, y, z, id) = (
            &mut self.x[..count],
            &mut self.y[..count],
            &mut self.z[..count],
            &mut self.id[..count],
        );
        merge_into(a, b, &mut self.keys[..count]);
        for (k, &key) in self.keys[..count].iter().enumerate() {
            let slot = key as u32 as usize;
            (x[k], y[k], z[k]) = (source.x[slot], source.y[slot], source.z[slot]);
            id[k] = (key >> 32) as u32;
        }
        let kept = self.keep_near(scan, count, near);
        // The padding after the kept particles, in place: the arrays keep their length, so
        // the next gather has no entry to zero.
        for values in [&mut self.x, &mut self.y, &mut self.z] {
            values[kept..kept + Scan::OVERHANG].fill(f32::INFINITY);
        }
        self.id[kept..kept + Scan::OVERHANG].fill(u32::MAX);
        kept
    }

    /// Moves the particles among the first `count` that `near` may reach to the front, in
    /// order, and returns how many; the arrays must hold `count` + [`Scan::OVERHANG`].
    fn keep_near(&mut self, scan: Scan, count: usize, near: &NearBox) -> usize {
        assert!(self.padded_len() >= count + Scan::OVERHANG);
        match scan {
            // SAFETY: `available` offers these only where AVX2 and POPCNT are present; the
            // arrays have room for a vector past `count` (asserted).
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 | Scan::Avx512 => unsafe { self.keep_near_avx2(count, near) },
            _ => {
                let mut kept = 0;
                for k in 0..count {
                    let position = [self.x[k], self.y[k], self.z[k]];
                    (self.x[kept], self.y[kept], self.z[kept]) =
                        (position[0], position[1], position[2]);
                    self.id[kept] = self.id[k];
                    kept += near.may_reach(position) as usize;
                }
                kept
            }
        }
    }

    /// [`SortedParticles::keep_near`] eight particles at a time: each vector's kept lanes
    /// packed to the front of one store, which never reaches past the lanes already read.
    ///
    /// # Safety
    /// AVX2 and POPCNT must be present; the arrays must hold `count` + 8.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn keep_near_avx2(&mut self, count: usize, near: &NearBox) -> usize {
        use std::arch::x86_64::*;
        let mut kept = 0;
        // SAFETY: lanes k..k + 8 lie inside the arrays (the caller's guarantee), and a store
        // at `kept <= k` writes only lanes below k + 8.
        unsafe {
            let zero = _mm256_setzero_ps();
            let limit = _mm256_set1_ps(near.limit);
            let low = near.low.map(|value| _mm256_set1_ps(value));
            let high = near.high.map(|value| _mm256_set1_ps(value));
            let arrays = [
                self.x.as_mut_ptr(),
                self.y.as_mut_ptr(),
                self.z.as_mut_ptr(),
                self.id.as_mut_ptr() as *mut f32,
            ];
            let mut k = 0;
            while k < count {
                let lanes = arrays.map(|values| _mm256_loadu_ps(values.add(k)));
                let mut distance = zero;
                for axis in 0..3 {
                    let below = _mm256_sub_ps(low[axis], lanes[axis]);
                    let above = _mm256_sub_ps(lanes[axis], high[axis]);
                    let gap = _mm256_max_ps(_mm256_max_ps(below, above), zero);
                    distance = _mm256_add_ps(distance, _mm256_mul_ps(gap, gap));
                }
                let within = _mm256_cmp_ps::<_CMP_LE_OQ>(distance, limit);
                let in_count = (1usize << (count - k).min(8)) - 1;
                let mask = _mm256_movemask_ps(within) as usize & in_count;
                let pack = _mm256_loadu_si256(LEFT_PACK[mask].as_ptr() as *const __m256i);
                for (values, lane) in arrays.into_iter().zip(lanes) {
                    let packed = _mm256_permutevar8x32_ps(lane, pack);
                    _mm256_storeu_ps(values.add(kept), packed);
                }
                kept += mask.count_ones() as usize;
                k += 8;
            }
        }
        kept
    }

    /// The length of the shortest array, padding included: how far a vector load may read.
    #[inline(always)]
    fn padded_len(&self) -> usize {
        self.x
            .len()
            .min(self.y.len())
            .min(self.z.len())
            .min(self.id.len())
    }

    /// Fills the arrays with `positions` in `order` (ids by slot), padded: one parallel pass
    /// that reads each position once.
    pub(super) fn gather(&mut self, positions: &[[f32; 3]], mut order: Vec<u32>) {
        const CHUNK: usize = 4096;
        let n = order.len();
        for values in [&mut self.x, &mut self.y, &mut self.z] {
            // The first n are all written below; the padding is written afresh.
            resize_for_overwrite(values, n);
            values.extend_from_slice(&[f32::INFINITY; Scan::OVERHANG]);
        }
        self.x[..n]
            .par_chunks_mut(CHUNK)
            .zip(self.y[..n].par_chunks_mut(CHUNK))
            .zip(self.z[..n].par_chunks_mut(CHUNK))
            .zip(order.par_chunks(CHUNK))
            .for_each(|(((x, y), z), ids)| {
                for (k, &id) in ids.iter().enumerate() {
                    if let Some(&ahead) = ids.get(k + GATHER_PREFETCH_AHEAD) {
                        prefetch(positions.as_ptr().wrapping_add(ahead as usize));
                    }
                    let [px, py, pz] = positions[id as usize];
                    (x[k], y[k], z[k]) = (px, py, pz);
                }
            });
        order.extend_from_slice(&[u32::MAX; Scan::OVERHANG]);
        self.id = order;
    }
}

/// Sets `values` to `length` entries for a caller that writes every one of them: the storage
/// and the entries already there are kept (a call on as many particles as the last writes
/// its arrays once, with no clearing pass), and only new entries are zeroed.
pub(super) fn resize_for_overwrite<T: Copy + Default>(values: &mut Vec<T>, length: usize) {
    values.truncate(length);
    values.resize(length, T::default());
}

/// The bounding box of a set of queries, and the squared support radius: a candidate whose
/// squared distance to the box, computed in f32, exceeds it is the neighbour of none of them.
///
/// No rounding can make it drop a neighbour. For a query `q` in the box and a candidate `c`
/// below it along an axis, `0 <= low - c <= q - c` exactly, and rounding is monotone, so the
/// rounded gap is at most the rounded difference [`super::are_neighbours`] computes; the same
/// holds above the box, and inside it the gap is 0. The squares and the two sums, rounded in
/// the predicate's order, keep that order: the box's squared distance is at most the
/// predicate's, and so within the radius wherever the predicate is.
#[derive(Debug, Clone, Copy)]
pub(super) struct NearBox {
    low: [f32; 3],
    high: [f32; 3],
    limit: f32,
}

impl NearBox {
    /// A box that every candidate may reach: nothing is dropped.
    #[cfg(test)]
    pub(super) fn everything() -> Self {
        NearBox {
            low: [f32::NEG_INFINITY; 3],
            high: [f32::INFINITY; 3],
            limit: f32::INFINITY,
        }
    }

    /// The box of `queries`, slots of `sorted` (not empty), for radius² `radius_squared`.
    pub(super) fn of(
        sorted: &SortedParticles,
        queries: std::ops::Range<usize>,
        radius_squared: f32,
    ) -> Self {
        let mut low = [f32::INFINITY; 3];
        let mut high = [f32::NEG_INFINITY; 3];
        for s in queries {
            for (axis, values) in [&sorted.x, &sorted.y, &sorted.z].into_iter().enumerate() {
                low[axis] = low[axis].min(values[s]);
                high[axis] = high[axis].max(values[s]);
            }
        }
        NearBox {
            low,
            high,
            limit: radius_squared,
        }
    }

    /// Whether `position` may be the neighbour of a point in the box: its squared distance
    /// to the box is at most the radius² (NaN never is, as no finder's predicate holds for
    /// it).
    #[inline(always)]
    pub(super) fn may_reach(&self, position: [f32; 3]) -> bool {
        let gap = |axis: usize| {
            let below = self.low[axis] - position[axis];
            let above = position[axis] - self.high[axis];
            below.max(above).max(0.0)
        };
        let (gx, gy, gz) = (gap(0), gap(1), gap(2));
        gx * gx + gy * gy + gz * gz <= self.limit
    }
}

/// What one task of the query phase found, for a run of consecutive sorted slots.
#[derive(Debug)]
pub(super) struct TaskLists {
    /// The first sorted slot of the task.
    pub(super) first_slot: usize,
    /// Neighbours of each slot of the task, in order.
    pub(super) counts: Vec<u32>,
    /// Every slot's neighbours, sorted ascending per slot.
    pub(super) ids: Vec<u32>,
    /// Where the second query of a pair scanned together puts its neighbours first.
    pub(super) second: Vec<u32>,
}

impl TaskLists {
    /// Empties the task for a run of slots from `first_slot`, keeping its storage.
    pub(super) fn restart(&mut self, first_slot: usize) {
        self.first_slot = first_slot;
        self.counts.clear();
        self.ids.clear();
    }

    /// Appends the next slot's list: the neighbours of `query` among the candidates in
    /// `runs` (`candidates` slots in all), found by `scan`, sorted ascending.
    #[cfg(test)]
    pub(super) fn push_scanned(
        &mut self,
        scan: Scan,
        sorted: &SortedParticles,
        runs: &[(usize, usize)],
        candidates: usize,
        query: &Query,
    ) {
        let before = self.scan_into_ids(scan, sorted, runs, candidates, query);
        scan.sort_distinct(&mut self.ids[before..]);
    }

    /// The next slot's list, as [`TaskLists::push_scanned`] finds it, from `cell`'s
    /// candidates; not sorted again where the scan found it in order.
    #[inline(always)]
    fn push_scanned_of(&mut self, scan: Scan, cell: &CellQueries, query: &Query) {
        let before = self.scan_into_ids(scan, cell.searched, cell.runs, cell.candidates, query);
        if cell.ordered {
            debug_assert!(self.ids[before..].is_sorted());
        } else {
            scan.sort_distinct(&mut self.ids[before..]);
        }
    }

    /// Appends the lists of `cell`'s particles, which share their candidates: the neighbours
    /// of each, sorted ascending. With AVX2 or AVX-512 the whole loop is compiled for them, so
    /// that the scan and the sort of each list are inlined into it rather than called once a
    /// query; with AVX2, two queries are scanned at a time.
    pub(super) fn push_cell(&mut self, scan: Scan, cell: &CellQueries) {
        match scan {
            // SAFETY: `available` offers either only where AVX2 and POPCNT (and for AVX-512,
            // AVX-512F) are present.
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 => unsafe { self.push_cell_avx2(cell) },
            #[cfg(target_arch = "x86_64")]
            Scan::Avx512 => unsafe { self.push_cell_avx512(cell) },
            _ => self.push_cell_with(scan, cell, cell.queries.clone()),
        }
    }

    /// [`TaskLists::push_cell`] compiled for AVX2, two queries at a time.
    ///
    /// # Safety
    /// AVX2 and POPCNT must be present.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn push_cell_avx2(&mut self, cell: &CellQueries) {
        let (queries, candidates) = (cell.queries.clone(), cell.candidates);
        let mut s = queries.start;
        while s + 2 <= queries.end {
            let (first, second) = (cell.query(s), cell.query(s + 1));
            let before = self.ids.len();
            self.ids.reserve(2 * candidates + Scan::OVERHANG);
            self.second.clear();
            self.second.reserve(candidates + Scan::OVERHANG);
            // SAFETY: both outputs have room for every candidate and the overhang; AVX2 and
            // POPCNT are present (this function's own requirement).
            let [found_first, found_second] = unsafe {
                scan_runs_of_avx2::<2>(
                    cell.searched,
                    cell.runs,
                    [&first, &second],
                    [self.ids.as_mut_ptr().add(before), self.second.as_mut_ptr()],
                )
            };
            // SAFETY: the scan wrote that many ids to each.
            unsafe {
                self.ids.set_len(before + found_first);
                self.second.set_len(found_second);
            }
            if !cell.ordered {
                // SAFETY: `ids` has room for `candidates` + the overhang past `before + found`
                // (reserved above), more than the sort's 7 past the list.
                unsafe {
                    let list = self.ids.as_mut_ptr().add(before);
                    sort_distinct_avx2_into(list, found_first, list);
                }
            }
            self.counts.push(found_first as u32);
            let middle = self.ids.len();
            if cell.ordered {
                self.ids.extend_from_slice(&self.second);
            } else {
                // SAFETY: `ids` has room for `candidates` + the overhang past `middle`
                // (reserved above), and the two buffers are distinct; the sort writes every
                // one of the `found_second`.
                unsafe {
                    sort_distinct_avx2_into(
                        self.second.as_ptr(),
                        found_second,
                        self.ids.as_mut_ptr().add(middle),
                    );
                    self.ids.set_len(middle + found_second);
                }
            }
            self.counts.push(found_second as u32);
            s += 2;
        }
        self.push_cell_with(Scan::Avx2, cell, s..queries.end)
    }

    /// [`TaskLists::push_cell`] compiled for AVX-512F (and AVX2, which the sort uses).
    ///
    /// # Safety
    /// AVX-512F, AVX2 and POPCNT must be present.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,popcnt")]
    unsafe fn push_cell_avx512(&mut self, cell: &CellQueries) {
        self.push_cell_with(Scan::Avx512, cell, cell.queries.clone())
    }

    /// The lists of `cell`'s particles in `queries`, one query at a time.
    #[inline(always)]
    fn push_cell_with(&mut self, scan: Scan, cell: &CellQueries, queries: std::ops::Range<usize>) {
        for s in queries {
            self.push_scanned_of(scan, cell, &cell.query(s));
        }
    }

    /// Appends the neighbours of `query` among the candidates in `runs` (`candidates` slots in
    /// all) to `ids` in slot order and their count to `counts`; returns where they begin.
    #[inline(always)]
    fn scan_into_ids(
        &mut self,
        scan: Scan,
        sorted: &SortedParticles,
        runs: &[(usize, usize)],
        candidates: usize,
        query: &Query,
    ) -> usize {
        let before = self.ids.len();
        self.ids.reserve(candidates + Scan::OVERHANG);
        debug_assert_eq!(
            runs.iter().map(|(begin, end)| end - begin).sum::<usize>(),
            candidates
        );
        // SAFETY: `ids` has room for every candidate past `before`, plus the overhang a
        // vector store may write.
        let found = unsafe { scan.runs(sorted, runs, query, self.ids.as_mut_ptr().add(before)) };
        // SAFETY: the scan wrote `found` ids past `before`, within capacity.
        unsafe { self.ids.set_len(before + found) };
        self.counts.push(found as u32);
        before
    }
}

/// The particles of one cell, slots `queries` of `queried`, and the candidates they share:
/// `candidates` slots in `runs` of `searched`. Where `searched` is ordered by id (a dense
/// cell's block, `ordered`), every list comes out of the scan sorted; otherwise each is
/// sorted after its scan.
pub(super) struct CellQueries<'a> {
    pub(super) queried: &'a SortedParticles,
    pub(super) searched: &'a SortedParticles,
    pub(super) runs: &'a [(usize, usize)],
    pub(super) candidates: usize,
    pub(super) ordered: bool,
    pub(super) queries: std::ops::Range<usize>,
    pub(super) radius_squared: f32,
}

impl<'a> CellQueries<'a> {
    /// The particles of `queries`, slots of `sorted`, against the candidates of `runs` in the
    /// same particles (lists sorted after their scan).
    pub(super) fn in_runs(
        sorted: &'a SortedParticles,
        runs: &'a [(usize, usize)],
        queries: std::ops::Range<usize>,
        radius_squared: f32,
    ) -> Self {
        CellQueries {
            queried: sorted,
            searched: sorted,
            runs,
            candidates: runs.iter().map(|(begin, end)| end - begin).sum(),
            ordered: false,
            queries,
            radius_squared,
        }
    }

    /// The query of slot `s`.
    #[inline(always)]
    fn query(&self, s: usize) -> Query {
        let sorted = self.queried;
        Query {
            position: [sorted.x[s], sorted.y[s], sorted.z[s]],
            id: sorted.id[s],
            radius_squared: self.radius_squared,
        }
    }
}

/// Task storage kept between calls: the tasks of the last call, reused by the next, so that a
/// finder called every step stops allocating (and faulting in) its lists afresh.
#[derive(Debug, Default)]
pub(super) struct TaskPool {
    tasks: Vec<TaskLists>,
}

impl TaskPool {
    /// `count` tasks, emptied, their storage kept.
    pub(super) fn take(&mut self, count: usize) -> &mut [TaskLists] {
        if self.tasks.len() < count {
            self.tasks.resize_with(count, || TaskLists {
                first_slot: 0,
                counts: Vec::new(),
                ids: Vec::new(),
                second: Vec::new(),
            });
        }
        &mut self.tasks[..count]
    }
}

/// The lists of every task, found in slot order, as CSR lists by id into `lists` (its storage
/// reused): each slot's count and the address of its list noted by id, a prefix sum, then the
/// lists copied in id order. Ids in slot order are scattered even on a lattice whose ids are
/// (a cell holds points of several layers), so the copy walks ids: it writes the output from
/// start to end and reads each list where its task left it, asked for a few ids ahead, where
/// walking slots would write each list to a scattered place (1.5–3 % faster on the 1M lattice).
pub(super) fn lists_by_id(tasks: &[TaskLists], id_of_slot: &[u32], lists: &mut NeighbourLists) {
    let n = id_of_slot.len();
    let mut counts_by_id: Vec<u32> = Vec::with_capacity(n);
    // The address of each id's list in its task's `ids`, as an integer so that tasks share it.
    let mut sources_by_id: Vec<usize> = Vec::with_capacity(n);
    let counts = SharedSlice(counts_by_id.as_mut_ptr());
    let sources = SharedSlice(sources_by_id.as_mut_ptr());
    tasks.par_iter().for_each(|task| {
        let (counts, sources) = (&counts, &sources);
        let slots = &id_of_slot[task.first_slot..task.first_slot + task.counts.len()];
        let mut read = 0usize;
        for (k, &count) in task.counts.iter().enumerate() {
            if let Some(&ahead) = slots.get(k + PREFETCH_LISTS_AHEAD) {
                // The scattered entries this loop writes a few slots on: a hint.
                prefetch(counts.0.wrapping_add(ahead as usize));
                prefetch(sources.0.wrapping_add(ahead as usize));
            }
            let id = slots[k] as usize;
            assert!(id < n);
            // SAFETY: every id appears in exactly one slot of one task, so each entry of
            // `counts_by_id` and `sources_by_id` (capacity n, `id < n`) is written once, by
            // one task; the task's lists lie one after another in its `ids`.
            unsafe {
                counts.0.add(id).write(count);
                sources
                    .0
                    .add(id)
                    .write(task.ids.as_ptr().add(read) as usize);
            }
            read += count as usize;
        }
    });
    let slots: usize = tasks.iter().map(|task| task.counts.len()).sum();
    assert_eq!(slots, n, "every slot has a list");
    // SAFETY: the n slots hold the n ids once each, so all n entries were written above.
    unsafe {
        counts_by_id.set_len(n);
        sources_by_id.set_len(n);
    }
    inclusive_offsets(&counts_by_id, &mut lists.offsets);
    let total = *lists.offsets.last().unwrap() as u64;
    let offsets = &lists.offsets;
    let ids = &mut lists.ids;
    ids.clear();
    ids.reserve(total as usize);
    let sources = &sources_by_id;
    let destination = SharedSlice(ids.as_mut_ptr());
    (0..n.div_ceil(LISTS_PER_COPY_TASK))
        .into_par_iter()
        // Every chunk a job of its own: long lists may all lie in a few chunks of ids.
        .with_max_len(1)
        .for_each(|chunk| {
            let destination = &destination;
            let first = chunk * LISTS_PER_COPY_TASK;
            for id in first..(first + LISTS_PER_COPY_TASK).min(n) {
                if let Some(&ahead) = sources.get(id + PREFETCH_LISTS_AHEAD) {
                    let ahead = ahead as *const u32;
                    prefetch(ahead);
                    prefetch(ahead.wrapping_add(16));
                }
                let begin = offsets[id] as usize;
                let count = offsets[id + 1] as usize - begin;
                // SAFETY: the ranges `offsets[id]..offsets[id + 1]` are disjoint and lie inside
                // `ids` (capacity `total`), and each chunk of ids is one task's; the source is
                // the list of `count` ids its task wrote there.
                unsafe {
                    std::ptr::copy_nonoverlapping(
                        sources[id] as *const u32,
                        destination.0.add(begin),
                        count,
                    );
                }
            }
        });
    // SAFETY: every one of the `total` ids was written above, each range by its one task.
    unsafe { ids.set_len(total as usize) };
}

/// Writes the ascending merge of ascending `a` and `b` (distinct keys, each run ended by
/// `u64::MAX`, which is not written) to `out`, which holds `a.len() + b.len() - 2` keys. A
/// branch-free merge is bound by the latency of each step (load, compare, index update), so
/// this one runs two independent merges side by side: one makes the first half of the output
/// from the runs' starts, the other the second half from where a binary search finds the first
/// half ends in each run (the merge path). On the runs of a dense cell's block this took 0.55
/// of the time of one merge (1.35 against 2.45 ns a key, 200 keys into 400).
pub(super) fn merge_into(a: &[u64], b: &[u64], out: &mut [u64]) {
    let total = a.len() + b.len() - 2;
    assert_eq!(out.len(), total, "room for every key of both runs");
    let half = total / 2;
    // The second merge starts after the first's `half` keys: `i` of them from `a`.
    let (i, j) = merge_path(a, b, half);
    let (mut first_a, mut first_b) = (0, 0);
    let (mut second_a, mut second_b) = (i, j);
    let (front, back) = out.split_at_mut(half);
    for k in 0..half {
        // Each merge stops short of a key it does not own: the first half's keys are all below
        // `a[i]` and `b[j]`, and a spent run's `u64::MAX` is above every key.
        let (x, y) = (a[first_a], b[first_b]);
        let take_a = x < y;
        front[k] = x.min(y);
        first_a += take_a as usize;
        first_b += !take_a as usize;
        let (u, v) = (a[second_a], b[second_b]);
        let take_u = u < v;
        back[k] = u.min(v);
        second_a += take_u as usize;
        second_b += !take_u as usize;
    }
    if back.len() > half {
        // An odd total: the second merge has one key more.
        back[half] = a[second_a].min(b[second_b]);
    }
}

/// How many of the `outputs` smallest keys of the merge of ascending `a` and `b` (distinct,
/// each ended by `u64::MAX`) come from `a` and from `b`: a binary search along the merge path.
fn merge_path(a: &[u64], b: &[u64], outputs: usize) -> (usize, usize) {
    let (a_keys, b_keys) = (a.len() - 1, b.len() - 1);
    let (mut low, mut high) = (outputs.saturating_sub(b_keys), outputs.min(a_keys));
    while low < high {
        // Taking `from_a` keys of `a` (so `outputs - from_a >= 1` of `b`) is too few if the
        // next key of `a` is below the last taken of `b`.
        let from_a = (low + high) / 2;
        if a[from_a] < b[outputs - from_a - 1] {
            low = from_a + 1;
        } else {
            high = from_a;
        }
    }
    (low, outputs - low)
}

/// Ids whose lists one task of [`lists_by_id`]'s copy writes.
const LISTS_PER_COPY_TASK: usize = 4096;

/// How many ids ahead [`lists_by_id`] asks for a list where its task left it, and how many
/// slots ahead for the entries by id its first loop writes. With both at 16, where the lists
/// were asked for 8 ahead and the entries not at all, the copy by id of the shuffled 1M
/// lattice took 46.1 in place of 53.4 ms on one thread (medians of 8 rounds), and that of the
/// 1M lattice 18.6 in place of 20.2 on two (6 rounds).
const PREFETCH_LISTS_AHEAD: usize = 16;

/// How many particles ahead [`SortedParticles::gather`] asks for a position.
const GATHER_PREFETCH_AHEAD: usize = 16;

/// Asks the processor to bring the cache line at `address` in: a hint, never a fault.
#[inline(always)]
pub(super) fn prefetch<T>(address: *const T) {
    // SAFETY: a prefetch is a hint that reads nothing and never faults, whatever the address.
    #[cfg(target_arch = "x86_64")]
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>(address as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = address;
}

/// Where each part begins, given the parts' sizes in order: 0, then the running sums of all
/// but the last.
pub(super) fn exclusive_sums(sizes: impl Iterator<Item = u32>) -> Vec<u32> {
    sizes
        .scan(0u32, |running, size| {
            let first = *running;
            *running += size;
            Some(first)
        })
        .collect()
}

/// Ids per chunk of [`inclusive_offsets`]' parallel prefix sum.
const OFFSETS_PER_CHUNK: usize = 1 << 16;

/// `offsets` = 0 followed by the running sums of `counts`, in parallel: each chunk's total,
/// then each chunk's running sums from its base. Panics when the total does not fit 32 bits.
fn inclusive_offsets(counts: &[u32], offsets: &mut Vec<u32>) {
    let totals: Vec<u64> = counts
        .par_chunks(OFFSETS_PER_CHUNK)
        .map(|chunk| chunk.iter().map(|&count| count as u64).sum())
        .collect();
    let total: u64 = totals.iter().sum();
    assert!(
        total <= u32::MAX as u64,
        "{total} neighbour pairs do not fit 32-bit offsets"
    );
    resize_for_overwrite(offsets, counts.len() + 1);
    offsets[0] = 0;
    // Fits: the total does.
    let bases = exclusive_sums(totals.iter().map(|&chunk_total| chunk_total as u32));
    offsets[1..]
        .par_chunks_mut(OFFSETS_PER_CHUNK)
        .zip(counts.par_chunks(OFFSETS_PER_CHUNK))
        .zip(bases)
        .for_each(|((offsets, counts), mut running)| {
            for (offset, &count) in offsets.iter_mut().zip(counts) {
                running += count;
                *offset = running;
            }
        });
}

/// A raw pointer that tasks write disjoint ranges through.
struct SharedSlice<T>(*mut T);

// SAFETY: the writers touch disjoint ranges (see `lists_by_id`).
unsafe impl<T: Send> Sync for SharedSlice<T> {}

/// One query of the scan: the particle, its id and the predicate's bound.
pub(super) struct Query {
    pub(super) position: [f32; 3],
    pub(super) id: u32,
    pub(super) radius_squared: f32,
}

/// How a run of candidates is scanned: sixteen at a time with AVX-512, eight at a time with
/// AVX2, one at a time otherwise. All evaluate the same f32 operations in the same order, so all
/// decide exactly as [`super::are_neighbours`] does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Scan {
    /// One candidate at a time.
    Scalar,
    /// Eight at a time (x86-64 with AVX2).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// Sixteen at a time, the selected ids compressed in a register (x86-64 with AVX-512F;
    /// such processors have AVX2 too, which the list sort uses).
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Scan {
    /// How many ids past the found ones a scan may write (a whole vector store), and how far
    /// the packed arrays are padded for vector loads: sixteen lanes.
    pub(super) const OVERHANG: usize = 16;

    /// The fastest scan this processor runs.
    pub(super) fn detect() -> Self {
        Self::available().pop().expect("the scalar scan")
    }

    /// Every scan this processor runs, slowest first. The vector scans count the selected
    /// lanes with POPCNT, which every processor with AVX2 has.
    pub(super) fn available() -> Vec<Self> {
        let mut scans = vec![Scan::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("popcnt")
            {
                scans.push(Scan::Avx2);
                if std::arch::is_x86_feature_detected!("avx512f") {
                    scans.push(Scan::Avx512);
                }
            }
        }
        scans
    }

    /// Writes the ids of the candidates in `slots` that are neighbours of `query` to `out`,
    /// in slot order, and returns how many.
    ///
    /// # Safety
    /// `out` must be valid for writes of `slots.len() + Scan::OVERHANG` ids.
    #[inline(always)]
    pub(super) unsafe fn run(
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
            // SAFETY: `available` offers this only where AVX2 and POPCNT are present; the caller's guarantee
            // on `out`.
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 => unsafe {
                scan_runs_avx2(sorted, &[(slots.start, slots.end)], query, out)
            },
            // SAFETY: `available` offers this only where AVX-512F and POPCNT are present; the caller's
            // guarantee on `out`.
            #[cfg(target_arch = "x86_64")]
            Scan::Avx512 => unsafe {
                scan_runs_avx512(sorted, &[(slots.start, slots.end)], query, out)
            },
        }
    }
}

impl Scan {
    /// [`Scan::run`] over every run of `runs` in turn, the found ids one after another: with
    /// AVX-512 in one call, the query broadcast once for all the runs.
    ///
    /// # Safety
    /// `out` must be valid for writes of the runs' total length plus `Scan::OVERHANG` ids.
    #[inline(always)]
    pub(super) unsafe fn runs(
        self,
        sorted: &SortedParticles,
        runs: &[(usize, usize)],
        query: &Query,
        out: *mut u32,
    ) -> usize {
        match self {
            // SAFETY: `available` offers this only where AVX-512F and POPCNT are present; the caller's
            // guarantee on `out`.
            #[cfg(target_arch = "x86_64")]
            Scan::Avx512 => unsafe { scan_runs_avx512(sorted, runs, query, out) },
            // SAFETY: `available` offers this only where AVX2 and POPCNT are present; the caller's guarantee
            // on `out`.
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 => unsafe { scan_runs_avx2(sorted, runs, query, out) },
            _ => {
                let mut found = 0;
                for &(begin, end) in runs {
                    // SAFETY: the caller's guarantee: room for every run and the overhang.
                    found += unsafe { self.run(sorted, begin..end, query, out.add(found)) };
                }
                found
            }
        }
    }
}

impl Scan {
    /// Lists at most this long are sorted by rank with AVX2; longer ones by the standard sort
    /// (the rank sort's work grows as the square of the length). On random distinct ids
    /// (AMD EPYC, AVX2) the rank sort took 41 against 158 ns at 16 ids, 373 against 653 at
    /// 96 and 592 against 913 at 128.
    const RANK_SORT_LONGEST: usize = 128;

    /// Lists at most this long are sorted by a sorting network in AVX2 registers
    /// ([`network_sort_avx2_into`]).
    const NETWORK_SORT_LONGEST: usize = 32;

    /// Sorts `values`, which are distinct, in ascending order.
    ///
    /// A list is a handful to a hundred ids in no order the comparisons of a quicksort or an
    /// insertion sort could predict. Where AVX2 is, a list of up to 32 ids goes through a
    /// bitonic sorting network held in up to four vector registers, with no branch on the
    /// values: on the lattices' lists of about 19 ids it made `cpu-grid` 3–5 % faster than the
    /// rank sort it replaced there. A longer list's values are instead placed at their ranks,
    /// the number of values below each, counted eight at a time without a branch: exact
    /// because the values are distinct. On the hundred-id lists of a dense pool it takes about
    /// half the standard sort's time.
    #[inline(always)]
    pub(super) fn sort_distinct(self, values: &mut [u32]) {
        match self {
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 | Scan::Avx512 if values.len() <= Self::NETWORK_SORT_LONGEST => {
                let mut sorted = [0u32; Self::NETWORK_SORT_LONGEST];
                // SAFETY: `available` offers either only where AVX2 is present; `sorted` has
                // room for the whole vectors the network writes.
                unsafe {
                    network_sort_avx2_into(values.as_ptr(), values.len(), sorted.as_mut_ptr())
                };
                values.copy_from_slice(&sorted[..values.len()]);
            }
            #[cfg(target_arch = "x86_64")]
            Scan::Avx2 | Scan::Avx512 if values.len() <= Self::RANK_SORT_LONGEST => {
                // SAFETY: `available` offers either only where AVX2 is present.
                unsafe { rank_sort_avx2(values) };
            }
            _ => values.sort_unstable(),
        }
    }
}

/// Sorts the `length` distinct values at `source` into `destination` (which may be `source`
/// itself) as [`Scan::sort_distinct`] does, writing up to 7 values past the sorted ones.
///
/// # Safety
/// AVX2 and POPCNT must be present; `source` is valid for reads of `length` values and
/// `destination` for writes of `length + 7`; the values are distinct.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn sort_distinct_avx2_into(source: *const u32, length: usize, destination: *mut u32) {
    // SAFETY: the caller's guarantees, and each sort's own bound on `length`.
    unsafe {
        if length <= Scan::NETWORK_SORT_LONGEST {
            network_sort_avx2_into(source, length, destination);
        } else if length <= Scan::RANK_SORT_LONGEST {
            rank_sort_avx2_into(source, length, destination);
        } else {
            std::ptr::copy(source, destination, length);
            std::slice::from_raw_parts_mut(destination, length).sort_unstable();
        }
    }
}

/// Which lanes of a vector take the larger of their pair in one compare-exchange step of a
/// bitonic sort: the step of sorted blocks of `block` values, pairs `distance` apart (within a
/// vector: 1, 2 or 4). A lane is the upper of its pair when its `distance` bit is set; it takes
/// the larger when its block ascends, the smaller when it descends. Blocks of up to 4 values lie
/// inside a vector, and ascend or descend by lane; larger blocks hold whole vectors, and
/// `descending` says which way the vector's block goes.
const fn takes_larger(block: usize, distance: usize, descending: bool) -> i32 {
    let mut mask = 0;
    let mut lane = 0;
    while lane < 8 {
        let upper = lane & distance != 0;
        let descends = if block < 8 {
            lane & block != 0
        } else {
            descending
        };
        if upper != descends {
            mask |= 1 << lane;
        }
        lane += 1;
    }
    mask
}

/// One compare-exchange step within a vector: each lane and the lane `DISTANCE` from it, the
/// lanes of `LARGER` taking the larger of the two.
///
/// # Safety
/// AVX2 must be present.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn exchange_lanes<const DISTANCE: usize, const LARGER: i32>(
    v: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let partner = match DISTANCE {
        1 => _mm256_shuffle_epi32::<0b10_11_00_01>(v),
        2 => _mm256_shuffle_epi32::<0b01_00_11_10>(v),
        _ => _mm256_permute4x64_epi64::<0b01_00_11_10>(v),
    };
    _mm256_blend_epi32::<LARGER>(_mm256_min_epu32(v, partner), _mm256_max_epu32(v, partner))
}

/// The last three steps of a bitonic sort's block of 8 or more values, within one vector of
/// that block: lanes 4, 2, then 1 apart, the larger value going up the lanes (or, where
/// `DESCENDING`, down).
///
/// # Safety
/// AVX2 must be present.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn merge_lanes<const DESCENDING: bool>(
    v: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256i {
    // SAFETY: AVX2 is present (this function's requirement).
    unsafe {
        if DESCENDING {
            let v = exchange_lanes::<4, { takes_larger(8, 4, true) }>(v);
            let v = exchange_lanes::<2, { takes_larger(8, 2, true) }>(v);
            exchange_lanes::<1, { takes_larger(8, 1, true) }>(v)
        } else {
            let v = exchange_lanes::<4, { takes_larger(8, 4, false) }>(v);
            let v = exchange_lanes::<2, { takes_larger(8, 2, false) }>(v);
            exchange_lanes::<1, { takes_larger(8, 1, false) }>(v)
        }
    }
}

/// A bitonic sort of one vector's eight lanes, ascending (or, where `DESCENDING`, descending)
/// from the first lane: blocks of 2, then 4, then the whole vector.
///
/// # Safety
/// AVX2 must be present.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sort_lanes<const DESCENDING: bool>(
    v: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256i {
    // SAFETY: AVX2 is present (this function's requirement).
    unsafe {
        let v = exchange_lanes::<1, { takes_larger(2, 1, false) }>(v);
        let v = exchange_lanes::<2, { takes_larger(4, 2, false) }>(v);
        let v = exchange_lanes::<1, { takes_larger(4, 1, false) }>(v);
        merge_lanes::<DESCENDING>(v)
    }
}

/// One compare-exchange step between whole vectors: the smaller of each pair of lanes to
/// `low` and the larger to `high` (or, where `DESCENDING`, the other way).
///
/// # Safety
/// AVX2 must be present.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn exchange_vectors<const DESCENDING: bool>(
    low: &mut std::arch::x86_64::__m256i,
    high: &mut std::arch::x86_64::__m256i,
) {
    use std::arch::x86_64::*;
    let (smaller, larger) = (_mm256_min_epu32(*low, *high), _mm256_max_epu32(*low, *high));
    (*low, *high) = if DESCENDING {
        (larger, smaller)
    } else {
        (smaller, larger)
    };
}

/// A bitonic sort of the `8 VECTORS` values of `v` (1, 2, 3 or 4 vectors), ascending from the
/// first lane of the first vector, every step written out: each vector sorted, alternately up
/// and down, then blocks of 16 and 32 merged by compare-exchanges of whole vectors (pairs 8 or
/// 16 apart) and of lanes within each vector.
///
/// # Safety
/// AVX2 must be present.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn bitonic_sort<const VECTORS: usize>(v: &mut [std::arch::x86_64::__m256i; VECTORS]) {
    // SAFETY: AVX2 is present (this function's requirement).
    unsafe {
        match v.as_mut_slice() {
            [a] => *a = sort_lanes::<false>(*a),
            [a, b] => {
                (*a, *b) = (sort_lanes::<false>(*a), sort_lanes::<true>(*b));
                exchange_vectors::<false>(a, b);
                (*a, *b) = (merge_lanes::<false>(*a), merge_lanes::<false>(*b));
            }
            [a, b, c, d] => {
                (*a, *b) = (sort_lanes::<false>(*a), sort_lanes::<true>(*b));
                (*c, *d) = (sort_lanes::<false>(*c), sort_lanes::<true>(*d));
                // Blocks of 16: the first ascending, the second descending.
                exchange_vectors::<false>(a, b);
                exchange_vectors::<true>(c, d);
                (*a, *b) = (merge_lanes::<false>(*a), merge_lanes::<false>(*b));
                (*c, *d) = (merge_lanes::<true>(*c), merge_lanes::<true>(*d));
                // The block of 32, ascending.
                exchange_vectors::<false>(a, c);
                exchange_vectors::<false>(b, d);
                exchange_vectors::<false>(a, b);
                exchange_vectors::<false>(c, d);
                (*a, *b) = (merge_lanes::<false>(*a), merge_lanes::<false>(*b));
                (*c, *d) = (merge_lanes::<false>(*c), merge_lanes::<false>(*d));
            }
            [a, b, c] => {
                // The four-vector network with its last vector all u32::MAX, the steps that
                // would move nothing left out: the block of 16 (c, MAX) descending is (MAX,
                // c descending), and in the block of 32 the exchanges with a MAX vector only
                // move c up; the vector of MAX it leaves last is dropped.
                (*a, *b) = (sort_lanes::<false>(*a), sort_lanes::<true>(*b));
                let mut d = sort_lanes::<true>(*c);
                exchange_vectors::<false>(a, b);
                (*a, *b) = (merge_lanes::<false>(*a), merge_lanes::<false>(*b));
                exchange_vectors::<false>(b, &mut d);
                exchange_vectors::<false>(a, b);
                (*a, *b) = (merge_lanes::<false>(*a), merge_lanes::<false>(*b));
                *c = merge_lanes::<false>(d);
            }
            _ => unreachable!("1, 2, 3 or 4 vectors"),
        }
    }
}

/// Sorts the `length` (at most [`Scan::NETWORK_SORT_LONGEST`]) values at `source` into
/// `destination` (which may be `source`) by a bitonic network in one to four vectors,
/// the lanes past the list set to `u32::MAX` so that they sort last. Every value is read
/// before any is written, and the sorted values are written as whole vectors: up to 7 past
/// the list.
///
/// # Safety
/// AVX2 must be present; `length` is at most [`Scan::NETWORK_SORT_LONGEST`]; `source` is valid
/// for reads of `length` values and `destination` for writes of `length.next_multiple_of(8)`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn network_sort_avx2_into(source: *const u32, length: usize, destination: *mut u32) {
    use std::arch::x86_64::*;
    assert!(length <= Scan::NETWORK_SORT_LONGEST);
    /// The list's first `8 VECTORS` values sorted and written, as whole vectors, to
    /// `destination`: those vectors that hold any of the list.
    ///
    /// # Safety
    /// As the caller's, with `length` at most `8 VECTORS`.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sort<const VECTORS: usize>(source: *const u32, length: usize, destination: *mut u32) {
        // SAFETY: eight lane numbers; a lane's mask is set only below `length`, so the masked
        // loads read only the list.
        let mut v: [__m256i; VECTORS] = unsafe {
            let lanes = _mm256_loadu_si256(LANES.as_ptr() as *const __m256i);
            std::array::from_fn(|a| {
                let remaining = _mm256_set1_epi32(length as i32 - 8 * a as i32);
                let present = _mm256_cmpgt_epi32(remaining, lanes);
                let loaded = _mm256_maskload_epi32(source.add(8 * a) as *const i32, present);
                // Absent lanes: u32::MAX.
                _mm256_or_si256(loaded, _mm256_andnot_si256(present, _mm256_set1_epi32(-1)))
            })
        };
        // SAFETY: AVX2 is present.
        unsafe { bitonic_sort(&mut v) };
        for (a, vector) in v.iter().enumerate().take(length.div_ceil(8)) {
            // SAFETY: the caller's room for the list's whole vectors.
            unsafe { _mm256_storeu_si256(destination.add(8 * a) as *mut __m256i, *vector) };
        }
    }
    // SAFETY: the caller's guarantees, with `length` within each arm's bound.
    unsafe {
        match length {
            0..=8 => sort::<1>(source, length, destination),
            9..=16 => sort::<2>(source, length, destination),
            17..=24 => sort::<3>(source, length, destination),
            _ => sort::<4>(source, length, destination),
        }
    }
}

/// Sorts `values` (distinct, at most [`Scan::RANK_SORT_LONGEST`]) in place by placing each at
/// its rank: for eight values at a time, one compare and one subtract against each value of
/// the list count the values below them. The values are read once, into a stack array padded
/// to whole vectors, and written back at their ranks.
///
/// # Safety
/// AVX2 and POPCNT must be present.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2,popcnt")]
unsafe fn rank_sort_avx2(values: &mut [u32]) {
    let values_at = values.as_mut_ptr();
    // SAFETY: the caller's guarantee; the sort reads every value before it writes any.
    unsafe { rank_sort_avx2_into(values_at, values.len(), values_at) }
}

/// [`rank_sort_avx2`] of the `length` values at `source` into `destination`, which may be
/// `source` itself: every value is read before any is written.
///
/// # Safety
/// AVX2 and POPCNT must be present; `length` is at most [`Scan::RANK_SORT_LONGEST`]; `source` is valid
/// for reads and `destination` for writes of `length` values, and the values are distinct.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn rank_sort_avx2_into(source: *const u32, length: usize, destination: *mut u32) {
    use std::arch::x86_64::*;
    const LONGEST: usize = Scan::RANK_SORT_LONGEST;
    assert!(length <= LONGEST);
    let vectors = length.div_ceil(8);
    // The values with the sign bit flipped, so that signed compares order them as unsigned;
    // lanes past the list are zero, and their ranks are never used.
    let mut flipped = [0i32; LONGEST.next_multiple_of(8)];
    // SAFETY: a lane's mask is set only below `length`, so the masked loads read only the
    // list; `flipped` holds `vectors` whole vectors.
    unsafe {
        let lanes = _mm256_loadu_si256(LANES.as_ptr() as *const __m256i);
        for v in 0..vectors {
            let remaining = _mm256_set1_epi32((length - 8 * v) as i32);
            let present = _mm256_cmpgt_epi32(remaining, lanes);
            let loaded = _mm256_maskload_epi32(source.add(8 * v) as *const i32, present);
            _mm256_storeu_si256(
                flipped.as_mut_ptr().add(8 * v) as *mut __m256i,
                _mm256_xor_si256(loaded, _mm256_set1_epi32(i32::MIN)),
            );
        }
    }
    let mut ranks = [0i32; LONGEST.next_multiple_of(8)];
    for v in 0..vectors {
        // SAFETY: vector `v` lies inside `flipped`.
        let mine = unsafe { _mm256_loadu_si256(flipped.as_ptr().add(8 * v) as *const __m256i) };
        // Two counters, so that consecutive compares do not wait on one another.
        let (mut even, mut odd) = (_mm256_setzero_si256(), _mm256_setzero_si256());
        let mut pairs = flipped[..length].chunks_exact(2);
        for pair in &mut pairs {
            even = _mm256_sub_epi32(even, _mm256_cmpgt_epi32(mine, _mm256_set1_epi32(pair[0])));
            odd = _mm256_sub_epi32(odd, _mm256_cmpgt_epi32(mine, _mm256_set1_epi32(pair[1])));
        }
        if let [last] = pairs.remainder() {
            even = _mm256_sub_epi32(even, _mm256_cmpgt_epi32(mine, _mm256_set1_epi32(*last)));
        }
        // SAFETY: `ranks` holds whole vectors up to LONGEST, and v < vectors.
        unsafe {
            _mm256_storeu_si256(
                ranks.as_mut_ptr().add(8 * v) as *mut __m256i,
                _mm256_add_epi32(even, odd),
            )
        };
    }
    // Distinct values have distinct ranks below `length`.
    for (&value, &rank) in flipped[..length].iter().zip(&ranks) {
        // SAFETY: ranks are below `length`, within the caller's guarantee.
        unsafe {
            destination
                .add(rank as usize)
                .write((value ^ i32::MIN) as u32)
        };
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

/// One query as the AVX2 scans test it: its coordinates and id in all eight lanes.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct QueryLanes {
    x: std::arch::x86_64::__m256,
    y: std::arch::x86_64::__m256,
    z: std::arch::x86_64::__m256,
    id: std::arch::x86_64::__m256i,
}

#[cfg(target_arch = "x86_64")]
impl QueryLanes {
    /// `query` broadcast.
    ///
    /// # Safety
    /// AVX2 must be present.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn of(query: &Query) -> Self {
        use std::arch::x86_64::*;
        let [x, y, z] = query.position;
        Self {
            x: _mm256_set1_ps(x),
            y: _mm256_set1_ps(y),
            z: _mm256_set1_ps(z),
            id: _mm256_set1_epi32(query.id as i32),
        }
    }

    /// The lanes of one vector of candidates (`x`, `y`, `z`, `ids`) that are the query's
    /// neighbours, among those set in `in_run`, as a mask of eight bits: the same f32
    /// operations in the same order as the scalar test (no fused multiply-add), so it decides
    /// exactly as `are_neighbours` does.
    ///
    /// # Safety
    /// AVX2 must be present.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn neighbours(
        self,
        [x, y, z]: [std::arch::x86_64::__m256; 3],
        ids: std::arch::x86_64::__m256i,
        in_run: std::arch::x86_64::__m256i,
        bound: std::arch::x86_64::__m256,
    ) -> usize {
        use std::arch::x86_64::*;
        let dx = _mm256_sub_ps(self.x, x);
        let dy = _mm256_sub_ps(self.y, y);
        let dz = _mm256_sub_ps(self.z, z);
        let squared = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
            _mm256_mul_ps(dz, dz),
        );
        let inside = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(squared, bound));
        let other = _mm256_andnot_si256(_mm256_cmpeq_epi32(ids, self.id), inside);
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_and_si256(other, in_run))) as usize
    }
}

/// Writes the ids of the lanes set in `mask` to `out`, packed to the front of one vector
/// store, and returns how many.
///
/// # Safety
/// AVX2 and POPCNT must be present; `out` must be valid for writes of eight ids.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn store_lanes(ids: std::arch::x86_64::__m256i, mask: usize, out: *mut u32) -> usize {
    use std::arch::x86_64::*;
    // SAFETY: `mask` is eight bits, a row of the table; the caller's guarantee on `out`.
    unsafe {
        let pack = _mm256_loadu_si256(LEFT_PACK[mask].as_ptr() as *const __m256i);
        _mm256_storeu_si256(out as *mut __m256i, _mm256_permutevar8x32_epi32(ids, pack));
    }
    mask.count_ones() as usize
}

/// The AVX2 scan of several runs, the query's vectors made once: eight distances at a time,
/// their mask (lanes past the run masked off), and the selected ids packed to the front of one
/// vector store.
///
/// # Safety
/// AVX2 and POPCNT must be present; every run ends at least [`Scan::OVERHANG`] before the end
/// of the (padded) arrays; `out` must be valid for writes of the runs' total length plus
/// `Scan::OVERHANG` ids.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn scan_runs_avx2(
    sorted: &SortedParticles,
    runs: &[(usize, usize)],
    query: &Query,
    out: *mut u32,
) -> usize {
    // SAFETY: the caller's guarantees, for one query.
    let [found] = unsafe { scan_runs_of_avx2::<1>(sorted, runs, [query], [out]) };
    found
}

/// The AVX2 scan of `QUERIES` queries over the same runs, each with its own output: each
/// vector of candidates is loaded, and its run mask made, once for them all. Returns how many
/// each found.
///
/// # Safety
/// As [`scan_runs_avx2`], for each query and its output.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn scan_runs_of_avx2<const QUERIES: usize>(
    sorted: &SortedParticles,
    runs: &[(usize, usize)],
    queries: [&Query; QUERIES],
    out: [*mut u32; QUERIES],
) -> [usize; QUERIES] {
    use std::arch::x86_64::*;
    // SAFETY: the caller's guarantee on the processor.
    let lanes_of = queries.map(|query| unsafe { QueryLanes::of(query) });
    let bound = _mm256_set1_ps(queries[0].radius_squared);
    debug_assert!(
        queries
            .iter()
            .all(|q| q.radius_squared == queries[0].radius_squared)
    );
    // SAFETY: eight lane numbers.
    let lanes = unsafe { _mm256_loadu_si256(LANES.as_ptr() as *const __m256i) };
    let all_lanes = _mm256_set1_epi32(-1);
    let padded = sorted.padded_len();
    let mut found = [0; QUERIES];
    for &(begin, end) in runs {
        // The last vector of the run, from below `end`, ends before `end + 8`.
        assert!(end + 8 <= padded);
        let mut k = begin;
        // Whole vectors of the run, every lane a candidate; then its last lanes, those past
        // its end masked off.
        while k + 8 <= end {
            // SAFETY: the caller's guarantees; lanes k..k + 8 lie inside the arrays.
            unsafe { scan_vector(sorted, k, all_lanes, &lanes_of, bound, out, &mut found) };
            k += 8;
        }
        if k < end {
            let in_run = _mm256_cmpgt_epi32(_mm256_set1_epi32((end - k) as i32), lanes);
            // SAFETY: as above, k + 8 < end + 8 <= padded; lanes past `end` are masked off.
            unsafe { scan_vector(sorted, k, in_run, &lanes_of, bound, out, &mut found) };
        }
    }
    found
}

/// One vector of [`scan_runs_of_avx2`]: the candidates at slots `k..k + 8` (those set in
/// `in_run`) tested against each query, whose neighbours among them are appended to its
/// output.
///
/// # Safety
/// AVX2 and POPCNT must be present; `k + 8` is at most the arrays' padded length; each
/// output has room for its `found` + 8 ids.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn scan_vector<const QUERIES: usize>(
    sorted: &SortedParticles,
    k: usize,
    in_run: std::arch::x86_64::__m256i,
    lanes_of: &[QueryLanes; QUERIES],
    bound: std::arch::x86_64::__m256,
    out: [*mut u32; QUERIES],
    found: &mut [usize; QUERIES],
) {
    use std::arch::x86_64::*;
    // SAFETY: lanes k..k + 8 lie inside the (padded) arrays, and the outputs have room: the
    // caller's guarantees.
    unsafe {
        let candidates = [
            _mm256_loadu_ps(sorted.x.as_ptr().add(k)),
            _mm256_loadu_ps(sorted.y.as_ptr().add(k)),
            _mm256_loadu_ps(sorted.z.as_ptr().add(k)),
        ];
        let ids = _mm256_loadu_si256(sorted.id.as_ptr().add(k) as *const __m256i);
        for q in 0..QUERIES {
            let mask = lanes_of[q].neighbours(candidates, ids, in_run, bound);
            found[q] += store_lanes(ids, mask, out[q].add(found[q]));
        }
    }
}

/// The AVX-512 scan of several runs, the query's vectors made once: sixteen distances at a
/// time, their mask (lanes past the run masked off), and the selected ids compressed to the
/// front of one vector store (`vpcompressd` in a register).
///
/// # Safety
/// AVX-512F and POPCNT must be present; every run ends at least [`Scan::OVERHANG`] before the end of the
/// (padded) arrays; `out` must be valid for writes of the runs' total length plus
/// `Scan::OVERHANG` ids.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn scan_runs_avx512(
    sorted: &SortedParticles,
    runs: &[(usize, usize)],
    query: &Query,
    out: *mut u32,
) -> usize {
    use std::arch::x86_64::*;
    let [px, py, pz] = query.position;
    let (vx, vy, vz) = (_mm512_set1_ps(px), _mm512_set1_ps(py), _mm512_set1_ps(pz));
    let bound = _mm512_set1_ps(query.radius_squared);
    let me = _mm512_set1_epi32(query.id as i32);
    let padded = sorted.padded_len();
    let mut found = 0;
    for &(begin, end) in runs {
        let mut k = begin;
        while k < end {
            let remaining = end - k;
            let in_run: __mmask16 = if remaining >= 16 {
                u16::MAX
            } else {
                (1u16 << remaining) - 1
            };
            assert!(k + 16 <= padded);
            // SAFETY: lanes k..k + 16 lie inside the (padded) arrays, as just checked; `out`
            // has room for found + 16, since found is at most the candidates before k.
            unsafe {
                // The same operations in the same order as the scalar test (no fused
                // multiply-add), so it decides exactly as `are_neighbours` does.
                let dx = _mm512_sub_ps(vx, _mm512_loadu_ps(sorted.x.as_ptr().add(k)));
                let dy = _mm512_sub_ps(vy, _mm512_loadu_ps(sorted.y.as_ptr().add(k)));
                let dz = _mm512_sub_ps(vz, _mm512_loadu_ps(sorted.z.as_ptr().add(k)));
                let squared = _mm512_add_ps(
                    _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                    _mm512_mul_ps(dz, dz),
                );
                let inside = _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(in_run, squared, bound);
                let ids = _mm512_loadu_si512(sorted.id.as_ptr().add(k) as *const __m512i);
                let selected = _mm512_mask_cmpneq_epi32_mask(inside, ids, me);
                let packed = _mm512_maskz_compress_epi32(selected, ids);
                _mm512_storeu_si512(out.add(found) as *mut __m512i, packed);
                found += selected.count_ones() as usize;
            }
            k += 16;
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// The two-merge merge equals a sort of both runs, for every pair of lengths up to 9
    /// (odd and even totals, a run empty, one run wholly before the other) and for longer
    /// runs that interleave; key 0 included.
    #[test]
    fn merging_from_both_halves_equals_sorting() {
        let mut random = SplitMix64::new(11);
        let mut runs: Vec<(Vec<u64>, Vec<u64>)> = Vec::new();
        for a_keys in 0..10 {
            for b_keys in 0..10 {
                runs.push(((0..a_keys).collect(), (a_keys..a_keys + b_keys).collect()));
                runs.push(((b_keys..a_keys + b_keys).collect(), (0..b_keys).collect()));
                runs.push((
                    (0..a_keys).map(|k| 2 * k).collect(),
                    (0..b_keys).map(|k| 2 * k + 1).collect(),
                ));
            }
        }
        for _ in 0..200 {
            let mut keys: Vec<u64> = (0..(random.next_u64() % 700))
                .map(|_| random.next_u64() >> 1)
                .collect();
            keys.sort_unstable();
            keys.dedup();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for key in keys {
                if random.next_u64().is_multiple_of(3) {
                    a.push(key)
                } else {
                    b.push(key)
                }
            }
            runs.push((a, b));
        }
        for (mut a, mut b) in runs {
            let mut expected: Vec<u64> = a.iter().chain(&b).copied().collect();
            expected.sort_unstable();
            a.push(u64::MAX);
            b.push(u64::MAX);
            let mut merged = vec![7; expected.len()];
            merge_into(&a, &b, &mut merged);
            assert_eq!(merged, expected, "{} and {} keys", a.len() - 1, b.len() - 1);
        }
    }

    /// The parallel offsets are the running sums, over many chunks and a ragged last one, with
    /// a longer array's storage reused.
    #[test]
    fn offsets_are_the_running_sums_of_the_counts() {
        let mut random = SplitMix64::new(3);
        let mut offsets = vec![7u32; 500_000];
        for length in [3 * OFFSETS_PER_CHUNK + 17, 1, 0] {
            let counts: Vec<u32> = (0..length)
                .map(|_| (random.next_u64() % 40) as u32)
                .collect();
            inclusive_offsets(&counts, &mut offsets);
            let mut expected = vec![0u32];
            for &count in &counts {
                expected.push(expected.last().unwrap() + count);
            }
            assert_eq!(offsets, expected, "{length} counts");
        }
    }

    /// `count` particles on a lattice of spacing 1/64 in a cube of side `side` (x of every
    /// particle drawn first, then y, then z), ids `id_of(slot)`, padded as the finders pad
    /// their arrays: the padding must never be selected.
    fn lattice_particles(
        random: &mut SplitMix64,
        count: usize,
        side: f64,
        id_of: impl Fn(u32) -> u32,
    ) -> SortedParticles {
        let q = 1.0 / 64.0;
        let steps = side / q;
        let mut axis = || {
            let mut values: Vec<f32> = (0..count)
                .map(|_| ((random.next_f64() * steps).floor() * q) as f32)
                .collect();
            values.extend_from_slice(&[f32::INFINITY; Scan::OVERHANG]);
            values
        };
        let (x, y, z) = (axis(), axis(), axis());
        let mut id: Vec<u32> = (0..count as u32).map(id_of).collect();
        id.extend_from_slice(&[u32::MAX; Scan::OVERHANG]);
        SortedParticles {
            x,
            y,
            z,
            id,
            keys: Vec::new(),
        }
    }

    /// Every gather keeps, in id order, exactly the candidates that the box of a run of
    /// queries may reach, and among them every neighbour of those queries, ties at `d == h`
    /// (3-4-5 steps) included, for every length of the merged runs up to 40 and beyond.
    #[test]
    fn every_gather_keeps_in_id_order_the_candidates_near_the_queries() {
        let mut random = SplitMix64::new(29);
        let count = 3000;
        let mut sorted =
            lattice_particles(&mut random, count, 0.5, |slot| (slot * 7919) % count as u32);
        let radius_squared = (5.0f32 / 64.0).powi(2);
        // The queries near each other, within 3 steps of (0.25, 0.25, 0.25).
        let queries = 40..52;
        for s in queries.clone() {
            let step = |k: usize| 0.25 + (k % 4) as f32 / 64.0;
            (sorted.x[s], sorted.y[s], sorted.z[s]) = (step(s), step(s / 2), step(s / 3));
        }
        let near = NearBox::of(&sorted, queries.clone(), radius_squared);
        let key = |slot: usize| (sorted.id[slot] as u64) << 32 | slot as u64;
        let (mut dropped, mut reached) = (0, 0);
        for length in (0..=40).chain([count]) {
            // The first `length` slots, dealt at random into two ascending runs.
            let mut runs = [Vec::new(), Vec::new()];
            for slot in 0..length {
                runs[(random.next_u64() % 2) as usize].push(key(slot));
            }
            for run in &mut runs {
                run.sort_unstable();
                run.push(u64::MAX);
            }
            let mut all: Vec<u64> = (0..length).map(key).collect();
            all.sort_unstable();
            let position = |slot: usize| [sorted.x[slot], sorted.y[slot], sorted.z[slot]];
            let expected: Vec<u32> = all
                .iter()
                .map(|&key| key as u32 as usize)
                .filter(|&slot| near.may_reach(position(slot)))
                .map(|slot| sorted.id[slot])
                .collect();
            for &key in &all {
                let slot = key as u32 as usize;
                let neighbour = queries.clone().any(|s| {
                    super::super::are_neighbours(position(s), position(slot), radius_squared)
                });
                if neighbour {
                    assert!(near.may_reach(position(slot)), "a neighbour dropped");
                }
                dropped += !near.may_reach(position(slot)) as usize;
                reached += near.may_reach(position(slot)) as usize;
            }
            for scan in Scan::available() {
                // Storage of a longer gather, reused: lanes past the candidates would be kept.
                let mut by_id = SortedParticles {
                    x: vec![0.25; 3 * count],
                    y: vec![0.25; 3 * count],
                    z: vec![0.25; 3 * count],
                    id: vec![5; 3 * count],
                    keys: vec![9; 2 * count],
                };
                let kept = by_id.gather_merged(scan, &sorted, [&runs[0], &runs[1]], &near);
                assert_eq!(
                    &by_id.id[..kept],
                    &expected[..],
                    "{scan:?}, {length} candidates"
                );
                let positions: Vec<[f32; 3]> = (0..kept)
                    .map(|k| [by_id.x[k], by_id.y[k], by_id.z[k]])
                    .collect();
                let slots = all.iter().map(|&key| key as u32 as usize);
                let expected_positions: Vec<[f32; 3]> = slots
                    .filter(|&slot| near.may_reach(position(slot)))
                    .map(position)
                    .collect();
                assert_eq!(
                    positions, expected_positions,
                    "{scan:?}, {length} candidates"
                );
                assert!(by_id.padded_len() >= kept + Scan::OVERHANG);
                assert!(by_id.id[kept..kept + Scan::OVERHANG] == [u32::MAX; Scan::OVERHANG]);
            }
        }
        assert!(
            dropped > 100 && reached > 100,
            "{dropped} dropped, {reached} kept"
        );
        // Off the lattice and far from the origin, where every difference rounds: candidates
        // within a few ulps of the radius from a query are kept wherever the predicate holds.
        let radius = 0.0166f32;
        let mut boundary = 0;
        for _ in 0..2000 {
            let mut draw = |scale: f64| (1000.3 + (random.next_f64() - 0.5) * scale) as f32;
            let points: Vec<[f32; 3]> = (0..4)
                .map(|_| [draw(0.01), draw(0.01), draw(0.01)])
                .collect();
            let box_of = SortedParticles {
                x: points.iter().map(|p| p[0]).collect(),
                y: points.iter().map(|p| p[1]).collect(),
                z: points.iter().map(|p| p[2]).collect(),
                id: vec![0; 4],
                keys: Vec::new(),
            };
            let near = NearBox::of(&box_of, 0..4, radius * radius);
            let query = points[(random.next_u64() % 4) as usize];
            let direction: [f64; 3] = std::array::from_fn(|_| random.next_f64() - 0.5);
            let length = direction.iter().map(|d| d * d).sum::<f64>().sqrt();
            let stretch = radius as f64 * (1.0 + (random.next_f64() - 0.5) * 1e-6) / length;
            let candidate: [f32; 3] =
                std::array::from_fn(|k| (query[k] as f64 + direction[k] * stretch) as f32);
            if super::super::are_neighbours(query, candidate, radius * radius) {
                boundary += 1;
                assert!(near.may_reach(candidate), "{query:?} reaches {candidate:?}");
            }
        }
        assert!(boundary > 500, "{boundary} pairs at the radius");
    }

    /// Every sort this processor has puts distinct ids of every length in ascending order,
    /// ids near `u32::MAX` and near the sign bit included, across the rank sort's longest.
    #[test]
    fn every_sort_orders_distinct_ids_of_every_length() {
        let mut random = SplitMix64::new(17);
        let mut scans = vec![Scan::Scalar];
        if Scan::detect() != Scan::Scalar {
            scans.push(Scan::detect());
        }
        for length in 0..=Scan::RANK_SORT_LONGEST + 20 {
            // Several lists of each length the network sorts, one of each longer length.
            let trials = if length <= Scan::NETWORK_SORT_LONGEST + 8 {
                40
            } else {
                1
            };
            for _ in 0..trials {
                let mut values: Vec<u32> = Vec::new();
                while values.len() < length {
                    let value = match random.next_u64() % 8 {
                        0 => u32::MAX - (random.next_u64() % 64) as u32,
                        1 => 0x8000_0000u32.wrapping_add((random.next_u64() % 64) as u32 - 32),
                        2 => (random.next_u64() % 64) as u32,
                        _ => (random.next_u64() % 1_000_000) as u32,
                    };
                    if !values.contains(&value) {
                        values.push(value);
                    }
                }
                let mut expected = values.clone();
                expected.sort_unstable();
                for &scan in &scans {
                    let mut sorted = values.clone();
                    scan.sort_distinct(&mut sorted);
                    assert_eq!(sorted, expected, "{scan:?}, length {length}");
                }
                #[cfg(target_arch = "x86_64")]
                if Scan::detect() != Scan::Scalar {
                    // The pointer form, in place and into another buffer: the list sorted, and
                    // nothing written past its 7 values of room.
                    const GUARD: u32 = 0xdead_beef;
                    let mut in_place = values.clone();
                    in_place.resize(length + 7 + 8, GUARD);
                    let mut into = vec![GUARD; length + 7 + 8];
                    // SAFETY: AVX2 is present (detected); both buffers have the room.
                    unsafe {
                        let list = in_place.as_mut_ptr();
                        sort_distinct_avx2_into(list, length, list);
                        sort_distinct_avx2_into(values.as_ptr(), length, into.as_mut_ptr());
                    }
                    for buffer in [&in_place, &into] {
                        assert_eq!(buffer[..length], expected[..], "length {length}");
                        assert!(buffer[length + 7..].iter().all(|&v| v == GUARD));
                    }
                }
            }
        }
    }

    /// Every scan this processor has decides exactly as the predicate, on runs of every
    /// length with ties at the bound and the query itself among the candidates.
    #[test]
    fn every_scan_agrees_with_the_predicate() {
        let mut random = SplitMix64::new(9);
        let q = 1.0 / 64.0;
        let scans = Scan::available();
        for length in 0..40usize {
            let sorted = lattice_particles(&mut random, length, 16.0 * q, |i| i * 3);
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

    /// Several runs in one call find what the scalar scan finds run by run, one list after
    /// the other, for every scan: empty runs, runs of a whole vector and of a partial one, and
    /// runs that are not adjacent.
    /// A cell's queries pushed together (with AVX2, two at a time, an odd one alone) give the
    /// lists that the scalar scan and sort give, query by query, for one to seven queries.
    #[test]
    fn every_scan_pushes_a_cells_lists_as_the_scalar_scan_does() {
        let mut random = SplitMix64::new(9);
        let n = 240;
        let sorted = lattice_particles(&mut random, n, 10.0 / 64.0, |i| (i * 37 + 5) % 1000);
        let runs = [(0, 13), (20, 20), (25, 71), (90, 133), (200, 240)];
        let candidates = runs.iter().map(|(begin, end)| end - begin).sum();
        let radius_squared = 0.0078125;
        for queries in 1..=7 {
            let first = 30;
            let mut expected = TaskLists {
                first_slot: first,
                counts: Vec::new(),
                ids: Vec::new(),
                second: Vec::new(),
            };
            for s in first..first + queries {
                let query = Query {
                    position: [sorted.x[s], sorted.y[s], sorted.z[s]],
                    id: sorted.id[s],
                    radius_squared,
                };
                expected.push_scanned(Scan::Scalar, &sorted, &runs, candidates, &query);
            }
            assert!(
                expected.ids.len() > 2 * queries,
                "the test must find neighbours"
            );
            // The same candidates ordered by id, as a dense cell's block: lists found in order.
            let mut keys: Vec<u64> = runs
                .iter()
                .flat_map(|&(begin, end)| begin..end)
                .map(|slot| (sorted.id[slot] as u64) << 32 | slot as u64)
                .collect();
            keys.sort_unstable();
            keys.push(u64::MAX);
            let mut by_id = SortedParticles::default();
            by_id.gather_merged(
                Scan::Scalar,
                &sorted,
                [&keys, &[u64::MAX]],
                &NearBox::everything(),
            );
            for scan in Scan::available() {
                for ordered in [false, true] {
                    let mut lists = TaskLists {
                        first_slot: first,
                        counts: vec![7],
                        ids: vec![1, 2, 3],
                        second: vec![4],
                    };
                    lists.restart(first);
                    let (searched, searched_runs) = if ordered {
                        (&by_id, &[(0, candidates)][..])
                    } else {
                        (&sorted, &runs[..])
                    };
                    lists.push_cell(
                        scan,
                        &CellQueries {
                            queried: &sorted,
                            searched,
                            runs: searched_runs,
                            candidates,
                            ordered,
                            queries: first..first + queries,
                            radius_squared,
                        },
                    );
                    let case = format!("{scan:?}, {queries} queries, ordered {ordered}");
                    assert_eq!(lists.counts, expected.counts, "{case}");
                    assert_eq!(lists.ids, expected.ids, "{case}");
                }
            }
        }
    }

    #[test]
    fn every_scan_of_several_runs_concatenates_the_runs() {
        let mut random = SplitMix64::new(4);
        let n = 200;
        let sorted = lattice_particles(&mut random, n, 12.0 / 64.0, |i| i * 7 + 1);
        let query = Query {
            position: [0.09375, 0.09375, 0.09375],
            id: 8,
            radius_squared: 0.0078125,
        };
        let runs = [
            (0, 5),
            (5, 5),
            (10, 26),
            (30, 47),
            (47, 80),
            (100, 117),
            (199, 200),
        ];
        let mut expected = Vec::new();
        for &(begin, end) in &runs {
            let mut out = vec![0u32; end - begin + Scan::OVERHANG];
            // SAFETY: `out` has room for the run and the overhang.
            let found = unsafe { Scan::Scalar.run(&sorted, begin..end, &query, out.as_mut_ptr()) };
            expected.extend_from_slice(&out[..found]);
        }
        assert!(expected.len() > 10, "the test must find neighbours");
        for scan in Scan::available() {
            let mut out = vec![0u32; n + Scan::OVERHANG];
            // SAFETY: `out` has room for every run and the overhang.
            let found = unsafe { scan.runs(&sorted, &runs, &query, out.as_mut_ptr()) };
            assert_eq!(&out[..found], &expected[..], "{scan:?}");
        }
    }
}
