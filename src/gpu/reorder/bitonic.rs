//! `bitonic` (GPU), the Rust side of `shaders/reorder_bitonic.wgsl`: the same bisection as
//! random swap, with each region fully sorted along its axis (the level's, or the region's
//! longest) by a bitonic network,
//! so that every lower half lies below every upper half exactly. `O(lg² n)` stages per level.

use super::{PassPipeline, Reorder, SplitAxes};
use crate::error::Error;
use crate::gpu::quadtree::ParticleImage;
use crate::gpu::shader::Shader;

/// `shaders/reorder_bitonic.wgsl`.
pub const SHADER: Shader = Shader {
    file: "reorder_bitonic.wgsl",
    body: include_str!("../../../shaders/reorder_bitonic.wgsl"),
    libraries: &[],
};

/// Mirrors `BitonicParameters` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BitonicParameters {
    /// Active particles.
    pub particle_count: u32,
    /// Slots per region being sorted.
    pub region_size: u32,
    /// Size of the bitonic blocks being merged at this stage.
    pub block: u32,
    /// Distance between the two slots compared.
    pub distance: u32,
    /// 0, 1 or 2: the coordinate sorted by.
    pub axis: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding2: u32,
}

/// The bitonic strategy for one tree.
pub struct Bitonic {
    pipeline: PassPipeline,
    axes: SplitAxes,
    largest_region: u32,
}

impl Bitonic {
    /// The strategy for `image`, splitting along `axes`.
    pub fn new(image: &ParticleImage, axes: SplitAxes) -> Self {
        Self::below(image, axes, u32::MAX)
    }

    /// The same, sorting only the regions of at most `largest_region` slots (the lower levels
    /// of the bisection), as a finish after an order that is already coarse-grained right.
    pub fn below(image: &ParticleImage, axes: SplitAxes, largest_region: u32) -> Self {
        let (levels, n) = (image.layout.levels, image.layout.particles);
        let stages = schedule(levels, n, axes, largest_region).0.len();
        Self {
            pipeline: PassPipeline::new::<BitonicParameters>(
                image,
                &SHADER,
                "bitonic_step",
                stages,
                axes,
            ),
            axes,
            largest_region,
        }
    }
}

/// Every compare-exchange stage of one re-ordering of a `4^levels` image, in order, over the
/// levels whose regions have at most `largest_region` slots, and the first stage of each level
/// with its region size.
pub fn schedule(
    levels: u32,
    particle_count: u32,
    axes: SplitAxes,
    largest_region: u32,
) -> (Vec<BitonicParameters>, Vec<(usize, u32)>) {
    let depth_count = 2 * levels;
    let mut stages = Vec::new();
    let mut level_starts = Vec::new();
    for depth in 0..depth_count {
        let region_size = 1u32 << (depth_count - depth);
        if region_size > largest_region {
            continue;
        }
        level_starts.push((stages.len(), region_size));
        let mut block = 2;
        while block <= region_size {
            let mut distance = block / 2;
            while distance >= 1 {
                stages.push(BitonicParameters {
                    particle_count,
                    region_size,
                    block,
                    distance,
                    axis: axes.axis(depth),
                    _padding0: 0,
                    _padding1: 0,
                    _padding2: 0,
                });
                distance /= 2;
            }
            block *= 2;
        }
    }
    (stages, level_starts)
}

impl Reorder for Bitonic {
    fn reorder(&mut self, image: &ParticleImage, _step: usize) -> Result<(), Error> {
        let (stages, levels) = schedule(
            image.layout.levels,
            image.layout.particles,
            self.axes,
            self.largest_region,
        );
        if stages.is_empty() {
            return Ok(());
        }
        self.pipeline.run(image, &stages, &levels)
    }
}
