//! A search as a user states it, in f64: points, how many of them search (the rest are a
//! second set, such as an SPH code's boundary particles), one radius or one per particle, and
//! an optional periodic box. [`SearchProblem::validate`] refuses what has no single answer;
//! [`SearchProblem::snap`] puts it on the exact lattice (docs/design.md contract 1) as a
//! [`SnappedSearch`], whose [`SearchInput`] the finders search. The exact oracle in
//! `crate::verify` decides the same problem on the f64 points as given.

use super::SearchInput;
use crate::error::InputError;
use crate::lattice::{self, Lattice};

/// A neighbour search as given: which points, which radius, which box.
///
/// Particles `i` and `j` are neighbours when `d(i, j) <= max(h_i, h_j)` (a symmetric rule;
/// with one radius, `d <= h`), `d` the minimum image distance in a periodic box. Only the
/// first `searching` points have lists; every point can be in them.
#[derive(Debug, Clone, Copy)]
pub struct SearchProblem<'a> {
    /// Every point: the searching set first, then the set searched against.
    pub points: &'a [[f64; 3]],
    /// How many of `points`, from the first, search.
    pub searching: usize,
    /// The support radius `h` (the largest of `radii` where they are given).
    pub radius: f64,
    /// Each point's own radius `h_i`, where radii differ.
    pub radii: Option<&'a [f64]>,
    /// A periodic box's lengths along x, y and z, each above `2h`.
    pub periodic_box: Option<[f64; 3]>,
}

impl<'a> SearchProblem<'a> {
    /// One point set, one radius, an open box.
    pub fn single(points: &'a [[f64; 3]], radius: f64) -> Self {
        Self {
            points,
            searching: points.len(),
            radius,
            radii: None,
            periodic_box: None,
        }
    }

    /// True for one point set with one radius in an open box.
    pub fn is_plain(&self) -> bool {
        self.searching == self.points.len() && self.radii.is_none() && self.periodic_box.is_none()
    }

    /// The radius of the pair `i`, `j`: `max(h_i, h_j)`, or `h`.
    #[inline]
    pub fn pair_radius(&self, i: usize, j: usize) -> f64 {
        match self.radii {
            None => self.radius,
            Some(radii) => radii[i].max(radii[j]),
        }
    }

