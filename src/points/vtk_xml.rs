//! XML VTK point files (`.vtu` unstructured grids and `.vtp` poly data, as VTK's own writers,
//! ParaView, SPlisHSPlasH and DualSPHysics' tools write them): the `Points` array of every
//! `Piece`, in order. The array may be `ascii` text, `binary` (base64 inline, a byte-count
//! header first) or `appended` (raw bytes or base64 after the `_` of `AppendedData`, at its
//! `offset`), of `Float32` or `Float64` (or integers), in either `byte_order`, with a UInt32 or
//! UInt64 `header_type`, uncompressed or zlib-compressed (`vtkZLibDataCompressor`, the default
//! of ParaView, VTK's writers and meshio; inflated with miniz_oxide). Other compressors (LZ4,
//! LZMA) are refused by name, with what to write instead.
//! Point data, cells and everything else are ignored. The XML part is scanned for its tags
//! here (the appended block is not XML); an error names the piece, the attribute or the byte.

use crate::error::InputError;

/// One start tag: its name, attributes and where it ends in the text.
struct Tag<'a> {
    name: &'a str,
    attributes: Vec<(&'a str, &'a str)>,
    /// Byte offset just past the tag's `>`.
    end: usize,
    /// `<name/>`.
    empty: bool,
}

impl<'a> Tag<'a> {
    fn attribute(&self, name: &str) -> Option<&'a str> {
        self.attributes
            .iter()
            .find(|(key, _)| *key == name)
            .map(|&(_, value)| value)
    }
}

/// The next start tag named `name` at or after `from` in `text`, skipping closing tags,
/// comments and declarations; `None` when there is none.
fn next_tag<'a>(text: &'a str, from: usize, name: &str) -> Option<Tag<'a>> {
    let mut at = from;
    while let Some(found) = text[at..].find('<') {
        let start = at + found;
        let rest = &text[start + 1..];
        let close = start + 1 + rest.find('>')?;
        at = close + 1;
        let inner = &text[start + 1..close];
        if inner.starts_with(['/', '?', '!']) {
            continue;
        }
        let empty = inner.ends_with('/');
        let inner = inner.trim_end_matches('/');
        let tag_name = inner.split_whitespace().next().unwrap_or("");
        if tag_name != name {
            continue;
        }
        return Some(Tag {
            name: tag_name,
            attributes: attributes(&inner[tag_name.len()..]),
            end: close + 1,
            empty,
        });
    }
    None
}

/// The `key="value"` pairs of a tag's inside.
fn attributes(mut text: &str) -> Vec<(&str, &str)> {
    let mut pairs = Vec::new();
    while let Some(equals) = text.find('=') {
        let key = text[..equals].trim();
        let rest = text[equals + 1..].trim_start();
        let Some(quote) = rest.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            break;
        };
        let Some(length) = rest[1..].find(quote) else {
            break;
        };
        pairs.push((key, &rest[1..1 + length]));
        text = &rest[2 + length..];
    }
    pairs
}

/// How the file's binary data is laid out.
#[derive(Clone, Copy)]
struct Layout {
    big_endian: bool,
    header_bytes: usize,
    /// zlib blocks, each array's header giving their count, sizes and compressed sizes.
    zlib: bool,
}

