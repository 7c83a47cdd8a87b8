//! Embeds what produced this build, so that every record can name it: the commit of the
//! neighbench checkout being built (never of whatever repository a user later runs it in),
//! with `-dirty` when tracked files had uncommitted changes, the compiler's version and the
//! wgpu version locked in Cargo.lock.

use std::path::Path;
use std::process::Command;

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let root = Path::new(&manifest);
    println!("cargo:rustc-env=NEIGHBENCH_BUILD_COMMIT={}", commit(root));
    println!("cargo:rustc-env=NEIGHBENCH_RUSTC={}", rustc_version());
    println!(
        "cargo:rustc-env=NEIGHBENCH_WGPU={}",
        locked_version(root, "wgpu")
    );
    // The commit changes with HEAD, the branch it names and the index; dirtiness with sources.
    for watched in [
        ".git/HEAD",
        ".git/index",
        ".git/refs/heads",
        ".git/packed-refs",
        "Cargo.lock",
        "Cargo.toml",
        "build.rs",
        "src",
        "shaders",
        "benches",
        "examples",
        "tests",
        "bench-configs",
    ] {
        println!("cargo:rerun-if-changed={watched}");
    }
}

/// The short commit of the checkout at `root`, `-dirty` when tracked files differ from it, or
/// `unknown` when `root` is not the top of a git checkout (a packaged crate, say).
fn commit(root: &Path) -> String {
    let git = |args: &[&str]| -> Option<String> {
        let output = Command::new("git")
            .arg("-C")
            .arg(root)
            .args(args)
            .output()
            .ok()?;
        output
            .status
            .success()
            .then(|| String::from_utf8_lossy(&output.stdout).trim().to_string())
    };
    let top = git(&["rev-parse", "--show-toplevel"]).map(|top| Path::new(&top).canonicalize());
    let root = root.canonicalize();
    let at_top = matches!((top, root), (Some(Ok(top)), Ok(root)) if top == root);
    if !at_top {
        return "unknown".into();
    }
    match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(hash) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|status| !status.is_empty());
            if dirty { format!("{hash}-dirty") } else { hash }
        }
        None => "unknown".into(),
    }
}

/// `rustc --version` of the compiler building this crate.
fn rustc_version() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// The version of `package` in the Cargo.lock beside the manifest.
fn locked_version(root: &Path, package: &str) -> String {
    let Ok(lock) = std::fs::read_to_string(root.join("Cargo.lock")) else {
        return "unknown".into();
    };
    let header = format!("name = \"{package}\"");
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == header
            && let Some(version) = lines
                .next()
                .and_then(|l| l.trim().strip_prefix("version = "))
        {
            return version.trim_matches('"').to_string();
        }
    }
    "unknown".into()
}
