//! The one rule by which `run`, `check` and `bench` choose their finders and decide what a
//! finder that cannot run here means. A list is the names given (each once) or the default
//! list: every registered finder, the O(n²) oracle only up to [`ORACLE_DEFAULT_LIMIT`] points.
//! A finder that cannot run (no adapter, or buffers that do not fit the adapter's bindings,
//! checked before any work) is skipped with its reason when it came from the default list; it
//! is an error (exit 2) when it was named, or when `NEIGHBENCH_REQUIRE_GPU` requires every GPU
//! finder. Roles, not name literals, say which finder is the oracle and which the baseline.

use super::choice::FinderChoice;
use super::registry::{SolverEntry, describe, exceeds_gpu_limits};
use super::{Device, gpu_required};
use crate::error::{Error, InputError};
use crate::gpu::GpuContext;

/// The exact O(n²) finder every other one is held to.
pub const ORACLE: &str = "cpu-brute";

/// The CPU baseline that speed-ups are measured against, and the reference above
/// [`ORACLE_REFERENCE_LIMIT`] points.
pub const BASELINE: &str = "cpu-grid";

/// The oracle is in a default list only up to this many points: it is O(n²), and `bench`
/// times it a dozen times.
pub const ORACLE_DEFAULT_LIMIT: usize = 20_000;

/// The oracle is the default reference up to this many points, the baseline above.
pub const ORACLE_REFERENCE_LIMIT: usize = 100_000;

/// The default reference finder for `particles` particles.
pub fn default_reference(particles: usize) -> &'static str {
    if particles <= ORACLE_REFERENCE_LIMIT {
        ORACLE
    } else {
        BASELINE
    }
}

/// The finders of a list: `specs` (registry names, optionally with parameter values as in
/// `cpu-verlet(skin=0.1)`; each once, in order; an unknown one is an error naming `source`
/// and `field`), or the default list for `particles` points, at their defaults, when `specs`
/// is `None`.
pub fn entries(
    specs: Option<&[String]>,
    source: &str,
    field: &str,
    particles: usize,
) -> Result<Vec<FinderChoice>, InputError> {
    match specs {
        Some(specs) => {
            let mut chosen: Vec<FinderChoice> = Vec::new();
            for spec in specs {
                let choice = FinderChoice::parse(spec, source, field)?;
                let twice = chosen.iter().any(|c| {
                    c.entry.name == choice.entry.name && c.parameters == choice.parameters
                });
                if !twice {
                    chosen.push(choice);
                }
            }
            Ok(chosen)
        }
        None => Ok(super::all()
            .into_iter()
            .filter(|f| f.name != ORACLE || particles <= ORACLE_DEFAULT_LIMIT)
            .map(FinderChoice::of)
            .collect()),
    }
}

/// Why `entry` cannot run at `particles` particles here, or `None` when it can: a search
/// with `extensions` (as `SearchInput::extensions` names them) needs a finder that searches
/// them, and a GPU finder needs an adapter (`gpu`, opened once by the caller) whose bindings
/// hold its buffers. The first is what the finder is, not what this machine has, so
/// [`skip_or_refuse`] skips it from a default list even where a GPU is required.
pub fn unavailable(
    entry: &SolverEntry,
    particles: usize,
    extensions: &[&str],
    gpu: &Result<std::sync::Arc<GpuContext>, String>,
) -> Option<Unavailable> {
    if let Some(reason) = lacks_extensions(entry, extensions) {
        return Some(Unavailable::Unsupported(reason));
    }
    unavailable_here(entry, particles, gpu).map(Unavailable::Here)
}

/// Why a finder cannot run.
#[derive(Debug, Clone, PartialEq)]
pub enum Unavailable {
    /// It does not search what this search has (a second set, radii, a box).
    Unsupported(String),
    /// This machine cannot run it: no adapter, or buffers beyond its bindings.
    Here(String),
}

/// Why `entry` cannot run at `particles` particles on this machine.
fn unavailable_here(
    entry: &SolverEntry,
    particles: usize,
    gpu: &Result<std::sync::Arc<GpuContext>, String>,
) -> Option<String> {
    if entry.device == Device::Cpu {
        return None;
    }
    match gpu {
        Err(reason) => Some(format!("{}: no GPU adapter ({reason})", entry.name)),
        Ok(context) => exceeds_gpu_limits(entry, particles, context),
    }
}

