// GPU random swap (Section 3.3, Fig. 2 top): one pass of one bisection level. Every slot of
// a region's lower half is compared with its partner at a random offset (modular) in the upper
// half, along the level's axis (or, with AXIS_BY_EXTENT, the region's longest axis from
// reorder_extent.wgsl); the two swap when the lower one has the greater coordinate.
// The pairs form a perfect matching, so a pass has no conflicts. Inactive slots (past the
// particles, always at the tail) never move. Paired with src/gpu/reorder/random_swap.rs.

struct SwapParameters {
    particle_count: u32,
    half_size: u32,
    axis: u32,
    offset: u32,
}

@group(0) @binding(0) var<uniform> parameters: SwapParameters;
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> ids: array<u32>;
@group(0) @binding(4) var<storage, read> region_axes: array<u32>;

const AXIS_BY_EXTENT: u32 = 3u;

@compute @workgroup_size(WORKGROUP_SIZE)
fn random_swap(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let t = invocation_index(id, groups);
    let half = parameters.half_size;
    let region_start = (t / half) * 2u * half;
    let i = t % half;
    let lower = region_start + i;
    let upper = region_start + half + (i + parameters.offset) % half;
    if upper >= parameters.particle_count {
        return;
    }
    var axis = parameters.axis;
    if axis == AXIS_BY_EXTENT {
        axis = region_axes[t / half];
    }
    let a = positions[lower];
    let b = positions[upper];
    if a[axis] > b[axis] {
        positions[lower] = b;
        positions[upper] = a;
        let velocity = velocities[lower];
        velocities[lower] = velocities[upper];
        velocities[upper] = velocity;
        let moved = ids[lower];
        ids[lower] = ids[upper];
        ids[upper] = moved;
    }
}
