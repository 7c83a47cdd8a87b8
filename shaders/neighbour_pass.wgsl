// The per-neighbour pass that every GPU neighbour structure runs, written once: the quadtree's
// traversal (quadtree_traverse.wgsl) and the grid's query (grid.wgsl) only enumerate the
// candidates of a query, each its own way, and hand each to this file. A query entry point
// calls `begin_query(slot)`, then `visit_candidate(slot)` for every candidate (the query
// itself among them or not), then `end_query(visits)`; the structure also defines
// `candidate_position(slot)`, where a candidate's position is read from (`positions[slot]`
// or a copy of it). The test is the exact predicate of
// docs/design.md contract 1, and what a neighbour does is chosen per pipeline by the MODE
// override: count neighbours, write them at the query's CSR offset (lists are counted, scanned
// by scan.wgsl, then filled, for a batch of queries at a time), sum densities (poly6), or sum
// pressure and viscosity forces (spiky gradient, viscosity Laplacian; Müller et al. 2003, the
// terms of sph_pair.wgsl). Its uniform and buffers sit at the bindings below in every
// structure (src/gpu/neighbour_pass.rs declares them to the host); a structure's own
// bindings are the others. CPU twins: each structure's list mode (`eval_cpu` of the
// traversal, `cpu-grid`) and the CPU SPH step (src/sph.rs), which the GPU tests compare with.

// Which pass this pipeline is: MODE_LISTS, MODE_DENSITY, MODE_FORCES or MODE_COUNT, declared
// by the prelude from NeighbourPass (src/gpu/shader.rs).
override MODE: u32 = 0u;

struct NeighbourPassParameters {
    // Active particles: the first slots.
    particle_count: u32,
    // The query slots of this dispatch (fill passes run a batch of queries at a time).
    batch_first: u32,
    batch_end: u32,
    // The CSR offset of the batch's first list: where the fill pass's buffer begins.
    list_base: u32,
    clamp_negative_pressure: u32,
    // 1 for the mirror walls (sph_pair.wgsl), 0 for the clamp alone.
    walls: u32,
    _padding0: u32,
    _padding1: u32,
    support_radius: f32,
    radius_squared: f32,
    particle_mass: f32,
    poly6: f32,
    spiky_gradient: f32,
    viscosity_laplacian: f32,
    viscosity: f32,
    rest_density: f32,
    gas_stiffness: f32,
    _padding2: f32,
    _padding3: f32,
    _padding4: f32,
    gravity: vec4<f32>,
    tank_min: vec4<f32>,
    tank_max: vec4<f32>,
}

@group(0) @binding(12) var<uniform> pass_parameters: NeighbourPassParameters;
@group(0) @binding(13) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read> velocities: array<vec4<f32>>;
@group(0) @binding(15) var<storage, read_write> visits: array<u32>;
@group(0) @binding(16) var<storage, read_write> neighbour_counts: array<u32>;
@group(0) @binding(17) var<storage, read_write> neighbour_slots: array<u32>;
@group(0) @binding(18) var<storage, read> neighbour_offsets: array<u32>;
@group(0) @binding(19) var<storage, read_write> density: array<f32>;
@group(0) @binding(20) var<storage, read_write> acceleration: array<vec4<f32>>;

// One query's state while its structure enumerates candidates. A structure may read `query_slot`,
// `query_position`, `found` (neighbours so far) and `list_start` (where a fill writes).
var<private> query_slot: u32;
var<private> query_position: vec3<f32>;
var<private> own_density: f32;
var<private> own_pressure: f32;
var<private> own_velocity: vec3<f32>;
var<private> found: u32;
var<private> list_start: u32;
var<private> kernel_sum: f32;
var<private> force: vec3<f32>;

fn pressure(rho: f32) -> f32 {
    return sph_pressure(rho, pass_parameters.gas_stiffness, pass_parameters.rest_density, pass_parameters.clamp_negative_pressure);
}

// The query slot of invocation `index` of a dispatch over the batch.
fn batch_query(index: u32) -> u32 {
    return pass_parameters.batch_first + index;
}

