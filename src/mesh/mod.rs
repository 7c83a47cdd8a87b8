//! Particles against moving meshes (Section 4 of the paper): obstacles stored as geometry
//! images ([`geometry`]), a bounding-sphere tree over their blocks built by the particle
//! tree's reduction and rebuilt every step as the mesh moves ([`tree`]), and a collision query
//! per particle segment with its response ([`collide`], the CPU reference; the GPU version is
//! `shaders/mesh.wgsl`, driven by [`crate::gpu::mesh`]). An [`Obstacle`] moves rigidly:
//! translation and rotation from the config.

pub mod collide;
pub mod geometry;
pub mod tree;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

pub use geometry::GeometryImage;

use crate::error::InputError;
use crate::gpu::image::ImageLayout;
use crate::gpu::quadtree::links::Links;

/// An obstacle in a config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleConfig {
    /// `box`, `sphere`, `cylinder`, `ramp` or `file`.
    pub shape: String,
    /// Box: full size along x, y, z (m).
    #[serde(default)]
    pub size: Option<[f32; 3]>,
    /// Sphere and cylinder: radius (m).
    #[serde(default)]
    pub radius: Option<f32>,
    /// Cylinder: height along its axis (m).
    #[serde(default)]
    pub height: Option<f32>,
    /// Ramp: length and width (m) and tilt (radians about z).
    #[serde(default)]
    pub length: Option<f32>,
    /// Ramp width (m).
    #[serde(default)]
    pub width: Option<f32>,
    /// Ramp tilt (radians).
    #[serde(default)]
    pub angle: Option<f32>,
    /// File: a geometry-image JSON file, relative to the config's folder.
    #[serde(default)]
    pub path: Option<PathBuf>,
    /// Rows of latitude (or grid cells) of generated shapes.
    #[serde(default = "default_resolution")]
    pub resolution: usize,
    /// Centre at time 0 (m, world coordinates).
    pub centre: [f32; 3],
    /// Rotation at time 0, axis × angle (radians).
    #[serde(default)]
    pub rotation: [f32; 3],
    /// Translation velocity (m/s).
    #[serde(default)]
    pub velocity: [f32; 3],
    /// Angular velocity about the centre, axis × rate (rad/s).
    #[serde(default)]
    pub angular_velocity: [f32; 3],
}

fn default_resolution() -> usize {
    16
}

/// A 3×3 rotation, rows.
pub type Rotation = [[f32; 3]; 3];

/// Rodrigues: the rotation by `|w|` radians about `w`.
pub fn rotation_from_vector(w: [f32; 3]) -> Rotation {
    let w = w.map(|x| x as f64);
    let angle = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if angle < 1e-15 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let k = w.map(|x| x / angle);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [
            c + k[0] * k[0] * t,
            k[0] * k[1] * t - k[2] * s,
            k[0] * k[2] * t + k[1] * s,
        ],
        [
            k[1] * k[0] * t + k[2] * s,
            c + k[1] * k[1] * t,
            k[1] * k[2] * t - k[0] * s,
        ],
        [
            k[2] * k[0] * t - k[1] * s,
            k[2] * k[1] * t + k[0] * s,
            c + k[2] * k[2] * t,
        ],
    ]
    .map(|row| row.map(|x| x as f32))
}

fn multiply(a: &Rotation, b: &Rotation) -> Rotation {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn transpose(a: &Rotation) -> Rotation {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

fn apply(r: &Rotation, p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
}

/// Where a rigid obstacle is at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation from the mesh's frame.
    pub rotation: Rotation,
    /// Centre, in lattice-relative coordinates.
    pub centre: [f32; 3],
}

impl Pose {
    /// Mesh frame to lattice-relative coordinates.
    pub fn to_world(&self, p: [f32; 3]) -> [f32; 3] {
        let r = apply(&self.rotation, p);
        std::array::from_fn(|k| r[k] + self.centre[k])
    }
}

/// An obstacle ready to simulate: its mesh and its rigid motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// The mesh, in its own frame.
    pub image: GeometryImage,
    /// Centre at time 0, lattice-relative.
    pub centre: [f32; 3],
    /// Rotation at time 0.
    pub rotation: Rotation,
    /// Translation velocity.
    pub velocity: [f32; 3],
    /// Angular velocity (axis × rate).
    pub angular_velocity: [f32; 3],
    /// The block image's layout.
    pub layout: ImageLayout,
    /// The tree's links (fixed per size).
    pub links: Links,
}

