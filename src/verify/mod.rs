//! The exact oracle for anyone's neighbour lists: [`verify`] compares candidate lists for a
//! point set with the true neighbour sets, and [`read_lists`] reads them from the files other
//! codes dump (pairs as CSV, or CSR as JSON). `neighbench check --lists` is the same as a
//! command; Rust users call [`verify`] in their own tests.
//!
//! What the verdict is computed on ([`JudgedOn`]):
//! - **The points as given** (the default). The reference is `d² <= h²` on the user's f64
//!   coordinates and radius, decided exactly ([`compare_squared_distance`]): the radius is never rounded to f32.
//!   A candidate that searched in a finite [`Precision`] cannot decide pairs whose distance
//!   lies within its rounding error of `h`; differences inside that band (stated in metres,
//!   from the coordinates' magnitude and `h`) are *boundary* pairs, counted and passed.
//!   Differences outside it are errors.
//! - **The points snapped** onto neighbench's lattice for the radius (docs/design.md contract
//!   1), where the candidate must equal bit for bit the lists of `d² <= h²` with `h` in f32: a
//!   search run on the same snapped points (`check --write-snapped`) matches exactly.

mod exact;

use std::cmp::Ordering;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering as AtomicOrdering};

use serde::{Deserialize, Serialize};

use crate::error::{Error, InputError};
use crate::lattice::Lattice;
use crate::neighbours::{
    MAX_REPORTED_DIFFERENCES, NeighbourLists, SearchInput, SearchProblem, sorted_difference,
};

pub use exact::{compare_squared_distance, compare_squared_separation};

/// What the reference lists are computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JudgedOn {
    /// The points and radius as given, decided exactly; differences within the candidate's
    /// rounding band of `h` are boundary pairs.
    #[default]
    Given,
    /// The points snapped onto neighbench's lattice, the radius in f32; no band.
    Snapped,
}

/// The arithmetic the candidate's search used, which sets how near `h` its verdicts can be
/// trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// Single precision: coordinates, differences and sums rounded to f32.
    F32,
    /// Double precision.
    #[default]
    F64,
}

impl Precision {
    /// The unit roundoff: half an ULP of 1.
    fn unit_roundoff(self) -> f64 {
        match self {
            Precision::F32 => f32::EPSILON as f64 / 2.0,
            Precision::F64 => f64::EPSILON / 2.0,
        }
    }

    /// The name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
}

/// How candidate lists are judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VerifyOptions {
    /// The points as given (exact, with a band) or snapped onto the lattice (no band).
    pub judged_on: JudgedOn,
    /// The candidate's arithmetic, with [`JudgedOn::Given`].
    pub precision: Precision,
    /// The finder that computes the candidate pairs of the reference (registry name); `None`
    /// for the default, `cpu-brute` up to 100,000 points and `cpu-grid` above.
    pub reference: Option<&'static str>,
}

/// A neighbour and its distance (m, on the points as given).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Neighbour {
    /// Its id.
    pub id: u32,
    /// Its distance from the particle.
    pub distance: f64,
}

/// How one particle's candidate list differs from the reference, boundary pairs aside.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateDifference {
    /// The particle id.
    pub id: u32,
    /// Neighbours the reference has and the candidate lacks.
    pub missing: Vec<Neighbour>,
    /// Neighbours the candidate has and the reference lacks.
    pub extra: Vec<Neighbour>,
}

/// A difference at a pair within the band of the radius.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoundaryPair {
    /// The particle.
    pub id: u32,
    /// Its neighbour.
    pub neighbour: u32,
    /// Their distance.
    pub distance: f64,
    /// True when the candidate lists it (and the reference does not).
    pub listed_by_candidate: bool,
}

