//! The timing of one finder's calls, which `neighbench bench` makes for each finder it times
//! and the Python module's `bench` for one: an untimed call, then timed calls into the same
//! list storage (as a run reuses it), each read by the wall clock, and after each call's clock
//! has stopped the device time and phases the finder keeps; then their summary (median,
//! extremes, quartiles, pairs per second, and each phase's median and lowest); or, for
//! `bench --interleave`, the calls of several finders in rounds, one call of each a round. It
//! sits between the finders of `neighbours` and the reports that print and write it, and needs
//! none of the GPU, the runs or the command line, so the checker-only build has it too.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use crate::error::{Error, InputError};
use crate::neighbours::{NeighbourFinder, NeighbourLists, SearchInput};

/// The median of `values`, `None` for none.
pub fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let middle = values.len() / 2;
    Some(if values.len() % 2 == 1 {
        values[middle]
    } else {
        (values[middle - 1] + values[middle]) / 2.0
    })
}

/// The `q`-quantile (0 to 1) of ascending `sorted` values, interpolated linearly between
/// order statistics; `None` when there are none.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let at = q.clamp(0.0, 1.0) * last as f64;
    let (low, high) = (at.floor() as usize, at.ceil() as usize);
    Some(sorted[low] + (sorted[high] - sorted[low]) * (at - low as f64))
}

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
    /// The worker threads of its calls, where a bench timed its finders at several counts
    /// (`--threads 1,2`; the name says it too); absent otherwise (`machine.threads`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Ordered pairs found per second of the median call.
    pub pairs_per_second: f64,
    /// Every timed call, in order (ms).
    pub samples_ms: Vec<f64>,
    /// The device time of the median timed call (ms): a GPU finder's passes (a quadtree
    /// finder's re-ordering first, where it has one) through the lists by id, by the GPU's
    /// timestamps, with the lists left on the GPU (the host's uploads, waits, read-backs and
    /// list conversion are in `median_ms`, the export time). Absent for CPU finders and adapters without timestamp queries.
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
    /// Times the finders call by call in rounds, one call of each a round
    /// ([`time_interleaved`], `--interleave`), rather than each finder's calls one after
    /// another: a machine whose speed drifts then slows every finder alike.
    pub interleave: bool,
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
            interleave: false,
        }
    }

    /// Refuses what no bench can run: no timed call, a thread count out of range, negative
    /// or non-finite seconds, or a `max_time` below `min_time` (each named by its flag).
    pub fn validate(&self) -> Result<(), InputError> {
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
    pub fn describe(&self) -> String {
        let limits = if self.min_time > 0.0 || self.max_time.is_some() {
            " (or as the time limits say)"
        } else {
            ""
        };
        format!("1 untimed call, then {} timed{limits}", self.repeat)
    }

    /// What the progress line of an interleaved bench says of the calls: "1 untimed call of
    /// each, then 11 rounds of one timed call of each".
    pub fn describe_interleaved(&self) -> String {
        let limits = if self.min_time > 0.0 || self.max_time.is_some() {
            " (or as the time limits say)"
        } else {
            ""
        };
        let rounds = if self.repeat == 1 { "round" } else { "rounds" };
        format!(
            "1 untimed call of each, then {} {rounds} of one timed call of each{limits}",
            self.repeat
        )
    }

    /// True when `done` calls taking `elapsed` seconds in all are enough.
    fn enough(&self, done: usize, elapsed: f64) -> bool {
        self.capped(done, elapsed) || (done >= self.repeat && elapsed >= self.min_time)
    }

    /// True when `done` calls taking `elapsed` seconds in all may have no more: the most
    /// samples, or past `max_time` with one call at the least.
    fn capped(&self, done: usize, elapsed: f64) -> bool {
        let over_time = self.max_time.is_some_and(|max_time| elapsed >= max_time);
        done >= MAX_SAMPLES || (done >= 1 && over_time)
    }
}

/// Times `finder`, called `name` in the report, on `input` as `bench` times each of its
/// finders: one untimed call, then the timed calls `sampling` asks for (its `threads` are the
/// caller's to set), each filling the same lists; the summary of the calls, with the device
/// times, phases and counters the finder keeps.
pub fn time_one(
    name: &str,
    finder: &mut dyn NeighbourFinder,
    input: &SearchInput,
    sampling: Sampling,
) -> Result<FinderTiming, Error> {
    let calls = time_finder(finder, input, sampling)?;
    Ok(summary(name, finder, calls))
}

