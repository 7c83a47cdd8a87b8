//! The command line as users run it: exit codes, reports and one-line errors on bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{neighbench, neighbench_env};

fn scratch_file(name: &str, contents: &str) -> PathBuf {
    let folder = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&folder).unwrap();
    let path = folder.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

/// Asserts exit code 2, a one-line message containing every `needle`, and no panic.
fn assert_bad_input(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "`{needle}` not in: {stderr}");
    }
}

const CLOUD: &str = "x,y,z\n0,0,0\n1,0,0\n0.5,0.5,0\n3,3,3\n";

#[test]
fn points_check_passes_and_writes_the_report() {
    let points = scratch_file("cloud.csv", CLOUD);
    let report = points.with_file_name("report.json");
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["schema_version"], neighbench::check::SCHEMA_VERSION);
    assert_eq!(json["particles"], 4);
    assert_eq!(json["reference"], "cpu-brute");
    let finders = json["finders"].as_array().unwrap();
    assert_eq!(finders.len(), neighbench::solvers::FINDERS.len());
    for finder in finders {
        assert_eq!(finder["status"], "identical", "{finder}");
        // 0-1 at exactly 1, 0-2 and 1-2 at 0.707: three unordered pairs, six ordered.
        assert_eq!(finder["pairs"], 6, "{finder}");
        assert_eq!(finder["max_neighbours"], 2, "{finder}");
    }
}

#[test]
fn config_check_runs_a_dam_break() {
    let config = scratch_file(
        "check-dam.json",
        r#"{"scene": {"kind": "dam_break", "particles": 800, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}, "steps": 10, "check_steps": [0, 5, 10]}"#,
    );
    let output = neighbench(&["check", config.to_str().unwrap(), "--finders", "cpu-grid"]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("cpu-grid") && stdout.contains("identical"),
        "{stdout}"
    );
}

#[test]
fn missing_file() {
    assert_bad_input(
        &neighbench(&["check", "--points", "no-such-file.csv", "--radius", "0.1"]),
        &["no-such-file.csv"],
    );
    assert_bad_input(
        &neighbench(&["check", "no-such-config.json"]),
        &["no-such-config.json"],
    );
    // With no command, outside the repository: told where the default comparison lives.
    let elsewhere = std::process::Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .current_dir(env!("CARGO_TARGET_TMPDIR"))
        .output()
        .unwrap();
    assert_bad_input(
        &elsewhere,
        &["bench-configs/default.json", "repository's root"],
    );
}

#[test]
fn malformed_row_and_nan() {
    let bad = scratch_file("short-row.csv", "x,y,z\n0,0,0\n1,2\n");
    assert_bad_input(
        &neighbench(&["check", "--points", bad.to_str().unwrap(), "--radius", "1"]),
        &["short-row.csv", "line 3"],
    );
    let nan = scratch_file("nan.csv", "x,y,z\n0,NaN,0\n");
    assert_bad_input(
        &neighbench(&["check", "--points", nan.to_str().unwrap(), "--radius", "1"]),
        &["nan.csv", "line 2", "finite"],
    );
}

#[test]
fn bad_radius() {
    let points = scratch_file("radius.csv", CLOUD);
    for radius in ["-1", "0", "abc", "inf", "NaN"] {
        assert_bad_input(
            &neighbench(&[
                "check",
                "--points",
                points.to_str().unwrap(),
                "--radius",
                radius,
            ]),
            &["--radius"],
        );
    }
}

#[test]
fn unknown_finder() {
    let points = scratch_file("finder.csv", CLOUD);
    assert_bad_input(
        &neighbench(&[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,cpu-warp",
        ]),
        &["cpu-warp", "cpu-grid"],
    );
    assert_bad_input(
        &neighbench(&[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--reference",
            "cpu-warp",
        ]),
        &["cpu-warp"],
    );
}

#[test]
fn unknown_config_field() {
    let config = scratch_file(
        "unknown-field.json",
        r#"{"scene": {"kind": "dam_break", "particles": 100, "column_width": 0.1,
            "column_depth": 0.1, "tank": [0.4, 0.3, 0.1]}, "steps": 1, "stpes": 2}"#,
    );
    assert_bad_input(
        &neighbench(&["check", config.to_str().unwrap()]),
        &["unknown-field.json", "stpes"],
    );
    let nested = scratch_file(
        "bad-value.json",
        r#"{"scene": {"kind": "dam_break", "particles": -5, "column_width": 0.1,
            "column_depth": 0.1, "tank": [0.4, 0.3, 0.1]}, "steps": 1}"#,
    );
    assert_bad_input(
        &neighbench(&["check", nested.to_str().unwrap()]),
        &["bad-value.json", "scene.particles"],
    );
    let swept = scratch_file(
        "swept.json",
        r#"{"scene": {"kind": "dam_break", "particles": [100, 200], "column_width": 0.1,
            "column_depth": 0.1, "tank": [0.4, 0.3, 0.1]}, "steps": 1}"#,
    );
    assert_bad_input(
        &neighbench(&["check", swept.to_str().unwrap()]),
        &["scene.particles", "check"],
    );
}

#[test]
fn extent_too_large() {
    let wide = scratch_file("wide.csv", "x,y,z\n0,0,0\n0,20000,0\n");
    assert_bad_input(
        &neighbench(&["check", "--points", wide.to_str().unwrap(), "--radius", "1"]),
        &["wide.csv", "extent"],
    );
}

