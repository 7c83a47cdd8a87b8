//! `neighbench run`: the same SPH step through every solver, timed, recorded and checked.
//!
//! A config expands into cases ([`expand`]): every particle count × every finder × the sweeps
//! that finder takes (re-ordering frequency, random-swap passes, PCA lag). Each case is a
//! solver: a CPU finder with the CPU SPH step, or the GPU simulation with a re-ordering
//! strategy. The loop times every step (warm-up steps are recorded but not summarised), reads
//! back visits, pairs, density error and the dam's front on record steps, cross-checks the
//! solver's own neighbour sets against the reference finder at the check steps, and writes
//! `results.json` once, atomically, at the end (or when a simulation blows up).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::check::gpu_required;
use crate::config::{Config, SceneConfig};
use crate::error::{Error, InputError};
use crate::gpu::reorder::ReorderStrategy;
use crate::gpu::sph::{InitialOrder, ReorderSchedule};
use crate::gpu::{GpuContext, GpuSimulation};
use crate::neighbours::{self, Device, FINDERS, NeighbourFinder, NeighbourLists, SearchInput};
use crate::results::{
    CheckRecord, Machine, Phases, RESULTS_SCHEMA_VERSION, ReorderSettings, RunResults, Snapshot,
    SolverRun, StepRecord, Summary, Visits,
};
use crate::scene::Scene;
use crate::sph::{self, ParticleState, SphParameters};

/// One expanded case: a finder (with its re-ordering) on a scene with one particle count.
#[derive(Debug, Clone)]
pub struct Case {
    /// The config with one particle count.
    pub config: Config,
    /// The finder's registry name.
    pub finder: &'static str,
    /// Where it runs.
    pub device: Device,
    /// The GPU re-ordering schedule, for quadtree finders.
    pub reorder: Option<(ReorderSchedule, ReorderSettings)>,
    /// Unique label: finder and parameters.
    pub label: String,
    /// Whether the finder was named in the config (a GPU finder that cannot run is then an
    /// error, not skipped).
    pub explicit: bool,
}

/// The re-ordering strategy each GPU finder name stands for.
fn strategy_of(finder: &str) -> Option<&'static str> {
    match finder {
        "gpu-quadtree" => Some("none"),
        "gpu-quadtree-swap" => Some("random-swap"),
        "gpu-quadtree-bitonic" => Some("bitonic"),
        "gpu-quadtree-pca" => Some("pca"),
        _ => None,
    }
}

