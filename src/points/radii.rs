//! Per-particle radii from a file (`check --radii`, `bench --radii`): a NumPy `.npy` array of
//! shape (N,) or (N, 1), or text with one value per line (an optional header line such as `h`
//! first; blank lines skipped), either of them gzip-compressed (`h.txt.gz`). The values are
//! read in point order; their count and range are
//! checked against the points by `SearchProblem::validate`.

use std::path::Path;

use crate::error::InputError;

/// The radii in `path`, in file order.
pub fn read_radii(path: &Path) -> Result<Vec<f64>, InputError> {
    let source = path.display().to_string();
    let (bytes, named) = crate::io::read_input(path, &source)?;
    let path = named.as_path();
    if path.extension().is_some_and(|e| e == "npy") || bytes.starts_with(crate::io::NPY_MAGIC) {
        return radii_from_npy(&bytes, &source);
    }
    let text = std::str::from_utf8(&bytes).map_err(|error| {
        InputError::new(
            &source,
            format!("byte {}", error.valid_up_to()),
            "is neither text (one radius per line) nor a .npy array",
        )
    })?;
    parse_radii(text, &source)
}

/// Radii as text, one per line; a first line that is not a number is a header.
pub fn parse_radii(text: &str, source: &str) -> Result<Vec<f64>, InputError> {
    let mut radii = Vec::new();
    let mut first = true;
    for (index, line) in text.lines().enumerate() {
        let line = line.trim().trim_start_matches('\u{feff}');
        if line.is_empty() {
            continue;
        }
        match line.parse::<f64>() {
            Ok(value) => radii.push(value),
            Err(_) if first && !line.contains(',') => {}
            Err(_) => {
                return Err(InputError::new(
                    source,
                    format!("line {}", index + 1),
                    format!("`{line}` is not a radius: one number per line"),
                ));
            }
        }
        first = false;
    }
    Ok(radii)
}

fn radii_from_npy(bytes: &[u8], source: &str) -> Result<Vec<f64>, InputError> {
    let array = crate::io::parse_npy(bytes, source)?;
    array.refuse_structured(
        "radii must be a plain array of shape (N,) or (N, 1)",
        source,
    )?;
    let one_column = matches!(array.shape.as_slice(), [_] | [_, 1]);
    if !one_column {
        return Err(InputError::new(
            source,
            "shape",
            format!(
                "is {:?}; radii must have the shape (N,) or (N, 1)",
                array.shape
            ),
        ));
    }
    Ok(match array.values {
        crate::io::NpyValues::Float(values) => values,
        crate::io::NpyValues::Integer(values) => values.into_iter().map(|v| v as f64).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radii_read_with_or_without_a_header_and_bad_lines_are_named() {
        assert_eq!(parse_radii("h\n0.1\n\n0.25\n", "r").unwrap(), [0.1, 0.25]);
        assert_eq!(parse_radii("0.1\n2e-1\n", "r").unwrap(), [0.1, 0.2]);
        let error = parse_radii("h\n0.1\nx\n", "r").unwrap_err();
        assert_eq!(error.field, "line 3");
        let two_columns = parse_radii("0.1,0.2\n", "r").unwrap_err();
        assert_eq!(two_columns.field, "line 1");
    }
}
