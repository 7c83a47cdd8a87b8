//! CSR neighbour lists by particle id, and their comparison (docs/design.md contract 2).
//!
//! Every finder returns [`NeighbourLists`]: `offsets[n + 1]` and `ids[]`, each particle's ids
//! sorted ascending, so that the CPU SPH sums run in one order whatever finder fed them.
//! [`compare`] reports which ids are missing and which are extra for the first differing
//! particles, and the totals; "identical" is the only passing outcome.

use rayon::prelude::*;
use serde::Serialize;

/// Neighbour lists in compressed sparse rows, indexed by particle id.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct NeighbourLists {
    /// `offsets[i]..offsets[i + 1]` is the range of `ids` holding particle `i`'s neighbours.
    pub offsets: Vec<u32>,
    /// Neighbour ids, each particle's run sorted ascending, never containing the particle.
    pub ids: Vec<u32>,
}

/// The most ordered pairs CSR lists hold: their offsets are 32-bit.
pub const MAX_PAIRS: u64 = u32::MAX as u64;

/// Refuses, before any list is made, a search whose lists would not fit 32-bit offsets or
/// this machine's memory, naming the count and the limit. Bounds come first, from cell
/// occupancies (a parallel sort of the cells): an upper bound (every pair of particles in
/// neighbouring cells of side `h`) that clears most searches at once, and a lower bound (every
/// pair sharing a cell of side below `h/√3`, which are all neighbours) that refuses dense
/// clumps and coincident points at once. Only between the two are the pairs counted exactly.
pub fn refuse_too_many_pairs(
    input: &super::SearchInput,
    source: &str,
) -> Result<(), crate::error::InputError> {
    // A finder holds its lists about twice while it builds them (its own buffers, the CSR).
    let bytes_per_pair = 2 * size_of::<u32>() as u64;
    let memory = available_memory();
    let limit = memory.map_or(MAX_PAIRS, |bytes| MAX_PAIRS.min(bytes / bytes_per_pair));
    let bounds = PairBounds::of(input);
    if bounds.upper <= limit {
        return Ok(());
    }
    let (pairs, at_least) = if bounds.lower > limit {
        (bounds.lower, "at least ")
    } else {
        (super::UniformGrid::default().count_pairs(input), "")
    };
    let refuse = |limit: String| {
        crate::error::InputError::new(
            source,
            "",
            format!(
                "{at_least}{pairs} ordered neighbour pairs within radius {}: more than {limit}; use a smaller radius or fewer points",
                input.support_radius
            ),
        )
    };
    if pairs > MAX_PAIRS {
        return Err(refuse(format!(
            "the {MAX_PAIRS} that 32-bit list offsets hold"
        )));
    }
    let needed = pairs * bytes_per_pair;
    if let Some(available) = memory
        && needed > available
    {
        return Err(refuse(format!(
            "this machine's free memory holds ({needed} bytes needed, {available} available)"
        )));
    }
    Ok(())
}

/// Bounds on the number of ordered neighbour pairs of a search, from cell occupancies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PairBounds {
    /// Pairs that share a cell of side `h / 1.75` (diagonal below `h`): all neighbours.
    pub lower: u64,
    /// Pairs in the same or adjacent cells of side `h`: every neighbour pair is among them.
    pub upper: u64,
}

