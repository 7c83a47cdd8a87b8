//! The particle image of Section 3.1: an N×N array of particles, stored as a flat buffer in
//! Morton (Z) order so that every quadtree node's four children are adjacent and every
//! bisection region of Section 3.3 is a contiguous range (DESIGN.md contract 3).
//!
//! [`ImageLayout`] gives the sizes: `N = 2^L` with `N² >= n`, slots `n..N²` are inactive and
//! no query ever hits them; levels run from the leaves (level 0, one per slot) to the root
//! (level L), stored root first. [`morton_placement`] is the spatially coherent initial order
//! the paper starts from: particles sorted along a 3D Morton curve of their positions.

use rayon::prelude::*;

/// The sizes of one particle image and its quadtree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageLayout {
    /// Tree depth `L`: the image is `2^L × 2^L`.
    pub levels: u32,
    /// Active particles `n`; slots `n..` are inactive.
    pub particles: u32,
}

impl ImageLayout {
    /// The smallest image holding `particles` particles.
    pub fn for_particles(particles: usize) -> Self {
        let mut levels = 0u32;
        while (1usize << (2 * levels)) < particles {
            levels += 1;
        }
        Self {
            levels,
            particles: particles as u32,
        }
    }

    /// Side `N` of the image.
    pub fn side(&self) -> u32 {
        1 << self.levels
    }

    /// Slots `N²`, active and inactive.
    pub fn slots(&self) -> u32 {
        1 << (2 * self.levels)
    }

    /// Nodes at `level` (0 = leaves): `4^(L − level)`.
    pub fn level_size(&self, level: u32) -> u32 {
        1 << (2 * (self.levels - level))
    }

    /// Index of the first node of `level` in the node array, which stores the root first:
    /// `(4^(L − level) − 1) / 3`.
    pub fn level_base(&self, level: u32) -> u32 {
        (self.level_size(level) - 1) / 3
    }

    /// Index of the first leaf.
    pub fn leaf_base(&self) -> u32 {
        self.level_base(0)
    }

    /// Nodes of all levels together: `(4^(L + 1) − 1) / 3`.
    pub fn node_count(&self) -> u32 {
        self.leaf_base() + self.slots()
    }

    /// The level and the index within it of node `node`.
    pub fn locate(&self, node: u32) -> (u32, u32) {
        let mut level = self.levels;
        while level > 0 && node >= self.level_base(level - 1) {
            level -= 1;
        }
        (level, node - self.level_base(level))
    }
}

/// Spreads the low 10 bits of `v` to every third bit.
fn spread_bits(v: u32) -> u64 {
    let mut x = (v & 0x3ff) as u64;
    x = (x | (x << 16)) & 0x0300_00ff;
    x = (x | (x << 8)) & 0x0300_f00f;
    x = (x | (x << 4)) & 0x030c_30c3;
    x = (x | (x << 2)) & 0x0924_9249;
    x
}

/// The ids of `positions` in the order of a 3D Morton curve over their bounding box (ties by
/// id): slot `s` of the image gets particle `order[s]`.
pub fn morton_placement(positions: &[[f32; 3]]) -> Vec<u32> {
    let mut low = [f32::INFINITY; 3];
    let mut high = [f32::NEG_INFINITY; 3];
    for p in positions {
        for axis in 0..3 {
            low[axis] = low[axis].min(p[axis]);
            high[axis] = high[axis].max(p[axis]);
        }
    }
    let scale: [f32; 3] = std::array::from_fn(|axis| {
        let extent = high[axis] - low[axis];
        if extent > 0.0 { 1023.0 / extent } else { 0.0 }
    });
    let code = |p: &[f32; 3]| -> u64 {
        let cell: [u32; 3] =
            std::array::from_fn(|axis| ((p[axis] - low[axis]) * scale[axis]) as u32);
        spread_bits(cell[0]) | (spread_bits(cell[1]) << 1) | (spread_bits(cell[2]) << 2)
    };
    let mut keyed: Vec<(u64, u32)> = positions
        .par_iter()
        .enumerate()
        .map(|(id, p)| (code(p), id as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, id)| id).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_sizes() {
        let one = ImageLayout::for_particles(1);
        assert_eq!(
            (one.levels, one.slots(), one.node_count(), one.leaf_base()),
            (0, 1, 1, 0)
        );
        let layout = ImageLayout::for_particles(17);
        assert_eq!(layout.levels, 3);
        assert_eq!(layout.slots(), 64);
        assert_eq!(layout.level_base(3), 0);
        assert_eq!(layout.level_base(2), 1);
        assert_eq!(layout.level_base(1), 5);
        assert_eq!(layout.leaf_base(), 21);
        assert_eq!(layout.node_count(), 85);
        assert_eq!(layout.locate(0), (3, 0));
        assert_eq!(layout.locate(4), (2, 3));
        assert_eq!(layout.locate(21), (0, 0));
        assert_eq!(layout.locate(84), (0, 63));
        assert_eq!(ImageLayout::for_particles(16).levels, 2);
    }

    #[test]
    fn placement_is_a_permutation() {
        let positions: Vec<[f32; 3]> = (0..1000)
            .map(|i| [(i * 7919 % 1000) as f32, (i % 13) as f32, 0.5])
            .collect();
        let mut order = morton_placement(&positions);
        order.sort_unstable();
        assert_eq!(order, (0..1000).collect::<Vec<u32>>());
    }
}
