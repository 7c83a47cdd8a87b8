//! LAMMPS text dumps, one frame: the items `dump atom`, `dump custom` and `dump local` write
//! (`ITEM: TIMESTEP`, `NUMBER OF ATOMS` or `NUMBER OF ENTRIES`, `BOX BOUNDS`, then `ATOMS` or
//! `ENTRIES` with their column names and one row each). This module walks the items and
//! checks the frame's shape: the `points` module takes positions and atom ids from a dump of
//! atoms, and `verify` pairs of atom ids from a dump local. A file of several frames
//! (a trajectory) is refused, since checking one of them by chance would judge the wrong step.

use crate::error::InputError;

/// Whether `text` is a LAMMPS dump: its first line is `ITEM: TIMESTEP`.
pub fn is_lammps_dump(text: &[u8]) -> bool {
    let text = text.strip_prefix(b"\xef\xbb\xbf").unwrap_or(text);
    text.starts_with(b"ITEM: TIMESTEP")
}

/// What a dump's rows are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DumpKind {
    /// `dump atom` or `dump custom`: one atom a row.
    Atoms,
    /// `dump local`: one entry a row (a pair, from `compute property/local patom1 patom2`).
    Entries,
}

impl DumpKind {
    fn plural(self) -> &'static str {
        match self {
            DumpKind::Atoms => "atoms",
            DumpKind::Entries => "entries",
        }
    }
}

/// The simulation box of a dump's `BOX BOUNDS`: the bounds of each axis and, for a restricted
/// triclinic box, the tilt factors `xy`, `xz`, `yz` (as the bounds lines give them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DumpBox {
    /// Each axis's lowest and highest bound, as written.
    pub bounds: [[f64; 2]; 3],
    /// `xy`, `xz` and `yz`, for a triclinic box.
    pub tilt: Option<[f64; 3]>,
    /// Whether each axis is periodic (its boundary flag `pp`).
    pub periodic: [bool; 3],
}

impl DumpBox {
    /// The lengths of an orthogonal box periodic along every axis: what `--box` would say.
    pub fn periodic_lengths(&self) -> Option<[f64; 3]> {
        (self.tilt.is_none() && self.periodic == [true; 3])
            .then(|| self.bounds.map(|[low, high]| high - low))
    }
}

impl DumpBox {
    /// The position of scaled (fractional) coordinates `scaled`, as LAMMPS maps them: from
    /// the box's corner along its edge vectors. A triclinic dump writes the bounds of the
    /// tilted box's bounding box, from which the corner and the lengths are recovered first.
    pub fn position_of_scaled(&self, scaled: [f64; 3]) -> [f64; 3] {
        let [[x_low, x_high], [y_low, y_high], [z_low, z_high]] = self.bounds;
        let [xy, xz, yz] = self.tilt.unwrap_or([0.0; 3]);
        let (x_low, x_high) = (
            x_low - [0.0, xy, xz, xy + xz].into_iter().fold(0.0, f64::min),
            x_high - [0.0, xy, xz, xy + xz].into_iter().fold(0.0, f64::max),
        );
        let (y_low, y_high) = (y_low - yz.min(0.0), y_high - yz.max(0.0));
        [
            x_low + scaled[0] * (x_high - x_low) + scaled[1] * xy + scaled[2] * xz,
            y_low + scaled[1] * (y_high - y_low) + scaled[2] * yz,
            z_low + scaled[2] * (z_high - z_low),
        ]
    }
}

/// One frame of a LAMMPS dump: its rows, unparsed, with their 1-based line numbers.
#[derive(Debug)]
pub struct DumpFrame<'a> {
    /// Atoms or entries.
    pub kind: DumpKind,
    /// The column names of the `ATOMS` or `ENTRIES` item.
    pub columns: Vec<&'a str>,
    /// The box, where the dump has one that this reader can map scaled coordinates in: `None`
    /// for the general triclinic box of `dump_modify triclinic/general yes` (`abc origin`).
    pub simulation_box: Option<DumpBox>,
    /// Every row, with its line number, each holding as many fields as there are columns.
    pub rows: Vec<(usize, Vec<&'a str>)>,
}

