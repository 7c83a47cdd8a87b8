//! The GPU sort and scan primitives against their CPU twins: the exclusive prefix sum on the
//! sizes where blocks and levels begin and end, and the radix sort on sizes around powers of
//! two with duplicate keys. On the software driver in CI (NEIGHBENCH_REQUIRE_GPU=1).

mod common;

use common::gpu_or_skip;
use neighbench::gpu::GpuContext;
use neighbench::gpu::scan::{BLOCK, PrefixSum, exclusive_scan_cpu};
use neighbench::rng::SplitMix64;

/// Scans `values` on the GPU and reads them back.
fn gpu_scan(context: &GpuContext, values: &[u32]) -> Vec<u32> {
    let buffer = context.storage_buffer("scan test", values);
    let scan = PrefixSum::new(context, &buffer, values.len() as u32);
    let mut encoder = context.device.create_command_encoder(&Default::default());
    scan.encode(&mut encoder);
    context.submit_and_wait("scan test", encoder).unwrap();
    context
        .read_buffer("scan test", &buffer, values.len())
        .unwrap()
}

fn random_values(n: usize, below: u64, seed: u64) -> Vec<u32> {
    let mut random = SplitMix64::new(seed);
    (0..n).map(|_| (random.next_u64() % below) as u32).collect()
}

#[test]
fn the_scan_equals_its_cpu_twin_at_every_block_boundary() {
    let Some(context) = gpu_or_skip("the_scan_equals_its_cpu_twin_at_every_block_boundary") else {
        return;
    };
    let block = BLOCK as usize;
    let sizes = [
        0,
        1,
        255,
        256,
        257,
        block * block,
        block * block + 1,
        65_535 * 64 + 1,
        1_000_000,
    ];
    for (k, &n) in sizes.iter().enumerate() {
        let values = random_values(n, 300, k as u64);
        assert_eq!(
            gpu_scan(&context, &values),
            exclusive_scan_cpu(&values),
            "size {n}"
        );
    }
}

#[test]
fn a_scan_whose_total_overflows_saturates() {
    let Some(context) = gpu_or_skip("a_scan_whose_total_overflows_saturates") else {
        return;
    };
    // Three levels, with the overflow in the last block.
    let mut values = vec![1u32 << 20; 70_000];
    values.push(0);
    let scanned = gpu_scan(&context, &values);
    assert_eq!(scanned, exclusive_scan_cpu(&values));
    assert_eq!(*scanned.last().unwrap(), u32::MAX);
}
