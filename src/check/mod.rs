//! `neighbench check`: every selected finder against the reference, on given points or on the
//! states of a simulated scene, with a JSON report and a printed table.
//!
//! The reference finder (default [`solvers::default_reference`]) produces the lists that
//! the others must match exactly; in config mode it also drives the CPU SPH simulation, and
//! the finders are compared on the states at the config's check steps. A finder that cannot
//! run here (no GPU adapter) is `skipped` when it came from the default list, and an error
//! when it was named explicitly or `NEIGHBENCH_REQUIRE_GPU=1` is set.

mod search;

pub use search::{LoadedSearch, PointsFiles, SearchExtensions, parse_box};

use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::error::{Error, InputError};
use crate::lattice::Lattice;
use crate::neighbours::{
    self, NeighbourFinder, NeighbourLists, ParticleDifference, SearchInput, SearchProblem,
    refuse_too_many_pairs,
};
use crate::results::{Machine, Provenance};
use crate::scene::Scene;
use crate::solvers::{self, Device};
use crate::verify::{
    BoundaryPair, CandidateDifference, JudgedOn, ListFormat, Neighbour, Precision, Reference,
    Verification, VerifyOptions, read_lists,
};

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
fn machine_of(finders: &[FinderReport]) -> Machine {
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
const CHECK_TIMING: &str =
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
    fn of(
        lists_path: &Path,
        format: ListFormat,
        lists: &NeighbourLists,
        verification: Verification,
    ) -> Self {
        Self {
            name: "candidate".into(),
            lists: lists_path.display().to_string(),
            format,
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
                c.format.describe()
            ));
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
    fn label(self) -> &'static str {
        match self {
            FinderStatus::Identical => "identical",
            FinderStatus::Different => "DIFFERENT",
            FinderStatus::Skipped => "skipped",
            FinderStatus::Boundary => "boundary",
            FinderStatus::Failed => "FAILED",
        }
    }
}

/// A finder ready to compare, the reason it cannot run, or the failure that stopped it.
enum Candidate {
    Ready(Box<dyn NeighbourFinder>),
    Skipped(String),
    Failed(String),
}

/// The reference and the finders compared with it.
pub struct Checker {
    reference_name: String,
    reference_entry: &'static str,
    reference: Box<dyn NeighbourFinder>,
    candidates: Vec<(String, Candidate)>,
}

/// Where a value came from, for errors: a file and the field in it, or a flag.
#[derive(Debug, Clone, Copy)]
pub struct Origin<'a> {
    /// The file or the flag.
    pub source: &'a str,
    /// The field in the file (empty for a flag).
    pub field: &'a str,
}

impl<'a> Origin<'a> {
    /// A field of a file.
    pub fn in_file(source: &'a str, field: &'a str) -> Self {
        Self { source, field }
    }

    /// A command-line flag.
    pub fn flag(flag: &'a str) -> Self {
        Self {
            source: flag,
            field: "",
        }
    }
}

impl Checker {
    /// Makes the reference and the finders for `particles` points; `names` is `None` for the
    /// default list ([`solvers::select::entries`]). Errors name where the reference and the
    /// names came from; a finder that cannot run follows [`solvers::select::skip_or_refuse`].
    pub fn new(
        reference: (&str, Origin),
        names: (Option<&[String]>, Origin),
        particles: usize,
        extensions: &[&str],
    ) -> Result<Self, Error> {
        let ((reference, reference_origin), (names, names_origin)) = (reference, names);
        let reference_choice = solvers::FinderChoice::parse(
            reference,
            reference_origin.source,
            reference_origin.field,
        )?;
        let reference_finder =
            match solvers::select::lacks_extensions(reference_choice.entry, extensions) {
                Some(reason) => Err(reason),
                None => reference_choice.create(),
            }
            .map_err(|reason| {
                Error::Unavailable(format!("reference finder {reference} cannot run: {reason}"))
            })?;
        let explicit = names.is_some();
        // An empty list is no finder at all (only candidate lists are checked).
        let selected =
            solvers::select::entries(names, names_origin.source, names_origin.field, particles)?;
        let gpu = solvers::select::open_gpu_for(selected.iter().map(|c| c.entry));
        let mut candidates = Vec::new();
        for choice in selected {
            // Limits are checked before any work, as for a finder that cannot run at all.
            let made = match solvers::select::unavailable(choice.entry, particles, extensions, &gpu)
            {
                Some(reason) => Err(reason),
                None => choice.create().map_err(solvers::select::Unavailable::from),
            };
            let candidate = match made {
                Ok(finder) => Candidate::Ready(finder),
                Err(reason) => Candidate::Skipped(solvers::select::skip_or_refuse(
                    choice.entry,
                    explicit,
                    reason,
                )?),
            };
            candidates.push((choice.label(), candidate));
        }
        Ok(Self {
            reference_name: reference_choice.label(),
            reference_entry: reference_choice.entry.name,
            reference: reference_finder,
            candidates,
        })
    }

