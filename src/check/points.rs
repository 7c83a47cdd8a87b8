//! `check --points`: every finder on the points snapped onto the lattice, and candidate
//! lists from a file against the exact oracle on the points as given.

use crate::error::{Error, InputError};
use crate::neighbours::{SearchProblem, refuse_too_many_pairs};
use crate::results::Provenance;
use crate::solvers;
use crate::verify::{JudgedOn, ReadLists, Reference, VerifyOptions, read_lists_of_atoms};

use super::checker::{Checker, Origin};
use super::report::{
    CHECK_TIMING, CandidateReport, CheckReport, FinderStatus, ListsCheck, SCHEMA_VERSION,
    machine_of,
};
use super::search::{LoadedSearch, PointsFiles};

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
    let particles = search.points.len();
    let reference = reference.unwrap_or(solvers::default_reference(particles));
    let finders = match (finders, lists) {
        (None, Some(_)) => Some(&[][..]),
        _ => finders,
    };
    // The finders search the lattice of the radius in f32 (docs/design.md contract 1). Lists
    // judged on the points as given, with no finder beside them, need no lattice: a cloud
    // too many radii across for it is judged all the same.
    let lattice_free = finders.is_some_and(|names| names.is_empty())
        && lists.is_some_and(|lists| lists.judged_on == JudgedOn::Given);
    let snapped = match search.snapped(&source) {
        Ok(snapped) => Some(snapped),
        Err(_) if lattice_free => None,
        Err(error) => return Err(error.into()),
    };
    let mut checker = Checker::new(
        (reference, Origin::flag("--reference")),
        (finders, Origin::flag("--finders")),
        particles,
        &search.problem().extensions(),
    )?;
    let shape = search.list_shape();
    let candidate = lists
        .map(|lists| {
            read_lists_of_atoms(lists.path, shape, search.atom_ids.as_deref())
                .map(|read| (lists, read))
        })
        .transpose()?;
    if let Some(snapped) = &snapped {
        refuse_too_many_pairs(&snapped.input(), "--radius")?;
    }
    let mut reference_name = checker.reference_name().to_string();
    let mut reference_pairs = 0;
    let finders = if checker.candidates.is_empty() && candidate.is_some() {
        Vec::new()
    } else {
        let snapped = snapped
            .as_ref()
            .expect("finders run on the lattice, snapped above");
        let (finders, pairs) = checker.compare_all_with_reference(&snapped.input())?;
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
        .map(|(lists, candidate)| -> Result<_, Error> {
            let (mut report, pairs) = judge_candidate(
                &search.problem(),
                &lists,
                &candidate,
                checker.reference_entry,
            )?;
            // Lists that differ on points their file calls periodic, searched with no box: the
            // pairs across the box's faces are likely the difference.
            if let (FinderStatus::Different, None, Some([x, y, z])) =
                (report.status, search.periodic_box, search.file_box)
            {
                report.warnings.push(format!(
                    "{source} says its box is periodic, {x} x {y} x {z} (a LAMMPS dump's pp pp pp), and no --box was given: pairs found across its faces differ here; check with --box {x},{y},{z}"
                ));
            }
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
    candidate: &ReadLists,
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
    let verification = exact.classify_problem(problem, &candidate.lists);
    let pairs = verification.reference_pairs;
    Ok((
        CandidateReport::of(lists.path, candidate, verification),
        pairs,
    ))
}
