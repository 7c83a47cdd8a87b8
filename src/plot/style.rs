//! The look every figure shares, so that a figure reads the same in a paper as on a screen: a
//! colour-blind-safe palette (Okabe & Ito 2008) with a marker shape per series, so that many
//! series stay apart in grey print too; series from a software driver greyed, dashed and
//! labelled as such; logarithmic ticks at powers of two or ten with integer labels, each drawn
//! once; and a legend drawn beside the data, never over it. `plot::mod` builds each figure's
//! series and draws them through these.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::prelude::*;

/// Okabe & Ito's eight colours, yellow last (it is faint on white).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(230, 159, 0),   // orange
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(0, 0, 0),       // black
    RGBColor(240, 228, 66),  // yellow
];

/// The grey of series that ran on a software driver.
const SOFTWARE_GREY: RGBColor = RGBColor(150, 150, 150);

/// How a series' points are marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// A filled circle.
    Circle,
    /// A filled triangle, point up.
    Triangle,
    /// A filled square.
    Square,
    /// A filled diamond.
    Diamond,
    /// An upright cross.
    Cross,
}

/// Five shapes: with eight colours, forty series are told apart by colour and shape.
const MARKERS: [Marker; 5] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Diamond,
    Marker::Cross,
];

/// The dash of a software-driver series.
const SOFTWARE_DASH: (u32, u32) = (6, 4);

/// How one series is drawn and named.
#[derive(Debug, Clone)]
pub struct SeriesStyle {
    /// Its legend entry.
    pub label: String,
    /// Its line and marker colour.
    pub colour: RGBColor,
    /// Its marker.
    pub marker: Marker,
    /// The dash (length and gap, pixels) of a software-driver series or of a second line
    /// style of the same colour; `None` for a solid line.
    pub dash: Option<(u32, u32)>,
}

impl SeriesStyle {
    /// The style of the `index`-th series, greyed, dashed and labelled "(software driver)"
    /// when `software` (a GPU series run on a CPU adapter: correctness only, never speed).
    pub fn nth(index: usize, label: &str, software: bool) -> Self {
        if software {
            return Self {
                label: format!("{label} (software driver)"),
                colour: SOFTWARE_GREY,
                marker: MARKERS[index % MARKERS.len()],
                dash: Some(SOFTWARE_DASH),
            };
        }
        Self {
            label: label.to_string(),
            colour: PALETTE[index % PALETTE.len()],
            marker: MARKERS[index % MARKERS.len()],
            dash: None,
        }
    }

    /// The line's style.
    pub fn stroke(&self) -> ShapeStyle {
        self.colour.stroke_width(2)
    }
}

/// Draws one marker of `kind`, `size` pixels across, at each of `points` of `chart`.
pub fn draw_markers<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: &[(X::ValueType, Y::ValueType)],
    kind: Marker,
    colour: RGBColor,
    size: i32,
) -> Result<(), String>
where
    X: Ranged,
    Y: Ranged,
    X::ValueType: Clone + 'static,
    Y::ValueType: Clone + 'static,
{
    let r = size / 2;
    let style = colour.filled();
    let at = |p: &(X::ValueType, Y::ValueType)| EmptyElement::at(p.clone());
    match kind {
        Marker::Circle => chart
            .draw_series(points.iter().map(|p| at(p) + Circle::new((0, 0), r, style)))
            .map(|_| ()),
        Marker::Triangle => chart
            .draw_series(
                points
                    .iter()
                    .map(|p| at(p) + Polygon::new(vec![(0, -r), (r, r), (-r, r)], style)),
            )
            .map(|_| ()),
        Marker::Square => chart
            .draw_series(
                points
                    .iter()
                    .map(|p| at(p) + Rectangle::new([(-r, -r), (r, r)], style)),
            )
            .map(|_| ()),
        Marker::Diamond => chart
            .draw_series(
                points
                    .iter()
                    .map(|p| at(p) + Polygon::new(vec![(0, -r), (r, 0), (0, r), (-r, 0)], style)),
            )
            .map(|_| ()),
        Marker::Cross => chart
            .draw_series(points.iter().map(|p| {
                at(p)
                    + PathElement::new(vec![(-r, 0), (r, 0)], colour.stroke_width(2))
                    + PathElement::new(vec![(0, -r), (0, r)], colour.stroke_width(2))
            }))
            .map(|_| ()),
    }
    .map_err(|e| e.to_string())
}

/// Draws one marker of `kind` at pixel `(x, y)` of `area`.
fn draw_marker_at<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: Marker,
    colour: RGBColor,
    (x, y): (i32, i32),
    size: i32,
) -> Result<(), String> {
    let r = size / 2;
    let style = colour.filled();
    let at = EmptyElement::at((x, y));
    match kind {
        Marker::Circle => area.draw(&(at + Circle::new((0, 0), r, style))),
        Marker::Triangle => area.draw(&(at + Polygon::new(vec![(0, -r), (r, r), (-r, r)], style))),
        Marker::Square => area.draw(&(at + Rectangle::new([(-r, -r), (r, r)], style))),
        Marker::Diamond => {
            area.draw(&(at + Polygon::new(vec![(0, -r), (r, 0), (0, r), (-r, 0)], style)))
        }
        Marker::Cross => area.draw(
            &(at + PathElement::new(vec![(-r, 0), (r, 0)], colour.stroke_width(2))
                + PathElement::new(vec![(0, -r), (0, r)], colour.stroke_width(2))),
        ),
    }
    .map_err(|e| e.to_string())
}

