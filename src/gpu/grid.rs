//! `gpu-grid`, the Rust side of `shaders/grid.wgsl`: the uniform grid of cell size `h` (or
//! `h / 2`, [`CellBox::reach`]) that a GPU code would use today (Green 2008; Hoetzlein 2014),
//! as a modern baseline beside the paper's quadtree. Each search or step assigns every particle
//! the bucket of its cell, sorts particles by bucket with the GPU [`CountingSort`] (whose scan
//! is each bucket's run), and moves positions, velocities and ids into that order (so the
//! grid's physical order is itself a re-ordering); queries then test the cells around each
//! particle (27 of size `h`) with the exact predicate, reading the candidates' positions, and
//! the buckets' run starts, from textures that the sorted positions and the sort's run starts
//! are copied into. Lists come from the shared count, scan
//! and fill passes of [`super::lists`], the count pass keeping each short list so that the fill
//! need not search again, and noting the queries it could not keep, which a fill of every query
//! at once runs alone; the SPH passes sum over the same loop. Visits are the
//! candidates tested per query, comparable to node visits.

use std::sync::Arc;

use crate::error::Error;
use crate::gpu::clock::SearchClock;
use crate::gpu::context::{
    GpuContext, PassTimer, dispatch_pass, dispatch_size, storage_entry, uniform_entry,
};
use crate::gpu::counting_sort::CountingSort;
use crate::gpu::lists::{self, Batch, ListBuffers, ListPasses};
use crate::gpu::neighbour_pass::{self, NeighbourPassParameters, PassBuffers};
use crate::gpu::particles::ParticleBuffers;
use crate::gpu::shader::{NEIGHBOUR_PASS, NeighbourPass, Shader};
use crate::gpu::slot_texture::SlotTexture;
use crate::neighbours::NeighbourLists;

/// `shaders/grid.wgsl`, after the shared neighbour pass.
pub const SHADER: Shader = Shader {
    file: "grid.wgsl",
    body: include_str!("../../shaders/grid.wgsl"),
    libraries: &[NEIGHBOUR_PASS],
};

/// Mirrors `GridParameters` in `shaders/grid.wgsl`: the cells and buckets, beyond the
/// neighbour pass's uniform.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GridParameters {
    /// Buckets the cells fold onto.
    pub bucket_count: u32,
    /// Lattice steps per cell: `ceil(h / q)`.
    pub cell_width: u32,
    /// Cells a query reaches on each side in an unfolded box ([`CellBox::reach`]); 0 when the
    /// box is folded.
    pub reach: u32,
    /// Neighbours per query the count pass keeps for the fill to copy (0: none).
    pub scratch_capacity: u32,
    /// The box's lowest cell, `w` unused.
    pub low_cell: [u32; 4],
    /// Cells of the box along x, y and z, `w` unused.
    pub box_cells: [u32; 4],
    /// `1 / q`, exact.
    pub inverse_lattice_spacing: f32,
    /// 1 when the fill copies the lists the count pass kept into the lists by slot (which
    /// [`lists`] asks for when the host maps batches of lists to ids itself).
    pub fill_copies_kept: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding2: u32,
}

impl GridParameters {
    /// The parameters of a grid over `cells` on lattice spacing `lattice_spacing`, the count
    /// pass keeping `scratch_capacity` neighbours per query.
    fn for_grid(cells: &CellBox, lattice_spacing: f32, scratch_capacity: u32) -> Self {
        let [x, y, z] = cells.low_cell;
        GridParameters {
            bucket_count: cells.bucket_count,
            cell_width: cells.cell_width,
            reach: cells.direct_reach(),
            scratch_capacity,
            low_cell: [x, y, z, 0],
            box_cells: cells.box_cells_four(),
            inverse_lattice_spacing: 1.0 / lattice_spacing,
            fill_copies_kept: 0,
            _padding1: 0,
            _padding2: 0,
        }
    }
}

