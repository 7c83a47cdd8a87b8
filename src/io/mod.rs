//! Reading JSON inputs and writing every output file. Inputs are read into typed structs with
//! errors that name the file and the field's path; outputs (reports, `results.json`, VTK) are
//! written atomically, through a temporary file beside the target, an fsync and a rename, so
//! that an interrupted run never leaves a half-written file. A run's whole folder goes through
//! [`OutputFolder`], which never deletes what neighbench did not write. NumPy `.npy` arrays
//! (points, pairs) and `.npz` archives of them (points, CSR lists) are read here too, LAMMPS text
//! dumps are walked to their rows here (for the points and the pairs readers), and any input
//! compressed with gzip is inflated here. Every layer above uses these.

mod gzip;
mod lammps;
mod npy;
mod npz;
mod output_folder;

pub use gzip::{GZIP_MAGIC, gunzip, read_input};
pub use lammps::{DumpBox, DumpFrame, DumpKind, is_lammps_dump, parse_dump};
pub use npy::{NPY_MAGIC, NpyArray, NpyValues, parse_npy, write_npy_bytes};
pub use npz::{NPZ_MAGIC, parse_npz};
pub use output_folder::{MANIFEST, OutputFolder, record_in_manifest, remove_recorded, sha256_file};

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, InputError};

/// The text of `path` and the name errors give it.
fn read_text(path: &Path) -> Result<(String, String), InputError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|error| InputError::new(&source, "", format!("cannot read: {error}")))?;
    Ok((text, source))
}

/// Reads a JSON file into `T`; an error names the file and the path of the field.
pub fn read_json_file<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let (text, source) = read_text(path)?;
    parse_json(&text, &source)
}

/// Parses a JSON object into the record `T`, refusing the positional form (a record written
/// as an array of its fields' values, which serde would otherwise accept): files name their
/// fields. An error names `source` and the path of the field.
pub fn parse_json_object<T: serde::de::DeserializeOwned>(
    text: &str,
    source: &str,
) -> Result<T, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if !text.trim_start().starts_with('{') {
        return Err(InputError::new(
            source,
            "",
            "must be a JSON object with named fields, not a positional array or another value",
        ));
    }
    parse_json(text, source)
}

/// Reads a JSON object file into the record `T`, as [`parse_json_object`].
pub fn read_json_object_file<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let (text, source) = read_text(path)?;
    parse_json_object(&text, &source)
}

/// Parses JSON text into `T`; an error names `source` and the path of the field.
pub fn parse_json<T: serde::de::DeserializeOwned>(
    text: &str,
    source: &str,
) -> Result<T, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let deserializer = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|error| {
        let field = error.path().to_string();
        let field = if field == "." { String::new() } else { field };
        InputError::new(source, field, error.into_inner().to_string())
    })
}

/// Refuses an output that is one of the inputs (`--report` given the points file, say):
/// writing it would destroy what was read. `flag` names the output's option; each input is
/// a path and the option or argument it came from.
pub fn refuse_overwriting_input(
    output: &Path,
    flag: &str,
    inputs: &[(&Path, &str)],
) -> Result<(), InputError> {
    let Ok(output_file) = output.canonicalize() else {
        return Ok(()); // it does not exist yet, so it is no input
    };
    for (input, origin) in inputs {
        if input.canonicalize().is_ok_and(|input| input == output_file) {
            return Err(InputError::new(
                flag,
                "",
                format!(
                    "{} is also the input {origin}; writing there would destroy it",
                    output.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Checks, before any work, that `path` (given by `flag`) can be written as [`write_atomically`]
/// writes it: a special file (a pipe, `/dev/stdout`) is written through; otherwise its folder
/// must exist or be creatable and take a new file, and `path` must not be a folder.
pub fn check_writable(path: &Path, flag: &str) -> Result<(), InputError> {
    let refuse = |message: String| InputError::new(flag, "", message);
    if let Ok(metadata) = std::fs::metadata(path) {
        if metadata.is_dir() {
            return Err(refuse(format!("{} is a folder", path.display())));
        }
        if !metadata.is_file() {
            return Ok(());
        }
    }
    let target = resolve_symlinks(path)
        .map_err(|error| refuse(format!("cannot follow {}: {error}", path.display())))?;
    let folder = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(folder)
        .map_err(|error| refuse(format!("cannot create {}: {error}", folder.display())))?;
    let probe = folder.join(format!(".neighbench-probe.{}", std::process::id()));
    std::fs::File::create(&probe)
        .map_err(|error| refuse(format!("cannot write into {}: {error}", folder.display())))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Serialises `value` as compact JSON into `path` (results files hold thousands of records),
/// atomically.
pub fn write_compact_json_atomically<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let bytes = serde_json::to_vec(value).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e.into(),
    })?;
    write_atomically(path, &bytes)
}

/// Serialises `value` as pretty JSON into `path`: a temporary file beside it, then a rename.
pub fn write_json_atomically<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e.into(),
    })?;
    write_atomically(path, &bytes)
}

/// Writes `bytes` into `path`, the one way every output is written.
///
/// - A symlink is followed: its target is written.
/// - A regular file (or a new one) is replaced atomically: the bytes go to an unnamed file in
///   the same folder (Linux `O_TMPFILE`; elsewhere a hidden temporary name), are synced, get
///   a name and are renamed over the target. A process killed meanwhile leaves the old file
///   intact and, with `O_TMPFILE`, nothing behind.
/// - An existing special file (a device such as `/dev/null`, a FIFO) is written through,
///   never replaced; a directory is refused.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let io_error = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    // A special file is written through wherever it is reached from: `/dev/stdout` is a link
    // to `/proc/self/fd/1`, whose target (`pipe:[…]`) names no path, so it is opened as given.
    if let Ok(metadata) = std::fs::metadata(path)
        && !metadata.is_file()
        && !metadata.is_dir()
    {
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io_error)?;
        return file.write_all(bytes).map_err(io_error);
    }
    let target = resolve_symlinks(path).map_err(io_error)?;
    if let Ok(metadata) = std::fs::metadata(&target) {
        if metadata.is_dir() {
            return Err(io_error(std::io::Error::other("is a directory")));
        }
        if !metadata.is_file() {
            let mut file = std::fs::OpenOptions::new()
                .write(true)
                .open(&target)
                .map_err(io_error)?;
            return file.write_all(bytes).map_err(io_error);
        }
    }
    let folder = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    std::fs::create_dir_all(&folder).map_err(io_error)?;
    let file_name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let temporary = folder.join(format!(".{file_name}.{}.partial", std::process::id()));
    let written = write_unnamed_then_link(&folder, &temporary, bytes)
        .and_then(|_| std::fs::rename(&temporary, &target))
        .and_then(|_| sync_folder(&folder));
    if let Err(error) = written {
        let _ = std::fs::remove_file(&temporary);
        return Err(io_error(error));
    }
    Ok(())
}

