//! `cpu-octree`: an octree adapted to the particles, after Fernández-Fernández et al. 2022
//! (TreeNSearch), written anew. Particles are sorted along a Morton curve of their lattice
//! cells (a counting sort into about one bucket per particle by the codes' top bits, then each
//! bucket by whole codes) and packed as the grid packs them; the tree splits a node into its
//! eight octants until it holds at most `leaf_size` particles, so leaves are small where the
//! fluid is dense and large in sparse spray. Nodes are stored depth first with their subtree
//! sizes, so the traversal is stackless as the paper's quadtree is: a node that cannot reach
//! the query box is skipped by its miss link (`index + size`). A few consecutive leaves close
//! together walk the tree once, for the leaves within `h` of their joint box, and each keeps
//! those within `h` of its own; its particles, taken four at a time, then skip the candidate
//! leaves whose box is farther than `h` from all four, and scan the rest with the exact
//! predicate, eight or sixteen candidates at a time and two queries at once (the grid's scan).
//! Lists are assembled by id as the grid's are.

use rayon::prelude::*;

use super::grid::counting_sort;
use super::phases::PhaseClock;
use super::scan::{CellQueries, Scan, SortedParticles, TaskPool, lists_by_id};
use super::{NeighbourFinder, NeighbourLists, SearchInput};
use crate::error::Error;

/// Bits of a Morton code per axis.
const BITS: u32 = 21;

/// The most top bits of the Morton codes the counting sort buckets by (a bucket table of 16M
/// entries at the most).
const MAX_BUCKET_BITS: u32 = 24;

/// The most consecutive leaves that walk the tree together.
const WALK_LEAVES: usize = 8;

/// The widest joint box of leaves that walk the tree together, in support radii along each axis.
const WALK_EXTENT: f32 = 2.0;

/// Subtrees with more particles than this are built in parallel.
const PARALLEL_BUILD: usize = 16_384;

/// Particles per parallel task of the query phase (whole leaves).
const PARTICLES_PER_TASK: usize = 512;

/// Box tests are widened by this relative margin, so that rounding in them never prunes a
/// pair that the exact predicate would keep.
const PRUNING_MARGIN: f32 = 1e-5;

/// Queries of a leaf scanned together: they share the candidate leaves that any of them is
/// near, and each vector of those candidates is loaded once for two of them. Measured on
/// 262,144 points, 1 thread, leaves of 64: 2 gave 70.3 / 180.8 ms (lattice / splash), 4 gave
/// 73.1 / 172.0, 8 gave 79.9 / 169.7, 16 gave 87.0 / 169.3.
const GROUP: usize = 4;

/// One node: its particles' tight box, their slots, and its subtree's size.
#[derive(Debug, Clone, Copy)]
struct Node {
    low: [f32; 3],
    high: [f32; 3],
    begin: u32,
    end: u32,
    /// Nodes in the subtree, itself included: the next node outside it is `index + size`.
    size: u32,
}

impl Node {
    fn is_leaf(&self) -> bool {
        self.size == 1
    }

    /// Whether the box lies wholly outside `[low, high]` along some axis.
    #[inline(always)]
    fn outside(&self, low: &[f32; 3], high: &[f32; 3]) -> bool {
        (0..3).any(|k| self.low[k] > high[k] || self.high[k] < low[k])
    }
}

/// The adaptive octree finder; keeps its buffers between calls.
#[derive(Debug)]
pub struct Octree {
    leaf_size: usize,
    keys: Vec<(u64, u32)>,
    codes: Vec<u64>,
    buckets: Vec<u64>,
    bucket_start: Vec<u32>,
    sorted: SortedParticles,
    nodes: Vec<Node>,
    tasks: TaskPool,
    clock: PhaseClock,
}

