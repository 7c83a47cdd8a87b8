//! The reduction that builds a tree's levels (Section 3.1), on the CPU: each parent's sphere
//! encloses its four children's, centred on the box around them and padded by a relative
//! `2^-20` and an absolute few lattice steps, more than the rounding of any f32 coordinate
//! below `2^24 q`, so that a sphere is never too small. It is the CPU twin of the `reduce`
//! entry point of `shaders/quadtree_build.wgsl`, and it builds the CPU mesh tree.

use super::ImageLayout;

/// Relative padding of every internal radius.
pub const RELATIVE_PADDING: f32 = 1.0 / 1_048_576.0;

/// Absolute padding of every internal radius and of every overlap test, in lattice steps.
pub const ABSOLUTE_PADDING_STEPS: f32 = 4.0;

/// The inactive sphere: no query overlaps it.
pub const INACTIVE: [f32; 4] = [0.0, 0.0, 0.0, -1.0];

/// Every level above the leaves from the one below, as the `reduce` entry point does;
/// `absolute` is the absolute radius padding.
pub fn reduce_levels(layout: &ImageLayout, nodes: &mut [[f32; 4]], absolute: f32) {
    for level in 1..=layout.levels {
        let (base, child_base) = (layout.level_base(level), layout.level_base(level - 1));
        for j in 0..layout.level_size(level) {
            let children = &nodes[(child_base + 4 * j) as usize..(child_base + 4 * j + 4) as usize];
            nodes[(base + j) as usize] = enclosing_sphere(children, absolute);
        }
    }
}

/// The padded sphere around the active ones of `children`, or [`INACTIVE`] when none is: one
/// step of the reduction, which GPU tests apply to the GPU's own children so that each
/// parent is checked against one step's rounding, not a whole tree's.
pub fn enclosing_sphere(children: &[[f32; 4]], absolute: f32) -> [f32; 4] {
    let active = || children.iter().filter(|c| c[3] >= 0.0);
    if active().next().is_none() {
        return INACTIVE;
    }
    let mut low = [f32::MAX; 3];
    let mut high = [f32::MIN; 3];
    for c in active() {
        for axis in 0..3 {
            low[axis] = low[axis].min(c[axis] - c[3]);
            high[axis] = high[axis].max(c[axis] + c[3]);
        }
    }
    let centre: [f32; 3] = std::array::from_fn(|axis| (low[axis] + high[axis]) * 0.5);
    let radius = active()
        .map(|c| {
            let d: [f32; 3] = std::array::from_fn(|axis| c[axis] - centre[axis]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() + c[3]
        })
        .fold(0.0f32, f32::max);
    let radius = radius * (1.0 + RELATIVE_PADDING) + absolute;
    [centre[0], centre[1], centre[2], radius]
}
