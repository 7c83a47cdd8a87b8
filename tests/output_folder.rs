//! `run --out` never deletes what neighbench did not write, through the binary: foreign files
//! are refused and kept, an earlier run's files are replaced whole, neighbouring and nested
//! runs leave each other alone, a symlinked folder is followed, a config's inputs are never
//! written over, and a lock whose process id was reused does not block the folder.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::neighbench;
use neighbench::io::MANIFEST;

fn scratch(name: &str) -> PathBuf {
    let folder = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("output-folder")
        .join(name);
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

/// A three-step `ci` run of `cpu-grid` into `out`.
fn short_run(out: &Path) -> Output {
    common::ci_run(out, "cpu-grid", "3")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Every name in `folder`, sorted.
fn names(folder: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A run that goes on until killed, into `out`, from a config written beside `out`.
fn endless_run(out: &Path) -> Child {
    let config = out.with_extension("config.json");
    std::fs::write(
        &config,
        r#"{"name": "long", "scene": {"kind": "dam_break", "particles": 3000, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}, "steps": 1000000,
            "finders": ["cpu-grid"], "check": false}"#,
    )
    .unwrap();
    spawn_run(&config, out, Stdio::null())
}

/// `neighbench run CONFIG --out OUT` in the background, its standard error to `stderr`.
fn spawn_run(config: &Path, out: &Path, stderr: Stdio) -> Child {
    Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .args([
            "run",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap()
}

/// Waits until `path` exists; panics after a minute.
fn wait_for(path: &Path) {
    let started = Instant::now();
    while !path.exists() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn foreign_content_in_out_is_refused_and_kept() {
    // Inside a folder of its own, so that other tests' runs do not change what lies beside it.
    let out = scratch("foreign").join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "my own notes").unwrap();
    std::fs::create_dir(out.join("drafts")).unwrap();
    std::fs::write(out.join("drafts").join("fig.png"), "mine").unwrap();
    let before = names(out.parent().unwrap());
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    for needle in [
        "--out",
        "notes.txt",
        "drafts/fig.png",
        "nothing was touched",
    ] {
        assert!(
            stderr(&output).contains(needle),
            "{needle}: {}",
            stderr(&output)
        );
    }
    assert_eq!(names(&out), ["drafts", "notes.txt"]);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "my own notes"
    );
    assert_eq!(
        names(out.parent().unwrap()),
        before,
        "no lock or staging folder is left beside it"
    );

    // A folder holding an earlier run's folder is not itself a run's folder.
    let parent = scratch("parent");
    let output = short_run(&parent.join("run"));
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let output = short_run(&parent);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(parent.join("run").join("results.json").exists());
}

#[test]
fn an_earlier_runs_folder_is_replaced_unless_someone_changed_it() {
    let out = scratch("earlier");
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let manifest = std::fs::read_to_string(out.join(MANIFEST)).unwrap();
    for written in ["results.json", "dam.png", "time_per_step.svg"] {
        assert!(manifest.contains(&format!("\"{written}\"")), "{manifest}");
    }
    // The results say what produced them: the config's hash, the command, the build.
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let provenance = &results["provenance"];
    assert_eq!(provenance["inputs"][0]["role"], "config");
    assert_eq!(
        provenance["inputs"][0]["sha256"],
        neighbench::io::sha256_file(Path::new("bench-configs/ci.json")).unwrap()
    );
    assert_eq!(provenance["command_line"][1], "run");
    assert_eq!(
        results["machine"]["commit"],
        neighbench::results::BUILD_COMMIT
    );
    // The figures are in the folder before it lands: the manifest names them.
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));

    // An edited results file is the user's now.
    let results = out.join("results.json");
    let mut edited = std::fs::read(&results).unwrap();
    edited.push(b'\n');
    std::fs::write(&results, &edited).unwrap();
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("results.json (changed since neighbench wrote it)"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read(&results).unwrap(), edited);

    // Without its manifest the folder is nobody's; `plot` marks what it draws from and draws.
    std::fs::remove_file(out.join(MANIFEST)).unwrap();
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    let output = neighbench(&["plot", results.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
}

#[test]
fn runs_on_neighbouring_and_nested_folders_leave_each_other_alone() {
    let runs = scratch("neighbours");
    let mut long = endless_run(&runs.join("run.2"));
    let staging = runs.join(format!(".run.2.{}.partial", long.id()));
    wait_for(&staging.join(MANIFEST));

    let output = short_run(&runs.join("run"));
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(
        staging.exists(),
        "the neighbour's live staging folder survives"
    );
    assert!(runs.join(".run.2.lock").exists(), "and so does its lock");

    let output = short_run(&runs);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(
        stderr(&output).contains(".run.2.lock"),
        "{}",
        stderr(&output)
    );
    assert!(staging.exists() && runs.join("run").join("results.json").exists());

    // Killed, its staging folder is abandoned: the next run on the same folder cleans it.
    long.kill().unwrap();
    long.wait().unwrap();
    assert!(staging.exists());
    let output = short_run(&runs.join("run.2"));
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(
        !staging.exists(),
        "the dead run's staging folder is cleaned"
    );
    assert!(
        names(&runs).iter().all(|name| !name.ends_with(".partial")),
        "{:?}",
        names(&runs)
    );
    assert!(runs.join("run").join("results.json").exists());
}

#[test]
fn a_symlinked_out_is_followed_and_stays_a_link() {
    let parent = scratch("symlink");
    let real = parent.join("real");
    let link = parent.join("link");
    let output = short_run(&real);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    std::os::unix::fs::symlink("real", &link).unwrap();
    let output = short_run(&link);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(real.join("results.json").exists());
}

#[test]
fn a_configs_mesh_is_never_written_over() {
    let folder = scratch("inputs");
    let ramp = neighbench::mesh::GeometryImage::ramp(0.1, 0.05, 0.1, 3);
    let mesh = folder.join("ramp.json");
    let mesh_text =
        serde_json::json!({"rows": ramp.rows, "columns": ramp.columns, "vertices": ramp.vertices})
            .to_string();
    std::fs::write(&mesh, &mesh_text).unwrap();
    let config = scratch("inputs-config").join("obstacle.json");
    std::fs::write(
        &config,
        serde_json::json!({
            "name": "obstacle",
            "scene": {"kind": "dam_break", "particles": 500, "column_width": 0.1,
                      "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]},
            "steps": 2, "finders": ["cpu-grid"],
            "obstacles": [{"shape": "file", "path": mesh, "centre": [0.25, 0.05, 0.025]}]
        })
        .to_string(),
    )
    .unwrap();
    let output = neighbench(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        folder.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("an obstacle's mesh file"),
        "{}",
        stderr(&output)
    );
    let output = neighbench(&[
        "check",
        config.to_str().unwrap(),
        "--report",
        mesh.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(stderr(&output).contains("--report"), "{}", stderr(&output));
    assert_eq!(std::fs::read_to_string(&mesh).unwrap(), mesh_text);
}

#[test]
fn a_lock_whose_process_id_was_reused_does_not_block() {
    let out = scratch("reused").join("run");
    let lock = out.parent().unwrap().join(".run.lock");
    // Our own process id, but started at another time: the run that held it is gone.
    std::fs::write(&lock, format!("{} 1\n", std::process::id())).unwrap();
    let output = short_run(&out);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(!lock.exists(), "the run releases the lock it took over");
}

#[test]
fn sigint_and_sigterm_keep_the_finished_cases_and_leave_no_lock_or_staging() {
    for (signal, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let runs = scratch(&format!("signal-{signal}"));
        let out = runs.join("run");
        let config = two_sizes_config(&runs, 20000);
        // Once the second case has started, the first has finished.
        let (status, printed) = signal_at(
            &[
                "run",
                config.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            "(3000 particles)",
            signal,
        );
        assert_eq!(status, Some(code), "{printed}");
        let results = neighbench::results::RunResults::load(&out.join("results.json")).unwrap();
        assert_eq!(results.status, "interrupted", "{printed}");
        assert_eq!(results.runs.len(), 2, "{printed}");
        assert_eq!(results.runs[0].status, "completed");
        assert_eq!(results.runs[0].records.len(), 20000);
        assert_eq!(results.runs[1].status, "interrupted");
        assert!(
            results.runs[1].records.len() < 20000,
            "the second case was cut short"
        );
        assert!(
            out.join("time_per_step.png").exists(),
            "the figures are drawn"
        );
        assert_eq!(
            names(&runs),
            ["run", "two-sizes.json"],
            "no lock or staging folder is left"
        );
    }
}

/// A config beside `runs` of two dam sizes (64 and 3,000 particles), `steps` steps each.
fn two_sizes_config(runs: &Path, steps: usize) -> PathBuf {
    let config = runs.join("two-sizes.json");
    std::fs::write(
        &config,
        format!(
            r#"{{"name": "two-sizes", "scene": {{"kind": "dam_break", "particles": [64, 3000],
                "column_width": 0.1, "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}},
                "steps": {steps}, "finders": ["cpu-grid"], "check": false, "record_every": 100}}"#
        ),
    )
    .unwrap();
    config
}

/// The staging folder a run into `out` is writing, once it exists.
fn staging_of(out: &Path) -> Option<PathBuf> {
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .find(|path| {
            let file = path.file_name().unwrap().to_string_lossy();
            file.starts_with(&format!(".{name}.")) && file.ends_with(".partial")
        })
}

#[test]
fn a_killed_or_stopped_run_resumes_keeping_its_finished_cases() {
    for signal in [libc::SIGKILL, libc::SIGTERM] {
        let runs = scratch(&format!("resume-{signal}"));
        let out = runs.join("run");
        let config = two_sizes_config(&runs, 3000);
        let mut child = spawn_run(&config, &out, Stdio::null());
        // The results file appears in the staging folder once the first case has finished.
        let started = Instant::now();
        let written = loop {
            if let Some(written) = staging_of(&out)
                .map(|staging| staging.join("results.json"))
                .filter(|file| file.exists())
            {
                break written;
            }
            assert!(
                started.elapsed() < Duration::from_secs(60),
                "no case finished"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        // SAFETY: sends a signal to the child this test started and has not yet reaped.
        assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
        child.wait().unwrap();
        let left = if signal == libc::SIGKILL {
            written
        } else {
            out.join("results.json")
        };
        let earlier = neighbench::results::RunResults::load(&left).unwrap();
        assert_eq!(earlier.status, "interrupted");
        assert_eq!(earlier.runs[0].status, "completed");
        assert_eq!(earlier.runs[0].records.len(), 3000);

        // Another config is not the same run: refused, and the earlier work is kept.
        let shorter = Command::new(env!("CARGO_BIN_EXE_neighbench"))
            .args([
                "run",
                config.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--resume", "--steps", "5"])
            .output()
            .unwrap();
        assert_eq!(shorter.status.code(), Some(2), "{}", stderr(&shorter));
        assert!(
            stderr(&shorter).contains("not the same run")
                && stderr(&shorter).contains("nothing was touched. Run without --resume"),
            "{}",
            stderr(&shorter)
        );
        assert!(left.exists(), "a refused resume touches nothing");

        let resumed = Command::new(env!("CARGO_BIN_EXE_neighbench"))
            .args([
                "run",
                config.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .arg("--resume")
            .output()
            .unwrap();
        assert_eq!(resumed.status.code(), Some(0), "{}", stderr(&resumed));
        let results = neighbench::results::RunResults::load(&out.join("results.json")).unwrap();
        assert_eq!(results.status, "completed");
        assert_eq!(results.runs.len(), 2);
        // The finished case is kept as it was (its timings too), the cut one ran whole.
        assert!(
            results.runs[0] == earlier.runs[0],
            "the finished case was run again"
        );
        assert_eq!(results.runs[1].status, "completed");
        assert_eq!(results.runs[1].particles, 3000);
        assert_eq!(results.runs[1].records.len(), 3000);
        assert!(
            results.warnings.iter().any(|w| w.contains("resumed")),
            "{:?}",
            results.warnings
        );
        assert_eq!(
            names(&runs),
            ["run", "two-sizes.json"],
            "no lock or staging folder is left"
        );
    }
}

/// Runs `neighbench ARGS`, waits for a line of standard error containing `cue`, sends
/// `signal`, and returns the exit code and everything printed.
fn signal_at(args: &[&str], cue: &str, signal: i32) -> (Option<i32>, String) {
    use std::io::BufRead;
    let mut child = Command::new(env!("CARGO_BIN_EXE_neighbench"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut printed = String::new();
    for line in lines.by_ref() {
        let line = line.unwrap();
        printed.push_str(&line);
        printed.push('\n');
        if line.contains(cue) {
            break;
        }
    }
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: sends a signal to the child this test started and has not yet reaped.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    printed.extend(lines.map(|l| l.unwrap() + "\n"));
    let output = child.wait_with_output().unwrap();
    printed.push_str(&String::from_utf8_lossy(&output.stdout));
    (output.status.code(), printed)
}

/// `folder/cloud.csv`: 20,000 random points in the unit cube, on which `cpu-brute` takes about
/// 0.2 s a call at radius 0.03.
fn random_cloud(folder: &Path) -> PathBuf {
    let points = folder.join("cloud.csv");
    let mut text = String::from("x,y,z\n");
    for [x, y, z] in common::random_points(20_000, 1.0, [0.0; 3], 7) {
        text.push_str(&format!("{x},{y},{z}\n"));
    }
    std::fs::write(&points, text).unwrap();
    points
}

#[test]
fn sigint_and_sigterm_during_bench_keep_the_finders_timed_before() {
    let folder = scratch("bench-signal");
    let points = random_cloud(&folder);
    for (signal, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let report = folder.join(format!("bench-{signal}.json"));
        let (status, printed) = signal_at(
            &[
                "bench",
                "--points",
                points.to_str().unwrap(),
                "--radius",
                "0.03",
                "--finders",
                "cpu-grid,cpu-brute,cpu-kdtree",
                // cpu-brute takes about 0.2 s a call here: the signal lands among its calls.
                "--repeat",
                "20",
                "--report",
                report.to_str().unwrap(),
            ],
            "cpu-brute:",
            signal,
        );
        assert_eq!(status, Some(code), "{printed}");
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let timed: Vec<&str> = written["finders"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["name"].as_str().unwrap())
            .collect();
        assert_eq!(timed, ["cpu-grid"], "{printed}");
        let interrupted = written["interrupted"].as_str().unwrap();
        assert!(
            interrupted.contains("while timing cpu-brute") && interrupted.contains("cpu-kdtree"),
            "{interrupted}"
        );
        assert!(printed.contains("interrupted by"), "{printed}");
    }
}

/// An interleaved bench stopped by SIGINT writes its report: the rounds it cut short are named,
/// and each finder keeps only the calls it made (none had the time for all of them).
#[test]
fn sigint_during_an_interleaved_bench_keeps_each_finders_calls_so_far() {
    let folder = scratch("bench-interleaved-signal");
    let points = random_cloud(&folder);
    let report = folder.join("bench.json");
    let (status, printed) = signal_at(
        &[
            "bench",
            "--points",
            points.to_str().unwrap(),
            "--radius",
            "0.03",
            "--finders",
            "cpu-grid,cpu-brute",
            // cpu-brute takes about 0.2 s a call here: 20 rounds take seconds.
            "--repeat",
            "20",
            "--interleave",
            "--report",
            report.to_str().unwrap(),
        ],
        "timing in rounds",
        libc::SIGINT,
    );
    assert_eq!(status, Some(130), "{printed}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(written["interleaved"], true);
    let interrupted = written["interrupted"].as_str().unwrap();
    assert!(
        interrupted.contains("of the interleaved calls") || interrupted.contains("untimed calls"),
        "{interrupted}"
    );
    // The signal came 0.2 s into the rounds: cpu-grid, first in the first round, was timed.
    let finders = written["finders"].as_array().unwrap();
    assert_eq!(finders[0]["name"], "cpu-grid", "{printed}");
    for finder in finders {
        let repeats = finder["repeats"].as_u64().unwrap();
        assert!((1..20).contains(&repeats), "{finder}");
    }
    if finders.len() == 1 {
        assert!(
            interrupted.contains("not timed: cpu-brute"),
            "{interrupted}"
        );
    }
    assert!(printed.contains("interrupted by"), "{printed}");
}

#[test]
fn sigint_during_check_of_a_config_reports_the_steps_checked_before() {
    let folder = scratch("check-signal");
    let config = folder.join("long.json");
    std::fs::write(
        &config,
        r#"{"name": "long", "scene": {"kind": "dam_break", "particles": 3000, "column_width": 0.1,
            "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]}, "steps": 1000000,
            "check_steps": [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10], "finders": ["cpu-grid", "cpu-kdtree"], "reference": "cpu-grid"}"#,
    )
    .unwrap();
    let report = folder.join("check.json");
    let (status, printed) = signal_at(
        &[
            "check",
            config.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
        "step 2:",
        libc::SIGINT,
    );
    assert_eq!(status, Some(130), "{printed}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(written["steps"].as_array().unwrap().len() >= 3, "{printed}");
    assert!(
        written["interrupted"]
            .as_str()
            .unwrap()
            .starts_with("SIGINT at step"),
        "{written}"
    );
    assert!(
        written.get("stopped").is_none(),
        "an interrupt is not a blow-up"
    );
    assert!(
        printed.contains("identical"),
        "the table is printed: {printed}"
    );
}
