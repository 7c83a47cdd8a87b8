//! A finder of your own, registered with neighbench from another crate and run through
//! `check`, `bench` and `run` by the library, as a Rust user would: one struct that implements
//! `NeighbourFinder`, one `SolverEntry`, one `register` call. The finder is an honest sort and
//! sweep along x: particles sorted by x, each compared with the ones after it until x is more
//! than h away, every candidate decided by neighbench's exact predicate. Run it with
//! `cargo run --release --example custom_finder`; `tests/custom_finder.rs` runs it too.

use std::path::Path;

use neighbench::config::Config;
use neighbench::neighbours::{NeighbourFinder, NeighbourLists, SearchInput, are_neighbours};
use neighbench::solvers::cpu::CpuSolver;
use neighbench::solvers::{Device, SolverEntry};

/// Sort and sweep along x.
struct SweepX;

impl NeighbourFinder for SweepX {
    fn name(&self) -> &'static str {
        "sweep-x"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, neighbench::Error> {
        // One point set, one radius, an open box: the rest is refused by name.
        input.refuse_extensions(self.name())?;
        let positions = input.positions;
        let mut order: Vec<u32> = (0..positions.len() as u32).collect();
        order.sort_by(|&a, &b| positions[a as usize][0].total_cmp(&positions[b as usize][0]));
        let mut rows = vec![Vec::new(); positions.len()];
        for (k, &i) in order.iter().enumerate() {
            let p = positions[i as usize];
            for &j in &order[k + 1..] {
                let q = positions[j as usize];
                // Lattice coordinates differ exactly (docs/design.md, contract 1).
                if q[0] - p[0] > input.support_radius {
                    break;
                }
                if are_neighbours(p, q, input.radius_squared) {
                    rows[i as usize].push(j);
                    rows[j as usize].push(i);
                }
            }
        }
        Ok(NeighbourLists::from_unsorted(rows))
    }
}

/// The registry entry: a name, where it runs, how to make the finder and its CPU solver.
static SWEEP_X: SolverEntry = SolverEntry {
    name: "sweep-x",
    summary: "sort and sweep along x (an example registered by another crate)",
    device: Device::Cpu,
    parameters: &[],
    reorder: None,
    create: |_| Ok(Box::new(SweepX)),
    solver: |setup, _| Ok(Box::new(CpuSolver::new(Box::new(SweepX), setup))),
    gpu_buffers: None,
    extended_search: false,
};

/// Registers `sweep-x`, then checks it against the oracle on a seeded cloud, times it beside
/// `cpu-grid`, and runs a small breaking dam with it, all under `folder`. Returns an error
/// when any step fails or its lists differ.
pub fn demonstrate(folder: &Path) -> Result<(), Box<dyn std::error::Error>> {
    // Once per process (a second registration of the same name is refused).
    if neighbench::solvers::describe("sweep-x").is_none() {
        neighbench::solvers::register(&SWEEP_X)?;
    }
    std::fs::create_dir_all(folder)?;

    // check: its lists against the oracle's, pair for pair.
    let points = folder.join("cloud.csv");
    let mut random = neighbench::rng::SplitMix64::new(11);
    let mut text = String::from("x,y,z\n");
    for _ in 0..3000 {
        let p: [f64; 3] = std::array::from_fn(|_| random.next_f64() * 0.6);
        text.push_str(&format!("{:?},{:?},{:?}\n", p[0], p[1], p[2]));
    }
    std::fs::write(&points, text)?;
    let finders = ["sweep-x".to_string()];
    let search = neighbench::check::PointsFiles::single(&points, 0.05);
    let report = neighbench::check::check_points(&search, Some(&finders), None, None)?;
    print!("{}", report.table());
    if !report.passed() {
        return Err("sweep-x differs from the oracle".into());
    }

    // bench: its time beside cpu-grid's.
    let both = ["sweep-x".to_string(), "cpu-grid".to_string()];
    let bench = neighbench::bench::bench_points(
        &search,
        Some(&both),
        neighbench::bench::Sampling::calls(3),
        |_| {},
    )?;
    print!("{}", bench.table());
    if !bench.agree() {
        return Err("sweep-x and cpu-grid found different pair counts".into());
    }

    // run: a breaking dam stepped with it, checked against the oracle at every check step.
    let config = Config::parse(
        r#"{"name": "custom", "scene": {"kind": "dam_break", "particles": 1000,
            "column_width": 0.1, "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]},
            "steps": 30, "finders": ["sweep-x", "cpu-grid"], "check_steps": [0, 15, 30]}"#,
        "custom config",
    )?;
    let outcome = neighbench::harness::run(
        &config,
        "custom config",
        &neighbench::harness::RunOptions {
            out: folder.join("run"),
            vtk_every: 0,
            warnings: Vec::new(),
            resume: false,
        },
    )?;
    print!("{}", neighbench::analysis::summary_table(&outcome.results));
    if outcome.any_different || outcome.failures > 0 {
        return Err("the run found different sets or failed".into());
    }
    let landed = outcome.folder.commit()?;
    println!("results: {}", landed.join("results.json").display());
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let folder =
        std::env::temp_dir().join(format!("neighbench-custom-finder-{}", std::process::id()));
    let outcome = demonstrate(&folder);
    let _ = std::fs::remove_dir_all(&folder);
    outcome
}