/// A finder taking part in [`time_interleaved`]: its name in the report, and the pool its
/// calls run on (`None`: the caller's).
pub struct Contestant {
    /// Its name in the report.
    pub name: String,
    /// The finder.
    pub finder: Box<dyn NeighbourFinder>,
    /// The worker threads its calls run on, where not the caller's.
    pub pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

/// Runs `work` on `pool`, or on the caller's pool for `None`.
fn install<R: Send>(
    pool: &Option<std::sync::Arc<rayon::ThreadPool>>,
    work: impl FnOnce() -> R + Send,
) -> R {
    match pool {
        None => work(),
        Some(pool) => pool.install(work),
    }
}

/// What [`time_interleaved`] measured.
#[derive(Debug)]
pub struct Interleaved {
    /// Each finder's name and timing, in the order given; an error for a finder that failed,
    /// which left the rounds then, or [`Error::Interrupted`] for one stopped before any timed
    /// call.
    pub finders: Vec<(String, Result<FinderTiming, Error>)>,
    /// Rounds begun.
    pub rounds: usize,
    /// The signal that stopped the rounds, where one did: each finder keeps its calls so far.
    pub interrupted: Option<i32>,
}

/// Times several finders on `input` call by call: one untimed call of each, in order, then
/// rounds of one timed call of each, forward in even rounds and backward in odd ones, so that
/// a drift of the machine's speed (or a finder that leaves the caches cold for the next) slows
/// each alike. Rounds go on until every finder has the calls `sampling` asks for, its time
/// being the sum of its own calls; a finder past `max_time` sits the rest out. Each finder
/// keeps its own list storage, and one with a pool of its own runs its calls there (its
/// summary's `threads` says how many it saw). A finder that fails (a finder, simulation or
/// unavailability error) leaves the rounds and the others go on; any other error ends them.
/// `progress` hears when the untimed calls are done.
pub fn time_interleaved(
    finders: Vec<Contestant>,
    input: &SearchInput,
    sampling: Sampling,
    mut progress: impl FnMut(&str),
) -> Result<Interleaved, Error> {
    struct Contender {
        name: String,
        finder: Box<dyn NeighbourFinder>,
        pool: Option<std::sync::Arc<rayon::ThreadPool>>,
        /// The worker threads its calls saw, where it has a pool of its own.
        threads: Option<usize>,
        lists: NeighbourLists,
        /// Its timed calls, and the pairs of its untimed one.
        calls: TimedCalls,
        /// Seconds of timed calls.
        elapsed: f64,
        failure: Option<Error>,
    }
    let mut contenders = Vec::with_capacity(finders.len());
    for Contestant {
        name,
        mut finder,
        pool,
    } in finders
    {
        let mut lists = NeighbourLists::default();
        let (failure, threads) = install(&pool, || {
            let threads = pool.as_ref().map(|_| rayon::current_num_threads());
            (finder.find_into(input, &mut lists).err(), threads)
        });
        if let Some(Error::Interrupted(signal)) = failure {
            return Err(Error::Interrupted(signal));
        }
        contenders.push(Contender {
            name,
            finder,
            pool,
            threads,
            calls: TimedCalls {
                pairs: lists.pairs(),
                ..TimedCalls::default()
            },
            lists,
            elapsed: 0.0,
            failure,
        });
    }
    if let Some(error) = contenders
        .iter_mut()
        .find(|c| c.failure.as_ref().is_some_and(|e| !e.fails_one_finder()))
        .and_then(|c| c.failure.take())
    {
        return Err(error);
    }
    progress("untimed calls done; timing in rounds");
    let mut rounds = 0;
    let mut interrupted = None;
    'rounds: loop {
        let wanting = |c: &Contender| {
            c.failure.is_none() && !sampling.enough(c.calls.samples_ms.len(), c.elapsed)
        };
        if !contenders.iter().any(wanting) {
            break;
        }
        let order: Vec<usize> = if rounds % 2 == 0 {
            (0..contenders.len()).collect()
        } else {
            (0..contenders.len()).rev().collect()
        };
        rounds += 1;
        for k in order {
            let c = &mut contenders[k];
            if c.failure.is_some() || sampling.capped(c.calls.samples_ms.len(), c.elapsed) {
                continue;
            }
            if let Some(signal) = crate::interrupt::requested() {
                interrupted = Some(signal);
                break 'rounds;
            }
            let (finder, lists, calls) = (c.finder.as_mut(), &mut c.lists, &mut c.calls);
            let pairs = calls.pairs;
            match install(&c.pool, || timed_call(finder, input, lists, pairs, calls)) {
                Ok(seconds) => c.elapsed += seconds,
                Err(Error::Interrupted(signal)) => {
                    interrupted = Some(signal);
                    break 'rounds;
                }
                Err(error) if error.fails_one_finder() => c.failure = Some(error),
                Err(error) => return Err(error),
            }
        }
    }
    let finders = contenders
        .into_iter()
        .map(|mut c| {
            let timed = match (c.failure, interrupted) {
                (Some(error), _) => Err(error),
                (None, Some(signal)) if c.calls.samples_ms.is_empty() => {
                    Err(Error::Interrupted(signal))
                }
                (None, _) => {
                    let timing = summary(&c.name, c.finder.as_mut(), c.calls);
                    Ok(FinderTiming {
                        threads: c.threads,
                        ..timing
                    })
                }
            };
            (c.name, timed)
        })
        .collect();
    Ok(Interleaved {
        finders,
        rounds,
        interrupted,
    })
}

