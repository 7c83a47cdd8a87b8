//! Point clouds from files: wherever points are read (`check --points`, `bench`, `points_file`
//! scenes), a CSV file whose header names columns `x`, `y` and `z` (others are ignored), a
//! legacy VTK file (the `POINTS` of poly data, an unstructured or a structured grid, ASCII or
//! binary), an XML VTK file (`.vtu`, `.vtp`: ASCII, inline binary or appended, uncompressed or
//! zlib-compressed), a
//! PLY file (the `x`, `y`, `z` of its `vertex` element, ASCII or binary of either byte order)
//! a NumPy `.npy` array of shape (N, 3) or record array whose fields name the coordinates as a
//! CSV's columns do (or a `.npz` holding one, named `points`, `positions` or `pos`, or alone,
//! or three arrays `x`, `y`, `z`), an XYZ file (one frame, plain or extended as ASE writes
//! it), or a LAMMPS text dump of atoms (one frame).
//! Ids are file order from 0, except in a LAMMPS dump with an `id` column: atom-id order, the
//! atom ids read beside the points ([`read_points_and_ids`]) to map LAMMPS's own pairs.
//!
//! The format is taken from the extension (`.csv`, `.vtk`, `.vtu`, `.vtp`, `.ply`, `.npy`,
//! `.npz`, `.xyz`, `.lammpstrj`), or
//! else from the first bytes; HDF5 and XML VTK index files are refused by name. Every reader checks what it reads: a malformed file is an [`InputError`] naming the
//! line (text) or the byte offset (binary) and what was expected, never a panic. The readers
//! are our own: `vtkio` 0.6 and `ply-rs` 0.1 build with our toolchain, but their parse errors
//! carry no position (vtkio reports a bare `nom::ErrorKind`), which users of a checker need.

mod csv;
mod lammps;
mod ply;
mod radii;
mod vtk;
mod vtk_xml;
mod xyz;

use std::path::Path;

pub(crate) use csv::Separator;
pub use csv::parse_csv;
pub use lammps::{PointsWithIds, is_lammps_data, parse_lammps_data, parse_lammps_dump};
pub use ply::parse_ply;
pub use radii::{parse_radii, read_radii};
pub use vtk::parse_vtk;
pub use vtk_xml::parse_vtk_xml;
pub use xyz::parse_xyz;

use crate::error::InputError;

/// The most particles a cloud or scene may hold (ids and offsets are 32-bit; the GPU image is
/// 4096²).
pub const MAX_PARTICLES: usize = 1 << 24;

/// A point-file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointFormat {
    /// `x,y,z` header, one point per line.
    Csv,
    /// Legacy VTK, ASCII or binary.
    Vtk,
    /// PLY, ASCII or binary.
    Ply,
    /// NumPy `.npy`, shape (N, 3).
    Npy,
    /// XML VTK, `.vtu` or `.vtp`.
    VtkXml,
    /// NumPy `.npz`: the array `points`, or the only one.
    Npz,
    /// XYZ (`.xyz`, `.extxyz`): a count, a comment, then a name and x, y, z each line.
    Xyz,
    /// A LAMMPS text dump of atoms (`.lammpstrj`, or any file whose first line is
    /// `ITEM: TIMESTEP`), one frame, in atom-id order.
    LammpsDump,
    /// A LAMMPS data file (`.data`, `.lmp`, or one whose first line names it, as write_data's
    /// does): its `Atoms` section, in atom-id order.
    LammpsData,
}

impl PointFormat {
    /// The format of `path`: by extension, or else by the first bytes of `bytes`.
    pub fn of(path: &Path, bytes: &[u8]) -> Self {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("csv") => PointFormat::Csv,
            Some("vtk") => PointFormat::Vtk,
            Some("ply") => PointFormat::Ply,
            Some("npy") => PointFormat::Npy,
            Some("npz") => PointFormat::Npz,
            Some("vtu" | "vtp") => PointFormat::VtkXml,
            Some("xyz" | "extxyz") => PointFormat::Xyz,
            Some("lammpstrj") => PointFormat::LammpsDump,
            Some("data" | "lmp") => PointFormat::LammpsData,
            _ if crate::io::is_lammps_dump(bytes) => PointFormat::LammpsDump,
            _ if is_lammps_data(bytes) => PointFormat::LammpsData,
            _ if bytes.starts_with(b"# vtk DataFile") => PointFormat::Vtk,
            _ if bytes.starts_with(b"ply") => PointFormat::Ply,
            _ if bytes.starts_with(crate::io::NPY_MAGIC) => PointFormat::Npy,
            _ if bytes.starts_with(crate::io::NPZ_MAGIC) => PointFormat::Npz,
            _ if bytes.starts_with(b"<?xml") || bytes.starts_with(b"<VTKFile") => {
                PointFormat::VtkXml
            }
            _ => PointFormat::Csv,
        }
    }
}

