//! The host side of `shaders/neighbour_pass.wgsl`, the per-neighbour pass that every GPU
//! neighbour structure runs over its candidates (begin, visit a candidate, end): its one
//! uniform ([`NeighbourPassParameters`], the search radius, the SPH constants and the batch of
//! queries), the bindings it reads and writes in every structure ([`binding`]), and
//! [`PassBuffers`], which a structure holds beside its [`ParticleBuffers`]: the uniform, the
//! CSR list buffers and the bind-group entries over both. A structure only adds the bindings of
//! its own candidate enumeration (the quadtree's nodes and links, the grid's runs), so the SPH
//! terms, the list modes and their constants are written once for all.

use super::context::{GpuContext, storage_entry, uniform_entry};
use super::lists::{Batch, ListBuffers};
use super::particles::ParticleBuffers;
use crate::sph::{Kernels, SphParameters, WallModel};

/// Mirrors `NeighbourPassParameters` in `shaders/neighbour_pass.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct NeighbourPassParameters {
    /// Active particles: the first slots.
    pub particle_count: u32,
    /// First query slot of the dispatch (fill passes run a batch of queries at a time).
    pub batch_first: u32,
    /// One past the last query slot of the dispatch.
    pub batch_end: u32,
    /// The CSR offset of the batch's first list: where the fill pass's buffer begins.
    pub list_base: u32,
    /// 1 when negative pressures are raised to zero.
    pub clamp_negative_pressure: u32,
    /// 1 for the mirror walls, 0 for the clamp alone.
    pub walls: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// `h`.
    pub support_radius: f32,
    /// `h²` as the same f32 bits every finder uses.
    pub radius_squared: f32,
    /// Particle mass.
    pub particle_mass: f32,
    /// `315 / (64 π h⁹)`.
    pub poly6: f32,
    /// `45 / (π h⁶)`.
    pub spiky_gradient: f32,
    /// `45 / (π h⁶)`.
    pub viscosity_laplacian: f32,
    /// `μ`.
    pub viscosity: f32,
    /// `ρ0`.
    pub rest_density: f32,
    /// `k`.
    pub gas_stiffness: f32,
    /// Keeps the layout of the WGSL struct.
    pub _padding2: f32,
    /// Keeps the layout of the WGSL struct.
    pub _padding3: f32,
    /// Keeps the layout of the WGSL struct.
    pub _padding4: f32,
    /// Gravity, `w` unused.
    pub gravity: [f32; 4],
    /// Tank low corner, `w` unused.
    pub tank_min: [f32; 4],
    /// Tank high corner, `w` unused.
    pub tank_max: [f32; 4],
}

/// A 3-vector as a WGSL `vec4`, `w` zero.
pub fn four(v: [f32; 3]) -> [f32; 4] {
    [v[0], v[1], v[2], 0.0]
}

impl NeighbourPassParameters {
    /// A search of radius `h` over `particle_count` particles, every query in the batch, no
    /// SPH.
    pub fn search(particle_count: u32, support_radius: f32) -> Self {
        Self {
            particle_count,
            batch_end: particle_count,
            support_radius,
            radius_squared: crate::lattice::radius_squared(support_radius),
            ..bytemuck::Zeroable::zeroed()
        }
    }

    /// The SPH passes over `particle_count` particles.
    pub fn sph(particle_count: u32, parameters: &SphParameters) -> Self {
        let kernels = Kernels::new(parameters.support_radius);
        Self {
            particle_mass: parameters.particle_mass,
            poly6: kernels.poly6,
            spiky_gradient: kernels.spiky_gradient,
            viscosity_laplacian: kernels.viscosity_laplacian,
            viscosity: parameters.viscosity,
            rest_density: parameters.rest_density,
            gas_stiffness: parameters.gas_stiffness,
            clamp_negative_pressure: parameters.clamp_negative_pressure as u32,
            gravity: four(parameters.gravity),
            walls: (parameters.walls == WallModel::Mirror) as u32,
            tank_min: four(parameters.tank_min),
            tank_max: four(parameters.tank_max),
            ..Self::search(particle_count, parameters.support_radius)
        }
    }

    /// The same passes over `batch` of the queries (`None`: every particle).
    pub fn with_batch(self, batch: Option<Batch>) -> Self {
        let (batch_first, batch_end, list_base) =
            batch.map_or((0, self.particle_count, 0), |b| (b.first, b.end, b.base));
        Self {
            batch_first,
            batch_end,
            list_base,
            ..self
        }
    }
}

