//! The GPU quadtree returns exactly cpu-brute's neighbour sets, its tree passes the structural
//! check after every build, and one GPU SPH step matches the CPU step. These run on the
//! software Vulkan driver in CI, where a missing adapter fails them (NEIGHBENCH_REQUIRE_GPU=1).

mod common;

use common::{Cloud, UNIT_ROUNDOFF, brute, gpu_or_skip, random_points, side_for};
use neighbench::config::Config;
use neighbench::gpu::finder::GridFinder;
use neighbench::gpu::image::InitialOrder;
use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use neighbench::gpu::quadtree::{Quadtree, TraverseParameters};
use neighbench::gpu::quadtree::{build, traverse};
use neighbench::gpu::search::{GridPlan, QuadtreePlan, StructurePlan};
use neighbench::gpu::sph::SimulationPlan;
use neighbench::gpu::{GpuSimulation, QuadtreeFinder};
use neighbench::neighbours::{self, NeighbourFinder, SearchInput};
use neighbench::scene::Scene;
use neighbench::sph::{self, WallModel};
use neighbench::tree::{
    ABSOLUTE_PADDING_STEPS, INACTIVE, ImageLayout, Links, SphereTree, enclosing_sphere,
};

/// gpu-quadtree must equal cpu-brute on `cloud`, and its tree must pass the structural check.
fn assert_gpu_matches_brute(finder: &mut QuadtreeFinder, cloud: &Cloud, case: &str) {
    let reference = brute(cloud);
    let lists = finder
        .find(&cloud.input())
        .unwrap_or_else(|e| panic!("{case}: {e}"));
    lists
        .validate()
        .unwrap_or_else(|e| panic!("{case}: gpu lists invalid: {e}"));
    let comparison = neighbours::compare(&reference, &lists);
    assert!(
        comparison.identical(),
        "{case}: gpu-quadtree differs from cpu-brute: {} missing, {} extra, first {:?}",
        comparison.missing,
        comparison.extra,
        comparison.first_differences.first()
    );
    let tree = finder.tree().expect("a search leaves its tree");
    let nodes = tree.read_nodes().unwrap();
    let links = tree.read_links().unwrap();
    let positions = tree.read_positions().unwrap();
    SphereTree::new(&tree.layout, &nodes, &links)
        .check_point_leaves(&positions)
        .unwrap_or_else(|e| panic!("{case}: tree check failed: {e}"));
    assert_eq!(links, Links::new(&tree.layout));
    assert_matches_cpu_twins(tree, &lists, &nodes, &links, &positions, cloud, case);
    let visits = finder.last_visits().expect("visit statistics are recorded");
    assert!(visits.max >= 1 && visits.mean >= 1.0, "{case}: {visits:?}");
}

