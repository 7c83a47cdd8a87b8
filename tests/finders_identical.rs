//! Every registered finder (the GPU ones where an adapter is) returns exactly cpu-brute's neighbour sets (docs/design.md contracts 1 and 2).

mod common;

use common::{Cloud, assert_finders_match_brute, brute, random_points, side_for};
use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use proptest::prelude::*;

#[test]
fn oracle_matches_hand_computed_sets() {
    // Distances from 0: 1 (tie), 1.5 (out); from 1 to 2: 0.5.
    let cloud = Cloud::new(
        1.0,
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.5, 0.0, 0.0],
            [0.0, 3.0, 0.0],
        ],
    );
    let lists = brute(&cloud);
    assert_eq!(lists.neighbours(0), &[1]);
    assert_eq!(lists.neighbours(1), &[0, 2]);
    assert_eq!(lists.neighbours(2), &[1]);
    assert_eq!(lists.neighbours(3), &[] as &[u32]);
}

#[test]
fn awkward_sizes_of_seeded_clouds() {
    let radius = 0.05;
    let mut sizes = vec![1usize, 2, 15071];
    for k in 1..=6u32 {
        sizes.extend([4usize.pow(k) - 1, 4usize.pow(k) + 1]);
    }
    for (case, &n) in sizes.iter().enumerate() {
        let seed = 1000 + case as u64;
        let side = side_for(n, radius, 25.0).max(radius * 0.5);
        let cloud = Cloud::new(radius as f32, &random_points(n, side, [0.0; 3], seed));
        let lists = assert_finders_match_brute(&cloud, &format!("n={n} seed={seed}"));
        assert_eq!(lists.particles(), n);
        if n > 1000 {
            assert!(
                lists.pairs() > 10 * n as u64,
                "n={n}: too few pairs to test much"
            );
        }
    }
}

#[test]
fn ties_at_exactly_the_radius_are_inside() {
    // A cubic lattice of spacing s with radius s: the six axis neighbours sit exactly at h.
    let s = 0.375;
    let points: Vec<[f64; 3]> = (0..6 * 6 * 6)
        .map(|i| {
            [
                (i % 6) as f64 * s,
                (i / 6 % 6) as f64 * s,
                (i / 36) as f64 * s,
            ]
        })
        .collect();
    let cloud = Cloud::new(s as f32, &points);
    let lists = assert_finders_match_brute(&cloud, "axis ties");
    let interior = 1 + 6 + 36; // (1, 1, 1)
    assert_eq!(lists.neighbours(interior).len(), 6);

    // Radius 5s on the same lattice: ties along the diagonals of 3-4-5 triangles too.
    let cloud = Cloud::new(5.0 * s as f32, &points);
    let lists = assert_finders_match_brute(&cloud, "3-4-5 ties");
    let corner = lists.neighbours(0);
    assert!(
        corner.contains(&(3 + 4 * 6)),
        "(3,4,0) at exactly 5s is a neighbour"
    );
    assert!(corner.contains(&5), "(5,0,0) at exactly 5s is a neighbour");
}

#[test]
fn coincident_points() {
    let mut points = vec![[0.25, 0.5, 0.75]; 40];
    points.extend(random_points(60, 0.3, [0.1, 0.35, 0.6], 7));
    points.extend(vec![[0.3, 0.5, 0.75]; 10]);
    let cloud = Cloud::new(0.1, &points);
    let lists = assert_finders_match_brute(&cloud, "coincident");
    assert!(lists.neighbours(0).len() >= 39 + 10);
}

#[test]
fn dense_cluster_sees_everyone() {
    let n = 700;
    let cloud = Cloud::new(1.0, &random_points(n, 0.5, [3.0, 3.0, 3.0], 11));
    let lists = assert_finders_match_brute(&cloud, "dense cluster");
    assert_eq!(lists.pairs(), (n * (n - 1)) as u64);
}

