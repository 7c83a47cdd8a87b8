//! The CPU SPH trajectory is bit-identical whichever CPU finder feeds it, and physically sane.

use neighbench::config::Config;
use neighbench::neighbours::{self, SearchInput};
use neighbench::scene::Scene;
use neighbench::solvers::{self, Device, FINDERS};
use neighbench::sph::{self, ParticleState};

fn dam_break(particles: usize, extra: &str, steps: usize) -> Config {
    Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": {particles}, "column_width": 0.2,
                "column_depth": 0.1, "tank": [0.8, 0.5, 0.1]}}, "steps": {steps},
                "time_step": 0.005 {extra}}}"#
        ),
        "test",
    )
    .unwrap()
}

fn simulate(config: &Config, finder_name: &str) -> ParticleState {
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(config, "test").unwrap();
    let mut finder = solvers::describe(finder_name)
        .unwrap()
        .create_default()
        .unwrap();
    let mut wetting = sph::BedWetting::new(&parameters);
    for step in 1..=config.steps {
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let lists = finder.find(&input).unwrap();
        sph::step(&mut state, &mut wetting, &lists, &parameters, step).unwrap();
    }
    state
}

#[test]
fn fifty_dam_break_steps_are_bit_identical_across_cpu_finders() {
    // Müller's walls, and the committed dam's: mirrored, with the bed friction.
    for extra in [
        "",
        r#", "sph": {"walls": "mirror", "bed_friction_viscosity": 9.15e-6}"#,
    ] {
        assert_bit_identical_across_cpu_finders(&dam_break(2000, extra, 50), extra);
    }
}

fn assert_bit_identical_across_cpu_finders(config: &Config, case: &str) {
    let initial = Scene::from_config(config, "test").unwrap().state;
    let reference = simulate(config, "cpu-brute");
    let moved = reference
        .positions
        .iter()
        .zip(&initial.positions)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        moved > 1900,
        "{case}: the dam must actually move ({moved} moved)"
    );
    for finder in FINDERS.iter().filter(|f| f.device == Device::Cpu) {
        let state = simulate(config, finder.name);
        let same_bits = |a: &[[f32; 3]], b: &[[f32; 3]]| {
            a.iter()
                .flatten()
                .zip(b.iter().flatten())
                .all(|(x, y)| x.to_bits() == y.to_bits())
        };
        assert!(
            same_bits(&state.positions, &reference.positions),
            "{case} {}: positions differ from cpu-brute's",
            finder.name
        );
        assert!(
            same_bits(&state.velocities, &reference.velocities),
            "{case} {}: velocities differ from cpu-brute's",
            finder.name
        );
    }
}

/// A column as wide as the tank, which cannot flow, simulated until it rests with `walls`
/// (and the bed friction of `bed_friction_viscosity`): its state, the densities of its last
/// step and its parameters. A stiff fluid keeps it near ρ0.
fn settle_column(
    walls: &str,
    bed_friction_viscosity: f32,
) -> (ParticleState, Vec<f32>, sph::SphParameters) {
    let config = Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": 1500, "column_width": 0.1,
                "column_depth": 0.05, "tank": [0.1, 0.3, 0.05]}}, "steps": 1500,
                "sph": {{"gas_stiffness": 1000, "clamp_negative_pressure": true,
                         "walls": "{walls}",
                         "bed_friction_viscosity": {bed_friction_viscosity}}}}}"#
        ),
        "test",
    )
    .unwrap();
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "test").unwrap();
    let mut finder = neighbours::UniformGrid::default();
    let mut last = None;
    let mut wetting = sph::BedWetting::new(&parameters);
    for step in 1..=config.steps {
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let lists = neighbours::NeighbourFinder::find(&mut finder, &input).unwrap();
        let fields = sph::step(&mut state, &mut wetting, &lists, &parameters, step)
            .unwrap_or_else(|e| panic!("{walls}: the resting column blew up: {e}"));
        last = Some(fields);
    }
    (state, last.unwrap().density, parameters)
}

#[test]
fn a_resting_column_settles_near_rest_density() {
    let (state, density, parameters) = settle_column("clamp", 0.0);
    let mean = density.iter().sum::<f32>() / density.len() as f32;
    let rest = parameters.rest_density;
    assert!(
        (mean - rest).abs() < 0.03 * rest,
        "mean density {mean} is not within 3% of {rest}"
    );
    let fastest = state
        .velocities
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .fold(0.0f32, f32::max);
    assert!(
        fastest < 1.0,
        "the column has not settled: a particle moves at {fastest} m/s"
    );
    for p in &state.positions {
        for ((&x, &low), &high) in p.iter().zip(&parameters.tank_min).zip(&parameters.tank_max) {
            assert!((low..=high).contains(&x), "a particle left the tank: {p:?}");
        }
    }
}

