//! What the GPU SPH step searches neighbours with: the paper's quadtree (re-ordered on a
//! schedule, Section 3.3) or the uniform grid (sorted by cell every step). Each is a
//! [`NeighbourStructure`]: it holds the shared particle buffers by slot
//! ([`super::particles::ParticleBuffers`]) that the integration and the obstacles bind, and
//! records each step's own passes (build or sort, density, forces), lists and ids, so the step
//! itself ([`super::sph`]) is written once, over the trait. A [`StructurePlan`] opens one
//! for a simulation ([`QuadtreePlan`], [`GridPlan`]), so that nothing in the step names a
//! structure: a new one is its own file, its `impl NeighbourStructure` and a plan.

use std::sync::Arc;

use crate::error::Error;
use crate::gpu::context::{GpuContext, PassTimer};
use crate::gpu::grid::{CellBox, Grid};
use crate::gpu::neighbour_pass::NeighbourPassParameters;
use crate::gpu::particles::ParticleBuffers;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::reorder::ReorderSchedule;
use crate::gpu::reorder::{Reorder, ReorderStrategy};
use crate::gpu::shader::NeighbourPass;
use crate::neighbours::NeighbourLists;
use crate::sph::SphParameters;
use crate::tree::ImageLayout;

/// A neighbour structure the GPU SPH step runs over: it holds the particle buffers by slot
/// and records, each step, its own build or sort and the density and force passes over its
/// candidates. [`super::sph::GpuSimulation`] is written once over this trait; a new GPU
/// structure implements it, and a [`StructurePlan`] that opens it.
pub trait NeighbourStructure: Send {
    /// The particle buffers by slot: the state each step ends in, which the integration
    /// writes, the obstacles bind and the state is read back from.
    fn buffers(&self) -> &ParticleBuffers;

    /// The positions, velocities and ids by slot that the density and force passes read and
    /// each step integrates from. The grid's sort writes them apart from [`Self::buffers`],
    /// and the integration writes its result back there in the same slots (the two copies
    /// ping-pong, with no copy back); a structure that searches its buffers in place (the
    /// quadtree) gives those.
    fn searched(&self) -> [&wgpu::Buffer; 3] {
        let buffers = self.buffers();
        [&buffers.positions, &buffers.velocities, &buffers.ids]
    }

    /// Active particles (the first slots of the buffers hold them, after the re-ordering).
    fn particles(&self) -> u32;

    /// The context.
    fn context(&self) -> &Arc<GpuContext>;

    /// The solver's name, carried by every error.
    fn finder(&self) -> &'static str;

    /// Re-orders the particles when the structure's schedule says so at simulated time `time`
    /// before step `step`, and applies asynchronous results that are due. A structure that
    /// re-sorts every step as part of its build needs nothing here.
    fn reorder_before(
        &mut self,
        _step: usize,
        _time: f64,
        _timer: Option<&PassTimer>,
    ) -> Result<ReorderOutcome, Error> {
        Ok(ReorderOutcome::default())
    }

    /// Records the search structure (tree build or cell sort, span 0), the density pass
    /// (span 1) and the force pass (span 2).
    fn encode_sums(&self, encoder: &mut wgpu::CommandEncoder, timer: Option<&PassTimer>);

    /// The id in each slot now.
    fn read_ids(&self) -> Result<Vec<u32>, Error>;

    /// CSR lists by id of the current positions (a build or sort, count, scan, fill, lists
    /// by id).
    fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error>;

    /// The quadtree, for structural checks (`None` for other structures).
    fn quadtree(&self) -> Option<&Quadtree> {
        None
    }

    /// The first `count` elements of `buffer` as 3-vectors (`vec4` on the GPU).
    fn read_vectors(&self, buffer: &wgpu::Buffer) -> Result<Vec<[f32; 3]>, Error> {
        self.context()
            .read_vectors(self.finder(), buffer, self.particles() as usize)
    }
}

