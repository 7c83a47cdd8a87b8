//! The device clock of one GPU neighbour search, for `bench`'s `device` column and its device
//! phases: what the GPU spent on the search itself, from its first pass to the end of its lists
//! by id, with none of the host's uploads, waits, read-backs or list conversion, and where that
//! time went (a quadtree finder's re-ordering, in a span of its own, then the structure's sort
//! or build, the count pass, the offsets, the fill, the lists by id). A search submits its count pass and its fill together where an earlier search left
//! room for the lists, and otherwise each fill batch separately (the host reads the offsets in
//! between), so the clock keeps one span per submission. Spans are opened, divided into phases
//! and closed by empty compute passes that carry only a timestamp (written once every command
//! before them has finished), and each phase is the time between its stamp and the one before
//! it in its span. The device time is the sum of the spans, which the phases tile. The
//! timestamps stay in the query set until [`SearchClock::device_ms`] resolves and reads them,
//! after the caller has stopped its own clock, so reading them costs the timed call nothing.

use crate::error::Error;
use crate::gpu::context::{GpuContext, span_ms};

/// Timestamps one search may write: enough for the count submission's five and sixty-odd fill
/// batches of two. A search that needs more is not timed (its device time is `None`).
const STAMPS: u32 = 128;

/// What a timestamp marks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stamp {
    /// The start of a span (a submission).
    Open,
    /// The end of the phase named here, which began at the stamp before it in its span.
    End(&'static str),
    /// The end of the phase named here and of its span.
    Close(&'static str),
}

/// Timestamps of the last search, where the adapter has timestamp queries.
pub struct SearchClock {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    period_ns: f64,
    /// What each timestamp written by the current search marks, in order.
    stamps: Vec<Stamp>,
    /// True while a span is open and timed (a span the full clock could not open is not).
    in_span: bool,
    /// True when the search wanted more than [`STAMPS`] timestamps.
    overflowed: bool,
    /// The phases of the last search that [`Self::device_ms`] read, in the order they ran.
    phases: Vec<(&'static str, f64)>,
}

impl SearchClock {
    /// A clock on `context`, or `None` when the device has no timestamp queries.
    pub fn new(context: &GpuContext) -> Option<Self> {
        let features = context.device.features();
        if !features.contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let queries = context.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("search timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: STAMPS,
        });
        let resolve = context.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("search timestamps"),
            size: STAMPS as u64 * size_of::<u64>() as u64,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Some(Self {
            queries,
            resolve,
            period_ns: context.queue.get_timestamp_period() as f64,
            stamps: Vec::new(),
            in_span: false,
            overflowed: false,
            phases: Vec::new(),
        })
    }

    /// Forgets the last search's timestamps: the next [`Self::open`] is the new search's first.
    pub fn restart(&mut self) {
        self.stamps.clear();
        self.in_span = false;
        self.overflowed = false;
        self.phases.clear();
    }

    /// Records an empty pass that stamps the start of a new span in `encoder`.
    pub fn open(&mut self, encoder: &mut wgpu::CommandEncoder) {
        assert!(!self.in_span, "a span opened inside another");
        self.in_span = self.stamp(encoder, Stamp::Open);
    }

    /// Records an empty pass in `encoder` that ends `phase` of the open span after everything
    /// recorded before it: the next phase of the span begins there.
    pub fn mark(&mut self, encoder: &mut wgpu::CommandEncoder, phase: &'static str) {
        if self.in_span {
            self.in_span = self.stamp(encoder, Stamp::End(phase));
        }
    }

    /// Records an empty pass in `encoder` that ends `phase` and with it the open span.
    pub fn close(&mut self, encoder: &mut wgpu::CommandEncoder, phase: &'static str) {
        if self.in_span {
            self.stamp(encoder, Stamp::Close(phase));
        }
        self.in_span = false;
    }

    /// Writes the next timestamp, marking `stamp`; false (and the search untimed) when the
    /// clock is full.
    fn stamp(&mut self, encoder: &mut wgpu::CommandEncoder, stamp: Stamp) -> bool {
        if self.overflowed || self.stamps.len() == STAMPS as usize {
            self.overflowed = true;
            return false;
        }
        let index = self.stamps.len() as u32;
        self.stamps.push(stamp);
        let _ = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("search timestamp"),
            timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                query_set: &self.queries,
                beginning_of_pass_write_index: Some(index),
                end_of_pass_write_index: None,
            }),
        });
        true
    }

    /// The device milliseconds of the last search: the sum of its spans, from each open to
    /// its close. Keeps the search's phases for [`Self::phases`] (resolves and reads the
    /// timestamps, waiting for the GPU). `None` when it closed no span or wanted more
    /// timestamps than the clock holds.
    pub fn device_ms(&mut self, context: &GpuContext, finder: &str) -> Result<Option<f64>, Error> {
        self.phases.clear();
        if self.overflowed || !self.stamps.iter().any(|s| matches!(s, Stamp::Close(_))) {
            return Ok(None);
        }
        let stamps = self.stamps.len() as u32;
        let mut encoder = context.device.create_command_encoder(&Default::default());
        encoder.resolve_query_set(&self.queries, 0..stamps, &self.resolve, 0);
        context.submit_and_wait(finder, encoder)?;
        let ticks: Vec<u64> = context.read_buffer(finder, &self.resolve, stamps as usize)?;
        self.phases = phases_ms(&self.stamps, &ticks, self.period_ns);
        Ok(Some(spans_ms(&self.stamps, &ticks, self.period_ns)))
    }

    /// The phases of the search [`Self::device_ms`] last read, in device milliseconds, in the
    /// order they first ran; a phase that ran in several spans (the fill of each batch) is
    /// their sum. Empty before that read, or where it found no device time.
    pub fn phases(&self) -> Vec<(&'static str, f64)> {
        self.phases.clone()
    }
}