// Starts query `slot`; false when it has nothing to do: past the batch, or a fill recorded
// before the host saw this search's total (src/gpu/lists.rs) whose list has no room (it is
// left out, and the host, seeing the total, fills again).
fn begin_query(slot: u32) -> bool {
    if slot >= pass_parameters.batch_end {
        return false;
    }
    if MODE == MODE_LISTS {
        if neighbour_offsets[slot + 1u] - pass_parameters.list_base > arrayLength(&neighbour_slots) {
            return false;
        }
        list_start = neighbour_offsets[slot] - pass_parameters.list_base;
    }
    query_slot = slot;
    query_position = positions[slot].xyz;
    if MODE == MODE_FORCES {
        own_density = density[slot];
        own_pressure = pressure(own_density);
        own_velocity = velocities[slot].xyz;
    }
    found = 0u;
    let h2 = pass_parameters.radius_squared;
    kernel_sum = h2 * h2 * h2; // the self term of the density sum
    force = vec3<f32>(0.0);
    return true;
}

// The query's position less candidate `slot`'s (x, y, z), and its square length (w): the
// terms of the exact predicate, in its order of operations.
fn candidate_offset(slot: u32) -> vec4<f32> {
    let p = query_position;
    let q = candidate_position(slot);
    let dx = p.x - q.x;
    let dy = p.y - q.y;
    let dz = p.z - q.z;
    return vec4<f32>(dx, dy, dz, dx * dx + dy * dy + dz * dz);
}

// The exact predicate alone: true when candidate `slot` is a neighbour of the query (never
// the query itself). Both tests, with no branch between them: one mask for a SIMD lane.
fn is_neighbour(slot: u32) -> bool {
    return (candidate_offset(slot).w <= pass_parameters.radius_squared) & (slot != query_slot);
}

// What the list and count modes do with a neighbour that `is_neighbour` found: the list mode
// writes it at the query's next list entry; both count it in `found`. A structure may test a
// run of candidates first and record the neighbours after, in the order it tested them.
fn record_neighbour(slot: u32) {
    if MODE == MODE_LISTS {
        neighbour_slots[list_start + found] = slot;
    }
    found += 1u;
}

// Tests candidate `slot` with the exact predicate and, for a neighbour, does what the mode
// does; true when it is a neighbour (`found` then counts it). The query itself never is.
fn visit_candidate(slot: u32) -> bool {
    let offset = candidate_offset(slot);
    let dx = offset.x;
    let dy = offset.y;
    let dz = offset.z;
    let r2 = offset.w;
    let h2 = pass_parameters.radius_squared;
    let neighbour = (r2 <= h2) & (slot != query_slot);
    if neighbour {
        if MODE == MODE_DENSITY {
            kernel_sum += sph_density_term(h2, r2);
        } else if MODE == MODE_FORCES {
            let other_density = density[slot];
            force += sph_force_term(
                pass_parameters.support_radius, r2, vec3<f32>(dx, dy, dz), own_pressure,
                pressure(other_density), other_density, velocities[slot].xyz - own_velocity,
                pass_parameters.particle_mass, pass_parameters.spiky_gradient,
                pass_parameters.viscosity, pass_parameters.viscosity_laplacian,
            );
        }
        // The list mode's write, and the count in every mode.
        record_neighbour(slot);
    }
    return neighbour;
}

// Ends the query: writes its `visited` (the structure's own measure of work: nodes, or
// candidates tested), and what the mode summed.
fn end_query(visited: u32) {
    let i = query_slot;
    visits[i] = visited;
    let h = pass_parameters.support_radius;
    let low = pass_parameters.tank_min.xyz;
    let high = pass_parameters.tank_max.xyz;
    if MODE == MODE_COUNT {
        neighbour_counts[i] = found;
    } else if MODE == MODE_DENSITY {
        neighbour_counts[i] = found;
        var wall = 0.0;
        if pass_parameters.walls != 0u {
            wall = sph_wall_density(query_position, low, high, h, pass_parameters.rest_density);
        }
        density[i] = pass_parameters.particle_mass * pass_parameters.poly6 * kernel_sum + wall;
    } else if MODE == MODE_FORCES {
        if pass_parameters.walls != 0u {
            force += sph_wall_force(query_position, low, high, h, own_pressure);
        }
        acceleration[i] = vec4<f32>(force / own_density + pass_parameters.gravity.xyz, 0.0);
    }
}