/// The summary of `finder`'s timed `calls`, named `name`: the timing, device times, phases and
/// counters.
fn summary(name: &str, finder: &mut dyn NeighbourFinder, mut calls: TimedCalls) -> FinderTiming {
    if calls.device_ms.len() != calls.samples_ms.len() {
        calls.device_ms.clear();
    }
    let mut timed = timing(name, calls.pairs, calls.samples_ms);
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
    timed.counters = counters_of(finder);
    timed
}

/// The counts a finder kept, by name, for the report.
fn counters_of(finder: &dyn NeighbourFinder) -> BTreeMap<String, u64> {
    finder
        .counters()
        .into_iter()
        .map(|(counter, count)| (counter.to_string(), count))
        .collect()
}

/// What [`time_finder`] measured of one finder's timed calls.
#[derive(Default)]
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
    finder: &mut dyn NeighbourFinder,
    input: &SearchInput,
    sampling: Sampling,
) -> Result<TimedCalls, Error> {
    // One list storage for every call, as `run` keeps one: each call may reuse it.
    let mut lists = NeighbourLists::default();
    finder.find_into(input, &mut lists)?;
    let pairs = lists.pairs();
    let mut calls = TimedCalls {
        pairs,
        ..TimedCalls::default()
    };
    let started = Instant::now();
    while !sampling.enough(calls.samples_ms.len(), started.elapsed().as_secs_f64()) {
        if let Some(signal) = crate::interrupt::requested() {
            return Err(Error::Interrupted(signal));
        }
        timed_call(finder, input, &mut lists, pairs, &mut calls)?;
    }
    Ok(calls)
}