/// The milliseconds of the spans in `stamps`, each from its [`Stamp::Open`] to its
/// [`Stamp::Close`], at `ticks` of `period_ns` nanoseconds ([`span_ms`]), summed.
pub fn spans_ms(stamps: &[Stamp], ticks: &[u64], period_ns: f64) -> f64 {
    assert_eq!(stamps.len(), ticks.len(), "a tick for every stamp");
    let mut opened = None;
    let mut total = 0.0;
    for (stamp, &tick) in stamps.iter().zip(ticks) {
        match stamp {
            Stamp::Open => opened = Some(tick),
            Stamp::Close(_) => {
                if let Some(begin) = opened.take() {
                    total += span_ms(begin, tick, period_ns);
                }
            }
            Stamp::End(_) => {}
        }
    }
    total
}

/// Each phase's milliseconds from `stamps` and their `ticks` at `period_ns` nanoseconds a
/// tick: an [`Stamp::End`] or [`Stamp::Close`] ends the phase that began at the stamp before
/// it ([`span_ms`]: a reversed clock counts nothing). Phases of one name are summed, in the
/// order of their first end.
pub fn phases_ms(stamps: &[Stamp], ticks: &[u64], period_ns: f64) -> Vec<(&'static str, f64)> {
    assert_eq!(stamps.len(), ticks.len(), "a tick for every stamp");
    let mut phases: Vec<(&'static str, f64)> = Vec::new();
    for k in 1..stamps.len() {
        let (Stamp::End(name) | Stamp::Close(name)) = stamps[k] else {
            continue;
        };
        let ms = span_ms(ticks[k - 1], ticks[k], period_ns);
        match phases.iter_mut().find(|(phase, _)| *phase == name) {
            Some((_, total)) => *total += ms,
            None => phases.push((name, ms)),
        }
    }
    phases
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_run_from_the_stamp_before_them_and_add_up_by_name() {
        use Stamp::*;
        // One nanosecond a tick. The count submission: sort 1 ms, count 2, offsets 0.5; then
        // two fill batches of 3 and 4 ms, the second with lists by id after it (1 ms), and
        // the time between the spans counted nowhere.
        let stamps = [
            Open,
            End("sort"),
            End("count"),
            Close("offsets"),
            Open,
            Close("fill"),
            Open,
            End("fill"),
            Close("lists by id"),
        ];
        let ms = 1_000_000;
        let ticks = [
            0,
            ms,
            3 * ms,
            3 * ms + ms / 2,
            10 * ms,
            13 * ms,
            20 * ms,
            24 * ms,
            25 * ms,
        ];
        assert_eq!(
            phases_ms(&stamps, &ticks, 1.0),
            [
                ("sort", 1.0),
                ("count", 2.0),
                ("offsets", 0.5),
                ("fill", 7.0),
                ("lists by id", 1.0)
            ]
        );
        // The spans (3.5, 3 and 5 ms) hold the phases and add up to what they do.
        assert_eq!(spans_ms(&stamps, &ticks, 1.0), 11.5);
        // Two nanoseconds a tick doubles each; a clock that went back counts nothing.
        assert_eq!(phases_ms(&stamps[..2], &ticks[..2], 2.0), [("sort", 2.0)]);
        assert_eq!(
            phases_ms(&[Open, Close("sort")], &[9, 1], 1.0),
            [("sort", 0.0)]
        );
        assert_eq!(spans_ms(&[Open, Close("sort")], &[9, 1], 1.0), 0.0);
        assert!(phases_ms(&[], &[], 1.0).is_empty());
        assert!(phases_ms(&[Open], &[5], 1.0).is_empty());
        // A span never closed is no device time.
        assert_eq!(spans_ms(&[Open, End("sort")], &[0, 5], 1.0), 0.0);
    }
}
