//! The exact oracle for anyone's neighbour lists: [`verify`] compares candidate lists for a
//! point set with the true neighbour sets ([`verify_problem`] for two point sets, per-particle
//! radii and periodic boxes), and [`read_lists`] reads them from the files other codes dump
//! (`lists_file`: pairs as CSV or `.npy`, CSR as JSON or `.npz`, LAMMPS dumps local through
//! [`read_lists_of_atoms`]). The reference and the sorting
//! of differences are in `reference`, the exact arithmetic in `exact`. `neighbench check
//! --lists` is the same as a command; Rust users call [`verify`] in their own tests.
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
mod lists_file;
mod reference;
mod wide;

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::neighbours::{NeighbourLists, SearchProblem};

pub use exact::{compare_squared_distance, compare_squared_separation};
pub use lists_file::{
    ListFormat, ListShape, PairLists, ReadLists, lists_from_csr, lists_from_pair_ids,
    parse_csr_json, parse_lammps_pairs, parse_lists_npz, parse_pairs_csv, parse_pairs_npy,
    read_lists, read_lists_of_atoms,
};
use reference::check_lists_of;
pub use reference::{Reference, boundary_band, write_snapped_points};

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
    /// The first of them, by id, at most [`crate::neighbours::MAX_REPORTED_DIFFERENCES`].
    pub first_differences: Vec<CandidateDifference>,
    /// The first boundary pairs, at most [`crate::neighbours::MAX_REPORTED_DIFFERENCES`].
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
    problem.validate(["radius", "radii", "periodic box", "points", "points"])?;
    check_lists_of(candidate, problem.searching, problem.points.len())?;
    let reference = Reference::compute_problem(problem, options)?;
    Ok(reference.classify_problem(problem, candidate))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_that_number_the_second_set_from_0_are_told_how_its_ids_run() {
        // Two searching points, 0.5 apart; each is 0.5 from one point of the second set.
        let points = [
            [0.0, 0.0, 0.0],
            [0.5, 0.0, 0.0],
            [0.0, 0.5, 0.0],
            [0.5, 0.5, 0.0],
        ];
        let problem = SearchProblem {
            points: &points,
            searching: 2,
            radius: 0.6,
            radii: None,
            periodic_box: None,
        };
        // The second set numbered from 0: point 0's neighbour (id 2) reads as a self pair, and
        // point 1's (id 3) as a repeat; refused with the hint. Lists that leave the second set
        // out differ, and are told it too.
        let error = lists_from_pair_ids(&[0, 1, 1, 0, 0, 0, 1, 0], problem_shape(&problem), "p")
            .unwrap_err();
        assert!(error.message.contains("repeats row 1"), "{error}");
        assert!(
            error
                .message
                .contains("no list names a point of the second set (ids 2 to 3)"),
            "{error}"
        );
        let fluid_only = NeighbourLists::from_unsorted(vec![vec![1], vec![0]]);
        let verification = verify_problem(&problem, &fluid_only, VerifyOptions::default()).unwrap();
        assert_eq!(verification.missing, 2, "{verification:?}");
        assert!(
            verification
                .warnings
                .iter()
                .any(|w| w.contains("add 2 to each")),
            "{:?}",
            verification.warnings
        );
        let both = NeighbourLists::from_unsorted(vec![vec![1, 2], vec![0, 3]]);
        let verification = verify_problem(&problem, &both, VerifyOptions::default()).unwrap();
        assert!(
            verification.identical() && verification.warnings.is_empty(),
            "{verification:?}"
        );
    }

    fn problem_shape(problem: &SearchProblem) -> ListShape {
        ListShape {
            searching: problem.searching,
            particles: problem.points.len(),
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
