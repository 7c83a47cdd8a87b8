//! Figures from a results file alone (`neighbench plot results.json` redraws them without
//! rerunning): time per step against particle count (Fig. 4, bottom left), the cost of a
//! re-ordering against particle count, max node visits
//! against simulated time per re-ordering strategy (Fig. 4, bottom right), the breaking dam
//! at several times coloured by speed (Fig. 4, top), and the dam's surge front and column
//! height against Martin & Moyce (1952), and what each swept finder parameter buys. Each is
//! written as PNG and SVG (or, in the paper style, SVG at print size) with the CSV of its
//! numbers, names the machine and the adapter, and greys and labels times from a software
//! driver; a figure with no data is not drawn. The shared look (palette, markers, ticks, the
//! legend beside the data) is in `style`. What the figures show is computed in
//! `crate::analysis`; plotting only draws it, and never writes to the results file.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::analysis::{gravity, martin_moyce};
use crate::error::Error;
use crate::results::{RunResults, SolverRun};

mod pdf;
mod style;
use style::SeriesStyle;

/// DejaVu Sans, the figures' one font: registered with plotters for PNG and SVG layout, and
/// drawn as glyph outlines into the PDFs.
static FONT: &[u8] = include_bytes!("DejaVuSans.ttf");

/// Pixel size of every figure.
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// The figures `draw_all` writes, by file stem.
pub const FIGURES: [&str; 7] = [
    "time_per_step",
    "reorder_cost",
    "visits",
    "dam",
    "dam_front",
    "parameters",
    "fig4",
];

/// The pixel size of figure `stem`: the composite Fig. 4 is larger than the others, which
/// are [`FIGURE_SIZE`].
pub fn figure_size(stem: &str) -> (u32, u32) {
    if stem == "fig4" {
        (1800, 1350)
    } else {
        FIGURE_SIZE
    }
}

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

type Drawn = Result<(), String>;

fn error<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Clears `root` and splits off a footer naming the machine (left out in the paper style,
/// whose caption goes in the paper's text); returns the area above it.
fn with_footer<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Result<DrawingArea<DB, Shift>, String> {
    root.fill(&WHITE).map_err(error)?;
    if !detail.footer {
        return Ok(root.clone());
    }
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

/// A particle count in binary units: 4096 → "4k", 1048576 → "1M"; other counts as they are.
pub fn binary_count(count: f64) -> String {
    let whole = count.round() as u64;
    match whole {
        w if w >= 1 << 20 && w % (1 << 20) == 0 => format!("{}M", w >> 20),
        w if w >= 1 << 10 && w % (1 << 10) == 0 => format!("{}k", w >> 10),
        w => w.to_string(),
    }
}

/// The numbers behind a figure, written beside it as CSV for those who draw their own.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<&'static str>,
    /// One row per point, as text.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    fn new(header: &[&'static str]) -> Self {
        Self {
            header: header.to_vec(),
            rows: Vec::new(),
        }
    }

    /// The table as CSV, fields with commas or quotes quoted.
    pub fn to_csv(&self) -> String {
        let field = |text: &str| {
            if text.contains([',', '"', '\n']) {
                format!("\"{}\"", text.replace('"', "\"\""))
            } else {
                text.to_string()
            }
        };
        let mut out = self.header.join(",");
        out.push('\n');
        for row in &self.rows {
            out.push_str(&row.iter().map(|f| field(f)).collect::<Vec<_>>().join(","));
            out.push('\n');
        }
        out
    }
}

/// True where a run's times come from a software driver: a GPU finder on a CPU adapter.
fn on_software_driver(results: &RunResults, run: &SolverRun) -> bool {
    run.device == "gpu" && results.machine.software_adapter
}

/// One line of a figure against the particle count: a run label's medians and quartiles.
struct ParticleSeries {
    label: String,
    finder: String,
    software: bool,
    /// (particles, q1, median, q3), ascending in particles.
    points: Vec<(f64, [f64; 3])>,
}

/// A quantity per run plotted against the particle count: its quartiles over the run's
/// timed steps.
type RunQuartiles = fn(&SolverRun) -> Option<[f64; 3]>;

/// The median ms per step, and its quartiles.
fn step_time(run: &SolverRun) -> Option<[f64; 3]> {
    crate::analysis::phase_quartiles(&run.records, |p| Some(p.total))
}

/// The median ms of the steps that re-order, and their quartiles.
fn reorder_time(run: &SolverRun) -> Option<[f64; 3]> {
    crate::analysis::phase_quartiles(&run.records, |p| p.reorder.filter(|&ms| ms > 0.0))
}

/// Every run label's line of `value` against the particle count; values a logarithmic axis
/// cannot hold (zero, negative, not finite) are left out.
fn particle_series(results: &RunResults, value: RunQuartiles) -> Vec<ParticleSeries> {
    let drawable = |q: &[f64; 3]| q.iter().all(|v| v.is_finite() && *v > 0.0);
    let runs: Vec<(&SolverRun, [f64; 3])> = results
        .runs
        .iter()
        .filter_map(|r| value(r).filter(drawable).map(|q| (r, q)))
        .collect();
    let only: Vec<&SolverRun> = runs.iter().map(|(r, _)| *r).collect();
    labels_by(&only, |r| r.label.clone())
        .into_iter()
        .map(|label| {
            let mine: Vec<&(&SolverRun, [f64; 3])> =
                runs.iter().filter(|(r, _)| r.label == label).collect();
            let mut points: Vec<(f64, [f64; 3])> =
                mine.iter().map(|(r, q)| (r.particles as f64, *q)).collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            ParticleSeries {
                finder: mine[0].0.finder.clone(),
                software: on_software_driver(results, mine[0].0),
                label,
                points,
            }
        })
        .collect()
}

/// The table of a figure against the particle count.
fn particle_table(series: &[ParticleSeries], quantity: &'static str) -> Table {
    let mut table = Table::new(&[
        "label",
        "finder",
        "particles",
        quantity,
        "q1_ms",
        "q3_ms",
        "software_driver",
    ]);
    for line in series {
        for (particles, [q1, median, q3]) in &line.points {
            table.rows.push(vec![
                line.label.clone(),
                line.finder.clone(),
                particles.to_string(),
                median.to_string(),
                q1.to_string(),
                q3.to_string(),
                line.software.to_string(),
            ]);
        }
    }
    table
}

