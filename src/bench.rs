//! `neighbench bench`: times finders on one's own points. Each finder makes one untimed call,
//! then `repeat` timed calls, each producing the full CSR lists by id: in a row, or with
//! `--interleave` in rounds of one call of each finder, and with several `--threads` counts
//! each finder at each count as a finder of its own; the table gives the
//! pairs, the median, min and max milliseconds and the nanoseconds per pair found, and for a
//! GPU finder its device time beside them (the GPU's timestamps of its own passes), and for a
//! finder that times its phases (`cpu-grid`, `cpu-octree` by the wall clock, the GPU finders
//! by the same timestamps as their device time) each phase's median. Every
//! finder must find the same number of pairs (a cheap agreement check; `check` is the exact
//! one). Wall time on this machine, as any benchmark: compare within one run, quote medians.

use serde::Serialize;

use crate::check::{LoadedSearch, PointsFiles, SearchExtensions};
use crate::error::{Error, InputError};
use crate::results::{Machine, Provenance};
use crate::solvers::{self, Device};

pub use crate::timing::{
    Contestant, FinderTiming, Interleaved, MAX_SAMPLES, MAX_THREADS, PhaseTiming, Sampling,
    time_interleaved, time_one,
};

/// Version of the report layout below.
pub const BENCH_SCHEMA_VERSION: u32 = 1;

/// A finder that failed while it was timed; the others' timings are kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailedFinder {
    /// Registry name.
    pub name: String,
    /// What went wrong.
    pub reason: String,
}

/// A finder that could not run here.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedFinder {
    /// Registry name.
    pub name: String,
    /// Why.
    pub reason: String,
}

/// The whole report, as written by `--report`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// Layout version, [`BENCH_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The point file.
    pub source: String,
    /// Points.
    pub particles: usize,
    /// The radius `h` (the largest, with per-particle radii).
    pub radius: f32,
    /// A second point set, per-particle radii or a periodic box, where the bench had them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchExtensions>,
    /// Where it ran.
    pub machine: Machine,
    /// What produced it: build, command line, the points file's hash, how times were taken.
    #[serde(default)]
    pub provenance: Option<Provenance>,
    /// One entry per finder timed.
    pub finders: Vec<FinderTiming>,
    /// Finders from the default list that could not run here.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<SkippedFinder>,
    /// Finders that failed while running (exit 3 once the report is written).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<FailedFinder>,
    /// True when the finders were timed in rounds, one call of each per round
    /// (`--interleave`); absent when each finder's calls ran in a row.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub interleaved: bool,
    /// Where SIGINT or SIGTERM stopped the bench: the signal, the finder being timed (its
    /// calls so far are dropped) and those not timed; every finder timed before it is kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interrupted: Option<String>,
}

/// What `bench --interleave` adds to [`TIMING_METHOD`].
const INTERLEAVED_METHOD: &str = "; interleaved: after one untimed call of each finder, rounds of one timed call of each, forward in even rounds and backward in odd ones, each finder's time limits counted over its own calls";

/// How `bench` times, as its reports' provenance says.
const TIMING_METHOD: &str = "wall time (std::time::Instant) of each whole find_into call, lists included, into the list storage of the call before (reused as run reuses it); GPU finders read their lists back to the host inside it (the export time); their device_* fields sum GPU timestamp spans from the first pass of each submission to its end, read after the call's clock stopped; phases are a CPU finder's wall-clock spans between its phases, or a GPU finder's timestamp spans divided by stamps between its passes (phases_clock)";

impl BenchReport {
    /// An empty report of a bench of `search` (from `files`) at radius `radius` on `machine`.
    fn new(
        files: &PointsFiles,
        search: &LoadedSearch,
        radius: f32,
        machine: Machine,
        interleaved: bool,
    ) -> Result<Self, Error> {
        let method = if interleaved {
            format!("{TIMING_METHOD}{INTERLEAVED_METHOD}")
        } else {
            TIMING_METHOD.to_string()
        };
        Ok(BenchReport {
            schema_version: BENCH_SCHEMA_VERSION,
            source: files.points.display().to_string(),
            particles: search.searching,
            radius,
            search: search.extensions(),
            machine,
            provenance: Some(Provenance::current(&files.inputs(), &method)?),
            finders: Vec::new(),
            skipped: Vec::new(),
            failed: Vec::new(),
            interleaved,
            interrupted: None,
        })
    }

    /// True when every finder found the same number of pairs.
    pub fn agree(&self) -> bool {
        self.finders.windows(2).all(|w| w[0].pairs == w[1].pairs)
    }

