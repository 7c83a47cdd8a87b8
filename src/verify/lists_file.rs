//! Candidate lists from the files other codes dump: pairs as CSV or `.npy` (ordered or
//! unordered, detected), CSR as JSON or `.npz`, and LAMMPS's dump local of pairs of atom ids,
//! mapped onto points through the atom ids of the points' own LAMMPS dump. Every reader checks ids and repeats, naming
//! the line, row or field; lists of two point sets have a row for each searching point
//! ([`ListShape`]). Lists in which every searching particle lists itself, as scipy's
//! `query_ball_point` and SPH codes whose density sum runs over the list write them, are read
//! with those entries dropped, and say so ([`ReadLists::listed_self`]); lists in which only
//! some particles list themselves are refused.

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, InputError};
use crate::neighbours::NeighbourLists;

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
    /// A LAMMPS dump local of pairs of atom ids, each ordered pair once.
    LammpsOrderedPairs,
    /// A LAMMPS dump local of pairs of atom ids, each unordered pair once (a half neighbour
    /// list, as `compute property/local patom1 patom2` dumps it).
    LammpsUnorderedPairs,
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
            ListFormat::LammpsOrderedPairs => {
                "LAMMPS dump local of pairs of atom ids, each ordered pair once"
            }
            ListFormat::LammpsUnorderedPairs => {
                "LAMMPS dump local of pairs of atom ids, each unordered pair once (the reverse implied)"
            }
        }
    }
}

/// Candidate lists as read from another code's output.
#[derive(Debug, Clone)]
pub struct ReadLists {
    /// The lists, no particle among its own neighbours.
    pub lists: NeighbourLists,
    /// How the input held them.
    pub format: ListFormat,
    /// Whether every searching particle listed itself, once: those entries were dropped.
    pub listed_self: bool,
}

/// The rule for lists that name a particle among its own neighbours: where all `searching`
/// particles do (`listing_self` of them), the entries are a convention, dropped (`true`);
/// where none does, there are none (`false`); where only some do, the lists are refused at the
/// first such entry, `first` (its place and particle).
fn self_entries(
    listing_self: usize,
    searching: usize,
    first: Option<(String, u32)>,
    source: &str,
) -> Result<bool, InputError> {
    match first {
        None => Ok(false),
        Some(_) if listing_self == searching => Ok(true),
        Some((place, i)) => Err(InputError::new(
            source,
            place,
            format!(
                "particle {i} lists itself, as {listing_self} of the {searching} searching particles do: lists name every particle itself (as scipy's query_ball_point does; those entries are dropped) or none"
            ),
        )),
    }
}