/// Walks the one frame of a LAMMPS text dump; `source` names it in errors. Every row must
/// hold one value per column, the rows must be as many as the count says, and nothing but
/// blank lines may follow them.
pub fn parse_dump<'a>(text: &'a str, source: &str) -> Result<DumpFrame<'a>, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(index, line)| (index + 1, line));
    let (number, first) = take_line(&mut lines, "nothing", "ITEM: TIMESTEP", source)?;
    if first.trim_end() != "ITEM: TIMESTEP" {
        return Err(error(
            number,
            format!("a LAMMPS dump begins with `ITEM: TIMESTEP`, got `{first}`"),
        ));
    }
    let (number, step) = take_line(&mut lines, "ITEM: TIMESTEP", "the step", source)?;
    if step.trim().parse::<i64>().is_err() {
        return Err(error(
            number,
            format!("the step must be an integer, got `{step}`"),
        ));
    }
    let mut count: Option<(DumpKind, usize)> = None;
    let mut simulation_box = None;
    loop {
        let (number, line) = take_line(
            &mut lines,
            "the header",
            "ITEM: ATOMS or ITEM: ENTRIES",
            source,
        )?;
        let Some(item) = line.trim_end().strip_prefix("ITEM: ") else {
            return Err(error(
                number,
                format!("expected an `ITEM:` line of the header, got `{line}`"),
            ));
        };
        let (name, rest) = match item.find(|c: char| c.is_ascii_lowercase() || c == '[') {
            // Column names and box flags are lower case; item names are upper case.
            Some(at) => (item[..at].trim(), item[at..].trim()),
            None => (item.trim(), ""),
        };
        match name {
            "TIMESTEP" => {
                return Err(error(
                    number,
                    "a second `ITEM: TIMESTEP` before any rows".into(),
                ));
            }
            "TIME" | "UNITS" => {
                take_line(&mut lines, line, "its value", source)?;
            }
            "NUMBER OF ATOMS" | "NUMBER OF ENTRIES" => {
                let (value_line, value) = take_line(&mut lines, line, "the count", source)?;
                let kind = if name == "NUMBER OF ATOMS" {
                    DumpKind::Atoms
                } else {
                    DumpKind::Entries
                };
                let rows: usize = value.trim().parse().map_err(|_| {
                    error(
                        value_line,
                        format!(
                            "the number of {} must be a count, got `{value}`",
                            kind.plural()
                        ),
                    )
                })?;
                if rows > u32::MAX as usize {
                    return Err(error(
                        value_line,
                        format!("{rows} rows are more than 32-bit ids and offsets count"),
                    ));
                }
                count = Some((kind, rows));
            }
            "BOX BOUNDS" => simulation_box = parse_box(rest, &mut lines, source)?,
            "ATOMS" | "ENTRIES" => {
                let kind = if name == "ATOMS" {
                    DumpKind::Atoms
                } else {
                    DumpKind::Entries
                };
                let rows = match count {
                    Some((counted, rows)) if counted == kind => rows,
                    _ => {
                        return Err(error(
                            number,
                            format!(
                                "`ITEM: {name}` without `ITEM: NUMBER OF {}` before it",
                                name
                            ),
                        ));
                    }
                };
                let columns: Vec<&str> = rest.split_whitespace().collect();
                if columns.is_empty() {
                    return Err(error(number, format!("`ITEM: {name}` names no columns")));
                }
                let rows = read_rows(&mut lines, rows, &columns, kind, number, source)?;
                return Ok(DumpFrame {
                    kind,
                    columns,
                    simulation_box,
                    rows,
                });
            }
            _ => {
                return Err(error(
                    number,
                    format!("`{line}` is no item of a LAMMPS dump of atoms or entries"),
                ));
            }
        }
    }
}

/// The next line of `lines` and its number, or an error: the file ends after `after`, before
/// `wanted`.
fn take_line<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    after: &str,
    wanted: &str,
    source: &str,
) -> Result<(usize, &'a str), InputError> {
    lines
        .next()
        .ok_or_else(|| InputError::new(source, "", format!("ends after {after}, before {wanted}")))
}