/// The GPU build and traversal against their CPU twins: every node sphere close to the CPU
/// reduction's (the GPU may round differently, never by more than the padding covers), and
/// for a sample of queries the CPU walk finds the same neighbours, visiting the same number
/// of nodes as the GPU walk did.
fn assert_matches_cpu_twins(
    tree: &neighbench::gpu::quadtree::Quadtree,
    lists: &neighbench::neighbours::NeighbourLists,
    nodes: &[[f32; 4]],
    links: &Links,
    positions: &[[f32; 3]],
    cloud: &Cloud,
    case: &str,
) {
    let spacing = cloud.lattice.spacing;
    assert_each_node_reduces_its_children(&tree.layout, nodes, positions, spacing, case);
    // Where the GPU's arithmetic is the CPU's own (a software driver), the whole tree is the
    // CPU build's, bit for bit.
    if tree.context().adapter.software {
        let reference = build::eval_cpu(&tree.layout, positions, spacing);
        if let Some(node) = (0..nodes.len()).find(|&k| nodes[k] != reference[k]) {
            panic!(
                "{case}: node {node} is {:?} on the GPU, {:?} on the CPU",
                nodes[node], reference[node]
            );
        }
    }
    let layout = tree.layout;
    let walk = TraverseParameters::new(layout.leaf_base(), spacing);
    let pass = NeighbourPassParameters::search(layout.particles, cloud.radius);
    let parameters = (&walk, &pass);
    let visits = tree.read_visits().unwrap();
    let id_of_slot = tree.read_ids().unwrap();
    let cpu_tree = SphereTree::new(&tree.layout, nodes, links);
    let step = (layout.particles as usize / 97).max(1);
    for query in (0..layout.particles as usize).step_by(step) {
        let (slots, visited) = traverse::eval_cpu(&cpu_tree, positions, parameters, query as u32);
        let mut ids: Vec<u32> = slots.iter().map(|&s| id_of_slot[s as usize]).collect();
        ids.sort_unstable();
        let id = id_of_slot[query] as usize;
        assert_eq!(
            ids,
            lists.neighbours(id),
            "{case}: query slot {query}'s neighbours"
        );
        // Where the GPU's arithmetic is the CPU's own (a software driver), the visits are
        // the same; on hardware, a node at the overlap boundary may go either way (fused
        // multiply-adds round differently), so the GPU's count lies between the walks with the
        // test tightened and loosened by the f32 error bound.
        if tree.context().adapter.software {
            assert_eq!(
                visited, visits[query],
                "{case}: query slot {query}'s visits"
            );
        }
        let (fewest, most) = visit_bounds(&cpu_tree, positions, parameters, query as u32);
        assert!(
            fewest <= visits[query] && visits[query] <= most && fewest <= visited,
            "{case}: query slot {query} visits {} on the GPU, {visited} on the CPU, bounds {fewest}..={most}",
            visits[query]
        );
    }
}

/// Every leaf holds its slot's position (or is inactive), and every parent is within one
/// reduction step's rounding of [`enclosing_sphere`] applied to the GPU's own children, so
/// that errors never compound over the levels. From the same children, with `M` the largest
/// `|coordinate| + radius` among them and `u` the unit roundoff, each side's values lie
/// within these of the exact ones:
/// - the corners `c ± w`: `u M`; the centre, half their sum: `2 u M`;
/// - each offset `c − centre`: `4 u M`, and its length `L ≤ 2√3 M`: the offsets' error
///   (`4√3 u M`), the dot product's three roundings (`1.5 u L`) and the square root's ten
///   (`10 u L`): `47 u M` in all;
/// - the radius, `L + w`, then padded: one rounding of `L + w` and two of the padding
///   (`3 u (2√3 + 1) M`), `61 u M` in all.
///
/// Two sides that each stay within a bound differ by at most twice it.
fn assert_each_node_reduces_its_children(
    layout: &ImageLayout,
    nodes: &[[f32; 4]],
    positions: &[[f32; 3]],
    lattice_spacing: f32,
    case: &str,
) {
    let leaf_base = layout.leaf_base() as usize;
    for slot in 0..layout.slots() as usize {
        let expected = match positions.get(slot) {
            Some(p) if slot < layout.particles as usize => [p[0], p[1], p[2], 0.0],
            _ => INACTIVE,
        };
        assert_eq!(
            nodes[leaf_base + slot],
            expected,
            "{case}: leaf of slot {slot}"
        );
    }
    let absolute_padding = ABSOLUTE_PADDING_STEPS * lattice_spacing;
    let u = UNIT_ROUNDOFF;
    for level in 1..=layout.levels {
        let (base, child_base) = (layout.level_base(level), layout.level_base(level - 1));
        for j in 0..layout.level_size(level) {
            let first = (child_base + 4 * j) as usize;
            let children = &nodes[first..first + 4];
            let node = (base + j) as usize;
            let (gpu, cpu) = (nodes[node], enclosing_sphere(children, absolute_padding));
            if cpu == INACTIVE {
                assert_eq!(gpu, INACTIVE, "{case}: node {node} has no active child");
                continue;
            }
            let largest = children
                .iter()
                .filter(|c| c[3] >= 0.0)
                .map(|c| c[0].abs().max(c[1].abs()).max(c[2].abs()) + c[3])
                .fold(0.0f32, f32::max);
            let centre_bound = 2.0 * 2.0 * u * largest;
            let radius_bound = 2.0 * 61.0 * u * largest;
            assert!(
                (0..3).all(|k| (gpu[k] - cpu[k]).abs() <= centre_bound)
                    && (gpu[3] - cpu[3]).abs() <= radius_bound,
                "{case}: node {node} is {gpu:?} on the GPU, {cpu:?} from its GPU children \
                 (bounds {centre_bound} and {radius_bound})"
            );
        }
    }
}