    /// The finders compared with the reference, in order.
    pub fn finder_names(&self) -> Vec<&str> {
        self.candidates
            .iter()
            .map(|(name, _)| name.as_str())
            .collect()
    }

    /// The reference finder's name (with its values, where a spec gave any).
    pub fn reference_name(&self) -> &str {
        &self.reference_name
    }

    /// The reference's lists for `input`.
    pub fn reference_lists(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        self.reference.find(input)
    }

    /// Runs the reference on `input`, then every finder, compared with it; returns the
    /// finders' reports and the reference's pairs.
    pub fn compare_all_with_reference(
        &mut self,
        input: &SearchInput,
    ) -> Result<(Vec<FinderReport>, u64), Error> {
        let start = Instant::now();
        let reference = self.reference_lists(input)?;
        let seconds = start.elapsed().as_secs_f64();
        let finders = self.compare_all(input, &reference, seconds)?;
        Ok((finders, reference.pairs()))
    }

    /// Runs every finder on `input` and compares it with `reference` (the reference's lists
    /// for the same input).
    pub fn compare_all(
        &mut self,
        input: &SearchInput,
        reference: &NeighbourLists,
        reference_seconds: f64,
    ) -> Result<Vec<FinderReport>, Error> {
        let mut reports = Vec::new();
        for (name, candidate) in &mut self.candidates {
            let not_run = |status, reason: &str| FinderReport {
                name: name.to_string(),
                status,
                pairs: 0,
                max_neighbours: 0,
                missing: 0,
                extra: 0,
                reason: Some(reason.to_string()),
                first_differences: Vec::new(),
                seconds: 0.0,
            };
            let report = match candidate {
                Candidate::Skipped(reason) => not_run(FinderStatus::Skipped, reason),
                Candidate::Failed(reason) => not_run(FinderStatus::Failed, reason),
                // SIGINT or SIGTERM: the finders not yet run are reported as not run.
                Candidate::Ready(_) if crate::interrupt::requested().is_some() => not_run(
                    FinderStatus::Skipped,
                    "not run: the check was interrupted before it",
                ),
                Candidate::Ready(finder) => {
                    // The reference's own entry reuses its lists: the same deterministic search.
                    let (lists, seconds) = if *name == self.reference_name {
                        (None, reference_seconds)
                    } else {
                        let start = Instant::now();
                        let terminal = std::io::stderr().is_terminal();
                        if terminal {
                            eprint!("{name}: searching {} points… ", input.positions.len());
                        }
                        let found = finder.find(input);
                        if terminal {
                            eprintln!("{:.2} s", start.elapsed().as_secs_f64());
                        }
                        match found {
                            Ok(lists) => (Some(lists), start.elapsed().as_secs_f64()),
                            // A failing finder loses nothing of the others: it is recorded,
                            // and left out of later states.
                            Err(error) => {
                                let reason = error.to_string();
                                eprintln!("{name}: {reason}");
                                reports.push(not_run(FinderStatus::Failed, &reason));
                                *candidate = Candidate::Failed(reason);
                                continue;
                            }
                        }
                    };
                    let lists = lists.as_ref().unwrap_or(reference);
                    let comparison = neighbours::compare(reference, lists);
                    FinderReport {
                        name: name.to_string(),
                        status: if comparison.identical() {
                            FinderStatus::Identical
                        } else {
                            FinderStatus::Different
                        },
                        pairs: lists.pairs(),
                        max_neighbours: lists.max_neighbours(),
                        missing: comparison.missing,
                        extra: comparison.extra,
                        reason: comparison.particle_count_mismatch.map(|(a, b)| {
                            format!("returned lists for {b} particles, expected {a}")
                        }),
                        first_differences: comparison.first_differences,
                        seconds,
                    }
                }
            };
            reports.push(report);
        }
        Ok(reports)
    }
}

