//! Stackless traversal (Section 3.2), the Rust side of `shaders/quadtree_traverse.wgsl`: one
//! invocation per particle follows hit and miss links from the root, counting every node it
//! visits. One shader serves four pipelines, chosen by the `MODE` override constant: the count
//! and fill passes of CSR neighbour lists (for checks), the density pass and the force pass of
//! the SPH step. The walk is the
//! shared one of `shaders/tree_walk.wgsl`; [`eval_cpu`] is list mode on the CPU, through the
//! CPU twin of that walk, the reference the GPU traversal is tested against.

use crate::gpu::context::{GpuContext, PassTimer, dispatch_size, storage_entry, uniform_entry};
use crate::gpu::shader::{NeighbourPass, SPH_PAIR, Shader, TREE_WALK};
use crate::sph::{Kernels, SphParameters, WallModel};

/// A 3-vector as a WGSL `vec4`, `w` zero.
pub fn four(v: [f32; 3]) -> [f32; 4] {
    [v[0], v[1], v[2], 0.0]
}
use crate::tree::{ABSOLUTE_PADDING_STEPS, SphereTree, TraversalAction, sphere_overlaps};

/// `shaders/quadtree_traverse.wgsl`, after the shared walk.
pub const SHADER: Shader = Shader {
    file: "quadtree_traverse.wgsl",
    body: include_str!("../../../shaders/quadtree_traverse.wgsl"),
    libraries: &[TREE_WALK, SPH_PAIR],
};

/// Mirrors `TraverseParameters` in `shaders/quadtree_traverse.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TraverseParameters {
    /// Active particles.
    pub particle_count: u32,
    /// First leaf in the node array.
    pub leaf_base: u32,
    /// First query slot of the dispatch (fill passes run a batch of queries at a time).
    pub batch_first: u32,
    /// 1 when negative pressures are raised to zero.
    pub clamp_negative_pressure: u32,
    /// `h`.
    pub support_radius: f32,
    /// `h²` as the same f32 bits every finder uses.
    pub radius_squared: f32,
    /// Absolute slack of the internal overlap test (four lattice steps).
    pub reach_padding: f32,
    /// Particle mass.
    pub particle_mass: f32,
    /// `315 / (64 π h⁹)`.
    pub poly6: f32,
    /// `45 / (π h⁶)`.
    pub spiky_gradient: f32,
    /// `45 / (π h⁶)`.
    pub viscosity_laplacian: f32,
    /// `μ`.
    pub viscosity: f32,
    /// `ρ0`.
    pub rest_density: f32,
    /// `k`.
    pub gas_stiffness: f32,
    /// One past the last query slot of the dispatch.
    pub batch_end: u32,
    /// The CSR offset of the batch's first list: where the fill pass's buffer begins.
    pub list_base: u32,
    /// Gravity, `w` unused.
    pub gravity: [f32; 4],
    /// 1 for the mirror walls, 0 for the clamp alone.
    pub walls: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding2: u32,
    /// Tank low corner, `w` unused.
    pub tank_min: [f32; 4],
    /// Tank high corner, `w` unused.
    pub tank_max: [f32; 4],
}

impl TraverseParameters {
    /// Parameters for a search of radius `h` only (no SPH).
    pub fn search(
        particle_count: u32,
        leaf_base: u32,
        support_radius: f32,
        lattice_spacing: f32,
    ) -> Self {
        Self {
            particle_count,
            leaf_base,
            batch_first: 0,
            clamp_negative_pressure: 0,
            support_radius,
            radius_squared: crate::lattice::radius_squared(support_radius),
            reach_padding: ABSOLUTE_PADDING_STEPS * lattice_spacing,
            particle_mass: 0.0,
            poly6: 0.0,
            spiky_gradient: 0.0,
            viscosity_laplacian: 0.0,
            viscosity: 0.0,
            rest_density: 0.0,
            gas_stiffness: 0.0,
            batch_end: particle_count,
            list_base: 0,
            gravity: [0.0; 4],
            walls: 0,
            _padding0: 0,
            _padding1: 0,
            _padding2: 0,
            tank_min: [0.0; 4],
            tank_max: [0.0; 4],
        }
    }

    /// Parameters for the SPH passes.
    pub fn sph(
        particle_count: u32,
        leaf_base: u32,
        parameters: &SphParameters,
        lattice_spacing: f32,
    ) -> Self {
        let kernels = Kernels::new(parameters.support_radius);
        let g = parameters.gravity;
        Self {
            particle_mass: parameters.particle_mass,
            poly6: kernels.poly6,
            spiky_gradient: kernels.spiky_gradient,
            viscosity_laplacian: kernels.viscosity_laplacian,
            viscosity: parameters.viscosity,
            rest_density: parameters.rest_density,
            gas_stiffness: parameters.gas_stiffness,
            clamp_negative_pressure: parameters.clamp_negative_pressure as u32,
            gravity: [g[0], g[1], g[2], 0.0],
            walls: (parameters.walls == WallModel::Mirror) as u32,
            tank_min: four(parameters.tank_min),
            tank_max: four(parameters.tank_max),
            ..Self::search(
                particle_count,
                leaf_base,
                parameters.support_radius,
                lattice_spacing,
            )
        }
    }
}

