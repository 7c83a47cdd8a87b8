//! The folder a run writes (`run --out DIR`), and the rule that keeps it from destroying
//! anything: neighbench deletes only what it can prove it wrote. Every folder a run finishes
//! carries a manifest (`neighbench-manifest.json`) naming each file it wrote with its SHA-256.
//! A run into an existing folder replaces it whole, and is refused up front (exit 2, nothing
//! touched) when the folder holds anything else: a file the manifest does not name, one whose
//! content changed since, a link, or no manifest at all. The run writes into a staging folder
//! beside the target that carries the same manifest naming its owner (process id and start
//! time); only such folders, of the same target and with a dead owner, are ever cleaned up,
//! unless `run --resume` takes one up to continue the killed run's work.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, InputError};

/// The name of the manifest in every folder a run writes.
pub const MANIFEST: &str = "neighbench-manifest.json";

/// The manifest's format; bumped when its fields change meaning.
const MANIFEST_SCHEMA_VERSION: u32 = 1;

/// How many foreign entries a refusal names.
const FOREIGN_NAMED: usize = 5;

/// What a folder's manifest says.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    schema_version: u32,
    /// The program and version that wrote the folder.
    written_by: String,
    /// While the folder is a run's staging folder: the folder it will replace (its file name)
    /// and the process writing it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    staging: Option<Staging>,
    /// Every file written, by its path relative to the folder (with `/`), and its SHA-256.
    files: BTreeMap<String, String>,
}

/// Who is writing a staging folder, and for which target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Staging {
    target: String,
    owner: Process,
}

/// A process, named so that a reused process id is not mistaken for it: its id and, where
/// the system tells, its start time (clock ticks since boot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Process {
    pid: u32,
    start_time: Option<u64>,
}

impl Process {
    fn current() -> Self {
        let pid = std::process::id();
        Self {
            pid,
            start_time: start_time(pid),
        }
    }

    /// True while this very process runs: its id is live and, where known, started when it did.
    fn is_alive(&self) -> bool {
        if !Path::new(&format!("/proc/{}", self.pid)).exists() {
            return false;
        }
        match (self.start_time, start_time(self.pid)) {
            (Some(recorded), Some(now)) => recorded == now,
            _ => true,
        }
    }

    /// The lock file's text: the id, then the start time where known.
    fn to_lock_text(self) -> String {
        match self.start_time {
            Some(start) => format!("{} {start}\n", self.pid),
            None => format!("{}\n", self.pid),
        }
    }

    fn from_lock_text(text: &str) -> Option<Self> {
        let mut words = text.split_whitespace();
        let pid = words.next()?.parse().ok()?;
        let start_time = match words.next() {
            Some(word) => Some(word.parse().ok()?),
            None => None,
        };
        Some(Self { pid, start_time })
    }
}

/// Field 22 of `/proc/PID/stat`: when the process started, in clock ticks since boot.
fn start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let after_name = &stat[stat.rfind(')')? + 1..];
    after_name.split_whitespace().nth(19)?.parse().ok()
}

impl Manifest {
    fn new(staging: Option<Staging>) -> Self {
        Self {
            schema_version: MANIFEST_SCHEMA_VERSION,
            written_by: format!("neighbench {}", env!("CARGO_PKG_VERSION")),
            staging,
            files: BTreeMap::new(),
        }
    }

    /// The manifest of `folder`, or `None` where it has none or one that is not ours.
    fn read(folder: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(folder.join(MANIFEST)).ok()?;
        let manifest: Self = serde_json::from_str(&text).ok()?;
        (manifest.schema_version == MANIFEST_SCHEMA_VERSION).then_some(manifest)
    }

    fn write(&self, folder: &Path) -> Result<(), Error> {
        super::write_json_atomically(&folder.join(MANIFEST), self)
    }
}

/// The SHA-256 of a file's content, in hex.
pub fn sha256_file(path: &Path) -> std::io::Result<String> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 16];
    loop {
        let read = file.read(&mut buffer)?;
        if read == 0 {
            break;
        }
        hasher.update(&buffer[..read]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|byte| format!("{byte:02x}"))
        .collect())
}