fn time_per_step_table(results: &RunResults) -> Table {
    particle_table(&particle_series(results, step_time), "median_ms")
}

fn reorder_cost_table(results: &RunResults) -> Table {
    particle_table(&particle_series(results, reorder_time), "median_ms")
}

fn time_per_step<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    against_particles(
        root,
        results,
        detail,
        (
            "Time per step against particle count",
            "ms per step (median, IQR band)",
        ),
        step_time,
    )
}

/// What a re-ordering costs: the median time of the steps that re-order (host side
/// included), per strategy and frequency, against the particle count.
fn reorder_cost<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    against_particles(
        root,
        results,
        detail,
        (
            "Re-ordering cost against particle count",
            "ms per re-ordering (median, IQR band)",
        ),
        reorder_time,
    )
}

/// Splits `body` into the chart's area and a legend beside it, as wide as `labels` need.
fn beside_legend<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    labels: &[&str],
    font: u32,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let width = body.dim_in_pixel().0;
    let legend = style::legend_width(labels, font).min(width / 2);
    body.split_horizontally(width - legend)
}

/// One line per run label of `value` against the particle count, both axes logarithmic and
/// ticked at powers of two (particles) and ten (ms), with the interquartile band around each
/// median; `(title, y_desc)` name the figure and its y axis.
fn against_particles<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
    (title, y_desc): (&str, &str),
    value: RunQuartiles,
) -> Drawn {
    let body = with_footer(root, results, detail)?;
    let series = particle_series(results, value);
    let styles: Vec<SeriesStyle> = series
        .iter()
        .enumerate()
        .map(|(k, s)| SeriesStyle::nth(k, &shown_label(&s.label), s.software))
        .collect();
    let labels: Vec<&str> = styles.iter().map(|s| s.label.as_str()).collect();
    let (chart_area, legend_area) = beside_legend(&body, &labels, detail.font(14));
    let (x_low, x_high, y_low, y_high) = log_ranges(&series);
    let mut builder = ChartBuilder::on(&chart_area);
    if detail.titles {
        builder.caption(title, ("sans-serif", detail.font(26)));
    }
    let mut chart = builder
        .margin(detail.font(20))
        .x_label_area_size(detail.font(55))
        .y_label_area_size(detail.font(80))
        .build_cartesian_2d(
            (x_low..x_high)
                .log_scale()
                .with_key_points(style::powers_of_two_between(x_low, x_high)),
            (y_low..y_high)
                .log_scale()
                .with_key_points(style::powers_of_ten_between(y_low, y_high)),
        )
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|x| binary_count(*x))
        .y_label_formatter(&|y| style::tick_label(*y))
        .x_desc("particles")
        .y_desc(y_desc)
        .label_style(("sans-serif", detail.font(16)))
        .draw()
        .map_err(error)?;
    for (line, style) in series.iter().zip(&styles) {
        let medians: Vec<(f64, f64)> = line.points.iter().map(|(x, q)| (*x, q[1])).collect();
        // The interquartile band: q1 rising, q3 falling back.
        let band: Vec<(f64, f64)> = line
            .points
            .iter()
            .map(|(x, q)| (*x, q[0]))
            .chain(line.points.iter().rev().map(|(x, q)| (*x, q[2])))
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                style.colour.mix(0.18).filled(),
            )))
            .map_err(error)?;
        // A lone point's spread is a bar.
        chart
            .draw_series(line.points.iter().map(|(x, q)| {
                PathElement::new(vec![(*x, q[0]), (*x, q[2])], style.colour.stroke_width(1))
            }))
            .map_err(error)?;
        draw_line(&mut chart, medians.clone(), style)?;
        style::draw_markers(
            &mut chart,
            &medians,
            style.marker,
            style.colour,
            detail.font(9) as i32,
        )?;
    }
    style::draw_legend(&legend_area, &styles, None, detail.font(14))
}

/// The padded logarithmic ranges (particles, then the quartiles) that hold every point of
/// `series`: never reaching infinity or zero, where plotters would never finish an axis.
fn log_ranges(series: &[ParticleSeries]) -> (f64, f64, f64, f64) {
    if series.is_empty() {
        return (1.0, 10.0, 1.0, 10.0);
    }
    let all = series.iter().flat_map(|s| s.points.iter());
    let (x_low, x_high) = all.clone().fold((f64::MAX, f64::MIN), |(a, b), (x, _)| {
        (a.min(*x), b.max(*x))
    });
    let (y_low, y_high) = all.fold((f64::MAX, f64::MIN), |(a, b), (_, q)| {
        (a.min(q[0]), b.max(q[2]))
    });
    (
        x_low / 1.5,
        x_high * 1.5,
        (y_low / 1.5).max(1e-300),
        (y_high * 1.5).min(1e300),
    )
}