    /// The table printed after a run.
    pub fn table(&self) -> String {
        let names = self.finders.iter().map(|f| f.name.len());
        let width = names.fold(crate::solvers::registry::NAME_WIDTH, usize::max);
        let mut out = format!(
            "{}: {} points{}, radius {}, {} threads{}\n{:<width$} {:>12} {:>6} {:>11} {:>11} {:>11} {:>9} {:>9} {:>11} {:>11}\n",
            self.source,
            self.particles,
            SearchExtensions::describe(self.search.as_ref()),
            self.radius,
            self.machine.threads,
            if self.interleaved {
                ", interleaved"
            } else {
                ""
            },
            "finder",
            "pairs",
            "calls",
            "median ms",
            "min ms",
            "max ms",
            "ns/pair",
            "Mpairs/s",
            "device ms",
            "dev ns/pair"
        );
        for f in &self.finders {
            let (device, device_per_pair) = match f.device_median_ms {
                Some(ms) => (
                    format!("{ms:.3}"),
                    format!("{:.2}", ms * 1e6 / f.pairs.max(1) as f64),
                ),
                None => ("-".into(), "-".into()),
            };
            out.push_str(&format!(
                "{:<width$} {:>12} {:>6} {:>11.3} {:>11.3} {:>11.3} {:>9.2} {:>9.1} {device:>11} {device_per_pair:>11}\n",
                f.name,
                f.pairs,
                f.repeats,
                f.median_ms,
                f.min_ms,
                f.max_ms,
                f.median_ms * 1e6 / f.pairs.max(1) as f64,
                f.pairs_per_second / 1e6
            ));
        }
        if self.finders.iter().any(|f| f.device_median_ms.is_some()) {
            out.push_str(
                "median ms is the export time (lists by id on the host); device ms is the GPU's own passes, by its timestamps\n",
            );
        }
        for f in self.finders.iter().filter(|f| !f.phases.is_empty()) {
            let phases: Vec<String> = f
                .phases
                .iter()
                .map(|phase| format!("{} {:.3}", phase.name, phase.median_ms))
                .collect();
            let clock = match f.phases_clock.as_deref() {
                Some("device") => " (device)",
                _ => "",
            };
            out.push_str(&format!(
                "{:<width$} phases{clock}, median ms: {}\n",
                f.name,
                phases.join(", ")
            ));
        }
        for f in self.finders.iter().filter(|f| !f.counters.is_empty()) {
            let counts: Vec<String> = f.counters.iter().map(|(k, v)| format!("{k} {v}")).collect();
            out.push_str(&format!(
                "{:<width$} {} (every call searched the same points: work kept between calls is reused)\n",
                f.name,
                counts.join(", ")
            ));
        }
        for s in &self.skipped {
            out.push_str(&format!("{:<width$} skipped: {}\n", s.name, s.reason));
        }
        for f in &self.failed {
            out.push_str(&format!("{:<width$} FAILED: {}\n", f.name, f.reason));
        }
        if let Some(reason) = &self.interrupted {
            out.push_str(&format!("interrupted by {reason}\n"));
        }
        let cores = self.machine.cores;
        let most_threads = self
            .finders
            .iter()
            .filter_map(|f| f.threads)
            .chain([self.machine.threads])
            .max()
            .unwrap_or(1);
        if most_threads > cores {
            out.push_str(&format!(
                "{most_threads} threads on {cores} cores: threads beyond the cores take turns on them, so those times measure oversubscription, not more parallel work\n"
            ));
        }
        if self.machine.software_adapter && self.finders.iter().any(|f| f.name.starts_with("gpu")) {
            out.push_str(
                "GPU times are from a software driver: correctness only, not a speed measure.\n",
            );
        }
        out
    }
}

/// `neighbench bench --points FILE --radius H`: times each finder on the file's points, on
/// `sampling.threads` worker threads where it says.
pub fn bench_points(
    files: &PointsFiles,
    finders: Option<&[String]>,
    sampling: Sampling,
    progress: impl FnMut(&str) + Send,
) -> Result<BenchReport, Error> {
    sampling.validate()?;
    match sampling.threads {
        None => bench_on_this_pool(files, finders, sampling, &[], progress),
        Some(threads) => rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Unavailable(format!("{threads} worker threads: {e}")))?
            .install(|| bench_on_this_pool(files, finders, sampling, &[], progress)),
    }
}

