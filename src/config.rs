//! Run descriptions: the typed, validated form of `bench-configs/*.json`.
//!
//! A [`Config`] names a scene, the SPH parameters (defaults: the standard water set of Müller
//! et al. and Kelager), the number of steps and the time step, the finders to compare, the
//! steps at which they are checked, and a seed. Unknown fields are refused, and [`Config::load`]
//! validates every value up front, so an error names the file, the field and what is allowed
//! before anything runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::mesh::ObstacleConfig;
use crate::solvers;

pub use crate::points::MAX_PARTICLES;

/// A value, or a list of values that a run sweeps (every combination of every sweep).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Sweep<T> {
    /// One value.
    One(T),
    /// Several values, each run in turn.
    Many(Vec<T>),
}

impl<T> Sweep<T> {
    /// Every value, in order.
    pub fn values(&self) -> &[T] {
        match self {
            Sweep::One(value) => std::slice::from_ref(value),
            Sweep::Many(values) => values,
        }
    }

    /// Every value, refusing an empty list.
    pub fn values_checked(&self, source: &str, field: &str) -> Result<&[T], InputError> {
        let values = self.values();
        if values.is_empty() {
            return Err(InputError::new(
                source,
                field,
                "an empty list sweeps nothing; give at least one value",
            ));
        }
        Ok(values)
    }

    /// The value when there is exactly one.
    pub fn single(&self) -> Option<&T> {
        match self.values() {
            [value] => Some(value),
            _ => None,
        }
    }
}

impl<'de, T: serde::de::DeserializeOwned> Deserialize<'de> for Sweep<T> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let value = serde_json::Value::deserialize(deserializer)?;
        if let serde_json::Value::Array(items) = value {
            items
                .into_iter()
                .map(|item| serde_json::from_value(item).map_err(D::Error::custom))
                .collect::<Result<Vec<T>, _>>()
                .map(Sweep::Many)
        } else {
            serde_json::from_value(value)
                .map(Sweep::One)
                .map_err(D::Error::custom)
        }
    }
}

impl<T: Default> Default for Sweep<T> {
    fn default() -> Self {
        Sweep::One(T::default())
    }
}

/// A whole run description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// A short name for reports and results folders.
    #[serde(default = "default_name")]
    pub name: String,
    /// The initial particle configuration.
    pub scene: SceneConfig,
    /// SPH parameters; every field has the standard-water default.
    #[serde(default)]
    pub sph: SphConfig,
    /// Number of SPH steps to simulate.
    pub steps: usize,
    /// Requested time step (s); the CFL bound may make it smaller.
    #[serde(default = "default_time_step")]
    pub time_step: f32,
    /// Finders to compare, by registry name, each optionally with values of its parameters
    /// (`cpu-verlet(skin=0.1)`); every registered finder when absent.
    #[serde(default)]
    pub finders: Option<Vec<String>>,
    /// The reference finder that drives the simulation and that others are compared with;
    /// `cpu-brute` up to 100,000 particles and `cpu-grid` above when absent.
    #[serde(default)]
    pub reference: Option<String>,
    /// Steps (0 = the initial state) at which every finder is checked; `[0, steps]` when absent.
    #[serde(default)]
    pub check_steps: Option<Vec<usize>>,
    /// Seed for every random choice (random scenes, random-swap offsets).
    #[serde(default)]
    pub seed: u64,
    /// Steps simulated first and recorded, but left out of timing summaries.
    #[serde(default)]
    pub warmup_steps: usize,
    /// Values of the finders' parameters, by parameter name (`neighbench finders` lists
    /// them): a number, or a list that sweeps. Each finder runs over the parameters it
    /// declares, every combination, and ignores the rest.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sweeps: BTreeMap<String, Sweep<f64>>,
    /// `sweeps.reorder_every`, as a top-level field (kept from older configs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reorder_every: Option<Sweep<f64>>,
    /// `sweeps.swap_passes`, as a top-level field (kept from older configs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swap_passes: Option<Sweep<f64>>,
    /// `sweeps.pca_lag_steps`, as a top-level field (kept from older configs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pca_lag_steps: Option<Sweep<f64>>,
    /// Read back and record node visits, pairs, density error and the dam front every this
    /// many steps (0 = never).
    #[serde(default = "default_record_every")]
    pub record_every: usize,
    /// Whether `neighbench run` checks each solver's neighbour sets against the reference at
    /// the check steps.
    #[serde(default = "default_true")]
    pub check: bool,
    /// Snapshots of the dam (positions and speeds) kept for the dam figure.
    #[serde(default = "default_snapshots")]
    pub snapshots: usize,
    /// Rigid obstacles (geometry-image meshes) that particles collide with.
    #[serde(default)]
    pub obstacles: Vec<ObstacleConfig>,
}