/// Draws `points` as `style`'s line: solid, or dashed for a software-driver series.
fn draw_line<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: Vec<(X::ValueType, Y::ValueType)>,
    style: &SeriesStyle,
) -> Drawn
where
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
    X::ValueType: Clone + 'static,
    Y::ValueType: Clone + 'static,
{
    match style.dash {
        None => chart
            .draw_series(LineSeries::new(points, style.stroke()))
            .map(|_| ())
            .map_err(error),
        Some((length, gap)) => chart
            .draw_series(DashedLineSeries::new(points, length, gap, style.stroke()))
            .map(|_| ())
            .map_err(error),
    }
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

/// One line of the parameters figure: a finder at one size, median ms per step (with
/// quartiles) against one parameter's values, and the finder's rebuilds where it counts them.
struct ParameterSeries {
    label: String,
    software: bool,
    /// (value, quartiles, rebuilds), ascending in value.
    points: Vec<(f64, [f64; 3], Option<u64>)>,
}

/// Every finder-and-size line of each swept parameter, by parameter.
fn parameter_series(results: &RunResults) -> Vec<(String, Vec<ParameterSeries>)> {
    let series_of = |r: &SolverRun| format!("{} ({} particles)", r.finder, r.particles);
    swept_parameters(results)
        .into_iter()
        .map(|name| {
            let runs: Vec<(&SolverRun, f64, [f64; 3])> = results
                .runs
                .iter()
                .filter_map(|r| Some((r, *r.parameters.get(&name)?, step_time(r)?)))
                .filter(|(_, x, q)| x.is_finite() && q.iter().all(|v| v.is_finite()))
                .collect();
            let only: Vec<&SolverRun> = runs.iter().map(|(r, _, _)| *r).collect();
            let lines = labels_by(&only, series_of)
                .into_iter()
                .map(|label| {
                    let mine: Vec<&(&SolverRun, f64, [f64; 3])> = runs
                        .iter()
                        .filter(|(r, _, _)| series_of(r) == label)
                        .collect();
                    let mut points: Vec<(f64, [f64; 3], Option<u64>)> = mine
                        .iter()
                        .map(|(r, x, q)| (*x, *q, r.counters.get("rebuilds").copied()))
                        .collect();
                    points.sort_by(|a, b| a.0.total_cmp(&b.0));
                    ParameterSeries {
                        software: on_software_driver(results, mine[0].0),
                        label,
                        points,
                    }
                })
                .collect();
            (name, lines)
        })
        .collect()
}

fn parameters_table(results: &RunResults) -> Table {
    let mut table = Table::new(&[
        "parameter",
        "value",
        "series",
        "median_ms",
        "q1_ms",
        "q3_ms",
        "rebuilds",
        "software_driver",
    ]);
    for (name, lines) in parameter_series(results) {
        for line in lines {
            for (value, [q1, median, q3], rebuilds) in &line.points {
                table.rows.push(vec![
                    name.clone(),
                    value.to_string(),
                    line.label.clone(),
                    median.to_string(),
                    q1.to_string(),
                    q3.to_string(),
                    rebuilds.map_or(String::new(), |r| r.to_string()),
                    line.software.to_string(),
                ]);
            }
        }
    }
    table
}

/// What each swept parameter buys: median ms per step against its value, a line per finder
/// and size, one panel per parameter, each point labelled with the finder's counters
/// (`cpu-verlet`'s rebuilds), and one legend beside the panels.
fn parameters<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    let body = with_footer(root, results, detail)?;
    let swept = parameter_series(results);
    // One style per line label, the same in every panel.
    let mut labels: Vec<(String, bool)> = Vec::new();
    for line in swept.iter().flat_map(|(_, lines)| lines) {
        if !labels.iter().any(|(l, _)| *l == line.label) {
            labels.push((line.label.clone(), line.software));
        }
    }
    let styles: Vec<SeriesStyle> = labels
        .iter()
        .enumerate()
        .map(|(k, (label, software))| SeriesStyle::nth(k, label, *software))
        .collect();
    let names: Vec<&str> = styles.iter().map(|s| s.label.as_str()).collect();
    let (charts, legend) = beside_legend(&body, &names, detail.font(14));
    let panels = charts.split_evenly((1, swept.len().clamp(1, 4)));
    for (panel, (name, lines)) in panels.iter().zip(&swept) {
        parameter_panel(panel, name, lines, &styles, detail)?;
    }
    style::draw_legend(&legend, &styles, None, detail.font(14))
}

/// One panel of [`parameters`]: the lines of parameter `name`.
fn parameter_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    name: &str,
    lines: &[ParameterSeries],
    styles: &[SeriesStyle],
    detail: Detail,
) -> Drawn {
    let points = || lines.iter().flat_map(|l| l.points.iter());
    let x_high = axis_top(points().map(|p| p.0), 1.1, 1e-9);
    let y_high = axis_top(points().map(|p| p.1[2]), 1.25, 1e-9);
    let mut builder = ChartBuilder::on(area);
    if detail.titles {
        builder.caption(
            format!("ms per step against {name}"),
            ("sans-serif", detail.font(22)),
        );
    }
    let mut chart = builder
        .margin(detail.font(20))
        .x_label_area_size(detail.font(50))
        .y_label_area_size(detail.font(70))
        .build_cartesian_2d(0.0..x_high, 0.0..y_high)
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc("ms per step (median, IQR bars)")
        .label_style(("sans-serif", detail.font(15)))
        .draw()
        .map_err(error)?;
    for line in lines {
        let software_label = format!("{} (software driver)", line.label);
        let Some(style) = styles
            .iter()
            .find(|s| s.label == line.label || s.label == software_label)
        else {
            continue;
        };
        let medians: Vec<(f64, f64)> = line.points.iter().map(|(x, q, _)| (*x, q[1])).collect();
        chart
            .draw_series(line.points.iter().map(|(x, q, _)| {
                PathElement::new(vec![(*x, q[0]), (*x, q[2])], style.colour.stroke_width(1))
            }))
            .map_err(error)?;
        draw_line(&mut chart, medians.clone(), style)?;
        style::draw_markers(
            &mut chart,
            &medians,
            style.marker,
            style.colour,
            detail.font(9) as i32,
        )?;
        for (x, q, rebuilds) in &line.points {
            if let Some(rebuilds) = rebuilds {
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!(
                            "{rebuilds} rebuild{}",
                            if *rebuilds == 1 { "" } else { "s" }
                        ),
                        (*x, q[1]),
                        ("sans-serif", detail.font(13)).into_font(),
                    )))
                    .map_err(error)?;
            }
        }
    }
    Ok(())
}

/// The runs the visits figure shows: those with node visits, at the largest such size.
fn visit_runs(results: &RunResults) -> (usize, Vec<&SolverRun>) {
    let with_visits: Vec<&SolverRun> = results
        .runs
        .iter()
        .filter(|r| r.records.iter().any(|s| s.visits.is_some()))
        .collect();
    let largest = with_visits.iter().map(|r| r.particles).max().unwrap_or(0);
    let shown = with_visits
        .into_iter()
        .filter(|r| r.particles == largest)
        .collect();
    (largest, shown)
}

fn visits_table(results: &RunResults) -> Table {
    let mut table = Table::new(&[
        "label",
        "finder",
        "particles",
        "reorder",
        "time_s",
        "max_visits",
        "mean_visits",
    ]);
    for run in visit_runs(results).1 {
        for record in &run.records {
            if let Some(visits) = record.visits {
                table.rows.push(vec![
                    run.label.clone(),
                    run.finder.clone(),
                    run.particles.to_string(),
                    frequency_of(run),
                    record.time.to_string(),
                    visits.max.to_string(),
                    visits.mean.to_string(),
                ]);
            }
        }
    }
    table
}

/// The dashes that tell re-ordering frequencies apart within one strategy's colour.
const FREQUENCY_DASHES: [Option<(u32, u32)>; 4] = [None, Some((10, 6)), Some((4, 4)), Some((2, 5))];