#[test]
fn a_blow_up_names_the_step() {
    let config = dam_break(200, r#", "sph": {"gas_stiffness": 3.0}"#, 3);
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "test").unwrap();
    state.velocities[17] = [f32::NAN, 0.0, 0.0];
    let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
    let lists = neighbours::NeighbourFinder::find(&mut neighbours::BruteForce, &input).unwrap();
    let mut wetting = sph::BedWetting::new(&parameters);
    let error = sph::step(&mut state, &mut wetting, &lists, &parameters, 7).unwrap_err();
    assert_eq!(error.step, 7);
    assert!(error.reason.contains("particle"), "{error}");
}

/// The resting column of [`settle_column`] with `walls` and the bed friction: the mean
/// density, and the mean density of the wall layer (particles within h/2 of a side wall, in
/// the lower half of the column, away from the free surface).
fn settled_column(walls: &str, bed_friction_viscosity: f32) -> (f32, f32, f32) {
    let (state, density, parameters) = settle_column(walls, bed_friction_viscosity);
    let mean = density.iter().sum::<f32>() / density.len() as f32;
    let top = state.positions.iter().map(|p| p[1]).fold(0.0f32, f32::max);
    let h = parameters.support_radius;
    let (low, high) = (parameters.tank_min, parameters.tank_max);
    let layer: Vec<f32> = state
        .positions
        .iter()
        .zip(&density)
        .filter(|(p, _)| {
            let near = [0, 2]
                .iter()
                .any(|&k| p[k] - low[k] < 0.5 * h || high[k] - p[k] < 0.5 * h);
            near && p[1] < 0.5 * top && p[1] - low[1] > h
        })
        .map(|(_, &rho)| rho)
        .collect();
    assert!(layer.len() > 50, "{walls}: {} wall particles", layer.len());
    let layer_mean = layer.iter().sum::<f32>() / layer.len() as f32;
    (mean, layer_mean, parameters.rest_density)
}

#[test]
fn mirror_walls_keep_the_wall_layer_at_rest_density() {
    // The walls of the committed dam: mirrored, with the bed friction of its config.
    let (mean, layer, rest) = settled_column("mirror", 9.15e-6);
    assert!(
        (mean - rest).abs() < 0.03 * rest,
        "mirror walls: mean density {mean} is not within 3% of {rest}"
    );
    assert!(
        (layer - rest).abs() < 0.03 * rest,
        "mirror walls: the wall layer's density {layer} is not within 3% of {rest}"
    );
    // The mirror's density is added on top of the particles' own: counted twice, or with the
    // wrong share, the layer would settle visibly off ρ0.
}

#[test]
fn cpu_verlet_keeps_the_oracles_lists_through_a_200_step_dam_with_several_rebuilds() {
    let config = dam_break(1000, "", 200);
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "test").unwrap();
    let entry = solvers::describe("cpu-verlet").unwrap();
    let points = entry.test_points();
    assert!(points.len() >= 3, "cpu-verlet declares test skins");
    let mut finders: Vec<_> = points
        .iter()
        .map(|values| (values.record(), (entry.create)(values).unwrap()))
        .collect();
    let mut oracle = solvers::describe("cpu-brute")
        .unwrap()
        .create_default()
        .unwrap();
    let mut wetting = sph::BedWetting::new(&parameters);
    for step in 1..=config.steps {
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let expected = oracle.find(&input).unwrap();
        for (values, finder) in &mut finders {
            let lists = finder.find(&input).unwrap();
            let comparison = neighbours::compare(&expected, &lists);
            assert!(
                comparison.identical(),
                "step {step}: cpu-verlet {values:?}: {} missing, {} extra",
                comparison.missing,
                comparison.extra
            );
        }
        sph::step(&mut state, &mut wetting, &expected, &parameters, step).unwrap();
    }
    let mut reused = false;
    for (values, finder) in &finders {
        let counters: std::collections::BTreeMap<_, _> = finder.counters().into_iter().collect();
        let (rebuilds, skin) = (counters["rebuilds"], values["skin"]);
        eprintln!("skin {skin} h: {rebuilds} rebuilds in 200 steps");
        assert_eq!(counters["calls"], 200);
        // Every skin rebuilds several times as the dam falls; skin 0 on every step it moves.
        assert!(rebuilds >= 3, "skin {skin}: {rebuilds} rebuilds");
        if skin == 0.0 {
            assert!(rebuilds >= 190, "skin 0: {rebuilds} rebuilds");
        }
        // The widest skin must reuse its candidates on many steps, so that reuse is tested.
        reused |= rebuilds < 150;
    }
    assert!(reused, "no skin reused its candidates");
}
