//! The GPU solvers: the whole SPH step on the GPU ([`crate::gpu::GpuSimulation`]), through the
//! paper's quadtree with one re-ordering schedule or through the uniform grid, reading back
//! only what a record step or a check asks for. Steps are pipelined: each is submitted and the
//! host goes on to the next without waiting, except on record steps, when the harness reads
//! the state, and every [`BATCH_STEPS`] steps. The steps between two waits are a batch, and
//! each step's time is the batch's wall time over its steps ([`StepBatch`]); the GPU's pass
//! timestamps come back later, each with its step ([`Arrived`]).

use std::time::Instant;

use super::{Arrived, Phases, Solver, SolverSetup, StepBatch, StepOutcome, mean_density_error};
use crate::error::Error;
use crate::gpu::image::InitialOrder;
use crate::gpu::reorder::ReorderSchedule;
use crate::gpu::reorder::ReorderStrategy;
use crate::gpu::search::{GridPlan, QuadtreePlan, StructurePlan};
use crate::gpu::sph::{SimulationPlan, StepPassTimes};
use crate::gpu::{GpuContext, GpuSimulation};
use crate::neighbours::NeighbourLists;
use crate::sph::ParticleState;

/// The most steps a GPU solver submits before it waits for them: a batch is never longer,
/// so that a long stretch between record steps still reports its time as it goes.
pub const BATCH_STEPS: usize = 16;

/// A GPU simulation: a quadtree with one re-ordering schedule, or the grid.
pub struct GpuSolver {
    simulation: GpuSimulation,
    /// The batch in flight: when its first step started, and its steps so far.
    batch: Option<(Instant, usize)>,
}

impl GpuSolver {
    /// The solver `name` simulating `setup` on the shared GPU context through the structure
    /// `structure` opens, its particles starting in `initial` order: what every GPU solver
    /// is, and all a new GPU structure's registry entry calls.
    pub fn with_structure(
        name: &'static str,
        setup: &SolverSetup,
        initial: InitialOrder,
        structure: &dyn StructurePlan,
    ) -> Result<Box<dyn Solver>, Error> {
        let context = GpuContext::shared().map_err(Error::Unavailable)?;
        let plan = SimulationPlan {
            finder: name,
            initial,
            structure,
            obstacles: setup.obstacles,
        };
        let simulation = GpuSimulation::with_plan(context, setup.state, setup.parameters, plan)?;
        Ok(Box::new(Self {
            simulation,
            batch: None,
        }))
    }

    /// The quadtree solver `name`, placed by bisection and re-ordered by `strategy` every
    /// `every` seconds of simulated time (0: every step).
    pub fn quadtree(
        name: &'static str,
        setup: &SolverSetup,
        every: f32,
        strategy: ReorderStrategy,
    ) -> Result<Box<dyn Solver>, Error> {
        let schedule = ReorderSchedule { strategy, every };
        let structure = QuadtreePlan { schedule };
        Self::with_structure(name, setup, InitialOrder::Bisection, &structure)
    }

    /// `gpu-grid`, sorted by cell every step, with cells of `h / divisions` where the tank's
    /// box of them stays unfolded.
    pub fn grid(
        name: &'static str,
        setup: &SolverSetup,
        divisions: u32,
    ) -> Result<Box<dyn Solver>, Error> {
        Self::with_structure(
            name,
            setup,
            InitialOrder::InputOrder,
            &GridPlan { divisions },
        )
    }
}

/// Device phases of arrived pass times, by step.
fn pass_phases(passes: Vec<StepPassTimes>) -> Vec<(usize, Phases)> {
    passes
        .into_iter()
        .map(|times| {
            let p = times.passes_ms;
            let phases = Phases {
                build: Some(p[0]),
                sph: Some(p[1] + p[2]),
                integrate: Some(p[3]),
                collide: times.collide_ms,
                reorder_device: times.reorder_ms,
                ..Phases::default()
            };
            (times.step, phases)
        })
        .collect()
}

impl Solver for GpuSolver {
    fn step(&mut self, record: bool) -> Result<StepOutcome, Error> {
        let start = Instant::now();
        let (_, steps) = self.batch.get_or_insert((start, 0));
        *steps += 1;
        let full = *steps >= BATCH_STEPS;
        let times = self.simulation.step(true)?;
        let mut outcome = StepOutcome {
            phases: Phases {
                reorder: times.reorder.map(|s| s * 1e3),
                // The host's part until the batch ends and gives the step its share.
                total: start.elapsed().as_secs_f64() * 1e3,
                ..Phases::default()
            },
            reorder_lag: times.reorder_lag,
            arrived: Arrived {
                batch: None,
                pass_phases: pass_phases(times.passes),
            },
            ..StepOutcome::default()
        };
        if record || full {
            let finished = self.finish_steps()?;
            outcome.arrived.batch = finished.batch;
            outcome.arrived.pass_phases.extend(finished.pass_phases);
        }
        if record {
            let record = self.simulation.read_record()?;
            outcome.visits = Some(record.visits);
            outcome.collision_visits = record.collision_visits;
            outcome.pairs = Some(record.pairs);
            outcome.density_error = Some(mean_density_error(
                &record.density,
                self.simulation.parameters().rest_density,
            ));
        }
        Ok(outcome)
    }

    fn finish_steps(&mut self) -> Result<Arrived, Error> {
        let Some((start, steps)) = self.batch.take() else {
            return Ok(Arrived::default());
        };
        self.simulation.wait()?;
        let wall_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(Arrived {
            batch: Some(StepBatch { steps, wall_ms }),
            pass_phases: pass_phases(self.simulation.arrived_pass_times()),
        })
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
