//! `neighbench run`: the same SPH step through every solver, timed, recorded and checked.
//!
//! A config expands into cases ([`expand`]): every particle count × every finder × the values
//! `sweeps` gives the parameters that finder's registry entry declares. Each case is a solver from the registry in
//! [`crate::solvers`]; this module is the run loop alone and knows no finder by name. The
//! loop times every step (warm-up steps are recorded but not summarised), reads
//! back visits, pairs, density error and the dam's front on record steps, cross-checks the
//! solver's own neighbour sets against the reference finder at the check steps, and writes
//! `results.json` once, atomically, at the end (or when a simulation blows up).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::analysis::{dam_front_and_height, summarise};
use crate::config::{Config, SceneConfig};
use crate::error::{Error, InputError};
use crate::neighbours::{self, SearchInput};
use crate::results::{
    CheckRecord, CheckStatus, Machine, RESULTS_SCHEMA_VERSION, RunResults, RunStatus, Snapshot,
    SolverRun, StepRecord, Summary,
};
use crate::scene::Scene;
use crate::solvers::{self, FinderChoice, ParameterValues, Solver, SolverEntry, SolverSetup};
use crate::sph::ParticleState;

/// One expanded case: a registry entry at one sweep point on a scene with one particle count.
#[derive(Clone)]
pub struct Case {
    /// The config with one particle count.
    pub config: Config,
    /// The registry entry.
    pub entry: &'static SolverEntry,
    /// The entry's parameter values: one point of its sweep.
    pub parameters: ParameterValues,
    /// Unique label: finder and parameters.
    pub label: String,
    /// Whether the finder was named in the config (a GPU finder that cannot run is then an
    /// error, not skipped).
    pub explicit: bool,
}

/// Every point of a finder's own parameters: one product over those the config's sweeps give
/// values, the first declared outermost; the spec's values stay fixed, the others keep their
/// defaults.
fn sweep_points(config: &Config, choice: &FinderChoice) -> Vec<ParameterValues> {
    let mut points = vec![choice.parameters.clone()];
    for parameter in choice.entry.parameters {
        if choice.given.contains(&parameter.name) {
            continue;
        }
        let Some(values) = config.parameter_sweep(parameter.name) else {
            continue;
        };
        points = points
            .iter()
            .flat_map(|point| {
                values.iter().map(move |&value| {
                    let mut point = point.clone();
                    point.set(parameter.name, value);
                    point
                })
            })
            .collect();
    }
    points
}

/// Every case of a config, in order: particle counts outermost, then finders, then each
/// finder's own parameters. A finder or a particle count listed twice runs once; the
/// warnings say so.
pub fn expand(config: &Config) -> (Vec<Case>, Vec<String>) {
    let explicit = config.finders.is_some();
    let mut warnings = Vec::new();
    let mut choices: Vec<FinderChoice> = Vec::new();
    let listed: Vec<FinderChoice> = match &config.finders {
        // The config was validated: every spec parses.
        Some(specs) => specs
            .iter()
            .filter_map(|spec| FinderChoice::parse(spec, "finders", "").ok())
            .collect(),
        None => solvers::all().into_iter().map(FinderChoice::of).collect(),
    };
    for choice in listed {
        let twice = choices
            .iter()
            .any(|c| c.entry.name == choice.entry.name && c.parameters == choice.parameters);
        if twice {
            warnings.push(format!(
                "finder {} is listed twice; it runs once",
                choice.label()
            ));
        } else {
            choices.push(choice);
        }
    }
    let mut counts: Vec<usize> = Vec::new();
    for particles in config.particle_counts() {
        if counts.contains(&particles) {
            warnings.push(format!(
                "{particles} particles is listed twice; it runs once"
            ));
        } else {
            counts.push(particles);
        }
    }
    for name in config.sweeps.keys() {
        let taken = choices
            .iter()
            .any(|c| c.entry.parameters.iter().any(|p| p.name == name));
        if !taken {
            warnings.push(format!(
                "sweeps.{name}: no finder of this run takes it; it is ignored"
            ));
        }
    }
    let mut cases = Vec::new();
    for particles in counts {
        let concrete = config.with_particles(particles);
        for choice in &choices {
            for point in sweep_points(config, choice) {
                cases.push(Case {
                    config: concrete.clone(),
                    entry: choice.entry,
                    label: choice.entry.label(&point),
                    parameters: point,
                    explicit,
                });
            }
        }
    }
    (cases, warnings)
}