/// The style of each run of the visits figure: a colour and marker per strategy (finder), a
/// dash per re-ordering frequency. Visits are counts, the same on any driver: no series is
/// greyed here.
fn visit_styles(shown: &[&SolverRun]) -> Vec<SeriesStyle> {
    let strategies = labels_by(shown, |r| r.finder.clone());
    let frequencies = labels_by(shown, frequency_of);
    shown
        .iter()
        .map(|run| {
            let strategy = strategies
                .iter()
                .position(|s| *s == run.finder)
                .unwrap_or(0);
            let mut style = SeriesStyle::nth(strategy, &shown_label(&run.label), false);
            let frequency = frequencies
                .iter()
                .position(|f| *f == frequency_of(run))
                .unwrap_or(0);
            style.dash = FREQUENCY_DASHES[frequency.min(FREQUENCY_DASHES.len() - 1)];
            style
        })
        .collect()
}

fn visits<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    let body = with_footer(root, results, detail)?;
    let (largest, shown) = visit_runs(results);
    // One colour and marker per strategy (finder), one dash per re-ordering frequency, so
    // that thirteen series read at a glance.
    let styles = visit_styles(&shown);
    let labels: Vec<&str> = styles.iter().map(|s| s.label.as_str()).collect();
    let (chart_area, legend) = beside_legend(&body, &labels, detail.font(14));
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
    let mut builder = ChartBuilder::on(&chart_area);
    if detail.titles {
        builder.caption(
            format!("Max node visits per query ({largest} particles)"),
            ("sans-serif", detail.font(26)),
        );
    }
    let mut chart = builder
        .margin(detail.font(20))
        .x_label_area_size(detail.font(55))
        .y_label_area_size(detail.font(80))
        .build_cartesian_2d(0.0..t_high, 0.0..v_high)
        .map_err(error)?;
    chart
        .configure_mesh()
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("simulated time (s)")
        .y_desc("max nodes visited by one query")
        .label_style(("sans-serif", detail.font(16)))
        .draw()
        .map_err(error)?;
    for (run, style) in shown.iter().zip(&styles) {
        let series: Vec<(f64, f64)> = run
            .records
            .iter()
            .filter_map(|s| s.visits.map(|v| (s.time, v.max as f64)))
            .collect();
        // Ten markers a line: enough to tell the shapes apart, not so many as to hide it.
        let every = series.len().div_ceil(10).max(1);
        let marked: Vec<(f64, f64)> = series.iter().step_by(every).copied().collect();
        style::draw_markers(
            &mut chart,
            &marked,
            style.marker,
            style.colour,
            detail.font(9) as i32,
        )?;
        draw_line(&mut chart, series, style)?;
    }
    style::draw_legend(&legend, &styles, None, detail.font(14))
}

/// A run's label as a figure's legend shows it: a re-ordering at every step says so, where
/// the label (kept as results files have it, so that `compare` lines up runs) says
/// "every 0 s".
fn shown_label(label: &str) -> String {
    label.replace("every 0 s", "every step")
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
        .map_or("never".to_string(), |r| {
            if r.every == 0.0 {
                "every step".to_string()
            } else {
                format!("every {} s", r.every)
            }
        })
}

/// How a figure is drawn: a raster carries every snapshot point, a vector file a sample, so
/// that SVGs stay small (no committed figure over 1 MB); the paper style leaves out titles
/// and footers (the caption goes in the paper) and scales the type to its printed width.
#[derive(Debug, Clone, Copy)]
pub struct Detail {
    /// The most scatter points one panel draws.
    scatter_points: usize,
    /// Titles drawn.
    titles: bool,
    /// The machine footer drawn (a panel of a composite leaves it to the whole).
    footer: bool,
    /// Type and margins, relative to the screen figures'.
    font_scale: f64,
}

impl Detail {
    const RASTER: Self = Self {
        scatter_points: usize::MAX,
        titles: true,
        footer: true,
        font_scale: 1.0,
    };
    const VECTOR: Self = Self {
        scatter_points: 2500,
        titles: true,
        footer: true,
        font_scale: 1.0,
    };

    /// `base` pixels of type or margin, scaled.
    fn font(&self, base: u32) -> u32 {
        ((base as f64 * self.font_scale).round() as u32).max(1)
    }
}

/// Blue (slow) to red (fast).
fn speed_colour(fraction: f64) -> HSLColor {
    HSLColor(0.66 * (1.0 - fraction.clamp(0.0, 1.0)), 0.9, 0.45)
}

fn dam_table(results: &RunResults) -> Table {
    let mut table = Table::new(&["label", "time_s", "x_m", "y_m", "speed_m_per_s"]);
    for snapshot in &results.snapshots {
        for ((x, y), speed) in snapshot.x.iter().zip(&snapshot.y).zip(&snapshot.speed) {
            table.rows.push(vec![
                snapshot.label.clone(),
                snapshot.time.to_string(),
                x.to_string(),
                y.to_string(),
                speed.to_string(),
            ]);
        }
    }
    table
}

/// The speed at the top of the dam's colour scale: the 99th percentile, so that a few
/// splashes do not wash out the rest.
fn fastest_shown(results: &RunResults) -> f64 {
    let mut speeds: Vec<f32> = results
        .snapshots
        .iter()
        .flat_map(|s| s.speed.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    speeds.sort_by(f32::total_cmp);
    speeds
        .get(speeds.len().saturating_sub(1) * 99 / 100)
        .copied()
        .unwrap_or(1.0)
        .max(1e-6) as f64
}

/// What the snapshots show, for the snapshot figure's title: "Breaking dam" for a dam break,
/// "Particles" for any other scene (a uniform box, the user's own points).
fn scene_title(results: &RunResults) -> &'static str {
    if results.config["scene"]["kind"] == "dam_break" {
        "Breaking dam"
    } else {
        "Particles"
    }
}