/// Every entry below `folder` that is not a folder, by its relative path with `/`; links are
/// listed, never followed.
fn entries_below(folder: &Path) -> std::io::Result<Vec<(String, std::fs::FileType)>> {
    let mut found = Vec::new();
    let mut pending = vec![(folder.to_path_buf(), String::new())];
    while let Some((path, prefix)) = pending.pop() {
        for entry in std::fs::read_dir(&path)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let relative = format!("{prefix}{name}");
            let kind = entry.file_type()?;
            if kind.is_dir() {
                pending.push((entry.path(), format!("{relative}/")));
            } else {
                found.push((relative, kind));
            }
        }
    }
    found.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(found)
}

/// What in `folder` neighbench did not write, each with why, at most [`FOREIGN_NAMED`] of
/// them (and the total): every entry that is not a regular file named in the manifest with
/// the content it had when written.
fn foreign_entries(folder: &Path) -> std::io::Result<(Vec<String>, usize)> {
    let manifest = Manifest::read(folder).filter(|m| m.staging.is_none());
    let mut foreign = Vec::new();
    let mut total = 0;
    for (relative, kind) in entries_below(folder)? {
        if relative == MANIFEST && manifest.is_some() {
            continue;
        }
        let why = match manifest.as_ref().and_then(|m| m.files.get(&relative)) {
            _ if !kind.is_file() => "not a regular file",
            None if manifest.is_none() => "no neighbench manifest",
            None => "not written by neighbench",
            Some(hash) if sha256_file(&folder.join(&relative))? != *hash => {
                "changed since neighbench wrote it"
            }
            Some(_) => continue,
        };
        total += 1;
        if foreign.len() < FOREIGN_NAMED {
            foreign.push(format!("{relative} ({why})"));
        }
    }
    Ok((foreign, total))
}

/// True where `folder` is a mount point, which a rename can neither move nor replace.
fn is_mount_point(folder: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let parent = folder.join("..");
        if let (Ok(here), Ok(above)) = (std::fs::metadata(folder), std::fs::metadata(&parent))
            && (here.dev() != above.dev() || here.ino() == above.ino())
        {
            return true;
        }
    }
    // A bind mount shares its device with the folder above: ask the mount table.
    let Ok(canonical) = folder.canonicalize() else {
        return false;
    };
    let Ok(table) = std::fs::read_to_string("/proc/self/mountinfo") else {
        return false;
    };
    table.lines().any(|line| {
        line.split(' ')
            .nth(4)
            .is_some_and(|mount| unescape_mount_path(mount) == canonical.as_os_str())
    })
}

/// A mount path as `/proc/self/mountinfo` writes it, with `\040` and the like decoded.
fn unescape_mount_path(text: &str) -> std::ffi::OsString {
    let bytes = text.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut at = 0;
    while at < bytes.len() {
        let octal = bytes.get(at + 1..at + 4).and_then(|digits| {
            std::str::from_utf8(digits)
                .ok()
                .and_then(|d| u8::from_str_radix(d, 8).ok())
        });
        match (bytes[at], octal) {
            (b'\\', Some(byte)) => {
                decoded.push(byte);
                at += 4;
            }
            (byte, _) => {
                decoded.push(byte);
                at += 1;
            }
        }
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        std::ffi::OsString::from_vec(decoded)
    }
    #[cfg(not(unix))]
    {
        String::from_utf8_lossy(&decoded).into_owned().into()
    }
}

/// A results folder being written: runs write into a fresh sibling folder, which replaces the
/// target whole when the run ends, so that no stale file of an earlier run survives and an
/// interrupted run leaves the old folder as it was. A lock file beside it keeps a second run
/// out while this one writes. See the module's doc for what it refuses.
#[derive(Debug)]
pub struct OutputFolder {
    target: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
    committed: bool,
}

impl OutputFolder {
    /// Takes the lock for `target` and makes the staging folder, after checking that the
    /// target holds nothing neighbench did not write and can be replaced by a rename: an
    /// output that cannot be written is found before any simulation. A symlink `target` is
    /// followed: the folder it points to is replaced, the link stays.
    pub fn prepare(target: &Path, flag: &str) -> Result<Self, Error> {
        let (folder, _) =
            Self::prepare_with(target, flag, None::<fn(&Path) -> Result<(), String>>)?;
        Ok(folder)
    }