impl Obstacle {
    /// Builds an obstacle from its config; `origin` is the lattice origin (world), `folder`
    /// resolves a relative file path, `source` names the config in errors, `index` the entry.
    pub fn from_config(
        config: &ObstacleConfig,
        origin: [f64; 3],
        folder: &std::path::Path,
        source: &str,
        index: usize,
    ) -> Result<Self, InputError> {
        let field = |name: &str| format!("obstacles[{index}].{name}");
        let positive = |name: &str, value: Option<f32>| -> Result<f32, InputError> {
            match value {
                Some(v) if v.is_finite() && v > 0.0 => Ok(v),
                Some(v) => Err(InputError::new(
                    source,
                    field(name),
                    format!("must be a positive number, got {v}"),
                )),
                None => Err(InputError::new(
                    source,
                    field(name),
                    format!("is required for a {}", config.shape),
                )),
            }
        };
        if !(2..=512).contains(&config.resolution) {
            return Err(InputError::new(
                source,
                field("resolution"),
                format!("must be between 2 and 512, got {}", config.resolution),
            ));
        }
        let n = config.resolution;
        let image = match config.shape.as_str() {
            "box" => {
                let size = config.size.ok_or_else(|| {
                    InputError::new(source, field("size"), "is required for a box")
                })?;
                for (k, &s) in size.iter().enumerate() {
                    positive(&format!("size[{k}]"), Some(s))?;
                }
                GeometryImage::cuboid(size.map(|s| s / 2.0), n)
            }
            "sphere" => GeometryImage::sphere(positive("radius", config.radius)?, n),
            "cylinder" => GeometryImage::cylinder(
                positive("radius", config.radius)?,
                positive("height", config.height)?,
                n,
            ),
            "ramp" => {
                let angle = config.angle.unwrap_or(0.0);
                if !angle.is_finite() {
                    return Err(InputError::new(source, field("angle"), "must be finite"));
                }
                GeometryImage::ramp(
                    positive("length", config.length)?,
                    positive("width", config.width)?,
                    angle,
                    n,
                )
            }
            "file" => {
                let path = config.path.as_ref().ok_or_else(|| {
                    InputError::new(source, field("path"), "is required for a file")
                })?;
                GeometryImage::load(&folder.join(path))?
            }
            other => {
                return Err(InputError::new(
                    source,
                    field("shape"),
                    format!("unknown shape `{other}`; one of box, sphere, cylinder, ramp, file"),
                ));
            }
        };
        for (name, v) in [
            ("centre", config.centre),
            ("rotation", config.rotation),
            ("velocity", config.velocity),
            ("angular_velocity", config.angular_velocity),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(InputError::new(source, field(name), "must be finite"));
            }
        }
        let layout = tree::block_layout(&image);
        Ok(Self {
            links: Links::new(&layout),
            layout,
            image,
            centre: std::array::from_fn(|k| (config.centre[k] as f64 - origin[k]) as f32),
            rotation: rotation_from_vector(config.rotation),
            velocity: config.velocity,
            angular_velocity: config.angular_velocity,
        })
    }

    /// The pose at simulated time `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let spin = rotation_from_vector(self.angular_velocity.map(|w| (w as f64 * t) as f32));
        Pose {
            rotation: multiply(&spin, &self.rotation),
            centre: std::array::from_fn(|k| {
                (self.centre[k] as f64 + self.velocity[k] as f64 * t) as f32
            }),
        }
    }

    /// Vertices at time `t`, lattice-relative.
    pub fn world_vertices(&self, t: f64) -> Vec<[f32; 3]> {
        let pose = self.pose(t);
        self.image
            .vertices
            .iter()
            .map(|&v| pose.to_world(v))
            .collect()
    }

    /// Where a point that moved with the obstacle from `before` to `after` would be: carries a
    /// particle's previous position along, so that the segment test sees relative motion.
    pub fn carry(&self, before: &Pose, after: &Pose, p: [f32; 3]) -> [f32; 3] {
        let local = apply(
            &transpose(&before.rotation),
            std::array::from_fn(|k| p[k] - before.centre[k]),
        );
        after.to_world(local)
    }

    /// The velocity of the obstacle's surface at `p` (lattice-relative) at `pose`.
    pub fn surface_velocity(&self, pose: &Pose, p: [f32; 3]) -> [f32; 3] {
        let r: [f32; 3] = std::array::from_fn(|k| p[k] - pose.centre[k]);
        let w = self.angular_velocity;
        let spin = [
            w[1] * r[2] - w[2] * r[1],
            w[2] * r[0] - w[0] * r[2],
            w[0] * r[1] - w[1] * r[0],
        ];
        std::array::from_fn(|k| self.velocity[k] + spin[k])
    }
}

