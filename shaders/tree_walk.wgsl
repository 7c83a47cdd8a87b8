// The stackless walk by hit and miss links (Section 3.2, Fig. 1), written once for every tree
// traversal: the particle quadtree's (quadtree_traverse.wgsl) and the mesh tree's (mesh.wgsl).
// Its CPU twin is src/tree/tree_traverse.rs. The shader that uses it defines the functions
// `hit_link(node: u32) -> u32` and `miss_link(node: u32) -> u32`, which read the links
// wherever it keeps them, and `visit_node(node: u32) -> bool`, which handles
// the node and answers whether to descend (the hit link) or skip its subtree (the miss link);
// at a leaf both links are the same. Returns the number of nodes visited.

fn walk_tree() -> u32 {
    var node = 0u;
    var visited = 0u;
    loop {
        if node == TERMINAL {
            break;
        }
        visited += 1u;
        if visit_node(node) {
            node = hit_link(node);
        } else {
            node = miss_link(node);
        }
    }
    return visited;
}

// True when the ball of `radius` around `centre` may overlap `sphere` (an inactive sphere, of
// negative radius, overlaps nothing); padded as the CPU's `tree::sphere_overlaps`.
fn sphere_overlaps(sphere: vec4<f32>, centre: vec3<f32>, radius: f32, padding: f32) -> bool {
    let offset = centre - sphere.xyz;
    let reach = (radius + sphere.w) * (1.0 + OVERLAP_SLACK) + padding;
    return sphere.w >= 0.0 && dot(offset, offset) <= reach * reach;
}