/// The largest leaf of `cpu-octree` at its defaults, in particles: 64. A node splits into
/// eight, so on the held-out lattices a limit of 32 split nodes of about 35 particles into
/// leaves of about 4, where any limit from 48 to 128 kept them (commit 34c553c: 64 was never
/// slower than 32, 96 lost the splash). The registry's `leaf_size` and the Python module's
/// octree both take it.
pub const DEFAULT_LEAF_SIZE: usize = 64;

impl Octree {
    /// An octree whose leaves hold at most `leaf_size` particles (at least 1).
    pub fn new(leaf_size: usize) -> Self {
        Self {
            leaf_size: leaf_size.max(1),
            keys: Vec::new(),
            codes: Vec::new(),
            buckets: Vec::new(),
            bucket_start: Vec::new(),
            sorted: SortedParticles::default(),
            nodes: Vec::new(),
            tasks: TaskPool::default(),
            clock: PhaseClock::default(),
        }
    }

    /// The largest number of particles a leaf holds.
    pub fn leaf_size(&self) -> usize {
        self.leaf_size
    }

    /// Sorts the particles along the Morton curve of their lattice coordinates.
    fn sort(&mut self, input: &SearchInput) {
        // `x / q` is an exact integer (q is a power of two); cells are coarsened only when
        // the cloud spans more than 2^21 lattice steps.
        let n = input.positions.len();
        let inverse_spacing = 1.0 / input.lattice.spacing;
        // Below 2^24: an exact u32.
        let steps = |p: &[f32; 3], k: usize| (p[k] * inverse_spacing) as u32;
        let largest = input
            .positions
            .par_iter()
            .map(|p| steps(p, 0).max(steps(p, 1)).max(steps(p, 2)))
            .max()
            .unwrap_or(0);
        let shift = (32 - largest.leading_zeros()).saturating_sub(BITS);
        // A counting sort by the codes' top bits, about one bucket per particle, leaves each
        // bucket's few particles to sort by their whole codes. Codes have at most three bits
        // for each bit of the largest step.
        let used_bits = 3 * (32 - (largest >> shift).leading_zeros());
        let bucket_bits = used_bits.min(
            n.next_power_of_two()
                .trailing_zeros()
                .clamp(1, MAX_BUCKET_BITS),
        );
        let low_bits = used_bits - bucket_bits;
        input
            .positions
            .par_iter()
            .map(|p| {
                let code = (0..3).fold(0u64, |code, k| code | spread(steps(p, k) >> shift) << k);
                (code, code >> low_bits)
            })
            .unzip_into_vecs(&mut self.codes, &mut self.buckets);
        let mut order = std::mem::take(&mut self.sorted.id);
        order.clear();
        counting_sort(
            &self.buckets,
            1 << bucket_bits,
            &mut self.bucket_start,
            &mut order,
        );
        let codes = &self.codes;
        self.keys.clear();
        self.keys
            .par_extend(order.par_iter().map(|&id| (codes[id as usize], id)));
        self.keys
            .par_chunk_by_mut(|a, b| a.0 >> low_bits == b.0 >> low_bits)
            .for_each(|bucket| {
                if bucket.len() > 1 {
                    bucket.sort_unstable();
                }
            });
        self.codes.clear();
        self.codes
            .par_extend(self.keys.par_iter().map(|&(code, _)| code));
        order.clear();
        order.par_extend(self.keys.par_iter().map(|&(_, id)| id));
        self.sorted.gather(input.positions, order);
    }

    /// Builds the nodes over the sorted particles, depth first.
    fn build(&mut self) {
        let n = self.codes.len();
        let context = Build {
            codes: &self.codes,
            sorted: &self.sorted,
            leaf_size: self.leaf_size,
        };
        self.nodes = context.subtree(0, n, 0);
    }
}

/// What the recursive build reads.
struct Build<'a> {
    codes: &'a [u64],
    sorted: &'a SortedParticles,
    leaf_size: usize,
}

