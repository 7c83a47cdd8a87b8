//! The results file of `neighbench run` (`results/<run>/results.json`) and how it is written.
//!
//! A [`RunResults`] carries a `schema_version`, the config as given, the machine it ran on
//! (CPU model and cores, GPU adapter, backend and device type, commit, date; docs/design.md
//! contract 4) and one [`SolverRun`] per expanded case with every step's record. Files are
//! written atomically (a temporary file, then a rename), so an interrupted run never leaves a
//! half-written file; plotting only reads them.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::solvers::{Phases, ReorderSettings};
use crate::tree::Visits;

/// Version of the results layout below.
pub const RESULTS_SCHEMA_VERSION: u32 = 2;

/// The oldest results layout this neighbench still reads: schema 1 has no `parameters`,
/// `counters` nor `gravity` (read from the config instead) and the same status names.
pub const OLDEST_RESULTS_SCHEMA_VERSION: u32 = 1;

/// The machine a run was measured on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// CPU model name.
    pub cpu_model: String,
    /// Logical cores available to the run.
    pub cores: usize,
    /// GPU adapter name, if one was opened.
    pub adapter: Option<String>,
    /// Backend of the adapter (Vulkan, Metal, …).
    pub backend: Option<String>,
    /// Device type of the adapter (DiscreteGpu, Cpu, …).
    pub device_type: Option<String>,
    /// True when the adapter is a software driver (llvmpipe): no speed claims.
    pub software_adapter: bool,
    /// The adapter's driver and its version.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// The neighbench commit this binary was built from (embedded at build time), with
    /// `-dirty` when it had uncommitted changes; never the commit of the folder it runs in.
    pub commit: String,
    /// UTC date and time of the run, ISO 8601.
    pub date: String,
    /// The operating system and architecture (`linux x86_64`).
    #[serde(default)]
    pub os: String,
    /// The kernel's release, where the system tells.
    #[serde(default)]
    pub kernel: String,
    /// Worker threads of the CPU finders' pool (rayon).
    #[serde(default)]
    pub threads: usize,
    /// The CPU's vector features that the compiled code may use (`avx2`, `fma`, …).
    #[serde(default)]
    pub cpu_features: Vec<String>,
}

/// What produced a record: the program, its build, the command and the inputs. Written into
/// `results.json` and the bench and check reports beside [`Machine`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// neighbench's version (Cargo.toml).
    pub neighbench_version: String,
    /// The commit the binary was built from (as [`Machine::commit`]).
    pub build_commit: String,
    /// The compiler that built it.
    pub rustc: String,
    /// The wgpu version it was built with.
    pub wgpu: String,
    /// The command line, as given.
    pub command_line: Vec<String>,
    /// Every input file, with what it is and its SHA-256.
    pub inputs: Vec<InputFile>,
    /// How times were taken.
    pub timing: String,
}

/// One input of a record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    /// What it is: `config`, `points`, `lists`, a mesh.
    pub role: String,
    /// Its path as given.
    pub path: String,
    /// The SHA-256 of its content, in hex.
    pub sha256: String,
}

/// How `run` times its phases.
pub const RUN_TIMING: &str = "CPU phases: wall time (std::time::Instant) per phase; GPU phases: timestamp queries where the adapter has them, and wall time around each synchronised submit";

impl Provenance {
    /// This process's provenance; `inputs` are the files read, each with its role.
    pub fn current(inputs: &[(&Path, &str)], timing: &str) -> Result<Self, crate::error::Error> {
        let inputs = inputs
            .iter()
            .map(|(path, role)| {
                Ok(InputFile {
                    role: role.to_string(),
                    path: path.display().to_string(),
                    sha256: crate::io::sha256_file(path).map_err(|source| {
                        crate::error::Error::Io {
                            path: path.display().to_string(),
                            source,
                        }
                    })?,
                })
            })
            .collect::<Result<_, crate::error::Error>>()?;
        Ok(Self {
            neighbench_version: env!("CARGO_PKG_VERSION").into(),
            build_commit: BUILD_COMMIT.into(),
            rustc: env!("NEIGHBENCH_RUSTC").into(),
            wgpu: env!("NEIGHBENCH_WGPU").into(),
            command_line: std::env::args().collect(),
            inputs,
            timing: timing.into(),
        })
    }
}

