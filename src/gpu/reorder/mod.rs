//! Keeping the tree tight (Section 3.3): strategies that permute the particle image, and the
//! ids with it, so that the particle order follows space as the fluid moves. The quadtree's
//! topology never changes, so its quality, measured in node visits per query, depends only on
//! this order; the neighbour sets never do.
//!
//! Every strategy is recursive bisection of the image: each region (a contiguous slot range in
//! Morton order) is halved, its lower half getting the particles lower along the region's
//! axis. `random-swap` and `bitonic` run on the GPU with axis-aligned splits cycling x, y, z
//! as in the paper, or (their `-extent` variants) along each region's longest axis;
//! `sort` orders particles along a 3D Morton curve with one GPU radix sort instead of
//! bisection; `pca` reads positions back and splits along each region's principal axis on the CPU,
//! synchronously or a few steps late. `none` leaves the order alone.

pub mod bitonic;
pub mod extent;
pub mod pca;
pub mod random_swap;
pub mod sort;

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::gpu::context::{GpuContext, dispatch_size, storage_entry};
use crate::gpu::quadtree::ParticleImage;
use crate::gpu::shader::Shader;

pub use bitonic::Bitonic;
pub use pca::Pca;
pub use random_swap::RandomSwap;

/// Which re-ordering a GPU solver uses, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "strategy", rename_all = "kebab-case")]
pub enum ReorderStrategy {
    /// Never re-order.
    None,
    /// GPU random swap with `passes` per region (default `lg(w·h)`).
    RandomSwap {
        /// Passes per bisection region; `None` for `lg` of the region's size.
        passes: Option<u32>,
        /// Seed of the random offsets.
        seed: u64,
        /// How each region's split axis is chosen.
        #[serde(default)]
        axes: SplitAxes,
    },
    /// GPU bitonic sort of every region along its axis.
    Bitonic {
        /// How each region's split axis is chosen.
        #[serde(default)]
        axes: SplitAxes,
    },
    /// One GPU radix sort along a 3D Morton curve of the positions.
    Sort,
    /// The curve sort, then bitonic median splits by extent within every run of
    /// [`sort::SPLIT_REGION`] slots.
    SortThenSplit,
    /// CPU recursive bisection along principal axes, applied `lag_steps` steps after the
    /// positions were read (0 = synchronous).
    Pca {
        /// Steps between reading positions and applying the permutation.
        lag_steps: usize,
    },
}

impl ReorderStrategy {
    /// Makes the strategy for `image`'s buffers.
    pub fn create(&self, image: &ParticleImage) -> Box<dyn Reorder> {
        match *self {
            ReorderStrategy::None => Box::new(NoReorder),
            ReorderStrategy::RandomSwap { passes, seed, axes } => {
                Box::new(RandomSwap::new(image, passes, seed, axes))
            }
            ReorderStrategy::Bitonic { axes } => Box::new(Bitonic::new(image, axes)),
            ReorderStrategy::Sort => Box::new(sort::CurveSort::new(image)),
            ReorderStrategy::SortThenSplit => Box::new(sort::SortThenSplit::new(image)),
            ReorderStrategy::Pca { lag_steps } => Box::new(Pca::new(image, lag_steps)),
        }
    }
}

/// A re-ordering of one tree's particle image.
pub trait Reorder: Send {
    /// Re-orders now, or (asynchronous strategies) starts to; `step` is the current step. GPU
    /// work is submitted without waiting: it runs in order before whatever is submitted next.
    fn reorder(&mut self, image: &ParticleImage, step: usize) -> Result<(), Error>;

    /// Applies pending asynchronous work that has come due; returns its lag in steps when it
    /// applied something.
    fn poll(&mut self, _image: &ParticleImage, _step: usize) -> Result<Option<usize>, Error> {
        Ok(None)
    }

    /// True while asynchronous work is pending.
    fn pending(&self) -> bool {
        false
    }
}

/// The `none` strategy.
pub struct NoReorder;

impl Reorder for NoReorder {
    fn reorder(&mut self, _image: &ParticleImage, _step: usize) -> Result<(), Error> {
        Ok(())
    }
}

/// How the GPU strategies choose the axis a region is split along.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SplitAxes {
    /// x, y, z in turn by depth, as in the paper.
    #[default]
    Cycle,
    /// Each region's longest axis, from its particles' bounding box.
    Extent,
}

/// The `axis` parameter of the compare-exchange shaders meaning "the region's own axis, from
/// `region_axes`".
pub const AXIS_BY_EXTENT: u32 = 3;

impl SplitAxes {
    /// The `axis` parameter of bisection depth `depth` (0 = the whole image).
    pub fn axis(self, depth: u32) -> u32 {
        match self {
            SplitAxes::Cycle => level_axis(depth),
            SplitAxes::Extent => AXIS_BY_EXTENT,
        }
    }
}

/// The axis of bisection depth `depth` (0 = the whole image) for the paper's GPU
/// strategies: x, y, z in turn.
pub fn level_axis(depth: u32) -> u32 {
    depth % 3
}

/// Binding indices shared by the random-swap and bitonic shaders.
pub mod binding {
    /// Per-pass parameters, uniform with a dynamic offset.
    pub const PARAMETERS: u32 = 0;
    /// `positions` by slot, permuted.
    pub const POSITIONS: u32 = 1;
    /// `velocities` by slot, permuted.
    pub const VELOCITIES: u32 = 2;
    /// `ids` by slot, permuted.
    pub const IDS: u32 = 3;
    /// `region_axes`: each region's longest axis, read with [`super::AXIS_BY_EXTENT`].
    pub const REGION_AXES: u32 = 4;
}

