//! Initial states: the breaking dam, a seeded random box, and particles from a CSV file.
//!
//! A [`Scene`] turns a validated [`SceneConfig`] into a [`ParticleState`] on the exact lattice
//! and the [`SphParameters`] that go with it. The particle count sets the resolution:
//! `m = ρ0 V / n` and `h = (3 x m / (4 π ρ0))^(1/3)` for `x` kernel particles. Points files
//! (CSV, VTK or PLY, ids in file order) are read by [`crate::points`].

use crate::config::{Config, DamBreak, PointsFile, SceneConfig, SphConfig, Sweep, UniformBox};
use crate::error::InputError;
use crate::lattice::Lattice;
use crate::mesh::Obstacle;
use crate::mesh::collide::inside_mesh;
use crate::rng::SplitMix64;
use crate::sph::{self, ParticleState, SphParameters};

/// An initial state with the parameters to simulate it.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Particles at step 0.
    pub state: ParticleState,
    /// The SPH parameters, time step included.
    pub parameters: SphParameters,
    /// Obstacles the particles collide with.
    pub obstacles: Vec<Obstacle>,
}

/// What the particle count or the radius sets: the lattice, `h`, the mass and the tank on
/// that lattice.
struct Resolution {
    lattice: Lattice,
    support_radius: f32,
    particle_mass: f32,
    tank: [f32; 3],
}

/// The particles of a scene, their resolution and the expected flow.
struct Placement {
    positions: Vec<[f32; 3]>,
    resolution: Resolution,
    /// The fastest flow expected, for the CFL bound (m/s).
    expected_speed: f32,
}

impl Scene {
    /// Builds the scene a config describes; `source` names the config in errors.
    pub fn from_config(config: &Config, source: &str) -> Result<Self, InputError> {
        let sph = &config.sph;
        let placement = match &config.scene {
            SceneConfig::DamBreak(dam) => place_dam_break(dam, sph, source)?,
            SceneConfig::UniformBox(uniform) => {
                place_uniform_box(uniform, sph, config.seed, source)?
            }
            SceneConfig::PointsFile(points) => place_points_file(points, sph, source)?,
        };
        let parameters = parameters(&placement, sph, config.time_step);
        if parameters.bed_friction_viscosity > 0.0 {
            let [x, z] = sph::BedWetting::bins_for(&parameters);
            if x.saturating_mul(z) > sph::MOST_BED_BINS {
                return Err(InputError::new(
                    source,
                    "sph.bed_friction_viscosity",
                    format!(
                        "the bed friction cuts the tank's floor into {x} × {z} bins of the rest \
                         particle spacing, more than the {} allowed; use fewer particles or a \
                         smaller tank",
                        sph::MOST_BED_BINS
                    ),
                ));
            }
        }
        let obstacles = obstacles(config, &placement, source)?;
        let n = placement.positions.len();
        Ok(Scene {
            state: ParticleState {
                positions: placement.positions,
                velocities: vec![[0.0; 3]; n],
                lattice: placement.resolution.lattice,
            },
            parameters,
            obstacles,
        })
    }
}

/// The SPH parameters of a placement, the time step bounded by CFL.
fn parameters(placement: &Placement, sph: &SphConfig, time_step: f32) -> SphParameters {
    let mut parameters = SphParameters {
        rest_density: sph.rest_density,
        gas_stiffness: sph.gas_stiffness,
        viscosity: sph.viscosity,
        clamp_negative_pressure: sph.clamp_negative_pressure,
        gravity: [0.0, -sph.gravity, 0.0],
        wall_restitution: sph.wall_restitution,
        particle_mass: placement.resolution.particle_mass,
        support_radius: placement.resolution.support_radius,
        time_step,
        tank_min: [0.0; 3],
        tank_max: placement.resolution.tank,
        walls: sph.walls,
        bed_friction_viscosity: sph.bed_friction_viscosity,
    };
    parameters.time_step =
        time_step.min(sph::stable_time_step(&parameters, placement.expected_speed));
    parameters
}

