// Stackless traversal of the quadtree by hit and miss links (Section 3.2, Fig. 1), one
// invocation per particle, with the sphere of radius h: the quadtree's candidate enumeration.
// Internal tests are padded, so they may visit more, never miss; every leaf reached is a
// candidate for the shared per-neighbour pass of neighbour_pass.wgsl (the exact predicate,
// then what the MODE override does: count, fill lists, density, forces). The walk itself is
// tree_walk.wgsl's. Paired with src/gpu/quadtree/traverse.rs, whose `eval_cpu` is the CPU
// reference of list mode. As the grid's query does, the count pass keeps up to
// `kept_capacity` neighbours of each query, in the order the fill would write them, for the
// lists by id to read where they lie (src/gpu/lists.rs); the fill then walks again only for
// the queries with more, so a search walks the tree about once rather than twice. The walk
// reads the nodes, the links and the candidates' positions from read-only storage textures
// with a texel a node or a slot (src/gpu/slot_texture.rs; the nodes and positions copied after
// each build, the links once): the same bits, in one vector gather on the software driver,
// where a storage-buffer load is a loop over the lanes (the count pass took 0.28 times as
// long at 65,536 particles on llvmpipe).

struct TraverseParameters {
    // First leaf in the node array.
    leaf_base: u32,
    // Absolute slack of the internal overlap test (four lattice steps).
    reach_padding: f32,
    // Neighbours per query the count pass keeps in `kept_slots` (0: none kept).
    kept_capacity: u32,
    // 1 when the fill leaves out the queries whose lists the count pass kept (the lists by id
    // read them there); 0 when it writes every list (the host then maps the lists to ids).
    fill_skips_kept: u32,
}

@group(0) @binding(0) var<uniform> parameters: TraverseParameters;
// The node spheres, hit links and miss links, a texel a node.
@group(0) @binding(1) var node_texture: texture_storage_2d<rgba32float, read>;
@group(0) @binding(2) var hit_link_texture: texture_storage_2d<r32uint, read>;
@group(0) @binding(3) var miss_link_texture: texture_storage_2d<r32uint, read>;
// Up to `kept_capacity` neighbour slots of each query, at `slot * kept_capacity`.
@group(0) @binding(4) var<storage, read_write> kept_slots: array<u32>;
// The positions by slot, a texel a slot, as the build that made the nodes read them.
@group(0) @binding(5) var position_texture: texture_storage_2d<rgba32float, read>;

// The links, as tree_walk.wgsl reads them.
fn hit_link(node: u32) -> u32 {
    return textureLoad(hit_link_texture, slot_texel(node)).x;
}

fn miss_link(node: u32) -> u32 {
    return textureLoad(miss_link_texture, slot_texel(node)).x;
}

// Internal nodes: descend when the query's ball may reach the sphere. Leaves: a candidate for
// the neighbour pass (inactive slots past the particles are none).
fn visit_node(node: u32) -> bool {
    if node < parameters.leaf_base {
        return sphere_overlaps(textureLoad(node_texture, slot_texel(node)), query_position, pass_parameters.support_radius, parameters.reach_padding);
    }
    let slot = node - parameters.leaf_base;
    if slot < pass_parameters.particle_count {
        let capacity = parameters.kept_capacity;
        if MODE == MODE_COUNT && capacity != 0u {
            // The predicate of visit_candidate, and the neighbour kept where there is room.
            if is_neighbour(slot) {
                if found < capacity {
                    kept_slots[query_slot * capacity + found] = slot;
                }
                record_neighbour(slot);
            }
        } else {
            visit_candidate(slot);
        }
    }
    return false;
}

// A candidate's position for the neighbour pass: the positions' texture copy, the same bits.
fn candidate_position(slot: u32) -> vec3<f32> {
    return textureLoad(position_texture, slot_texel(slot)).xyz;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn traverse(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let slot = batch_query(invocation_index(id, groups));
    // A list the count pass kept: nothing for the fill to write (its visits stay the count
    // pass's, the same walk).
    if MODE == MODE_LISTS && parameters.fill_skips_kept != 0u && slot < pass_parameters.batch_end
        && neighbour_counts[slot] <= parameters.kept_capacity {
        return;
    }
    if begin_query(slot) {
        end_query(walk_tree());
    }
}
