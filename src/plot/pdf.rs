//! A plotters drawing backend that writes one-page vector PDF, for the paper style
//! (`plot --style paper` writes `STEM.paper.pdf` beside `STEM.paper.svg`). The figure is drawn
//! in the same pixel coordinates as its SVG and mapped onto a page of the printed width in
//! points (72 an inch). Lines, rectangles, polygons and circles become PDF path operators, with
//! transparency through one graphics state per alpha; text is drawn as the filled outlines of
//! the same DejaVu Sans glyphs the PNG and SVG use (advances and kerning from the font), so the
//! PDF needs no embedded font program, looks the same in every viewer and stays small. Anchors
//! and rotations follow plotters' SVG backend, so the two files agree. The content stream is
//! deflated (`FlateDecode`) with miniz_oxide, already a dependency.

use std::fmt::Write as _;

use ab_glyph::{Font, FontRef, GlyphId, OutlineCurve};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontTransform,
};

/// DejaVu Sans's x-height as a fraction of its em (1120 of 2048 units): where SVG puts a
/// baseline for a centred or bottom-anchored text (`dy = ±0.5ex`).
const X_HEIGHT_EM: f64 = 1120.0 / 2048.0;

/// The 4-segment Bézier approximation of a quarter circle: the control points lie this
/// fraction of the radius along the tangents.
const CIRCLE_CONTROL: f64 = 0.552_284_749_8;

/// Draws a figure of `size` pixels onto one PDF page `page_width` points wide (the height in
/// proportion), and writes the document into its buffer when presented.
pub struct PdfBackend<'a> {
    target: &'a mut Vec<u8>,
    size: (u32, u32),
    page_width: f64,
    font: FontRef<'static>,
    /// The page's content stream, in pixel coordinates (the page transform comes first).
    content: String,
    /// Every fill or stroke opacity used, in thousandths; graphics state `/A{index}` sets it.
    opacities: Vec<u16>,
    presented: bool,
}

impl<'a> PdfBackend<'a> {
    /// A backend drawing `size` pixels onto a page `page_width` points wide, with text in
    /// `font` (a TrueType or OpenType font's bytes); the PDF lands in `target` on `present`.
    pub fn with_buffer(
        target: &'a mut Vec<u8>,
        size: (u32, u32),
        page_width: f64,
        font: &'static [u8],
    ) -> Result<Self, String> {
        let font = FontRef::try_from_slice(font).map_err(|e| e.to_string())?;
        let scale = page_width / size.0 as f64;
        // Pixels, y down, onto points, y up.
        let content = format!(
            "{} 0 0 {} 0 {} cm\n1 j\n",
            number(scale),
            number(-scale),
            number(scale * size.1 as f64)
        );
        Ok(Self {
            target,
            size,
            page_width,
            font,
            content,
            opacities: Vec::new(),
            presented: false,
        })
    }

    /// Sets `color` for filling (`rg`) or stroking (`RG`), and its opacity, inside the `q … Q`
    /// that the caller opened.
    fn set_color(&mut self, color: BackendColor, operator: &str) {
        let (r, g, b) = color.rgb;
        let _ = writeln!(
            self.content,
            "{} {} {} {operator}",
            number(r as f64 / 255.0),
            number(g as f64 / 255.0),
            number(b as f64 / 255.0)
        );
        let opacity = (color.alpha.clamp(0.0, 1.0) * 1000.0).round() as u16;
        if opacity < 1000 {
            let index = match self.opacities.iter().position(|&o| o == opacity) {
                Some(index) => index,
                None => {
                    self.opacities.push(opacity);
                    self.opacities.len() - 1
                }
            };
            let _ = writeln!(self.content, "/A{index} gs");
        }
    }

    /// Paints `path` (path operators) in `color`: filled, or stroked `stroke_width` wide.
    fn paint(&mut self, color: BackendColor, stroke_width: Option<u32>, path: &str) {
        self.content.push_str("q\n");
        match stroke_width {
            Some(width) => {
                self.set_color(color, "RG");
                let _ = writeln!(self.content, "{width} w");
                self.content.push_str(path);
                self.content.push_str("S\nQ\n");
            }
            None => {
                self.set_color(color, "rg");
                self.content.push_str(path);
                self.content.push_str("f\nQ\n");
            }
        }
    }