/// The outcome of [`verify`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    /// Particles that search (every particle of one point set).
    pub particles: usize,
    /// Points of the second set, searched against and not searching (0 for one set).
    #[serde(skip_serializing_if = "is_zero")]
    pub against_points: usize,
    /// The radius `h` as given; with per-particle radii, the largest.
    pub radius: f64,
    /// True when each point has its own radius, a pair's being the larger of its two.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub per_particle_radii: bool,
    /// The periodic box's lengths, where distances are minimum images.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub periodic_box: Option<[f64; 3]>,
    /// What the reference was computed on.
    pub judged_on: JudgedOn,
    /// The candidate's arithmetic the band was derived for (with [`JudgedOn::Given`]).
    pub precision: Precision,
    /// One line saying what the verdict was computed on, for reports.
    pub computed_on: String,
    /// Half-width of the band around `h` (m) within which a difference is a boundary pair;
    /// 0 on snapped points.
    pub band: f64,
    /// The lattice spacing `q` the points were snapped to (with [`JudgedOn::Snapped`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice_spacing: Option<f64>,
    /// Ordered pairs whose distance lies within the band of `h`, in the reference or not:
    /// the pairs whose verdict the candidate's precision cannot decide.
    pub pairs_near_radius: u64,
    /// Ordered pairs at exactly `h` (points as given), which `<` and `<=` decide apart.
    pub ties: u64,
    /// Ordered pairs the reference has.
    pub reference_pairs: u64,
    /// Ordered pairs the candidate has.
    pub candidate_pairs: u64,
    /// Reference pairs the candidate lacks, boundary pairs aside.
    pub missing: u64,
    /// Candidate pairs the reference lacks, boundary pairs aside.
    pub extra: u64,
    /// Differing pairs within the band of the radius.
    pub boundary: u64,
    /// The largest `|d - h|` over every differing pair (m): the smallest band that would have
    /// passed the candidate. `None` when the lists are identical.
    pub smallest_passing_band: Option<f64>,
    /// Particles with a difference that is not a boundary pair.
    pub differing_particles: u64,
    /// The first of them, by id, at most [`MAX_REPORTED_DIFFERENCES`].
    pub first_differences: Vec<CandidateDifference>,
    /// The first boundary pairs, at most [`MAX_REPORTED_DIFFERENCES`].
    pub first_boundary: Vec<BoundaryPair>,
    /// What a user should know about the verdict (ties at `h`, a lattice whose spacing
    /// divides `h`).
    pub warnings: Vec<String>,
}

fn is_zero(value: &usize) -> bool {
    *value == 0
}

impl Verification {
    /// True when every difference is a boundary pair.
    pub fn passed(&self) -> bool {
        self.missing == 0 && self.extra == 0
    }

    /// True when the candidate equals the reference exactly.
    pub fn identical(&self) -> bool {
        self.passed() && self.boundary == 0
    }
}

/// Checks `candidate` (lists by id for `points`) against the exact predicate `d² <= h²` on the
/// points and radius as given, with the band of a search in f64 (see the module's
/// documentation). Fails only on bad input: points too wide for the lattice the candidate
/// pairs are searched on, or lists that are not lists of these points.
///
/// ```
/// use neighbench::neighbours::NeighbourLists;
/// let points = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [2.0, 0.0, 0.0]];
/// let candidate = NeighbourLists::from_unsorted(vec![vec![1], vec![0], vec![]]);
/// let verification = neighbench::verify(&points, 1.0, &candidate).unwrap();
/// assert!(verification.identical());
/// ```
pub fn verify(
    points: &[[f64; 3]],
    radius: f64,
    candidate: &NeighbourLists,
) -> Result<Verification, Error> {
    verify_with(points, radius, candidate, VerifyOptions::default())
}

/// [`verify`] with options: what the reference is computed on, and the candidate's precision.
pub fn verify_with(
    points: &[[f64; 3]],
    radius: f64,
    candidate: &NeighbourLists,
    options: VerifyOptions,
) -> Result<Verification, Error> {
    verify_problem(&SearchProblem::single(points, radius), candidate, options)
}

