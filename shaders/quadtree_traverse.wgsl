// Stackless traversal of the quadtree by hit and miss links (Section 3.2, Fig. 1), one
// invocation per particle, with the sphere of radius h. The leaf test is the exact predicate
// of docs/design.md contract 1; internal tests are padded, so they may visit more, never miss.
// What a leaf hit does is chosen per pipeline by the MODE override: count neighbours, write
// them at the query's CSR offset (lists are counted, scanned by scan.wgsl, then filled, for a
// batch of queries at a time), sum densities (poly6), or sum pressure and viscosity forces
// (spiky gradient, viscosity Laplacian; Müller et al. 2003). The walk itself is tree_walk.wgsl's. Paired with
// src/gpu/quadtree/traverse.rs, whose `eval_cpu` is the CPU reference of list mode.

// Which pass this pipeline is: MODE_LISTS, MODE_DENSITY, MODE_FORCES or MODE_COUNT, declared
// by the prelude from NeighbourPass (src/gpu/shader.rs).
override MODE: u32 = 0u;

struct TraverseParameters {
    particle_count: u32,
    leaf_base: u32,
    batch_first: u32,
    clamp_negative_pressure: u32,
    support_radius: f32,
    radius_squared: f32,
    reach_padding: f32,
    particle_mass: f32,
    poly6: f32,
    spiky_gradient: f32,
    viscosity_laplacian: f32,
    viscosity: f32,
    rest_density: f32,
    gas_stiffness: f32,
    batch_end: u32,
    list_base: u32,
    gravity: vec4<f32>,
    // 1 for the mirror walls (sph_pair.wgsl), 0 for the clamp alone.
    walls: u32,
    _padding0: u32,
    _padding1: u32,
    _padding2: u32,
    tank_min: vec4<f32>,
    tank_max: vec4<f32>,
}

@group(0) @binding(0) var<uniform> parameters: TraverseParameters;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> nodes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> hit_links: array<u32>;
@group(0) @binding(5) var<storage, read> miss_links: array<u32>;
@group(0) @binding(6) var<storage, read_write> visits: array<u32>;
@group(0) @binding(7) var<storage, read_write> neighbour_counts: array<u32>;
@group(0) @binding(8) var<storage, read_write> neighbour_slots: array<u32>;
@group(0) @binding(9) var<storage, read_write> density: array<f32>;
@group(0) @binding(10) var<storage, read_write> acceleration: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read> neighbour_offsets: array<u32>;

fn pressure(rho: f32) -> f32 {
    return sph_pressure(rho, parameters.gas_stiffness, parameters.rest_density, parameters.clamp_negative_pressure);
}

// One query's state while it walks the tree.
var<private> query: u32;
var<private> query_position: vec3<f32>;
var<private> own_pressure: f32;
var<private> own_velocity: vec3<f32>;
var<private> found: u32;
var<private> list_start: u32;
var<private> kernel_sum: f32;
var<private> force: vec3<f32>;

// Internal nodes: descend when the query's ball may reach the sphere. Leaves: the exact
// predicate, then what the mode does with a neighbour.
fn visit_node(node: u32) -> bool {
    if node < parameters.leaf_base {
        return sphere_overlaps(nodes[node], query_position, parameters.support_radius, parameters.reach_padding);
    }
    let slot = node - parameters.leaf_base;
    if slot >= parameters.particle_count || slot == query {
        return false;
    }
    let p = query_position;
    let h = parameters.support_radius;
    let h2 = parameters.radius_squared;
    let q = positions[slot].xyz;
    let dx = p.x - q.x;
    let dy = p.y - q.y;
    let dz = p.z - q.z;
    let r2 = dx * dx + dy * dy + dz * dz;
    if r2 > h2 {
        return false;
    }
    if MODE == MODE_LISTS {
        neighbour_slots[list_start + found] = slot;
    } else if MODE == MODE_DENSITY {
        kernel_sum += sph_density_term(h2, r2);
    } else {
        let other_density = density[slot];
        force += sph_force_term(
            h, r2, vec3<f32>(dx, dy, dz), own_pressure, pressure(other_density), other_density,
            velocities[slot].xyz - own_velocity, parameters.particle_mass,
            parameters.spiky_gradient, parameters.viscosity, parameters.viscosity_laplacian,
        );
    }
    found += 1u;
    return false;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn traverse(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = parameters.batch_first + invocation_index(id, groups);
    if i >= parameters.batch_end {
        return;
    }
    query = i;
    query_position = positions[i].xyz;
    let h2 = parameters.radius_squared;
    var own_density = 0.0;
    if MODE == MODE_FORCES {
        own_density = density[i];
        own_pressure = pressure(own_density);
        own_velocity = velocities[i].xyz;
    }
    found = 0u;
    if MODE == MODE_LISTS {
        list_start = neighbour_offsets[i] - parameters.list_base;
        // A fill recorded before the host saw this search's total (src/gpu/lists.rs) may not
        // have room for every list: a list that does not fit is left out, and the host, seeing
        // the total, fills again.
        if neighbour_offsets[i + 1u] - parameters.list_base > arrayLength(&neighbour_slots) {
            return;
        }
    }
    kernel_sum = h2 * h2 * h2; // the self term of the density sum
    force = vec3<f32>(0.0);
    visits[i] = walk_tree();
    if MODE == MODE_COUNT {
        neighbour_counts[i] = found;
    } else if MODE == MODE_DENSITY {
        neighbour_counts[i] = found;
        var wall = 0.0;
        if parameters.walls != 0u {
            wall = sph_wall_density(query_position, parameters.tank_min.xyz, parameters.tank_max.xyz, parameters.support_radius, parameters.rest_density);
        }
        density[i] = parameters.particle_mass * parameters.poly6 * kernel_sum + wall;
    } else {
        if parameters.walls != 0u {
            force += sph_wall_force(query_position, parameters.tank_min.xyz, parameters.tank_max.xyz, parameters.support_radius, own_pressure);
        }
        acceleration[i] = vec4<f32>(force / own_density + parameters.gravity.xyz, 0.0);
    }
}
