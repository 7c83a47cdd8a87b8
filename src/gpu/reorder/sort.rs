//! `gpu-quadtree-sort`, the Rust side of `shaders/reorder_sort.wgsl`: one key–value radix sort
//! of the particles along a 3D Morton curve of their lattice coordinates, every axis shifted
//! alike so that the longest axis is split first, then a gather into curve order. Each tree
//! node's consecutive slots then hold a compact run of the curve. A sort is `O(n)` per pass
//! against the `O(n lg² n)` of a bitonic network.

use super::{Bitonic, Reorder, SplitAxes};
use crate::error::Error;
use crate::gpu::context::dispatch_size;
use crate::gpu::quadtree::ParticleImage;
use crate::gpu::radix_sort::RadixSort;
use crate::gpu::shader::Shader;

/// `shaders/reorder_sort.wgsl`.
pub const SHADER: Shader = Shader {
    file: "reorder_sort.wgsl",
    body: include_str!("../../../shaders/reorder_sort.wgsl"),
    libraries: &[],
};

/// Mirrors `SortKeyParameters` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SortKeyParameters {
    /// Active particles.
    pub particle_count: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// `1 / q`, exact.
    pub inverse_lattice_spacing: f32,
}

/// Bits of a Morton key: ten per axis.
const KEY_BITS: u32 = 30;

/// The sort strategy for one tree.
pub struct CurveSort {
    sort: RadixSort,
    bounding_box: wgpu::Buffer,
    moved: [wgpu::Buffer; 3],
    passes: [(wgpu::ComputePipeline, wgpu::BindGroup); 3],
}

impl CurveSort {
    /// The strategy for `image`.
    pub fn new(image: &ParticleImage) -> Self {
        let context = image.context();
        let n = image.layout.particles;
        let sort = RadixSort::new(context, n, KEY_BITS);
        let parameters = SortKeyParameters {
            particle_count: n,
            _padding0: 0,
            _padding1: 0,
            inverse_lattice_spacing: 1.0 / image.lattice_spacing,
        };
        let uniform = context.uniform_buffer("sort key parameters", &parameters);
        let bounding_box = context.zeroed_buffer::<u32>("particle box", 6);
        let moved = [
            context.zeroed_buffer::<[f32; 4]>("sorted positions", n as usize),
            context.zeroed_buffer::<[f32; 4]>("sorted velocities", n as usize),
            context.zeroed_buffer::<u32>("sorted ids", n as usize),
        ];
        let module = context.shader(&SHADER);
        let stage = |entry: &str, storage: &[(u32, &wgpu::Buffer, bool)]| {
            context.entry_pass(&module, entry, (0, &uniform), storage)
        };
        let passes = [
            stage(
                "bounds",
                &[
                    (1, &image.particles.positions, true),
                    (4, &bounding_box, false),
                ],
            ),
            stage(
                "morton_keys",
                &[
                    (1, &image.particles.positions, true),
                    (4, &bounding_box, false),
                    (5, &sort.keys[0], false),
                    (6, &sort.values[0], false),
                ],
            ),
            stage(
                "gather",
                &[
                    (7, sort.sorted_values(), true),
                    (1, &image.particles.positions, true),
                    (2, &image.particles.velocities, true),
                    (3, &image.particles.ids, true),
                    (8, &moved[0], false),
                    (9, &moved[1], false),
                    (10, &moved[2], false),
                ],
            ),
        ];
        Self {
            sort,
            bounding_box,
            moved,
            passes,
        }
    }
}

impl Reorder for CurveSort {
    fn reorder(&mut self, image: &ParticleImage, _step: usize) -> Result<(), Error> {
        let context = image.context();
        let n = image.layout.particles;
        let empty = [u32::MAX, u32::MAX, u32::MAX, 0, 0, 0];
        context
            .queue
            .write_buffer(&self.bounding_box, 0, bytemuck::cast_slice(&empty));
        let mut encoder = context.device.create_command_encoder(&Default::default());
        let (x, y) = dispatch_size(n);
        let run = |encoder: &mut wgpu::CommandEncoder, k: usize| {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("curve sort"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.passes[k].0);
            pass.set_bind_group(0, &self.passes[k].1, &[]);
            pass.dispatch_workgroups(x, y, 1);
        };
        run(&mut encoder, 0);
        run(&mut encoder, 1);
        self.sort.encode(&mut encoder);
        run(&mut encoder, 2);
        let vec4 = size_of::<[f32; 4]>() as u64 * n as u64;
        let word = size_of::<u32>() as u64 * n as u64;
        encoder.copy_buffer_to_buffer(&self.moved[0], 0, &image.particles.positions, 0, vec4);
        encoder.copy_buffer_to_buffer(&self.moved[1], 0, &image.particles.velocities, 0, vec4);
        encoder.copy_buffer_to_buffer(&self.moved[2], 0, &image.particles.ids, 0, word);
        context.submit(image.finder(), encoder, false)
    }
}

/// Slots per run that [`SortThenSplit`] bisects exactly after the curve sort.
pub const SPLIT_REGION: u32 = 256;

/// The curve sort, then exact median splits by extent (bitonic) within every run of
/// [`SPLIT_REGION`] consecutive slots: the curve orders the coarse levels cheaply, the splits
/// make the fine ones as tight as bisection.
pub struct SortThenSplit {
    sort: CurveSort,
    split: Bitonic,
}

impl SortThenSplit {
    /// The strategy for `image`.
    pub fn new(image: &ParticleImage) -> Self {
        Self {
            sort: CurveSort::new(image),
            split: Bitonic::below(image, SplitAxes::Extent, SPLIT_REGION),
        }
    }
}

impl Reorder for SortThenSplit {
    fn reorder(&mut self, image: &ParticleImage, step: usize) -> Result<(), Error> {
        self.sort.reorder(image, step)?;
        self.split.reorder(image, step)
    }
}