/// Boxes with at most this many cells per particle (plus [`SMALL_BOX`]) give every cell its own
/// bucket; larger ones fold cells onto twice as many buckets as particles.
const CELLS_PER_PARTICLE: u64 = 4;

/// Cells a box may have beyond [`CELLS_PER_PARTICLE`] per particle and still be unfolded.
const SMALL_BOX: u64 = 64;

/// The most cells a query reaches on each side: cells of `h / 2` at the finest.
pub const MAX_REACH: u32 = 2;

/// Where cells go: the box of cells (as many empty layers on every side as a query reaches)
/// and the buckets they map to, for a search radius on a lattice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellBox {
    /// Lattice steps per cell: `ceil(h / (q reach))`, so that `reach` cells span at least `h`.
    pub cell_width: u32,
    /// Cells a query reaches on each side of its own: 1 (cells of about `h`, as in `cpu-grid`)
    /// or 2 (cells of about `h / 2`, in unfolded boxes only).
    pub reach: u32,
    /// The lowest cell of the box.
    pub low_cell: [u32; 3],
    /// Cells along each axis.
    pub box_cells: [u32; 3],
    /// Buckets: the box's cells, or `2n + 1` when the box has too many.
    pub bucket_count: u32,
}

impl CellBox {
    /// The cell of `p` along every axis, exactly as the shader computes it.
    pub fn cell_of(p: [f32; 3], inverse_spacing: f32, cell_width: u32) -> [u32; 3] {
        std::array::from_fn(|axis| (p[axis] * inverse_spacing) as u32 / cell_width)
    }

    /// The box around `positions` for radius `h` on lattice spacing `q`, with cells of
    /// `h / divisions` (1 or 2) where that box stays unfolded, and of `h` where it would fold.
    pub fn around(
        positions: &[[f32; 3]],
        support_radius: f32,
        lattice_spacing: f32,
        divisions: u32,
    ) -> Self {
        let inverse_spacing = 1.0 / lattice_spacing;
        let with_reach = |reach| {
            let cell_width = Self::width(support_radius, inverse_spacing, reach);
            let (mut low, mut high) = ([u32::MAX; 3], [0u32; 3]);
            for &p in positions {
                let cell = Self::cell_of(p, inverse_spacing, cell_width);
                for axis in 0..3 {
                    low[axis] = low[axis].min(cell[axis]);
                    high[axis] = high[axis].max(cell[axis]);
                }
            }
            Self::spanning(low, high, cell_width, reach, positions.len())
        };
        Self::finest(divisions, with_reach)
    }

    /// The box around the tank `[low, high]`, which holds every particle of a simulation, with
    /// cells as in [`CellBox::around`].
    pub fn of_tank(
        low: [f32; 3],
        high: [f32; 3],
        support_radius: f32,
        lattice_spacing: f32,
        particles: usize,
        divisions: u32,
    ) -> Self {
        let inverse_spacing = 1.0 / lattice_spacing;
        Self::finest(divisions, |reach| {
            let cell_width = Self::width(support_radius, inverse_spacing, reach);
            let cell = |p| Self::cell_of(p, inverse_spacing, cell_width);
            Self::spanning(cell(low), cell(high), cell_width, reach, particles)
        })
    }

    /// The box with cells of `h / divisions` if it is unfolded, else the box with cells of `h`.
    fn finest(divisions: u32, with_reach: impl Fn(u32) -> Self) -> Self {
        let fine = with_reach(divisions.clamp(1, MAX_REACH));
        if fine.reach == 1 || fine.unfolded() {
            fine
        } else {
            with_reach(1)
        }
    }

    fn width(support_radius: f32, inverse_spacing: f32, reach: u32) -> u32 {
        (support_radius * inverse_spacing / reach as f32)
            .ceil()
            .max(1.0) as u32
    }

