//! `neighbench bench`: times finders on one's own points. Each finder makes one untimed call,
//! then `repeat` timed calls, each producing the full CSR lists by id; the table gives the
//! pairs, the median, min and max milliseconds and the nanoseconds per pair found, and for a
//! GPU finder its device time beside them (the GPU's timestamps of its own passes), and for a
//! finder that times its phases (`cpu-grid`, `cpu-octree` by the wall clock, the GPU finders
//! by the same timestamps as their device time) each phase's median. Every
//! finder must find the same number of pairs (a cheap agreement check; `check` is the exact
//! one). Wall time on this machine, as any benchmark: compare within one run, quote medians.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use crate::analysis::median;
use crate::check::{LoadedSearch, PointsFiles, SearchExtensions};
use crate::error::{Error, InputError};
use crate::neighbours::SearchInput;
use crate::results::{Machine, Provenance};
use crate::solvers::{self, Device};

/// Version of the report layout below.
pub const BENCH_SCHEMA_VERSION: u32 = 1;

/// One finder's timings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FinderTiming {
    /// Registry name.
    pub name: String,
    /// Ordered pairs found.
    pub pairs: u64,
    /// Median milliseconds per call.
    pub median_ms: f64,
    /// Fastest call.
    pub min_ms: f64,
    /// Slowest call.
    pub max_ms: f64,
    /// The first quartile of the calls (ms).
    pub q1_ms: f64,
    /// The third quartile of the calls (ms).
    pub q3_ms: f64,
    /// Timed calls.
    pub repeats: usize,
    /// Ordered pairs found per second of the median call.
    pub pairs_per_second: f64,
    /// Every timed call, in order (ms).
    pub samples_ms: Vec<f64>,
    /// The device time of the median timed call (ms): a GPU finder's passes from the first
    /// to the end of the last fill, by the GPU's timestamps, with the lists left on the GPU
    /// (the host's uploads, waits, read-backs and list conversion are in `median_ms`, the
    /// export time). Absent for CPU finders and adapters without timestamp queries.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device_median_ms: Option<f64>,
    /// The fastest call's device time (ms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device_min_ms: Option<f64>,
    /// The slowest call's device time (ms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device_max_ms: Option<f64>,
    /// Every timed call's device time, in order (ms).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub device_samples_ms: Vec<f64>,
    /// Counts the finder kept over every call, the untimed one included (`cpu-verlet`:
    /// `rebuilds`, `calls`); absent for finders that keep none.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub counters: BTreeMap<String, u64>,
    /// Where the calls' time went, phase by phase in the order they ran, for a finder that
    /// times its phases (`cpu-grid`, `cpu-octree`; a GPU finder with device times, on the
    /// device's timestamps); absent for the others.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<PhaseTiming>,
    /// The clock of `phases`: `wall` (a CPU finder's, from the host's clock) or `device` (a
    /// GPU finder's timestamps, which add up to each call's device time); absent without
    /// phases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phases_clock: Option<String>,
}

/// One phase of a finder's calls (`sort`, `query`, `lists by id`): its time over the timed
/// calls, by the clock [`FinderTiming::phases_clock`] names. A phase's median is of that phase
/// alone, so the medians of a finder's phases need not add up to its `median_ms`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseTiming {
    /// The phase, as the finder names it.
    pub name: String,
    /// Its median milliseconds over the timed calls.
    pub median_ms: f64,
    /// Its fewest milliseconds.
    pub min_ms: f64,
}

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
    /// Where SIGINT or SIGTERM stopped the bench: the signal, the finder being timed (its
    /// calls so far are dropped) and those not timed; every finder timed before it is kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interrupted: Option<String>,
}

/// How `bench` times, as its reports' provenance says.
const TIMING_METHOD: &str = "wall time (std::time::Instant) of each whole find_into call, lists included, into the list storage of the call before (reused as run reuses it); GPU finders read their lists back to the host inside it (the export time); their device_* fields sum GPU timestamp spans from the first pass of each submission to its end, read after the call's clock stopped";

