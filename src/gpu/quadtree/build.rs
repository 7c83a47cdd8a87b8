//! Tree build by reduction (Section 3.1), the Rust side of `shaders/quadtree_build.wgsl`: a
//! leaf pass writes one sphere per slot (radius 0 at the particle, or inactive), then one
//! dispatch per level makes each parent's sphere enclose its four children's, padded as
//! [`crate::tree::reduce_levels`] describes. [`eval_cpu`] is the same arithmetic on the CPU,
//! the reference that the GPU build is tested against.

use crate::gpu::context::{GpuContext, PassTimer, dispatch_size, storage_entry, uniform_entry};
use crate::gpu::shader::Shader;
use crate::tree::{ABSOLUTE_PADDING_STEPS, INACTIVE, ImageLayout, RELATIVE_PADDING, reduce_levels};

/// `shaders/quadtree_build.wgsl`.
pub const SHADER: Shader = Shader {
    file: "quadtree_build.wgsl",
    body: include_str!("../../../shaders/quadtree_build.wgsl"),
    libraries: &[],
};

/// Mirrors `BuildParameters` in `shaders/quadtree_build.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BuildParameters {
    /// Active particles.
    pub particle_count: u32,
    /// Slots of the image.
    pub slot_count: u32,
    /// First node of the child level.
    pub child_base: u32,
    /// First node of the level written (the leaf base for the leaf pass).
    pub parent_base: u32,
    /// Nodes written by a reduction pass.
    pub parent_count: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding: u32,
    /// Added to every internal radius (4 lattice steps).
    pub absolute_padding: f32,
    /// Every internal radius is multiplied by `1 + relative_padding`.
    pub relative_padding: f32,
}

/// Binding indices of the build shader.
pub mod binding {
    /// `parameters`, uniform.
    pub const PARAMETERS: u32 = 0;
    /// `positions`, read only.
    pub const POSITIONS: u32 = 1;
    /// `nodes`, written.
    pub const NODES: u32 = 2;
}

/// The build pipelines and one bind group per pass, for one layout and one set of buffers.
pub struct TreeBuild {
    leaves: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
    /// Pass 0 is the leaf pass; pass `l` builds level `l`.
    passes: Vec<(wgpu::BindGroup, u32)>,
}

impl TreeBuild {
    /// Pipelines and bind groups building `nodes` from `positions`.
    pub fn new(
        context: &GpuContext,
        layout: &ImageLayout,
        lattice_spacing: f32,
        positions: &wgpu::Buffer,
        nodes: &wgpu::Buffer,
    ) -> Self {
        let bind_group_layout = context.bind_group_layout(
            "quadtree build",
            &[
                uniform_entry(binding::PARAMETERS),
                storage_entry(binding::POSITIONS, true),
                storage_entry(binding::NODES, false),
            ],
        );
        let module = context.shader(&SHADER);
        let leaves = context.compute_pipeline(
            "quadtree leaves",
            &module,
            "leaves",
            &bind_group_layout,
            &[],
        );
        let reduce = context.compute_pipeline(
            "quadtree reduce",
            &module,
            "reduce",
            &bind_group_layout,
            &[],
        );
        let passes = (0..=layout.levels)
            .map(|level| {
                let (parent_base, child_base, parent_count, invocations) = if level == 0 {
                    (layout.leaf_base(), 0, 0, layout.slots())
                } else {
                    let count = layout.level_size(level);
                    (
                        layout.level_base(level),
                        layout.level_base(level - 1),
                        count,
                        count,
                    )
                };
                let parameters = BuildParameters {
                    particle_count: layout.particles,
                    slot_count: layout.slots(),
                    child_base,
                    parent_base,
                    parent_count,
                    _padding: 0,
                    absolute_padding: ABSOLUTE_PADDING_STEPS * lattice_spacing,
                    relative_padding: RELATIVE_PADDING,
                };
                let uniform = context.uniform_buffer("quadtree build parameters", &parameters);
                let group = context.bind_buffers(
                    "quadtree build",
                    &bind_group_layout,
                    &[
                        (binding::PARAMETERS, &uniform),
                        (binding::POSITIONS, positions),
                        (binding::NODES, nodes),
                    ],
                );
                (group, invocations)
            })
            .collect();
        Self {
            leaves,
            reduce,
            passes,
        }
    }

    /// Records the leaf pass and every reduction, bottom-up, into `encoder`; with a timer, its
    /// first pass opens span `span`, which the caller closes after whatever it adds (the
    /// quadtree's texture copies).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: Option<(&PassTimer, u32)>) {
        for (level, (group, invocations)) in self.passes.iter().enumerate() {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("quadtree build"),
                timestamp_writes: timer
                    .filter(|_| level == 0)
                    .map(|(timer, span)| timer.writes(span, true, false)),
            });
            pass.set_pipeline(if level == 0 {
                &self.leaves
            } else {
                &self.reduce
            });
            pass.set_bind_group(0, group, &[]);
            let (x, y) = dispatch_size(*invocations);
            pass.dispatch_workgroups(x, y, 1);
        }
    }
}

impl TreeBuild {
    /// Records only the reductions (levels 1 and up), for trees whose leaves another pass
    /// writes (the mesh tree's blocks).
    pub fn encode_reductions(&self, encoder: &mut wgpu::CommandEncoder) {
        for (group, invocations) in self.passes.iter().skip(1) {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("tree reduce"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.reduce);
            pass.set_bind_group(0, group, &[]);
            let (x, y) = dispatch_size(*invocations);
            pass.dispatch_workgroups(x, y, 1);
        }
    }
}

/// The CPU reference of the whole build: node spheres `[x, y, z, radius]`, root first.
pub fn eval_cpu(
    layout: &ImageLayout,
    positions_by_slot: &[[f32; 3]],
    lattice_spacing: f32,
) -> Vec<[f32; 4]> {
    let mut nodes = vec![INACTIVE; layout.node_count() as usize];
    let leaf_base = layout.leaf_base() as usize;
    for (slot, p) in positions_by_slot
        .iter()
        .enumerate()
        .take(layout.particles as usize)
    {
        nodes[leaf_base + slot] = [p[0], p[1], p[2], 0.0];
    }
    reduce_levels(layout, &mut nodes, ABSOLUTE_PADDING_STEPS * lattice_spacing);
    nodes
}
