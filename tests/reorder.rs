//! Re-ordering strategies: each yields a bijection that keeps ids with their particles, leaves
//! the neighbour sets identical to cpu-brute's, splits regions as it claims to, and tightens
//! a shuffled tree. Run on the software Vulkan driver in CI.

mod common;

use common::{Cloud, brute, gpu_or_skip, random_points, side_for};
use neighbench::config::Config;
use neighbench::gpu::QuadtreeFinder;
use neighbench::gpu::image::InitialOrder;
use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use neighbench::gpu::quadtree::Quadtree;
use neighbench::gpu::reorder::{ReorderStrategy, SplitAxes, pca::principal_axis};
use neighbench::neighbours::{self, NeighbourFinder};
use neighbench::rng::SplitMix64;
use neighbench::scene::Scene;
use neighbench::solvers;
use neighbench::tree::ImageLayout;

const STRATEGIES: [(&str, ReorderStrategy); 8] = [
    ("gpu-quadtree-sort", ReorderStrategy::Sort),
    ("gpu-quadtree-sort-split", ReorderStrategy::SortThenSplit),
    (
        "gpu-quadtree-swap",
        ReorderStrategy::RandomSwap {
            passes: None,
            seed: 5,
            axes: SplitAxes::Cycle,
        },
    ),
    (
        "gpu-quadtree-bitonic",
        ReorderStrategy::Bitonic {
            axes: SplitAxes::Cycle,
        },
    ),
    ("gpu-quadtree-pca", ReorderStrategy::Pca { lag_steps: 0 }),
    (
        "gpu-quadtree-swap-extent",
        ReorderStrategy::RandomSwap {
            passes: None,
            seed: 5,
            axes: SplitAxes::Extent,
        },
    ),
    (
        "gpu-quadtree-bitonic-extent",
        ReorderStrategy::Bitonic {
            axes: SplitAxes::Extent,
        },
    ),
    (
        "gpu-quadtree-pca-late",
        ReorderStrategy::Pca { lag_steps: 2 },
    ),
];

/// A dam-break state in shuffled storage order (ids are the shuffled order).
fn shuffled_dam_break(particles: usize, seed: u64) -> Cloud {
    let config = Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": {particles}, "column_width": 0.2,
                "column_depth": 0.1, "tank": [0.8, 0.5, 0.1]}}, "steps": 1}}"#
        ),
        "test",
    )
    .unwrap();
    let scene = Scene::from_config(&config, "test").unwrap();
    let mut positions = scene.state.positions.clone();
    let mut random = SplitMix64::new(seed);
    for i in (1..positions.len()).rev() {
        positions.swap(i, (random.next_u64() % (i as u64 + 1)) as usize);
    }
    Cloud {
        positions,
        lattice: scene.state.lattice,
        radius: scene.parameters.support_radius,
    }
}

/// What the image holds per slot after one re-ordering.
struct Reordered {
    ids: Vec<u32>,
    positions: Vec<[f32; 3]>,
}

/// How a test picks the split axis of a region at a depth.
type AxisOf<'a> = &'a dyn Fn(u32, &[[f32; 3]]) -> [f32; 3];

