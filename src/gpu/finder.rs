//! `gpu-quadtree`: the paper's quadtree as a neighbour finder, for checks. Each call places
//! the particles in the image by recursive bisection (the spatially coherent start of
//! Section 3.3; no re-ordering after that), builds the tree on the GPU, traverses it in list
//! mode, reads the neighbour slots back and maps them to ids.

use std::sync::Arc;

use crate::error::Error;
use crate::gpu::context::GpuContext;
use crate::gpu::image::{ImageLayout, bisection_placement};
use crate::gpu::quadtree::{Quadtree, TraverseParameters, VisitStatistics};
use crate::neighbours::{NeighbourFinder, NeighbourLists, SearchInput};

/// The GPU quadtree finder; keeps its buffers while the size and lattice stay the same.
pub struct QuadtreeFinder {
    context: Arc<GpuContext>,
    tree: Option<Quadtree>,
    last_visits: Option<VisitStatistics>,
}

impl QuadtreeFinder {
    /// A finder on the shared GPU context, or why there is none.
    pub fn new() -> Result<Self, String> {
        Ok(Self {
            context: GpuContext::shared()?,
            tree: None,
            last_visits: None,
        })
    }

    /// Node visits per query of the last search (the paper's tree-quality measure).
    pub fn last_visits(&self) -> Option<VisitStatistics> {
        self.last_visits
    }

    /// The tree of the last search, for structural checks.
    pub fn tree(&self) -> Option<&Quadtree> {
        self.tree.as_ref()
    }
}

impl NeighbourFinder for QuadtreeFinder {
    fn name(&self) -> &'static str {
        "gpu-quadtree"
    }

    fn find(&mut self, input: &SearchInput) -> Result<NeighbourLists, Error> {
        let n = input.positions.len();
        if n == 0 {
            return Ok(NeighbourLists::from_queries(0, |_, _| {}));
        }
        let layout = ImageLayout::for_particles(n);
        let spacing = input.lattice.spacing;
        let parameters =
            TraverseParameters::search(n as u32, layout.leaf_base(), input.support_radius, spacing);
        let reusable = self
            .tree
            .as_ref()
            .is_some_and(|tree| tree.layout == layout && tree.lattice_spacing == spacing);
        if !reusable {
            self.tree = None;
            self.tree = Some(Quadtree::new(
                self.context.clone(),
                layout,
                spacing,
                parameters,
            )?);
        }
        let tree = self.tree.as_mut().unwrap();
        tree.set_parameters(parameters);
        let id_of_slot = bisection_placement(input.positions);
        let by_slot: Vec<[f32; 3]> = id_of_slot
            .iter()
            .map(|&id| input.positions[id as usize])
            .collect();
        tree.upload_positions(&by_slot);
        let found = tree.neighbour_slots()?;
        self.last_visits = Some(tree.visit_statistics()?);
        let mut slot_of_id = vec![0u32; n];
        for (slot, &id) in id_of_slot.iter().enumerate() {
            slot_of_id[id as usize] = slot as u32;
        }
        Ok(NeighbourLists::from_queries(n, |id, out| {
            let slot = slot_of_id[id] as usize;
            out.extend(found.of(slot).iter().map(|&s| id_of_slot[s as usize]));
        }))
    }
}
