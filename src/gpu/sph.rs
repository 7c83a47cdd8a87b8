//! The GPU SPH step (Section 4), the Rust side of `shaders/sph.wgsl`: every particle stays on
//! the GPU, and each step records the tree build, a density traversal, a force traversal and
//! the integration in one submission, with no read-back. State, fields, neighbour lists and
//! visit counts are read only when a check or a record asks for them; a blow-up found on the
//! GPU is reported then, with the first step at which it happened.

use std::sync::Arc;

use crate::error::{Error, SimulationError};
use crate::gpu::context::{GpuContext, PassTimer, dispatch_size, storage_entry, uniform_entry};
use crate::gpu::image::InitialOrder;
use crate::gpu::mesh::GpuObstacle;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::search::{
    NeighbourStructure, QuadtreePlan, REORDER_SPAN, SlotParticles, StructurePlan,
};
use crate::gpu::shader::Shader;
use crate::mesh::Obstacle;
use crate::neighbours::NeighbourLists;
use crate::sph::{BedWetting, ParticleState, SphParameters};
use crate::tree::Visits;

/// `shaders/sph.wgsl`.
pub const SHADER: Shader = Shader {
    file: "sph.wgsl",
    body: include_str!("../../shaders/sph.wgsl"),
    libraries: &[],
};

/// Mirrors `IntegrateParameters` in `shaders/sph.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct IntegrateParameters {
    /// Active particles.
    pub particle_count: u32,
    /// The step being integrated (counted from 1), for failure reports and the bed's wetting.
    pub step: u32,
    /// Bins of the floor's wetting record along `x` (0: no bed friction).
    pub bed_bins_x: u32,
    /// Bins of the floor's wetting record along `z`.
    pub bed_bins_z: u32,
    /// `dt`.
    pub time_step: f32,
    /// Lattice spacing `q`.
    pub lattice_spacing: f32,
    /// Fraction of normal velocity kept at a wall.
    pub wall_restitution: f32,
    /// `1 / q`, exact: the snap multiplies by it (WGSL division need not be exact).
    pub inverse_lattice_spacing: f32,
    /// Tank low corner, `w` unused.
    pub tank_min: [f32; 4],
    /// Tank high corner, `w` unused.
    pub tank_max: [f32; 4],
    /// `ν` of the floor's boundary layer (m²/s).
    pub bed_friction_viscosity: f32,
    /// The first layer's thickness and the bins' width `s` (m).
    pub bed_layer: f32,
    /// `1 / s`.
    pub bed_inverse_layer: f32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: f32,
}

/// Binding indices of `shaders/sph.wgsl`.
pub mod binding {
    /// `parameters`, uniform.
    pub const PARAMETERS: u32 = 0;
    /// `positions` by slot where the step ends, written.
    pub const POSITIONS: u32 = 1;
    /// `velocities` by slot where the step ends, written.
    pub const VELOCITIES: u32 = 2;
    /// `acceleration` by slot, read only.
    pub const ACCELERATION: u32 = 3;
    /// `failure`: first failing step, its failure kinds, and the id of a particle that
    /// failed in that step.
    pub const FAILURE: u32 = 4;
    /// `bed_first_wet_step`: the floor's wetting record, by bin.
    pub const BED_FIRST_WET_STEP: u32 = 5;
    /// `ids`: the particle id in each slot where the step ends, written.
    pub const IDS: u32 = 6;
    /// `start_positions`: positions by slot where the step starts (the structure's
    /// searched copy, or the same buffer as [`POSITIONS`]).
    pub const START_POSITIONS: u32 = 7;
    /// `start_velocities`: velocities by slot where the step starts.
    pub const START_VELOCITIES: u32 = 8;
    /// `start_ids`: the id in each slot where the step starts.
    pub const START_IDS: u32 = 9;
}

