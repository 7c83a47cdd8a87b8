//! Helpers shared by the integration tests: seeded clouds and the comparison with the oracle.
#![allow(dead_code)]

use neighbench::lattice::Lattice;
use neighbench::neighbours::{self, NeighbourLists, SearchInput};
use neighbench::rng::SplitMix64;
use neighbench::solvers::{self, Device, FINDERS};

/// The unit roundoff of f32, `2⁻²⁴`: the relative error of one correctly rounded operation.
/// Vulkan rounds `+`, `−` and `×` correctly (a fused multiply-add rounds once, which only
/// helps), allows 2.5 ULP for a division and, for a square root, what `1 / inversesqrt`
/// gives (2 ULP, then a division): at most 10 unit roundoffs for a square root and 5 for a
/// division, since one ULP of `x` is at most `2⁻²³ |x|`. The GPU tests' tolerances are
/// derived from it.
pub const UNIT_ROUNDOFF: f32 = f32::EPSILON / 2.0;

/// A cloud in world coordinates, snapped onto the lattice for `radius`.
pub struct Cloud {
    pub positions: Vec<[f32; 3]>,
    pub lattice: Lattice,
    pub radius: f32,
}

impl Cloud {
    pub fn new(radius: f32, points: &[[f64; 3]]) -> Self {
        let (lattice, positions) = Lattice::anchor_points(radius, points, "test").unwrap();
        Self {
            positions,
            lattice,
            radius,
        }
    }

    pub fn input(&self) -> SearchInput<'_> {
        SearchInput::new(&self.positions, self.lattice, self.radius)
    }
}

/// `n` seeded uniform points in a cube of side `side` starting at `corner`.
pub fn random_points(n: usize, side: f64, corner: [f64; 3], seed: u64) -> Vec<[f64; 3]> {
    let mut random = SplitMix64::new(seed);
    (0..n)
        .map(|_| std::array::from_fn(|axis| corner[axis] + random.next_f64() * side))
        .collect()
}

/// The side of a cube holding `n` points at about `per_ball` neighbours within `radius`.
pub fn side_for(n: usize, radius: f64, per_ball: f64) -> f64 {
    let ball = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    (n as f64 * ball / per_ball).cbrt()
}

/// The oracle's lists.
pub fn brute(cloud: &Cloud) -> NeighbourLists {
    let mut finder = solvers::describe("cpu-brute")
        .unwrap()
        .create_default()
        .unwrap();
    finder.find(&cloud.input()).unwrap()
}

/// Every registered finder, at its defaults and at each of its declared test values, must
/// return exactly the oracle's lists; `case` names the cloud. The GPU finders run where an
/// adapter is (and must, under `NEIGHBENCH_REQUIRE_GPU=1`).
pub fn assert_finders_match_brute(cloud: &Cloud, case: &str) -> NeighbourLists {
    let reference = brute(cloud);
    reference
        .validate()
        .unwrap_or_else(|e| panic!("{case}: oracle lists invalid: {e}"));
    let gpu = gpu_or_skip(case).is_some();
    for description in FINDERS.iter().filter(|f| f.device == Device::Cpu || gpu) {
        for values in description.test_points() {
            let name = format!("{} {:?}", description.name, values.record());
            let mut finder = (description.create)(&values).unwrap();
            let lists = finder
                .find(&cloud.input())
                .unwrap_or_else(|e| panic!("{case}: {name}: {e}"));
            lists
                .validate()
                .unwrap_or_else(|e| panic!("{case}: {name} lists invalid: {e}"));
            let comparison = neighbours::compare(&reference, &lists);
            assert!(
                comparison.identical(),
                "{case}: {name} differs from cpu-brute: {} missing, {} extra, first {:?}",
                comparison.missing,
                comparison.extra,
                comparison.first_differences.first()
            );
        }
    }
    reference
}

/// The GPU context, or `None` with a printed reason; with `NEIGHBENCH_REQUIRE_GPU=1` (as in
/// CI) a missing adapter fails the test instead.
pub fn gpu_or_skip(test: &str) -> Option<std::sync::Arc<neighbench::gpu::GpuContext>> {
    match neighbench::gpu::GpuContext::shared() {
        Ok(context) => Some(context),
        Err(reason) => {
            if neighbench::solvers::gpu_required() {
                panic!("{test}: NEIGHBENCH_REQUIRE_GPU=1 but no GPU adapter: {reason}");
            }
            eprintln!("SKIPPED {test}: no GPU adapter ({reason})");
            None
        }
    }
}

/// Runs the `neighbench` binary from the crate's folder.
pub fn neighbench(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

/// Runs the `neighbench` binary from the crate's folder with the variables of `set` added to
/// its environment and those of `unset` removed.
pub fn neighbench_env(args: &[&str], set: &[(&str, &str)], unset: &[&str]) -> std::process::Output {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_neighbench"));
    command.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for (name, value) in set {
        command.env(name, value);
    }
    for name in unset {
        command.env_remove(name);
    }
    command.output().expect("the binary runs")
}

/// A short run of the `ci` config into `out` with `finders` for `steps` steps.
pub fn ci_run(out: &std::path::Path, finders: &str, steps: &str) -> std::process::Output {
    neighbench(&[
        "run",
        "bench-configs/ci.json",
        "--out",
        out.to_str().unwrap(),
        "--finders",
        finders,
        "--steps",
        steps,
    ])
}