/// [`verify_with`] for any [`SearchProblem`]: a second point set, per-particle radii (a pair's
/// radius the larger of its two) and a periodic box (minimum images). The candidate has a list
/// for each searching point; its ids run over every point, the searching set first.
///
/// ```
/// use neighbench::neighbours::{NeighbourLists, SearchProblem};
/// use neighbench::verify::{VerifyOptions, verify_problem};
/// // Two points 0.2 apart through the faces of a unit box, and a boundary point that is not
/// // searching.
/// let points = [[0.05, 0.5, 0.5], [0.85, 0.5, 0.5], [0.1, 0.5, 0.6]];
/// let problem = SearchProblem {
///     searching: 2,
///     periodic_box: Some([1.0; 3]),
///     ..SearchProblem::single(&points, 0.25)
/// };
/// let candidate = NeighbourLists::from_unsorted(vec![vec![1, 2], vec![0]]);
/// let verification = verify_problem(&problem, &candidate, VerifyOptions::default()).unwrap();
/// assert!(verification.identical());
/// ```
pub fn verify_problem(
    problem: &SearchProblem,
    candidate: &NeighbourLists,
    options: VerifyOptions,
) -> Result<Verification, Error> {
    problem.validate(["radius", "radii", "periodic box", "points"])?;
    check_lists_of(candidate, problem.searching, problem.points.len())?;
    let reference = Reference::compute_problem(problem, options)?;
    Ok(reference.classify_problem(problem, candidate))
}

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
    let snapped = problem.snap(|h| h + band + widest / 256.0, "points")?;
    let input = snapped.input();
    crate::neighbours::refuse_too_many_pairs(&input, "radius")?;
    let mut finder = reference_finder(options.reference, problem.points.len())?;
    let candidates = finder.find(&input)?;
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

/// How a lists file was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ListFormat {
    /// CSV `i,j`, each ordered pair once (both directions listed).
    CsvOrderedPairs,
    /// CSV `i,j`, each unordered pair once (one direction listed, the other implied).
    CsvUnorderedPairs,
    /// JSON `{"offsets": [...], "ids": [...]}`.
    CsrJson,
    /// `.npy` of shape (M, 2), each ordered pair once.
    NpyOrderedPairs,
    /// `.npy` of shape (M, 2), each unordered pair once (the reverse implied).
    NpyUnorderedPairs,
    /// `.npz` with the arrays `offsets` and `ids` (CSR).
    NpzCsr,
}

impl ListFormat {
    /// One line for the report.
    pub fn describe(self) -> &'static str {
        match self {
            ListFormat::CsvOrderedPairs => "CSV of pairs, each ordered pair once",
            ListFormat::CsvUnorderedPairs => {
                "CSV of pairs, each unordered pair once (the reverse implied)"
            }
            ListFormat::CsrJson => "CSR as JSON (offsets, ids)",
            ListFormat::NpyOrderedPairs => ".npy array of pairs, each ordered pair once",
            ListFormat::NpyUnorderedPairs => {
                ".npy array of pairs, each unordered pair once (the reverse implied)"
            }
            ListFormat::NpzCsr => "CSR as .npz (offsets, ids)",
        }
    }
}

/// Which lists a file holds: one for each of the first `searching` points, with ids below
/// `particles` (the second set's points after the searching ones). A count alone is one set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ListShape {
    /// Points with a list.
    pub searching: usize,
    /// Points an id may name.
    pub particles: usize,
}

impl From<usize> for ListShape {
    fn from(particles: usize) -> Self {
        Self {
            searching: particles,
            particles,
        }
    }
}