/// A simulation's particles in the slots of its structure, as the initial order placed them.
#[derive(Debug, Clone)]
pub struct SlotParticles {
    /// The id of the particle in each slot.
    pub id_of_slot: Vec<u32>,
    /// Positions by slot.
    pub positions: Vec<[f32; 3]>,
    /// Velocities by slot.
    pub velocities: Vec<[f32; 3]>,
    /// Lattice spacing `q` of the positions.
    pub lattice_spacing: f32,
}

/// How a GPU simulation opens the structure it searches neighbours with: the structure's own
/// settings, and what makes one. [`super::sph::SimulationPlan`] holds one.
pub trait StructurePlan: std::fmt::Debug + Sync {
    /// The structure over `particles`, uploaded, its neighbour pass set to `parameters`;
    /// errors name `finder`.
    fn open(
        &self,
        context: &Arc<GpuContext>,
        finder: &'static str,
        particles: &SlotParticles,
        parameters: &SphParameters,
    ) -> Result<Box<dyn NeighbourStructure>, Error>;
}

/// The paper's quadtree, re-ordered on `schedule`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadtreePlan {
    /// When and how the image is re-ordered.
    pub schedule: ReorderSchedule,
}

impl QuadtreePlan {
    /// The quadtree never re-ordered.
    pub const NEVER_REORDERED: QuadtreePlan = QuadtreePlan {
        schedule: ReorderSchedule::NONE,
    };
}

impl StructurePlan for QuadtreePlan {
    fn open(
        &self,
        context: &Arc<GpuContext>,
        finder: &'static str,
        particles: &SlotParticles,
        parameters: &SphParameters,
    ) -> Result<Box<dyn NeighbourStructure>, Error> {
        let n = particles.id_of_slot.len();
        let layout = ImageLayout::for_particles(n.max(1));
        let pass = NeighbourPassParameters::sph(n as u32, parameters);
        let spacing = particles.lattice_spacing;
        let tree = Quadtree::new(context.clone(), finder, layout, spacing, pass)?;
        tree.upload_positions(&particles.positions);
        tree.upload_velocities(&particles.velocities);
        tree.upload_ids(&particles.id_of_slot);
        Ok(Box::new(ReorderedQuadtree {
            reorder: self.schedule.strategy.create(&tree.image()),
            tree,
            schedule: self.schedule,
            last_reorder_time: 0.0,
        }))
    }
}

/// The uniform grid over the tank, with cells of `h / divisions` where its box of them stays
/// unfolded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GridPlan {
    /// Cells per support radius: 1 or 2.
    pub divisions: u32,
}

impl StructurePlan for GridPlan {
    fn open(
        &self,
        context: &Arc<GpuContext>,
        finder: &'static str,
        particles: &SlotParticles,
        parameters: &SphParameters,
    ) -> Result<Box<dyn NeighbourStructure>, Error> {
        let n = particles.id_of_slot.len();
        let spacing = particles.lattice_spacing;
        let cells = CellBox::of_tank(
            parameters.tank_min,
            parameters.tank_max,
            parameters.support_radius,
            spacing,
            n,
            self.divisions,
        );
        let pass = NeighbourPassParameters::sph(n.max(1) as u32, parameters);
        let grid = Grid::new(context.clone(), finder, cells, spacing, pass)?;
        grid.upload(
            &particles.positions,
            &particles.velocities,
            &particles.id_of_slot,
        );
        Ok(Box::new(grid))
    }
}

/// The paper's quadtree with its re-ordering and the schedule it runs on (Section 3.3).
pub struct ReorderedQuadtree {
    /// The tree and its particle image.
    pub tree: Quadtree,
    /// The re-ordering strategy's state.
    pub reorder: Box<dyn Reorder>,
    /// When it re-orders.
    pub schedule: ReorderSchedule,
    /// Simulated time of the last re-ordering.
    pub last_reorder_time: f64,
}

/// The pass-timer span of a step's re-ordering (after build, density, forces, integrate and
/// collide).
pub const REORDER_SPAN: u32 = 5;

/// What re-ordering did before a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReorderOutcome {
    /// Wall time of the re-ordering (host side included), seconds, when one ran or landed.
    pub seconds: Option<f64>,
    /// Whether the step's [`REORDER_SPAN`] was written and holds a re-ordering's device time.
    pub timed: bool,
    /// Steps between reading positions and applying a permutation that landed.
    pub lag: Option<usize>,
}

