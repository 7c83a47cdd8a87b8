//! PLY point files (Turk's polygon file format): the `ply` magic, a `format` line (`ascii`,
//! `binary_little_endian` or `binary_big_endian`, version 1.0), `comment` and `obj_info` lines,
//! `element` declarations with their `property` lines, `end_header`, then the elements in
//! order. The points are the `x`, `y`, `z` properties of the `vertex` element, of any scalar
//! type; elements before it (list properties included) are skipped, those after it ignored.
//! ASCII bodies hold one element instance a line, and a line with more or fewer values than
//! its element's properties is refused naming it; element counts are checked against what the
//! body can hold before any reading, so a corrupt count fails at once.

use super::{HeaderLines, finite_point};
use crate::error::InputError;

/// How the body is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    LittleEndian,
    BigEndian,
}

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn width(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// The value of `bytes` (exactly [`Self::width`] of them) in `encoding`.
    fn decode(self, bytes: &[u8], encoding: Encoding) -> f64 {
        macro_rules! read {
            ($type:ty) => {{
                let array = bytes.try_into().unwrap();
                (if encoding == Encoding::BigEndian {
                    <$type>::from_be_bytes(array)
                } else {
                    <$type>::from_le_bytes(array)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => read!(i8),
            Scalar::U8 => read!(u8),
            Scalar::I16 => read!(i16),
            Scalar::U16 => read!(u16),
            Scalar::I32 => read!(i32),
            Scalar::U32 => read!(u32),
            Scalar::F32 => read!(f32),
            Scalar::F64 => read!(f64),
        }
    }
}

/// A property: a scalar, or a list with a count type and an item type.
#[derive(Debug, Clone)]
struct Property {
    name: String,
    kind: PropertyKind,
}

#[derive(Debug, Clone, Copy)]
enum PropertyKind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// The header: encoding, elements, and where the body starts (byte and line).
struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    body_offset: usize,
    body_line: usize,
}

/// The encoding a `format FORM VERSION` line names, or why it is refused.
fn format_line(form: &str, version: &str) -> Result<Encoding, String> {
    if version != "1.0" {
        return Err(format!("only PLY version 1.0 is read, got {version}"));
    }
    match form {
        "ascii" => Ok(Encoding::Ascii),
        "binary_little_endian" => Ok(Encoding::LittleEndian),
        "binary_big_endian" => Ok(Encoding::BigEndian),
        other => Err(format!(
            "the format must be ascii, binary_little_endian or binary_big_endian, got `{other}`"
        )),
    }
}

/// The type of a property from the words after `property` (`float x`, `list uchar int
/// vertex_indices`) of header line `line`, or why it is refused.
fn property_kind(rest: &[&str], line: &str) -> Result<PropertyKind, String> {
    let unknown = |t: &str| format!("unknown property type `{t}`");
    match rest {
        ["list", count, item, _] => {
            let count_type = Scalar::parse(count).ok_or_else(|| unknown(count))?;
            if matches!(count_type, Scalar::F32 | Scalar::F64) {
                return Err(format!(
                    "a list's length must have an integer type, got `{count}`"
                ));
            }
            Ok(PropertyKind::List {
                count: count_type,
                item: Scalar::parse(item).ok_or_else(|| unknown(item))?,
            })
        }
        [scalar, _] => Ok(PropertyKind::Scalar(
            Scalar::parse(scalar).ok_or_else(|| unknown(scalar))?,
        )),
        _ => Err(format!(
            "a property line is `property TYPE NAME` or `property list COUNT ITEM NAME`, got `{line}`"
        )),
    }
}

fn parse_header(bytes: &[u8], source: &str) -> Result<Header, InputError> {
    let error =
        |line: usize, message: String| InputError::new(source, format!("line {line}"), message);
    let mut lines = HeaderLines::new(bytes);
    if lines.next_line().map(|(_, l)| l.trim()) != Some("ply") {
        return Err(error(1, "a PLY file starts with the line `ply`".into()));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some((number, line)) = lines.next_line() else {
            return Err(error(
                lines.line(),
                "the file ends before `end_header`".into(),
            ));
        };
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["comment" | "obj_info", ..] => {}
            ["format", form, version] => {
                encoding = Some(format_line(form, version).map_err(|m| error(number, m))?);
            }
            ["element", name, count] => {
                let count = count.parse::<usize>().map_err(|_| {
                    error(
                        number,
                        format!("the element count is not a number: `{line}`"),
                    )
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", rest @ ..] => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| error(number, "a property before any element".into()))?;
                let kind = property_kind(rest, line).map_err(|m| error(number, m))?;
                element.properties.push(Property {
                    name: rest.last().unwrap().to_string(),
                    kind,
                });
            }
            ["end_header"] => break,
            _ => return Err(error(number, format!("unexpected header line `{line}`"))),
        }
    }
    let encoding = encoding.ok_or_else(|| error(2, "the header has no `format` line".into()))?;
    Ok(Header {
        encoding,
        elements,
        body_offset: lines.offset(),
        body_line: lines.line() + 1,
    })
}

/// Parses a PLY file's vertex positions; `source` names it in errors.
pub fn parse_ply(bytes: &[u8], source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let header = parse_header(bytes, source)?;
    let Some(vertex_index) = header.elements.iter().position(|e| e.name == "vertex") else {
        return Err(InputError::new(
            source,
            "header",
            "declares no `vertex` element",
        ));
    };
    let vertex = &header.elements[vertex_index];
    let mut axes = [0usize; 3];
    for (axis, name) in ["x", "y", "z"].into_iter().enumerate() {
        axes[axis] = vertex
            .properties
            .iter()
            .position(|p| p.name == name && matches!(p.kind, PropertyKind::Scalar(_)))
            .ok_or_else(|| {
                InputError::new(
                    source,
                    "header",
                    format!("the vertex element has no scalar property `{name}`"),
                )
            })?;
    }
    if vertex.count > super::MAX_PARTICLES {
        return Err(InputError::new(
            source,
            "header",
            format!(
                "{} vertices, more than {}",
                vertex.count,
                super::MAX_PARTICLES
            ),
        ));
    }
    check_counts(bytes, &header, &header.elements[..=vertex_index], source)?;
    let before = &header.elements[..vertex_index];
    match header.encoding {
        Encoding::Ascii => read_ascii(bytes, &header, before, vertex, axes, source),
        encoding => read_binary(
            bytes,
            header.body_offset,
            encoding,
            before,
            vertex,
            axes,
            source,
        ),
    }
}

/// Refuses element counts that the body cannot hold: every instance of an element with
/// properties takes at least one line (ASCII) or the widths of its scalars and list counts
/// (binary), so a count beyond that is a corrupt header, refused before any reading.
fn check_counts(
    bytes: &[u8],
    header: &Header,
    elements: &[Element],
    source: &str,
) -> Result<(), InputError> {
    let body = &bytes[header.body_offset.min(bytes.len())..];
    let available = match header.encoding {
        Encoding::Ascii => body.iter().filter(|&&b| b == b'\n').count() as u64 + 1,
        _ => body.len() as u64,
    };
    let mut needed: u64 = 0;
    for element in elements {
        let per_instance: u64 = match header.encoding {
            Encoding::Ascii => u64::from(!element.properties.is_empty()),
            _ => element
                .properties
                .iter()
                .map(|p| match p.kind {
                    PropertyKind::Scalar(scalar) => scalar.width() as u64,
                    PropertyKind::List { count, .. } => count.width() as u64,
                })
                .sum(),
        };
        needed = (element.count as u64)
            .checked_mul(per_instance)
            .and_then(|bytes| needed.checked_add(bytes))
            .unwrap_or(u64::MAX);
        if needed > available {
            let unit = if header.encoding == Encoding::Ascii {
                "lines"
            } else {
                "bytes"
            };
            return Err(InputError::new(
                source,
                "header",
                format!(
                    "element `{}` declares {} instances, more than the body's {available} {unit} can hold",
                    element.name, element.count
                ),
            ));
        }
    }
    Ok(())
}

/// The lines of a byte slice, numbered from 0.
type NumberedLines<'a> = std::iter::Enumerate<std::slice::Split<'a, u8, fn(&u8) -> bool>>;

/// The body of an ASCII PLY file, one element instance a line (blank lines passed over).
struct AsciiBody<'a> {
    lines: NumberedLines<'a>,
    first_line: usize,
    source: &'a str,
}

impl<'a> AsciiBody<'a> {
    /// The values of instance `k` of `element`, from its own line: exactly one value per
    /// scalar, and a count then that many values per list; a line with more or fewer is
    /// refused naming it.
    fn instance(&mut self, element: &Element, k: usize) -> Result<Vec<f64>, InputError> {
        let what = format!("{} {k}", element.name);
        let (number, line) = loop {
            let Some((index, line)) = self.lines.next() else {
                return Err(InputError::new(
                    self.source,
                    "body",
                    format!("the file ends before {what}"),
                ));
            };
            let line = String::from_utf8_lossy(line);
            if !line.trim().is_empty() {
                break (self.first_line + index, line.into_owned());
            }
        };
        let error =
            |message: String| InputError::new(self.source, format!("line {number}"), message);
        let mut tokens = line.split_ascii_whitespace();
        let mut next = |name: &str| -> Result<f64, InputError> {
            let token = tokens.next().ok_or_else(|| {
                error(format!(
                    "{what} has too few values: its line ends before `{name}`"
                ))
            })?;
            token
                .parse::<f64>()
                .map_err(|_| error(format!("{name} of {what} is not a number: `{token}`")))
        };
        let mut values = Vec::with_capacity(element.properties.len());
        for property in &element.properties {
            match property.kind {
                PropertyKind::Scalar(_) => values.push(next(&property.name)?),
                PropertyKind::List { .. } => {
                    let count = next(&property.name)?;
                    if !(count.is_finite() && count >= 0.0 && count.fract() == 0.0) {
                        return Err(error(format!(
                            "a list length in {what} must be a whole number >= 0, got {count}"
                        )));
                    }
                    for _ in 0..count as u64 {
                        next(&property.name)?;
                    }
                    values.push(f64::NAN);
                }
            }
        }
        let extra = tokens.count();
        if extra > 0 {
            return Err(error(format!(
                "{what} has {extra} more values than its {} properties",
                element.properties.len()
            )));
        }
        Ok(values)
    }
}

fn read_ascii(
    bytes: &[u8],
    header: &Header,
    before: &[Element],
    vertex: &Element,
    axes: [usize; 3],
    source: &str,
) -> Result<Vec<[f64; 3]>, InputError> {
    let body = &bytes[header.body_offset.min(bytes.len())..];
    let newline: fn(&u8) -> bool = |&b| b == b'\n';
    let mut lines = AsciiBody {
        lines: body.split(newline).enumerate(),
        first_line: header.body_line,
        source,
    };
    // Elements without properties take no line.
    for element in before.iter().filter(|e| !e.properties.is_empty()) {
        for k in 0..element.count {
            lines.instance(element, k)?;
        }
    }
    (0..vertex.count)
        .map(|k| {
            let values = lines.instance(vertex, k)?;
            finite_point(axes.map(|a| values[a]), source, &format!("vertex {k}"))
        })
        .collect()
}

fn read_binary(
    bytes: &[u8],
    start: usize,
    encoding: Encoding,
    before: &[Element],
    vertex: &Element,
    axes: [usize; 3],
    source: &str,
) -> Result<Vec<[f64; 3]>, InputError> {
    let mut offset = start;
    let ends = |offset: usize, what: &str| {
        InputError::new(
            source,
            format!("byte {offset}"),
            format!("the file ends inside {what}"),
        )
    };
    // Reads one scalar at `offset`, moving past it.
    let take = |offset: &mut usize, scalar: Scalar, what: &str| -> Result<f64, InputError> {
        let end = *offset + scalar.width();
        let value = bytes.get(*offset..end).ok_or_else(|| ends(*offset, what))?;
        *offset = end;
        Ok(scalar.decode(value, encoding))
    };
    let instance = |element: &Element,
                    offset: &mut usize,
                    k: usize|
     -> Result<Vec<f64>, InputError> {
        let what = format!("{} {k}", element.name);
        let mut values = Vec::with_capacity(element.properties.len());
        for property in &element.properties {
            match property.kind {
                PropertyKind::Scalar(scalar) => values.push(take(offset, scalar, &what)?),
                PropertyKind::List { count, item } => {
                    let at = *offset;
                    let items = take(offset, count, &what)?;
                    if items < 0.0 || items.fract() != 0.0 {
                        return Err(InputError::new(
                            source,
                            format!("byte {at}"),
                            format!(
                                "a list length in {what} must be a whole number >= 0, got {items}"
                            ),
                        ));
                    }
                    let skip = (items as u64)
                        .checked_mul(item.width() as u64)
                        .and_then(|skip| skip.checked_add(*offset as u64))
                        .filter(|&end| end <= bytes.len() as u64)
                        .ok_or_else(|| ends(*offset, &what))?;
                    *offset = skip as usize;
                    values.push(f64::NAN);
                }
            }
        }
        Ok(values)
    };
    // Elements without properties take no bytes.
    for element in before.iter().filter(|e| !e.properties.is_empty()) {
        for k in 0..element.count {
            instance(element, &mut offset, k)?;
        }
    }
    (0..vertex.count)
        .map(|k| {
            let at = offset;
            let values = instance(vertex, &mut offset, k)?;
            finite_point(axes.map(|a| values[a]), source, &format!("byte {at}"))
        })
        .collect()
}