/// The box of a `BOX BOUNDS` item whose flags are `flags`, from its three lines: `None` for a
/// general triclinic box (`abc origin`), whose edge vectors scaled coordinates are not mapped
/// along here.
fn parse_box<'a>(
    flags: &str,
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    source: &str,
) -> Result<Option<DumpBox>, InputError> {
    let general = flags.starts_with("abc");
    let tilted = flags.starts_with("xy xz yz");
    let wanted = if general {
        4
    } else if tilted {
        3
    } else {
        2
    };
    let mut bounds = [[0.0; 2]; 3];
    let mut tilt = [0.0; 3];
    for axis in 0..3 {
        let (number, line) = take_line(lines, "ITEM: BOX BOUNDS", "the box's three lines", source)?;
        let values: Option<Vec<f64>> = line
            .split_whitespace()
            .map(|value| value.parse().ok())
            .collect();
        match values {
            Some(values) if values.len() == wanted && values.iter().all(|v| v.is_finite()) => {
                if !general {
                    bounds[axis] = [values[0], values[1]];
                    if tilted {
                        tilt[axis] = values[2];
                    }
                }
            }
            _ => {
                return Err(InputError::new(
                    source,
                    format!("line {number}"),
                    format!(
                        "a line of BOX BOUNDS {flags} holds {wanted} finite numbers, got `{line}`"
                    ),
                ));
            }
        }
    }
    let flags: Vec<&str> = flags.split_whitespace().collect();
    let periodic =
        std::array::from_fn(|axis| flags.len() >= 3 && flags[flags.len() - 3 + axis] == "pp");
    Ok((!general).then_some(DumpBox {
        bounds,
        tilt: tilted.then_some(tilt),
        periodic,
    }))
}

