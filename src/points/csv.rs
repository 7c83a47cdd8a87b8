//! CSV point files: a header naming the columns, then one point per line. The coordinates are
//! the columns named `x`, `y` and `z` (any case, quoted or not), or ParaView's `Points:0`,
//! `Points:1`, `Points:2` (or `position:0`, `pos:0`, … as a record array's 3-vector field
//! names its columns); other columns (ids, velocities, densities) are ignored, but every
//! line must have as many fields as the header. A UTF-8 byte-order mark and Windows line ends
//! are accepted.

use super::finite_point;
use crate::error::InputError;

/// The column of each coordinate in a header's `columns`, by name (lower case): `x`, `y`
/// and `z`, or the components `:0` to `:2` of a 3-vector named `points`, `position`,
/// `positions` or `pos`. CSV headers and the fields of `.npy` record arrays name them alike.
pub(super) fn coordinate_columns(columns: &[String]) -> Result<[usize; 3], String> {
    let mut found = [None; 3];
    for (index, name) in columns.iter().enumerate() {
        let axis = match name.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => match name.split_once(':') {
                Some(("points" | "position" | "positions" | "pos", "0")) => 0,
                Some(("points" | "position" | "positions" | "pos", "1")) => 1,
                Some(("points" | "position" | "positions" | "pos", "2")) => 2,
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

/// Parses CSV point text; `source` names it in errors.
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    let unquote = |field: &str| field.trim().trim_matches('"').trim().to_ascii_lowercase();
    let columns: Vec<String> = header.split(',').map(unquote).collect();
    let axes = coordinate_columns(&columns).map_err(|message| {
        InputError::new(
            source,
            "line 1",
            format!("the header {message}: `{header}`"),
        )
    })?;
    let mut points = Vec::new();
    for (index, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let field = format!("line {}", index + 1);
        let values: Vec<&str> = line
            .split(',')
            .map(|v| v.trim().trim_matches('"'))
            .collect();
        if values.len() != columns.len() {
            return Err(InputError::new(
                source,
                field,
                format!(
                    "expected {} values as the header names, found {}: `{line}`",
                    columns.len(),
                    values.len()
                ),
            ));
        }
        let mut point = [0.0f64; 3];
        for (axis, column) in axes.iter().enumerate() {
            let value = values[*column];
            point[axis] = value.parse().map_err(|_| {
                InputError::new(
                    source,
                    &field,
                    format!("{} is not a number: `{value}`", ["x", "y", "z"][axis]),
                )
            })?;
        }
        points.push(finite_point(point, source, &field)?);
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
        let lacking = parse_csv("x,y,w\n1,2,3\n", "p.csv").unwrap_err();
        assert!(lacking.message.contains("lacks z"), "{lacking}");
        let twice = parse_csv("x,y,z,X\n1,2,3,4\n", "p.csv").unwrap_err();
        assert!(twice.message.contains("x twice"), "{twice}");
        let short = parse_csv("x,y,z,id\n1,2,3\n", "p.csv").unwrap_err();
        assert_eq!(short.field, "line 2");
        assert!(short.message.contains("expected 4 values"), "{short}");
    }
}