/// The neighbench commit this binary was built from, `-dirty` when it had uncommitted changes
/// (`unknown` outside a git checkout).
pub const BUILD_COMMIT: &str = env!("NEIGHBENCH_BUILD_COMMIT");

impl Machine {
    /// The machine this process runs on; `adapter` when a GPU context was opened.
    pub fn current(adapter: Option<&crate::gpu::AdapterDescription>) -> Self {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|info| {
                info.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|m| m.trim().to_string())
            })
            .unwrap_or_else(|| std::env::consts::ARCH.to_string());
        Self {
            cpu_model,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            adapter: adapter.map(|a| a.name.clone()),
            backend: adapter.map(|a| a.backend.clone()),
            device_type: adapter.map(|a| a.device_type.clone()),
            software_adapter: adapter.is_some_and(|a| a.software),
            driver: adapter.map(|a| a.driver.clone()).filter(|d| !d.is_empty()),
            commit: BUILD_COMMIT.into(),
            date: utc_now(),
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
            kernel: std::fs::read_to_string("/proc/sys/kernel/osrelease")
                .map(|release| release.trim().to_string())
                .unwrap_or_default(),
            threads: rayon::current_num_threads(),
            cpu_features: cpu_features(),
        }
    }

    /// One line for figure captions: CPU, cores, and the adapter (marked when software).
    pub fn caption(&self) -> String {
        let adapter = match &self.adapter {
            Some(name) if self.software_adapter => {
                format!("; GPU: {name} (software driver, not a speed measure)")
            }
            Some(name) => format!("; GPU: {name} ({})", self.backend.as_deref().unwrap_or("?")),
            None => "; no GPU".to_string(),
        };
        format!(
            "{} ({} cores){adapter}; {} {}",
            self.cpu_model,
            self.cores,
            self.commit,
            &self.date[..10.min(self.date.len())]
        )
    }
}

/// The vector features of this CPU that matter to the finders' speed.
fn cpu_features() -> Vec<String> {
    #[allow(unused_mut)]
    let mut features: Vec<String> = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        let detected = [
            ("sse4.2", std::arch::is_x86_feature_detected!("sse4.2")),
            ("avx", std::arch::is_x86_feature_detected!("avx")),
            ("avx2", std::arch::is_x86_feature_detected!("avx2")),
            ("fma", std::arch::is_x86_feature_detected!("fma")),
            ("avx512f", std::arch::is_x86_feature_detected!("avx512f")),
        ];
        features.extend(
            detected
                .iter()
                .filter(|(_, on)| *on)
                .map(|(name, _)| name.to_string()),
        );
    }
    #[cfg(target_arch = "aarch64")]
    {
        if std::arch::is_aarch64_feature_detected!("neon") {
            features.push("neon".into());
        }
    }
    features
}

/// Now as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rest) = (seconds.div_euclid(86_400), seconds.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_index = (5 * day_of_year + 2) / 153;
    let day = day_of_year - (153 * month_index + 2) / 5 + 1;
    let month = if month_index < 10 {
        month_index + 3
    } else {
        month_index - 9
    };
    let year = year_of_era + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// Everything recorded about one step of one solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// The step, counted from 1.
    pub step: usize,
    /// Simulated time after the step (s).
    pub time: f64,
    /// A warm-up step: recorded, left out of summaries.
    pub warmup: bool,
    /// Phase times.
    pub phases_ms: Phases,
    /// Node visits, on record steps of GPU solvers.
    pub visits: Option<Visits>,
    /// Ordered neighbour pairs found, on record steps.
    pub pairs: Option<u64>,
    /// Mean `|ρ − ρ0| / ρ0`, on record steps.
    pub density_error: Option<f64>,
    /// Dam break: surge-front position (m from the wall), on record steps.
    pub front: Option<f64>,
    /// Dam break: residual column height at the wall (m), on record steps.
    pub height: Option<f64>,
    /// Mesh-tree nodes visited per particle by the collision queries, with obstacles.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub collision_visits: Option<Visits>,
    /// Steps by which a permutation applied this step was late (asynchronous PCA).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reorder_lag: Option<usize>,
}