impl PairBounds {
    /// The bounds for `input`, in O(n log n) time (a parallel sort of the particles' cells)
    /// and O(n) memory (for a plain search; with the extensions, 0 and every pair of a
    /// searching particle).
    pub fn of(input: &super::SearchInput) -> Self {
        if !input.is_plain() {
            // Pairs through a periodic box's sides are not in the cells below: with the
            // extensions the only sure bound is every searching particle against every other.
            let n = input.positions.len() as u64;
            return Self {
                lower: 0,
                upper: (input.searching as u64).saturating_mul(n.saturating_sub(1)),
            };
        }
        let h = input.support_radius as f64;
        let lower = occupied_cells(input.positions, h / 1.75)
            .par_iter()
            .map(|&(_, m)| m.saturating_mul(m - 1))
            .reduce(|| 0, u64::saturating_add);
        let cells = occupied_cells(input.positions, h);
        // Cells are in (x, y, z) order, so the three cells (x + dx, y + dy, z - 1 ..= z + 1)
        // of each of the nine (dx, dy) offsets are consecutive there, and where they begin
        // ascends with the cell: each chunk of cells walks one cursor per offset forward.
        let upper = cells
            .par_chunks(4096)
            .map(|chunk| {
                let offsets = [-1i64, 0, 1];
                let [x, y, z] = chunk[0].0;
                let mut cursors: [usize; 9] = std::array::from_fn(|k| {
                    let first = [x + offsets[k / 3], y + offsets[k % 3], z - 1];
                    cells.partition_point(|(key, _)| *key < first)
                });
                let mut sum = 0u64;
                for &([x, y, z], count) in chunk {
                    let mut around = 0u64;
                    for (k, cursor) in cursors.iter_mut().enumerate() {
                        let (dx, dy) = (offsets[k / 3], offsets[k % 3]);
                        let (first, last) = ([x + dx, y + dy, z - 1], [x + dx, y + dy, z + 1]);
                        while *cursor < cells.len() && cells[*cursor].0 < first {
                            *cursor += 1;
                        }
                        around += cells[*cursor..]
                            .iter()
                            .take(3)
                            .take_while(|(key, _)| *key <= last)
                            .map(|&(_, m)| m)
                            .sum::<u64>();
                    }
                    // Every particle of the cell with every other particle around it.
                    sum = sum.saturating_add(count.saturating_mul(around - 1));
                }
                sum
            })
            .reduce(|| 0, u64::saturating_add);
        Self { lower, upper }
    }
}

/// The occupied cells of side `side` and their particle counts, in (x, y, z) order: the
/// particles' cells sorted, in parallel, and counted run by run.
fn occupied_cells(positions: &[[f32; 3]], side: f64) -> Vec<([i64; 3], u64)> {
    let mut keys: Vec<[i64; 3]> = positions
        .par_iter()
        .map(|p| p.map(|v| (v as f64 / side).floor() as i64))
        .collect();
    keys.par_sort_unstable();
    keys.chunk_by(|a, b| a == b)
        .map(|run| (run[0], run.len() as u64))
        .collect()
}

/// Memory available to new allocations (Linux `MemAvailable`), when the system says.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kilobytes: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kilobytes * 1024)
}

/// Particles per parallel task when lists are built by [`NeighbourLists::from_queries`].
const QUERY_CHUNK: usize = 512;

