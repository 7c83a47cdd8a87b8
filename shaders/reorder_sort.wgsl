// gpu-quadtree-sort: the particle image re-ordered by one radix sort along a space-filling
// curve (src/gpu/reorder/sort.rs). `bounds` finds the box of the particles' lattice
// coordinates (each workgroup's first, in workgroup memory); `morton_keys` gives each particle the 3D Morton code of its coordinates
// relative to the box, every axis shifted alike so that the longest axis is split first;
// after the radix sort, `gather` moves positions, velocities and ids into curve order, so
// that every node's consecutive slots hold a compact run of the curve.

struct SortKeyParameters {
    particle_count: u32,
    _padding0: u32,
    _padding1: u32,
    inverse_lattice_spacing: f32,
}

@group(0) @binding(0) var<uniform> parameters: SortKeyParameters;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> ids: array<u32>;
// Low corner (x, y, z) then high corner, in lattice steps.
@group(0) @binding(4) var<storage, read_write> box: array<atomic<u32>, 6>;
@group(0) @binding(5) var<storage, read_write> keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> values: array<u32>;
@group(0) @binding(7) var<storage, read> sorted_slots: array<u32>;
@group(0) @binding(8) var<storage, read_write> new_positions: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> new_velocities: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> new_ids: array<u32>;

// Bits of each axis in the key.
const AXIS_BITS: u32 = 10u;

fn lattice_of(slot: u32) -> vec3<u32> {
    return vec3<u32>(positions[slot].xyz * parameters.inverse_lattice_spacing);
}

// Each workgroup's box, joined in workgroup memory, so that the global box takes six atomics
// per workgroup rather than per particle (same-address global atomics serialise).
var<workgroup> group_box: array<atomic<u32>, 6>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn bounds(
    @builtin(global_invocation_id) id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    if local == 0u {
        for (var axis = 0u; axis < 3u; axis++) {
            atomicStore(&group_box[axis], 0xffffffffu);
            atomicStore(&group_box[3u + axis], 0u);
        }
    }
    workgroupBarrier();
    // No early return: every invocation reaches the barriers.
    let i = invocation_index(id, groups);
    if i < parameters.particle_count {
        let c = lattice_of(i);
        for (var axis = 0u; axis < 3u; axis++) {
            atomicMin(&group_box[axis], c[axis]);
            atomicMax(&group_box[3u + axis], c[axis]);
        }
    }
    workgroupBarrier();
    // A workgroup past the particles joins the empty box: no change.
    if local == 0u {
        for (var axis = 0u; axis < 3u; axis++) {
            atomicMin(&box[axis], atomicLoad(&group_box[axis]));
            atomicMax(&box[3u + axis], atomicLoad(&group_box[3u + axis]));
        }
    }
}

// The bits of v (AXIS_BITS of them) spread to every third bit.
fn spread(v: u32) -> u32 {
    var x = v & 0x3ffu;
    x = (x | (x << 16u)) & 0x030000ffu;
    x = (x | (x << 8u)) & 0x0300f00fu;
    x = (x | (x << 4u)) & 0x030c30c3u;
    x = (x | (x << 2u)) & 0x09249249u;
    return x;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn morton_keys(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= parameters.particle_count {
        return;
    }
    let low = vec3<u32>(atomicLoad(&box[0]), atomicLoad(&box[1]), atomicLoad(&box[2]));
    let high = vec3<u32>(atomicLoad(&box[3]), atomicLoad(&box[4]), atomicLoad(&box[5]));
    let extent = max(max(high.x - low.x, high.y - low.y), high.z - low.z);
    let bits = 32u - countLeadingZeros(extent);
    let shift = max(bits, AXIS_BITS) - AXIS_BITS;
    let q = (lattice_of(i) - low) >> vec3<u32>(shift);
    keys[i] = spread(q.x) | (spread(q.y) << 1u) | (spread(q.z) << 2u);
    values[i] = i;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn gather(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = invocation_index(id, groups);
    if k >= parameters.particle_count {
        return;
    }
    let source = sorted_slots[k];
    new_positions[k] = positions[source];
    new_velocities[k] = velocities[source];
    new_ids[k] = ids[source];
}