    /// The whole document: catalog, page tree, page, content stream and graphics states,
    /// with its cross-reference table.
    fn document(&self) -> Vec<u8> {
        let page_height = self.page_width * self.size.1 as f64 / self.size.0 as f64;
        let stream = miniz_oxide::deflate::compress_to_vec_zlib(self.content.as_bytes(), 6);
        let states: String = (0..self.opacities.len())
            .map(|index| format!("/A{index} {} 0 R ", 6 + index))
            .collect();
        let mut objects: Vec<Vec<u8>> = vec![
            b"<< /Type /Catalog /Pages 2 0 R >>".to_vec(),
            b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>".to_vec(),
            format!(
                "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {} {}] /Contents 4 0 R \
                 /Resources << /ExtGState << {states}>> >> >>",
                number(self.page_width),
                number(page_height)
            )
            .into_bytes(),
        ];
        let mut content = format!(
            "<< /Length {} /Filter /FlateDecode >>\nstream\n",
            stream.len()
        )
        .into_bytes();
        content.extend_from_slice(&stream);
        content.extend_from_slice(b"\nendstream");
        objects.push(content);
        objects.push(
            format!("<< /Producer (neighbench {}) >>", env!("CARGO_PKG_VERSION")).into_bytes(),
        );
        for &opacity in &self.opacities {
            let alpha = number(opacity as f64 / 1000.0);
            objects.push(format!("<< /Type /ExtGState /ca {alpha} /CA {alpha} >>").into_bytes());
        }
        let mut pdf = b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n".to_vec();
        let mut offsets = Vec::with_capacity(objects.len());
        for (index, object) in objects.iter().enumerate() {
            offsets.push(pdf.len());
            pdf.extend_from_slice(format!("{} 0 obj\n", index + 1).as_bytes());
            pdf.extend_from_slice(object);
            pdf.extend_from_slice(b"\nendobj\n");
        }
        let table = pdf.len();
        let mut trailer = format!("xref\n0 {}\n0000000000 65535 f \n", objects.len() + 1);
        for offset in offsets {
            let _ = writeln!(trailer, "{offset:010} 00000 n ");
        }
        let _ = write!(
            trailer,
            "trailer\n<< /Size {} /Root 1 0 R /Info 5 0 R >>\nstartxref\n{table}\n%%EOF\n",
            objects.len() + 1
        );
        pdf.extend_from_slice(trailer.as_bytes());
        pdf
    }

    /// The outlines of `text` laid out as plotters' SVG backend lays it out at `pos`, as path
    /// operators in pixel coordinates.
    fn text_path<S: BackendTextStyle>(&self, text: &str, style: &S, pos: BackendCoord) -> String {
        let em = style.size() / 1.24;
        let scale = em / self.font.units_per_em().unwrap_or(1000.0) as f64;
        let glyphs: Vec<GlyphId> = text.chars().map(|c| self.font.glyph_id(c)).collect();
        let mut pens = Vec::with_capacity(glyphs.len());
        let mut pen = 0.0;
        for (index, &glyph) in glyphs.iter().enumerate() {
            if index > 0 {
                pen += self.font.kern_unscaled(glyphs[index - 1], glyph) as f64 * scale;
            }
            pens.push(pen);
            pen += self.font.h_advance_unscaled(glyph) as f64 * scale;
        }
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -pen / 2.0,
            HPos::Right => -pen,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0.76 * em,
            VPos::Center => 0.5 * X_HEIGHT_EM * em,
            VPos::Bottom => -0.5 * X_HEIGHT_EM * em,
        };
        // Rotations turn clockwise on the screen, about the anchor, as SVG's rotate does.
        let (cos, sin) = match style.transform() {
            FontTransform::None => (1.0, 0.0),
            FontTransform::Rotate90 => (0.0, 1.0),
            FontTransform::Rotate180 => (-1.0, 0.0),
            FontTransform::Rotate270 => (0.0, -1.0),
        };
        let mut path = String::new();
        for (&glyph, &pen) in glyphs.iter().zip(&pens) {
            let Some(outline) = self.font.outline(glyph) else {
                continue;
            };
            let place = |p: ab_glyph::Point| {
                let u = dx + pen + p.x as f64 * scale;
                let v = dy - p.y as f64 * scale;
                (
                    pos.0 as f64 + u * cos - v * sin,
                    pos.1 as f64 + u * sin + v * cos,
                )
            };
            outline_path(&mut path, &outline.curves, place);
        }
        path
    }
}