/// Reads candidate lists for `particles` points (or a [`ListShape`] for two sets): a CSV of pairs `i,j` (an optional header
/// `i,j`; ordered or unordered pairs, detected), a `.npy` array of pairs of shape (M, 2) (by
/// the extension or NumPy's magic bytes) or CSR as JSON `{"offsets", "ids"}` (by the
/// extension `.json` or a leading `{`). Bad lists (an id out of range, a self pair, a repeated
/// pair, a value that is not an id) are refused naming the line or the JSON field.
pub fn read_lists(
    path: &Path,
    particles: impl Into<ListShape>,
) -> Result<(NeighbourLists, ListFormat), Error> {
    let particles = particles.into();
    let source = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|error| InputError::new(&source, "", format!("cannot read: {error}")))?;
    if path.extension().is_some_and(|e| e == "npy") || bytes.starts_with(crate::io::NPY_MAGIC) {
        return Ok(parse_pairs_npy(&bytes, particles, &source)?);
    }
    if path.extension().is_some_and(|e| e == "npz") || bytes.starts_with(crate::io::NPZ_MAGIC) {
        return Ok(parse_lists_npz(&bytes, particles, &source)?);
    }
    let text = String::from_utf8(bytes).map_err(|error| {
        InputError::new(
            &source,
            format!("byte {}", error.utf8_error().valid_up_to()),
            "is neither text (CSV pairs, CSR JSON) nor a .npy array",
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let json = path.extension().is_some_and(|e| e == "json") || text.trim_start().starts_with('{');
    if json {
        Ok((
            parse_csr_json(text, particles, &source)?,
            ListFormat::CsrJson,
        ))
    } else {
        Ok(parse_pairs_csv(text, particles, &source)?)
    }
}

/// CSR as JSON.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CsrFile {
    offsets: Vec<u64>,
    ids: Vec<u64>,
}

/// Parses CSR JSON lists for `particles` points; `source` names the file in errors.
pub fn parse_csr_json(
    text: &str,
    particles: impl Into<ListShape>,
    source: &str,
) -> Result<NeighbourLists, InputError> {
    let file: CsrFile = crate::io::parse_json_object(text, source)?;
    lists_from_csr(&file.offsets, &file.ids, particles, source)
}

/// Checked CSR lists for `particles` points from `offsets` (`particles + 1` of them, from 0,
/// never falling) and `ids` (in range, no self, no repeat within a list); an error names the
/// entry (`offsets[3]`, `ids[17]`) of `source`.
pub fn lists_from_csr(
    offsets: &[u64],
    ids: &[u64],
    shape: impl Into<ListShape>,
    source: &str,
) -> Result<NeighbourLists, InputError> {
    let ListShape {
        searching,
        particles,
    } = shape.into();
    let error = |field: String, message: String| InputError::new(source, field, message);
    if offsets.len() != searching + 1 {
        return Err(error(
            "offsets".into(),
            format!(
                "has {} entries; {searching} searching points need {}",
                offsets.len(),
                searching + 1
            ),
        ));
    }
    if offsets[0] != 0 {
        return Err(error("offsets[0]".into(), "must be 0".into()));
    }
    if ids.len() > u32::MAX as usize {
        return Err(error(
            "ids".into(),
            format!("holds {} ids, more than 32-bit offsets allow", ids.len()),
        ));
    }
    for k in 1..offsets.len() {
        if offsets[k] < offsets[k - 1] {
            return Err(error(
                format!("offsets[{k}]"),
                format!("{} is less than the offset before it", offsets[k]),
            ));
        }
    }
    let last = *offsets.last().unwrap();
    if last != ids.len() as u64 {
        return Err(error(
            format!("offsets[{searching}]"),
            format!("is {last}, but ids holds {} entries", ids.len()),
        ));
    }
    let mut rows = Vec::with_capacity(searching);
    for i in 0..searching {
        let (start, end) = (offsets[i] as usize, offsets[i + 1] as usize);
        let mut row: Vec<(u32, usize)> = Vec::with_capacity(end - start);
        for (k, &j) in ids.iter().enumerate().take(end).skip(start) {
            let field = format!("ids[{k}]");
            if j >= particles as u64 {
                return Err(error(
                    field,
                    format!("particle {i} lists {j}, out of range for {particles} points"),
                ));
            }
            if j == i as u64 {
                return Err(error(field, format!("particle {i} lists itself")));
            }
            row.push((j as u32, k));
        }
        row.sort_unstable();
        if let Some(pair) = row.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(error(
                format!("ids[{}]", pair[1].1.max(pair[0].1)),
                format!("particle {i} lists {} twice", pair[0].0),
            ));
        }
        rows.push(row.into_iter().map(|(j, _)| j).collect());
    }
    Ok(NeighbourLists::from_unsorted(rows))
}