/// How far one side's density of each particle may lie from the exact value of its f32
/// inputs (positions and lists), to first order in the unit roundoff `u` ([`UNIT_ROUNDOFF`]),
/// counting every rounding of the CPU step (src/sph.rs) and of the shaders (sph_pair.wgsl,
/// neighbour_pass.wgsl), whichever has more. With `n` neighbours and `T = m poly6 h⁶` the
/// largest term, each term `(h² − r²)³` is within `22 u h⁶` (five roundings of `r²` and one
/// of the difference give `6 u h²` before the cube, then two in the cube and one for the CPU's
/// factor), and summing `n + 1` terms of at most `T` adds `n u` of their sum: `u T (n + 1)
/// (n + 24)` with the final products. The mirror walls add six shares of `ρ0`, each within
/// `60 u` (a division and a Horner polynomial of five steps).
fn density_bounds(
    state: &neighbench::sph::ParticleState,
    lists: &neighbench::neighbours::NeighbourLists,
    parameters: &neighbench::sph::SphParameters,
) -> Vec<f32> {
    let u = UNIT_ROUNDOFF as f64;
    let kernels = sph::Kernels::new(parameters.support_radius);
    let largest_term = parameters.particle_mass as f64
        * kernels.poly6 as f64
        * (parameters.support_radius as f64).powi(6);
    let walls = if parameters.walls == WallModel::Mirror {
        6.0 * 60.0 * u * parameters.rest_density as f64
    } else {
        0.0
    };
    (0..state.len())
        .map(|i| {
            let n = lists.neighbours(i).len() as f64;
            (largest_term * u * (n + 1.0) * (n + 24.0) + walls) as f32
        })
        .collect()
}

/// How far one side's acceleration of each particle may lie from the exact value of its f32
/// inputs (positions, velocities, lists and the same `density` on both sides), to first order
/// in `u` as in [`density_bounds`]. Each pair's pressure term is at most `P = m spiky h²
/// (|p_i| + |p_j|) / 2ρ_j`, within `58 u P`: two roundings of each pressure, two divisions, the
/// square root and the falloff `h − r`, whose error is `13 u h`. Its viscosity term is at most
/// `V = μ m lap h |v_j − v_i| / ρ_j`, within `22 u V` and the rounding of the velocity
/// difference. The `2n` sums add `2n u` of `Σ (P + V)`. The wall force is at most `3√3 |p_i| /
/// h`, within `400 u / h` of each share. The division by `ρ_i` adds `5 u`, and gravity one
/// rounding. The bound follows the sizes of the terms, not of their sum: pressure forces
/// cancel in the bulk.
fn acceleration_bounds(
    state: &neighbench::sph::ParticleState,
    lists: &neighbench::neighbours::NeighbourLists,
    parameters: &neighbench::sph::SphParameters,
    density: &[f32],
    acceleration: &[[f32; 3]],
) -> Vec<f32> {
    let u = UNIT_ROUNDOFF as f64;
    let kernels = sph::Kernels::new(parameters.support_radius);
    let h = parameters.support_radius as f64;
    let m = parameters.particle_mass as f64;
    let mu = parameters.viscosity as f64;
    let spiky = kernels.spiky_gradient as f64;
    let laplacian = kernels.viscosity_laplacian as f64;
    let pressure = |i: usize| (parameters.pressure(density[i]) as f64).abs();
    let length = |a: [f32; 3]| {
        let a = a.map(f64::from);
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
    };
    let gravity = length(parameters.gravity);
    (0..state.len())
        .map(|i| {
            let v_i = state.velocities[i];
            let (mut sizes, mut errors) = (0.0f64, 0.0f64);
            let neighbours = lists.neighbours(i);
            for &j in neighbours {
                let j = j as usize;
                let rho_j = density[j] as f64;
                let pressure_term = m * spiky * h * h / (2.0 * rho_j) * (pressure(i) + pressure(j));
                let v_j = state.velocities[j];
                let viscosity_scale = mu * m * laplacian * h / rho_j;
                let viscosity_term =
                    viscosity_scale * length(std::array::from_fn(|a| v_j[a] - v_i[a]));
                errors += 58.0 * u * pressure_term
                    + 22.0 * u * viscosity_term
                    + viscosity_scale * u * (length(v_i) + length(v_j));
                sizes += pressure_term + viscosity_term;
            }
            errors += 2.0 * neighbours.len() as f64 * u * sizes;
            if parameters.walls == WallModel::Mirror {
                let wall = 3.0 * 3f64.sqrt() / h * pressure(i);
                sizes += wall;
                errors += 2.0 * 400.0 / 1.5 * u * wall;
            }
            let rho_i = density[i] as f64;
            let bound =
                errors / rho_i + 5.0 * u * sizes / rho_i + u * (length(acceleration[i]) + gravity);
            bound as f32
        })
        .collect()
}

