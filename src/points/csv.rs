//! CSV point files: the header `x,y,z`, then one point per line, three finite numbers. A
//! UTF-8 byte-order mark and Windows line ends are accepted.

use super::finite_point;
use crate::error::InputError;

/// Parses CSV point text; `source` names it in errors.
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    if columns != ["x", "y", "z"] {
        return Err(InputError::new(
            source,
            "line 1",
            format!("the header must be `x,y,z`, got `{header}`"),
        ));
    }
    let mut points = Vec::new();
    for (index, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let field = format!("line {}", index + 1);
        let values: Vec<&str> = line.split(',').map(str::trim).collect();
        if values.len() != 3 {
            return Err(InputError::new(
                source,
                field,
                format!("expected 3 values x,y,z, found {}: `{line}`", values.len()),
            ));
        }
        let mut point = [0.0f64; 3];
        for (axis, value) in values.iter().enumerate() {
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
}
