//! NumPy's `.npy` arrays, the binary way Python and C++ codes hand over points and pairs
//! without a text round trip: a point file of shape (N, 3) and a pairs file of shape (M, 2).
//! Versions 1 to 3 of the format are read, in either byte order and either memory order, for
//! the element types a coordinate or an id comes in (`f4`, `f8`, `i4`, `i8`, `u4`, `u8`).
//! Everything is checked against the file's length with checked arithmetic, and an error
//! names the byte offset or the header field.

use crate::error::InputError;

/// The first bytes of every `.npy` file.
pub const NPY_MAGIC: &[u8] = b"\x93NUMPY";

/// The values of an array, in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyValues {
    /// `f4` or `f8`, widened.
    Float(Vec<f64>),
    /// `i4`, `i8`, `u4` or `u8` (within i64), widened.
    Integer(Vec<i64>),
}

/// An array read from a `.npy` file.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Its shape, outermost first.
    pub shape: Vec<usize>,
    /// Its element type as the header names it (`<f8`).
    pub descr: String,
    /// Its values, row-major whatever the file's order.
    pub values: NpyValues,
}

impl NpyArray {
    /// The shape as `(a, b)` where the array is two-dimensional with `columns` columns, or an
    /// error naming what it is instead (`what`: "points of shape (N, 3)").
    pub fn rows_of(&self, columns: usize, what: &str, source: &str) -> Result<usize, InputError> {
        match self.shape[..] {
            [rows, c] if c == columns => Ok(rows),
            _ => Err(InputError::new(
                source,
                "shape",
                format!(
                    "is ({}); {what}",
                    self.shape
                        .iter()
                        .map(|d| d.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }
}

/// What a `.npy` header says, checked against the file's length.
struct Header {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
    little_endian: bool,
    /// `f`, `i` or `u`.
    kind: char,
    /// Bytes per element.
    size: usize,
    /// Elements.
    count: usize,
    /// Where the data starts.
    data_start: usize,
}

/// Parses the bytes of a `.npy` file; `source` names it in errors.
pub fn parse_npy(bytes: &[u8], source: &str) -> Result<NpyArray, InputError> {
    let header = read_header(bytes, source)?;
    let values = decode(&bytes[header.data_start..], &header, source)?;
    Ok(NpyArray {
        shape: header.shape,
        descr: header.descr,
        values,
    })
}

/// The header of a `.npy` file, its data's length checked.
/// The header's text and where the data starts, after the magic bytes and the version.
fn header_text<'a>(bytes: &'a [u8], source: &str) -> Result<(&'a str, usize), InputError> {
    let error = |field: &str, message: String| InputError::new(source, field, message);
    if !bytes.starts_with(NPY_MAGIC) || bytes.len() < 10 {
        return Err(error(
            "byte 0",
            "is not a .npy file (it must start with \\x93NUMPY)".into(),
        ));
    }
    let major = bytes[6];
    let (header_length, header_start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        _ => {
            return Err(error(
                "byte 6",
                format!("format version {major} is not one this reader knows (1 to 3)"),
            ));
        }
    };
    let data_start = header_start
        .checked_add(header_length)
        .filter(|&end| end <= bytes.len())
        .ok_or_else(|| {
            error(
                "byte 8",
                format!(
                    "the header length {header_length} runs past the end of the file ({} bytes)",
                    bytes.len()
                ),
            )
        })?;
    let header = std::str::from_utf8(&bytes[header_start..data_start])
        .map_err(|_| error("header", "is not text".into()))?;
    Ok((header, data_start))
}

fn read_header(bytes: &[u8], source: &str) -> Result<Header, InputError> {
    let error = |field: &str, message: String| InputError::new(source, field, message);
    let (header, data_start) = header_text(bytes, source)?;
    let descr = quoted_value(header, "descr")
        .ok_or_else(|| error("header", format!("names no 'descr': `{}`", header.trim())))?;
    let fortran_order = match word_value(header, "fortran_order") {
        Some("True") => true,
        Some("False") => false,
        _ => {
            return Err(error(
                "header",
                format!("names no 'fortran_order': `{}`", header.trim()),
            ));
        }
    };
    let shape = shape_value(header)
        .ok_or_else(|| error("header", format!("names no 'shape': `{}`", header.trim())))?;
    let (little_endian, kind, size) = element_type(&descr).ok_or_else(|| {
        error(
            "descr",
            format!(
                "is `{descr}`; points and ids must be f4, f8, i4, i8, u4 or u8 (NumPy's float32, float64, int32, int64, uint32, uint64)"
            ),
        )
    })?;
    let count = shape
        .iter()
        .try_fold(1usize, |total, &d| total.checked_mul(d))
        .ok_or_else(|| error("shape", "holds more elements than memory can".into()))?;
    let expected = count
        .checked_mul(size)
        .ok_or_else(|| error("shape", "holds more bytes than memory can".into()))?;
    let data_length = bytes.len() - data_start;
    if data_length != expected {
        return Err(error(
            &format!("byte {data_start}"),
            format!(
                "the shape ({}) of {descr} needs {expected} bytes of data, the file has {}",
                shape
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                data_length
            ),
        ));
    }
    Ok(Header {
        descr,
        fortran_order,
        shape,
        little_endian,
        kind,
        size,
        count,
        data_start,
    })
}

/// The values of `body`, the data `header` describes, row-major.
fn decode(body: &[u8], header: &Header, source: &str) -> Result<NpyValues, InputError> {
    let Header {
        fortran_order,
        ref shape,
        little_endian,
        kind,
        size,
        count,
        data_start,
        ..
    } = *header;
    let word = |k: usize| -> [u8; 8] {
        let mut raw = [0u8; 8];
        let bytes = &body[k * size..(k + 1) * size];
        if little_endian {
            raw[..size].copy_from_slice(bytes);
        } else {
            for (slot, byte) in raw[..size].iter_mut().zip(bytes.iter().rev()) {
                *slot = *byte;
            }
        }
        raw
    };
    // Element k of the row-major order sits at `stored(k)` in the file.
    let stored = |k: usize| -> usize {
        if !fortran_order || shape.len() < 2 {
            return k;
        }
        // Row-major index digits, outermost first, then column-major position.
        let mut rest = k;
        let mut digits = vec![0usize; shape.len()];
        for axis in (0..shape.len()).rev() {
            digits[axis] = rest % shape[axis];
            rest /= shape[axis];
        }
        let mut position = 0;
        for axis in (0..shape.len()).rev() {
            position = position * shape[axis] + digits[axis];
        }
        position
    };
    let values = match kind {
        'f' => NpyValues::Float(
            (0..count)
                .map(|k| {
                    let raw = word(stored(k));
                    if size == 4 {
                        f32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]) as f64
                    } else {
                        f64::from_le_bytes(raw)
                    }
                })
                .collect(),
        ),
        signed => {
            let mut values = Vec::with_capacity(count);
            for k in 0..count {
                let raw = word(stored(k));
                let value: i128 = match (signed, size) {
                    ('i', 4) => i32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]) as i128,
                    ('i', _) => i64::from_le_bytes(raw) as i128,
                    (_, 4) => u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]) as i128,
                    _ => u64::from_le_bytes(raw) as i128,
                };
                values.push(i64::try_from(value).map_err(|_| {
                    InputError::new(
                        source,
                        format!("byte {}", data_start + stored(k) * size),
                        format!("{value} is beyond the ids this reader takes"),
                    )
                })?);
            }
            NpyValues::Integer(values)
        }
    };
    Ok(values)
}