/// Runs with no usable GPU adapter: WGPU_ADAPTER_NAME names one that does not exist.
fn neighbench_without_gpu(args: &[&str], require_gpu: bool) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_neighbench"));
    command
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere");
    if require_gpu {
        command.env("NEIGHBENCH_REQUIRE_GPU", "1");
    } else {
        command.env_remove("NEIGHBENCH_REQUIRE_GPU");
    }
    command.output().expect("the binary runs")
}

#[test]
fn a_gpu_finder_without_an_adapter_is_skipped_from_the_default_list_only() {
    let points = scratch_file("no-gpu.csv", CLOUD);
    let points = points.to_str().unwrap();
    let default_list =
        neighbench_without_gpu(&["check", "--points", points, "--radius", "1"], false);
    let stdout = String::from_utf8_lossy(&default_list.stdout);
    assert_eq!(default_list.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains("gpu-quadtree") && stdout.contains("skipped"),
        "{stdout}"
    );
    assert!(
        stdout.contains("no-such-adapter-anywhere"),
        "the reason is given: {stdout}"
    );

    let named = neighbench_without_gpu(
        &[
            "check",
            "--points",
            points,
            "--radius",
            "1",
            "--finders",
            "cpu-grid,gpu-quadtree",
        ],
        false,
    );
    assert_bad_input(&named, &["gpu-quadtree"]);

    let required = neighbench_without_gpu(&["check", "--points", points, "--radius", "1"], true);
    assert_bad_input(&required, &["gpu-quadtree"]);
}

#[test]
fn bench_reports_a_gpu_finders_device_time_beside_its_export_time() {
    let Some(context) = common::gpu_or_skip("bench device time") else {
        return;
    };
    let timestamps = context
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY);
    // A jittered 16³ lattice: a few thousand pairs, every finder the same.
    let mut csv = String::from("x,y,z\n");
    for i in 0..4096u32 {
        let (x, y, z) = (i % 16, (i / 16) % 16, i / 256);
        let jitter = (i.wrapping_mul(2_654_435_761) % 1000) as f32 * 1e-5;
        csv.push_str(&format!(
            "{},{},{}\n",
            x as f32 * 0.1 + jitter,
            y as f32 * 0.1,
            z as f32 * 0.1
        ));
    }
    let points = scratch_file("bench-device.csv", &csv);
    let report = points.with_file_name("bench-device.json");
    let output = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "0.15",
        "--finders",
        "cpu-grid,gpu-grid,gpu-quadtree",
        "--repeat",
        "4",
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("device ms"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for finder in json["finders"].as_array().unwrap() {
        let gpu = finder["name"].as_str().unwrap().starts_with("gpu");
        if !gpu || !timestamps {
            assert!(finder.get("device_median_ms").is_none(), "{finder}");
            continue;
        }
        let samples = |key: &str| -> Vec<f64> {
            let values = finder[key]
                .as_array()
                .unwrap_or_else(|| panic!("{key}: {finder}"));
            values.iter().map(|v| v.as_f64().unwrap()).collect()
        };
        let (export, device) = (samples("samples_ms"), samples("device_samples_ms"));
        assert_eq!(device.len(), export.len(), "{finder}");
        // The device's passes run inside the call that the host clock times.
        for (d, e) in device.iter().zip(&export) {
            assert!(
                *d > 0.0 && d <= e,
                "device {d} ms against export {e} ms: {finder}"
            );
        }
        let (min, median, max) = (
            finder["device_min_ms"].as_f64().unwrap(),
            finder["device_median_ms"].as_f64().unwrap(),
            finder["device_max_ms"].as_f64().unwrap(),
        );
        assert!(min <= median && median <= max, "{finder}");
        // Its phases are on the device's clock, and each call's add up to its device time, so
        // the phases' lowest add up to no more than the lowest call's.
        assert_eq!(finder["phases_clock"], "device", "{finder}");
        let phases = finder["phases"].as_array().unwrap();
        let names: Vec<&str> = phases.iter().map(|p| p["name"].as_str().unwrap()).collect();
        let structure = if finder["name"] == "gpu-grid" {
            "sort"
        } else {
            "build"
        };
        assert_eq!(
            names,
            [structure, "count", "offsets", "fill", "lists by id"],
            "{finder}"
        );
        let lowest: f64 = phases.iter().map(|p| p["min_ms"].as_f64().unwrap()).sum();
        assert!(lowest > 0.0 && lowest <= min * (1.0 + 1e-9), "{finder}");
        let name = finder["name"].as_str().unwrap();
        assert!(
            stdout.lines().any(|line| line.starts_with(name)
                && line.contains(&format!(" phases (device), median ms: {structure} "))),
            "{stdout}"
        );
    }
}

