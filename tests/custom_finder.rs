//! `examples/custom_finder.rs` as a test: a finder registered by another crate runs through
//! `check`, `bench` and `run` by the library, and matches the oracle everywhere.

#[allow(dead_code)]
#[path = "../examples/custom_finder.rs"]
mod example;

#[test]
fn a_finder_registered_by_another_crate_runs_through_check_bench_and_run() {
    let folder = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("custom-finder");
    let _ = std::fs::remove_dir_all(&folder);
    example::demonstrate(&folder).unwrap();
    let results =
        neighbench::results::RunResults::load(&folder.join("run").join("results.json")).unwrap();
    let custom = results
        .runs
        .iter()
        .find(|r| r.finder == "sweep-x")
        .expect("the run stepped the registered finder");
    assert_eq!(custom.status, "completed");
    assert_eq!(custom.checks.len(), 3);
    assert!(custom.checks.iter().all(|c| c.status == "identical"));
    // The registry knows it now, and refuses a second finder of that name.
    assert!(neighbench::solvers::known_names().contains("sweep-x"));
    let twice = neighbench::solvers::register(neighbench::solvers::describe("sweep-x").unwrap());
    assert!(twice.is_err());
}
