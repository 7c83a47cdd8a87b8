//! The SPH model of Müller, Charypar & Gross (2003) and its CPU step.
//!
//! Kernels: poly6 for density (self term included), the spiky gradient for a symmetric
//! pressure force, the viscosity Laplacian for viscosity; pressure `p = k (ρ − ρ0)`; gravity;
//! the walls of an axis-aligned tank with restitution, optionally mirrored ([`WallModel`]) and
//! with a floor that holds the fluid back by its boundary layer ([`BedWetting`]);
//! semi-implicit (symplectic) Euler; then every position is snapped back onto the lattice. The
//! CPU step consumes neighbour lists by id from any finder and sums each particle's neighbours
//! in ascending id order, so every CPU solver produces bit-identical trajectories. The GPU
//! step (in `shaders/`) uses the same model; collisions with obstacles come after this step,
//! in the CPU solver (`solvers::cpu`).

use rayon::prelude::*;
use serde::Serialize;

use crate::error::SimulationError;
use crate::lattice::Lattice;
use crate::neighbours::NeighbourLists;

/// The physical and numerical parameters of one simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SphParameters {
    /// Rest density `ρ0` (kg/m³).
    pub rest_density: f32,
    /// Gas stiffness `k` of the equation of state `p = k (ρ − ρ0)` (J/kg).
    pub gas_stiffness: f32,
    /// Dynamic viscosity `μ` (Pa·s).
    pub viscosity: f32,
    /// When set, pressures below zero are raised to zero (no tension at free surfaces).
    pub clamp_negative_pressure: bool,
    /// Gravitational acceleration (m/s²), a vector.
    pub gravity: [f32; 3],
    /// Fraction of normal velocity kept (and reversed) at a wall.
    pub wall_restitution: f32,
    /// Mass of every particle (kg).
    pub particle_mass: f32,
    /// Support radius `h` (m).
    pub support_radius: f32,
    /// Time step (s), after the CFL bound.
    pub time_step: f32,
    /// The tank, in lattice-relative coordinates: low corner.
    pub tank_min: [f32; 3],
    /// The tank, in lattice-relative coordinates: high corner.
    pub tank_max: [f32; 3],
    /// How the tank's walls act on the fluid besides the position clamp.
    pub walls: WallModel,
    /// Kinematic viscosity `ν` (m²/s) of the laminar boundary layer on the tank's floor, far
    /// thinner than a particle; 0 turns the bed friction off. See [`BedWetting`].
    pub bed_friction_viscosity: f32,
}

/// How the walls of the tank act on the fluid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallModel {
    /// Positions clamped into the tank with restitution, nothing else (Müller's setup): the
    /// particles in the layer within `h` of a wall miss the neighbours beyond it, so their
    /// density is deficient and they stick to the wall.
    #[default]
    Clamp,
    /// The clamp, plus a mirror of the fluid at rest beyond every wall, integrated exactly
    /// over the half-space: it adds `ρ0 Φ(d)` to the density of a particle at distance `d < h`
    /// and pushes it away with `p Ψ(d) / ρ` (a continuum of boundary particles in the sense of
    /// Akinci et al. 2012, with no second point set to search).
    Mirror,
}

/// The share of a particle's poly6 support beyond a wall at distance `d` (`u = d / h`):
/// `∫ W dV` over the half-space, `1/2` at the wall, `0` from `h` on.
pub fn wall_density_share(distance: f32, support_radius: f32) -> f32 {
    let u = (distance / support_radius).clamp(0.0, 1.0);
    let antiderivative = |u: f32| {
        let u2 = u * u;
        u * (1.0 + u2 * (-4.0 / 3.0 + u2 * (6.0 / 5.0 + u2 * (-4.0 / 7.0 + u2 / 9.0))))
    };
    315.0 / 256.0 * (128.0 / 315.0 - antiderivative(u))
}

