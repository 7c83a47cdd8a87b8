//! The device clock of one GPU neighbour search, for `bench`'s `device` column: what the GPU
//! spent on the search itself, from its first pass to the end of its last fill, with none of
//! the host's uploads, waits, read-backs or list conversion. A search submits its count pass
//! and its fill together where an earlier search left room for the lists, and otherwise each
//! fill batch separately (the host reads the offsets in between), so the clock keeps one span
//! per submission, opened and closed by empty compute passes that carry only a
//! timestamp, and the device time is the sum of the spans. The timestamps stay in the query
//! set until [`SearchClock::device_ms`] resolves and reads them, after the caller has stopped
//! its own clock, so reading them costs the timed call nothing.

use crate::error::Error;
use crate::gpu::context::{GpuContext, span_ms};

/// Spans one search may open: the count submission and up to this many less one fill
/// batches. A search with more batches is not timed (its device time is `None`).
const SPANS: u32 = 64;

/// Timestamp spans of the last search, where the adapter has timestamp queries.
pub struct SearchClock {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    period_ns: f64,
    /// Spans opened by the current search.
    opened: u32,
    /// True when the search wanted more than [`SPANS`] spans.
    overflowed: bool,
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
            count: 2 * SPANS,
        });
        let resolve = context.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("search timestamps"),
            size: 2 * SPANS as u64 * size_of::<u64>() as u64,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Some(Self {
            queries,
            resolve,
            period_ns: context.queue.get_timestamp_period() as f64,
            opened: 0,
            overflowed: false,
        })
    }

    /// Forgets the last search's spans: the next [`Self::open`] is the new search's first.
    pub fn restart(&mut self) {
        self.opened = 0;
        self.overflowed = false;
    }

    /// Records an empty pass that stamps the start of a new span in `encoder`; the span's
    /// index, or `None` when the clock is full (the search then goes untimed).
    pub fn open(&mut self, encoder: &mut wgpu::CommandEncoder) -> Option<u32> {
        if self.opened == SPANS {
            self.overflowed = true;
            return None;
        }
        let span = self.opened;
        self.opened += 1;
        self.stamp(encoder, 2 * span);
        Some(span)
    }

    /// Records an empty pass that stamps the end of `span` in `encoder`, after everything
    /// recorded before it.
    pub fn close(&self, encoder: &mut wgpu::CommandEncoder, span: Option<u32>) {
        if let Some(span) = span {
            self.stamp(encoder, 2 * span + 1);
        }
    }

    fn stamp(&self, encoder: &mut wgpu::CommandEncoder, index: u32) {
        let _ = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("search timestamp"),
            timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                query_set: &self.queries,
                beginning_of_pass_write_index: Some(index),
                end_of_pass_write_index: None,
            }),
        });
    }

    /// The device milliseconds of the last search: the sum of its spans (resolves and reads
    /// them, waiting for the GPU). `None` when it opened no span or more than the clock holds.
    pub fn device_ms(&self, context: &GpuContext, finder: &str) -> Result<Option<f64>, Error> {
        if self.opened == 0 || self.overflowed {
            return Ok(None);
        }
        let stamps = 2 * self.opened;
        let mut encoder = context.device.create_command_encoder(&Default::default());
        encoder.resolve_query_set(&self.queries, 0..stamps, &self.resolve, 0);
        context.submit_and_wait(finder, encoder)?;
        let ticks: Vec<u64> = context.read_buffer(finder, &self.resolve, stamps as usize)?;
        Ok(Some(spans_ms(&ticks, self.period_ns)))
    }
}

/// The milliseconds of `(begin, end)` tick pairs at `period_ns` nanoseconds a tick, summed
/// ([`span_ms`] each).
pub fn spans_ms(ticks: &[u64], period_ns: f64) -> f64 {
    ticks
        .chunks_exact(2)
        .map(|pair| span_ms(pair[0], pair[1], period_ns))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_add_up_and_a_reversed_span_counts_nothing() {
        // 1 ms and 2.5 ms at one nanosecond a tick; then a span whose end went back.
        let ticks = [1_000_000, 2_000_000, 5_000_000, 7_500_000, 9_000, 1_000];
        assert_eq!(spans_ms(&ticks, 1.0), 3.5);
        assert_eq!(spans_ms(&ticks[..2], 2.0), 2.0);
        assert_eq!(spans_ms(&[], 1.0), 0.0);
    }
}
