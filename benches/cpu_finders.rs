//! Criterion benchmark of every CPU finder on a settled 65,536-particle dam-break state, with
//! its ids as built and shuffled, and of `cpu-grid` on a 1,048,576-point settled-water cloud.
//!
//! The state is made once, outside the timed region: a stiff water column (k = 1000 J/kg,
//! negative pressures clamped) released in its tank and simulated with `cpu-grid` for
//! `NEIGHBENCH_BENCH_SETTLE_STEPS` steps (default 400), so that densities are near rest and
//! each particle has about 20 kernel neighbours. The shuffled copy renames the ids by a
//! seeded permutation: the same points, in an order that defeats any cache locality by id.
//! The large cloud is a jittered lattice (h = 1.68 spacings, about 19 neighbours each).
//! Throughput is in particles.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use neighbench::config::Config;
use neighbench::lattice::Lattice;
use neighbench::neighbours::{NeighbourFinder, SearchInput, UniformGrid};
use neighbench::rng::SplitMix64;
use neighbench::scene::Scene;
use neighbench::solvers::{Device, FINDERS};
use neighbench::sph::{self, ParticleState};

const PARTICLES: usize = 65_536;

fn settled_state() -> (ParticleState, f32) {
    let config = Config::parse(
        &format!(
            r#"{{"name": "bench-settled", "scene": {{"kind": "dam_break", "particles": {PARTICLES},
                "column_width": 0.4, "column_depth": 0.2, "tank": [0.8, 1.0, 0.2]}},
                "steps": 1, "sph": {{"gas_stiffness": 1000, "clamp_negative_pressure": true}}}}"#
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
    let mut wetting = sph::BedWetting::new(&parameters);
    for step in 1..=steps {
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let lists = grid.find(&input).expect("grid");
        sph::step(&mut state, &mut wetting, &lists, &parameters, step).expect("settling step");
    }
    (state, parameters.support_radius)
}

/// `positions` with ids renamed by a seeded permutation.
fn shuffled(positions: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut order: Vec<usize> = (0..positions.len()).collect();
    let mut random = SplitMix64::new(7);
    for i in (1..order.len()).rev() {
        order.swap(i, (random.next_u64() % (i as u64 + 1)) as usize);
    }
    order.iter().map(|&i| positions[i]).collect()
}

/// A jittered cubic lattice of `n` points (spacing 1/40 m), on the neighbench lattice of
/// `h = 1.68` spacings.
fn settled_cloud(n: usize) -> (Lattice, Vec<[f32; 3]>, f32) {
    let spacing = 1.0 / 40.0;
    let side = (n as f64).cbrt().round() as usize;
    let mut random = SplitMix64::new(12);
    let points: Vec<[f64; 3]> = (0..side * side * side)
        .map(|i| {
            let cell = [i % side, i / side % side, i / (side * side)];
            std::array::from_fn(|k| {
                (cell[k] as f64 + 0.5 + (random.next_f64() - 0.5) * 0.2) * spacing
            })
        })
        .collect();
    let radius = (1.68 * spacing) as f32;
    let (lattice, positions) = Lattice::anchor_points(radius, &points, "bench").expect("cloud");
    (lattice, positions, radius)
}

fn cpu_finders(c: &mut Criterion) {
    let (state, support_radius) = settled_state();
    let as_built = state.positions.clone();
    let shuffled = shuffled(&as_built);
    let pairs = UniformGrid::default()
        .find(&SearchInput::new(&as_built, state.lattice, support_radius))
        .unwrap()
        .pairs();
    eprintln!(
        "settled state: {PARTICLES} particles, h = {support_radius}, {pairs} pairs ({:.1} per particle)",
        pairs as f64 / PARTICLES as f64
    );
    let mut group = c.benchmark_group("cpu_finders");
    group.throughput(Throughput::Elements(PARTICLES as u64));
    group.sample_size(20);
    for (order, positions) in [("as built", &as_built), ("shuffled", &shuffled)] {
        let input = SearchInput::new(positions, state.lattice, support_radius);
        for description in FINDERS.iter().filter(|f| f.device == Device::Cpu) {
            if description.name == "cpu-brute" {
                continue; // O(n²): seconds per call at this size; it is the oracle.
            }
            let mut finder = description.create_default().unwrap();
            group.bench_with_input(
                BenchmarkId::new(description.name, format!("{PARTICLES} {order}")),
                &input,
                |b, input| b.iter(|| finder.find(input).unwrap()),
            );
        }
    }
    group.finish();

    let (lattice, positions, radius) = settled_cloud(1 << 20);
    let input = SearchInput::new(&positions, lattice, radius);
    let mut group = c.benchmark_group("cpu_grid_large");
    group.throughput(Throughput::Elements(positions.len() as u64));
    group.sample_size(10);
    let mut grid = UniformGrid::default();
    group.bench_with_input(
        BenchmarkId::new("cpu-grid", positions.len()),
        &input,
        |b, input| b.iter(|| grid.find(input).unwrap()),
    );
    group.finish();
}

// Criterion's own charts need system fonts (plotters is built with embedded fonts only here).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = cpu_finders
}
criterion_main!(benches);