/// How a GPU simulation is set up beyond its state and parameters.
#[derive(Debug, Clone, Copy)]
pub struct SimulationPlan<'a> {
    /// The solver's registry name, named in every error.
    pub finder: &'static str,
    /// Where particles start in the structure's slots.
    pub initial: InitialOrder,
    /// What searches neighbours (with its own settings, such as a re-ordering schedule).
    pub structure: &'a dyn StructurePlan,
    /// Obstacles the particles collide with every step.
    pub obstacles: &'a [Obstacle],
}

impl Default for SimulationPlan<'_> {
    /// `gpu-quadtree`: bisection placement, no re-ordering, no obstacles.
    fn default() -> Self {
        Self {
            finder: "gpu-quadtree",
            initial: InitialOrder::Bisection,
            structure: &QuadtreePlan::NEVER_REORDERED,
            obstacles: &[],
        }
    }
}

/// What one GPU step measured.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GpuStepTimes {
    /// Wall time of the re-ordering this step (host side included), seconds.
    pub reorder: Option<f64>,
    /// Steps between reading positions and applying a permutation applied this step.
    pub reorder_lag: Option<usize>,
    /// The GPU pass times of the timed steps whose timestamps arrived by the end of this
    /// step's submission (read back through a ring, so usually earlier steps), each with its
    /// step.
    pub passes: Vec<StepPassTimes>,
}

/// One step's GPU pass times, from timestamp queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepPassTimes {
    /// The step they were measured at.
    pub step: usize,
    /// Milliseconds of build, density, forces and integrate.
    pub passes_ms: [f64; 4],
    /// Milliseconds of the obstacle collisions, with obstacles.
    pub collide_ms: Option<f64>,
    /// Milliseconds from the GPU starting the step's re-ordering to finishing it (every
    /// submission it made, with any time the GPU waited between them for the host: PCA's
    /// bisection on the CPU), on steps that re-ordered.
    pub reorder_ms: Option<f64>,
}

/// What a record step reads of the last step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Node visits (quadtree) or candidates tested (grid) per query.
    pub visits: Visits,
    /// Mesh-tree nodes visited per particle by the collision queries, with obstacles.
    pub collision_visits: Option<Visits>,
    /// Densities by slot.
    pub density: Vec<f32>,
    /// Neighbour pairs the density pass found.
    pub pairs: u64,
}

/// A simulation that lives on the GPU.
pub struct GpuSimulation {
    search: Box<dyn NeighbourStructure>,
    parameters: SphParameters,
    lattice: crate::lattice::Lattice,
    integrate: wgpu::ComputePipeline,
    integrate_group: wgpu::BindGroup,
    integrate_parameters: IntegrateParameters,
    integrate_buffer: wgpu::Buffer,
    failure: wgpu::Buffer,
    timer: Option<PassTimer>,
    /// Timed steps that re-ordered, until their timestamps arrive.
    reordered_steps: std::collections::BTreeSet<usize>,
    steps_done: usize,
    obstacles: Vec<GpuObstacle>,
    previous: wgpu::Buffer,
    collision_visits: wgpu::Buffer,
    /// The id of each slot when the last density and force passes ran, which the fields by
    /// slot belong to (a later list request may sort the grid again).
    field_ids: wgpu::Buffer,
}

/// Each obstacle's GPU state, colliding the particles of `search` (the first obstacle
/// writes the step's collision record, the others add to it).
fn gpu_obstacles(
    context: &Arc<GpuContext>,
    obstacles: &[Obstacle],
    (particles, parameters, spacing): (u32, &SphParameters, f32),
    search: &dyn NeighbourStructure,
    [previous, visits, hits]: [&wgpu::Buffer; 3],
) -> Vec<GpuObstacle> {
    obstacles
        .iter()
        .enumerate()
        .map(|(k, obstacle)| {
            GpuObstacle::new(
                context,
                obstacle,
                particles,
                parameters,
                spacing,
                previous,
                &search.buffers().positions,
                &search.buffers().velocities,
                visits,
                hits,
                k > 0,
            )
        })
        .collect()
}

