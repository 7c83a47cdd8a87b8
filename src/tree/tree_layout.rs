//! The topology of one image and its tree: `N = 2^L`, `N² >= n` slots in Morton order, levels
//! from the leaves (level 0, one per slot) to the root (level L), stored root first.

/// The sizes of one particle (or block) image and its quadtree.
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

/// The Morton slot of `(row, column)`: the bits of `column` on even bits, `row` on odd bits.
pub fn morton_slot(row: u32, column: u32) -> u32 {
    let spread = |v: u32| {
        let mut x = v & 0xffff;
        x = (x | (x << 8)) & 0x00ff_00ff;
        x = (x | (x << 4)) & 0x0f0f_0f0f;
        x = (x | (x << 2)) & 0x3333_3333;
        (x | (x << 1)) & 0x5555_5555
    };
    spread(column) | (spread(row) << 1)
}

/// The `(row, column)` of a Morton slot.
pub fn block_of_slot(slot: u32) -> (u32, u32) {
    let compact = |v: u32| {
        let mut x = v & 0x5555_5555;
        x = (x | (x >> 1)) & 0x3333_3333;
        x = (x | (x >> 2)) & 0x0f0f_0f0f;
        x = (x | (x >> 4)) & 0x00ff_00ff;
        (x | (x >> 8)) & 0x0000_ffff
    };
    (compact(slot >> 1), compact(slot))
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
    fn morton_slots_round_trip() {
        for row in 0..40 {
            for column in 0..40 {
                assert_eq!(block_of_slot(morton_slot(row, column)), (row, column));
            }
        }
        assert_eq!(morton_slot(0, 1), 1);
        assert_eq!(morton_slot(1, 0), 2);
    }
}
