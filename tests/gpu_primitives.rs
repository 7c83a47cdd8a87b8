//! The GPU sort and scan primitives against their CPU twins: the exclusive prefix sum on the
//! sizes where blocks and levels begin and end, and the radix and counting sorts on sizes
//! around powers of two with duplicate keys. On the software driver in CI (NEIGHBENCH_REQUIRE_GPU=1).

mod common;

use common::gpu_or_skip;
use neighbench::gpu::GpuContext;
use neighbench::gpu::counting_sort::{CountingSort, counting_sort_cpu};
use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use neighbench::gpu::radix_sort::{RadixSort, sort_cpu};
use neighbench::gpu::scan::{BLOCK, PrefixSum, exclusive_scan_cpu};
use neighbench::gpu::slot_texture::SlotTexture;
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
        block - 1,
        block,
        block + 1,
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

/// Sorts `(keys, values)` on the GPU with keys below `2^key_bits` and reads them back.
fn gpu_sort(
    context: &GpuContext,
    keys: &[u32],
    values: &[u32],
    key_bits: u32,
) -> (Vec<u32>, Vec<u32>) {
    let sort = RadixSort::new(context, keys.len() as u32, key_bits);
    context
        .queue
        .write_buffer(&sort.keys[0], 0, bytemuck::cast_slice(keys));
    context
        .queue
        .write_buffer(&sort.values[0], 0, bytemuck::cast_slice(values));
    let mut encoder = context.device.create_command_encoder(&Default::default());
    sort.encode(&mut encoder);
    context.submit_and_wait("sort test", encoder).unwrap();
    (
        context
            .read_buffer("sort test", sort.sorted_keys(), keys.len())
            .unwrap(),
        context
            .read_buffer("sort test", sort.sorted_values(), keys.len())
            .unwrap(),
    )
}

#[test]
fn the_radix_sort_is_stable_a_permutation_and_equal_to_the_cpu_sort() {
    let Some(context) = gpu_or_skip("the_radix_sort_is_stable") else {
        return;
    };
    let mut cases: Vec<(usize, u32)> = vec![(0, 32), (1, 32), (2, 32)];
    for k in [4u32, 8, 10, 16] {
        let n = 1usize << k;
        cases.extend([(n - 1, 32), (n + 1, 32)]);
    }
    // A million with many duplicates: keys of 13 bits (as grid cells), and of all 32 bits.
    cases.extend([(1_000_000, 13), (1_000_000, 32), (300_000, 7)]);
    for (k, &(n, key_bits)) in cases.iter().enumerate() {
        let below = if key_bits == 32 {
            1u64 << 32
        } else {
            1u64 << key_bits
        };
        // Fewer distinct keys than pairs, so equal keys are common.
        let distinct = below.min((n as u64 / 3).max(2));
        let mut random = SplitMix64::new(100 + k as u64);
        let keys: Vec<u32> = (0..n)
            .map(|_| ((random.next_u64() % distinct) * (below / distinct)) as u32)
            .collect();
        // Values are the input positions: stability is values ascending within a key.
        let values: Vec<u32> = (0..n as u32).collect();
        let (sorted_keys, sorted_values) = gpu_sort(&context, &keys, &values, key_bits);
        let (expected_keys, expected_values) = sort_cpu(&keys, &values);
        assert_eq!(
            sorted_keys, expected_keys,
            "keys, {n} pairs of {key_bits} bits"
        );
        assert_eq!(
            sorted_values, expected_values,
            "values (stability), {n} pairs of {key_bits} bits"
        );
        let mut seen = vec![false; n];
        for &v in &sorted_values {
            assert!(
                !std::mem::replace(&mut seen[v as usize], true),
                "a permutation"
            );
        }
    }
}

