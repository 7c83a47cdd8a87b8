//! `bitonic` (GPU), the Rust side of `shaders/reorder_bitonic.wgsl`: the same bisection as
//! random swap, with each region fully sorted along its level's axis by a bitonic network,
//! so that every lower half lies below every upper half exactly. `O(lg² n)` stages per level.

use super::{PassPipeline, Reorder, level_axis};
use crate::error::Error;
use crate::gpu::quadtree::Quadtree;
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
}

impl Bitonic {
    /// The strategy for `tree`.
    pub fn new(tree: &Quadtree) -> Self {
        let stages = schedule(tree.layout.levels, tree.layout.particles).len();
        Self {
            pipeline: PassPipeline::new::<BitonicParameters>(tree, &SHADER, "bitonic_step", stages),
        }
    }
}

/// Every compare-exchange stage of one whole re-ordering of a `4^levels` image, in order.
pub fn schedule(levels: u32, particle_count: u32) -> Vec<BitonicParameters> {
    let depth_count = 2 * levels;
    let mut stages = Vec::new();
    for depth in 0..depth_count {
        let region_size = 1u32 << (depth_count - depth);
        let mut block = 2;
        while block <= region_size {
            let mut distance = block / 2;
            while distance >= 1 {
                stages.push(BitonicParameters {
                    particle_count,
                    region_size,
                    block,
                    distance,
                    axis: level_axis(depth),
                    _padding0: 0,
                    _padding1: 0,
                    _padding2: 0,
                });
                distance /= 2;
            }
            block *= 2;
        }
    }
    stages
}

impl Reorder for Bitonic {
    fn reorder(&mut self, tree: &Quadtree, _step: usize) -> Result<(), Error> {
        let stages = schedule(tree.layout.levels, tree.layout.particles);
        if stages.is_empty() {
            return Ok(());
        }
        self.pipeline.run(tree, &stages)
    }
}
