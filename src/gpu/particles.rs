//! The particle buffers every GPU neighbour structure searches and the SPH step integrates:
//! positions, velocities and ids by slot, and what the per-neighbour passes write by slot
//! (visits, neighbour counts, densities, accelerations). The quadtree's image and the grid each
//! hold one [`ParticleBuffers`] and keep beside it their own structure (nodes and links, or
//! cells, buckets and the sorted copy of positions, velocities and ids that its queries read
//! and each step integrates back from); [`super::search`] hands it to the SPH step and the
//! obstacles, and the re-orderings permute it. Slots are the structure's order: the quadtree's
//! image has inactive slots past the particles (id `u32::MAX`), the grid none.

use super::context::GpuContext;

/// The buffers by slot that every structure shares in layout and meaning.
pub struct ParticleBuffers {
    /// Slots in each buffer.
    pub slots: u32,
    /// Positions by slot, `vec4` with `w` unused.
    pub positions: wgpu::Buffer,
    /// Velocities by slot, `vec4` with `w` unused.
    pub velocities: wgpu::Buffer,
    /// The stable id of the particle in each slot; re-orderings and sorts move it with the
    /// particle (`u32::MAX` in an inactive slot).
    pub ids: wgpu::Buffer,
    /// What each query slot's last pass visited: quadtree nodes, or grid candidates.
    pub visits: wgpu::Buffer,
    /// Neighbours found by each query slot in the last count or density pass.
    pub neighbour_counts: wgpu::Buffer,
    /// Densities by slot.
    pub density: wgpu::Buffer,
    /// Accelerations by slot, `vec4` with `w` unused.
    pub acceleration: wgpu::Buffer,
}

impl ParticleBuffers {
    /// Zeroed buffers of `ids.len()` slots, with `ids` the id in each slot.
    pub fn new(context: &GpuContext, ids: &[u32]) -> Self {
        let slots = ids.len();
        Self {
            slots: slots as u32,
            positions: context.zeroed_buffer::<[f32; 4]>("positions", slots),
            velocities: context.zeroed_buffer::<[f32; 4]>("velocities", slots),
            ids: context.storage_buffer("ids", ids),
            visits: context.zeroed_buffer::<u32>("visits", slots),
            neighbour_counts: context.zeroed_buffer::<u32>("neighbour counts", slots),
            density: context.zeroed_buffer::<f32>("density", slots),
            acceleration: context.zeroed_buffer::<[f32; 4]>("acceleration", slots),
        }
    }
}
