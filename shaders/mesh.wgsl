// Particles against a moving mesh (Section 4): the mesh tree's first level, one sphere per
// geometry-image block (its two triangles), and the collision query with its response. The
// levels above the leaves come from quadtree_build.wgsl's `reduce`. Each particle's step is
// the segment from its previous position, carried along with the mesh's motion, to its new
// one; the tree is traversed with the sphere enclosing the segment, each overlapped leaf's
// triangles are intersected (Möller–Trumbore) and the nearest hit moves the particle to the
// surface, pushed out by a fraction of h, reflecting its normal velocity relative to the
// surface with the wall restitution. The walk itself is tree_walk.wgsl's. Paired with
// src/gpu/mesh.rs; the CPU reference is src/mesh/collide.rs.

struct MeshParameters {
    particle_count: u32,
    leaf_base: u32,
    rows: u32,
    columns: u32,
    slot_count: u32,
    accumulate: u32,
    _padding0: u32,
    inverse_lattice_spacing: f32,
    padding: f32,
    push: f32,
    restitution: f32,
    lattice_spacing: f32,
    carry: array<vec4<f32>, 3>,
    centre_before: vec4<f32>,
    centre_after: vec4<f32>,
    velocity: vec4<f32>,
    angular_velocity: vec4<f32>,
    tank_min: vec4<f32>,
    tank_max: vec4<f32>,
}

// Barycentric slack of the triangle test: the host's `mesh::collide::EDGE_SLACK`.
override EDGE_SLACK: f32;

@group(0) @binding(0) var<uniform> parameters: MeshParameters;
@group(0) @binding(1) var<storage, read> vertices: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> nodes: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> hit_links: array<u32>;
@group(0) @binding(4) var<storage, read> miss_links: array<u32>;
@group(0) @binding(5) var<storage, read> previous: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> visits: array<u32>;
// The nearest hit of each particle's segment: (normal, t), or t = -1 for none.
@group(0) @binding(9) var<storage, read_write> hits: array<vec4<f32>>;

// The links, as tree_walk.wgsl reads them.
fn hit_link(node: u32) -> u32 {
    return hit_links[node];
}

fn miss_link(node: u32) -> u32 {
    return miss_links[node];
}

fn compact(v: u32) -> u32 {
    var x = v & 0x55555555u;
    x = (x | (x >> 1u)) & 0x33333333u;
    x = (x | (x >> 2u)) & 0x0f0f0f0fu;
    x = (x | (x >> 4u)) & 0x00ff00ffu;
    return (x | (x >> 8u)) & 0x0000ffffu;
}

fn vertex(row: u32, column: u32) -> vec3<f32> {
    return vertices[row * parameters.columns + column].xyz;
}

// One leaf per block slot: the sphere around the block's four vertices, or inactive.
@compute @workgroup_size(WORKGROUP_SIZE)
fn mesh_leaves(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let slot = invocation_index(id, groups);
    if slot >= parameters.slot_count {
        return;
    }
    let row = compact(slot >> 1u);
    let column = compact(slot);
    if row + 1u >= parameters.rows || column + 1u >= parameters.columns {
        nodes[parameters.leaf_base + slot] = INACTIVE;
        return;
    }
    let corners = array<vec3<f32>, 4>(vertex(row, column), vertex(row + 1u, column), vertex(row + 1u, column + 1u), vertex(row, column + 1u));
    var low = corners[0];
    var high = corners[0];
    for (var k = 1; k < 4; k++) {
        low = min(low, corners[k]);
        high = max(high, corners[k]);
    }
    let centre = (low + high) * 0.5;
    var radius = 0.0;
    for (var k = 0; k < 4; k++) {
        radius = max(radius, length(corners[k] - centre));
    }
    nodes[parameters.leaf_base + slot] = vec4<f32>(centre, radius * (1.0 + RELATIVE_PADDING) + parameters.padding);
}