/// How a run or one of its cases ended, serialised as its lower-case name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Every step ran.
    Completed,
    /// The case could not run here (no adapter, buffers too large); a run is never skipped.
    Skipped,
    /// A case failed while running (a blow-up, a finder failing); the others are kept.
    Failed,
    /// SIGINT or SIGTERM stopped it; what finished is kept.
    Interrupted,
}

/// The verdict of one check, serialised as its lower-case name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CheckStatus {
    /// The same sets as the reference's.
    Identical,
    /// Some ids missing or extra.
    Different,
}

/// The names of a status, as written in results files.
macro_rules! status_names {
    ($type:ty { $($variant:ident => $name:literal),* }) => {
        impl $type {
            /// The name written in results files.
            pub fn as_str(self) -> &'static str {
                match self {
                    $(Self::$variant => $name),*
                }
            }
        }

        impl std::fmt::Display for $type {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        /// A status equals the name it is written as.
        impl PartialEq<&str> for $type {
            fn eq(&self, name: &&str) -> bool {
                self.as_str() == *name
            }
        }
    };
}

status_names!(RunStatus {
    Completed => "completed",
    Skipped => "skipped",
    Failed => "failed",
    Interrupted => "interrupted"
});
status_names!(CheckStatus { Identical => "identical", Different => "different" });

/// A check of a solver's own neighbour sets against the reference at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRecord {
    /// The step (0 = the initial state).
    pub step: usize,
    /// `identical` or `different`.
    pub status: CheckStatus,
    /// Ids missing from the solver's lists, in total.
    pub missing: u64,
    /// Ids extra in the solver's lists, in total.
    pub extra: u64,
}

/// Summary of one solver run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Summary {
    /// Steps that were timed (warm-up excluded).
    pub steps_timed: usize,
    /// Median total ms per step.
    pub median_ms: Option<f64>,
    /// Median ms of each phase that was measured.
    pub median_phases_ms: BTreeMap<String, f64>,
    /// Largest max-visits over the run.
    pub max_visits: Option<u32>,
}

/// One expanded case: one solver on one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverRun {
    /// A label naming the solver and its parameters, unique in the file.
    pub label: String,
    /// The finder the solver uses.
    pub finder: String,
    /// `cpu` or `gpu`.
    pub device: String,
    /// Re-ordering, for GPU quadtree solvers.
    pub reorder: Option<ReorderSettings>,
    /// The finder's parameter values, by name: every one that has a value (absent in files
    /// written before finders declared parameters).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, f64>,
    /// Counts the finder kept over the run (`cpu-verlet`: `rebuilds`), by name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub counters: BTreeMap<String, u64>,
    /// Particles.
    pub particles: usize,
    /// Support radius `h` (m).
    pub support_radius: f32,
    /// Time step (s).
    pub time_step: f32,
    /// Dam break: column width `a` (m), for the Martin & Moyce comparison.
    pub column_width: Option<f32>,
    /// The magnitude of gravity (m/s²), for the dimensionless dam times (absent in files
    /// written before runs recorded it: read from the config).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<f32>,
    /// `completed`, `skipped`, `failed` or `interrupted` (cut short by SIGINT or SIGTERM).
    pub status: RunStatus,
    /// Why it was skipped or failed.
    pub reason: Option<String>,
    /// Every step.
    pub records: Vec<StepRecord>,
    /// Every check.
    pub checks: Vec<CheckRecord>,
    /// Medians.
    pub summary: Summary,
}