/// The points of an XML VTK file.
pub fn parse_vtk_xml(bytes: &[u8], source: &str) -> Result<Vec<[f64; 3]>, InputError> {
    let error = |field: &str, message: String| InputError::new(source, field, message);
    // The appended block holds raw bytes: only the part before it is text.
    let appended_at = find(bytes, b"<AppendedData").unwrap_or(bytes.len());
    let text = std::str::from_utf8(&bytes[..appended_at]).map_err(|e| {
        error(
            &format!("byte {}", e.valid_up_to()),
            "is not UTF-8 text before the appended data".into(),
        )
    })?;
    let root = next_tag(text, 0, "VTKFile")
        .ok_or_else(|| error("", "has no <VTKFile> element: not an XML VTK file".into()))?;
    let zlib = match root.attribute("compressor") {
        None | Some("") => false,
        Some("vtkZLibDataCompressor") => true,
        Some(compressor) => {
            return Err(error(
                "compressor",
                format!(
                    "is {compressor}: of compressed XML VTK only zlib is read; save it with ZLib or uncompressed (ParaView: Compressor Type), or as legacy VTK"
                ),
            ));
        }
    };
    let layout = Layout {
        zlib,
        big_endian: match root.attribute("byte_order").unwrap_or("LittleEndian") {
            "LittleEndian" => false,
            "BigEndian" => true,
            other => return Err(error("byte_order", format!("`{other}` is not known"))),
        },
        header_bytes: match root.attribute("header_type").unwrap_or("UInt32") {
            "UInt32" => 4,
            "UInt64" => 8,
            other => return Err(error("header_type", format!("`{other}` is not known"))),
        },
    };
    let appended = appended_data(bytes, appended_at, source)?;
    let mut points = Vec::new();
    let mut at = root.end;
    let mut piece_index = 0;
    while let Some(piece) = next_tag(text, at, "Piece") {
        let field = format!("Piece {piece_index}");
        let count: usize = piece
            .attribute("NumberOfPoints")
            .and_then(|n| n.trim().parse().ok())
            .ok_or_else(|| error(&field, "has no NumberOfPoints".into()))?;
        at = piece.end;
        if count > 0 {
            let holder = next_tag(text, at, "Points")
                .ok_or_else(|| error(&field, "has no <Points>".into()))?;
            let array = next_tag(text, holder.end, "DataArray")
                .ok_or_else(|| error(&field, "has no DataArray in its <Points>".into()))?;
            at = array.end;
            let piece_points = read_array(&array, text, count, layout, &appended)
                .map_err(|message| error(&format!("{field}: Points"), message))?;
            points.extend(piece_points);
        }
        piece_index += 1;
    }
    if piece_index == 0 {
        return Err(error("", "has no <Piece>".into()));
    }
    Ok(points)
}

/// The appended block after its `_`, and whether it is base64; empty where there is none.
fn appended_data<'a>(
    bytes: &'a [u8],
    at: usize,
    source: &str,
) -> Result<(&'a [u8], bool), InputError> {
    if at >= bytes.len() {
        return Ok((&[], false));
    }
    let tag_end = at + find(&bytes[at..], b">").unwrap_or(0) + 1;
    let tag = String::from_utf8_lossy(&bytes[at..tag_end]);
    let base64 = !tag.contains("\"raw\"");
    let underscore = find(&bytes[tag_end..], b"_")
        .ok_or_else(|| InputError::new(source, "AppendedData", "has no `_` before its data"))?;
    Ok((&bytes[tag_end + underscore + 1..], base64))
}