    /// As [`OutputFolder::prepare`], for a run that continues an earlier one (`run --resume`):
    /// the staging folder starts as the earlier run's work. That is the staging folder a
    /// killed run left (its owner dead), the newest where several are; else a copy of what the
    /// target holds, where it holds a `results.json` (a run stopped by a signal lands its
    /// finished cases). `accept` is shown the earlier `results.json` first and may refuse it,
    /// with nothing touched; what it returns comes back with the folder. `None` where there
    /// was no earlier work: the run starts afresh.
    pub fn prepare_resuming<T>(
        target: &Path,
        flag: &str,
        accept: impl FnOnce(&Path) -> Result<T, String>,
    ) -> Result<(Self, Option<(T, PathBuf)>), Error> {
        Self::prepare_with(target, flag, Some(accept))
    }

    fn prepare_with<T>(
        target: &Path,
        flag: &str,
        accept: Option<impl FnOnce(&Path) -> Result<T, String>>,
    ) -> Result<(Self, Option<(T, PathBuf)>), Error> {
        let refused = |message: String| -> Error { InputError::new(flag, "", message).into() };
        let target = resolve_target(target).map_err(refused)?;
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| refused(format!("{} names no folder", target.display())))?;
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        if target.exists() && !target.is_dir() {
            return Err(refused(format!(
                "{} exists and is not a folder",
                target.display()
            )));
        }
        std::fs::create_dir_all(&parent)
            .map_err(|error| refused(format!("cannot create {}: {error}", parent.display())))?;
        let lock = parent.join(format!(".{name}.lock"));
        take_lock(&lock).map_err(refused)?;
        // From here on the lock is ours: a refusal below drops `folder`, which releases it.
        let folder = Self {
            staging: parent.join(format!(".{name}.{}.partial", std::process::id())),
            target,
            lock,
            committed: false,
        };
        folder.check_replaceable().map_err(refused)?;
        let cannot_write = |error: std::io::Error| {
            refused(format!("cannot write into {}: {error}", parent.display()))
        };
        // The earlier work a resumed run continues, shown to `accept` before anything moves.
        let earlier = match accept {
            None => None,
            Some(accept) => {
                let killed = newest_abandoned_staging(&parent, &name);
                let source = killed.clone().or_else(|| {
                    folder
                        .target
                        .join(RESULTS_FILE)
                        .is_file()
                        .then(|| folder.target.clone())
                });
                match source {
                    None => None,
                    Some(source) => {
                        let accepted = accept(&source.join(RESULTS_FILE)).map_err(refused)?;
                        match &killed {
                            // Moved before the cleanup below, which would delete it.
                            Some(killed) => std::fs::rename(killed, &folder.staging),
                            None => copy_folder(&source, &folder.staging),
                        }
                        .map_err(cannot_write)?;
                        Some((accepted, source))
                    }
                }
            }
        };
        remove_abandoned_staging(&parent, &name);
        std::fs::create_dir_all(&folder.staging).map_err(cannot_write)?;
        let marker = Manifest::new(Some(Staging {
            target: name,
            owner: Process::current(),
        }));
        marker
            .write(&folder.staging)
            .map_err(|error| refused(format!("cannot write into {}: {error}", parent.display())))?;
        Ok((folder, earlier))
    }

    /// Refuses a target that a run could not replace without loss: one holding anything
    /// neighbench did not write, or a mount point.
    fn check_replaceable(&self) -> Result<(), String> {
        let target = &self.target;
        if !target.is_dir() {
            return Ok(());
        }
        let (foreign, total) = foreign_entries(target)
            .map_err(|error| format!("cannot read {}: {error}", target.display()))?;
        if total > 0 {
            let more = if total > foreign.len() {
                format!(" and {} more", total - foreign.len())
            } else {
                String::new()
            };
            return Err(format!(
                "{} holds what neighbench did not write: {}{more}. A run replaces its folder \
                 whole, so nothing was touched: give a new or empty folder, or one that an \
                 earlier run wrote (a folder of a neighbench without manifests is marked by \
                 `neighbench plot` on its results.json)",
                target.display(),
                foreign.join(", ")
            ));
        }
        if is_mount_point(target) {
            return Err(format!(
                "{} is a mount point, which a run cannot replace (it renames its finished \
                 folder into place): give a folder inside it",
                target.display()
            ));
        }
        Ok(())
    }

    /// Where the run writes until it ends.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the run replaces (symlinks followed).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes the manifest of everything written and replaces the target by it; returns the
    /// target. The folder it replaces is deleted only when it still holds nothing but what
    /// neighbench wrote; otherwise it is kept beside the target and a warning says where.
    pub fn commit(mut self) -> Result<PathBuf, Error> {
        let io_error = |source| Error::Io {
            path: self.target.display().to_string(),
            source,
        };
        let mut manifest = Manifest::new(None);
        for (relative, kind) in entries_below(&self.staging).map_err(io_error)? {
            if relative != MANIFEST && kind.is_file() {
                let hash = sha256_file(&self.staging.join(&relative)).map_err(io_error)?;
                manifest.files.insert(relative, hash);
            }
        }
        manifest.write(&self.staging)?;
        let retired = self.staging.with_extension("old");
        let replacing = self.target.exists();
        if replacing {
            std::fs::rename(&self.target, &retired).map_err(io_error)?;
        }
        if let Err(error) = std::fs::rename(&self.staging, &self.target) {
            if replacing {
                let _ = std::fs::rename(&retired, &self.target);
            }
            return Err(io_error(error));
        }
        self.committed = true;
        if replacing {
            match foreign_entries(&retired) {
                Ok((_, 0)) => {
                    let _ = std::fs::remove_dir_all(&retired);
                }
                _ => eprintln!(
                    "neighbench: warning: the earlier {} gained files that neighbench did not \
                     write while this run went on; it is kept as {}",
                    self.target.display(),
                    retired.display()
                ),
            }
        }
        Ok(self.target.clone())
    }
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// `target` with its symlinks followed, made absolute where it exists, so that `.` or a
/// link names the folder it really is.
fn resolve_target(target: &Path) -> Result<PathBuf, String> {
    let resolved = super::resolve_symlinks(target)
        .map_err(|error| format!("cannot follow {}: {error}", target.display()))?;
    Ok(resolved.canonicalize().unwrap_or(resolved))
}

