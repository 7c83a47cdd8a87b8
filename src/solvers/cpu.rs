//! The CPU solver: any CPU finder, the CPU SPH step of [`crate::sph`], and the collision pass
//! against obstacles. [`advance`] is the one CPU step after the search, obstacles included;
//! `neighbench run` times it through [`CpuSolver`] and `neighbench check` simulates with it.

use std::time::Instant;

use super::{Phases, Solver, SolverSetup, StepOutcome, mean_density_error};
use crate::error::{Error, SimulationError};
use crate::mesh::{CollisionStatistics, Obstacle, collide_all_cpu};
use crate::neighbours::{NeighbourFinder, NeighbourLists, SearchInput};
use crate::sph::{self, BedWetting, ParticleState, SphParameters, StepFields};
use crate::tree::Visits;

/// What one CPU step computed after the search, and how long each part took.
#[derive(Debug, Clone)]
pub struct Advanced {
    /// Densities, pressures and accelerations before integrating.
    pub fields: StepFields,
    /// The collision pass, with obstacles.
    pub collisions: Option<CollisionStatistics>,
    /// Milliseconds of the density and force sums.
    pub sph_ms: f64,
    /// Milliseconds of the integration.
    pub integrate_ms: f64,
    /// Milliseconds of the collision pass, with obstacles.
    pub collide_ms: Option<f64>,
}

/// One CPU step from lists of the current positions: SPH sums, integration, then collisions
/// with `obstacles` (step `step` runs from time `(step − 1) dt` to `step dt`).
pub fn advance(
    state: &mut ParticleState,
    lists: &NeighbourLists,
    parameters: &SphParameters,
    wetting: &mut BedWetting,
    obstacles: &[Obstacle],
    step: usize,
) -> Result<Advanced, SimulationError> {
    let start = Instant::now();
    let fields = sph::fields(state, lists, parameters);
    let summed = Instant::now();
    let previous = if obstacles.is_empty() {
        Vec::new()
    } else {
        state.positions.clone()
    };
    sph::integrate(state, &fields.acceleration, parameters, wetting, step)?;
    let integrated = Instant::now();
    let dt = parameters.time_step as f64;
    let collisions = (!obstacles.is_empty()).then(|| {
        collide_all_cpu(
            obstacles,
            &previous,
            state,
            parameters,
            (step - 1) as f64 * dt,
            step as f64 * dt,
        )
    });
    let done = Instant::now();
    Ok(Advanced {
        fields,
        collisions,
        sph_ms: milliseconds(start, summed),
        integrate_ms: milliseconds(summed, integrated),
        collide_ms: collisions.map(|_| milliseconds(integrated, done)),
    })
}

fn milliseconds(from: Instant, to: Instant) -> f64 {
    (to - from).as_secs_f64() * 1e3
}

/// A CPU finder with the CPU SPH step.
pub struct CpuSolver {
    finder: Box<dyn NeighbourFinder>,
    state: ParticleState,
    parameters: SphParameters,
    obstacles: Vec<Obstacle>,
    wetting: BedWetting,
    steps: usize,
    density: Vec<f32>,
    /// The lists of the last step, whose storage the next search reuses.
    lists: NeighbourLists,
}

impl CpuSolver {
    /// `finder` simulating `setup`.
    pub fn new(finder: Box<dyn NeighbourFinder>, setup: &SolverSetup) -> Self {
        Self {
            finder,
            state: setup.state.clone(),
            parameters: *setup.parameters,
            obstacles: setup.obstacles.to_vec(),
            wetting: BedWetting::new(setup.parameters),
            steps: 0,
            density: Vec::new(),
            lists: NeighbourLists::default(),
        }
    }

    /// Searches the current positions into `lists`, reusing their storage.
    fn search_into(&mut self, lists: &mut NeighbourLists) -> Result<(), Error> {
        let input = SearchInput::new(
            &self.state.positions,
            self.state.lattice,
            self.parameters.support_radius,
        );
        self.finder.find_into(&input, lists)
    }
}

impl Solver for CpuSolver {
    fn step(&mut self, record: bool) -> Result<StepOutcome, Error> {
        let start = Instant::now();
        let mut lists = std::mem::take(&mut self.lists);
        self.search_into(&mut lists)?;
        let search_ms = milliseconds(start, Instant::now());
        self.steps += 1;
        let advanced = advance(
            &mut self.state,
            &lists,
            &self.parameters,
            &mut self.wetting,
            &self.obstacles,
            self.steps,
        )?;
        let total = milliseconds(start, Instant::now());
        let pairs = lists.pairs();
        self.lists = lists;
        let density = advanced.fields.density;
        let density_error =
            record.then(|| mean_density_error(&density, self.parameters.rest_density));
        self.density = density;
        Ok(StepOutcome {
            phases: Phases {
                search: Some(search_ms),
                sph: Some(advanced.sph_ms),
                integrate: Some(advanced.integrate_ms),
                collide: advanced.collide_ms,
                total,
                ..Phases::default()
            },
            visits: None,
            pairs: Some(pairs),
            density_error,
            reorder_lag: None,
            collision_visits: advanced.collisions.map(|c| Visits {
                max: c.max_visits,
                mean: c.mean_visits,
            }),
            arrived: Default::default(),
        })
    }

    fn state(&mut self) -> Result<ParticleState, Error> {
        Ok(self.state.clone())
    }

    fn own_lists(&mut self) -> Result<NeighbourLists, Error> {
        let mut lists = NeighbourLists::default();
        self.search_into(&mut lists)?;
        Ok(lists)
    }

    fn densities(&mut self) -> Result<Vec<f32>, Error> {
        Ok(self.density.clone())
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        self.finder.counters()
    }
}
