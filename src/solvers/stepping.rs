//! The one stepping loop of `run` and `check CONFIG`, and its one vocabulary for how a
//! simulation ended: it visits step 0 (the initial state), then advances and visits each step
//! to the last, looking for SIGINT or SIGTERM before each. A step that blows up
//! ([`Error::Simulation`]) ends it as [`Ended::BlewUp`]; a signal as [`Ended::Interrupted`];
//! any other error is returned. `run` times and records in `advance` and checks, snapshots and
//! writes VTK in `visit`; `check CONFIG` compares the finders in `visit`.

use crate::error::{Error, SimulationError};

/// How a stepping loop ended.
#[derive(Debug)]
pub enum Ended {
    /// Every step was advanced and visited.
    Finished,
    /// SIGINT or SIGTERM came before `step` was advanced or visited.
    Interrupted {
        /// The signal.
        signal: i32,
        /// The step it came before.
        step: usize,
    },
    /// Advancing to `step` blew up; the steps before it were visited.
    BlewUp {
        /// The step that blew up.
        step: usize,
        /// What the simulation found.
        error: SimulationError,
    },
}

impl Ended {
    /// Whether every step ran.
    pub fn is_finished(&self) -> bool {
        matches!(self, Ended::Finished)
    }

    /// The error `run` records for a case that did not finish: `Interrupted` or `Simulation`.
    pub fn into_result(self) -> Result<(), Error> {
        match self {
            Ended::Finished => Ok(()),
            Ended::Interrupted { signal, .. } => Err(Error::Interrupted(signal)),
            Ended::BlewUp { error, .. } => Err(Error::Simulation(error)),
        }
    }
}

/// Visits step 0, then for each step from 1 to `total_steps` advances `simulation` to it and
/// visits it; a signal before a step, or a blow-up while advancing, ends the loop (see
/// [`Ended`]). Both calls get the simulation (a solver, with whatever the caller keeps).
pub fn step_through<S: ?Sized>(
    total_steps: usize,
    simulation: &mut S,
    mut advance: impl FnMut(&mut S, usize) -> Result<(), Error>,
    mut visit: impl FnMut(&mut S, usize) -> Result<(), Error>,
) -> Result<Ended, Error> {
    for step in 0..=total_steps {
        if let Some(signal) = crate::interrupt::requested() {
            return Ok(Ended::Interrupted { signal, step });
        }
        if step > 0 {
            match advance(simulation, step) {
                Ok(()) => {}
                Err(Error::Simulation(error)) => return Ok(Ended::BlewUp { step, error }),
                Err(other) => return Err(other),
            }
        }
        visit(simulation, step)?;
    }
    Ok(Ended::Finished)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_visited_in_order_and_a_blow_up_ends_the_loop() {
        let mut visited = Vec::new();
        let mut advanced = Vec::new();
        let ended = step_through(
            3,
            &mut (),
            |_, step| {
                advanced.push(step);
                Ok(())
            },
            |_, step| {
                visited.push(step);
                Ok(())
            },
        )
        .unwrap();
        assert!(matches!(ended, Ended::Finished));
        assert_eq!((advanced, visited), (vec![1, 2, 3], vec![0, 1, 2, 3]));
        let mut visited = Vec::new();
        let ended = step_through(
            5,
            &mut (),
            |_, step| {
                if step == 2 {
                    Err(Error::Simulation(SimulationError {
                        step,
                        reason: "planted".into(),
                    }))
                } else {
                    Ok(())
                }
            },
            |_, step| {
                visited.push(step);
                Ok(())
            },
        )
        .unwrap();
        assert!(matches!(ended, Ended::BlewUp { step: 2, .. }), "{ended:?}");
        assert_eq!(visited, [0, 1]);
        let failed = step_through(
            2,
            &mut (),
            |_, _| Err(Error::Failed("other".into())),
            |_, _| Ok(()),
        );
        assert!(matches!(failed, Err(Error::Failed(_))));
    }
}