/// Appends the closed contours of `curves` to `path`, each point mapped by `place`: quadratic
/// segments become the cubic with the same curve.
fn outline_path(
    path: &mut String,
    curves: &[OutlineCurve],
    place: impl Fn(ab_glyph::Point) -> (f64, f64),
) {
    let mut current: Option<ab_glyph::Point> = None;
    let point = |path: &mut String, p: ab_glyph::Point| {
        let (x, y) = place(p);
        let _ = write!(path, "{} {} ", number(x), number(y));
    };
    for curve in curves {
        let (start, end) = match *curve {
            OutlineCurve::Line(a, b) => (a, b),
            OutlineCurve::Quad(a, _, c) => (a, c),
            OutlineCurve::Cubic(a, _, _, d) => (a, d),
        };
        if current != Some(start) {
            if current.is_some() {
                path.push_str("h\n");
            }
            point(path, start);
            path.push_str("m\n");
        }
        match *curve {
            OutlineCurve::Line(_, b) => {
                point(path, b);
                path.push_str("l\n");
            }
            OutlineCurve::Quad(a, b, c) => {
                let toward = |from: ab_glyph::Point| ab_glyph::Point {
                    x: from.x + (b.x - from.x) * 2.0 / 3.0,
                    y: from.y + (b.y - from.y) * 2.0 / 3.0,
                };
                point(path, toward(a));
                point(path, toward(c));
                point(path, c);
                path.push_str("c\n");
            }
            OutlineCurve::Cubic(_, b, c, d) => {
                point(path, b);
                point(path, c);
                point(path, d);
                path.push_str("c\n");
            }
        }
        current = Some(end);
    }
    if current.is_some() {
        path.push_str("h\n");
    }
}

/// `value` with at most three decimals and no trailing zeros: pixel coordinates and colour
/// components need no more.
fn number(value: f64) -> String {
    let text = format!("{value:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    match text {
        "-0" | "" => "0".to_string(),
        other => other.to_string(),
    }
}

/// The path operators of a polyline through `points` (`close`d for a polygon).
fn polyline(points: impl IntoIterator<Item = BackendCoord>, close: bool) -> String {
    let mut path = String::new();
    for (index, (x, y)) in points.into_iter().enumerate() {
        let operator = if index == 0 { "m" } else { "l" };
        let _ = writeln!(path, "{x} {y} {operator}");
    }
    if close && !path.is_empty() {
        path.push_str("h\n");
    }
    path
}

