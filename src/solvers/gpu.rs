//! The GPU solvers: the whole SPH step on the GPU ([`crate::gpu::GpuSimulation`]), through the
//! paper's quadtree with one re-ordering schedule or through the uniform grid, reading back
//! only what a record step or a check asks for.

use std::time::Instant;

use super::{Phases, Solver, SolverSetup, StepOutcome, mean_density_error};
use crate::error::Error;
use crate::gpu::image::InitialOrder;
use crate::gpu::reorder::ReorderSchedule;
use crate::gpu::reorder::ReorderStrategy;
use crate::gpu::sph::{SimulationPlan, Structure};
use crate::gpu::{GpuContext, GpuSimulation};
use crate::neighbours::NeighbourLists;
use crate::sph::ParticleState;

/// A GPU simulation: a quadtree with one re-ordering schedule, or the grid.
pub struct GpuSolver {
    simulation: GpuSimulation,
}

impl GpuSolver {
    /// The solver `name` simulating `setup` on the shared GPU context, re-ordering by
    /// `strategy` every `every` seconds of simulated time (0: every step).
    pub fn quadtree(
        name: &'static str,
        setup: &SolverSetup,
        every: f32,
        strategy: ReorderStrategy,
    ) -> Result<Box<dyn Solver>, Error> {
        let context = GpuContext::shared().map_err(Error::Unavailable)?;
        let plan = SimulationPlan {
            finder: name,
            schedule: ReorderSchedule { strategy, every },
            initial: InitialOrder::Bisection,
            structure: Structure::Quadtree,
            obstacles: setup.obstacles,
        };
        let simulation = GpuSimulation::with_plan(context, setup.state, setup.parameters, plan)?;
        Ok(Box::new(Self { simulation }))
    }

    /// `gpu-grid` simulating `setup` on the shared GPU context: sorted by cell every step.
    pub fn grid(
        name: &'static str,
        setup: &SolverSetup,
        divisions: u32,
    ) -> Result<Box<dyn Solver>, Error> {
        let context = GpuContext::shared().map_err(Error::Unavailable)?;
        let plan = SimulationPlan {
            finder: name,
            schedule: ReorderSchedule::NONE,
            initial: InitialOrder::InputOrder,
            structure: Structure::Grid { divisions },
            obstacles: setup.obstacles,
        };
        let simulation = GpuSimulation::with_plan(context, setup.state, setup.parameters, plan)?;
        Ok(Box::new(Self { simulation }))
    }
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