/// Uploads `cloud` in input order, runs `strategy` once (and lets a late one come due), and
/// returns what the image holds per slot, after checking that every slot kept its particle.
fn reorder_once(cloud: &Cloud, strategy: ReorderStrategy) -> Reordered {
    let context = neighbench::gpu::GpuContext::shared().unwrap();
    let n = cloud.positions.len();
    let layout = ImageLayout::for_particles(n);
    let parameters = NeighbourPassParameters::search(n as u32, cloud.radius);
    let tree = Quadtree::new(
        context,
        "gpu-quadtree",
        layout,
        cloud.lattice.spacing,
        parameters,
    )
    .unwrap();
    let velocities: Vec<[f32; 3]> = (0..n).map(|i| [i as f32, -(i as f32), 0.5]).collect();
    tree.upload_positions(&cloud.positions);
    tree.upload_velocities(&velocities);
    tree.upload_ids(&(0..n as u32).collect::<Vec<_>>());
    let mut reorder = strategy.create(&tree.image());
    reorder.reorder(&tree.image(), 10).unwrap();
    assert_eq!(
        reorder.poll(&tree.image(), 11).unwrap(),
        None,
        "a late permutation is not due yet"
    );
    // A late permutation is taken when its worker is ready, never waited for: poll step 12
    // until it is.
    let mut lag = reorder.poll(&tree.image(), 12).unwrap();
    for _ in 0..2000 {
        if lag.is_some() || !reorder.pending() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
        lag = reorder.poll(&tree.image(), 12).unwrap();
    }
    if let ReorderStrategy::Pca { lag_steps: 2 } = strategy {
        assert_eq!(lag, Some(2));
    }
    let ids = tree.read_ids().unwrap();
    let positions = tree.read_positions().unwrap();
    let slot_velocities = tree.read_velocities().unwrap();
    for (slot, &id) in ids.iter().enumerate() {
        assert_eq!(
            positions[slot], cloud.positions[id as usize],
            "slot {slot}: position left its id"
        );
        assert_eq!(
            slot_velocities[slot], velocities[id as usize],
            "slot {slot}: velocity left its id"
        );
    }
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        (0..n as u32).collect::<Vec<_>>(),
        "{strategy:?} is not a bijection"
    );
    Reordered { ids, positions }
}

#[test]
fn every_strategy_is_a_bijection_that_keeps_ids_with_their_particles() {
    let Some(_) = gpu_or_skip("every_strategy_is_a_bijection_that_keeps_ids_with_their_particles")
    else {
        return;
    };
    for n in [1usize, 2, 15, 17, 255, 1025, 3000] {
        let cloud = if n < 100 {
            Cloud::new(0.1, &random_points(n, 0.3, [0.0; 3], n as u64))
        } else {
            shuffled_dam_break(n, n as u64)
        };
        for (_, strategy) in STRATEGIES {
            let ids = reorder_once(&cloud, strategy).ids;
            if n >= 255 {
                let moved = ids
                    .iter()
                    .enumerate()
                    .filter(|(s, id)| *s as u32 != **id)
                    .count();
                assert!(
                    moved > n / 2,
                    "{strategy:?} hardly moved a shuffled image ({moved} of {n})"
                );
            }
        }
    }
}

#[test]
fn re_ordered_finders_match_brute() {
    let Some(_) = gpu_or_skip("re_ordered_finders_match_brute") else {
        return;
    };
    let mut clouds = vec![
        (
            "dam break, shuffled".to_string(),
            shuffled_dam_break(4097, 3),
        ),
        (
            "dam break, shuffled, 4^5-1".to_string(),
            shuffled_dam_break(1023, 4),
        ),
    ];
    for n in [1usize, 2, 63, 65, 5000] {
        let side = side_for(n, 0.05, 25.0).max(0.05);
        clouds.push((
            format!("random n={n}"),
            Cloud::new(0.05, &random_points(n, side, [0.0; 3], 40 + n as u64)),
        ));
    }
    for name in [
        "gpu-quadtree-swap",
        "gpu-quadtree-bitonic",
        "gpu-quadtree-pca",
    ] {
        let mut finder = solvers::describe(name).unwrap().create_default().unwrap();
        for (case, cloud) in &clouds {
            let comparison =
                neighbours::compare(&brute(cloud), &finder.find(&cloud.input()).unwrap());
            assert!(
                comparison.identical(),
                "{name} on {case}: {} missing, {} extra, first {:?}",
                comparison.missing,
                comparison.extra,
                comparison.first_differences.first()
            );
        }
    }
}