/// Adds `files` (inside `folder`) to its manifest with their current hashes, making the
/// manifest where there is none: how `plot` marks the figures it draws beside a results file
/// as neighbench's. Files elsewhere are left out.
pub fn record_in_manifest(folder: &Path, files: &[PathBuf]) -> Result<(), Error> {
    let mut manifest = Manifest::read(folder)
        .filter(|m| m.staging.is_none())
        .unwrap_or_else(|| Manifest::new(None));
    for file in files {
        let Ok(relative) = file.strip_prefix(folder) else {
            continue;
        };
        let hash = sha256_file(file).map_err(|source| Error::Io {
            path: file.display().to_string(),
            source,
        })?;
        let relative = relative
            .components()
            .map(|c| c.as_os_str().to_string_lossy())
            .collect::<Vec<_>>()
            .join("/");
        manifest.files.insert(relative, hash);
    }
    manifest.write(folder)
}

/// Removes those of `files` (inside `folder`) that its manifest names with the content they
/// had when written, and drops them from the manifest: how `plot` takes away a figure an
/// earlier drawing made that this one no longer draws. A file the manifest does not name, or
/// one edited since, is left alone. Returns the files removed.
pub fn remove_recorded(folder: &Path, files: &[PathBuf]) -> Result<Vec<PathBuf>, Error> {
    let Some(mut manifest) = Manifest::read(folder).filter(|m| m.staging.is_none()) else {
        return Ok(Vec::new());
    };
    let mut removed = Vec::new();
    for file in files {
        let Ok(relative) = file.strip_prefix(folder) else {
            continue;
        };
        let relative = relative.to_string_lossy().replace('\\', "/");
        let Some(hash) = manifest.files.get(&relative) else {
            continue;
        };
        if sha256_file(file).is_ok_and(|now| now == *hash) {
            std::fs::remove_file(file).map_err(|source| Error::Io {
                path: file.display().to_string(),
                source,
            })?;
            manifest.files.remove(&relative);
            removed.push(file.clone());
        }
    }
    if !removed.is_empty() {
        manifest.write(folder)?;
    }
    Ok(removed)
}

/// The file of a run's results in its folder.
const RESULTS_FILE: &str = "results.json";

