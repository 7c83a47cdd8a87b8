//! The exact predicate on points as given: whether `|a - b|² <= h²` holds for f64 points and
//! an f64 radius, decided without rounding. Every f64 is a binary fraction, so the question has
//! one true answer; plain f64 arithmetic can get it wrong within a few ULPs of the radius.
//! Pairs far from the radius are decided by the rounded sum with a proven margin; the rest by
//! exact expansion arithmetic (Shewchuk 1997): each difference as an exact sum of two f64
//! (two-sum), each product as an exact sum of two (fused multiply-add), and the sign of the
//! exact total from a non-overlapping expansion. This is the reference that `check --lists`
//! holds other codes' lists to.

use std::cmp::Ordering;

/// `a + b` as the rounded sum and its exact error (Knuth's two-sum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let sum = a + b;
    let b_virtual = sum - a;
    let a_virtual = sum - b_virtual;
    (sum, (a - a_virtual) + (b - b_virtual))
}

/// `a * b` as the rounded product and its exact error (a fused multiply-add).
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let product = a * b;
    (product, a.mul_add(b, -product))
}

/// Adds `value` to the non-overlapping expansion `expansion` (increasing magnitude), exactly.
fn grow(expansion: &mut Vec<f64>, value: f64) {
    let mut carry = value;
    let mut grown = Vec::with_capacity(expansion.len() + 1);
    for &component in expansion.iter() {
        let (sum, error) = two_sum(carry, component);
        if error != 0.0 {
            grown.push(error);
        }
        carry = sum;
    }
    if carry != 0.0 {
        grown.push(carry);
    }
    *expansion = grown;
}

/// How `|a - b|²` compares with `radius²`, exactly (for coordinates whose differences do not
/// underflow, that is, are zero or above about 1e-150 in magnitude).
pub fn compare_squared_distance(a: [f64; 3], b: [f64; 3], radius: f64) -> Ordering {
    compare_squared_separation(a, b, radius, None)
}