impl NeighbourLists {
    /// Builds lists by running `query(i, out)` for every particle `i` in parallel; `query`
    /// appends particle `i`'s neighbour ids to `out` in any order, and they are sorted here.
    pub fn from_queries<F>(particles: usize, query: F) -> Self
    where
        F: Fn(usize, &mut Vec<u32>) + Sync,
    {
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..particles.div_ceil(QUERY_CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let start = chunk * QUERY_CHUNK;
                let end = (start + QUERY_CHUNK).min(particles);
                let mut counts = Vec::with_capacity(end - start);
                let mut ids = Vec::with_capacity((end - start) * 32);
                for i in start..end {
                    let before = ids.len();
                    query(i, &mut ids);
                    ids[before..].sort_unstable();
                    counts.push((ids.len() - before) as u32);
                }
                (counts, ids)
            })
            .collect();
        let total: usize = chunks.iter().map(|(_, ids)| ids.len()).sum();
        assert!(
            total <= u32::MAX as usize,
            "{total} neighbour pairs do not fit 32-bit offsets"
        );
        let mut offsets = Vec::with_capacity(particles + 1);
        let mut ids = Vec::with_capacity(total);
        offsets.push(0u32);
        let mut running = 0u32;
        for (chunk_counts, chunk_ids) in chunks {
            for count in chunk_counts {
                running += count;
                offsets.push(running);
            }
            ids.extend_from_slice(&chunk_ids);
        }
        Self { offsets, ids }
    }

    /// Builds lists whose lengths are known first: particle `i` has `counts[i]` neighbours,
    /// which `fill(i, out)` writes into `out` (exactly that long) in any order; they are sorted
    /// here. The ids are one allocation, written in place in parallel, with no chunk to join.
    pub fn from_counts<F>(counts: &[u32], fill: F) -> Self
    where
        F: Fn(usize, &mut [u32]) + Sync,
    {
        let mut offsets = Vec::with_capacity(counts.len() + 1);
        offsets.push(0u32);
        let mut running = 0u64;
        for &count in counts {
            running += count as u64;
            assert!(
                running <= u32::MAX as u64,
                "{running} neighbour pairs do not fit 32-bit offsets"
            );
            offsets.push(running as u32);
        }
        let mut ids = vec![0u32; running as usize];
        let mut pieces = Vec::with_capacity(counts.len().div_ceil(QUERY_CHUNK));
        let mut rest = ids.as_mut_slice();
        for start in (0..counts.len()).step_by(QUERY_CHUNK) {
            let end = (start + QUERY_CHUNK).min(counts.len());
            let (piece, tail) = rest.split_at_mut((offsets[end] - offsets[start]) as usize);
            pieces.push((start, end, piece));
            rest = tail;
        }
        pieces.into_par_iter().for_each(|(start, end, piece)| {
            let base = offsets[start];
            for i in start..end {
                let out =
                    &mut piece[(offsets[i] - base) as usize..(offsets[i + 1] - base) as usize];
                fill(i, out);
                out.sort_unstable();
            }
        });
        Self { offsets, ids }
    }

    /// Builds lists from one unsorted list per particle (for finders that gather otherwise).
    pub fn from_unsorted(mut lists: Vec<Vec<u32>>) -> Self {
        lists.par_iter_mut().for_each(|list| list.sort_unstable());
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        offsets.push(0u32);
        let mut running = 0u32;
        for list in &lists {
            running = u32::try_from(list.len())
                .ok()
                .and_then(|length| running.checked_add(length))
                .expect("neighbour pairs do not fit 32-bit offsets");
            offsets.push(running);
        }
        Self {
            offsets,
            ids: lists.concat(),
        }
    }

    /// Makes these the lists of no particles, keeping the storage.
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.offsets.push(0);
        self.ids.clear();
    }

    /// Number of particles.
    pub fn particles(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Particle `i`'s neighbour ids, ascending.
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.ids[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Total length of all lists: ordered pairs `(i, j)`, `j != i`.
    pub fn pairs(&self) -> u64 {
        self.ids.len() as u64
    }

    /// The longest list.
    pub fn max_neighbours(&self) -> u32 {
        self.offsets
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    }

    /// Checks the CSR invariants: offsets monotone and ending at `ids.len()`, every run sorted
    /// strictly ascending, in range, and free of the particle itself.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.particles();
        if self.offsets.first() != Some(&0) {
            return Err("offsets must start at 0".into());
        }
        if *self.offsets.last().unwrap() as usize != self.ids.len() {
            return Err("last offset must equal the number of ids".into());
        }
        for i in 0..n {
            if self.offsets[i + 1] < self.offsets[i] {
                return Err(format!("offsets decrease at particle {i}"));
            }
            let list = self.neighbours(i);
            if list.windows(2).any(|w| w[0] >= w[1]) {
                return Err(format!("particle {i}: ids not strictly ascending"));
            }
            if list.iter().any(|&j| j as usize >= n || j as usize == i) {
                return Err(format!(
                    "particle {i}: an id is out of range or the particle itself"
                ));
            }
        }
        Ok(())
    }
}

/// How one particle's list differs from the reference.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ParticleDifference {
    /// The particle id.
    pub id: u32,
    /// Ids the reference has and the candidate lacks.
    pub missing: Vec<u32>,
    /// Ids the candidate has and the reference lacks.
    pub extra: Vec<u32>,
}

/// The outcome of comparing a candidate's lists with the reference's.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Comparison {
    /// Total missing ids over all particles.
    pub missing: u64,
    /// Total extra ids over all particles.
    pub extra: u64,
    /// Number of particles whose lists differ.
    pub differing_particles: u64,
    /// The first differing particles (by id), at most [`MAX_REPORTED_DIFFERENCES`].
    pub first_differences: Vec<ParticleDifference>,
    /// Set when the two lists cover different particle counts.
    pub particle_count_mismatch: Option<(usize, usize)>,
}

/// How many differing particles a comparison lists in full.
pub const MAX_REPORTED_DIFFERENCES: usize = 10;

impl Comparison {
    /// True only when the candidate's lists equal the reference's exactly.
    pub fn identical(&self) -> bool {
        self.missing == 0
            && self.extra == 0
            && self.differing_particles == 0
            && self.particle_count_mismatch.is_none()
    }
}

