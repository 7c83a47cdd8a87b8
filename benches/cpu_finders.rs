//! Criterion benchmark of every CPU finder on a settled 65,536-particle dam-break state.
//!
//! The state is made once, outside the timed region: a stiff water column (k = 1000 J/kg,
//! negative pressures clamped) released in its tank and simulated with `cpu-grid` for
//! `NEIGHBENCH_BENCH_SETTLE_STEPS` steps (default 400), so that densities are near rest and
//! each particle has about 20 kernel neighbours. Throughput is in particles.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use neighbench::config::Config;
use neighbench::neighbours::{NeighbourFinder, SearchInput, UniformGrid};
use neighbench::scene::Scene;
use neighbench::solvers::{Device, FINDERS};
use neighbench::sph::{self, ParticleState};

const PARTICLES: usize = 65_536;

fn settled_state() -> (ParticleState, f32) {
    let config = Config::parse(
        &format!(
            r#"{{"name": "bench-settled", "scene": {{"kind": "dam_break", "particles": {PARTICLES},
                "column_width": 0.4, "column_depth": 0.2, "tank": [0.8, 1.0, 0.2]}},
                "steps": 0, "sph": {{"gas_stiffness": 1000, "clamp_negative_pressure": true}}}}"#
        ),
        "bench",
    )
    .expect("bench config");
    let steps: usize = std::env::var("NEIGHBENCH_BENCH_SETTLE_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(400);
    let Scene {
        mut state,
        parameters,
        ..
    } = Scene::from_config(&config, "bench").expect("bench scene");
    let mut grid = UniformGrid::default();
    for step in 1..=steps {
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let lists = grid.find(&input).expect("grid");
        sph::step(&mut state, &lists, &parameters, step).expect("settling step");
    }
    (state, parameters.support_radius)
}

fn cpu_finders(c: &mut Criterion) {
    let (state, support_radius) = settled_state();
    let input = SearchInput::new(&state.positions, state.lattice, support_radius);
    let pairs = UniformGrid::default().find(&input).unwrap().pairs();
    eprintln!(
        "settled state: {PARTICLES} particles, h = {support_radius}, {pairs} pairs ({:.1} per particle)",
        pairs as f64 / PARTICLES as f64
    );
    let mut group = c.benchmark_group("cpu_finders");
    group.throughput(Throughput::Elements(PARTICLES as u64));
    group.sample_size(20);
    for description in FINDERS.iter().filter(|f| f.device == Device::Cpu) {
        if description.name == "cpu-brute" {
            continue; // O(n²): seconds per call at this size; it is the oracle, not a contender.
        }
        let mut finder = (description.create)().unwrap();
        group.bench_with_input(
            BenchmarkId::new(description.name, PARTICLES),
            &input,
            |b, input| b.iter(|| finder.find(input).unwrap()),
        );
    }
    group.finish();
}

// Criterion's own charts need system fonts (plotters is built with embedded fonts only here).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = cpu_finders
}
criterion_main!(benches);