    fn spanning(
        low: [u32; 3],
        high: [u32; 3],
        cell_width: u32,
        reach: u32,
        particles: usize,
    ) -> Self {
        if low[0] > high[0] {
            return Self {
                cell_width,
                reach,
                low_cell: [0; 3],
                box_cells: [1; 3],
                bucket_count: 1,
            };
        }
        // `reach` empty layers on every side (wrapping below cell 0, as the shader does).
        let low_cell = low.map(|c| c.wrapping_sub(reach));
        let box_cells: [u32; 3] = std::array::from_fn(|k| high[k] - low[k] + 1 + 2 * reach);
        let cells = box_cells.iter().map(|&c| c as u64).product::<u64>();
        let folded = 2 * particles as u64 + 1;
        let bucket_count = if cells <= CELLS_PER_PARTICLE * particles as u64 + SMALL_BOX {
            cells
        } else {
            folded
        }
        .min(u32::MAX as u64) as u32;
        Self {
            cell_width,
            reach,
            low_cell,
            box_cells,
            bucket_count,
        }
    }

    /// True when every cell of the box has its own bucket: queries inside the box then index
    /// their buckets directly.
    pub fn unfolded(&self) -> bool {
        self.box_cells.iter().map(|&c| c as u64).product::<u64>() == self.bucket_count as u64
    }

    /// The shader's `reach`: the cells a query reaches on each side in an unfolded box, 0 in a
    /// folded one.
    pub fn direct_reach(&self) -> u32 {
        if self.unfolded() { self.reach } else { 0 }
    }

    /// The box's cells along each axis, padded to the shader's `vec4`.
    fn box_cells_four(&self) -> [u32; 4] {
        let [x, y, z] = self.box_cells;
        [x, y, z, 0]
    }
}

/// The GPU buffers and pipelines of a grid over a fixed number of particles and buckets.
pub struct Grid {
    context: Arc<GpuContext>,
    finder: &'static str,
    particle_count: u32,
    /// The cells and buckets.
    pub cells: CellBox,
    parameters: GridParameters,
    parameters_buffer: wgpu::Buffer,
    /// The particles by slot: the state a search or a step starts from and a step ends in
    /// (the sort reads its positions, velocities and ids; the integration writes them), and
    /// what the passes write by sorted slot (visits, counts, densities, accelerations).
    pub particles: ParticleBuffers,
    /// Positions, velocities and ids in the order of the last sort, which the queries read:
    /// the gather writes them from [`Self::particles`], and a simulation step integrates
    /// them back into it, slot for slot, so that nothing is copied back.
    pub sorted: [wgpu::Buffer; 3],
    /// The sort by bucket, whose `bucket_start` the queries read.
    sort: CountingSort,
    /// Up to `scratch_capacity` neighbour slots of each query, kept by the count pass.
    scratch: wgpu::Buffer,
    /// The neighbour pass's uniform and list buffers.
    pass: PassBuffers,
    assign: (wgpu::ComputePipeline, wgpu::BindGroup),
    gather: (wgpu::ComputePipeline, wgpu::BindGroup),
    /// The gather of a neighbour search, which leaves the velocities where they are.
    search_gather: wgpu::ComputePipeline,
    query_layout: wgpu::BindGroupLayout,
    queries: [wgpu::ComputePipeline; 4],
    query_group: Option<wgpu::BindGroup>,
    /// The queries whose lists the count pass could not keep (their number, then their
    /// slots), the indirect dispatch over them, the pass that writes it, and the fill of
    /// those queries alone ([`ListPasses::encode_fill`] outside a batch).
    unkept_queries: wgpu::Buffer,
    unkept_fill_dispatch: wgpu::Buffer,
    plan_unkept_fill: (wgpu::ComputePipeline, wgpu::BindGroup),
    fill_unkept: wgpu::ComputePipeline,
    /// Whether the pass's parameters hold a batch of the fill ([`ListPasses::set_batch`]).
    batched: bool,
    /// The sorted positions copied into a texture after every gather, from which the queries
    /// read their candidates (`shaders/grid.wgsl` says why).
    position_texture: SlotTexture,
    /// Every bucket's run start (the sort's `bucket_start`) copied into a texture after every
    /// sort, read by the queries for the same reason.
    run_start_texture: SlotTexture,
}