/// One timed call of `finder` into `lists`, noted in `calls` (its wall time, then its device
/// time and phases, read after its clock stopped); an error unless it found `pairs` pairs, as
/// the untimed call did. Returns its seconds.
fn timed_call(
    finder: &mut dyn NeighbourFinder,
    input: &SearchInput,
    lists: &mut NeighbourLists,
    pairs: u64,
    calls: &mut TimedCalls,
) -> Result<f64, Error> {
    let start = Instant::now();
    finder.find_into(input, lists)?;
    let seconds = start.elapsed().as_secs_f64();
    calls.samples_ms.push(seconds * 1e3);
    calls.device_ms.extend(finder.device_ms()?);
    calls.phases.push(finder.phases());
    if lists.pairs() != pairs {
        return Err(Error::Finder {
            finder: finder.name().to_string(),
            reason: format!(
                "found {} pairs on a call after the first, which found {pairs}",
                lists.pairs()
            ),
        });
    }
    Ok(seconds)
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
    let quantile = |q: f64| quantile(&sorted, q).unwrap_or(0.0);
    FinderTiming {
        name: name.into(),
        pairs,
        median_ms: median(samples_ms.clone()).unwrap_or(0.0),
        min_ms: sorted.first().copied().unwrap_or(0.0),
        max_ms: sorted.last().copied().unwrap_or(0.0),
        q1_ms: quantile(0.25),
        q3_ms: quantile(0.75),
        repeats: samples_ms.len(),
        threads: None,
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

#[cfg(test)]
mod tests {
    use std::sync::{Arc, Mutex};

    use super::*;
    use crate::lattice::Lattice;
    use crate::neighbours::BruteForce;

    /// A finder that notes each of its calls in a shared log, sleeps `sleep` a call, and fails
    /// on its call `fails_on` (counting from 0, the untimed call).
    struct Logged {
        name: &'static str,
        log: Arc<Mutex<Vec<&'static str>>>,
        calls: usize,
        sleep: std::time::Duration,
        fails_on: Option<usize>,
    }

    impl NeighbourFinder for Logged {
        fn name(&self) -> &'static str {
            self.name
        }
        fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
            self.log.lock().unwrap().push(self.name);
            self.calls += 1;
            std::thread::sleep(self.sleep);
            if self.fails_on == Some(self.calls - 1) {
                return Err(Error::Finder {
                    finder: self.name.into(),
                    reason: "planted".into(),
                });
            }
            BruteForce.find(input)
        }
    }

    fn logged(
        name: &'static str,
        log: &Arc<Mutex<Vec<&'static str>>>,
        sleep_ms: u64,
        fails_on: Option<usize>,
    ) -> Contestant {
        let finder = Logged {
            name,
            log: log.clone(),
            calls: 0,
            sleep: std::time::Duration::from_millis(sleep_ms),
            fails_on,
        };
        Contestant {
            name: name.to_string(),
            finder: Box::new(finder),
            pool: None,
        }
    }

    fn points() -> (Vec<[f32; 3]>, Lattice) {
        let lattice = Lattice::for_support_radius(1.0).unwrap();
        let positions = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [3.0, 0.0, 0.0]];
        (positions.map(|p| lattice.snap_point(p)).to_vec(), lattice)
    }

    /// One untimed call of each in order, then rounds of one call of each, backward every
    /// other round; each finder's summary holds its own calls and the pairs it found.
    #[test]
    fn interleaved_rounds_call_each_finder_once_a_round_alternating_the_order() {
        let (positions, lattice) = points();
        let input = SearchInput::new(&positions, lattice, 1.0);
        let log = Arc::new(Mutex::new(Vec::new()));
        let finders = vec![logged("a", &log, 0, None), logged("b", &log, 0, None)];
        let timed = time_interleaved(finders, &input, Sampling::calls(3), |_| {}).unwrap();
        assert_eq!(
            *log.lock().unwrap(),
            ["a", "b", "a", "b", "b", "a", "a", "b"]
        );
        assert_eq!(timed.rounds, 3);
        assert_eq!(timed.interrupted, None);
        for (name, result) in &timed.finders {
            let timing = result.as_ref().unwrap();
            assert_eq!(&timing.name, name);
            assert_eq!(timing.repeats, 3);
            assert_eq!(timing.samples_ms.len(), 3);
            assert_eq!(timing.pairs, 2);
        }
    }

    /// A finder past `max_time` sits the rounds out while the others go on to `repeat`; a
    /// finder that fails leaves the rounds with its error, and the others keep theirs.
    #[test]
    fn interleaved_finders_leave_the_rounds_at_their_time_limit_or_failure() {
        let (positions, lattice) = points();
        let input = SearchInput::new(&positions, lattice, 1.0);
        let log = Arc::new(Mutex::new(Vec::new()));
        let finders = vec![
            logged("slow", &log, 30, None),
            logged("fast", &log, 0, None),
            logged("failing", &log, 0, Some(2)),
        ];
        let sampling = Sampling {
            max_time: Some(0.05),
            ..Sampling::calls(5)
        };
        let timed = time_interleaved(finders, &input, sampling, |_| {}).unwrap();
        let calls = |name| log.lock().unwrap().iter().filter(|&&n| n == name).count();
        // The untimed call, then two of 30 ms pass the 50 ms limit.
        assert_eq!(calls("slow"), 3);
        assert_eq!(calls("fast"), 6);
        // Its untimed call and first timed one, then the failing call.
        assert_eq!(calls("failing"), 3);
        let result = |name: &str| &timed.finders.iter().find(|(n, _)| n == name).unwrap().1;
        assert_eq!(result("slow").as_ref().unwrap().repeats, 2);
        assert_eq!(result("fast").as_ref().unwrap().repeats, 5);
        assert!(matches!(result("failing"), Err(Error::Finder { .. })));
        assert_eq!(timed.rounds, 5);
    }
}