fn default_record_every() -> usize {
    1
}

fn default_true() -> bool {
    true
}

fn default_snapshots() -> usize {
    4
}

/// The initial particle configuration, tagged by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SceneConfig {
    /// Martin & Moyce's n² = 2 dam break.
    DamBreak(DamBreak),
    /// Seeded uniformly random particles filling a box.
    UniformBox(UniformBox),
    /// Particles read from a CSV file.
    PointsFile(PointsFile),
}

/// A column of width `a`, height `2a`, in the corner of a closed tank at the origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamBreak {
    /// Number of particles, or a list to sweep; sets the resolution.
    pub particles: Sweep<usize>,
    /// Column width `a` along x (m); the column is `2a` high.
    pub column_width: f32,
    /// Column depth along z (m).
    pub column_depth: f32,
    /// Tank size along x, y, z (m).
    pub tank: [f32; 3],
}

/// Seeded uniformly random particles filling a box that is also the tank.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformBox {
    /// Number of particles, or a list to sweep.
    pub particles: Sweep<usize>,
    /// Box size along x, y, z (m).
    pub size: [f32; 3],
}

/// Particles read from a point file (CSV with the header `x,y,z`, legacy VTK or PLY); ids are
/// file order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointsFile {
    /// The point file, relative to the config file's folder.
    pub path: PathBuf,
    /// Support radius `h` (m).
    pub support_radius: f32,
}

impl SceneConfig {
    /// Deserialises a scene's variant on its own, so that an error names the field inside
    /// the scene (serde buffers internally tagged enums and loses the path).
    fn check_fields(scene: &serde_json::Value, source: &str) -> Result<(), InputError> {
        let kinds = "dam_break, uniform_box or points_file";
        let mut fields = scene
            .as_object()
            .cloned()
            .ok_or_else(|| InputError::new(source, "scene", "must be an object"))?;
        let kind = match fields.remove("kind") {
            Some(serde_json::Value::String(kind)) => kind,
            _ => {
                return Err(InputError::new(
                    source,
                    "scene.kind",
                    format!("must be one of {kinds}"),
                ));
            }
        };
        fn fields_of<T: serde::de::DeserializeOwned>(
            fields: serde_json::Map<String, serde_json::Value>,
            source: &str,
        ) -> Result<(), InputError> {
            serde_path_to_error::deserialize::<_, T>(serde_json::Value::Object(fields))
                .map(|_| ())
                .map_err(|error| {
                    let field = format!("scene.{}", error.path());
                    InputError::new(source, field, error.into_inner().to_string())
                })
        }
        match kind.as_str() {
            "dam_break" => fields_of::<DamBreak>(fields, source),
            "uniform_box" => fields_of::<UniformBox>(fields, source),
            "points_file" => fields_of::<PointsFile>(fields, source),
            other => Err(InputError::new(
                source,
                "scene.kind",
                format!("unknown kind `{other}`; must be one of {kinds}"),
            )),
        }
    }
}

