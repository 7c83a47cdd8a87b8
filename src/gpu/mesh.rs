//! Obstacles on the GPU, the Rust side of `shaders/mesh.wgsl`: per obstacle, the world-space
//! vertices (uploaded each step from the rigid pose; nothing is read back), the mesh tree's
//! leaf pass and the particle tree's reductions, and the collision pass over every particle,
//! which walks the mesh tree by the shared `shaders/tree_walk.wgsl`.

use std::sync::Arc;

use crate::gpu::context::{GpuContext, dispatch_size, storage_entry, uniform_entry};
use crate::gpu::quadtree::TreeBuild;
use crate::gpu::shader::{Shader, TREE_WALK};
use crate::mesh::collide::EDGE_SLACK;
use crate::mesh::{Obstacle, PUSH_FRACTION};
use crate::sph::SphParameters;
use crate::tree::ABSOLUTE_PADDING_STEPS;

/// `shaders/mesh.wgsl`, after the shared walk.
pub const SHADER: Shader = Shader {
    file: "mesh.wgsl",
    body: include_str!("../../shaders/mesh.wgsl"),
    libraries: &[TREE_WALK],
};

/// Mirrors `MeshParameters` in `shaders/mesh.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MeshParameters {
    /// Active particles.
    pub particle_count: u32,
    /// First leaf of the mesh tree.
    pub leaf_base: u32,
    /// Vertex rows.
    pub rows: u32,
    /// Vertex columns.
    pub columns: u32,
    /// Slots of the block image.
    pub slot_count: u32,
    /// 1 adds this obstacle's visits to the previous obstacles'.
    pub accumulate: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// `1 / q`, exact: the snap multiplies by it (WGSL division need not be exact).
    pub inverse_lattice_spacing: f32,
    /// Absolute padding of spheres and overlap tests.
    pub padding: f32,
    /// Push-out distance after a hit.
    pub push: f32,
    /// Wall restitution.
    pub restitution: f32,
    /// Lattice spacing `q`.
    pub lattice_spacing: f32,
    /// Rows of `R_after R_beforeᵀ`, which carries a previous position along with the mesh.
    pub carry: [[f32; 4]; 3],
    /// Centre before the step.
    pub centre_before: [f32; 4],
    /// Centre after the step.
    pub centre_after: [f32; 4],
    /// Translation velocity.
    pub velocity: [f32; 4],
    /// Angular velocity.
    pub angular_velocity: [f32; 4],
    /// Tank low corner.
    pub tank_min: [f32; 4],
    /// Tank high corner.
    pub tank_max: [f32; 4],
}

/// Binding indices of `shaders/mesh.wgsl`.
pub mod binding {
    /// `parameters`, uniform.
    pub const PARAMETERS: u32 = 0;
    /// World vertices, read only.
    pub const VERTICES: u32 = 1;
    /// Mesh-tree nodes.
    pub const NODES: u32 = 2;
    /// Hit links.
    pub const HIT_LINKS: u32 = 3;
    /// Miss links.
    pub const MISS_LINKS: u32 = 4;
    /// Positions before the step, by slot.
    pub const PREVIOUS: u32 = 5;
    /// Positions, updated.
    pub const POSITIONS: u32 = 6;
    /// Velocities, updated.
    pub const VELOCITIES: u32 = 7;
    /// Mesh-tree nodes visited per particle.
    pub const VISITS: u32 = 8;
    /// Nearest hit per particle: normal and `t` (−1: none).
    pub const HITS: u32 = 9;
}

/// One obstacle's buffers and pipelines.
pub struct GpuObstacle {
    obstacle: Obstacle,
    vertices: wgpu::Buffer,
    nodes: wgpu::Buffer,
    parameters: wgpu::Buffer,
    build: TreeBuild,
    leaves: wgpu::ComputePipeline,
    collide: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    template: MeshParameters,
}

/// The bindings of the mesh kernels: the uniform, the mesh's tree, and the particles.
fn mesh_bind_group_layout(context: &GpuContext) -> wgpu::BindGroupLayout {
    context.bind_group_layout(
        "mesh",
        &[
            uniform_entry(binding::PARAMETERS),
            storage_entry(binding::VERTICES, true),
            storage_entry(binding::NODES, false),
            storage_entry(binding::HIT_LINKS, true),
            storage_entry(binding::MISS_LINKS, true),
            storage_entry(binding::PREVIOUS, true),
            storage_entry(binding::POSITIONS, false),
            storage_entry(binding::VELOCITIES, false),
            storage_entry(binding::VISITS, false),
            storage_entry(binding::HITS, false),
        ],
    )
}

