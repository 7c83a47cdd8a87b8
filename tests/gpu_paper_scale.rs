//! The GPU finders at the paper's sizes, on the software driver: CSR lists of a million
//! particles (about 20 neighbours each, and with hot spots of over 200), 4,200,000 particles
//! (a dispatch split over x and y), lists filled in many batches equal lists filled in one,
//! and every one compared with `cpu-grid`. In CI on
//! llvmpipe (NEIGHBENCH_REQUIRE_GPU=1); each test takes well under a minute there.

mod common;

use common::{Cloud, gpu_or_skip, random_points, side_for};
use neighbench::gpu::grid::{CellBox, Grid};
use neighbench::gpu::image::InitialOrder;
use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use neighbench::gpu::quadtree::Quadtree;
use neighbench::neighbours::{self, NeighbourLists};
use neighbench::rng::SplitMix64;
use neighbench::solvers;
use neighbench::tree::ImageLayout;

/// The lists of registered finder `name` on `cloud`.
fn lists_of(name: &str, cloud: &Cloud) -> NeighbourLists {
    let mut finder = solvers::describe(name).unwrap().create_default().unwrap();
    finder
        .find(&cloud.input())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn assert_identical(reference: &NeighbourLists, candidate: &NeighbourLists, case: &str) {
    let comparison = neighbours::compare(reference, candidate);
    assert!(
        comparison.identical(),
        "{case}: {} missing, {} extra, first {:?}",
        comparison.missing,
        comparison.extra,
        comparison.first_differences.first()
    );
}

/// `n` points at about `per_ball` neighbours, with `hot_spots` tight clusters of `per_spot`
/// points each, where every point has more than `per_spot - 1` neighbours.
fn cloud_with_hot_spots(n: usize, per_ball: f64, hot_spots: usize, per_spot: usize) -> Cloud {
    let radius = 0.01;
    let side = side_for(n, radius, per_ball);
    let mut points = random_points(n - hot_spots * per_spot, side, [0.0; 3], 7);
    let mut random = SplitMix64::new(8);
    for _ in 0..hot_spots {
        let centre: [f64; 3] = std::array::from_fn(|_| random.next_f64() * side);
        for _ in 0..per_spot {
            points.push(std::array::from_fn(|axis| {
                centre[axis] + (random.next_f64() - 0.5) * radius
            }));
        }
    }
    Cloud::new(radius as f32, &points)
}

#[test]
fn a_million_points_match_cpu_grid_through_gpu_quadtree_and_its_pca_variant() {
    let Some(_) = gpu_or_skip("a_million_points_match_cpu_grid") else {
        return;
    };
    let cloud = cloud_with_hot_spots(1 << 20, 20.0, 0, 0);
    let reference = lists_of("cpu-grid", &cloud);
    let mean = reference.pairs() as f64 / (1 << 20) as f64;
    assert!((15.0..25.0).contains(&mean), "about 20 neighbours: {mean}");
    for name in ["gpu-quadtree", "gpu-quadtree-pca"] {
        assert_identical(&reference, &lists_of(name, &cloud), name);
    }
}

#[test]
fn a_million_points_with_hot_spots_of_over_200_neighbours_match_cpu_grid() {
    let Some(_) = gpu_or_skip("a_million_points_with_hot_spots") else {
        return;
    };
    let cloud = cloud_with_hot_spots(1 << 20, 20.0, 64, 300);
    let reference = lists_of("cpu-grid", &cloud);
    assert!(
        reference.max_neighbours() > 200,
        "{}",
        reference.max_neighbours()
    );
    for name in ["gpu-quadtree", "gpu-grid"] {
        assert_identical(&reference, &lists_of(name, &cloud), name);
    }
}

#[test]
fn four_point_two_million_sparse_points_dispatch_over_two_dimensions_and_match_cpu_grid() {
    let Some(_) = gpu_or_skip("four_point_two_million_sparse_points") else {
        return;
    };
    // 4,200,000 / 64 = 65,625 workgroups: more than one dispatch dimension holds.
    let n: usize = 4_200_000;
    assert!(n.div_ceil(64) > 65_535);
    let cloud = cloud_with_hot_spots(n, 4.0, 0, 0);
    let reference = lists_of("cpu-grid", &cloud);
    assert!(reference.pairs() > 2 * n as u64, "{}", reference.pairs());
    assert_identical(
        &reference,
        &lists_of("gpu-grid", &cloud),
        "gpu-grid at 4.2M",
    );
}

#[test]
fn lists_filled_in_many_batches_equal_lists_filled_in_one() {
    let Some(context) = gpu_or_skip("lists_filled_in_many_batches") else {
        return;
    };
    let cloud = cloud_with_hot_spots(20_000, 30.0, 4, 100);
    let layout = ImageLayout::for_particles(cloud.positions.len());
    let spacing = cloud.lattice.spacing;
    let n = layout.particles;
    let pass = NeighbourPassParameters::search(n, cloud.radius);
    let mut tree = Quadtree::new(context.clone(), "gpu-quadtree", layout, spacing, pass).unwrap();
    // Placed by bisection, as the finder does, so that the tree is tight.
    let id_of_slot = InitialOrder::Bisection.place(&cloud.positions);
    let by_slot: Vec<[f32; 3]> = id_of_slot
        .iter()
        .map(|&id| cloud.positions[id as usize])
        .collect();
    tree.upload_positions(&by_slot);
    // Ids that are no permutation (none uploaded: every slot's is u32::MAX) would let lists
    // by id overwrite each other: refused, by slot.
    let error = tree.neighbour_lists().unwrap_err().to_string();
    assert!(error.contains("no permutation at slot 0"), "{error}");
    tree.upload_ids(&id_of_slot);
    // One batch: the lists by id written on the GPU, from the lists of at most 128 that the
    // count pass kept and the hot spots' longer ones that the fill walked again for.
    let whole = tree.neighbour_lists().unwrap();
    let total = *whole.offsets.last().unwrap() as u64;
    assert!(total > 500_000, "{total}");
    // Room for 20,000 entries: dozens of batches, whose slots the host maps to ids.
    let batched = tree.neighbour_lists_in_batches(20_000).unwrap();
    assert_eq!(batched, whole);
    // A batch smaller than one query's list is refused, not truncated.
    let error = tree.neighbour_lists_in_batches(50).unwrap_err().to_string();
    assert!(error.contains("alone has"), "{error}");
    // The lists themselves: the CPU finder's.
    let reference = lists_of("cpu-grid", &cloud);
    // Lists for every network of the lists by id (src/gpu/sorting_network.rs, NETWORKS: the
    // pass over every list sorts those of at most 24, the tiers those of 25-32, 33-64 and
    // 65-128) and for the Shell sort past them, each many times.
    let lengths: Vec<usize> = (0..cloud.positions.len())
        .map(|id| reference.neighbours(id).len())
        .collect();
    for (shortest, longest) in [(0, 24), (25, 32), (33, 64), (65, 128), (129, usize::MAX)] {
        let lists = lengths
            .iter()
            .filter(|&&length| (shortest..=longest).contains(&length))
            .count();
        assert!(lists >= 40, "{lists} lists of {shortest} to {longest}");
    }
    assert_identical(&reference, &whole, "one fill, lists by id on the GPU");
    assert_identical(&reference, &batched, "batched fill");
    // And whole again after the batches, whose fills walked every query.
    let again = tree.neighbour_lists().unwrap();
    assert_identical(&reference, &again, "one fill after batches");

    // The grid alike. Its count pass keeps each list of at most 128 neighbours, which the
    // lists by id read where it left them and the fill copies only for batches; the hot
    // spots' longer lists are searched again by the fill.
    let n = cloud.positions.len() as u32;
    let cells = CellBox::around(&cloud.positions, cloud.radius, spacing, 1);
    let pass = NeighbourPassParameters::search(n, cloud.radius);
    let mut grid = Grid::new(context.clone(), "gpu-grid", cells, spacing, pass).unwrap();
    let ids: Vec<u32> = (0..n).rev().collect();
    let by_slot: Vec<[f32; 3]> = ids.iter().map(|&id| cloud.positions[id as usize]).collect();
    grid.upload_positions(&by_slot, &ids);
    let whole = grid.neighbour_lists().unwrap();
    assert_identical(&reference, &whole, "gpu-grid, one fill");
    let batched = grid.neighbour_lists_in_batches(20_000).unwrap();
    assert_identical(&reference, &batched, "gpu-grid, batched fill");
    // And whole again after the batches, which had the fill copy the kept lists.
    let again = grid.neighbour_lists().unwrap();
    assert_identical(&reference, &again, "gpu-grid, one fill after batches");
}
