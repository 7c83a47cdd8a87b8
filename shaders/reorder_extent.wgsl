// The split axis of every region of one bisection level, chosen by extent: the bounding box
// of each region's active particles gives the axis along which it is longest (the paper's
// suggested improvement over cycling x, y, z). Random swap and bitonic then compare along
// `region_axes[region]`. A region of at most CHUNK slots is one workgroup's
// (`region_axes_by_extent`); a larger one is reduced in two passes, so that the first levels
// do not run on one workgroup: `chunk_boxes` gives every chunk of CHUNK slots its box, one
// workgroup each over the whole image, and `region_axes_from_chunks` joins a region's chunk
// boxes. No workgroup waits on another. Paired with src/gpu/reorder/extent.rs.

struct ExtentParameters {
    // Slots per region at this level (per chunk, for `chunk_boxes`).
    region_size: u32,
    // Regions at this level (chunks of the image, for `chunk_boxes`).
    regions: u32,
    _padding0: u32,
    _padding1: u32,
}

// Slots per chunk of the two-pass reduction; src/gpu/reorder/extent.rs's EXTENT_CHUNK.
const CHUNK: u32 = 256u;

@group(0) @binding(0) var<uniform> parameters: ExtentParameters;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> ids: array<u32>;
@group(0) @binding(3) var<storage, read_write> region_axes: array<u32>;
// Each chunk's box: its low corner, then its high corner.
@group(0) @binding(4) var<storage, read_write> chunk_corners: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> chunk_corners_in: array<vec4<f32>>;

var<workgroup> low: array<vec3<f32>, WORKGROUP_SIZE>;
var<workgroup> high: array<vec3<f32>, WORKGROUP_SIZE>;

// Joins every invocation's box into `low[0]`, `high[0]`.
fn join_boxes(local: u32, box_low: vec3<f32>, box_high: vec3<f32>) {
    low[local] = box_low;
    high[local] = box_high;
    workgroupBarrier();
    for (var half = WORKGROUP_SIZE / 2u; half > 0u; half = half / 2u) {
        if local < half {
            low[local] = min(low[local], low[local + half]);
            high[local] = max(high[local], high[local + half]);
        }
        workgroupBarrier();
    }
}

// The longest axis of the joined box, the first of equals.
fn longest_axis() -> u32 {
    let extent = max(high[0] - low[0], vec3<f32>(0.0));
    var axis = 0u;
    if extent.y > extent[axis] {
        axis = 1u;
    }
    if extent.z > extent[axis] {
        axis = 2u;
    }
    return axis;
}

// This invocation's part of the box of slots `first .. first + size`.
fn slots_box(local: u32, first: u32, size: u32) -> array<vec3<f32>, 2> {
    var box_low = vec3<f32>(3.0e38);
    var box_high = vec3<f32>(-3.0e38);
    for (var slot = first + local; slot < first + size; slot += WORKGROUP_SIZE) {
        // Inactive slots hold the id 0xffffffff and have no position.
        if ids[slot] != 0xffffffffu {
            let p = positions[slot].xyz;
            box_low = min(box_low, p);
            box_high = max(box_high, p);
        }
    }
    return array<vec3<f32>, 2>(box_low, box_high);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn region_axes_by_extent(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let region = group.x + group.y * groups.x;
    var corners = array<vec3<f32>, 2>(vec3<f32>(3.0e38), vec3<f32>(-3.0e38));
    if region < parameters.regions {
        corners = slots_box(local, region * parameters.region_size, parameters.region_size);
    }
    join_boxes(local, corners[0], corners[1]);
    if local == 0u && region < parameters.regions {
        region_axes[region] = longest_axis();
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn chunk_boxes(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let chunk = group.x + group.y * groups.x;
    var corners = array<vec3<f32>, 2>(vec3<f32>(3.0e38), vec3<f32>(-3.0e38));
    if chunk < parameters.regions {
        corners = slots_box(local, chunk * CHUNK, CHUNK);
    }
    join_boxes(local, corners[0], corners[1]);
    if local == 0u && chunk < parameters.regions {
        chunk_corners[2u * chunk] = vec4<f32>(low[0], 0.0);
        chunk_corners[2u * chunk + 1u] = vec4<f32>(high[0], 0.0);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn region_axes_from_chunks(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let region = group.x + group.y * groups.x;
    var box_low = vec3<f32>(3.0e38);
    var box_high = vec3<f32>(-3.0e38);
    if region < parameters.regions {
        let chunks = parameters.region_size / CHUNK;
        let first = region * chunks;
        for (var chunk = first + local; chunk < first + chunks; chunk += WORKGROUP_SIZE) {
            // A chunk of inactive slots only keeps the empty box, which joins as nothing.
            box_low = min(box_low, chunk_corners_in[2u * chunk].xyz);
            box_high = max(box_high, chunk_corners_in[2u * chunk + 1u].xyz);
        }
    }
    join_boxes(local, box_low, box_high);
    if local == 0u && region < parameters.regions {
        region_axes[region] = longest_axis();
    }
}
