//! The paper's bounding-sphere quadtree on the GPU (DESIGN.md contract 3): buffers for one
//! particle image, built every step by reduction ([`build`]) and traversed without a stack by
//! the precomputed hit and miss links of [`crate::tree`] ([`traverse`]). [`Quadtree`] owns the
//! buffers; the finder and the GPU SPH step drive it; tests read it back and run
//! [`crate::tree::SphereTree`]'s structural check on it.

pub mod build;
pub mod traverse;

use std::sync::Arc;

pub use build::TreeBuild;
pub use traverse::{TraverseMode, TraverseParameters, TraversePipelines};

use crate::error::Error;
use crate::gpu::context::{GpuContext, PassTimer};
use crate::tree::{ImageLayout, Links, Visits};

/// Neighbour slots written by a list-mode traversal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlotLists {
    /// Neighbours found per query slot.
    pub counts: Vec<u32>,
    /// `capacity` entries per query slot, the first `counts[s]` used.
    pub slots: Vec<u32>,
    /// Room per query slot.
    pub capacity: u32,
}

impl SlotLists {
    /// The neighbour slots of query slot `s`, in traversal order.
    pub fn of(&self, s: usize) -> &[u32] {
        let start = s * self.capacity as usize;
        &self.slots[start..start + self.counts[s] as usize]
    }
}

/// Room per particle that list mode starts with, on the first request for lists; it grows
/// when a particle has more. A tree that never makes lists (the SPH solver's) has none.
const INITIAL_CAPACITY: u32 = 64;

/// The GPU buffers and pipelines of one particle image and its tree.
pub struct Quadtree {
    context: Arc<GpuContext>,
    /// The finder or solver it serves, named in every error.
    finder: &'static str,
    /// The image's sizes.
    pub layout: ImageLayout,
    /// Lattice spacing `q` of the positions.
    pub lattice_spacing: f32,
    /// Positions by slot, `vec4` with `w` unused.
    pub positions: wgpu::Buffer,
    /// Velocities by slot, `vec4` with `w` unused.
    pub velocities: wgpu::Buffer,
    /// The stable id of the particle in each slot (`u32::MAX` for inactive slots); re-orderings
    /// move it with the particle.
    pub ids: wgpu::Buffer,
    /// Node spheres, root first.
    pub nodes: wgpu::Buffer,
    /// Hit links, like the node array.
    pub hit_links: wgpu::Buffer,
    /// Miss links, like the node array.
    pub miss_links: wgpu::Buffer,
    /// Nodes visited by each query slot's last traversal.
    pub visits: wgpu::Buffer,
    /// Densities by slot.
    pub density: wgpu::Buffer,
    /// Accelerations by slot, `vec4` with `w` unused.
    pub acceleration: wgpu::Buffer,
    neighbour_counts: wgpu::Buffer,
    neighbour_slots: wgpu::Buffer,
    capacity: u32,
    parameters: TraverseParameters,
    parameters_buffer: wgpu::Buffer,
    build: TreeBuild,
    pipelines: TraversePipelines,
    bind_group: wgpu::BindGroup,
}

/// The list-mode buffer: `capacity` slots per particle, refused past 32-bit indices or the
/// adapter's binding size.
fn slot_buffer(
    context: &GpuContext,
    finder: &'static str,
    particles: u32,
    capacity: u32,
) -> Result<wgpu::Buffer, Error> {
    let entries = particles.max(1) as u64 * capacity as u64;
    if entries > u32::MAX as u64 {
        return Err(Error::Finder {
            finder: finder.into(),
            reason: format!(
                "{capacity} neighbours for each of {particles} particles overflow 32-bit slot indices"
            ),
        });
    }
    context.check_binding_size(
        finder,
        "the neighbour-slot buffer",
        entries * size_of::<u32>() as u64,
    )?;
    Ok(context.zeroed_buffer::<u32>("neighbour slots", entries as usize))
}

