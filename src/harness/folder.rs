//! The run's folder: refused before any work when it holds what neighbench did not write,
//! taken up by `--resume` with its finished cases, and `results.json` rewritten as each case
//! finishes so that a killed run loses only the case it was in.

use std::path::{Path, PathBuf};

use crate::config::Config;
use crate::error::{Error, InputError};
use crate::results::{RunResults, RunStatus, SolverRun};

use super::cases::Case;

/// Locks `out` and makes its staging folder; with `resume`, the staging folder starts as the
/// earlier run's work, which is returned with where it came from once it is shown to be the
/// same run (see [`resumable`]).
pub(super) fn prepare_folder(
    out: &Path,
    resume: bool,
    results: &RunResults,
) -> Result<(crate::io::OutputFolder, Option<(RunResults, PathBuf)>), Error> {
    if !resume {
        return Ok((crate::io::OutputFolder::prepare(out, "--out")?, None));
    }
    crate::io::OutputFolder::prepare_resuming(out, "--resume", |earlier| {
        resumable(earlier, results)
    })
}

/// The earlier results at `path`, where they are of the same run as `results` would be: the
/// same config (after the command line's replacements), the same build and the same machine,
/// so that the kept cases and the new ones measure the same thing.
fn resumable(path: &Path, results: &RunResults) -> Result<RunResults, String> {
    let earlier = RunResults::load(path).map_err(|error| error.to_string())?;
    let refuse = |what: String| {
        Err(format!(
            "{} is not the same run, so it cannot be resumed ({what}); nothing was touched. Run without --resume to start afresh, or give another --out",
            path.display()
        ))
    };
    if earlier.config != results.config {
        return refuse("it ran another config, or other --finders, --particles or --steps".into());
    }
    let build = |r: &RunResults| r.provenance.as_ref().map(|p| p.build_commit.clone());
    if build(&earlier) != build(results) {
        return refuse(format!(
            "it was run by the build of commit {}, this is {}",
            build(&earlier).unwrap_or_else(|| "unknown".into()),
            build(results).unwrap_or_else(|| "unknown".into())
        ));
    }
    let (a, b) = (&earlier.machine, &results.machine);
    if (&a.cpu_model, a.cores, a.threads, &a.adapter)
        != (&b.cpu_model, b.cores, b.threads, &b.adapter)
    {
        return refuse(format!(
            "it ran on {} ({} cores, {} threads, adapter {}), this machine is {} ({} cores, {} threads, adapter {})",
            a.cpu_model,
            a.cores,
            a.threads,
            a.adapter.as_deref().unwrap_or("none"),
            b.cpu_model,
            b.cores,
            b.threads,
            b.adapter.as_deref().unwrap_or("none")
        ));
    }
    Ok(earlier)
}

/// The earlier run of each case where it completed (by label and particle count), and the
/// snapshots where the snapshot case is among them; every other case runs again.
pub(super) fn keep_finished(
    cases: &[Case],
    snapshot_case: Option<usize>,
    earlier: RunResults,
    results: &mut RunResults,
) -> Vec<Option<SolverRun>> {
    let mut finished: Vec<SolverRun> = earlier
        .runs
        .into_iter()
        .filter(|run| run.status == "completed")
        .collect();
    let kept: Vec<Option<SolverRun>> = cases
        .iter()
        .map(|case| {
            let particles = case.config.particle_counts()[0];
            let at = finished
                .iter()
                .position(|run| run.label == case.label && run.particles == particles)?;
            Some(finished.swap_remove(at))
        })
        .collect();
    if let Some(index) = snapshot_case.filter(|&index| kept[index].is_some()) {
        let label = &cases[index].label;
        for (snapshot, outline) in earlier.snapshots.into_iter().zip(earlier.obstacle_outlines) {
            if &snapshot.label == label {
                results.snapshots.push(snapshot);
                results.obstacle_outlines.push(outline);
            }
        }
    }
    kept
}

/// Writes the results so far, marked `interrupted` with how many cases finished: what a run
/// killed before its next write leaves, and `--resume` continues.
pub(super) fn write_progress(
    path: &Path,
    results: &mut RunResults,
    cases: usize,
) -> Result<(), Error> {
    let (status, reason) = (results.status, results.reason.take());
    results.status = RunStatus::Interrupted;
    results.reason = Some(format!(
        "in progress: {} of {cases} cases done; a run killed here continues with `run --resume`",
        results.runs.len()
    ));
    let written = crate::io::write_compact_json_atomically(path, results);
    results.status = status;
    results.reason = reason;
    written
}

/// Sets the run's status and reason from its cases; returns how many failed and the signal
/// that stopped the run, if one did.
pub(super) fn final_status(results: &mut RunResults, cases: usize) -> (usize, Option<i32>) {
    let failed: Vec<String> = results
        .runs
        .iter()
        .filter(|r| r.status == "failed")
        .map(|r| format!("{} ({} particles)", r.label, r.particles))
        .collect();
    let failures = failed.len();
    if failures > 0 {
        results.status = RunStatus::Failed;
        results.reason = Some(format!(
            "{failures} of {} cases failed: {}",
            results.runs.len(),
            failed.join("; ")
        ));
    }
    let interrupted = crate::interrupt::requested();
    if let Some(signal) = interrupted {
        let finished = results
            .runs
            .iter()
            .filter(|r| r.status != "interrupted")
            .count();
        results.status = RunStatus::Interrupted;
        results.reason = Some(format!(
            "interrupted by {}: {finished} of {cases} cases finished",
            crate::interrupt::signal_name(signal),
        ));
    }
    (failures, interrupted)
}

/// A run replaces its folder whole: `out` must not hold the config or any file it names.
pub fn refuse_out_holding_inputs(
    out: &Path,
    config_path: &Path,
    config: &Config,
) -> Result<(), Error> {
    let Ok(folder) = out.canonicalize() else {
        return Ok(());
    };
    let mut inputs = vec![(config_path.to_path_buf(), "CONFIG")];
    inputs.extend(config.input_files());
    for (input, origin) in &inputs {
        if input
            .canonicalize()
            .is_ok_and(|input| input.starts_with(&folder))
        {
            return Err(InputError::new(
                "--out",
                "",
                format!(
                    "{} holds {origin} {}; a run replaces its folder whole, so give another --out",
                    out.display(),
                    input.display()
                ),
            )
            .into());
        }
    }
    Ok(())
}
