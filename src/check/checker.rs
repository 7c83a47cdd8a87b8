//! The reference finder and the finders compared with it, each ready, skipped with its
//! reason or failed, and the comparison of all of them on one search input.

use std::io::IsTerminal;
use std::time::Instant;

use crate::error::Error;
use crate::neighbours::{self, NeighbourFinder, NeighbourLists, SearchInput};
use crate::solvers;

use super::report::{FinderReport, FinderStatus};

/// A finder ready to compare, the reason it cannot run, or the failure that stopped it.
pub(super) enum Candidate {
    Ready(Box<dyn NeighbourFinder>),
    Skipped(String),
    Failed(String),
}

/// The reference and the finders compared with it.
pub struct Checker {
    reference_name: String,
    pub(super) reference_entry: &'static str,
    reference: Box<dyn NeighbourFinder>,
    pub(super) candidates: Vec<(String, Candidate)>,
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