/// The `count` points of a `DataArray` tag.
fn read_array(
    array: &Tag,
    text: &str,
    count: usize,
    layout: Layout,
    (appended, appended_base64): &(&[u8], bool),
) -> Result<Vec<[f64; 3]>, String> {
    debug_assert_eq!(array.name, "DataArray");
    let components = array.attribute("NumberOfComponents").unwrap_or("1");
    if components.trim() != "3" {
        return Err(format!("has {components} components; points have 3"));
    }
    let kind = array.attribute("type").unwrap_or("");
    let width = match kind {
        "Float32" | "Int32" | "UInt32" => 4,
        "Float64" | "Int64" | "UInt64" => 8,
        other => return Err(format!("type `{other}` is not a coordinate type")),
    };
    let values = 3 * count;
    let numbers: Vec<f64> = match array.attribute("format").unwrap_or("ascii") {
        "ascii" => {
            if array.empty {
                return Err("is empty".into());
            }
            let body = &text[array.end..];
            let body = &body[..body.find('<').unwrap_or(body.len())];
            let parsed: Result<Vec<f64>, _> =
                body.split_whitespace().map(str::parse::<f64>).collect();
            parsed.map_err(|_| "holds text that is not a number".to_string())?
        }
        "binary" => {
            let body = &text[array.end..];
            let body = &body[..body.find('<').unwrap_or(body.len())];
            let decoded = decode_base64(body.as_bytes())?;
            decode_block(&decoded, kind, width, values, layout)?
        }
        "appended" => {
            let offset: usize = array
                .attribute("offset")
                .and_then(|o| o.trim().parse().ok())
                .ok_or("has no offset into the appended data")?;
            if appended.is_empty() {
                return Err("is appended, but the file has no <AppendedData>".into());
            }
            let block = appended
                .get(offset..)
                .ok_or_else(|| format!("offset {offset} is past the appended data's end"))?;
            if *appended_base64 {
                let end = block
                    .iter()
                    .position(|b| !(b.is_ascii_alphanumeric() || b"+/=".contains(b)))
                    .unwrap_or(block.len());
                let decoded = decode_base64(&block[..end])?;
                decode_block(&decoded, kind, width, values, layout)?
            } else {
                decode_block(block, kind, width, values, layout)?
            }
        }
        other => return Err(format!("format `{other}` is not ascii, binary or appended")),
    };
    if numbers.len() < values {
        return Err(format!(
            "holds {} values; {count} points need {values}",
            numbers.len()
        ));
    }
    numbers[..values]
        .chunks_exact(3)
        .enumerate()
        .map(|(i, p)| {
            if p.iter().all(|v| v.is_finite()) {
                Ok([p[0], p[1], p[2]])
            } else {
                Err(format!("point {i} is not finite: {p:?}"))
            }
        })
        .collect()
}

/// Header word `index` of a binary block (a byte count, or a zlib block's count or size).
fn header_word(block: &[u8], index: usize, layout: Layout) -> Result<u64, String> {
    let at = index * layout.header_bytes;
    let word = block
        .get(at..at + layout.header_bytes)
        .ok_or("ends before its header")?;
    let mut bytes = [0u8; 8];
    if layout.big_endian {
        bytes[8 - word.len()..].copy_from_slice(word);
        Ok(u64::from_be_bytes(bytes))
    } else {
        bytes[..word.len()].copy_from_slice(word);
        Ok(u64::from_le_bytes(bytes))
    }
}

/// The data bytes of a zlib-compressed block: the header (the number of blocks, the size of
/// each uncompressed block, that of the last where it is shorter (0 where it is not), then each
/// block's compressed size), then the blocks, each one zlib stream, inflated one after another
/// up to `needed` bytes.
fn inflate_blocks(block: &[u8], needed: usize, layout: Layout) -> Result<Vec<u8>, String> {
    let blocks = header_word(block, 0, layout)? as usize;
    let block_size = header_word(block, 1, layout)? as usize;
    let last_size = header_word(block, 2, layout)? as usize;
    let total = match blocks {
        0 => 0,
        _ if last_size == 0 => blocks.saturating_mul(block_size),
        _ => (blocks - 1)
            .saturating_mul(block_size)
            .saturating_add(last_size),
    };
    if total < needed {
        return Err(format!(
            "declares {total} bytes in {blocks} zlib blocks; the points need {needed}"
        ));
    }
    let mut at = blocks
        .checked_add(3)
        .and_then(|words| words.checked_mul(layout.header_bytes))
        .filter(|&header| header <= block.len())
        .ok_or_else(|| format!("declares {blocks} zlib blocks, more than its header holds"))?;
    let mut data = Vec::with_capacity(needed);
    for index in 0..blocks {
        if data.len() >= needed {
            break;
        }
        let compressed = header_word(block, 3 + index, layout)? as usize;
        let stream = block
            .get(at..at.saturating_add(compressed))
            .ok_or_else(|| format!("ends inside zlib block {index}"))?;
        let size = if index + 1 == blocks && last_size != 0 {
            last_size
        } else {
            block_size
        };
        let inflated = miniz_oxide::inflate::decompress_to_vec_zlib_with_limit(stream, size)
            .map_err(|e| format!("zlib block {index} does not inflate: {:?}", e.status))?;
        if inflated.len() != size {
            return Err(format!(
                "zlib block {index} inflates to {} bytes, not the {size} its header declares",
                inflated.len()
            ));
        }
        data.extend_from_slice(&inflated);
        at += compressed;
    }
    data.truncate(needed);
    Ok(data)
}