/// Binding indices of `shaders/grid.wgsl`'s three entry points (the query's neighbour pass
/// adds [`neighbour_pass::binding`]'s, and the assignment and gather read its uniform).
mod binding {
    pub const PARAMETERS: u32 = 0;
    pub const ASSIGN_POSITIONS: u32 = 1;
    pub const SORT_KEYS: u32 = 2;
    pub const SORTED_SLOTS: u32 = 5;
    pub const OLD_POSITIONS: u32 = 6;
    pub const OLD_VELOCITIES: u32 = 7;
    pub const OLD_IDS: u32 = 8;
    pub const NEW_POSITIONS: u32 = 9;
    pub const NEW_VELOCITIES: u32 = 10;
    pub const NEW_IDS: u32 = 11;
    pub const RUN_START: u32 = 21;
    pub const SCRATCH_SLOTS: u32 = 22;
    pub const POSITION_TEXTURE: u32 = 23;
    pub const UNKEPT_QUERIES: u32 = 24;
    pub const UNKEPT_FILL_DISPATCH: u32 = 25;
    pub use super::neighbour_pass::binding::PASS_PARAMETERS;
}

impl Grid {
    /// The largest buffers a grid of `particles` particles needs: the positions by slot, and
    /// each bucket array at its most (`4n + 64` buckets; folded boxes have `2n + 1`).
    pub fn largest_buffers(particles: usize) -> Vec<(&'static str, u64)> {
        let n = particles.max(1) as u64;
        let buckets = (CELLS_PER_PARTICLE * n + SMALL_BOX).max(2 * n + 1) + 1;
        vec![
            ("the positions by slot", n * size_of::<[f32; 4]>() as u64),
            ("a bucket array", buckets * size_of::<u32>() as u64),
        ]
    }