/// The visits of `query`'s walk with the overlap test tightened and loosened by the error bound
/// of its f32 arithmetic. The test compares `|p - c|²` with `reach²`, `reach = (h + r)(1 + s)
/// + padding`: each operation is correctly rounded in WGSL as in Rust (relative error at most
/// `ε = 2⁻²⁴`), about a dozen of them, so both sides are within `16 ε` of their exact values,
/// and moving the reach by `16 ε` of its largest value (the root's) covers any rounding.
fn visit_bounds(
    tree: &SphereTree,
    positions: &[[f32; 3]],
    (parameters, pass): (&TraverseParameters, &NeighbourPassParameters),
    query: u32,
) -> (u32, u32) {
    let largest_radius = tree.nodes[..parameters.leaf_base as usize]
        .iter()
        .map(|node| node[3])
        .fold(0.0f32, f32::max);
    let largest_reach = 2.0 * (pass.support_radius + largest_radius) + parameters.reach_padding;
    let slack = 16.0 * f32::EPSILON / 2.0 * largest_reach;
    let walk = |padding: f32| {
        let shifted = TraverseParameters {
            reach_padding: padding,
            ..*parameters
        };
        traverse::eval_cpu(tree, positions, (&shifted, pass), query).1
    };
    (
        walk(parameters.reach_padding - slack),
        walk(parameters.reach_padding + slack),
    )
}

#[test]
fn identical_on_awkward_sizes() {
    let Some(_) = gpu_or_skip("identical_on_awkward_sizes") else {
        return;
    };
    let mut finder = QuadtreeFinder::plain().unwrap();
    let radius = 0.05;
    let mut sizes = vec![1usize, 2, 15071];
    for k in 1..=6u32 {
        sizes.extend([4usize.pow(k) - 1, 4usize.pow(k) + 1]);
    }
    for (case, &n) in sizes.iter().enumerate() {
        let seed = 2000 + case as u64;
        let side = side_for(n, radius, 25.0).max(radius * 0.5);
        let cloud = Cloud::new(radius as f32, &random_points(n, side, [0.0; 3], seed));
        assert_gpu_matches_brute(&mut finder, &cloud, &format!("n={n} seed={seed}"));
    }
}

#[test]
fn identical_on_ties_coincident_points_clusters_and_far_clouds() {
    let Some(_) = gpu_or_skip("identical_on_ties_coincident_points_clusters_and_far_clouds") else {
        return;
    };
    let mut finder = QuadtreeFinder::plain().unwrap();
    let s = 0.375;
    let lattice: Vec<[f64; 3]> = (0..6 * 6 * 6)
        .map(|i| {
            [
                (i % 6) as f64 * s,
                (i / 6 % 6) as f64 * s,
                (i / 36) as f64 * s,
            ]
        })
        .collect();
    assert_gpu_matches_brute(&mut finder, &Cloud::new(s as f32, &lattice), "axis ties");
    assert_gpu_matches_brute(
        &mut finder,
        &Cloud::new(5.0 * s as f32, &lattice),
        "3-4-5 ties",
    );

    let mut coincident = vec![[0.25, 0.5, 0.75]; 40];
    coincident.extend(random_points(60, 0.3, [0.1, 0.35, 0.6], 7));
    assert_gpu_matches_brute(&mut finder, &Cloud::new(0.1, &coincident), "coincident");

    let cluster = Cloud::new(1.0, &random_points(500, 0.5, [3.0, 3.0, 3.0], 11));
    assert_gpu_matches_brute(&mut finder, &cluster, "dense cluster");

    let far = random_points(3000, side_for(3000, 1.0, 20.0), [1.0e5, -3.0e5, 7.0e4], 13);
    assert_gpu_matches_brute(&mut finder, &Cloud::new(1.0, &far), "far from origin");
}

