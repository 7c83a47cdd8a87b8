//! One case from start to end: its solver made, every step simulated, timed and recorded,
//! its neighbour sets checked against the reference at the check steps, its snapshot and VTK
//! files written.

use std::time::Instant;

use crate::analysis::{dam_front_and_height, summarise};
use crate::config::{Config, SceneConfig};
use crate::error::Error;
use crate::neighbours::{self, SearchInput};
use crate::results::{
    CheckRecord, CheckStatus, RunResults, RunStatus, Snapshot, SolverRun, StepRecord, Summary,
};
use crate::scene::Scene;
use crate::solvers::{self, Arrived, Solver, SolverSetup};
use crate::sph::ParticleState;

use super::cases::Case;
use super::{Progress, RunOptions};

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

pub(super) fn slug(label: &str) -> String {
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

/// The case whose snapshots feed the dam figure: the first runnable one (not skipped) at the
/// largest size.
pub(super) fn snapshot_case(cases: &[Case], skip_reasons: &[Option<String>]) -> Option<usize> {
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
pub(super) fn run_case(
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
    let solver = (case.entry.solver)(&setup, &case.parameters)?;
    let reference_name = config
        .reference
        .clone()
        .unwrap_or_else(|| solvers::default_reference(run.particles).to_string());
    let mut checker = ReferenceCheck::new(&reference_name)?;
    let plan = CasePlan::of(config, take_snapshots);
    let mut any_different = false;
    let started = Instant::now();
    let mut simulation = (solver, run);
    let ended = solvers::stepping::step_through(
        plan.total_steps,
        &mut simulation,
        |(solver, run), step| {
            let (entry, arrived) = record_step(solver.as_mut(), step, config, scene)?;
            run.records.push(entry);
            apply_arrived(&mut run.records, arrived);
            run.counters = solver
                .counters()
                .into_iter()
                .map(|(name, count)| (name.to_string(), count))
                .collect();
            progress.advance(step, started);
            Ok(())
        },
        |(solver, run), step| {
            let checking = plan.check_steps.binary_search(&step).is_ok();
            let snapshotting = plan.snapshot_steps.contains(&step);
            let writing_vtk = options.vtk_every > 0 && step.is_multiple_of(options.vtk_every);
            if !(checking || snapshotting || writing_vtk) {
                return Ok(());
            }
            // The steps in flight end here, so that the reads below are no step's time.
            apply_arrived(&mut run.records, solver.finish_steps()?);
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
            Ok(())
        },
    )?;
    let (mut solver, run) = simulation;
    // The last batch of a pipelined solver, however the loop ended (a failure there is the
    // loop's own, already reported).
    match solver.finish_steps() {
        Ok(arrived) => apply_arrived(&mut run.records, arrived),
        Err(error) if ended.is_finished() => return Err(error),
        Err(_) => {}
    }
    ended.into_result()?;
    Ok(any_different)
}

/// Gives the records of a pipelined solver what arrived after they were made: each step of
/// an ended batch its share of the batch's wall time, and each step its GPU pass times.
fn apply_arrived(records: &mut [StepRecord], arrived: Arrived) {
    if let Some(batch) = arrived.batch {
        let first = records.len().saturating_sub(batch.steps);
        for record in &mut records[first..] {
            record.phases_ms.total = batch.wall_ms / batch.steps as f64;
        }
    }
    for (step, phases) in arrived.pass_phases {
        // Records are in step order, one per step from 1.
        if let Ok(k) = records.binary_search_by_key(&step, |record| record.step) {
            let kept = &mut records[k].phases_ms;
            kept.build = phases.build.or(kept.build);
            kept.sph = phases.sph.or(kept.sph);
            kept.integrate = phases.integrate.or(kept.integrate);
            kept.collide = phases.collide.or(kept.collide);
            kept.reorder_device = phases.reorder_device.or(kept.reorder_device);
        }
    }
}

/// One step of `solver` and what a record step reads back, with what arrived of earlier steps.
fn record_step(
    solver: &mut dyn Solver,
    step: usize,
    config: &Config,
    scene: &Scene,
) -> Result<(StepRecord, Arrived), Error> {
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
    Ok((entry, outcome.arrived))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solvers::{Phases, StepBatch};

    fn record(step: usize, total: f64) -> StepRecord {
        StepRecord {
            step,
            time: 0.0,
            warmup: false,
            phases_ms: Phases {
                total,
                ..Phases::default()
            },
            visits: None,
            pairs: None,
            density_error: None,
            front: None,
            height: None,
            reorder_lag: None,
            collision_visits: None,
        }
    }

    #[test]
    fn an_ended_batch_shares_its_wall_time_and_pass_times_land_on_their_steps() {
        let mut records: Vec<StepRecord> = (1..=5).map(|step| record(step, 0.5)).collect();
        let build = |ms| Phases {
            build: Some(ms),
            sph: Some(2.0 * ms),
            ..Phases::default()
        };
        apply_arrived(
            &mut records,
            Arrived {
                batch: Some(StepBatch {
                    steps: 3,
                    wall_ms: 30.0,
                }),
                pass_phases: vec![(2, build(1.0)), (5, build(4.0)), (9, build(9.0))],
            },
        );
        let totals: Vec<f64> = records.iter().map(|r| r.phases_ms.total).collect();
        assert_eq!(totals, [0.5, 0.5, 10.0, 10.0, 10.0]);
        let builds: Vec<Option<f64>> = records.iter().map(|r| r.phases_ms.build).collect();
        assert_eq!(builds, [None, Some(1.0), None, None, Some(4.0)]);
        assert_eq!(records[1].phases_ms.sph, Some(2.0));
    }
}