impl Build<'_> {
    /// The nodes of the subtree over slots `begin..end`, whose codes agree above `level`
    /// (3 bits a level, from the top), depth first.
    fn subtree(&self, begin: usize, end: usize, mut level: u32) -> Vec<Node> {
        let codes = &self.codes[begin..end];
        // Levels at which every particle falls in one octant add no node.
        while level < BITS && octant(codes[0], level) == octant(codes[codes.len() - 1], level) {
            level += 1;
        }
        if end - begin <= self.leaf_size || level == BITS {
            return vec![self.leaf(begin, end)];
        }
        let mut bounds = [begin; 9];
        for (child, bound) in bounds.iter_mut().enumerate().skip(1) {
            *bound = begin + codes.partition_point(|&c| octant(c, level) < child as u64);
        }
        bounds[8] = end;
        let ranges: Vec<(usize, usize)> = bounds
            .windows(2)
            .map(|w| (w[0], w[1]))
            .filter(|(b, e)| e > b)
            .collect();
        let children: Vec<Vec<Node>> = if end - begin > PARALLEL_BUILD {
            ranges
                .par_iter()
                .map(|&(b, e)| self.subtree(b, e, level + 1))
                .collect()
        } else {
            ranges
                .iter()
                .map(|&(b, e)| self.subtree(b, e, level + 1))
                .collect()
        };
        let size: usize = 1 + children.iter().map(Vec::len).sum::<usize>();
        let mut nodes = Vec::with_capacity(size);
        let mut root = Node {
            low: [f32::INFINITY; 3],
            high: [f32::NEG_INFINITY; 3],
            begin: begin as u32,
            end: end as u32,
            size: size as u32,
        };
        for child in &children {
            for k in 0..3 {
                root.low[k] = root.low[k].min(child[0].low[k]);
                root.high[k] = root.high[k].max(child[0].high[k]);
            }
        }
        nodes.push(root);
        for child in children {
            nodes.extend(child);
        }
        nodes
    }

    /// A leaf over slots `begin..end`, with its particles' tight box.
    fn leaf(&self, begin: usize, end: usize) -> Node {
        let mut node = Node {
            low: [f32::INFINITY; 3],
            high: [f32::NEG_INFINITY; 3],
            begin: begin as u32,
            end: end as u32,
            size: 1,
        };
        let axes = [&self.sorted.x, &self.sorted.y, &self.sorted.z];
        for (k, values) in axes.into_iter().enumerate() {
            for &v in &values[begin..end] {
                node.low[k] = node.low[k].min(v);
                node.high[k] = node.high[k].max(v);
            }
        }
        node
    }
}

/// How many of `leaves` (consecutive, at least one) walk the tree together: the first, and
/// those after it while their joint box spans at most `extent` along every axis and they number
/// at most [`WALK_LEAVES`]; with that joint box.
fn walk_run(nodes: &[Node], leaves: &[usize], extent: f32) -> (usize, [f32; 3], [f32; 3]) {
    let (mut low, mut high) = (nodes[leaves[0]].low, nodes[leaves[0]].high);
    let mut run = 1;
    while run < leaves.len().min(WALK_LEAVES) {
        let leaf = &nodes[leaves[run]];
        let joint_low: [f32; 3] = std::array::from_fn(|k| low[k].min(leaf.low[k]));
        let joint_high: [f32; 3] = std::array::from_fn(|k| high[k].max(leaf.high[k]));
        if (0..3).any(|k| joint_high[k] - joint_low[k] > extent) {
            break;
        }
        (low, high) = (joint_low, joint_high);
        run += 1;
    }
    (run, low, high)
}

/// Every leaf whose box meets the box `[low, high]`, in depth-first order, onto `near`: a
/// stackless walk that skips each node outside the box by its miss link.
fn leaves_near(nodes: &[Node], low: &[f32; 3], high: &[f32; 3], near: &mut Vec<Node>) {
    let mut i = 0;
    while i < nodes.len() {
        let node = nodes[i];
        if node.outside(low, high) {
            i += node.size as usize;
            continue;
        }
        if node.is_leaf() {
            near.push(node);
        }
        i += 1;
    }
}

