//! Particles against meshes: GPU and CPU collision queries agree, the mesh tree is sound, and
//! closed obstacles, fixed or moving, stay empty through a breaking dam. GPU parts run on the
//! software Vulkan driver in CI.

mod common;

use common::{UNIT_ROUNDOFF, gpu_or_skip};
use neighbench::config::Config;
use neighbench::gpu::GpuSimulation;
use neighbench::gpu::mesh::GpuObstacle;
use neighbench::gpu::sph::SimulationPlan;
use neighbench::mesh::collide::{self, EDGE_SLACK, inside_mesh};
use neighbench::mesh::tree::build_cpu;
use neighbench::mesh::{Obstacle, ObstacleConfig};
use neighbench::neighbours::{NeighbourFinder, SearchInput, UniformGrid};
use neighbench::rng::SplitMix64;
use neighbench::scene::Scene;
use neighbench::solvers;
use neighbench::sph::SphParameters;
use neighbench::tree::{ABSOLUTE_PADDING_STEPS, SphereTree, block_of_slot};

const SPACING: f32 = 1.0 / 65536.0;

fn obstacle(json: &str) -> Obstacle {
    let config: ObstacleConfig = serde_json::from_str(json).unwrap();
    Obstacle::from_config(&config, [0.0; 3], "test", 0).unwrap()
}

fn shapes() -> Vec<(&'static str, Obstacle)> {
    vec![
        (
            "box",
            obstacle(
                r#"{"shape": "box", "size": [0.3, 0.2, 0.25], "centre": [0.5, 0.5, 0.5], "rotation": [0.2, 0.4, 0.1], "resolution": 10}"#,
            ),
        ),
        (
            "sphere",
            obstacle(
                r#"{"shape": "sphere", "radius": 0.2, "centre": [0.5, 0.5, 0.5], "resolution": 12}"#,
            ),
        ),
        (
            "cylinder",
            obstacle(
                r#"{"shape": "cylinder", "radius": 0.15, "height": 0.3, "centre": [0.5, 0.5, 0.5], "resolution": 9}"#,
            ),
        ),
        (
            "ramp",
            obstacle(
                r#"{"shape": "ramp", "length": 0.6, "width": 0.4, "angle": 0.3, "centre": [0.5, 0.5, 0.5], "resolution": 7}"#,
            ),
        ),
    ]
}

/// Seeded segments of random length, many of them crossing the shape's surface.
fn segments(count: usize, seed: u64) -> Vec<([f32; 3], [f32; 3])> {
    let mut random = SplitMix64::new(seed);
    let mut next = || random.next_f64() as f32;
    (0..count)
        .map(|_| {
            let a = [
                0.15 + 0.7 * next(),
                0.15 + 0.7 * next(),
                0.15 + 0.7 * next(),
            ];
            let length = 0.02 + 0.3 * next();
            let d = [next() - 0.5, next() - 0.5, next() - 0.5];
            let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-6);
            (a, std::array::from_fn(|k| a[k] + length * d[k] / norm))
        })
        .collect()
}

fn open_space() -> SphParameters {
    SphParameters {
        rest_density: 1000.0,
        gas_stiffness: 1.0,
        viscosity: 0.0,
        clamp_negative_pressure: false,
        gravity: [0.0; 3],
        wall_restitution: 0.5,
        particle_mass: 1.0,
        support_radius: 0.01,
        time_step: 0.001,
        tank_min: [-10.0; 3],
        tank_max: [10.0; 3],
        walls: neighbench::sph::WallModel::Clamp,
        bed_friction_viscosity: 0.0,
    }
}

