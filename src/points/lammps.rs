//! Points from a LAMMPS dump of atoms (`dump atom`, `dump custom`; one frame, walked by
//! [`crate::io::parse_dump`]): the positions of the columns `x y z`, or else `xu yu zu`
//! (unwrapped), `xs ys zs` or `xsu ysu zsu` (scaled, mapped through the dump's box). LAMMPS
//! writes atoms in its own order (spatially sorted, and split between processors), so where
//! the dump has an `id` column the points are put in atom-id order: point `k` is the atom with
//! the `k`-th smallest id, and the ids come back beside the points, so that pairs that name
//! atoms by id (a `dump local` of `compute property/local patom1 patom2`) can be mapped onto
//! points. Without an `id` column the points are the rows in file order.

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
    if id_column.is_none() {
        return Ok(PointsWithIds {
            points: atoms.into_iter().map(|(_, _, point)| point).collect(),
            atom_ids: None,
        });
    }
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