#[test]
fn far_from_the_origin() {
    let radius = 1.0;
    let n = 3000;
    let side = side_for(n, radius, 20.0);
    let cloud = Cloud::new(
        radius as f32,
        &random_points(n, side, [1.0e5, -3.0e5, 7.0e4], 13),
    );
    assert!(cloud.lattice.origin[0] > 9.9e4);
    let lists = assert_finders_match_brute(&cloud, "far from origin");
    assert!(lists.pairs() > 5 * n as u64);
}

#[test]
fn sparse_cloud_spanning_the_lattice() {
    // Two clusters 8000 h apart: the grid's bounding box is too large for a dense table.
    let mut points = random_points(500, 3.0, [0.0; 3], 17);
    points.extend(random_points(500, 3.0, [8000.0, 7990.0, 4000.0], 19));
    let cloud = Cloud::new(1.0, &points);
    let lists = assert_finders_match_brute(&cloud, "sparse");
    assert!(lists.pairs() > 500);
}

/// `gpu-grid` has two query paths: direct bucket indices where every cell of the box has its
/// own bucket, and folded buckets with a duplicate check where the box is too large. Both clouds
/// here take the path they are meant to (the box says which), and all finders agree on both.
/// Each also holds a tight cluster of 200: lists longer than the count pass keeps for the fill
/// to copy, which the fill searches again, beside the short ones it copies.
#[test]
fn gpu_grid_queries_unfolded_and_folded_boxes_alike() {
    let mut points = random_points(3000, side_for(3000, 1.0, 30.0), [2.0; 3], 23);
    points.extend(random_points(200, 0.4, [3.0; 3], 37));
    let dense = Cloud::new(1.0, &points);
    let mut points = random_points(400, 3.0, [0.0; 3], 29);
    points.extend(random_points(400, 3.0, [900.0, 0.0, 3000.0], 31));
    points.extend(random_points(200, 0.4, [1.0; 3], 41));
    let sparse = Cloud::new(1.0, &points);
    // The shader's reach with cells of h and of h / 2: direct in the dense cloud at both, and
    // folded (cells of h, through the buckets) in the sparse one.
    for (cloud, reaches, case) in [(&dense, [1, 2], "unfolded"), (&sparse, [0, 0], "folded")] {
        for (divisions, reach) in [1, 2].into_iter().zip(reaches) {
            let cells = neighbench::gpu::grid::CellBox::around(
                &cloud.positions,
                cloud.radius,
                cloud.lattice.spacing,
                divisions,
            );
            assert_eq!(
                cells.direct_reach(),
                reach,
                "{case}, h / {divisions}: {cells:?}"
            );
        }
        let lists = assert_finders_match_brute(cloud, case);
        assert!(lists.pairs() > 3000, "{case}: {} pairs", lists.pairs());
    }
}

/// The same cloud with ids in three orders: as made (z-slabs of a jittered lattice), shuffled,
/// and reversed along the grid's cell order. The CPU finders must match the oracle in each,
/// and the lists must be the same sets under the renaming.
#[test]
fn any_id_order_gives_the_same_sets() {
    let radius = 0.05f32;
    let spacing = 0.03;
    let mut made = Vec::new();
    let mut random = neighbench::rng::SplitMix64::new(44);
    for k in 0..12 {
        for j in 0..12 {
            for i in 0..24 {
                let jitter =
                    |r: &mut neighbench::rng::SplitMix64| (r.next_f64() - 0.5) * 0.2 * spacing;
                made.push([
                    i as f64 * spacing + jitter(&mut random),
                    j as f64 * spacing + jitter(&mut random),
                    k as f64 * spacing + jitter(&mut random),
                ]);
            }
        }
    }
    let n = made.len();
    let mut shuffled: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        shuffled.swap(i, (random.next_u64() % (i as u64 + 1)) as usize);
    }
    // Reverse cell order: descending z, then y, then x.
    let mut reversed: Vec<usize> = (0..n).collect();
    reversed.sort_by(|&a, &b| {
        let key = |p: [f64; 3]| [p[2], p[1], p[0]].map(|c| (c / radius as f64).floor() as i64);
        key(made[b]).cmp(&key(made[a])).then(b.cmp(&a))
    });
    let reference = assert_finders_match_brute(&Cloud::new(radius, &made), "as made");
    for (name, order) in [("shuffled", &shuffled), ("reverse cell order", &reversed)] {
        // order[new] = old: the point with new id `new` is the made point `order[new]`.
        let points: Vec<[f64; 3]> = order.iter().map(|&old| made[old]).collect();
        let lists = assert_finders_match_brute(&Cloud::new(radius, &points), name);
        for (new, &old) in order.iter().enumerate() {
            let mut renamed: Vec<usize> = lists
                .neighbours(new)
                .iter()
                .map(|&j| order[j as usize])
                .collect();
            renamed.sort_unstable();
            let expected: Vec<usize> = reference
                .neighbours(old)
                .iter()
                .map(|&j| j as usize)
                .collect();
            assert_eq!(renamed, expected, "{name}: point {old}");
        }
    }
    assert!(
        reference.pairs() > 10 * n as u64,
        "{} pairs",
        reference.pairs()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn random_clouds(
        n in 1usize..400,
        radius in 0.01f64..2.0,
        density in 1.0f64..60.0,
        seed in any::<u64>(),
        corner in prop::array::uniform3(-1.0e3f64..1.0e3),
    ) {
        let side = side_for(n, radius, density);
        let cloud = Cloud::new(radius as f32, &random_points(n, side, corner, seed));
        assert_finders_match_brute(
            &cloud,
            &format!("n={n} radius={radius} density={density} seed={seed} corner={corner:?}"),
        );
    }
}