#[test]
fn bench_times_each_finder_and_writes_the_report() {
    let points = scratch_file("bench.csv", CLOUD);
    let report = points.with_file_name("bench-report.json");
    let output = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--finders",
        "cpu-grid,cpu-kdtree,cpu-brute",
        "--repeat",
        "3",
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("ns/pair"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["schema_version"], 1);
    assert_eq!(json["particles"], 4);
    assert_eq!(json["radius"], 1.0);
    let finders = json["finders"].as_array().unwrap();
    assert_eq!(finders.len(), 3);
    for finder in finders {
        // The same six ordered pairs that `check` counts on this cloud.
        assert_eq!(finder["pairs"], 6, "{finder}");
        assert_eq!(finder["repeats"], 3, "{finder}");
        let (min, median, max) = (
            finder["min_ms"].as_f64().unwrap(),
            finder["median_ms"].as_f64().unwrap(),
            finder["max_ms"].as_f64().unwrap(),
        );
        assert!(min <= median && median <= max, "{finder}");
        // cpu-grid times its phases; the others do not. No phase is slower at its fastest
        // than the fastest whole call, and their fastest add up to no more than it.
        if finder["name"] == "cpu-grid" {
            let phases = finder["phases"].as_array().unwrap();
            let names: Vec<&str> = phases.iter().map(|p| p["name"].as_str().unwrap()).collect();
            assert_eq!(
                names,
                ["bounds", "sort", "query", "lists by id"],
                "{finder}"
            );
            let fastest: Vec<f64> = phases
                .iter()
                .map(|p| p["min_ms"].as_f64().unwrap())
                .collect();
            for phase in phases {
                let (phase_min, phase_median) = (
                    phase["min_ms"].as_f64().unwrap(),
                    phase["median_ms"].as_f64().unwrap(),
                );
                assert!(0.0 <= phase_min && phase_min <= phase_median, "{finder}");
            }
            assert!(fastest.iter().sum::<f64>() <= min, "{finder}");
        } else {
            assert!(finder.get("phases").is_none(), "{finder}");
        }
    }
    assert!(
        stdout.contains("cpu-grid") && stdout.contains("phases, median ms: bounds"),
        "{stdout}"
    );

    for radius in ["0", "-2", "x"] {
        assert_bad_input(
            &neighbench(&[
                "bench",
                "--points",
                points.to_str().unwrap(),
                "--radius",
                radius,
            ]),
            &["--radius"],
        );
    }
    assert_bad_input(
        &neighbench(&[
            "bench",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-warp",
        ]),
        &["--finders", "cpu-warp"],
    );
    let nan = scratch_file("bench-nan.csv", "x,y,z\n0,0,0\n1,NaN,0\n");
    assert_bad_input(
        &neighbench(&["bench", "--points", nan.to_str().unwrap(), "--radius", "1"]),
        &["bench-nan.csv", "line 3"],
    );
}

#[test]
fn gpu_commands_print_no_display_noise_on_a_headless_machine() {
    let Some(_) = common::gpu_or_skip("gpu_commands_print_no_display_noise_on_a_headless_machine")
    else {
        return;
    };
    let points = scratch_file("headless.csv", CLOUD);
    let output = neighbench_env(
        &[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "gpu-quadtree",
        ],
        &[],
        &["XDG_RUNTIME_DIR", "WAYLAND_DISPLAY"],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
}

#[test]
fn a_check_whose_gpu_finder_fails_still_reports_the_others() {
    let Some(_) = common::gpu_or_skip("a_check_whose_gpu_finder_fails_still_reports_the_others")
    else {
        return;
    };
    let points = scratch_file("failing.csv", CLOUD);
    let report = points.with_file_name("failing-report.json");
    let output = neighbench_env(
        &[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,gpu-quadtree,cpu-kdtree",
            "--report",
            report.to_str().unwrap(),
        ],
        &[("NEIGHBENCH_TEST_FAIL_GPU", "gpu-quadtree")],
        &[],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let finders = json["finders"].as_array().unwrap();
    let status = |name: &str| {
        finders
            .iter()
            .find(|f| f["name"] == name)
            .map(|f| f["status"].clone())
            .unwrap()
    };
    assert_eq!(status("cpu-grid"), "identical");
    assert_eq!(status("cpu-kdtree"), "identical");
    assert_eq!(status("gpu-quadtree"), "failed");
}

#[test]
fn a_gpu_finder_whose_buffers_cannot_fit_is_refused_before_any_work() {
    let Some(_) = common::gpu_or_skip("a_gpu_finder_whose_buffers_cannot_fit") else {
        return;
    };
    let points = scratch_file("unfit.csv", CLOUD);
    let report = points.with_file_name("unfit-report.json");
    let _ = std::fs::remove_file(&report);
    // 40 bytes: the five-node tree of four points needs 80.
    let output = neighbench_env(
        &[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,gpu-quadtree",
            "--report",
            report.to_str().unwrap(),
        ],
        &[("NEIGHBENCH_GPU_BINDING_LIMIT", "40")],
        &[],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    for part in ["gpu-quadtree", "4 particles", "80 bytes", "(40 bytes)"] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
    assert!(!report.exists(), "nothing is written");
}

const DAM: &str = r#"{"scene": {"kind": "dam_break", "particles": 100, "column_width": 0.1,
    "column_depth": 0.1, "tank": [0.4, 0.3, 0.1]}, "steps": 2}"#;

#[test]
fn objects_only_where_objects_belong_and_a_bom_is_fine() {
    let arrays = DAM.replace("\"steps\": 2}", "\"steps\": 2, \"sph\": [1, 2]}");
    let path = scratch_file("sph-array.json", &arrays);
    assert_bad_input(
        &neighbench(&["check", path.to_str().unwrap()]),
        &["sph-array.json", "sph", "object"],
    );
    let whole = scratch_file("array.json", "[1, 2, 3]");
    assert_bad_input(
        &neighbench(&["check", whole.to_str().unwrap()]),
        &["array.json", "object"],
    );
    let bom = scratch_file("bom.json", &format!("\u{feff}{DAM}"));
    let output = neighbench(&["check", bom.to_str().unwrap(), "--finders", "cpu-grid"]);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let csv = scratch_file("bom.csv", &format!("\u{feff}{CLOUD}"));
    let output = neighbench(&["check", "--points", csv.to_str().unwrap(), "--radius", "1"]);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn no_steps_and_no_name_are_refused() {
    let zero = scratch_file(
        "zero-steps.json",
        &DAM.replace("\"steps\": 2", "\"steps\": 0"),
    );
    assert_bad_input(
        &neighbench(&["check", zero.to_str().unwrap()]),
        &["steps", "between 1"],
    );
    let unnamed = scratch_file(
        "unnamed.json",
        &DAM.replace("\"steps\": 2", "\"steps\": 2, \"name\": \" \""),
    );
    assert_bad_input(&neighbench(&["run", unnamed.to_str().unwrap()]), &["name"]);
    let config = scratch_file("flags.json", DAM);
    assert_bad_input(
        &neighbench(&["run", config.to_str().unwrap(), "--steps", "0"]),
        &["--steps"],
    );
}

#[test]
fn errors_blame_the_flag_that_gave_the_value() {
    let config = scratch_file("blame.json", DAM);
    let blamed = |args: &[&str], flag: &str| {
        let output = neighbench(args);
        assert_bad_input(&output, &[flag]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            !stderr.contains("blame.json"),
            "{flag} is blamed on the file: {stderr}"
        );
    };
    let path = config.to_str().unwrap();
    blamed(&["check", path, "--reference", "cpu-warp"], "--reference");
    blamed(&["check", path, "--finders", "cpu-warp"], "--finders");
    blamed(&["run", path, "--finders", "cpu-warp"], "--finders");
    blamed(&["run", path, "--particles", "0"], "--particles");
    let points = scratch_file("blame.csv", CLOUD);
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--reference",
        "cpu-warp",
    ]);
    assert_bad_input(&output, &["--reference", "cpu-warp"]);
}

