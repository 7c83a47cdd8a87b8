//! Figures from a results file alone (`neighbench plot results.json` redraws them without
//! rerunning): time per step against particle count (Fig. 4, bottom left), the cost of a
//! re-ordering against particle count, max node visits
//! against simulated time per re-ordering strategy (Fig. 4, bottom right), the breaking dam
//! at several times coloured by speed (Fig. 4, top), and the dam's surge front and column
//! height against Martin & Moyce (1952), and what each swept finder parameter buys. Each is
//! written as PNG and SVG, names the machine and the adapter, and says "software driver" when
//! the adapter is a CPU one. What the figures show is computed in `crate::analysis`; plotting
//! only draws it, and never writes to the results file.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::analysis::{gravity, martin_moyce};
use crate::error::Error;
use crate::results::{RunResults, SolverRun};

/// Pixel size of every figure.
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// The figures `draw_all` writes, by file stem.
pub const FIGURES: [&str; 6] = [
    "time_per_step",
    "reorder_cost",
    "visits",
    "dam",
    "dam_front",
    "parameters",
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("DejaVuSans.ttf"),
        );
    });
}

type Drawn = Result<(), String>;

fn error<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A colour per series index.
fn series_colour(index: usize) -> RGBColor {
    const PALETTE: [RGBColor; 16] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(0, 0, 0),
        RGBColor(174, 199, 232),
        RGBColor(255, 187, 120),
        RGBColor(152, 223, 138),
        RGBColor(197, 176, 213),
        RGBColor(120, 60, 0),
    ];
    PALETTE[index % PALETTE.len()]
}

/// Splits off a footer naming the machine; returns the area above it.
fn with_footer<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
) -> Result<DrawingArea<DB, Shift>, String> {
    root.fill(&WHITE).map_err(error)?;
    let (_, height) = root.dim_in_pixel();
    let (body, footer) = root.split_vertically(height - 34);
    footer
        .draw(&Text::new(
            format!("{} — {}", results.name, results.machine.caption()),
            (10, 8),
            ("sans-serif", 15).into_font().color(&BLACK.mix(0.8)),
        ))
        .map_err(error)?;
    Ok(body)
}

/// Powers of two between `low` and `high`, every second one when there are many (4k, 16k,
/// 64k, …), for the particle axis.
fn powers_of_two_between(low: f64, high: f64) -> Vec<f64> {
    let powers: Vec<f64> = (0..40)
        .map(|k| 2f64.powi(k))
        .filter(|&p| p >= low && p <= high)
        .collect();
    if powers.len() > 8 {
        powers
            .into_iter()
            .filter(|p| (p.log2() as i32) % 2 == 0)
            .collect()
    } else {
        powers
    }
}

/// A particle count in binary units: 4096 → "4k", 1048576 → "1M"; other counts as they are.
pub fn binary_count(count: f64) -> String {
    let whole = count.round() as u64;
    match whole {
        w if w >= 1 << 20 && w % (1 << 20) == 0 => format!("{}M", w >> 20),
        w if w >= 1 << 10 && w % (1 << 10) == 0 => format!("{}k", w >> 10),
        w => w.to_string(),
    }
}

fn time_per_step<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    _detail: Detail,
) -> Drawn {
    against_particles(
        root,
        results,
        ("Time per step against particle count", "median ms per step"),
        |r| r.summary.median_ms,
    )
}

/// What a re-ordering costs: the median time of the steps that re-order (host side
/// included), per strategy and frequency, against the particle count.
fn reorder_cost<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    _detail: Detail,
) -> Drawn {
    against_particles(
        root,
        results,
        (
            "Re-ordering cost against particle count",
            "median ms per re-ordering",
        ),
        |r| {
            r.summary
                .median_phases_ms
                .get("reorder")
                .copied()
                .filter(|&ms| ms > 0.0)
        },
    )
}

