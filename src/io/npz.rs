//! NumPy `.npz` archives (`numpy.savez` and `numpy.savez_compressed`): a zip file of named
//! `.npy` arrays, each stored or deflated. The entries are read in order from their local
//! headers, with the zip64 sizes NumPy writes; each is inflated (miniz_oxide) and parsed by
//! [`parse_npy`]. CSR lists (`offsets` and `ids`) and points (`points`, or the only array)
//! come this way. An error names the archive, the entry and what is wrong.

use super::npy::{NpyArray, parse_npy};
use crate::error::InputError;

/// The zip magic at the start of every `.npz`.
pub const NPZ_MAGIC: &[u8] = b"PK\x03\x04";

/// Local header fields past the signature, up to the name's length.
const LOCAL_HEADER: usize = 30;

/// Every array of an `.npz` archive, by name (without `.npy`), in archive order.
pub fn parse_npz(bytes: &[u8], source: &str) -> Result<Vec<(String, NpyArray)>, InputError> {
    let error = |field: String, message: String| InputError::new(source, field, message);
    let mut arrays = Vec::new();
    let mut at = 0;
    while bytes.get(at..at + 4) == Some(NPZ_MAGIC) {
        let header = bytes
            .get(at..at + LOCAL_HEADER)
            .ok_or_else(|| error(format!("byte {at}"), "a zip entry header is cut off".into()))?;
        let u16_at = |k: usize| u16::from_le_bytes([header[k], header[k + 1]]) as usize;
        let u32_at = |k: usize| u32::from_le_bytes(header[k..k + 4].try_into().unwrap()) as u64;
        let (flags, method) = (u16_at(6), u16_at(8));
        let (mut compressed, mut uncompressed) = (u32_at(18), u32_at(22));
        let (name_length, extra_length) = (u16_at(26), u16_at(28));
        let name_start = at + LOCAL_HEADER;
        let extra_start = name_start + name_length;
        let data_start = extra_start + extra_length;
        let name = bytes
            .get(name_start..extra_start)
            .map(|n| String::from_utf8_lossy(n).into_owned())
            .ok_or_else(|| error(format!("byte {at}"), "an entry's name is cut off".into()))?;
        let field = format!("entry {name}");
        if flags & 8 != 0 && compressed == 0 {
            return Err(error(
                field,
                "gives its size after its data (a streamed zip), which is not read: save it with numpy.savez to a file".into(),
            ));
        }
        if compressed == u32::MAX as u64 || uncompressed == u32::MAX as u64 {
            let extra = bytes.get(extra_start..data_start).unwrap_or(&[]);
            (uncompressed, compressed) = zip64_sizes(extra, (uncompressed, compressed))
                .ok_or_else(|| error(field.clone(), "has no zip64 sizes".into()))?;
        }
        let data_end = usize::try_from(compressed)
            .ok()
            .and_then(|c| data_start.checked_add(c))
            .filter(|&end| end <= bytes.len())
            .ok_or_else(|| error(field.clone(), "is cut off before its end".into()))?;
        let data = &bytes[data_start..data_end];
        let inflated;
        let npy = match method {
            0 => data,
            8 => {
                let limit = usize::try_from(uncompressed).unwrap_or(usize::MAX);
                inflated = miniz_oxide::inflate::decompress_to_vec_with_limit(data, limit)
                    .map_err(|e| error(field.clone(), format!("does not inflate: {e:?}")))?;
                &inflated[..]
            }
            other => {
                return Err(error(
                    field,
                    format!(
                        "is compressed by method {other}; only stored and deflated entries are read"
                    ),
                ));
            }
        };
        let array = parse_npy(npy, &format!("{source} ({name})"))?;
        arrays.push((name.trim_end_matches(".npy").to_string(), array));
        at = data_end;
    }
    if arrays.is_empty() {
        return Err(error(
            String::new(),
            "is not a .npz archive (no zip entries)".into(),
        ));
    }
    Ok(arrays)
}

/// The zip64 extra field's sizes: each that the local header left at `0xFFFFFFFF` is read
/// in order (uncompressed, then compressed).
fn zip64_sizes(mut extra: &[u8], (uncompressed, compressed): (u64, u64)) -> Option<(u64, u64)> {
    while extra.len() >= 4 {
        let id = u16::from_le_bytes([extra[0], extra[1]]);
        let size = u16::from_le_bytes([extra[2], extra[3]]) as usize;
        let body = extra.get(4..4 + size)?;
        if id == 1 {
            let mut values = body
                .chunks_exact(8)
                .map(|c| u64::from_le_bytes(c.try_into().unwrap()));
            let full = u32::MAX as u64;
            let uncompressed = if uncompressed == full {
                values.next()?
            } else {
                uncompressed
            };
            let compressed = if compressed == full {
                values.next()?
            } else {
                compressed
            };
            return Some((uncompressed, compressed));
        }
        extra = &extra[4 + size..];
    }
    None
}