/// The width a legend of `labels` needs beside a chart, in pixels at `font` points.
pub fn legend_width(labels: &[&str], font: u32) -> u32 {
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as u32;
    (longest * font / 2 + 55).clamp(120, 520)
}

/// Draws a legend of `entries` (and `extra`: a label and a marker drawn in black, for a
/// reference such as Martin & Moyce) into `area`, top to bottom, a line sample and a marker
/// per entry; the spacing shrinks to fit many entries, and the type to fit the longest label
/// in the area's width (the inverse of [`legend_width`], for legends it had to cap).
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[SeriesStyle],
    extra: Option<&str>,
    font: u32,
) -> Result<(), String> {
    let (width, height) = area.dim_in_pixel();
    let count = entries.len() + usize::from(extra.is_some());
    if count == 0 {
        return Ok(());
    }
    let longest = entries
        .iter()
        .map(|e| e.label.chars().count())
        .chain(extra.map(|label| label.chars().count()))
        .max()
        .unwrap_or(1)
        .max(1) as u32;
    let font = font.min((width.saturating_sub(55) * 2 / longest).max(6));
    let spacing = ((height as i32 - 40) / count as i32).clamp(8, font as i32 + 8);
    let text_font = ("sans-serif", font.min(spacing as u32)).into_font();
    let error = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    for (row, entry) in entries.iter().enumerate() {
        let y = 30 + row as i32 * spacing;
        // The line sample, dashed as the series is, 33 pixels long.
        let (length, gap) = entry.dash.map_or((33, 0), |(l, g)| (l as i32, g as i32));
        let mut x = 5;
        while x < 38 {
            let end = (x + length.max(1)).min(38);
            area.draw(&PathElement::new(vec![(x, y), (end, y)], entry.stroke()))
                .map_err(error)?;
            x = end + gap;
        }
        draw_marker_at(area, entry.marker, entry.colour, (21, y), 8)?;
        area.draw(&Text::new(
            entry.label.clone(),
            (45, y - font as i32 / 2),
            text_font.clone(),
        ))
        .map_err(error)?;
    }
    if let Some(label) = extra {
        let y = 30 + entries.len() as i32 * spacing;
        area.draw(&Circle::new((21, y), 5, BLACK.filled()))
            .map_err(error)?;
        area.draw(&Text::new(
            label.to_string(),
            (45, y - font as i32 / 2),
            text_font,
        ))
        .map_err(error)?;
    }
    Ok(())
}

/// Ticks of a logarithmic axis over `[low, high]`: the powers of ten in it, with 2 and 5
/// times them where fewer than three powers fall inside; each value once, ascending.
pub fn powers_of_ten_between(low: f64, high: f64) -> Vec<f64> {
    if !(low.is_finite() && high.is_finite() && low > 0.0 && high >= low) {
        return Vec::new();
    }
    let (first, last) = (low.log10().floor() as i32, high.log10().ceil() as i32);
    let powers: Vec<f64> = (first..=last)
        .map(|k| 10f64.powi(k))
        .filter(|&p| p >= low && p <= high)
        .collect();
    let mut ticks = if powers.len() >= 3 {
        powers
    } else {
        (first..=last)
            .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
            .filter(|&p| p >= low && p <= high)
            .collect()
    };
    ticks.dedup();
    ticks
}

/// Powers of two between `low` and `high`, every second one when there are many (4k, 16k,
/// 64k, …), for the particle axis.
pub fn powers_of_two_between(low: f64, high: f64) -> Vec<f64> {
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

/// A tick of a logarithmic axis as a paper prints it: whole numbers without a decimal point
/// (`10`, not `10.0`; `10000`, not `10000.0`), fractions with the digits they need (`0.02`).
pub fn tick_label(value: f64) -> String {
    if value >= 1.0 && value.fract() == 0.0 && value < 1e15 {
        format!("{}", value as u64)
    } else if value >= 1.0 {
        format!("{value:.1}")
    } else {
        // The shortest text that reads back as the value: 0.1, 0.02, 0.005.
        format!("{}", (value * 1e12).round() / 1e12)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_are_powers_once_each_with_integer_labels() {
        let ticks = powers_of_ten_between(0.05, 20_000.0);
        assert_eq!(ticks, [0.1, 1.0, 10.0, 100.0, 1000.0, 10_000.0]);
        let labels: Vec<String> = ticks.iter().map(|&t| tick_label(t)).collect();
        assert_eq!(labels, ["0.1", "1", "10", "100", "1000", "10000"]);
        // A narrow range gets 1-2-5 ticks, still each once.
        let narrow = powers_of_ten_between(0.3, 3.0);
        assert_eq!(narrow, [0.5, 1.0, 2.0]);
        assert_eq!(tick_label(0.02), "0.02");
        assert!(powers_of_ten_between(0.0, 1.0).is_empty());
        assert!(powers_of_ten_between(f64::NAN, 1.0).is_empty());
    }

    #[test]
    fn series_styles_differ_and_software_is_grey_and_labelled() {
        let styles: Vec<(RGBColor, Marker)> = (0..40)
            .map(|k| {
                let s = SeriesStyle::nth(k, "a", false);
                (s.colour, s.marker)
            })
            .collect();
        for (k, style) in styles.iter().enumerate() {
            assert!(!styles[..k].contains(style), "series {k} repeats a style");
        }
        let software = SeriesStyle::nth(0, "gpu-grid", true);
        assert_eq!(software.colour, SOFTWARE_GREY);
        assert_eq!(software.dash, Some(SOFTWARE_DASH));
        assert_eq!(software.label, "gpu-grid (software driver)");
    }
}