#[test]
fn a_geometry_image_file_loads_as_an_obstacle() {
    let ramp = neighbench::mesh::GeometryImage::ramp(0.4, 0.2, 0.1, 3);
    let folder = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mesh");
    std::fs::create_dir_all(&folder).unwrap();
    let path = folder.join("ramp.json");
    let json =
        serde_json::json!({"rows": ramp.rows, "columns": ramp.columns, "vertices": ramp.vertices});
    std::fs::write(&path, json.to_string()).unwrap();
    let config: ObstacleConfig = serde_json::from_value(serde_json::json!({
        "shape": "file", "path": path, "centre": [0.0, 0.0, 0.0]
    }))
    .unwrap();
    let loaded = Obstacle::from_config(&config, [0.0; 3], "test", 0).unwrap();
    assert_eq!(loaded.image, ramp);

    std::fs::write(
        &path,
        r#"{"rows": 2, "columns": 3, "vertices": [[0, 0, 0]]}"#,
    )
    .unwrap();
    let error = Obstacle::from_config(&config, [0.0; 3], "test", 0).unwrap_err();
    assert!(
        error.to_string().contains("ramp.json") && error.to_string().contains("vertices"),
        "{error}"
    );
    // Positional: the fields' values in order, with no names. Refused.
    std::fs::write(&path, "[1, 1, [[0, 0, 0]]]").unwrap();
    let error = Obstacle::from_config(&config, [0.0; 3], "test", 0).unwrap_err();
    assert!(error.to_string().contains("positional"), "{error}");
    let sphere = r#"{"shape": "sphere", "radius": 0.01, "centre": [0.3, 0.1, 0.02]}"#;
    let torus = r#"{"shape": "torus", "centre": [0, 0, 0]}"#;
    let bad_shape = format!(
        r#"{{"scene": {{"kind": "dam_break", "particles": 100, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}}, "steps": 1,
            "obstacles": [{sphere}, {sphere}, {torus}]}}"#
    );
    let error = Config::parse(&bad_shape, "cfg.json").unwrap_err();
    assert_eq!(error.field, "obstacles[2].shape");
}

#[test]
fn the_cpu_mesh_tree_is_sound_for_every_shape() {
    for (name, obstacle) in shapes() {
        let world = obstacle.world_vertices(0.0);
        let (layout, nodes) = build_cpu(&obstacle.image, &world, ABSOLUTE_PADDING_STEPS * SPACING);
        SphereTree::new(&layout, &nodes, &obstacle.links)
            .check_well_formed()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_blocks_inside_leaves(&obstacle, &world, &nodes, layout.leaf_base(), name);
    }
}