impl BenchReport {
    /// An empty report of a bench of `search` (from `files`) at radius `radius` on `machine`.
    fn new(
        files: &PointsFiles,
        search: &LoadedSearch,
        radius: f32,
        machine: Machine,
    ) -> Result<Self, Error> {
        Ok(BenchReport {
            schema_version: BENCH_SCHEMA_VERSION,
            source: files.points.display().to_string(),
            particles: search.searching,
            radius,
            search: search.extensions(),
            machine,
            provenance: Some(Provenance::current(&files.inputs(), TIMING_METHOD)?),
            finders: Vec::new(),
            skipped: Vec::new(),
            failed: Vec::new(),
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
            "{}: {} points{}, radius {}, {} threads\n{:<width$} {:>12} {:>6} {:>11} {:>11} {:>11} {:>9} {:>9} {:>11} {:>11}\n",
            self.source,
            self.particles,
            SearchExtensions::describe(self.search.as_ref()),
            self.radius,
            self.machine.threads,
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
        if self.machine.software_adapter && self.finders.iter().any(|f| f.name.starts_with("gpu")) {
            out.push_str(
                "GPU times are from a software driver: correctness only, not a speed measure.\n",
            );
        }
        out
    }
}

/// How many timed calls each finder gets, as criterion's options have it: at least
/// `repeat`, and more until `min_time` seconds have gone by; none once `max_time` seconds have
/// gone by (one timed call always runs), whichever comes first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Timed calls at the least (`--repeat`).
    pub repeat: usize,
    /// Seconds of timed calls at the least (`--min-time`).
    pub min_time: f64,
    /// Seconds of timed calls at the most (`--max-time`), which wins over the other two.
    pub max_time: Option<f64>,
    /// Worker threads of the CPU finders (`--threads`); every core when `None`. The report's
    /// `machine.threads` records the number used.
    pub threads: Option<usize>,
}

/// The most worker threads `--threads` may ask for.
pub const MAX_THREADS: usize = 4096;

/// The most timed calls `--min-time` may ask of one finder.
pub const MAX_SAMPLES: usize = 100_000;

impl Sampling {
    /// Exactly `repeat` timed calls.
    pub fn calls(repeat: usize) -> Self {
        Self {
            repeat,
            min_time: 0.0,
            max_time: None,
            threads: None,
        }
    }

    fn validate(&self) -> Result<(), InputError> {
        if self.repeat == 0 {
            return Err(InputError::new("--repeat", "", "must be at least 1"));
        }
        if let Some(threads) = self.threads
            && !(1..=MAX_THREADS).contains(&threads)
        {
            return Err(InputError::new(
                "--threads",
                "",
                format!("must be between 1 and {MAX_THREADS}, got {threads}"),
            ));
        }
        let seconds = |flag: &str, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(InputError::new(
                    flag,
                    "",
                    format!("must be a number of seconds >= 0, got {value}"),
                ))
            }
        };
        seconds("--min-time", self.min_time)?;
        if let Some(max_time) = self.max_time {
            seconds("--max-time", max_time)?;
            if max_time < self.min_time {
                return Err(InputError::new(
                    "--max-time",
                    "",
                    format!("{max_time} s is less than --min-time ({} s)", self.min_time),
                ));
            }
        }
        Ok(())
    }

    /// What the progress line says of the calls: "1 untimed call, then 11 timed".
    fn describe(&self) -> String {
        let limits = if self.min_time > 0.0 || self.max_time.is_some() {
            " (or as the time limits say)"
        } else {
            ""
        };
        format!("1 untimed call, then {} timed{limits}", self.repeat)
    }

    /// True when `done` calls taking `elapsed` seconds in all are enough.
    fn enough(&self, done: usize, elapsed: f64) -> bool {
        let over_time = self.max_time.is_some_and(|max_time| elapsed >= max_time);
        done >= MAX_SAMPLES
            || (done >= 1 && over_time)
            || (done >= self.repeat && elapsed >= self.min_time)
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
        None => bench_on_this_pool(files, finders, sampling, progress),
        Some(threads) => rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Unavailable(format!("{threads} worker threads: {e}")))?
            .install(|| bench_on_this_pool(files, finders, sampling, progress)),
    }
}