    /// Allocates a grid for `particles` particles over `cells`, the neighbour pass set to
    /// `pass`; errors name `finder`.
    pub fn new(
        context: Arc<GpuContext>,
        finder: &'static str,
        cells: CellBox,
        lattice_spacing: f32,
        pass: NeighbourPassParameters,
    ) -> Result<Self, Error> {
        let particles = pass.particle_count;
        for (what, bytes) in Self::largest_buffers(particles as usize) {
            context.check_binding_size(finder, what, bytes)?;
        }
        let n = particles as usize;
        let vec4 = |label| context.zeroed_buffer::<[f32; 4]>(label, n);
        let u32s = |label, count| context.zeroed_buffer::<u32>(label, count);
        let sort = CountingSort::new(&context, particles, cells.bucket_count);
        let scratch = lists::scratch_capacity(particles as u64, context.largest_binding());
        let parameters = GridParameters::for_grid(&cells, lattice_spacing, scratch);
        let parameters_buffer = context.uniform_buffer("grid parameters", &parameters);
        let pass = PassBuffers::new(&context, pass);
        let buffers = ParticleBuffers::new(&context, &(0..particles).collect::<Vec<u32>>());
        let position_texture = SlotTexture::new(
            &context,
            finder,
            "grid sorted position texture",
            wgpu::TextureFormat::Rgba32Float,
            particles,
        )?;
        let run_start_texture = SlotTexture::new(
            &context,
            finder,
            "grid run start texture",
            wgpu::TextureFormat::R32Uint,
            cells.bucket_count + 1,
        )?;
        let sorted = [
            vec4("sorted positions"),
            vec4("sorted velocities"),
            u32s("sorted ids", n),
        ];
        let module = context.shader(&SHADER);
        let uniforms = [&parameters_buffer, pass.uniform()];
        let assign = assign_pass(&context, &module, uniforms, &buffers.positions, &sort);
        let (gather, search_gather, gather_group) = gather_pass(
            &context,
            &module,
            uniforms,
            &sort,
            [&buffers.positions, &buffers.velocities, &buffers.ids],
            &sorted,
        );
        let (query_layout, queries) = query_passes(&context, &module);
        let fill_unkept = context.compute_pipeline(
            "grid fill of unkept lists",
            &module,
            "fill_unkept",
            &query_layout,
            &[("MODE", NeighbourPass::Lists as u32 as f64)],
        );
        let unkept_queries = u32s("grid unkept queries", n + 1);
        let unkept_fill_dispatch = context.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grid unkept fill dispatch"),
            size: 3 * size_of::<u32>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
            mapped_at_creation: false,
        });
        let plan_unkept_fill = context.entry_pass(
            &module,
            "plan_unkept_fill",
            (binding::PARAMETERS, &parameters_buffer),
            &[
                (binding::UNKEPT_QUERIES, &unkept_queries, false),
                (binding::UNKEPT_FILL_DISPATCH, &unkept_fill_dispatch, false),
            ],
        );
        let mut grid = Self {
            scratch: u32s("grid list scratch", (n * scratch as usize).max(1)),
            pass,
            particle_count: particles,
            particles: buffers,
            cells,
            parameters,
            parameters_buffer,
            sorted,
            sort,
            assign,
            gather: (gather, gather_group),
            search_gather,
            query_layout,
            queries,
            query_group: None,
            unkept_queries,
            unkept_fill_dispatch,
            plan_unkept_fill,
            fill_unkept,
            batched: false,
            position_texture,
            run_start_texture,
            context,
            finder,
        };
        grid.bind();
        Ok(grid)
    }

    /// Builds the query bind group over the current list buffers.
    fn bind(&mut self) {
        use binding::*;
        let [positions, velocities, _] = &self.sorted;
        let mut entries = self
            .pass
            .entries_over(&self.particles, [positions, velocities]);
        entries.extend([
            (PARAMETERS, &self.parameters_buffer),
            (SCRATCH_SLOTS, &self.scratch),
            (UNKEPT_QUERIES, &self.unkept_queries),
        ]);
        let textures = vec![
            self.position_texture.entry(POSITION_TEXTURE),
            self.run_start_texture.entry(RUN_START),
        ];
        let layout = &self.query_layout;
        let group = self
            .context
            .bind_buffers_and("grid query", layout, &entries, textures);
        self.query_group = Some(group);
    }

    fn write_parameters(&mut self, parameters: GridParameters) {
        self.parameters = parameters;
        self.context.queue.write_buffer(
            &self.parameters_buffer,
            0,
            bytemuck::bytes_of(&self.parameters),
        );
    }

    /// Moves the box of cells (same bucket count and cell width as the grid was made with).
    pub fn set_cells(&mut self, cells: CellBox, lattice_spacing: f32) {
        debug_assert_eq!(
            (cells.bucket_count, cells.cell_width, cells.reach),
            (
                self.cells.bucket_count,
                self.cells.cell_width,
                self.cells.reach
            )
        );
        self.cells = cells;
        let scratch = self.parameters.scratch_capacity;
        let copies = self.parameters.fill_copies_kept;
        self.write_parameters(GridParameters {
            fill_copies_kept: copies,
            ..GridParameters::for_grid(&cells, lattice_spacing, scratch)
        });
    }

    /// Replaces the neighbour pass's parameters (the search radius, the SPH constants) for
    /// every particle.
    pub fn set_pass(&mut self, pass: NeighbourPassParameters) {
        self.pass.set(&self.context, pass);
    }

    /// Uploads positions, velocities and ids by slot.
    pub fn upload(&self, positions: &[[f32; 3]], velocities: &[[f32; 3]], ids: &[u32]) {
        self.upload_positions(positions, ids);
        self.context
            .write_vectors(&self.particles.velocities, velocities);
    }

    /// Uploads positions and ids by slot and leaves the velocities as they are: enough for a
    /// neighbour search, whose passes never read them.
    pub fn upload_positions(&self, positions: &[[f32; 3]], ids: &[u32]) {
        self.context
            .write_vectors(&self.particles.positions, positions);
        let ids = bytemuck::cast_slice(ids);
        self.context.queue.write_buffer(&self.particles.ids, 0, ids);
    }

    /// Records the sort by bucket: assign, counting sort (which marks where every bucket's run
    /// begins), the gather of [`Self::particles`] into [`Self::sorted`], and the copies of its
    /// positions and of the run starts into the textures the queries read, all timed as
    /// `timer`'s span (closed by an empty pass). Without `velocities` (a neighbour search) the
    /// gather leaves the sorted velocities as they were, and the sort leaves each bucket's run
    /// in the order the device's atomics gave it ([`CountingSort::encode_unordered`]): a
    /// search's counts and visits do not depend on that order, and its lists are sorted by id
    /// in the end. A step's sums do (the order of a float sum), so its sort is the stable one.
    pub fn encode_sort(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        velocities: bool,
        timer: Option<(&PassTimer, u32)>,
    ) {
        let (x, y) = dispatch_size(self.particle_count);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("grid assign"),
                timestamp_writes: timer.map(|(timer, span)| timer.writes(span, true, false)),
            });
            pass.set_pipeline(&self.assign.0);
            pass.set_bind_group(0, &self.assign.1, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        if velocities {
            self.sort.encode(encoder);
        } else {
            self.sort.encode_unordered(encoder);
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("grid gather"),
                timestamp_writes: None,
            });
            pass.set_pipeline(if velocities {
                &self.gather.0
            } else {
                &self.search_gather
            });
            pass.set_bind_group(0, &self.gather.1, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.position_texture.encode_copy(encoder, &self.sorted[0]);
        self.run_start_texture
            .encode_copy(encoder, &self.sort.bucket_start);
        // An empty pass closes the span after the gather and the copies.
        let _ = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("grid sorted"),
            timestamp_writes: timer.map(|(timer, span)| timer.writes(span, false, true)),
        });
    }

    /// Records one query of the parameters' batch (every particle but in a list batch).
    pub fn encode_query(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        mode: NeighbourPass,
        timer: Option<(&PassTimer, u32)>,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("grid query"),
            timestamp_writes: timer.map(|(timer, span)| timer.writes(span, true, true)),
        });
        pass.set_pipeline(&self.queries[mode as usize]);
        pass.set_bind_group(0, self.query_group.as_ref().expect("bound in new"), &[]);
        let (x, y) = dispatch_size(self.pass.queries());
        pass.dispatch_workgroups(x, y, 1);
    }

    /// Sorts and writes every particle's neighbours as CSR lists by id, each sorted (in
    /// batches that fit one storage binding).
    pub fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error> {
        self.neighbour_lists_timed(None)
    }

    /// [`Grid::neighbour_lists`], each submission a span of `clock` (the sort, count, scan,
    /// fill and lists by id on the device), added to what it holds since the caller restarted it.
    pub fn neighbour_lists_timed(
        &mut self,
        clock: Option<&mut SearchClock>,
    ) -> Result<NeighbourLists, Error> {
        let largest = self.context.largest_binding() / size_of::<u32>() as u64;
        lists::neighbour_lists(self, largest, clock)
    }

    /// [`Grid::neighbour_lists`] with fill batches of at most `largest` list entries (tests
    /// force many batches with a small one, whose slots the host maps to ids).
    pub fn neighbour_lists_in_batches(&mut self, largest: u64) -> Result<NeighbourLists, Error> {
        lists::neighbour_lists(self, largest, None)
    }

    /// The id in each slot of [`Self::particles`] (the state's), as on the GPU.
    pub fn read_ids(&self) -> Result<Vec<u32>, Error> {
        self.context.read_buffer(
            self.finder,
            &self.particles.ids,
            self.particle_count as usize,
        )
    }

    /// Candidates tested by each slot's last query.
    pub fn read_visits(&self) -> Result<Vec<u32>, Error> {
        self.context.read_buffer(
            self.finder,
            &self.particles.visits,
            self.particle_count as usize,
        )
    }

    /// Particles.
    pub fn particles(&self) -> u32 {
        self.particle_count
    }

    /// The context the buffers live on.
    pub fn context(&self) -> &Arc<GpuContext> {
        &self.context
    }

    /// The finder or solver name its errors carry.
    pub fn finder(&self) -> &'static str {
        self.finder
    }
}