/// One line per run label of `value` against the particle count, both axes logarithmic;
/// `(title, y_desc)` name the figure and its y axis.
fn against_particles<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    (title, y_desc): (&str, &str),
    value: impl Fn(&SolverRun) -> Option<f64>,
) -> Drawn {
    let body = with_footer(root, results)?;
    let points: Vec<(&SolverRun, f64)> = results
        .runs
        .iter()
        .filter_map(|r| value(r).map(|m| (r, m)))
        // A logarithmic axis holds positive finite values only; the rest cannot be drawn.
        .filter(|(_, m)| m.is_finite() && *m > 0.0)
        .collect();
    let (x_low, x_high) = points.iter().fold((f64::MAX, f64::MIN), |(a, b), (r, _)| {
        (a.min(r.particles as f64), b.max(r.particles as f64))
    });
    let (y_low, y_high) = points.iter().fold((f64::MAX, f64::MIN), |(a, b), (_, m)| {
        (a.min(*m), b.max(*m))
    });
    let (x_low, x_high, y_low, y_high) = if points.is_empty() {
        (1.0, 10.0, 1.0, 10.0)
    } else {
        // Padded, but never to infinity or zero: plotters would never finish such an axis.
        (
            x_low / 1.5,
            x_high * 1.5,
            (y_low / 1.5).max(1e-300),
            (y_high * 1.5).min(1e300),
        )
    };
    let mut chart = ChartBuilder::on(&body)
        .caption(title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(
            (x_low..x_high)
                .log_scale()
                .with_key_points(powers_of_two_between(x_low, x_high)),
            (y_low..y_high).log_scale(),
        )
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|x| binary_count(*x))
        .x_desc("particles")
        .y_desc(y_desc)
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(error)?;
    let runs: Vec<&SolverRun> = points.iter().map(|(r, _)| *r).collect();
    for (index, label) in labels_by(&runs, |r| r.label.clone()).iter().enumerate() {
        let colour = series_colour(index);
        let mut series: Vec<(f64, f64)> = points
            .iter()
            .filter(|(r, _)| &r.label == label)
            .map(|(r, m)| (r.particles as f64, *m))
            .collect();
        series.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(series.clone(), colour.stroke_width(2)))
            .map_err(error)?
            .label(label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(series.iter().map(|&p| Circle::new(p, 4, colour.filled())))
            .map_err(error)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(error)?;
    Ok(())
}

/// The swept parameters of a run: each name with at least two values among the runs of one
/// finder at one size, in order of first appearance.
fn swept_parameters(results: &RunResults) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for run in &results.runs {
        for (name, value) in &run.parameters {
            let varies = results.runs.iter().any(|other| {
                other.finder == run.finder
                    && other.particles == run.particles
                    && other.parameters.get(name).is_some_and(|v| v != value)
            });
            if varies && !names.contains(name) {
                names.push(name.clone());
            }
        }
    }
    names
}