/// The traversal bind group over `buffers`, in binding order (parameters, positions,
/// velocities, nodes, hit links, miss links, visits, neighbour counts, neighbour slots,
/// density, acceleration).
fn traverse_group(
    context: &GpuContext,
    pipelines: &TraversePipelines,
    buffers: [&wgpu::Buffer; 11],
) -> wgpu::BindGroup {
    use traverse::binding;
    let bindings = [
        binding::PARAMETERS,
        binding::POSITIONS,
        binding::VELOCITIES,
        binding::NODES,
        binding::HIT_LINKS,
        binding::MISS_LINKS,
        binding::VISITS,
        binding::NEIGHBOUR_COUNTS,
        binding::NEIGHBOUR_SLOTS,
        binding::DENSITY,
        binding::ACCELERATION,
    ];
    let entries: Vec<(u32, &wgpu::Buffer)> = bindings.into_iter().zip(buffers).collect();
    context.bind_buffers("quadtree traverse", &pipelines.bind_group_layout, &entries)
}

impl Quadtree {
    /// Allocates the buffers of `layout`, uploads its links and compiles the pipelines; errors
    /// name `finder`.
    pub fn new(
        context: Arc<GpuContext>,
        finder: &'static str,
        layout: ImageLayout,
        lattice_spacing: f32,
        parameters: TraverseParameters,
    ) -> Result<Self, Error> {
        let slots = layout.slots() as usize;
        let nodes = layout.node_count() as usize;
        context.check_binding_size(
            finder,
            "the node array",
            (nodes * size_of::<[f32; 4]>()) as u64,
        )?;
        let links = Links::new(&layout);
        let positions = context.zeroed_buffer::<[f32; 4]>("positions", slots);
        let node_buffer = context.zeroed_buffer::<[f32; 4]>("nodes", nodes);
        let build = TreeBuild::new(&context, &layout, lattice_spacing, &positions, &node_buffer);
        let pipelines = TraversePipelines::new(&context);
        // No list room until lists are asked for: the SPH passes only count and sum.
        let parameters = TraverseParameters {
            capacity: 0,
            ..parameters
        };
        let neighbour_slots = slot_buffer(&context, finder, layout.particles, 0)?;
        let parameters_buffer = context.uniform_buffer("traverse parameters", &parameters);
        let velocities = context.zeroed_buffer::<[f32; 4]>("velocities", slots);
        let hit_links = context.storage_buffer("hit links", &links.hit);
        let miss_links = context.storage_buffer("miss links", &links.miss);
        let visits = context.zeroed_buffer::<u32>("visits", slots);
        let density = context.zeroed_buffer::<f32>("density", slots);
        let acceleration = context.zeroed_buffer::<[f32; 4]>("acceleration", slots);
        let neighbour_counts = context.zeroed_buffer::<u32>("neighbour counts", slots);
        let bind_group = traverse_group(
            &context,
            &pipelines,
            [
                &parameters_buffer,
                &positions,
                &velocities,
                &node_buffer,
                &hit_links,
                &miss_links,
                &visits,
                &neighbour_counts,
                &neighbour_slots,
                &density,
                &acceleration,
            ],
        );
        Ok(Self {
            ids: context.storage_buffer("ids", &vec![u32::MAX; slots]),
            velocities,
            hit_links,
            miss_links,
            visits,
            density,
            acceleration,
            neighbour_counts,
            neighbour_slots,
            parameters_buffer,
            bind_group,
            capacity: 0,
            positions,
            nodes: node_buffer,
            build,
            pipelines,
            parameters,
            layout,
            lattice_spacing,
            context,
            finder,
        })
    }

    /// Makes room for `capacity` neighbours per particle in list mode and rebinds.
    fn allocate_lists(&mut self, capacity: u32) -> Result<(), Error> {
        self.neighbour_slots =
            slot_buffer(&self.context, self.finder, self.layout.particles, capacity)?;
        self.capacity = capacity;
        self.parameters.capacity = capacity;
        self.context.queue.write_buffer(
            &self.parameters_buffer,
            0,
            bytemuck::bytes_of(&self.parameters),
        );
        self.bind_group = traverse_group(
            &self.context,
            &self.pipelines,
            [
                &self.parameters_buffer,
                &self.positions,
                &self.velocities,
                &self.nodes,
                &self.hit_links,
                &self.miss_links,
                &self.visits,
                &self.neighbour_counts,
                &self.neighbour_slots,
                &self.density,
                &self.acceleration,
            ],
        );
        Ok(())
    }