/// Every case of a config, in order: particle counts outermost, then finders, then sweeps.
pub fn expand(config: &Config) -> Vec<Case> {
    let explicit = config.finders.is_some();
    let names: Vec<&'static str> = match &config.finders {
        Some(names) => names
            .iter()
            .filter_map(|n| neighbours::describe(n).map(|d| d.name))
            .collect(),
        None => FINDERS.iter().map(|f| f.name).collect(),
    };
    let mut cases = Vec::new();
    for particles in config.particle_counts() {
        let concrete = config.with_particles(particles);
        for &finder in &names {
            let device = neighbours::describe(finder).unwrap().device;
            let mut push = |reorder: Option<(ReorderSchedule, ReorderSettings)>, label: String| {
                cases.push(Case {
                    config: concrete.clone(),
                    finder,
                    device,
                    reorder,
                    label,
                    explicit,
                });
            };
            let Some(strategy) = strategy_of(finder) else {
                push(None, finder.to_string());
                continue;
            };
            let settings =
                |every: f32, passes: Option<u32>, lag_steps: Option<usize>| ReorderSettings {
                    strategy: strategy.to_string(),
                    every,
                    passes,
                    lag_steps,
                };
            match strategy {
                "none" => push(
                    Some((ReorderSchedule::NONE, settings(0.0, None, None))),
                    finder.to_string(),
                ),
                _ => {
                    for &every in config.reorder_every.values() {
                        let passes: Vec<Option<u32>> = match (&config.swap_passes, strategy) {
                            (Some(passes), "random-swap") => {
                                passes.values().iter().map(|&p| Some(p)).collect()
                            }
                            _ => vec![None],
                        };
                        let lags: Vec<Option<usize>> = if strategy == "pca" {
                            config
                                .pca_lag_steps
                                .values()
                                .iter()
                                .map(|&l| Some(l))
                                .collect()
                        } else {
                            vec![None]
                        };
                        for &passes in &passes {
                            for &lag in &lags {
                                let strategy_value = match strategy {
                                    "random-swap" => ReorderStrategy::RandomSwap {
                                        passes,
                                        seed: config.seed,
                                    },
                                    "bitonic" => ReorderStrategy::Bitonic,
                                    _ => ReorderStrategy::Pca {
                                        lag_steps: lag.unwrap_or(0),
                                    },
                                };
                                let mut label = format!("{finder} every {every} s");
                                if let Some(passes) = passes {
                                    label.push_str(&format!(", {passes} passes"));
                                }
                                if let Some(lag) = lag {
                                    label.push_str(&if lag == 0 {
                                        ", sync".to_string()
                                    } else {
                                        format!(", {lag} steps late")
                                    });
                                }
                                push(
                                    Some((
                                        ReorderSchedule {
                                            strategy: strategy_value,
                                            every,
                                        },
                                        settings(every, passes, lag),
                                    )),
                                    label,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
    cases
}

/// What one solver step measured.
#[derive(Debug, Clone, Default)]
struct StepOutcome {
    phases: Phases,
    visits: Option<Visits>,
    pairs: Option<u64>,
    density_error: Option<f64>,
    reorder_lag: Option<usize>,
    collision_visits: Option<Visits>,
}

/// A finder plus the SPH step that consumes it.
trait Solver {
    /// Advances one step; `record` asks for the read-backs of a record step.
    fn step(&mut self, record: bool) -> Result<StepOutcome, Error>;
    /// The current state, by id.
    fn state(&mut self) -> Result<ParticleState, Error>;
    /// The solver's own neighbour lists of its current positions.
    fn own_lists(&mut self) -> Result<NeighbourLists, Error>;
    /// Densities by id of the last step (for VTK output).
    fn densities(&mut self) -> Result<Vec<f32>, Error>;
}

struct CpuSolver {
    finder: Box<dyn NeighbourFinder>,
    state: ParticleState,
    parameters: SphParameters,
    obstacles: Vec<crate::mesh::Obstacle>,
    steps: usize,
    density: Vec<f32>,
}

impl Solver for CpuSolver {
    fn step(&mut self, record: bool) -> Result<StepOutcome, Error> {
        let start = Instant::now();
        let input = SearchInput::new(
            &self.state.positions,
            self.state.lattice,
            self.parameters.support_radius,
        );
        let lists = self.finder.find(&input)?;
        let searched = Instant::now();
        let density = sph::densities(&self.state, &lists, &self.parameters);
        let pressure: Vec<f32> = density
            .iter()
            .map(|&rho| self.parameters.pressure(rho))
            .collect();
        let acceleration =
            sph::accelerations(&self.state, &lists, &self.parameters, &density, &pressure);
        let summed = Instant::now();
        self.steps += 1;
        let previous = if self.obstacles.is_empty() {
            Vec::new()
        } else {
            self.state.positions.clone()
        };
        sph::integrate(&mut self.state, &acceleration, &self.parameters, self.steps)?;
        let integrated = Instant::now();
        let dt = self.parameters.time_step as f64;
        let collisions = (!self.obstacles.is_empty()).then(|| {
            crate::mesh::collide_all_cpu(
                &self.obstacles,
                &previous,
                &mut self.state,
                &self.parameters,
                (self.steps - 1) as f64 * dt,
                self.steps as f64 * dt,
            )
        });
        let done = Instant::now();
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        let density_error =
            record.then(|| mean_density_error(&density, self.parameters.rest_density));
        self.density = density;
        Ok(StepOutcome {
            phases: Phases {
                search: Some(ms(start, searched)),
                sph: Some(ms(searched, summed)),
                integrate: Some(ms(summed, integrated)),
                collide: collisions.map(|_| ms(integrated, done)),
                total: ms(start, done),
                ..Phases::default()
            },
            visits: None,
            pairs: Some(lists.pairs()),
            density_error,
            reorder_lag: None,
            collision_visits: collisions.map(|c| Visits {
                max: c.max_visits,
                mean: c.mean_visits,
            }),
        })
    }

    fn state(&mut self) -> Result<ParticleState, Error> {
        Ok(self.state.clone())
    }

    fn own_lists(&mut self) -> Result<NeighbourLists, Error> {
        let input = SearchInput::new(
            &self.state.positions,
            self.state.lattice,
            self.parameters.support_radius,
        );
        self.finder.find(&input)
    }

    fn densities(&mut self) -> Result<Vec<f32>, Error> {
        Ok(self.density.clone())
    }
}

struct GpuSolver {
    simulation: GpuSimulation,
}

impl Solver for GpuSolver {
    fn step(&mut self, record: bool) -> Result<StepOutcome, Error> {
        let start = Instant::now();
        let times = self.simulation.step(true)?;
        let total = start.elapsed().as_secs_f64() * 1e3;
        let mut outcome = StepOutcome {
            phases: Phases {
                reorder: times.reorder.map(|s| s * 1e3),
                build: times.passes_ms.map(|p| p[0]),
                sph: times.passes_ms.map(|p| p[1] + p[2]),
                integrate: times.passes_ms.map(|p| p[3]),
                collide: times.collide_ms,
                total,
                ..Phases::default()
            },
            reorder_lag: times.reorder_lag,
            ..StepOutcome::default()
        };
        if record {
            let visits = self.simulation.visit_statistics()?;
            outcome.visits = Some(Visits {
                max: visits.max,
                mean: visits.mean,
            });
            outcome.collision_visits = self.simulation.collision_statistics()?.map(|v| Visits {
                max: v.max,
                mean: v.mean,
            });
            let (density, pairs) = self.simulation.read_density_and_pairs()?;
            outcome.pairs = Some(pairs);
            outcome.density_error = Some(mean_density_error(
                &density,
                self.simulation.parameters().rest_density,
            ));
        }
        Ok(outcome)
    }

    fn state(&mut self) -> Result<ParticleState, Error> {
        self.simulation.read_state()
    }

    fn own_lists(&mut self) -> Result<NeighbourLists, Error> {
        self.simulation.neighbour_lists()
    }

    fn densities(&mut self) -> Result<Vec<f32>, Error> {
        Ok(self.simulation.read_fields()?.0)
    }
}

/// Options of `neighbench run` beyond the config.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The folder for results.json, figures and VTK files.
    pub out: PathBuf,
    /// Write VTK files every this many steps (0 = never).
    pub vtk_every: usize,
}

/// What a run produced.
pub struct RunOutcome {
    /// Everything recorded.
    pub results: RunResults,
    /// Where results.json is.
    pub path: PathBuf,
    /// True when some solver's neighbour sets differed from the reference's.
    pub any_different: bool,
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

/// The dam's surge front (largest x) and the residual column height at the wall (largest y
/// among particles within `h` of the wall at x = 0), in metres.
pub fn dam_front_and_height(state: &ParticleState, support_radius: f32) -> (f64, f64) {
    let front = state.positions.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    let height = state
        .positions
        .iter()
        .filter(|p| p[0] <= support_radius)
        .map(|p| p[1])
        .fold(0.0f32, f32::max);
    (front as f64, height as f64)
}

fn mean_density_error(density: &[f32], rest_density: f32) -> f64 {
    density
        .iter()
        .map(|&rho| ((rho - rest_density) / rest_density).abs() as f64)
        .sum::<f64>()
        / density.len().max(1) as f64
}

fn snapshot(label: &str, state: &ParticleState, time: f64, tank: [f32; 3]) -> Snapshot {
    let stride = state.len().div_ceil(20_000).max(1);
    let picked: Vec<usize> = (0..state.len()).step_by(stride).collect();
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

/// Runs every case of `config` and writes `results.json` into `options.out`.
pub fn run(config: &Config, source: &str, options: &RunOptions) -> Result<RunOutcome, Error> {
    let cases = expand(config);
    if cases.is_empty() {
        return Err(InputError::new(source, "finders", "expands to no case").into());
    }
    // Every scene is built up front, so that bad input fails before anything runs.
    let mut scenes = Vec::new();
    for case in &cases {
        scenes.push(Scene::from_config(&case.config, source)?);
    }
    let gpu = if cases.iter().any(|c| c.device == Device::Gpu) {
        GpuContext::shared()
    } else {
        Err("no GPU solver in this run".into())
    };
    if let Err(reason) = &gpu
        && let Some(case) = cases
            .iter()
            .find(|c| c.device == Device::Gpu && (c.explicit || gpu_required()))
    {
        return Err(Error::Unavailable(format!(
            "finder {} cannot run: {reason}",
            case.finder
        )));
    }
    let machine = Machine::current(gpu.as_ref().ok().map(|c| &c.adapter));
    let largest = cases
        .iter()
        .map(|c| c.config.particle_counts()[0])
        .max()
        .unwrap_or(0);
    let snapshot_case = cases.iter().position(|c| {
        c.config.particle_counts()[0] == largest && (c.device == Device::Cpu || gpu.is_ok())
    });
    let mut results = RunResults {
        schema_version: RESULTS_SCHEMA_VERSION,
        name: config.name.clone(),
        config: serde_json::to_value(config).unwrap_or(serde_json::Value::Null),
        machine,
        status: "completed".into(),
        reason: None,
        runs: Vec::new(),
        snapshots: Vec::new(),
        obstacle_outlines: Vec::new(),
    };
    let path = options.out.join("results.json");
    let mut any_different = false;
    for (index, (case, scene)) in cases.iter().zip(scenes).enumerate() {
        let outcome = run_case(
            case,
            scene,
            options,
            snapshot_case == Some(index),
            gpu.as_ref().ok(),
            &mut results,
        );
        match outcome {
            Ok(different) => any_different |= different,
            Err(Error::Simulation(error)) => {
                results.status = "stopped".into();
                results.reason = Some(format!("{}: {error}", case.label));
                crate::results::write_compact_json_atomically(&path, &results)?;
                return Err(Error::Simulation(error));
            }
            Err(other) => return Err(other),
        }
    }
    crate::results::write_compact_json_atomically(&path, &results)?;
    Ok(RunOutcome {
        results,
        path,
        any_different,
    })
}

/// Runs one case, appending its [`SolverRun`] (and snapshots) to `results`; returns whether a
/// check found different sets.
fn run_case(
    case: &Case,
    scene: Scene,
    options: &RunOptions,
    take_snapshots: bool,
    gpu: Option<&std::sync::Arc<GpuContext>>,
    results: &mut RunResults,
) -> Result<bool, Error> {
    let config = &case.config;
    let Scene {
        state,
        parameters,
        obstacles,
    } = scene;
    let particles = state.len();
    let column_width = match &config.scene {
        SceneConfig::DamBreak(dam) => Some(dam.column_width),
        _ => None,
    };
    let mut run = SolverRun {
        label: case.label.clone(),
        finder: case.finder.to_string(),
        device: match case.device {
            Device::Cpu => "cpu".into(),
            Device::Gpu => "gpu".into(),
        },
        reorder: case.reorder.as_ref().map(|(_, settings)| settings.clone()),
        particles,
        support_radius: parameters.support_radius,
        time_step: parameters.time_step,
        column_width,
        status: "completed".into(),
        reason: None,
        records: Vec::new(),
        checks: Vec::new(),
        summary: Summary::default(),
    };
    let tank = parameters.tank_max;
    let mut solver: Box<dyn Solver> = match (case.device, gpu) {
        (Device::Cpu, _) => Box::new(CpuSolver {
            finder: (neighbours::describe(case.finder).unwrap().create)()
                .map_err(Error::Unavailable)?,
            state: state.clone(),
            parameters,
            obstacles: obstacles.clone(),
            steps: 0,
            density: Vec::new(),
        }),
        (Device::Gpu, Some(context)) => {
            let (schedule, _) = case.reorder.clone().unwrap_or((
                ReorderSchedule::NONE,
                ReorderSettings {
                    strategy: "none".into(),
                    every: 0.0,
                    passes: None,
                    lag_steps: None,
                },
            ));
            Box::new(GpuSolver {
                simulation: GpuSimulation::with_obstacles(
                    context.clone(),
                    &state,
                    &parameters,
                    schedule,
                    InitialOrder::Bisection,
                    &obstacles,
                )?,
            })
        }
        (Device::Gpu, None) => {
            run.status = "skipped".into();
            run.reason = Some(format!("{}: no GPU adapter", case.finder));
            eprintln!("{}: skipped, no GPU adapter", case.label);
            results.runs.push(run);
            return Ok(false);
        }
    };
    let reference_name = config
        .reference
        .clone()
        .unwrap_or_else(|| neighbours::default_reference(particles).to_string());
    let mut reference =
        (neighbours::describe(&reference_name).unwrap().create)().map_err(Error::Unavailable)?;
    let check_steps = if config.check {
        config.check_steps()
    } else {
        Vec::new()
    };
    let total_steps = config.warmup_steps + config.steps;
    let snapshot_steps: Vec<usize> = if take_snapshots && config.snapshots > 0 {
        let count = config.snapshots;
        (0..count)
            .map(|k| {
                if count == 1 {
                    total_steps
                } else {
                    k * total_steps / (count - 1)
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut any_different = false;
    let mut progress = Progress::new(&case.label, particles, total_steps);
    let started = Instant::now();
    let vtk_folder = options.out.join("vtk");
    for step in 0..=total_steps {
        if step > 0 {
            let record = config.record_every > 0 && step % config.record_every == 0;
            let outcome = solver.step(record)?;
            let mut entry = StepRecord {
                step,
                time: step as f64 * parameters.time_step as f64,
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
            if record && column_width.is_some() {
                let state = solver.state()?;
                let (front, height) = dam_front_and_height(&state, parameters.support_radius);
                entry.front = Some(front);
                entry.height = Some(height);
            }
            run.records.push(entry);
            progress.advance(step, started);
        }
        let checking = check_steps.binary_search(&step).is_ok();
        let snapshotting = snapshot_steps.contains(&step);
        let writing_vtk = options.vtk_every > 0 && step % options.vtk_every == 0;
        if checking || snapshotting || writing_vtk {
            let state = solver.state()?;
            if checking {
                let input =
                    SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
                let expected = reference.find(&input)?;
                let own = solver.own_lists()?;
                let comparison = neighbours::compare(&expected, &own);
                any_different |= !comparison.identical();
                if !comparison.identical() {
                    eprintln!(
                        "{}: step {step}: neighbour sets differ from {reference_name}: {} missing, {} extra",
                        case.label, comparison.missing, comparison.extra
                    );
                }
                run.checks.push(CheckRecord {
                    step,
                    status: if comparison.identical() {
                        "identical"
                    } else {
                        "different"
                    }
                    .into(),
                    missing: comparison.missing,
                    extra: comparison.extra,
                });
            }
            if snapshotting {
                let time = step as f64 * parameters.time_step as f64;
                results
                    .snapshots
                    .push(snapshot(&case.label, &state, time, tank));
                results.obstacle_outlines.push(
                    obstacles
                        .iter()
                        .flat_map(|o| o.world_vertices(time))
                        .map(|v| [v[0], v[1]])
                        .collect(),
                );
            }
            if writing_vtk {
                let density = if step == 0 {
                    vec![parameters.rest_density; state.len()]
                } else {
                    solver.densities()?
                };
                let file = vtk_folder.join(format!("{}_{step:06}.vtk", slug(&case.label)));
                crate::vtk::write_state(&file, &state, &density, &parameters)?;
            }
        }
    }
    progress.finish();
    run.summary = summarise(&run.records);
    results.runs.push(run);
    Ok(any_different)
}

fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let middle = values.len() / 2;
    Some(if values.len() % 2 == 1 {
        values[middle]
    } else {
        (values[middle - 1] + values[middle]) / 2.0
    })
}

/// Medians over the timed (non-warm-up) steps.
pub fn summarise(records: &[StepRecord]) -> Summary {
    let timed: Vec<&StepRecord> = records.iter().filter(|r| !r.warmup).collect();
    let mut phases = std::collections::BTreeMap::new();
    type PhaseField = fn(&Phases) -> Option<f64>;
    let pick: [(&str, PhaseField); 6] = [
        ("collide", |p| p.collide),
        ("build", |p| p.build),
        ("search", |p| p.search),
        ("sph", |p| p.sph),
        ("integrate", |p| p.integrate),
        ("reorder", |p| p.reorder),
    ];
    for (name, field) in pick {
        if let Some(value) = median(timed.iter().filter_map(|r| field(&r.phases_ms)).collect()) {
            phases.insert(name.to_string(), value);
        }
    }
    Summary {
        steps_timed: timed.len(),
        median_ms: median(timed.iter().map(|r| r.phases_ms.total).collect()),
        median_phases_ms: phases,
        max_visits: records.iter().filter_map(|r| r.visits.map(|v| v.max)).max(),
    }
}

/// The summary table printed at the end: median ms per step per solver and size, and the
/// speed-up over `cpu-grid` at the same size.
pub fn summary_table(results: &RunResults) -> String {
    let mut out = format!(
        "{:<44} {:>10} {:>12} {:>10} {:>10}\n",
        "solver", "particles", "median ms", "vs grid", "max visits"
    );
    for run in &results.runs {
        let grid = results
            .runs
            .iter()
            .find(|r| r.finder == "cpu-grid" && r.particles == run.particles)
            .and_then(|r| r.summary.median_ms);
        let median = run.summary.median_ms;
        let speedup = match (grid, median) {
            (Some(g), Some(m)) if m > 0.0 => format!("{:.2}x", g / m),
            _ => "-".into(),
        };
        out.push_str(&format!(
            "{:<44} {:>10} {:>12} {:>10} {:>10}\n",
            if run.status == "completed" {
                run.label.clone()
            } else {
                format!("{} ({})", run.label, run.status)
            },
            run.particles,
            median.map_or("-".into(), |m| format!("{m:.3}")),
            speedup,
            run.summary.max_visits.map_or("-".into(), |v| v.to_string()),
        ));
    }
    if results.machine.software_adapter {
        out.push_str(
            "GPU figures are from a software driver: correctness only, not a speed measure.\n",
        );
    }
    out
}

/// The default output folder of a config: `results/<name>`.
pub fn default_out(config: &Config) -> PathBuf {
    Path::new("results").join(slug(&config.name))
}
