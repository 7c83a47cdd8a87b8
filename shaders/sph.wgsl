// Integration of the GPU SPH step: semi-implicit Euler, the tank's walls with restitution and
// the lattice snap of DESIGN.md contract 1, the same model as the CPU step in src/sph.rs.
// The density and force passes are traversals (quadtree_traverse.wgsl). A non-finite value or
// a particle outside the tank records the first failing step instead of stopping the GPU;
// the host reads it with the state. Paired with src/gpu/sph.rs.

struct IntegrateParameters {
    particle_count: u32,
    step: u32,
    _padding0: u32,
    _padding1: u32,
    time_step: f32,
    lattice_spacing: f32,
    wall_restitution: f32,
    inverse_lattice_spacing: f32,
    tank_min: vec4<f32>,
    tank_max: vec4<f32>,
}

const NON_FINITE: u32 = 1u;
const ESCAPED: u32 = 2u;

@group(0) @binding(0) var<uniform> parameters: IntegrateParameters;
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> acceleration: array<vec4<f32>>;
// [first failing step, failure kinds, first failing slot]
@group(0) @binding(4) var<storage, read_write> failure: array<atomic<u32>, 3>;

// WGSL may assume finite arithmetic, so NaN and infinity are found from the bits.
fn finite(v: vec3<f32>) -> bool {
    let exponent = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(exponent != vec3<u32>(0x7f800000u));
}

fn fail(kind: u32, slot: u32) {
    atomicMin(&failure[0], parameters.step);
    atomicOr(&failure[1], kind);
    atomicMin(&failure[2], slot);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= parameters.particle_count {
        return;
    }
    let dt = parameters.time_step;
    let a = acceleration[i].xyz;
    var v = velocities[i].xyz;
    var x = positions[i].xyz;
    let low = parameters.tank_min.xyz;
    let high = parameters.tank_max.xyz;
    for (var axis = 0; axis < 3; axis++) {
        v[axis] = v[axis] + a[axis] * dt;
        x[axis] = x[axis] + v[axis] * dt;
        if x[axis] < low[axis] {
            x[axis] = low[axis];
            if v[axis] < 0.0 {
                v[axis] = v[axis] * -parameters.wall_restitution;
            }
        } else if x[axis] > high[axis] {
            x[axis] = high[axis];
            if v[axis] > 0.0 {
                v[axis] = v[axis] * -parameters.wall_restitution;
            }
        }
    }
    if !finite(x) || !finite(v) {
        fail(NON_FINITE, i);
        return;
    }
    let q = parameters.lattice_spacing;
    // Multiplying by 1/q (exact, from the host) rather than dividing: WGSL division need
    // not be exact.
    x = round(x * parameters.inverse_lattice_spacing) * q;
    if any(x < low) || any(x > high) {
        fail(ESCAPED, i);
    }
    positions[i] = vec4<f32>(x, 0.0);
    velocities[i] = vec4<f32>(v, 0.0);
}