/// The points of a file, as read and on the lattice.
pub struct PointCloud {
    /// As read, in world coordinates.
    pub points: Vec<[f64; 3]>,
    /// The lattice of the radius, anchored below the points.
    pub lattice: Lattice,
    /// Snapped onto the lattice, relative to its origin.
    pub positions: Vec<[f32; 3]>,
}

/// The points of a file as read, and snapped onto the lattice of `radius` (an extent too wide
/// for it is blamed on `--radius`).
pub fn load_cloud(path: &Path, radius: f32) -> Result<PointCloud, InputError> {
    let points = crate::points::read_points(path)?;
    let source = path.display().to_string();
    let (lattice, positions) = Lattice::anchor_points(radius, &points, &source).map_err(|e| {
        if e.source == "radius" {
            InputError::new("--radius", "", e.message)
        } else {
            e
        }
    })?;
    Ok(PointCloud {
        points,
        lattice,
        positions,
    })
}

/// `neighbench check --points FILE --radius H [--lists LISTS]`: every finder (none by default
/// when candidate lists are given) on the points snapped onto the lattice, and the candidate
/// lists against the exact reference on the points as given (or snapped, by name). The
/// report's reference count is the candidate's reference where lists are given. `files` may
/// add a second point set, per-particle radii and a periodic box, which the finders that do
/// not search them are refused by name.
pub fn check_points(
    files: &PointsFiles,
    finders: Option<&[String]>,
    reference: Option<&str>,
    lists: Option<ListsCheck>,
) -> Result<CheckReport, Error> {
    let source = files.points.display().to_string();
    let search = LoadedSearch::load(files)?;
    // The finders search the lattice of the radius in f32 (docs/design.md contract 1).
    let snapped = search.snapped(&source)?;
    let input = snapped.input();
    let particles = search.points.len();
    let reference = reference.unwrap_or(solvers::default_reference(particles));
    let finders = match (finders, lists) {
        (None, Some(_)) => Some(&[][..]),
        _ => finders,
    };
    let mut checker = Checker::new(
        (reference, Origin::flag("--reference")),
        (finders, Origin::flag("--finders")),
        particles,
        &input.extensions(),
    )?;
    let shape = search.list_shape();
    let candidate = lists
        .map(|lists| read_lists(lists.path, shape).map(|(c, f)| (lists, c, f)))
        .transpose()?;
    refuse_too_many_pairs(&input, "--radius")?;
    let mut reference_name = checker.reference_name().to_string();
    let mut reference_pairs = 0;
    let finders = if checker.candidates.is_empty() && candidate.is_some() {
        Vec::new()
    } else {
        let (finders, pairs) = checker.compare_all_with_reference(&input)?;
        reference_pairs = pairs;
        finders
    };
    let interrupted = interrupted_before(if candidate.is_some() {
        "the candidate lists were judged"
    } else {
        "every finder had run"
    });
    let candidate = candidate
        .filter(|_| interrupted.is_none())
        .map(|(lists, candidate, format)| -> Result<_, Error> {
            let (report, pairs) = judge_candidate(
                &search.problem(),
                &lists,
                (&candidate, format),
                checker.reference_entry,
            )?;
            if finders.is_empty() {
                reference_name = lists.judged_on.reference_name(checker.reference_name());
                reference_pairs = pairs;
            }
            Ok(report)
        })
        .transpose()?;
    let mut inputs = files.inputs();
    inputs.extend(lists.map(|lists| (lists.path, "lists")));
    let machine = machine_of(&finders);
    Ok(CheckReport {
        schema_version: SCHEMA_VERSION,
        source,
        particles: search.searching,
        radius: search.radius,
        search: search.extensions(),
        reference: reference_name,
        reference_pairs,
        finders,
        steps: None,
        candidate,
        stopped: None,
        interrupted,
        machine,
        provenance: Provenance::current(&inputs, CHECK_TIMING)?,
    })
}