#[test]
fn a_report_is_never_written_over_an_input() {
    let points = scratch_file("precious.csv", CLOUD);
    let path = points.to_str().unwrap();
    for args in [
        vec!["check", "--points", path, "--radius", "1", "--report", path],
        vec!["bench", "--points", path, "--radius", "1", "--report", path],
    ] {
        assert_bad_input(&neighbench(&args), &["--report", "--points"]);
        assert_eq!(std::fs::read_to_string(&points).unwrap(), CLOUD, "{args:?}");
    }
    let config = scratch_file("precious.json", DAM);
    let path = config.to_str().unwrap();
    assert_bad_input(
        &neighbench(&["check", path, "--report", path]),
        &["--report", "CONFIG"],
    );
    assert_eq!(std::fs::read_to_string(&config).unwrap(), DAM);
}

#[test]
fn the_default_check_list_leaves_the_brute_oracle_out_above_its_size() {
    use neighbench::check::{Checker, Origin};
    use neighbench::solvers::select::ORACLE_DEFAULT_LIMIT;
    let origin = Origin::flag("--finders");
    let small = Checker::new(("cpu-grid", origin), (None, origin), 1000, &[]).unwrap();
    assert!(small.finder_names().contains(&"cpu-brute"));
    // The same limit as bench's: one rule for every command.
    let large = Checker::new(
        ("cpu-grid", origin),
        (None, origin),
        ORACLE_DEFAULT_LIMIT + 1,
        &[],
    )
    .unwrap();
    assert!(!large.finder_names().contains(&"cpu-brute"));
    assert!(large.finder_names().contains(&"cpu-kdtree"));
}

#[test]
fn more_pairs_than_32_bit_offsets_hold_are_refused_before_any_list() {
    // 66,000 points in a cube far smaller than the radius: 66,000 × 65,999 ordered pairs,
    // just over 2^32.
    let mut text = String::from("x,y,z\n");
    let mut random = neighbench::rng::SplitMix64::new(3);
    for _ in 0..66_000 {
        text.push_str(&format!(
            "{},{},{}\n",
            random.next_f64() * 1e-3,
            random.next_f64() * 1e-3,
            random.next_f64() * 1e-3
        ));
    }
    let points = scratch_file("crowd.csv", &text);
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--finders",
        "cpu-grid",
    ]);
    // Counted before any list is made: exit 2 naming the count and the limit, where the
    // lists themselves would have needed 17 GB.
    assert_bad_input(&output, &["4355934000", "4294967295", "--radius"]);
}

