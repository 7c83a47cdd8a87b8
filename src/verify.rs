//! The exact oracle for anyone's neighbour lists: [`verify`] compares candidate lists for a
//! point set with the reference lists of neighbench's predicate, and [`read_lists`] reads them
//! from the files other codes dump (pairs as CSV, or CSR as JSON). `neighbench check --lists`
//! is the same as a command; Rust users call [`verify`] in their own tests.
//!
//! Two modes. By default (lattice-snapped) the points are snapped onto neighbench's lattice
//! for the radius (docs/design.md contract 1) and the candidate must equal, bit for bit, the lists
//! of `d² <= h²` there; a candidate computed on the same snapped points with `<=` matches
//! exactly. With a tolerance of `K` ULPs the reference is `d² <= h²` in f64 on the points as
//! given, and a difference at a pair whose distance lies within `K` f32 ULPs of `h` is counted
//! as *boundary*, not as an error: a candidate that uses `<`, or rounds differently in f32,
//! passes there.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, InputError};
use crate::lattice::Lattice;
use crate::neighbours::{MAX_REPORTED_DIFFERENCES, NeighbourLists, SearchInput, sorted_difference};
use crate::solvers;

/// How candidate lists are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VerifyOptions {
    /// 0: lattice-snapped and exact; `K > 0`: f64 on the points as given, differences within
    /// `K` f32 ULPs of the radius reported as boundary.
    pub tolerance_ulps: u32,
    /// The finder that computes the reference (registry name); `None` for the default,
    /// `cpu-brute` up to 100,000 points and `cpu-grid` above.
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

/// A difference at a pair within the tolerance of the radius.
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
    /// Particles.
    pub particles: usize,
    /// The radius `h`.
    pub radius: f32,
    /// The tolerance used (0: lattice-snapped and exact).
    pub tolerance_ulps: u32,
    /// Ordered pairs the reference has.
    pub reference_pairs: u64,
    /// Ordered pairs the candidate has.
    pub candidate_pairs: u64,
    /// Reference pairs the candidate lacks, boundary pairs aside.
    pub missing: u64,
    /// Candidate pairs the reference lacks, boundary pairs aside.
    pub extra: u64,
    /// Differing pairs within the tolerance of the radius.
    pub boundary: u64,
    /// Particles with a difference that is not a boundary pair.
    pub differing_particles: u64,
    /// The first of them, by id, at most [`MAX_REPORTED_DIFFERENCES`].
    pub first_differences: Vec<CandidateDifference>,
    /// The first boundary pairs, at most [`MAX_REPORTED_DIFFERENCES`].
    pub first_boundary: Vec<BoundaryPair>,
}

impl Verification {
    /// True when every difference is a boundary pair (none, without a tolerance).
    pub fn passed(&self) -> bool {
        self.missing == 0 && self.extra == 0
    }

    /// True when the candidate equals the reference exactly.
    pub fn identical(&self) -> bool {
        self.passed() && self.boundary == 0
    }
}

/// Checks `candidate` (lists by id for `points`) against neighbench's exact predicate with
/// radius `radius`, lattice-snapped (see the module's documentation). Fails only on bad input:
/// points too wide for the lattice, or lists that are not lists of these points.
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
    radius: f32,
    candidate: &NeighbourLists,
) -> Result<Verification, Error> {
    verify_with(points, radius, candidate, VerifyOptions::default())
}

/// [`verify`] with options: a tolerance in ULPs of the radius.
pub fn verify_with(
    points: &[[f64; 3]],
    radius: f32,
    candidate: &NeighbourLists,
    options: VerifyOptions,
) -> Result<Verification, Error> {
    check_lists(candidate, points.len())?;
    let band = boundary_band(radius, options.tolerance_ulps);
    let reference = if options.tolerance_ulps == 0 {
        reference_lists(points, radius, options.reference)?
    } else {
        f64_reference(points, radius, band, options.reference)?
    };
    Ok(classify(points, radius, &reference, candidate, options))
}

