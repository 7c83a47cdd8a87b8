//! The reference a verdict is computed against: the exact predicate on the points as given
//! (candidate pairs from a widened lattice search, or on a cloud too wide for the lattice from
//! a grid over the f64 coordinates (`wide`), each decided by expansion arithmetic, with
//! the band of the candidate's precision) or the lists of the snapped points; and how a
//! candidate's differences from it sort into errors and boundary pairs.

use std::cmp::Ordering;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering as AtomicOrdering};

use crate::error::{Error, InputError};
use crate::lattice::Lattice;
use crate::neighbours::{
    MAX_REPORTED_DIFFERENCES, NeighbourLists, SearchInput, SearchProblem, sorted_difference,
};

use super::{
    BoundaryPair, CandidateDifference, JudgedOn, Neighbour, Precision, Verification, VerifyOptions,
    compare_squared_separation,
};

/// The true neighbour sets and what a verdict against them rests on.
pub struct Reference {
    /// The reference lists.
    pub lists: NeighbourLists,
    radius: f64,
    /// What the search adds to one point set in an open box, as `computed_on` says it.
    extensions: String,
    per_particle_radii: bool,
    options: VerifyOptions,
    band: f64,
    lattice_spacing: Option<f64>,
    pairs_near_radius: u64,
    ties: u64,
}

impl Reference {
    /// The reference for `points` and `radius` under `options`.
    pub fn compute(
        points: &[[f64; 3]],
        radius: f64,
        options: VerifyOptions,
    ) -> Result<Self, Error> {
        Self::compute_problem(&SearchProblem::single(points, radius), options)
    }

    /// The reference for `problem` (validated) under `options`. Snapped points judge one
    /// point set with one radius in an open box only.
    pub fn compute_problem(problem: &SearchProblem, options: VerifyOptions) -> Result<Self, Error> {
        let (points, radius) = (problem.points, problem.radius);
        if !(radius.is_finite() && radius > 0.0) {
            return Err(InputError::new(
                "radius",
                "",
                format!("must be a positive finite number, got {radius}"),
            )
            .into());
        }
        match options.judged_on {
            JudgedOn::Snapped if !problem.is_plain() => Err(InputError::new(
                "points as",
                "",
                "snapped points judge one point set with one radius in an open box; a second set, per-particle radii and periodic boxes are judged on the points as given",
            )
            .into()),
            JudgedOn::Snapped => {
                let radius_f32 = radius as f32;
                let (lists, lattice) = snapped_lists(points, radius_f32, options.reference)?;
                Ok(Self {
                    lists,
                    radius,
                    extensions: String::new(),
                    per_particle_radii: false,
                    options,
                    band: 0.0,
                    lattice_spacing: Some(lattice.spacing as f64),
                    pairs_near_radius: 0,
                    ties: 0,
                })
            }
            JudgedOn::Given => exact_reference(problem, options),
        }
    }

    /// The band around `h` for these options.
    pub fn band(&self) -> f64 {
        self.band
    }

    /// One line saying what the verdict is computed on.
    pub fn computed_on(&self) -> String {
        match (self.options.judged_on, self.lattice_spacing) {
            (JudgedOn::Snapped, Some(q)) => format!(
                "points snapped onto neighbench's lattice (q = {q:e} m), d² <= h² with h = {} in f32, exact; no band",
                self.radius as f32
            ),
            _ => format!(
                "points as given{}, d² <= h² with {} exactly; differences within {:.3e} m of h (the rounding of a search in {}) are boundary",
                self.extensions,
                if self.per_particle_radii {
                    format!("h = max(h_i, h_j) (radii up to {})", self.radius)
                } else {
                    format!("h = {}", self.radius)
                },
                self.band,
                self.options.precision.name()
            ),
        }
    }

    /// Sorts the differences between `candidate` (checked lists for `points`) and the
    /// reference into errors and boundary pairs.
    pub fn classify(&self, points: &[[f64; 3]], candidate: &NeighbourLists) -> Verification {
        self.classify_problem(&SearchProblem::single(points, self.radius), candidate)
    }