/// For every region of every bisection depth: the largest projection in the lower half is no
/// greater than the smallest in the upper half (active slots only).
fn assert_halves_split(
    layout: &ImageLayout,
    positions: &[[f32; 3]],
    axis_of: AxisOf,
    tolerance: f32,
    what: &str,
) {
    let n = positions.len();
    let depths = 2 * layout.levels;
    for depth in 0..depths {
        let region = 1usize << (depths - depth);
        for start in (0..n).step_by(region) {
            let end = (start + region).min(n);
            let middle = start + region / 2;
            if middle >= end {
                continue;
            }
            let axis = axis_of(depth, &positions[start..end]);
            let along = |p: &[f32; 3]| p[0] * axis[0] + p[1] * axis[1] + p[2] * axis[2];
            let lower = positions[start..middle]
                .iter()
                .map(along)
                .fold(f32::MIN, f32::max);
            let upper = positions[middle..end]
                .iter()
                .map(along)
                .fold(f32::MAX, f32::min);
            assert!(
                lower <= upper + tolerance,
                "{what}: depth {depth}, region at {start}: lower half reaches {lower}, upper half starts at {upper}"
            );
        }
    }
}

#[test]
fn bitonic_and_pca_split_every_region_at_its_median() {
    let Some(_) = gpu_or_skip("bitonic_and_pca_split_every_region_at_its_median") else {
        return;
    };
    for n in [1000usize, 4096] {
        let cloud = shuffled_dam_break(n, 9);
        let layout = ImageLayout::for_particles(n);
        let cycle = ReorderStrategy::Bitonic {
            axes: SplitAxes::Cycle,
        };
        let positions = reorder_once(&cloud, cycle).positions;
        let axis_aligned = |depth: u32, _: &[[f32; 3]]| -> [f32; 3] {
            std::array::from_fn(|k| if k as u32 == depth % 3 { 1.0 } else { 0.0 })
        };
        assert_halves_split(&layout, &positions, &axis_aligned, 0.0, "bitonic");

        let extent = ReorderStrategy::Bitonic {
            axes: SplitAxes::Extent,
        };
        let positions = reorder_once(&cloud, extent).positions;
        // The region's longest axis, the first of equals (as the shader picks it).
        let longest = |_: u32, region: &[[f32; 3]]| -> [f32; 3] {
            let extent = |k: usize| {
                let values = region.iter().map(|p| p[k]);
                values.clone().fold(f32::MIN, f32::max) - values.fold(f32::MAX, f32::min)
            };
            let mut axis = 0;
            for k in 1..3 {
                if extent(k) > extent(axis) {
                    axis = k;
                }
            }
            std::array::from_fn(|k| if k == axis { 1.0 } else { 0.0 })
        };
        assert_halves_split(&layout, &positions, &longest, 0.0, "bitonic-extent");
        // The dam's column is not a cube: the longest axis is not the cycle's at every depth,
        // so a cycling sort fails this check (a wrong axis is caught).
        let cycled = reorder_once(&cloud, cycle).positions;
        let caught = std::panic::catch_unwind(|| {
            assert_halves_split(&layout, &cycled, &longest, 0.0, "cycle as extent")
        });
        assert!(
            caught.is_err(),
            "n={n}: the extent check cannot tell the axes apart"
        );

        let positions = reorder_once(&cloud, ReorderStrategy::Pca { lag_steps: 0 }).positions;
        let principal = |_: u32, region: &[[f32; 3]]| -> [f32; 3] {
            principal_axis(region, &(0..region.len() as u32).collect::<Vec<_>>())
        };
        // The axis is recomputed from the region's particles in another order: allow rounding.
        assert_halves_split(&layout, &positions, &principal, 1e-5, "pca");
    }
}