impl ListPasses for Grid {
    fn context(&self) -> Arc<GpuContext> {
        self.context.clone()
    }

    fn finder(&self) -> &'static str {
        self.finder
    }

    fn queries(&self) -> u32 {
        self.particle_count
    }

    fn ids(&self) -> &wgpu::Buffer {
        &self.sorted[2]
    }

    fn lists(&self) -> Option<&ListBuffers> {
        self.pass.lists.as_ref()
    }

    fn lists_mut(&mut self) -> &mut Option<ListBuffers> {
        &mut self.pass.lists
    }

    fn bind_lists(&mut self) {
        self.bind();
    }

    fn encode_structure(&self, encoder: &mut wgpu::CommandEncoder) {
        self.encode_sort(encoder, false, None);
    }

    fn structure_phase(&self) -> &'static str {
        "sort"
    }

    fn encode_count(&self, encoder: &mut wgpu::CommandEncoder) {
        // The count pass appends the queries it could not keep, from none.
        encoder.clear_buffer(&self.unkept_queries, 0, Some(size_of::<u32>() as u64));
        self.encode_query(encoder, NeighbourPass::Count, None);
        dispatch_pass(encoder, "grid plan unkept fill", &self.plan_unkept_fill, 1);
    }

    fn counts(&self) -> &wgpu::Buffer {
        &self.particles.neighbour_counts
    }

    fn set_batch(&mut self, batch: Option<Batch>) {
        self.batched = batch.is_some();
        self.pass.set_batch(&self.context, batch);
    }

    fn encode_fill(&self, encoder: &mut wgpu::CommandEncoder) {
        if self.batched
            || self.parameters.scratch_capacity == 0
            || self.parameters.fill_copies_kept != 0
        {
            // A batch, or lists by slot the host maps itself: every query of the batch.
            self.encode_query(encoder, NeighbourPass::Lists, None);
            return;
        }
        // Every query at once, and the lists by id read the kept lists where they lie: only
        // the queries the count pass could not keep have lists to fill.
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("grid fill of unkept lists"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.fill_unkept);
        pass.set_bind_group(0, self.query_group.as_ref().expect("bound in new"), &[]);
        pass.dispatch_workgroups_indirect(&self.unkept_fill_dispatch, 0);
    }

    fn kept_lists(&self) -> Option<(&wgpu::Buffer, u32)> {
        let capacity = self.parameters.scratch_capacity;
        (capacity != 0).then_some((&self.scratch, capacity))
    }

    fn set_fill_copies_kept(&mut self, copies: bool) {
        if (self.parameters.fill_copies_kept != 0) != copies {
            let parameters = GridParameters {
                fill_copies_kept: copies as u32,
                ..self.parameters
            };
            self.write_parameters(parameters);
        }
    }
}