/// Options of `neighbench run` beyond the config.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The folder for results.json, figures and VTK files.
    pub out: PathBuf,
    /// Write VTK files every this many steps (0 = never).
    pub vtk_every: usize,
    /// Warnings from the command line (ignored or replacing overrides), recorded with the
    /// run's own.
    pub warnings: Vec<String>,
    /// Continue the earlier run of the same config into `out` (`run --resume`): its completed
    /// cases are kept as they are, the others run.
    pub resume: bool,
}

/// What a run produced.
pub struct RunOutcome {
    /// Everything recorded.
    pub results: RunResults,
    /// The folder being written, holding results.json: draw the figures into its `path()`,
    /// then `commit()` it into place.
    pub folder: crate::io::OutputFolder,
    /// True when some solver's neighbour sets differed from the reference's.
    pub any_different: bool,
    /// Cases that failed while running (recorded with `"status": "failed"`).
    pub failures: usize,
    /// The signal that stopped the run early, if one did (the run is `"interrupted"`).
    pub interrupted: Option<i32>,
}

/// Reports progress on long runs: a bar on a terminal, plain lines otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    label: String,
    total: usize,
    last_line: usize,
}

impl Progress {
    fn new(label: &str, particles: usize, total: usize) -> Self {
        let label = format!("{label} ({particles} particles)");
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix} [{bar:30}] {pos}/{len} steps, {per_sec}, eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_prefix(label.clone());
            bar
        });
        if bar.is_none() {
            eprintln!("{label}: {total} steps");
        }
        Self {
            bar,
            label,
            total,
            last_line: 0,
        }
    }

    fn advance(&mut self, done: usize, started: Instant) {
        match &self.bar {
            Some(bar) => bar.set_position(done as u64),
            None => {
                let tenth = (self.total / 10).max(1);
                if done / tenth > self.last_line / tenth || done == self.total {
                    self.last_line = done;
                    let rate = done as f64 / started.elapsed().as_secs_f64().max(1e-9);
                    eprintln!(
                        "{}: step {done}/{} ({rate:.1} steps/s)",
                        self.label, self.total
                    );
                }
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// The most particles a snapshot keeps.
pub const SNAPSHOT_PARTICLES: usize = 20_000;

/// The ids a snapshot keeps: all of them up to [`SNAPSHOT_PARTICLES`], else a seeded random
/// subset, ascending. Every k-th id would draw the sheets of the initial lattice (k = 4 at
/// 65,536 particles shows ten sheets through the whole flow); a random subset shows water.
pub fn snapshot_ids(particles: usize) -> Vec<usize> {
    let mut ids: Vec<usize> = (0..particles).collect();
    if particles <= SNAPSHOT_PARTICLES {
        return ids;
    }
    let mut random = crate::rng::SplitMix64::new(0x5eed);
    for k in 0..SNAPSHOT_PARTICLES {
        let pick = k + (random.next_u64() % (particles - k) as u64) as usize;
        ids.swap(k, pick);
    }
    ids.truncate(SNAPSHOT_PARTICLES);
    ids.sort_unstable();
    ids
}

fn snapshot(label: &str, state: &ParticleState, time: f64, tank: [f32; 3]) -> Snapshot {
    let picked = snapshot_ids(state.len());
    Snapshot {
        label: label.to_string(),
        time,
        tank,
        x: picked.iter().map(|&i| state.positions[i][0]).collect(),
        y: picked.iter().map(|&i| state.positions[i][1]).collect(),
        speed: picked
            .iter()
            .map(|&i| {
                let v = state.velocities[i];
                (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
            })
            .collect(),
    }
}

fn slug(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Runs every case of `config` and writes `results.json` into a staging folder for
/// `options.out`, which the caller commits (after drawing the figures into it). The folder is
/// checked before any simulation: one holding anything neighbench did not write is refused.
/// `results.json` is rewritten as each case finishes, so that a killed run loses at most the
/// case it was in, and `options.resume` continues it.
pub fn run(config: &Config, source: &str, options: &RunOptions) -> Result<RunOutcome, Error> {
    let (cases, mut warnings) = expand(config);
    warnings.extend(options.warnings.iter().cloned());
    if cases.is_empty() {
        return Err(InputError::new(source, "finders", "expands to no case").into());
    }
    let particles = validate_scenes(&cases, source, &mut warnings)?;
    let entries: Vec<&SolverEntry> = cases.iter().map(|case| case.entry).collect();
    let gpu = solvers::select::open_gpu_for(entries.iter().copied());
    // Limits are checked before any work, by the one rule of `solvers::select`: a case that
    // cannot run is refused when it was named or a GPU is required (exit 2), else skipped.
    let mut skip_reasons: Vec<Option<String>> = Vec::new();
    for (case, particles) in cases.iter().zip(&particles) {
        let reason = solvers::select::unavailable(case.entry, *particles, &[], &gpu)
            .map(|reason| solvers::select::skip_or_refuse(case.entry, case.explicit, reason))
            .transpose()?;
        skip_reasons.push(reason);
    }
    let adapter = gpu.as_ref().ok().map(|c| &c.adapter);
    let mut results = new_results(config, source, adapter)?;
    // The folder is checked and locked before any simulation; the run writes into a fresh
    // sibling that replaces it whole at the end.
    let (folder, earlier) = prepare_folder(&options.out, options.resume, &results)?;
    let snapshot_case = snapshot_case(&cases, &skip_reasons);
    let kept = match earlier {
        Some((earlier, from)) => {
            let kept = keep_finished(&cases, snapshot_case, earlier, &mut results);
            let finished = kept.iter().filter(|run| run.is_some()).count();
            warnings.push(format!(
                "resumed the run in {}: {finished} of {} cases had finished and are kept",
                from.display(),
                cases.len()
            ));
            kept
        }
        None => vec![None; cases.len()],
    };
    for warning in &warnings {
        eprintln!("neighbench: warning: {warning}");
    }
    results.warnings = warnings;
    let options = &RunOptions {
        out: folder.path().to_path_buf(),
        vtk_every: options.vtk_every,
        warnings: Vec::new(),
        resume: false,
    };
    let path = options.out.join("results.json");
    let mut any_different = false;
    for (index, (case, kept)) in cases.iter().zip(kept).enumerate() {
        if crate::interrupt::requested().is_some() {
            break;
        }
        if let Some(run) = kept {
            any_different |= run.checks.iter().any(|check| check.status != "identical");
            results.runs.push(run);
            continue;
        }
        let scene = Scene::from_config(&case.config, source)?;
        let take_snapshots = snapshot_case == Some(index);
        any_different |= run_case(
            case,
            scene,
            options,
            take_snapshots,
            skip_reasons[index].as_deref(),
            &mut results,
        )?;
        write_progress(&path, &mut results, cases.len())?;
    }
    let (failures, interrupted) = final_status(&mut results, cases.len());
    crate::io::write_compact_json_atomically(&path, &results)?;
    Ok(RunOutcome {
        results,
        folder,
        any_different,
        failures,
        interrupted,
    })
}

/// The results file of a run before any case: what ran, where, and by which build.
fn new_results(
    config: &Config,
    source: &str,
    adapter: Option<&crate::gpu::AdapterDescription>,
) -> Result<RunResults, Error> {
    Ok(RunResults {
        schema_version: RESULTS_SCHEMA_VERSION,
        name: config.name.clone(),
        config: serde_json::to_value(config).unwrap_or(serde_json::Value::Null),
        machine: Machine::current(adapter),
        provenance: Some(run_provenance(config, source)?),
        status: RunStatus::Completed,
        reason: None,
        runs: Vec::new(),
        snapshots: Vec::new(),
        obstacle_outlines: Vec::new(),
        warnings: Vec::new(),
    })
}

/// Builds every distinct scene of `cases` once, so that bad input fails before anything
/// runs, and drops it again (a case builds its own when it runs, so a long sweep holds one
/// scene at a time); returns each case's particle count.
fn validate_scenes(
    cases: &[Case],
    source: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<usize>, Error> {
    let mut validated: Vec<(&Config, usize)> = Vec::new();
    for case in cases {
        if validated.iter().any(|(c, _)| *c == &case.config) {
            continue;
        }
        let scene = Scene::from_config(&case.config, source)?;
        // The same bound as `check`: lists that cannot fit are refused before any work.
        let input = SearchInput::new(
            &scene.state.positions,
            scene.state.lattice,
            scene.parameters.support_radius,
        );
        crate::neighbours::refuse_too_many_pairs(&input, source)?;
        let dt = scene.parameters.time_step;
        if dt < 1e-9 {
            warnings.push(format!(
                "{} particles: the CFL bound makes the time step {dt:e} s (sph.gas_stiffness {} J/kg); the run will take very many steps per simulated second",
                scene.state.len(),
                scene.parameters.gas_stiffness
            ));
        }
        validated.push((&case.config, scene.state.len()));
    }
    Ok(cases
        .iter()
        .map(|case| {
            validated
                .iter()
                .find(|(c, _)| *c == &case.config)
                .unwrap()
                .1
        })
        .collect())
}

/// Locks `out` and makes its staging folder; with `resume`, the staging folder starts as the
/// earlier run's work, which is returned with where it came from once it is shown to be the
/// same run (see [`resumable`]).
fn prepare_folder(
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
            "{} is not the same run, so it cannot be resumed ({what}); nothing was touched. Run              without --resume to start afresh, or give another --out",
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
fn keep_finished(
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
fn write_progress(path: &Path, results: &mut RunResults, cases: usize) -> Result<(), Error> {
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
fn final_status(results: &mut RunResults, cases: usize) -> (usize, Option<i32>) {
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

/// What produced a run: the config file (where `source` names one) and every file it names.
fn run_provenance(config: &Config, source: &str) -> Result<crate::results::Provenance, Error> {
    let named = config.input_files();
    let mut inputs: Vec<(&std::path::Path, &str)> = Vec::new();
    let config_path = std::path::Path::new(source);
    if config_path.is_file() {
        inputs.push((config_path, "config"));
    }
    inputs.extend(named.iter().map(|(path, role)| (path.as_path(), *role)));
    crate::results::Provenance::current(&inputs, crate::results::RUN_TIMING)
}

/// The case whose snapshots feed the dam figure: the first runnable one (not skipped) at the
/// largest size.
fn snapshot_case(cases: &[Case], skip_reasons: &[Option<String>]) -> Option<usize> {
    let largest = cases
        .iter()
        .map(|c| c.config.particle_counts()[0])
        .max()
        .unwrap_or(0);
    (0..cases.len())
        .find(|&k| cases[k].config.particle_counts()[0] == largest && skip_reasons[k].is_none())
}

/// The steps of a case at which something is kept: checks, snapshots.
struct CasePlan {
    total_steps: usize,
    check_steps: Vec<usize>,
    snapshot_steps: Vec<usize>,
}

impl CasePlan {
    fn of(config: &Config, take_snapshots: bool) -> Self {
        let total_steps = config.total_steps();
        let check_steps = if config.check {
            config.check_steps()
        } else {
            Vec::new()
        };
        let count = if take_snapshots { config.snapshots } else { 0 };
        let snapshot_steps = (0..count)
            .map(|k| {
                if count == 1 {
                    total_steps
                } else {
                    k * total_steps / (count - 1)
                }
            })
            .collect();
        Self {
            total_steps,
            check_steps,
            snapshot_steps,
        }
    }
}

/// The record of a case before it runs.
fn new_run(case: &Case, scene: &Scene) -> SolverRun {
    let parameters = &scene.parameters;
    SolverRun {
        label: case.label.clone(),
        finder: case.entry.name.to_string(),
        device: case.entry.device.name().into(),
        reorder: case.entry.reorder_settings(&case.parameters),
        parameters: case.parameters.record(),
        counters: Default::default(),
        particles: scene.state.len(),
        support_radius: parameters.support_radius,
        time_step: parameters.time_step,
        column_width: dam_column_width(&case.config),
        gravity: Some(parameters.gravity.iter().map(|g| g * g).sum::<f32>().sqrt()),
        status: RunStatus::Completed,
        reason: None,
        records: Vec::new(),
        checks: Vec::new(),
        summary: Summary::default(),
    }
}

fn dam_column_width(config: &Config) -> Option<f32> {
    match &config.scene {
        SceneConfig::DamBreak(dam) => Some(dam.column_width),
        _ => None,
    }
}

/// Runs one case, appending its [`SolverRun`] (and snapshots) to `results`; returns whether a
/// check found different sets.
fn run_case(
    case: &Case,
    scene: Scene,
    options: &RunOptions,
    take_snapshots: bool,
    skip_reason: Option<&str>,
    results: &mut RunResults,
) -> Result<bool, Error> {
    let mut run = new_run(case, &scene);
    if let Some(reason) = skip_reason {
        run.status = RunStatus::Skipped;
        run.reason = Some(reason.to_string());
        eprintln!("{}: skipped: {reason}", case.label);
        results.runs.push(run);
        return Ok(false);
    }
    let mut progress = Progress::new(&case.label, run.particles, case.config.total_steps());
    let outcome = simulate(
        case,
        &scene,
        options,
        take_snapshots,
        results,
        &mut run,
        &mut progress,
    );
    progress.finish();
    let different = match outcome {
        Ok(different) => different,
        // A case that fails loses nothing of the others, nor its own records so far.
        Err(error @ (Error::Simulation(_) | Error::Finder { .. } | Error::Unavailable(_))) => {
            eprintln!("{}: failed: {error}", case.label);
            run.status = RunStatus::Failed;
            run.reason = Some(error.to_string());
            false
        }
        // An interrupted case keeps its records so far, marked as cut short.
        Err(Error::Interrupted(signal)) => {
            run.status = RunStatus::Interrupted;
            run.reason = Some(format!(
                "interrupted by {} after step {}",
                crate::interrupt::signal_name(signal),
                run.records.last().map_or(0, |r| r.step)
            ));
            false
        }
        Err(other) => return Err(other),
    };
    run.summary = summarise(&run.records);
    results.runs.push(run);
    Ok(different)
}

/// Simulates one case into `run` (records, checks) and `results` (snapshots); returns whether
/// a check found different sets.
fn simulate(
    case: &Case,
    scene: &Scene,
    options: &RunOptions,
    take_snapshots: bool,
    results: &mut RunResults,
    run: &mut SolverRun,
    progress: &mut Progress,
) -> Result<bool, Error> {
    let config = &case.config;
    let setup = SolverSetup {
        state: &scene.state,
        parameters: &scene.parameters,
        obstacles: &scene.obstacles,
        seed: config.seed,
    };
    let mut solver = (case.entry.solver)(&setup, &case.parameters)?;
    let reference_name = config
        .reference
        .clone()
        .unwrap_or_else(|| solvers::default_reference(run.particles).to_string());
    let mut checker = ReferenceCheck::new(&reference_name)?;
    let plan = CasePlan::of(config, take_snapshots);
    let mut any_different = false;
    let started = Instant::now();
    for step in 0..=plan.total_steps {
        if let Some(signal) = crate::interrupt::requested() {
            return Err(Error::Interrupted(signal));
        }
        if step > 0 {
            let entry = record_step(solver.as_mut(), step, config, scene)?;
            run.records.push(entry);
            run.counters = solver
                .counters()
                .into_iter()
                .map(|(name, count)| (name.to_string(), count))
                .collect();
            progress.advance(step, started);
        }
        let checking = plan.check_steps.binary_search(&step).is_ok();
        let snapshotting = plan.snapshot_steps.contains(&step);
        let writing_vtk = options.vtk_every > 0 && step.is_multiple_of(options.vtk_every);
        if !(checking || snapshotting || writing_vtk) {
            continue;
        }
        let state = solver.state()?;
        let time = step as f64 * scene.parameters.time_step as f64;
        if checking {
            let check = checker.check(solver.as_mut(), &state, scene, step, &case.label)?;
            any_different |= check.status != "identical";
            run.checks.push(check);
        }
        if snapshotting {
            keep_snapshot(results, &case.label, &state, scene, time);
        }
        if writing_vtk {
            write_vtk(options, solver.as_mut(), &case.label, &state, scene, step)?;
        }
    }
    Ok(any_different)
}

/// One step of `solver` and what a record step reads back.
fn record_step(
    solver: &mut dyn Solver,
    step: usize,
    config: &Config,
    scene: &Scene,
) -> Result<StepRecord, Error> {
    let record = config.record_every > 0 && step.is_multiple_of(config.record_every);
    let outcome = solver.step(record)?;
    let mut entry = StepRecord {
        step,
        time: step as f64 * scene.parameters.time_step as f64,
        warmup: step <= config.warmup_steps,
        phases_ms: outcome.phases,
        visits: outcome.visits,
        pairs: outcome.pairs.filter(|_| record),
        density_error: outcome.density_error.filter(|_| record),
        front: None,
        height: None,
        reorder_lag: outcome.reorder_lag,
        collision_visits: outcome.collision_visits,
    };
    if record && dam_column_width(config).is_some() {
        let state = solver.state()?;
        let (front, height) = dam_front_and_height(&state, scene.parameters.support_radius);
        entry.front = Some(front);
        entry.height = Some(height);
    }
    Ok(entry)
}

/// The reference finder a case's own lists are compared with.
struct ReferenceCheck {
    name: String,
    finder: Box<dyn neighbours::NeighbourFinder>,
}

impl ReferenceCheck {
    fn new(spec: &str) -> Result<Self, Error> {
        let choice = solvers::FinderChoice::parse(spec, "reference", "")?;
        Ok(Self {
            name: choice.label(),
            finder: choice.create().map_err(Error::Unavailable)?,
        })
    }

    /// Compares the solver's own lists of `state` with the reference's.
    fn check(
        &mut self,
        solver: &mut dyn Solver,
        state: &ParticleState,
        scene: &Scene,
        step: usize,
        label: &str,
    ) -> Result<CheckRecord, Error> {
        let input = SearchInput::new(
            &state.positions,
            state.lattice,
            scene.parameters.support_radius,
        );
        let expected = self.finder.find(&input)?;
        let own = solver.own_lists()?;
        let comparison = neighbours::compare(&expected, &own);
        if !comparison.identical() {
            eprintln!(
                "{label}: step {step}: neighbour sets differ from {}: {} missing, {} extra",
                self.name, comparison.missing, comparison.extra
            );
        }
        Ok(CheckRecord {
            step,
            status: if comparison.identical() {
                CheckStatus::Identical
            } else {
                CheckStatus::Different
            },
            missing: comparison.missing,
            extra: comparison.extra,
        })
    }
}

/// Keeps a snapshot of `state` and the obstacles' outlines for the dam figure.
fn keep_snapshot(
    results: &mut RunResults,
    label: &str,
    state: &ParticleState,
    scene: &Scene,
    time: f64,
) {
    results
        .snapshots
        .push(snapshot(label, state, time, scene.parameters.tank_max));
    results.obstacle_outlines.push(
        scene
            .obstacles
            .iter()
            .flat_map(|o| o.world_vertices(time))
            .map(|v| [v[0], v[1]])
            .collect(),
    );
}

/// Writes `state` as a VTK file of the case's series.
fn write_vtk(
    options: &RunOptions,
    solver: &mut dyn Solver,
    label: &str,
    state: &ParticleState,
    scene: &Scene,
    step: usize,
) -> Result<(), Error> {
    let parameters = &scene.parameters;
    let density = if step == 0 {
        vec![parameters.rest_density; state.len()]
    } else {
        solver.densities()?
    };
    let file =
        options
            .out
            .join("vtk")
            .join(format!("{}_{}_{step:06}.vtk", slug(label), state.len()));
    crate::vtk::write_state(&file, state, &density, parameters)
}

/// The default output folder of a config: `results/local/<name>`, ignored by git, so that a
/// local run never writes over the committed reference results in `results/<name>`.
pub fn default_out(config: &Config) -> PathBuf {
    Path::new("results").join("local").join(slug(&config.name))
}