/// The search structure of a simulation, opened by `structure` with its particles uploaded in
/// the initial order's slots.
fn open_search(
    context: &Arc<GpuContext>,
    finder: &'static str,
    (state, parameters): (&ParticleState, &SphParameters),
    initial: InitialOrder,
    structure: &dyn StructurePlan,
) -> Result<Box<dyn NeighbourStructure>, Error> {
    let id_of_slot = initial.place(&state.positions);
    let by_slot = |values: &[[f32; 3]]| -> Vec<[f32; 3]> {
        id_of_slot.iter().map(|&id| values[id as usize]).collect()
    };
    let particles = SlotParticles {
        positions: by_slot(&state.positions),
        velocities: by_slot(&state.velocities),
        lattice_spacing: state.lattice.spacing,
        id_of_slot,
    };
    structure.open(context, finder, &particles, parameters)
}

/// The bindings of the integration pass.
fn integrate_bind_group_layout(context: &GpuContext) -> wgpu::BindGroupLayout {
    context.bind_group_layout(
        "sph integrate",
        &[
            uniform_entry(binding::PARAMETERS),
            storage_entry(binding::POSITIONS, false),
            storage_entry(binding::VELOCITIES, false),
            storage_entry(binding::ACCELERATION, true),
            storage_entry(binding::FAILURE, false),
            storage_entry(binding::BED_FIRST_WET_STEP, false),
            storage_entry(binding::IDS, false),
            storage_entry(binding::START_POSITIONS, false),
            storage_entry(binding::START_VELOCITIES, false),
            storage_entry(binding::START_IDS, false),
        ],
    )
}

impl IntegrateParameters {
    /// The integration's uniform before the first step, its bed record `wetting` dry.
    fn first(n: usize, parameters: &SphParameters, spacing: f32, wetting: &BedWetting) -> Self {
        let (low, high) = (parameters.tank_min, parameters.tank_max);
        IntegrateParameters {
            particle_count: n as u32,
            step: 0,
            bed_bins_x: wetting.bins[0],
            bed_bins_z: wetting.bins[1],
            time_step: parameters.time_step,
            lattice_spacing: spacing,
            wall_restitution: parameters.wall_restitution,
            inverse_lattice_spacing: 1.0 / spacing,
            tank_min: [low[0], low[1], low[2], 0.0],
            tank_max: [high[0], high[1], high[2], 0.0],
            bed_friction_viscosity: parameters.bed_friction_viscosity,
            bed_layer: wetting.layer,
            bed_inverse_layer: wetting.inverse_layer,
            _padding0: 0.0,
        }
    }
}

impl GpuSimulation {
    /// Uploads `state` onto `context` as `gpu-quadtree`: placed by recursive bisection,
    /// never re-ordered, no obstacles.
    pub fn on(
        context: Arc<GpuContext>,
        state: &ParticleState,
        parameters: &SphParameters,
    ) -> Result<Self, Error> {
        Self::with_plan(context, state, parameters, SimulationPlan::default())
    }