/// [`bench_points`] on the current thread pool.
fn bench_on_this_pool(
    files: &PointsFiles,
    finders: Option<&[String]>,
    sampling: Sampling,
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
    let mut report = BenchReport::new(files, &search, snapped.support_radius, machine)?;
    report.skipped = skipped;
    let labels: Vec<String> = runnable.iter().map(|choice| choice.label()).collect();
    for (index, choice) in runnable.into_iter().enumerate() {
        let name = choice.label();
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
        match time_finder(finder.as_mut(), &input, sampling) {
            Ok(calls) => {
                let mut timed = timing(&name, calls.pairs, calls.samples_ms);
                timed.with_device_samples(calls.device_ms);
                timed.phases = phase_timings(&calls.phases);
                if !timed.phases.is_empty() {
                    // A finder with a device clock times its phases on it.
                    let clock = if timed.device_median_ms.is_some() {
                        "device"
                    } else {
                        "wall"
                    };
                    timed.phases_clock = Some(clock.into());
                }
                timed.counters = counters_of(finder.as_ref());
                report.finders.push(timed);
            }
            // A finder that fails loses nothing of the others.
            Err(error @ (Error::Finder { .. } | Error::Unavailable(_) | Error::Simulation(_))) => {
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

/// The counts a finder kept, by name, for the report.
fn counters_of(finder: &dyn crate::neighbours::NeighbourFinder) -> BTreeMap<String, u64> {
    finder
        .counters()
        .into_iter()
        .map(|(counter, count)| (counter.to_string(), count))
        .collect()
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

/// What [`time_finder`] measured of one finder's timed calls.
struct TimedCalls {
    /// The pairs every call found.
    pairs: u64,
    /// Each call's milliseconds.
    samples_ms: Vec<f64>,
    /// Each call's device milliseconds where the finder measures them (read after the call's
    /// clock has stopped; empty unless every call had one).
    device_ms: Vec<f64>,
    /// Each call's phases, as the finder timed them (read after the call's clock stopped).
    phases: Vec<Vec<(&'static str, f64)>>,
}

/// One untimed call, then the timed ones `sampling` asks for.
fn time_finder(
    finder: &mut dyn crate::neighbours::NeighbourFinder,
    input: &SearchInput,
    sampling: Sampling,
) -> Result<TimedCalls, Error> {
    // One list storage for every call, as `run` keeps one: each call may reuse it.
    let mut lists = crate::neighbours::NeighbourLists::default();
    finder.find_into(input, &mut lists)?;
    let pairs = lists.pairs();
    let mut samples = Vec::with_capacity(sampling.repeat);
    let mut device = Vec::with_capacity(sampling.repeat);
    let mut phases = Vec::with_capacity(sampling.repeat);
    let started = Instant::now();
    while !sampling.enough(samples.len(), started.elapsed().as_secs_f64()) {
        if let Some(signal) = crate::interrupt::requested() {
            return Err(Error::Interrupted(signal));
        }
        let start = Instant::now();
        finder.find_into(input, &mut lists)?;
        samples.push(start.elapsed().as_secs_f64() * 1e3);
        device.extend(finder.device_ms()?);
        phases.push(finder.phases());
        if lists.pairs() != pairs {
            return Err(Error::Finder {
                finder: finder.name().to_string(),
                reason: format!(
                    "found {} pairs on a call after the first, which found {pairs}",
                    lists.pairs()
                ),
            });
        }
    }
    if device.len() != samples.len() {
        device.clear();
    }
    Ok(TimedCalls {
        pairs,
        samples_ms: samples,
        device_ms: device,
        phases,
    })
}

/// Each phase's median and fewest milliseconds over `calls`, the phases of each timed call;
/// none unless every call timed the same phases in the same order.
fn phase_timings(calls: &[Vec<(&'static str, f64)>]) -> Vec<PhaseTiming> {
    let Some(first) = calls.first() else {
        return Vec::new();
    };
    let names = |phases: &Vec<(&'static str, f64)>| {
        phases.iter().map(|(name, _)| *name).collect::<Vec<_>>()
    };
    if calls.iter().any(|phases| names(phases) != names(first)) {
        return Vec::new();
    }
    (0..first.len())
        .map(|k| {
            let times: Vec<f64> = calls.iter().map(|phases| phases[k].1).collect();
            PhaseTiming {
                name: first[k].0.to_string(),
                median_ms: median(times.clone()).unwrap_or(0.0),
                min_ms: times.iter().copied().fold(f64::INFINITY, f64::min),
            }
        })
        .collect()
}

/// The summary of one finder's samples: median, extremes and quartiles (by linear
/// interpolation between order statistics).
fn timing(name: &str, pairs: u64, samples_ms: Vec<f64>) -> FinderTiming {
    let mut sorted = samples_ms.clone();
    sorted.sort_by(f64::total_cmp);
    let quantile = |q: f64| crate::analysis::quantile(&sorted, q).unwrap_or(0.0);
    FinderTiming {
        name: name.into(),
        pairs,
        median_ms: median(samples_ms.clone()).unwrap_or(0.0),
        min_ms: sorted.first().copied().unwrap_or(0.0),
        max_ms: sorted.last().copied().unwrap_or(0.0),
        q1_ms: quantile(0.25),
        q3_ms: quantile(0.75),
        repeats: samples_ms.len(),
        pairs_per_second: pairs as f64
            / (median(samples_ms.clone()).unwrap_or(0.0) / 1e3).max(1e-12),
        samples_ms,
        device_median_ms: None,
        device_min_ms: None,
        device_max_ms: None,
        device_samples_ms: Vec::new(),
        counters: BTreeMap::new(),
        phases: Vec::new(),
        phases_clock: None,
    }
}

impl FinderTiming {
    /// Records the device time of every timed call (none for a finder that measures none).
    fn with_device_samples(&mut self, device_ms: Vec<f64>) {
        if device_ms.is_empty() {
            return;
        }
        let mut sorted = device_ms.clone();
        sorted.sort_by(f64::total_cmp);
        self.device_median_ms = median(device_ms.clone());
        self.device_min_ms = sorted.first().copied();
        self.device_max_ms = sorted.last().copied();
        self.device_samples_ms = device_ms;
    }
}
