//! The check report and its parts: each finder's status, a candidate's verdict, the
//! printed table. `check_points` and `check_config` fill it; `--report` writes it as JSON.

use std::path::Path;

use serde::Serialize;

use crate::error::Error;
use crate::neighbours::ParticleDifference;
use crate::results::{Machine, Provenance};
use crate::solvers::{self, Device};
use crate::verify::{
    BoundaryPair, CandidateDifference, JudgedOn, ListFormat, Neighbour, Precision, ReadLists,
    Verification,
};

use super::search::SearchExtensions;

/// Version of the report layout below (2: the radius as given, and candidates judged on the
/// points as given with a band, in place of a tolerance in ULPs).
pub const SCHEMA_VERSION: u32 = 2;

/// The outcome for one finder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FinderStatus {
    /// Every list equals the reference's.
    Identical,
    /// Some list differs.
    Different,
    /// The finder could not run here; `reason` says why.
    Skipped,
    /// Candidate lists differ only at pairs within the band of the radius (passes).
    Boundary,
    /// The finder failed while running (a device limit, a lost device); `reason` says why.
    Failed,
}

/// One finder's line of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FinderReport {
    /// Registry name.
    pub name: String,
    /// Identical, different or skipped.
    pub status: FinderStatus,
    /// Total length of all lists (ordered pairs, `j != i`).
    pub pairs: u64,
    /// The longest list.
    pub max_neighbours: u32,
    /// Ids the reference has and this finder lacks, in total.
    pub missing: u64,
    /// Ids this finder has and the reference lacks, in total.
    pub extra: u64,
    /// Why it was skipped, or which step first differed.
    pub reason: Option<String>,
    /// The first differing particles.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub first_differences: Vec<ParticleDifference>,
    /// Wall time of the finder's searches, seconds (information, not a benchmark).
    pub seconds: f64,
}

/// The finders' outcomes on one simulated state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepCheck {
    /// The step (0 = initial state).
    pub step: usize,
    /// Pairs the reference found.
    pub reference_pairs: u64,
    /// One line per finder.
    pub finders: Vec<FinderReport>,
}

/// The whole report, as written by `--report`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// Layout version, [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// What was checked: the points file or the config.
    pub source: String,
    /// Number of particles.
    pub particles: usize,
    /// Support radius `h`, as given (the largest, with per-particle radii).
    pub radius: f64,
    /// A second point set, per-particle radii or a periodic box, where the check had them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchExtensions>,
    /// The reference: a finder's name, or the exact predicate on the points as given.
    pub reference: String,
    /// Pairs the reference found (on the last state checked).
    pub reference_pairs: u64,
    /// One line per finder; over all checked states in config mode.
    pub finders: Vec<FinderReport>,
    /// Per-state detail in config mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<Vec<StepCheck>>,
    /// Candidate lists from a file (`--lists`), checked against the reference.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub candidate: Option<CandidateReport>,
    /// Config mode: why the simulation stopped before the last check step (a blow-up); the
    /// states checked before it are reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
    /// Where SIGINT or SIGTERM stopped the check (the signal, and the step or the finders it
    /// left out); everything checked before it is reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interrupted: Option<String>,
    /// Where it ran.
    pub machine: Machine,
    /// What produced it: build, command line, the inputs' hashes.
    pub provenance: Provenance,
}

/// The machine of a check: with the GPU adapter when a GPU finder ran.
pub(super) fn machine_of(finders: &[FinderReport]) -> Machine {
    let gpu_ran = finders.iter().any(|f| {
        f.status != FinderStatus::Skipped
            && solvers::all()
                .into_iter()
                .any(|entry| entry.name == f.name && entry.device == Device::Gpu)
    });
    let context = gpu_ran
        .then(crate::gpu::GpuContext::shared)
        .and_then(Result::ok);
    Machine::current(context.as_ref().map(|c| &c.adapter))
}