/// Reads the points of a point file of any format the module reads, or of one compressed with
/// gzip (see the module's documentation).
pub fn read_points(path: &Path) -> Result<Vec<[f64; 3]>, InputError> {
    Ok(read_points_and_ids(path)?.points)
}

/// Reads the points of a point file as [`read_points`] does, and the atom id of each where the
/// file names its points by id (a LAMMPS dump with an `id` column, whose points come in id
/// order): how lists that name atoms by id are mapped onto points.
pub fn read_points_and_ids(path: &Path) -> Result<PointsWithIds, InputError> {
    let source = path.display().to_string();
    // A gzip file (`points.csv.gz`) is read as what its name without `.gz` says.
    let (bytes, named) = crate::io::read_input(path, &source)?;
    refuse_unsupported(&named, &source)?;
    let format = PointFormat::of(&named, &bytes);
    if matches!(format, PointFormat::LammpsDump | PointFormat::LammpsData) {
        let text = text_of(&bytes, format, &source)?;
        let read = if format == PointFormat::LammpsDump {
            parse_lammps_dump(text, &source)?
        } else {
            parse_lammps_data(text, &source)?
        };
        checked_count(&read.points, &source)?;
        return Ok(read);
    }
    Ok(PointsWithIds {
        points: parse_points(&bytes, format, &source)?,
        atom_ids: None,
        periodic_box: None,
    })
}

/// The text of a text format's bytes, or an error: they are not UTF-8.
fn text_of<'a>(bytes: &'a [u8], format: PointFormat, source: &str) -> Result<&'a str, InputError> {
    std::str::from_utf8(bytes).map_err(|error| {
        let name = match format {
            PointFormat::Xyz => "an XYZ file",
            PointFormat::LammpsDump => "a LAMMPS dump",
            PointFormat::LammpsData => "a LAMMPS data file",
            _ => "a CSV file",
        };
        InputError::new(
            source,
            format!("byte {}", error.valid_up_to()),
            format!("is not UTF-8 text; {name} must be"),
        )
    })
}

/// Refuses, by name and with what to do instead, the formats users most often have that are
/// not read: XML VTK index files and HDF5.
fn refuse_unsupported(path: &Path, source: &str) -> Result<(), InputError> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let advice = match extension.as_str() {
        "pvtu" | "pvtp" | "vtm" => Some(
            "is an index of XML VTK pieces (parallel or multiblock), which holds no points itself: give one of its .vtu or .vtp files, or save the whole from ParaView as one .vtu",
        ),
        "h5" | "hdf5" | "h5part" => {
            Some("is HDF5, which is not read: write the points as .npy, CSV, VTK or PLY")
        }
        _ => None,
    };
    match advice {
        Some(advice) => Err(InputError::new(source, "", advice)),
        None => Ok(()),
    }
}

/// Parses the bytes of a point file in `format`; `source` names it in errors.
pub fn parse_points(
    bytes: &[u8],
    format: PointFormat,
    source: &str,
) -> Result<Vec<[f64; 3]>, InputError> {
    let points = match format {
        PointFormat::Csv => parse_csv(text_of(bytes, format, source)?, source)?,
        PointFormat::Xyz => parse_xyz(text_of(bytes, format, source)?, source)?,
        PointFormat::LammpsDump => {
            parse_lammps_dump(text_of(bytes, format, source)?, source)?.points
        }
        PointFormat::LammpsData => {
            parse_lammps_data(text_of(bytes, format, source)?, source)?.points
        }
        PointFormat::Vtk => parse_vtk(bytes, source)?,
        PointFormat::Ply => parse_ply(bytes, source)?,
        PointFormat::Npy => parse_npy_points(bytes, source)?,
        PointFormat::VtkXml => parse_vtk_xml(bytes, source)?,
        PointFormat::Npz => parse_npz_points(bytes, source)?,
    };
    checked_count(&points, source)?;
    Ok(points)
}