/// Compares `candidate` with `reference`, particle by particle.
pub fn compare(reference: &NeighbourLists, candidate: &NeighbourLists) -> Comparison {
    if reference.particles() != candidate.particles() {
        return Comparison {
            missing: reference.pairs(),
            extra: candidate.pairs(),
            differing_particles: reference.particles().max(candidate.particles()) as u64,
            first_differences: Vec::new(),
            particle_count_mismatch: Some((reference.particles(), candidate.particles())),
        };
    }
    let differences: Vec<ParticleDifference> = (0..reference.particles())
        .into_par_iter()
        .filter_map(|i| {
            let expected = reference.neighbours(i);
            let found = candidate.neighbours(i);
            if expected == found {
                return None;
            }
            let (missing, extra) = sorted_difference(expected, found);
            Some(ParticleDifference {
                id: i as u32,
                missing,
                extra,
            })
        })
        .collect();
    Comparison {
        missing: differences.iter().map(|d| d.missing.len() as u64).sum(),
        extra: differences.iter().map(|d| d.extra.len() as u64).sum(),
        differing_particles: differences.len() as u64,
        first_differences: differences
            .into_iter()
            .take(MAX_REPORTED_DIFFERENCES)
            .collect(),
        particle_count_mismatch: None,
    }
}

