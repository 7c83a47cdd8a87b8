// Integration of the GPU SPH step: semi-implicit Euler, the bed friction, the tank's walls
// with restitution and the lattice snap of docs/design.md contract 1, the same model as the CPU
// step in src/sph.rs (`integrate`, `BedWetting`).
// The density and force passes are traversals (quadtree_traverse.wgsl). A non-finite value or
// a particle outside the tank records the first failing step instead of stopping the GPU;
// the host reads it with the state. Paired with src/gpu/sph.rs.

struct IntegrateParameters {
    particle_count: u32,
    step: u32,
    // The floor's wetting record: bins along x and along z (0 when the bed friction is off).
    bed_bins_x: u32,
    bed_bins_z: u32,
    time_step: f32,
    lattice_spacing: f32,
    wall_restitution: f32,
    inverse_lattice_spacing: f32,
    tank_min: vec4<f32>,
    tank_max: vec4<f32>,
    // ν of the floor's boundary layer (m²/s), the first layer's thickness s and 1 / s.
    bed_friction_viscosity: f32,
    bed_layer: f32,
    bed_inverse_layer: f32,
    _padding0: f32,
}

const NON_FINITE: u32 = 1u;
const ESCAPED: u32 = 2u;

@group(0) @binding(0) var<uniform> parameters: IntegrateParameters;
// Where the step ends, by slot: the structure's particle buffers.
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> acceleration: array<vec4<f32>>;
// [first failing step, its failure kinds, the smallest id that failed in that step]
@group(0) @binding(4) var<storage, read_write> failure: array<atomic<u32>, 3>;
// The first step at which each bin of the floor was wet (u32 max while dry), x fastest.
@group(0) @binding(5) var<storage, read_write> bed_first_wet_step: array<atomic<u32>>;
// The particle id in each slot where the step ends.
@group(0) @binding(6) var<storage, read_write> ids: array<u32>;
// Where the step starts, in the same slots: what the density and force passes read (the
// grid's sorted copy), or the buffers above themselves (the quadtree searches in place).
// Declared read_write so that one buffer may be bound to both.
@group(0) @binding(7) var<storage, read_write> start_positions: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> start_velocities: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> start_ids: array<u32>;

const PI: f32 = 3.14159265358979;

// WGSL may assume finite arithmetic, so NaN and infinity are found from the bits.
fn finite(v: vec3<f32>) -> bool {
    let exponent = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(exponent != vec3<u32>(0x7f800000u));
}

// Steps run one dispatch after another, so the first failing step is the first to write: a
// later step, finding an earlier one recorded, leaves the kinds and the id as they are.
fn fail(kind: u32, slot: u32) {
    let first = atomicMin(&failure[0], parameters.step);
    if first >= parameters.step {
        atomicOr(&failure[1], kind);
        atomicMin(&failure[2], start_ids[slot]);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= parameters.particle_count {
        return;
    }
    let dt = parameters.time_step;
    let a = acceleration[i].xyz;
    var v = start_velocities[i].xyz;
    var x = start_positions[i].xyz;
    ids[i] = start_ids[i];
    let low = parameters.tank_min.xyz;
    let high = parameters.tank_max.xyz;
    v = v + a * dt;
    // The bed friction (Stokes' first problem): a particle of the first layer wets the bin
    // under it and its tangential velocity decays at √(ν / (π t)) / s, implicitly. Every
    // particle that wets a bin in this step writes the same step, so the order is moot.
    if parameters.bed_bins_x != 0u && x.y - low.y < parameters.bed_layer {
        let cell = max(floor((x - low) * parameters.bed_inverse_layer), vec3<f32>(0.0));
        let bin_x = min(u32(cell.x), parameters.bed_bins_x - 1u);
        let bin_z = min(u32(cell.z), parameters.bed_bins_z - 1u);
        let bin = bin_z * parameters.bed_bins_x + bin_x;
        let first = min(atomicMin(&bed_first_wet_step[bin], parameters.step), parameters.step);
        // The rate √(ν / (π t)) / s averaged over the step, as bed_friction_factor in src/sph.rs.
        let wet_time = f32(parameters.step - first) * dt;
        let rate = 2.0 * sqrt(parameters.bed_friction_viscosity / PI) * parameters.bed_inverse_layer
            / (sqrt(wet_time + dt) + sqrt(wet_time));
        let factor = 1.0 / (1.0 + rate * dt);
        v.x = v.x * factor;
        v.z = v.z * factor;
    }
    for (var axis = 0; axis < 3; axis++) {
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
        // The particle stays where the step found it.
        positions[i] = start_positions[i];
        velocities[i] = start_velocities[i];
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
