//! A dot chart as standalone SVG: one row per named item (a published
//! figure), a marker at its value on a shared linear x axis, a reference
//! line at x = 0 (the paper), the item's label on the left and a note (the
//! values it compares) on the right.
//!
//! Groups of rows (fitted-to figures, predictions) differ in marker shape
//! and fill as well as colour, and the legend names each, so the chart reads
//! in grey too. The x range spans the values and 0 with 8 % padding, at
//! least −1 … +1; rows alternate a light shade so a label finds its marker.

use std::fmt::{self, Write as _};

use super::draw::{marker_paint, marker_path};
use super::svg::{Colour, MarkerShape, TEXT};
use super::ticks;
use super::xml::{escape, px, text_width};
use super::ReportError;

const FONT: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";
const TITLE_FONT: f64 = 17.0;
const SUBTITLE_FONT: f64 = 12.0;
const ROW_FONT: f64 = 12.0;
const LABEL_FONT: f64 = 14.0;
const ROW_H: f64 = 28.0;
const MIN_WIDTH: f64 = 900.0;
const MIN_PLOT_W: f64 = 320.0;
const MARGIN: f64 = 14.0;
const GAP: f64 = 18.0;
const AXIS: &str = "#444444";
const GRID: &str = "#dddddd";
const SHADE: &str = "#f4f4f4";

/// How the markers of a group of rows look, and the legend's name for them.
#[derive(Debug, Clone, PartialEq)]
pub struct DotGroup {
    pub name: String,
    pub marker: MarkerShape,
    pub hollow: bool,
    pub colour: Colour,
}

/// One row: its label, its value on the x axis (not finite: "no value"
/// is written instead of a marker), the note on the right, its group.
#[derive(Debug, Clone, PartialEq)]
pub struct DotRow {
    pub label: String,
    pub value: f64,
    pub note: String,
    pub group: usize,
}

/// A dot chart of rows against a reference at x = 0.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DotChart {
    pub title: String,
    /// A smaller second line under the title (e.g. the data's source).
    pub subtitle: String,
    pub x_label: String,
    /// Header of the label column and of the note column.
    pub label_header: String,
    pub note_header: String,
    /// What x = 0 stands for, written at the top of its line.
    pub zero_label: String,
    pub groups: Vec<DotGroup>,
    pub rows: Vec<DotRow>,
}

struct Layout {
    width: f64,
    height: f64,
    /// Plot area: x from `x0` to `x1`, rows from `y0` to `y1`.
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    lo: f64,
    hi: f64,
    note_x: f64,
}

impl Layout {
    fn x(&self, v: f64) -> f64 {
        self.x0 + (v - self.lo) / (self.hi - self.lo) * (self.x1 - self.x0)
    }

    fn row_y(&self, i: usize) -> f64 {
        self.y0 + (i as f64 + 0.5) * ROW_H
    }
}

impl DotChart {
    /// Every row's group exists, and there is a row.
    pub fn check(&self) -> Result<(), ReportError> {
        let problem = |p: String| Err(ReportError::Plot { plot: self.title.clone(), problem: p });
        if self.rows.is_empty() {
            return problem("no rows to draw".into());
        }
        if let Some(r) = self.rows.iter().find(|r| r.group >= self.groups.len()) {
            return problem(format!("row \"{}\" is in group {} of {}", r.label, r.group, self.groups.len()));
        }
        Ok(())
    }