fn dam_break(particles: usize) -> Config {
    Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": {particles}, "column_width": 0.2,
                "column_depth": 0.1, "tank": [0.8, 0.5, 0.1]}}, "steps": 60,
                "time_step": 0.005}}"#
        ),
        "test",
    )
    .unwrap()
}

#[test]
fn identical_on_dam_break_states_after_some_steps() {
    let Some(_) = gpu_or_skip("identical_on_dam_break_states_after_some_steps") else {
        return;
    };
    let mut finder = QuadtreeFinder::plain().unwrap();
    let config = dam_break(3000);
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "test").unwrap();
    let mut grid = neighbours::UniformGrid::default();
    let mut wetting = sph::BedWetting::new(&parameters);
    for step in 0..=config.steps {
        if step % 20 == 0 {
            let cloud = Cloud {
                positions: state.positions.clone(),
                lattice: state.lattice,
                radius: parameters.support_radius,
            };
            assert_gpu_matches_brute(&mut finder, &cloud, &format!("dam break step {step}"));
        }
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let lists = grid.find(&input).unwrap();
        sph::step(&mut state, &mut wetting, &lists, &parameters, step + 1).unwrap();
    }
}

#[test]
fn one_gpu_sph_step_matches_the_cpu_step() {
    let Some(context) = gpu_or_skip("one_gpu_sph_step_matches_the_cpu_step") else {
        return;
    };
    // The last case turns the bed friction on, strongly, for the GPU step only: both sides
    // start a dry wetting record there.
    for (walls, bed_friction_viscosity) in [
        (WallModel::Clamp, 0.0),
        (WallModel::Mirror, 0.0),
        (WallModel::Mirror, 1e-4),
    ] {
        for (finder, structure) in [
            (
                "gpu-quadtree",
                &QuadtreePlan::NEVER_REORDERED as &dyn StructurePlan,
            ),
            ("gpu-grid", &GridPlan { divisions: 1 }),
            ("gpu-grid", &GridPlan { divisions: 2 }),
        ] {
            assert_one_step_matches_the_cpu_step(
                context.clone(),
                finder,
                structure,
                walls,
                bed_friction_viscosity,
            );
        }
    }
}

