//! `neighbench run`: the same SPH step through every solver, timed, recorded and checked.
//!
//! A config expands into cases ([`expand`]): every particle count × every finder × the values
//! `sweeps` gives the parameters that finder's registry entry declares. Each case is a solver from the registry in
//! [`crate::solvers`]; this module is the run loop alone and knows no finder by name. The
//! loop times every step (warm-up steps are recorded but not summarised), reads
//! back visits, pairs, density error and the dam's front on record steps, cross-checks the
//! solver's own neighbour sets against the reference finder at the check steps, and writes
//! `results.json` once, atomically, at the end (or when a simulation blows up).

mod case;
mod cases;
mod folder;

pub use case::{SNAPSHOT_PARTICLES, snapshot_ids};
pub use cases::{Case, expand};
pub use folder::refuse_out_holding_inputs;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::Config;
use crate::error::{Error, InputError};
use crate::neighbours::SearchInput;
use crate::results::{Machine, RESULTS_SCHEMA_VERSION, RunResults, RunStatus};
use crate::scene::Scene;
use crate::solvers::{self, Device, SolverEntry};

use case::{run_case, slug, snapshot_case};
use folder::{final_status, keep_finished, prepare_folder, write_progress};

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

/// Prints the adapter a run with GPU cases opened, before its first step.
fn announce_adapter(adapter: Option<&crate::gpu::AdapterDescription>, entries: &[&SolverEntry]) {
    if let Some(adapter) = adapter.filter(|_| entries.iter().any(|e| e.device == Device::Gpu)) {
        eprintln!("neighbench: {}", adapter.summary());
    }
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
    announce_adapter(adapter, &entries);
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

/// Where a landed run went.
#[derive(Debug, Clone)]
pub struct Landed {
    /// The folder, `--out`.
    pub folder: PathBuf,
    /// Its `results.json`.
    pub results: PathBuf,
    /// Every figure and CSV drawn in it.
    pub figures: Vec<PathBuf>,
}

/// Draws the figures into the staging folder and lands it, so that the folder arrives whole
/// or not at all: the results are landed even when a figure cannot be drawn, and that error is
/// returned after.
pub fn land(outcome: RunOutcome) -> Result<Landed, Error> {
    let figures = crate::plot::draw_all(&outcome.results, outcome.folder.path());
    let staging = outcome.folder.path().to_path_buf();
    let folder = outcome.folder.commit()?;
    let figures: Vec<PathBuf> = figures?
        .iter()
        .map(|figure| folder.join(figure.strip_prefix(&staging).unwrap_or(figure)))
        .collect();
    Ok(Landed {
        results: folder.join("results.json"),
        folder,
        figures,
    })
}

/// The default output folder of a config: `results/local/<name>`, ignored by git, so that a
/// local run never writes over the committed reference results in `results/<name>`.
pub fn default_out(config: &Config) -> PathBuf {
    Path::new("results").join("local").join(slug(&config.name))
}