#[test]
fn outputs_are_replaced_whole_followed_through_links_and_written_through_devices() {
    use std::os::unix::fs::FileTypeExt;
    let points = scratch_file("writer.csv", CLOUD);
    let folder = points.parent().unwrap().join("writer");
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    let check = |report: &Path, slow: bool| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_neighbench"));
        command
            .args([
                "check",
                "--points",
                points.to_str().unwrap(),
                "--radius",
                "1",
            ])
            .args([
                "--finders",
                "cpu-grid",
                "--report",
                report.to_str().unwrap(),
            ]);
        if slow {
            command.env("NEIGHBENCH_TEST_SLOW_WRITES", "1");
        }
        command
    };

    // Killed in the middle of writing: the old report is intact, nothing is left beside it.
    let report = folder.join("report.json");
    std::fs::write(&report, "the previous report").unwrap();
    let mut child = check(&report, true).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        std::fs::read_to_string(&report).unwrap(),
        "the previous report"
    );
    // Nothing is left where the filesystem has unnamed files (Linux O_TMPFILE; ext4, tmpfs,
    // xfs, btrfs); elsewhere the writer falls back to a named temporary file.
    let unnamed = {
        use std::os::unix::fs::OpenOptionsExt;
        std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_TMPFILE)
            .open(&folder)
            .is_ok()
    };
    if unnamed {
        let left: Vec<_> = std::fs::read_dir(&folder)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["report.json"], "files left behind: {left:?}");
    }

    // A symlink is followed: the link stays, its target gets the report.
    let target = folder.join("real.json");
    let link = folder.join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    assert_eq!(check(&link, false).output().unwrap().status.code(), Some(0));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&target)
            .unwrap()
            .contains("schema_version")
    );

    // A device is written through, never replaced by a regular file.
    let null = Path::new("/dev/null");
    assert_eq!(check(null, false).output().unwrap().status.code(), Some(0));
    assert!(
        std::fs::metadata(null)
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn a_bogus_backend_is_named_as_such() {
    let points = scratch_file("backend.csv", CLOUD);
    let output = neighbench_env(
        &[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "gpu-quadtree",
        ],
        &[("WGPU_BACKEND", "vulcan")],
        &[],
    );
    assert_bad_input(&output, &["WGPU_BACKEND=vulcan", "vulkan"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("install a Vulkan driver"), "{stderr}");
}

#[test]
fn a_radius_whose_lattice_step_squared_is_subnormal_is_refused() {
    let points = scratch_file("tiny.csv", "x,y,z\n0,0,0\n1e-31,0,0\n");
    assert_bad_input(
        &neighbench(&[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1e-30",
        ]),
        &["--radius", "subnormal"],
    );
}

#[test]
fn require_gpu_hardware_refuses_a_software_adapter() {
    let Some(context) = common::gpu_or_skip("require_gpu_hardware_refuses_a_software_adapter")
    else {
        return;
    };
    let points = scratch_file("hardware.csv", CLOUD);
    let output = neighbench_env(
        &[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,gpu-quadtree",
        ],
        &[("NEIGHBENCH_REQUIRE_GPU", "hardware")],
        &[],
    );
    if context.adapter.software {
        assert_bad_input(
            &output,
            &["software driver", "NEIGHBENCH_REQUIRE_GPU=hardware"],
        );
    } else {
        assert_eq!(output.status.code(), Some(0));
    }
}

#[test]
fn records_name_the_build_of_neighbench_not_the_repository_they_run_in() {
    let git = |folder: &Path, args: &[&str]| {
        let output = Command::new("git")
            .arg("-C")
            .arg(folder)
            .args(args)
            .output()
            .expect("git runs");
        assert!(output.status.success(), "git {args:?}");
        String::from_utf8_lossy(&output.stdout).trim().to_string()
    };
    // The checkout the binary was built from.
    let ours = git(
        Path::new(env!("CARGO_MANIFEST_DIR")),
        &["rev-parse", "--short=12", "HEAD"],
    );
    assert!(
        neighbench::results::BUILD_COMMIT.starts_with(&ours),
        "embedded {} for checkout {ours}",
        neighbench::results::BUILD_COMMIT
    );
    // A user's repository, with a commit of its own, as the working folder.
    let theirs = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-user-repository");
    let _ = std::fs::remove_dir_all(&theirs);
    std::fs::create_dir_all(&theirs).unwrap();
    git(&theirs, &["init", "-q"]);
    std::fs::write(theirs.join("cloud.csv"), CLOUD).unwrap();
    git(&theirs, &["add", "cloud.csv"]);
    git(
        &theirs,
        &[
            "-c",
            "user.name=u",
            "-c",
            "user.email=u@example.org",
            "commit",
            "-qm",
            "points",
        ],
    );
    let their_commit = git(&theirs, &["rev-parse", "--short=12", "HEAD"]);
    let output = Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .args([
            "check",
            "--points",
            "cloud.csv",
            "--radius",
            "1",
            "--report",
            "report.json",
        ])
        .current_dir(&theirs)
        .output()
        .unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(theirs.join("report.json")).unwrap())
            .unwrap();
    let commit = report["machine"]["commit"].as_str().unwrap();
    assert_eq!(commit, neighbench::results::BUILD_COMMIT);
    assert!(!commit.starts_with(&their_commit));
    let provenance = &report["provenance"];
    assert_eq!(provenance["build_commit"], commit);
    assert_eq!(provenance["neighbench_version"], env!("CARGO_PKG_VERSION"));
    assert!(provenance["rustc"].as_str().unwrap().starts_with("rustc "));
    assert_eq!(provenance["command_line"][1], "check");
    assert_eq!(provenance["inputs"][0]["role"], "points");
    // The SHA-256 of the points file, computed here without neighbench (coreutils).
    let expected = Command::new("sha256sum")
        .arg(theirs.join("cloud.csv"))
        .output()
        .expect("sha256sum runs");
    let expected = String::from_utf8_lossy(&expected.stdout);
    assert_eq!(
        provenance["inputs"][0]["sha256"],
        expected.split_whitespace().next().unwrap()
    );
}

/// `bench --interleave` times the finders in rounds: each gets its calls, the table and the
/// report say how they were timed, and a bench without it says nothing of rounds.
#[test]
fn bench_interleaves_the_finders_calls_when_asked() {
    let points = scratch_file("bench-interleaved.csv", CLOUD);
    let report = points.with_file_name("bench-interleaved.json");
    let bench = |extra: &[&str]| {
        let mut args = vec![
            "bench",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,cpu-kdtree",
            "--repeat",
            "3",
            "--report",
            report.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let output = neighbench(&args);
        let stdout = String::from_utf8_lossy(&output.stdout).to_string();
        assert_eq!(output.status.code(), Some(0), "{stdout}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        (stdout, json)
    };
    let (stdout, json) = bench(&["--interleave"]);
    assert!(stdout.contains("threads, interleaved"), "{stdout}");
    assert_eq!(json["interleaved"], true);
    let timing = json["provenance"]["timing"].as_str().unwrap();
    assert!(
        timing.contains("interleaved: after one untimed call"),
        "{timing}"
    );
    for finder in json["finders"].as_array().unwrap() {
        assert_eq!(finder["pairs"], 6, "{finder}");
        assert_eq!(finder["repeats"], 3, "{finder}");
    }
    let (stdout, json) = bench(&[]);
    assert!(!stdout.contains("threads, interleaved"), "{stdout}");
    assert!(json.get("interleaved").is_none(), "{json}");
}

#[test]
fn bench_keeps_every_finished_finder_when_one_fails() {
    if common::gpu_or_skip("bench_keeps_every_finished_finder_when_one_fails").is_none() {
        return;
    }
    let points = scratch_file("bench-failure.csv", CLOUD);
    let report = points.with_file_name("bench-failure.json");
    let _ = std::fs::remove_file(&report);
    let output = neighbench_env(
        &[
            "bench",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,gpu-grid,cpu-kdtree",
            "--repeat",
            "3",
            "--report",
            report.to_str().unwrap(),
        ],
        &[("NEIGHBENCH_TEST_FAIL_GPU", "gpu-grid")],
        &[],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let timed: Vec<&str> = json["finders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        timed,
        ["cpu-grid", "cpu-kdtree"],
        "the finders before and after it"
    );
    assert_eq!(json["failed"][0]["name"], "gpu-grid");
    let samples = json["finders"][0]["samples_ms"].as_array().unwrap();
    assert_eq!(samples.len(), 3, "every timed call is kept");
    let q1 = json["finders"][0]["q1_ms"].as_f64().unwrap();
    let q3 = json["finders"][0]["q3_ms"].as_f64().unwrap();
    assert!(q1 <= json["finders"][0]["median_ms"].as_f64().unwrap() && q3 >= q1);
}

#[test]
fn unknown_values_of_our_environment_variables_are_refused() {
    for (name, value) in [
        ("NEIGHBENCH_REQUIRE_GPU", "true"),
        ("NEIGHBENCH_REQUIRE_GPU", "yes"),
        ("NEIGHBENCH_GPU_BINDING_LIMIT", "1GB"),
    ] {
        let output = neighbench_env(&["finders"], &[(name, value)], &[]);
        assert_bad_input(&output, &[name, value]);
    }
    let output = neighbench_env(&["finders"], &[("NEIGHBENCH_REQUIRE_GPU", "0")], &[]);
    assert_eq!(output.status.code(), Some(0));
}

#[test]
fn a_report_goes_to_a_pipe() {
    let points = scratch_file("pipe.csv", CLOUD);
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--report",
        "/dev/stdout",
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.contains("\"schema_version\""), "{stdout}");
}

#[test]
fn a_flag_that_does_not_apply_is_refused() {
    let output = neighbench(&["check", "bench-configs/ci.json", "--radius", "0.5"]);
    assert_bad_input(&output, &["--radius", "--points only"]);
}

#[test]
fn coincident_points_are_refused_by_the_bound_in_check_and_run() {
    // 300,000 copies of one point: 9e10 ordered pairs. The lower bound refuses them without
    // counting pairs one by one ("at least"), and `run` refuses what `check` refuses.
    let points = scratch_file(
        "coincident.csv",
        &format!("x,y,z\n{}", "0.5,0.5,0.5\n".repeat(300_000)),
    );
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "0.1",
        "--finders",
        "cpu-grid",
    ]);
    assert_bad_input(
        &output,
        &["--radius", "at least 89999700000 ordered neighbour pairs"],
    );
    let config = scratch_file(
        "coincident.json",
        r#"{"name": "coincident", "scene": {"kind": "points_file", "path": "coincident.csv",
            "support_radius": 0.1}, "steps": 2, "finders": ["cpu-grid"]}"#,
    );
    let out = config.with_file_name("coincident-out");
    let _ = std::fs::remove_dir_all(&out);
    let output = neighbench(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad_input(&output, &["coincident.json", "at least 89999700000"]);
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_radius_too_large_is_called_too_large_and_blamed_on_the_field_given() {
    let points = scratch_file("large-radius.csv", CLOUD);
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1e37",
    ]);
    assert_bad_input(&output, &["--radius", "too large"]);
    let config = scratch_file(
        "large-radius.json",
        r#"{"name": "large", "scene": {"kind": "points_file", "path": "large-radius.csv",
            "support_radius": 1e37}, "steps": 1, "finders": ["cpu-grid"]}"#,
    );
    let output = neighbench(&["check", config.to_str().unwrap()]);
    assert_bad_input(
        &output,
        &["large-radius.json", "scene.support_radius", "too large"],
    );
}