/// A grid's box is made around the particles, so a query's cells are inside it; but a particle
/// that leaves the tank in a simulation lands in the box's empty layers or beyond, where the
/// query cannot index its cells directly and takes the path through the buckets instead. Such
/// particles, with cells of h and of h / 2, still find exactly the neighbours `cpu-brute` does.
#[test]
fn gpu_grid_particles_outside_the_box_still_find_every_neighbour() {
    use neighbench::gpu::grid::{CellBox, Grid};
    let Some(context) = common::gpu_or_skip("gpu_grid_particles_outside_the_box") else {
        return;
    };
    let radius = 0.05f64;
    let inner = random_points(2000, side_for(2000, radius, 30.0), [0.0; 3], 61);
    let high = (0..3).map(|axis| inner.iter().map(|p| p[axis]).fold(0.0, f64::max));
    let high: Vec<f64> = high.collect();
    let mut points = inner.clone();
    // Just past the cloud's high x face (the box's empty layers), beside inner particles,
    // and far beyond the box, in a pair.
    for k in 0..40 {
        let along = k as f64 / 40.0;
        let past = [0.2, 0.45, 0.7, 0.95][k % 4] * radius;
        points.push([high[0] + past, along * high[1], along * high[2]]);
    }
    points.push([high[0] + 40.0 * radius, 0.0, 0.0]);
    points.push([high[0] + 40.5 * radius, 0.0, 0.0]);
    let cloud = Cloud::new(radius as f32, &points);
    let expected = brute(&cloud);
    for divisions in [1, 2] {
        let spacing = cloud.lattice.spacing;
        let cells = CellBox::around(
            &cloud.positions[..inner.len()],
            cloud.radius,
            spacing,
            divisions,
        );
        assert_eq!(cells.direct_reach(), divisions, "{cells:?}");
        // Some of the particles past the face sit in the box's empty layers, off the direct path.
        let in_layers = cloud.positions[inner.len()..]
            .iter()
            .filter(|&&p| {
                let cell = CellBox::cell_of(p, 1.0 / spacing, cells.cell_width);
                let d = cell[0].wrapping_sub(cells.low_cell[0]);
                d + cells.reach >= cells.box_cells[0]
            })
            .count();
        assert!(
            in_layers >= 10,
            "h / {divisions}: {in_layers} past the inner cells"
        );
        let n = cloud.positions.len() as u32;
        let pass = NeighbourPassParameters::search(n, cloud.radius);
        let mut grid = Grid::new(context.clone(), "gpu-grid", cells, spacing, pass).unwrap();
        grid.upload_positions(&cloud.positions, &(0..n).collect::<Vec<u32>>());
        let lists = grid.neighbour_lists().unwrap();
        assert_eq!(lists, expected, "cells of h / {divisions}");
    }
    let outside: u32 = (inner.len()..points.len())
        .map(|id| expected.neighbours(id).len() as u32)
        .sum();
    assert!(
        outside > 40,
        "the particles outside have {outside} neighbours in all"
    );
}