// Möller–Trumbore for the segment a → b: (t, facing normal) in a vec4, t < 0 for no hit.
fn segment_triangle(a: vec3<f32>, b: vec3<f32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> vec4<f32> {
    let none = vec4<f32>(0.0, 0.0, 0.0, -1.0);
    let direction = b - a;
    let edge1 = p1 - p0;
    let edge2 = p2 - p0;
    let p = cross(direction, edge2);
    let determinant = dot(edge1, p);
    if abs(determinant) < 1.0e-20 {
        return none;
    }
    let inverse = 1.0 / determinant;
    let s = a - p0;
    let u = dot(s, p) * inverse;
    if u < -EDGE_SLACK || u > 1.0 + EDGE_SLACK {
        return none;
    }
    let q = cross(s, edge1);
    let v = dot(direction, q) * inverse;
    if v < -EDGE_SLACK || u + v > 1.0 + EDGE_SLACK {
        return none;
    }
    let t = dot(edge2, q) * inverse;
    if t < 0.0 || t > 1.0 {
        return none;
    }
    let normal_raw = cross(edge1, edge2);
    let size = length(normal_raw);
    if size == 0.0 {
        return none;
    }
    var normal = normal_raw / size;
    if dot(normal, direction) > 0.0 {
        normal = -normal;
    }
    return vec4<f32>(normal, t);
}

// One query's state while it walks the mesh tree: its segment and the nearest hit so far,
// (normal, t) with t = 2 for none.
var<private> segment_start: vec3<f32>;
var<private> segment_end: vec3<f32>;
var<private> segment_centre: vec3<f32>;
var<private> segment_half: f32;
var<private> best: vec4<f32>;

// Every node, leaves too, is tested with the sphere enclosing the segment; an overlapped
// leaf's two triangles are intersected.
fn visit_node(node: u32) -> bool {
    let overlap = sphere_overlaps(nodes[node], segment_centre, segment_half, parameters.padding);
    if node < parameters.leaf_base || !overlap {
        return overlap;
    }
    let slot = node - parameters.leaf_base;
    let row = compact(slot >> 1u);
    let column = compact(slot);
    if row + 1u < parameters.rows && column + 1u < parameters.columns {
        let a = segment_start;
        let b = segment_end;
        let v00 = vertex(row, column);
        let v10 = vertex(row + 1u, column);
        let v11 = vertex(row + 1u, column + 1u);
        let v01 = vertex(row, column + 1u);
        let first = segment_triangle(a, b, v00, v10, v11);
        if first.w >= 0.0 && first.w < best.w {
            best = first;
        }
        let second = segment_triangle(a, b, v00, v11, v01);
        if second.w >= 0.0 && second.w < best.w {
            best = second;
        }
    }
    return false;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn collide(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= parameters.particle_count {
        return;
    }
    let relative = previous[i].xyz - parameters.centre_before.xyz;
    let carry = parameters.carry;
    let a = vec3<f32>(dot(carry[0].xyz, relative), dot(carry[1].xyz, relative), dot(carry[2].xyz, relative)) + parameters.centre_after.xyz;
    let b = positions[i].xyz;
    segment_start = a;
    segment_end = b;
    segment_centre = (a + b) * 0.5;
    segment_half = length(b - a) * 0.5;
    best = vec4<f32>(0.0, 0.0, 0.0, 2.0);
    let visited = walk_tree();
    if parameters.accumulate != 0u {
        visits[i] = visits[i] + visited;
    } else {
        visits[i] = visited;
    }
    if best.w > 1.0 {
        if parameters.accumulate == 0u {
            hits[i] = vec4<f32>(0.0, 0.0, 0.0, -1.0);
        }
        return;
    }
    hits[i] = best;
    let n = best.xyz;
    let point = a + best.w * (b - a);
    let arm = point - parameters.centre_after.xyz;
    let surface = parameters.velocity.xyz + cross(parameters.angular_velocity.xyz, arm);
    var v = velocities[i].xyz;
    let normal_speed = dot(v - surface, n);
    if normal_speed < 0.0 {
        v = v - (1.0 + parameters.restitution) * normal_speed * n;
    }
    let moved = clamp(point + parameters.push * n, parameters.tank_min.xyz, parameters.tank_max.xyz);
    let q = parameters.lattice_spacing;
    positions[i] = vec4<f32>(round(moved * parameters.inverse_lattice_spacing) * q, 0.0);
    velocities[i] = vec4<f32>(v, 0.0);
}