/// The GPU step of `structure` against the CPU step on the same state: lists identical, and
/// densities, accelerations and velocities each within the f32 error bound of its stage
/// ([`density_bounds`], [`acceleration_bounds`]); with the bed friction on, the friction's
/// share of the velocities must stand far above the velocities' bound.
fn assert_one_step_matches_the_cpu_step(
    context: std::sync::Arc<neighbench::gpu::GpuContext>,
    finder: &'static str,
    structure: &dyn StructurePlan,
    walls: WallModel,
    bed_friction_viscosity: f32,
) {
    // A state with motion in it: the dam after 40 CPU steps.
    let mut config = dam_break(2500);
    config.sph.walls = walls;
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "test").unwrap();
    let mut grid = neighbours::UniformGrid::default();
    let mut wetting = sph::BedWetting::new(&parameters);
    for step in 1..=40 {
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let lists = grid.find(&input).unwrap();
        sph::step(&mut state, &mut wetting, &lists, &parameters, step).unwrap();
    }
    let frictionless = parameters;
    let mut parameters = parameters;
    parameters.bed_friction_viscosity = bed_friction_viscosity;
    let plan = SimulationPlan {
        finder,
        structure,
        initial: InitialOrder::InputOrder,
        ..SimulationPlan::default()
    };
    let mut gpu = GpuSimulation::with_plan(context, &state, &parameters, plan).unwrap();
    let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
    let reference = grid.find(&input).unwrap();
    let gpu_lists = gpu.neighbour_lists().unwrap();
    assert!(
        neighbours::compare(&reference, &gpu_lists).identical(),
        "{finder}, {walls:?} walls: the GPU simulation's neighbour sets differ from cpu-grid's"
    );

    let mut cpu_state = state.clone();
    let mut wetting = sph::BedWetting::new(&parameters);
    let cpu = sph::step(&mut cpu_state, &mut wetting, &reference, &parameters, 41).unwrap();
    gpu.step(true).unwrap();
    // Each stage against the CPU's from the GPU's own inputs, so that no stage's rounding
    // is amplified by the next (a density's error times the gas stiffness, in the pressure):
    // the densities against the CPU's, the accelerations against the CPU's from the GPU's
    // densities, the velocities against the CPU's integration of the GPU's accelerations.
    // Two sides that each stay within a bound differ by at most twice it.
    let (density, acceleration) = gpu.read_fields().unwrap();
    let density_bound = density_bounds(&state, &reference, &parameters);
    for (i, (&g, &c)) in density.iter().zip(&cpu.density).enumerate() {
        assert!(
            (g - c).abs() <= 2.0 * density_bound[i],
            "{finder}, {walls:?} walls: particle {i}: GPU density {g}, CPU {c} (bound {})",
            density_bound[i]
        );
    }
    let pressure: Vec<f32> = density
        .iter()
        .map(|&rho| parameters.pressure(rho))
        .collect();
    let from_gpu_density = sph::accelerations(&state, &reference, &parameters, &density, &pressure);
    let acceleration_bound =
        acceleration_bounds(&state, &reference, &parameters, &density, &from_gpu_density);
    let norm = |a: [f32; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let distance = |a: [f32; 3], b: [f32; 3]| norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
    for (i, (&g, &c)) in acceleration.iter().zip(&from_gpu_density).enumerate() {
        assert!(
            distance(g, c) <= 2.0 * acceleration_bound[i],
            "{finder}, {walls:?} walls: particle {i}: GPU acceleration {g:?}, CPU {c:?} from the \
             GPU's densities (bound {})",
            acceleration_bound[i]
        );
    }
    // The update `v + a dt` (two roundings), the bed friction factor `1 / (1 + rate dt)` (its
    // rate has three square roots and two divisions: 41 u in all) and its product: within
    // `48 u` of `|v| + dt |a|`.
    let after = gpu.read_state().unwrap();
    let mut integrated = state.clone();
    let mut wetting = sph::BedWetting::new(&parameters);
    sph::integrate(
        &mut integrated,
        &acceleration,
        &parameters,
        &mut wetting,
        41,
    )
    .unwrap();
    let dt = parameters.time_step;
    let velocity_bound = |i: usize| {
        2.0 * 48.0 * UNIT_ROUNDOFF * (norm(state.velocities[i]) + dt * norm(acceleration[i]))
    };
    let mut tolerance = 0.0f32;
    for i in 0..state.len() {
        let difference = distance(after.velocities[i], integrated.velocities[i]);
        tolerance = tolerance.max(velocity_bound(i));
        assert!(
            difference <= velocity_bound(i),
            "{finder}, {walls:?} walls, bed ν {bed_friction_viscosity}: particle {i}: GPU and \
             CPU velocities differ by {difference} (bound {})",
            velocity_bound(i)
        );
    }
    let largest_difference = |a: &[[f32; 3]], b: &[[f32; 3]]| {
        a.iter()
            .zip(b)
            .map(|(&g, &c)| distance(g, c))
            .fold(0.0f32, f32::max)
    };
    if bed_friction_viscosity > 0.0 {
        let mut without = state.clone();
        let mut dry = sph::BedWetting::new(&frictionless);
        sph::step(&mut without, &mut dry, &reference, &frictionless, 41).unwrap();
        let friction = largest_difference(&cpu_state.velocities, &without.velocities);
        assert!(
            friction > 100.0 * tolerance,
            "{finder}: the bed friction changed velocities by only {friction}"
        );
    }
    // The integrated state stays on the lattice and in the tank.
    for p in &after.positions {
        assert_eq!(*p, after.lattice.snap_point(*p));
    }
    let moved = after
        .positions
        .iter()
        .zip(&state.positions)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        moved > 2000,
        "{finder}, {walls:?} walls: the GPU step moved {moved} particles"
    );
}

