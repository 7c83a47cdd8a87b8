// The split axis of every region of one bisection level, chosen by extent: each workgroup
// finds the bounding box of one region's active particles and writes the axis along which
// it is longest (the paper's suggested improvement over cycling x, y, z). Random swap and
// bitonic then compare along `region_axes[region]`. Paired with src/gpu/reorder/extent.rs.

struct ExtentParameters {
    // Slots per region at this level.
    region_size: u32,
    regions: u32,
    _padding0: u32,
    _padding1: u32,
}

@group(0) @binding(0) var<uniform> parameters: ExtentParameters;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> ids: array<u32>;
@group(0) @binding(3) var<storage, read_write> region_axes: array<u32>;

var<workgroup> low: array<vec3<f32>, WORKGROUP_SIZE>;
var<workgroup> high: array<vec3<f32>, WORKGROUP_SIZE>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn region_axes_by_extent(
    @builtin(local_invocation_index) local: u32,
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let region = group.x + group.y * groups.x;
    var box_low = vec3<f32>(3.0e38);
    var box_high = vec3<f32>(-3.0e38);
    if region < parameters.regions {
        let first = region * parameters.region_size;
        for (var slot = first + local; slot < first + parameters.region_size; slot += WORKGROUP_SIZE) {
            // Inactive slots hold the id 0xffffffff and have no position.
            if ids[slot] != 0xffffffffu {
                let p = positions[slot].xyz;
                box_low = min(box_low, p);
                box_high = max(box_high, p);
            }
        }
    }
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
    if local == 0u && region < parameters.regions {
        let extent = max(high[0] - low[0], vec3<f32>(0.0));
        var axis = 0u;
        if extent.y > extent[axis] {
            axis = 1u;
        }
        if extent.z > extent[axis] {
            axis = 2u;
        }
        region_axes[region] = axis;
    }
}
