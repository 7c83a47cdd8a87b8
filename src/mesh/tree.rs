//! The mesh tree (Section 4): the same bounding-sphere quadtree as the particles', over a
//! geometry image's blocks. Blocks sit in a `2^L × 2^L` block image in Morton order (slots past
//! the mesh are inactive); each leaf is a sphere around its block's two triangles, padded,
//! and the levels above come from the particle tree's reduction ([`reduce_levels`] here, the
//! `reduce` shader on the GPU).

use super::geometry::GeometryImage;
use crate::tree::{INACTIVE, ImageLayout, RELATIVE_PADDING, morton_slot, reduce_levels};

/// The block image's layout: side `2^L` covering the larger block dimension.
pub fn block_layout(image: &GeometryImage) -> ImageLayout {
    let side = (image.rows - 1).max(image.columns - 1).next_power_of_two();
    ImageLayout::for_particles(side * side)
}

/// The sphere around block `(row, column)`'s four vertices: centred on their box, padded.
pub fn block_sphere(
    vertices: &[[f32; 3]],
    columns: usize,
    row: usize,
    column: usize,
    padding: f32,
) -> [f32; 4] {
    let corners = [
        vertices[row * columns + column],
        vertices[(row + 1) * columns + column],
        vertices[(row + 1) * columns + column + 1],
        vertices[row * columns + column + 1],
    ];
    let mut low = [f32::MAX; 3];
    let mut high = [f32::MIN; 3];
    for v in &corners {
        for k in 0..3 {
            low[k] = low[k].min(v[k]);
            high[k] = high[k].max(v[k]);
        }
    }
    let centre: [f32; 3] = std::array::from_fn(|k| (low[k] + high[k]) * 0.5);
    let radius = corners
        .iter()
        .map(|v| {
            ((v[0] - centre[0]).powi(2) + (v[1] - centre[1]).powi(2) + (v[2] - centre[2]).powi(2))
                .sqrt()
        })
        .fold(0.0f32, f32::max);
    [
        centre[0],
        centre[1],
        centre[2],
        radius * (1.0 + RELATIVE_PADDING) + padding,
    ]
}

/// The CPU reference build of a mesh tree from world-space vertices: node spheres, root first.
pub fn build_cpu(
    image: &GeometryImage,
    world: &[[f32; 3]],
    padding: f32,
) -> (ImageLayout, Vec<[f32; 4]>) {
    let layout = block_layout(image);
    let mut nodes = vec![INACTIVE; layout.node_count() as usize];
    let leaf_base = layout.leaf_base() as usize;
    for row in 0..image.rows - 1 {
        for column in 0..image.columns - 1 {
            let slot = morton_slot(row as u32, column as u32) as usize;
            nodes[leaf_base + slot] = block_sphere(world, image.columns, row, column, padding);
        }
    }
    reduce_levels(&layout, &mut nodes, padding);
    (layout, nodes)
}