/// What each swept parameter buys: median ms per step against its value, a line per finder
/// and size, one panel per parameter, each point labelled with the finder's counters
/// (`cpu-verlet`'s rebuilds).
fn parameters<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    _detail: Detail,
) -> Drawn {
    let body = with_footer(root, results)?;
    let swept = swept_parameters(results);
    if swept.is_empty() {
        body.draw(&Text::new(
            "No finder parameter was swept in this run (a config's \"sweeps\" sweeps them).",
            (40, 40),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(error)?;
        return Ok(());
    }
    let panels = body.split_evenly((1, swept.len().min(4)));
    for (panel, name) in panels.iter().zip(&swept) {
        parameter_panel(panel, results, name)?;
    }
    Ok(())
}

/// One panel of [`parameters`]: the runs that record `name`.
fn parameter_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    results: &RunResults,
    name: &str,
) -> Drawn {
    let runs: Vec<(&SolverRun, f64, f64)> = results
        .runs
        .iter()
        .filter_map(|r| Some((r, *r.parameters.get(name)?, r.summary.median_ms?)))
        .filter(|(_, x, y)| x.is_finite() && y.is_finite())
        .collect();
    let x_high = axis_top(runs.iter().map(|(_, x, _)| *x), 1.1, 1e-9);
    let y_high = axis_top(runs.iter().map(|(_, _, y)| *y), 1.25, 1e-9);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("median ms per step against {name}"),
            ("sans-serif", 22),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_high, 0.0..y_high)
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc("median ms per step")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(error)?;
    let series_of = |r: &SolverRun| format!("{} ({} particles)", r.finder, r.particles);
    let only: Vec<&SolverRun> = runs.iter().map(|(r, _, _)| *r).collect();
    for (index, series) in labels_by(&only, series_of).iter().enumerate() {
        let colour = series_colour(index);
        let mut line: Vec<(&SolverRun, f64, f64)> = runs
            .iter()
            .filter(|(r, _, _)| &series_of(r) == series)
            .copied()
            .collect();
        line.sort_by(|a, b| a.1.total_cmp(&b.1));
        let points: Vec<(f64, f64)> = line.iter().map(|(_, x, y)| (*x, *y)).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(error)?
            .label(series.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
            .map_err(error)?;
        for (run, x, y) in &line {
            if let Some(rebuilds) = run.counters.get("rebuilds") {
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!(
                            "{rebuilds} rebuild{}",
                            if *rebuilds == 1 { "" } else { "s" }
                        ),
                        (*x, *y),
                        ("sans-serif", 13).into_font(),
                    )))
                    .map_err(error)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(error)?;
    Ok(())
}

fn visits<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    _detail: Detail,
) -> Drawn {
    let body = with_footer(root, results)?;
    let with_visits: Vec<&SolverRun> = results
        .runs
        .iter()
        .filter(|r| r.records.iter().any(|s| s.visits.is_some()))
        .collect();
    let largest = with_visits.iter().map(|r| r.particles).max().unwrap_or(0);
    let shown: Vec<&SolverRun> = with_visits
        .into_iter()
        .filter(|r| r.particles == largest)
        .collect();
    let t_high = axis_top(
        shown.iter().flat_map(|r| r.records.iter().map(|s| s.time)),
        1.0,
        1e-6,
    );
    let v_high = axis_top(
        shown.iter().flat_map(|r| {
            r.records
                .iter()
                .filter_map(|s| s.visits.map(|v| v.max as f64))
        }),
        1.1,
        1.1,
    );
    let title = if shown.is_empty() {
        "Max node visits per step (no GPU quadtree runs)".to_string()
    } else {
        format!("Max node visits per query against time ({largest} particles)")
    };
    let mut chart = ChartBuilder::on(&body)
        .caption(title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_high, 0.0..v_high)
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_desc("simulated time (s)")
        .y_desc("max nodes visited by one query")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(error)?;
    // One colour per strategy (finder), one line style per re-ordering frequency, so that
    // thirteen series read at a glance.
    let strategies = labels_by(&shown, |r| r.finder.clone());
    let frequencies = labels_by(&shown, frequency_of);
    for run in &shown {
        let colour = series_colour(
            strategies
                .iter()
                .position(|s| *s == run.finder)
                .unwrap_or(0),
        );
        let dashes = frequencies
            .iter()
            .position(|f| *f == frequency_of(run))
            .unwrap_or(0);
        let series: Vec<(f64, f64)> = run
            .records
            .iter()
            .filter_map(|s| s.visits.map(|v| (s.time, v.max as f64)))
            .collect();
        let style = colour.stroke_width(2);
        // Three legend segments: touching for solid, with gaps for the dashed styles.
        let segments = [
            [(0, 7), (7, 14), (14, 21)],
            [(0, 5), (8, 13), (16, 21)],
            [(0, 2), (8, 10), (16, 18)],
            [(0, 1), (10, 11), (20, 21)],
        ][dashes.min(3)];
        let legend = move |(x, y): (i32, i32)| {
            let segment = |(a, b): (i32, i32)| PathElement::new(vec![(a, 0), (b, 0)], style);
            EmptyElement::at((x, y))
                + segment(segments[0])
                + segment(segments[1])
                + segment(segments[2])
        };
        if dashes == 0 {
            chart
                .draw_series(LineSeries::new(series, style))
                .map_err(error)?
                .label(run.label.as_str())
                .legend(legend);
        } else {
            let (length, gap) = [(0, 0), (10, 6), (4, 4), (2, 5)][dashes.min(3)];
            chart
                .draw_series(DashedLineSeries::new(series, length, gap, style))
                .map_err(error)?
                .label(run.label.as_str())
                .legend(legend);
        }
    }
    if !shown.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(error)?;
    }
    Ok(())
}

/// Distinct values of `key` over `runs`, in order of first appearance.
fn labels_by(runs: &[&SolverRun], key: impl Fn(&SolverRun) -> String) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for run in runs {
        let value = key(run);
        if !seen.contains(&value) {
            seen.push(value);
        }
    }
    seen
}

/// How often a run re-orders, as its legend says it.
fn frequency_of(run: &SolverRun) -> String {
    run.reorder
        .as_ref()
        .filter(|r| r.strategy != crate::solvers::Strategy::None)
        .map_or("never".to_string(), |r| format!("every {} s", r.every))
}

/// How much a figure draws: a raster carries every snapshot point, a vector file a sample,
/// so that SVGs stay small (no committed figure over 1 MB).
#[derive(Debug, Clone, Copy)]
struct Detail {
    /// The most scatter points one panel draws.
    scatter_points: usize,
}

