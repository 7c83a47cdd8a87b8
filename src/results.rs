//! Writing result files: JSON written atomically, so an interrupted run never leaves a
//! half-written file (DESIGN.md contract 5). Check reports go through here today; the run
//! harness's `results.json` will too.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::error::Error;

/// Serialises `value` as pretty JSON into `path`: a temporary file beside it, then a rename.
pub fn write_json_atomically<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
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
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| io_error(e.into()))?;
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        file.write_all(&bytes)?;
        file.write_all(b"\n")?;
        file.sync_all()
    });
    if let Err(error) = written.and_then(|_| std::fs::rename(&temporary, path)) {
        let _ = std::fs::remove_file(&temporary);
        return Err(io_error(error));
    }
    Ok(())
}