/// Parses a CSV of pairs for `particles` points; `source` names the file in errors.
pub fn parse_pairs_csv(
    text: &str,
    shape: impl Into<ListShape>,
    source: &str,
) -> Result<(NeighbourLists, ListFormat), InputError> {
    let shape = shape.into();
    let particles = shape.particles;
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    // (i, j, line)
    let mut pairs: Vec<(u32, u32, usize)> = Vec::new();
    let mut first = true;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let header = first && line.replace(' ', "") == "i,j";
        first = false;
        if header {
            continue;
        }
        let values: Vec<&str> = line.split(',').map(str::trim).collect();
        if values.len() != 2 {
            return Err(error(
                number,
                format!("expected a pair `i,j`, got `{line}`"),
            ));
        }
        let mut ids = [0u32; 2];
        for (k, value) in values.iter().enumerate() {
            let id: u64 = value.parse().map_err(|_| {
                error(
                    number,
                    format!(
                        "`{value}` is not a particle id (0 to {})",
                        particles.saturating_sub(1)
                    ),
                )
            })?;
            if id >= particles as u64 {
                return Err(error(
                    number,
                    format!(
                        "id {id} is out of range: the points are {particles} (ids 0 to {})",
                        particles.saturating_sub(1)
                    ),
                ));
            }
            ids[k] = id as u32;
        }
        if ids[0] == ids[1] {
            return Err(error(
                number,
                format!("a self pair ({}, {})", ids[0], ids[1]),
            ));
        }
        pairs.push((ids[0], ids[1], number));
    }
    let (lists, ordered) = lists_from_pairs(pairs, shape, source, |line| format!("line {line}"))?;
    let format = if ordered {
        ListFormat::CsvOrderedPairs
    } else {
        ListFormat::CsvUnorderedPairs
    };
    Ok((lists, format))
}

/// The lists of checked pairs `(i, j, place)` of `particles` points, ids in range and no self
/// pairs: ordered pairs where (nearly) every pair is listed both ways, else unordered pairs
/// with the reverse implied; returns the lists and whether the pairs were ordered. A repeated
/// pair, or an unordered file listing a pair both ways, is refused naming its `place` (a
/// line, a row) as `name_place` writes it.
fn lists_from_pairs(
    mut pairs: Vec<(u32, u32, usize)>,
    shape: ListShape,
    source: &str,
    name_place: impl Fn(usize) -> String,
) -> Result<(NeighbourLists, bool), InputError> {
    let searching = shape.searching as u32;
    let error = |place: usize, message: String| InputError::new(source, name_place(place), message);
    pairs.sort_unstable();
    if let Some(w) = pairs
        .windows(2)
        .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
    {
        let (a, b) = (w[0].2.min(w[1].2), w[0].2.max(w[1].2));
        return Err(error(
            b,
            format!(
                "the pair ({}, {}) repeats {}",
                w[0].0,
                w[0].1,
                name_place(a)
            ),
        ));
    }
    let reverse_of = |&(i, j, _): &(u32, u32, usize)| {
        pairs
            .binary_search_by(|&(a, b, _)| (a, b).cmp(&(j, i)))
            .ok()
            .map(|k| pairs[k].2)
    };
    // Only pairs of two searching points can be listed both ways.
    let both_search = |p: &&(u32, u32, usize)| p.0 < searching && p.1 < searching;
    let mutual = pairs
        .iter()
        .filter(both_search)
        .filter(|p| reverse_of(p).is_some())
        .count();
    let within = pairs.iter().filter(both_search).count();
    // Every pair (or most) listed both ways: ordered pairs, the rest show as missing. Few or
    // none: unordered pairs, where a pair listed both ways is listed twice.
    let ordered = mutual > 0 && 2 * mutual >= within;
    if !ordered && let Some(pair) = pairs.iter().find(|p| reverse_of(p).is_some()) {
        let other = reverse_of(pair).unwrap();
        return Err(error(
            pair.2.max(other),
            format!(
                "the pair ({}, {}) also appears reversed on {}; a file of unordered pairs lists each pair once",
                pair.0,
                pair.1,
                name_place(pair.2.min(other))
            ),
        ));
    }
    let mut rows = vec![Vec::new(); shape.searching];
    for &(i, j, place) in &pairs {
        if i >= searching && (ordered || j >= searching) {
            return Err(error(
                place,
                format!(
                    "lists a neighbour of point {i}, which is of the second set and does not search (ids from {searching})"
                ),
            ));
        }
        if i < searching {
            rows[i as usize].push(j);
        }
        if !ordered && j < searching {
            rows[j as usize].push(i);
        }
    }
    Ok((NeighbourLists::from_unsorted(rows), ordered))
}

