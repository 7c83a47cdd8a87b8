// The stable counting sort of slots by bucket (src/gpu/counting_sort.rs runs it): one pass
// per step, for keys below a bucket count the host can scan. `count_buckets` gives every slot
// a rank in its bucket by one atomic add, in whatever order the device runs; the prefix sum
// of scan.wgsl turns the bucket sizes into where each bucket's run begins (every bucket's,
// then the slot count); `scatter` writes each slot at its run start plus its rank; and
// `order_runs` makes the result stable and deterministic: each slot counts the slots of its
// run smaller than itself, so the run ends in ascending slot order whatever the atomics did.
// That count costs a run's length per slot, which a query of the same run pays anyway. No
// workgroup waits on another: no forward-progress guarantee is assumed.

struct CountingParameters {
    // Slots to sort.
    count: u32,
    // Buckets (keys are below it).
    bucket_count: u32,
    _padding0: u32,
    _padding1: u32,
}

@group(0) @binding(0) var<uniform> parameters: CountingParameters;
@group(0) @binding(1) var<storage, read> keys: array<u32>;
@group(0) @binding(2) var<storage, read_write> ranks: array<u32>;
// The bucket sizes while counting (zeroed before), scanned in place into run starts.
@group(0) @binding(3) var<storage, read_write> bucket_sizes: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read> bucket_start: array<u32>;
@group(0) @binding(5) var<storage, read_write> scattered: array<u32>;
@group(0) @binding(6) var<storage, read> scattered_in: array<u32>;
@group(0) @binding(7) var<storage, read_write> sorted: array<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn count_buckets(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= parameters.count {
        return;
    }
    ranks[i] = atomicAdd(&bucket_sizes[keys[i]], 1u);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= parameters.count {
        return;
    }
    scattered[bucket_start[keys[i]] + ranks[i]] = i;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn order_runs(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let t = invocation_index(id, groups);
    if t >= parameters.count {
        return;
    }
    let slot = scattered_in[t];
    let key = keys[slot];
    let first = bucket_start[key];
    let end = bucket_start[key + 1u];
    var before = 0u;
    for (var j = first; j < end; j++) {
        before += u32(scattered_in[j] < slot);
    }
    sorted[first + before] = slot;
}