    /// Replaces the traversal parameters (the capacity is kept).
    pub fn set_parameters(&mut self, parameters: TraverseParameters) {
        self.parameters = TraverseParameters {
            capacity: self.capacity,
            ..parameters
        };
        self.context.queue.write_buffer(
            &self.parameters_buffer,
            0,
            bytemuck::bytes_of(&self.parameters),
        );
    }

    /// Uploads positions by slot (slots past the particles stay as they are: inactive).
    pub fn upload_positions(&self, by_slot: &[[f32; 3]]) {
        let padded: Vec<[f32; 4]> = by_slot.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect();
        self.context
            .queue
            .write_buffer(&self.positions, 0, bytemuck::cast_slice(&padded));
    }

    /// Uploads velocities by slot.
    pub fn upload_velocities(&self, by_slot: &[[f32; 3]]) {
        let padded: Vec<[f32; 4]> = by_slot.iter().map(|v| [v[0], v[1], v[2], 0.0]).collect();
        self.context
            .queue
            .write_buffer(&self.velocities, 0, bytemuck::cast_slice(&padded));
    }

    /// Uploads the id of each active slot.
    pub fn upload_ids(&self, id_of_slot: &[u32]) {
        self.context
            .queue
            .write_buffer(&self.ids, 0, bytemuck::cast_slice(id_of_slot));
    }

    /// The id in each active slot, as on the GPU.
    pub fn read_ids(&self) -> Result<Vec<u32>, Error> {
        self.context
            .read_buffer(self.finder, &self.ids, self.layout.particles as usize)
    }

    /// Velocities by slot, as on the GPU.
    pub fn read_velocities(&self) -> Result<Vec<[f32; 3]>, Error> {
        let raw: Vec<[f32; 4]> = self.context.read_buffer(
            self.finder,
            &self.velocities,
            self.layout.particles as usize,
        )?;
        Ok(raw.into_iter().map(|v| [v[0], v[1], v[2]]).collect())
    }

    /// Neighbours found per query by the last list or density traversal.
    pub fn read_neighbour_counts(&self) -> Result<Vec<u32>, Error> {
        self.context.read_buffer(
            self.finder,
            &self.neighbour_counts,
            self.layout.particles as usize,
        )
    }

    /// Records the tree build (timed as span `span` with a timer).
    pub fn encode_build(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<(&PassTimer, u32)>,
    ) {
        self.build.encode(encoder, timer);
    }

    /// Records one traversal of every active particle in `mode` (timed with a timer).
    pub fn encode_traverse(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        mode: TraverseMode,
        timer: Option<(&PassTimer, u32)>,
    ) {
        self.pipelines.encode(
            encoder,
            mode,
            &self.bind_group,
            self.layout.particles,
            timer,
        );
    }

    /// Builds the tree and writes every particle's neighbour slots, growing the room per
    /// particle and running again when some particle has more neighbours: never truncated.
    pub fn neighbour_slots(&mut self) -> Result<SlotLists, Error> {
        let particles = self.layout.particles as usize;
        if self.capacity == 0 {
            self.allocate_lists(INITIAL_CAPACITY)?;
        }
        loop {
            let mut encoder = self
                .context
                .device
                .create_command_encoder(&Default::default());
            self.encode_build(&mut encoder, None);
            self.encode_traverse(&mut encoder, TraverseMode::Lists, None);
            self.context.submit_and_wait(self.finder, encoder)?;
            let counts: Vec<u32> =
                self.context
                    .read_buffer(self.finder, &self.neighbour_counts, particles)?;
            let most = counts.iter().copied().max().unwrap_or(0);
            if most > self.capacity {
                self.allocate_lists(most.next_power_of_two())?;
                continue;
            }
            let slots = self.context.read_buffer(
                self.finder,
                &self.neighbour_slots,
                particles * self.capacity as usize,
            )?;
            return Ok(SlotLists {
                counts,
                slots,
                capacity: self.capacity,
            });
        }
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
        self.context
            .read_buffer(self.finder, &self.visits, self.layout.particles as usize)
    }

    /// Positions by slot, as on the GPU.
    pub fn read_positions(&self) -> Result<Vec<[f32; 3]>, Error> {
        let raw: Vec<[f32; 4]> = self.context.read_buffer(
            self.finder,
            &self.positions,
            self.layout.particles as usize,
        )?;
        Ok(raw.into_iter().map(|p| [p[0], p[1], p[2]]).collect())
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