/// Every folder beside the target left by runs of `name` that were killed, with whether it
/// is a retired folder: staging folders named as this target's (`.NAME.PID.partial`) whose
/// manifest says they stage `name` for process PID, now dead; and retired folders
/// (`.NAME.PID.old`) of a dead run that hold nothing neighbench did not write.
fn abandoned_staging(parent: &Path, name: &str) -> Vec<(PathBuf, bool)> {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return Vec::new();
    };
    let prefix = format!(".{name}.");
    let mut found = Vec::new();
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = file_name.strip_prefix(&prefix) else {
            continue;
        };
        let (pid, retired) = match (rest.strip_suffix(".partial"), rest.strip_suffix(".old")) {
            (Some(pid), _) => (pid, false),
            (_, Some(pid)) => (pid, true),
            _ => continue,
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if !entry.file_type().is_ok_and(|kind| kind.is_dir()) {
            continue;
        }
        let path = entry.path();
        let abandoned = if retired {
            let owner = Process {
                pid,
                start_time: None,
            };
            !owner.is_alive() && matches!(foreign_entries(&path), Ok((_, 0)))
        } else {
            Manifest::read(&path)
                .and_then(|manifest| manifest.staging)
                .is_some_and(|staging| {
                    // Our own process's staging of a target whose lock we hold is stale too.
                    let stale = !staging.owner.is_alive() || staging.owner == Process::current();
                    staging.target == name && staging.owner.pid == pid && stale
                })
        };
        if abandoned {
            found.push((path, retired));
        }
    }
    found
}

/// Removes what [`abandoned_staging`] finds; anything else is left alone.
fn remove_abandoned_staging(parent: &Path, name: &str) {
    for (path, _) in abandoned_staging(parent, name) {
        let _ = std::fs::remove_dir_all(&path);
    }
}

/// The abandoned staging folder of `name` with the newest `results.json`: the work of the
/// last killed run, which `run --resume` continues.
fn newest_abandoned_staging(parent: &Path, name: &str) -> Option<PathBuf> {
    abandoned_staging(parent, name)
        .into_iter()
        .filter(|(_, retired)| !retired)
        .filter_map(|(path, _)| {
            let written = std::fs::metadata(path.join(RESULTS_FILE))
                .and_then(|m| m.modified())
                .ok()?;
            Some((written, path))
        })
        .max_by_key(|(written, _)| *written)
        .map(|(_, path)| path)
}

/// Copies every file and folder of `from` into a new folder `to` (links are not followed:
/// a folder a run wrote holds none).
fn copy_folder(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for (relative, kind) in entries_below(from)? {
        if !kind.is_file() || relative == MANIFEST {
            continue;
        }
        let destination = to.join(&relative);
        if let Some(folder) = destination.parent() {
            std::fs::create_dir_all(folder)?;
        }
        std::fs::copy(from.join(&relative), destination)?;
    }
    Ok(())
}

