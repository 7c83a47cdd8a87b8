//! XYZ point files, as molecular-dynamics codes, ASE and OVITO write them: the atom count on
//! the first line, a comment on the second, then one atom a line, its name and then x, y and
//! z. An extended XYZ comment (`Properties=species:S:1:pos:R:3:vel:R:3`, ASE's `extxyz`)
//! says which columns hold the positions, and the others are ignored. One frame is read; a
//! file with more (a trajectory) is refused, since checking one of them by chance would judge
//! the wrong points.

use super::point_of_text;
use crate::error::InputError;

/// The first column of the positions, from an extended XYZ comment's `Properties=`; 1 (after
/// the name) for a plain comment.
fn position_column(comment: &str, source: &str) -> Result<usize, InputError> {
    let Some(at) = comment.find("Properties=") else {
        return Ok(1);
    };
    let value = comment[at + "Properties=".len()..]
        .split_whitespace()
        .next()
        .unwrap_or("")
        .trim_matches('"');
    let error = |message: String| InputError::new(source, "line 2", message);
    let parts: Vec<&str> = value.split(':').collect();
    if !parts.len().is_multiple_of(3) {
        return Err(error(format!(
            "Properties must be name:type:count triples, got `{value}`"
        )));
    }
    let mut column = 0usize;
    for triple in parts.chunks_exact(3) {
        let count: usize = triple[2]
            .parse()
            .map_err(|_| error(format!("`{}` in Properties is not a count", triple[2])))?;
        if triple[0].eq_ignore_ascii_case("pos") {
            if count != 3 || !triple[1].eq_ignore_ascii_case("R") {
                return Err(error(format!(
                    "pos must be three reals (pos:R:3), got `{}`",
                    triple.join(":")
                )));
            }
            return Ok(column);
        }
        column = column
            .checked_add(count)
            .ok_or_else(|| error("Properties counts overflow".into()))?;
    }
    Err(error(format!(
        "Properties names no positions (pos:R:3): `{value}`"
    )))
}

/// Parses XYZ text; `source` names it in errors.
pub fn parse_xyz(text: &str, source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let first = lines.next().map_or("", |(_, line)| line.trim());
    let count: usize = first.parse().map_err(|_| {
        InputError::new(
            source,
            "line 1",
            format!("must be the number of atoms, got `{first}`"),
        )
    })?;
    if count > super::MAX_PARTICLES {
        return Err(InputError::new(
            source,
            "line 1",
            format!("{count} atoms, more than {}", super::MAX_PARTICLES),
        ));
    }
    let comment = lines.next().map_or("", |(_, line)| line);
    let column = position_column(comment, source)?;
    let mut points = Vec::with_capacity(count);
    for (index, line) in lines.by_ref() {
        if points.len() == count {
            if line.trim().is_empty() {
                continue;
            }
            return Err(InputError::new(
                source,
                format!("line {}", index + 1),
                format!(
                    "starts a second frame after the {count} atoms of the first: a trajectory; write the one frame to check (ase.io.write(file, frames[k]))"
                ),
            ));
        }
        let field = format!("line {}", index + 1);
        let values: Vec<&str> = line.split_whitespace().collect();
        if values.len() < column.saturating_add(3) {
            return Err(InputError::new(
                source,
                &field,
                format!(
                    "atom {} needs x, y and z in columns {} to {}, got `{}`",
                    points.len(),
                    column + 1,
                    column + 3,
                    line.trim()
                ),
            ));
        }
        let coordinates = [values[column], values[column + 1], values[column + 2]];
        points.push(point_of_text(coordinates, source, &field)?);
    }
    if points.len() < count {
        return Err(InputError::new(
            source,
            "",
            format!("holds {} atoms where line 1 says {count}", points.len()),
        ));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_and_extended_xyz_read_their_positions() {
        let plain = "2\ncomment\nH 1 2 3\nO 4.5 5 6e0\n";
        assert_eq!(
            parse_xyz(plain, "p.xyz").unwrap(),
            [[1.0, 2.0, 3.0], [4.5, 5.0, 6.0]]
        );
        // Positions after the velocities, by the comment's Properties; a trailing blank line.
        let extended = "1\nLattice=\"1 0 0 0 1 0 0 0 1\" Properties=species:S:1:vel:R:3:pos:R:3 pbc=\"T T T\"\nH 9 9 9 1 2 3\n\n";
        assert_eq!(parse_xyz(extended, "p.xyz").unwrap(), [[1.0, 2.0, 3.0]]);
    }

    #[test]
    fn bad_xyz_is_refused_naming_the_line() {
        let cases = [
            ("x\n\n", "line 1", "number of atoms"),
            ("2\n\nH 1 2 3\n", "", "holds 1 atoms where line 1 says 2"),
            ("1\n\nH 1 2\n", "line 3", "columns 2 to 4"),
            ("1\n\nH 1 two 3\n", "line 3", "y is not a number"),
            ("1\n\nH 1 2 3\n1\n\nH 1 2 3\n", "line 4", "second frame"),
            (
                "1\nProperties=species:S:1:vel:R:3\nH 1 2 3\n",
                "line 2",
                "no positions",
            ),
            ("1\nProperties=pos:R:2\nH 1 2\n", "line 2", "three reals"),
            ("1\nProperties=pos:R\nH 1 2 3\n", "line 2", "triples"),
            ("1\n\nH 1 2 inf\n", "line 3", "finite"),
        ];
        for (text, field, words) in cases {
            let error = parse_xyz(text, "p.xyz").unwrap_err();
            assert_eq!(error.field, field, "{text:?}: {error}");
            assert!(error.message.contains(words), "{text:?}: {error}");
        }
    }
}
