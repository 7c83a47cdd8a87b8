//! Legacy VTK point files (VTK's "simple legacy format", versions 2 to 5): the header line
//! `# vtk DataFile Version x.y`, a title line, `ASCII` or `BINARY`, a `DATASET` of type
//! `POLYDATA`, `UNSTRUCTURED_GRID` or `STRUCTURED_GRID`, then `POINTS n float|double` and its
//! `3n` coordinates: whitespace-separated text, or big-endian binary right after the line.
//! `FIELD` data before the points (as VTK's own writer puts a dataset's field data, a time
//! value say) is skipped; everything after the points (cells, point data) is ignored.
//! ParaView, VTK itself, meshio and neighbench's own `--vtk` output write such files.

use super::{HeaderLines, Tokens, finite_point};
use crate::error::InputError;

/// The first three lines of a legacy VTK file: the version, the title, then ASCII or
/// BINARY; returns whether the body is binary.
fn read_preamble(lines: &mut HeaderLines, source: &str) -> Result<bool, InputError> {
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    match lines.next_line() {
        Some((_, first)) if first.starts_with("# vtk DataFile Version") => {}
        _ => {
            return Err(error(
                1,
                "a legacy VTK file starts with `# vtk DataFile Version`".into(),
            ));
        }
    }
    lines
        .next_line()
        .ok_or_else(|| error(2, "the file ends before its title line".into()))?;
    match lines
        .next_line()
        .map(|(n, l)| (n, l.trim().to_ascii_uppercase()))
    {
        Some((_, form)) if form == "ASCII" => Ok(false),
        Some((_, form)) if form == "BINARY" => Ok(true),
        Some((n, form)) => Err(error(n, format!("must be ASCII or BINARY, got `{form}`"))),
        None => Err(error(3, "the file ends before ASCII or BINARY".into())),
    }
}

/// The count and the width in bytes (4 or 8) of a `POINTS n float|double` line, `number`.
fn points_line(
    words: &[&str],
    line: &str,
    number: usize,
    source: &str,
) -> Result<(usize, usize), InputError> {
    let error = |message: String| InputError::new(source, format!("line {number}"), message);
    let count = words
        .get(1)
        .and_then(|n| n.parse::<usize>().ok())
        .ok_or_else(|| error(format!("`{line}` must be `POINTS n float|double`")))?;
    let width = match words.get(2).map(|t| t.to_ascii_lowercase()).as_deref() {
        Some("float") => 4,
        Some("double") => 8,
        _ => {
            return Err(error(format!(
                "the points' type must be float or double: `{line}`"
            )));
        }
    };
    if count > super::MAX_PARTICLES {
        return Err(error(format!(
            "{count} points, more than {}",
            super::MAX_PARTICLES
        )));
    }
    Ok((count, width))
}

/// Parses a legacy VTK file's points; `source` names it in errors.
pub fn parse_vtk(bytes: &[u8], source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    let mut lines = HeaderLines::new(bytes);
    let binary = read_preamble(&mut lines, source)?;
    // DATASET, then (structured grids) DIMENSIONS, then POINTS.
    let mut dataset = None;
    let (count, width) = loop {
        let Some((number, line)) = lines.next_line() else {
            return Err(error(
                lines.line(),
                "the file ends before a `POINTS n float|double` line".into(),
            ));
        };
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.first().map(|w| w.to_ascii_uppercase()).as_deref() {
            None => continue,
            Some("DATASET") => {
                let kind = words
                    .get(1)
                    .map(|w| w.to_ascii_uppercase())
                    .unwrap_or_default();
                if !["POLYDATA", "UNSTRUCTURED_GRID", "STRUCTURED_GRID"].contains(&kind.as_str()) {
                    return Err(error(
                        number,
                        format!(
                            "DATASET must be POLYDATA, UNSTRUCTURED_GRID or STRUCTURED_GRID to hold points, got `{}`",
                            words.get(1).unwrap_or(&"")
                        ),
                    ));
                }
                dataset = Some(kind);
            }
            Some("DIMENSIONS") if dataset.is_some() => {}
            Some("FIELD") => skip_field(&mut lines, &words, binary, bytes, source)?,
            Some("POINTS") if dataset.is_some() => {
                break points_line(&words, line, number, source)?;
            }
            Some(_) if dataset.is_none() => {
                return Err(error(
                    number,
                    format!("expected a DATASET line, got `{line}`"),
                ));
            }
            Some(_) => {
                return Err(error(
                    number,
                    format!("expected the POINTS line, got `{line}`"),
                ));
            }
        }
    };
    if binary {
        read_binary(bytes, lines.offset(), count, width, source)
    } else {
        let mut tokens = Tokens::new(bytes, lines.offset(), lines.line() + 1);
        (0..count)
            .map(|k| {
                let line = tokens.line;
                let point = [
                    tokens.number(source, &format!("x of point {k}"))?,
                    tokens.number(source, &format!("y of point {k}"))?,
                    tokens.number(source, &format!("z of point {k}"))?,
                ];
                finite_point(point, source, &format!("line {line}"))
            })
            .collect()
    }
}