/// Sorts the differences between `candidate` and `reference` (lists for `points`, already
/// checked) into errors and boundary pairs.
pub(crate) fn classify(
    points: &[[f64; 3]],
    radius: f32,
    reference: &NeighbourLists,
    candidate: &NeighbourLists,
    options: VerifyOptions,
) -> Verification {
    let band = boundary_band(radius, options.tolerance_ulps);
    let distance = |i: u32, j: u32| distance(points[i as usize], points[j as usize]);
    let near_radius = |d: f64| options.tolerance_ulps > 0 && (d - radius as f64).abs() <= band;
    let mut verification = Verification {
        particles: points.len(),
        radius,
        tolerance_ulps: options.tolerance_ulps,
        reference_pairs: reference.pairs(),
        candidate_pairs: candidate.pairs(),
        missing: 0,
        extra: 0,
        boundary: 0,
        differing_particles: 0,
        first_differences: Vec::new(),
        first_boundary: Vec::new(),
    };
    for i in 0..points.len() {
        let (expected, found) = (reference.neighbours(i), candidate.neighbours(i));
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
                    distance: distance(i as u32, j),
                };
                if near_radius(neighbour.distance) {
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

/// Refuses lists that are not lists of `particles` points: another count, an id out of range,
/// a particle listing itself, or an id listed twice.
pub(crate) fn check_lists(lists: &NeighbourLists, particles: usize) -> Result<(), InputError> {
    let source = "candidate lists";
    if lists.particles() != particles {
        return Err(InputError::new(
            source,
            "",
            format!(
                "cover {} particles, the points are {particles}",
                lists.particles()
            ),
        ));
    }
    let mut row = Vec::new();
    for i in 0..particles {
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

/// `K` f32 ULPs of `radius`, in metres.
fn boundary_band(radius: f32, ulps: u32) -> f64 {
    let ulp = f32::from_bits(radius.to_bits() + 1) as f64 - radius as f64;
    ulps as f64 * ulp
}

fn distance_squared(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    distance_squared(a, b).sqrt()
}

/// The exact lists of contract 1: the reference finder's, on `points` snapped onto the lattice
/// of `radius`.
fn reference_lists(
    points: &[[f64; 3]],
    radius: f32,
    reference: Option<&'static str>,
) -> Result<NeighbourLists, Error> {
    let (lattice, positions) = Lattice::anchor_points(radius, points, "points")?;
    let input = SearchInput::new(&positions, lattice, radius);
    crate::neighbours::refuse_too_many_pairs(&input, "radius")?;
    let name = reference.unwrap_or(solvers::default_reference(points.len()));
    let entry = solvers::named(name, "reference", "")?;
    let mut finder = (entry.create)().map_err(Error::Unavailable)?;
    finder.find(&input)
}

/// `d² <= h²` in f64 on the points as given: a lattice search with a radius wide enough to
/// hold every pair within `h + band` after snapping, then each pair decided in f64.
fn f64_reference(
    points: &[[f64; 3]],
    radius: f32,
    band: f64,
    reference: Option<&'static str>,
) -> Result<NeighbourLists, Error> {
    // The lattice of the wider radius has q <= r / 1024; snapping moves a distance by at most
    // √3 q < r / 256, which the widening covers.
    let wide = ((radius as f64 + band) * (1.0 + 1.0 / 256.0)) as f32;
    let candidates = reference_lists(points, wide, reference)?;
    let bound = (radius as f64) * (radius as f64);
    Ok(NeighbourLists::from_queries(points.len(), |i, out| {
        out.extend(
            candidates
                .neighbours(i)
                .iter()
                .filter(|&&j| distance_squared(points[i], points[j as usize]) <= bound),
        );
    }))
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
        }
    }
}

/// Reads candidate lists for `particles` points: a CSV of pairs `i,j` (an optional header
/// `i,j`; ordered or unordered pairs, detected) or CSR as JSON `{"offsets", "ids"}` (by the
/// extension `.json` or a leading `{`). Bad lists (an id out of range, a self pair, a repeated
/// pair, a value that is not an id) are refused naming the line or the JSON field.
pub fn read_lists(path: &Path, particles: usize) -> Result<(NeighbourLists, ListFormat), Error> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|error| InputError::new(&source, "", format!("cannot read: {error}")))?;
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
    particles: usize,
    source: &str,
) -> Result<NeighbourLists, InputError> {
    let file: CsrFile = crate::io::parse_json(text, source)?;
    let error = |field: String, message: String| InputError::new(source, field, message);
    if file.offsets.len() != particles + 1 {
        return Err(error(
            "offsets".into(),
            format!(
                "has {} entries; {particles} points need {}",
                file.offsets.len(),
                particles + 1
            ),
        ));
    }
    if file.offsets[0] != 0 {
        return Err(error("offsets[0]".into(), "must be 0".into()));
    }
    if file.ids.len() > u32::MAX as usize {
        return Err(error(
            "ids".into(),
            format!(
                "holds {} ids, more than 32-bit offsets allow",
                file.ids.len()
            ),
        ));
    }
    for k in 1..file.offsets.len() {
        if file.offsets[k] < file.offsets[k - 1] {
            return Err(error(
                format!("offsets[{k}]"),
                format!("{} is less than the offset before it", file.offsets[k]),
            ));
        }
    }
    let last = *file.offsets.last().unwrap();
    if last != file.ids.len() as u64 {
        return Err(error(
            format!("offsets[{particles}]"),
            format!("is {last}, but ids holds {} entries", file.ids.len()),
        ));
    }
    let mut rows = Vec::with_capacity(particles);
    for i in 0..particles {
        let (start, end) = (file.offsets[i] as usize, file.offsets[i + 1] as usize);
        let mut row: Vec<(u32, usize)> = Vec::with_capacity(end - start);
        for k in start..end {
            let j = file.ids[k];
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
    particles: usize,
    source: &str,
) -> Result<(NeighbourLists, ListFormat), InputError> {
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
    pairs.sort_unstable();
    if let Some(w) = pairs
        .windows(2)
        .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
    {
        let (a, b) = (w[0].2.min(w[1].2), w[0].2.max(w[1].2));
        return Err(error(
            b,
            format!("the pair ({}, {}) repeats line {a}", w[0].0, w[0].1),
        ));
    }
    let reverse_of = |&(i, j, _): &(u32, u32, usize)| {
        pairs
            .binary_search_by(|&(a, b, _)| (a, b).cmp(&(j, i)))
            .ok()
            .map(|k| pairs[k].2)
    };
    let mutual = pairs.iter().filter(|p| reverse_of(p).is_some()).count();
    // Every pair (or most) listed both ways: ordered pairs, the rest show as missing. Few or
    // none: unordered pairs, where a pair listed both ways is listed twice.
    let ordered = mutual > 0 && 2 * mutual >= pairs.len();
    if !ordered && let Some(pair) = pairs.iter().find(|p| reverse_of(p).is_some()) {
        let other = reverse_of(pair).unwrap();
        return Err(error(
            pair.2.max(other),
            format!(
                "the pair ({}, {}) also appears reversed on line {}; a file of unordered pairs lists each pair once",
                pair.0,
                pair.1,
                pair.2.min(other)
            ),
        ));
    }
    let mut rows = vec![Vec::new(); particles];
    for &(i, j, _) in &pairs {
        rows[i as usize].push(j);
        if !ordered {
            rows[j as usize].push(i);
        }
    }
    let format = if ordered {
        ListFormat::CsvOrderedPairs
    } else {
        ListFormat::CsvUnorderedPairs
    };
    Ok((NeighbourLists::from_unsorted(rows), format))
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
    fn ties_are_boundary_pairs_under_a_tolerance() {
        // Three points on a line, 1 apart: with h = 1 both pairs are ties (d == h).
        let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let strict = NeighbourLists::from_unsorted(vec![vec![], vec![], vec![]]);
        let exact = verify(&points, 1.0, &strict).unwrap();
        assert!(!exact.passed());
        assert_eq!((exact.missing, exact.boundary), (4, 0));
        assert_eq!(exact.first_differences[0].missing[0].distance, 1.0);
        let tolerant = verify_with(
            &points,
            1.0,
            &strict,
            VerifyOptions {
                tolerance_ulps: 1,
                reference: None,
            },
        )
        .unwrap();
        assert!(tolerant.passed() && !tolerant.identical());
        assert_eq!((tolerant.missing, tolerant.boundary), (0, 4));
        let inclusive = NeighbourLists::from_unsorted(vec![vec![1], vec![0, 2], vec![1]]);
        assert!(verify(&points, 1.0, &inclusive).unwrap().identical());
    }
}