    /// Uploads `state` onto `context` as `plan` says.
    pub fn with_plan(
        context: Arc<GpuContext>,
        state: &ParticleState,
        parameters: &SphParameters,
        plan: SimulationPlan,
    ) -> Result<Self, Error> {
        let SimulationPlan {
            finder,
            initial,
            structure,
            obstacles,
        } = plan;
        let n = state.len();
        let spacing = state.lattice.spacing;
        let search = open_search(&context, finder, (state, parameters), initial, structure)?;
        let slots = search.buffers().slots as usize;
        let bind_group_layout = integrate_bind_group_layout(&context);
        let module = context.shader(&SHADER);
        let integrate = context.compute_pipeline(
            "sph integrate",
            &module,
            "integrate",
            &bind_group_layout,
            &[],
        );
        // The same record as the CPU step's, dry at the first step.
        let wetting = BedWetting::new(parameters);
        let integrate_parameters = IntegrateParameters::first(n, parameters, spacing, &wetting);
        let bed_first_wet_step =
            context.storage_buffer("bed first wet step", &wetting.first_wet_step);
        let integrate_buffer =
            context.uniform_buffer("integrate parameters", &integrate_parameters);
        let failure = context.storage_buffer("failure", &[u32::MAX, 0, u32::MAX]);
        let [start_positions, start_velocities, start_ids] = search.searched();
        let integrate_group = context.bind_buffers(
            "sph integrate",
            &bind_group_layout,
            &[
                (binding::PARAMETERS, &integrate_buffer),
                (binding::POSITIONS, &search.buffers().positions),
                (binding::VELOCITIES, &search.buffers().velocities),
                (binding::ACCELERATION, &search.buffers().acceleration),
                (binding::FAILURE, &failure),
                (binding::BED_FIRST_WET_STEP, &bed_first_wet_step),
                (binding::IDS, &search.buffers().ids),
                (binding::START_POSITIONS, start_positions),
                (binding::START_VELOCITIES, start_velocities),
                (binding::START_IDS, start_ids),
            ],
        );
        let previous = context.zeroed_buffer::<[f32; 4]>("previous positions", slots);
        let collision_visits = context.zeroed_buffer::<u32>("collision visits", slots);
        let collision_hits = context.zeroed_buffer::<[f32; 4]>("collision hits", slots);
        let obstacles = gpu_obstacles(
            &context,
            obstacles,
            (n as u32, parameters, spacing),
            search.as_ref(),
            [&previous, &collision_visits, &collision_hits],
        );
        Ok(Self {
            obstacles,
            previous,
            collision_visits,
            timer: PassTimer::new(&context, REORDER_SPAN + 1),
            reordered_steps: Default::default(),
            field_ids: context.zeroed_buffer::<u32>("field ids", slots),
            search,
            parameters: *parameters,
            lattice: state.lattice,
            integrate,
            integrate_group,
            integrate_parameters,
            integrate_buffer,
            failure,
            steps_done: 0,
        })
    }

    /// Simulated time so far (s).
    pub fn time(&self) -> f64 {
        self.steps_done as f64 * self.parameters.time_step as f64
    }

