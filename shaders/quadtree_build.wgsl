// Quadtree build by reduction (Section 3.1): leaf spheres from the particle image, then one
// dispatch per level, each node's sphere enclosing its four children's. Paired with
// src/gpu/quadtree/build.rs, which holds the CPU reference (eval_cpu) of the same arithmetic.

struct BuildParameters {
    particle_count: u32,
    slot_count: u32,
    child_base: u32,
    parent_base: u32,
    parent_count: u32,
    _padding: u32,
    absolute_padding: f32,
    relative_padding: f32,
}

@group(0) @binding(0) var<uniform> parameters: BuildParameters;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> nodes: array<vec4<f32>>;

// One leaf per slot: the particle's position with radius 0, or inactive past the particles.
@compute @workgroup_size(WORKGROUP_SIZE)
fn leaves(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let slot = invocation_index(id, groups);
    if slot >= parameters.slot_count {
        return;
    }
    var leaf = INACTIVE;
    if slot < parameters.particle_count {
        leaf = vec4<f32>(positions[slot].xyz, 0.0);
    }
    nodes[parameters.parent_base + slot] = leaf;
}

// One parent per invocation: centred on the box around its active children's spheres, with
// the radius reaching the farthest of them, padded so that rounding never makes it too small.
@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let j = invocation_index(id, groups);
    if j >= parameters.parent_count {
        return;
    }
    let first = parameters.child_base + 4u * j;
    var low = vec3<f32>(3.0e38);
    var high = vec3<f32>(-3.0e38);
    var any_active = false;
    for (var k = 0u; k < 4u; k++) {
        let child = nodes[first + k];
        if child.w >= 0.0 {
            low = min(low, child.xyz - vec3<f32>(child.w));
            high = max(high, child.xyz + vec3<f32>(child.w));
            any_active = true;
        }
    }
    if !any_active {
        nodes[parameters.parent_base + j] = INACTIVE;
        return;
    }
    let centre = (low + high) * 0.5;
    var radius = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let child = nodes[first + k];
        if child.w >= 0.0 {
            radius = max(radius, length(child.xyz - centre) + child.w);
        }
    }
    radius = radius * (1.0 + parameters.relative_padding) + parameters.absolute_padding;
    nodes[parameters.parent_base + j] = vec4<f32>(centre, radius);
}
