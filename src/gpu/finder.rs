//! The GPU neighbour finders, for checks: `gpu-quadtree` with its re-ordering variants, and
//! `gpu-grid`. On each call a quadtree finder places the particles in the image (by recursive bisection, the spatially coherent start of
//! Section 3.3, unless told to keep the input order), applies the finder's re-ordering
//! strategy on the GPU (none for `gpu-quadtree`), builds the tree, traverses it in list mode,
//! and reads the lists that [`crate::gpu::lists`] wrote by id on the GPU (the ids the
//! re-ordering moved are read only to check that they are a permutation). Re-ordering changes
//! only the order, so every variant must return exactly the same sets. The grid finder sorts by
//! cell instead and gets its lists the same way. Both keep a [`SearchClock`] over the
//! submissions of each list search (the build or sort, count, scans, fills and lists by id),
//! so that `bench` can report the device time beside the host's; a quadtree
//! finder's re-ordering runs in submissions of its own, in a span of that clock of its own
//! (the phase `reorder`), opened before its first submission and closed after its last.

use std::sync::Arc;

use crate::error::Error;
use crate::gpu::clock::SearchClock;
use crate::gpu::context::GpuContext;
use crate::gpu::grid::{CellBox, Grid};
use crate::gpu::image::InitialOrder;
use crate::gpu::neighbour_pass::NeighbourPassParameters;
use crate::gpu::quadtree::Quadtree;
use crate::gpu::reorder::{Reorder, ReorderStrategy};
use crate::neighbours::{NeighbourFinder, NeighbourLists, SearchInput};
use crate::tree::{ImageLayout, Visits};

/// A GPU quadtree finder with one re-ordering strategy; keeps its buffers while the size and
/// lattice stay the same.
pub struct QuadtreeFinder {
    name: &'static str,
    strategy: ReorderStrategy,
    initial: InitialOrder,
    context: Arc<GpuContext>,
    tree: Option<(Quadtree, Box<dyn Reorder>)>,
    last_visits: Option<Visits>,
    /// The device clock of each search; `None` where the adapter has no timestamp queries.
    clock: Option<SearchClock>,
}

impl QuadtreeFinder {
    /// The finder called `name` with `strategy`, on the shared GPU context, or why there is none.
    pub fn new(name: &'static str, strategy: ReorderStrategy) -> Result<Self, String> {
        let context = GpuContext::shared()?;
        Ok(Self {
            name,
            strategy,
            initial: InitialOrder::Bisection,
            clock: SearchClock::new(&context),
            context,
            tree: None,
            last_visits: None,
        })
    }

    /// The same finder starting each search from `initial` order instead (tests start from a
    /// shuffled input order to see what a strategy repairs).
    pub fn with_initial_order(mut self, initial: InitialOrder) -> Self {
        self.initial = initial;
        self
    }

    /// `gpu-quadtree`: bisection placement, no re-ordering.
    pub fn plain() -> Result<Self, String> {
        Self::new("gpu-quadtree", ReorderStrategy::None)
    }

    /// Node visits per query of the last search (the paper's tree-quality measure).
    pub fn last_visits(&self) -> Option<Visits> {
        self.last_visits
    }

    /// The tree of the last search, for structural checks.
    pub fn tree(&self) -> Option<&Quadtree> {
        self.tree.as_ref().map(|(tree, _)| tree)
    }
}

