//! Points from a LAMMPS dump of atoms (`dump atom`, `dump custom`; one frame, walked by
//! [`crate::io::parse_dump`]): the positions of the columns `x y z`, or else `xu yu zu`
//! (unwrapped), `xs ys zs` or `xsu ysu zsu` (scaled, mapped through the dump's box). LAMMPS
//! writes atoms in its own order (spatially sorted, and split between processors), so where
//! the dump has an `id` column the points are put in atom-id order: point `k` is the atom with
//! the `k`-th smallest id, and the ids come back beside the points, so that pairs that name
//! atoms by id (a `dump local` of `compute property/local patom1 patom2`) can be mapped onto
//! points. Without an `id` column the points are the rows in file order. A LAMMPS data file
//! (read_data's format) gives the positions of its `Atoms` section, in atom-id order too.

use super::point_of_text;
use crate::error::InputError;
use crate::io::{DumpKind, parse_dump};

/// The position columns a dump of atoms may hold, in the order they are taken.
const POSITION_COLUMNS: [([&str; 3], bool); 4] = [
    (["x", "y", "z"], false),
    (["xu", "yu", "zu"], false),
    (["xs", "ys", "zs"], true),
    (["xsu", "ysu", "zsu"], true),
];

/// Points as read, and each one's atom id where the file names its points by id (a LAMMPS
/// dump of atoms with an `id` column, read in id order).
#[derive(Debug, Clone, PartialEq)]
pub struct PointsWithIds {
    /// The positions.
    pub points: Vec<[f64; 3]>,
    /// Each point's atom id, ascending, where the dump has an `id` column.
    pub atom_ids: Option<Vec<u64>>,
    /// The lengths of the file's box, where it is orthogonal and periodic along every axis (a
    /// LAMMPS dump's `BOX BOUNDS pp pp pp`): the `--box` its pairs were found in.
    pub periodic_box: Option<[f64; 3]>,
}

/// Parses a LAMMPS dump of atoms; `source` names it in errors. A dump local is refused with
/// where its pairs go (`--lists`).
pub fn parse_lammps_dump(text: &str, source: &str) -> Result<PointsWithIds, InputError> {
    let frame = parse_dump(text, source)?;
    if frame.kind == DumpKind::Entries {
        return Err(InputError::new(
            source,
            "",
            "is a LAMMPS dump local (entries, not atoms): pairs of atom ids are candidate lists, for --lists; the points are a dump of atoms with an id column",
        ));
    }
    let column = |name: &str| frame.columns.iter().position(|&column| column == name);
    let Some((names, indices, scaled)) = POSITION_COLUMNS.iter().find_map(|(names, scaled)| {
        let [x, y, z] = names.map(column);
        Some((names, [x?, y?, z?], *scaled))
    }) else {
        return Err(InputError::new(
            source,
            "",
            format!(
                "its atoms have the columns {}, and no positions among them: dump x y z (or xu yu zu, xs ys zs)",
                frame.columns.join(" ")
            ),
        ));
    };
    let simulation_box = match (scaled, frame.simulation_box) {
        (false, _) => None,
        (true, Some(simulation_box)) => Some(simulation_box),
        (true, None) => {
            return Err(InputError::new(
                source,
                "",
                format!(
                    "holds scaled positions ({}) in a general triclinic box, which are not mapped here: dump x y z",
                    names.join(" ")
                ),
            ));
        }
    };
    let id_column = column("id");
    let mut atoms = Vec::with_capacity(frame.rows.len());
    for (line, fields) in &frame.rows {
        let place = format!("line {line}");
        let mut point = point_of_text(indices.map(|k| fields[k]), source, &place)?;
        if let Some(simulation_box) = simulation_box {
            point = simulation_box.position_of_scaled(point);
        }
        let id = match id_column {
            Some(k) => fields[k].parse::<u64>().map_err(|_| {
                InputError::new(
                    source,
                    &place,
                    format!("the atom id must be a whole number, got `{}`", fields[k]),
                )
            })?,
            None => 0,
        };
        atoms.push((id, *line, point));
    }
    let periodic_box = frame
        .simulation_box
        .and_then(|simulation_box| simulation_box.periodic_lengths());
    if id_column.is_none() {
        return Ok(PointsWithIds {
            points: atoms.into_iter().map(|(_, _, point)| point).collect(),
            atom_ids: None,
            periodic_box,
        });
    }
    Ok(PointsWithIds {
        periodic_box,
        ..sorted_by_id(atoms, source)?
    })
}

/// The column of x in a data file's `Atoms` rows for each atom style that write_data names
/// after `Atoms #` (x, y, z follow it; image flags may come after them).
const DATA_STYLES: [(&str, usize); 11] = [
    ("atomic", 2),
    ("charge", 3),
    ("bond", 3),
    ("angle", 3),
    ("molecular", 3),
    ("dpd", 3),
    ("full", 4),
    ("sphere", 4),
    ("ellipsoid", 4),
    ("sph", 5),
    ("bpm/sphere", 5),
];

