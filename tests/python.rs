//! The Python module (`python/`), as a user gets it: built into a wheel by maturin, installed
//! with pip into a fresh virtual environment, and its pytest suite run from outside the source
//! folder, so that the installed package is what is tested. It needs python3 with maturin,
//! numpy and pytest (`pip install maturin numpy pytest`); where they are missing the test says
//! so and passes, unless `NEIGHBENCH_REQUIRE_PYTHON=1` (as in CI), where that is a failure.

use std::path::Path;
use std::process::Command;

/// Runs `program args` and returns its combined output, panicking with it on failure.
fn run(program: &Path, args: &[&str], cwd: &Path) -> String {
    let output = Command::new(program)
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap_or_else(|e| panic!("{} could not start: {e}", program.display()));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        output.status.success(),
        "{} {args:?} failed:\n{text}",
        program.display()
    );
    text
}

/// What is missing for the Python test, if anything.
fn missing_tools() -> Option<String> {
    let probe = Command::new("python3")
        .args(["-c", "import maturin, numpy, pytest"])
        .output();
    match probe {
        Err(error) => Some(format!("python3 cannot run: {error}")),
        Ok(output) if !output.status.success() => Some(format!(
            "python3 lacks maturin, numpy or pytest: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        )),
        Ok(_) => None,
    }
}

#[test]
fn the_python_module_builds_installs_and_passes_its_tests() {
    if let Some(missing) = missing_tools() {
        let required = std::env::var("NEIGHBENCH_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
        assert!(!required, "NEIGHBENCH_REQUIRE_PYTHON=1 but {missing}");
        eprintln!("skipped: {missing} (pip install maturin numpy pytest)");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let wheels = scratch.join("wheels");
    let python = Path::new("python3");
    run(
        python,
        &[
            "-m",
            "maturin",
            "build",
            "--manifest-path",
            root.join("python/Cargo.toml").to_str().unwrap(),
            "--out",
            wheels.to_str().unwrap(),
        ],
        root,
    );
    let wheel = std::fs::read_dir(&wheels)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .expect("maturin wrote a wheel");
    // A fresh environment that sees numpy and pytest where they are installed, and gets
    // neighbench only from the wheel.
    let venv = scratch.join("venv");
    run(
        python,
        &[
            "-m",
            "venv",
            "--system-site-packages",
            venv.to_str().unwrap(),
        ],
        &scratch,
    );
    let venv_python = venv.join("bin/python");
    run(
        &venv_python,
        &[
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-index",
            wheel.to_str().unwrap(),
        ],
        &scratch,
    );
    // From outside the source folder, so that the installed package is what is imported.
    let report = run(
        &venv_python,
        &[
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            root.join("python/tests").to_str().unwrap(),
        ],
        &scratch,
    );
    assert!(report.contains(" passed"), "{report}");
    assert!(!report.contains("skipped"), "{report}");
}