/// `path` with every symlink on it followed (a dangling link resolves to where it points).
pub(crate) fn resolve_symlinks(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let mut target = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&target) {
            Ok(metadata) if metadata.file_type().is_symlink() => {
                let link = std::fs::read_link(&target)?;
                target = match target.parent() {
                    Some(parent) if link.is_relative() => parent.join(link),
                    _ => link,
                };
            }
            _ => return Ok(target),
        }
    }
    Err(std::io::Error::other("too many levels of symbolic links"))
}

/// Writes `bytes` to a file with no name in `folder`, syncs it, and links it as `temporary`;
/// where unnamed files are not available, writes `temporary` directly.
fn write_unnamed_then_link(folder: &Path, temporary: &Path, bytes: &[u8]) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        use std::os::unix::fs::OpenOptionsExt;
        use std::os::unix::io::AsRawFd;
        let unnamed = std::fs::OpenOptions::new()
            .write(true)
            .mode(0o644)
            .custom_flags(libc::O_TMPFILE)
            .open(folder);
        if let Ok(mut file) = unnamed {
            write_slowly_for_tests(&mut file, bytes)?;
            file.sync_all()?;
            let source = std::ffi::CString::new(format!("/proc/self/fd/{}", file.as_raw_fd()))
                .map_err(std::io::Error::other)?;
            let destination = std::ffi::CString::new(temporary.as_os_str().as_bytes())
                .map_err(std::io::Error::other)?;
            // SAFETY: both are valid NUL-terminated paths; linkat only reads them.
            let linked = unsafe {
                libc::linkat(
                    libc::AT_FDCWD,
                    source.as_ptr(),
                    libc::AT_FDCWD,
                    destination.as_ptr(),
                    libc::AT_SYMLINK_FOLLOW,
                )
            };
            if linked == 0 {
                return Ok(());
            }
            // Some filesystems refuse to link an unnamed file: fall back to a named one.
        }
    }
    let mut file = std::fs::File::create(temporary)?;
    write_slowly_for_tests(&mut file, bytes)?;
    file.sync_all()
}

/// Writes `bytes`; with `NEIGHBENCH_TEST_SLOW_WRITES=1` (tests only) pauses halfway, so that a
/// test can kill the process in the middle of a write.
fn write_slowly_for_tests(file: &mut std::fs::File, bytes: &[u8]) -> std::io::Result<()> {
    if std::env::var_os("NEIGHBENCH_TEST_SLOW_WRITES").is_some() {
        let half = bytes.len() / 2;
        file.write_all(&bytes[..half])?;
        file.flush()?;
        std::thread::sleep(std::time::Duration::from_secs(3));
        return file.write_all(&bytes[half..]);
    }
    file.write_all(bytes)
}

/// Makes a rename in `folder` durable, where the system lets a folder be synced.
fn sync_folder(folder: &Path) -> std::io::Result<()> {
    if let Ok(handle) = std::fs::File::open(folder) {
        let _ = handle.sync_all();
    }
    Ok(())
}
