//! Candidate pairs for the exact reference on points that span more support radii than the
//! lattice holds (2^24 steps, 8192 radii along an axis: a long channel, a sparse sample of a
//! large domain). The finders search the snapped lattice and cannot take such clouds, but lists
//! judged on the points as given need only a superset of the true pairs, which a hashed grid
//! over the f64 coordinates gives: cells of side at least the padded radius, only the occupied
//! ones stored, 27 of them visited per query (fewer where a periodic box is two cells or one
//! across). Each candidate is then decided exactly by the caller, as the lattice search's are.

use std::collections::HashMap;

use rayon::prelude::*;

use crate::error::{Error, InputError};
use crate::neighbours::{MAX_PAIRS, NeighbourLists, SearchProblem};

/// Along one axis: where cell 0 begins, the cells' width and, in a periodic box, how many
/// cells tile it (cells then wrap).
#[derive(Debug, Clone, Copy)]
struct Axis {
    low: f64,
    width: f64,
    wrap: Option<(i64, f64)>,
}

impl Axis {
    /// The cell of coordinate `x`: in a periodic box `x` is wrapped into `[0, length)` first,
    /// so that a pair across the box's faces lies in the first and the last cells.
    fn cell(&self, x: f64) -> i64 {
        match self.wrap {
            Some((cells, length)) => {
                (((x - self.low).rem_euclid(length) / self.width).floor() as i64).min(cells - 1)
            }
            None => ((x - self.low) / self.width).floor() as i64,
        }
    }

    /// The distinct cells next to `cell` and itself (three, or fewer in a periodic box of one
    /// or two cells).
    fn around(&self, cell: i64) -> Vec<i64> {
        let mut cells: Vec<i64> = (-1..=1)
            .map(|step| match self.wrap {
                Some((count, _)) => (cell + step).rem_euclid(count),
                None => cell + step,
            })
            .collect();
        cells.sort_unstable();
        cells.dedup();
        cells
    }
}

/// Every pair of `problem` (a searching point and any other) whose distance in f64, minimum
/// images in a periodic box, is at most `reach`: a superset of the pairs within the radius
/// where `reach` pads it beyond f64's rounding of a distance. Lists by id, ascending. More
/// pairs than 32-bit offsets hold are refused, counted before any list is stored.
pub(super) fn candidates_within(
    problem: &SearchProblem,
    reach: f64,
) -> Result<NeighbourLists, Error> {
    let points = problem.points;
    // A pair within `reach` lies in cells next to each other: the cells are wider than it.
    let side = reach * (1.0 + 1e-9);
    let axes: [Axis; 3] = std::array::from_fn(|axis| {
        let low = points.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
        match problem.periodic_box {
            Some(lengths) => {
                let cells = ((lengths[axis] / side).floor() as i64).max(1);
                Axis {
                    low,
                    width: lengths[axis] / cells as f64,
                    wrap: Some((cells, lengths[axis])),
                }
            }
            None => Axis {
                low,
                width: side,
                wrap: None,
            },
        }
    });
    let key_of =
        |p: &[f64; 3]| -> [i64; 3] { std::array::from_fn(|axis| axes[axis].cell(p[axis])) };
    let mut by_cell: Vec<([i64; 3], u32)> = points
        .par_iter()
        .enumerate()
        .map(|(index, p)| (key_of(p), index as u32))
        .collect();
    by_cell.par_sort_unstable();
    let mut cells: HashMap<[i64; 3], (usize, usize)> = HashMap::new();
    let mut begin = 0;
    for end in 1..=by_cell.len() {
        if end == by_cell.len() || by_cell[end].0 != by_cell[begin].0 {
            cells.insert(by_cell[begin].0, (begin, end));
            begin = end;
        }
    }
    let visit = |i: usize, found: &mut dyn FnMut(u32)| {
        let key = key_of(&points[i]);
        for x in axes[0].around(key[0]) {
            for y in axes[1].around(key[1]) {
                for z in axes[2].around(key[2]) {
                    let Some(&(begin, end)) = cells.get(&[x, y, z]) else {
                        continue;
                    };
                    for &(_, j) in &by_cell[begin..end] {
                        if j as usize != i && problem.distance(i, j as usize) <= reach {
                            found(j);
                        }
                    }
                }
            }
        }
    };
    let pairs: u64 = (0..problem.searching)
        .into_par_iter()
        .map(|i| {
            let mut count = 0u64;
            visit(i, &mut |_| count += 1);
            count
        })
        .sum();
    if pairs > MAX_PAIRS {
        return Err(InputError::new(
            "radius",
            "",
            format!(
                "{pairs} ordered candidate pairs within {reach}: more than the {MAX_PAIRS} that 32-bit list offsets hold; use a smaller radius or fewer points"
            ),
        )
        .into());
    }
    Ok(NeighbourLists::from_queries(problem.searching, |i, out| {
        visit(i, &mut |j| out.push(j))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair within `reach`, one pair at a time.
    fn every_pair(problem: &SearchProblem, reach: f64) -> NeighbourLists {
        NeighbourLists::from_queries(problem.searching, |i, out| {
            for j in 0..problem.points.len() {
                if j != i && problem.distance(i, j) <= reach {
                    out.push(j as u32);
                }
            }
        })
    }

    #[test]
    fn the_grid_finds_every_pair_within_reach_in_open_and_periodic_boxes() {
        let mut rng = crate::rng::SplitMix64::new(17);
        // A long thin cloud, a second set after the first 300, and a box of one, two and
        // many cells across.
        let points: Vec<[f64; 3]> = (0..400)
            .map(|_| {
                [
                    rng.next_f64() * 50.0,
                    rng.next_f64() * 2.1,
                    rng.next_f64() * 0.9,
                ]
            })
            .collect();
        for periodic_box in [None, Some([50.0, 2.1, 0.9])] {
            for searching in [400, 300] {
                let problem = SearchProblem {
                    points: &points,
                    searching,
                    radius: 0.4,
                    radii: None,
                    periodic_box,
                };
                let found = candidates_within(&problem, 0.45).unwrap();
                assert_eq!(
                    found,
                    every_pair(&problem, 0.45),
                    "{periodic_box:?} {searching}"
                );
                assert!(found.pairs() > 0);
            }
        }
    }
}