    /// The chart as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let mut out = String::with_capacity(16 * 1024);
        self.render(&mut out).expect("formatting into a String cannot fail");
        out
    }

    fn layout(&self) -> Layout {
        let label_w = self
            .rows
            .iter()
            .map(|r| text_width(&r.label, ROW_FONT))
            .fold(text_width(&self.label_header, ROW_FONT), f64::max);
        let note_w = self
            .rows
            .iter()
            .map(|r| text_width(&r.note, ROW_FONT))
            .fold(text_width(&self.note_header, ROW_FONT), f64::max);
        let width = (MARGIN + label_w + GAP + MIN_PLOT_W + GAP + note_w + MARGIN).max(MIN_WIDTH);
        let x0 = MARGIN + label_w + GAP;
        let note_x = width - MARGIN - note_w;
        let x1 = note_x - GAP;
        let top = if self.subtitle.is_empty() { 44.0 } else { 62.0 };
        // Legend line, then the column headers.
        let y0 = top + 30.0 + 26.0;
        let y1 = y0 + ROW_H * self.rows.len() as f64;
        let height = y1 + if self.x_label.is_empty() { 34.0 } else { 58.0 };
        let (mut lo, mut hi) = self
            .rows
            .iter()
            .map(|r| r.value)
            .filter(|v| v.is_finite())
            .fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let pad = 0.08 * (hi - lo);
        lo = (lo - pad).min(-1.0);
        hi = (hi + pad).max(1.0);
        Layout { width, height, x0, x1, y0, y1, lo, hi, note_x }
    }

    fn render(&self, out: &mut String) -> fmt::Result {
        let l = self.layout();
        let (w, h) = (px(l.width), px(l.height));
        writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
        writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}">"#
        )?;
        writeln!(out, "<title>{}</title>", escape(&self.title))?;
        writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#)?;
        writeln!(
            out,
            r#"<text class="title" x="{}" y="28" text-anchor="middle" font-size="{TITLE_FONT}" font-weight="bold" fill="{TEXT}">{}</text>"#,
            px(l.width / 2.0),
            escape(&self.title)
        )?;
        if !self.subtitle.is_empty() {
            text(out, "subtitle", l.width / 2.0, 48.0, "middle", SUBTITLE_FONT, &self.subtitle)?;
        }
        self.render_legend(out, &l)?;
        let header_y = l.y0 - 10.0;
        text(out, "column-header", MARGIN, header_y, "start", ROW_FONT, &self.label_header)?;
        text(out, "column-header", l.note_x, header_y, "start", ROW_FONT, &self.note_header)?;
        // Row shading, grid, axis.
        for i in (0..self.rows.len()).step_by(2) {
            writeln!(
                out,
                r#"<rect class="row-shade" x="{}" y="{}" width="{}" height="{}" fill="{SHADE}"/>"#,
                px(MARGIN / 2.0),
                px(l.y0 + ROW_H * i as f64),
                px(l.width - MARGIN),
                px(ROW_H)
            )?;
        }
        let t = ticks::linear_ticks(l.lo, l.hi, ((l.x1 - l.x0) / 80.0).round().max(2.0) as usize);
        let mut grid = String::new();
        for tick in &t.major {
            write!(grid, "M{} {}V{}", px(l.x(tick.value)), px(l.y0), px(l.y1 + 5.0))?;
        }
        writeln!(
            out,
            r#"<path class="grid-major" d="{grid}" stroke="{GRID}" stroke-width="1" fill="none" shape-rendering="crispEdges"/>"#
        )?;
        writeln!(
            out,
            r#"<path class="axis" d="M{} {}H{}" stroke="{AXIS}" stroke-width="1" fill="none" shape-rendering="crispEdges"/>"#,
            px(l.x0),
            px(l.y1),
            px(l.x1)
        )?;
        let scale = t.multiplier_exp.map_or(String::new(), |k| format!(" ×10{}", ticks::superscript(k)));
        for tick in &t.major {
            let label = if tick.value > 0.0 {
                format!("+{}", tick.label)
            } else {
                tick.label.replace('-', "\u{2212}")
            };
            text(out, "tick-label", l.x(tick.value), l.y1 + 19.0, "middle", ROW_FONT, &label)?;
        }
        let zx = l.x(0.0);
        writeln!(
            out,
            r#"<path class="zero-line" d="M{} {}V{}" stroke="{AXIS}" stroke-width="1.6" fill="none"/>"#,
            px(zx),
            px(l.y0 - 2.0),
            px(l.y1)
        )?;
        if !self.zero_label.is_empty() {
            writeln!(
                out,
                r#"<text class="zero-label" x="{}" y="{}" text-anchor="middle" font-size="{ROW_FONT}" font-weight="bold" fill="{TEXT}">{}</text>"#,
                px(zx),
                px(header_y),
                escape(&self.zero_label)
            )?;
        }
        if !self.x_label.is_empty() {
            text(
                out,
                "axis-label",
                (l.x0 + l.x1) / 2.0,
                l.y1 + 44.0,
                "middle",
                LABEL_FONT,
                &format!("{}{scale}", self.x_label),
            )?;
        }
        for (i, r) in self.rows.iter().enumerate() {
            let y = l.row_y(i);
            text(out, "row-label", MARGIN, y + 4.0, "start", ROW_FONT, &r.label)?;
            text(out, "row-note", l.note_x, y + 4.0, "start", ROW_FONT, &r.note)?;
            let g = &self.groups[r.group];
            if !r.value.is_finite() {
                text(out, "no-value", (l.x0 + l.x1) / 2.0, y + 4.0, "middle", ROW_FONT, "no value")?;
                continue;
            }
            let (x, colour, rad) = (l.x(r.value), g.colour.hex(), radius(g.marker));
            // The stem from the zero line stops at the marker's edge (a
            // hollow marker stays empty inside).
            if (x - zx).abs() > rad + 1.0 {
                writeln!(
                    out,
                    r#"<path class="stem" d="M{} {}H{}" stroke="{colour}" stroke-width="1.5" fill="none"/>"#,
                    px(zx),
                    px(y),
                    px(x - (x - zx).signum() * rad)
                )?;
            }
            writeln!(
                out,
                r#"<path class="dot-marker" data-group="{}" data-shape="{}" d="{}" {}/>"#,
                r.group,
                g.marker.name(),
                marker_path(g.marker, x, y, rad),
                marker_paint(&colour, g.hollow, false)
            )?;
        }
        writeln!(out, "</svg>")
    }

    /// The groups and the zero line, in one centred line under the title.
    fn render_legend(&self, out: &mut String, l: &Layout) -> fmt::Result {
        let y = l.y0 - 26.0 - 14.0;
        let entries: Vec<String> = self.groups.iter().map(|g| g.name.clone()).collect();
        let zero = (!self.zero_label.is_empty()).then(|| self.zero_label.clone());
        let item_w = |s: &str| 26.0 + text_width(s, ROW_FONT) + 12.0;
        let total: f64 = entries.iter().map(|s| item_w(s)).sum::<f64>() + zero.as_deref().map_or(0.0, item_w);
        let mut x = ((l.width - total) / 2.0).max(MARGIN);
        for (g, name) in self.groups.iter().zip(&entries) {
            let colour = g.colour.hex();
            writeln!(
                out,
                r#"<path class="legend-marker" data-shape="{}" d="{}" {}/>"#,
                g.marker.name(),
                marker_path(g.marker, x + 10.0, y - 4.0, radius(g.marker)),
                marker_paint(&colour, g.hollow, false)
            )?;
            writeln!(
                out,
                r#"<text class="legend-label" x="{}" y="{}" font-size="{ROW_FONT}" fill="{TEXT}">{}</text>"#,
                px(x + 26.0),
                px(y),
                escape(name)
            )?;
            x += item_w(name);
        }
        if let Some(z) = zero {
            writeln!(
                out,
                r#"<path class="legend-zero" d="M{} {}V{}" stroke="{AXIS}" stroke-width="1.6" fill="none"/>"#,
                px(x + 10.0),
                px(y - 12.0),
                px(y + 4.0)
            )?;
            writeln!(
                out,
                r#"<text class="legend-label" x="{}" y="{}" font-size="{ROW_FONT}" fill="{TEXT}">{}</text>"#,
                px(x + 26.0),
                px(y),
                escape(&z)
            )?;
        }
        Ok(())
    }
}