/// SPH parameters (Müller et al. 2003), each with the standard-water default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SphConfig {
    /// Rest density `ρ0` (kg/m³).
    pub rest_density: f32,
    /// Gas stiffness `k` (J/kg).
    pub gas_stiffness: f32,
    /// Dynamic viscosity `μ` (Pa·s).
    pub viscosity: f32,
    /// Raise negative pressures to zero. Müller's model has tension (off by default); a stiff
    /// fluid (large `gas_stiffness`) needs the clamp, or surface particles are torn inward.
    pub clamp_negative_pressure: bool,
    /// Gravity (m/s²), pointing along −y.
    pub gravity: f32,
    /// Particles inside one kernel support at rest; sets `h`.
    pub kernel_particles: f32,
    /// Fraction of normal velocity kept at a wall.
    pub wall_restitution: f32,
    /// `clamp` (positions only, Müller's setup) or `mirror` (the fluid at rest mirrored
    /// beyond every wall: density and pressure from the wall layer's missing half).
    pub walls: crate::sph::WallModel,
    /// Kinematic viscosity `ν` (m²/s) of the laminar boundary layer on the tank's floor, which
    /// the particles are far too coarse to resolve: the floor then holds the first layer back
    /// with Stokes' shear stress `ρ u √(ν / (π t))`, `t` the time since the bed got wet
    /// (`sph::BedWetting`). 0 (the default) turns it off. For a run compared with an
    /// experiment at another scale, it is water's viscosity scaled to the experiment's Reynolds
    /// number: `ν_water (L / L_experiment)^(3/2)` at the run's length `L`.
    pub bed_friction_viscosity: f32,
}

impl Default for SphConfig {
    fn default() -> Self {
        Self {
            rest_density: 998.29,
            gas_stiffness: 3.0,
            viscosity: 3.5,
            clamp_negative_pressure: false,
            gravity: 9.81,
            kernel_particles: 20.0,
            wall_restitution: 0.5,
            walls: crate::sph::WallModel::Clamp,
            bed_friction_viscosity: 0.0,
        }
    }
}

fn default_name() -> String {
    "run".into()
}

fn default_time_step() -> f32 {
    0.01
}

/// The error for `field` of `source`, saying what is allowed and what was given.
fn out_of_range(
    source: &str,
    field: &str,
    allowed: &str,
    got: impl std::fmt::Display,
) -> InputError {
    InputError::new(source, field, format!("must be {allowed}, got {got}"))
}

fn positive(source: &str, field: &str, value: f32) -> Result<(), InputError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(out_of_range(
            source,
            field,
            "a positive finite number",
            value,
        ))
    }
}

fn non_negative(source: &str, field: &str, value: f32) -> Result<(), InputError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(out_of_range(source, field, "a finite number >= 0", value))
    }
}

fn particle_count(source: &str, field: &str, value: usize) -> Result<(), InputError> {
    if (1..=MAX_PARTICLES).contains(&value) {
        Ok(())
    } else {
        Err(out_of_range(
            source,
            field,
            &format!("between 1 and {MAX_PARTICLES}"),
            value,
        ))
    }
}

/// Checks that every name is a registered finder, with values it takes where a spec gives
/// them (`cpu-verlet(skin=0.1)`).
pub fn validate_finder_names(
    source: &str,
    field: &str,
    names: &[String],
) -> Result<(), InputError> {
    if names.is_empty() {
        return Err(InputError::new(
            source,
            field,
            "must name at least one finder",
        ));
    }
    for name in names {
        solvers::FinderChoice::parse(name, source, field)?;
    }
    Ok(())
}

/// Every count of a particle sweep in range, and at least one.
fn validate_particle_counts(particles: &Sweep<usize>, source: &str) -> Result<(), InputError> {
    for &count in particles.values_checked(source, "scene.particles")? {
        particle_count(source, "scene.particles", count)?;
    }
    Ok(())
}

