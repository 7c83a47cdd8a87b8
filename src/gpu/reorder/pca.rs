//! `pca` (CPU), paired with `shaders/reorder_permute.wgsl`: positions are read back, the image
//! is bisected recursively on the CPU, each region's particles split at the median (O(n)
//! selection) along the region's principal axis, halves in parallel; the permutation is
//! uploaded and applied by a gather pass. Synchronous, or asynchronous as the paper describes:
//! computed on a background thread from the positions of step t while the GPU simulates on,
//! and applied at the first step at least `lag_steps` later at which it is ready, never
//! waiting for it (the particles have moved meanwhile; the order is slightly behind, never
//! wrong). Records carry the real lag.

use std::thread::JoinHandle;

use super::Reorder;
use crate::error::Error;
use crate::gpu::context::{dispatch_size, storage_entry, uniform_entry};
use crate::gpu::image::bisect;
use crate::gpu::quadtree::ParticleImage;
use crate::gpu::shader::Shader;
use crate::tree::ImageLayout;

/// `shaders/reorder_permute.wgsl`.
pub const SHADER: Shader = Shader {
    file: "reorder_permute.wgsl",
    body: include_str!("../../../shaders/reorder_permute.wgsl"),
    libraries: &[],
};

/// Mirrors `PermuteParameters` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PermuteParameters {
    /// Active particles.
    pub particle_count: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding2: u32,
}

/// Binding indices of the permute shader.
pub mod binding {
    /// `parameters`, uniform.
    pub const PARAMETERS: u32 = 0;
    /// Copy of the positions before the permutation.
    pub const SOURCE_POSITIONS: u32 = 1;
    /// Copy of the velocities before the permutation.
    pub const SOURCE_VELOCITIES: u32 = 2;
    /// Copy of the ids before the permutation.
    pub const SOURCE_IDS: u32 = 3;
    /// `order[s]`: the old slot whose particle moves to slot `s`.
    pub const ORDER: u32 = 4;
    /// Positions, written.
    pub const POSITIONS: u32 = 5;
    /// Velocities, written.
    pub const VELOCITIES: u32 = 6;
    /// Ids, written.
    pub const IDS: u32 = 7;
}

/// The principal axis (largest eigenvector of the covariance) of the given particles.
pub fn principal_axis(positions: &[[f32; 3]], region: &[u32]) -> [f32; 3] {
    let count = region.len().max(1) as f64;
    let mut mean = [0.0f64; 3];
    for &s in region {
        for axis in 0..3 {
            mean[axis] += positions[s as usize][axis] as f64 / count;
        }
    }
    let mut covariance = [[0.0f64; 3]; 3];
    for &s in region {
        let d: [f64; 3] =
            std::array::from_fn(|axis| positions[s as usize][axis] as f64 - mean[axis]);
        for a in 0..3 {
            for b in 0..3 {
                covariance[a][b] += d[a] * d[b];
            }
        }
    }
    // Power iteration from the axis of largest variance.
    let start = (0..3)
        .max_by(|&a, &b| covariance[a][a].total_cmp(&covariance[b][b]))
        .unwrap_or(0);
    let mut v = [0.0f64; 3];
    v[start] = 1.0;
    for _ in 0..32 {
        let next: [f64; 3] = std::array::from_fn(|a| (0..3).map(|b| covariance[a][b] * v[b]).sum());
        let norm = next.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            break;
        }
        v = next.map(|x| x / norm);
    }
    v.map(|x| x as f32)
}

/// The PCA order of an image: `order[s]` is the old slot of the particle that moves to `s`.
pub fn order_for(layout: &ImageLayout, positions_by_slot: &[[f32; 3]]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..positions_by_slot.len() as u32).collect();
    bisect(
        positions_by_slot,
        &mut order,
        layout.slots() as usize,
        &|region: &[u32]| principal_axis(positions_by_slot, region),
    );
    order
}

/// The PCA strategy for one tree.
pub struct Pca {
    lag_steps: usize,
    pipeline: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    sources: [wgpu::Buffer; 3],
    order: wgpu::Buffer,
    pending: Option<(JoinHandle<Vec<u32>>, usize)>,
}