    /// What the search adds to one point set with one radius in an open box, in the words of
    /// [`super::SearchInput::extensions`].
    pub fn extensions(&self) -> Vec<&'static str> {
        super::extensions_named(
            self.searching != self.points.len(),
            self.radii.is_some(),
            self.periodic_box.is_some(),
        )
    }

    /// `b - a` along each axis, the minimum image in a periodic box, rounded to f64.
    pub fn offset(&self, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|axis| {
            let d = b[axis] - a[axis];
            match self.periodic_box {
                None => d,
                Some(lengths) => d - lengths[axis] * (d / lengths[axis]).round(),
            }
        })
    }

    /// The distance of points `i` and `j` (minimum image), rounded to f64: for reports.
    pub fn distance(&self, i: usize, j: usize) -> f64 {
        let d = self.offset(self.points[i], self.points[j]);
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }

    /// Refuses a problem with no single answer, naming the flag or argument in `names`
    /// (`radius`, `radii`, `box`, `points` and the second point set, in that order): a radius
    /// that is not positive and finite, a coordinate that is not finite (named by its row in
    /// its own point set), radii that do not cover the points, a box that is not positive, a
    /// box whose length is not above `2h` (a pair would have two nearest images), or points
    /// that span a box length or more along an axis (a box holds one image of each point).
    pub fn validate(&self, names: [&str; 5]) -> Result<(), InputError> {
        let [radius_name, radii_name, box_name, points_name, against_name] = names;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        // Radii first: where they are given, the radius is their largest, and a bad one is
        // named by its place rather than through the radius it spoils.
        if let Some(radii) = self.radii
            && let Some((k, h)) = radii.iter().enumerate().find(|(_, h)| !positive(**h))
        {
            return Err(InputError::new(
                radii_name,
                format!("value {k}"),
                format!("must be a positive finite number, got {h}"),
            ));
        }
        if !positive(self.radius) {
            return Err(InputError::new(
                radius_name,
                "",
                format!("must be a positive finite number, got {}", self.radius),
            ));
        }
        let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
        if let Some(k) = self.points.iter().position(|p| !finite(p)) {
            let (name, row) = if k < self.searching {
                (points_name, k)
            } else {
                (against_name, k - self.searching)
            };
            let [x, y, z] = self.points[k];
            return Err(InputError::new(
                name,
                format!("row {row}"),
                format!("coordinates must be finite, got ({x}, {y}, {z})"),
            ));
        }
        if self.searching > self.points.len() {
            return Err(InputError::new(
                points_name,
                "",
                format!(
                    "{} searching points of {} in all",
                    self.searching,
                    self.points.len()
                ),
            ));
        }
        if let Some(radii) = self.radii
            && radii.len() != self.points.len()
        {
            return Err(InputError::new(
                radii_name,
                "",
                format!(
                    "holds {} radii for {} points",
                    radii.len(),
                    self.points.len()
                ),
            ));
        }
        match self.periodic_box {
            Some(lengths) => self.validate_box(lengths, box_name, points_name),
            None => Ok(()),
        }
    }

    /// Refuses a box length that is not positive or not above `2h`, or one the points span.
    fn validate_box(
        &self,
        lengths: [f64; 3],
        box_name: &str,
        points_name: &str,
    ) -> Result<(), InputError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (axis, &length) in lengths.iter().enumerate() {
            let name = ["x", "y", "z"][axis];
            if !positive(length) {
                return Err(InputError::new(
                    box_name,
                    name,
                    format!("must be a positive finite length, got {length}"),
                ));
            }
            if 2.0 * self.radius >= length {
                return Err(InputError::new(
                    box_name,
                    name,
                    format!(
                        "{length} is not above 2h = {}: a pair would have more than one nearest image",
                        2.0 * self.radius
                    ),
                ));
            }
            let (low, high) = self
                .points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), p| {
                    (low.min(p[axis]), high.max(p[axis]))
                });
            if high - low >= length {
                return Err(InputError::new(
                    points_name,
                    name,
                    format!(
                        "the points span {} along {name}, not less than the box's {length}: a periodic box holds one image of each point (wrap them into it first)",
                        high - low
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The problem on the exact lattice, each radius `h_i` replaced by `widen(h_i)` (the
    /// identity for the problem itself; the oracle widens them to gather candidates).
    /// Radii are rounded to the nearest f32 (as `SearchInput::new` rounds one radius), the box
    /// to the nearest multiple of the lattice spacing.
    pub fn snap(
        &self,
        widen: impl Fn(f64) -> f64,
        source: &str,
    ) -> Result<SnappedSearch, InputError> {
        let radius = widen(self.radius) as f32;
        let (lattice, positions) = Lattice::anchor_points(radius, self.points, source)?;
        let radii_squared = self.radii.map(|radii| {
            radii
                .iter()
                .map(|&h| lattice::radius_squared(widen(h) as f32))
                .collect()
        });
        let q = lattice.spacing as f64;
        let periodic_box = self
            .periodic_box
            .map(|lengths| lengths.map(|l| ((l / q).round() * q) as f32));
        Ok(SnappedSearch {
            lattice,
            positions,
            searching: self.searching,
            support_radius: radius,
            radii_squared,
            periodic_box,
        })
    }
}

/// A [`SearchProblem`] on the exact lattice: what its [`SearchInput`] borrows.
#[derive(Debug, Clone)]
pub struct SnappedSearch {
    /// The lattice of the largest radius, anchored below the points.
    pub lattice: Lattice,
    /// The points snapped onto it, relative to its origin.
    pub positions: Vec<[f32; 3]>,
    /// How many points, from the first, search.
    pub searching: usize,
    /// The largest radius, in f32.
    pub support_radius: f32,
    /// Each point's `h_i²` in f32, where radii differ.
    pub radii_squared: Option<Vec<f32>>,
    /// The periodic box, in multiples of the lattice spacing.
    pub periodic_box: Option<[f32; 3]>,
}

impl SnappedSearch {
    /// The input the finders search.
    pub fn input(&self) -> SearchInput<'_> {
        SearchInput {
            searching: self.searching,
            radii_squared: self.radii_squared.as_deref(),
            periodic_box: self.periodic_box,
            ..SearchInput::new(&self.positions, self.lattice, self.support_radius)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bad radius among per-particle radii is named by its place, even where it spoils the
    /// largest (taken as the search's radius): all radii negative once read as `radius ... 0`.
    #[test]
    fn a_bad_radius_among_radii_is_named_by_its_place() {
        let points = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]];
        let names = ["radius", "radii", "box", "points", "against"];
        for (radii, place, shown) in [
            ([-0.1, -0.2], "value 0", "-0.1"),
            ([0.1, f64::NAN], "value 1", "NaN"),
            ([0.1, 0.0], "value 1", "0"),
        ] {
            let problem = SearchProblem {
                points: &points,
                searching: 2,
                radius: radii.iter().copied().fold(0.0, f64::max),
                radii: Some(&radii),
                periodic_box: None,
            };
            let error = problem.validate(names).unwrap_err();
            assert_eq!(
                (error.source.as_str(), error.field.as_str()),
                ("radii", place)
            );
            assert!(error.message.ends_with(&format!("got {shown}")), "{error}");
        }
    }
}
