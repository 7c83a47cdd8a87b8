//! What the GPU SPH step searches neighbours with: the paper's quadtree (re-ordered on a
//! schedule, Section 3.3) or the uniform grid (sorted by cell every step). Each is a
//! [`NeighbourStructure`]: it holds the shared particle buffers by slot
//! ([`super::particles::ParticleBuffers`]) that the integration and the obstacles bind, and
//! records each step's own passes (build or sort, density, forces), lists and ids, so the step
//! itself ([`super::sph`]) is written once, over the trait.

use std::sync::Arc;

use crate::error::Error;
use crate::gpu::context::{GpuContext, PassTimer};
use crate::gpu::grid::Grid;
use crate::gpu::particles::ParticleBuffers;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::reorder::ReorderSchedule;
use crate::gpu::reorder::{Reorder, ReorderStrategy};
use crate::gpu::shader::NeighbourPass;
use crate::neighbours::NeighbourLists;

/// A neighbour structure the GPU SPH step runs over: it holds the particle buffers by slot
/// and records, each step, its own build or sort and the density and force passes over its
/// candidates. [`super::sph::GpuSimulation`] is written once over this trait; a new GPU
/// structure implements it (and `Structure` and `open_search` in `sph` name it).
pub trait NeighbourStructure: Send {
    /// The particle buffers by slot, which the integration and the obstacles bind.
    fn buffers(&self) -> &ParticleBuffers;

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
        self.encode_sort(encoder, span(0));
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