impl JudgedOn {
    /// The reference a check of candidate lists alone names: the exact predicate on the
    /// points as given, or `finder` on the snapped points.
    fn reference_name(self, finder: &str) -> String {
        match self {
            JudgedOn::Given => "exact d² <= h² on the points as given".into(),
            JudgedOn::Snapped => format!("{finder} on the snapped points"),
        }
    }
}

/// Where a signal stopped a points check: before `what`; `None` when none came.
fn interrupted_before(what: &str) -> Option<String> {
    crate::interrupt::requested()
        .map(|signal| format!("{} before {what}", crate::interrupt::signal_name(signal)))
}

/// Judges `candidate` lists (read as `format`) of `problem` against the exact
/// reference the `lists` options name, its candidate pairs from `reference_entry`; returns the
/// report and the reference's pairs.
fn judge_candidate(
    problem: &SearchProblem,
    lists: &ListsCheck,
    (candidate, format): (&NeighbourLists, ListFormat),
    reference_entry: &'static str,
) -> Result<(CandidateReport, u64), Error> {
    let options = VerifyOptions {
        judged_on: lists.judged_on,
        precision: lists.precision,
        reference: Some(reference_entry),
    };
    let exact = Reference::compute_problem(problem, options).map_err(|error| match error {
        Error::Input(e) if e.source == "points as" => {
            Error::Input(InputError::new("--points-as", "", e.message))
        }
        other => other,
    })?;
    let verification = exact.classify_problem(problem, candidate);
    let pairs = verification.reference_pairs;
    Ok((
        CandidateReport::of(lists.path, format, candidate, verification),
        pairs,
    ))
}

/// `neighbench check CONFIG.json`: simulates the config's scene with the reference solver and
/// compares every finder on the states at the check steps. Progress goes to `progress`.
pub fn check_config(
    config: &Config,
    source: &str,
    mut progress: impl FnMut(&str),
) -> Result<CheckReport, Error> {
    let scene = Scene::from_config(config, source)?;
    let Scene {
        mut state,
        parameters,
        obstacles,
    } = scene;
    let reference = config
        .reference
        .as_deref()
        .unwrap_or(solvers::default_reference(state.len()));
    let mut checker = Checker::new(
        (reference, Origin::in_file(source, "reference")),
        (
            config.finders.as_deref(),
            Origin::in_file(source, "finders"),
        ),
        state.len(),
        &[],
    )?;
    refuse_too_many_pairs(
        &SearchInput::new(&state.positions, state.lattice, parameters.support_radius),
        source,
    )?;
    let StateChecks {
        steps,
        stopped,
        interrupted,
    } = check_states(
        config,
        (&mut state, &parameters, &obstacles),
        &mut checker,
        &mut progress,
    )?;
    let Some(last) = steps.last() else {
        if let Some(signal) = crate::interrupt::requested() {
            return Err(Error::Interrupted(signal));
        }
        return Err(Error::Simulation(crate::error::SimulationError {
            step: 1,
            reason: stopped.unwrap_or_default(),
        }));
    };
    let finders = totals_over_steps(&steps);
    let named = config.input_files();
    let mut inputs: Vec<(&Path, &str)> = Vec::new();
    if Path::new(source).is_file() {
        inputs.push((Path::new(source), "config"));
    }
    inputs.extend(named.iter().map(|(path, role)| (path.as_path(), *role)));
    let machine = machine_of(&finders);
    Ok(CheckReport {
        schema_version: SCHEMA_VERSION,
        source: source.into(),
        particles: state.len(),
        radius: parameters.support_radius as f64,
        search: None,
        reference: checker.reference_name().into(),
        reference_pairs: last.reference_pairs,
        finders,
        steps: Some(steps),
        candidate: None,
        stopped,
        interrupted,
        machine,
        provenance: Provenance::current(&inputs, CHECK_TIMING)?,
    })
}