/// Refuses a cloud of no points, or of more than [`MAX_PARTICLES`].
fn checked_count(points: &[[f64; 3]], source: &str) -> Result<(), InputError> {
    if points.is_empty() {
        return Err(InputError::new(source, "", "holds no points"));
    }
    if points.len() > MAX_PARTICLES {
        return Err(InputError::new(
            source,
            "",
            format!("holds {} points, more than {MAX_PARTICLES}", points.len()),
        ));
    }
    Ok(())
}

/// The points of a `.npy` array of shape (N, 3), floats or integers, row i being point i.
fn parse_npy_points(bytes: &[u8], source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    points_of_array(crate::io::parse_npy(bytes, source)?, source)
}

/// The names an archive's array of points may have, first the most telling: those a CSV's
/// 3-vector columns take ([`csv::coordinate_columns`]).
const POINT_ARRAY_NAMES: [&str; 4] = ["points", "positions", "position", "pos"];

/// The points of a `.npz` archive: its array named `points` (or `positions`, `position`,
/// `pos`), its three 1-D arrays `x`, `y` and `z`, or its only array.
fn parse_npz_points(bytes: &[u8], source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let mut arrays = crate::io::parse_npz(bytes, source)?;
    let named = |wanted: &str| {
        arrays
            .iter()
            .position(|(name, _)| name.eq_ignore_ascii_case(wanted))
    };
    if let [Some(x), Some(y), Some(z)] = ["x", "y", "z"].map(named)
        && POINT_ARRAY_NAMES.iter().all(|name| named(name).is_none())
    {
        let components = [x, y, z].map(|index| &arrays[index].1);
        return points_of_components(components, &format!("{source} (x, y, z)"));
    }
    let index = match POINT_ARRAY_NAMES.iter().find_map(|name| named(name)) {
        Some(index) => index,
        None if arrays.len() == 1 => 0,
        None => {
            let names: Vec<&str> = arrays.iter().map(|(name, _)| name.as_str()).collect();
            return Err(InputError::new(
                source,
                "",
                format!(
                    "holds the arrays {}: name the points `points` (numpy.savez(file, points=...)), or give them as arrays `x`, `y` and `z`",
                    names.join(", ")
                ),
            ));
        }
    };
    let (name, array) = arrays.swap_remove(index);
    points_of_array(array, &format!("{source} ({name})"))
}

/// The points of three 1-D arrays of numbers of one length, the coordinates x, y and z.
fn points_of_components(
    components: [&crate::io::NpyArray; 3],
    source: &str,
) -> Result<Vec<[f64; 3]>, InputError> {
    let mut columns = Vec::with_capacity(3);
    for (array, axis) in components.into_iter().zip(["x", "y", "z"]) {
        array.refuse_structured("coordinates are 1-D arrays of numbers", source)?;
        if array.shape.len() != 1 {
            return Err(InputError::new(
                source,
                axis,
                format!(
                    "has the shape {:?}; each coordinate is a 1-D array",
                    array.shape
                ),
            ));
        }
        let values: Vec<f64> = match &array.values {
            crate::io::NpyValues::Float(values) => values.clone(),
            crate::io::NpyValues::Integer(values) => values.iter().map(|&v| v as f64).collect(),
        };
        columns.push(values);
    }
    if columns[1].len() != columns[0].len() || columns[2].len() != columns[0].len() {
        return Err(InputError::new(
            source,
            "",
            format!(
                "x, y and z hold {}, {} and {} values: one for each point each",
                columns[0].len(),
                columns[1].len(),
                columns[2].len()
            ),
        ));
    }
    (0..columns[0].len())
        .map(|i| {
            finite_point(
                [columns[0][i], columns[1][i], columns[2][i]],
                source,
                &format!("row {i}"),
            )
        })
        .collect()
}