/// A binary block: the byte-count header, then `values` numbers of `kind`; or, compressed,
/// the zlib header and blocks ([`inflate_blocks`]).
fn decode_block(
    block: &[u8],
    kind: &str,
    width: usize,
    values: usize,
    layout: Layout,
) -> Result<Vec<f64>, String> {
    let needed = values * width;
    let inflated;
    let data = if layout.zlib {
        inflated = inflate_blocks(block, needed, layout)?;
        &inflated[..]
    } else {
        let declared = header_word(block, 0, layout)?;
        if declared < needed as u64 {
            return Err(format!(
                "declares {declared} bytes; the points need {needed}"
            ));
        }
        block
            .get(layout.header_bytes..layout.header_bytes + needed)
            .ok_or_else(|| format!("ends before its {needed} bytes"))?
    };
    Ok(data
        .chunks_exact(width)
        .map(|chunk| {
            let mut raw = [0u8; 8];
            raw[..width].copy_from_slice(chunk);
            if layout.big_endian {
                raw[..width].reverse();
            }
            match kind {
                "Float32" => f32::from_le_bytes(raw[..4].try_into().unwrap()) as f64,
                "Float64" => f64::from_le_bytes(raw),
                "Int32" => i32::from_le_bytes(raw[..4].try_into().unwrap()) as f64,
                "UInt32" => u32::from_le_bytes(raw[..4].try_into().unwrap()) as f64,
                "Int64" => i64::from_le_bytes(raw) as f64,
                _ => u64::from_le_bytes(raw) as f64,
            }
        })
        .collect())
}

/// Decodes base64 (RFC 4648, whitespace ignored), four characters at a time, so that blocks
/// encoded one after another (a header, then the data, each padded) decode as one.
fn decode_base64(text: &[u8]) -> Result<Vec<u8>, String> {
    let value = |c: u8| -> Option<u32> {
        match c {
            b'A'..=b'Z' => Some((c - b'A') as u32),
            b'a'..=b'z' => Some((c - b'a') as u32 + 26),
            b'0'..=b'9' => Some((c - b'0') as u32 + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        }
    };
    let symbols: Vec<u8> = text
        .iter()
        .copied()
        .filter(|c| !c.is_ascii_whitespace())
        .collect();
    if !symbols.len().is_multiple_of(4) {
        return Err(format!(
            "base64 of {} characters, not whole groups of 4",
            symbols.len()
        ));
    }
    let mut out = Vec::with_capacity(symbols.len() / 4 * 3);
    for group in symbols.chunks_exact(4) {
        let padding = group.iter().rev().take_while(|&&c| c == b'=').count();
        let mut bits = 0u32;
        for &c in &group[..4 - padding] {
            bits =
                (bits << 6) | value(c).ok_or_else(|| format!("`{}` is not base64", c as char))?;
        }
        bits <<= 6 * padding as u32;
        let bytes = bits.to_be_bytes();
        out.extend_from_slice(&bytes[1..4 - padding]);
    }
    Ok(out)
}

/// The first position of `needle` in `haystack`.
fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_blocks_decode_one_after_another() {
        assert_eq!(decode_base64(b"TWFu").unwrap(), b"Man");
        assert_eq!(decode_base64(b"TWE=").unwrap(), b"Ma");
        assert_eq!(decode_base64(b"TQ==TWFu").unwrap(), b"MMan");
        assert!(decode_base64(b"TWF").is_err());
        assert!(decode_base64(b"TW*u").is_err());
    }

    #[test]
    fn tags_and_attributes_are_found_past_comments_and_closing_tags() {
        let text =
            r#"<?xml version="1.0"?><!-- <Piece> --><A></A><Piece NumberOfPoints='2' x="a b"/>"#;
        let tag = next_tag(text, 0, "Piece").unwrap();
        assert_eq!(tag.attribute("NumberOfPoints"), Some("2"));
        assert_eq!(tag.attribute("x"), Some("a b"));
        assert!(tag.empty);
    }
}