    /// [`classify`](Self::classify) for the problem the reference was computed for.
    pub fn classify_problem(
        &self,
        problem: &SearchProblem,
        candidate: &NeighbourLists,
    ) -> Verification {
        let given = self.options.judged_on == JudgedOn::Given;
        let mut verification = self.undifferenced(problem, candidate);
        for i in 0..problem.searching {
            let (expected, found) = (self.lists.neighbours(i), candidate.neighbours(i));
            if expected == found {
                continue;
            }
            let mut difference = CandidateDifference {
                id: i as u32,
                missing: Vec::new(),
                extra: Vec::new(),
            };
            let (missing, extra) = sorted_difference(expected, found);
            for (ids, listed_by_candidate) in [(missing, false), (extra, true)] {
                for j in ids {
                    let neighbour = Neighbour {
                        id: j,
                        distance: problem.distance(i, j as usize),
                    };
                    let offset = (neighbour.distance - problem.pair_radius(i, j as usize)).abs();
                    verification.smallest_passing_band = Some(
                        verification
                            .smallest_passing_band
                            .map_or(offset, |band| band.max(offset)),
                    );
                    if given && offset <= self.band {
                        verification.boundary += 1;
                        if verification.first_boundary.len() < MAX_REPORTED_DIFFERENCES {
                            verification.first_boundary.push(BoundaryPair {
                                id: i as u32,
                                neighbour: j,
                                distance: neighbour.distance,
                                listed_by_candidate,
                            });
                        }
                    } else if listed_by_candidate {
                        difference.extra.push(neighbour);
                    } else {
                        difference.missing.push(neighbour);
                    }
                }
            }
            if difference.missing.is_empty() && difference.extra.is_empty() {
                continue;
            }
            verification.missing += difference.missing.len() as u64;
            verification.extra += difference.extra.len() as u64;
            verification.differing_particles += 1;
            if verification.first_differences.len() < MAX_REPORTED_DIFFERENCES {
                verification.first_differences.push(difference);
            }
        }
        if given
            && verification.missing + verification.extra > 0
            && let Some(written) = WrittenPrecision::of(problem.points)
        {
            verification.warnings.push(written.warning(&verification));
        }
        let searching = problem.searching;
        let second_set =
            |lists: &NeighbourLists| lists.ids.iter().any(|&j| j as usize >= searching);
        if verification.missing + verification.extra > 0
            && problem.points.len() > searching
            && second_set(&self.lists)
            && !second_set(candidate)
        {
            verification.warnings.push(format!(
                "no candidate list names a point of the second set (ids {searching} to {}), as the reference's do: the lists leave that set out, or number it from 0 where its ids follow those of the first set (add {searching} to each)",
                problem.points.len() - 1
            ));
        }
        verification
    }

    /// The verification of `candidate` before any difference is counted.
    fn undifferenced(&self, problem: &SearchProblem, candidate: &NeighbourLists) -> Verification {
        Verification {
            particles: problem.searching,
            against_points: problem.points.len() - problem.searching,
            radius: self.radius,
            per_particle_radii: problem.radii.is_some(),
            periodic_box: problem.periodic_box,
            judged_on: self.options.judged_on,
            precision: self.options.precision,
            computed_on: self.computed_on(),
            band: self.band,
            lattice_spacing: self.lattice_spacing,
            pairs_near_radius: self.pairs_near_radius,
            ties: self.ties,
            reference_pairs: self.lists.pairs(),
            candidate_pairs: candidate.pairs(),
            missing: 0,
            extra: 0,
            boundary: 0,
            smallest_passing_band: None,
            differing_particles: 0,
            first_differences: Vec::new(),
            first_boundary: Vec::new(),
            warnings: self.warnings(),
        }
    }

    /// What a user should know of this reference.
    fn warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        if self.ties > 0 {
            warnings.push(format!(
                "{} ordered pairs lie at exactly h: a search that uses < instead of <= leaves them out (boundary pairs, not errors)",
                self.ties
            ));
        }
        let reference_pairs = self.lists.pairs().max(1);
        if self.pairs_near_radius * 100 >= reference_pairs {
            warnings.push(format!(
                "{} ordered pairs ({:.1} % of the reference's) lie within the band of h: the points are likely a lattice whose spacing divides h, so rounding decides many pairs; a radius between two lattice distances makes the verdict sharp",
                self.pairs_near_radius,
                100.0 * self.pairs_near_radius as f64 / reference_pairs as f64
            ));
        }
        warnings
    }
}

/// How finely text wrote the given points, where it rounded them well short of f64: the
/// fewest significant digits, or else decimals, that write every coordinate exactly. Lists
/// another code searched on its own unrounded positions may then differ from the exact
/// verdict on these at pairs whose distance the rounding moved across h.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WrittenPrecision {
    /// What writes every coordinate: "6 significant digits", "4 decimals".
    description: &'static str,
    digits: usize,
    /// The most a pair's distance can have moved when both points were rounded (m).
    distance_error: f64,
}