/// Why an id at or beyond `particles` is refused, with a hint where it is exactly `particles`:
/// the one id a file counting from 1 (as Julia, MATLAB, Fortran and LAMMPS write ids) has too
/// many.
fn out_of_range(id: i128, particles: usize) -> String {
    let hint = if id == particles as i128 {
        "; ids count from 0, so lists that count from 1 hold ids one too high"
    } else {
        ""
    };
    format!(
        "id {id} is out of range: the points are {particles} (ids 0 to {}){hint}",
        particles.saturating_sub(1)
    )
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
/// extension `.json` or a leading `{`). Bad lists (an id out of range, a repeated pair, a
/// value that is not an id, a particle listing itself where others do not) are refused naming
/// the line or the JSON field.
pub fn read_lists(path: &Path, particles: impl Into<ListShape>) -> Result<ReadLists, Error> {
    read_lists_of_atoms(path, particles, None)
}

/// Reads candidate lists as [`read_lists`] does, and also a LAMMPS dump local of pairs of atom
/// ids (`compute property/local patom1 patom2`), whose ids are mapped onto points through
/// `atom_ids`, each point's atom id (as [`crate::points::read_points_and_ids`] reads them from
/// a LAMMPS dump of atoms). Without them such a file is refused, naming what maps its ids.
pub fn read_lists_of_atoms(
    path: &Path,
    particles: impl Into<ListShape>,
    atom_ids: Option<&[u64]>,
) -> Result<ReadLists, Error> {
    let particles = particles.into();
    let source = path.display().to_string();
    // A gzip file (`pairs.csv.gz`, as numpy.savetxt writes it) is read as what its name
    // without `.gz` says.
    let (bytes, named) = crate::io::read_input(path, &source)?;
    let path = named.as_path();
    if crate::io::is_lammps_dump(&bytes) {
        let text = std::str::from_utf8(&bytes).map_err(|error| {
            InputError::new(
                &source,
                format!("byte {}", error.valid_up_to()),
                "is not UTF-8 text; a LAMMPS dump must be",
            )
        })?;
        return Ok(parse_lammps_pairs(text, particles, atom_ids, &source)?);
    }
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
        Ok(parse_csr_json(text, particles, &source)?)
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
) -> Result<ReadLists, InputError> {
    let file: CsrFile = crate::io::parse_json_object(text, source)?;
    let (lists, listed_self) = lists_from_csr(&file.offsets, &file.ids, particles, source)?;
    Ok(ReadLists {
        lists,
        format: ListFormat::CsrJson,
        listed_self,
    })
}

/// Checked CSR lists for `particles` points from `offsets` (`particles + 1` of them, from 0,
/// never falling) and `ids` (in range, no repeat within a list, each particle itself in every
/// list or in none); returns the lists and whether every list held its
/// particle (dropped). An error names the entry (`offsets[3]`, `ids[17]`) of `source`.
pub fn lists_from_csr(
    offsets: &[u64],
    ids: &[u64],
    shape: impl Into<ListShape>,
    source: &str,
) -> Result<(NeighbourLists, bool), InputError> {
    let shape = shape.into();
    with_second_set_hint(csr_lists(offsets, ids, shape, source), shape, || {
        ids.par_iter().copied().max()
    })
}

/// [`lists_from_csr`] but for the hint of [`with_second_set_hint`].
fn csr_lists(
    offsets: &[u64],
    ids: &[u64],
    shape: ListShape,
    source: &str,
) -> Result<(NeighbourLists, bool), InputError> {
    let ListShape {
        searching,
        particles,
    } = shape;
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
    let (mut listing_self, mut first_self) = (0usize, None);
    for i in 0..searching {
        let (start, end) = (offsets[i] as usize, offsets[i + 1] as usize);
        let mut row: Vec<(u32, usize)> = Vec::with_capacity(end - start);
        let mut self_entry = None;
        for (k, &j) in ids.iter().enumerate().take(end).skip(start) {
            let field = format!("ids[{k}]");
            if j >= particles as u64 {
                return Err(error(
                    field,
                    format!("particle {i}: {}", out_of_range(j as i128, particles)),
                ));
            }
            if j == i as u64 {
                if let Some(before) = self_entry {
                    return Err(error(
                        field,
                        format!("particle {i} lists itself twice (ids[{before}] too)"),
                    ));
                }
                self_entry = Some(k);
                first_self = first_self.or(Some((field, i as u32)));
                continue;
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
        listing_self += self_entry.is_some() as usize;
        rows.push(row.into_iter().map(|(j, _)| j).collect());
    }
    let listed_self = self_entries(listing_self, searching, first_self, source)?;
    Ok((NeighbourLists::from_unsorted(rows), listed_self))
}

/// Where a CSV of pairs keeps its ids: how its fields are separated, how many a row has, and
/// the columns of `i` and `j`.
struct PairColumns {
    separator: crate::points::Separator,
    width: usize,
    i: usize,
    j: usize,
}

impl PairColumns {
    /// The columns of a file whose first row (not blank, not a comment) is `line`, number
    /// `number`: a header if none of its fields is a number (two columns, or columns named `i`
    /// and `j` among others), else the first row of two bare columns (a row with a bad id among
    /// good ones is a row, and its bad id is named). Returns them and whether `line` was a
    /// header.
    fn of_first(line: &str, number: usize, source: &str) -> Result<(Self, bool), InputError> {
        let separator = crate::points::Separator::of_header(line);
        let fields = separator.fields(line);
        let width = fields.len();
        let header = fields.iter().all(|field| field.parse::<f64>().is_err());
        let named = |name: &str| {
            fields
                .iter()
                .position(|field| field.eq_ignore_ascii_case(name))
        };
        let columns = match (header, width, named("i"), named("j")) {
            (_, 2, None, None) | (false, 2, _, _) => Ok((0, 1)),
            (true, _, Some(i), Some(j)) => Ok((i, j)),
            (true, _, _, _) => Err(format!(
                "the header names {width} columns but not both `i` and `j`, the ids of each pair"
            )),
            (false, _, _, _) => Err(
                "expected a pair `i,j`; with more columns, a header naming `i` and `j` picks them"
                    .to_string(),
            ),
        }
        .map_err(|message| {
            InputError::new(
                source,
                format!("line {number}"),
                format!("{message}: `{line}`"),
            )
        })?;
        let columns = PairColumns {
            separator,
            width,
            i: columns.0,
            j: columns.1,
        };
        Ok((columns, header))
    }
}

/// A particle id as a CSV writes it: an integer, or a float of integer value as
/// `numpy.savetxt` writes one by default (`1.530000000000000000e+02`).
fn text_id(value: &str) -> Option<u64> {
    if let Ok(id) = value.parse::<u64>() {
        return Some(id);
    }
    let float: f64 = value.parse().ok()?;
    let exact = float >= 0.0 && float.fract() == 0.0 && float < (1u64 << 53) as f64;
    exact.then_some(float as u64)
}

/// Parses a CSV of pairs for `particles` points; `source` names the file in errors. Its rows
/// are pairs `i,j`, separated by commas, semicolons, tabs or spaces (the first row's), after an
/// optional header: two columns, or more with two named `i` and `j` (a distance beside them,
/// say). Lines starting with `#` are comments; ids may be written as floats of integer value.
pub fn parse_pairs_csv(
    text: &str,
    shape: impl Into<ListShape>,
    source: &str,
) -> Result<ReadLists, InputError> {
    let shape = shape.into();
    let particles = shape.particles;
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    // The pairs as keys, and the line of each.
    let mut pairs: Vec<u64> = Vec::new();
    let mut lines: Vec<usize> = Vec::new();
    let mut columns: Option<PairColumns> = None;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let line = crate::points::Separator::trim_line(line);
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let layout = match &columns {
            Some(layout) => layout,
            None => {
                let (layout, header) = PairColumns::of_first(line, number, source)?;
                let layout = columns.insert(layout);
                if header {
                    continue;
                }
                layout
            }
        };
        let values = layout.separator.fields(line);
        if values.len() != layout.width {
            let expected = if layout.width == 2 {
                "a pair `i,j`".to_string()
            } else {
                format!("{} values as the header names", layout.width)
            };
            return Err(error(
                number,
                format!(
                    "expected {expected}, got `{line}`: split at {} as the first line is, it has {}",
                    layout.separator.name(),
                    match values.len() {
                        1 => "1 field".to_string(),
                        n => format!("{n} fields"),
                    }
                ),
            ));
        }
        let mut ids = [0u32; 2];
        for (k, value) in [values[layout.i], values[layout.j]].iter().enumerate() {
            let id = text_id(value).ok_or_else(|| {
                error(
                    number,
                    format!(
                        "`{value}` is not a particle id (0 to {})",
                        particles.saturating_sub(1)
                    ),
                )
            })?;
            if id >= particles as u64 {
                return Err(error(number, out_of_range(id as i128, particles)));
            }
            ids[k] = id as u32;
        }
        pairs.push(pair_key(ids[0], ids[1]));
        lines.push(number);
    }
    let read = lists_from_pairs(pairs, shape, source, |k| format!("line {}", lines[k]))?;
    Ok(ReadLists {
        lists: read.lists,
        format: if read.ordered {
            ListFormat::CsvOrderedPairs
        } else {
            ListFormat::CsvUnorderedPairs
        },
        listed_self: read.listed_self,
    })
}

/// The columns of a dump local's pair of atom ids: `c_NAME[1]` and `c_NAME[2]` of the first
/// compute that has both (`compute NAME all property/local patom1 patom2`), or else the only
/// two columns besides `index`.
fn lammps_pair_columns(columns: &[&str]) -> Option<(usize, usize)> {
    let second_of = |name: &str| {
        let compute = name.strip_suffix("[1]")?;
        let wanted = format!("{compute}[2]");
        columns.iter().position(|&column| column == wanted)
    };
    if let Some(pair) = columns
        .iter()
        .enumerate()
        .find_map(|(i, name)| Some((i, second_of(name)?)))
    {
        return Some(pair);
    }
    let others: Vec<usize> = (0..columns.len())
        .filter(|&k| columns[k] != "index")
        .collect();
    match others[..] {
        [i, j] => Some((i, j)),
        _ => None,
    }
}

/// Parses a LAMMPS dump local of pairs of atom ids for the points of `shape`, whose atom ids
/// are `atom_ids` (each point's); `source` names the file in errors.
pub fn parse_lammps_pairs(
    text: &str,
    shape: impl Into<ListShape>,
    atom_ids: Option<&[u64]>,
    source: &str,
) -> Result<ReadLists, InputError> {
    let shape = shape.into();
    let frame = crate::io::parse_dump(text, source)?;
    if frame.kind == crate::io::DumpKind::Atoms {
        return Err(InputError::new(
            source,
            "",
            "is a LAMMPS dump of atoms, which are points (--points): the lists are a dump local of compute property/local patom1 patom2",
        ));
    }
    let Some((i, j)) = lammps_pair_columns(&frame.columns) else {
        return Err(InputError::new(
            source,
            "",
            format!(
                "its entries have the columns {}: the pairs are the columns c_NAME[1] and c_NAME[2] of compute NAME all property/local patom1 patom2",
                frame.columns.join(" ")
            ),
        ));
    };
    let Some(atom_ids) = atom_ids else {
        return Err(InputError::new(
            source,
            "",
            "names atoms by their LAMMPS ids: give the points as the LAMMPS dump of the same step, with an id column, which maps ids onto points (with --against, both sets so, their ids distinct)",
        ));
    };
    if atom_ids.len() != shape.particles {
        return Err(InputError::new(
            source,
            "",
            format!(
                "{} atom ids for {} points: every point needs its atom id",
                atom_ids.len(),
                shape.particles
            ),
        ));
    }
    // Each atom id with its point, sorted by id, for a binary search.
    let mut by_id: Vec<(u64, u32)> = atom_ids
        .iter()
        .enumerate()
        .map(|(point, &id)| (id, point as u32))
        .collect();
    by_id.sort_unstable();
    let (lowest, highest) = (by_id[0].0, by_id[by_id.len() - 1].0);
    let mut pairs = Vec::with_capacity(frame.rows.len());
    for (line, fields) in &frame.rows {
        let mut points = [0u32; 2];
        for (point, value) in points.iter_mut().zip([fields[i], fields[j]]) {
            let found = value.parse::<u64>().ok().and_then(|id| {
                by_id
                    .binary_search_by_key(&id, |&(atom, _)| atom)
                    .ok()
                    .map(|k| by_id[k].1)
            });
            *point = found.ok_or_else(|| {
                InputError::new(
                    source,
                    format!("line {line}"),
                    format!(
                        "`{value}` is not the id of an atom of the points (their ids run from {lowest} to {highest})"
                    ),
                )
            })?;
        }
        pairs.push(pair_key(points[0], points[1]));
    }
    let lines: Vec<usize> = frame.rows.iter().map(|(line, _)| *line).collect();
    let read = lists_from_pairs(pairs, shape, source, |k| format!("line {}", lines[k]))?;
    Ok(ReadLists {
        lists: read.lists,
        format: if read.ordered {
            ListFormat::LammpsOrderedPairs
        } else {
            ListFormat::LammpsUnorderedPairs
        },
        listed_self: read.listed_self,
    })
}

/// Lists read from pairs.
#[derive(Debug)]
pub struct PairLists {
    /// The lists, no particle among its own neighbours.
    pub lists: NeighbourLists,
    /// Whether each ordered pair was given (else each unordered pair once, the reverse implied).
    pub ordered: bool,
    /// Whether every searching particle was paired with itself, once: those pairs were dropped.
    pub listed_self: bool,
}

/// A pair `(i, j)` as one sortable key: `i` in the high 32 bits, `j` in the low.
fn pair_key(i: u32, j: u32) -> u64 {
    (i as u64) << 32 | j as u64
}

/// The pair of a [`pair_key`].
fn key_pair(key: u64) -> (u32, u32) {
    ((key >> 32) as u32, key as u32)
}

/// The lists of checked pairs of `particles` points, as [`pair_key`]s in the file's order
/// (ids in range): ordered pairs where (nearly) every pair is listed both ways, else unordered
/// pairs with the reverse implied. Self pairs `(i, i)` are dropped where every searching point
/// has one, and refused where only some do ([`self_entries`]). A repeated pair, or an
/// unordered file listing a pair both ways, is refused naming its place (a line, a row) as
/// `name_place` writes it for a pair's index in the file.
///
/// The keys are sorted in parallel, and every check is a walk or a merge of sorted keys; the
/// places are looked up in the file's order only for the pair an error names.
fn lists_from_pairs(
    keys: Vec<u64>,
    shape: ListShape,
    source: &str,
    name_place: impl Fn(usize) -> String,
) -> Result<PairLists, InputError> {
    // The largest id, read only for the hint of a refusal.
    with_second_set_hint(pair_lists(&keys, shape, source, name_place), shape, || {
        keys.par_iter()
            .map(|&key| {
                let (i, j) = key_pair(key);
                i.max(j) as u64
            })
            .max()
    })
}

/// Where lists of two point sets are refused and name no point of the second set (`largest`
/// gives their largest id, below the first set's count), the error says how the second set's ids
/// are numbered: lists that number each set from 0 (as CompactNSearch's point sets do) put
/// the second set's points on the first set's ids, and then read as self pairs or repeats.
fn with_second_set_hint<T>(
    result: Result<T, InputError>,
    shape: ListShape,
    largest: impl FnOnce() -> Option<u64>,
) -> Result<T, InputError> {
    result.map_err(|mut error| {
        if shape.particles > shape.searching
            && largest().is_some_and(|id| id < shape.searching as u64)
        {
            error.message.push_str(&format!(
                "; no list names a point of the second set (ids {} to {}): its ids follow those of the first, so lists that number each set from 0 need {} added to each id of the second set",
                shape.searching,
                shape.particles - 1,
                shape.searching
            ));
        }
        error
    })
}

/// [`lists_from_pairs`] but for the hint of [`with_second_set_hint`].
fn pair_lists(
    keys: &[u64],
    shape: ListShape,
    source: &str,
    name_place: impl Fn(usize) -> String,
) -> Result<PairLists, InputError> {
    let searching = shape.searching as u32;
    let error = |place: usize, message: String| InputError::new(source, name_place(place), message);
    // The index in the file of the `nth` pair equal to `key` (there is one, or two for a
    // repeat): the place an error names.
    let place_of = |key: u64, nth: usize| {
        keys.iter()
            .enumerate()
            .filter(|&(_, &k)| k == key)
            .nth(nth)
            .map(|(index, _)| index)
            .expect("the key is one of the file's pairs")
    };
    let mut sorted = keys.to_vec();
    sorted.par_sort_unstable();
    if let Some(k) = (1..sorted.len())
        .into_par_iter()
        .find_first(|&k| sorted[k - 1] == sorted[k])
    {
        let (i, j) = key_pair(sorted[k]);
        return Err(error(
            place_of(sorted[k], 1),
            format!(
                "the pair ({i}, {j}) repeats {}",
                name_place(place_of(sorted[k], 0))
            ),
        ));
    }
    // Self pairs: none repeats (checked above), so all searching points have one where as
    // many are found.
    let is_self = |key: &u64| {
        let (i, j) = key_pair(*key);
        i == j
    };
    let listing_self = sorted.par_iter().filter(|key| is_self(key)).count();
    let listed_self = if listing_self == 0 {
        false
    } else {
        if let Some(place) = keys
            .iter()
            .position(|key| is_self(key) && key_pair(*key).0 >= searching)
        {
            let i = key_pair(keys[place]).0;
            return Err(error(
                place,
                format!(
                    "a self pair ({i}, {i}) of point {i}, which is of the second set and does not search (ids from {searching})"
                ),
            ));
        }
        let first = keys.iter().position(is_self).expect("a self pair");
        let i = key_pair(keys[first]).0;
        let listed = self_entries(
            listing_self,
            shape.searching,
            Some((name_place(first), i)),
            source,
        )?;
        sorted.retain(|key| !is_self(key));
        listed
    };
    let reverse = |key: u64| {
        let (i, j) = key_pair(key);
        pair_key(j, i)
    };
    // Only pairs of two searching points can be listed both ways.
    let both_search = |key: u64| {
        let (i, j) = key_pair(key);
        i < searching && j < searching
    };
    // Every pair reversed, sorted: the pairs listed both ways are those in both, found by one
    // merge, where a search of each pair's reverse would miss the cache at every pair.
    let mut reversed: Vec<u64> = sorted.par_iter().map(|&key| reverse(key)).collect();
    reversed.par_sort_unstable();
    let (mut mutual, mut first_mutual) = (0usize, None);
    let (mut a, mut b) = (0, 0);
    while a < sorted.len() && b < reversed.len() {
        match sorted[a].cmp(&reversed[b]) {
            std::cmp::Ordering::Less => a += 1,
            std::cmp::Ordering::Greater => b += 1,
            std::cmp::Ordering::Equal => {
                first_mutual = first_mutual.or(Some(sorted[a]));
                mutual += both_search(sorted[a]) as usize;
                a += 1;
                b += 1;
            }
        }
    }
    let within = sorted.par_iter().filter(|&&key| both_search(key)).count();
    // Every pair (or most) listed both ways: ordered pairs, the rest show as missing. Few or
    // none: unordered pairs, where a pair listed both ways is listed twice.
    let ordered = mutual > 0 && 2 * mutual >= within;
    if !ordered && let Some(key) = first_mutual {
        let (i, j) = key_pair(key);
        let (here, there) = (place_of(key, 0), place_of(reverse(key), 0));
        return Err(error(
            here.max(there),
            format!(
                "the pair ({i}, {j}) also appears reversed on {}; a file of unordered pairs lists each pair once",
                name_place(here.min(there))
            ),
        ));
    }
    if let Some(&key) = sorted.par_iter().find_first(|&&key| {
        let (i, j) = key_pair(key);
        i >= searching && (ordered || j >= searching)
    }) {
        let i = key_pair(key).0;
        return Err(error(
            place_of(key, 0),
            format!(
                "lists a neighbour of point {i}, which is of the second set and does not search (ids from {searching})"
            ),
        ));
    }
    if !ordered {
        // Each unordered pair in the list of each of its searching points: the pairs and
        // their reverses (none in both, as checked above) merged, each kept where it is a
        // searching point's.
        let searches = |key: &&u64| key_pair(**key).0 < searching;
        let mut merged = Vec::with_capacity(2 * sorted.len());
        let mut forward = sorted.iter().filter(searches).peekable();
        let mut backward = reversed.iter().filter(searches).peekable();
        while let (Some(&&f), Some(&&r)) = (forward.peek(), backward.peek()) {
            if f < r {
                merged.push(f);
                forward.next();
            } else {
                merged.push(r);
                backward.next();
            }
        }
        merged.extend(forward);
        merged.extend(backward);
        sorted = merged;
    }
    drop(reversed);
    // The whole file is too long, not one place in it.
    let total = u32::try_from(sorted.len()).map_err(|_| {
        InputError::new(
            source,
            "",
            format!(
                "{} ordered pairs are more than the {} that 32-bit list offsets hold",
                sorted.len(),
                u32::MAX
            ),
        )
    })?;
    let offsets: Vec<u32> = row_starts(&sorted, shape.searching)
        .into_iter()
        .map(|start| start as u32)
        .collect();
    debug_assert_eq!(offsets.last(), Some(&total));
    let ids = sorted.par_iter().map(|&key| key_pair(key).1).collect();
    Ok(PairLists {
        lists: NeighbourLists { offsets, ids },
        ordered,
        listed_self,
    })
}

/// Where each row of `sorted` keys begins: `rows + 1` entries, row `i` the keys with `i` in
/// their high half, `starts[i]..starts[i + 1]` (every key's row is below `rows`).
fn row_starts(sorted: &[u64], rows: usize) -> Vec<usize> {
    let mut starts = vec![0usize; rows + 1];
    for &key in sorted {
        starts[key_pair(key).0 as usize + 1] += 1;
    }
    for row in 0..rows {
        starts[row + 1] += starts[row];
    }
    starts
}

/// Parses a `.npy` array of pairs, shape (M, 2) of integer ids, for `particles` points; each
/// row is a pair, ordered or unordered as in a CSV of pairs.
pub fn parse_pairs_npy(
    bytes: &[u8],
    particles: impl Into<ListShape>,
    source: &str,
) -> Result<ReadLists, InputError> {
    pairs_of_array(
        &crate::io::parse_npy(bytes, source)?,
        particles.into(),
        source,
    )
}

/// Ids stored as floats (`np.save` of what `numpy.loadtxt` read): each a whole number below
/// 2^53, which an f64 holds exactly, or an error naming the row.
fn whole_ids(values: &[f64], source: &str) -> Result<Vec<i64>, InputError> {
    values
        .iter()
        .enumerate()
        .map(|(k, &value)| {
            let whole = value.is_finite() && value.fract() == 0.0 && value.abs() < 2f64.powi(53);
            if whole {
                Ok(value as i64)
            } else {
                Err(InputError::new(
                    source,
                    format!("row {}", k / 2),
                    format!("`{value:?}` is not a particle id: ids are whole numbers"),
                ))
            }
        })
        .collect()
}

/// The lists of an array of pairs of shape (M, 2) (from a `.npy` or a `.npz`).
fn pairs_of_array(
    array: &crate::io::NpyArray,
    particles: ListShape,
    source: &str,
) -> Result<ReadLists, InputError> {
    let rows = array.rows_of(
        2,
        "pairs must have the shape (M, 2), one row i, j each",
        source,
    )?;
    let whole;
    let values = match &array.values {
        crate::io::NpyValues::Integer(values) => values,
        // Floats of whole values, as numpy.loadtxt reads ids and np.save then writes them.
        crate::io::NpyValues::Float(floats) => {
            whole = whole_ids(&floats[..2 * rows], source)?;
            &whole
        }
    };
    let read = lists_from_pair_ids(&values[..2 * rows], particles, source)?;
    Ok(ReadLists {
        lists: read.lists,
        format: if read.ordered {
            ListFormat::NpyOrderedPairs
        } else {
            ListFormat::NpyUnorderedPairs
        },
        listed_self: read.listed_self,
    })
}

/// Parses a `.npz` archive of lists: CSR as the arrays `offsets` and `ids`
/// (`numpy.savez(file, offsets=..., ids=...)`, compressed or not), or one array of pairs of
/// shape (M, 2), read as a `.npy` of pairs is.
pub fn parse_lists_npz(
    bytes: &[u8],
    particles: impl Into<ListShape>,
    source: &str,
) -> Result<ReadLists, InputError> {
    let arrays = crate::io::parse_npz(bytes, source)?;
    let named = |name: &str| arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a);
    let ids_of = |array: &crate::io::NpyArray, name: &str| -> Result<Vec<u64>, InputError> {
        let field = |message: String| InputError::new(source, name, message);
        array.refuse_structured("CSR arrays are plain 1-D integer arrays", source)?;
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
            let (lists, listed_self) = lists_from_csr(&offsets, &ids, particles, source)?;
            Ok(ReadLists {
                lists,
                format: ListFormat::NpzCsr,
                listed_self,
            })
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
/// pairs. An error names the row.
pub fn lists_from_pair_ids(
    values: &[i64],
    shape: impl Into<ListShape>,
    source: &str,
) -> Result<PairLists, InputError> {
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
        let place = || format!("row {row}");
        let mut ids = [0u32; 2];
        for (id, &value) in ids.iter_mut().zip(pair) {
            if value < 0 || value >= particles as i64 {
                return Err(InputError::new(
                    source,
                    place(),
                    out_of_range(value as i128, particles),
                ));
            }
            *id = value as u32;
        }
        pairs.push(pair_key(ids[0], ids[1]));
    }
    lists_from_pairs(pairs, shape, source, |row| format!("row {row}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dump local of `rows` under the entries' `columns`.
    fn local_dump(columns: &str, rows: &str) -> String {
        format!(
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n{}\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ENTRIES {columns}\n{rows}",
            rows.lines().count()
        )
    }

    #[test]
    fn float_pairs_of_whole_values_are_ids_as_numpy_loadtxt_reads_them() {
        use crate::io::{NpyValues, write_npy_bytes};
        let floats = |values: &[f64]| {
            write_npy_bytes(&[values.len() / 2, 2], &NpyValues::Float(values.to_vec()))
        };
        let read = parse_pairs_npy(&floats(&[0.0, 1.0, 2.0, 1.0]), 3, "p.npy").unwrap();
        assert_eq!(read.format, ListFormat::NpyUnorderedPairs);
        assert_eq!(read.lists.neighbours(1), &[0, 2]);
        for (values, words) in [
            (
                &[0.0, 1.0, 2.0, 1.5][..],
                "row 1: `1.5` is not a particle id",
            ),
            (&[0.0, f64::NAN], "row 0: `NaN`"),
            (&[0.0, 1e300], "row 0: `1e300`"),
            (&[0.0, -1.0], "id -1 is out of range"),
        ] {
            let error = parse_pairs_npy(&floats(values), 3, "p.npy").unwrap_err();
            assert!(error.to_string().contains(words), "{values:?}: {error}");
        }
    }

    #[test]
    fn lammps_pairs_map_atom_ids_onto_points() {
        // Points 0, 1, 2 are atoms 10, 20, 35.
        let ids = [10, 20, 35];
        let read = parse_lammps_pairs(
            &local_dump("c_p[1] c_p[2]", "35 10 \n20 10 \n"),
            3,
            Some(&ids),
            "d",
        )
        .unwrap();
        assert_eq!(read.format, ListFormat::LammpsUnorderedPairs);
        assert_eq!(read.lists.neighbours(0), &[1, 2]);
        assert_eq!(read.lists.neighbours(2), &[0]);
        // The compute's two columns among others, or the only two besides `index`.
        for (columns, rows) in [
            ("index c_d c_p[1] c_p[2]", "1 0.5 10 20\n2 0.5 20 10\n"),
            ("index c_a c_b", "1 10 20\n2 20 10\n"),
        ] {
            let read = parse_lammps_pairs(&local_dump(columns, rows), 3, Some(&ids), "d").unwrap();
            assert_eq!(read.format, ListFormat::LammpsOrderedPairs, "{columns}");
            assert_eq!(read.lists.neighbours(0), &[1], "{columns}");
        }
        let cases = [
            (
                local_dump("c_a c_b c_c", "10 20 1\n"),
                Some(&ids[..]),
                "",
                "the columns c_a c_b c_c",
            ),
            (
                local_dump("c_p[1] c_p[2]", "10 21\n"),
                Some(&ids[..]),
                "line 10",
                "`21` is not the id of an atom",
            ),
            (
                local_dump("c_p[1] c_p[2]", "10 -1\n"),
                Some(&ids[..]),
                "line 10",
                "run from 10 to 35",
            ),
            (
                local_dump("c_p[1] c_p[2]", "10 20\n"),
                None,
                "",
                "names atoms by their LAMMPS ids",
            ),
            (
                local_dump("c_p[1] c_p[2]", "10 20\n"),
                Some(&ids[..2]),
                "",
                "2 atom ids for 3 points",
            ),
            (
                local_dump("c_p[1] c_p[2]", "10 20\n20 10\n10 20\n"),
                Some(&ids[..]),
                "line 12",
                "repeats line 10",
            ),
            (
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n0\nITEM: ATOMS id x y z\n".into(),
                Some(&ids[..]),
                "",
                "dump of atoms",
            ),
        ];
        for (text, atom_ids, field, words) in cases {
            let error = parse_lammps_pairs(&text, 3, atom_ids, "d").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
    }

    #[test]
    fn pairs_are_read_as_ordered_or_unordered() {
        let ReadLists { lists, format, .. } =
            parse_pairs_csv("i,j\n0,1\n1,0\n1,2\n2,1\n", 3, "p").unwrap();
        assert_eq!(format, ListFormat::CsvOrderedPairs);
        assert_eq!(lists.neighbours(1), &[0, 2]);
        let ReadLists { lists, format, .. } = parse_pairs_csv("0,1\n2,1\n", 3, "p").unwrap();
        assert_eq!(format, ListFormat::CsvUnorderedPairs);
        assert_eq!(lists.neighbours(1), &[0, 2]);
        // As other codes and numpy.savetxt write them: the same unordered pairs.
        for text in [
            "# from a search\ni,j,distance\n0,1,0.25\n2,1,0.5\n",
            "d;J;I\n0.25;1;0\n0.5;1;2\n",
            "source,target\n0,1\n2,1\n",
            "0 1\n# a comment\n2 1\n",
            "0.000000000000000000e+00\t1.000000000000000000e+00\n2.0\t1.0\n",
            // pandas' to_csv(): the index column first, unnamed; with sep="\t" too.
            ",i,j\n0,0,1\n1,2,1\n",
            "\ti\tj\n0\t0\t1\n1\t2\t1\n",
        ] {
            let ReadLists { lists, format, .. } = parse_pairs_csv(text, 3, "p").unwrap();
            assert_eq!(format, ListFormat::CsvUnorderedPairs, "{text:?}");
            assert_eq!(lists.neighbours(1), &[0, 2], "{text:?}");
            assert_eq!(lists.neighbours(0), &[1], "{text:?}");
        }
        let mixed = parse_pairs_csv("0,1\n1,0\n0,2\n1,2\n2,3\n", 4, "p").unwrap_err();
        assert_eq!(mixed.field, "line 2");
        assert!(mixed.message.contains("unordered"), "{mixed}");
    }

    #[test]
    fn bad_pairs_name_their_line() {
        let cases = [
            ("0,1\n1,1\n", "line 2", "lists itself, as 1 of the 3"),
            ("0,1\n0,9\n", "line 2", "out of range"),
            // Counting from 1: the id one past the last is told why it may be there.
            (
                "1,2\n2,3\n",
                "line 2",
                "lists that count from 1 hold ids one too high",
            ),
            ("0,1\n0,x\n", "line 2", "not a particle id"),
            ("0,x\n0,1\n", "line 1", "not a particle id"),
            ("0,1\n0,-1\n", "line 2", "not a particle id"),
            ("0,1\n0,1.5\n", "line 2", "not a particle id"),
            ("0,1\n0,2\n0,1\n", "line 3", "repeats line 1"),
            ("0,1,2\n", "line 1", "a pair"),
            ("i,j\n0;1\n", "line 2", "a pair"),
            (
                "i j\n0,1\n",
                "line 2",
                "split at spaces as the first line is, it has 1 field",
            ),
            ("a,b,d\n0,1,0.5\n", "line 1", "not both `i` and `j`"),
            ("i,j,d\n0,1\n", "line 2", "3 values as the header names"),
            ("source,target\n0,x\n", "line 2", "not a particle id"),
        ];
        for (text, field, words) in cases {
            let error = parse_pairs_csv(text, 3, "p").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
    }

    /// Lists in which every searching particle names itself (scipy's `query_ball_point`) are
    /// read with those entries dropped, and say so, in every form; where only some do, they
    /// are refused at the first.
    #[test]
    fn every_particle_listing_itself_is_a_convention_and_some_doing_so_an_error() {
        let without_self = vec![vec![1], vec![0], vec![]];
        let rows = |lists: &NeighbourLists| -> Vec<Vec<u32>> {
            (0..lists.particles())
                .map(|i| lists.neighbours(i).to_vec())
                .collect()
        };
        for (text, format) in [
            ("0,0\n0,1\n1,0\n1,1\n2,2\n", ListFormat::CsvOrderedPairs),
            ("i,j\n2,2\n0,1\n1,1\n0,0\n", ListFormat::CsvUnorderedPairs),
        ] {
            let read = parse_pairs_csv(text, 3, "p").unwrap();
            assert!(read.listed_self, "{text:?}");
            assert_eq!(read.format, format, "{text:?}");
            assert_eq!(rows(&read.lists), without_self, "{text:?}");
        }
        let plain = parse_pairs_csv("0,1\n", 3, "p").unwrap();
        assert!(!plain.listed_self);
        assert_eq!(rows(&plain.lists), without_self);
        let read = lists_from_pair_ids(&[0, 0, 1, 1, 2, 2, 1, 0], 3, "p").unwrap();
        assert!(read.listed_self && !read.ordered);
        assert_eq!(rows(&read.lists), without_self);
        let (lists, listed_self) = lists_from_csr(&[0, 2, 4, 5], &[0, 1, 0, 1, 2], 3, "c").unwrap();
        assert!(listed_self);
        assert_eq!(rows(&lists), without_self);
        // Two sets: the point of the second set (id 2) has no list, so no self pair either.
        let two_sets = ListShape {
            searching: 2,
            particles: 3,
        };
        let read = parse_pairs_csv("0,0\n1,1\n0,2\n", two_sets, "p").unwrap();
        assert!(read.listed_self);
        assert_eq!(rows(&read.lists), vec![vec![2], vec![]]);

        let refused = [
            (
                parse_pairs_csv("0,1\n1,0\n1,1\n", 3, "p").unwrap_err(),
                "line 3",
                "1 of the 3",
            ),
            (
                parse_pairs_csv("0,0\n1,1\n0,0\n2,2\n", 3, "p").unwrap_err(),
                "line 3",
                "repeats line 1",
            ),
            (
                parse_pairs_csv("0,0\n1,1\n2,2\n", two_sets, "p").unwrap_err(),
                "line 3",
                "of the second set",
            ),
            (
                lists_from_pair_ids(&[0, 1, 2, 2], 3, "p").unwrap_err(),
                "row 1",
                "1 of the 3",
            ),
            (
                lists_from_csr(&[0, 1, 2, 2], &[1, 1], 3, "c").unwrap_err(),
                "ids[1]",
                "1 of the 3",
            ),
            (
                lists_from_csr(&[0, 2, 3, 4], &[0, 0, 1, 2], 3, "c").unwrap_err(),
                "ids[1]",
                "itself twice",
            ),
        ];
        for (error, field, words) in refused {
            assert_eq!(error.field, field, "{error}");
            assert!(error.message.contains(words), "{error}");
        }
    }

    /// The lists of `pairs` built the plain way: each ordered pair in its searching point's
    /// list, each unordered one in both points' lists where they search, sorted.
    fn lists_the_plain_way(pairs: &[(u32, u32)], searching: usize, ordered: bool) -> Vec<Vec<u32>> {
        let mut rows = vec![std::collections::BTreeSet::new(); searching];
        for &(i, j) in pairs {
            if (i as usize) < searching {
                rows[i as usize].insert(j);
            }
            if !ordered && (j as usize) < searching {
                rows[j as usize].insert(i);
            }
        }
        rows.into_iter()
            .map(|row| row.into_iter().collect())
            .collect()
    }

    #[test]
    fn pairs_in_any_order_give_the_lists_of_a_plain_build() {
        // Several seeds, so that either run of the unordered merge may end first.
        for seed in 0..16 {
            pairs_give_the_lists_of_a_plain_build(seed);
        }
    }

    fn pairs_give_the_lists_of_a_plain_build(seed: u64) {
        let mut random = crate::rng::SplitMix64::new(seed);
        let (searching, particles) = (30u32, 40u32);
        let mut unordered = std::collections::BTreeSet::new();
        while unordered.len() < 200 {
            let i = (random.next_u64() % particles as u64) as u32;
            let j = (random.next_u64() % particles as u64) as u32;
            if i != j && (i < searching || j < searching) && !unordered.contains(&(j, i)) {
                unordered.insert((i, j));
            }
        }
        // Ordered: every pair from each of its searching points.
        let mut ordered: Vec<(u32, u32)> = Vec::new();
        for &(i, j) in &unordered {
            if i < searching {
                ordered.push((i, j));
            }
            if j < searching {
                ordered.push((j, i));
            }
        }
        let mut unordered: Vec<(u32, u32)> = unordered.into_iter().collect();
        let shape = ListShape {
            searching: searching as usize,
            particles: particles as usize,
        };
        for (pairs, is_ordered) in [(&mut ordered, true), (&mut unordered, false)] {
            // The file's order is no order.
            for k in (1..pairs.len()).rev() {
                pairs.swap(k, (random.next_u64() % (k as u64 + 1)) as usize);
            }
            let values: Vec<i64> = pairs
                .iter()
                .flat_map(|&(i, j)| [i as i64, j as i64])
                .collect();
            let PairLists {
                lists,
                ordered: found_ordered,
                ..
            } = lists_from_pair_ids(&values, shape, "p").unwrap();
            assert_eq!(found_ordered, is_ordered);
            let plain = lists_the_plain_way(pairs, searching as usize, is_ordered);
            assert_eq!(lists.particles(), searching as usize);
            for (i, row) in plain.iter().enumerate() {
                assert_eq!(
                    lists.neighbours(i),
                    row.as_slice(),
                    "seed {seed}, point {i}, ordered {is_ordered}"
                );
            }
        }
    }

    #[test]
    fn bad_pair_arrays_name_their_rows() {
        let shape = ListShape {
            searching: 5,
            particles: 7,
        };
        let cases: [(&[i64], &str, &str); 5] = [
            // A pair three times: its second row repeats its first.
            (&[0, 1, 2, 1, 0, 1, 1, 0, 0, 1], "row 2", "repeats row 0"),
            // Unordered (one pair of six both ways): that pair's later row names its earlier.
            (
                &[0, 1, 0, 2, 0, 3, 1, 2, 1, 3, 3, 0],
                "row 5",
                "reversed on row 2",
            ),
            // Ordered: a point of the second set lists a neighbour.
            (&[0, 1, 1, 0, 5, 0], "row 2", "of the second set"),
            // Unordered: a pair of two points of the second set.
            (&[0, 1, 5, 6], "row 1", "of the second set"),
            (&[0, 1, 3, 7], "row 1", "out of range"),
        ];
        for (values, field, words) in cases {
            let error = lists_from_pair_ids(values, shape, "p").unwrap_err();
            assert_eq!(error.field, field, "{values:?}: {error}");
            assert!(error.message.contains(words), "{values:?}: {error}");
        }
    }

    #[test]
    fn bad_csr_names_its_field() {
        let ok = r#"{"offsets": [0, 1, 2], "ids": [1, 0]}"#;
        assert_eq!(
            parse_csr_json(ok, 2, "c").unwrap().lists.neighbours(0),
            &[1]
        );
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
}