/// The spiky kernel integrated over the wall plane at distance `d`: by the divergence theorem,
/// the integral of its gradient over the half-space beyond the wall. `1.5 / h` at the wall.
pub fn wall_force_share(distance: f32, support_radius: f32) -> f32 {
    let s = 1.0 - (distance / support_radius).clamp(0.0, 1.0);
    let s4 = s * s * s * s;
    30.0 / support_radius * (s4 / 4.0 - s4 * s / 5.0)
}

impl SphParameters {
    /// The mirror walls' density at `p` (zero with [`WallModel::Clamp`]).
    pub fn wall_density(&self, p: [f32; 3]) -> f32 {
        if self.walls != WallModel::Mirror {
            return 0.0;
        }
        let h = self.support_radius;
        let share: f32 = (0..3)
            .map(|axis| {
                wall_density_share(p[axis] - self.tank_min[axis], h)
                    + wall_density_share(self.tank_max[axis] - p[axis], h)
            })
            .sum();
        self.rest_density * share
    }

    /// The mirror walls' pressure force at `p` with pressure `pressure`, away from each wall
    /// within `h` (divide by the density; zero with [`WallModel::Clamp`]). The walls are
    /// free-slip: a no-slip mirror with Müller's viscosity holds the column up at the wall.
    pub fn wall_force(&self, p: [f32; 3], pressure: f32) -> [f32; 3] {
        if self.walls != WallModel::Mirror {
            return [0.0; 3];
        }
        let h = self.support_radius;
        std::array::from_fn(|axis| {
            pressure
                * (wall_force_share(p[axis] - self.tank_min[axis], h)
                    - wall_force_share(self.tank_max[axis] - p[axis], h))
        })
    }
}

/// The most bins a floor's wetting record may have (64 MiB of steps).
pub const MOST_BED_BINS: u64 = 1 << 24;

/// The wetting record of the tank's floor, for the bed friction: the floor (the low `y` wall,
/// under gravity) cut into square bins one rest particle spacing wide, each holding the first
/// step at which a particle of the first layer stood over it (`u32::MAX` while dry).
///
/// The floor's boundary layer is Stokes' first problem: fluid sliding at `u` over a bed that
/// has been wet for a time `t` feels the shear stress `τ = ρ u √(ν / (π t))`. The particles
/// of the first layer (within one rest spacing `s` of the floor) carry it over their
/// footprint `s²`, so their tangential velocity decays at the rate `√(ν / (π t)) / s`,
/// averaged over each step and integrated implicitly ([`bed_friction_factor`]). `t` is
/// counted from the start of the step at which the bin under the particle was first wet; a
/// bed under the fluid at the first step is wet from then.
/// The GPU step (`shaders/sph.wgsl`) keeps the same record with `atomicMin`.
#[derive(Debug, Clone, PartialEq)]
pub struct BedWetting {
    /// Bins along `x` and along `z`.
    pub bins: [u32; 2],
    /// The bins' width, and the first layer's thickness: the rest particle spacing `s` (m).
    pub layer: f32,
    /// `1 / s`.
    pub inverse_layer: f32,
    /// The first wet step of each bin, `x` fastest; empty when the bed friction is off.
    pub first_wet_step: Vec<u32>,
}

impl BedWetting {
    /// The bins along `x` and `z` that the floor of `parameters` is cut into.
    pub fn bins_for(parameters: &SphParameters) -> [u64; 2] {
        let layer = Self::layer_of(parameters) as f64;
        let count = |axis: usize| {
            (((parameters.tank_max[axis] - parameters.tank_min[axis]) as f64 / layer).ceil() as u64)
                .max(1)
        };
        [count(0), count(2)]
    }

    /// The rest particle spacing `(m / ρ0)^(1/3)`.
    fn layer_of(parameters: &SphParameters) -> f32 {
        (parameters.particle_mass / parameters.rest_density).cbrt()
    }