#[test]
fn an_unwritable_report_is_refused_before_any_work() {
    let points = scratch_file("unwritable.csv", CLOUD);
    let blocker = scratch_file("blocker", "a file, not a folder");
    let report = blocker.join("report.json");
    for command in ["check", "bench"] {
        let output = neighbench(&[
            command,
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--report",
            report.to_str().unwrap(),
        ]);
        assert_bad_input(&output, &["--report", "blocker"]);
        assert!(output.stdout.is_empty(), "{command}: no work was done");
    }
}

#[test]
fn a_gpu_finder_too_large_for_the_adapter_is_refused_up_front_by_bench_and_check() {
    if common::gpu_or_skip("a_gpu_finder_too_large_for_the_adapter_is_refused_up_front").is_none() {
        return;
    }
    let points = scratch_file("oversized.csv", CLOUD);
    for command in ["bench", "check"] {
        let output = neighbench_env(
            &[
                command,
                "--points",
                points.to_str().unwrap(),
                "--radius",
                "1",
                "--finders",
                "cpu-grid,gpu-grid",
            ],
            &[("NEIGHBENCH_GPU_BINDING_LIMIT", "16")],
            &[],
        );
        assert_bad_input(&output, &["gpu-grid", "largest storage binding"]);
        assert!(
            output.stdout.is_empty(),
            "{command}: nothing was timed or checked"
        );
    }
}

