//! CSV point files: a header naming the columns (or none, for three), then one point per line. The coordinates are
//! the columns named `x`, `y` and `z` (any case, quoted or not, a unit such as `[m]` after
//! the name allowed), or ParaView's `Points:0`, `Points:1`, `Points:2` (or `position:0`,
//! `pos:0`, … as a record array's 3-vector field names its columns, or DualSPHysics'
//! `Pos.x [m]`); other columns (ids, velocities, densities) are ignored, but every
//! line must have as many fields as the header. The fields are separated by commas, or by
//! semicolons, tabs or spaces where the header has no comma (the separator is the header's;
//! there a decimal comma, as spreadsheets in many locales write `0,5`, reads as 0.5).
//! Lines starting with `#` are comments, except a commented header (`# x,y,z`, as
//! `numpy.savetxt(..., header="x,y,z")` writes it). A file whose first line is three numbers
//! has no header (numpy.savetxt's default): its columns are x, y, z. A UTF-8 byte-order mark and Windows line
//! ends are accepted.

use super::point_of_text;
use crate::error::InputError;

/// The column of each coordinate in a header's `columns`, by name (lower case): `x`, `y`
/// and `z`, or the components of a 3-vector named `points`, `position`, `positions` or `pos`:
/// `:0` to `:2` (ParaView's `Points:0`), or `.x`, `_x` and the like (DualSPHysics' `Pos.x`).
/// A unit after the name in brackets or parentheses (`x [m]`, `Pos.x [m]`, `x (m)`) is no part
/// of it. CSV headers and the fields of `.npy` record arrays name them alike.
pub(super) fn coordinate_columns(columns: &[String]) -> Result<[usize; 3], String> {
    let component = |suffix: &str| match suffix {
        "0" | "x" => Some(0),
        "1" | "y" => Some(1),
        "2" | "z" => Some(2),
        _ => None,
    };
    let mut found = [None; 3];
    for (index, name) in columns.iter().enumerate() {
        let name = without_unit(name);
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => match name.rsplit_once([':', '.', '_']) {
                Some(("points" | "position" | "positions" | "pos", suffix)) => {
                    match component(suffix) {
                        Some(axis) => axis,
                        None => continue,
                    }
                }
                _ => continue,
            },
        };
        if let Some(before) = found[axis] {
            return Err(format!(
                "names {} twice (columns {} and {})",
                ["x", "y", "z"][axis],
                before + 1,
                index + 1
            ));
        }
        found[axis] = Some(index);
    }
    match found {
        [Some(x), Some(y), Some(z)] => Ok([x, y, z]),
        _ => {
            let missing: Vec<&str> = (0..3)
                .filter(|&axis| found[axis].is_none())
                .map(|axis| ["x", "y", "z"][axis])
                .collect();
            Err(format!(
                "must name the columns x, y and z (it lacks {})",
                missing.join(", ")
            ))
        }
    }
}

/// A column's name without the unit a header may write after it, in brackets or parentheses:
/// `x [m]` is `x`, `pos.x (m)` is `pos.x`.
fn without_unit(name: &str) -> &str {
    let name = name.trim();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if name.ends_with(close)
            && let Some(start) = name.rfind(open)
            && start > 0
        {
            return name[..start].trim_end();
        }
    }
    name
}

/// How the fields of a line are separated: by the first of a comma, a semicolon and a tab that
/// the header holds, or else by runs of spaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Separator {
    /// One character: a comma, a semicolon or a tab.
    Character(char),
    /// Runs of spaces or tabs.
    Spaces,
}

impl Separator {
    /// The separator of a file whose first line (its header, or its first row) is `header`.
    pub(crate) fn of_header(header: &str) -> Self {
        [',', ';', '\t']
            .into_iter()
            .find(|&c| header.contains(c))
            .map_or(Separator::Spaces, Separator::Character)
    }

    /// What separates the fields, for messages: `commas`, `semicolons`, `tabs` or `spaces`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Separator::Character(',') => "commas",
            Separator::Character(';') => "semicolons",
            Separator::Character(_) => "tabs",
            Separator::Spaces => "spaces",
        }
    }

    /// A line without the blanks at its ends, tabs kept: a tab may separate an empty first
    /// field (pandas' `to_csv(sep="\t")` heads its index column so) or an empty last one.
    pub(crate) fn trim_line(line: &str) -> &str {
        line.trim_matches(|c: char| c.is_whitespace() && c != '\t')
    }

    /// The fields of `line`, each trimmed and unquoted.
    pub(crate) fn fields(self, line: &str) -> Vec<&str> {
        fn unquote(field: &str) -> &str {
            field.trim().trim_matches('"').trim()
        }
        match self {
            Separator::Character(c) => line.split(c).map(unquote).collect(),
            Separator::Spaces => line.split_whitespace().map(unquote).collect(),
        }
    }
}