/// Binding indices of `shaders/neighbour_pass.wgsl`, the same in every structure; a
/// structure's own bindings are the others (0 to 11, and 21 on).
pub mod binding {
    /// `pass_parameters`, uniform.
    pub const PASS_PARAMETERS: u32 = 12;
    /// `positions` by slot, read only.
    pub const POSITIONS: u32 = 13;
    /// `velocities` by slot, read only.
    pub const VELOCITIES: u32 = 14;
    /// `visits` per query slot, written.
    pub const VISITS: u32 = 15;
    /// `neighbour_counts` per query slot, written by the count and density passes.
    pub const NEIGHBOUR_COUNTS: u32 = 16;
    /// `neighbour_slots`, one batch of CSR lists, written by the fill pass.
    pub const NEIGHBOUR_SLOTS: u32 = 17;
    /// `neighbour_offsets`, the scanned counts (CSR offsets), read by the fill pass.
    pub const NEIGHBOUR_OFFSETS: u32 = 18;
    /// `density` per slot: written by the density pass, read by the force pass.
    pub const DENSITY: u32 = 19;
    /// `acceleration` per slot, written by the force pass.
    pub const ACCELERATION: u32 = 20;
}

/// The layout entries of the pass's bindings, to which a structure adds its own.
pub fn layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    use binding::*;
    vec![
        uniform_entry(PASS_PARAMETERS),
        storage_entry(POSITIONS, true),
        storage_entry(VELOCITIES, true),
        storage_entry(VISITS, false),
        storage_entry(NEIGHBOUR_COUNTS, false),
        storage_entry(NEIGHBOUR_SLOTS, false),
        storage_entry(NEIGHBOUR_OFFSETS, true),
        storage_entry(DENSITY, false),
        storage_entry(ACCELERATION, false),
    ]
}

/// What a structure's per-neighbour pass binds beyond its own structure: the pass uniform
/// (with its host copy) and the CSR list buffers, made when lists are first asked for.
pub struct PassBuffers {
    parameters: NeighbourPassParameters,
    uniform: wgpu::Buffer,
    /// The list buffers, `None` until lists are first asked for.
    pub lists: Option<ListBuffers>,
    /// Bound in place of the list slots and offsets while there are no list buffers.
    placeholders: [wgpu::Buffer; 2],
}

impl PassBuffers {
    /// The pass uniform set to `parameters` over every query, and no lists yet.
    pub fn new(context: &GpuContext, parameters: NeighbourPassParameters) -> Self {
        let parameters = parameters.with_batch(None);
        Self {
            parameters,
            uniform: context.uniform_buffer("neighbour pass parameters", &parameters),
            lists: None,
            placeholders: [
                context.zeroed_buffer::<u32>("no neighbour slots", 1),
                context.zeroed_buffer::<u32>("no neighbour offsets", 1),
            ],
        }
    }

    /// The parameters as last written.
    pub fn parameters(&self) -> &NeighbourPassParameters {
        &self.parameters
    }

    /// Replaces the parameters, for every query (a batch is set by [`PassBuffers::set_batch`]).
    pub fn set(&mut self, context: &GpuContext, parameters: NeighbourPassParameters) {
        self.write(context, parameters.with_batch(None));
    }

    /// Restricts the next passes to `batch` of the queries (`None`: every particle).
    pub fn set_batch(&mut self, context: &GpuContext, batch: Option<Batch>) {
        self.write(context, self.parameters.with_batch(batch));
    }

    fn write(&mut self, context: &GpuContext, parameters: NeighbourPassParameters) {
        self.parameters = parameters;
        context
            .queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.parameters));
    }

    /// Query slots of the current batch: what a pass dispatches.
    pub fn queries(&self) -> u32 {
        self.parameters.batch_end - self.parameters.batch_first
    }

    /// The bind-group entries of the pass over `particles` and the current list buffers (or
    /// the placeholders), to which a structure adds its own.
    pub fn entries<'a>(&'a self, particles: &'a ParticleBuffers) -> Vec<(u32, &'a wgpu::Buffer)> {
        self.entries_over(particles, [&particles.positions, &particles.velocities])
    }

    /// [`Self::entries`] with the positions and velocities the pass reads taken from
    /// `searched` instead (the grid's sorted copy) and the rest from `particles`.
    pub fn entries_over<'a>(
        &'a self,
        particles: &'a ParticleBuffers,
        [positions, velocities]: [&'a wgpu::Buffer; 2],
    ) -> Vec<(u32, &'a wgpu::Buffer)> {
        use binding::*;
        let [no_slots, no_offsets] = &self.placeholders;
        let (slots, offsets) = match &self.lists {
            Some(lists) => (&lists.slots, &lists.offsets),
            None => (no_slots, no_offsets),
        };
        vec![
            (PASS_PARAMETERS, &self.uniform),
            (POSITIONS, positions),
            (VELOCITIES, velocities),
            (VISITS, &particles.visits),
            (NEIGHBOUR_COUNTS, &particles.neighbour_counts),
            (NEIGHBOUR_SLOTS, slots),
            (NEIGHBOUR_OFFSETS, offsets),
            (DENSITY, &particles.density),
            (ACCELERATION, &particles.acceleration),
        ]
    }

    /// The uniform alone, for a structure's other passes that read the particle count.
    pub fn uniform(&self) -> &wgpu::Buffer {
        &self.uniform
    }
}