/// How a check times its finders.
pub(super) const CHECK_TIMING: &str =
    "wall time (std::time::Instant) of each finder's call, for orientation only";

/// The `candidate` entry of a report: lists from a file against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateReport {
    /// Always `candidate`.
    pub name: String,
    /// The lists file.
    pub lists: String,
    /// How the file was read.
    pub format: ListFormat,
    /// Whether every list named its own particle, entries dropped on reading (scipy's
    /// `query_ball_point` writes lists so); absent where none did.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub listed_self: bool,
    /// Identical, boundary (differs only within the band) or different.
    pub status: FinderStatus,
    /// What the verdict was computed on, in one line.
    pub computed_on: String,
    /// The points as given or snapped.
    pub judged_on: JudgedOn,
    /// The candidate's arithmetic the band is derived for.
    pub precision: Precision,
    /// Half-width of the band around `h` (m); 0 on snapped points.
    pub band: f64,
    /// The lattice spacing the points were snapped to, on snapped points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice_spacing: Option<f64>,
    /// Ordered pairs within the band of `h`, whose verdict the precision cannot decide.
    pub pairs_near_radius: u64,
    /// Ordered pairs at exactly `h`.
    pub ties: u64,
    /// Ordered pairs in the candidate's lists.
    pub pairs: u64,
    /// Ordered pairs in the reference it was compared with.
    pub reference_pairs: u64,
    /// The longest candidate list.
    pub max_neighbours: u32,
    /// Reference pairs the candidate lacks (boundary pairs aside).
    pub missing: u64,
    /// Candidate pairs the reference lacks (boundary pairs aside).
    pub extra: u64,
    /// Differing pairs within the band of the radius.
    pub boundary: u64,
    /// The largest `|d - h|` of any differing pair (m): the smallest band that would pass.
    pub smallest_passing_band: Option<f64>,
    /// What the user should know of the verdict (ties, a lattice whose spacing divides h).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// The first differing particles, with the ids and distances of each difference.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub first_differences: Vec<CandidateDifference>,
    /// The first boundary pairs.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub first_boundary: Vec<BoundaryPair>,
}

impl CandidateReport {
    pub(super) fn of(lists_path: &Path, read: &ReadLists, verification: Verification) -> Self {
        let lists = &read.lists;
        Self {
            name: "candidate".into(),
            lists: lists_path.display().to_string(),
            format: read.format,
            listed_self: read.listed_self,
            status: if verification.identical() {
                FinderStatus::Identical
            } else if verification.passed() {
                FinderStatus::Boundary
            } else {
                FinderStatus::Different
            },
            computed_on: verification.computed_on,
            judged_on: verification.judged_on,
            precision: verification.precision,
            band: verification.band,
            lattice_spacing: verification.lattice_spacing,
            pairs_near_radius: verification.pairs_near_radius,
            ties: verification.ties,
            pairs: lists.pairs(),
            reference_pairs: verification.reference_pairs,
            max_neighbours: lists.max_neighbours(),
            missing: verification.missing,
            extra: verification.extra,
            boundary: verification.boundary,
            smallest_passing_band: verification.smallest_passing_band,
            warnings: verification.warnings,
            first_differences: verification.first_differences,
            first_boundary: verification.first_boundary,
        }
    }
}

/// Candidate lists to check (`neighbench check --lists`).
#[derive(Debug, Clone, Copy)]
pub struct ListsCheck<'a> {
    /// The lists file: pairs as CSV or CSR as JSON.
    pub path: &'a Path,
    /// The points as given (exact, with a band) or snapped.
    pub judged_on: JudgedOn,
    /// The arithmetic the candidate's search used.
    pub precision: Precision,
}

impl CheckReport {
    /// True when some finder failed while running, or the simulation stopped (exit code 3
    /// once the report is written).
    pub fn any_failed(&self) -> bool {
        self.stopped.is_some()
            || self
                .finders
                .iter()
                .any(|f| f.status == FinderStatus::Failed)
    }

