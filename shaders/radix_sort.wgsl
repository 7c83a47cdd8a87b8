// One pass of a least-significant-digit radix sort of (key, value) pairs, RADIX_BITS bits of
// the key at a time (src/gpu/radix_sort.rs runs the passes). `count_digits` counts each
// tile's digits into `tile_offsets`, digit-major (all tiles of digit 0, then digit 1, ...);
// the prefix sum of scan.wgsl turns those counts into where each tile's run of each digit
// starts; `scatter` then writes every pair there, ranked within its tile in input order, so
// the sort is stable and every pass keeps the order of the passes before it. No workgroup
// waits on another: no forward-progress guarantee is assumed.

const RADIX_BITS: u32 = 4u;
const RADIX: u32 = 16u;
const ELEMENTS_PER_THREAD: u32 = 4u;
const TILE: u32 = WORKGROUP_SIZE * ELEMENTS_PER_THREAD;
// Marks an element past the end.
const NO_DIGIT: u32 = 0xffffffffu;

struct SortParameters {
    count: u32,
    // The pass's lowest key bit.
    shift: u32,
    tiles: u32,
    _padding0: u32,
}

@group(0) @binding(0) var<uniform> parameters: SortParameters;
@group(0) @binding(1) var<storage, read> keys_in: array<u32>;
@group(0) @binding(2) var<storage, read> values_in: array<u32>;
@group(0) @binding(3) var<storage, read_write> keys_out: array<u32>;
@group(0) @binding(4) var<storage, read_write> values_out: array<u32>;
@group(0) @binding(5) var<storage, read_write> tile_offsets: array<u32>;

var<workgroup> tile_histogram: array<atomic<u32>, RADIX>;
// Per digit and thread: how many of the tile's elements come before this thread's of that
// digit (after the scan), digit-major.
var<workgroup> digit_ranks: array<u32, RADIX * WORKGROUP_SIZE>;

fn digit_of(key: u32) -> u32 {
    return (key >> parameters.shift) & (RADIX - 1u);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn count_digits(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let tile = group.x + group.y * groups.x;
    if local < RADIX {
        atomicStore(&tile_histogram[local], 0u);
    }
    workgroupBarrier();
    let first = tile * TILE + local * ELEMENTS_PER_THREAD;
    for (var k = 0u; k < ELEMENTS_PER_THREAD; k++) {
        if first + k < parameters.count {
            atomicAdd(&tile_histogram[digit_of(keys_in[first + k])], 1u);
        }
    }
    workgroupBarrier();
    if local < RADIX && tile < parameters.tiles {
        tile_offsets[local * parameters.tiles + tile] = atomicLoad(&tile_histogram[local]);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let tile = group.x + group.y * groups.x;
    let first = tile * TILE + local * ELEMENTS_PER_THREAD;
    var keys: array<u32, ELEMENTS_PER_THREAD>;
    var values: array<u32, ELEMENTS_PER_THREAD>;
    var digits: array<u32, ELEMENTS_PER_THREAD>;
    var own: array<u32, RADIX>;
    for (var d = 0u; d < RADIX; d++) {
        own[d] = 0u;
    }
    for (var k = 0u; k < ELEMENTS_PER_THREAD; k++) {
        digits[k] = NO_DIGIT;
        if first + k < parameters.count {
            keys[k] = keys_in[first + k];
            values[k] = values_in[first + k];
            digits[k] = digit_of(keys[k]);
            own[digits[k]] += 1u;
        }
    }
    for (var d = 0u; d < RADIX; d++) {
        digit_ranks[d * WORKGROUP_SIZE + local] = own[d];
    }
    workgroupBarrier();
    // Exclusive scan of the RADIX × WORKGROUP_SIZE counts, RADIX consecutive ones a thread.
    let base = local * RADIX;
    var mine: array<u32, RADIX>;
    var sum = 0u;
    for (var e = 0u; e < RADIX; e++) {
        mine[e] = digit_ranks[base + e];
        sum += mine[e];
    }
    var running = scan_threads(local, sum).x;
    for (var e = 0u; e < RADIX; e++) {
        digit_ranks[base + e] = running;
        running += mine[e];
    }
    workgroupBarrier();
    var seen: array<u32, RADIX>;
    for (var d = 0u; d < RADIX; d++) {
        seen[d] = 0u;
    }
    for (var k = 0u; k < ELEMENTS_PER_THREAD; k++) {
        let d = digits[k];
        if d != NO_DIGIT {
            // Earlier elements of this digit in the tile: in earlier threads, then in this one.
            let rank = digit_ranks[d * WORKGROUP_SIZE + local] - digit_ranks[d * WORKGROUP_SIZE] + seen[d];
            seen[d] += 1u;
            let destination = tile_offsets[d * parameters.tiles + tile] + rank;
            keys_out[destination] = keys[k];
            values_out[destination] = values[k];
        }
    }
}