/// Sorts slots by `keys` (below `bucket_count`) on the GPU: the run starts and the order.
fn gpu_counting_sort(
    context: &GpuContext,
    keys: &[u32],
    bucket_count: u32,
    stable: bool,
) -> (Vec<u32>, Vec<u32>) {
    let sort = CountingSort::new(context, keys.len() as u32, bucket_count);
    context
        .queue
        .write_buffer(&sort.keys, 0, bytemuck::cast_slice(keys));
    let mut encoder = context.device.create_command_encoder(&Default::default());
    if stable {
        sort.encode(&mut encoder);
    } else {
        sort.encode_unordered(&mut encoder);
    }
    context
        .submit_and_wait("counting sort test", encoder)
        .unwrap();
    let read = |buffer, count| {
        context
            .read_buffer("counting sort test", buffer, count)
            .unwrap()
    };
    (
        read(&sort.bucket_start, bucket_count as usize + 1),
        read(&sort.sorted, keys.len()),
    )
}

#[test]
fn the_counting_sort_is_stable_and_equal_to_the_cpu_sort_with_hot_buckets_and_its_unordered_form_has_the_same_runs()
 {
    let Some(context) = gpu_or_skip("the_counting_sort_is_stable") else {
        return;
    };
    // (slots, buckets, slots in one hot bucket): empty and single inputs, block boundaries of
    // the bucket scan, a million over grid-sized buckets, and runs of thousands in one bucket.
    let cases = [
        (0usize, 1u32, 0usize),
        (1, 1, 0),
        (2, 7, 0),
        (255, 257, 0),
        (257, 255, 0),
        (4097, 1, 0),
        (100_000, 3 * 256 + 1, 5_000),
        (1_000_000, 230_000, 2_000),
    ];
    for (k, &(n, buckets, hot)) in cases.iter().enumerate() {
        let mut keys = random_values(n, buckets as u64, 200 + k as u64);
        // A hot bucket scattered over the input, so that its run is long and its slots apart.
        let mut random = SplitMix64::new(300 + k as u64);
        for _ in 0..hot {
            keys[(random.next_u64() % n as u64) as usize] = buckets / 2;
        }
        let (bucket_start, sorted) = gpu_counting_sort(&context, &keys, buckets, true);
        let (expected_start, expected_sorted) = counting_sort_cpu(&keys, buckets);
        assert_eq!(bucket_start, expected_start, "run starts, {n} slots");
        assert_eq!(sorted, expected_sorted, "order (stability), {n} slots");
        // The sort a neighbour search runs leaves out the order within a run: the same runs,
        // each holding the same slots.
        let (bucket_start, mut unordered) = gpu_counting_sort(&context, &keys, buckets, false);
        assert_eq!(
            bucket_start, expected_start,
            "unordered run starts, {n} slots"
        );
        for run in bucket_start.windows(2) {
            unordered[run[0] as usize..run[1] as usize].sort_unstable();
        }
        assert_eq!(
            unordered, expected_sorted,
            "each run's slots, unordered, {n} slots"
        );
        // The CPU twin itself: a permutation, in bucket order, ascending within a bucket.
        for pair in expected_sorted.windows(2) {
            let (a, b) = (pair[0] as usize, pair[1] as usize);
            assert!((keys[a], a) < (keys[b], b), "the CPU twin sorts stably");
        }
        assert_eq!(expected_sorted.len(), n);
    }
}

#[test]
fn reads_larger_than_the_staging_chunk_come_back_whole_in_rounds() {
    let Some(context) = gpu_or_skip("reads_larger_than_the_staging_chunk_come_back_whole") else {
        return;
    };
    let long = random_values(10_001, u64::from(u32::MAX), 5);
    let short = [7u32, 8, 9];
    let buffers = [
        context.storage_buffer("read test", &long),
        context.storage_buffer("read test", &short),
    ];
    let bytes = |n: usize| (n * 4) as u64;
    // Chunks far smaller than one request, of one word, and larger than both together.
    for chunk in [8u64, 1000, 64 << 10] {
        let read = context
            .read_buffers_in_chunks(
                "read test",
                &[
                    (&buffers[0], bytes(long.len())),
                    (&buffers[1], bytes(3)),
                    (&buffers[1], 0),
                ],
                chunk,
            )
            .unwrap();
        assert_eq!(read.len(), 3, "chunk {chunk}");
        assert_eq!(
            bytemuck::cast_slice::<u8, u32>(&read[0]),
            &long[..],
            "chunk {chunk}"
        );
        assert_eq!(
            bytemuck::cast_slice::<u8, u32>(&read[1]),
            &short[..],
            "chunk {chunk}"
        );
        assert!(read[2].is_empty());
    }
    // A part of a buffer is its first bytes only.
    let first: Vec<u32> = context.read_buffer("read test", &buffers[0], 5).unwrap();
    assert_eq!(first, &long[..5]);
}

