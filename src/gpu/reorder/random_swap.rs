//! `random-swap` (GPU), the Rust side of `shaders/reorder_random_swap.wgsl`: recursive
//! bisection of the image, the axis cycling x, y, z (or each region's longest, with
//! [`SplitAxes::Extent`]); at each level, passes in which every
//! particle of a region's lower half meets its partner at a random offset (modular) in the
//! upper half, and the two swap when the lower one has the greater coordinate. The default
//! is `lg(w·h)` passes for a region of `w·h` slots; more passes approach a full sort.

use super::{PassPipeline, Reorder, SplitAxes};
use crate::error::Error;
use crate::gpu::quadtree::ParticleImage;
use crate::gpu::shader::Shader;
use crate::rng::SplitMix64;

/// `shaders/reorder_random_swap.wgsl`.
pub const SHADER: Shader = Shader {
    file: "reorder_random_swap.wgsl",
    body: include_str!("../../../shaders/reorder_random_swap.wgsl"),
    libraries: &[],
};

/// Mirrors `SwapParameters` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SwapParameters {
    /// Active particles.
    pub particle_count: u32,
    /// Half of the region's slots.
    pub half_size: u32,
    /// 0, 1 or 2: the coordinate compared.
    pub axis: u32,
    /// The random offset of this pass, below `half_size`.
    pub offset: u32,
}

/// The random-swap strategy for one tree.
pub struct RandomSwap {
    pipeline: PassPipeline,
    passes_per_region: Option<u32>,
    random: SplitMix64,
    axes: SplitAxes,
}

impl RandomSwap {
    /// The strategy for `image`, with `passes` per region (`None`: `lg` of the region size),
    /// splitting along `axes`.
    pub fn new(image: &ParticleImage, passes: Option<u32>, seed: u64, axes: SplitAxes) -> Self {
        let levels = 2 * image.layout.levels;
        let estimate = (1..=levels).map(|k| passes.unwrap_or(k) as usize).sum();
        Self {
            pipeline: PassPipeline::new::<SwapParameters>(
                image,
                &SHADER,
                "random_swap",
                estimate,
                axes,
            ),
            passes_per_region: passes,
            random: SplitMix64::new(seed),
            axes,
        }
    }

    /// The passes of one whole re-ordering, in order, and the first pass of each level with
    /// its region size.
    pub fn schedule(&mut self, image: &ParticleImage) -> (Vec<SwapParameters>, Vec<(usize, u32)>) {
        let depth_count = 2 * image.layout.levels;
        let mut passes = Vec::new();
        let mut levels = Vec::new();
        for depth in 0..depth_count {
            let region_bits = depth_count - depth;
            let half_size = 1u32 << (region_bits - 1);
            levels.push((passes.len(), 2 * half_size));
            let count = self.passes_per_region.unwrap_or(region_bits);
            for _ in 0..count {
                passes.push(SwapParameters {
                    particle_count: image.layout.particles,
                    half_size,
                    axis: self.axes.axis(depth),
                    offset: (self.random.next_u64() % half_size as u64) as u32,
                });
            }
        }
        (passes, levels)
    }
}

impl Reorder for RandomSwap {
    fn reorder(&mut self, image: &ParticleImage, _step: usize) -> Result<(), Error> {
        let (passes, levels) = self.schedule(image);
        if passes.is_empty() {
            return Ok(());
        }
        self.pipeline.run(image, &passes, &levels)
    }
}