/// The breaking dam (or the scene) at each snapshot, particles coloured by speed, with axes in
/// metres and a colour bar in m/s.
fn dam<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    let body = with_footer(root, results, detail)?;
    let snapshots = &results.snapshots;
    let label = snapshots
        .first()
        .map(|s| s.label.clone())
        .unwrap_or_default();
    let panels_area = if detail.titles {
        let (title_area, panels_area) = body.split_vertically(50);
        title_area
            .draw(&Text::new(
                format!("{} coloured by speed ({label})", scene_title(results)),
                (20, 12),
                ("sans-serif", detail.font(26)).into_font(),
            ))
            .map_err(error)?;
        panels_area
    } else {
        body
    };
    let fastest = fastest_shown(results);
    let width = panels_area.dim_in_pixel().0;
    let (panels_area, bar_area) = panels_area.split_horizontally(width - detail.font(110));
    colour_bar(&bar_area, fastest, detail)?;
    // Two columns, or one row where the area is wide (a panel of Fig. 4).
    let (panels_width, panels_height) = panels_area.dim_in_pixel();
    let columns = if panels_width > 2 * panels_height {
        snapshots.len().clamp(1, 4)
    } else {
        snapshots.len().clamp(1, 2)
    };
    let rows = snapshots.len().div_ceil(columns);
    let panels = panels_area.split_evenly((rows, columns));
    for (index, (snapshot, panel)) in snapshots.iter().zip(panels.iter()).enumerate() {
        let outline = results.obstacle_outlines.get(index).map(Vec::as_slice);
        dam_panel(panel, snapshot, outline, fastest, detail)?;
    }
    Ok(())
}

/// One snapshot of the dam: its particles coloured by speed, with the obstacles' outline.
fn dam_panel<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    snapshot: &crate::results::Snapshot,
    outline: Option<&[[f32; 2]]>,
    fastest: f64,
    detail: Detail,
) -> Drawn {
    let mut chart = ChartBuilder::on(panel)
        .caption(
            format!("t = {:.3} s", snapshot.time),
            ("sans-serif", detail.font(18)),
        )
        .margin(detail.font(10))
        .x_label_area_size(detail.font(40))
        .y_label_area_size(detail.font(55))
        .build_cartesian_2d(0.0..snapshot.tank[0] as f64, 0.0..snapshot.tank[1] as f64)
        .map_err(error)?;
    chart
        .configure_mesh()
        .label_style(("sans-serif", detail.font(12)))
        .x_labels(5)
        .y_labels(5)
        .x_desc("x (m)")
        .y_desc("y (m)")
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
    if let Some(outline) = outline {
        chart
            .draw_series(
                outline
                    .iter()
                    .map(|v| Circle::new((v[0] as f64, v[1] as f64), 1, BLACK.mix(0.6).filled())),
            )
            .map_err(error)?;
    }
    Ok(())
}

/// The dam's colour scale: speed from 0 to `fastest` m/s, bottom to top.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fastest: f64,
    detail: Detail,
) -> Drawn {
    let mut chart = ChartBuilder::on(area)
        .caption("speed (m/s)", ("sans-serif", detail.font(14)))
        .margin_top(detail.font(20))
        .margin_bottom(detail.font(40))
        .margin_right(detail.font(10))
        .y_label_area_size(detail.font(50))
        .build_cartesian_2d(0.0..1.0, 0.0..fastest)
        .map_err(error)?;
    chart
        .configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_labels(6)
        .label_style(("sans-serif", detail.font(12)))
        .draw()
        .map_err(error)?;
    const STEPS: usize = 64;
    chart
        .draw_series((0..STEPS).map(|k| {
            let (low, high) = (k as f64 / STEPS as f64, (k + 1) as f64 / STEPS as f64);
            Rectangle::new(
                [(0.0, low * fastest), (1.0, high * fastest)],
                speed_colour((low + high) / 2.0).filled(),
            )
        }))
        .map_err(error)?;
    Ok(())
}

/// The runs the dam-front figure shows: every run with a dam front, at the largest size.
fn front_runs(results: &RunResults) -> Vec<&SolverRun> {
    let with_front: Vec<&SolverRun> = results
        .runs
        .iter()
        .filter(|r| r.column_width.is_some() && r.records.iter().any(|s| s.front.is_some()))
        .collect();
    let largest = with_front.iter().map(|r| r.particles).max().unwrap_or(0);
    with_front
        .into_iter()
        .filter(|r| r.particles == largest)
        .collect()
}

/// A dam-front panel's curve of one run, scaled as Martin & Moyce scale theirs: the front by
/// the column width a against T = t √(2g/a), the height by 2a against τ = t √(g/a).
fn dam_curve(run: &SolverRun, series: &str, g: f64) -> Vec<(f64, f64, f64, f64)> {
    let a = run.column_width.unwrap_or(1.0) as f64;
    run.records
        .iter()
        .filter_map(|s| {
            let value = if series == "front" { s.front } else { s.height }?;
            Some(if series == "front" {
                (s.time, value, s.time * (2.0 * g / a).sqrt(), value / a)
            } else {
                (s.time, value, s.time * (g / a).sqrt(), value / (2.0 * a))
            })
        })
        .collect()
}

fn dam_front_table(results: &RunResults) -> Table {
    let g = gravity(results);
    let mut table = Table::new(&[
        "label",
        "series",
        "time_s",
        "value_m",
        "scaled_time",
        "scaled_value",
    ]);
    // Martin & Moyce's dam alone is no figure: a scene with no dam front has none.
    if front_runs(results).is_empty() {
        return table;
    }
    for series in ["front", "height"] {
        for run in front_runs(results) {
            for (t, v, scaled_t, scaled_v) in dam_curve(run, series, g) {
                table.rows.push(vec![
                    run.label.clone(),
                    series.into(),
                    t.to_string(),
                    v.to_string(),
                    scaled_t.to_string(),
                    scaled_v.to_string(),
                ]);
            }
        }
        for (scaled_t, scaled_v) in martin_moyce(series) {
            table.rows.push(vec![
                "Martin & Moyce (1952)".into(),
                series.into(),
                String::new(),
                String::new(),
                scaled_t.to_string(),
                scaled_v.to_string(),
            ]);
        }
    }
    table
}

