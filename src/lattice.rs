//! The exact position lattice of docs/design.md contract 1.
//!
//! Every particle position lives on a lattice of spacing `q`, a power of two chosen from the
//! support radius `h` (`q = 2^ceil(log2(h / 2048))`), relative to a lattice-aligned origin at
//! the low corner of the domain. With all coordinates non-negative multiples of `q` below
//! `2^24 q`, every difference, square and sum that the neighbour predicate computes for a pair
//! that can be neighbours is exact in f32, fused or not, in any order, so every finder on every
//! device decides "neighbour or not" identically. Scenes snap positions here when they are
//! loaded; the SPH steps snap again after every integration.

use crate::error::InputError;

/// Number of lattice steps that `h` may span at most: `h <= 2048 q`.
pub const STEPS_PER_SUPPORT_RADIUS: f64 = 2048.0;

/// Number of lattice steps the particle cloud may span along any axis: extent `< 2^24 q`.
pub const MAX_EXTENT_STEPS: f64 = 16_777_216.0;

/// A lattice of spacing `q` anchored at an origin in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Spacing `q`, a power of two.
    pub spacing: f32,
    /// World coordinates (f64) of the lattice point that stored coordinates are relative to.
    pub origin: [f64; 3],
}

impl Lattice {
    /// The lattice for support radius `h`, anchored at the world origin.
    pub fn for_support_radius(support_radius: f32) -> Result<Self, InputError> {
        Ok(Self {
            spacing: lattice_spacing(support_radius)?,
            origin: [0.0; 3],
        })
    }

    /// Snaps a stored (relative) coordinate to the lattice: `round(x / q) * q`, exact in f32.
    ///
    /// Ties round to even, as WGSL's `round` does, so CPU and GPU snap alike.
    #[inline]
    pub fn snap(&self, x: f32) -> f32 {
        // q is a power of two: `x * (1 / q)` is exactly `x / q`, and the multiply is exact on
        // every device, where WGSL allows a division to be inexact.
        (x * (1.0 / self.spacing)).round_ties_even() * self.spacing
    }

    /// Snaps every coordinate of a point.
    #[inline]
    pub fn snap_point(&self, p: [f32; 3]) -> [f32; 3] {
        [self.snap(p[0]), self.snap(p[1]), self.snap(p[2])]
    }

    /// The largest extent (in stored units) allowed along one axis: just below `2^24 q`.
    pub fn max_extent(&self) -> f64 {
        (MAX_EXTENT_STEPS - 1.0) * self.spacing as f64
    }

    /// Whether `points` fit the lattice of `support_radius` (a radius the lattice takes):
    /// along every axis they span at most [`Lattice::max_extent`] from the lattice's origin,
    /// as [`Lattice::anchor_points`] requires.
    pub fn fits(support_radius: f32, points: &[[f64; 3]]) -> bool {
        let Ok(spacing) = lattice_spacing(support_radius) else {
            return false;
        };
        let q = spacing as f64;
        let lattice = Self {
            spacing,
            origin: [0.0; 3],
        };
        (0..3).all(|axis| {
            let (low, high) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p[axis]), h.max(p[axis]))
                });
            points.is_empty() || high - (low / q).floor() * q <= lattice.max_extent()
        })
    }

    /// Anchors a lattice for `support_radius` at the low corner of `points` (world coordinates)
    /// and returns it with the points converted to snapped relative f32 coordinates.
    ///
    /// `source` names where the points came from, for the error on an extent too large.
    pub fn anchor_points(
        support_radius: f32,
        points: &[[f64; 3]],
        source: &str,
    ) -> Result<(Self, Vec<[f32; 3]>), InputError> {
        let spacing = lattice_spacing(support_radius)?;
        let q = spacing as f64;
        let mut low = [f64::INFINITY; 3];
        let mut high = [f64::NEG_INFINITY; 3];
        for p in points {
            for axis in 0..3 {
                low[axis] = low[axis].min(p[axis]);
                high[axis] = high[axis].max(p[axis]);
            }
        }
        if points.is_empty() {
            low = [0.0; 3];
            high = [0.0; 3];
        }
        let origin = low.map(|l| (l / q).floor() * q);
        let lattice = Self { spacing, origin };
        for axis in 0..3 {
            lattice.check_extent(high[axis] - origin[axis], axis, source)?;
        }
        let relative = points
            .iter()
            .map(|p| {
                std::array::from_fn(|axis| (((p[axis] - origin[axis]) / q).round() * q) as f32)
            })
            .collect();
        Ok((lattice, relative))
    }

    /// Refuses an extent (in stored units, from the origin) of `2^24 q` or more along `axis`.
    pub fn check_extent(&self, extent: f64, axis: usize, source: &str) -> Result<(), InputError> {
        let limit = self.max_extent();
        if extent.is_finite() && extent <= limit {
            return Ok(());
        }
        let steps_per_h = STEPS_PER_SUPPORT_RADIUS;
        Err(InputError::new(
            source,
            ["x", "y", "z"][axis],
            format!(
                "extent {extent:.6e} exceeds the exact-lattice limit {limit:.6e} \
                 (2^24 lattice steps of {} = {} support radii); use a larger radius or a \
                 smaller domain",
                self.spacing,
                MAX_EXTENT_STEPS / steps_per_h
            ),
        ))
    }

    /// Converts a stored coordinate back to world coordinates.
    pub fn to_world(&self, p: [f32; 3]) -> [f64; 3] {
        std::array::from_fn(|axis| self.origin[axis] + p[axis] as f64)
    }
}

