//! NumPy's `.npy` arrays, the binary way Python and C++ codes hand over points and pairs
//! without a text round trip: a point file of shape (N, 3) and a pairs file of shape (M, 2).
//! Versions 1 to 3 of the format are read, in either byte order and either memory order, for
//! the element types a coordinate or an id comes in (`f4`, `f8`, `i4`, `i8`, `u4`, `u8`).
//! A structured array of records (`numpy.save` of a record array, or of a pandas frame's
//! `to_records`) reads as a table of named columns, one for each numeric field (a field of
//! shape (3,) named `pos` gives the columns `pos:0` to `pos:2`), its other fields skipped as a
//! CSV's other columns are. Everything is checked against the file's length with checked arithmetic, and an
//! error names the byte offset or the header field.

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
    /// Its element type as the header names it (`<f8`, or a structured array's list of fields).
    pub descr: String,
    /// Its values, row-major whatever the file's order.
    pub values: NpyValues,
    /// For a structured array, the name of each column (shape (N, columns)); empty for a
    /// plain array.
    pub columns: Vec<String>,
}

impl NpyArray {
    /// The shape as `(a, b)` where the array is two-dimensional with `columns` columns, or an
    /// error naming what it is instead (`what`: "points of shape (N, 3)").
    pub fn rows_of(&self, columns: usize, what: &str, source: &str) -> Result<usize, InputError> {
        self.refuse_structured(what, source)?;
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

    /// An error where the array is structured (records of named fields), for a reader that
    /// takes only a plain array: `what` says what it needs.
    pub fn refuse_structured(&self, what: &str, source: &str) -> Result<(), InputError> {
        if self.columns.is_empty() {
            return Ok(());
        }
        Err(InputError::new(
            source,
            "descr",
            format!(
                "is a structured array with the fields {}; {what}",
                self.columns.join(", ")
            ),
        ))
    }
}

/// One field of a structured array's records.
#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    /// Byte order, kind and size of its elements, where they are a type this reader decodes;
    /// `None` for one it skips (text, booleans, half floats, padding).
    element: Option<(bool, char, usize)>,
    /// Bytes per element.
    size: usize,
    /// Elements per record (the product of a sub-array field's shape; 1 for a scalar).
    components: usize,
    /// Where it starts in a record.
    offset: usize,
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
    /// A structured array's fields (its records `size` bytes each, `count` of them); empty
    /// for a plain array.
    fields: Vec<Field>,
}

/// Parses the bytes of a `.npy` file; `source` names it in errors.
pub fn parse_npy(bytes: &[u8], source: &str) -> Result<NpyArray, InputError> {
    let header = read_header(bytes, source)?;
    if !header.fields.is_empty() {
        return decode_records(&bytes[header.data_start..], header, source);
    }
    let values = decode(&bytes[header.data_start..], &header, source)?;
    Ok(NpyArray {
        shape: header.shape,
        descr: header.descr,
        values,
        columns: Vec::new(),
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
    if let Some(list) = after_key(header, "descr").filter(|rest| rest.starts_with('[')) {
        return read_structured_header(header, list, data_start, bytes.len(), source);
    }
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
        fields: Vec::new(),
    })
}

/// The header of a structured array, whose `descr` is the list of fields that begins `list`:
/// one-dimensional, its records' fields laid end to end as NumPy writes them (padding as
/// fields of its own), the data's length checked.
fn read_structured_header(
    header: &str,
    list: &str,
    data_start: usize,
    file_length: usize,
    source: &str,
) -> Result<Header, InputError> {
    let error = |field: &str, message: String| InputError::new(source, field, message);
    let (fields, descr) = parse_fields(list).map_err(|message| error("descr", message))?;
    let shape = shape_value(header)
        .ok_or_else(|| error("header", format!("names no 'shape': `{}`", header.trim())))?;
    let [count] = shape[..] else {
        return Err(error(
            "shape",
            format!("is {shape:?}; a structured array must be one-dimensional, a record a point"),
        ));
    };
    let record = fields
        .last()
        .map_or(0, |f| f.offset + f.size * f.components);
    if record == 0 {
        return Err(error("descr", format!("has records of 0 bytes: `{descr}`")));
    }
    let expected = count
        .checked_mul(record)
        .ok_or_else(|| error("shape", "holds more bytes than memory can".into()))?;
    if file_length - data_start != expected {
        return Err(error(
            &format!("byte {data_start}"),
            format!(
                "{count} records of {record} bytes need {expected} bytes of data, the file has {}",
                file_length - data_start
            ),
        ));
    }
    Ok(Header {
        descr,
        fortran_order: false,
        shape,
        little_endian: true,
        kind: 'V',
        size: record,
        count,
        data_start,
        fields,
    })
}

