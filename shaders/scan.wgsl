// Work-efficient exclusive prefix sum of u32 values, in place (src/gpu/scan.rs drives it):
// reduce, then scan, then propagate. Each workgroup owns a block of BLOCK values.
// `reduce_blocks` writes each block's sum to the next level; levels are reduced until one
// block holds them all; `scan_blocks` then scans each level from the top down, every block
// adding its parent's scanned sum. No workgroup waits on another, so no forward-progress
// guarantee is needed. Sums saturate (workgroup_scan.wgsl).

const BLOCK: u32 = WORKGROUP_SIZE * SCAN_ELEMENTS_PER_THREAD;

struct ScanParameters {
    // Values at this level.
    count: u32,
    // 1 when `block_sums` holds the scanned sums of this level's blocks (scan_blocks).
    has_parent: u32,
    _padding0: u32,
    _padding1: u32,
}

@group(0) @binding(0) var<uniform> parameters: ScanParameters;
@group(0) @binding(1) var<storage, read_write> values: array<u32>;
@group(0) @binding(2) var<storage, read_write> block_sums: array<u32>;

fn block_index(group: vec3<u32>, groups: vec3<u32>) -> u32 {
    return group.x + group.y * groups.x;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce_blocks(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let block = block_index(group, groups);
    let first = block * BLOCK + local * SCAN_ELEMENTS_PER_THREAD;
    var sum = 0u;
    for (var k = 0u; k < SCAN_ELEMENTS_PER_THREAD; k++) {
        if first + k < parameters.count {
            sum = saturating_add(sum, values[first + k]);
        }
    }
    let total = scan_threads(local, sum).y;
    if local == 0u && block * BLOCK < parameters.count {
        block_sums[block] = total;
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scan_blocks(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let block = block_index(group, groups);
    let first = block * BLOCK + local * SCAN_ELEMENTS_PER_THREAD;
    var own: array<u32, SCAN_ELEMENTS_PER_THREAD>;
    var sum = 0u;
    for (var k = 0u; k < SCAN_ELEMENTS_PER_THREAD; k++) {
        own[k] = 0u;
        if first + k < parameters.count {
            own[k] = values[first + k];
        }
        sum = saturating_add(sum, own[k]);
    }
    let before = scan_threads(local, sum).x;
    if block * BLOCK >= parameters.count {
        return;
    }
    var running = before;
    if parameters.has_parent != 0u {
        running = saturating_add(block_sums[block], before);
    }
    for (var k = 0u; k < SCAN_ELEMENTS_PER_THREAD; k++) {
        if first + k < parameters.count {
            values[first + k] = running;
            running = saturating_add(running, own[k]);
        }
    }
}
