//! The structural self-check run after every build in tests (parry's `bvh_validation`):
//! every child sphere inside its parent, inactive exactly where every child is, links equal
//! to their definition, and every leaf reachable from the root exactly once. For the particle
//! tree, the leaves must also sit at their particles.

use super::{SphereTree, TERMINAL, TraversalAction};

impl SphereTree<'_> {
    /// Panics, saying what is wrong, unless [`Self::check_well_formed`] passes.
    pub fn assert_well_formed(&self) {
        if let Err(problem) = self.check_well_formed() {
            panic!("the tree is not well formed: {problem}");
        }
    }

    /// The checks that hold for any leaves: children inside parents, inactive exactly where
    /// every child is, links equal to their definition, every leaf reachable once.
    pub fn check_well_formed(&self) -> Result<(), String> {
        let layout = self.layout;
        let count = layout.node_count() as usize;
        if self.nodes.len() < count || self.links.hit.len() < count || self.links.miss.len() < count
        {
            return Err(format!("expected {count} nodes and links"));
        }
        self.check_children_inside_parents()?;
        self.check_links()?;
        self.check_every_leaf_reached_once()
    }

    /// [`Self::check_well_formed`], and every leaf of an active slot at its particle with
    /// radius 0, every slot past the particles inactive.
    pub fn check_point_leaves(&self, positions_by_slot: &[[f32; 3]]) -> Result<(), String> {
        let layout = self.layout;
        if self.nodes.len() < layout.node_count() as usize {
            return Err(format!("expected {} nodes", layout.node_count()));
        }
        if positions_by_slot.len() < layout.particles as usize {
            return Err("fewer positions than particles".into());
        }
        let leaf_base = layout.leaf_base() as usize;
        let leaves = &self.nodes[leaf_base..leaf_base + layout.slots() as usize];
        for (slot, &leaf) in leaves.iter().enumerate() {
            if slot < layout.particles as usize {
                let p = positions_by_slot[slot];
                if leaf != [p[0], p[1], p[2], 0.0] {
                    return Err(format!("leaf {slot} is {leaf:?}, its particle is at {p:?}"));
                }
            } else if leaf[3] >= 0.0 {
                return Err(format!("inactive slot {slot} has an active leaf {leaf:?}"));
            }
        }
        self.check_well_formed()
    }

    fn check_children_inside_parents(&self) -> Result<(), String> {
        let (layout, nodes) = (self.layout, self.nodes);
        for level in 1..=layout.levels {
            let (base, child_base) = (layout.level_base(level), layout.level_base(level - 1));
            for j in 0..layout.level_size(level) {
                let node = (base + j) as usize;
                let parent = nodes[node];
                let children = child_base + 4 * j;
                let mut any_active = false;
                for k in 0..4 {
                    let child = nodes[(children + k) as usize];
                    if child[3] < 0.0 {
                        continue;
                    }
                    any_active = true;
                    let distance = (0..3)
                        .map(|axis| (parent[axis] as f64 - child[axis] as f64).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    if distance + child[3] as f64 > parent[3] as f64 {
                        return Err(format!(
                            "node {} (level {level}) {child:?} is not inside its parent {node} {parent:?}",
                            children + k
                        ));
                    }
                }
                if any_active != (parent[3] >= 0.0) {
                    return Err(format!(
                        "node {node} active is {} but its children say {any_active}",
                        parent[3] >= 0.0
                    ));
                }
            }
        }
        Ok(())
    }

    /// Hit links are first children; a miss link is the next sibling, or the parent's miss
    /// link after the last; a leaf's hit link is its miss link.
    fn check_links(&self) -> Result<(), String> {
        let layout = self.layout;
        let (hit, miss) = (&self.links.hit, &self.links.miss);
        for node in 0..layout.node_count() {
            let (level, j) = layout.locate(node);
            let expected_miss = if level == layout.levels {
                TERMINAL
            } else if j % 4 != 3 {
                node + 1
            } else {
                miss[(layout.level_base(level + 1) + j / 4) as usize]
            };
            if miss[node as usize] != expected_miss {
                return Err(format!(
                    "miss link of node {node} is {}, expected {expected_miss}",
                    miss[node as usize]
                ));
            }
            let expected_hit = if level == 0 {
                miss[node as usize]
            } else {
                layout.level_base(level - 1) + 4 * j
            };
            if hit[node as usize] != expected_hit {
                return Err(format!(
                    "hit link of node {node} is {}, expected {expected_hit}",
                    hit[node as usize]
                ));
            }
        }
        Ok(())
    }

    /// A walk whose every test overlaps reaches each leaf exactly once.
    fn check_every_leaf_reached_once(&self) -> Result<(), String> {
        let layout = self.layout;
        let leaf_base = layout.leaf_base();
        let mut reached = vec![0u32; layout.slots() as usize];
        let mut steps = 0usize;
        let limit = layout.node_count() as usize;
        self.links.walk(|node| {
            steps += 1;
            if node >= leaf_base {
                reached[(node - leaf_base) as usize] += 1;
            }
            // Links that loop would never end the walk.
            if steps > limit {
                TraversalAction::Stop
            } else {
                TraversalAction::Descend
            }
        });
        if steps > limit {
            return Err("the links loop".into());
        }
        if let Some(slot) = reached.iter().position(|&r| r != 1) {
            return Err(format!("slot {slot} is reached {} times", reached[slot]));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::tree::{INACTIVE, ImageLayout, Links, SphereTree, reduce_levels};

    /// A particle tree built on the CPU: leaves at the points, the levels by reduction.
    fn point_tree(layout: &ImageLayout, positions: &[[f32; 3]], padding: f32) -> Vec<[f32; 4]> {
        let mut nodes = vec![INACTIVE; layout.node_count() as usize];
        let leaf_base = layout.leaf_base() as usize;
        for (slot, p) in positions.iter().enumerate() {
            nodes[leaf_base + slot] = [p[0], p[1], p[2], 0.0];
        }
        reduce_levels(layout, &mut nodes, padding);
        nodes
    }

    #[test]
    fn the_cpu_reference_build_passes_and_broken_trees_fail() {
        let positions: Vec<[f32; 3]> = (0..37)
            .map(|i| [(i % 5) as f32 * 0.25, (i / 5) as f32 * 0.5, (i % 3) as f32])
            .collect();
        let layout = ImageLayout::for_particles(positions.len());
        let links = Links::new(&layout);
        let nodes = point_tree(&layout, &positions, 4.0 / 1024.0);
        let tree = SphereTree::new(&layout, &nodes, &links);
        tree.check_point_leaves(&positions).unwrap();
        tree.assert_well_formed();

        let mut shrunk = nodes.clone();
        shrunk[0][3] *= 0.5;
        let broken = SphereTree::new(&layout, &shrunk, &links);
        assert!(broken.check_point_leaves(&positions).is_err());
        assert!(broken.check_well_formed().is_err());
        let mut moved = nodes.clone();
        moved[layout.leaf_base() as usize + 3][0] += 1.0;
        let broken = SphereTree::new(&layout, &moved, &links);
        assert!(broken.check_point_leaves(&positions).is_err());
        let mut bad_links = links.clone();
        bad_links.miss[2] = 4;
        let broken = SphereTree::new(&layout, &nodes, &bad_links);
        assert!(broken.check_point_leaves(&positions).is_err());
        let mut looping = links.clone();
        looping.hit[0] = 0;
        assert!(
            SphereTree::new(&layout, &nodes, &looping)
                .check_well_formed()
                .is_err()
        );
    }
}
