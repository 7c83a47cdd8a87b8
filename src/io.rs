//! Reading JSON inputs and writing every output file. Inputs are read into typed structs with
//! errors that name the file and the field's path; outputs (reports, `results.json`, VTK) are
//! written atomically, through a temporary file beside the target, an fsync and a rename, so
//! that an interrupted run never leaves a half-written file. Every layer above uses these.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, InputError};

/// Reads a JSON file into `T`; an error names the file and the path of the field.
pub fn read_json_file<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|error| InputError::new(&source, "", format!("cannot read: {error}")))?;
    parse_json(&text, &source)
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

/// Writes `bytes` into `path` through a temporary file beside it and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let io_error = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    let folder = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(folder).map_err(io_error)?;
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "results.json".into());
    let temporary = folder.join(format!(".{file_name}.{}.partial", std::process::id()));
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        file.write_all(bytes)?;
        file.sync_all()
    });
    if let Err(error) = written.and_then(|_| std::fs::rename(&temporary, path)) {
        let _ = std::fs::remove_file(&temporary);
        return Err(io_error(error));
    }
    Ok(())
}