/// What the collision pass measured in one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CollisionStatistics {
    /// Particles that hit an obstacle.
    pub hits: usize,
    /// Most mesh-tree nodes one particle's queries visited.
    pub max_visits: u32,
    /// Mean mesh-tree nodes visited per particle.
    pub mean_visits: f64,
}

/// The response to a hit: move to the hit point pushed out by `push` along the facing normal,
/// and reflect the normal part of the velocity relative to the surface with `restitution`.
pub fn respond(
    hit: &collide::Hit,
    velocity: &mut [f32; 3],
    surface: [f32; 3],
    push: f32,
    restitution: f32,
) -> [f32; 3] {
    let n = hit.normal;
    let relative: [f32; 3] = std::array::from_fn(|k| velocity[k] - surface[k]);
    let normal_speed = relative[0] * n[0] + relative[1] * n[1] + relative[2] * n[2];
    if normal_speed < 0.0 {
        for k in 0..3 {
            velocity[k] -= (1.0 + restitution) * normal_speed * n[k];
        }
    }
    std::array::from_fn(|k| hit.point[k] + push * n[k])
}

/// Fraction of `h` by which a colliding particle is pushed off the surface.
pub const PUSH_FRACTION: f32 = 0.05;

/// The CPU collision pass of one step, for every obstacle: `previous` are the positions before
/// the step at time `t0`, the state holds the integrated ones at `t1`. Positions are snapped
/// and kept in the tank afterwards.
pub fn collide_all_cpu(
    obstacles: &[Obstacle],
    previous: &[[f32; 3]],
    state: &mut crate::sph::ParticleState,
    parameters: &crate::sph::SphParameters,
    t0: f64,
    t1: f64,
) -> CollisionStatistics {
    use rayon::prelude::*;
    let padding = crate::gpu::quadtree::build::ABSOLUTE_PADDING_STEPS * state.lattice.spacing;
    let push = PUSH_FRACTION * parameters.support_radius;
    let lattice = state.lattice;
    let mut statistics = CollisionStatistics::default();
    let mut total_visits = 0u64;
    for obstacle in obstacles {
        let (before, after) = (obstacle.pose(t0), obstacle.pose(t1));
        let world = obstacle.world_vertices(t1);
        let (layout, nodes) = tree::build_cpu(&obstacle.image, &world, padding);
        let mesh_tree = collide::MeshTree::of(obstacle, &world, &layout, &nodes, padding);
        let outcomes: Vec<(u32, bool)> = state
            .positions
            .par_iter_mut()
            .zip(state.velocities.par_iter_mut())
            .zip(previous.par_iter())
            .map(|((x, v), &p)| {
                let start = obstacle.carry(&before, &after, p);
                let (hit, visits) = mesh_tree.collide(start, *x);
                if let Some(hit) = hit {
                    let surface = obstacle.surface_velocity(&after, hit.point);
                    let moved = respond(&hit, v, surface, push, parameters.wall_restitution);
                    *x = std::array::from_fn(|k| {
                        lattice.snap(moved[k].clamp(parameters.tank_min[k], parameters.tank_max[k]))
                    });
                }
                (visits, hit.is_some())
            })
            .collect();
        statistics.hits += outcomes.iter().filter(|(_, hit)| *hit).count();
        statistics.max_visits = statistics
            .max_visits
            .max(outcomes.iter().map(|(v, _)| *v).max().unwrap_or(0));
        total_visits += outcomes.iter().map(|(v, _)| *v as u64).sum::<u64>();
    }
    statistics.mean_visits = total_visits as f64 / state.len().max(1) as f64;
    statistics
}