/// The surge front and the column height against Martin & Moyce's measurements, every run at
/// the largest size, with one legend beside both panels.
fn dam_front<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    let body = with_footer(root, results, detail)?;
    let g = gravity(results);
    let shown = front_runs(results);
    let styles: Vec<SeriesStyle> = shown
        .iter()
        .enumerate()
        // Positions are the same on any driver: no series is greyed here.
        .map(|(k, run)| SeriesStyle::nth(k, &shown_label(&run.label), false))
        .collect();
    const REFERENCE: &str = "Martin & Moyce (1952)";
    let mut labels: Vec<&str> = styles.iter().map(|s| s.label.as_str()).collect();
    labels.push(REFERENCE);
    let (charts, legend) = beside_legend(&body, &labels, detail.font(13));
    let (left, right) = charts.split_horizontally(charts.dim_in_pixel().0 / 2);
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
        let curves: Vec<Vec<(f64, f64)>> = shown
            .iter()
            .map(|run| {
                dam_curve(run, series, g)
                    .into_iter()
                    .map(|(_, _, x, y)| (x, y))
                    .collect()
            })
            .collect();
        let reference = martin_moyce(series);
        let everything = || curves.iter().flatten().chain(reference.iter());
        let x_high = axis_top(everything().map(|p| p.0), 1.05, 1.0);
        let y_high = axis_top(everything().map(|p| p.1), 1.1, 1.0);
        let mut builder = ChartBuilder::on(&area);
        if detail.titles {
            builder.caption(title, ("sans-serif", detail.font(22)));
        }
        let mut chart = builder
            .margin(detail.font(15))
            .x_label_area_size(detail.font(50))
            .y_label_area_size(detail.font(60))
            .build_cartesian_2d(0.0..x_high.max(1.0), 0.0..y_high.max(1.0))
            .map_err(error)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(("sans-serif", detail.font(14)))
            .draw()
            .map_err(error)?;
        for (points, style) in curves.into_iter().zip(&styles) {
            draw_line(&mut chart, points, style)?;
        }
        chart
            .draw_series(
                reference
                    .iter()
                    .map(|&p| Circle::new(p, detail.font(5), BLACK.filled())),
            )
            .map_err(error)?;
    }
    style::draw_legend(&legend, &styles, Some(REFERENCE), detail.font(13))
}

/// The top of a linear axis from 0 holding `values`, padded by `pad`: non-finite values are
/// left out and the top is capped far below f64's overflow, so that a corrupt or absurd record
/// cannot make the axis infinite (which would never finish drawing).
fn axis_top(values: impl Iterator<Item = f64>, pad: f64, floor: f64) -> f64 {
    let largest = values.filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    (largest * pad).clamp(floor, 1e300)
}

/// The numbers behind the composite Fig. 4, one table for its three panels (`panel` says
/// which; `x` and `y` are the panel's axes, `value` the dam's speed): empty unless the run
/// has all three, snapshots, times and node visits, as the paper's figure does.
fn fig4_table(results: &RunResults) -> Table {
    let mut table = Table::new(&["panel", "label", "x", "y", "value"]);
    let dam = dam_table(results);
    let times = time_per_step_table(results);
    let visits = visits_table(results);
    if dam.rows.is_empty() || times.rows.is_empty() || visits.rows.is_empty() {
        return table;
    }
    // Columns of each panel's own table: dam label,time,x,y,speed; time label,…,particles,
    // median; visits label,…,time,max.
    for row in &dam.rows {
        table.rows.push(vec![
            "dam".into(),
            format!("{} at t = {} s", row[0], row[1]),
            row[2].clone(),
            row[3].clone(),
            row[4].clone(),
        ]);
    }
    for row in &times.rows {
        table.rows.push(vec![
            "time_per_step".into(),
            row[0].clone(),
            row[2].clone(),
            row[3].clone(),
            String::new(),
        ]);
    }
    for row in &visits.rows {
        table.rows.push(vec![
            "visits".into(),
            row[0].clone(),
            row[4].clone(),
            row[5].clone(),
            String::new(),
        ]);
    }
    table
}

/// The paper's Fig. 4 in one: the breaking dam along the top, time per step against the
/// particle count bottom left, max node visits against time bottom right.
fn fig4<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    let body = with_footer(root, results, detail)?;
    let panel = Detail {
        footer: false,
        ..detail
    };
    let (width, height) = body.dim_in_pixel();
    let (top, bottom) = body.split_vertically(height * 2 / 5);
    dam(&top, results, panel)?;
    let (left, right) = bottom.split_horizontally(width / 2);
    time_per_step(&left, results, panel)?;
    visits(&right, results, panel)
}

/// How `plot` draws: the screen figures (PNG and SVG of [`FIGURE_SIZE`], titled, the machine
/// in a footer), or the paper's (`plot --style paper`): SVG and PDF, no title or footer, the
/// width a journal column takes (3.5 inches) or a page (7), type at print size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// PNG and SVG for screens and reports.
    Screen,
    /// SVG and PDF for a paper, `width_inches` wide and two thirds as tall (Fig. 4 square).
    Paper {
        /// 3.5 (one column) or 7 (the page).
        width_inches: f64,
    },
}

/// The drawing size of a paper figure, in SVG pixels (its printed size is set in inches):
/// 3 : 2, and the composite Fig. 4 square.
fn paper_size(stem: &str) -> (u32, u32) {
    if stem == "fig4" {
        (1050, 1050)
    } else {
        (1050, 700)
    }
}

/// Where a figure goes and what it takes: `(stem, table)`; the drawing is dispatched by stem.
type FigureTable = fn(&RunResults) -> Table;

/// Every figure's stem and its table, in the order of [`FIGURES`].
const TABLES: [(&str, FigureTable); 7] = [
    ("time_per_step", time_per_step_table),
    ("reorder_cost", reorder_cost_table),
    ("visits", visits_table),
    ("dam", dam_table),
    ("dam_front", dam_front_table),
    ("parameters", parameters_table),
    ("fig4", fig4_table),
];

/// Draws the figure `stem` on `root`.
fn draw_figure<DB: DrawingBackend>(
    stem: &str,
    root: &DrawingArea<DB, Shift>,
    results: &RunResults,
    detail: Detail,
) -> Drawn {
    match stem {
        "time_per_step" => time_per_step(root, results, detail),
        "reorder_cost" => reorder_cost(root, results, detail),
        "visits" => visits(root, results, detail),
        "dam" => dam(root, results, detail),
        "dam_front" => dam_front(root, results, detail),
        "parameters" => parameters(root, results, detail),
        "fig4" => fig4(root, results, detail),
        other => Err(format!("no figure is called {other}")),
    }
}

/// The figure `stem` as SVG text of `size`, drawn with `detail`.
fn svg_text(
    stem: &str,
    results: &RunResults,
    size: (u32, u32),
    detail: Detail,
) -> Result<String, String> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        draw_figure(stem, &root, results, detail)?;
        root.present().map_err(error)?;
    }
    Ok(text)
}

