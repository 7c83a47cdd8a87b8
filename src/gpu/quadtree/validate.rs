//! The structural self-check run after every build in tests: every child sphere inside its
//! parent, inactive exactly where every child is, leaves at their particles, links equal to
//! their definition, and every active particle reachable from the root exactly once.

use super::links::TERMINAL;
use crate::gpu::image::ImageLayout;

/// Checks a built tree (`nodes`, root first) and its links against `positions_by_slot`.
pub fn validate_tree(
    layout: &ImageLayout,
    nodes: &[[f32; 4]],
    hit: &[u32],
    miss: &[u32],
    positions_by_slot: &[[f32; 3]],
) -> Result<(), String> {
    let count = layout.node_count() as usize;
    if nodes.len() < count || hit.len() < count || miss.len() < count {
        return Err(format!("expected {count} nodes and links"));
    }
    let leaf_base = layout.leaf_base() as usize;
    if positions_by_slot.len() < layout.particles as usize {
        return Err("fewer positions than particles".into());
    }
    for slot in 0..layout.slots() as usize {
        let leaf = nodes[leaf_base + slot];
        if slot < layout.particles as usize {
            let p = positions_by_slot[slot];
            if leaf != [p[0], p[1], p[2], 0.0] {
                return Err(format!("leaf {slot} is {leaf:?}, its particle is at {p:?}"));
            }
        } else if leaf[3] >= 0.0 {
            return Err(format!("inactive slot {slot} has an active leaf {leaf:?}"));
        }
    }
    validate_hierarchy(layout, nodes, hit, miss)
}

/// The checks of [`validate_tree`] that hold for any leaves: children inside parents,
/// inactive exactly where every child is, links equal to their definition, every leaf
/// reachable once (the mesh tree's structural check uses this with its own leaf checks).
pub fn validate_hierarchy(
    layout: &ImageLayout,
    nodes: &[[f32; 4]],
    hit: &[u32],
    miss: &[u32],
) -> Result<(), String> {
    let count = layout.node_count() as usize;
    if nodes.len() < count || hit.len() < count || miss.len() < count {
        return Err(format!("expected {count} nodes and links"));
    }
    let leaf_base = layout.leaf_base() as usize;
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
            if hit[node] != children {
                return Err(format!(
                    "hit link of node {node} is {}, its first child is {children}",
                    hit[node]
                ));
            }
        }
    }
    // The miss link of a node is its next sibling, or its parent's miss link after the last.
    for node in 0..count as u32 {
        let (level, j) = layout.locate(node);
        let expected = if level == layout.levels {
            TERMINAL
        } else if j % 4 != 3 {
            node + 1
        } else {
            miss[(layout.level_base(level + 1) + j / 4) as usize]
        };
        if miss[node as usize] != expected {
            return Err(format!(
                "miss link of node {node} is {}, expected {expected}",
                miss[node as usize]
            ));
        }
        if level == 0 && hit[node as usize] != miss[node as usize] {
            return Err(format!(
                "leaf {node} has a hit link other than its miss link"
            ));
        }
    }
    // A traversal whose every test overlaps reaches each leaf exactly once.
    let mut reached = vec![0u32; layout.slots() as usize];
    let mut node = 0u32;
    let mut steps = 0usize;
    while node != TERMINAL {
        steps += 1;
        if steps > count {
            return Err("the links loop".into());
        }
        if node as usize >= leaf_base {
            reached[node as usize - leaf_base] += 1;
        }
        node = hit[node as usize];
    }
    if let Some(slot) = reached.iter().position(|&r| r != 1) {
        return Err(format!("slot {slot} is reached {} times", reached[slot]));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::quadtree::build::eval_cpu;
    use crate::gpu::quadtree::links::Links;

    #[test]
    fn the_cpu_reference_build_passes_and_broken_trees_fail() {
        let positions: Vec<[f32; 3]> = (0..37)
            .map(|i| [(i % 5) as f32 * 0.25, (i / 5) as f32 * 0.5, (i % 3) as f32])
            .collect();
        let layout = ImageLayout::for_particles(positions.len());
        let links = Links::new(&layout);
        let nodes = eval_cpu(&layout, &positions, 1.0 / 1024.0);
        validate_tree(&layout, &nodes, &links.hit, &links.miss, &positions).unwrap();

        let mut shrunk = nodes.clone();
        shrunk[0][3] *= 0.5;
        assert!(validate_tree(&layout, &shrunk, &links.hit, &links.miss, &positions).is_err());
        let mut moved = nodes.clone();
        moved[layout.leaf_base() as usize + 3][0] += 1.0;
        assert!(validate_tree(&layout, &moved, &links.hit, &links.miss, &positions).is_err());
        let mut bad_links = links.miss.clone();
        bad_links[2] = 4;
        assert!(validate_tree(&layout, &nodes, &links.hit, &bad_links, &positions).is_err());
    }
}