/// `neighbench bench --threads 1,2`: [`bench_points`] with each finder timed on each of
/// `thread_counts` worker threads (at least two counts, each once), as a finder of its own,
/// named with its count: `cpu-grid (1 thread)`. With `sampling.interleave`, every finder at
/// every count takes part in the same rounds, so a ratio between counts comes from the same
/// minutes. `sampling.threads` must be `None` (refused otherwise).
pub fn bench_points_across_threads(
    files: &PointsFiles,
    finders: Option<&[String]>,
    sampling: Sampling,
    thread_counts: &[usize],
    progress: impl FnMut(&str) + Send,
) -> Result<BenchReport, Error> {
    sampling.validate()?;
    if sampling.threads.is_some() {
        return Err(InputError::new("--threads", "", "one count, or several, not both").into());
    }
    let mut pools = Vec::with_capacity(thread_counts.len());
    for (k, &threads) in thread_counts.iter().enumerate() {
        Sampling {
            threads: Some(threads),
            ..sampling
        }
        .validate()?;
        if thread_counts[..k].contains(&threads) {
            return Err(
                InputError::new("--threads", "", format!("{threads} is given twice")).into(),
            );
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Unavailable(format!("{threads} worker threads: {e}")))?;
        pools.push(ThreadCount {
            threads,
            pool: std::sync::Arc::new(pool),
        });
    }
    bench_on_this_pool(files, finders, sampling, &pools, progress)
}

/// One of the thread counts of [`bench_points_across_threads`], and its pool.
struct ThreadCount {
    threads: usize,
    pool: std::sync::Arc<rayon::ThreadPool>,
}

/// A finder of the bench at one thread count (`None`: the pool the bench runs on).
struct Entry<'a> {
    choice: &'a solvers::FinderChoice,
    count: Option<&'a ThreadCount>,
}

impl Entry<'_> {
    /// The finder's name in the report: its label, and its thread count where it has one.
    fn label(&self) -> String {
        match self.count {
            None => self.choice.label(),
            Some(count) => {
                let plural = if count.threads == 1 { "" } else { "s" };
                format!("{} ({} thread{plural})", self.choice.label(), count.threads)
            }
        }
    }

    /// Runs `work` on the entry's pool.
    fn install<R: Send>(&self, work: impl FnOnce() -> R + Send) -> R {
        match self.count {
            None => work(),
            Some(count) => count.pool.install(work),
        }
    }
}

/// [`bench_points`] on the current thread pool, or with each finder at each of `pools`.
fn bench_on_this_pool(
    files: &PointsFiles,
    finders: Option<&[String]>,
    sampling: Sampling,
    pools: &[ThreadCount],
    mut progress: impl FnMut(&str),
) -> Result<BenchReport, Error> {
    let source = files.points.display().to_string();
    let search = LoadedSearch::load(files)?;
    let snapped = search.snapped(&source)?;
    let input = snapped.input();
    let explicit = finders.is_some();
    let Selection {
        runnable,
        skipped,
        gpu,
    } = runnable_finders(finders, search.points.len(), &input.extensions())?;
    crate::neighbours::refuse_too_many_pairs(&input, "--radius")?;
    let gpu_runs = runnable.iter().any(|c| c.entry.device == Device::Gpu);
    let adapter = gpu.as_ref().ok().filter(|_| gpu_runs).map(|c| &c.adapter);
    if let Some(adapter) = adapter {
        progress(&adapter.summary());
    }
    let machine = Machine::current(adapter);
    let mut report = BenchReport::new(
        files,
        &search,
        snapped.support_radius,
        machine,
        sampling.interleave,
    )?;
    report.skipped = skipped;
    let counts: Vec<Option<&ThreadCount>> = if pools.is_empty() {
        vec![None]
    } else {
        pools.iter().map(Some).collect()
    };
    let entries: Vec<Entry> = runnable
        .iter()
        .flat_map(|choice| counts.iter().map(move |&count| Entry { choice, count }))
        .collect();
    if sampling.interleave {
        return bench_interleaved(report, &entries, &input, sampling, explicit, progress);
    }
    let labels: Vec<String> = entries.iter().map(Entry::label).collect();
    for (index, entry) in entries.iter().enumerate() {
        let (name, choice) = (entry.label(), entry.choice);
        if let Some(signal) = crate::interrupt::requested() {
            report.interrupted = Some(interrupted_at(signal, None, &labels[index..]));
            break;
        }
        let mut finder = match choice.create() {
            Ok(finder) => finder,
            Err(reason) => {
                report.skipped.push(SkippedFinder {
                    name,
                    reason: solvers::select::skip_or_refuse(choice.entry, explicit, reason)?,
                });
                continue;
            }
        };
        progress(&format!("{name}: {}", sampling.describe()));
        let timed = entry.install(|| {
            let threads = entry.count.map(|_| rayon::current_num_threads());
            time_one(&name, finder.as_mut(), &input, sampling)
                .map(|timed| FinderTiming { threads, ..timed })
        });
        match timed {
            Ok(timed) => report.finders.push(timed),
            // A finder that fails loses nothing of the others.
            Err(error) if error.fails_one_finder() => {
                progress(&format!("{name}: failed: {error}"));
                report.failed.push(FailedFinder {
                    name,
                    reason: error.to_string(),
                });
            }
            Err(Error::Interrupted(signal)) => {
                report.interrupted =
                    Some(interrupted_at(signal, Some(&name), &labels[index + 1..]));
                break;
            }
            Err(other) => return Err(other),
        }
    }
    Ok(report)
}

