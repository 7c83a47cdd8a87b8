//! Particle–mesh collisions (Section 4), the CPU reference of `shaders/mesh.wgsl`: each
//! particle's step is a segment from its previous position (carried along with a moving mesh,
//! so that relative motion counts) to its new one; the mesh tree is traversed with the sphere
//! that encloses the segment, and at a leaf the segment is intersected with the block's two
//! triangles (Möller–Trumbore). The nearest hit and its normal drive the response: the
//! particle moves to the hit point, pushed out by a small fraction of `h`, and its velocity
//! relative to the surface loses its normal part with the wall restitution.

use super::geometry::GeometryImage;
use crate::tree::{ImageLayout, Links, TraversalAction, block_of_slot, sphere_overlaps};

/// Barycentric slack: hits this close outside a triangle's edge still count, so that a
/// segment through a shared edge is caught by one of its two triangles.
pub const EDGE_SLACK: f32 = 1e-5;

/// The nearest crossing of a segment with a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Where along the segment, 0 at its start and 1 at its end.
    pub t: f32,
    /// The hit point.
    pub point: [f32; 3],
    /// The triangle's unit normal, facing the segment's start.
    pub normal: [f32; 3],
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Möller–Trumbore's barycentric `(u, v)` and segment fraction `t` of the line `a → b`
/// through the triangle's plane, or `None` when the two are parallel.
fn barycentric(a: [f32; 3], b: [f32; 3], triangle: &[[f32; 3]; 3]) -> Option<(f32, f32, f32)> {
    let direction = sub(b, a);
    let edge1 = sub(triangle[1], triangle[0]);
    let edge2 = sub(triangle[2], triangle[0]);
    let p = cross(direction, edge2);
    let determinant = dot(edge1, p);
    if determinant.abs() < 1e-20 {
        return None;
    }
    let inverse = 1.0 / determinant;
    let s = sub(a, triangle[0]);
    let q = cross(s, edge1);
    Some((
        dot(s, p) * inverse,
        dot(direction, q) * inverse,
        dot(edge2, q) * inverse,
    ))
}

/// Möller–Trumbore for the segment `a → b` with barycentric slack `slack` (negative shrinks
/// the triangle): the fraction along it and the facing unit normal. Queries use
/// [`EDGE_SLACK`]; tests use other slacks to tell grazing segments from clear ones.
pub fn segment_triangle_with_slack(
    a: [f32; 3],
    b: [f32; 3],
    triangle: &[[f32; 3]; 3],
    slack: f32,
) -> Option<(f32, [f32; 3])> {
    let (u, v, t) = barycentric(a, b, triangle)?;
    let inside = (-slack..=1.0 + slack).contains(&u) && v >= -slack && u + v <= 1.0 + slack;
    if !inside || !(0.0..=1.0).contains(&t) {
        return None;
    }
    let mut normal = cross(sub(triangle[1], triangle[0]), sub(triangle[2], triangle[0]));
    let length = dot(normal, normal).sqrt();
    if length == 0.0 {
        return None;
    }
    normal = normal.map(|x| x / length);
    if dot(normal, sub(b, a)) > 0.0 {
        normal = normal.map(|x| -x);
    }
    Some((t, normal))
}

/// One mesh's tree at one time, ready for segment queries.
#[derive(Debug, Clone, Copy)]
pub struct MeshTree<'a> {
    /// The geometry image (for its block layout).
    pub image: &'a GeometryImage,
    /// Its vertices at this time, lattice-relative.
    pub world: &'a [[f32; 3]],
    /// The block image's layout.
    pub layout: &'a ImageLayout,
    /// Node spheres, root first.
    pub nodes: &'a [[f32; 4]],
    /// Hit and miss links.
    pub links: &'a Links,
    /// Absolute padding of the overlap tests.
    pub padding: f32,
}

impl<'a> MeshTree<'a> {
    /// The tree of `obstacle` built over `world` (its vertices now) as `nodes` on `layout`.
    pub fn of(
        obstacle: &'a super::Obstacle,
        world: &'a [[f32; 3]],
        layout: &'a ImageLayout,
        nodes: &'a [[f32; 4]],
        padding: f32,
    ) -> Self {
        Self {
            image: &obstacle.image,
            world,
            layout,
            nodes,
            links: &obstacle.links,
            padding,
        }
    }

    /// The nearest hit of segment `a → b` with the mesh, by stackless traversal of its tree,
    /// and the nodes visited.
    pub fn collide(&self, a: [f32; 3], b: [f32; 3]) -> (Option<Hit>, u32) {
        self.collide_with_slack(a, b, EDGE_SLACK)
    }

    /// [`Self::collide`] with another barycentric slack (see [`segment_triangle_with_slack`]).
    pub fn collide_with_slack(&self, a: [f32; 3], b: [f32; 3], slack: f32) -> (Option<Hit>, u32) {
        let MeshTree {
            image,
            world,
            layout,
            nodes,
            links,
            padding,
        } = *self;
        let centre: [f32; 3] = std::array::from_fn(|k| (a[k] + b[k]) * 0.5);
        let half = dot(sub(b, a), sub(b, a)).sqrt() * 0.5;
        let leaf_base = layout.leaf_base();
        let mut best: Option<(f32, [f32; 3])> = None;
        // Every node, leaves too, is tested with the sphere enclosing the segment.
        let visited = links.walk(|node| {
            if !sphere_overlaps(nodes[node as usize], centre, half, padding) {
                return TraversalAction::Skip;
            }
            if node < leaf_base {
                return TraversalAction::Descend;
            }
            let (row, column) = block_of_slot(node - leaf_base);
            let (row, column) = (row as usize, column as usize);
            if row + 1 < image.rows && column + 1 < image.columns {
                for triangle in &image.triangles(world, row, column) {
                    if let Some((t, normal)) = segment_triangle_with_slack(a, b, triangle, slack)
                        && best.is_none_or(|(best_t, _)| t < best_t)
                    {
                        best = Some((t, normal));
                    }
                }
            }
            TraversalAction::Skip
        });
        let hit = best.map(|(t, normal)| Hit {
            t,
            point: std::array::from_fn(|k| a[k] + t * (b[k] - a[k])),
            normal,
        });
        (hit, visited)
    }
}

/// True when `p` lies inside the closed mesh: a ray from it crosses the surface an odd number
/// of times (every triangle tested; for checks, not for the step).
pub fn inside_mesh(image: &GeometryImage, world: &[[f32; 3]], p: [f32; 3]) -> bool {
    // A direction unlikely to graze an edge or a vertex of a generated mesh.
    let far = [
        p[0] + 100.0 * 0.5773,
        p[1] + 100.0 * 0.6132,
        p[2] + 100.0 * 0.5392,
    ];
    let mut crossings = 0;
    for row in 0..image.rows - 1 {
        for column in 0..image.columns - 1 {
            for triangle in &image.triangles(world, row, column) {
                if exact_crossing(p, far, triangle) {
                    crossings += 1;
                }
            }
        }
    }
    crossings % 2 == 1
}

/// A crossing with half-open edges and no slack (parity counting must not count a shared
/// edge twice).
fn exact_crossing(a: [f32; 3], b: [f32; 3], triangle: &[[f32; 3]; 3]) -> bool {
    barycentric(a, b, triangle).is_some_and(|(u, v, t)| {
        (0.0..1.0).contains(&u) && v >= 0.0 && u + v < 1.0 && t > 0.0 && t <= 1.0
    })
}