/// The lattice, mass and support radius of `n` particles filling `volume` at rest, and the
/// tank of `size` snapped onto that lattice and checked against its extent.
fn resolution(
    n: usize,
    volume: f64,
    size: [f32; 3],
    sph: &SphConfig,
    source: &str,
) -> Result<Resolution, InputError> {
    let mass = sph::particle_mass(sph.rest_density, volume, n);
    let support_radius = sph::support_radius(sph.kernel_particles, mass, sph.rest_density);
    // The radius is derived, so an error names what the user wrote that it comes from.
    let lattice = Lattice::for_support_radius(support_radius).map_err(|e| {
        InputError::new(
            source,
            "scene.particles",
            format!(
                "the support radius derived from it, sph.kernel_particles and sph.rest_density (h = {support_radius} m) cannot be used: {}",
                e.message
            ),
        )
    })?;
    let tank = size.map(|s| lattice.snap(s));
    for (axis, &extent) in tank.iter().enumerate() {
        lattice.check_extent(extent as f64, axis, source)?;
    }
    Ok(Resolution {
        lattice,
        support_radius,
        particle_mass: mass,
        tank,
    })
}

/// Martin & Moyce's column: particles on a near-cubic grid filling `a × 2a × d` in the corner.
fn place_dam_break(dam: &DamBreak, sph: &SphConfig, source: &str) -> Result<Placement, InputError> {
    let n = single_count(&dam.particles, source)?;
    let (a, d) = (dam.column_width as f64, dam.column_depth as f64);
    let volume = a * 2.0 * a * d;
    let resolution = resolution(n, volume, dam.tank, sph, source)?;
    let lattice = resolution.lattice;
    let spacing = (volume / n as f64).cbrt();
    let across = ((a / spacing).round() as usize).max(1);
    let deep = ((d / spacing).round() as usize).max(1);
    let (sx, sz) = (a / across as f64, d / deep as f64);
    let sy = spacing * spacing / (sx * sz) * spacing;
    let positions = (0..n)
        .map(|i| {
            let (layer, rest) = (i / (across * deep), i % (across * deep));
            let (row, column) = (rest / across, rest % across);
            lattice.snap_point([
                ((column as f64 + 0.5) * sx) as f32,
                ((layer as f64 + 0.5) * sy) as f32,
                ((row as f64 + 0.5) * sz) as f32,
            ])
        })
        .collect();
    Ok(Placement {
        positions,
        resolution,
        expected_speed: (2.0 * sph.gravity.abs() * 2.0 * dam.column_width).sqrt(),
    })
}

/// Seeded uniformly random particles filling the box, which is also the tank.
fn place_uniform_box(
    uniform: &UniformBox,
    sph: &SphConfig,
    seed: u64,
    source: &str,
) -> Result<Placement, InputError> {
    let n = single_count(&uniform.particles, source)?;
    let volume: f64 = uniform.size.iter().map(|&s| s as f64).product();
    let resolution = resolution(n, volume, uniform.size, sph, source)?;
    let (lattice, tank) = (resolution.lattice, resolution.tank);
    let mut random = SplitMix64::new(seed);
    let positions = (0..n)
        .map(|_| {
            let p: [f32; 3] =
                std::array::from_fn(|axis| (random.next_f64() * tank[axis] as f64) as f32);
            lattice.snap_point(p)
        })
        .collect();
    Ok(Placement {
        positions,
        resolution,
        expected_speed: (2.0 * sph.gravity.abs() * uniform.size[1]).sqrt(),
    })
}

