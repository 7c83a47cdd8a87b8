//! Input files compressed with gzip, as `numpy.savetxt("pairs.csv.gz", ...)` writes them
//! (and `numpy.loadtxt` reads them): the point and lists readers take the inflated bytes and
//! read the format from the name without its `.gz`. One gzip member is read (RFC 1952: the
//! header, its optional fields, a deflate stream, the length check); the stream is inflated
//! with miniz_oxide, as zlib-compressed XML VTK is.

use std::path::{Path, PathBuf};

use crate::error::InputError;

/// The two bytes every gzip file starts with.
pub const GZIP_MAGIC: &[u8] = &[0x1f, 0x8b];

/// The bytes of the input at `path`, inflated where they are gzip, and the path whose
/// extension names their format: `path` less a final `.gz`. `source` names the file in errors.
pub fn read_input(path: &Path, source: &str) -> Result<(Vec<u8>, PathBuf), InputError> {
    let bytes = std::fs::read(path)
        .map_err(|error| InputError::new(source, "", format!("cannot read: {error}")))?;
    let named = match path.extension() {
        Some(extension) if extension.eq_ignore_ascii_case("gz") => path.with_extension(""),
        _ => path.to_path_buf(),
    };
    if !bytes.starts_with(GZIP_MAGIC) {
        return Ok((bytes, named));
    }
    Ok((gunzip(&bytes, source)?, named))
}

/// The content of one gzip member.
pub fn gunzip(bytes: &[u8], source: &str) -> Result<Vec<u8>, InputError> {
    let refuse = |message: String| InputError::new(source, "gzip", message);
    let truncated = || refuse("ends inside its header".to_string());
    if bytes.len() < 18 || !bytes.starts_with(GZIP_MAGIC) {
        return Err(refuse("is too short for a gzip file".into()));
    }
    if bytes[2] != 8 {
        return Err(refuse(format!(
            "uses compression method {}; gzip files are deflated (8)",
            bytes[2]
        )));
    }
    let flags = bytes[3];
    let mut at = 10;
    if flags & 0x04 != 0 {
        // FEXTRA: a length, then that many bytes.
        let length = bytes.get(at..at + 2).ok_or_else(truncated)?;
        at += 2 + u16::from_le_bytes([length[0], length[1]]) as usize;
    }
    for flag in [0x08, 0x10] {
        // FNAME and FCOMMENT: text ended by a zero byte.
        if flags & flag != 0 {
            let end = bytes
                .get(at..)
                .and_then(|rest| rest.iter().position(|&b| b == 0))
                .ok_or_else(truncated)?;
            at += end + 1;
        }
    }
    if flags & 0x02 != 0 {
        at += 2; // FHCRC
    }
    let stream = bytes.get(at..).ok_or_else(truncated)?;
    let (inflated, consumed) = inflate(stream).map_err(refuse)?;
    // The member ends with the CRC-32 and the length modulo 2^32 of what it holds.
    let trailer = stream
        .get(consumed..consumed + 8)
        .ok_or_else(|| refuse("ends before its trailer".to_string()))?;
    let length = u32::from_le_bytes([trailer[4], trailer[5], trailer[6], trailer[7]]);
    if length != inflated.len() as u32 {
        return Err(refuse(format!(
            "inflates to {} bytes where its trailer says {length}",
            inflated.len()
        )));
    }
    if stream.len() > consumed + 8 {
        return Err(refuse(
            "holds more after its first member (concatenated gzip files are not read: decompress it first)"
                .to_string(),
        ));
    }
    Ok(inflated)
}

/// A raw deflate stream's content, and how many bytes of `stream` it took.
fn inflate(stream: &[u8]) -> Result<(Vec<u8>, usize), String> {
    use miniz_oxide::inflate::TINFLStatus;
    use miniz_oxide::inflate::core::{DecompressorOxide, decompress, inflate_flags};
    let flags = inflate_flags::TINFL_FLAG_USING_NON_WRAPPING_OUTPUT_BUF;
    let mut decompressor = Box::<DecompressorOxide>::default();
    let mut output = vec![0u8; stream.len().saturating_mul(4).max(1024)];
    let (mut written, mut consumed) = (0, 0);
    loop {
        let (status, taken, made) = decompress(
            &mut decompressor,
            &stream[consumed..],
            &mut output,
            written,
            flags,
        );
        written += made;
        consumed += taken;
        match status {
            TINFLStatus::Done => break,
            TINFLStatus::HasMoreOutput => {
                let larger = output.len().saturating_mul(2);
                output.resize(larger, 0);
            }
            other => return Err(format!("cannot be inflated: {other:?}")),
        }
    }
    output.truncate(written);
    Ok((output, consumed))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A gzip member of `content` with a file name in its header, as Python's gzip writes it.
    fn gzip(content: &[u8]) -> Vec<u8> {
        let mut bytes = vec![0x1f, 0x8b, 8, 0x08, 0, 0, 0, 0, 0, 255];
        bytes.extend_from_slice(b"pairs.csv\0");
        bytes.extend(miniz_oxide::deflate::compress_to_vec(content, 6));
        bytes.extend_from_slice(&[0, 0, 0, 0]); // CRC-32, not checked
        bytes.extend_from_slice(&(content.len() as u32).to_le_bytes());
        bytes
    }

    #[test]
    fn a_gzip_member_inflates_to_its_content_and_damage_is_named() {
        let content = b"i,j\n0,1\n1,0\n".repeat(50);
        assert_eq!(gunzip(&gzip(&content), "p").unwrap(), content);
        let mut concatenated = gzip(&content);
        concatenated.extend(gzip(&content));
        let error = gunzip(&concatenated, "p").unwrap_err();
        assert!(error.message.contains("concatenated gzip files"), "{error}");
        let mut stored = gzip(&content);
        stored[2] = 0;
        assert!(
            gunzip(&stored, "p")
                .unwrap_err()
                .message
                .contains("method 0")
        );
        let cut = &gzip(&content)[..12];
        assert!(gunzip(cut, "p").is_err());
    }
}