impl MeshParameters {
    /// The uniform of `obstacle` before its first pose: the image's layout, the SPH and
    /// lattice constants, its velocities, and the identity carry.
    fn first(
        obstacle: &Obstacle,
        particles: u32,
        parameters: &SphParameters,
        lattice_spacing: f32,
        accumulate: bool,
    ) -> Self {
        let layout = obstacle.layout;
        let image = &obstacle.image;
        let (low, high) = (parameters.tank_min, parameters.tank_max);
        MeshParameters {
            particle_count: particles,
            leaf_base: layout.leaf_base(),
            rows: image.rows as u32,
            columns: image.columns as u32,
            slot_count: layout.slots(),
            accumulate: accumulate as u32,
            _padding0: 0,
            inverse_lattice_spacing: 1.0 / lattice_spacing,
            padding: ABSOLUTE_PADDING_STEPS * lattice_spacing,
            push: PUSH_FRACTION * parameters.support_radius,
            restitution: parameters.wall_restitution,
            lattice_spacing,
            carry: [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0],
            ],
            centre_before: [0.0; 4],
            centre_after: [0.0; 4],
            velocity: [
                obstacle.velocity[0],
                obstacle.velocity[1],
                obstacle.velocity[2],
                0.0,
            ],
            angular_velocity: [
                obstacle.angular_velocity[0],
                obstacle.angular_velocity[1],
                obstacle.angular_velocity[2],
                0.0,
            ],
            tank_min: [low[0], low[1], low[2], 0.0],
            tank_max: [high[0], high[1], high[2], 0.0],
        }
    }
}

impl GpuObstacle {
    /// Buffers for `obstacle` colliding with the particles in `positions`/`velocities`;
    /// `previous` holds the positions before each step, `visits` receives per-particle counts
    /// and `hits` each particle's nearest hit (normal, `t`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        context: &Arc<GpuContext>,
        obstacle: &Obstacle,
        particles: u32,
        parameters: &SphParameters,
        lattice_spacing: f32,
        previous: &wgpu::Buffer,
        positions: &wgpu::Buffer,
        velocities: &wgpu::Buffer,
        visits: &wgpu::Buffer,
        hits: &wgpu::Buffer,
        accumulate: bool,
    ) -> Self {
        let layout = obstacle.layout;
        let image = &obstacle.image;
        let vertices = context.zeroed_buffer::<[f32; 4]>("mesh vertices", image.vertices.len());
        let nodes = context.zeroed_buffer::<[f32; 4]>("mesh nodes", layout.node_count() as usize);
        let hit = context.storage_buffer("mesh hit links", &obstacle.links.hit);
        let miss = context.storage_buffer("mesh miss links", &obstacle.links.miss);
        let build = TreeBuild::new(context, &layout, lattice_spacing, &vertices, &nodes);
        let bind_group_layout = mesh_bind_group_layout(context);
        let module = context.shader(&SHADER);
        let constants = [("EDGE_SLACK", EDGE_SLACK as f64)];
        let leaves = context.compute_pipeline(
            "mesh leaves",
            &module,
            "mesh_leaves",
            &bind_group_layout,
            &constants,
        );
        let collide = context.compute_pipeline(
            "mesh collide",
            &module,
            "collide",
            &bind_group_layout,
            &constants,
        );
        let template =
            MeshParameters::first(obstacle, particles, parameters, lattice_spacing, accumulate);
        let uniform = context.uniform_buffer("mesh parameters", &template);
        let entries = [
            (binding::PARAMETERS, &uniform),
            (binding::VERTICES, &vertices),
            (binding::NODES, &nodes),
            (binding::HIT_LINKS, &hit),
            (binding::MISS_LINKS, &miss),
            (binding::PREVIOUS, previous),
            (binding::POSITIONS, positions),
            (binding::VELOCITIES, velocities),
            (binding::VISITS, visits),
            (binding::HITS, hits),
        ];
        let group = context.bind_buffers("mesh", &bind_group_layout, &entries);
        Self {
            obstacle: obstacle.clone(),
            vertices,
            nodes,
            parameters: uniform,
            build,
            leaves,
            collide,
            group,
            template,
        }
    }

    /// Uploads the pose of the step from `t0` to `t1` (vertices at `t1`); call before the
    /// submission that encodes [`Self::encode`].
    pub fn prepare(&self, context: &GpuContext, t0: f64, t1: f64) {
        let (before, after) = (self.obstacle.pose(t0), self.obstacle.pose(t1));
        context.write_vectors(&self.vertices, &self.obstacle.world_vertices(t1));
        // R_after · R_beforeᵀ, row by row.
        let carry: [[f32; 4]; 3] = std::array::from_fn(|i| {
            let row: [f32; 3] = std::array::from_fn(|j| {
                (0..3)
                    .map(|k| after.rotation[i][k] * before.rotation[j][k])
                    .sum()
            });
            [row[0], row[1], row[2], 0.0]
        });
        let parameters = MeshParameters {
            carry,
            centre_before: [before.centre[0], before.centre[1], before.centre[2], 0.0],
            centre_after: [after.centre[0], after.centre[1], after.centre[2], 0.0],
            ..self.template
        };
        context
            .queue
            .write_buffer(&self.parameters, 0, bytemuck::bytes_of(&parameters));
    }

    /// The mesh-tree nodes, for structural checks.
    pub fn nodes_buffer(&self) -> &wgpu::Buffer {
        &self.nodes
    }

    /// Records the mesh tree's build and the collision pass.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("mesh leaves"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.leaves);
            pass.set_bind_group(0, &self.group, &[]);
            let (x, y) = dispatch_size(self.template.slot_count);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.build.encode_reductions(encoder);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mesh collide"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.collide);
        pass.set_bind_group(0, &self.group, &[]);
        let (x, y) = dispatch_size(self.template.particle_count);
        pass.dispatch_workgroups(x, y, 1);
    }
}