impl NeighbourFinder for QuadtreeFinder {
    fn name(&self) -> &'static str {
        self.name
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        input.refuse_extensions(self.name())?;
        let n = input.positions.len();
        if n == 0 {
            return Ok(NeighbourLists::from_queries(0, |_, _| {}));
        }
        let layout = ImageLayout::for_particles(n);
        let spacing = input.lattice.spacing;
        let pass = NeighbourPassParameters::search(n as u32, input.support_radius);
        let reusable = self
            .tree
            .as_ref()
            .is_some_and(|(tree, _)| tree.layout == layout && tree.lattice_spacing == spacing);
        if !reusable {
            self.tree = None;
            let tree = Quadtree::new(self.context.clone(), self.name, layout, spacing, pass)?;
            let reorder = self.strategy.create(&tree.image());
            self.tree = Some((tree, reorder));
        }
        let (tree, reorder) = self.tree.as_mut().unwrap();
        tree.set_pass(pass);
        let placed = self.initial.place(input.positions);
        let by_slot: Vec<[f32; 3]> = placed
            .iter()
            .map(|&id| input.positions[id as usize])
            .collect();
        tree.upload_positions(&by_slot);
        tree.upload_velocities(&vec![[0.0; 3]; n]);
        tree.upload_ids(&placed);
        let mut clock = self.clock.as_mut();
        if let Some(clock) = clock.as_deref_mut() {
            clock.restart();
        }
        // The re-ordering's span opens in a submission of its own before its first and closes
        // in one after its last, whatever it submits between (as a simulation's step does).
        let timed_reorder = self.strategy != ReorderStrategy::None;
        let stamp = |clock: &mut Option<&mut SearchClock>, open: bool| -> Result<(), Error> {
            let Some(clock) = clock.as_deref_mut().filter(|_| timed_reorder) else {
                return Ok(());
            };
            let mut encoder = self
                .context
                .device
                .create_command_encoder(&Default::default());
            if open {
                clock.open(&mut encoder);
            } else {
                clock.close(&mut encoder, "reorder");
            }
            self.context.submit(self.name, encoder, false)
        };
        stamp(&mut clock, true)?;
        reorder.reorder(&tree.image(), 0)?;
        reorder.poll(&tree.image(), usize::MAX)?;
        stamp(&mut clock, false)?;
        let found = tree.neighbour_lists_timed(clock)?;
        self.last_visits = Some(tree.visit_statistics()?);
        Ok(found)
    }

    fn device_ms(&mut self) -> Result<Option<f64>, Error> {
        let clock = self.clock.as_mut();
        clock.map_or(Ok(None), |clock| clock.device_ms(&self.context, self.name))
    }

    fn phases(&self) -> Vec<(&'static str, f64)> {
        self.clock
            .as_ref()
            .map_or_else(Vec::new, SearchClock::phases)
    }
}

/// `gpu-grid` as a neighbour finder: the particles are sorted by cell on the GPU and every
/// query tests the cells around its own (cells of `h / divisions` where the box stays
/// unfolded). Keeps its buffers while the size and the buckets stay the same.
pub struct GridFinder {
    context: Arc<GpuContext>,
    divisions: u32,
    grid: Option<Grid>,
    last_visits: Option<Visits>,
    /// The device clock of each search; `None` where the adapter has no timestamp queries.
    clock: Option<SearchClock>,
}

impl GridFinder {
    /// The finder on the shared GPU context, with cells of `h / divisions` (1 or 2) where the
    /// box stays unfolded, or why there is none.
    pub fn new(divisions: u32) -> Result<Self, String> {
        let context = GpuContext::shared()?;
        Ok(Self {
            divisions,
            clock: SearchClock::new(&context),
            context,
            grid: None,
            last_visits: None,
        })
    }

    /// Candidates tested per query in the last search.
    pub fn last_visits(&self) -> Option<Visits> {
        self.last_visits
    }
}

impl NeighbourFinder for GridFinder {
    fn name(&self) -> &'static str {
        "gpu-grid"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        input.refuse_extensions(self.name())?;
        let n = input.positions.len();
        if n == 0 {
            return Ok(NeighbourLists::from_queries(0, |_, _| {}));
        }
        let spacing = input.lattice.spacing;
        let cells = CellBox::around(
            input.positions,
            input.support_radius,
            spacing,
            self.divisions,
        );
        let pass = NeighbourPassParameters::search(n as u32, input.support_radius);
        let reusable = self.grid.as_ref().is_some_and(|grid| {
            grid.particles() as usize == n
                && grid.cells.bucket_count == cells.bucket_count
                && grid.cells.cell_width == cells.cell_width
                && grid.cells.reach == cells.reach
        });
        if !reusable {
            self.grid = None;
            self.grid = Some(Grid::new(
                self.context.clone(),
                "gpu-grid",
                cells,
                spacing,
                pass,
            )?);
        }
        let grid = self.grid.as_mut().unwrap();
        grid.set_cells(cells, spacing);
        grid.set_pass(pass);
        let ids: Vec<u32> = (0..n as u32).collect();
        grid.upload_positions(input.positions, &ids);
        if let Some(clock) = self.clock.as_mut() {
            clock.restart();
        }
        let found = grid.neighbour_lists_timed(self.clock.as_mut())?;
        self.last_visits = Some(Visits::from_counts(&grid.read_visits()?));
        Ok(found)
    }

    fn device_ms(&mut self) -> Result<Option<f64>, Error> {
        let clock = self.clock.as_mut();
        clock.map_or(Ok(None), |clock| clock.device_ms(&self.context, "gpu-grid"))
    }

    fn phases(&self) -> Vec<(&'static str, f64)> {
        self.clock
            .as_ref()
            .map_or_else(Vec::new, SearchClock::phases)
    }
}