/// The figure `stem` as a one-page PDF, drawn at `size` pixels onto a page `width_inches`
/// wide.
fn pdf_bytes(
    stem: &str,
    results: &RunResults,
    size: (u32, u32),
    detail: Detail,
    width_inches: f64,
) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    {
        let backend = pdf::PdfBackend::with_buffer(&mut bytes, size, width_inches * 72.0, FONT)?;
        let root = backend.into_drawing_area();
        draw_figure(stem, &root, results, detail)?;
        root.present().map_err(error)?;
    }
    Ok(bytes)
}

/// The figure `stem` as PNG bytes of its [`figure_size`].
fn png_bytes(stem: &str, results: &RunResults) -> Result<Vec<u8>, String> {
    let (width, height) = figure_size(stem);
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        draw_figure(stem, &root, results, Detail::RASTER)?;
        root.present().map_err(error)?;
    }
    let mut encoded = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_raw(width, height, pixels)
        .ok_or("the figure buffer has the wrong size")?
        .write_to(&mut encoded, image::ImageOutputFormat::Png)
        .map_err(error)?;
    Ok(encoded.into_inner())
}

/// Draws every figure of `results` that has something to show into `folder`, PNG and SVG,
/// each with the CSV of its numbers; returns the files written. A figure without data (no
/// re-ordering, no snapshots, no swept parameter) is not drawn.
pub fn draw_all(results: &RunResults, folder: &Path) -> Result<Vec<PathBuf>, Error> {
    draw_all_styled(results, folder, Style::Screen)
}

/// What [`redraw`] wrote and removed.
#[derive(Debug, Clone, Default)]
pub struct Redrawn {
    /// Every figure and CSV drawn.
    pub figures: Vec<PathBuf>,
    /// Figures of an earlier drawing that have no data now, removed.
    pub removed: Vec<PathBuf>,
}

/// `neighbench plot`: redraws every figure of the results file `results` beside it in
/// `style`, records them in the folder's manifest, and removes a figure an earlier drawing
/// made that has no data now (an empty figure of an older neighbench), where neighbench wrote
/// it and nobody has changed it since.
pub fn redraw(results: &Path, style: Style) -> Result<Redrawn, Error> {
    let loaded = RunResults::load(results)?;
    let folder = results
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let figures = draw_all_styled(&loaded, folder, style)?;
    let mut written = figures.clone();
    written.push(results.to_path_buf());
    crate::io::record_in_manifest(folder, &written)?;
    let extensions: &[&str] = match style {
        Style::Screen => &["png", "svg", "csv"],
        Style::Paper { .. } => &["paper.svg", "paper.pdf", "csv"],
    };
    let stale: Vec<PathBuf> = FIGURES
        .iter()
        .flat_map(|stem| {
            extensions
                .iter()
                .map(move |e| folder.join(format!("{stem}.{e}")))
        })
        .filter(|file| !written.contains(file))
        .collect();
    let removed = crate::io::remove_recorded(folder, &stale)?;
    Ok(Redrawn { figures, removed })
}

