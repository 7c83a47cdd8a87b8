// Stackless traversal of the quadtree by hit and miss links (Section 3.2, Fig. 1), one
// invocation per particle, with the sphere of radius h: the quadtree's candidate enumeration.
// Internal tests are padded, so they may visit more, never miss; every leaf reached is a
// candidate for the shared per-neighbour pass of neighbour_pass.wgsl (the exact predicate,
// then what the MODE override does: count, fill lists, density, forces). The walk itself is
// tree_walk.wgsl's. Paired with src/gpu/quadtree/traverse.rs, whose `eval_cpu` is the CPU
// reference of list mode.

struct TraverseParameters {
    // First leaf in the node array.
    leaf_base: u32,
    // Absolute slack of the internal overlap test (four lattice steps).
    reach_padding: f32,
    _padding0: u32,
    _padding1: u32,
}

@group(0) @binding(0) var<uniform> parameters: TraverseParameters;
@group(0) @binding(1) var<storage, read> nodes: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> hit_links: array<u32>;
@group(0) @binding(3) var<storage, read> miss_links: array<u32>;

// Internal nodes: descend when the query's ball may reach the sphere. Leaves: a candidate for
// the neighbour pass (inactive slots past the particles are none).
fn visit_node(node: u32) -> bool {
    if node < parameters.leaf_base {
        return sphere_overlaps(nodes[node], query_position, pass_parameters.support_radius, parameters.reach_padding);
    }
    let slot = node - parameters.leaf_base;
    if slot < pass_parameters.particle_count {
        visit_candidate(slot);
    }
    return false;
}

// A candidate's position for the neighbour pass: the positions themselves.
fn candidate_position(slot: u32) -> vec3<f32> {
    return positions[slot].xyz;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn traverse(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    if begin_query(batch_query(invocation_index(id, groups))) {
        end_query(walk_tree());
    }
}