impl DrawingBackend for PdfBackend<'_> {
    type ErrorType = std::io::Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if !self.presented {
            *self.target = self.document();
            self.presented = true;
        }
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if color.alpha > 0.0 {
            self.paint(color, None, &format!("{} {} 1 1 re\n", point.0, point.1));
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0 {
            let path = polyline([from, to], false);
            self.paint(style.color(), Some(style.stroke_width()), &path);
        }
        Ok(())
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0 {
            let (x, y) = upper_left;
            let path = format!("{x} {y} {} {} re\n", bottom_right.0 - x, bottom_right.1 - y);
            // An outline is one pixel wide, as in the SVG.
            self.paint(style.color(), (!fill).then_some(1), &path);
        }
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0 {
            let path = polyline(path, false);
            self.paint(style.color(), Some(style.stroke_width()), &path);
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vertices: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0 {
            let path = polyline(vertices, true);
            self.paint(style.color(), None, &path);
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0 {
            let (x, y, r) = (center.0 as f64, center.1 as f64, radius as f64);
            let k = CIRCLE_CONTROL * r;
            let mut path = format!("{} {} m\n", number(x + r), number(y));
            for (c1, c2, end) in [
                ((x + r, y + k), (x + k, y + r), (x, y + r)),
                ((x - k, y + r), (x - r, y + k), (x - r, y)),
                ((x - r, y - k), (x - k, y - r), (x, y - r)),
                ((x + k, y - r), (x + r, y - k), (x + r, y)),
            ] {
                let _ = writeln!(
                    path,
                    "{} {} {} {} {} {} c",
                    number(c1.0),
                    number(c1.1),
                    number(c2.0),
                    number(c2.1),
                    number(end.0),
                    number(end.1)
                );
            }
            path.push_str("h\n");
            let stroke = (!fill).then(|| style.stroke_width());
            self.paint(style.color(), stroke, &path);
        }
        Ok(())
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0 {
            let path = self.text_path(text, style, pos);
            if !path.is_empty() {
                self.paint(style.color(), None, &path);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    use super::super::FONT;

    /// Draws with `draw` on a 300×200 figure, 3.5 inches wide; returns the document.
    fn drawn(draw: impl FnOnce(&DrawingArea<PdfBackend, plotters::coord::Shift>)) -> Vec<u8> {
        super::super::register_font();
        let mut pdf = Vec::new();
        {
            let backend = PdfBackend::with_buffer(&mut pdf, (300, 200), 252.0, FONT).unwrap();
            let root = backend.into_drawing_area();
            draw(&root);
            root.present().unwrap();
        }
        pdf
    }

    fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
        haystack.windows(needle.len()).position(|w| w == needle)
    }

    /// The inflated content stream of a document, after checking its structure: every
    /// cross-reference offset lands on its object, and the stream's /Length is its length.
    fn content(pdf: &[u8]) -> String {
        assert!(pdf.starts_with(b"%PDF-1.4\n"));
        // Byte offsets index `pdf`; only its ASCII parts are read as text.
        let ascii = |from: usize| String::from_utf8_lossy(&pdf[from..]).into_owned();
        let start = pdf.windows(10).rposition(|w| w == b"startxref\n").unwrap() + 10;
        let table: usize = ascii(start).lines().next().unwrap().parse().unwrap();
        assert!(pdf[table..].starts_with(b"xref\n"));
        let entries: Vec<usize> = ascii(table)
            .lines()
            .skip(3)
            .take_while(|line| line.ends_with(" n "))
            .map(|line| line[..10].parse().unwrap())
            .collect();
        assert!(entries.len() >= 5);
        for (index, &offset) in entries.iter().enumerate() {
            let head = format!("{} 0 obj\n", index + 1);
            assert!(
                pdf[offset..].starts_with(head.as_bytes()),
                "object {}",
                index + 1
            );
        }
        let length_at = find(pdf, b"/Length ").unwrap() + 8;
        let length: usize = ascii(length_at).split(' ').next().unwrap().parse().unwrap();
        let data = find(pdf, b"stream\n").unwrap() + 7;
        assert_eq!(&pdf[data + length..data + length + 10], b"\nendstream");
        let inflated = miniz_oxide::inflate::decompress_to_vec_zlib(&pdf[data..data + length]);
        String::from_utf8(inflated.unwrap()).unwrap()
    }

    /// The bounding box, in pixels, of every coordinate pair in the path operators of `content`
    /// after the page transform (numbers before `m`, `l` and `c`).
    fn extent(content: &str) -> (f64, f64, f64, f64) {
        let mut bounds = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for line in content.lines().skip(2) {
            let mut words: Vec<&str> = line.split(' ').collect();
            if !matches!(words.pop(), Some("m" | "l" | "c")) {
                continue;
            }
            let values: Vec<f64> = words.iter().map(|w| w.parse().unwrap()).collect();
            for pair in values.chunks(2) {
                bounds.0 = bounds.0.min(pair[0]);
                bounds.1 = bounds.1.min(pair[1]);
                bounds.2 = bounds.2.max(pair[0]);
                bounds.3 = bounds.3.max(pair[1]);
            }
        }
        bounds
    }

    #[test]
    fn the_page_has_the_printed_size_and_the_shapes_become_path_operators() {
        let pdf = drawn(|root| {
            root.fill(&WHITE).unwrap();
            root.draw(&PathElement::new(
                vec![(10, 10), (100, 50)],
                Color::stroke_width(&RED, 3),
            ))
            .unwrap();
            root.draw(&Circle::new((150, 100), 20, BLUE.mix(0.25).filled()))
                .unwrap();
            root.draw(&Polygon::new(vec![(0, 0), (5, 0), (5, 5)], GREEN.filled()))
                .unwrap();
        });
        let text = String::from_utf8_lossy(&pdf);
        assert!(text.contains("/MediaBox [0 0 252 168]"), "3.5 in at 3 : 2");
        assert!(text.contains("/ca 0.25 /CA 0.25"), "the circle's opacity");
        let content = content(&pdf);
        assert!(
            content.starts_with("0.84 0 0 -0.84 0 168 cm\n"),
            "{content:.40}"
        );
        assert!(
            content.contains("0 0 300 200 re\nf\n"),
            "the white background"
        );
        assert!(
            content.contains("1 0 0 RG\n3 w\n10 10 m\n100 50 l\nS\n"),
            "{content}"
        );
        assert!(
            content.contains("/A0 gs\n170 100 m\n"),
            "the circle starts at its right"
        );
        assert_eq!(content.matches(" c\n").count(), 4, "four quarter arcs");
        assert!(
            content.contains("0 0 m\n5 0 l\n5 5 l\nh\nf\n"),
            "the polygon"
        );
        assert_eq!(extent(&content), (0.0, 0.0, 170.0, 120.0));
    }

    #[test]
    fn text_is_glyph_outlines_anchored_and_rotated_like_the_svg() {
        let style = |h: HPos, v: VPos, transform: FontTransform| {
            TextStyle::from(("sans-serif", 20).into_font())
                .pos(plotters::style::text_anchor::Pos::new(h, v))
                .transform(transform)
        };
        let at = |h, v, transform| {
            let pdf = drawn(|root| {
                root.draw_text("10⁴ × ms", &style(h, v, transform), (150, 100))
                    .unwrap();
            });
            extent(&content(&pdf))
        };
        // Left and top: the text starts at the anchor and hangs below it.
        let (x0, y0, x1, y1) = at(HPos::Left, VPos::Top, FontTransform::None);
        assert!((150.0..154.0).contains(&x0) && x1 > 200.0, "{x0} {x1}");
        assert!(y0 > 98.0 && y1 < 100.0 + 20.0, "{y0} {y1}");
        // Right: it ends at the anchor; centred: it straddles it.
        let (_, _, right, _) = at(HPos::Right, VPos::Top, FontTransform::None);
        assert!((146.0..=150.0).contains(&right), "{right}");
        let (left, _, right, _) = at(HPos::Center, VPos::Center, FontTransform::None);
        assert!(((left + right) / 2.0 - 150.0).abs() < 1.5, "{left} {right}");
        // A y-axis label, turned a quarter anticlockwise: it runs upward from the anchor.
        let (x0, y0, x1, y1) = at(HPos::Left, VPos::Top, FontTransform::Rotate270);
        assert!(y1 <= 101.0 && y0 < 50.0, "{y0} {y1}");
        assert!(x0 > 100.0 && x1 < 150.0 + 20.0, "{x0} {x1}");
        // The glyphs are the SVG's size: an em of size / 1.24, a little narrower than plotters'
        // estimate, which scales the font's ascent to descent to the size.
        let estimate = style(HPos::Left, VPos::Top, FontTransform::None);
        let width = estimate.font.box_size("10⁴ × ms").unwrap().0 as f64;
        let (x0, _, x1, _) = at(HPos::Left, VPos::Top, FontTransform::None);
        let ratio = (x1 - x0) / width;
        assert!((0.85..1.0).contains(&ratio), "{} against {width}", x1 - x0);
    }

    #[test]
    fn numbers_are_short_and_never_negative_zero() {
        assert_eq!(number(0.84), "0.84");
        assert_eq!(number(168.0), "168");
        assert_eq!(number(-0.0001), "0");
        assert_eq!(number(1.0 / 3.0), "0.333");
    }
}