impl WrittenPrecision {
    /// The precision of `points`, if they fit 16 significant digits (or 15 decimals), short of
    /// the 17 that write any f64; `None` otherwise, or where they lie on a lattice.
    fn of(points: &[[f64; 3]]) -> Option<Self> {
        const MOST: usize = 15;
        // Points on a grid of their own (a lattice, values typed by hand) are what they say:
        // rounded positions of a continuum have as many distinct values as points along some
        // axis, a lattice has few along every axis.
        let distinct = |axis: usize| {
            let mut values: Vec<f64> = points.iter().map(|p| p[axis]).collect();
            values.sort_unstable_by(f64::total_cmp);
            values.dedup();
            values.len()
        };
        if (0..3).map(distinct).max().unwrap_or(0) * 2 < points.len() {
            return None;
        }
        let coordinates = || points.iter().flatten().copied();
        // The fewest digits of `kind` that write every coordinate so that it reads back the
        // same; each coordinate tried from the last one's count up.
        let fewest = |writes: &dyn Fn(f64, usize) -> String| {
            let mut digits = 0;
            for value in coordinates() {
                while writes(value, digits).parse::<f64>() != Ok(value) {
                    digits += 1;
                    if digits > MOST {
                        return None;
                    }
                }
            }
            Some(digits)
        };
        let largest = coordinates().fold(0.0f64, |m, v| m.max(v.abs()));
        // Half a unit of the last digit kept, per coordinate, as either way writes it.
        let significant = fewest(&|v, d| format!("{:.*e}", d, v)).map(|d| {
            let unit = 10f64.powi(largest.log10().floor() as i32 - d as i32);
            (d + 1, 0.5 * unit, "significant digits")
        });
        let decimals = fewest(&|v, d| format!("{:.*}", d, v))
            .map(|d| (d, 0.5 * 10f64.powi(-(d as i32)), "decimals"));
        // Where both fit, the coarser is what wrote them: a writer of the finer would rarely
        // have landed every value on the coarser grid.
        let (digits, error, description) = [significant, decimals]
            .into_iter()
            .flatten()
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        // Each point moved by at most √3 times the error, and a pair's distance by twice that.
        Some(Self {
            description,
            digits,
            distance_error: 2.0 * 3f64.sqrt() * error,
        })
    }

    /// The warning for `verification`'s differences: how far rounding the points can have
    /// moved a distance, how many differences lie that near h, and how to write them in full.
    fn warning(&self, verification: &Verification) -> String {
        let within = verification
            .smallest_passing_band
            .is_some_and(|band| band <= self.distance_error);
        format!(
            "the points are written to {} {}, which moves a pair's distance by up to {:.2e} m: {}; a search on the positions before they were written may decide those pairs otherwise. Write the points in full (17 significant digits; for a LAMMPS dump, dump_modify ID format float %.17g) to judge them exactly",
            self.digits,
            self.description,
            self.distance_error,
            if within {
                format!(
                    "every difference lies within {:.2e} m of h",
                    verification.smallest_passing_band.unwrap_or(0.0)
                )
            } else {
                "some differences lie farther from h, and are errors whatever the rounding".into()
            }
        )
    }
}

/// Refuses lists that are not lists of the first `searching` of `particles` points: another
/// count, an id out of range, a particle listing itself, or an id listed twice.
pub(crate) fn check_lists_of(
    lists: &NeighbourLists,
    searching: usize,
    particles: usize,
) -> Result<(), InputError> {
    let source = "candidate lists";
    if lists.particles() != searching {
        return Err(InputError::new(
            source,
            "",
            format!(
                "cover {} particles, the searching points are {searching}",
                lists.particles()
            ),
        ));
    }
    let mut row = Vec::new();
    for i in 0..searching {
        row.clear();
        row.extend_from_slice(lists.neighbours(i));
        row.sort_unstable();
        let refuse = |message: String| InputError::new(source, format!("particle {i}"), message);
        if let Some(&j) = row.iter().find(|&&j| j as usize >= particles) {
            return Err(refuse(format!(
                "lists id {j}, out of range for {particles} points"
            )));
        }
        if row.contains(&(i as u32)) {
            return Err(refuse("lists itself".into()));
        }
        if let Some(pair) = row.windows(2).find(|w| w[0] == w[1]) {
            return Err(refuse(format!("lists {} twice", pair[0])));
        }
    }
    Ok(())
}

