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
use crate::tree::{ImageLayout, Links};

/// An obstacle in a config: its shape, and where it is and how it moves.
///
/// In JSON the two are one object, `{"shape": "box", "size": [...], "centre": [...], ...}`;
/// the shape's fields are checked against its own variant, so a field of another shape is
/// refused by name.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObstacleConfig {
    /// What the mesh is.
    #[serde(flatten)]
    pub shape: ObstacleShape,
    /// Where it is and how it moves.
    #[serde(flatten)]
    pub motion: RigidMotion,
}

/// An obstacle's mesh, tagged by `shape`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleShape {
    /// A box, as a cube-projected sphere.
    Box {
        /// Full size along x, y, z (m).
        size: [f32; 3],
        /// Grid cells per side of the geometry image.
        #[serde(default = "default_resolution")]
        resolution: usize,
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f32,
        /// Rows of latitude of the geometry image.
        #[serde(default = "default_resolution")]
        resolution: usize,
    },
    /// A cylinder with caps, its axis along y.
    Cylinder {
        /// Radius (m).
        radius: f32,
        /// Height along its axis (m).
        height: f32,
        /// Rows of the geometry image.
        #[serde(default = "default_resolution")]
        resolution: usize,
    },
    /// A flat ramp tilted about z.
    Ramp {
        /// Length (m).
        length: f32,
        /// Width (m).
        width: f32,
        /// Tilt (radians about z).
        #[serde(default)]
        angle: f32,
        /// Grid cells per side of the geometry image.
        #[serde(default = "default_resolution")]
        resolution: usize,
    },
    /// A geometry-image JSON file, relative to the config's folder.
    File {
        /// The file.
        path: PathBuf,
    },
}

/// Where an obstacle is at time 0 and how it moves, rigidly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidMotion {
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

impl RigidMotion {
    /// The JSON fields of the motion; every other field of an obstacle belongs to its shape.
    pub const FIELDS: [&'static str; 4] = ["centre", "rotation", "velocity", "angular_velocity"];
}

impl ObstacleConfig {
    /// Splits an obstacle's JSON object into its shape and motion fields, and deserialises
    /// each; an error names the field's path inside the obstacle (`shape`, `size`, …).
    pub fn from_json(value: serde_json::Value) -> Result<Self, (String, String)> {
        let serde_json::Value::Object(mut fields) = value else {
            return Err((String::new(), "must be an object".into()));
        };
        let mut motion = serde_json::Map::new();
        for name in RigidMotion::FIELDS {
            if let Some(value) = fields.remove(name) {
                motion.insert(name.to_string(), value);
            }
        }
        fn part<T: serde::de::DeserializeOwned>(
            fields: serde_json::Map<String, serde_json::Value>,
            tag: Option<&str>,
        ) -> Result<T, (String, String)> {
            serde_path_to_error::deserialize(serde_json::Value::Object(fields)).map_err(|error| {
                let path = error.path().to_string();
                let path = match (path.as_str(), tag) {
                    (".", Some(tag)) => tag.to_string(),
                    (".", None) => String::new(),
                    _ => path,
                };
                (path, error.into_inner().to_string())
            })
        }
        let motion = part::<RigidMotion>(motion, None)?;
        let shape = part::<ObstacleShape>(fields, Some("shape"))?;
        Ok(Self { shape, motion })
    }
}

impl<'de> Deserialize<'de> for ObstacleConfig {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let value = serde_json::Value::deserialize(deserializer)?;
        Self::from_json(value).map_err(|(path, message)| {
            D::Error::custom(if path.is_empty() {
                message
            } else {
                format!("{path}: {message}")
            })
        })
    }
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
    /// Builds an obstacle from its config; `origin` is the lattice origin (world), `source`
    /// names the config in errors, `index` the entry. A file path is used as given (configs
    /// resolve relative paths against their folder when loaded).
    pub fn from_config(
        config: &ObstacleConfig,
        origin: [f64; 3],
        source: &str,
        index: usize,
    ) -> Result<Self, InputError> {
        let field = |name: &str| format!("obstacles[{index}].{name}");
        let image = Self::mesh(&config.shape, source, &field)?;
        let motion = &config.motion;
        for (name, v) in [
            ("centre", motion.centre),
            ("rotation", motion.rotation),
            ("velocity", motion.velocity),
            ("angular_velocity", motion.angular_velocity),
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
            centre: std::array::from_fn(|k| (motion.centre[k] as f64 - origin[k]) as f32),
            rotation: rotation_from_vector(motion.rotation),
            velocity: motion.velocity,
            angular_velocity: motion.angular_velocity,
        })
    }

    /// The geometry image of `shape`, its sizes checked; `field` names a field in errors.
    fn mesh(
        shape: &ObstacleShape,
        source: &str,
        field: &dyn Fn(&str) -> String,
    ) -> Result<GeometryImage, InputError> {
        let positive = |name: &str, value: f32| -> Result<f32, InputError> {
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                Err(InputError::new(
                    source,
                    field(name),
                    format!("must be a positive number, got {value}"),
                ))
            }
        };
        let resolution = |n: usize| -> Result<usize, InputError> {
            if (2..=512).contains(&n) {
                Ok(n)
            } else {
                Err(InputError::new(
                    source,
                    field("resolution"),
                    format!("must be between 2 and 512, got {n}"),
                ))
            }
        };
        Ok(match shape {
            ObstacleShape::Box {
                size,
                resolution: n,
            } => {
                for (k, &s) in size.iter().enumerate() {
                    positive(&format!("size[{k}]"), s)?;
                }
                GeometryImage::cuboid(size.map(|s| s / 2.0), resolution(*n)?)
            }
            ObstacleShape::Sphere {
                radius,
                resolution: n,
            } => GeometryImage::sphere(positive("radius", *radius)?, resolution(*n)?),
            ObstacleShape::Cylinder {
                radius,
                height,
                resolution: n,
            } => GeometryImage::cylinder(
                positive("radius", *radius)?,
                positive("height", *height)?,
                resolution(*n)?,
            ),
            ObstacleShape::Ramp {
                length,
                width,
                angle,
                resolution: n,
            } => {
                if !angle.is_finite() {
                    return Err(InputError::new(source, field("angle"), "must be finite"));
                }
                GeometryImage::ramp(
                    positive("length", *length)?,
                    positive("width", *width)?,
                    *angle,
                    resolution(*n)?,
                )
            }
            ObstacleShape::File { path } => GeometryImage::load(path)?,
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
    let padding = crate::tree::ABSOLUTE_PADDING_STEPS * state.lattice.spacing;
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
