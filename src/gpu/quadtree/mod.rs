//! The paper's bounding-sphere quadtree on the GPU (docs/design.md contract 3): buffers for one
//! particle image, built every step by reduction ([`build`]) and traversed without a stack by
//! the precomputed hit and miss links of [`crate::tree`] ([`traverse`]). [`Quadtree`] owns the
//! buffers; the finder and the GPU SPH step drive it; tests read it back and run
//! [`crate::tree::SphereTree`]'s structural check on it.

pub mod build;
pub mod traverse;

use std::sync::Arc;

pub use build::TreeBuild;
pub use traverse::{TraverseParameters, TraversePipelines};

use crate::error::Error;
use crate::gpu::clock::SearchClock;
use crate::gpu::context::{GpuContext, PassTimer};
use crate::gpu::lists::{self, Batch, ListBuffers, ListPasses};
use crate::gpu::neighbour_pass::{NeighbourPassParameters, PassBuffers};
use crate::gpu::particles::ParticleBuffers;
use crate::gpu::shader::NeighbourPass;
use crate::gpu::slot_texture::SlotTexture;
use crate::neighbours::NeighbourLists;
use crate::tree::{ImageLayout, Links, Visits};

/// The GPU buffers and pipelines of one particle image and its tree.
pub struct Quadtree {
    context: Arc<GpuContext>,
    /// The finder or solver it serves, named in every error.
    finder: &'static str,
    /// The image's sizes.
    pub layout: ImageLayout,
    /// Lattice spacing `q` of the positions.
    pub lattice_spacing: f32,
    /// The image's particles by slot (nodes visited as visits).
    pub particles: ParticleBuffers,
    /// Node spheres, root first.
    pub nodes: wgpu::Buffer,
    /// Hit links, like the node array.
    pub hit_links: wgpu::Buffer,
    /// Miss links, like the node array.
    pub miss_links: wgpu::Buffer,
    /// The copies the traversal reads (src/gpu/slot_texture.rs): the positions by slot and
    /// the nodes, copied after every build, and the hit and miss links, copied once.
    position_texture: SlotTexture,
    node_texture: SlotTexture,
    link_textures: [SlotTexture; 2],
    /// The neighbour pass's uniform and list buffers.
    pass: PassBuffers,
    /// The walk's uniform as last written to `parameters_buffer`.
    parameters: TraverseParameters,
    parameters_buffer: wgpu::Buffer,
    /// Up to `parameters.kept_capacity` neighbour slots of each query, kept by the count pass
    /// for the lists by id; one word until the first list search makes it.
    kept: wgpu::Buffer,
    build: TreeBuild,
    pipelines: TraversePipelines,
    /// Always present once built; rebuilt when list mode gets or grows its buffers.
    bind_group: Option<wgpu::BindGroup>,
}