/// The pass that gives each particle its cell key (and its slot as the sort's value).
fn assign_pass(
    context: &GpuContext,
    module: &wgpu::ShaderModule,
    [parameters, pass]: [&wgpu::Buffer; 2],
    positions: &wgpu::Buffer,
    sort: &CountingSort,
) -> (wgpu::ComputePipeline, wgpu::BindGroup) {
    use binding::*;
    let assign_layout = context.bind_group_layout(
        "grid assign",
        &[
            uniform_entry(PARAMETERS),
            uniform_entry(PASS_PARAMETERS),
            storage_entry(ASSIGN_POSITIONS, true),
            storage_entry(SORT_KEYS, false),
        ],
    );
    (
        context.compute_pipeline("grid assign", module, "assign_cells", &assign_layout, &[]),
        context.bind_buffers(
            "grid assign",
            &assign_layout,
            &[
                (PARAMETERS, parameters),
                (PASS_PARAMETERS, pass),
                (ASSIGN_POSITIONS, positions),
                (SORT_KEYS, &sort.keys),
            ],
        ),
    )
}

/// The query's bind-group layout and its pipeline in each neighbour-pass mode.
fn query_passes(
    context: &GpuContext,
    module: &wgpu::ShaderModule,
) -> (wgpu::BindGroupLayout, [wgpu::ComputePipeline; 4]) {
    use binding::*;
    let query_layout = context.bind_group_layout(
        "grid query",
        &[
            uniform_entry(PARAMETERS),
            SlotTexture::layout_entry_of(RUN_START, wgpu::TextureFormat::R32Uint),
            storage_entry(SCRATCH_SLOTS, false),
            storage_entry(UNKEPT_QUERIES, false),
            SlotTexture::layout_entry_of(POSITION_TEXTURE, wgpu::TextureFormat::Rgba32Float),
        ]
        .into_iter()
        .chain(neighbour_pass::layout_entries())
        .collect::<Vec<_>>(),
    );
    let queries = NeighbourPass::ALL.map(|mode| {
        context.compute_pipeline(
            &format!("grid query {mode:?}"),
            module,
            "query",
            &query_layout,
            &[("MODE", mode as u32 as f64)],
        )
    });
    (query_layout, queries)
}