/// Positions and speeds of one solver's particles at one time, for the dam figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// The run it came from.
    pub label: String,
    /// Simulated time (s).
    pub time: f64,
    /// Tank size (m), for the axes.
    pub tank: [f32; 3],
    /// x of every particle (m).
    pub x: Vec<f32>,
    /// y of every particle (m).
    pub y: Vec<f32>,
    /// Speed of every particle (m/s).
    pub speed: Vec<f32>,
}

/// The whole results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResults {
    /// Layout version, [`RESULTS_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The config's name.
    pub name: String,
    /// The config as given (before expansion).
    pub config: serde_json::Value,
    /// Where it ran.
    pub machine: Machine,
    /// What produced it: build, command line, the inputs' hashes, how times were taken.
    #[serde(default)]
    pub provenance: Option<Provenance>,
    /// `completed`; `failed` when some case failed (a blow-up, a finder failing; the others are
    /// kept); `interrupted` when SIGINT or SIGTERM stopped the run (the finished cases are kept).
    pub status: RunStatus,
    /// Why it stopped.
    pub reason: Option<String>,
    /// One entry per expanded case.
    pub runs: Vec<SolverRun>,
    /// Dam snapshots for the figure.
    pub snapshots: Vec<Snapshot>,
    /// Obstacle outlines (x, y of their vertices) at each snapshot, for the dam figure.
    #[serde(default)]
    pub obstacle_outlines: Vec<Vec<[f32; 2]>>,
    /// What the run warned of (duplicates dropped, overrides ignored, a tiny CFL step).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// The reports of the other commands, which a reader of results files tells by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportKind {
    /// `neighbench check --report`: it names its reference.
    Check,
    /// `neighbench bench --report`: its finders have medians.
    Bench,
}

impl ReportKind {
    /// Which report the JSON `value` is, if either.
    pub fn of(value: &serde_json::Value) -> Option<Self> {
        if value.get("reference_pairs").is_some() {
            return Some(ReportKind::Check);
        }
        let timed = value["finders"]
            .as_array()
            .is_some_and(|finders| finders.iter().all(|f| f.get("median_ms").is_some()));
        (timed && value.get("machine").is_some()).then_some(ReportKind::Bench)
    }
}

impl RunResults {
    /// Reads and checks a results file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let source = path.display().to_string();
        let value: serde_json::Value = crate::io::read_json_file(path)?;
        let looks_like_results =
            value.get("schema_version").is_some() && value.get("runs").is_some();
        if !looks_like_results {
            let kind = match ReportKind::of(&value) {
                Some(ReportKind::Bench) => {
                    ", but a `neighbench bench` report (`neighbench compare` puts two side by side)"
                }
                Some(ReportKind::Check) => {
                    ", but a `neighbench check` report, which holds verdicts, not times"
                }
                None => "",
            };
            return Err(InputError::new(
                &source,
                "",
                format!(
                    "is not a results file (the results.json that `neighbench run` writes){kind}"
                ),
            ));
        }
        let results: RunResults = serde_path_to_error::deserialize(value).map_err(|error| {
            InputError::new(
                &source,
                error.path().to_string(),
                error.into_inner().to_string(),
            )
        })?;
        let readable = OLDEST_RESULTS_SCHEMA_VERSION..=RESULTS_SCHEMA_VERSION;
        if !readable.contains(&results.schema_version) {
            return Err(InputError::new(
                &source,
                "schema_version",
                format!(
                    "is {}, this neighbench reads {OLDEST_RESULTS_SCHEMA_VERSION} to {RESULTS_SCHEMA_VERSION}",
                    results.schema_version
                ),
            ));
        }
        Ok(results)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn dates_are_iso() {
        let now = super::utc_now();
        assert_eq!(now.len(), 20, "{now}");
        assert!(now.starts_with("20") && now.ends_with('Z'));
    }
}