impl Detail {
    const RASTER: Self = Self {
        scatter_points: usize::MAX,
    };
    const VECTOR: Self = Self {
        scatter_points: 2500,
    };
}

/// Blue (slow) to red (fast).
fn speed_colour(fraction: f64) -> HSLColor {
    HSLColor(0.66 * (1.0 - fraction.clamp(0.0, 1.0)), 0.9, 0.45)
}

fn dam<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    let body = with_footer(root, results)?;
    let snapshots = &results.snapshots;
    let label = snapshots
        .first()
        .map(|s| s.label.clone())
        .unwrap_or_default();
    let (title_area, panels_area) = body.split_vertically(50);
    title_area
        .draw(&Text::new(
            if snapshots.is_empty() {
                "Breaking dam (no snapshots recorded)".to_string()
            } else {
                format!("Breaking dam coloured by speed ({label})")
            },
            (20, 12),
            ("sans-serif", 26).into_font(),
        ))
        .map_err(error)?;
    if snapshots.is_empty() {
        return Ok(());
    }
    // The colour scale tops out at the 99th percentile, so that a few splashes do not wash
    // out the rest.
    let mut speeds: Vec<f32> = snapshots
        .iter()
        .flat_map(|s| s.speed.iter().copied())
        .collect();
    speeds.sort_by(f32::total_cmp);
    let fastest = speeds
        .get(speeds.len().saturating_sub(1) * 99 / 100)
        .copied()
        .unwrap_or(1.0)
        .max(1e-6) as f64;
    let columns = snapshots.len().clamp(1, 2);
    let rows = snapshots.len().div_ceil(columns);
    let panels = panels_area.split_evenly((rows, columns));
    for (index, (snapshot, panel)) in snapshots.iter().zip(panels.iter()).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("t = {:.3} s", snapshot.time), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..snapshot.tank[0] as f64, 0.0..snapshot.tank[1] as f64)
            .map_err(error)?;
        chart
            .configure_mesh()
            .label_style(("sans-serif", 12))
            .x_labels(5)
            .y_labels(5)
            .draw()
            .map_err(error)?;
        // Snapshots are already a seeded random subsample, so every k-th of them is too.
        let every = snapshot.x.len().div_ceil(detail.scatter_points).max(1);
        chart
            .draw_series(
                snapshot
                    .x
                    .iter()
                    .zip(&snapshot.y)
                    .zip(&snapshot.speed)
                    .step_by(every)
                    .map(|((&x, &y), &v)| {
                        Circle::new(
                            (x as f64, y as f64),
                            2,
                            speed_colour(v as f64 / fastest).filled(),
                        )
                    }),
            )
            .map_err(error)?;
        if let Some(outline) = results.obstacle_outlines.get(index) {
            chart
                .draw_series(
                    outline.iter().map(|v| {
                        Circle::new((v[0] as f64, v[1] as f64), 1, BLACK.mix(0.6).filled())
                    }),
                )
                .map_err(error)?;
        }
    }
    Ok(())
}