/// Elements of `expected` not in `found`, and of `found` not in `expected`, for runs that are
/// each sorted ascending (a candidate that breaks the order still gets an answer, not a panic).
pub fn sorted_difference(expected: &[u32], found: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut expected = expected.to_vec();
    let mut found = found.to_vec();
    expected.sort_unstable();
    found.sort_unstable();
    let (mut missing, mut extra) = (Vec::new(), Vec::new());
    let (mut a, mut b) = (0, 0);
    while a < expected.len() || b < found.len() {
        match (expected.get(a), found.get(b)) {
            (Some(x), Some(y)) if x == y => {
                a += 1;
                b += 1;
            }
            (Some(x), Some(y)) if x < y => {
                missing.push(*x);
                a += 1;
            }
            (Some(_), Some(y)) => {
                extra.push(*y);
                b += 1;
            }
            (Some(x), None) => {
                missing.push(*x);
                a += 1;
            }
            (None, Some(y)) => {
                extra.push(*y);
                b += 1;
            }
            (None, None) => unreachable!(),
        }
    }
    (missing, extra)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_of_known_lengths_equal_lists_gathered_per_query() {
        // Lengths across chunk boundaries, empty lists among them, neighbours in any order.
        let mut random = crate::rng::SplitMix64::new(5);
        let lists: Vec<Vec<u32>> = (0..3 * QUERY_CHUNK + 7)
            .map(|i| {
                let length = if i % 5 == 0 {
                    0
                } else {
                    random.next_u64() % 40
                };
                (0..length)
                    .map(|_| (random.next_u64() % 10_000) as u32)
                    .collect()
            })
            .collect();
        let counts: Vec<u32> = lists.iter().map(|list| list.len() as u32).collect();
        let known = NeighbourLists::from_counts(&counts, |i, out| out.copy_from_slice(&lists[i]));
        let gathered = NeighbourLists::from_queries(lists.len(), |i, out| out.extend(&lists[i]));
        assert_eq!(known, gathered);
        assert_eq!(known.pairs(), counts.iter().map(|&c| c as u64).sum::<u64>());
        assert!(known.neighbours(1).is_sorted());
        assert_eq!(NeighbourLists::from_counts(&[], |_, _| {}).particles(), 0);
    }

    #[test]
    fn pair_bounds_hold_the_exact_count_between_them() {
        let mut random = crate::rng::SplitMix64::new(3);
        let radius = 0.1f32;
        for (n, side) in [(2000usize, 0.5f64), (3000, 0.2), (500, 0.05)] {
            let points: Vec<[f64; 3]> = (0..n)
                .map(|_| std::array::from_fn(|_| random.next_f64() * side))
                .collect();
            let (lattice, positions) =
                crate::lattice::Lattice::anchor_points(radius, &points, "test").unwrap();
            let input = crate::neighbours::SearchInput::new(&positions, lattice, radius);
            let exact = crate::neighbours::UniformGrid::default().count_pairs(&input);
            let bounds = PairBounds::of(&input);
            assert!(
                bounds.lower <= exact && exact <= bounds.upper,
                "{n} in {side}: {bounds:?} against {exact}"
            );
            assert!(bounds.lower > 0 || side > 0.1);
        }
        let same = vec![[0.25f32; 3]; 100];
        let lattice = crate::lattice::Lattice::anchor_points(radius, &[[0.0; 3]], "t")
            .unwrap()
            .0;
        let input = crate::neighbours::SearchInput::new(&same, lattice, radius);
        let bounds = PairBounds::of(&input);
        assert_eq!((bounds.lower, bounds.upper), (9900, 9900));
    }

    /// The bounds as first written: cells counted in hash maps, and the 27 cells around
    /// each looked up one by one.
    fn bounds_by_hash_maps(positions: &[[f32; 3]], h: f64) -> (u64, u64) {
        let occupancy = |side: f64| {
            let mut cells = std::collections::HashMap::<[i64; 3], u64>::new();
            for p in positions {
                *cells
                    .entry(p.map(|v| (v as f64 / side).floor() as i64))
                    .or_insert(0) += 1;
            }
            cells
        };
        let lower = occupancy(h / 1.75).values().map(|&m| m * (m - 1)).sum();
        let cells = occupancy(h);
        let mut upper = 0;
        for (key, &count) in &cells {
            let mut around = 0;
            for d in 0..27i64 {
                let neighbour = [
                    key[0] + d % 3 - 1,
                    key[1] + d / 3 % 3 - 1,
                    key[2] + d / 9 - 1,
                ];
                around += cells.get(&neighbour).copied().unwrap_or(0);
            }
            upper += count * (around - 1);
        }
        (lower, upper)
    }

    /// The sorted cells with their cursors give the bounds that hash maps give, on clouds
    /// from one chunk of cells to many, sparse and clumped.
    #[test]
    fn pair_bounds_are_those_of_hash_maps() {
        let mut random = crate::rng::SplitMix64::new(11);
        let radius = 0.05f32;
        for (n, side, clump) in [
            (300usize, 0.3f64, 0.0),
            (20_000, 1.0, 0.0),
            (20_000, 4.0, 0.9),
        ] {
            let points: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    let scale = if random.next_f64() < clump {
                        0.05
                    } else {
                        side
                    };
                    std::array::from_fn(|_| random.next_f64() * scale)
                })
                .collect();
            let (lattice, positions) =
                crate::lattice::Lattice::anchor_points(radius, &points, "test").unwrap();
            let input = crate::neighbours::SearchInput::new(&positions, lattice, radius);
            let bounds = PairBounds::of(&input);
            assert_eq!(
                (bounds.lower, bounds.upper),
                bounds_by_hash_maps(&positions, radius as f64),
                "{n} points in {side}"
            );
        }
    }

    fn lists(rows: &[&[u32]]) -> NeighbourLists {
        NeighbourLists::from_unsorted(rows.iter().map(|r| r.to_vec()).collect())
    }

    #[test]
    fn comparison_names_missing_and_extra_ids() {
        let reference = lists(&[&[1, 2], &[0], &[0]]);
        let candidate = lists(&[&[2, 1], &[0, 2], &[]]);
        let comparison = compare(&reference, &candidate);
        assert!(!comparison.identical());
        assert_eq!(comparison.missing, 1);
        assert_eq!(comparison.extra, 1);
        assert_eq!(comparison.differing_particles, 2);
        assert_eq!(
            comparison.first_differences,
            vec![
                ParticleDifference {
                    id: 1,
                    missing: vec![],
                    extra: vec![2]
                },
                ParticleDifference {
                    id: 2,
                    missing: vec![0],
                    extra: vec![]
                },
            ]
        );
        assert!(compare(&reference, &reference).identical());
    }

    #[test]
    fn lists_validate_their_invariants() {
        assert!(lists(&[&[1], &[0]]).validate().is_ok());
        assert!(lists(&[&[0], &[0]]).validate().is_err());
        assert!(lists(&[&[5], &[0]]).validate().is_err());
        let built = NeighbourLists::from_queries(1500, |i, out| {
            out.extend([(i + 2) % 1500, (i + 1) % 1500].map(|j| j as u32))
        });
        assert!(built.validate().is_ok());
        assert_eq!(built.neighbours(1499), &[0, 1]);
        assert_eq!(built.pairs(), 3000);
    }
}