    /// A dry floor for `parameters`, or an inactive record when the bed friction is off.
    /// The scene bounds the bins by [`MOST_BED_BINS`].
    pub fn new(parameters: &SphParameters) -> Self {
        let layer = Self::layer_of(parameters);
        let active = parameters.bed_friction_viscosity > 0.0;
        let [x, z] = if active {
            Self::bins_for(parameters)
        } else {
            [0, 0]
        };
        Self {
            bins: [x as u32, z as u32],
            layer,
            inverse_layer: 1.0 / layer,
            first_wet_step: vec![u32::MAX; (x * z) as usize],
        }
    }

    /// Whether the bed friction acts.
    pub fn is_active(&self) -> bool {
        !self.first_wet_step.is_empty()
    }

    /// The bin under a particle at `p` of the first layer, or `None` above it.
    #[inline]
    pub fn bin(&self, p: [f32; 3], low: [f32; 3]) -> Option<usize> {
        if !self.is_active() || p[1] - low[1] >= self.layer {
            return None;
        }
        let index = |axis: usize, bins: u32| {
            (((p[axis] - low[axis]) * self.inverse_layer)
                .floor()
                .max(0.0) as u32)
                .min(bins - 1)
        };
        Some((index(2, self.bins[1]) * self.bins[0] + index(0, self.bins[0])) as usize)
    }
}

/// The factor that the bed friction leaves of a first-layer particle's tangential velocity
/// in one implicit step of `time_step`, the bed under it wet for `wet_time` (s) when the step
/// starts, the layer `1 / inverse_layer` thick. The rate `√(ν / (π t)) / s` is averaged over
/// the step, `2 √(ν / π) / ((√(t + dt) + √t) s)`, so that the impulses of successive steps
/// add up to Stokes' exactly, from the singular first one on.
#[inline]
pub fn bed_friction_factor(
    viscosity: f32,
    wet_time: f32,
    inverse_layer: f32,
    time_step: f32,
) -> f32 {
    let rate = 2.0 * (viscosity / std::f32::consts::PI).sqrt() * inverse_layer
        / ((wet_time + time_step).sqrt() + wet_time.sqrt());
    1.0 / (1.0 + rate * time_step)
}

impl SphParameters {
    /// The equation of state `p = k (ρ − ρ0)`, floored at zero when
    /// [`clamp_negative_pressure`](Self::clamp_negative_pressure) is set.
    #[inline]
    pub fn pressure(&self, density: f32) -> f32 {
        let pressure = self.gas_stiffness * (density - self.rest_density);
        if self.clamp_negative_pressure {
            pressure.max(0.0)
        } else {
            pressure
        }
    }
}

/// The three kernel constants, precomputed for one support radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kernels {
    /// `h²`.
    pub support_radius_squared: f32,
    /// `315 / (64 π h⁹)`: poly6 is this times `(h² − r²)³`.
    pub poly6: f32,
    /// `45 / (π h⁶)`: the spiky gradient is minus this times `(h − r)² r̂`.
    pub spiky_gradient: f32,
    /// `45 / (π h⁶)`: the viscosity Laplacian is this times `(h − r)`.
    pub viscosity_laplacian: f32,
}

impl Kernels {
    /// The kernel constants for support radius `h`.
    pub fn new(support_radius: f32) -> Self {
        let h = support_radius as f64;
        let pi = std::f64::consts::PI;
        Self {
            support_radius_squared: support_radius * support_radius,
            poly6: (315.0 / (64.0 * pi * h.powi(9))) as f32,
            spiky_gradient: (45.0 / (pi * h.powi(6))) as f32,
            viscosity_laplacian: (45.0 / (pi * h.powi(6))) as f32,
        }
    }

    /// `W_poly6` at squared distance `r2` (zero outside the support).
    #[inline(always)]
    pub fn poly6(&self, r2: f32) -> f32 {
        let d = (self.support_radius_squared - r2).max(0.0);
        self.poly6 * d * d * d
    }
}

/// Mass of one particle when `n` particles fill volume `V` at rest density: `ρ0 V / n`.
pub fn particle_mass(rest_density: f32, volume: f64, particles: usize) -> f32 {
    (rest_density as f64 * volume / particles as f64) as f32
}