/// Whether `text` begins as a LAMMPS data file does: its first line (a free comment) names it,
/// as write_data's `LAMMPS data file via write_data` does.
pub fn is_lammps_data(text: &[u8]) -> bool {
    let first = text.split(|&b| b == b'\n').next().unwrap_or_default();
    first.windows(16).any(|w| w == b"LAMMPS data file")
}

/// Parses a LAMMPS data file (read_data's format, as write_data writes it): the positions of
/// its `Atoms` section, in atom-id order, with the ids; `source` names it in errors. The atom
/// style is read from the section's comment (`Atoms # atomic`); without one, rows of 5 or 8
/// values are atomic.
pub fn parse_lammps_data(text: &str, source: &str) -> Result<PointsWithIds, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    // Line 1 is a comment; the header counts the atoms, the sections follow.
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(k, line)| (k + 1, line))
        .skip(1);
    let mut count = None;
    let mut style = None;
    for (number, line) in lines.by_ref() {
        let (content, comment) = line.split_once('#').unwrap_or((line, ""));
        let words: Vec<&str> = content.split_whitespace().collect();
        if let [atoms, "atoms"] = words[..] {
            count = Some(atoms.parse::<usize>().map_err(|_| {
                error(
                    number,
                    format!("the number of atoms must be a count, got `{atoms}`"),
                )
            })?);
        }
        if words.first() == Some(&"Atoms") {
            style = Some((number, comment.split_whitespace().next().unwrap_or("")));
            break;
        }
    }
    let Some((atoms_line, style)) = style else {
        return Err(InputError::new(source, "", "holds no Atoms section"));
    };
    let Some(count) = count else {
        return Err(error(
            atoms_line,
            "the Atoms section comes before the header counts the atoms (`N atoms`)".into(),
        ));
    };
    let column = match DATA_STYLES.iter().find(|(name, _)| *name == style) {
        Some(&(_, column)) => Some(column),
        None if style.is_empty() => None,
        None => {
            return Err(error(
                atoms_line,
                format!(
                    "atom style `{style}` is not read: give the points as a dump of x y z (write_dump all custom FILE id x y z)"
                ),
            ));
        }
    };
    let mut atoms: Vec<(u64, usize, [f64; 3])> = Vec::with_capacity(count.min(1 << 24));
    for (number, line) in lines {
        if atoms.len() == count {
            break;
        }
        let content = line.split_once('#').map_or(line, |(content, _)| content);
        let fields: Vec<&str> = content.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        if fields[0].starts_with(|c: char| c.is_ascii_alphabetic()) {
            // The next section's keyword (Velocities, Bonds): the atoms end here.
            break;
        }
        let place = format!("line {number}");
        let x = match column {
            Some(column) => column,
            None if fields.len() == 5 || fields.len() == 8 => 2,
            None => {
                return Err(error(
                    number,
                    format!(
                        "holds {} values and the Atoms section names no atom style: write_data writes `Atoms # atomic`",
                        fields.len()
                    ),
                ));
            }
        };
        if fields.len() < x + 3 {
            return Err(error(
                number,
                format!(
                    "atom {} needs x, y and z in columns {} to {}, got `{}`",
                    atoms.len(),
                    x + 1,
                    x + 3,
                    content.trim()
                ),
            ));
        }
        let id = fields[0].parse::<u64>().map_err(|_| {
            error(
                number,
                format!("the atom id must be a whole number, got `{}`", fields[0]),
            )
        })?;
        let point = point_of_text([fields[x], fields[x + 1], fields[x + 2]], source, &place)?;
        atoms.push((id, number, point));
    }
    if atoms.len() < count {
        return Err(InputError::new(
            source,
            "",
            format!(
                "holds {} atoms where the header counts {count}",
                atoms.len()
            ),
        ));
    }
    sorted_by_id(atoms, source)
}