/// Byte order, kind (`f`, `i`, `u`) and size of a supported `descr`.
fn element_type(descr: &str) -> Option<(bool, char, usize)> {
    let mut chars = descr.chars();
    let order = chars.next()?;
    let kind = chars.next()?;
    let size: usize = chars.as_str().parse().ok()?;
    let little_endian = match order {
        '<' | '=' | '|' => true,
        '>' => false,
        _ => return None,
    };
    matches!((kind, size), ('f' | 'i' | 'u', 4 | 8)).then_some((little_endian, kind, size))
}

/// The text after `'key':` in a header dictionary, trimmed.
fn after_key<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))?;
    let rest = &header[at + key.len() + 2..];
    Some(rest.trim_start().strip_prefix(':')?.trim_start())
}

/// The quoted string value of `key`.
fn quoted_value(header: &str, key: &str) -> Option<String> {
    let rest = after_key(header, key)?;
    let quote = rest.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let body = &rest[1..];
    Some(body[..body.find(quote)?].to_string())
}

/// The bare word value of `key` (`True`).
fn word_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let rest = after_key(header, key)?;
    let end = rest
        .find(|c: char| !c.is_ascii_alphanumeric())
        .unwrap_or(rest.len());
    Some(&rest[..end])
}

/// The `shape` tuple.
fn shape_value(header: &str) -> Option<Vec<usize>> {
    let rest = after_key(header, "shape")?.strip_prefix('(')?;
    let inside = &rest[..rest.find(')')?];
    inside
        .split(',')
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .map(|d| d.trim_end_matches('L').parse().ok())
        .collect()
}