#[test]
fn bench_times_as_many_calls_as_the_time_limits_say() {
    let points = scratch_file("sampling.csv", CLOUD);
    let report = points.with_file_name("sampling.json");
    let calls = |extra: &[&str]| -> u64 {
        let mut args = vec![
            "bench",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid",
            "--report",
            report.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let output = neighbench(&args);
        assert_eq!(
            output.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let finder = &json["finders"][0];
        assert_eq!(
            finder["samples_ms"].as_array().unwrap().len() as u64,
            finder["repeats"]
        );
        finder["repeats"].as_u64().unwrap()
    };
    assert_eq!(calls(&["--repeat", "4"]), 4);
    // Four points take microseconds a call: 0.2 s of calls is many more than 2.
    assert!(calls(&["--repeat", "2", "--min-time", "0.2"]) > 2);
    // No time at all: one call, however many --repeat asks for.
    assert_eq!(calls(&["--repeat", "50", "--max-time", "0"]), 1);
    let output = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--min-time",
        "2",
        "--max-time",
        "1",
    ]);
    assert_bad_input(&output, &["--max-time", "--min-time"]);
}

#[test]
fn check_and_bench_take_a_finders_parameter_values_in_its_spec() {
    let points = scratch_file("specs.csv", CLOUD);
    let report = points.with_file_name("specs-check.json");
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--finders",
        "cpu-verlet(skin=0),cpu-verlet(skin=1.5), cpu-verlet",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{output:?}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let names: Vec<&str> = json["finders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            assert_eq!(f["status"], "identical", "{f}");
            assert_eq!(f["pairs"], 6, "{f}");
            f["name"].as_str().unwrap()
        })
        .collect();
    assert_eq!(
        names,
        ["cpu-verlet(skin=0)", "cpu-verlet(skin=1.5)", "cpu-verlet"]
    );
    let report = points.with_file_name("specs-bench.json");
    let output = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--finders",
        "cpu-verlet(skin=0.1)",
        "--repeat",
        "3",
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("rebuilds 1"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let timed = &json["finders"][0];
    assert_eq!(timed["name"], "cpu-verlet(skin=0.1)");
    // One untimed call and three timed ones on the same points: one build, reused.
    assert_eq!(timed["counters"]["rebuilds"], 1, "{timed}");
    assert_eq!(timed["counters"]["calls"], 4, "{timed}");
    for (spec, needles) in [
        ("cpu-verlet(skin=-0.5)", &["--finders", "skin"][..]),
        ("cpu-verlet(shell=0.1)", &["no parameter `shell`", "skin"]),
        (
            "gpu-quadtree-swap(reorder_every=1)",
            &["reorder_every", "sweeps"],
        ),
        (
            "cpu-verlet(skin=0.1",
            &["--finders", "name(parameter=value"],
        ),
    ] {
        let output = neighbench(&[
            "check",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            spec,
        ]);
        assert_bad_input(&output, needles);
    }
}

#[test]
fn finders_lists_each_finders_parameters() {
    let output = neighbench(&["finders"]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success());
    assert!(stdout.contains("cpu-verlet"), "{stdout}");
    assert!(
        stdout.contains("skin (real in [0, 2], default 0.25)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("reorder_every") && stdout.contains("runs only"),
        "{stdout}"
    );
}

/// `--threads 3` runs on a pool of 3 and says so, and where that is more than the cores, that
/// they take turns; pairs per second are the pairs over the median; 0 threads is refused.
#[test]
fn bench_runs_on_the_threads_asked_for_and_reports_pairs_per_second() {
    let points = scratch_file("threads.csv", CLOUD);
    let report = points.with_file_name("threads-report.json");
    let output = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--finders",
        "cpu-grid",
        "--threads",
        "3",
        "--repeat",
        "2",
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains("3 threads") && stdout.contains("Mpairs/s"),
        "{stdout}"
    );
    // More threads than cores are timed, and said to take turns on them.
    let cores = std::thread::available_parallelism().unwrap().get();
    assert_eq!(
        stdout.contains(&format!(
            "3 threads on {cores} cores: threads beyond the cores take turns"
        )),
        3 > cores,
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["machine"]["threads"], 3);
    let timed = &json["finders"][0];
    let expected = 6.0 / (timed["median_ms"].as_f64().unwrap() / 1e3);
    let reported = timed["pairs_per_second"].as_f64().unwrap();
    assert!((reported - expected).abs() <= 1e-6 * expected, "{timed}");
    let zero = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--threads",
        "0",
    ]);
    assert_bad_input(&zero, &["--threads", "between 1"]);
}

