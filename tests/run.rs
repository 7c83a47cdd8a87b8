//! `neighbench run` end to end on the `ci` config, through plotting; interrupted runs; bad
//! configs. GPU solvers run on the software Vulkan driver in CI.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{ci_run, neighbench};

use neighbench::plot::{FIGURES, figure_size};
use neighbench::results::RunResults;

fn scratch(name: &str) -> PathBuf {
    let folder = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("run")
        .join(name);
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let word = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (word(16), word(20))
}

/// Every figure drawn in `folder` is whole, with its CSV beside it, and flags a software
/// adapter; the time-per-step figure is always drawn. A figure without data is not drawn.
fn assert_figures(folder: &Path) {
    assert!(folder.join("time_per_step.png").is_file());
    for stem in FIGURES {
        let png = folder.join(format!("{stem}.png"));
        if !png.exists() {
            assert!(
                !folder.join(format!("{stem}.svg")).exists(),
                "{stem}.svg without its PNG"
            );
            continue;
        }
        assert!(folder.join(format!("{stem}.csv")).is_file(), "{stem}.csv");
        assert_eq!(png_size(&png), figure_size(stem), "{}", png.display());
        let svg = std::fs::read_to_string(folder.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains(&format!("width=\"{}\"", figure_size(stem).0)),
            "{stem}.svg"
        );
        assert!(
            svg.contains("software driver") || !svg.contains("llvmpipe"),
            "{stem}.svg must flag a software adapter"
        );
    }
}

