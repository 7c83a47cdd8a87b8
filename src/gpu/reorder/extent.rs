//! Split axes chosen by extent, the Rust side of `shaders/reorder_extent.wgsl`: before each
//! bisection level of random swap or bitonic, the bounding box of each region's particles
//! gives its longest axis, which that level then compares along. Regions of up to
//! [`EXTENT_CHUNK`] slots take one workgroup each; larger ones are reduced over chunks of that
//! size first, one workgroup per chunk, so that the first levels (one region of the whole
//! image at depth 0) run on the whole GPU rather than on one of its processors. The paper's strategies cycle x, y, z and stay available under their own names; the
//! `-extent` variants use this.

use crate::gpu::context::{GpuContext, dispatch_groups, storage_entry};
use crate::gpu::quadtree::ParticleImage;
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

/// Slots per chunk of the two-pass reduction (`CHUNK` in the shader): a region larger than
/// this is reduced chunk by chunk over the whole GPU, then chunk boxes by region.
pub const EXTENT_CHUNK: u32 = 256;

/// The longest axis of every region of a level, computed on the GPU into `axes`.
pub struct RegionAxes {
    /// One workgroup per region (regions of at most [`EXTENT_CHUNK`] slots).
    by_region: wgpu::ComputePipeline,
    /// The box of every chunk, then the axes of regions from their chunks' boxes.
    chunk_boxes: wgpu::ComputePipeline,
    from_chunks: wgpu::ComputePipeline,
    /// One bind group per region size, by `log2(region_size)`: the one-pass bind group, or the
    /// regions-from-chunks one above [`EXTENT_CHUNK`].
    groups: Vec<Option<wgpu::BindGroup>>,
    /// The chunk pass's bind group, where the image has more than one chunk.
    chunk_group: Option<wgpu::BindGroup>,
    slots: u32,
}

impl RegionAxes {
    /// For `image`'s image, writing into `axes` (at least `slots / 2` entries).
    pub fn new(image: &ParticleImage, axes: &wgpu::Buffer) -> Self {
        let context: &GpuContext = image.context();
        let [by_region_layout, chunk_layout, from_chunks_layout] = layouts(context);
        let module = context.shader(&SHADER);
        let pipeline = |entry: &str, layout: &wgpu::BindGroupLayout| {
            context.compute_pipeline(entry, &module, entry, layout, &[])
        };
        let slots = image.layout.slots();
        let chunks = slots / EXTENT_CHUNK;
        let corners =
            context.zeroed_buffer::<[f32; 4]>("chunk corners", 2 * chunks.max(1) as usize);
        let uniform = |region_size: u32| {
            let parameters = ExtentParameters {
                region_size,
                regions: slots / region_size,
                _padding0: 0,
                _padding1: 0,
            };
            context.uniform_buffer("region axes parameters", &parameters)
        };
        let groups = (0..=2 * image.layout.levels)
            .map(|bits| {
                let region_size = 1u32 << bits;
                (region_size >= 2).then(|| {
                    let uniform = uniform(region_size);
                    if region_size <= EXTENT_CHUNK {
                        context.bind_buffers(
                            "region axes",
                            &by_region_layout,
                            &[
                                (0, &uniform),
                                (1, &image.particles.positions),
                                (2, &image.particles.ids),
                                (3, axes),
                            ],
                        )
                    } else {
                        context.bind_buffers(
                            "region axes from chunks",
                            &from_chunks_layout,
                            &[(0, &uniform), (3, axes), (5, &corners)],
                        )
                    }
                })
            })
            .collect();
        let chunk_group = (chunks > 1).then(|| {
            context.bind_buffers(
                "chunk boxes",
                &chunk_layout,
                &[
                    (0, &uniform(EXTENT_CHUNK)),
                    (1, &image.particles.positions),
                    (2, &image.particles.ids),
                    (4, &corners),
                ],
            )
        });
        Self {
            by_region: pipeline("region_axes_by_extent", &by_region_layout),
            chunk_boxes: pipeline("chunk_boxes", &chunk_layout),
            from_chunks: pipeline("region_axes_from_chunks", &from_chunks_layout),
            groups,
            chunk_group,
            slots,
        }
    }

    /// Records the axes of every region of `region_size` slots: one pass for regions of up to
    /// [`EXTENT_CHUNK`] slots, the chunk boxes and then the regions' axes above.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, region_size: u32) {
        let group = self.groups[region_size.trailing_zeros() as usize]
            .as_ref()
            .expect("regions of at least two slots");
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("region axes"),
            timestamp_writes: None,
        });
        if region_size > EXTENT_CHUNK {
            let chunk_group = self.chunk_group.as_ref().expect("more than one chunk");
            pass.set_pipeline(&self.chunk_boxes);
            pass.set_bind_group(0, chunk_group, &[]);
            let (x, y) = dispatch_groups(self.slots / EXTENT_CHUNK);
            pass.dispatch_workgroups(x, y, 1);
            pass.set_pipeline(&self.from_chunks);
        } else {
            pass.set_pipeline(&self.by_region);
        }
        pass.set_bind_group(0, group, &[]);
        let (x, y) = dispatch_groups(self.slots / region_size);
        pass.dispatch_workgroups(x, y, 1);
    }
}

/// The bind-group layouts of the three entry points: the axes of small regions, the chunk
/// boxes, and the axes of large regions from the chunk boxes.
fn layouts(context: &GpuContext) -> [wgpu::BindGroupLayout; 3] {
    use crate::gpu::context::uniform_entry;
    [
        context.bind_group_layout(
            "region axes",
            &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, false),
            ],
        ),
        context.bind_group_layout(
            "chunk boxes",
            &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(4, false),
            ],
        ),
        context.bind_group_layout(
            "region axes from chunks",
            &[
                uniform_entry(0),
                storage_entry(3, false),
                storage_entry(5, true),
            ],
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shader_chunks_as_the_host_plans() {
        let declared = format!("const CHUNK: u32 = {EXTENT_CHUNK}u;");
        assert!(SHADER.body.contains(&declared), "{declared}");
        assert!(EXTENT_CHUNK.is_power_of_two());
    }
}