/// The points of an array of shape (N, 3), floats or integers, row i being point i; or of a
/// record array, whose fields name the coordinates as a CSV's columns do
/// ([`csv::coordinate_columns`]).
fn points_of_array(array: crate::io::NpyArray, source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    if !array.columns.is_empty() {
        return points_of_records(array, source);
    }
    let rows = array.rows_of(
        3,
        "points must have the shape (N, 3), one row x, y, z each",
        source,
    )?;
    let values: Vec<f64> = match array.values {
        crate::io::NpyValues::Float(values) => values,
        crate::io::NpyValues::Integer(values) => values.into_iter().map(|v| v as f64).collect(),
    };
    (0..rows)
        .map(|i| {
            finite_point(
                [values[3 * i], values[3 * i + 1], values[3 * i + 2]],
                source,
                &format!("row {i}"),
            )
        })
        .collect()
}

/// The points of a record array (shape (N, columns)), from its coordinate columns.
fn points_of_records(
    array: crate::io::NpyArray,
    source: &str,
) -> Result<Vec<[f64; 3]>, InputError> {
    let names: Vec<String> = array
        .columns
        .iter()
        .map(|name| name.to_ascii_lowercase())
        .collect();
    let axes = csv::coordinate_columns(&names).map_err(|message| {
        // The fields are columns here: a vector field is one more way to name them.
        let message = match message.strip_prefix("must name the columns x, y and z") {
            Some(rest) => format!(
                "must have the fields x, y and z{rest}, or one 3-vector field `pos`, `position` or `points`"
            ),
            None => message,
        };
        InputError::new(
            source,
            "descr",
            format!(
                "is a structured array whose numeric columns are {}: it {message}",
                array.columns.join(", ")
            ),
        )
    })?;
    let width = names.len();
    let values: Vec<f64> = match array.values {
        crate::io::NpyValues::Float(values) => values,
        crate::io::NpyValues::Integer(values) => values.into_iter().map(|v| v as f64).collect(),
    };
    values
        .chunks_exact(width)
        .enumerate()
        .map(|(i, record)| {
            finite_point(
                axes.map(|axis| record[axis]),
                source,
                &format!("record {i}"),
            )
        })
        .collect()
}

/// The point whose coordinates a text line gives as `values` (x, y, z), checked: three finite
/// numbers, or an error about `field` of `source` naming the one that is not.
fn point_of_text(values: [&str; 3], source: &str, field: &str) -> Result<[f64; 3], InputError> {
    let mut point = [0.0f64; 3];
    for (axis, value) in values.iter().enumerate() {
        point[axis] = parse_coordinate(value).ok_or_else(|| {
            InputError::new(
                source,
                field,
                format!("{} is not a number: `{value}`", ["x", "y", "z"][axis]),
            )
        })?;
    }
    finite_point(point, source, field)
}

/// A coordinate's text as a number: as Rust reads floats, or with a decimal comma as
/// spreadsheets in many locales write it (`0,5` in a file separated by semicolons or tabs,
/// where a comma cannot separate fields).
fn parse_coordinate(value: &str) -> Option<f64> {
    value.parse().ok().or_else(|| {
        let (whole, fraction) = value.split_once(',')?;
        if fraction.contains([',', '.']) || whole.contains('.') {
            return None;
        }
        format!("{whole}.{fraction}").parse().ok()
    })
}

/// A checked point: three finite coordinates, or an error about `field` of `source`.
fn finite_point(point: [f64; 3], source: &str, field: &str) -> Result<[f64; 3], InputError> {
    match point.iter().position(|v| !v.is_finite()) {
        None => Ok(point),
        Some(axis) => Err(InputError::new(
            source,
            field,
            format!(
                "{} must be finite, got {}",
                ["x", "y", "z"][axis],
                point[axis]
            ),
        )),
    }
}

/// Text lines of a header with their 1-based numbers and the byte offset after each: for
/// formats whose header is text and whose body may be binary.
struct HeaderLines<'a> {
    bytes: &'a [u8],
    offset: usize,
    line: usize,
}