/// The half-width (m) of the band around `radius` within which a search in `precision` on
/// `points` cannot be trusted to decide `d <= h`.
///
/// Such a search rounds each coordinate (by at most `u·M`, with `M` the largest coordinate
/// magnitude and `u` the unit roundoff), each difference, square and sum. With `|dx|` at most
/// `h` near the radius, the computed `d²` is within `2√3·h·(2u·M) + 5u·h²` of the true one,
/// and `h²` itself within `2u·h²`; divided by `2h`, a distance error of `2√3·u·M + 3.5u·h`.
/// The band is twice that, for a search that also shifts or scales its coordinates.
pub fn boundary_band(points: &[[f64; 3]], radius: f64, precision: Precision) -> f64 {
    let magnitude = points
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |largest, &v| largest.max(v.abs()));
    let u = precision.unit_roundoff();
    2.0 * (2.0 * 3f64.sqrt() * u * magnitude + 3.5 * u * radius)
}

/// The exact lists of contract 1: the reference finder's, on `points` snapped onto the lattice
/// of `radius`, and that lattice.
fn snapped_lists(
    points: &[[f64; 3]],
    radius: f32,
    reference: Option<&'static str>,
) -> Result<(NeighbourLists, Lattice), Error> {
    let (lattice, positions) = Lattice::anchor_points(radius, points, "points")?;
    let input = SearchInput::new(&positions, lattice, radius);
    crate::neighbours::refuse_too_many_pairs(&input, "radius")?;
    let mut finder = reference_finder(reference, points.len())?;
    Ok((finder.find(&input)?, lattice))
}

/// The finder named `reference` at its defaults, or the default reference for `particles`
/// points (`cpu-brute` up to 100,000, `cpu-grid` above), from the registry.
#[cfg(feature = "full")]
fn reference_finder(
    reference: Option<&str>,
    particles: usize,
) -> Result<Box<dyn crate::neighbours::NeighbourFinder>, Error> {
    let name = reference.unwrap_or(crate::solvers::default_reference(particles));
    let entry = crate::solvers::named(name, "reference", "")?;
    entry.create_default().map_err(Error::Unavailable)
}

/// Without the `full` feature there is no registry: the reference is `cpu-brute` or
/// `cpu-grid`, as in the full build, and any other name is refused.
#[cfg(not(feature = "full"))]
fn reference_finder(
    reference: Option<&str>,
    particles: usize,
) -> Result<Box<dyn crate::neighbours::NeighbourFinder>, Error> {
    use crate::neighbours::{BruteForce, UniformGrid};
    let default = if particles <= 100_000 {
        "cpu-brute"
    } else {
        "cpu-grid"
    };
    match reference.unwrap_or(default) {
        "cpu-brute" => Ok(Box::new(BruteForce)),
        "cpu-grid" => Ok(Box::new(UniformGrid::with_cells_per_radius(1))),
        other => Err(InputError::new(
            "reference",
            "",
            format!(
                "`{other}` needs neighbench's `full` feature; this build has cpu-brute and cpu-grid"
            ),
        )
        .into()),
    }
}

/// `d² <= h²` exactly on the points as given: a lattice search with radii wide enough to
/// hold every pair within `h + band` after snapping, then each pair decided exactly.
fn exact_reference(problem: &SearchProblem, options: VerifyOptions) -> Result<Reference, Error> {
    let band = problem_band(problem, options.precision);
    // The lattice of the widest radius has q <= r / 2048; snapping moves a distance by at most
    // √3 q, and the box by at most √3 q / 2, which `widest / 256` covers for every radius.
    let widest = (problem.radius + band) * (1.0 + 1.0 / 256.0);
    let widen = |h: f64| h + band + widest / 256.0;
    let candidates = if Lattice::fits(widen(problem.radius) as f32, problem.points) {
        let snapped = problem.snap(widen, "points")?;
        let input = snapped.input();
        crate::neighbours::refuse_too_many_pairs(&input, "radius")?;
        let mut finder = reference_finder(options.reference, problem.points.len())?;
        finder.find(&input)?
    } else {
        // Too many radii across for the lattice: the candidates of a grid over the f64
        // coordinates, within the widened radius (it pads f64's rounding of a distance far
        // beyond need).
        super::wide::candidates_within(problem, widen(problem.radius))?
    };
    let points = problem.points;
    // Queries run in parallel: the counts are shared.
    let ties = AtomicU64::new(0);
    let pairs_near_radius = AtomicU64::new(0);
    let lists = NeighbourLists::from_queries(problem.searching, |i, out| {
        for &j in candidates.neighbours(i) {
            let radius = problem.pair_radius(i, j as usize);
            if (problem.distance(i, j as usize) - radius).abs() <= band {
                pairs_near_radius.fetch_add(1, AtomicOrdering::Relaxed);
            }
            let (a, b) = (points[i], points[j as usize]);
            match compare_squared_separation(a, b, radius, problem.periodic_box) {
                Ordering::Greater => {}
                Ordering::Equal => {
                    ties.fetch_add(1, AtomicOrdering::Relaxed);
                    out.push(j);
                }
                Ordering::Less => out.push(j),
            }
        }
    });
    Ok(Reference {
        lists,
        radius: problem.radius,
        extensions: describe_extensions(problem),
        per_particle_radii: problem.radii.is_some(),
        options,
        band,
        lattice_spacing: None,
        pairs_near_radius: pairs_near_radius.into_inner(),
        ties: ties.into_inner(),
    })
}