/// Support radius holding `x` particles of mass `m` at rest: `(3 x m / (4 π ρ0))^(1/3)`.
pub fn support_radius(kernel_particles: f32, particle_mass: f32, rest_density: f32) -> f32 {
    (3.0 * kernel_particles as f64 * particle_mass as f64
        / (4.0 * std::f64::consts::PI * rest_density as f64))
        .cbrt() as f32
}

/// The largest stable time step: a CFL bound with the speed of sound `√k` plus the fastest
/// expected flow, and the viscous diffusion bound `0.125 h² ρ0 / μ`.
pub fn stable_time_step(parameters: &SphParameters, expected_speed: f32) -> f32 {
    let h = parameters.support_radius;
    let sound = parameters.gas_stiffness.max(0.0).sqrt();
    let mut bound = 0.4 * h / (sound + expected_speed).max(1e-6);
    if parameters.viscosity > 0.0 {
        bound = bound.min(0.125 * h * h * parameters.rest_density / parameters.viscosity);
    }
    bound
}

/// Particle positions and velocities by id, on one lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleState {
    /// Positions relative to the lattice origin, snapped.
    pub positions: Vec<[f32; 3]>,
    /// Velocities (m/s).
    pub velocities: Vec<[f32; 3]>,
    /// The lattice the positions lie on.
    pub lattice: Lattice,
}

impl ParticleState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// What one CPU step computed, per particle by id, before integrating.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepFields {
    /// Density `ρ` (kg/m³).
    pub density: Vec<f32>,
    /// Pressure `p` (Pa).
    pub pressure: Vec<f32>,
    /// Acceleration, gravity included (m/s²).
    pub acceleration: Vec<[f32; 3]>,
}

/// Densities by poly6, self term included, summed over each list in ascending id order.
pub fn densities(
    state: &ParticleState,
    lists: &NeighbourLists,
    parameters: &SphParameters,
) -> Vec<f32> {
    let kernels = Kernels::new(parameters.support_radius);
    let mass = parameters.particle_mass;
    let positions = &state.positions;
    (0..state.len())
        .into_par_iter()
        .map(|i| {
            let p = positions[i];
            let mut sum = kernels.poly6(0.0);
            for &j in lists.neighbours(i) {
                sum += kernels.poly6(crate::neighbours::distance_squared(
                    p,
                    positions[j as usize],
                ));
            }
            mass * sum + parameters.wall_density(p)
        })
        .collect()
}

/// Accelerations from the symmetric spiky pressure force, viscosity and gravity.
pub fn accelerations(
    state: &ParticleState,
    lists: &NeighbourLists,
    parameters: &SphParameters,
    density: &[f32],
    pressure: &[f32],
) -> Vec<[f32; 3]> {
    let kernels = Kernels::new(parameters.support_radius);
    let h = parameters.support_radius;
    let mass = parameters.particle_mass;
    let viscosity = parameters.viscosity;
    let positions = &state.positions;
    let velocities = &state.velocities;
    (0..state.len())
        .into_par_iter()
        .map(|i| {
            let (p, v) = (positions[i], velocities[i]);
            let mut force = [0.0f32; 3];
            for &j in lists.neighbours(i) {
                let j = j as usize;
                let q = positions[j];
                let delta = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                let r2 = delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2];
                let r = r2.sqrt();
                let falloff = h - r;
                if r > 0.0 {
                    let scale = mass * (pressure[i] + pressure[j]) / (2.0 * density[j])
                        * kernels.spiky_gradient
                        * falloff
                        * falloff
                        / r;
                    for axis in 0..3 {
                        force[axis] += scale * delta[axis];
                    }
                }
                let damping = viscosity * mass / density[j] * kernels.viscosity_laplacian * falloff;
                let w = velocities[j];
                for axis in 0..3 {
                    force[axis] += damping * (w[axis] - v[axis]);
                }
            }
            let wall = parameters.wall_force(p, pressure[i]);
            std::array::from_fn(|axis| {
                (force[axis] + wall[axis]) / density[i] + parameters.gravity[axis]
            })
        })
        .collect()
}