#[test]
fn gpu_blow_up_names_the_step_and_the_particle() {
    let Some(context) = gpu_or_skip("gpu_blow_up_names_the_step_and_the_particle") else {
        return;
    };
    let config = dam_break(300);
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "test").unwrap();
    // Particle 123 alone in the tank's far upper corner, with no neighbour to share its fate
    // within the step, and a velocity no step survives.
    let h = parameters.support_radius;
    let corner: [f32; 3] = std::array::from_fn(|axis| {
        let middle = 0.5 * (parameters.tank_min[axis] + parameters.tank_max[axis]);
        let far = parameters.tank_max[axis] - 3.0 * h;
        state.lattice.snap(if axis == 2 { middle } else { far })
    });
    state.positions[123] = corner;
    state.velocities[123] = [f32::INFINITY, 0.0, 0.0];
    let mut gpu = GpuSimulation::on(context, &state, &parameters).unwrap();
    // Later steps spread the non-finite values to its neighbours, which fail too: the report
    // still names the particle that failed first, by its id.
    for _ in 0..3 {
        gpu.step(false).unwrap();
    }
    let error = gpu.read_state().unwrap_err().to_string();
    assert!(
        error.contains("step 1") && error.contains("particle 123 "),
        "{error}"
    );
}

#[test]
fn errors_name_the_finder_that_raised_them() {
    let Some(context) = gpu_or_skip("errors_name_the_finder_that_raised_them") else {
        return;
    };
    // 2^30 slots: the node array alone is over 20 GB, past every adapter's binding limit,
    // so the refusal comes before any buffer is made.
    let layout = ImageLayout::for_particles(1 << 30);
    let parameters = NeighbourPassParameters::search(layout.particles, 0.1);
    for name in ["gpu-quadtree", "gpu-quadtree-bitonic"] {
        let Err(error) = Quadtree::new(context.clone(), name, layout, 1e-4, parameters) else {
            panic!("{name}: a 2^30-slot tree must be refused");
        };
        let message = error.to_string();
        assert!(
            message.contains(&format!("finder {name} failed")) && message.contains("node array"),
            "{message}"
        );
    }
}