/// Why `entry` cannot search a search with `extensions` (a second point set, per-particle
/// radii, a periodic box), or `None` when it can.
pub fn lacks_extensions(entry: &SolverEntry, extensions: &[&str]) -> Option<String> {
    if extensions.is_empty() || entry.extended_search {
        return None;
    }
    let searching: Vec<&str> = super::all()
        .into_iter()
        .filter(|e| e.extended_search)
        .map(|e| e.name)
        .collect();
    Some(format!(
        "{} searches one point set with one radius in an open box, not {} ({} do)",
        entry.name,
        extensions.join(" and "),
        searching.join(" and ")
    ))
}

/// The rule for a finder that cannot run, for `reason`: an error when it was named
/// (`explicit`), or when a GPU is required and this machine cannot run it; else the reason
/// it is skipped.
pub fn skip_or_refuse(
    entry: &SolverEntry,
    explicit: bool,
    reason: impl Into<Unavailable>,
) -> Result<String, Error> {
    let (reason, here) = match reason.into() {
        Unavailable::Unsupported(reason) => (reason, false),
        Unavailable::Here(reason) => (reason, true),
    };
    if explicit || (here && entry.device == Device::Gpu && gpu_required()) {
        return Err(Error::Unavailable(format!(
            "finder {} cannot run: {reason}",
            entry.name
        )));
    }
    Ok(reason)
}

impl From<String> for Unavailable {
    /// A reason from making the finder: this machine's.
    fn from(reason: String) -> Self {
        Unavailable::Here(reason)
    }
}

/// The adapter, opened only when some of `entries` runs on the GPU.
pub fn open_gpu_for<'a>(
    entries: impl IntoIterator<Item = &'a SolverEntry>,
) -> Result<std::sync::Arc<GpuContext>, String> {
    if entries.into_iter().any(|e| e.device == Device::Gpu) {
        GpuContext::shared()
    } else {
        Err("no GPU finder was selected".into())
    }
}

/// The registry entry of a role, which the registry must hold.
pub fn role(name: &'static str) -> &'static SolverEntry {
    describe(name).expect("the registry holds the oracle and the baseline")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_list_holds_the_oracle_only_while_it_is_cheap() {
        let small = entries(None, "t", "", ORACLE_DEFAULT_LIMIT).unwrap();
        assert!(small.iter().any(|c| c.entry.name == ORACLE));
        let large = entries(None, "t", "", ORACLE_DEFAULT_LIMIT + 1).unwrap();
        assert!(!large.iter().any(|c| c.entry.name == ORACLE));
        assert_eq!(large.len(), super::super::all().len() - 1);
        let named = ["cpu-grid".to_string(), "cpu-grid".to_string()];
        assert_eq!(entries(Some(&named), "t", "", 1).unwrap().len(), 1);
        let skins = [
            "cpu-verlet(skin=0.1)".to_string(),
            "cpu-verlet(skin=0.2)".into(),
        ];
        assert_eq!(entries(Some(&skins), "t", "", 1).unwrap().len(), 2);
        let unknown = entries(Some(&["gpu-octree".into()]), "--finders", "", 1);
        assert_eq!(
            unknown.err().map(|e| e.source).as_deref(),
            Some("--finders")
        );
        assert_eq!(role(ORACLE).name, ORACLE);
        assert_eq!(default_reference(ORACLE_REFERENCE_LIMIT + 1), BASELINE);
    }

    #[test]
    fn a_named_finder_that_cannot_run_is_an_error_and_a_default_one_is_skipped() {
        let gpu = role("gpu-grid");
        let missing: Result<std::sync::Arc<GpuContext>, String> = Err("none here".into());
        let reason = unavailable(gpu, 100, &[], &missing).unwrap();
        let periodic = ["a periodic box"];
        let unsupported = unavailable(gpu, 100, &periodic, &missing).unwrap();
        assert!(matches!(unsupported, Unavailable::Unsupported(_)));
        // Skipped from a default list even where a GPU is required: it is what the finder is.
        assert!(skip_or_refuse(gpu, false, unsupported.clone()).is_ok());
        assert!(skip_or_refuse(gpu, true, unsupported).is_err());
        assert!(unavailable(role(BASELINE), 100, &[], &missing).is_none());
        assert!(unavailable(role(BASELINE), 100, &periodic, &missing).is_none());
        assert!(unavailable(role(ORACLE), 100, &periodic, &missing).is_none());
        let octree = lacks_extensions(role("cpu-octree"), &periodic).unwrap();
        assert!(octree.contains("not a periodic box"), "{octree}");
        assert!(skip_or_refuse(gpu, true, reason.clone()).is_err());
        if !gpu_required() {
            let skipped = skip_or_refuse(gpu, false, reason.clone()).unwrap();
            assert_eq!(Unavailable::Here(skipped), reason);
        }
    }
}