/// The gather pass: moves the particles into cell order.
fn gather_pass(
    context: &GpuContext,
    module: &wgpu::ShaderModule,
    [parameters, pass]: [&wgpu::Buffer; 2],
    sort: &CountingSort,
    old: [&wgpu::Buffer; 3],
    sorted: &[wgpu::Buffer; 3],
) -> (
    wgpu::ComputePipeline,
    wgpu::ComputePipeline,
    wgpu::BindGroup,
) {
    use binding::*;
    let gather_layout = context.bind_group_layout(
        "grid gather",
        &[
            uniform_entry(PARAMETERS),
            uniform_entry(PASS_PARAMETERS),
            storage_entry(SORTED_SLOTS, true),
            storage_entry(OLD_POSITIONS, true),
            storage_entry(OLD_VELOCITIES, true),
            storage_entry(OLD_IDS, true),
            storage_entry(NEW_POSITIONS, false),
            storage_entry(NEW_VELOCITIES, false),
            storage_entry(NEW_IDS, false),
        ],
    );
    let search_gather = context.compute_pipeline(
        "grid gather for a search",
        module,
        "gather",
        &gather_layout,
        &[("GATHER_VELOCITIES", 0.0)],
    );
    (
        context.compute_pipeline("grid gather", module, "gather", &gather_layout, &[]),
        search_gather,
        context.bind_buffers(
            "grid gather",
            &gather_layout,
            &[
                (PARAMETERS, parameters),
                (PASS_PARAMETERS, pass),
                (SORTED_SLOTS, &sort.sorted),
                (OLD_POSITIONS, old[0]),
                (OLD_VELOCITIES, old[1]),
                (OLD_IDS, old[2]),
                (NEW_POSITIONS, &sorted[0]),
                (NEW_VELOCITIES, &sorted[1]),
                (NEW_IDS, &sorted[2]),
            ],
        ),
    )
}