/// [`draw_all`] in `style`: the paper style writes `STEM.paper.svg`, `STEM.paper.pdf` and the
/// CSVs.
pub fn draw_all_styled(
    results: &RunResults,
    folder: &Path,
    style: Style,
) -> Result<Vec<PathBuf>, Error> {
    register_font();
    std::fs::create_dir_all(folder).map_err(|source| Error::Io {
        path: folder.display().to_string(),
        source,
    })?;
    let fail = |path: &Path, reason: String| Error::Io {
        path: path.display().to_string(),
        source: std::io::Error::other(reason),
    };
    let mut written = Vec::new();
    for (stem, table) in TABLES {
        let table = table(results);
        if table.rows.is_empty() {
            continue;
        }
        // Every file is drawn in memory and written through the one atomic writer, so a kill
        // while plotting never leaves a half figure nor destroys the previous one.
        let csv = folder.join(format!("{stem}.csv"));
        crate::io::write_atomically(&csv, table.to_csv().as_bytes())?;
        written.push(csv);
        match style {
            Style::Screen => {
                let png = folder.join(format!("{stem}.png"));
                let bytes = png_bytes(stem, results).map_err(|e| fail(&png, e))?;
                crate::io::write_atomically(&png, &bytes)?;
                written.push(png);
                let svg = folder.join(format!("{stem}.svg"));
                let text = svg_text(stem, results, figure_size(stem), Detail::VECTOR)
                    .map_err(|e| fail(&svg, e))?;
                crate::io::write_atomically(&svg, text.as_bytes())?;
                written.push(svg);
            }
            Style::Paper { width_inches } => {
                let svg = folder.join(format!("{stem}.paper.svg"));
                let size = paper_size(stem);
                let pixels_per_inch = size.0 as f64 / width_inches;
                let detail = Detail {
                    titles: false,
                    footer: false,
                    // 150 pixels an inch is the screen figures' type at print size.
                    font_scale: pixels_per_inch / 150.0,
                    ..Detail::VECTOR
                };
                let text = svg_text(stem, results, size, detail).map_err(|e| fail(&svg, e))?;
                let (w, h) = size;
                let text = text.replacen(
                    &format!("width=\"{w}\" height=\"{h}\""),
                    &format!(
                        "width=\"{width_inches}in\" height=\"{:.3}in\"",
                        width_inches * h as f64 / w as f64
                    ),
                    1,
                );
                crate::io::write_atomically(&svg, text.as_bytes())?;
                written.push(svg);
                let pdf = folder.join(format!("{stem}.paper.pdf"));
                let bytes = pdf_bytes(stem, results, size, detail, width_inches)
                    .map_err(|e| fail(&pdf, e))?;
                crate::io::write_atomically(&pdf, &bytes)?;
                written.push(pdf);
            }
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn martin_moyce_data_is_embedded() {
        assert_eq!(super::martin_moyce("front").len(), 15);
        assert_eq!(super::martin_moyce("height").len(), 17);
    }

    /// Every text an SVG draws, in order.
    fn svg_texts(svg: &str) -> Vec<String> {
        svg.split("</text>")
            .filter_map(|chunk| {
                chunk
                    .rsplit_once('>')
                    .map(|(_, text)| text.trim().to_string())
            })
            .collect()
    }

    /// The committed reference run of the default config: CPU finders and GPU finders on the
    /// software driver, three sizes, no swept parameter.
    fn default_reference() -> RunResults {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/default/results.json");
        RunResults::load(&path).unwrap()
    }

    #[test]
    fn time_per_step_ticks_are_powers_with_integer_labels_each_once() {
        let results = default_reference();
        register_font();
        let svg = svg_text("time_per_step", &results, FIGURE_SIZE, Detail::VECTOR).unwrap();
        let texts = svg_texts(&svg);
        for tick in ["1", "10", "100", "2k", "4k", "8k"] {
            let count = texts.iter().filter(|t| *t == tick).count();
            assert_eq!(count, 1, "tick {tick} drawn {count} times: {texts:?}");
        }
        assert!(
            !texts.iter().any(|t| t.ends_with(".0")),
            "a tick reads like 10000.0: {texts:?}"
        );
        // Software-driver series are labelled so, CPU ones are not.
        assert!(
            texts.contains(&"gpu-grid (software driver)".to_string()),
            "{texts:?}"
        );
        assert!(texts.contains(&"cpu-grid".to_string()), "{texts:?}");
        assert!(svg.contains("#969696"), "software series are drawn grey");
    }

    #[test]
    fn a_scene_that_is_no_dam_break_has_no_dam_front_figure_and_its_own_title() {
        let dam = default_reference();
        register_font();
        let title = |results: &RunResults| {
            let svg = svg_text("dam", results, FIGURE_SIZE, Detail::VECTOR).unwrap();
            svg_texts(&svg)
                .into_iter()
                .find(|t| t.contains("coloured by speed"))
        };
        assert!(
            title(&dam)
                .unwrap()
                .starts_with("Breaking dam coloured by speed")
        );
        assert!(!dam_front_table(&dam).rows.is_empty());
        // The same run as the user's own points: no column, so no front was recorded.
        let mut own = dam.clone();
        own.config["scene"] =
            serde_json::json!({"kind": "points_file", "path": "block.csv", "support_radius": 0.02});
        for run in &mut own.runs {
            run.column_width = None;
            for record in &mut run.records {
                (record.front, record.height) = (None, None);
            }
        }
        assert!(
            title(&own)
                .unwrap()
                .starts_with("Particles coloured by speed")
        );
        assert!(
            dam_front_table(&own).rows.is_empty(),
            "Martin & Moyce alone is no figure"
        );
        let folder =
            std::env::temp_dir().join(format!("neighbench-plot-own-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        let written = draw_all(&own, &folder).unwrap();
        assert!(
            !written
                .iter()
                .any(|p| p.to_string_lossy().contains("dam_front")),
            "{written:?}"
        );
        assert!(
            written.iter().any(|p| p.ends_with("dam.png")),
            "{written:?}"
        );
        let _ = std::fs::remove_dir_all(&folder);
    }

    #[test]
    fn every_figure_with_data_has_its_csv_and_no_empty_figure_is_drawn() {
        let results = default_reference();
        let folder = std::env::temp_dir().join(format!("neighbench-plot-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        let written = draw_all(&results, &folder).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        for stem in [
            "time_per_step",
            "reorder_cost",
            "visits",
            "dam",
            "dam_front",
        ] {
            for extension in ["png", "svg", "csv"] {
                let name = format!("{stem}.{extension}");
                assert!(names.contains(&name), "{name} missing from {names:?}");
            }
        }
        assert!(
            names.iter().any(|n| n == "parameters.png"),
            "the default config sweeps cpu-verlet's skin: {names:?}"
        );
        // Without the finders it sweeps (cpu-verlet's skin, PCA's lag) no finder parameter
        // is swept, and no parameters figure is drawn.
        let mut unswept = results.clone();
        unswept
            .runs
            .retain(|run| !["cpu-verlet", "gpu-quadtree-pca"].contains(&run.finder.as_str()));
        let bare = folder.join("unswept");
        let drawn = draw_all(&unswept, &bare).unwrap();
        assert!(
            !drawn.iter().any(|p| p
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("parameters")),
            "no parameter was swept, so no parameters figure: {drawn:?}"
        );
        let csv = std::fs::read_to_string(folder.join("time_per_step.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("label,finder,particles,median_ms,q1_ms,q3_ms,software_driver")
        );
        let timed = results
            .runs
            .iter()
            .filter(|r| r.summary.median_ms.is_some())
            .count();
        assert_eq!(lines.count(), timed, "one row per timed run");
        let cpu_grid = results.runs.iter().find(|r| r.label == "cpu-grid").unwrap();
        let row = format!(
            "cpu-grid,cpu-grid,{},{},",
            cpu_grid.particles,
            cpu_grid.summary.median_ms.unwrap()
        );
        assert!(csv.contains(&row), "{row} not in {csv}");
        let dam = std::fs::read_to_string(folder.join("dam.csv")).unwrap();
        let points: usize = results.snapshots.iter().map(|s| s.x.len()).sum();
        assert_eq!(dam.lines().count(), points + 1);
        // The paper style: SVG in inches, no title.
        let paper = draw_all_styled(&results, &folder, Style::Paper { width_inches: 3.5 }).unwrap();
        let svg = std::fs::read_to_string(folder.join("time_per_step.paper.svg")).unwrap();
        assert!(
            svg.starts_with("<svg width=\"3.5in\" height=\"2.333in\""),
            "{}",
            &svg[..80]
        );
        assert!(!svg_texts(&svg).iter().any(|t| t.contains("Time per step")));
        assert!(
            paper
                .iter()
                .all(|p| p.extension().is_none_or(|e| e != "png"))
        );
        // Beside every paper SVG, its PDF at the same printed size (72 points an inch).
        for svg in paper
            .iter()
            .filter(|p| p.to_string_lossy().ends_with(".paper.svg"))
        {
            let pdf = svg.with_extension("pdf");
            assert!(paper.contains(&pdf), "{} has no PDF", svg.display());
            let bytes = std::fs::read(&pdf).unwrap();
            assert!(bytes.starts_with(b"%PDF-1.4") && bytes.ends_with(b"%%EOF\n"));
            let square = pdf.to_string_lossy().contains("fig4");
            let media = if square {
                "[0 0 252 252]"
            } else {
                "[0 0 252 168]"
            };
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.contains(media), "{}: {media}", pdf.display());
        }
        let _ = std::fs::remove_dir_all(&folder);
    }

    #[test]
    fn a_reordering_at_every_step_is_shown_as_such() {
        assert_eq!(
            shown_label("gpu-quadtree-swap every 0 s"),
            "gpu-quadtree-swap every step"
        );
        assert_eq!(
            shown_label("gpu-quadtree-swap every 0.25 s"),
            "gpu-quadtree-swap every 0.25 s"
        );
    }
}