/// Parses a `.npy` array of pairs, shape (M, 2) of integer ids, for `particles` points; each
/// row is a pair, ordered or unordered as in a CSV of pairs.
pub fn parse_pairs_npy(
    bytes: &[u8],
    particles: impl Into<ListShape>,
    source: &str,
) -> Result<(NeighbourLists, ListFormat), InputError> {
    pairs_of_array(
        &crate::io::parse_npy(bytes, source)?,
        particles.into(),
        source,
    )
}

/// The lists of an array of pairs of shape (M, 2) (from a `.npy` or a `.npz`).
fn pairs_of_array(
    array: &crate::io::NpyArray,
    particles: ListShape,
    source: &str,
) -> Result<(NeighbourLists, ListFormat), InputError> {
    let rows = array.rows_of(
        2,
        "pairs must have the shape (M, 2), one row i, j each",
        source,
    )?;
    let crate::io::NpyValues::Integer(values) = &array.values else {
        return Err(InputError::new(
            source,
            "descr",
            format!(
                "is `{}`; pairs are particle ids, an integer type (int32, int64, uint32, uint64)",
                array.descr
            ),
        ));
    };
    let (lists, ordered) = lists_from_pair_ids(&values[..2 * rows], particles, source)?;
    let format = if ordered {
        ListFormat::NpyOrderedPairs
    } else {
        ListFormat::NpyUnorderedPairs
    };
    Ok((lists, format))
}

/// Parses a `.npz` archive of lists: CSR as the arrays `offsets` and `ids`
/// (`numpy.savez(file, offsets=..., ids=...)`, compressed or not), or one array of pairs of
/// shape (M, 2), read as a `.npy` of pairs is.
pub fn parse_lists_npz(
    bytes: &[u8],
    particles: impl Into<ListShape>,
    source: &str,
) -> Result<(NeighbourLists, ListFormat), InputError> {
    let arrays = crate::io::parse_npz(bytes, source)?;
    let named = |name: &str| arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a);
    let ids_of = |array: &crate::io::NpyArray, name: &str| -> Result<Vec<u64>, InputError> {
        let field = |message: String| InputError::new(source, name, message);
        if array.shape.len() != 1 {
            return Err(field(format!(
                "has the shape {:?}; CSR arrays are 1-D",
                array.shape
            )));
        }
        match &array.values {
            crate::io::NpyValues::Integer(values) => values
                .iter()
                .enumerate()
                .map(|(k, &v)| {
                    u64::try_from(v).map_err(|_| field(format!("[{k}] is {v}, below 0")))
                })
                .collect(),
            crate::io::NpyValues::Float(_) => Err(field(format!(
                "is `{}`; CSR arrays hold integers",
                array.descr
            ))),
        }
    };
    match (named("offsets"), named("ids"), &arrays[..]) {
        (Some(offsets), Some(ids), _) => {
            let (offsets, ids) = (ids_of(offsets, "offsets")?, ids_of(ids, "ids")?);
            let lists = lists_from_csr(&offsets, &ids, particles, source)?;
            Ok((lists, ListFormat::NpzCsr))
        }
        (_, _, [(_, pairs)]) => pairs_of_array(pairs, particles.into(), source),
        _ => {
            let names: Vec<&str> = arrays.iter().map(|(n, _)| n.as_str()).collect();
            Err(InputError::new(
                source,
                "",
                format!(
                    "holds the arrays {}; lists are `offsets` and `ids` (CSR), or one array of pairs",
                    names.join(", ")
                ),
            ))
        }
    }
}

