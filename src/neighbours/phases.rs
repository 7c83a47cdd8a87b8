//! Where a CPU finder's time goes: the wall time of each phase of its last search (the sort
//! into cells or along a curve, the tree, the queries, the copy into lists by id), taken with
//! a clock read between phases, so that `bench` can report beside each call's total what
//! dominates a finder at each size without a profiler. A finder keeps one [`PhaseClock`] and
//! hands out its phases through [`super::NeighbourFinder::phases`].

use std::time::Instant;

/// The phases of one search, in the order they ran, each with its wall time.
#[derive(Debug, Default, Clone)]
pub(super) struct PhaseClock {
    /// Each finished phase and its milliseconds.
    phases: Vec<(&'static str, f64)>,
    /// When the phase now running began; `None` outside a search.
    began: Option<Instant>,
}

impl PhaseClock {
    /// Forgets the last search's phases and starts the clock on the first of this one.
    pub(super) fn start(&mut self) {
        self.phases.clear();
        self.began = Some(Instant::now());
    }

    /// Ends the phase now running as `phase` and starts the next one; outside a search, does
    /// nothing.
    pub(super) fn end(&mut self, phase: &'static str) {
        let now = Instant::now();
        if let Some(began) = self.began {
            self.phases
                .push((phase, now.duration_since(began).as_secs_f64() * 1e3));
            self.began = Some(now);
        }
    }

    /// Forgets every phase: for a search that took a path whose phases are not timed, so that
    /// no caller reads the last search's phases as this one's.
    pub(super) fn clear(&mut self) {
        self.phases.clear();
        self.began = None;
    }

    /// The phases of the last search, in order, with their milliseconds.
    pub(super) fn phases(&self) -> Vec<(&'static str, f64)> {
        self.phases.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;
    use crate::neighbours::{NeighbourFinder, NeighbourLists, Octree, SearchInput, UniformGrid};
    use crate::rng::SplitMix64;

    /// `cpu-grid` and `cpu-octree` time their phases, each within the whole call. A search
    /// down another path (`cpu-grid`: an extension, which the plain cell list runs; `cpu-octree`
    /// refuses it) and an empty one leave no phases, so that no caller reads the last search's
    /// as its own.
    #[test]
    fn the_tree_and_grid_time_their_phases_and_another_path_leaves_none() {
        let h = 0.05f32;
        let mut random = SplitMix64::new(8);
        let points: Vec<[f64; 3]> = (0..3000)
            .map(|_| std::array::from_fn(|_| random.next_f64() * 0.4))
            .collect();
        let (lattice, positions) = Lattice::anchor_points(h, &points, "test").unwrap();
        let input = SearchInput::new(&positions, lattice, h);
        let periodic = SearchInput {
            periodic_box: Some([0.5; 3]),
            ..input
        };
        let finders: [(Box<dyn NeighbourFinder>, [&str; 4]); 2] = [
            (
                Box::new(UniformGrid::default()),
                ["bounds", "sort", "query", "lists by id"],
            ),
            (
                Box::new(Octree::new(32)),
                ["sort", "tree", "query", "lists by id"],
            ),
        ];
        for (mut finder, expected) in finders {
            let mut lists = NeighbourLists::default();
            let whole = Instant::now();
            finder.find_into(&input, &mut lists).unwrap();
            let elapsed = whole.elapsed().as_secs_f64() * 1e3;
            let phases = finder.phases();
            let names: Vec<&str> = phases.iter().map(|(name, _)| *name).collect();
            assert_eq!(names, expected, "{}", finder.name());
            assert!(phases.iter().all(|(_, ms)| *ms >= 0.0), "{phases:?}");
            assert!(phases.iter().map(|(_, ms)| ms).sum::<f64>() <= elapsed);
            // Searched by the cell list (cpu-grid) or refused (cpu-octree).
            let _ = finder.find_into(&periodic, &mut lists);
            assert!(finder.phases().is_empty(), "{}", finder.name());
            finder.find_into(&input, &mut lists).unwrap();
            assert_eq!(finder.phases().len(), 4, "{}", finder.name());
            finder
                .find_into(&SearchInput::new(&[], lattice, h), &mut lists)
                .unwrap();
            assert!(finder.phases().is_empty(), "{}", finder.name());
        }
    }

    /// The phases come out in order, each its own span (together at most the whole), and a
    /// new search or a clear forgets the last one's.
    #[test]
    fn phases_are_the_spans_between_marks_and_a_new_search_forgets_the_last() {
        let mut clock = PhaseClock::default();
        let whole = Instant::now();
        clock.start();
        std::thread::sleep(std::time::Duration::from_millis(2));
        clock.end("first");
        clock.end("second");
        let elapsed = whole.elapsed().as_secs_f64() * 1e3;
        let phases = clock.phases();
        let names: Vec<&str> = phases.iter().map(|(name, _)| *name).collect();
        assert_eq!(names, ["first", "second"]);
        assert!(phases[0].1 >= 2.0, "{phases:?}");
        assert!(phases.iter().map(|(_, ms)| ms).sum::<f64>() <= elapsed);
        clock.start();
        clock.end("only");
        assert_eq!(clock.phases().len(), 1);
        clock.clear();
        assert!(clock.phases().is_empty());
        clock.end("after a clear");
        clock.end("after a clear, again");
        assert!(clock.phases().is_empty(), "no phase ends before a start");
    }
}
