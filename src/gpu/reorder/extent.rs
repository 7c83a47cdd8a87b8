//! Split axes chosen by extent, the Rust side of `shaders/reorder_extent.wgsl`: before each
//! bisection level of random swap or bitonic, one workgroup per region finds the bounding box
//! of the region's particles and records its longest axis, which that level then compares
//! along. The paper's strategies cycle x, y, z and stay available under their own names; the
//! `-extent` variants use this.

use crate::gpu::context::{GpuContext, dispatch_groups, storage_entry};
use crate::gpu::quadtree::Quadtree;
use crate::gpu::shader::Shader;

/// `shaders/reorder_extent.wgsl`.
pub const SHADER: Shader = Shader {
    file: "reorder_extent.wgsl",
    body: include_str!("../../../shaders/reorder_extent.wgsl"),
    libraries: &[],
};

/// Mirrors `ExtentParameters` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ExtentParameters {
    /// Slots per region at this level.
    pub region_size: u32,
    /// Regions at this level.
    pub regions: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
}

/// The longest axis of every region of a level, computed on the GPU into `axes`.
pub struct RegionAxes {
    pipeline: wgpu::ComputePipeline,
    /// One bind group per region size, by `log2(region_size)`.
    groups: Vec<Option<wgpu::BindGroup>>,
    slots: u32,
}

impl RegionAxes {
    /// For `tree`'s image, writing into `axes` (at least `slots / 2` entries).
    pub fn new(tree: &Quadtree, axes: &wgpu::Buffer) -> Self {
        let context: &GpuContext = tree.context();
        let layout = context
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("region axes"),
                entries: &[
                    crate::gpu::context::uniform_entry(0),
                    storage_entry(1, true),
                    storage_entry(2, true),
                    storage_entry(3, false),
                ],
            });
        let module = context.shader(&SHADER);
        let pipeline = context.compute_pipeline(
            "region axes",
            &module,
            "region_axes_by_extent",
            &layout,
            &[],
        );
        let slots = tree.layout.slots();
        let groups = (0..=2 * tree.layout.levels)
            .map(|bits| {
                let region_size = 1u32 << bits;
                (region_size >= 2).then(|| {
                    let parameters = ExtentParameters {
                        region_size,
                        regions: slots / region_size,
                        _padding0: 0,
                        _padding1: 0,
                    };
                    let uniform = context.uniform_buffer("region axes parameters", &parameters);
                    context.bind_buffers(
                        "region axes",
                        &layout,
                        &[
                            (0, &uniform),
                            (1, &tree.positions),
                            (2, &tree.ids),
                            (3, axes),
                        ],
                    )
                })
            })
            .collect();
        Self {
            pipeline,
            groups,
            slots,
        }
    }

    /// Records the axes of every region of `region_size` slots.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, region_size: u32) {
        let group = self.groups[region_size.trailing_zeros() as usize]
            .as_ref()
            .expect("regions of at least two slots");
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("region axes"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        let (x, y) = dispatch_groups(self.slots / region_size);
        pass.dispatch_workgroups(x, y, 1);
    }
}