/// The `rows` rows after the `ATOMS` or `ENTRIES` item on line `item_line`, each split into one
/// field per column; then only blank lines, or an error (a second frame, or rows beyond the
/// count).
fn read_rows<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    rows: usize,
    columns: &[&str],
    kind: DumpKind,
    item_line: usize,
    source: &str,
) -> Result<Vec<(usize, Vec<&'a str>)>, InputError> {
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    let mut read = Vec::with_capacity(rows.min(1 << 24));
    for (number, line) in lines.by_ref() {
        if read.len() == rows {
            if line.trim().is_empty() {
                continue;
            }
            if line.trim_end() == "ITEM: TIMESTEP" {
                return Err(error(
                    number,
                    format!(
                        "starts a second frame after the {rows} {} of the first: a trajectory; dump the one step to check (write_dump, or a dump whose every N is the step)",
                        kind.plural()
                    ),
                ));
            }
            return Err(error(
                number,
                format!(
                    "holds more rows than the {rows} {} the header counts: `{line}`",
                    kind.plural()
                ),
            ));
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != columns.len() {
            return Err(error(
                number,
                format!(
                    "holds {} values where line {item_line} names {} columns ({}): `{}`",
                    fields.len(),
                    columns.len(),
                    columns.join(" "),
                    line.trim()
                ),
            ));
        }
        read.push((number, fields));
    }
    if read.len() < rows {
        return Err(InputError::new(
            source,
            "",
            format!(
                "holds {} {} where the header counts {rows}",
                read.len(),
                kind.plural()
            ),
        ));
    }
    Ok(read)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n";

    #[test]
    fn a_frame_is_walked_to_its_rows() {
        let text = format!("{HEADER}ITEM: ATOMS id type x y z\n2 1 1 2 3\n1 1 4 5 6\n\n");
        let frame = parse_dump(&text, "d").unwrap();
        assert_eq!(frame.kind, DumpKind::Atoms);
        assert_eq!(frame.columns, ["id", "type", "x", "y", "z"]);
        assert_eq!(frame.rows[1], (11, vec!["1", "1", "4", "5", "6"]));
        assert_eq!(
            frame.simulation_box,
            Some(DumpBox {
                bounds: [[0.0, 10.0]; 3],
                tilt: None,
                periodic: [true; 3],
            })
        );
        // The items dump_modify adds, and a dump local.
        let local = "ITEM: TIMESTEP\n5\nITEM: TIME\n0.5\nITEM: UNITS\nlj\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ENTRIES c_p[1] c_p[2]\n1 2 \n";
        let frame = parse_dump(local, "d").unwrap();
        assert_eq!(frame.kind, DumpKind::Entries);
        // Fixed boundaries, or a periodic box with one fixed axis: no --box to give.
        let fixed = frame.simulation_box.unwrap();
        assert_eq!(
            (fixed.periodic, fixed.periodic_lengths()),
            ([false; 3], None)
        );
        let mixed_text = local.replace("ff ff ff", "pp pp fm");
        let mixed = parse_dump(&mixed_text, "d")
            .unwrap()
            .simulation_box
            .unwrap();
        assert_eq!(
            (mixed.periodic, mixed.periodic_lengths()),
            ([true, true, false], None)
        );
        assert_eq!(frame.rows, [(14, vec!["1", "2"])]);
    }

    #[test]
    fn scaled_coordinates_map_through_the_box_as_lammps_does() {
        let orthogonal = DumpBox {
            bounds: [[-1.0, 1.0], [0.0, 4.0], [2.0, 3.0]],
            tilt: None,
            periodic: [true; 3],
        };
        assert_eq!(
            orthogonal.position_of_scaled([0.5, 0.25, 1.0]),
            [0.0, 1.0, 3.0]
        );
        // A box from (0, 0, 0) with edges (4, 0, 0), (1, 2, 0), (-1, 0.5, 3): its dump bounds
        // are those of the tilted box's bounding box.
        let triclinic = DumpBox {
            bounds: [[-1.0, 5.0], [0.0, 2.5], [0.0, 3.0]],
            tilt: Some([1.0, -1.0, 0.5]),
            periodic: [true; 3],
        };
        assert_eq!(triclinic.position_of_scaled([0.0; 3]), [0.0; 3]);
        assert_eq!(
            triclinic.position_of_scaled([1.0, 1.0, 1.0]),
            [4.0, 2.5, 3.0]
        );
        assert_eq!(
            triclinic.position_of_scaled([0.0, 1.0, 0.0]),
            [1.0, 2.0, 0.0]
        );
    }

    #[test]
    fn malformed_dumps_are_refused_naming_the_line() {
        let atoms = |rows: &str| format!("{HEADER}ITEM: ATOMS id x y z\n{rows}");
        let cases = [
            ("0\n".to_string(), "line 1", "begins with `ITEM: TIMESTEP`"),
            ("ITEM: TIMESTEP\nx\n".into(), "line 2", "integer"),
            ("ITEM: TIMESTEP\n0\n".into(), "", "ends after the header"),
            (
                "ITEM: TIMESTEP\n0\nITEM: ATOMS x y z\n".into(),
                "line 3",
                "without `ITEM: NUMBER OF ATOMS`",
            ),
            (
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\nmany\n".into(),
                "line 4",
                "count",
            ),
            (
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0\n"
                    .into(),
                "line 7",
                "2 finite numbers",
            ),
            (
                "ITEM: TIMESTEP\n0\nITEM: BONDS\n".into(),
                "line 3",
                "no item",
            ),
            (
                atoms("1 0 0 0\n"),
                "",
                "holds 1 atoms where the header counts 2",
            ),
            (
                atoms("1 0 0 0\n2 0 0\n"),
                "line 11",
                "3 values where line 9 names 4",
            ),
            (
                atoms("1 0 0 0\n2 0 0 0\n3 0 0 0\n"),
                "line 12",
                "more rows than the 2 atoms",
            ),
            (
                atoms("1 0 0 0\n2 0 0 0\nITEM: TIMESTEP\n1\n"),
                "line 12",
                "a trajectory",
            ),
        ];
        for (text, field, words) in cases {
            let error = parse_dump(&text, "d").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
    }
}