impl Pca {
    /// The strategy for `image`, applying each permutation `lag_steps` steps after reading.
    pub fn new(image: &ParticleImage, lag_steps: usize) -> Self {
        let context = image.context();
        let slots = image.layout.slots() as usize;
        let layout = context.bind_group_layout(
            "reorder permute",
            &[
                uniform_entry(binding::PARAMETERS),
                storage_entry(binding::SOURCE_POSITIONS, true),
                storage_entry(binding::SOURCE_VELOCITIES, true),
                storage_entry(binding::SOURCE_IDS, true),
                storage_entry(binding::ORDER, true),
                storage_entry(binding::POSITIONS, false),
                storage_entry(binding::VELOCITIES, false),
                storage_entry(binding::IDS, false),
            ],
        );
        let module = context.shader(&SHADER);
        let pipeline =
            context.compute_pipeline("reorder permute", &module, "permute", &layout, &[]);
        let sources = [
            context.zeroed_buffer::<[f32; 4]>("permute source positions", slots),
            context.zeroed_buffer::<[f32; 4]>("permute source velocities", slots),
            context.zeroed_buffer::<u32>("permute source ids", slots),
        ];
        let order = context.zeroed_buffer::<u32>("permute order", slots);
        let parameters = context.uniform_buffer(
            "permute parameters",
            &PermuteParameters {
                particle_count: image.layout.particles,
                _padding0: 0,
                _padding1: 0,
                _padding2: 0,
            },
        );
        let entries = [
            (binding::PARAMETERS, &parameters),
            (binding::SOURCE_POSITIONS, &sources[0]),
            (binding::SOURCE_VELOCITIES, &sources[1]),
            (binding::SOURCE_IDS, &sources[2]),
            (binding::ORDER, &order),
            (binding::POSITIONS, &image.particles.positions),
            (binding::VELOCITIES, &image.particles.velocities),
            (binding::IDS, &image.particles.ids),
        ];
        let group = context.bind_buffers("reorder permute", &layout, &entries);
        Self {
            lag_steps,
            pipeline,
            group,
            sources,
            order,
            pending: None,
        }
    }

    /// Uploads `order` and permutes the image by it.
    pub fn apply(&self, image: &ParticleImage, order: &[u32]) -> Result<(), Error> {
        let context = image.context();
        context
            .queue
            .write_buffer(&self.order, 0, bytemuck::cast_slice(order));
        let mut encoder = context.device.create_command_encoder(&Default::default());
        for (source, target) in self.sources.iter().zip([
            &image.particles.positions,
            &image.particles.velocities,
            &image.particles.ids,
        ]) {
            encoder.copy_buffer_to_buffer(target, 0, source, 0, target.size().min(source.size()));
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("reorder permute"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.group, &[]);
            let (x, y) = dispatch_size(image.layout.particles);
            pass.dispatch_workgroups(x, y, 1);
        }
        context.submit(image.finder(), encoder, false)
    }
}

impl Reorder for Pca {
    fn reorder(&mut self, image: &ParticleImage, step: usize) -> Result<(), Error> {
        if self.pending.is_some() {
            return Ok(()); // the previous permutation has not been applied yet
        }
        let positions = image.read_positions()?;
        let layout = image.layout;
        if self.lag_steps == 0 {
            return self.apply(image, &order_for(&layout, &positions));
        }
        let worker = std::thread::spawn(move || order_for(&layout, &positions));
        self.pending = Some((worker, step));
        Ok(())
    }

    fn poll(&mut self, image: &ParticleImage, step: usize) -> Result<Option<usize>, Error> {
        // Due once `lag_steps` have passed and the worker is done: the GPU steps on while the
        // CPU bisects, and the lag recorded is the real one. `usize::MAX` waits for it.
        let due = self.pending.as_ref().is_some_and(|(worker, started)| {
            step >= started + self.lag_steps && (worker.is_finished() || step == usize::MAX)
        });
        if !due {
            return Ok(None);
        }
        let (worker, started) = self.pending.take().unwrap();
        let order = worker.join().map_err(|_| Error::Finder {
            finder: image.finder().into(),
            reason: "the PCA worker thread panicked".into(),
        })?;
        self.apply(image, &order)?;
        Ok(Some(step - started))
    }

    fn pending(&self) -> bool {
        self.pending.is_some()
    }
}