fn assert_blocks_inside_leaves(
    obstacle: &Obstacle,
    world: &[[f32; 3]],
    nodes: &[[f32; 4]],
    leaf_base: u32,
    name: &str,
) {
    let image = &obstacle.image;
    let mut active = 0;
    for (slot, leaf) in nodes[leaf_base as usize..].iter().enumerate() {
        let (row, column) = block_of_slot(slot as u32);
        let (row, column) = (row as usize, column as usize);
        let is_block = row + 1 < image.rows && column + 1 < image.columns;
        assert_eq!(leaf[3] >= 0.0, is_block, "{name}: slot {slot}");
        if !is_block {
            continue;
        }
        active += 1;
        for (r, c) in [
            (row, column),
            (row + 1, column),
            (row + 1, column + 1),
            (row, column + 1),
        ] {
            let v = world[r * image.columns + c];
            let distance = (0..3)
                .map(|k| (v[k] as f64 - leaf[k] as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                distance <= leaf[3] as f64,
                "{name}: block ({row}, {column}) sticks out of its leaf"
            );
        }
    }
    assert_eq!(
        active,
        image.blocks(),
        "{name}: every block is reachable once"
    );
}

/// `γ_k = k u / (1 - k u)`: the relative error bound of `k` roundings in a row.
fn gamma(k: f64) -> f64 {
    let u = UNIT_ROUNDOFF as f64;
    k * u / (1.0 - k * u)
}

/// How far apart two f32 evaluations of Möller–Trumbore's `t` and unit normal for segment
/// `a → b` and `triangle` may lie: twice the bound on either's distance from the exact
/// values for the same f32 inputs. Each evaluation rounds every operation correctly (fused
/// multiply-adds only round less), but its reciprocal and divisions may be off by 5 unit
/// roundoffs and its square root by 10, as Vulkan allows ([`UNIT_ROUNDOFF`]).
///
/// `t = N / D`, with `N = e2 · (s × e1)` and `D = e1 · (d × e2)`: each term of the triple
/// products passes through 8 roundings at most (the difference that forms each input, the
/// products and difference of the cross product, the product and two sums of the dot), so
/// `|ΔN| ≤ γ_8 N_abs` and `|ΔD| ≤ γ_8 D_abs`, where `_abs` is the same product over the
/// inputs' magnitudes. The normal is `C / |C|` with `C = e1 × e2`: `|ΔC_i| ≤ γ_4 C_abs_i`.
fn hit_bounds(a: [f32; 3], b: [f32; 3], triangle: &[[f32; 3]; 3]) -> (f64, [f64; 3]) {
    let u = UNIT_ROUNDOFF as f64;
    let vector = |p: [f32; 3], q: [f32; 3]| -> [f64; 3] {
        std::array::from_fn(|k| p[k] as f64 - q[k] as f64)
    };
    let cross = |x: [f64; 3], y: [f64; 3]| -> [f64; 3] {
        [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ]
    };
    let dot = |x: [f64; 3], y: [f64; 3]| -> f64 { (0..3).map(|k| x[k] * y[k]).sum() };
    let magnitude = |x: [f64; 3]| x.map(f64::abs);
    let cross_abs = |x: [f64; 3], y: [f64; 3]| -> [f64; 3] {
        let (x, y) = (magnitude(x), magnitude(y));
        [
            x[1] * y[2] + x[2] * y[1],
            x[2] * y[0] + x[0] * y[2],
            x[0] * y[1] + x[1] * y[0],
        ]
    };
    let direction = vector(b, a);
    let edge1 = vector(triangle[1], triangle[0]);
    let edge2 = vector(triangle[2], triangle[0]);
    let s = vector(a, triangle[0]);
    let numerator = dot(edge2, cross(s, edge1));
    let numerator_abs = dot(magnitude(edge2), cross_abs(s, edge1));
    let denominator = dot(edge1, cross(direction, edge2));
    let denominator_abs = dot(magnitude(edge1), cross_abs(direction, edge2));
    let t = numerator / denominator;
    let relative_denominator = gamma(8.0) * denominator_abs / denominator.abs();
    assert!(
        relative_denominator < 0.5,
        "a segment too near the triangle's plane"
    );
    // (N + ΔN) / ((D + ΔD)(1 + 5u)) (1 + u): the reciprocal's error, then the product's.
    let t_error = (gamma(8.0) * numerator_abs + t.abs() * gamma(8.0) * denominator_abs)
        / (denominator.abs() * (1.0 - relative_denominator))
        * (1.0 + 6.0 * u)
        + 6.0 * u * (1.0 + 6.0 * u) * t.abs();

    let normal = cross(edge1, edge2);
    let normal_abs = cross_abs(edge1, edge2);
    let length_squared = dot(normal, normal);
    // The squared length from the rounded components, then the dot's own 3 roundings.
    let component_error: [f64; 3] = normal_abs.map(|c| gamma(4.0) * c);
    let length_squared_error = (0..3)
        .map(|k| 2.0 * normal[k].abs() * component_error[k] + component_error[k].powi(2))
        .sum::<f64>()
        + gamma(3.0) * (length_squared + 2.0 * dot(normal_abs, component_error));
    // The square root halves the relative error and adds its own; the division adds 5u.
    let relative_length = 0.5 * length_squared_error / length_squared + 10.0 * u;
    assert!(relative_length < 0.5, "a degenerate triangle");
    let length = length_squared.sqrt();
    let normal_error: [f64; 3] = std::array::from_fn(|k| {
        let moved = component_error[k] + normal[k].abs() * (relative_length + 5.0 * u);
        moved / (length * (1.0 - relative_length)) * (1.0 + 5.0 * u)
    });
    (2.0 * t_error, normal_error.map(|e| 2.0 * e))
}

/// The triangle of `obstacle` (vertices `world`) that the segment `a → b` crosses first, by
/// a test of every triangle.
fn first_triangle_crossed(
    obstacle: &Obstacle,
    world: &[[f32; 3]],
    a: [f32; 3],
    b: [f32; 3],
) -> [[f32; 3]; 3] {
    let image = &obstacle.image;
    let mut best: Option<(f32, [[f32; 3]; 3])> = None;
    for row in 0..image.rows - 1 {
        for column in 0..image.columns - 1 {
            for triangle in image.triangles(world, row, column) {
                if let Some((t, _)) =
                    collide::segment_triangle_with_slack(a, b, &triangle, EDGE_SLACK)
                    && best.is_none_or(|(best_t, _)| t < best_t)
                {
                    best = Some((t, triangle));
                }
            }
        }
    }
    best.expect("a crossed triangle").1
}

#[test]
fn gpu_and_cpu_collision_queries_agree() {
    let Some(context) = gpu_or_skip("gpu_and_cpu_collision_queries_agree") else {
        return;
    };
    let padding = ABSOLUTE_PADDING_STEPS * SPACING;
    for (index, (name, obstacle)) in shapes().into_iter().enumerate() {
        let cases = segments(3000, 70 + index as u64);
        let n = cases.len();
        let starts: Vec<[f32; 4]> = cases.iter().map(|(a, _)| [a[0], a[1], a[2], 0.0]).collect();
        let ends: Vec<[f32; 4]> = cases.iter().map(|(_, b)| [b[0], b[1], b[2], 0.0]).collect();
        let previous = context.storage_buffer("starts", &starts);
        let positions = context.storage_buffer("ends", &ends);
        let velocities = context.zeroed_buffer::<[f32; 4]>("velocities", n);
        let visits = context.zeroed_buffer::<u32>("visits", n);
        let hits = context.zeroed_buffer::<[f32; 4]>("hits", n);
        let gpu = GpuObstacle::new(
            &context,
            &obstacle,
            n as u32,
            &open_space(),
            SPACING,
            &previous,
            &positions,
            &velocities,
            &visits,
            &hits,
            false,
        );
        gpu.prepare(&context, 0.0, 0.0);
        let mut encoder = context.device.create_command_encoder(&Default::default());
        gpu.encode(&mut encoder);
        context.submit_and_wait("test", encoder).unwrap();
        let gpu_hits: Vec<[f32; 4]> = context.read_buffer("test", &hits, n).unwrap();

        let world = obstacle.world_vertices(0.0);
        let (layout, nodes) = build_cpu(&obstacle.image, &world, padding);
        let gpu_nodes: Vec<[f32; 4]> = context
            .read_buffer("test", gpu.nodes_buffer(), layout.node_count() as usize)
            .unwrap();
        SphereTree::new(&layout, &gpu_nodes, &obstacle.links)
            .check_well_formed()
            .unwrap_or_else(|e| panic!("{name} (GPU tree): {e}"));
        assert_blocks_inside_leaves(&obstacle, &world, &gpu_nodes, layout.leaf_base(), name);

        let mesh_tree = collide::MeshTree::of(&obstacle, &world, &layout, &nodes, padding);
        let query = |a, b, slack| mesh_tree.collide_with_slack(a, b, slack).0;
        let (mut compared, mut hit_count) = (0, 0);
        for (k, &(a, b)) in cases.iter().enumerate() {
            let cpu = query(a, b, EDGE_SLACK);
            // Grazing: the outcome changes when the triangles grow or shrink a little.
            let grown = query(a, b, 1e-3).map(|h| h.t);
            let shrunk = query(a, b, -1e-3).map(|h| h.t);
            let near_end = cpu.is_some_and(|h| h.t < 1e-3 || h.t > 1.0 - 1e-3);
            if grown.is_some() != shrunk.is_some()
                || grown.zip(shrunk).is_some_and(|(g, s)| (g - s).abs() > 1e-4)
                || near_end
            {
                continue;
            }
            compared += 1;
            let gpu = gpu_hits[k];
            match cpu {
                None => assert!(
                    gpu[3] < 0.0,
                    "{name} segment {k}: GPU hit at t = {}, CPU missed",
                    gpu[3]
                ),
                Some(hit) => {
                    hit_count += 1;
                    assert!(
                        gpu[3] >= 0.0,
                        "{name} segment {k}: CPU hit at t = {}, GPU missed",
                        hit.t
                    );
                    let triangle = first_triangle_crossed(&obstacle, &world, a, b);
                    let (t_bound, normal_bound) = hit_bounds(a, b, &triangle);
                    let t_difference = (gpu[3] as f64 - hit.t as f64).abs();
                    assert!(
                        t_difference <= t_bound,
                        "{name} segment {k}: t differs by {t_difference}, bound {t_bound}"
                    );
                    for axis in 0..3 {
                        let difference = (gpu[axis] as f64 - hit.normal[axis] as f64).abs();
                        assert!(
                            difference <= normal_bound[axis],
                            "{name} segment {k}: normals {gpu:?} vs {:?}, bound {normal_bound:?}",
                            hit.normal
                        );
                    }
                }
            }
        }
        assert!(compared > 2500, "{name}: only {compared} clear segments");
        assert!(hit_count > 100, "{name}: only {hit_count} hits to compare");
    }
}

fn obstacle_scene(obstacle: &str) -> Scene {
    let config = Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": 1500, "column_width": 0.1,
                "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}}, "steps": {STEPS},
                "time_step": 0.001, "sph": {{"gas_stiffness": 200, "clamp_negative_pressure": true}},
                "obstacles": [{obstacle}]}}"#
        ),
        "test",
    )
    .unwrap();
    Scene::from_config(&config, "test").unwrap()
}