/// The bytes of a version 1 `.npy` file holding `values` (row-major) of `shape` as `descr`
/// (`<f8` or `<i8`): for tests, and for users' fixtures written from Rust.
pub fn write_npy_bytes(shape: &[usize], values: &NpyValues) -> Vec<u8> {
    let descr = match values {
        NpyValues::Float(_) => "<f8",
        NpyValues::Integer(_) => "<i8",
    };
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    // The data starts on a 64-byte boundary, the header ends with a newline.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = NPY_MAGIC.to_vec();
    bytes.extend([1, 0]);
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    match values {
        NpyValues::Float(v) => v.iter().for_each(|x| bytes.extend(x.to_le_bytes())),
        NpyValues::Integer(v) => v.iter().for_each(|x| bytes.extend(x.to_le_bytes())),
    }
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made file: `header` then `body`, version 1.
    fn file(header: &str, body: &[u8]) -> Vec<u8> {
        let mut bytes = NPY_MAGIC.to_vec();
        bytes.extend([1, 0]);
        bytes.extend((header.len() as u16).to_le_bytes());
        bytes.extend(header.as_bytes());
        bytes.extend(body);
        bytes
    }

    #[test]
    fn round_trips_and_both_orders_read_the_same() {
        let values = NpyValues::Float(vec![0.5, 1.0, 2.0, -3.0, 4.25, 6.0]);
        let bytes = write_npy_bytes(&[2, 3], &values);
        let array = parse_npy(&bytes, "p.npy").unwrap();
        assert_eq!(array.shape, [2, 3]);
        assert_eq!(array.values, values);
        assert_eq!(array.rows_of(3, "", "p.npy").unwrap(), 2);
        // The same 2×3 array in Fortran order, big-endian f4.
        let column_major = [0.5f32, -3.0, 1.0, 4.25, 2.0, 6.0];
        let body: Vec<u8> = column_major.iter().flat_map(|v| v.to_be_bytes()).collect();
        let fortran = file(
            "{'descr': '>f4', 'fortran_order': True, 'shape': (2, 3), }\n",
            &body,
        );
        assert_eq!(parse_npy(&fortran, "p.npy").unwrap().values, values);
        let ids: Vec<u8> = [1u32, 2, 3, 4]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let pairs = file(
            "{'descr': '<u4', 'fortran_order': False, 'shape': (2, 2), }\n",
            &ids,
        );
        assert_eq!(
            parse_npy(&pairs, "p.npy").unwrap().values,
            NpyValues::Integer(vec![1, 2, 3, 4])
        );
    }

    #[test]
    fn bad_files_are_refused_naming_the_place() {
        let short = file(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }\n",
            &[0; 40],
        );
        let error = parse_npy(&short, "p.npy").unwrap_err();
        assert!(error.message.contains("needs 48 bytes"), "{error}");
        let strings = file(
            "{'descr': '<U8', 'fortran_order': False, 'shape': (1,), }\n",
            &[0; 32],
        );
        assert_eq!(parse_npy(&strings, "p.npy").unwrap_err().field, "descr");
        assert_eq!(parse_npy(b"x,y,z\n", "p.npy").unwrap_err().field, "byte 0");
        let mut runs_past = file("{}", &[]);
        runs_past[8] = 200;
        assert!(parse_npy(&runs_past, "p.npy").is_err());
        let huge = file(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (18446744073709551615, 3), }\n",
            &[],
        );
        assert_eq!(parse_npy(&huge, "p.npy").unwrap_err().field, "shape");
        let shape = parse_npy(&write_npy_bytes(&[4], &NpyValues::Float(vec![0.0; 4])), "p")
            .unwrap()
            .rows_of(3, "points must be (N, 3)", "p")
            .unwrap_err();
        assert!(shape.message.starts_with("is (4)"), "{shape}");
    }
}