/// Atoms `(id, line, position)` in id order, their ids distinct, as points with their ids.
fn sorted_by_id(
    mut atoms: Vec<(u64, usize, [f64; 3])>,
    source: &str,
) -> Result<PointsWithIds, InputError> {
    // Ids are distinct, so an unstable sort gives one order.
    atoms.sort_unstable_by_key(|&(id, line, _)| (id, line));
    if let Some(pair) = atoms.windows(2).find(|pair| pair[0].0 == pair[1].0) {
        return Err(InputError::new(
            source,
            format!("line {}", pair[1].1),
            format!(
                "atom id {} is on line {} too: ids are distinct",
                pair[1].0, pair[0].1
            ),
        ));
    }
    Ok(PointsWithIds {
        atom_ids: Some(atoms.iter().map(|&(id, _, _)| id).collect()),
        points: atoms.into_iter().map(|(_, _, point)| point).collect(),
        periodic_box: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dump(columns: &str, rows: &str) -> String {
        let count = rows.lines().count();
        format!(
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{count}\nITEM: BOX BOUNDS pp pp pp\n0 10\n-5 5\n0 2\nITEM: ATOMS {columns}\n{rows}"
        )
    }

    #[test]
    fn atoms_are_points_in_atom_id_order() {
        let read =
            parse_lammps_dump(&dump("id type x y z", "7 1 1 2 3\n2 1 4 5 6\n"), "d").unwrap();
        assert_eq!(read.points, [[4.0, 5.0, 6.0], [1.0, 2.0, 3.0]]);
        assert_eq!(read.atom_ids, Some(vec![2, 7]));
        // Without ids, file order; unwrapped positions.
        let read = parse_lammps_dump(&dump("type xu yu zu", "1 1 2 3\n1 4 5 6\n"), "d").unwrap();
        assert_eq!(read.points, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(read.atom_ids, None);
        // `dump atom`'s scaled positions, through the box.
        let read = parse_lammps_dump(&dump("id type xs ys zs", "1 1 0.5 0.5 1\n"), "d").unwrap();
        assert_eq!(read.points, [[5.0, 0.0, 2.0]]);
        // Wrapped positions are taken over the others.
        let read = parse_lammps_dump(&dump("id xs ys zs x y z", "1 0 0 0 1 2 3\n"), "d").unwrap();
        assert_eq!(read.points, [[1.0, 2.0, 3.0]]);
    }

    #[test]
    fn data_files_are_read_by_their_atom_style() {
        let data = |style: &str, rows: &str| {
            format!(
                "LAMMPS data file\n\n{} atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nMasses\n\n1 1\n\nAtoms{style}\n\n{rows}\nVelocities\n\n1 0 0 0\n",
                rows.lines().count()
            )
        };
        let read = parse_lammps_data(
            &data(
                " # atomic",
                "2 1 0.5 0.5 0.5 0 0 0\n1 1 0.1 0.2 0.3 1 0 0\n",
            ),
            "d",
        )
        .unwrap();
        assert_eq!(read.points, [[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]]);
        assert_eq!(read.atom_ids, Some(vec![1, 2]));
        // Charges before the positions; no style named, five values: atomic.
        let charge = parse_lammps_data(&data(" # charge", "1 1 -0.5 0.1 0.2 0.3\n"), "d").unwrap();
        assert_eq!(charge.points, [[0.1, 0.2, 0.3]]);
        let bare = parse_lammps_data(&data("", "1 1 0.1 0.2 0.3\n"), "d").unwrap();
        assert_eq!(bare.points, [[0.1, 0.2, 0.3]]);
        let cases = [
            (
                data(" # hybrid", "1 1 0.1 0.2 0.3\n"),
                "line 14",
                "atom style `hybrid`",
            ),
            (
                data("", "1 1 0 0.1 0.2 0.3\n"),
                "line 16",
                "names no atom style",
            ),
            (
                data(" # full", "1 0 1 0 0.1 0.2\n"),
                "line 16",
                "columns 5 to 7",
            ),
            (
                data(" # atomic", "1 1 0.1 0.2 0.3\n1 1 0 0 0\n"),
                "line 17",
                "atom id 1 is on line 16",
            ),
            (
                "LAMMPS data file\n\n1 atoms\n".into(),
                "",
                "no Atoms section",
            ),
        ];
        for (text, field, words) in cases {
            let error = parse_lammps_data(&text, "d").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
        // Fewer rows than counted: the Velocities section is no atom.
        let short = data(" # atomic", "1 1 0.1 0.2 0.3\n").replace("1 atoms", "2 atoms");
        let error = parse_lammps_data(&short, "d").unwrap_err();
        assert!(
            error
                .message
                .contains("holds 1 atoms where the header counts 2"),
            "{error}"
        );
    }

    #[test]
    fn bad_atoms_are_refused_naming_the_line() {
        let cases = [
            (dump("id type", "1 1\n"), "", "no positions"),
            (dump("id x y z", "1 0 0 0\n1 1 1 1\n"), "line 11", "atom id 1 is on line 10"),
            (dump("id x y z", "-1 0 0 0\n"), "line 10", "whole number"),
            (dump("id x y z", "1 0 nan 0\n"), "line 10", "finite"),
            (dump("id x y z", "1 0 zero 0\n"), "line 10", "y is not a number"),
            (
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n0\nITEM: ENTRIES c_p[1] c_p[2]\n"
                    .into(),
                "",
                "dump local",
            ),
            (
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS abc origin pp pp pp\n1 0 0 0\n0 1 0 0\n0 0 1 0\nITEM: ATOMS id xs ys zs\n1 0 0 0\n".into(),
                "",
                "general triclinic",
            ),
        ];
        for (text, field, words) in cases {
            let error = parse_lammps_dump(&text, "d").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
    }
}