impl Quadtree {
    /// Allocates the buffers of `layout`, uploads its links and compiles the pipelines, the
    /// neighbour pass set to `pass`; errors name `finder`.
    pub fn new(
        context: Arc<GpuContext>,
        finder: &'static str,
        layout: ImageLayout,
        lattice_spacing: f32,
        pass: NeighbourPassParameters,
    ) -> Result<Self, Error> {
        let slots = layout.slots() as usize;
        let nodes = layout.node_count() as usize;
        for (what, bytes) in Self::largest_buffers(&layout) {
            context.check_binding_size(finder, what, bytes)?;
        }
        let links = Links::new(&layout);
        let particles = ParticleBuffers::new(&context, &vec![u32::MAX; slots]);
        let node_buffer = context.zeroed_buffer::<[f32; 4]>("nodes", nodes);
        let build = TreeBuild::new(
            &context,
            &layout,
            lattice_spacing,
            &particles.positions,
            &node_buffer,
        );
        let pipelines = TraversePipelines::new(&context);
        let parameters = TraverseParameters::new(layout.leaf_base(), lattice_spacing);
        let parameters_buffer = context.uniform_buffer("traverse parameters", &parameters);
        use wgpu::TextureFormat::{R32Uint, Rgba32Float};
        let texture = |label, format, texels: usize| {
            SlotTexture::new(&context, finder, label, format, texels as u32)
        };
        let mut tree = Self {
            position_texture: texture("quadtree position texture", Rgba32Float, slots)?,
            node_texture: texture("quadtree node texture", Rgba32Float, nodes)?,
            link_textures: [
                texture("quadtree hit link texture", R32Uint, nodes)?,
                texture("quadtree miss link texture", R32Uint, nodes)?,
            ],
            hit_links: context.storage_buffer("hit links", &links.hit),
            miss_links: context.storage_buffer("miss links", &links.miss),
            pass: PassBuffers::new(&context, pass),
            parameters,
            parameters_buffer,
            kept: context.zeroed_buffer::<u32>("quadtree kept lists", 1),
            bind_group: None,
            particles,
            nodes: node_buffer,
            build,
            pipelines,
            layout,
            lattice_spacing,
            context,
            finder,
        };
        tree.bind();
        // The links never change: copied into their textures once, before any traversal.
        let mut encoder = tree
            .context
            .device
            .create_command_encoder(&Default::default());
        tree.link_textures[0].encode_copy(&mut encoder, &tree.hit_links);
        tree.link_textures[1].encode_copy(&mut encoder, &tree.miss_links);
        tree.context.submit(finder, encoder, false)?;
        Ok(tree)
    }