    /// Encodes every obstacle's collision passes for step `step`, bracketed by two empty
    /// passes that carry the collide span's timestamps.
    fn encode_collisions(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        context: &GpuContext,
        timer: Option<&PassTimer>,
        step: usize,
    ) {
        if self.obstacles.is_empty() {
            return;
        }
        let dt = self.parameters.time_step as f64;
        let (t0, t1) = ((step - 1) as f64 * dt, step as f64 * dt);
        // The collide span brackets every obstacle's passes with two empty passes.
        if let Some(timer) = timer {
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("collide start"),
                timestamp_writes: Some(timer.writes(4, true, false)),
            });
        }
        for obstacle in &self.obstacles {
            obstacle.prepare(context, t0, t1);
            obstacle.encode(encoder);
        }
        if let Some(timer) = timer {
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("collide end"),
                timestamp_writes: Some(timer.writes(4, false, true)),
            });
        }
    }

    /// Re-orders when the schedule says so (and applies asynchronous results that are due),
    /// then records and submits one whole step: build, density, forces, integrate. Never
    /// waits for the GPU, except when more timed steps are in flight than the timestamp ring
    /// holds: steps are pipelined, and a read or [`Self::wait`] waits for them. With `timed`,
    /// records the pass timestamps where the adapter has them; those that have arrived come
    /// back with their steps.
    pub fn step(&mut self, timed: bool) -> Result<GpuStepTimes, Error> {
        let mut times = GpuStepTimes::default();
        let step = self.steps_done + 1;
        let timer = if timed { self.timer.as_ref() } else { None };
        let reordered = self.search.reorder_before(step, self.time(), timer)?;
        if reordered.timed {
            self.reordered_steps.insert(step);
        }
        times.reorder = reordered.seconds;
        times.reorder_lag = reordered.lag;
        self.steps_done = step;
        self.integrate_parameters.step = step as u32;
        let context = self.search.context().clone();
        context.queue.write_buffer(
            &self.integrate_buffer,
            0,
            bytemuck::bytes_of(&self.integrate_parameters),
        );
        let timing = timer.is_some();
        let mut encoder = context.device.create_command_encoder(&Default::default());
        self.search.encode_sums(&mut encoder, timer);
        // The integrate span opens before the copies the step makes after the forces (the
        // field ids; the positions the collisions start from), so that no GPU work of the
        // step falls between spans.
        if let Some(timer) = timer {
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("integrate begin"),
                timestamp_writes: Some(timer.writes(3, true, false)),
            });
        }
        let [searched_positions, _, searched_ids] = self.search.searched();
        encoder.copy_buffer_to_buffer(
            searched_ids,
            0,
            &self.field_ids,
            0,
            self.search.particles() as u64 * size_of::<u32>() as u64,
        );
        if !self.obstacles.is_empty() {
            encoder.copy_buffer_to_buffer(
                searched_positions,
                0,
                &self.previous,
                0,
                self.previous.size(),
            );
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sph integrate"),
                timestamp_writes: timer.map(|t| t.writes(3, false, true)),
            });
            pass.set_pipeline(&self.integrate);
            pass.set_bind_group(0, &self.integrate_group, &[]);
            let (x, y) = dispatch_size(self.search.particles());
            pass.dispatch_workgroups(x, y, 1);
        }
        self.encode_collisions(&mut encoder, &context, timer, step);
        let finder = self.search.finder();
        if timing && let Some(timer) = self.timer.as_mut() {
            timer.resolve(&context, finder, &mut encoder, step)?;
        }
        // Pipelined: the host goes on to the next step while the GPU runs this one; a read
        // (a record, a check, the state) or `wait` waits for it.
        context.submit(finder, encoder, false)?;
        if let Some(timer) = self.timer.as_mut().filter(|_| timing) {
            timer.submitted(step);
        }
        times.passes = self.arrived_pass_times();
        Ok(times)
    }

    /// The GPU pass times of every timed step whose timestamps have arrived since the last
    /// call (this step's, or earlier ones still in flight when they were asked for), each
    /// with its step. Never waits.
    pub fn arrived_pass_times(&mut self) -> Vec<StepPassTimes> {
        let with_obstacles = !self.obstacles.is_empty();
        let Some(timer) = self.timer.as_mut() else {
            return Vec::new();
        };
        let _ = self.search.context().device.poll(wgpu::PollType::Poll);
        let reordered = &mut self.reordered_steps;
        timer
            .harvest()
            .into_iter()
            .map(|(step, spans)| StepPassTimes {
                step,
                passes_ms: [spans[0], spans[1], spans[2], spans[3]],
                collide_ms: with_obstacles.then(|| spans[4]),
                reorder_ms: reordered
                    .remove(&step)
                    .then(|| spans[REORDER_SPAN as usize]),
            })
            .collect()
    }

    /// Waits for every submitted step to finish.
    pub fn wait(&self) -> Result<(), Error> {
        let context = self.search.context();
        let encoder = context.device.create_command_encoder(&Default::default());
        context.submit_and_wait(self.search.finder(), encoder)
    }

    /// Fails with the first step at which the GPU found a non-finite value or a lost particle.
    /// The GPU records the id, not the slot, of a particle that failed in the first failing
    /// step, so a re-ordering since then cannot make the report name another particle.
    fn check_failure(&self) -> Result<(), Error> {
        let failure: Vec<u32> =
            self.search
                .context()
                .read_buffer(self.search.finder(), &self.failure, 3)?;
        if failure[0] == u32::MAX {
            return Ok(());
        }
        let id = failure[2];
        let what = if failure[1] & 1 != 0 {
            "has a non-finite position or velocity"
        } else {
            "left the tank"
        };
        Err(SimulationError {
            step: failure[0] as usize,
            reason: format!("particle {id} {what} (found on the GPU)"),
        }
        .into())
    }

    fn by_id<T: Copy + Default>(id_of_slot: &[u32], by_slot: &[T]) -> Vec<T> {
        let mut values = vec![T::default(); by_slot.len()];
        for (slot, &id) in id_of_slot.iter().enumerate() {
            values[id as usize] = by_slot[slot];
        }
        values
    }

    /// The id in each slot now.
    pub fn id_of_slot(&self) -> Result<Vec<u32>, Error> {
        self.search.read_ids()
    }

    /// The current state by id (waits for the GPU); fails if the GPU found a blow-up.
    pub fn read_state(&self) -> Result<ParticleState, Error> {
        self.check_failure()?;
        let id_of_slot = self.id_of_slot()?;
        Ok(ParticleState {
            positions: Self::by_id(
                &id_of_slot,
                &self.search.read_vectors(&self.search.buffers().positions)?,
            ),
            velocities: Self::by_id(
                &id_of_slot,
                &self
                    .search
                    .read_vectors(&self.search.buffers().velocities)?,
            ),
            lattice: self.lattice,
        })
    }

    /// Densities and accelerations (gravity included) of the last step, by id.
    pub fn read_fields(&self) -> Result<(Vec<f32>, Vec<[f32; 3]>), Error> {
        let context = self.search.context();
        let n = self.search.particles() as usize;
        let finder = self.search.finder();
        let id_of_slot: Vec<u32> = context.read_buffer(finder, &self.field_ids, n)?;
        let density: Vec<f32> = context.read_buffer(finder, &self.search.buffers().density, n)?;
        let acceleration = self
            .search
            .read_vectors(&self.search.buffers().acceleration)?;
        Ok((
            Self::by_id(&id_of_slot, &density),
            Self::by_id(&id_of_slot, &acceleration),
        ))
    }

    /// What a record step keeps, read back in one copy: visits per query, collision visits
    /// (with obstacles), densities by slot and the pairs the density pass found.
    pub fn read_record(&self) -> Result<StepRecord, Error> {
        let n = self.search.particles() as u64;
        let words = n * size_of::<u32>() as u64;
        let mut requests = vec![
            (&self.search.buffers().visits, words),
            (&self.search.buffers().density, words),
            (&self.search.buffers().neighbour_counts, words),
        ];
        if !self.obstacles.is_empty() {
            requests.push((&self.collision_visits, words));
        }
        let read = self
            .search
            .context()
            .read_buffers(self.search.finder(), &requests)?;
        let words = |bytes: &[u8]| bytemuck::pod_collect_to_vec::<u8, u32>(bytes);
        Ok(StepRecord {
            visits: Visits::from_counts(&words(&read[0])),
            density: bytemuck::pod_collect_to_vec(&read[1]),
            pairs: words(&read[2]).iter().map(|&c| c as u64).sum(),
            collision_visits: read.get(3).map(|bytes| Visits::from_counts(&words(bytes))),
        })
    }

    /// Neighbour lists by id of the current positions, from the GPU tree (check mode).
    pub fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error> {
        self.search.neighbour_lists()
    }

    /// Mesh-tree nodes visited per particle by the last step's collision queries (all
    /// obstacles together), or `None` without obstacles.
    pub fn collision_statistics(&self) -> Result<Option<Visits>, Error> {
        if self.obstacles.is_empty() {
            return Ok(None);
        }
        let visits: Vec<u32> = self.search.context().read_buffer(
            self.search.finder(),
            &self.collision_visits,
            self.search.particles() as usize,
        )?;
        Ok(Some(Visits::from_counts(&visits)))
    }

    /// The quadtree, for structural checks (`None` for the grid).
    pub fn tree(&self) -> Option<&Quadtree> {
        self.search.quadtree()
    }

    /// The SPH parameters.
    pub fn parameters(&self) -> &SphParameters {
        &self.parameters
    }
}
