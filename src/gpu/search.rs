//! What the GPU SPH step searches neighbours with: the paper's quadtree (re-ordered on a
//! schedule, Section 3.3) or the uniform grid (sorted by cell every step). [`Search`] gives
//! [`super::sph`] one view of either: the particle buffers by slot the integration and the
//! obstacles bind, the passes of one step (build or sort, density, forces), lists, visits and
//! ids, so the step itself is written once for both.

use std::sync::Arc;

use crate::error::Error;
use crate::gpu::context::{GpuContext, PassTimer};
use crate::gpu::grid::Grid;
use crate::gpu::lists::ListPasses;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::reorder::ReorderSchedule;
use crate::gpu::reorder::{Reorder, ReorderStrategy};
use crate::gpu::shader::NeighbourPass;
use crate::neighbours::NeighbourLists;

/// The neighbour structure of a GPU simulation (one per simulation: the size of its
/// variants does not matter).
#[allow(clippy::large_enum_variant)]
pub enum Search {
    /// The bounding-sphere quadtree with its re-ordering.
    Quadtree {
        /// The tree and its particle image.
        tree: Quadtree,
        /// The re-ordering strategy's state.
        reorder: Box<dyn Reorder>,
        /// When it re-orders.
        schedule: ReorderSchedule,
        /// Simulated time of the last re-ordering.
        last_reorder_time: f64,
    },
    /// The uniform grid, whose every step's sort is its re-ordering.
    Grid(Grid),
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

impl Search {
    /// Slots of the particle buffers (the quadtree's image has inactive ones).
    pub fn slots(&self) -> u32 {
        match self {
            Search::Quadtree { tree, .. } => tree.layout.slots(),
            Search::Grid(grid) => grid.particles(),
        }
    }

    /// Active particles.
    pub fn particles(&self) -> u32 {
        match self {
            Search::Quadtree { tree, .. } => tree.layout.particles,
            Search::Grid(grid) => grid.particles(),
        }
    }

    /// Positions by slot.
    pub fn positions(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => &tree.positions,
            Search::Grid(grid) => &grid.positions,
        }
    }

    /// Velocities by slot.
    pub fn velocities(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => &tree.velocities,
            Search::Grid(grid) => &grid.velocities,
        }
    }

    /// The id in each slot.
    pub fn ids(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => &tree.ids,
            Search::Grid(grid) => &grid.ids,
        }
    }

    /// Node visits (quadtree) or candidates tested (grid) by slot in the last pass.
    pub fn visits(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => &tree.visits,
            Search::Grid(grid) => &grid.visits,
        }
    }

    /// Neighbours found by slot in the last count or density pass.
    pub fn counts(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => tree.counts(),
            Search::Grid(grid) => grid.counts(),
        }
    }

    /// Densities by slot.
    pub fn density(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => &tree.density,
            Search::Grid(grid) => &grid.density,
        }
    }

    /// Accelerations by slot.
    pub fn acceleration(&self) -> &wgpu::Buffer {
        match self {
            Search::Quadtree { tree, .. } => &tree.acceleration,
            Search::Grid(grid) => &grid.acceleration,
        }
    }

    /// The context.
    pub fn context(&self) -> &Arc<GpuContext> {
        match self {
            Search::Quadtree { tree, .. } => tree.context(),
            Search::Grid(grid) => grid.context(),
        }
    }

    /// The solver's name, carried by every error.
    pub fn finder(&self) -> &'static str {
        match self {
            Search::Quadtree { tree, .. } => tree.finder(),
            Search::Grid(grid) => grid.finder(),
        }
    }

    /// Re-orders the quadtree's image when its schedule says so at simulated time `time`
    /// before step `step`, and applies asynchronous results that are due. The grid needs
    /// nothing: it sorts every step.
    pub fn reorder_before(
        &mut self,
        step: usize,
        time: f64,
        timer: Option<&PassTimer>,
    ) -> Result<ReorderOutcome, Error> {
        let Search::Quadtree {
            tree,
            reorder,
            schedule,
            last_reorder_time,
        } = self
        else {
            return Ok(ReorderOutcome::default());
        };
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
        outcome.lag = reorder.poll(tree, step)?;
        let mut reordered = outcome.lag.is_some();
        if due && !reorder.pending() {
            reorder.reorder(tree, step)?;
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

    /// Records the search structure (tree build or cell sort, span 0), the density pass
    /// (span 1) and the force pass (span 2).
    pub fn encode_sums(&self, encoder: &mut wgpu::CommandEncoder, timer: Option<&PassTimer>) {
        let span = |k| timer.map(|t| (t, k));
        match self {
            Search::Quadtree { tree, .. } => {
                tree.encode_build(encoder, span(0));
                tree.encode_traverse(encoder, NeighbourPass::Density, span(1));
                tree.encode_traverse(encoder, NeighbourPass::Forces, span(2));
            }
            Search::Grid(grid) => {
                grid.encode_sort(encoder, span(0));
                grid.encode_query(encoder, NeighbourPass::Density, span(1));
                grid.encode_query(encoder, NeighbourPass::Forces, span(2));
            }
        }
    }

    /// The id in each slot now.
    pub fn read_ids(&self) -> Result<Vec<u32>, Error> {
        match self {
            Search::Quadtree { tree, .. } => tree.read_ids(),
            Search::Grid(grid) => grid.read_ids(),
        }
    }

    /// CSR lists by id of the current positions (a build or sort, count, scan, fill, lists
    /// by id).
    pub fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error> {
        match self {
            Search::Quadtree { tree, .. } => tree.neighbour_lists(),
            Search::Grid(grid) => grid.neighbour_lists(),
        }
    }

    /// The first `count` elements of `buffer` as 3-vectors (`vec4` on the GPU).
    pub fn read_vectors(&self, buffer: &wgpu::Buffer) -> Result<Vec<[f32; 3]>, Error> {
        let raw: Vec<[f32; 4]> =
            self.context()
                .read_buffer(self.finder(), buffer, self.particles() as usize)?;
        Ok(raw.into_iter().map(|v| [v[0], v[1], v[2]]).collect())
    }
}