/// A `<text>` of `class` at (x, y).
fn text(out: &mut String, class: &str, x: f64, y: f64, anchor: &str, size: f64, s: &str) -> fmt::Result {
    writeln!(
        out,
        r#"<text class="{class}" x="{}" y="{}" text-anchor="{anchor}" font-size="{size}" fill="{TEXT}">{}</text>"#,
        px(x),
        px(y),
        escape(s)
    )
}

/// Marker "radius" with about the same area for each shape.
fn radius(shape: MarkerShape) -> f64 {
    match shape {
        MarkerShape::Circle => 5.5,
        MarkerShape::Square => 5.0,
        MarkerShape::Diamond | MarkerShape::Triangle => 7.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::OKABE_ITO;

    fn chart(values: &[f64]) -> DotChart {
        DotChart {
            title: "t & <u>".into(),
            subtitle: "s".into(),
            x_label: "residual (%)".into(),
            label_header: "figure".into(),
            note_header: "paper → simulated".into(),
            zero_label: "paper".into(),
            groups: vec![
                DotGroup {
                    name: "fitted".into(),
                    marker: MarkerShape::Circle,
                    hollow: false,
                    colour: OKABE_ITO[0],
                },
                DotGroup {
                    name: "predicted".into(),
                    marker: MarkerShape::Diamond,
                    hollow: true,
                    colour: OKABE_ITO[1],
                },
            ],
            rows: values
                .iter()
                .enumerate()
                .map(|(i, &v)| DotRow { label: format!("r{i}"), value: v, note: "n".into(), group: i % 2 })
                .collect(),
        }
    }

    /// x = 0 maps to the zero line, and the range covers the values: with
    /// values −40 and +10 the padded range is −44 … +14 (8 % of 50 each side).
    #[test]
    fn the_range_spans_the_values_and_zero() {
        let c = chart(&[-40.0, 10.0, f64::NAN]);
        let l = c.layout();
        assert!((l.lo + 44.0).abs() < 1e-9 && (l.hi - 14.0).abs() < 1e-9, "{} {}", l.lo, l.hi);
        assert!((l.x(-44.0) - l.x0).abs() < 1e-9 && (l.x(14.0) - l.x1).abs() < 1e-9);
        let svg = c.to_svg();
        assert_eq!(svg.matches(r#"class="dot-marker""#).count(), 2, "no marker for NaN");
        assert_eq!(svg.matches(r#"class="no-value""#).count(), 1);
        assert!(svg.contains("t &amp; &lt;u&gt;"));
        // Tiny residuals still get a ±1 range (no ×10⁻⁶ axis).
        let l = chart(&[1e-6, -1e-6]).layout();
        assert_eq!((l.lo, l.hi), (-1.0, 1.0));
    }

    #[test]
    fn check_refuses_no_rows_and_unknown_groups() {
        assert!(chart(&[]).check().is_err());
        let mut c = chart(&[1.0]);
        c.rows[0].group = 5;
        assert!(c.check().is_err());
        assert!(chart(&[1.0]).check().is_ok());
    }
}