/// What simulating a config's scene and checking its states found.
struct StateChecks {
    /// Every checked state, in step order.
    steps: Vec<StepCheck>,
    /// Why the simulation stopped before the last check step (a blow-up).
    stopped: Option<String>,
    /// Where SIGINT or SIGTERM stopped it.
    interrupted: Option<String>,
}

/// Steps the scene `(state, parameters, obstacles)` with the reference's lists and compares
/// every finder at the config's check steps; a blow-up or a signal ends it early, with every
/// state checked before kept.
fn check_states(
    config: &Config,
    (state, parameters, obstacles): (
        &mut crate::sph::ParticleState,
        &crate::sph::SphParameters,
        &[crate::mesh::Obstacle],
    ),
    checker: &mut Checker,
    progress: &mut impl FnMut(&str),
) -> Result<StateChecks, Error> {
    let check_steps = config.check_steps();
    let mut steps = Vec::new();
    let mut stopped = None;
    let mut interrupted = None;
    let mut wetting = crate::sph::BedWetting::new(parameters);
    for step in 0..=config.total_steps() {
        // SIGINT or SIGTERM: the states checked so far are reported.
        if let Some(signal) = crate::interrupt::requested() {
            interrupted = Some(format!(
                "{} at step {step} of {}",
                crate::interrupt::signal_name(signal),
                config.total_steps()
            ));
            break;
        }
        let input = SearchInput::new(&state.positions, state.lattice, parameters.support_radius);
        let start = Instant::now();
        let lists = checker.reference_lists(&input)?;
        let reference_seconds = start.elapsed().as_secs_f64();
        if check_steps.binary_search(&step).is_ok() {
            let finders = checker.compare_all(&input, &lists, reference_seconds)?;
            let differing = finders
                .iter()
                .filter(|f| f.status == FinderStatus::Different)
                .count();
            progress(&format!(
                "step {step}: {} pairs, {} finders compared, {differing} differ",
                lists.pairs(),
                finders.len()
            ));
            steps.push(StepCheck {
                step,
                reference_pairs: lists.pairs(),
                finders,
            });
        }
        if step < config.total_steps()
            && let Err(error) =
                solvers::cpu::advance(state, &lists, parameters, &mut wetting, obstacles, step + 1)
        {
            // The states checked so far are kept: the report says where it stopped.
            stopped = Some(error.to_string());
            break;
        }
    }
    Ok(StateChecks {
        steps,
        stopped,
        interrupted,
    })
}

/// Each finder's report over every checked step of a config: the totals of its missing and
/// extra ids and of its seconds, failed at the first step it failed, else different from the
/// first step it differed (with that step's first differences), else as at the last step.
fn totals_over_steps(steps: &[StepCheck]) -> Vec<FinderReport> {
    let last = steps.last().map_or(&[][..], |s| &s.finders[..]);
    last.iter()
        .map(|final_report| {
            let mut total = final_report.clone();
            total.missing = 0;
            total.extra = 0;
            total.seconds = 0.0;
            total.first_differences.clear();
            let mut first_difference_seen = false;
            for step in steps {
                let at_step = step
                    .finders
                    .iter()
                    .find(|f| f.name == final_report.name)
                    .unwrap();
                total.missing += at_step.missing;
                total.extra += at_step.extra;
                total.seconds += at_step.seconds;
                if at_step.status == FinderStatus::Failed && total.status != FinderStatus::Failed {
                    total.status = FinderStatus::Failed;
                    total.reason = Some(format!(
                        "failed at step {}: {}",
                        step.step,
                        at_step.reason.as_deref().unwrap_or("")
                    ));
                }
                if at_step.status == FinderStatus::Different
                    && !first_difference_seen
                    && total.status != FinderStatus::Failed
                {
                    first_difference_seen = true;
                    total.status = FinderStatus::Different;
                    total.reason = Some(format!("first differs at step {}", step.step));
                    total.first_differences = at_step.first_differences.clone();
                }
            }
            total
        })
        .collect()
}
