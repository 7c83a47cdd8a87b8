//! The GPU stable counting sort of slots by bucket, the Rust side of
//! `shaders/counting_sort.wgsl`: one atomic count per slot, the prefix sum of [`super::scan`]
//! over the buckets, a scatter, and a pass that orders each bucket's run by slot, so the
//! result is the stable sort whatever order the device's atomics ran in. It needs one scan over
//! the buckets where the radix sort needs a pass per four key bits, and its scan is the
//! buckets' run starts themselves. `gpu-grid` sorts its particles by cell with it (a
//! neighbour search, whose results do not depend on the order within a cell, without the last
//! pass: [`CountingSort::encode_unordered`]); [`counting_sort_cpu`] is its CPU twin, the
//! reference of the tests.

use crate::gpu::context::{GpuContext, dispatch_pass};
use crate::gpu::scan::PrefixSum;
use crate::gpu::shader::Shader;

/// `shaders/counting_sort.wgsl`.
pub const SHADER: Shader = Shader {
    file: "counting_sort.wgsl",
    body: include_str!("../../shaders/counting_sort.wgsl"),
    libraries: &[],
};

/// Mirrors `CountingParameters` in `shaders/counting_sort.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CountingParameters {
    /// Slots to sort.
    pub count: u32,
    /// Buckets: every key is below it.
    pub bucket_count: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
}

/// The stable sort of slots by bucket that the GPU computes, on the CPU: where each bucket's
/// run begins (every bucket's, then `keys.len()`), and the slots in bucket order, ascending
/// within a bucket.
pub fn counting_sort_cpu(keys: &[u32], bucket_count: u32) -> (Vec<u32>, Vec<u32>) {
    let mut bucket_start = vec![0u32; bucket_count as usize + 1];
    for &key in keys {
        bucket_start[key as usize + 1] += 1;
    }
    for b in 0..bucket_count as usize {
        bucket_start[b + 1] += bucket_start[b];
    }
    let mut next = bucket_start.clone();
    let mut sorted = vec![0u32; keys.len()];
    for (slot, &key) in keys.iter().enumerate() {
        sorted[next[key as usize] as usize] = slot as u32;
        next[key as usize] += 1;
    }
    (bucket_start, sorted)
}

/// Binding indices of `shaders/counting_sort.wgsl`.
mod binding {
    pub const PARAMETERS: u32 = 0;
    pub const KEYS: u32 = 1;
    pub const RANKS: u32 = 2;
    pub const BUCKET_SIZES: u32 = 3;
    pub const BUCKET_START: u32 = 4;
    pub const SCATTERED: u32 = 5;
    pub const SCATTERED_IN: u32 = 6;
    pub const SORTED: u32 = 7;
}

/// A counting sort planned for `count` slots over `bucket_count` buckets: the caller fills
/// [`Self::keys`]; [`Self::encode`] leaves the slots in bucket order in [`Self::sorted`] and
/// each bucket's run start in [`Self::bucket_start`].
pub struct CountingSort {
    count: u32,
    /// The bucket of each slot, below `bucket_count`: the input the caller fills.
    pub keys: wgpu::Buffer,
    /// Where each bucket's run begins in sorted order (an empty bucket's run begins where the
    /// next one's does), then the slot count: bucket `b`'s run is
    /// `bucket_start[b]..bucket_start[b + 1]`.
    pub bucket_start: wgpu::Buffer,
    /// The slots in bucket order, ascending within each bucket.
    pub sorted: wgpu::Buffer,
    prefix_sum: PrefixSum,
    passes: [(wgpu::ComputePipeline, wgpu::BindGroup); 3],
    /// The scatter straight into `sorted`, for [`Self::encode_unordered`].
    scatter_unordered: (wgpu::ComputePipeline, wgpu::BindGroup),
}

impl CountingSort {
    /// Plans the sort of `count` slots whose keys are below `bucket_count`.
    pub fn new(context: &GpuContext, count: u32, bucket_count: u32) -> Self {
        use binding::*;
        let n = count as usize;
        let keys = context.zeroed_buffer::<u32>("counting sort keys", n);
        let ranks = context.zeroed_buffer::<u32>("counting sort ranks", n);
        let scattered = context.zeroed_buffer::<u32>("counting sort scattered", n);
        let sorted = context.zeroed_buffer::<u32>("counting sort sorted", n);
        let bucket_start = context.zeroed_buffer::<u32>("bucket start", bucket_count as usize + 1);
        let prefix_sum = PrefixSum::new(context, &bucket_start, bucket_count + 1);
        let parameters = context.uniform_buffer(
            "counting sort parameters",
            &CountingParameters {
                count,
                bucket_count,
                _padding0: 0,
                _padding1: 0,
            },
        );
        let module = context.shader(&SHADER);
        let pass = |entry: &str, storage: &[(u32, &wgpu::Buffer, bool)]| {
            context.entry_pass(&module, entry, (PARAMETERS, &parameters), storage)
        };
        let passes = [
            pass(
                "count_buckets",
                &[
                    (KEYS, &keys, true),
                    (RANKS, &ranks, false),
                    (BUCKET_SIZES, &bucket_start, false),
                ],
            ),
            pass(
                "scatter",
                &[
                    (KEYS, &keys, true),
                    (RANKS, &ranks, false),
                    (BUCKET_START, &bucket_start, true),
                    (SCATTERED, &scattered, false),
                ],
            ),
            pass(
                "order_runs",
                &[
                    (KEYS, &keys, true),
                    (BUCKET_START, &bucket_start, true),
                    (SCATTERED_IN, &scattered, true),
                    (SORTED, &sorted, false),
                ],
            ),
        ];
        let scatter_unordered = pass(
            "scatter",
            &[
                (KEYS, &keys, true),
                (RANKS, &ranks, false),
                (BUCKET_START, &bucket_start, true),
                (SCATTERED, &sorted, false),
            ],
        );
        Self {
            count,
            keys,
            bucket_start,
            sorted,
            prefix_sum,
            passes,
            scatter_unordered,
        }
    }

    /// Records the sort: zero the bucket sizes, count, scan, scatter, order each run.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.bucket_start, 0, None);
        let [count, scatter, order] = &self.passes;
        dispatch_pass(encoder, "counting sort count", count, self.count);
        self.prefix_sum.encode(encoder);
        dispatch_pass(encoder, "counting sort scatter", scatter, self.count);
        dispatch_pass(encoder, "counting sort order", order, self.count);
    }

    /// Records the sort without its last pass: the slots in bucket order, each bucket's run in
    /// whatever order the device's atomics ran, so neither stable nor deterministic. For a
    /// caller whose results do not depend on the order within a bucket.
    pub fn encode_unordered(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.bucket_start, 0, None);
        let [count, _, _] = &self.passes;
        dispatch_pass(encoder, "counting sort count", count, self.count);
        self.prefix_sum.encode(encoder);
        let scatter = &self.scatter_unordered;
        dispatch_pass(encoder, "counting sort scatter", scatter, self.count);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_counting_sort_is_stable_and_marks_every_run() {
        let (bucket_start, sorted) = counting_sort_cpu(&[3, 1, 3, 0, 1], 5);
        assert_eq!(bucket_start, vec![0, 1, 3, 3, 5, 5]);
        assert_eq!(sorted, vec![3, 1, 4, 0, 2]);
        assert_eq!(counting_sort_cpu(&[], 1), (vec![0, 0], vec![]));
    }
}