/// Semi-implicit Euler, the bed friction ([`BedWetting`]), tank walls with restitution,
/// lattice snap; fails on a non-finite value or a particle outside the tank, naming `step`
/// and the particle.
pub fn integrate(
    state: &mut ParticleState,
    acceleration: &[[f32; 3]],
    parameters: &SphParameters,
    wetting: &mut BedWetting,
    step: usize,
) -> Result<(), SimulationError> {
    let dt = parameters.time_step;
    let lattice = state.lattice;
    let (low, high) = (parameters.tank_min, parameters.tank_max);
    let restitution = parameters.wall_restitution;
    // The first layer wets the bins under it, at the positions the step starts from.
    if wetting.is_active() {
        for &p in &state.positions {
            if let Some(bin) = wetting.bin(p, low) {
                let first = &mut wetting.first_wet_step[bin];
                *first = (*first).min(step as u32);
            }
        }
    }
    let wetting = &*wetting;
    let bad = state
        .positions
        .par_iter_mut()
        .zip(state.velocities.par_iter_mut())
        .zip(acceleration.par_iter())
        .enumerate()
        .filter_map(|(i, ((x, v), a))| {
            for axis in 0..3 {
                v[axis] += a[axis] * dt;
            }
            if let Some(bin) = wetting.bin(*x, low) {
                let wet_steps = step as u32 - wetting.first_wet_step[bin];
                let factor = bed_friction_factor(
                    parameters.bed_friction_viscosity,
                    wet_steps as f32 * dt,
                    wetting.inverse_layer,
                    dt,
                );
                v[0] *= factor;
                v[2] *= factor;
            }
            for axis in 0..3 {
                x[axis] += v[axis] * dt;
                if !(x[axis].is_finite() && v[axis].is_finite()) {
                    return Some((
                        i,
                        format!("particle {i} has a non-finite position or velocity"),
                    ));
                }
                if x[axis] < low[axis] {
                    x[axis] = low[axis];
                    if v[axis] < 0.0 {
                        v[axis] *= -restitution;
                    }
                } else if x[axis] > high[axis] {
                    x[axis] = high[axis];
                    if v[axis] > 0.0 {
                        v[axis] *= -restitution;
                    }
                }
                x[axis] = lattice.snap(x[axis]);
                if x[axis] < low[axis] || x[axis] > high[axis] {
                    return Some((i, format!("particle {i} left the tank")));
                }
            }
            None
        })
        .min_by_key(|(i, _)| *i);
    match bad {
        Some((_, reason)) => Err(SimulationError { step, reason }),
        None => Ok(()),
    }
}

/// Densities, pressures and accelerations of the current state from its neighbour lists.
pub fn fields(
    state: &ParticleState,
    lists: &NeighbourLists,
    parameters: &SphParameters,
) -> StepFields {
    let density = densities(state, lists, parameters);
    let pressure: Vec<f32> = density
        .iter()
        .map(|&rho| parameters.pressure(rho))
        .collect();
    let acceleration = accelerations(state, lists, parameters, &density, &pressure);
    StepFields {
        density,
        pressure,
        acceleration,
    }
}

/// One whole CPU SPH step from neighbour lists of the current positions: [`fields`], then
/// [`integrate`]. Obstacles are the CPU solver's business (`solvers::cpu`).
pub fn step(
    state: &mut ParticleState,
    wetting: &mut BedWetting,
    lists: &NeighbourLists,
    parameters: &SphParameters,
    step: usize,
) -> Result<StepFields, SimulationError> {
    let fields = fields(state, lists, parameters);
    integrate(state, &fields.acceleration, parameters, wetting, step)?;
    Ok(fields)
}

#[cfg(test)]
mod tests {