/// Particles from a CSV file, anchored on the lattice of the given radius; the tank is their
/// bounding box.
fn place_points_file(
    points_file: &PointsFile,
    sph: &SphConfig,
    source: &str,
) -> Result<Placement, InputError> {
    let PointsFile {
        path,
        support_radius,
    } = points_file;
    let points = crate::points::read_points(path)?;
    let label = path.display().to_string();
    let (lattice, positions) =
        Lattice::anchor_points(*support_radius, &points, &label).map_err(|e| {
            if e.source == "radius" {
                InputError::new(source, "scene.support_radius", e.message)
            } else {
                e
            }
        })?;
    let ball = 4.0 / 3.0 * std::f64::consts::PI * (*support_radius as f64).powi(3);
    let tank: [f32; 3] =
        std::array::from_fn(|axis| positions.iter().map(|p| p[axis]).fold(0.0f32, f32::max));
    Ok(Placement {
        positions,
        resolution: Resolution {
            lattice,
            support_radius: *support_radius,
            particle_mass: (sph.rest_density as f64 * ball / sph.kernel_particles as f64) as f32,
            tank,
        },
        expected_speed: (2.0 * sph.gravity.abs() * tank[1]).sqrt(),
    })
}

/// The config's obstacles, refusing one that encloses initial particles.
fn obstacles(
    config: &Config,
    placement: &Placement,
    source: &str,
) -> Result<Vec<Obstacle>, InputError> {
    let mut obstacles = Vec::new();
    for (index, obstacle) in config.obstacles.iter().enumerate() {
        let built =
            Obstacle::from_config(obstacle, placement.resolution.lattice.origin, source, index)?;
        let world = built.world_vertices(0.0);
        if let Some(p) = placement
            .positions
            .iter()
            .find(|&&p| inside_mesh(&built.image, &world, p))
        {
            return Err(InputError::new(
                source,
                format!("obstacles[{index}]"),
                format!("encloses initial particles (one at {p:?}); move it out of the fluid"),
            ));
        }
        obstacles.push(built);
    }
    Ok(obstacles)
}

/// The one particle count of a scene; a sweep must be expanded first.
fn single_count(particles: &Sweep<usize>, source: &str) -> Result<usize, InputError> {
    particles.single().copied().ok_or_else(|| {
        InputError::new(
            source,
            "scene.particles",
            "lists several counts: `neighbench run` sweeps them, `check` takes one",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dam_break_has_the_requested_count_in_the_column() {
        let config = Config::parse(
            r#"{"scene": {"kind": "dam_break", "particles": 1234, "column_width": 0.2,
                "column_depth": 0.1, "tank": [0.8, 0.5, 0.1]}, "steps": 1}"#,
            "t",
        )
        .unwrap();
        let scene = Scene::from_config(&config, "t").unwrap();
        assert_eq!(scene.state.len(), 1234);
        let p = &scene.parameters;
        let expected_mass = 998.29 * 0.2 * 0.4 * 0.1 / 1234.0;
        assert!((p.particle_mass - expected_mass as f32).abs() < 1e-9);
        for x in &scene.state.positions {
            assert!(x[0] <= 0.2 && x[2] <= 0.1 && x[1] <= 0.45, "{x:?}");
            assert_eq!(*x, scene.state.lattice.snap_point(*x));
        }
    }

    #[test]
    fn a_floor_too_large_for_the_bed_friction_is_refused() {
        let config = |tank: &str| {
            Config::parse(
                &format!(
                    r#"{{"scene": {{"kind": "dam_break", "particles": 100000, "column_width": 0.2,
                        "column_depth": 0.1, "tank": {tank}}},
                        "sph": {{"bed_friction_viscosity": 1e-5}}, "steps": 1}}"#
                ),
                "t",
            )
            .unwrap()
        };
        let scene = Scene::from_config(&config("[0.8, 0.5, 0.1]"), "t").unwrap();
        let [x, z] = sph::BedWetting::bins_for(&scene.parameters);
        let spacing = (scene.parameters.particle_mass / scene.parameters.rest_density).cbrt();
        assert_eq!(x, (0.8 / spacing).ceil() as u64);
        assert_eq!(z, (0.1 / spacing).ceil() as u64);
        let error = Scene::from_config(&config("[60.0, 0.5, 60.0]"), "t").unwrap_err();
        assert_eq!(error.field, "sph.bed_friction_viscosity");
        assert!(error.message.contains("bins"), "{error}");
    }
}