impl DamBreak {
    fn validate(&self, source: &str) -> Result<(), InputError> {
        let DamBreak {
            particles,
            column_width,
            column_depth,
            tank,
        } = self;
        validate_particle_counts(particles, source)?;
        positive(source, "scene.column_width", *column_width)?;
        positive(source, "scene.column_depth", *column_depth)?;
        for (axis, &size) in tank.iter().enumerate() {
            positive(source, &format!("scene.tank[{axis}]"), size)?;
        }
        let column = [*column_width, 2.0 * column_width, *column_depth];
        for axis in 0..3 {
            if tank[axis] < column[axis] {
                return Err(out_of_range(
                    source,
                    &format!("scene.tank[{axis}]"),
                    &format!("at least the column's {} m", column[axis]),
                    tank[axis],
                ));
            }
        }
        Ok(())
    }
}

impl SphConfig {
    fn validate(&self, source: &str) -> Result<(), InputError> {
        positive(source, "sph.rest_density", self.rest_density)?;
        positive(source, "sph.gas_stiffness", self.gas_stiffness)?;
        non_negative(source, "sph.viscosity", self.viscosity)?;
        non_negative(
            source,
            "sph.bed_friction_viscosity",
            self.bed_friction_viscosity,
        )?;
        if !(self.gravity.is_finite() && self.gravity.abs() <= 1000.0) {
            return Err(out_of_range(
                source,
                "sph.gravity",
                "between -1000 and 1000",
                self.gravity,
            ));
        }
        if !(1.0..=1000.0).contains(&self.kernel_particles) {
            return Err(out_of_range(
                source,
                "sph.kernel_particles",
                "between 1 and 1000",
                self.kernel_particles,
            ));
        }
        if !(0.0..=1.0).contains(&self.wall_restitution) {
            return Err(out_of_range(
                source,
                "sph.wall_restitution",
                "between 0 and 1",
                self.wall_restitution,
            ));
        }
        Ok(())
    }
}

/// Refuses JSON arrays where objects belong: serde would otherwise take `"sph": [1, 2]` as
/// its fields in order, or a whole config written as an array.
fn check_objects(config: &serde_json::Value, source: &str) -> Result<(), InputError> {
    if !config.is_object() {
        return Err(InputError::new(
            source,
            "",
            "a config is a JSON object `{...}` with named fields",
        ));
    }
    for field in ["scene", "sph"] {
        if let Some(value) = config.get(field)
            && !value.is_object()
        {
            return Err(InputError::new(
                source,
                field,
                "must be a JSON object `{...}` with named fields",
            ));
        }
    }
    Ok(())
}

/// Deserialises the tagged parts of a config (the scene, each obstacle) on their own first,
/// so that an error names the field inside them: serde buffers internally tagged enums and
/// loses the path.
fn check_tagged_fields(config: &serde_json::Value, source: &str) -> Result<(), InputError> {
    if let Some(scene) = config.get("scene") {
        SceneConfig::check_fields(scene, source)?;
    }
    if let Some(serde_json::Value::Array(obstacles)) = config.get("obstacles") {
        for (index, obstacle) in obstacles.iter().enumerate() {
            ObstacleConfig::from_json(obstacle.clone()).map_err(|(path, message)| {
                let field = if path.is_empty() {
                    format!("obstacles[{index}]")
                } else {
                    format!("obstacles[{index}].{path}")
                };
                InputError::new(source, field, message)
            })?;
        }
    }
    Ok(())
}