    /// The half-space integrals against a direct sum over a fine lattice of the support.
    #[test]
    fn wall_shares_are_the_kernels_integrated_beyond_the_wall() {
        let h = 0.5f32;
        let kernels = Kernels::new(h);
        let steps = 48;
        let dv = (h / steps as f32).powi(3);
        // Distances on cell faces, so that the wall cuts no cell.
        for d in [0.0f32, 0.25, 0.5, 0.75] {
            let (mut density, mut push) = (0.0f64, 0.0f64);
            for i in -steps..steps {
                for j in -steps..steps {
                    for k in -steps..steps {
                        let c = |n: i32| (n as f32 + 0.5) * h / steps as f32;
                        let (x, y, z) = (c(i), c(j), c(k));
                        // The wall plane at distance d below the particle: the mirrored
                        // fluid lies at z < -d.
                        if z >= -d * h {
                            continue;
                        }
                        let r2 = x * x + y * y + z * z;
                        density += (kernels.poly6(r2) * dv) as f64;
                        let r = r2.sqrt();
                        if r < h {
                            // The spiky force on the particle from fluid at (x, y, z): along -z/r.
                            push +=
                                (kernels.spiky_gradient * (h - r) * (h - r) * (-z / r) * dv) as f64;
                        }
                    }
                }
            }
            let (phi, psi) = (wall_density_share(d * h, h), wall_force_share(d * h, h));
            assert!(
                (density as f32 - phi).abs() < 0.01,
                "d = {d} h: {density} vs {phi}"
            );
            assert!(
                (push as f32 - psi).abs() < 0.01 * wall_force_share(0.0, h),
                "d = {d} h: {push} vs {psi}"
            );
        }
        assert!((wall_density_share(0.0, h) - 0.5).abs() < 1e-6);
        assert!(wall_density_share(h, h).abs() < 1e-6);
        assert!((wall_force_share(0.0, h) - 1.5 / h).abs() < 1e-5);
        assert!(wall_force_share(h, h).abs() < 1e-6);
    }

    use super::*;

    #[test]
    fn poly6_integrates_to_one() {
        let h = 0.1f32;
        let kernels = Kernels::new(h);
        // Midpoint rule over the ball, in spherical shells.
        let shells = 2000;
        let mut integral = 0.0f64;
        for s in 0..shells {
            let r = (s as f64 + 0.5) / shells as f64 * h as f64;
            let dr = h as f64 / shells as f64;
            integral +=
                kernels.poly6((r * r) as f32) as f64 * 4.0 * std::f64::consts::PI * r * r * dr;
        }
        assert!((integral - 1.0).abs() < 1e-3, "{integral}");
        assert_eq!(kernels.poly6(h * h * 1.01), 0.0);
    }

    /// Water at rest density over a floor with the bed friction of `viscosity`, no other
    /// force: particles of `particle_mass`, in a tank of `size` from the origin.
    fn frictional_floor(viscosity: f32, particle_mass: f32, size: [f32; 3]) -> SphParameters {
        SphParameters {
            rest_density: 1000.0,
            gas_stiffness: 1.0,
            viscosity: 0.0,
            clamp_negative_pressure: false,
            gravity: [0.0; 3],
            wall_restitution: 0.5,
            particle_mass,
            support_radius: 1.7 * (particle_mass / 1000.0).cbrt(),
            time_step: 1e-3,
            tank_min: [0.0; 3],
            tank_max: size,
            walls: WallModel::Clamp,
            bed_friction_viscosity: viscosity,
        }
    }