/// The 3D Morton key the curve sort orders by, on the CPU: ten bits per axis of the lattice
/// coordinates relative to their box, every axis shifted alike.
fn morton_keys(cloud: &Cloud, positions: &[[f32; 3]]) -> Vec<u32> {
    let inverse = 1.0 / cloud.lattice.spacing;
    let lattice = |p: &[f32; 3]| p.map(|x| (x * inverse) as u32);
    let (mut low, mut high) = ([u32::MAX; 3], [0u32; 3]);
    for p in positions {
        let c = lattice(p);
        for k in 0..3 {
            low[k] = low[k].min(c[k]);
            high[k] = high[k].max(c[k]);
        }
    }
    let extent = (0..3).map(|k| high[k] - low[k]).max().unwrap();
    let shift = (32 - extent.leading_zeros()).saturating_sub(10);
    let spread = |v: u32| (0..10).map(|b| ((v >> b) & 1) << (3 * b)).sum::<u32>();
    positions
        .iter()
        .map(|p| {
            let c = lattice(p);
            (0..3).map(|k| spread((c[k] - low[k]) >> shift) << k).sum()
        })
        .collect()
}

#[test]
fn the_curve_sort_orders_slots_along_the_morton_curve() {
    let Some(_) = gpu_or_skip("the_curve_sort_orders_slots_along_the_morton_curve") else {
        return;
    };
    let cloud = shuffled_dam_break(5000, 29);
    let before = morton_keys(&cloud, &cloud.positions);
    assert!(
        before.windows(2).any(|w| w[0] > w[1]),
        "the start is shuffled"
    );
    let positions = reorder_once(&cloud, ReorderStrategy::Sort).positions;
    let keys = morton_keys(&cloud, &positions);
    let descents = keys.windows(2).filter(|w| w[0] > w[1]).count();
    assert_eq!(descents, 0, "slots out of curve order");
    let mut sorted = before.clone();
    sorted.sort_unstable();
    assert_eq!(keys, sorted);
}

#[test]
fn random_swap_with_many_passes_approaches_the_sorted_split() {
    let Some(_) = gpu_or_skip("random_swap_with_many_passes_approaches_the_sorted_split") else {
        return;
    };
    let cloud = shuffled_dam_break(4096, 13);
    let strategy = ReorderStrategy::RandomSwap {
        passes: Some(48),
        seed: 2,
        axes: SplitAxes::Cycle,
    };
    let positions = reorder_once(&cloud, strategy).positions;
    // Depth 0 splits the whole image along x: few of the lower half may lie above the median.
    let mut x: Vec<f32> = positions.iter().map(|p| p[0]).collect();
    x.sort_by(f32::total_cmp);
    let median = x[2048];
    let misplaced = positions[..2048].iter().filter(|p| p[0] > median).count();
    assert!(
        misplaced < 2048 / 20,
        "{misplaced} of the lower half lie above the median in x"
    );
}

#[test]
fn re_ordering_a_shuffled_start_lowers_the_max_visits() {
    let Some(_) = gpu_or_skip("re_ordering_a_shuffled_start_lowers_the_max_visits") else {
        return;
    };
    let cloud = shuffled_dam_break(4096, 21);
    let mut none = QuadtreeFinder::plain()
        .unwrap()
        .with_initial_order(InitialOrder::InputOrder);
    none.find(&cloud.input()).unwrap();
    let baseline = none.last_visits().unwrap();
    for (name, strategy) in STRATEGIES
        .iter()
        .filter(|(name, _)| !name.ends_with("late"))
    {
        let mut finder = QuadtreeFinder::new(name, *strategy)
            .unwrap()
            .with_initial_order(InitialOrder::InputOrder);
        finder.find(&cloud.input()).unwrap();
        let visits = finder.last_visits().unwrap();
        assert!(
            visits.max < baseline.max,
            "{name}: max visits {} not below none's {}",
            visits.max,
            baseline.max
        );
        eprintln!(
            "{name}: max visits {} (none: {}), mean {:.1} (none: {:.1})",
            visits.max, baseline.max, visits.mean, baseline.mean
        );
    }
}