/// Command-line replacements for a config's values (`run --finders --particles --steps`).
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--finders`: the finder specs in place of the config's.
    pub finders: Option<Vec<String>>,
    /// `--particles`: the particle counts in place of the scene's.
    pub particles: Option<Vec<usize>>,
    /// `--steps`: the steps, the check steps then being the first and the last.
    pub steps: Option<usize>,
}

impl Config {
    /// Applies the command line's replacements to the config, checked as flags so that an error
    /// blames the flag, not the file; returns the warnings they raise.
    pub fn apply_overrides(&mut self, overrides: Overrides) -> Result<Vec<String>, InputError> {
        let mut warnings = Vec::new();
        if let Some(finders) = overrides.finders {
            validate_finder_names("--finders", "", &finders)?;
            self.finders = Some(finders);
        }
        if let Some(particles) = overrides.particles {
            if let Some(&count) = particles
                .iter()
                .find(|&&count| !(1..=MAX_PARTICLES).contains(&count))
            {
                return Err(InputError::new(
                    "--particles",
                    "",
                    format!("must be between 1 and {MAX_PARTICLES}, got {count}"),
                ));
            }
            if matches!(self.scene, SceneConfig::PointsFile(_)) {
                warnings.push("--particles is ignored: the scene is a points file".to_string());
            }
            self.set_particle_counts(particles);
        }
        if let Some(steps) = overrides.steps {
            if steps == 0 {
                return Err(InputError::new("--steps", "", "must be at least 1"));
            }
            if self.check_steps.is_some() {
                warnings.push("--steps replaces the config's check_steps by [0, last step]".into());
            }
            self.steps = steps;
            self.check_steps = None;
        }
        Ok(warnings)
    }
}

impl Config {
    /// Reads, parses and validates a config file; relative scene paths are resolved against
    /// the file's folder.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|error| InputError::new(&source, "", format!("cannot read: {error}")))?;
        let mut config = Self::parse(&text, &source)?;
        let folder = path.parent().unwrap_or(Path::new("."));
        if let SceneConfig::PointsFile(PointsFile { path: points, .. }) = &mut config.scene
            && points.is_relative()
        {
            *points = folder.join(&*points);
        }
        for obstacle in &mut config.obstacles {
            if let crate::mesh::ObstacleShape::File { path: mesh } = &mut obstacle.shape
                && mesh.is_relative()
            {
                *mesh = folder.join(&*mesh);
            }
        }
        Ok(config)
    }

    /// Every file the config names (its points file and obstacle meshes), each with what it
    /// is, so that no output is written over one.
    pub fn input_files(&self) -> Vec<(PathBuf, &'static str)> {
        let mut files = Vec::new();
        if let SceneConfig::PointsFile(points) = &self.scene {
            files.push((points.path.clone(), "the scene's points file"));
        }
        for obstacle in &self.obstacles {
            if let crate::mesh::ObstacleShape::File { path } = &obstacle.shape {
                files.push((path.clone(), "an obstacle's mesh file"));
            }
        }
        files
    }

    /// Parses and validates config text; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, InputError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
            check_objects(&value, source)?;
            check_tagged_fields(&value, source)?;
        }
        let config: Config = crate::io::parse_json(text, source)?;
        config.validate(source)?;
        Ok(config)
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        self.validate_scene(source)?;
        self.sph.validate(source)?;
        self.validate_steps(source)?;
        self.validate_sweeps(source)?;
        self.validate_finders(source)?;
        self.validate_check_steps(source)
    }

    fn validate_scene(&self, source: &str) -> Result<(), InputError> {
        match &self.scene {
            SceneConfig::DamBreak(dam) => dam.validate(source),
            SceneConfig::UniformBox(UniformBox { particles, size }) => {
                validate_particle_counts(particles, source)?;
                for (axis, &extent) in size.iter().enumerate() {
                    positive(source, &format!("scene.size[{axis}]"), extent)?;
                }
                Ok(())
            }
            SceneConfig::PointsFile(PointsFile { support_radius, .. }) => {
                positive(source, "scene.support_radius", *support_radius)
            }
        }
    }

    fn validate_steps(&self, source: &str) -> Result<(), InputError> {
        if !(1..=10_000_000).contains(&self.steps) {
            return Err(out_of_range(
                source,
                "steps",
                "between 1 and 10000000",
                self.steps,
            ));
        }
        if self.warmup_steps > 10_000_000 {
            return Err(out_of_range(
                source,
                "warmup_steps",
                "between 0 and 10000000",
                self.warmup_steps,
            ));
        }
        let name = self.name.trim();
        if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
            return Err(InputError::new(
                source,
                "name",
                format!(
                    "names the results folder: give a non-empty name without `/` or `\\`, got `{}`",
                    self.name
                ),
            ));
        }
        if !(self.time_step.is_finite() && self.time_step > 0.0 && self.time_step <= 1.0) {
            return Err(out_of_range(
                source,
                "time_step",
                "in (0, 1] seconds",
                self.time_step,
            ));
        }
        if self.snapshots > 64 {
            return Err(out_of_range(
                source,
                "snapshots",
                "at most 64",
                self.snapshots,
            ));
        }
        Ok(())
    }

    /// The top-level fields that stand for `sweeps` entries, with their values.
    fn parameter_aliases(&self) -> [(&'static str, Option<&Sweep<f64>>); 3] {
        [
            ("reorder_every", self.reorder_every.as_ref()),
            ("swap_passes", self.swap_passes.as_ref()),
            ("pca_lag_steps", self.pca_lag_steps.as_ref()),
        ]
    }

    /// The values the config gives the parameter `name` (its `sweeps` entry, or the top-level
    /// field of that name), or `None` when it gives none.
    pub fn parameter_sweep(&self, name: &str) -> Option<&[f64]> {
        if let Some(sweep) = self.sweeps.get(name) {
            return Some(sweep.values());
        }
        self.parameter_aliases()
            .into_iter()
            .find(|(alias, _)| *alias == name)
            .and_then(|(_, sweep)| sweep.map(Sweep::values))
    }

    /// Every parameter value against each finder that declares the parameter; a name no
    /// finder declares, an empty list, or a parameter given twice is refused.
    fn validate_sweeps(&self, source: &str) -> Result<(), InputError> {
        let mut given: Vec<(String, &Sweep<f64>)> = Vec::new();
        for (alias, sweep) in self.parameter_aliases() {
            if let Some(sweep) = sweep {
                if self.sweeps.contains_key(alias) {
                    return Err(InputError::new(
                        source,
                        alias,
                        format!(
                            "is given twice: at the top level and in `sweeps`; give `sweeps.{alias}` only"
                        ),
                    ));
                }
                given.push((alias.to_string(), sweep));
            }
        }
        given.extend(self.sweeps.iter().map(|(n, s)| (format!("sweeps.{n}"), s)));
        for (field, sweep) in given {
            let name = field.strip_prefix("sweeps.").unwrap_or(&field);
            let values = sweep.values_checked(source, &field)?;
            let declared: Vec<&solvers::Parameter> = solvers::all()
                .into_iter()
                .flat_map(|entry| entry.parameters.iter())
                .filter(|p| p.name == name)
                .collect();
            if declared.is_empty() {
                return Err(InputError::new(
                    source,
                    &field,
                    format!(
                        "no finder takes a parameter `{name}`; the parameters are: {}",
                        solvers::registry::parameter_names()
                    ),
                ));
            }
            for (k, &value) in values.iter().enumerate() {
                for parameter in &declared {
                    let at = match sweep {
                        Sweep::One(_) => field.clone(),
                        Sweep::Many(_) => format!("{field}[{k}]"),
                    };
                    parameter.validate(value, source, &at)?;
                }
            }
        }
        Ok(())
    }

    fn validate_finders(&self, source: &str) -> Result<(), InputError> {
        if let Some(finders) = &self.finders {
            validate_finder_names(source, "finders", finders)?;
        }
        if let Some(reference) = &self.reference {
            validate_finder_names(source, "reference", std::slice::from_ref(reference))?;
        }
        Ok(())
    }

    fn validate_check_steps(&self, source: &str) -> Result<(), InputError> {
        let Some(steps) = &self.check_steps else {
            return Ok(());
        };
        if steps.is_empty() {
            return Err(InputError::new(
                source,
                "check_steps",
                "must list at least one step",
            ));
        }
        if let Some(&late) = steps.iter().find(|&&s| s > self.total_steps()) {
            return Err(out_of_range(
                source,
                "check_steps",
                &format!(
                    "steps between 0 and `warmup_steps` + `steps` ({})",
                    self.total_steps()
                ),
                late,
            ));
        }
        Ok(())
    }

    /// Warm-up and timed steps together.
    pub fn total_steps(&self) -> usize {
        self.warmup_steps + self.steps
    }

    /// The particle counts the scene sweeps (one for a points file).
    pub fn particle_counts(&self) -> Vec<usize> {
        match &self.scene {
            SceneConfig::DamBreak(scene) => scene.particles.values().to_vec(),
            SceneConfig::UniformBox(scene) => scene.particles.values().to_vec(),
            SceneConfig::PointsFile(_) => vec![0],
        }
    }

    /// Replaces the scene's particle counts (points files keep their file).
    pub fn set_particle_counts(&mut self, counts: Vec<usize>) {
        let sweep = Sweep::Many(counts);
        match &mut self.scene {
            SceneConfig::DamBreak(scene) => scene.particles = sweep,
            SceneConfig::UniformBox(scene) => scene.particles = sweep,
            SceneConfig::PointsFile(_) => {}
        }
    }

    /// This config with the scene's particle count fixed to `particles` (points files keep
    /// their file).
    pub fn with_particles(&self, particles: usize) -> Config {
        let mut config = self.clone();
        match &mut config.scene {
            SceneConfig::DamBreak(scene) => scene.particles = Sweep::One(particles),
            SceneConfig::UniformBox(scene) => scene.particles = Sweep::One(particles),
            SceneConfig::PointsFile(_) => {}
        }
        config
    }

    /// The steps at which finders are checked, ascending, without repeats.
    pub fn check_steps(&self) -> Vec<usize> {
        let mut steps = self
            .check_steps
            .clone()
            .unwrap_or_else(|| vec![0, self.total_steps()]);
        steps.sort_unstable();
        steps.dedup();
        steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DAM: &str = r#"{"scene": {"kind": "dam_break", "particles": 1000,
        "column_width": 0.2, "column_depth": 0.1, "tank": [0.8, 0.5, 0.1]}, "steps": 10}"#;

    #[test]
    fn a_minimal_config_takes_the_defaults() {
        let config = Config::parse(DAM, "dam.json").unwrap();
        assert_eq!(config.sph, SphConfig::default());
        assert_eq!(config.check_steps(), vec![0, 10]);
    }

    #[test]
    fn errors_name_the_file_and_the_field() {
        let unknown = DAM.replace("\"steps\"", "\"stpes\"");
        let message = Config::parse(&unknown, "dam.json").unwrap_err().to_string();
        assert!(
            message.starts_with("dam.json") && message.contains("stpes"),
            "{message}"
        );

        let nested = DAM.replace("\"column_depth\"", "\"depth\"");
        let error = Config::parse(&nested, "dam.json").unwrap_err();
        assert!(error.to_string().contains("depth"), "{error}");

        let zero = DAM.replace("1000", "0");
        let error = Config::parse(&zero, "dam.json").unwrap_err();
        assert_eq!(error.field, "scene.particles");

        let finder = DAM.replace(
            "\"steps\": 10",
            "\"steps\": 10, \"finders\": [\"cpu-warp\"]",
        );
        let error = Config::parse(&finder, "dam.json").unwrap_err();
        assert_eq!(error.field, "finders");
        assert!(error.message.contains("cpu-warp"));

        let late = DAM.replace("\"steps\": 10", "\"steps\": 10, \"check_steps\": [11]");
        assert_eq!(
            Config::parse(&late, "dam.json").unwrap_err().field,
            "check_steps"
        );

        let small_tank = DAM.replace("[0.8, 0.5, 0.1]", "[0.8, 0.3, 0.1]");
        assert_eq!(
            Config::parse(&small_tank, "dam.json").unwrap_err().field,
            "scene.tank[1]"
        );
    }

    #[test]
    fn a_negative_bed_friction_is_refused_by_name() {
        let negative = DAM.replace(
            "\"steps\": 10",
            "\"steps\": 10, \"sph\": {\"bed_friction_viscosity\": -1e-6}",
        );
        let error = Config::parse(&negative, "dam.json").unwrap_err();
        assert_eq!(error.field, "sph.bed_friction_viscosity");
        assert!(error.message.contains("-0.000001"), "{error}");
    }
}
