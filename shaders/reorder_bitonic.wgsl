// GPU bitonic sort (Section 3.3, Fig. 2 bottom): one compare-exchange stage of a bitonic
// network sorting every region of one bisection level along the level's axis (or, with
// AXIS_BY_EXTENT, each region's longest axis from reorder_extent.wgsl), ascending.
// Inactive slots sort as +infinity and so end at the tail. Paired with
// src/gpu/reorder/bitonic.rs.

struct BitonicParameters {
    particle_count: u32,
    region_size: u32,
    block: u32,
    distance: u32,
    axis: u32,
    _padding0: u32,
    _padding1: u32,
    _padding2: u32,
}

@group(0) @binding(0) var<uniform> parameters: BitonicParameters;
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> ids: array<u32>;
@group(0) @binding(4) var<storage, read> region_axes: array<u32>;

const AXIS_BY_EXTENT: u32 = 3u;

// Inactive slots hold the id 0xffffffff; they move during the network, so the key follows
// the content, not the slot.
fn key(slot: u32, axis: u32) -> f32 {
    if ids[slot] == 0xffffffffu {
        return 3.0e38;
    }
    return positions[slot][axis];
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn bitonic_step(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let t = invocation_index(id, groups);
    let j = parameters.distance;
    let first = 2u * j * (t / j) + (t % j);
    let second = first + j;
    // The dispatch rounds up to whole workgroups: the last invocations have no pair.
    if second >= arrayLength(&ids) {
        return;
    }
    let local = first & (parameters.region_size - 1u);
    let ascending = (local & parameters.block) == 0u;
    var axis = parameters.axis;
    if axis == AXIS_BY_EXTENT {
        axis = region_axes[first / parameters.region_size];
    }
    let a = key(first, axis);
    let b = key(second, axis);
    if (ascending && a > b) || (!ascending && a < b) {
        let p = positions[first];
        positions[first] = positions[second];
        positions[second] = p;
        let velocity = velocities[first];
        velocities[first] = velocities[second];
        velocities[second] = velocity;
        let moved = ids[first];
        ids[first] = ids[second];
        ids[second] = moved;
    }
}