/// A GPU finder keeps its list buffers between calls and records the fill in the count's
/// submission when the last call left room: a call with many more pairs than that room (the
/// same points and box, so the same buffers) must see the overflow and fill again, and the
/// calls after it must not keep anything stale.
#[test]
fn gpu_finders_fill_again_when_a_call_outgrows_the_last_calls_room() {
    use neighbench::solvers::{Device, FINDERS};
    if common::gpu_or_skip("gpu_finders_fill_again").is_none() {
        return;
    }
    let radius = 0.05f32;
    let n = 3000;
    let side = side_for(n, radius as f64, 4.0);
    // The cube's corners in every cloud, so that each has the same box of cells.
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|k| std::array::from_fn(|axis| if k >> axis & 1 == 1 { side } else { 0.0 }))
        .collect();
    let sparse = [corners.clone(), random_points(n - 8, side, [0.0; 3], 51)].concat();
    let ball = side_for(n - 8, radius as f64, 100.0);
    let dense = [corners, random_points(n - 8, ball, [side / 3.0; 3], 53)].concat();
    let (sparse, dense) = (Cloud::new(radius, &sparse), Cloud::new(radius, &dense));
    let expected = [brute(&sparse), brute(&dense)];
    assert!(expected[1].pairs() > 8 * expected[0].pairs().next_power_of_two());
    for entry in FINDERS.iter().filter(|f| f.device == Device::Gpu) {
        let mut kept = (entry.create)(&entry.defaults()).unwrap();
        for (call, which) in [0, 1, 0, 1].into_iter().enumerate() {
            let cloud = [&sparse, &dense][which];
            let lists = kept.find(&cloud.input()).unwrap();
            assert_eq!(lists, expected[which], "{}, call {call}", entry.name);
        }
    }
}

/// One finder and one list storage across calls on clouds that grow, shrink, move and change
/// density give the lists that a fresh finder gives each call: nothing of a call survives
/// into the next (storage reused through `find_into`, buffers kept by the finder).
#[test]
fn reused_storage_and_reused_finders_give_the_lists_of_fresh_ones() {
    use neighbench::neighbours::NeighbourLists;
    use neighbench::solvers::{Device, FINDERS};
    let radius = 0.05f32;
    let clouds: Vec<Cloud> = [
        (3000usize, 25.0, 1u64),
        (400, 60.0, 2),
        (2500, 5.0, 3),
        (3000, 25.0, 1),
    ]
    .iter()
    .enumerate()
    .map(|(k, &(n, per_ball, seed))| {
        let side = side_for(n, radius as f64, per_ball);
        // Each cloud moves: a different corner each call.
        let corner = [0.01 * k as f64, 0.0, 0.02 * k as f64];
        Cloud::new(radius, &random_points(n, side, corner, seed))
    })
    .collect();
    for entry in FINDERS.iter().filter(|f| f.device == Device::Cpu) {
        for values in entry.test_points() {
            let mut kept = (entry.create)(&values).unwrap();
            let mut lists = NeighbourLists::default();
            for (k, cloud) in clouds.iter().enumerate() {
                kept.find_into(&cloud.input(), &mut lists).unwrap();
                let fresh = (entry.create)(&values)
                    .unwrap()
                    .find(&cloud.input())
                    .unwrap();
                assert_eq!(
                    lists,
                    fresh,
                    "{} {:?}, call {k}",
                    entry.name,
                    values.record()
                );
                assert_eq!(
                    lists,
                    brute(cloud),
                    "{} {:?}, call {k}",
                    entry.name,
                    values.record()
                );
            }
            // No points after some: the lists of no particles, nothing of the last call.
            let none = Cloud::new(radius, &[]);
            kept.find_into(&none.input(), &mut lists).unwrap();
            assert_eq!(lists, brute(&none), "{} {:?}", entry.name, values.record());
        }
    }
}