/// Creates `lock` naming this process; a lock left by a process that no longer runs (or
/// whose id now belongs to another process) is taken over.
fn take_lock(lock: &Path) -> Result<(), String> {
    use std::io::{ErrorKind, Write};
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(lock)
        {
            Ok(mut file) => {
                let _ = file.write_all(Process::current().to_lock_text().as_bytes());
                return Ok(());
            }
            Err(error) if error.kind() == ErrorKind::AlreadyExists => {
                let text = std::fs::read_to_string(lock).unwrap_or_default();
                if let Some(holder) = Process::from_lock_text(&text)
                    && holder.is_alive()
                {
                    return Err(format!(
                        "another run (process {}) is writing this folder; its lock is {}",
                        holder.pid,
                        lock.display()
                    ));
                }
                let _ = std::fs::remove_file(lock);
            }
            Err(error) => return Err(format!("cannot write {}: {error}", lock.display())),
        }
    }
    Err(format!("cannot take the lock {}", lock.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let folder = std::env::temp_dir()
            .join(format!("neighbench-output-folder-{}", std::process::id()))
            .join(name);
        let _ = std::fs::remove_dir_all(&folder);
        std::fs::create_dir_all(&folder).unwrap();
        folder
    }

    #[test]
    fn this_process_is_alive_and_a_different_start_time_is_not() {
        let me = Process::current();
        assert!(me.is_alive());
        if let Some(start) = me.start_time {
            let reused = Process {
                pid: me.pid,
                start_time: Some(start + 1),
            };
            assert!(!reused.is_alive(), "a reused process id is not the owner");
        }
        assert_eq!(Process::from_lock_text(&me.to_lock_text()), Some(me));
        assert_eq!(Process::from_lock_text("12 x"), None);
    }

    #[test]
    fn a_committed_folder_is_all_ours_until_a_file_is_added_or_changed() {
        let parent = scratch("commit");
        let target = parent.join("out");
        let folder = OutputFolder::prepare(&target, "--out").unwrap();
        std::fs::create_dir_all(folder.path().join("vtk")).unwrap();
        std::fs::write(folder.path().join("vtk").join("a.vtk"), "a").unwrap();
        std::fs::write(folder.path().join("results.json"), "{}").unwrap();
        folder.commit().unwrap();
        assert_eq!(foreign_entries(&target).unwrap().1, 0);
        std::fs::write(target.join("vtk").join("a.vtk"), "edited").unwrap();
        let (foreign, total) = foreign_entries(&target).unwrap();
        assert_eq!(total, 1);
        assert!(foreign[0].contains("changed since"), "{foreign:?}");
        std::fs::write(target.join("vtk").join("a.vtk"), "a").unwrap();
        std::fs::write(target.join("notes.txt"), "mine").unwrap();
        let (foreign, _) = foreign_entries(&target).unwrap();
        assert!(
            foreign[0].starts_with("notes.txt (not written"),
            "{foreign:?}"
        );
        let refused = OutputFolder::prepare(&target, "--out").unwrap_err();
        assert!(refused.to_string().contains("notes.txt"), "{refused}");
        assert!(target.join("notes.txt").exists() && target.join("results.json").exists());
        assert!(
            !parent.join(".out.lock").exists(),
            "a refusal releases the lock"
        );
    }

    #[test]
    fn only_our_own_dead_staging_is_cleaned() {
        let parent = scratch("staging");
        // A dead run's staging of `run`: marked, its owner gone (ids above 2^22 are never used).
        let dead = parent.join(".run.4000000.partial");
        std::fs::create_dir_all(&dead).unwrap();
        let staging = Staging {
            target: "run".into(),
            owner: Process {
                pid: 4_000_000,
                start_time: None,
            },
        };
        Manifest::new(Some(staging.clone())).write(&dead).unwrap();
        // The same name without our marker, a neighbour's (`run.2`) and a live owner's.
        let unmarked = parent.join(".run.4000001.partial");
        std::fs::create_dir_all(&unmarked).unwrap();
        let neighbour = parent.join(".run.2.4000000.partial");
        std::fs::create_dir_all(&neighbour).unwrap();
        // Process 1 (init) runs as long as the system does.
        let live = parent.join(".run.1.partial");
        std::fs::create_dir_all(&live).unwrap();
        Manifest::new(Some(Staging {
            target: "run".into(),
            owner: Process {
                pid: 1,
                start_time: start_time(1),
            },
        }))
        .write(&live)
        .unwrap();
        remove_abandoned_staging(&parent, "run");
        assert!(!dead.exists(), "the dead run's own staging goes");
        for kept in [&unmarked, &neighbour, &live] {
            assert!(kept.exists(), "{} was deleted", kept.display());
        }
    }

    #[test]
    fn only_recorded_unchanged_files_are_removed() {
        let folder = scratch("recorded");
        let (ours, edited, foreign) = (
            folder.join("a.png"),
            folder.join("b.png"),
            folder.join("c.png"),
        );
        for file in [&ours, &edited, &foreign] {
            std::fs::write(file, "figure").unwrap();
        }
        record_in_manifest(&folder, &[ours.clone(), edited.clone()]).unwrap();
        std::fs::write(&edited, "edited by hand").unwrap();
        let removed =
            remove_recorded(&folder, &[ours.clone(), edited.clone(), foreign.clone()]).unwrap();
        assert_eq!(removed, std::slice::from_ref(&ours));
        assert!(!ours.exists() && edited.exists() && foreign.exists());
        let manifest = Manifest::read(&folder).unwrap();
        assert!(!manifest.files.contains_key("a.png") && manifest.files.contains_key("b.png"));
    }

    #[test]
    fn mount_points_are_recognised() {
        assert!(is_mount_point(Path::new("/")));
        assert!(Path::new("/proc").exists() && is_mount_point(Path::new("/proc")));
        assert!(!is_mount_point(&scratch("plain")));
        assert_eq!(unescape_mount_path(r"/a\040b"), "/a b");
    }
}
