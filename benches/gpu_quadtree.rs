//! Criterion benchmark of the GPU quadtree, per particle count, when an adapter is present:
//! `search` is one `gpu-quadtree` call as a check uses it (placement, upload, build, list
//! traversal, read-back, mapping to ids); `step` is one whole GPU SPH step (build, density and
//! force traversals, integration) with no read-back, synchronised at the end.
//!
//! States are fresh dam breaks (`NEIGHBENCH_BENCH_SIZES`, default 4096,16384,65536). On a
//! software adapter (llvmpipe) the figures only prove that it runs; the adapter is printed.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use neighbench::config::Config;
use neighbench::gpu::{GpuContext, GpuSimulation, QuadtreeFinder};
use neighbench::neighbours::{NeighbourFinder, SearchInput};
use neighbench::scene::Scene;

fn dam_break(particles: usize) -> Scene {
    let config = Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": {particles}, "column_width": 0.4,
                "column_depth": 0.2, "tank": [1.6, 1.0, 0.2]}}, "steps": 1,
                "sph": {{"gas_stiffness": 1000, "clamp_negative_pressure": true}}}}"#
        ),
        "bench",
    )
    .expect("bench config");
    Scene::from_config(&config, "bench").expect("bench scene")
}

fn gpu_quadtree(c: &mut Criterion) {
    let context = match GpuContext::shared() {
        Ok(context) => context,
        Err(reason) => {
            eprintln!("no GPU adapter, nothing to benchmark: {reason}");
            return;
        }
    };
    eprintln!(
        "adapter: {} ({}, {}){}",
        context.adapter.name,
        context.adapter.backend,
        context.adapter.device_type,
        if context.adapter.software {
            ", software driver"
        } else {
            ""
        }
    );
    let sizes: Vec<usize> = std::env::var("NEIGHBENCH_BENCH_SIZES")
        .unwrap_or_else(|_| "4096,16384,65536".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let mut group = c.benchmark_group("gpu_quadtree");
    group.sample_size(10);
    for &n in &sizes {
        let scene = dam_break(n);
        group.throughput(Throughput::Elements(n as u64));
        let mut finder = QuadtreeFinder::plain().expect("finder");
        let input = SearchInput::new(
            &scene.state.positions,
            scene.state.lattice,
            scene.parameters.support_radius,
        );
        group.bench_with_input(BenchmarkId::new("search", n), &input, |b, input| {
            b.iter(|| finder.find(input).expect("search"))
        });
        let mut simulation = GpuSimulation::on(context.clone(), &scene.state, &scene.parameters)
            .expect("simulation");
        group.bench_function(BenchmarkId::new("step", n), |b| {
            b.iter(|| {
                simulation.step(false).expect("step");
                simulation.wait().expect("wait");
            })
        });
    }
    group.finish();
}

// Criterion's own charts need system fonts (plotters is built with embedded fonts only here).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = gpu_quadtree
}
criterion_main!(benches);