/// The rest of [`bench_on_this_pool`] with `--interleave`: every finder made first (one that
/// cannot be is skipped, as without it), then timed in rounds ([`time_interleaved`]).
fn bench_interleaved(
    mut report: BenchReport,
    entries: &[Entry],
    input: &crate::neighbours::SearchInput,
    sampling: Sampling,
    explicit: bool,
    mut progress: impl FnMut(&str),
) -> Result<BenchReport, Error> {
    let mut finders = Vec::with_capacity(entries.len());
    for entry in entries {
        match entry.choice.create() {
            Ok(finder) => finders.push(Contestant {
                name: entry.label(),
                finder,
                pool: entry.count.map(|count| count.pool.clone()),
            }),
            Err(reason) => report.skipped.push(SkippedFinder {
                name: entry.label(),
                reason: solvers::select::skip_or_refuse(entry.choice.entry, explicit, reason)?,
            }),
        }
    }
    let names: Vec<&str> = finders.iter().map(|c| c.name.as_str()).collect();
    progress(&format!(
        "{}, interleaved: {}",
        names.join(", "),
        sampling.describe_interleaved()
    ));
    let joined = names.join(", ");
    let timed = match time_interleaved(finders, input, sampling, |line| {
        progress(&format!("{joined}: {line}"))
    }) {
        Ok(timed) => timed,
        Err(Error::Interrupted(signal)) => {
            report.interrupted = Some(format!(
                "{} during the untimed calls; nothing was timed",
                crate::interrupt::signal_name(signal)
            ));
            return Ok(report);
        }
        Err(other) => return Err(other),
    };
    let mut untimed = Vec::new();
    for (name, result) in timed.finders {
        match result {
            Ok(timing) => report.finders.push(timing),
            Err(Error::Interrupted(_)) => untimed.push(name),
            Err(error) => {
                progress(&format!("{name}: failed: {error}"));
                report.failed.push(FailedFinder {
                    name,
                    reason: error.to_string(),
                });
            }
        }
    }
    if let Some(signal) = timed.interrupted {
        let mut text = format!(
            "{} in round {} of the interleaved calls (each finder keeps its calls so far)",
            crate::interrupt::signal_name(signal),
            timed.rounds
        );
        if !untimed.is_empty() {
            text.push_str(&format!("; not timed: {}", untimed.join(", ")));
        }
        report.interrupted = Some(text);
    }
    Ok(report)
}

/// The finders `specs` name (or the default list) split into those that can run on
/// `particles` points here and those skipped, with the GPU they would use: every finder that
/// cannot run is found before any is timed, and is an error when it was named.
fn runnable_finders(
    specs: Option<&[String]>,
    particles: usize,
    extensions: &[&str],
) -> Result<Selection, Error> {
    let explicit = specs.is_some();
    let entries = solvers::select::entries(specs, "--finders", "", particles)?;
    let gpu = solvers::select::open_gpu_for(entries.iter().map(|c| c.entry));
    let mut runnable = Vec::new();
    let mut skipped = Vec::new();
    for choice in entries {
        match solvers::select::unavailable(choice.entry, particles, extensions, &gpu) {
            None => runnable.push(choice),
            Some(reason) => skipped.push(SkippedFinder {
                name: choice.label(),
                reason: solvers::select::skip_or_refuse(choice.entry, explicit, reason)?,
            }),
        }
    }
    Ok(Selection {
        runnable,
        skipped,
        gpu,
    })
}

/// What [`runnable_finders`] found.
struct Selection {
    runnable: Vec<solvers::FinderChoice>,
    skipped: Vec<SkippedFinder>,
    gpu: Result<std::sync::Arc<crate::gpu::GpuContext>, String>,
}

/// What the report says of an interrupted bench: the signal, the finder it cut short and the
/// finders it left untimed.
fn interrupted_at(signal: i32, cut: Option<&str>, untimed: &[String]) -> String {
    let mut text = crate::interrupt::signal_name(signal);
    if let Some(cut) = cut {
        text.push_str(&format!(" while timing {cut} (its calls are dropped)"));
    }
    if !untimed.is_empty() {
        text.push_str(&format!("; not timed: {}", untimed.join(", ")));
    }
    text
}