/// A compare-exchange pipeline run as many passes over one tree's image, each pass with its
/// own parameters at a dynamic offset of one uniform buffer; every pass is its own compute
/// pass so that each sees the previous one's swaps.
pub(crate) struct PassPipeline {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    parameters: wgpu::Buffer,
    stride: u64,
    capacity: usize,
    group: wgpu::BindGroup,
    invocations: u32,
    region_axes: wgpu::Buffer,
    extent: Option<extent::RegionAxes>,
}

impl PassPipeline {
    pub(crate) fn new<T: bytemuck::Pod>(
        image: &ParticleImage,
        shader: &Shader,
        entry_point: &str,
        passes: usize,
        axes: SplitAxes,
    ) -> Self {
        let label = shader.file;
        let context: &GpuContext = image.context();
        let layout = context.bind_group_layout(
            label,
            &[
                wgpu::BindGroupLayoutEntry {
                    binding: binding::PARAMETERS,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(size_of::<T>() as u64),
                    },
                    count: None,
                },
                storage_entry(binding::POSITIONS, false),
                storage_entry(binding::VELOCITIES, false),
                storage_entry(binding::IDS, false),
                storage_entry(binding::REGION_AXES, true),
            ],
        );
        let module = context.shader(shader);
        let pipeline = context.compute_pipeline(label, &module, entry_point, &layout, &[]);
        let alignment = context.limits.min_uniform_buffer_offset_alignment as u64;
        let stride = (size_of::<T>() as u64).div_ceil(alignment) * alignment;
        let capacity = passes.max(1);
        let parameters = context.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: stride * capacity as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let region_axes = match axes {
            SplitAxes::Cycle => context.zeroed_buffer::<u32>("no region axes", 1),
            SplitAxes::Extent => {
                context.zeroed_buffer::<u32>("region axes", (image.layout.slots() / 2) as usize)
            }
        };
        let extent =
            (axes == SplitAxes::Extent).then(|| extent::RegionAxes::new(image, &region_axes));
        let group = Self::bind(
            context,
            &layout,
            &parameters,
            size_of::<T>() as u64,
            image,
            &region_axes,
        );
        Self {
            region_axes,
            extent,
            pipeline,
            layout,
            parameters,
            stride,
            capacity,
            group,
            invocations: image.layout.slots() / 2,
        }
    }

    fn bind(
        context: &GpuContext,
        layout: &wgpu::BindGroupLayout,
        parameters: &wgpu::Buffer,
        size: u64,
        image: &ParticleImage,
        region_axes: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        context
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("compare-exchange"),
                layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: binding::PARAMETERS,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: parameters,
                            offset: 0,
                            size: wgpu::BufferSize::new(size),
                        }),
                    },
                    wgpu::BindGroupEntry {
                        binding: binding::POSITIONS,
                        resource: image.particles.positions.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: binding::VELOCITIES,
                        resource: image.particles.velocities.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: binding::IDS,
                        resource: image.particles.ids.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: binding::REGION_AXES,
                        resource: region_axes.as_entire_binding(),
                    },
                ],
            })
    }

    /// Runs one pass per entry of `passes`, in order, and waits for them. `levels` lists the
    /// first pass of each bisection level and its region size: with split axes by extent,
    /// the regions' axes are found there, before the level's passes.
    pub(crate) fn run<T: bytemuck::Pod>(
        &mut self,
        image: &ParticleImage,
        passes: &[T],
        levels: &[(usize, u32)],
    ) -> Result<(), Error> {
        let context = image.context();
        if passes.len() > self.capacity {
            self.capacity = passes.len();
            self.parameters = context.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("compare-exchange parameters"),
                size: self.stride * self.capacity as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.group = Self::bind(
                context,
                &self.layout,
                &self.parameters,
                size_of::<T>() as u64,
                image,
                &self.region_axes,
            );
        }
        let mut bytes = vec![0u8; self.stride as usize * passes.len()];
        for (k, pass) in passes.iter().enumerate() {
            let start = k * self.stride as usize;
            bytes[start..start + size_of::<T>()].copy_from_slice(bytemuck::bytes_of(pass));
        }
        context.queue.write_buffer(&self.parameters, 0, &bytes);
        let mut encoder = context.device.create_command_encoder(&Default::default());
        for k in 0..passes.len() {
            if let Some(extent) = &self.extent
                && let Some(&(_, region_size)) = levels.iter().find(|(first, _)| *first == k)
            {
                extent.encode(&mut encoder, region_size);
            }
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("compare-exchange"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.group, &[(k as u64 * self.stride) as u32]);
            let (x, y) = dispatch_size(self.invocations);
            pass.dispatch_workgroups(x, y, 1);
        }
        context.submit(image.finder(), encoder, false)
    }
}

/// When and how the image is re-ordered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReorderSchedule {
    /// The strategy.
    pub strategy: ReorderStrategy,
    /// Seconds of simulated time between re-orderings; 0 re-orders before every step.
    pub every: f32,
}

impl ReorderSchedule {
    /// No re-ordering at all.
    pub const NONE: Self = Self {
        strategy: ReorderStrategy::None,
        every: 0.0,
    };
}