/// The octant (3 bits) of `code` below `level`.
#[inline(always)]
fn octant(code: u64, level: u32) -> u64 {
    (code >> (3 * (BITS - 1 - level))) & 7
}

/// Bit `b` of the index moved to bit `3 b`, for every byte.
const SPREAD_BYTE: [u64; 256] = {
    let mut table = [0u64; 256];
    let mut byte = 0;
    while byte < 256 {
        let mut bit = 0;
        while bit < 8 {
            table[byte] |= ((byte as u64 >> bit) & 1) << (3 * bit);
            bit += 1;
        }
        byte += 1;
    }
    table
};

/// The 21 low bits of `v`, spread to every third bit: a table look-up a byte.
#[inline(always)]
fn spread(v: u32) -> u64 {
    SPREAD_BYTE[(v & 0xff) as usize]
        | SPREAD_BYTE[(v >> 8 & 0xff) as usize] << 24
        | SPREAD_BYTE[(v >> 16 & 0x1f) as usize] << 48
}

/// The candidate leaves of one query leaf, their boxes as packed arrays so that a particle's
/// distances to all of them are computed in one loop the compiler vectorises.
#[derive(Default)]
struct Candidates {
    low: [Vec<f32>; 3],
    high: [Vec<f32>; 3],
    slots: Vec<(usize, usize)>,
    distance_squared: Vec<f32>,
}

impl Candidates {
    fn clear(&mut self) {
        for k in 0..3 {
            self.low[k].clear();
            self.high[k].clear();
        }
        self.slots.clear();
    }

    fn push(&mut self, node: &Node) {
        for k in 0..3 {
            self.low[k].push(node.low[k]);
            self.high[k].push(node.high[k]);
        }
        self.slots.push((node.begin as usize, node.end as usize));
    }

    /// The squared distance from the nearest of `points` to every candidate's box, into
    /// `distance_squared`: one pass over the boxes a point.
    fn distances_from(&mut self, points: &[[f32; 3]]) {
        let count = self.slots.len();
        self.distance_squared.clear();
        self.distance_squared.resize(count, f32::INFINITY);
        let [low_x, low_y, low_z] = &self.low;
        let [high_x, high_y, high_z] = &self.high;
        let (low_x, low_y, low_z) = (&low_x[..count], &low_y[..count], &low_z[..count]);
        let (high_x, high_y, high_z) = (&high_x[..count], &high_y[..count], &high_z[..count]);
        let nearest = &mut self.distance_squared[..count];
        for &[x, y, z] in points {
            for c in 0..count {
                let dx = gap(low_x[c], high_x[c], x);
                let dy = gap(low_y[c], high_y[c], y);
                let dz = gap(low_z[c], high_z[c], z);
                let squared = dx * dx + dy * dy + dz * dz;
                nearest[c] = if squared < nearest[c] {
                    squared
                } else {
                    nearest[c]
                };
            }
        }
    }
}

/// How far `value` lies outside `[low, high]` (0 inside).
#[inline(always)]
fn gap(low: f32, high: f32, value: f32) -> f32 {
    let (below, above) = (low - value, value - high);
    let outside = if below > above { below } else { above };
    if outside > 0.0 { outside } else { 0.0 }
}

