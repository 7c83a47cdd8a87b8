// The scan of one value per thread across a workgroup, shared by the prefix sum
// (scan.wgsl) and the radix sort (radix_sort.wgsl). Sums saturate at 0xffffffff, so an
// overflowing total reads as the largest u32 and the host can refuse it instead of using a
// wrapped offset. Every thread of the workgroup must call it (it holds barriers).

var<workgroup> thread_sums: array<u32, WORKGROUP_SIZE>;

fn saturating_add(a: u32, b: u32) -> u32 {
    let sum = a + b;
    return select(sum, 0xffffffffu, sum < a);
}

// (exclusive prefix of `value` over the threads before `local`, total of the workgroup).
// Hillis-Steele over the workgroup's threads: log2(WORKGROUP_SIZE) steps, each between
// barriers, in uniform control flow.
fn scan_threads(local: u32, value: u32) -> vec2<u32> {
    thread_sums[local] = value;
    workgroupBarrier();
    for (var offset = 1u; offset < WORKGROUP_SIZE; offset = offset * 2u) {
        var earlier = 0u;
        if local >= offset {
            earlier = thread_sums[local - offset];
        }
        workgroupBarrier();
        thread_sums[local] = saturating_add(thread_sums[local], earlier);
        workgroupBarrier();
    }
    var exclusive = 0u;
    if local > 0u {
        exclusive = thread_sums[local - 1u];
    }
    let total = thread_sums[WORKGROUP_SIZE - 1u];
    // Before the next call overwrites the sums.
    workgroupBarrier();
    return vec2<u32>(exclusive, total);
}