/// Steps submitted back to back, the host never waiting between them, move the particles
/// exactly as steps waited for one by one: through the quadtree with a re-ordering (whose
/// schedule reads the step) and through the grid. Every timed step's pass times come back,
/// once each and with their own step, though more steps were in flight than the timestamp
/// ring holds.
#[test]
fn pipelined_steps_give_the_trajectories_of_synchronous_ones_and_every_timestamp_its_step() {
    use neighbench::gpu::reorder::{ReorderSchedule, ReorderStrategy};
    let Some(context) = gpu_or_skip("pipelined_steps") else {
        return;
    };
    let config = dam_break(2000);
    let Scene {
        state, parameters, ..
    } = Scene::from_config(&config, "test").unwrap();
    let steps = 40;
    for (finder, structure) in [
        (
            "gpu-quadtree-swap",
            &QuadtreePlan {
                schedule: ReorderSchedule {
                    strategy: ReorderStrategy::RandomSwap {
                        passes: None,
                        seed: 7,
                        axes: Default::default(),
                    },
                    every: 0.0,
                },
            } as &dyn StructurePlan,
        ),
        (
            "gpu-quadtree-pca",
            &QuadtreePlan {
                schedule: ReorderSchedule {
                    strategy: ReorderStrategy::Pca { lag_steps: 2 },
                    every: 0.02,
                },
            },
        ),
        ("gpu-grid", &GridPlan { divisions: 1 }),
    ] {
        let plan = || SimulationPlan {
            finder,
            structure,
            initial: InitialOrder::Bisection,
            ..SimulationPlan::default()
        };
        let mut waited =
            GpuSimulation::with_plan(context.clone(), &state, &parameters, plan()).unwrap();
        for _ in 0..steps {
            waited.step(true).unwrap();
            waited.wait().unwrap();
        }
        let mut pipelined =
            GpuSimulation::with_plan(context.clone(), &state, &parameters, plan()).unwrap();
        let mut arrived = Vec::new();
        for _ in 0..steps {
            arrived.extend(pipelined.step(true).unwrap().passes);
        }
        pipelined.wait().unwrap();
        arrived.extend(pipelined.arrived_pass_times());
        let timed: Vec<usize> = arrived.iter().map(|p| p.step).collect();
        // The re-ordering's device span: on every step for random swap, on some for PCA
        // (every 0.02 s of 0.005 s steps), on none for the grid.
        let reordered = arrived.iter().filter(|p| p.reorder_ms.is_some()).count();
        if !timed.is_empty() {
            let expected = match finder {
                "gpu-quadtree-swap" => steps,
                "gpu-grid" => 0,
                _ => reordered.clamp(1, steps - 1),
            };
            assert_eq!(reordered, expected, "{finder}: re-ordered steps timed");
            assert!(
                arrived
                    .iter()
                    .all(|p| p.reorder_ms.is_none_or(|ms| ms >= 0.0))
            );
        }
        let (a, b) = (
            waited.read_state().unwrap(),
            pipelined.read_state().unwrap(),
        );
        assert!(
            a.positions == b.positions && a.velocities == b.velocities,
            "{finder}: pipelined steps moved the particles otherwise"
        );
        assert!(
            a.positions != state.positions,
            "{finder}: the particles moved"
        );
        // Timestamps where the adapter has them (llvmpipe does): every step, once, in order.
        if !timed.is_empty() {
            assert_eq!(timed, (1..=steps).collect::<Vec<_>>(), "{finder}");
        }
    }
}

/// A GPU finder's device phases, in the order they ran, must add up to its device time on the
/// first search (the count submission, then the fill in a submission of its own, as no earlier
/// search left room for the lists) and on the next ones (one submission).
#[test]
fn a_gpu_searchs_device_phases_add_up_to_its_device_time() {
    let Some(context) = gpu_or_skip("a_gpu_searchs_device_phases_add_up_to_its_device_time") else {
        return;
    };
    if !context
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY)
    {
        eprintln!("no timestamp queries on this adapter: no device phases to check");
        return;
    }
    let radius = 0.05;
    let n = 3000;
    let cloud = Cloud::new(
        radius as f32,
        &random_points(n, side_for(n, radius, 25.0), [0.0; 3], 77),
    );
    // A re-ordering finder's re-ordering is a span of its own before the search's.
    use neighbench::gpu::reorder::ReorderStrategy;
    let bitonic = QuadtreeFinder::new(
        "gpu-quadtree-bitonic",
        ReorderStrategy::Bitonic {
            axes: Default::default(),
        },
    );
    let finders: [(Box<dyn NeighbourFinder>, &[&str]); 3] = [
        (Box::new(GridFinder::new(1).unwrap()), &["sort"]),
        (Box::new(QuadtreeFinder::plain().unwrap()), &["build"]),
        (Box::new(bitonic.unwrap()), &["reorder", "build"]),
    ];
    for (mut finder, structure) in finders {
        let name = finder.name();
        assert!(finder.phases().is_empty(), "{name}: no search yet");
        for call in 0..3 {
            finder.find(&cloud.input()).unwrap();
            let device = finder.device_ms().unwrap().expect("a device time");
            let phases = finder.phases();
            let names: Vec<&str> = phases.iter().map(|(phase, _)| *phase).collect();
            let expected = [structure, &["count", "offsets", "fill", "lists by id"]].concat();
            assert_eq!(names, expected, "{name}, call {call}");
            let sum: f64 = phases.iter().map(|(_, ms)| ms).sum();
            assert!(
                (sum - device).abs() <= 1e-9 * device.max(1.0),
                "{name}, call {call}: phases {phases:?} add up to {sum} ms, device {device} ms"
            );
            assert!(device > 0.0, "{name}, call {call}: {phases:?}");
        }
    }
}