impl<'a> HeaderLines<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            offset: 0,
            line: 0,
        }
    }

    /// The next line (without its `\n` or `\r\n`) and its number, or `None` at the end.
    fn next_line(&mut self) -> Option<(usize, &'a str)> {
        if self.offset >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.offset..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        self.offset += (end + 1).min(rest.len());
        self.line += 1;
        let raw = &rest[..end];
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        // A header line that is not text reads as empty of meaning: say so by its bytes.
        Some((self.line, std::str::from_utf8(raw).unwrap_or("\u{fffd}")))
    }

    /// The byte offset where the next line starts.
    fn offset(&self) -> usize {
        self.offset
    }

    /// The number of the last line read.
    fn line(&self) -> usize {
        self.line
    }

    /// Moves to byte `offset`, which starts line `line` + 1 (after a body read by other means).
    fn skip_to(&mut self, offset: usize, line: usize) {
        self.offset = offset.min(self.bytes.len());
        self.line = line;
    }
}

/// Whitespace-separated tokens of a text body with their line numbers, from `start`.
struct Tokens<'a> {
    text: &'a [u8],
    position: usize,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a [u8], start: usize, line: usize) -> Self {
        Self {
            text,
            position: start,
            line,
        }
    }

    /// The next token and its line number.
    fn next_token(&mut self) -> Option<(usize, &'a str)> {
        while let Some(&b) = self.text.get(self.position) {
            if b == b'\n' {
                self.line += 1;
            }
            if !b.is_ascii_whitespace() {
                break;
            }
            self.position += 1;
        }
        let start = self.position;
        while self
            .text
            .get(self.position)
            .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.position += 1;
        }
        (self.position > start).then(|| {
            (
                self.line,
                std::str::from_utf8(&self.text[start..self.position]).unwrap_or("\u{fffd}"),
            )
        })
    }

    /// The next token as a number, or an error naming its line.
    fn number(&mut self, source: &str, what: &str) -> Result<f64, InputError> {
        let line = self.line;
        match self.next_token() {
            Some((line, token)) => token.parse::<f64>().map_err(|_| {
                InputError::new(
                    source,
                    format!("line {line}"),
                    format!("{what} is not a number: `{token}`"),
                )
            }),
            None => Err(InputError::new(
                source,
                format!("line {line}"),
                format!("the file ends before {what}"),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{NpyArray, NpyValues};

    fn plain(shape: Vec<usize>, values: Vec<f64>) -> NpyArray {
        NpyArray {
            shape,
            descr: "<f8".into(),
            values: NpyValues::Float(values),
            columns: Vec::new(),
        }
    }

    /// Decimal commas read as decimal points, where nothing else could be meant.
    #[test]
    fn coordinates_with_a_decimal_comma_are_read() {
        assert_eq!(parse_coordinate("0,5"), Some(0.5));
        assert_eq!(parse_coordinate("-1,25e-3"), Some(-1.25e-3));
        assert_eq!(parse_coordinate("1.5"), Some(1.5));
        for text in ["1,000,5", "1.0,5", "1,5.0", ",", "a,b", ""] {
            assert_eq!(parse_coordinate(text), None, "{text}");
        }
        let points = csv::parse_csv("x;y;z\n0,5;0,25;1\n", "p.csv").unwrap();
        assert_eq!(points, [[0.5, 0.25, 1.0]]);
    }

    /// Three 1-D arrays are the coordinates of one point a row; arrays of other shapes or
    /// lengths are refused by name.
    #[test]
    fn coordinate_arrays_give_one_point_a_row() {
        let x = plain(vec![2], vec![1.0, 4.0]);
        let y = NpyArray {
            shape: vec![2],
            descr: "<i8".into(),
            values: NpyValues::Integer(vec![2, 5]),
            columns: Vec::new(),
        };
        let z = plain(vec![2], vec![3.0, 6.0]);
        assert_eq!(
            points_of_components([&x, &y, &z], "a").unwrap(),
            [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
        );
        let short = plain(vec![1], vec![3.0]);
        let error = points_of_components([&x, &y, &short], "a").unwrap_err();
        assert!(error.message.contains("hold 2, 2 and 1 values"), "{error}");
        let square = plain(vec![1, 2], vec![3.0, 6.0]);
        let error = points_of_components([&x, &y, &square], "a").unwrap_err();
        assert_eq!(error.field, "z");
        let holed = plain(vec![2], vec![3.0, f64::NAN]);
        let error = points_of_components([&x, &y, &holed], "a").unwrap_err();
        assert_eq!(error.field, "row 1");
    }
}