/// A slot texture holds slot `s` at texel `(s mod 4096, s / 4096)`, copied in whole rows and
/// the last row's rest, and a device whose 2D textures have too few rows is refused by name.
#[test]
fn a_slot_texture_holds_every_slot_in_rows_and_refuses_too_many() {
    let Some(context) = gpu_or_skip("a_slot_texture_holds_every_slot_in_rows") else {
        return;
    };
    let row = SlotTexture::ROW as usize;
    let format = wgpu::TextureFormat::R32Uint;
    for slots in [1usize, row - 1, row, 2 * row + 7] {
        let values = random_values(slots, u64::from(u32::MAX), slots as u64);
        let buffer = context.storage_buffer("slot texture test", &values);
        let texture =
            SlotTexture::new(&context, "test", "slot texture", format, slots as u32).unwrap();
        let rows = slots.div_ceil(row);
        let read_back = context.zeroed_buffer::<u32>("slot texture read", rows * row);
        let mut encoder = context.device.create_command_encoder(&Default::default());
        texture.encode_copy(&mut encoder, &buffer);
        encoder.copy_texture_to_buffer(
            texture.texture().as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &read_back,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * row as u32),
                    rows_per_image: Some(rows as u32),
                },
            },
            wgpu::Extent3d {
                width: row as u32,
                height: rows as u32,
                depth_or_array_layers: 1,
            },
        );
        context.submit_and_wait("test", encoder).unwrap();
        let texels: Vec<u32> = context.read_buffer("test", &read_back, rows * row).unwrap();
        assert_eq!(&texels[..slots], &values[..], "{slots} slots");
    }
    let limit = context.limits.max_texture_dimension_2d;
    let too_many = (limit as u64 * row as u64 + 1).min(u64::from(u32::MAX)) as u32;
    let error = SlotTexture::new(&context, "gpu-grid", "slot texture", format, too_many)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        error.contains("gpu-grid") && error.contains("2D texture limit"),
        "{error}"
    );
}

/// A context compiles each kernel once: a grid rebuilt for another particle count and another
/// box of cells compiles nothing new, and still finds exactly the oracle's lists.
#[test]
fn a_structure_rebuilt_for_another_size_compiles_nothing_again() {
    use common::{Cloud, brute, random_points, side_for};
    use neighbench::gpu::grid::{CellBox, Grid};
    if gpu_or_skip("a_structure_rebuilt_for_another_size_compiles_nothing_again").is_none() {
        return;
    }
    // A context of its own, so that the other tests' compiling does not count.
    let context = std::sync::Arc::new(GpuContext::open_private().unwrap());
    assert_eq!(context.compiled(), (0, 0));
    let mut after_first = None;
    for (n, seed) in [(700usize, 5u64), (2500, 6), (90, 7)] {
        let radius = 0.05;
        let points = random_points(n, side_for(n, radius, 25.0), [0.3; 3], seed);
        let cloud = Cloud::new(radius as f32, &points);
        let cells = CellBox::around(&cloud.positions, cloud.radius, cloud.lattice.spacing, 1);
        let pass = NeighbourPassParameters::search(n as u32, cloud.radius);
        let mut grid = Grid::new(
            context.clone(),
            "gpu-grid",
            cells,
            cloud.lattice.spacing,
            pass,
        )
        .unwrap();
        grid.upload_positions(&cloud.positions, &(0..n as u32).collect::<Vec<u32>>());
        assert_eq!(grid.neighbour_lists().unwrap(), brute(&cloud), "n={n}");
        let compiled = context.compiled();
        assert!(compiled.0 > 0 && compiled.1 > 0, "{compiled:?}");
        match after_first {
            None => after_first = Some(compiled),
            Some(first) => assert_eq!(compiled, first, "n={n} compiled again"),
        }
    }
}