#[test]
fn the_ci_config_runs_end_to_end_through_plotting() {
    let out = scratch("ci");
    let output = neighbench(&[
        "run",
        "bench-configs/ci.json",
        "--out",
        out.to_str().unwrap(),
        "--vtk",
        "11",
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("median ms") && stdout.contains("results:"),
        "{stdout}"
    );
    // The harness's promise, said under the summary.
    assert!(
        stdout.contains("neighbour sets: identical to cpu-brute's in all "),
        "{stdout}"
    );

    let results = RunResults::load(&out.join("results.json"))
        .expect("results.json parses against the schema");
    assert_eq!(results.schema_version, 2);
    assert_eq!(results.name, "ci");
    assert!(!results.machine.cpu_model.is_empty() && results.machine.cores >= 1);
    // 2 sizes × (cpu-grid, cpu-kdtree, cpu-octree, cpu-verlet at two skins, gpu-quadtree,
    // swap, bitonic, pca sync, pca late).
    assert_eq!(
        results.runs.len(),
        20,
        "{:?}",
        results.runs.iter().map(|r| &r.label).collect::<Vec<_>>()
    );
    let gpu_ran = results.machine.adapter.is_some();
    for run in &results.runs {
        if run.device == "gpu" && !gpu_ran {
            assert_eq!(run.status, "skipped");
            continue;
        }
        assert_eq!(run.status, "completed", "{}", run.label);
        assert_eq!(run.records.len(), 22, "{}", run.label);
        assert_eq!(run.records.iter().filter(|r| r.warmup).count(), 2);
        assert_eq!(run.summary.steps_timed, 20);
        assert!(run.summary.median_ms.unwrap() > 0.0);
        assert_eq!(run.checks.len(), 3, "{}", run.label);
        assert!(
            run.checks.iter().all(|c| c.status == "identical"),
            "{}: {:?}",
            run.label,
            run.checks
        );
        let last = run.records.last().unwrap();
        assert!(
            last.pairs.unwrap() > 0 && last.front.unwrap() > 0.0 && last.density_error.is_some()
        );
        if run.device == "gpu" {
            assert!(
                last.visits.is_some(),
                "{}: GPU runs record visits",
                run.label
            );
        }
    }
    // The swept skin is recorded, with what it bought.
    let verlet: Vec<_> = results
        .runs
        .iter()
        .filter(|r| r.finder == "cpu-verlet")
        .collect();
    assert_eq!(verlet.len(), 4);
    for run in &verlet {
        assert!(run.parameters.contains_key("skin"), "{}", run.label);
        assert!(run.counters["rebuilds"] >= 1, "{}", run.label);
    }
    if gpu_ran {
        let late = results
            .runs
            .iter()
            .find(|r| r.label.contains("2 steps late"))
            .unwrap();
        assert!(
            late.records.iter().any(|r| r.reorder_lag == Some(2)),
            "the late PCA records its lag"
        );
    } else {
        assert!(
            !neighbench::solvers::gpu_required(),
            "CI requires the GPU runs"
        );
    }
    assert_eq!(results.snapshots.len(), 2);
    assert_eq!(
        results.obstacle_outlines.len(),
        2,
        "one outline list per snapshot"
    );
    assert!(std::fs::read_dir(out.join("vtk")).unwrap().count() >= 3);
    // One file per case, size and step: the two sizes do not overwrite each other.
    assert!(out.join("vtk").join("cpu-grid_500_000011.vtk").exists());
    let vtk = std::fs::read_to_string(out.join("vtk").join("cpu-grid_1200_000011.vtk")).unwrap();
    assert!(
        vtk.starts_with("# vtk DataFile")
            && vtk.contains("SCALARS density")
            && vtk.contains("VECTORS velocity")
    );
    assert_figures(&out);

    // `plot` redraws the same set from the results file alone; the CI config has data for
    // every figure.
    for stem in FIGURES {
        for extension in ["png", "svg", "csv"] {
            std::fs::remove_file(out.join(format!("{stem}.{extension}"))).unwrap();
        }
    }
    let before = std::fs::read(out.join("results.json")).unwrap();
    // The results file, or the run's folder that holds it.
    for (k, named) in [out.join("results.json"), out.clone()].iter().enumerate() {
        if k > 0 {
            std::fs::remove_file(out.join("time_per_step.png")).unwrap();
        }
        let plotted = neighbench(&["plot", named.to_str().unwrap()]);
        assert_eq!(
            plotted.status.code(),
            Some(0),
            "{}: {}",
            named.display(),
            String::from_utf8_lossy(&plotted.stderr)
        );
        assert_figures(&out);
    }
    assert_eq!(
        before,
        std::fs::read(out.join("results.json")).unwrap(),
        "plotting never rewrites results"
    );
    // A folder with no results file is told which file it lacks.
    let empty = out.parent().unwrap().join("plot-empty-folder");
    std::fs::create_dir_all(&empty).unwrap();
    let refused = neighbench(&["plot", empty.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("results.json: cannot read"), "{stderr}");
}

#[test]
fn an_interrupted_run_leaves_no_partial_results() {
    let out = scratch("interrupted");
    let config = scratch("interrupted-config").join("long.json");
    std::fs::write(
        &config,
        r#"{"name": "long", "scene": {"kind": "dam_break", "particles": 3000, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}, "steps": 1000000,
            "finders": ["cpu-grid"], "check": false}"#,
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .args([
            "run",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run was still going"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !left.iter().any(|name| name.contains("results")),
        "left behind: {left:?}"
    );
}

fn assert_bad_config(name: &str, text: &str, needles: &[&str]) {
    let out = scratch(&format!("bad-{name}"));
    let config = out.join(format!("{name}.json"));
    std::fs::write(&config, text).unwrap();
    let output = neighbench(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{name}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for needle in needles.iter().chain(&[name]) {
        assert!(
            stderr.contains(needle),
            "{name}: `{needle}` not in {stderr}"
        );
    }
    assert!(!out.join("results.json").exists());
}

#[test]
fn bad_configs_exit_2_naming_the_field() {
    let dam = |particles: &str, extra: &str| {
        format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": {particles}, "column_width": 0.1,
                "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}}, "steps": 3 {extra}}}"#
        )
    };
    assert_bad_config("unknown-field", &dam("100", r#", "stepz": 4"#), &["stepz"]);
    assert_bad_config("empty-sweep", &dam("[]", ""), &["scene.particles", "empty"]);
    assert_bad_config(
        "empty-reorder-sweep",
        &dam("100", r#", "reorder_every": []"#),
        &["reorder_every"],
    );
    assert_bad_config(
        "unknown-solver",
        &dam("100", r#", "finders": ["gpu-octree"]"#),
        &["finders", "gpu-octree"],
    );
    assert_bad_config(
        "negative-count",
        &dam("[100, -4]", ""),
        &["scene.particles"],
    );
    assert_bad_config("zero-count", &dam("[100, 0]", ""), &["scene.particles"]);
    // It would wrap warmup_steps + steps to a few steps and run with exit 0.
    assert_bad_config(
        "huge-warmup",
        &dam("100", r#", "warmup_steps": 18446744073709551614"#),
        &["warmup_steps", "10000000"],
    );
}

#[test]
fn a_gpu_solver_whose_buffers_cannot_fit_is_refused_before_any_work() {
    let Some(_) = common::gpu_or_skip("a_gpu_solver_whose_buffers_cannot_fit") else {
        return;
    };
    let out = scratch("unfit");
    let _ = std::fs::remove_dir_all(&out);
    let output = common::neighbench_env(
        &[
            "run",
            "bench-configs/ci.json",
            "--out",
            out.to_str().unwrap(),
            "--finders",
            "cpu-grid,gpu-quadtree",
        ],
        &[("NEIGHBENCH_GPU_BINDING_LIMIT", "1000")],
        &[],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    for part in ["finder gpu-quadtree cannot run at", "(1000 bytes)"] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_failing_solver_loses_nothing_of_the_others() {
    let Some(_) = common::gpu_or_skip("a_failing_solver_loses_nothing_of_the_others") else {
        return;
    };
    let out = scratch("failing");
    // The GPU solver fails at its first submission, the CPU ones run on.
    let output = common::neighbench_env(
        &[
            "run",
            "bench-configs/ci.json",
            "--out",
            out.to_str().unwrap(),
            "--finders",
            "cpu-grid,gpu-quadtree,cpu-kdtree",
            "--steps",
            "6",
        ],
        &[("NEIGHBENCH_TEST_FAIL_GPU", "gpu-quadtree")],
        &[],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("2 of 6 cases failed"), "{stderr}");
    let results = RunResults::load(&out.join("results.json")).unwrap();
    assert_eq!(results.status, "failed");
    assert_eq!(results.runs.len(), 6);
    for run in &results.runs {
        if run.finder == "gpu-quadtree" {
            assert_eq!(run.status, "failed", "{}", run.label);
            let reason = run.reason.as_deref().unwrap();
            assert!(
                reason.contains("gpu-quadtree") && reason.contains("NEIGHBENCH_TEST_FAIL_GPU"),
                "{reason}"
            );
        } else {
            assert_eq!(run.status, "completed", "{}", run.label);
            assert_eq!(run.records.len(), 8, "{}", run.label);
            assert!(run.checks.iter().all(|c| c.status == "identical"));
        }
    }
    assert_figures(&out);
}

#[test]
fn a_run_replaces_its_folder_whole_and_refuses_what_it_cannot_write() {
    let out = scratch("replaced");
    let run_with = |out: &Path, vtk: &str| {
        neighbench(&[
            "run",
            "bench-configs/ci.json",
            "--out",
            out.to_str().unwrap(),
            "--finders",
            "cpu-grid",
            "--steps",
            "3",
            "--vtk",
            vtk,
        ])
    };
    let run = |out: &Path| run_with(out, "0");
    for vtk in ["1", "0"] {
        let output = run_with(&out, vtk);
        assert_eq!(
            output.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    assert!(out.join("results.json").exists());
    assert!(
        !out.join("vtk").exists(),
        "a stale file of an earlier run survived"
    );

    // A folder under a file cannot be written: refused before any simulation.
    let blocked = scratch("blocked");
    std::fs::write(blocked.join("file"), "").unwrap();
    let output = run(&blocked.join("file").join("out"));
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--out"));

    // A live run's lock keeps a second one out.
    let lock = out.parent().unwrap().join(".replaced.lock");
    std::fs::write(&lock, std::process::id().to_string()).unwrap();
    let output = run(&out);
    std::fs::remove_file(&lock).unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("another run"));

    // A folder that holds the config is not replaced.
    let holder = scratch("holder");
    std::fs::copy("bench-configs/ci.json", holder.join("ci.json")).unwrap();
    let output = neighbench(&[
        "run",
        holder.join("ci.json").to_str().unwrap(),
        "--out",
        holder.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(holder.join("ci.json").exists());
}

#[test]
fn duplicates_run_once_and_every_warning_is_recorded() {
    let out = scratch("duplicates");
    let output = neighbench(&[
        "run",
        "bench-configs/ci.json",
        "--out",
        out.to_str().unwrap(),
        "--finders",
        "cpu-grid,cpu-grid",
        "--particles",
        "500,500",
        "--steps",
        "3",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    let results = RunResults::load(&out.join("results.json")).unwrap();
    assert_eq!(results.runs.len(), 1, "one finder at one size");
    for needle in [
        "cpu-grid is listed twice",
        "500 particles is listed twice",
        "--steps replaces",
    ] {
        assert!(
            results.warnings.iter().any(|w| w.contains(needle)),
            "{needle}: {:?}",
            results.warnings
        );
        assert_eq!(stderr.matches(needle).count(), 1, "printed once: {stderr}");
    }
}

#[test]
fn plot_says_what_is_not_a_results_file() {
    let output = neighbench(&["plot", "bench-configs/ci.json"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("not a results file"), "{stderr}");
}

#[test]
fn a_blow_up_keeps_its_records_up_to_the_step_before_it() {
    let out = scratch("blow-up");
    let config = scratch("blow-up-config").join("blow.json");
    // Absurdly stiff water: forces overflow to infinity within a few dozen steps.
    std::fs::write(
        &config,
        r#"{"name": "blow", "scene": {"kind": "dam_break", "particles": 300, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}, "sph": {"gas_stiffness": 1e30},
            "steps": 200, "finders": ["cpu-grid"]}"#,
    )
    .unwrap();
    let output = neighbench(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    let results = RunResults::load(&out.join("results.json")).unwrap();
    let run = &results.runs[0];
    assert_eq!(run.status, "failed");
    let reason = run.reason.as_deref().unwrap();
    let step: usize = reason
        .split("at step ")
        .nth(1)
        .and_then(|rest| rest.split(':').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the reason names the step: {reason}"));
    assert!(step > 1, "{reason}");
    assert_eq!(
        run.records.len(),
        step - 1,
        "records up to the step before the blow-up"
    );
    assert!(
        results.warnings.iter().any(|w| w.contains("CFL")),
        "{:?}",
        results.warnings
    );
    assert_figures(&out);
    // `check CONFIG` steps through the same loop: it stops at the same step and keeps the
    // states it checked before it.
    let text = std::fs::read_to_string(&config).unwrap();
    let checked = config.with_file_name("blow-checked.json");
    std::fs::write(
        &checked,
        text.replace(
            r#""steps": 200"#,
            r#""steps": 200, "check_steps": [0, 1, 199]"#,
        ),
    )
    .unwrap();
    let report = out.with_file_name("blow-check.json");
    let output = neighbench(&[
        "check",
        checked.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let stopped = written["stopped"].as_str().unwrap();
    assert!(
        stopped.contains(&format!("at step {step}:")),
        "{stopped} against {reason}"
    );
    let steps: Vec<u64> = written["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, [0, 1]);
}

/// `git status --porcelain` of the checkout, untracked files listed one by one.
fn git_status(root: &Path) -> String {
    let output = Command::new("git")
        .current_dir(root)
        .args(["status", "--porcelain", "--untracked-files=all"])
        .output()
        .expect("git runs");
    assert!(output.status.success(), "git status fails");
    String::from_utf8(output.stdout).unwrap()
}

/// The quick start (`cargo run --release`, which runs `bench-configs/default.json` with no
/// `--out`) writes only where git ignores: `git status` reads the same after it as before,
/// empty on a clean clone, and the results are in `results/local/default`.
#[test]
fn the_quick_start_leaves_git_status_unchanged() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config =
        neighbench::config::Config::load(&root.join("bench-configs/default.json")).unwrap();
    let out = neighbench::harness::default_out(&config);
    assert_eq!(out, Path::new("results/local/default"));
    assert!(
        root.join(".git").exists(),
        "the tests run in a git checkout (a clean clone in CI)"
    );
    let before = git_status(root);
    let output = neighbench(&[]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(root.join(&out).join("results.json").is_file());
    assert_eq!(
        git_status(root),
        before,
        "the quick start changed the checkout"
    );
}

#[test]
fn compare_lines_up_two_runs_and_says_when_the_machines_differ() {
    let out = scratch("compare");
    let output = ci_run(&out, "cpu-grid,cpu-kdtree", "3");
    assert_eq!(output.status.code(), Some(0));
    // The run summary ends with the dam's agreement with the experiment, per solver.
    let summary = String::from_utf8_lossy(&output.stdout);
    assert!(summary.contains("against Martin & Moyce"), "{summary}");
    assert_eq!(
        summary
            .lines()
            .filter(|l| l.contains("particles  front"))
            .count(),
        4,
        "{summary}"
    );
    let a = out.join("results.json");
    // B: the same run, as if twice as slow on another machine.
    let mut other: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&a).unwrap()).unwrap();
    other["machine"]["cpu_model"] = "Another CPU".into();
    for run in other["runs"].as_array_mut().unwrap() {
        let median = run["summary"]["median_ms"].as_f64().unwrap();
        run["summary"]["median_ms"] = (2.0 * median).into();
    }
    let b = out.parent().unwrap().join("compare-other.json");
    std::fs::write(&b, other.to_string()).unwrap();

    // A run's folder stands for its results file.
    let same = neighbench(&["compare", out.to_str().unwrap(), a.to_str().unwrap()]);
    let table = String::from_utf8_lossy(&same.stdout);
    assert_eq!(same.status.code(), Some(0), "{table}");
    assert!(table.starts_with("same machine"), "{table}");
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("cpu-")).collect();
    assert_eq!(rows.len(), 4, "two finders at two sizes: {table}");
    assert!(rows.iter().all(|r| r.ends_with("1.00")), "{table}");

    let differ = neighbench(&["compare", a.to_str().unwrap(), b.to_str().unwrap()]);
    let table = String::from_utf8_lossy(&differ.stdout);
    assert!(table.starts_with("different machines"), "{table}");
    assert!(
        table.contains("Another CPU") && table.contains("vs grid"),
        "{table}"
    );
    // Twice as slow everywhere: the speed-ups over cpu-grid are unchanged.
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("cpu-")).collect();
    assert!(rows.iter().all(|r| r.ends_with("1.00")), "{table}");

    let not_results = neighbench(&["compare", a.to_str().unwrap(), "bench-configs/ci.json"]);
    assert_eq!(not_results.status.code(), Some(2));
}

#[test]
fn the_dam_snapshot_has_no_stride_aliasing() {
    // The initial 65,536-particle dam block: the snapshot must keep at least 90% of its
    // distinct x columns (every 4th id would keep a quarter of them).
    let config = neighbench::config::Config::parse(
        r#"{"scene": {"kind": "dam_break", "particles": 65536, "column_width": 0.146,
            "column_depth": 0.146, "tank": [0.584, 0.3, 0.146]}, "steps": 1}"#,
        "test",
    )
    .unwrap();
    let scene = neighbench::scene::Scene::from_config(&config, "test").unwrap();
    let columns = |ids: &mut dyn Iterator<Item = usize>| {
        let mut xs: Vec<u32> = ids.map(|i| scene.state.positions[i][0].to_bits()).collect();
        xs.sort_unstable();
        xs.dedup();
        xs.len()
    };
    let all = columns(&mut (0..scene.state.len()));
    let kept = neighbench::harness::snapshot_ids(scene.state.len());
    assert!(kept.len() <= neighbench::harness::SNAPSHOT_PARTICLES);
    let shown = columns(&mut kept.iter().copied());
    assert!(10 * shown >= 9 * all, "{shown} of {all} columns");
}

#[test]
fn plot_finishes_on_extreme_values() {
    let out = scratch("extreme");
    let output = ci_run(&out, "cpu-grid", "20");
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    // Values near f64::MAX, which a padded axis would turn into infinity.
    for run in results["runs"].as_array_mut().unwrap() {
        run["summary"]["median_ms"] = serde_json::json!(1.7e308);
        for record in run["records"].as_array_mut().unwrap() {
            record["front"] = serde_json::json!(1.7e308);
            record["height"] = serde_json::json!(1.7e308);
            record["phases_ms"]["total"] = serde_json::json!(1.7e308);
        }
    }
    let extreme = scratch("extreme-plot").join("results.json");
    std::fs::write(&extreme, results.to_string()).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .args(["plot", extreme.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > std::time::Duration::from_secs(120) {
            child.kill().unwrap();
            panic!("plot did not finish on extreme values");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    assert_eq!(status.code(), Some(0));
    assert_figures(extreme.parent().unwrap());
}

#[test]
fn compare_exits_non_zero_on_a_planted_regression_and_a_changed_result() {
    let out = scratch("compare-regression");
    let output = ci_run(&out, "cpu-grid,cpu-kdtree", "10");
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let a = out.join("results.json");
    let original: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&a).unwrap()).unwrap();
    let folder = scratch("compare-planted");
    let write = |name: &str, value: &serde_json::Value| {
        let path = folder.join(name);
        std::fs::write(&path, value.to_string()).unwrap();
        path
    };
    let compare = |b: &Path, extra: &[&str]| {
        let mut args = vec!["compare", a.to_str().unwrap(), b.to_str().unwrap()];
        args.extend_from_slice(extra);
        neighbench(&args)
    };
    // The same file: nothing changed, exit 0 with a threshold.
    let same = compare(&a, &["--threshold", "0.1"]);
    assert_eq!(
        same.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&same.stdout)
    );
    // cpu-kdtree twice as slow in B.
    let mut slower = original.clone();
    for run in slower["runs"].as_array_mut().unwrap() {
        if run["finder"] == "cpu-kdtree" {
            let median = run["summary"]["median_ms"].as_f64().unwrap();
            run["summary"]["median_ms"] = serde_json::json!(median * 2.0);
        }
    }
    let slower = write("slower.json", &slower);
    let output = compare(&slower, &["--threshold", "0.1"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("regression: cpu-kdtree"), "{stderr}");
    assert!(!stderr.contains("regression: cpu-grid"), "{stderr}");
    assert_eq!(
        compare(&slower, &[]).status.code(),
        Some(0),
        "no threshold, no verdict"
    );
    // A pair count changed at one step: machine-independent, so it differs on any machine.
    let mut changed = original.clone();
    let record = changed["runs"][0]["records"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|r| r["pairs"].is_u64())
        .unwrap();
    record["pairs"] = serde_json::json!(record["pairs"].as_u64().unwrap() + 1);
    let changed = write("changed.json", &changed);
    let output = compare(&changed, &["--threshold", "0.1"]);
    assert_eq!(output.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("DIFFER") && stdout.contains("pairs at step"),
        "{stdout}"
    );
    // Another gas stiffness and another seed simulate other things, whatever the records say;
    // fewer sizes compare where both have them.
    let mut other = original.clone();
    other["config"]["sph"]["gas_stiffness"] = serde_json::json!(1234.0);
    other["config"]["seed"] = serde_json::json!(99);
    other["config"]["scene"]["particles"] = serde_json::json!([100]);
    let other = write("other.json", &other);
    let output = compare(&other, &["--threshold", "0.1"]);
    assert_eq!(output.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("the configs simulate other things: their sph, seed differ"),
        "{stdout}"
    );
}

#[test]
fn compare_reads_bench_reports() {
    let folder = scratch("compare-bench");
    let points = folder.join("cloud.csv");
    let mut text = String::from("x,y,z\n");
    for i in 0..400 {
        text.push_str(&format!(
            "{},{},{}\n",
            (i % 8) as f64 * 0.05,
            (i / 8 % 8) as f64 * 0.05,
            (i / 64) as f64 * 0.05
        ));
    }
    std::fs::write(&points, &text).unwrap();
    let report = folder.join("a.json");
    let output = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "0.06",
        "--finders",
        "cpu-grid,cpu-kdtree",
        "--repeat",
        "3",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut slower: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let median = slower["finders"][1]["median_ms"].as_f64().unwrap();
    slower["finders"][1]["median_ms"] = serde_json::json!(median * 3.0);
    let b = folder.join("b.json");
    std::fs::write(&b, slower.to_string()).unwrap();
    let output = neighbench(&[
        "compare",
        report.to_str().unwrap(),
        b.to_str().unwrap(),
        "--threshold",
        "0.2",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("regression: cpu-kdtree"), "{stderr}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("median ms per call"), "{stdout}");
    assert!(
        stdout.contains("identical where both have them"),
        "{stdout}"
    );
    // The same points in the reverse order find as many pairs, and are still other points;
    // so is the same file searched with another radius.
    let reversed = folder.join("reversed.csv");
    let mut rows: Vec<&str> = text.lines().skip(1).collect();
    rows.reverse();
    std::fs::write(&reversed, format!("x,y,z\n{}\n", rows.join("\n"))).unwrap();
    for (cloud, radius) in [(&reversed, "0.06"), (&points, "0.07")] {
        let other = folder.join("other.json");
        let output = neighbench(&[
            "bench",
            "--points",
            cloud.to_str().unwrap(),
            "--radius",
            radius,
            "--finders",
            "cpu-grid",
            "--repeat",
            "1",
            "--report",
            other.to_str().unwrap(),
        ]);
        assert_eq!(output.status.code(), Some(0));
        let output = neighbench(&["compare", report.to_str().unwrap(), other.to_str().unwrap()]);
        let stdout = String::from_utf8_lossy(&output.stdout);
        let named = if radius == "0.06" {
            "the point sets differ: 400 points each, sha256"
        } else {
            "the radii differ: 0.06 in A, 0.07 in B"
        };
        assert!(
            stdout.contains("DIFFER") && stdout.contains(named),
            "{stdout}"
        );
    }
    // A run and a bench report are not of one kind.
    let output = neighbench(&[
        "compare",
        report.to_str().unwrap(),
        "results/default/results.json",
    ]);
    assert_eq!(output.status.code(), Some(2));
    // plot names a bench report and a check report as what they are; compare refuses a
    // check report by what it holds.
    let checked = folder.join("check.json");
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "0.06",
        "--finders",
        "cpu-grid",
        "--report",
        checked.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0));
    for (file, words) in [
        (&report, "but a `neighbench bench` report"),
        (&checked, "but a `neighbench check` report"),
    ] {
        let output = neighbench(&["plot", file.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(words), "{stderr}");
    }
    let output = neighbench(&[
        "compare",
        checked.to_str().unwrap(),
        report.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("is a `neighbench check` report, which holds verdicts"),
        "{stderr}"
    );
}

/// A dam config with `extra` fields, parsed.
fn parsed_dam(extra: &str) -> Result<neighbench::config::Config, neighbench::error::InputError> {
    neighbench::config::Config::parse(
        &format!(
            r#"{{"scene": {{"kind": "dam_break", "particles": [100, 200], "column_width": 0.1,
                "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}}, "steps": 3 {extra}}}"#
        ),
        "test.json",
    )
}

#[test]
fn sweeps_expand_each_finder_over_its_own_parameters_in_one_product() {
    let config = parsed_dam(
        r#", "finders": ["cpu-grid", "cpu-verlet", "gpu-quadtree-swap", "cpu-verlet(skin=0.05)"],
            "sweeps": {"skin": [0.1, 0.5], "reorder_every": [0, 0.25], "swap_passes": 4}"#,
    )
    .unwrap();
    let (cases, warnings) = neighbench::harness::expand(&config);
    assert!(warnings.is_empty(), "{warnings:?}");
    let labels: Vec<&str> = cases
        .iter()
        .filter(|c| c.config.particle_counts() == [100])
        .map(|c| c.label.as_str())
        .collect();
    assert_eq!(
        labels,
        [
            "cpu-grid",
            "cpu-verlet skin 0.1 h",
            "cpu-verlet skin 0.5 h",
            "gpu-quadtree-swap every 0 s, 4 passes",
            "gpu-quadtree-swap every 0.25 s, 4 passes",
            // A value the spec fixes is not swept.
            "cpu-verlet skin 0.05 h",
        ]
    );
    assert_eq!(cases.len(), 12, "both sizes");
    let verlet = cases
        .iter()
        .find(|c| c.label == "cpu-verlet skin 0.5 h")
        .unwrap();
    assert_eq!(verlet.parameters.record()["skin"], 0.5);
    // The top-level fields of older configs are the same sweeps.
    let old = parsed_dam(r#", "finders": ["gpu-quadtree-pca"], "pca_lag_steps": [0, 3]"#).unwrap();
    let labels: Vec<String> = neighbench::harness::expand(&old)
        .0
        .into_iter()
        .map(|c| c.label)
        .collect();
    assert_eq!(
        &labels[..2],
        [
            "gpu-quadtree-pca every 0 s, sync",
            "gpu-quadtree-pca every 0 s, 3 steps late"
        ]
    );
    let ignored = parsed_dam(r#", "finders": ["cpu-grid"], "sweeps": {"skin": 0.1}"#).unwrap();
    let (_, warnings) = neighbench::harness::expand(&ignored);
    assert!(
        warnings.iter().any(|w| w.contains("sweeps.skin")),
        "{warnings:?}"
    );
}

#[test]
fn a_parameter_out_of_range_unknown_or_given_twice_is_refused_by_name() {
    for (extra, needles) in [
        (
            r#", "sweeps": {"skin": [0.1, -1]}"#,
            &["sweeps.skin[1]", "skin"][..],
        ),
        (
            r#", "sweeps": {"swap_passes": 2.5}"#,
            &["sweeps.swap_passes", "whole"],
        ),
        (r#", "sweeps": {"skins": 0.1}"#, &["sweeps.skins", "skin, "]),
        (r#", "sweeps": {"skin": []}"#, &["sweeps.skin", "empty"]),
        (
            r#", "reorder_every": 0.1, "sweeps": {"reorder_every": 0.2}"#,
            &["reorder_every", "twice"],
        ),
        (
            r#", "finders": ["cpu-verlet(skin=9)"]"#,
            &["finders", "skin"],
        ),
        (
            r#", "finders": ["cpu-grid(skin=0.1)"]"#,
            &["finders", "no parameter"],
        ),
        (r#", "reorder_every": -1"#, &["reorder_every"]),
    ] {
        let error = parsed_dam(extra)
            .err()
            .unwrap_or_else(|| panic!("{extra} was taken"));
        let message = error.to_string();
        for needle in needles {
            assert!(message.contains(needle), "{extra}: {message}");
        }
    }
}

#[test]
fn a_run_records_each_cases_parameters_and_counters() {
    let folder = scratch("parameters");
    let config = folder.join("verlet.json");
    std::fs::write(
        &config,
        r#"{"name": "verlet", "scene": {"kind": "dam_break", "particles": 300, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}, "steps": 12, "time_step": 0.002,
            "finders": ["cpu-verlet"], "sweeps": {"skin": [0, 0.5]}, "snapshots": 0}"#,
    )
    .unwrap();
    let out = folder.join("out");
    let output = neighbench(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let results = RunResults::load(&out.join("results.json")).unwrap();
    let rebuilds: Vec<(f64, u64)> = results
        .runs
        .iter()
        .map(|r| (r.parameters["skin"], r.counters["rebuilds"]))
        .collect();
    assert_eq!(rebuilds.len(), 2);
    assert!(
        results
            .runs
            .iter()
            .all(|r| r.checks.iter().all(|c| c.status == "identical"))
    );
    // Skin 0 rebuilds on every search of moved points (12 steps and the checks' own lists);
    // skin 0.5 h reuses its candidates.
    assert!(rebuilds[0].1 >= 12, "{rebuilds:?}");
    assert!(rebuilds[1].1 < rebuilds[0].1, "{rebuilds:?}");
    assert!(out.join("parameters.png").is_file());
}

#[test]
fn schema_1_results_still_plot_and_compare_and_unknown_versions_are_refused_by_number() {
    // A cut of the results/default that schema 1 wrote (four runs of 40 steps, one snapshot
    // of 400 particles): no parameters, counters nor gravity.
    let committed = Path::new("tests/fixtures/results-schema-1.json");
    let old = RunResults::load(committed).unwrap();
    assert_eq!(old.schema_version, 1);
    assert!(
        old.runs
            .iter()
            .all(|r| r.gravity.is_none() && r.parameters.is_empty())
    );
    assert!((neighbench::analysis::gravity(&old) - 9.81).abs() < 1e-6);
    let folder = scratch("schema-1");
    let copy = folder.join("results.json");
    std::fs::copy(committed, &copy).unwrap();
    let plotted = neighbench(&["plot", copy.to_str().unwrap()]);
    assert!(
        plotted.status.success(),
        "{}",
        String::from_utf8_lossy(&plotted.stderr)
    );
    let compared = neighbench(&["compare", copy.to_str().unwrap(), copy.to_str().unwrap()]);
    assert!(
        compared.status.success(),
        "{}",
        String::from_utf8_lossy(&compared.stderr)
    );
    let mut future: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(committed).unwrap()).unwrap();
    future["schema_version"] = 99.into();
    let path = folder.join("future.json");
    std::fs::write(&path, future.to_string()).unwrap();
    let refused = neighbench(&["plot", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("schema_version") && stderr.contains("99") && stderr.contains("1 to 2"),
        "{stderr}"
    );
}