fn dam_front<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    _detail: Detail,
) -> Drawn {
    let body = with_footer(root, results)?;
    let g = gravity(results);
    let with_front: Vec<&SolverRun> = results
        .runs
        .iter()
        .filter(|r| r.column_width.is_some() && r.records.iter().any(|s| s.front.is_some()))
        .collect();
    let largest = with_front.iter().map(|r| r.particles).max().unwrap_or(0);
    let shown: Vec<&SolverRun> = with_front
        .into_iter()
        .filter(|r| r.particles == largest)
        .take(6)
        .collect();
    let (left, right) = body.split_horizontally(body.dim_in_pixel().0 / 2);
    let panels = [
        (
            left,
            "front",
            "Surge front",
            "T = t √(2g/a)",
            "Z = front / a",
        ),
        (
            right,
            "height",
            "Column height at the wall",
            "τ = t √(g/a)",
            "H = height / 2a",
        ),
    ];
    for (area, series, title, x_desc, y_desc) in panels {
        let scale_time = |run: &SolverRun, t: f64| {
            let a = run.column_width.unwrap_or(1.0) as f64;
            if series == "front" {
                t * (2.0 * g / a).sqrt()
            } else {
                t * (g / a).sqrt()
            }
        };
        let scale_value = |run: &SolverRun, v: f64| {
            let a = run.column_width.unwrap_or(1.0) as f64;
            if series == "front" {
                v / a
            } else {
                v / (2.0 * a)
            }
        };
        let curves: Vec<(String, Vec<(f64, f64)>)> = shown
            .iter()
            .map(|run| {
                let points = run
                    .records
                    .iter()
                    .filter_map(|s| {
                        let value = if series == "front" { s.front } else { s.height }?;
                        Some((scale_time(run, s.time), scale_value(run, value)))
                    })
                    .collect();
                (run.label.clone(), points)
            })
            .collect();
        let reference = martin_moyce(series);
        let x_high = axis_top(
            curves
                .iter()
                .flat_map(|(_, c)| c.iter().map(|p| p.0))
                .chain(reference.iter().map(|p| p.0)),
            1.05,
            1.0,
        );
        let y_high = axis_top(
            curves
                .iter()
                .flat_map(|(_, c)| c.iter().map(|p| p.1))
                .chain(reference.iter().map(|p| p.1)),
            1.1,
            1.0,
        );
        let mut chart = ChartBuilder::on(&area)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_high.max(1.0), 0.0..y_high.max(1.0))
            .map_err(error)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(error)?;
        for (index, (label, points)) in curves.into_iter().enumerate() {
            let colour = series_colour(index);
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(error)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .draw_series(reference.iter().map(|&p| Circle::new(p, 5, BLACK.filled())))
            .map_err(error)?
            .label("Martin & Moyce (1952)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(if series == "front" {
                SeriesLabelPosition::UpperLeft
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(error)?;
    }
    Ok(())
}

/// The top of a linear axis from 0 holding `values`, padded by `pad`: non-finite values are
/// left out and the top is capped far below f64's overflow, so that a corrupt or absurd record
/// cannot make the axis infinite (which would never finish drawing).
fn axis_top(values: impl Iterator<Item = f64>, pad: f64, floor: f64) -> f64 {
    let largest = values.filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    (largest * pad).clamp(floor, 1e300)
}

macro_rules! render_both {
    ($draw:ident, $results:expr, $folder:expr, $written:expr) => {{
        let stem = stringify!($draw);
        let png = $folder.join(format!("{stem}.png"));
        let svg = $folder.join(format!("{stem}.svg"));
        let fail = |path: &Path, reason: String| Error::Io {
            path: path.display().to_string(),
            source: std::io::Error::other(reason),
        };
        // Both are drawn in memory and written through the one atomic writer, so a kill
        // while plotting never leaves a half figure nor destroys the previous one.
        let (width, height) = FIGURE_SIZE;
        let mut pixels = vec![0u8; width as usize * height as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, FIGURE_SIZE).into_drawing_area();
            $draw(&root, $results, Detail::RASTER).map_err(|e| fail(&png, e))?;
            root.present().map_err(|e| fail(&png, e.to_string()))?;
        }
        let mut encoded = std::io::Cursor::new(Vec::new());
        image::RgbImage::from_raw(width, height, pixels)
            .ok_or_else(|| fail(&png, "the figure buffer has the wrong size".into()))?
            .write_to(&mut encoded, image::ImageOutputFormat::Png)
            .map_err(|e| fail(&png, e.to_string()))?;
        crate::io::write_atomically(&png, &encoded.into_inner())?;
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, FIGURE_SIZE).into_drawing_area();
            $draw(&root, $results, Detail::VECTOR).map_err(|e| fail(&svg, e))?;
            root.present().map_err(|e| fail(&svg, e.to_string()))?;
        }
        crate::io::write_atomically(&svg, text.as_bytes())?;
        $written.push(png);
        $written.push(svg);
    }};
}

/// Draws every figure of `results` into `folder`, PNG and SVG; returns the files written.
pub fn draw_all(results: &RunResults, folder: &Path) -> Result<Vec<PathBuf>, Error> {
    register_font();
    std::fs::create_dir_all(folder).map_err(|source| Error::Io {
        path: folder.display().to_string(),
        source,
    })?;
    let mut written = Vec::new();
    render_both!(time_per_step, results, folder, written);
    render_both!(reorder_cost, results, folder, written);
    render_both!(visits, results, folder, written);
    render_both!(dam, results, folder, written);
    render_both!(dam_front, results, folder, written);
    render_both!(parameters, results, folder, written);
    Ok(written)
}

#[cfg(test)]
mod tests {
    #[test]
    fn martin_moyce_data_is_embedded() {
        assert_eq!(super::martin_moyce("front").len(), 15);
        assert_eq!(super::martin_moyce("height").len(), 17);
    }
}