    /// A block sliding over the floor, with no other force: the first layer loses momentum as
    /// Stokes' boundary layer says, `2 ρ u √(ν T / π)` per unit area after a time `T`; the
    /// layers above it and the vertical motion are untouched.
    #[test]
    fn a_sliding_block_loses_the_momentum_of_stokes_boundary_layer() {
        let layer = 0.01f32;
        let parameters = frictional_floor(1e-6, 1000.0 * layer * layer * layer, [0.2, 0.1, 0.1]);
        let lattice = Lattice::for_support_radius(parameters.support_radius).unwrap();
        let (columns, layers) = (10usize, 3usize);
        let mut positions = Vec::new();
        for i in 0..columns {
            for k in 0..columns {
                for j in 0..layers {
                    let centre = |n: usize| (n as f32 + 0.5) * layer;
                    positions.push(lattice.snap_point([centre(i), centre(j), centre(k)]));
                }
            }
        }
        let n = positions.len();
        let speed = 0.01f32;
        let mut state = ParticleState {
            positions,
            velocities: vec![[speed, 0.0, speed]; n],
            lattice,
        };
        let mut wetting = BedWetting::new(&parameters);
        assert!((wetting.layer - layer).abs() < 1e-6 * layer);
        let steps = 200;
        for step in 1..=steps {
            integrate(
                &mut state,
                &vec![[0.0; 3]; n],
                &parameters,
                &mut wetting,
                step,
            )
            .unwrap();
        }
        // The first layer's velocity decays as exp(−2 √(ν T / π) / s) under Stokes' stress.
        let time = steps as f32 * parameters.time_step;
        let decay =
            2.0 * (parameters.bed_friction_viscosity * time / std::f32::consts::PI).sqrt() / layer;
        let mass = parameters.particle_mass;
        let expected = (columns * columns) as f32 * mass * speed * (1.0 - (-decay).exp());
        let lost: f32 = state.velocities.iter().map(|v| mass * (speed - v[0])).sum();
        assert!(
            (lost / expected - 1.0).abs() < 0.005,
            "momentum lost {lost}, Stokes {expected}"
        );
        for (p, v) in state.positions.iter().zip(&state.velocities) {
            assert_eq!(v[1], 0.0);
            assert_eq!(v[0], v[2], "both tangential components decay alike");
            if p[1] >= layer {
                assert_eq!(v[0], speed, "a particle above the first layer at {p:?}");
            }
        }
        // The bins under the block are wet from the first step, the rest stay dry.
        let wet = wetting.first_wet_step.iter().filter(|&&s| s == 1).count();
        assert_eq!(wet, columns * columns);
        assert!(
            wetting
                .first_wet_step
                .iter()
                .all(|&s| s == 1 || s == u32::MAX)
        );
    }

    /// Fluid arriving over a dry bin starts a new boundary layer there: its first step on the
    /// bin is slowed as a fresh layer, harder than fluid over a bed wet for long.
    #[test]
    fn the_boundary_layer_restarts_where_the_fluid_arrives() {
        let parameters = frictional_floor(1e-6, 1e-3, [0.1; 3]);
        let mut wetting = BedWetting::new(&parameters);
        let lattice = Lattice::for_support_radius(parameters.support_radius).unwrap();
        // Two particles on the floor, far apart, at rest: only the first bin gets wet.
        let mut state = ParticleState {
            positions: vec![
                lattice.snap_point([0.005, 0.0, 0.005]),
                lattice.snap_point([0.005, 0.05, 0.005]),
            ],
            velocities: vec![[0.0; 3]; 2],
            lattice,
        };
        for step in 1..=100 {
            integrate(&mut state, &[[0.0; 3]; 2], &parameters, &mut wetting, step).unwrap();
        }
        // Now one particle in the old bin and one in a bin far away, both sliding.
        state.positions = vec![
            lattice.snap_point([0.005, 0.0, 0.005]),
            lattice.snap_point([0.085, 0.0, 0.085]),
        ];
        state.velocities = vec![[1.0, 0.0, 0.0]; 2];
        integrate(&mut state, &[[0.0; 3]; 2], &parameters, &mut wetting, 101).unwrap();
        let dt = parameters.time_step;
        let old = bed_friction_factor(1e-6, 100.0 * dt, wetting.inverse_layer, dt);
        let new = bed_friction_factor(1e-6, 0.0, wetting.inverse_layer, dt);
        assert_eq!(state.velocities[0][0], old);
        assert_eq!(state.velocities[1][0], new);
        assert!(new < old);
    }

    #[test]
    fn support_radius_holds_the_kernel_particles() {
        let mass = 0.02;
        let h = support_radius(20.0, mass, 998.29);
        let held = 998.29 * 4.0 / 3.0 * std::f64::consts::PI as f32 * h.powi(3) / mass;
        assert!((held - 20.0).abs() < 1e-3, "{held}");
    }
}