/// `--threads 1,3` times each finder at each count, as finders of their own named with it,
/// their calls on pools of that many threads (which each reports it saw), in a row or
/// interleaved; a count given twice is refused.
#[test]
fn bench_times_each_finder_at_each_thread_count() {
    let points = scratch_file("thread-counts.csv", CLOUD);
    let report = points.with_file_name("thread-counts.json");
    for extra in [None, Some("--interleave")] {
        let mut args = vec![
            "bench",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "1",
            "--finders",
            "cpu-grid,cpu-kdtree",
            "--threads",
            "1,3",
            "--repeat",
            "2",
            "--report",
            report.to_str().unwrap(),
        ];
        args.extend(extra);
        let output = neighbench(&args);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert_eq!(output.status.code(), Some(0), "{stdout}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let timed: Vec<(&str, u64, u64)> = json["finders"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                let name = f["name"].as_str().unwrap();
                (
                    name,
                    f["threads"].as_u64().unwrap(),
                    f["repeats"].as_u64().unwrap(),
                )
            })
            .collect();
        assert_eq!(
            timed,
            [
                ("cpu-grid (1 thread)", 1, 2),
                ("cpu-grid (3 threads)", 3, 2),
                ("cpu-kdtree (1 thread)", 1, 2),
                ("cpu-kdtree (3 threads)", 3, 2),
            ],
            "{extra:?}: {stdout}"
        );
        assert!(stdout.contains("cpu-grid (3 threads)"), "{stdout}");
    }
    let twice = neighbench(&[
        "bench",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        "1",
        "--threads",
        "2,2",
    ]);
    assert_bad_input(&twice, &["--threads", "2 is given twice"]);
}

/// Runs the composite action's steps (`action/check-lists.sh`) with `inputs` as the action
/// passes them, on the binary under test.
fn run_action(inputs: &[(&str, &Path)], radius: &str) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut command = Command::new("bash");
    command
        .arg(root.join("action/check-lists.sh"))
        .env("NEIGHBENCH_BIN", env!("CARGO_BIN_EXE_neighbench"))
        .env("NEIGHBENCH_ACTION_PATH", root)
        .env("NEIGHBENCH_RADIUS", radius)
        .env_remove("GITHUB_OUTPUT");
    for (name, path) in inputs {
        command.env(name, path);
    }
    command.output().unwrap()
}

#[test]
fn the_github_action_passes_correct_lists_and_fails_a_wrong_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fixtures = root.join("tests/fixtures/npy");
    let folder = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-action");
    std::fs::create_dir_all(&folder).unwrap();
    let report = folder.join("check.json");
    let points = fixtures.join("points.npy");
    let passed = run_action(
        &[
            ("NEIGHBENCH_POINTS", &points),
            ("NEIGHBENCH_LISTS", &fixtures.join("pairs-ordered.npy")),
            ("NEIGHBENCH_REPORT", &report),
        ],
        "0.125",
    );
    assert_eq!(
        passed.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&passed.stderr)
    );
    let written = std::fs::read_to_string(&report).unwrap();
    assert!(written.contains("\"status\": \"identical\""), "{written}");
    // The same pairs less one: the step fails with exit 1.
    let wrong = folder.join("wrong.csv");
    let pairs = neighbench::verify::read_lists(&fixtures.join("pairs-ordered.npy"), 300)
        .unwrap()
        .lists;
    let mut text = String::new();
    for i in 0..pairs.particles() {
        for &j in pairs.neighbours(i) {
            text.push_str(&format!("{i},{j}\n"));
        }
    }
    let dropped: String = text
        .lines()
        .skip(1)
        .map(|line| format!("{line}\n"))
        .collect();
    std::fs::write(&wrong, dropped).unwrap();
    let failed = run_action(
        &[
            ("NEIGHBENCH_POINTS", &points),
            ("NEIGHBENCH_LISTS", &wrong),
            ("NEIGHBENCH_REPORT", &report),
        ],
        "0.125",
    );
    assert_eq!(failed.status.code(), Some(1));
    // A missing input is named.
    let missing = run_action(&[("NEIGHBENCH_POINTS", &points)], "0.125");
    assert_ne!(missing.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("needs lists"));
}

/// A config check prints and reports its scene's f32 radius as its shortest decimal: the 0.02
/// the config gives, not the 0.019999999552965164 of its f64 widening.
#[test]
fn a_config_checks_radius_is_its_shortest_decimal() {
    scratch_file("shortest-radius.csv", CLOUD);
    let config = scratch_file(
        "shortest-radius.json",
        r#"{"name": "shortest", "scene": {"kind": "points_file", "path": "shortest-radius.csv",
            "support_radius": 0.02}, "steps": 1, "finders": ["cpu-grid"]}"#,
    );
    let report = config.with_file_name("shortest-radius-report.json");
    let output = neighbench(&[
        "check",
        config.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("radius 0.02, reference"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["radius"], 0.02);
}
