//! The GPU key–value radix sort, the Rust side of `shaders/radix_sort.wgsl`: least significant
//! digit first, four bits a pass, each pass a digit count per tile, the GPU prefix sum of
//! [`super::scan`], and a stable scatter. Only as many passes run as the keys have bits. The
//! curve sort of `gpu-quadtree-sort` orders particles along a Morton curve with it (`gpu-grid`
//! sorts by cell with the one-pass [`super::counting_sort`]); [`sort_cpu`] is its CPU twin,
//! the reference of the tests.

use crate::gpu::context::{GpuContext, dispatch_groups, storage_entry, uniform_entry};
use crate::gpu::scan::PrefixSum;
use crate::gpu::shader::{Shader, WORKGROUP_SCAN, WORKGROUP_SIZE};

/// `shaders/radix_sort.wgsl`, after the workgroup scan it calls.
pub const SHADER: Shader = Shader {
    file: "radix_sort.wgsl",
    body: include_str!("../../shaders/radix_sort.wgsl"),
    libraries: &[WORKGROUP_SCAN],
};

/// Key bits sorted per pass.
pub const RADIX_BITS: u32 = 4;
/// Digits per pass.
const RADIX: u32 = 1 << RADIX_BITS;
/// Pairs one workgroup handles: four per thread.
pub const TILE: u32 = WORKGROUP_SIZE * 4;

/// Mirrors `SortParameters` in `shaders/radix_sort.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SortParameters {
    /// Pairs to sort.
    pub count: u32,
    /// The lowest key bit of the pass.
    pub shift: u32,
    /// Tiles of [`TILE`] pairs.
    pub tiles: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
}

/// The stable sort by key that the GPU computes, on the CPU.
pub fn sort_cpu(keys: &[u32], values: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut pairs: Vec<(u32, u32)> = keys.iter().copied().zip(values.iter().copied()).collect();
    pairs.sort_by_key(|&(key, _)| key);
    pairs.into_iter().unzip()
}

/// Passes needed for keys below `2^key_bits`.
pub fn passes_for(key_bits: u32) -> u32 {
    key_bits.min(32).div_ceil(RADIX_BITS)
}

/// A radix sort planned for `count` pairs with keys below `2^key_bits`: the two key and value
/// buffers it sorts between, the tile counts and their scan, and one bind group per pass.
pub struct RadixSort {
    count: u32,
    tiles: u32,
    count_digits: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    /// Keys: `[0]` is the input the caller fills; the sorted keys end in [`Self::sorted_keys`].
    pub keys: [wgpu::Buffer; 2],
    /// Values, moved with their keys.
    pub values: [wgpu::Buffer; 2],
    prefix_sum: PrefixSum,
    passes: Vec<wgpu::BindGroup>,
}

impl RadixSort {
    /// Plans the sort of `count` pairs whose keys are below `2^key_bits`.
    pub fn new(context: &GpuContext, count: u32, key_bits: u32) -> Self {
        let layout = context.bind_group_layout(
            "radix sort",
            &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, false),
                storage_entry(4, false),
                storage_entry(5, false),
            ],
        );
        let module = context.shader(&SHADER);
        let count_digits =
            context.compute_pipeline("radix count", &module, "count_digits", &layout, &[]);
        let scatter = context.compute_pipeline("radix scatter", &module, "scatter", &layout, &[]);
        let tiles = count.div_ceil(TILE).max(1);
        let keys = [0, 1].map(|_| context.zeroed_buffer::<u32>("sort keys", count as usize));
        let values = [0, 1].map(|_| context.zeroed_buffer::<u32>("sort values", count as usize));
        let tile_offsets =
            context.zeroed_buffer::<u32>("radix tile offsets", (RADIX * tiles) as usize);
        let prefix_sum = PrefixSum::new(context, &tile_offsets, RADIX * tiles);
        let passes = (0..passes_for(key_bits))
            .map(|pass| {
                let parameters = SortParameters {
                    count,
                    shift: pass * RADIX_BITS,
                    tiles,
                    _padding0: 0,
                };
                let uniform = context.uniform_buffer("sort parameters", &parameters);
                let (from, to) = ((pass % 2) as usize, (1 - pass % 2) as usize);
                context.bind_buffers(
                    "radix sort pass",
                    &layout,
                    &[
                        (0, &uniform),
                        (1, &keys[from]),
                        (2, &values[from]),
                        (3, &keys[to]),
                        (4, &values[to]),
                        (5, &tile_offsets),
                    ],
                )
            })
            .collect();
        Self {
            count,
            tiles,
            count_digits,
            scatter,
            keys,
            values,
            prefix_sum,
            passes,
        }
    }

    /// Where the sorted pairs end: the buffer pair after an even or odd number of passes.
    fn sorted(&self) -> usize {
        self.passes.len() % 2
    }

    /// The sorted keys, after [`Self::encode`] has run.
    pub fn sorted_keys(&self) -> &wgpu::Buffer {
        &self.keys[self.sorted()]
    }

    /// The values in sorted order, after [`Self::encode`] has run.
    pub fn sorted_values(&self) -> &wgpu::Buffer {
        &self.values[self.sorted()]
    }

    /// Records every pass: count the digits of each tile, scan, scatter.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        if self.count == 0 {
            return;
        }
        let (x, y) = dispatch_groups(self.tiles);
        for group in &self.passes {
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("radix count"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.count_digits);
                pass.set_bind_group(0, group, &[]);
                pass.dispatch_workgroups(x, y, 1);
            }
            self.prefix_sum.encode(encoder);
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("radix scatter"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.scatter);
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_sort_is_stable_and_passes_cover_the_key_bits() {
        let (keys, values) = sort_cpu(&[3, 1, 3, 0, 1], &[0, 1, 2, 3, 4]);
        assert_eq!(keys, vec![0, 1, 1, 3, 3]);
        assert_eq!(values, vec![3, 1, 4, 0, 2]);
        assert_eq!(passes_for(0), 0);
        assert_eq!(passes_for(1), 1);
        assert_eq!(passes_for(4), 1);
        assert_eq!(passes_for(5), 2);
        assert_eq!(passes_for(32), 8);
    }
}