/// The lattice spacing `q = 2^ceil(log2(h / 2048))` for a positive, finite support radius.
pub fn lattice_spacing(support_radius: f32) -> Result<f32, InputError> {
    if !(support_radius.is_finite() && support_radius > 0.0) {
        return Err(InputError::new(
            "radius",
            "support_radius",
            format!("must be a positive finite number, got {support_radius}"),
        ));
    }
    let target = support_radius as f64 / STEPS_PER_SUPPORT_RADIUS;
    let mut exponent = target.log2().ceil() as i32;
    // log2 may round across an integer: settle the smallest power of two >= target exactly.
    while 2f64.powi(exponent) < target {
        exponent += 1;
    }
    while 2f64.powi(exponent - 1) >= target {
        exponent -= 1;
    }
    let spacing = 2f64.powi(exponent) as f32;
    if !(spacing * spacing).is_finite() {
        return Err(InputError::new(
            "radius",
            "support_radius",
            format!(
                "{support_radius} is too large: its lattice step squared overflows f32, so no distance could be compared"
            ),
        ));
    }
    // Squared differences are multiples of q²: a subnormal q² may be flushed to zero by a GPU,
    // which would break the exact predicate there.
    if spacing == 0.0 || !spacing.is_normal() || !(spacing * spacing).is_normal() {
        return Err(InputError::new(
            "radius",
            "support_radius",
            format!(
                "{support_radius} is too small: its lattice step squared would be subnormal in f32, which GPUs may flush to zero"
            ),
        ));
    }
    Ok(spacing)
}

/// `r2 = h * h` rounded to f32 once, handed to every finder as the same bits.
pub fn radius_squared(support_radius: f32) -> f32 {
    support_radius * support_radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_is_the_smallest_power_of_two_covering_h_over_2048() {
        assert_eq!(lattice_spacing(1.0).unwrap(), 1.0 / 2048.0);
        assert_eq!(lattice_spacing(2048.0).unwrap(), 1.0);
        assert_eq!(lattice_spacing(2049.0).unwrap(), 2.0);
        assert_eq!(lattice_spacing(0.3).unwrap(), 1.0 / 4096.0);
        for h in [0.0457f32, 0.01, 7.3, 1e-3] {
            let q = lattice_spacing(h).unwrap();
            assert!(q as f64 >= h as f64 / 2048.0 && (q as f64) / 2.0 < h as f64 / 2048.0);
        }
        assert!(lattice_spacing(0.0).is_err());
        assert!(lattice_spacing(-1.0).is_err());
        assert!(lattice_spacing(f32::NAN).is_err());
        assert!(lattice_spacing(f32::INFINITY).is_err());
    }

    #[test]
    fn snapping_is_idempotent_and_ties_go_to_even() {
        let lattice = Lattice::for_support_radius(2048.0).unwrap();
        assert_eq!(lattice.snap(2.5), 2.0);
        assert_eq!(lattice.snap(3.5), 4.0);
        assert_eq!(lattice.snap(lattice.snap(7.3)), lattice.snap(7.3));
    }

    #[test]
    fn far_points_are_anchored_and_exact() {
        let points = [[1.0e6, -2.0e6, 3.0], [1.0e6 + 0.5, -2.0e6 + 0.25, 3.125]];
        let (lattice, relative) = Lattice::anchor_points(1.0, &points, "test").unwrap();
        assert_eq!(relative[1][0] - relative[0][0], 0.5);
        assert_eq!(relative[1][1] - relative[0][1], 0.25);
        assert!(relative.iter().flatten().all(|&c| c >= 0.0));
        assert_eq!(lattice.to_world(relative[0])[0], 1.0e6);
    }

    #[test]
    fn too_wide_a_cloud_is_refused() {
        let points = [[0.0, 0.0, 0.0], [9000.0, 0.0, 0.0]];
        let error = Lattice::anchor_points(1.0, &points, "cloud.csv").unwrap_err();
        let message = error.to_string();
        assert!(
            message.contains("cloud.csv") && message.contains("extent"),
            "{message}"
        );
        assert!(Lattice::anchor_points(1.0, &[[0.0; 3], [8000.0, 0.0, 0.0]], "ok").is_ok());
    }
}