/// Checked lists for `particles` points from pairs given as a flat array of ids, `i, j` per
/// row (as NumPy's (M, 2) array lies in memory): ordered or unordered pairs as in a CSV of
/// pairs; returns the lists and whether the pairs were ordered. An error names the row.
pub fn lists_from_pair_ids(
    values: &[i64],
    shape: impl Into<ListShape>,
    source: &str,
) -> Result<(NeighbourLists, bool), InputError> {
    let shape = shape.into();
    let particles = shape.particles;
    if !values.len().is_multiple_of(2) {
        return Err(InputError::new(
            source,
            "",
            format!("holds {} ids, not whole pairs", values.len()),
        ));
    }
    let mut pairs = Vec::with_capacity(values.len() / 2);
    for (row, pair) in values.chunks_exact(2).enumerate() {
        let place = format!("row {row}");
        let mut ids = [0u32; 2];
        for (id, &value) in ids.iter_mut().zip(pair) {
            if value < 0 || value >= particles as i64 {
                return Err(InputError::new(
                    source,
                    &place,
                    format!(
                        "id {value} is out of range: the points are {particles} (ids 0 to {})",
                        particles.saturating_sub(1)
                    ),
                ));
            }
            *id = value as u32;
        }
        if ids[0] == ids[1] {
            return Err(InputError::new(
                source,
                place,
                format!("a self pair ({}, {})", ids[0], ids[1]),
            ));
        }
        pairs.push((ids[0], ids[1], row));
    }
    lists_from_pairs(pairs, shape, source, |row| format!("row {row}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_read_as_ordered_or_unordered() {
        let (lists, format) = parse_pairs_csv("i,j\n0,1\n1,0\n1,2\n2,1\n", 3, "p").unwrap();
        assert_eq!(format, ListFormat::CsvOrderedPairs);
        assert_eq!(lists.neighbours(1), &[0, 2]);
        let (lists, format) = parse_pairs_csv("0,1\n2,1\n", 3, "p").unwrap();
        assert_eq!(format, ListFormat::CsvUnorderedPairs);
        assert_eq!(lists.neighbours(1), &[0, 2]);
        let mixed = parse_pairs_csv("0,1\n1,0\n0,2\n1,2\n2,3\n", 4, "p").unwrap_err();
        assert_eq!(mixed.field, "line 2");
        assert!(mixed.message.contains("unordered"), "{mixed}");
    }

    #[test]
    fn bad_pairs_name_their_line() {
        let cases = [
            ("0,1\n1,1\n", "line 2", "self pair"),
            ("0,1\n0,9\n", "line 2", "out of range"),
            ("0,1\n0,x\n", "line 2", "not a particle id"),
            ("0,1\n0,-1\n", "line 2", "not a particle id"),
            ("0,1\n0,2\n0,1\n", "line 3", "repeats line 1"),
            ("0,1,2\n", "line 1", "a pair"),
        ];
        for (text, field, words) in cases {
            let error = parse_pairs_csv(text, 3, "p").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
    }

    #[test]
    fn bad_csr_names_its_field() {
        let ok = r#"{"offsets": [0, 1, 2], "ids": [1, 0]}"#;
        assert_eq!(parse_csr_json(ok, 2, "c").unwrap().neighbours(0), &[1]);
        // The same record as a positional array names no field: refused.
        let positional = parse_csr_json("[[0, 1, 2], [1, 0]]", 2, "c").unwrap_err();
        assert!(positional.message.contains("positional"), "{positional}");
        let cases = [
            (r#"{"offsets": [0, 1], "ids": [1]}"#, "offsets"),
            (r#"{"offsets": [1, 1, 2], "ids": [1, 0]}"#, "offsets[0]"),
            (r#"{"offsets": [0, 2, 1], "ids": [1, 0]}"#, "offsets[2]"),
            (r#"{"offsets": [0, 1, 3], "ids": [1, 0]}"#, "offsets[2]"),
            (r#"{"offsets": [0, 1, 2], "ids": [0, 0]}"#, "ids[0]"),
            (r#"{"offsets": [0, 1, 2], "ids": [1, 5]}"#, "ids[1]"),
            (r#"{"offsets": [0, 2, 2], "ids": [1, 1]}"#, "ids[1]"),
            (r#"{"offsets": [0, 1, 2], "ids": [1, "a"]}"#, "ids[1]"),
        ];
        for (text, field) in cases {
            let error = parse_csr_json(text, 2, "c").unwrap_err();
            assert_eq!(error.field, field, "{text}: {error}");
        }
    }

    #[test]
    fn ties_are_boundary_pairs_within_the_band_and_errors_on_snapped_points() {
        // Three points on a line, 1 apart: with h = 1 both pairs are ties (d == h).
        let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let strict = NeighbourLists::from_unsorted(vec![vec![], vec![], vec![]]);
        let given = verify(&points, 1.0, &strict).unwrap();
        assert!(given.passed() && !given.identical());
        assert_eq!((given.missing, given.boundary, given.ties), (0, 4, 4));
        assert_eq!(given.smallest_passing_band, Some(0.0));
        assert!(
            given.warnings[0].contains("exactly h"),
            "{:?}",
            given.warnings
        );
        let snapped = verify_with(
            &points,
            1.0,
            &strict,
            VerifyOptions {
                judged_on: JudgedOn::Snapped,
                ..VerifyOptions::default()
            },
        )
        .unwrap();
        assert!(!snapped.passed());
        assert_eq!((snapped.missing, snapped.boundary), (4, 0));
        assert_eq!(snapped.first_differences[0].missing[0].distance, 1.0);
        let inclusive = NeighbourLists::from_unsorted(vec![vec![1], vec![0, 2], vec![1]]);
        assert!(verify(&points, 1.0, &inclusive).unwrap().identical());
    }

    #[test]
    fn the_radius_is_never_rounded_to_f32() {
        // 0.1 is not an f32: its f32 is 1.49e-9 above it. A pair at 0.1 + 1e-12 is out for
        // the f64 radius and in for the f32 one.
        let points = [[0.0, 0.0, 0.0], [0.1 + 1e-12, 0.0, 0.0]];
        assert!((0.1f32 as f64) > 0.1 + 1e-12);
        let empty = NeighbourLists::from_unsorted(vec![vec![], vec![]]);
        let verification = verify(&points, 0.1, &empty).unwrap();
        assert_eq!(verification.reference_pairs, 0);
        assert!(verification.identical());
        let listed = NeighbourLists::from_unsorted(vec![vec![1], vec![0]]);
        let verification = verify(&points, 0.1, &listed).unwrap();
        assert_eq!(verification.extra, 2, "1e-12 is far outside the f64 band");
    }

    #[test]
    fn the_band_grows_with_the_coordinates_and_the_precision() {
        let near = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let far = [[100.0, 0.0, 0.0], [101.0, 0.0, 0.0]];
        let band = |points: &[[f64; 3]], precision| boundary_band(points, 0.01, precision);
        assert!(band(&far, Precision::F32) > 50.0 * band(&near, Precision::F32));
        assert!(band(&far, Precision::F32) > 1e8 * band(&far, Precision::F64));
        // 100 m from the origin, f32 coordinates are 7.6e-6 m apart: the band must hold that.
        assert!(band(&far, Precision::F32) > 7.6e-6);
    }
}