impl NeighbourFinder for Octree {
    fn name(&self) -> &'static str {
        "cpu-octree"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        super::find_through_into(self, input)
    }

    fn find_into(&mut self, input: &SearchInput, lists: &mut NeighbourLists) -> Result<(), Error> {
        self.clock.clear();
        input.refuse_extensions(self.name())?;
        let n = input.positions.len();
        if n == 0 {
            lists.clear();
            return Ok(());
        }
        self.clock.start();
        self.sort(input);
        self.clock.end("sort");
        self.build();
        self.clock.end("tree");
        let (nodes, sorted) = (&self.nodes, &self.sorted);
        let leaves: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i].is_leaf()).collect();
        // Consecutive leaves cover consecutive slots: a task is a run of whole leaves.
        let mut tasks_leaves: Vec<&[usize]> = Vec::new();
        let mut first = 0;
        let mut particles = 0;
        for (k, &leaf) in leaves.iter().enumerate() {
            particles += (nodes[leaf].end - nodes[leaf].begin) as usize;
            if particles >= PARTICLES_PER_TASK || k + 1 == leaves.len() {
                tasks_leaves.push(&leaves[first..=k]);
                first = k + 1;
                particles = 0;
            }
        }
        let radius_squared = input.radius_squared;
        let reach = input.support_radius * (1.0 + PRUNING_MARGIN);
        let walk_extent = WALK_EXTENT * input.support_radius;
        let pruning_bound = radius_squared * (1.0 + 4.0 * PRUNING_MARGIN);
        let scan = Scan::detect();
        let tasks = self.tasks.take(tasks_leaves.len());
        tasks_leaves
            .par_iter()
            .zip(tasks.par_iter_mut())
            // Every task a job of its own, as in cpu-grid: tasks of dense leaves cost far more.
            .with_max_len(1)
            .for_each(|(task, lists)| {
                lists.restart(nodes[task[0]].begin as usize);
                let mut candidates = Candidates::default();
                let mut runs: Vec<(usize, usize)> = Vec::new();
                let mut points: Vec<[f32; 3]> = Vec::new();
                let mut near: Vec<Node> = Vec::new();
                let mut rest: &[usize] = task;
                while !rest.is_empty() {
                    // A few consecutive leaves close together walk the tree once, for the
                    // leaves near their joint box; each then keeps those near its own.
                    let (run, low, high) = walk_run(nodes, rest, walk_extent);
                    let (walkers, after) = rest.split_at(run);
                    rest = after;
                    near.clear();
                    leaves_near(
                        nodes,
                        &low.map(|v| v - reach),
                        &high.map(|v| v + reach),
                        &mut near,
                    );
                    for &leaf in walkers {
                        let leaf = nodes[leaf];
                        let low = leaf.low.map(|v| v - reach);
                        let high = leaf.high.map(|v| v + reach);
                        candidates.clear();
                        for node in &near {
                            if !node.outside(&low, &high) {
                                candidates.push(node);
                            }
                        }
                        // `GROUP` queries at a time, sharing the leaves that any of them needs.
                        let (mut s, end) = (leaf.begin as usize, leaf.end as usize);
                        while s < end {
                            let group = (end - s).min(GROUP);
                            runs.clear();
                            points.clear();
                            points.extend(
                                (s..s + group).map(|t| [sorted.x[t], sorted.y[t], sorted.z[t]]),
                            );
                            candidates.distances_from(&points);
                            for (c, &(begin, end)) in candidates.slots.iter().enumerate() {
                                if candidates.distance_squared[c] > pruning_bound {
                                    continue;
                                }
                                match runs.last_mut() {
                                    Some(last) if last.1 == begin => last.1 = end,
                                    _ => runs.push((begin, end)),
                                }
                            }
                            lists.push_cell(
                                scan,
                                &CellQueries::in_runs(sorted, &runs, s..s + group, radius_squared),
                            );
                            s += group;
                        }
                    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;
    use crate::neighbours::BruteForce;
    use crate::rng::SplitMix64;

    #[test]
    fn morton_codes_interleave_the_axes() {
        assert_eq!(spread(1), 1);
        assert_eq!(spread(0b11), 0b1001);
        assert_eq!(spread(0x1f_ffff).count_ones(), 21);
        assert_eq!(octant(0b101 << (3 * (BITS - 1)), 0), 0b101);
    }

    /// The code of lattice steps `steps`, bit by bit: bit `b` of axis `k` at bit `3 b + k`.
    fn interleaved(steps: [u32; 3]) -> u64 {
        (0..BITS)
            .flat_map(|bit| (0..3).map(move |k| (bit, k)))
            .map(|(bit, k)| ((steps[k] as u64 >> bit) & 1) << (3 * bit + k as u32))
            .sum()
    }

    /// The bucketed sort puts the particles in (code, id) order, as one sort of every pair
    /// would: on clouds whose codes crowd into few buckets (a clump, coincident points), on
    /// sizes around powers of two, and on a cloud so wide that the steps are coarsened.
    #[test]
    fn the_sort_follows_the_morton_curve_then_the_ids() {
        let h = 0.05f32;
        let mut random = SplitMix64::new(11);
        for (n, extent) in [(1, 1.0), (2, 1.0), (255, 1.0), (1025, 1.0), (3000, 300.0)] {
            let mut points: Vec<[f64; 3]> = (0..n)
                .map(|_| std::array::from_fn(|_| random.next_f64() * extent))
                .collect();
            // A clump crowding a few buckets (a third of the points), and coincident points
            // (a sixth).
            for point in &mut points[..n / 3] {
                *point = std::array::from_fn(|_| 0.5 + random.next_f64() * 1e-3);
            }
            let first = points[0];
            points[n / 3..n / 2].fill(first);
            let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
            let input = SearchInput::new(&positions, lattice, h);
            let mut octree = Octree::new(8);
            octree.sort(&input);
            let inverse_spacing = 1.0 / lattice.spacing;
            let steps: Vec<[u32; 3]> = positions
                .iter()
                .map(|p| p.map(|v| (v * inverse_spacing) as u32))
                .collect();
            let largest = steps.iter().flatten().copied().max().unwrap();
            let shift = (32 - largest.leading_zeros()).saturating_sub(BITS);
            let mut expected: Vec<(u64, u32)> = steps
                .iter()
                .enumerate()
                .map(|(id, s)| (interleaved(s.map(|v| v >> shift)), id as u32))
                .collect();
            expected.sort_unstable();
            let found: Vec<(u64, u32)> = octree
                .codes
                .iter()
                .copied()
                .zip(octree.sorted.id[..n].iter().copied())
                .collect();
            assert_eq!(found, expected, "{n} points over {extent}");
        }
    }

    /// A dense clump inside a sparse cloud: leaves of every size, every one of them needed.
    #[test]
    fn every_leaf_size_gives_the_oracles_lists_on_an_uneven_cloud() {
        let h = 0.05f32;
        let mut random = SplitMix64::new(3);
        let mut points: Vec<[f64; 3]> = (0..1500)
            .map(|_| std::array::from_fn(|_| 0.3 + random.next_f64() * 0.08))
            .collect();
        points.extend((0..500).map(|_| std::array::from_fn(|_| random.next_f64())));
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let input = SearchInput::new(&positions, lattice, h);
        let expected = BruteForce.find(&input).unwrap();
        for leaf_size in [1, 2, 8, 32, 5000] {
            let mut octree = Octree::new(leaf_size);
            let lists = octree.find(&input).unwrap();
            assert_eq!(lists, expected, "leaf size {leaf_size}");
            let leaves = octree.nodes.iter().filter(|n| n.is_leaf()).count();
            let largest = octree
                .nodes
                .iter()
                .filter(|n| n.is_leaf())
                .map(|n| n.end - n.begin)
                .max()
                .unwrap() as usize;
            assert!(
                largest <= leaf_size.max(1),
                "leaf size {leaf_size}: {largest}"
            );
            assert!(
                leaves >= points.len() / leaf_size.max(1),
                "leaf size {leaf_size}"
            );
            // The miss links cover the tree: the root's subtree is every node.
            assert_eq!(octree.nodes[0].size as usize, octree.nodes.len());
        }
    }
}
