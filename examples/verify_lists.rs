//! Checking another neighbour search with neighbench's exact oracle, from Rust, with no
//! process: build your lists by id, hand them to `neighbench::verify`, and fail your test
//! when they differ. Run with `cargo run --release --example verify_lists`.

use neighbench::neighbours::NeighbourLists;
use neighbench::verify::{JudgedOn, Precision, VerifyOptions, verify_with};

/// A neighbour search under test: all pairs, in f32, with a strict `<` as some libraries use.
fn my_search(points: &[[f64; 3]], radius: f32) -> NeighbourLists {
    let rows = (0..points.len())
        .map(|i| {
            (0..points.len())
                .filter(|&j| {
                    let d2: f32 = (0..3)
                        .map(|k| (points[i][k] as f32 - points[j][k] as f32).powi(2))
                        .sum();
                    j != i && d2 < radius * radius
                })
                .map(|j| j as u32)
                .collect()
        })
        .collect();
    NeighbourLists::from_unsorted(rows)
}

fn main() -> Result<(), neighbench::Error> {
    // A 10 × 10 × 10 grid with spacing 0.1: with h = 0.2 every second-nearest axis
    // neighbour sits at the radius, up to the rounding of 0.1, where predicates disagree.
    let points: Vec<[f64; 3]> = (0..1000)
        .map(|i| {
            [
                (i % 10) as f64 * 0.1,
                (i / 10 % 10) as f64 * 0.1,
                (i / 100) as f64 * 0.1,
            ]
        })
        .collect();
    let radius = 0.2;
    let lists = my_search(&points, radius as f32);

    // Judged as an f64 search would be: only differences within f64 rounding of h pass.
    let as_f64 = neighbench::verify(&points, radius, &lists)?;
    println!(
        "judged as f64: passed = {}, {} missing, {} extra (of {} reference pairs)",
        as_f64.passed(),
        as_f64.missing,
        as_f64.extra,
        as_f64.reference_pairs
    );
    if let Some(first) = as_f64.first_differences.first() {
        println!("  particle {} lacks {:?}", first.id, first.missing.first());
    }

    // Judged as the f32 search it is: differences within f32 rounding of h are boundary.
    let as_f32 = verify_with(
        &points,
        radius,
        &lists,
        VerifyOptions {
            judged_on: JudgedOn::Given,
            precision: Precision::F32,
            reference: None,
        },
    )?;
    println!(
        "judged as f32: passed = {}, {} boundary pairs within {:.2e} m of h ({} pairs lie there)",
        as_f32.passed(),
        as_f32.boundary,
        as_f32.band,
        as_f32.pairs_near_radius
    );
    for warning in &as_f32.warnings {
        println!("  warning: {warning}");
    }
    Ok(())
}