    /// The largest buffers an image of `layout` needs, each of which must fit one storage
    /// binding: what can be checked before any work.
    pub fn largest_buffers(layout: &ImageLayout) -> [(&'static str, u64); 2] {
        let vec4 = size_of::<[f32; 4]>() as u64;
        [
            ("the node array", layout.node_count() as u64 * vec4),
            ("the positions by slot", layout.slots() as u64 * vec4),
        ]
    }

    /// Builds the traversal bind group over the current buffers.
    fn bind(&mut self) {
        use traverse::binding;
        let mut entries = self.pass.entries(&self.particles);
        entries.extend([
            (binding::PARAMETERS, &self.parameters_buffer),
            (binding::KEPT_SLOTS, &self.kept),
        ]);
        let textures = vec![
            self.node_texture.entry(binding::NODE_TEXTURE),
            self.link_textures[0].entry(binding::HIT_LINK_TEXTURE),
            self.link_textures[1].entry(binding::MISS_LINK_TEXTURE),
            self.position_texture.entry(binding::POSITION_TEXTURE),
        ];
        let layout = &self.pipelines.bind_group_layout;
        let group = self
            .context
            .bind_buffers_and("quadtree traverse", layout, &entries, textures);
        self.bind_group = Some(group);
    }

    fn write_parameters(&mut self, parameters: TraverseParameters) {
        self.parameters = parameters;
        let bytes = bytemuck::bytes_of(&self.parameters);
        self.context
            .queue
            .write_buffer(&self.parameters_buffer, 0, bytes);
    }

    /// Makes, before the first list search, the buffer of the lists the count pass keeps:
    /// [`lists::scratch_capacity`] slots a query, none where too few fit. A simulation that
    /// never asks for lists never pays for it.
    fn keep_lists(&mut self) {
        if self.parameters.kept_capacity != 0 {
            return;
        }
        let particles = self.layout.particles as u64;
        let capacity = lists::scratch_capacity(particles, self.context.largest_binding());
        if capacity == 0 {
            return;
        }
        let words = particles as usize * capacity as usize;
        self.kept = self
            .context
            .zeroed_buffer::<u32>("quadtree kept lists", words);
        self.write_parameters(TraverseParameters {
            kept_capacity: capacity,
            ..self.parameters
        });
        self.bind();
    }

    /// Replaces the neighbour pass's parameters (the search radius, the SPH constants); every
    /// pass but a list batch covers all particles.
    pub fn set_pass(&mut self, pass: NeighbourPassParameters) {
        self.pass.set(&self.context, pass);
    }

    /// The neighbour pass's parameters as last set.
    pub fn pass_parameters(&self) -> &NeighbourPassParameters {
        self.pass.parameters()
    }

    /// Uploads positions by slot (slots past the particles stay as they are: inactive).
    pub fn upload_positions(&self, by_slot: &[[f32; 3]]) {
        self.context
            .write_vectors(&self.particles.positions, by_slot);
    }

    /// Uploads velocities by slot.
    pub fn upload_velocities(&self, by_slot: &[[f32; 3]]) {
        self.context
            .write_vectors(&self.particles.velocities, by_slot);
    }

    /// Uploads the id of each active slot.
    pub fn upload_ids(&self, id_of_slot: &[u32]) {
        self.context
            .queue
            .write_buffer(&self.particles.ids, 0, bytemuck::cast_slice(id_of_slot));
    }

    /// The id in each active slot, as on the GPU.
    pub fn read_ids(&self) -> Result<Vec<u32>, Error> {
        self.context.read_buffer(
            self.finder,
            &self.particles.ids,
            self.layout.particles as usize,
        )
    }

    /// Velocities by slot, as on the GPU.
    pub fn read_velocities(&self) -> Result<Vec<[f32; 3]>, Error> {
        self.context.read_vectors(
            self.finder,
            &self.particles.velocities,
            self.layout.particles as usize,
        )
    }

    /// Records the tree build and the copies of the positions and nodes it read and wrote into
    /// the traversal's textures (timed as span `span` with a timer, closed by an empty pass
    /// after the copies).
    pub fn encode_build(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<(&PassTimer, u32)>,
    ) {
        self.build.encode(encoder, timer);
        self.position_texture
            .encode_copy(encoder, &self.particles.positions);
        self.node_texture.encode_copy(encoder, &self.nodes);
        let _ = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("quadtree built"),
            timestamp_writes: timer.map(|(timer, span)| timer.writes(span, false, true)),
        });
    }

    /// Records one traversal of the parameters' batch of query slots (every active particle
    /// but in a list batch) in `mode` (timed with a timer).
    pub fn encode_traverse(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        mode: NeighbourPass,
        timer: Option<(&PassTimer, u32)>,
    ) {
        let group = self.bind_group.as_ref().expect("bound in new");
        let queries = self.pass.queries();
        self.pipelines.encode(encoder, mode, group, queries, timer);
    }

    /// Builds the tree and writes every particle's neighbours as CSR lists by id, each
    /// sorted: a count pass, the GPU prefix sum of the counts, fill passes, each over as many
    /// queries as one storage binding holds the lists of, and the lists by id. Never
    /// truncated, never run twice.
    pub fn neighbour_lists(&mut self) -> Result<NeighbourLists, Error> {
        self.neighbour_lists_timed(None)
    }

    /// [`Quadtree::neighbour_lists`], each submission a span of `clock` (the build, count,
    /// scan, fill and lists by id on the device), added to what it holds since the caller
    /// restarted it.
    pub fn neighbour_lists_timed(
        &mut self,
        clock: Option<&mut SearchClock>,
    ) -> Result<NeighbourLists, Error> {
        let largest = self.context.largest_binding() / size_of::<u32>() as u64;
        self.keep_lists();
        lists::neighbour_lists(self, largest, clock)
    }

    /// [`Quadtree::neighbour_lists`] with fill batches of at most `largest` list entries
    /// (tests force many batches with a small one, whose slots the host maps to ids).
    pub fn neighbour_lists_in_batches(&mut self, largest: u64) -> Result<NeighbourLists, Error> {
        self.keep_lists();
        lists::neighbour_lists(self, largest, None)
    }

    /// Nodes visited per query in the last traversal.
    pub fn visit_statistics(&self) -> Result<Visits, Error> {
        Ok(Visits::from_counts(&self.read_visits()?))
    }

    /// Node spheres as built, root first.
    pub fn read_nodes(&self) -> Result<Vec<[f32; 4]>, Error> {
        self.context
            .read_buffer(self.finder, &self.nodes, self.layout.node_count() as usize)
    }

    /// The links as stored on the GPU.
    pub fn read_links(&self) -> Result<Links, Error> {
        let count = self.layout.node_count() as usize;
        Ok(Links {
            hit: self
                .context
                .read_buffer(self.finder, &self.hit_links, count)?,
            miss: self
                .context
                .read_buffer(self.finder, &self.miss_links, count)?,
        })
    }

    /// Nodes visited by each active slot's last traversal.
    pub fn read_visits(&self) -> Result<Vec<u32>, Error> {
        self.context.read_buffer(
            self.finder,
            &self.particles.visits,
            self.layout.particles as usize,
        )
    }

    /// Positions by slot, as on the GPU.
    pub fn read_positions(&self) -> Result<Vec<[f32; 3]>, Error> {
        self.image().read_positions()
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

impl Quadtree {
    /// What a re-ordering permutes: the particle image, without the tree.
    pub fn image(&self) -> ParticleImage<'_> {
        ParticleImage {
            particles: &self.particles,
            layout: self.layout,
            lattice_spacing: self.lattice_spacing,
            context: &self.context,
            finder: self.finder,
        }
    }
}