/// How the squared minimum image distance of `a` and `b` in a periodic box of `lengths`
/// (`None`: an open box) compares with `radius²`, exactly. The image is chosen in f64, as
/// `b - a - s L` with `s = round((b - a) / L)`; for points less than a box length apart and a
/// radius below half of it, another choice could only matter at a distance near `L / 2`,
/// above the radius either way.
pub fn compare_squared_separation(
    a: [f64; 3],
    b: [f64; 3],
    radius: f64,
    lengths: Option<[f64; 3]>,
) -> Ordering {
    let shift: [f64; 3] = std::array::from_fn(|k| match lengths {
        Some(l) => l[k] * ((b[k] - a[k]) / l[k]).round(),
        None => 0.0,
    });
    let rounded_offsets: [f64; 3] = std::array::from_fn(|k| (b[k] - a[k]) - shift[k]);
    let rounded: f64 = rounded_offsets.iter().map(|d| d * d).sum();
    let bound = radius * radius;
    // The rounded sum is within 8 ULPs of the exact one (three differences, three squares,
    // two additions) and so is the rounded square of the radius: a gap wider than that decides.
    // A shift by a box length adds an absolute error of at most 2 ULPs of it to the offset.
    let shifted_error: f64 = (0..3)
        .filter(|&k| shift[k] != 0.0)
        .map(|k| {
            let error = 4.0 * f64::EPSILON * shift[k].abs();
            2.0 * (rounded_offsets[k].abs() + error) * error
        })
        .sum();
    let margin = 1e-14 * (rounded + bound) + 2.0 * shifted_error;
    if rounded > bound + margin {
        return Ordering::Greater;
    }
    if rounded < bound - margin {
        return Ordering::Less;
    }
    let mut total = Vec::with_capacity(48);
    for k in 0..3 {
        // The offset b - a - shift as an exact expansion of at most three components (the
        // shift is a box length or zero, an f64 itself).
        let mut offset = Vec::with_capacity(3);
        grow(&mut offset, b[k]);
        grow(&mut offset, -a[k]);
        grow(&mut offset, -shift[k]);
        // (Σ c_i)² = Σ_i Σ_j c_i c_j, each product an exact pair.
        for &x in &offset {
            for &y in &offset {
                let (product, error) = two_product(x, y);
                grow(&mut total, error);
                grow(&mut total, product);
            }
        }
    }
    let (square, error) = two_product(radius, radius);
    grow(&mut total, -error);
    grow(&mut total, -square);
    // The largest component of a non-overlapping expansion carries the sign of its sum.
    match total.last() {
        None => Ordering::Equal,
        Some(&largest) if largest > 0.0 => Ordering::Greater,
        Some(_) => Ordering::Less,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_ties_are_equal_and_the_nearest_doubles_either_side_are_not() {
        let origin = [0.0; 3];
        assert_eq!(
            compare_squared_distance(origin, [1.0, 0.0, 0.0], 1.0),
            Ordering::Equal
        );
        assert_eq!(
            compare_squared_distance(origin, [3.0, 4.0, 0.0], 5.0),
            Ordering::Equal
        );
        let above = f64::from_bits(1.0f64.to_bits() + 1);
        let below = f64::from_bits(1.0f64.to_bits() - 1);
        assert_eq!(
            compare_squared_distance(origin, [above, 0.0, 0.0], 1.0),
            Ordering::Greater
        );
        assert_eq!(
            compare_squared_distance(origin, [below, 0.0, 0.0], 1.0),
            Ordering::Less
        );
        // 0.1 + 0.2 is not 0.3 in binary: the true distance is one ULP-scale step above.
        assert_eq!(
            compare_squared_distance([0.1, 0.0, 0.0], [0.1 + 0.2, 0.0, 0.0], 0.2),
            Ordering::Greater
        );
    }

    /// `value` (positive, finite) as `k · 2^-f` with `k` an integer.
    fn as_scaled_integer(value: f64) -> (u128, u32) {
        let mut scaled = value;
        let mut fraction_bits = 0;
        while scaled.fract() != 0.0 {
            scaled *= 2.0;
            fraction_bits += 1;
        }
        (scaled as u128, fraction_bits)
    }

    /// For an integer offset `d`, a radius (in the same units) that is the f64 nearest `|d|`
    /// or one ULP either side, by `case`, and how `|d|²` compares with its square in u128
    /// arithmetic: the oracle.
    fn radius_near(d: [i64; 3], case: usize) -> (f64, Ordering) {
        let squared: u128 = d.iter().map(|&v| (v as i128 * v as i128) as u128).sum();
        let nearest = (squared as f64).sqrt();
        let radius_units = match case % 4 {
            1 => f64::from_bits(nearest.to_bits() + 1),
            2 => f64::from_bits(nearest.to_bits() - 1),
            _ => nearest,
        };
        let (k, fraction_bits) = as_scaled_integer(radius_units);
        (radius_units, (squared << (2 * fraction_bits)).cmp(&(k * k)))
    }

    #[test]
    fn near_ties_agree_with_integer_arithmetic() {
        // Coordinates are integers of 2^-30 (exact in f64, and so are their differences), but
        // squared distances reach 2^72 units and round in f64. The radius is the f64 nearest
        // the true distance, or one ULP either side: every case is within rounding of a tie,
        // which is where the expansion decides. u128 arithmetic is the oracle.
        let mut random = crate::rng::SplitMix64::new(7);
        let unit = (2.0f64).powi(-30);
        let mut decided = [0usize; 3];
        for case in 0..30_000 {
            let a: [i64; 3] = std::array::from_fn(|_| (random.next_f64() * 2f64.powi(40)) as i64);
            let mut d: [i64; 3] =
                std::array::from_fn(|_| ((random.next_f64() - 0.5) * 2f64.powi(36)) as i64);
            if case % 4 == 3 {
                d = [d[0], 0, 0]; // an exact tie at the nearest radius
            }
            let b: [i64; 3] = std::array::from_fn(|k| a[k] + d[k]);
            let (radius_units, expected) = radius_near(d, case);
            let to_world = |p: [i64; 3]| p.map(|v| v as f64 * unit);
            let verdict = compare_squared_distance(to_world(a), to_world(b), radius_units * unit);
            assert_eq!(verdict, expected, "case {case}: {a:?} {b:?}");
            decided[(verdict as i8 + 1) as usize] += 1;
        }
        assert!(
            decided.iter().all(|&n| n > 0),
            "both sides and ties: {decided:?}"
        );
    }

    #[test]
    fn periodic_images_agree_with_integer_arithmetic() {
        // Integer coordinates of 2^-30 in a box of integer length: the minimum image offset is
        // an exact integer, and u128 arithmetic is the oracle, across every face.
        let mut random = crate::rng::SplitMix64::new(11);
        let unit = (2.0f64).powi(-30);
        let length: i64 = 1 << 36;
        let mut decided = [0usize; 3];
        for case in 0..20_000 {
            let a: [i64; 3] = std::array::from_fn(|_| (random.next_f64() * length as f64) as i64);
            let mut offset: [i64; 3] =
                std::array::from_fn(|_| ((random.next_f64() - 0.5) * 2f64.powi(33)) as i64);
            if case % 4 == 3 {
                offset = [offset[0], 0, 0]; // an exact tie at the nearest radius
            }
            // b is a's neighbour through a face where that takes it out of [0, L).
            let b: [i64; 3] = std::array::from_fn(|k| (a[k] + offset[k]).rem_euclid(length));
            let (radius_units, expected) = radius_near(offset, case);
            let to_world = |p: [i64; 3]| p.map(|v| v as f64 * unit);
            let lengths = Some([length as f64 * unit; 3]);
            let verdict =
                compare_squared_separation(to_world(a), to_world(b), radius_units * unit, lengths);
            assert_eq!(verdict, expected, "case {case}: {a:?} {b:?}");
            decided[(verdict as i8 + 1) as usize] += 1;
        }
        assert!(decided.iter().all(|&n| n > 0), "{decided:?}");
    }
}