/// Binding indices of the traversal shader.
pub mod binding {
    /// `parameters`, uniform.
    pub const PARAMETERS: u32 = 0;
    /// `positions` by slot, read only.
    pub const POSITIONS: u32 = 1;
    /// `velocities` by slot, read only.
    pub const VELOCITIES: u32 = 2;
    /// `nodes`, read only.
    pub const NODES: u32 = 3;
    /// `hit_links`, read only.
    pub const HIT_LINKS: u32 = 4;
    /// `miss_links`, read only.
    pub const MISS_LINKS: u32 = 5;
    /// `visits` per query slot, written.
    pub const VISITS: u32 = 6;
    /// `neighbour_counts` per query slot, written by the count and density passes.
    pub const NEIGHBOUR_COUNTS: u32 = 7;
    /// `neighbour_slots`, one batch of CSR lists, written by the fill pass.
    pub const NEIGHBOUR_SLOTS: u32 = 8;
    /// `density` per slot: written by the density pass, read by the force pass.
    pub const DENSITY: u32 = 9;
    /// `acceleration` per slot, written by the force pass.
    pub const ACCELERATION: u32 = 10;
    /// `neighbour_offsets`, the scanned counts (CSR offsets), read by the fill pass.
    pub const NEIGHBOUR_OFFSETS: u32 = 11;
}

/// The four traversal pipelines, sharing one bind-group layout.
pub struct TraversePipelines {
    /// The layout every traversal bind group uses.
    pub bind_group_layout: wgpu::BindGroupLayout,
    pipelines: [wgpu::ComputePipeline; 4],
}

impl TraversePipelines {
    /// Compiles the three pipelines.
    pub fn new(context: &GpuContext) -> Self {
        let bind_group_layout = context.bind_group_layout(
            "quadtree traverse",
            &[
                uniform_entry(binding::PARAMETERS),
                storage_entry(binding::POSITIONS, true),
                storage_entry(binding::VELOCITIES, true),
                storage_entry(binding::NODES, true),
                storage_entry(binding::HIT_LINKS, true),
                storage_entry(binding::MISS_LINKS, true),
                storage_entry(binding::VISITS, false),
                storage_entry(binding::NEIGHBOUR_COUNTS, false),
                storage_entry(binding::NEIGHBOUR_SLOTS, false),
                storage_entry(binding::DENSITY, false),
                storage_entry(binding::ACCELERATION, false),
                storage_entry(binding::NEIGHBOUR_OFFSETS, true),
            ],
        );
        let module = context.shader(&SHADER);
        let pipelines = NeighbourPass::ALL.map(|mode| {
            context.compute_pipeline(
                &format!("quadtree traverse {mode:?}"),
                &module,
                "traverse",
                &bind_group_layout,
                &[("MODE", mode as u32 as f64)],
            )
        });
        Self {
            bind_group_layout,
            pipelines,
        }
    }

    /// Records one traversal of `queries` query slots (from the parameters' `batch_first`).
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        mode: NeighbourPass,
        group: &wgpu::BindGroup,
        queries: u32,
        timer: Option<(&PassTimer, u32)>,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("quadtree traverse"),
            timestamp_writes: timer.map(|(timer, span)| timer.writes(span, true, true)),
        });
        pass.set_pipeline(&self.pipelines[mode as usize]);
        pass.set_bind_group(0, group, &[]);
        let (x, y) = dispatch_size(queries);
        pass.dispatch_workgroups(x, y, 1);
    }
}

/// The CPU reference of one traversal in list mode: the neighbour slots of `query` in
/// traversal order and the number of nodes visited, by the same walk and the same tests.
pub fn eval_cpu(
    tree: &SphereTree,
    positions_by_slot: &[[f32; 3]],
    parameters: &TraverseParameters,
    query: u32,
) -> (Vec<u32>, u32) {
    let p = positions_by_slot[query as usize];
    let mut found = Vec::new();
    let visited = tree.links.walk(|node| {
        if node < parameters.leaf_base {
            let overlaps = sphere_overlaps(
                tree.nodes[node as usize],
                p,
                parameters.support_radius,
                parameters.reach_padding,
            );
            return if overlaps {
                TraversalAction::Descend
            } else {
                TraversalAction::Skip
            };
        }
        let slot = node - parameters.leaf_base;
        if slot < parameters.particle_count
            && slot != query
            && crate::neighbours::are_neighbours(
                p,
                positions_by_slot[slot as usize],
                parameters.radius_squared,
            )
        {
            found.push(slot);
        }
        TraversalAction::Skip
    });
    (found, visited)
}