impl NeighbourStructure for ReorderedQuadtree {
    fn buffers(&self) -> &ParticleBuffers {
        &self.tree.particles
    }

    fn particles(&self) -> u32 {
        self.tree.layout.particles
    }

    fn context(&self) -> &Arc<GpuContext> {
        self.tree.context()
    }

    fn finder(&self) -> &'static str {
        self.tree.finder()
    }

    fn reorder_before(
        &mut self,
        step: usize,
        time: f64,
        timer: Option<&PassTimer>,
    ) -> Result<ReorderOutcome, Error> {
        let ReorderedQuadtree {
            tree,
            reorder,
            schedule,
            last_reorder_time,
        } = self;
        let mut outcome = ReorderOutcome::default();
        if schedule.strategy == ReorderStrategy::None {
            return Ok(outcome);
        }
        let start = std::time::Instant::now();
        // The re-ordering's device span (REORDER_SPAN) opens in a submission of its own before
        // its first and closes in one after its last, whatever submissions it makes between.
        let context = tree.context().clone();
        let mark = |begin: bool| -> Result<(), Error> {
            let Some(timer) = timer else { return Ok(()) };
            let mut encoder = context.device.create_command_encoder(&Default::default());
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(if begin {
                    "reorder begin"
                } else {
                    "reorder end"
                }),
                timestamp_writes: Some(timer.writes(REORDER_SPAN, begin, !begin)),
            });
            context.submit(tree.finder(), encoder, false)
        };
        let due = time - *last_reorder_time >= schedule.every as f64 - 1e-9;
        // Marked only where there may be work: a re-ordering due, or one in flight to land.
        let may_work = due || reorder.pending();
        if may_work {
            mark(true)?;
        }
        outcome.lag = reorder.poll(&tree.image(), step)?;
        let mut reordered = outcome.lag.is_some();
        if due && !reorder.pending() {
            reorder.reorder(&tree.image(), step)?;
            *last_reorder_time = time;
            reordered = true;
        }
        if may_work {
            mark(false)?;
        }
        if reordered {
            outcome.seconds = Some(start.elapsed().as_secs_f64());
            outcome.timed = timer.is_some();
        }
        Ok(outcome)
    }

    fn encode_sums(&self, encoder: &mut wgpu::CommandEncoder, timer: Option<&PassTimer>) {
        let span = |k| timer.map(|t| (t, k));
        self.tree.encode_build(encoder, span(0));
        self.tree
            .encode_traverse(encoder, NeighbourPass::Density, span(1));
        self.tree
            .encode_traverse(encoder, NeighbourPass::Forces, span(2));
    }

    fn read_ids(&self) -> Result<Vec<u32>, Error> {
        self.tree.read_ids()
    }

    fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error> {
        self.tree.neighbour_lists()
    }

    fn quadtree(&self) -> Option<&Quadtree> {
        Some(&self.tree)
    }
}

/// The uniform grid, whose every step's sort by cell is its re-ordering.
impl NeighbourStructure for Grid {
    fn buffers(&self) -> &ParticleBuffers {
        &self.particles
    }

    fn searched(&self) -> [&wgpu::Buffer; 3] {
        self.sorted.each_ref()
    }

    fn particles(&self) -> u32 {
        Grid::particles(self)
    }

    fn context(&self) -> &Arc<GpuContext> {
        Grid::context(self)
    }

    fn finder(&self) -> &'static str {
        Grid::finder(self)
    }

    fn encode_sums(&self, encoder: &mut wgpu::CommandEncoder, timer: Option<&PassTimer>) {
        let span = |k| timer.map(|t| (t, k));
        self.encode_sort(encoder, true, span(0));
        self.encode_query(encoder, NeighbourPass::Density, span(1));
        self.encode_query(encoder, NeighbourPass::Forces, span(2));
    }

    fn read_ids(&self) -> Result<Vec<u32>, Error> {
        Grid::read_ids(self)
    }

    fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error> {
        Grid::neighbour_lists(self)
    }
}