/// The band of [`boundary_band`] for `problem`: a periodic box's lengths count among the
/// coordinates' magnitudes, since a search in finite precision subtracts them.
fn problem_band(problem: &SearchProblem, precision: Precision) -> f64 {
    let lengths = problem.periodic_box.unwrap_or([0.0; 3]);
    let corner = [lengths];
    let magnitude = |points: &[[f64; 3]]| {
        points
            .iter()
            .flat_map(|p| p.iter())
            .fold(0.0f64, |largest, &v| largest.max(v.abs()))
    };
    let largest = magnitude(problem.points).max(magnitude(&corner));
    boundary_band(&[[largest, 0.0, 0.0]], problem.radius, precision)
}

/// What `problem` adds to one point set in an open box, for `computed_on` (empty for none).
fn describe_extensions(problem: &SearchProblem) -> String {
    let mut parts = Vec::new();
    let against = problem.points.len() - problem.searching;
    if against > 0 {
        parts.push(format!(
            "{} searching points against {against} more",
            problem.searching
        ));
    }
    if let Some(l) = problem.periodic_box {
        parts.push(format!(
            "in a periodic box {} x {} x {} (minimum images)",
            l[0], l[1], l[2]
        ));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({})", parts.join(", "))
    }
}

/// Writes `points` snapped onto the lattice of `radius` (in f32, as the snapped reference
/// uses) as CSV `x,y,z` in world coordinates, each value printed so that it reads back to the
/// same f64: a user runs their own search on these to compare with the snapped reference.
pub fn write_snapped_points(points: &[[f64; 3]], radius: f64, path: &Path) -> Result<usize, Error> {
    let (lattice, positions) = Lattice::anchor_points(radius as f32, points, "--points")?;
    let mut text = String::with_capacity(positions.len() * 40 + 8);
    text.push_str("x,y,z\n");
    for p in &positions {
        let world = lattice.to_world(*p);
        text.push_str(&format!("{:?},{:?},{:?}\n", world[0], world[1], world[2]));
    }
    crate::io::write_atomically(path, text.as_bytes())?;
    Ok(positions.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_precision_points_were_written_to_is_the_coarsest_that_writes_them() {
        // LAMMPS's default %g: 6 significant digits, the small values with more decimals.
        let six = [
            [1.23457, 0.000123457, 9.87654],
            [2.5, 3.0, 0.1],
            [1.5, 0.1, 0.2],
        ];
        let written = WrittenPrecision::of(&six).unwrap();
        assert_eq!(
            (written.digits, written.description),
            (6, "significant digits")
        );
        let expected = 2.0 * 3f64.sqrt() * 0.5e-5;
        assert!(
            (written.distance_error - expected).abs() < 1e-18,
            "{written:?}"
        );
        // Fixed decimals, as numpy.savetxt's fmt='%.4f' writes them, above 10.
        let decimals = [[12.3456, 100.0001, 0.5]];
        let written = WrittenPrecision::of(&decimals).unwrap();
        assert_eq!((written.digits, written.description), (4, "decimals"));
        // Points in full: nothing to warn of; nor on a lattice, whose few values are exact.
        let full = [[0.1 + 0.2, 1.0 / 3.0, 2f64.sqrt()]];
        assert_eq!(WrittenPrecision::of(&full), None);
        let lattice: Vec<[f64; 3]> = (0..27)
            .map(|k| {
                [
                    (k % 3) as f64 * 0.1,
                    (k / 3 % 3) as f64 * 0.1,
                    (k / 9) as f64 * 0.1,
                ]
            })
            .collect();
        assert_eq!(WrittenPrecision::of(&lattice), None);
    }
}