/// What a re-ordering reads and permutes (Section 3.3): the image's particle buffers, with its
/// layout, lattice spacing and device. The tree (nodes and links) is not part of it: the next
/// build remakes it from the permuted image.
#[derive(Clone, Copy)]
pub struct ParticleImage<'a> {
    /// The particle buffers by slot.
    pub particles: &'a ParticleBuffers,
    /// The image's sizes.
    pub layout: ImageLayout,
    /// Lattice spacing `q` of the positions.
    pub lattice_spacing: f32,
    context: &'a Arc<GpuContext>,
    finder: &'static str,
}

impl<'a> ParticleImage<'a> {
    /// The context.
    pub fn context(&self) -> &'a Arc<GpuContext> {
        self.context
    }

    /// The finder or solver name its errors carry.
    pub fn finder(&self) -> &'static str {
        self.finder
    }

    /// The active particles' positions, by slot.
    pub fn read_positions(&self) -> Result<Vec<[f32; 3]>, Error> {
        self.context.read_vectors(
            self.finder,
            &self.particles.positions,
            self.layout.particles as usize,
        )
    }
}

impl ListPasses for Quadtree {
    fn context(&self) -> Arc<GpuContext> {
        self.context.clone()
    }

    fn finder(&self) -> &'static str {
        self.finder
    }

    fn queries(&self) -> u32 {
        self.layout.particles
    }

    fn ids(&self) -> &wgpu::Buffer {
        &self.particles.ids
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
        self.encode_build(encoder, None);
    }

    fn structure_phase(&self) -> &'static str {
        "build"
    }

    fn encode_count(&self, encoder: &mut wgpu::CommandEncoder) {
        self.encode_traverse(encoder, NeighbourPass::Count, None);
    }

    fn counts(&self) -> &wgpu::Buffer {
        &self.particles.neighbour_counts
    }

    fn set_batch(&mut self, batch: Option<Batch>) {
        self.pass.set_batch(&self.context, batch);
    }

    fn encode_fill(&self, encoder: &mut wgpu::CommandEncoder) {
        self.encode_traverse(encoder, NeighbourPass::Lists, None);
    }

    fn kept_lists(&self) -> Option<(&wgpu::Buffer, u32)> {
        let capacity = self.parameters.kept_capacity;
        (capacity != 0).then_some((&self.kept, capacity))
    }

    fn set_fill_copies_kept(&mut self, copies: bool) {
        let skips = u32::from(self.parameters.kept_capacity != 0 && !copies);
        if self.parameters.fill_skips_kept != skips {
            self.write_parameters(TraverseParameters {
                fill_skips_kept: skips,
                ..self.parameters
            });
        }
    }
}
