//! Stackless traversal (Section 3.2), the Rust side of `shaders/quadtree_traverse.wgsl`: one
//! invocation per particle follows hit and miss links from the root, counting every node it
//! visits, and hands every leaf it reaches to the shared per-neighbour pass of
//! [`crate::gpu::neighbour_pass`]. One shader serves four pipelines, chosen by that pass's
//! `MODE` override: the count and fill passes of CSR neighbour lists (for checks), the density
//! pass and the force pass of the SPH step. The walk is the shared one of
//! `shaders/tree_walk.wgsl`; [`eval_cpu`] is list mode on the CPU, through the CPU twin of that
//! walk, the reference the GPU traversal is tested against.

use crate::gpu::context::{GpuContext, PassTimer, dispatch_size, storage_entry, uniform_entry};
use crate::gpu::neighbour_pass::{self, NeighbourPassParameters};
use crate::gpu::shader::{NEIGHBOUR_PASS, NeighbourPass, Shader, TREE_WALK};
use crate::gpu::slot_texture::SlotTexture;
use crate::tree::{ABSOLUTE_PADDING_STEPS, SphereTree, TraversalAction, sphere_overlaps};

/// `shaders/quadtree_traverse.wgsl`, after the shared walk and the shared neighbour pass.
pub const SHADER: Shader = Shader {
    file: "quadtree_traverse.wgsl",
    body: include_str!("../../../shaders/quadtree_traverse.wgsl"),
    libraries: &[TREE_WALK, NEIGHBOUR_PASS],
};

/// Mirrors `TraverseParameters` in `shaders/quadtree_traverse.wgsl`: what the walk needs
/// beyond the neighbour pass's uniform.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TraverseParameters {
    /// First leaf in the node array.
    pub leaf_base: u32,
    /// Absolute slack of the internal overlap test (four lattice steps).
    pub reach_padding: f32,
    /// Neighbours per query the count pass keeps in the kept slots (0: none).
    pub kept_capacity: u32,
    /// 1 when the fill leaves out the queries whose lists the count pass kept, which the lists
    /// by id read where they lie; 0 when it writes every list.
    pub fill_skips_kept: u32,
}

impl TraverseParameters {
    /// The walk of a tree whose leaves begin at `leaf_base`, over positions on a lattice of
    /// spacing `lattice_spacing`.
    pub fn new(leaf_base: u32, lattice_spacing: f32) -> Self {
        Self {
            leaf_base,
            reach_padding: ABSOLUTE_PADDING_STEPS * lattice_spacing,
            kept_capacity: 0,
            fill_skips_kept: 0,
        }
    }
}

/// Binding indices of the traversal's own buffers and textures (the neighbour pass's are
/// [`neighbour_pass::binding`]).
pub mod binding {
    /// `parameters`, uniform.
    pub const PARAMETERS: u32 = 0;
    /// `node_texture`, the node spheres (read-only storage texture, a texel a node).
    pub const NODE_TEXTURE: u32 = 1;
    /// `hit_link_texture`, the hit links (likewise).
    pub const HIT_LINK_TEXTURE: u32 = 2;
    /// `miss_link_texture`, the miss links (likewise).
    pub const MISS_LINK_TEXTURE: u32 = 3;
    /// `kept_slots`, the lists the count pass keeps.
    pub const KEPT_SLOTS: u32 = 4;
    /// `position_texture`, the positions by slot (a texel a slot).
    pub const POSITION_TEXTURE: u32 = 5;
}

/// The four traversal pipelines, sharing one bind-group layout.
pub struct TraversePipelines {
    /// The layout every traversal bind group uses.
    pub bind_group_layout: wgpu::BindGroupLayout,
    pipelines: [wgpu::ComputePipeline; 4],
}

impl TraversePipelines {
    /// Compiles the four pipelines.
    pub fn new(context: &GpuContext) -> Self {
        use wgpu::TextureFormat::{R32Uint, Rgba32Float};
        let bind_group_layout = context.bind_group_layout(
            "quadtree traverse",
            &[
                uniform_entry(binding::PARAMETERS),
                SlotTexture::layout_entry_of(binding::NODE_TEXTURE, Rgba32Float),
                SlotTexture::layout_entry_of(binding::HIT_LINK_TEXTURE, R32Uint),
                SlotTexture::layout_entry_of(binding::MISS_LINK_TEXTURE, R32Uint),
                storage_entry(binding::KEPT_SLOTS, false),
                SlotTexture::layout_entry_of(binding::POSITION_TEXTURE, Rgba32Float),
            ]
            .into_iter()
            .chain(neighbour_pass::layout_entries())
            .collect::<Vec<_>>(),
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
    (parameters, pass): (&TraverseParameters, &NeighbourPassParameters),
    query: u32,
) -> (Vec<u32>, u32) {
    let p = positions_by_slot[query as usize];
    let mut found = Vec::new();
    let visited = tree.links.walk(|node| {
        if node < parameters.leaf_base {
            let overlaps = sphere_overlaps(
                tree.nodes[node as usize],
                p,
                pass.support_radius,
                parameters.reach_padding,
            );
            return if overlaps {
                TraversalAction::Descend
            } else {
                TraversalAction::Skip
            };
        }
        let slot = node - parameters.leaf_base;
        if slot < pass.particle_count
            && slot != query
            && crate::neighbours::are_neighbours(
                p,
                positions_by_slot[slot as usize],
                pass.radius_squared,
            )
        {
            found.push(slot);
        }
        TraversalAction::Skip
    });
    (found, visited)
}
