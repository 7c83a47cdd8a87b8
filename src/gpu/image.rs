//! The particle image of Section 3.1: an N×N array of particles, stored as a flat buffer in
//! Morton (Z) order so that every quadtree node's four children are adjacent and every
//! bisection region of Section 3.3 is a contiguous range (docs/design.md contract 3).
//!
//! [`crate::tree::ImageLayout`] gives the sizes: `N = 2^L` with `N² >= n`, slots `n..N²` are
//! inactive and no query ever hits them. This module places particles in the image:
//! [`bisection_placement`] is the spatially coherent initial order the paper starts from, the
//! image's regions recursively halved, each region's particles split at the median of its
//! longest axis; the re-orderings of [`crate::gpu::reorder`] keep it so.

use crate::tree::ImageLayout;

/// Where particles start in the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialOrder {
    /// Recursive bisection: the spatially coherent start of Section 3.3.
    Bisection,
    /// Slot `i` holds particle `i` (tests start from a shuffled order this way).
    InputOrder,
}

impl InitialOrder {
    /// The id of the particle in each slot.
    pub fn place(self, positions: &[[f32; 3]]) -> Vec<u32> {
        match self {
            InitialOrder::Bisection => bisection_placement(positions),
            InitialOrder::InputOrder => (0..positions.len() as u32).collect(),
        }
    }
}

/// The ids of `positions` placed by recursive bisection of the image (Section 3.3): each slot
/// range is halved, and its particles are split at the median of the axis along which they
/// spread most (O(n) selection), the lower half going to the lower slots. Slot `s` of the image
/// gets particle `order[s]`; slots past the particles stay inactive.
pub fn bisection_placement(positions: &[[f32; 3]]) -> Vec<u32> {
    let layout = ImageLayout::for_particles(positions.len());
    let mut order: Vec<u32> = (0..positions.len() as u32).collect();
    bisect(
        positions,
        &mut order,
        layout.slots() as usize,
        &|region: &[u32]| longest_axis(positions, region),
    );
    order
}

/// The axis along which the particles of `region` spread most.
pub fn longest_axis(positions: &[[f32; 3]], region: &[u32]) -> [f32; 3] {
    let mut low = [f32::INFINITY; 3];
    let mut high = [f32::NEG_INFINITY; 3];
    for &id in region {
        let p = positions[id as usize];
        for axis in 0..3 {
            low[axis] = low[axis].min(p[axis]);
            high[axis] = high[axis].max(p[axis]);
        }
    }
    let spread: [f32; 3] = std::array::from_fn(|axis| high[axis] - low[axis]);
    let axis = (0..3)
        .max_by(|&a, &b| spread[a].total_cmp(&spread[b]))
        .unwrap_or(0);
    std::array::from_fn(|k| if k == axis { 1.0 } else { 0.0 })
}

/// Recursive bisection of `ids`, which fill the first slots of a region of `capacity` slots
/// (a power of two): the lower half of the slots gets the particles lowest along
/// `axis_of(region)`. Halves are sorted in parallel.
pub fn bisect<F>(positions: &[[f32; 3]], ids: &mut [u32], capacity: usize, axis_of: &F)
where
    F: Fn(&[u32]) -> [f32; 3] + Sync,
{
    if ids.len() <= 1 || capacity <= 1 {
        return;
    }
    let half = capacity / 2;
    let split = ids.len().min(half);
    if split < ids.len() {
        let axis = axis_of(ids);
        let along = |id: &u32| {
            let p = positions[*id as usize];
            p[0] * axis[0] + p[1] * axis[1] + p[2] * axis[2]
        };
        ids.select_nth_unstable_by(split, |a, b| along(a).total_cmp(&along(b)).then(a.cmp(b)));
    }
    let (lower, upper) = ids.split_at_mut(split);
    if lower.len() + upper.len() > 4096 {
        rayon::join(
            || bisect(positions, lower, half, axis_of),
            || bisect(positions, upper, half, axis_of),
        );
    } else {
        bisect(positions, lower, half, axis_of);
        bisect(positions, upper, half, axis_of);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_puts_lower_halves_below_upper_halves() {
        let positions: Vec<[f32; 3]> = (0..300)
            .map(|i| [((i * 7919) % 300) as f32, (i % 7) as f32 * 0.1, 0.0])
            .collect();
        let order = bisection_placement(&positions);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..300).collect::<Vec<u32>>());
        // The first split of a 512-slot image: 256 slots below, x spreads most.
        let max_low = order[..256]
            .iter()
            .map(|&id| positions[id as usize][0])
            .fold(f32::MIN, f32::max);
        let min_high = order[256..]
            .iter()
            .map(|&id| positions[id as usize][0])
            .fold(f32::MAX, f32::min);
        assert!(max_low <= min_high);
    }
}