/// The header among the first lines of `lines`: the first that is neither blank nor a `#`
/// comment, or a commented one that names the coordinates (`# x,y,z`); its line number (from 1)
/// and text without the `#`.
fn header_line<'a>(lines: &mut impl Iterator<Item = (usize, &'a str)>) -> (usize, &'a str) {
    let mut last = 0;
    for (index, line) in lines.by_ref() {
        last = index;
        let line = Separator::trim_line(line);
        let Some(comment) = line.strip_prefix('#') else {
            if line.trim().is_empty() {
                continue;
            }
            return (index + 1, line);
        };
        let commented = Separator::trim_line(comment.trim_start_matches('#'));
        if coordinate_columns(&header_names(commented)).is_ok() {
            return (index + 1, commented);
        }
    }
    (last + 1, "")
}

/// The column names of `header`, in lower case, split by its own separator.
fn header_names(header: &str) -> Vec<String> {
    Separator::of_header(header)
        .fields(header)
        .iter()
        .map(|name| name.to_ascii_lowercase())
        .collect()
}

/// Parses CSV point text; `source` names it in errors.
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let (header_number, header) = header_line(&mut lines);
    let separator = Separator::of_header(header);
    let columns = header_names(header);
    let numbers = !columns.is_empty() && columns.iter().all(|c| c.parse::<f64>().is_ok());
    // Three numbers and no header, as numpy.savetxt, MATLAB's writematrix and Julia's
    // writedlm write points by default: the columns are x, y and z, and the first line a row.
    let headerless = numbers && columns.len() == 3;
    let axes = if headerless {
        [0, 1, 2]
    } else {
        coordinate_columns(&columns).map_err(|message| {
            let message = if numbers {
                format!(
                    "holds {} numbers where the header belongs: a file with no header is read only as three columns x, y, z; name the columns on a first line, such as `id,x,y,z` (numpy.savetxt(..., header=\"x,y,z\") writes one)",
                    columns.len()
                )
            } else {
                format!("the header {message}")
            };
            InputError::new(
                source,
                format!("line {header_number}"),
                format!("{message}: `{header}`"),
            )
        })?
    };
    let mut points = Vec::new();
    let first_row = headerless.then_some((header_number - 1, header));
    for (index, line) in first_row.into_iter().chain(lines) {
        let line = Separator::trim_line(line);
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let field = format!("line {}", index + 1);
        let values = separator.fields(line);
        if values.len() != columns.len() {
            return Err(InputError::new(
                source,
                field,
                format!(
                    "expected {} values as the header names, found {} split at {} as the header is: `{line}`",
                    columns.len(),
                    values.len(),
                    separator.name()
                ),
            ));
        }
        points.push(point_of_text(
            axes.map(|column| values[column]),
            source,
            &field,
        )?);
        if points.len() > super::MAX_PARTICLES {
            return Err(InputError::new(
                source,
                field,
                format!("more than {} particles", super::MAX_PARTICLES),
            ));
        }
    }
    if points.is_empty() {
        return Err(InputError::new(
            source,
            "",
            "holds no particles after the header",
        ));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_errors_name_the_line() {
        assert!(parse_csv("x,y,z\n1,2,3\n", "p.csv").is_ok());
        assert!(parse_csv("x, y, z\r\n1,2,3\r\n", "p.csv").is_ok());
        assert!(parse_csv("\u{feff}x,y,z\n1,2,3\n", "p.csv").is_ok());
        assert_eq!(parse_csv("a,b,c\n", "p.csv").unwrap_err().field, "line 1");
        assert_eq!(
            parse_csv("x,y,z\n1,2\n", "p.csv").unwrap_err().field,
            "line 2"
        );
        let nan = parse_csv("x,y,z\n0,0,0\n1,NaN,3\n", "p.csv").unwrap_err();
        assert_eq!(nan.field, "line 3");
        assert!(nan.message.contains("finite"), "{nan}");
        assert!(parse_csv("x,y,z\n1,two,3\n", "p.csv").is_err());
        assert!(parse_csv("x,y,z\n", "p.csv").is_err());
    }

    #[test]
    fn columns_are_picked_by_name_and_the_others_ignored() {
        let points =
            parse_csv("id,Z,\"y\",X,density\n7,3,2,1,1000\n8,6,5,4,n/a\n", "p.csv").unwrap();
        assert_eq!(points, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        let paraview = parse_csv(
            "\"Points:0\",\"Points:1\",\"Points:2\",\"v\"\n1,2,3,0\n",
            "p.csv",
        );
        assert_eq!(paraview.unwrap(), [[1.0, 2.0, 3.0]]);
        let vector = parse_csv("pos:2,m,Pos:0,pos:1\n3,9,1,2\n", "p.csv");
        assert_eq!(vector.unwrap(), [[1.0, 2.0, 3.0]]);
        let other = parse_csv("vel:0,vel:1,vel:2\n1,2,3\n", "p.csv").unwrap_err();
        assert!(other.message.contains("lacks x, y, z"), "{other}");
        // Units after the names, and components after a dot or an underscore: DualSPHysics'
        // PartVTK writes `Pos.x [m];...;Vel.x [m/s];...`, spreadsheets `x (m)`, pandas `pos_x`.
        for text in [
            "Pos.x [m];Pos.y [m];Pos.z [m];Idp;Vel.x [m/s];Vel.y [m/s];Vel.z [m/s];Rhop [kg/m^3];Type;\n\
             1;2;3;0;0.5;0.5;0.5;1000;3;\n",
            "\"x (m)\",\"y (m)\",\"z (m)\"\n1,2,3\n",
            "x[m],y[m],z[m]\n1,2,3\n",
            "pos_x,pos_y,pos_z,vel_x\n1,2,3,4\n",
            "position.z,position.y,position.x\n3,2,1\n",
        ] {
            assert_eq!(
                parse_csv(text, "p.csv").unwrap(),
                [[1.0, 2.0, 3.0]],
                "{text:?}"
            );
        }
        for text in [
            "vel.x,vel.y,vel.z\n1,2,3\n",
            "[m],y,z\n1,2,3\n",
            "pos.w,y,z\n1,2,3\n",
        ] {
            let refused = parse_csv(text, "p.csv").unwrap_err();
            assert!(refused.message.contains("lacks x"), "{text:?}: {refused}");
        }
    }

    #[test]
    fn separators_comments_and_commented_headers_read_as_numpy_and_spreadsheets_write_them() {
        let expected = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]];
        for text in [
            // numpy.savetxt(f, p, header="x y z") and with delimiter=",".
            "# x y z\n1.0 2.0 3.0\n4.0 5.0 6.0\n",
            "# x,y,z\n1,2,3\n4,5,6\n",
            // Comments before the header and between the rows, a footer.
            "# made by a solver\n\nx,y,z\n1,2,3\n# step 2\n4,5,6\n# end\n",
            "x;y;z\n1;2;3\n4;5;6\n",
            "x\ty\tz\n1\t2\t3\n4\t5\t6\n",
            // pandas' to_csv(sep="\t"): the index column's name is empty, so the header
            // starts with a tab; a blank line of tabs is blank.
            "\tx\ty\tz\n0\t1\t2\t3\n\t\t\n1\t4\t5\t6\n",
            "  x   y   z\n 1  2   3\n4 5 6\n",
        ] {
            assert_eq!(parse_csv(text, "p.csv").unwrap(), expected, "{text:?}");
        }
        // The separator is the header's: a row separated otherwise has the wrong count.
        let mixed = parse_csv("x;y;z\n1,2,3\n", "p.csv").unwrap_err();
        assert!(mixed.message.contains("expected 3 values"), "{mixed}");
        assert!(mixed.message.contains("split at semicolons"), "{mixed}");
        // No header: three numbers a line are x, y, z (numpy.savetxt's default), any other
        // count is refused saying so, on the line where a header was looked for.
        for text in [
            "# note\n1 2 3\n4 5 6\n",
            "1.0,2.0,3.0\n4,5,6\n",
            "1;2;3\n# end\n4;5;6\n",
        ] {
            assert_eq!(parse_csv(text, "p.txt").unwrap(), expected, "{text:?}");
        }
        let row = parse_csv("1,2,3\n4,five,6\n", "p.txt").unwrap_err();
        assert_eq!(row.field, "line 2", "{row}");
        let bare = parse_csv("# note\n7 1 2 3\n8 4 5 6\n", "p.txt").unwrap_err();
        assert_eq!(bare.field, "line 2");
        assert!(
            bare.message
                .contains("holds 4 numbers where the header belongs"),
            "{bare}"
        );
        let comments_only = parse_csv("# a\n# b\n", "p.csv").unwrap_err();
        assert!(
            comments_only.message.contains("lacks x, y, z"),
            "{comments_only}"
        );
        let lacking = parse_csv("x,y,w\n1,2,3\n", "p.csv").unwrap_err();
        assert!(lacking.message.contains("lacks z"), "{lacking}");
        let twice = parse_csv("x,y,z,X\n1,2,3,4\n", "p.csv").unwrap_err();
        assert!(twice.message.contains("x twice"), "{twice}");
        let short = parse_csv("x,y,z,id\n1,2,3\n", "p.csv").unwrap_err();
        assert_eq!(short.field, "line 2");
        assert!(short.message.contains("expected 4 values"), "{short}");
    }
}
