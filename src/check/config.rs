//! `check CONFIG`: the config's scene simulated by the reference solver, every finder
//! compared with it on the states at the check steps.

use std::path::Path;
use std::time::Instant;

use crate::config::Config;
use crate::error::Error;
use crate::neighbours::{SearchInput, refuse_too_many_pairs};
use crate::results::Provenance;
use crate::scene::Scene;
use crate::solvers::{self, Solver, stepping::Ended};

use super::checker::{Checker, Origin};
use super::report::{
    CHECK_TIMING, CheckReport, FinderReport, FinderStatus, SCHEMA_VERSION, StepCheck, machine_of,
};

/// `neighbench check CONFIG.json`: simulates the config's scene with the reference solver and
/// compares every finder on the states at the check steps. Progress goes to `progress`.
pub fn check_config(
    config: &Config,
    source: &str,
    mut progress: impl FnMut(&str),
) -> Result<CheckReport, Error> {
    let scene = Scene::from_config(config, source)?;
    let Scene {
        state,
        parameters,
        obstacles,
    } = scene;
    let reference = config
        .reference
        .as_deref()
        .unwrap_or(solvers::default_reference(state.len()));
    let mut checker = Checker::new(
        (reference, Origin::in_file(source, "reference")),
        (
            config.finders.as_deref(),
            Origin::in_file(source, "finders"),
        ),
        state.len(),
        &[],
    )?;
    // A second instance of the reference drives the simulation; the first judges the states.
    let driver = solvers::FinderChoice::parse(reference, source, "reference")?
        .create()
        .map_err(|reason| {
            Error::Unavailable(format!("reference finder {reference} cannot run: {reason}"))
        })?;
    refuse_too_many_pairs(
        &SearchInput::new(&state.positions, state.lattice, parameters.support_radius),
        source,
    )?;
    let StateChecks {
        steps,
        stopped,
        interrupted,
    } = check_states(
        config,
        (&state, &parameters, &obstacles),
        (&mut checker, driver),
        &mut progress,
    )?;
    let Some(last) = steps.last() else {
        if let Some(signal) = crate::interrupt::requested() {
            return Err(Error::Interrupted(signal));
        }
        return Err(Error::Simulation(crate::error::SimulationError {
            step: 1,
            reason: stopped.unwrap_or_default(),
        }));
    };
    let finders = totals_over_steps(&steps);
    let named = config.input_files();
    let mut inputs: Vec<(&Path, &str)> = Vec::new();
    if Path::new(source).is_file() {
        inputs.push((Path::new(source), "config"));
    }
    inputs.extend(named.iter().map(|(path, role)| (path.as_path(), *role)));
    let machine = machine_of(&finders);
    Ok(CheckReport {
        schema_version: SCHEMA_VERSION,
        source: source.into(),
        particles: state.len(),
        // The f32 radius the scene searches with, as its shortest decimal (0.02, not the
        // 0.019999999552965164 its f64 widening prints).
        radius: parameters
            .support_radius
            .to_string()
            .parse()
            .expect("an f32 prints as a number"),
        search: None,
        reference: checker.reference_name().into(),
        reference_pairs: last.reference_pairs,
        finders,
        steps: Some(steps),
        candidate: None,
        stopped,
        interrupted,
        machine,
        provenance: Provenance::current(&inputs, CHECK_TIMING)?,
    })
}

/// What simulating a config's scene and checking its states found.
struct StateChecks {
    /// Every checked state, in step order.
    steps: Vec<StepCheck>,
    /// Why the simulation stopped before the last check step (a blow-up).
    stopped: Option<String>,
    /// Where SIGINT or SIGTERM stopped it.
    interrupted: Option<String>,
}

/// Steps the scene `(state, parameters, obstacles)` with the CPU SPH step driven by the
/// reference finder (a `CpuSolver`), through the stepping loop `run` uses, and compares every
/// finder with the reference at the config's check steps; a blow-up or a signal ends it early,
/// with every state checked before it kept.
fn check_states(
    config: &Config,
    (state, parameters, obstacles): (
        &crate::sph::ParticleState,
        &crate::sph::SphParameters,
        &[crate::mesh::Obstacle],
    ),
    (checker, driver): (&mut Checker, Box<dyn crate::neighbours::NeighbourFinder>),
    progress: &mut impl FnMut(&str),
) -> Result<StateChecks, Error> {
    let check_steps = config.check_steps();
    let setup = solvers::SolverSetup {
        state,
        parameters,
        obstacles,
        seed: config.seed,
    };
    let mut solver = solvers::cpu::CpuSolver::new(driver, &setup);
    let mut steps = Vec::new();
    let ended = solvers::stepping::step_through(
        config.total_steps(),
        &mut solver,
        |solver, _| solver.step(false).map(|_| ()),
        |solver, step| {
            if check_steps.binary_search(&step).is_err() {
                return Ok(());
            }
            let state = solver.state()?;
            let input =
                SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
            let start = Instant::now();
            let lists = checker.reference_lists(&input)?;
            let reference_seconds = start.elapsed().as_secs_f64();
            let finders = checker.compare_all(&input, &lists, reference_seconds)?;
            let differing = finders
                .iter()
                .filter(|f| f.status == FinderStatus::Different)
                .count();
            progress(&format!(
                "step {step}: {} pairs, {} finders compared, {differing} differ",
                lists.pairs(),
                finders.len()
            ));
            steps.push(StepCheck {
                step,
                reference_pairs: lists.pairs(),
                finders,
            });
            Ok(())
        },
    )?;
    let (stopped, interrupted) = match ended {
        Ended::Finished => (None, None),
        // The states checked so far are kept: the report says where it stopped.
        Ended::BlewUp { error, .. } => (Some(error.to_string()), None),
        Ended::Interrupted { signal, step } => (
            None,
            Some(format!(
                "{} at step {step} of {}",
                crate::interrupt::signal_name(signal),
                config.total_steps()
            )),
        ),
    };
    Ok(StateChecks {
        steps,
        stopped,
        interrupted,
    })
}

/// Each finder's report over every checked step of a config: the totals of its missing and
/// extra ids and of its seconds, failed at the first step it failed, else different from the
/// first step it differed (with that step's first differences), else as at the last step.
fn totals_over_steps(steps: &[StepCheck]) -> Vec<FinderReport> {
    let last = steps.last().map_or(&[][..], |s| &s.finders[..]);
    last.iter()
        .map(|final_report| {
            let mut total = final_report.clone();
            total.missing = 0;
            total.extra = 0;
            total.seconds = 0.0;
            total.first_differences.clear();
            let mut first_difference_seen = false;
            for step in steps {
                let at_step = step
                    .finders
                    .iter()
                    .find(|f| f.name == final_report.name)
                    .unwrap();
                total.missing += at_step.missing;
                total.extra += at_step.extra;
                total.seconds += at_step.seconds;
                if at_step.status == FinderStatus::Failed && total.status != FinderStatus::Failed {
                    total.status = FinderStatus::Failed;
                    total.reason = Some(format!(
                        "failed at step {}: {}",
                        step.step,
                        at_step.reason.as_deref().unwrap_or("")
                    ));
                }
                if at_step.status == FinderStatus::Different
                    && !first_difference_seen
                    && total.status != FinderStatus::Failed
                {
                    first_difference_seen = true;
                    total.status = FinderStatus::Different;
                    total.reason = Some(format!("first differs at step {}", step.step));
                    total.first_differences = at_step.first_differences.clone();
                }
            }
            total
        })
        .collect()
}