/// The fields of a structured `descr`, `[('x', '<f8'), ('pos', '<f4', (3,)), ...]` at the start
/// of `text`, at their offsets, and the list's text; or what is wrong with it.
fn parse_fields(text: &str) -> Result<(Vec<Field>, String), String> {
    let end = text
        .find(']')
        .ok_or("has a list of fields that never ends")?;
    let list = &text[..=end];
    let mut rest = text[1..end].trim_start();
    let mut fields = Vec::new();
    let mut offset = 0usize;
    while !rest.is_empty() {
        let body = rest
            .strip_prefix('(')
            .ok_or_else(|| format!("has a field that is not a tuple: `{list}`"))?;
        let close = matching_close(body)
            .ok_or_else(|| format!("has a field tuple that never ends: `{list}`"))?;
        let field = field_of(&body[..close], offset).ok_or_else(|| {
            format!(
                "has a field this reader cannot read: `({}`",
                &body[..=close]
            )
        })?;
        offset = field
            .size
            .checked_mul(field.components)
            .and_then(|bytes| bytes.checked_add(offset))
            .ok_or("has records larger than memory can hold")?;
        fields.push(field);
        rest = body[close + 1..].trim_start();
        rest = rest.strip_prefix(',').unwrap_or(rest).trim_start();
    }
    if fields.is_empty() {
        return Err("is a structured array with no fields".into());
    }
    Ok((fields, list.to_string()))
}

/// Where the parenthesis that closes the tuple `body` opens (after its `(`) ends.
fn matching_close(body: &str) -> Option<usize> {
    let mut depth = 0usize;
    for (k, c) in body.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' if depth > 0 => depth -= 1,
            ')' => return Some(k),
            _ => {}
        }
    }
    None
}

/// A field from its tuple's inside, `'name', '<f8'` or `'name', '<f4', (3,)`, at `offset`; `None`
/// for a nested record, a field with a title, or a type whose size is not written.
fn field_of(inside: &str, offset: usize) -> Option<Field> {
    let (name, rest) = quoted_prefix(inside.trim_start())?;
    let rest = rest.trim_start().strip_prefix(',')?.trim_start();
    let (descr, rest) = quoted_prefix(rest)?;
    let rest = rest.trim_start();
    let components = match rest.strip_prefix(',').map(str::trim) {
        None | Some("") => 1,
        Some(shape) => {
            let dims = shape.trim_start_matches('(').trim_end_matches(')');
            dims.split(',')
                .map(str::trim)
                .filter(|d| !d.is_empty())
                .try_fold(1usize, |total, d| total.checked_mul(d.parse().ok()?))?
        }
    };
    let element = element_type(&descr);
    let size = match element {
        Some((_, _, size)) => size,
        None => skipped_size(&descr)?,
    };
    Some(Field {
        name,
        element,
        size,
        components,
        offset,
    })
}

/// A quoted string at the start of `text` and what follows it.
fn quoted_prefix(text: &str) -> Option<(String, &str)> {
    let quote = text.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let body = &text[1..];
    let end = body.find(quote)?;
    Some((body[..end].to_string(), &body[end + 1..]))
}

/// The bytes of an element of a type this reader skips in a record: `|V4` (padding), `|b1`,
/// `<f2`, `|S5` (5 bytes), `<U8` (8 characters of 4 bytes), `<M8[ns]`.
fn skipped_size(descr: &str) -> Option<usize> {
    let mut chars = descr.chars();
    let _order = chars
        .next()
        .filter(|c| matches!(c, '<' | '>' | '=' | '|'))?;
    let kind = chars.next()?;
    let digits: String = chars.take_while(|c| c.is_ascii_digit()).collect();
    let count: usize = digits.parse().ok()?;
    match kind {
        'U' => count.checked_mul(4),
        'b' | 'i' | 'u' | 'f' | 'c' | 'S' | 'a' | 'V' | 'M' | 'm' => Some(count),
        _ => None,
    }
}

/// A structured array's numeric fields as columns, record by record: floats if any of them is
/// one (integers widened), else integers, an unsigned one of 2^63 or more refused as the plain
/// reader refuses it.
fn decode_records(body: &[u8], header: Header, source: &str) -> Result<NpyArray, InputError> {
    let record = header.size;
    let numeric: Vec<&Field> = header
        .fields
        .iter()
        .filter(|f| f.element.is_some())
        .collect();
    let mut columns = Vec::new();
    for field in &numeric {
        if field.components == 1 {
            columns.push(field.name.clone());
        } else {
            columns.extend((0..field.components).map(|k| format!("{}:{k}", field.name)));
        }
    }
    let any_float = numeric
        .iter()
        .any(|f| matches!(f.element, Some((_, 'f', _))));
    let mut floats = Vec::new();
    let mut integers = Vec::new();
    for r in 0..header.count {
        for field in &numeric {
            let (little_endian, kind, size) = field.element.expect("numeric");
            for k in 0..field.components {
                let at = r * record + field.offset + k * size;
                let value = element_value(&body[at..at + size], little_endian, kind);
                match value {
                    Element::Float(v) => floats.push(v),
                    Element::Integer(v) if any_float => floats.push(v as f64),
                    Element::Integer(v) => integers.push(i64::try_from(v).map_err(|_| {
                        InputError::new(
                            source,
                            format!("byte {}", header.data_start + at),
                            format!("{v} is beyond the ids this reader takes"),
                        )
                    })?),
                }
            }
        }
    }
    let values = if any_float {
        NpyValues::Float(floats)
    } else {
        NpyValues::Integer(integers)
    };
    Ok(NpyArray {
        shape: vec![header.count, columns.len()],
        descr: header.descr,
        values,
        columns,
    })
}