/// Bytes per value of a FIELD array's type in a binary legacy VTK file.
fn field_type_width(kind: &str) -> Option<u64> {
    match kind {
        "bit" | "char" | "unsigned_char" => Some(1),
        "short" | "unsigned_short" => Some(2),
        "int" | "unsigned_int" | "float" => Some(4),
        "long" | "unsigned_long" | "double" | "vtkidtype" => Some(8),
        _ => None,
    }
}

/// Skips a `FIELD name n` block: `n` arrays, each a line `name components tuples type` and
/// its `components · tuples` values (text tokens, or big-endian binary right after the line).
fn skip_field(
    lines: &mut HeaderLines,
    words: &[&str],
    binary: bool,
    bytes: &[u8],
    source: &str,
) -> Result<(), InputError> {
    let field_line = lines.line();
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    let arrays = words
        .get(2)
        .and_then(|n| n.parse::<usize>().ok())
        .ok_or_else(|| error(field_line, "a FIELD line is `FIELD name arrays`".into()))?;
    for _ in 0..arrays {
        let (number, line) = loop {
            match lines.next_line() {
                Some((_, line)) if line.trim().is_empty() => continue,
                Some(found) => break found,
                None => {
                    return Err(error(
                        lines.line(),
                        "the file ends inside a FIELD block".into(),
                    ));
                }
            }
        };
        let parts: Vec<&str> = line.split_whitespace().collect();
        let (components, tuples, kind) = match parts.as_slice() {
            [_, components, tuples, kind] => (
                components.parse::<u64>().ok(),
                tuples.parse::<u64>().ok(),
                kind.to_ascii_lowercase(),
            ),
            _ => (None, None, String::new()),
        };
        let values = components
            .zip(tuples)
            .and_then(|(c, t)| c.checked_mul(t))
            .ok_or_else(|| {
                error(
                    number,
                    format!("a FIELD array line is `name components tuples type`, got `{line}`"),
                )
            })?;
        if binary {
            let width = field_type_width(&kind)
                .ok_or_else(|| error(number, format!("unknown FIELD array type `{kind}`")))?;
            let end = values
                .checked_mul(width)
                .and_then(|size| size.checked_add(lines.offset() as u64))
                .filter(|&end| end <= bytes.len() as u64)
                .ok_or_else(|| error(number, "the file ends inside a FIELD array".into()))?;
            // The binary values end with a newline of their own, which the next line read skips.
            lines.skip_to(end as usize, lines.line());
        } else {
            let mut tokens = Tokens::new(bytes, lines.offset(), lines.line() + 1);
            for _ in 0..values {
                if tokens.next_token().is_none() {
                    return Err(error(
                        tokens.line,
                        "the file ends inside a FIELD array".into(),
                    ));
                }
            }
            // Past the rest of the last value's line.
            let rest = bytes[tokens.position..].iter().position(|&b| b == b'\n');
            let (offset, line) = match rest {
                Some(newline) => (tokens.position + newline + 1, tokens.line),
                None => (bytes.len(), tokens.line),
            };
            lines.skip_to(offset, line);
        }
    }
    Ok(())
}

/// `count` big-endian points of `width`-byte floats from byte `start`.
fn read_binary(
    bytes: &[u8],
    start: usize,
    count: usize,
    width: usize,
    source: &str,
) -> Result<Vec<[f64; 3]>, InputError> {
    let needed = count * 3 * width;
    let available = bytes.len().saturating_sub(start);
    if available < needed {
        return Err(InputError::new(
            source,
            format!("byte {}", start + available),
            format!(
                "the file ends inside the binary points: {count} points need {needed} bytes from byte {start}, {available} are there"
            ),
        ));
    }
    let body = &bytes[start..start + needed];
    (0..count)
        .map(|k| {
            let value = |axis: usize| {
                let at = (3 * k + axis) * width;
                if width == 4 {
                    f32::from_be_bytes(body[at..at + 4].try_into().unwrap()) as f64
                } else {
                    f64::from_be_bytes(body[at..at + 8].try_into().unwrap())
                }
            };
            finite_point(
                [value(0), value(1), value(2)],
                source,
                &format!("byte {}", start + 3 * k * width),
            )
        })
        .collect()
}
