//! The GPU exclusive prefix sum, the Rust side of `shaders/scan.wgsl`: work-efficient
//! reduce, then scan, then propagate, over levels of [`BLOCK`] values. It turns per-query
//! neighbour counts into CSR offsets (the quadtree's and the grid's lists) and per-block digit
//! histograms into scatter offsets (the radix sort). [`exclusive_scan_cpu`] is its CPU twin,
//! the reference the tests hold it to. Sums saturate at `u32::MAX`, so a total that does not
//! fit 32 bits reads as `u32::MAX` and is refused by the caller rather than wrapped.

use crate::gpu::context::{GpuContext, dispatch_groups, storage_entry, uniform_entry};
use crate::gpu::shader::{SCAN_ELEMENTS_PER_THREAD, Shader, WORKGROUP_SCAN, WORKGROUP_SIZE};

/// `shaders/scan.wgsl`, after the workgroup scan it calls.
pub const SHADER: Shader = Shader {
    file: "scan.wgsl",
    body: include_str!("../../shaders/scan.wgsl"),
    libraries: &[WORKGROUP_SCAN],
};

/// Values one workgroup scans.
pub const BLOCK: u32 = WORKGROUP_SIZE * SCAN_ELEMENTS_PER_THREAD;

/// Mirrors `ScanParameters` in `shaders/scan.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ScanParameters {
    /// Values at this level.
    pub count: u32,
    /// 1 when the level above holds the scanned sums of this level's blocks.
    pub has_parent: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding0: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
}

/// The exclusive prefix sum the GPU computes, on the CPU: `out[i] = values[..i].sum()`,
/// saturating at `u32::MAX`.
pub fn exclusive_scan_cpu(values: &[u32]) -> Vec<u32> {
    let mut running = 0u32;
    values
        .iter()
        .map(|&v| {
            let before = running;
            running = running.saturating_add(v);
            before
        })
        .collect()
}

/// One level of the scan: its size and the bind group over it and the level above.
struct Level {
    count: u32,
    group: wgpu::BindGroup,
}

/// A prefix sum planned for the first `count` values of one buffer: the block sums of every
/// level are allocated once, and [`PrefixSum::encode`] records the whole scan in place.
pub struct PrefixSum {
    reduce: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    /// From the caller's values (level 0) up to the level that fits one block.
    levels: Vec<Level>,
}

impl PrefixSum {
    /// Plans the exclusive scan of `values[..count]` in place.
    pub fn new(context: &GpuContext, values: &wgpu::Buffer, count: u32) -> Self {
        let layout = context.bind_group_layout(
            "prefix sum",
            &[
                uniform_entry(0),
                storage_entry(1, false),
                storage_entry(2, false),
            ],
        );
        let module = context.shader(&SHADER);
        let reduce =
            context.compute_pipeline("scan reduce", &module, "reduce_blocks", &layout, &[]);
        let scan = context.compute_pipeline("scan blocks", &module, "scan_blocks", &layout, &[]);
        let mut counts = vec![count];
        while *counts.last().unwrap() > BLOCK {
            counts.push(counts.last().unwrap().div_ceil(BLOCK));
        }
        // The buffer of each level above the caller's: its block sums.
        let sums: Vec<wgpu::Buffer> = counts[1..]
            .iter()
            .map(|&c| context.zeroed_buffer::<u32>("scan block sums", c as usize))
            .collect();
        let unused = context.zeroed_buffer::<u32>("scan top level", 1);
        let levels = counts
            .iter()
            .enumerate()
            .map(|(level, &count)| {
                let below = if level == 0 { values } else { &sums[level - 1] };
                let above = sums.get(level).unwrap_or(&unused);
                let parameters = ScanParameters {
                    count,
                    has_parent: (level + 1 < counts.len()) as u32,
                    _padding0: 0,
                    _padding1: 0,
                };
                let uniform = context.uniform_buffer("scan parameters", &parameters);
                let group = context.bind_buffers(
                    "prefix sum",
                    &layout,
                    &[(0, &uniform), (1, below), (2, above)],
                );
                Level { count, group }
            })
            .collect();
        Self {
            reduce,
            scan,
            levels,
        }
    }

    /// Records the scan: every level reduced bottom up, then scanned top down.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        if self.levels[0].count == 0 {
            return;
        }
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("prefix sum"),
            timestamp_writes: None,
        });
        let top = self.levels.len() - 1;
        let mut dispatch = |pipeline: &wgpu::ComputePipeline, level: &Level| {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &level.group, &[]);
            let (x, y) = dispatch_groups(level.count.div_ceil(BLOCK));
            pass.dispatch_workgroups(x, y, 1);
        };
        for level in &self.levels[..top] {
            dispatch(&self.reduce, level);
        }
        for level in self.levels.iter().rev() {
            dispatch(&self.scan, level);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_scan_is_exclusive_and_saturates() {
        assert_eq!(exclusive_scan_cpu(&[]), Vec::<u32>::new());
        assert_eq!(exclusive_scan_cpu(&[3, 1, 4]), vec![0, 3, 4]);
        assert_eq!(
            exclusive_scan_cpu(&[u32::MAX - 1, 1, 1, 5]),
            vec![0, u32::MAX - 1, u32::MAX, u32::MAX]
        );
    }
}