/// One decoded element.
enum Element {
    Float(f64),
    Integer(i128),
}

/// The element in `bytes` (4 or 8 of them) of byte order `little_endian` and `kind`.
fn element_value(bytes: &[u8], little_endian: bool, kind: char) -> Element {
    let mut raw = [0u8; 8];
    if little_endian {
        raw[..bytes.len()].copy_from_slice(bytes);
    } else {
        for (slot, byte) in raw[..bytes.len()].iter_mut().zip(bytes.iter().rev()) {
            *slot = *byte;
        }
    }
    let four = [raw[0], raw[1], raw[2], raw[3]];
    match (kind, bytes.len()) {
        ('f', 4) => Element::Float(f32::from_le_bytes(four) as f64),
        ('f', _) => Element::Float(f64::from_le_bytes(raw)),
        ('i', 4) => Element::Integer(i32::from_le_bytes(four) as i128),
        ('i', _) => Element::Integer(i64::from_le_bytes(raw) as i128),
        (_, 4) => Element::Integer(u32::from_le_bytes(four) as i128),
        _ => Element::Integer(u64::from_le_bytes(raw) as i128),
    }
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

    /// A record of `<f8` x, `>i4` id, 3 bytes of padding, `<U2` tag and a `<f4` (2,) vector
    /// `v`, as NumPy lays one out.
    fn record(x: f64, id: i32, v: [f32; 2]) -> Vec<u8> {
        let mut bytes = x.to_le_bytes().to_vec();
        bytes.extend(id.to_be_bytes());
        bytes.extend([0; 3]);
        bytes.extend([b'a', 0, 0, 0, b'b', 0, 0, 0]);
        v.iter().for_each(|value| bytes.extend(value.to_le_bytes()));
        bytes
    }

    const RECORD_DESCR: &str =
        "[('x', '<f8'), ('id', '>i4'), ('', '|V3'), ('tag', '<U2'), ('v', '<f4', (2,))]";

    #[test]
    fn record_arrays_read_as_named_columns_skipping_what_is_not_numeric() {
        let header =
            format!("{{'descr': {RECORD_DESCR}, 'fortran_order': False, 'shape': (2,), }}\n");
        let body = [record(0.5, 7, [1.5, -2.0]), record(-3.0, -1, [0.25, 8.0])].concat();
        let array = parse_npy(&file(&header, &body), "r.npy").unwrap();
        assert_eq!(array.columns, ["x", "id", "v:0", "v:1"]);
        assert_eq!(array.shape, [2, 4]);
        assert_eq!(
            array.values,
            NpyValues::Float(vec![0.5, 7.0, 1.5, -2.0, -3.0, -1.0, 0.25, 8.0])
        );
        // Integer fields alone stay integers.
        let ids = file(
            "{'descr': [('i', '<u4'), ('j', '<i8')], 'fortran_order': False, 'shape': (1,), }\n",
            &[3u32.to_le_bytes().to_vec(), (-4i64).to_le_bytes().to_vec()].concat(),
        );
        let array = parse_npy(&ids, "r.npy").unwrap();
        assert_eq!(array.values, NpyValues::Integer(vec![3, -4]));
        // A reader of plain arrays refuses it, naming the fields.
        let error = array
            .rows_of(2, "pairs must be (M, 2)", "r.npy")
            .unwrap_err();
        assert_eq!(error.field, "descr");
        assert!(error.message.contains("fields i, j"), "{error}");
        // Records that the data does not hold, nested records, and a shape of two dimensions
        // are refused.
        let short = file(&header, &body[..40]);
        assert!(
            parse_npy(&short, "r.npy")
                .unwrap_err()
                .message
                .contains("2 records of 31 bytes")
        );
        let nested = file(
            "{'descr': [('a', [('b', '<f8')])], 'fortran_order': False, 'shape': (1,), }\n",
            &[0; 8],
        );
        assert_eq!(parse_npy(&nested, "r.npy").unwrap_err().field, "descr");
        let square = file(
            "{'descr': [('x', '<f8')], 'fortran_order': False, 'shape': (1, 1), }\n",
            &[0; 8],
        );
        assert_eq!(parse_npy(&square, "r.npy").unwrap_err().field, "shape");
        // Records of no bytes would be counted without end: refused at once.
        let empty = file(
            "{'descr': [('', '|V0')], 'fortran_order': False, 'shape': (1152921504606846976,), }\n",
            &[],
        );
        assert!(
            parse_npy(&empty, "r.npy")
                .unwrap_err()
                .message
                .contains("0 bytes")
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