    /// True when no finder and no candidate differs (skipped finders do not fail a check).
    pub fn passed(&self) -> bool {
        self.finders
            .iter()
            .all(|f| f.status != FinderStatus::Different)
            && self
                .candidate
                .as_ref()
                .is_none_or(|c| c.status != FinderStatus::Different)
    }

    /// The table's first line: what was checked against which reference.
    fn header(&self) -> String {
        format!(
            "{}: {} particles{}, radius {}, reference {} ({} pairs)\n",
            self.source,
            self.particles,
            SearchExtensions::describe(self.search.as_ref()),
            self.radius,
            self.reference,
            self.reference_pairs
        )
    }

    /// The short table printed after a check.
    pub fn table(&self) -> String {
        let width = crate::solvers::registry::NAME_WIDTH;
        let mut out = self.header();
        out.push_str(&format!(
            "{:<width$} {:<10} {:>12} {:>6} {:>9} {:>9} {:>10}\n",
            "finder", "status", "pairs", "max", "missing", "extra", "seconds"
        ));
        for f in &self.finders {
            let status = f.status.label();
            out.push_str(&format!(
                "{:<width$} {:<10} {:>12} {:>6} {:>9} {:>9} {:>10.4}\n",
                f.name, status, f.pairs, f.max_neighbours, f.missing, f.extra, f.seconds
            ));
            if let Some(reason) = &f.reason {
                out.push_str(&format!("    {reason}\n"));
            }
            for d in f.first_differences.iter().take(3) {
                out.push_str(&format!(
                    "    particle {}: missing {:?}, extra {:?}\n",
                    d.id, d.missing, d.extra
                ));
            }
        }
        if let Some(reason) = &self.stopped {
            out.push_str(&format!("stopped: {reason}\n"));
        }
        if let Some(reason) = &self.interrupted {
            out.push_str(&format!("interrupted by {reason}\n"));
        }
        if let Some(c) = &self.candidate {
            out.push_str(&format!(
                "{:<width$} {:<10} {:>12} {:>6} {:>9} {:>9}\n    {}: {}\n",
                c.name,
                c.status.label(),
                c.pairs,
                c.max_neighbours,
                c.missing,
                c.extra,
                c.lists,
                c.format.describe(),
            ));
            if c.listed_self {
                out.push_str(
                    "    every particle lists itself: read as lists that include it, those entries dropped\n",
                );
            }
            for d in c.first_differences.iter().take(3) {
                let show = |list: &[Neighbour]| {
                    list.iter()
                        .map(|n| format!("{} at {}", n.id, n.distance))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                out.push_str(&format!(
                    "    particle {}: missing [{}], extra [{}]\n",
                    d.id,
                    show(&d.missing),
                    show(&d.extra)
                ));
            }
            out.push_str(&format!("    judged on {}\n", c.computed_on));
            if c.judged_on == JudgedOn::Given {
                out.push_str(&format!(
                    "    {} ordered pairs lie within the band; {} differing pairs are among them (boundary, not errors)\n",
                    c.pairs_near_radius, c.boundary
                ));
            }
            if let Some(band) = c.smallest_passing_band {
                out.push_str(&format!(
                    "    every difference lies within {band:.3e} m of h: the smallest band that would pass\n"
                ));
            }
            for warning in &c.warnings {
                out.push_str(&format!("    warning: {warning}\n"));
            }
        }
        out
    }

    /// Writes the report as JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        crate::io::write_json_atomically(path, self)
    }
}

impl FinderStatus {
    /// How the table prints it.
    pub(super) fn label(self) -> &'static str {
        match self {
            FinderStatus::Identical => "identical",
            FinderStatus::Different => "DIFFERENT",
            FinderStatus::Skipped => "skipped",
            FinderStatus::Boundary => "boundary",
            FinderStatus::Failed => "FAILED",
        }
    }
}