/// Steps of the obstacle scenes: long enough for the front to pass the obstacle.
const STEPS: usize = 500;

const FIXED: &str = r#"{"shape": "box", "size": [0.04, 0.07, 0.1], "centre": [0.13, 0.025, 0.025], "resolution": 8}"#;
const PADDLE: &str = r#"{"shape": "box", "size": [0.08, 0.02, 0.1], "centre": [0.15, 0.035, 0.025], "angular_velocity": [0.0, 0.0, 5.0], "resolution": 8}"#;

fn count_inside(scene: &Scene, positions: &[[f32; 3]], time: f64) -> usize {
    let obstacle = &scene.obstacles[0];
    let world = obstacle.world_vertices(time);
    positions
        .iter()
        .filter(|&&p| inside_mesh(&obstacle.image, &world, p))
        .count()
}

#[test]
fn closed_obstacles_stay_empty_on_the_cpu() {
    for (name, json) in [("fixed box", FIXED), ("rotating paddle", PADDLE)] {
        let scene = obstacle_scene(json);
        let (mut state, parameters) = (scene.state.clone(), scene.parameters);
        let mut grid = UniformGrid::default();
        let mut wetting = neighbench::sph::BedWetting::new(&parameters);
        let mut hits = 0;
        for step in 1..=STEPS {
            let input =
                SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
            let lists = grid.find(&input).unwrap();
            let advanced = solvers::cpu::advance(
                &mut state,
                &lists,
                &parameters,
                &mut wetting,
                &scene.obstacles,
                step,
            )
            .unwrap();
            hits += advanced.collisions.unwrap().hits;
            let inside = count_inside(
                &scene,
                &state.positions,
                step as f64 * parameters.time_step as f64,
            );
            assert_eq!(
                inside, 0,
                "{name}: {inside} particles inside the obstacle after step {step}"
            );
        }
        assert!(
            hits > 100,
            "{name}: the flow must reach the obstacle ({hits} hits)"
        );
    }
}

#[test]
fn closed_obstacles_stay_empty_on_the_gpu() {
    let Some(context) = gpu_or_skip("closed_obstacles_stay_empty_on_the_gpu") else {
        return;
    };
    for (name, json) in [("fixed box", FIXED), ("rotating paddle", PADDLE)] {
        let scene = obstacle_scene(json);
        let plan = SimulationPlan {
            obstacles: &scene.obstacles,
            ..SimulationPlan::default()
        };
        let mut simulation =
            GpuSimulation::with_plan(context.clone(), &scene.state, &scene.parameters, plan)
                .unwrap();
        let mut touched = false;
        for step in 1..=STEPS {
            simulation.step(false).unwrap();
            if step % 5 == 0 {
                let state = simulation.read_state().unwrap();
                let time = step as f64 * scene.parameters.time_step as f64;
                let inside = count_inside(&scene, &state.positions, time);
                assert_eq!(
                    inside, 0,
                    "{name}: {inside} particles inside the obstacle after step {step}"
                );
                let visits = simulation.collision_statistics().unwrap().unwrap();
                touched |= visits.max > 1;
            }
        }
        assert!(
            touched,
            "{name}: the collision queries never went below the root"
        );
    }
}
