//! Line plots as standalone SVG: time series, FRFs on log axes, and markers
//! with error bars (settling time vs Kp, mean and spread over stop phases).
//!
//! A [`LinePlot`] is 800×500 px on a white background so that a folder of
//! them reads as one set; a [`Figure`] stacks several plots as panels that
//! share their left and right edges (an FRF's magnitude above its phase, a
//! time trace above a zoom of it). Colours follow Okabe & Ito ("Color
//! Universal Design", 2008), distinguishable with the common colour-vision
//! deficiencies; yellow is last because it is faint on white. Ticks come from
//! [`super::ticks`]. Lines are clipped to the plot area (see [`super::geom`])
//! and decimated per pixel column by min/max ([`super::decimate`]), NaN and
//! infinite points break a line rather than being joined across, and on a
//! log axis so do values ≤ 0. The legend lists every named series and shaded
//! span, in whichever corner of the plot hides the fewest data points or
//! beside the plot.
//!
//! A log x axis can keep x = 0 (Kp 0, no control) with
//! [`LinePlot::x_zero_slot`]: the zero sits in a slot at the left edge,
//! labelled "0" and cut from the log scale by a break mark, and no line
//! joins it to the points on the log scale.
//!
//! Auto ranges: y spans the data (and error bars) visible in the x range plus
//! 5 % each side; x spans the data exactly when every series is a line, and
//! gets 4 % padding when markers would otherwise be cut in half at the edge.

use std::fmt::{self, Write as _};
use std::path::Path;

use super::draw::{render_series, resolve_series, Drawn};
use super::geom::{Axis, Rect};
use super::legend::{self, LegendEntry};
use super::ticks::{self, AxisTicks, Tick};
use super::xml::{escape, px, text_width};
use super::{write_atomic, ReportError};

/// Width and height of a single plot, px.
pub const WIDTH: f64 = 800.0;
pub const HEIGHT: f64 = 500.0;

const FONT: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";
const TICK_FONT: f64 = 12.0;
const LABEL_FONT: f64 = 14.0;
const TITLE_FONT: f64 = 17.0;
/// Baseline distance of a two-line title.
const TITLE_LINE: f64 = 19.0;
pub(super) const LEGEND_FONT: f64 = 12.0;
pub(super) const MARKER_FONT: f64 = 11.0;
const GRID_MAJOR: &str = "#dddddd";
const GRID_MINOR: &str = "#f0f0f0";
const AXIS: &str = "#444444";
pub(super) const TEXT: &str = "#222222";
/// Pixel of x = 0 right of the plot's left edge, and of the break after it,
/// on a log axis with a zero slot; the log scale starts at `ZERO_LOG_START`.
const ZERO_SLOT_PX: f64 = 16.0;
const ZERO_BREAK_PX: f64 = 34.0;
const ZERO_LOG_START: f64 = 52.0;
/// Gap between the plot and a legend beside it, px.
const LEGEND_GAP: f64 = 12.0;

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colour {
    pub r: u8,
    pub g: u8,
    pub b: u8,
}

impl Colour {
    pub const fn rgb(r: u8, g: u8, b: u8) -> Colour {
        Colour { r, g, b }
    }

    /// `#rrggbb`.
    pub fn hex(&self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.r, self.g, self.b)
    }
}

/// Okabe–Ito palette in the order series take it: blue, vermillion, bluish
/// green, orange, reddish purple, sky blue, black, yellow.
pub const OKABE_ITO: [Colour; 8] = [
    Colour::rgb(0, 114, 178),
    Colour::rgb(213, 94, 0),
    Colour::rgb(0, 158, 115),
    Colour::rgb(230, 159, 0),
    Colour::rgb(204, 121, 167),
    Colour::rgb(86, 180, 233),
    Colour::rgb(0, 0, 0),
    Colour::rgb(240, 228, 66),
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    #[default]
    Line,
    Dashed,
    Markers,
    LineMarkers,
}

impl Style {
    pub(super) fn has_line(self) -> bool {
        matches!(self, Style::Line | Style::Dashed | Style::LineMarkers)
    }

    pub(super) fn has_markers(self) -> bool {
        matches!(self, Style::Markers | Style::LineMarkers)
    }
}

/// The shape of a series' markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerShape {
    #[default]
    Circle,
    Diamond,
    Square,
    /// Pointing up.
    Triangle,
}

impl MarkerShape {
    /// Name used as the `data-shape` attribute of marker paths.
    pub fn name(self) -> &'static str {
        match self {
            MarkerShape::Circle => "circle",
            MarkerShape::Diamond => "diamond",
            MarkerShape::Square => "square",
            MarkerShape::Triangle => "triangle",
        }
    }
}

/// One named set of (x, y) points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text; an empty name keeps the series out of the legend.
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    pub marker: MarkerShape,
    /// Markers drawn as outlines (white inside), so a marker underneath
    /// shows through, e.g. published values over simulated ones.
    pub hollow: bool,
    /// `None` takes the next colour of [`OKABE_ITO`] by series index.
    pub colour: Option<Colour>,
    /// Vertical bars `(low, high)` in y units, one per point, drawn at the
    /// point's x (e.g. min and max of settling time over stop phases).
    pub error_bars: Option<Vec<(f64, f64)>>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Series {
        Series { name: name.into(), points, style, ..Series::default() }
    }

    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series::new(name, points, Style::Line)
    }

    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series::new(name, points, Style::Markers)
    }

    pub fn with_colour(mut self, colour: Colour) -> Series {
        self.colour = Some(colour);
        self
    }

    pub fn with_marker(mut self, marker: MarkerShape) -> Series {
        self.marker = marker;
        self
    }

    pub fn hollow(mut self) -> Series {
        self.hollow = true;
        self
    }

    pub fn with_error_bars(mut self, bars: Vec<(f64, f64)>) -> Series {
        self.error_bars = Some(bars);
        self
    }
}

/// A vertical line across the plot with a label at its top.
#[derive(Debug, Clone, PartialEq)]
pub struct VerticalMarker {
    pub x: f64,
    pub label: String,
    /// `None`: a grey dashed event line (class `marker-line`), e.g. a phase
    /// boundary. `Some`: a solid line in that colour marking an instant of a
    /// series, e.g. when it settled (class `instant-line`).
    pub colour: Option<Colour>,
}

impl VerticalMarker {
    pub fn new(x: f64, label: impl Into<String>) -> VerticalMarker {
        VerticalMarker { x, label: label.into(), colour: None }
    }

    pub fn instant(x: f64, label: impl Into<String>, colour: Colour) -> VerticalMarker {
        VerticalMarker { x, label: label.into(), colour: Some(colour) }
    }
}

/// A shaded x interval across the plot, e.g. a measurement window; it gets
/// a legend entry when its label is not empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    pub lo: f64,
    pub hi: f64,
    pub label: String,
    pub colour: Colour,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPlace {
    /// Inside the plot, in the corner that hides the fewest points.
    #[default]
    Inside,
    /// Beside the plot on the right (the plot narrows to make room).
    Right,
    /// No legend (e.g. a panel that shares the legend of the one above).
    Hidden,
}

/// A 2-D plot of one or more series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub x_log: bool,
    pub y_log: bool,
    /// Fixed axis ranges `(low, high)`; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Vertical lines with a label at the top: phase boundaries, instants.
    pub vertical_markers: Vec<VerticalMarker>,
    /// Shaded x intervals, drawn under the series.
    pub x_spans: Vec<Span>,
    /// On a log x axis, draw points at x = 0 in a slot left of a break.
    pub x_zero_slot: bool,
    pub legend: LegendPlace,
}

/// A vertical marker's label: pixel x of the line, baseline y, text-anchor
/// ("start" right of the line, "end" left of it), text, colour (`None`: an
/// event marker).
pub(super) type MarkerLabel = (f64, f64, &'static str, String, Option<Colour>);

struct Layout {
    /// The panel's box in the document.
    bx: Rect,
    plot: Rect,
    x: Axis,
    y: Axis,
    x_ticks: AxisTicks,
    y_ticks: AxisTicks,
}

/// Panels stacked top to bottom in one SVG document, sharing left and right
/// plot edges so that their x axes line up.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// The document's `<title>`; each panel shows its own title.
    pub title: String,
    pub width: f64,
    /// Each panel with its height, px.
    pub panels: Vec<(LinePlot, f64)>,
}

impl Figure {
    pub fn new(title: impl Into<String>) -> Figure {
        Figure { title: title.into(), width: WIDTH, panels: Vec::new() }
    }

    pub fn with_panel(mut self, plot: LinePlot, height: f64) -> Figure {
        self.panels.push((plot, height));
        self
    }

    /// Total height, px.
    pub fn height(&self) -> f64 {
        self.panels.iter().map(|p| p.1).sum()
    }

    /// [`LinePlot::check`] on every panel.
    pub fn check(&self) -> Result<(), ReportError> {
        self.panels.iter().try_for_each(|(p, _)| p.check())
    }

    /// Checks the figure and writes it atomically to `path`.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), ReportError> {
        self.check()?;
        write_atomic(path, self.to_svg())
    }

    /// The figure as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let mut out = String::with_capacity(32 * 1024);
        self.render(&mut out).expect("formatting into a String cannot fail");
        out
    }

    fn render(&self, out: &mut String) -> fmt::Result {
        let panels: Vec<(&LinePlot, f64)> = self.panels.iter().map(|(p, h)| (p, *h)).collect();
        render_document(out, &self.title, self.width, &panels)
    }
}

/// An SVG document of `panels` stacked top to bottom, `width` px wide.
fn render_document(out: &mut String, title: &str, width: f64, panels: &[(&LinePlot, f64)]) -> fmt::Result {
    let (w, h) = (width, panels.iter().map(|p| p.1).sum::<f64>());
    writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
    writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}">"#,
        w = px(w),
        h = px(h)
    )?;
    writeln!(out, "<title>{}</title>", escape(title))?;
    writeln!(out, r#"<rect width="{}" height="{}" fill="white"/>"#, px(w), px(h))?;
    let mut boxes = Vec::new();
    let mut y = 0.0;
    for (_, ph) in panels {
        boxes.push(Rect { x0: 0.0, y0: y, x1: w, y1: y + ph });
        y += ph;
    }
    // First pass for each panel's own margins, then a common left and right edge.
    let first: Vec<Layout> = panels.iter().zip(&boxes).map(|((p, _), b)| p.layout(*b, None)).collect();
    let x0 = first.iter().map(|l| l.plot.x0).fold(0.0, f64::max);
    let x1 = first.iter().map(|l| l.plot.x1).fold(w, f64::min);
    for ((p, _), b) in panels.iter().zip(&boxes) {
        let layout = p.layout(*b, Some((x0, x1)));
        writeln!(out, r#"<g class="panel">"#)?;
        p.render_panel(out, &layout)?;
        writeln!(out, "</g>")?;
    }
    writeln!(out, "</svg>")
}

impl LinePlot {
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> LinePlot {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..LinePlot::default()
        }
    }

    /// Adds a series (builder style).
    pub fn with_series(mut self, series: Series) -> LinePlot {
        self.series.push(series);
        self
    }

    /// Reports what [`LinePlot::to_svg`] would otherwise quietly work around:
    /// an invalid fixed range (to_svg then fits the data), error bars that do
    /// not pair up with the points (to_svg draws the pairs that exist), and
    /// non-finite vertical markers or spans (to_svg skips them).
    pub fn check(&self) -> Result<(), ReportError> {
        let problem = |p: String| ReportError::Plot { plot: self.title.clone(), problem: p };
        for (axis, range, log) in [("x", self.x_range, self.x_log), ("y", self.y_range, self.y_log)] {
            if let Some((lo, hi)) = range {
                if !range_ok(lo, hi, log) {
                    return Err(problem(format!(
                        "{axis}_range ({lo}, {hi}) needs finite low < high{}",
                        if log { " and low > 0 on a log axis" } else { "" }
                    )));
                }
            }
        }
        for s in &self.series {
            if let Some(bars) = &s.error_bars {
                if bars.len() != s.points.len() {
                    return Err(problem(format!(
                        "series \"{}\" has {} error bars for {} points; give one (low, high) per point",
                        s.name,
                        bars.len(),
                        s.points.len()
                    )));
                }
                if let Some((i, (lo, hi))) = bars.iter().enumerate().find(|(_, (lo, hi))| lo > hi) {
                    return Err(problem(format!(
                        "series \"{}\" error bar {i} has low {lo} above high {hi}",
                        s.name
                    )));
                }
            }
        }
        if let Some(m) = self.vertical_markers.iter().find(|m| !m.x.is_finite()) {
            return Err(problem(format!("vertical marker \"{}\" is at x = {}", m.label, m.x)));
        }
        if let Some(s) = self.x_spans.iter().find(|s| !(s.lo.is_finite() && s.hi.is_finite() && s.lo < s.hi))
        {
            return Err(problem(format!(
                "span \"{}\" ({}, {}) needs finite low < high",
                s.label, s.lo, s.hi
            )));
        }
        Ok(())
    }

    /// Checks the plot and writes it atomically to `path`.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), ReportError> {
        self.check()?;
        write_atomic(path, self.to_svg())
    }

    /// The plot as a standalone 800×500 SVG document.
    pub fn to_svg(&self) -> String {
        let mut out = String::with_capacity(16 * 1024);
        render_document(&mut out, &self.title, WIDTH, &[(self, HEIGHT)])
            .expect("formatting into a String cannot fail");
        out
    }

    /// Whether x = 0 gets the slot at the left of a log axis.
    fn zero_slot_used(&self) -> bool {
        self.x_log
            && self.x_zero_slot
            && self.series.iter().any(|s| s.points.iter().any(|&(x, y)| x == 0.0 && y.is_finite()))
    }

    fn legend_entries(&self) -> Vec<LegendEntry> {
        legend::entries(&self.series, &self.x_spans)
    }

    fn render_panel(&self, out: &mut String, layout: &Layout) -> fmt::Result {
        let drawn: Vec<Drawn> = self
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| resolve_series(s, i, &layout.x, &layout.y, &layout.plot))
            .collect();
        let has_data =
            drawn.iter().any(|d| !d.lines.is_empty() || !d.markers.is_empty() || !d.bars.is_empty());
        let plot = layout.plot;

        for s in &self.x_spans {
            let (Some(a), Some(b)) = (layout.x.map(s.lo), layout.x.map(s.hi)) else { continue };
            let (a, b) = (a.max(plot.x0), b.min(plot.x1));
            if b <= a {
                continue;
            }
            writeln!(
                out,
                r#"<rect class="span" x="{}" y="{}" width="{}" height="{}" fill="{}" fill-opacity="0.18"/>"#,
                px(a),
                px(plot.y0),
                px(b - a),
                px(plot.y1 - plot.y0),
                s.colour.hex()
            )?;
        }
        self.render_grid(out, layout)?;

        let marker_labels = self.marker_labels(layout);
        for (mx, _, _, _, colour) in &marker_labels {
            let (class, stroke, style) = match colour {
                None => ("marker-line", "#666666".to_string(), r#" stroke-width="1" stroke-dasharray="5 4""#),
                Some(c) => ("instant-line", c.hex(), r#" stroke-width="1.5" stroke-dasharray="1.5 2.5""#),
            };
            writeln!(
                out,
                r#"<path class="{class}" d="M{x} {y0}V{y1}" stroke="{stroke}"{style} fill="none"/>"#,
                x = px(*mx),
                y0 = px(plot.y0),
                y1 = px(plot.y1)
            )?;
        }

        for (s, d) in self.series.iter().zip(&drawn) {
            render_series(out, s, d)?;
        }
        if !has_data {
            writeln!(
                out,
                r##"<text x="{}" y="{}" text-anchor="middle" font-size="18" fill="#888888">no data</text>"##,
                px((plot.x0 + plot.x1) / 2.0),
                px((plot.y0 + plot.y1) / 2.0)
            )?;
        }

        writeln!(
            out,
            r#"<rect class="frame" x="{}" y="{}" width="{}" height="{}" fill="none" stroke="{AXIS}" stroke-width="1" shape-rendering="crispEdges"/>"#,
            px(plot.x0),
            px(plot.y0),
            px(plot.x1 - plot.x0),
            px(plot.y1 - plot.y0)
        )?;
        if layout.x.zero_px.is_some() {
            self.render_axis_break(out, layout)?;
        }
        self.render_ticks(out, layout)?;
        for (mx, ty, anchor, label, colour) in marker_labels.iter().filter(|m| !m.3.is_empty()) {
            let tx = if *anchor == "start" { mx + 4.0 } else { mx - 4.0 };
            let (class, fill) = match colour {
                None => ("marker-label", TEXT.to_string()),
                Some(c) => ("instant-label", c.hex()),
            };
            // The white halo is a text of its own drawn first, not
            // `paint-order="stroke"`, which cairo-based renderers (rsvg,
            // cairosvg) ignore, painting the stroke over the glyphs.
            for (class, paint) in [
                (
                    "label-halo",
                    r#"fill="white" stroke="white" stroke-width="3" stroke-linejoin="round""#.to_string(),
                ),
                (class, format!(r#"fill="{fill}""#)),
            ] {
                writeln!(
                    out,
                    r#"<text class="{class}" x="{}" y="{}" text-anchor="{anchor}" font-size="{MARKER_FONT}" {paint}>{}</text>"#,
                    px(tx),
                    px(*ty),
                    escape(label)
                )?;
            }
        }
        let entries = self.legend_entries();
        match self.legend {
            LegendPlace::Hidden => {}
            LegendPlace::Inside => legend::render(out, &entries, layout.plot, None, &drawn, &marker_labels)?,
            LegendPlace::Right => legend::render(
                out,
                &entries,
                layout.plot,
                Some((layout.plot.x1 + LEGEND_GAP, layout.plot.y0)),
                &drawn,
                &marker_labels,
            )?,
        }
        self.render_titles(out, layout)
    }

    /// Ranges, plot rectangle and ticks inside the panel box `bx`. The left
    /// margin depends on the y tick labels, so y is ticked first; `edges`
    /// forces the plot's left and right pixel edges (to line up panels).
    fn layout(&self, bx: Rect, edges: Option<(f64, f64)>) -> Layout {
        let zero_slot = self.zero_slot_used();
        let valid = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let valid_x = |v: f64| valid(v, self.x_log) || (zero_slot && v == 0.0);
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|&(x, y)| valid_x(x) && valid(y, self.y_log))
            .collect();
        let markers = self.series.iter().any(|s| s.style.has_markers());
        let x_pad = if markers { 0.04 } else { 0.0 };
        let (x_lo, x_hi) = resolve_range(
            self.x_range,
            self.x_log,
            pts.iter().map(|p| p.0).filter(|&x| valid(x, self.x_log)),
            x_pad,
        );
        let in_x = |x: f64| (x >= x_lo && x <= x_hi) || (zero_slot && x == 0.0);
        let bar_ends = self.series.iter().flat_map(|s| {
            s.error_bars
                .iter()
                .flat_map(move |bars| s.points.iter().zip(bars.iter()))
                .filter(|((x, y), _)| valid_x(*x) && y.is_finite())
                .flat_map(|((x, _), (lo, hi))| [(*x, *lo), (*x, *hi)])
        });
        let ys: Vec<f64> = pts
            .iter()
            .copied()
            .chain(bar_ends.filter(|&(_, y)| valid(y, self.y_log)))
            .filter(|&(x, _)| in_x(x))
            .map(|p| p.1)
            .collect();
        let no_y_data = ys.is_empty();
        let (y_lo, y_hi) = resolve_range(self.y_range, self.y_log, ys.into_iter(), 0.05);
        // Without data an automatic range is made up: numbers on it would mislead.
        let blank_x = pts.is_empty() && !self.x_range.is_some_and(|(a, b)| range_ok(a, b, self.x_log));
        let blank_y = no_y_data && !self.y_range.is_some_and(|(a, b)| range_ok(a, b, self.y_log));

        let top = bx.y0
            + match self.title_lines(bx.x1 - bx.x0).0.len() {
                0 => 22.0,
                n => 46.0 + TITLE_LINE * (n as f64 - 1.0),
            };
        let bottom = bx.y1 - if self.x_label.is_empty() { 40.0 } else { 58.0 };
        let y_ticks = if blank_y {
            AxisTicks::default()
        } else if self.y_log {
            ticks::log_ticks(y_lo, y_hi, ((bottom - top) / 30.0) as usize)
        } else {
            ticks::linear_ticks(y_lo, y_hi, ((bottom - top) / 60.0).round() as usize)
        };
        let (left, right) = edges.unwrap_or_else(|| {
            let label_w = y_ticks.major.iter().map(|t| text_width(&t.label, TICK_FONT)).fold(0.0, f64::max);
            let label_room = if self.y_label.is_empty() { 8.0 } else { 30.0 };
            let left = bx.x0 + (label_room + label_w + 12.0).max(56.0);
            let legend_room = match self.legend {
                LegendPlace::Right => legend::width(&self.legend_entries()) + LEGEND_GAP,
                _ => 0.0,
            };
            (left, bx.x1 - 26.0 - legend_room)
        });
        let log_start = if zero_slot { left + ZERO_LOG_START } else { left };
        let mut x_ticks = if blank_x {
            AxisTicks::default()
        } else {
            x_ticks_fitting(x_lo, x_hi, self.x_log, right - log_start)
        };
        let zero_px = zero_slot.then_some(left + ZERO_SLOT_PX);
        if zero_slot {
            x_ticks.major.insert(0, Tick { value: 0.0, label: "0".into() });
        }
        let plot = Rect { x0: left, y0: top, x1: right, y1: bottom };
        Layout {
            bx,
            plot,
            x: Axis { lo: x_lo, hi: x_hi, log: self.x_log, px_lo: log_start, px_hi: plot.x1, zero_px },
            y: Axis { lo: y_lo, hi: y_hi, log: self.y_log, px_lo: plot.y1, px_hi: plot.y0, zero_px: None },
            x_ticks,
            y_ticks,
        }
    }

    /// The cut between the zero slot and the log scale: a white gap in the
    /// frame's top and bottom edges with two slanted strokes.
    fn render_axis_break(&self, out: &mut String, l: &Layout) -> fmt::Result {
        let x = l.plot.x0 + ZERO_BREAK_PX;
        let mut d = String::new();
        for y in [l.plot.y0, l.plot.y1] {
            writeln!(
                out,
                r#"<rect x="{}" y="{}" width="6" height="3" fill="white"/>"#,
                px(x - 3.0),
                px(y - 1.5)
            )?;
            for dx in [-3.0, 3.0] {
                write!(d, "M{} {}L{} {}", px(x + dx - 2.5), px(y + 5.0), px(x + dx + 2.5), px(y - 5.0))?;
            }
        }
        writeln!(out, r#"<path class="axis-break" d="{d}" stroke="{AXIS}" stroke-width="1.2" fill="none"/>"#)
    }

    fn render_grid(&self, out: &mut String, l: &Layout) -> fmt::Result {
        let p = l.plot;
        let mut minor = String::new();
        let mut major = String::new();
        for v in &l.x_ticks.minor {
            if let Some(x) = l.x.map(*v) {
                write!(minor, "M{} {}V{}", px(x), px(p.y0), px(p.y1))?;
            }
        }
        for v in &l.y_ticks.minor {
            if let Some(y) = l.y.map(*v) {
                write!(minor, "M{} {}H{}", px(p.x0), px(y), px(p.x1))?;
            }
        }
        for t in &l.x_ticks.major {
            if let Some(x) = l.x.map(t.value) {
                write!(major, "M{} {}V{}", px(x), px(p.y0), px(p.y1))?;
            }
        }
        for t in &l.y_ticks.major {
            if let Some(y) = l.y.map(t.value) {
                write!(major, "M{} {}H{}", px(p.x0), px(y), px(p.x1))?;
            }
        }
        for (class, d, colour) in [("grid-minor", minor, GRID_MINOR), ("grid-major", major, GRID_MAJOR)] {
            if !d.is_empty() {
                writeln!(
                    out,
                    r#"<path class="{class}" d="{d}" stroke="{colour}" stroke-width="1" fill="none" shape-rendering="crispEdges"/>"#
                )?;
            }
        }
        Ok(())
    }

    fn render_ticks(&self, out: &mut String, l: &Layout) -> fmt::Result {
        let p = l.plot;
        let mut d = String::new();
        for t in &l.x_ticks.major {
            if let Some(x) = l.x.map(t.value) {
                write!(d, "M{} {}v5", px(x), px(p.y1))?;
            }
        }
        for v in &l.x_ticks.minor {
            if let Some(x) = l.x.map(*v) {
                write!(d, "M{} {}v3", px(x), px(p.y1))?;
            }
        }
        for t in &l.y_ticks.major {
            if let Some(y) = l.y.map(t.value) {
                write!(d, "M{} {}h-5", px(p.x0), px(y))?;
            }
        }
        for v in &l.y_ticks.minor {
            if let Some(y) = l.y.map(*v) {
                write!(d, "M{} {}h-3", px(p.x0), px(y))?;
            }
        }
        if !d.is_empty() {
            writeln!(out, r#"<path class="ticks" d="{d}" stroke="{AXIS}" stroke-width="1" fill="none"/>"#)?;
        }
        for t in &l.x_ticks.major {
            if let Some(x) = l.x.map(t.value) {
                writeln!(
                    out,
                    r#"<text class="tick-label" x="{}" y="{}" text-anchor="middle" font-size="{TICK_FONT}" fill="{TEXT}">{}</text>"#,
                    px(x),
                    px(p.y1 + 19.0),
                    escape(&minus(&t.label))
                )?;
            }
        }
        for t in &l.y_ticks.major {
            if let Some(y) = l.y.map(t.value) {
                writeln!(
                    out,
                    r#"<text class="tick-label" x="{}" y="{}" text-anchor="end" font-size="{TICK_FONT}" fill="{TEXT}">{}</text>"#,
                    px(p.x0 - 8.0),
                    px(y + 4.0),
                    escape(&minus(&t.label))
                )?;
            }
        }
        if let Some(k) = l.x_ticks.multiplier_exp {
            writeln!(
                out,
                r#"<text class="multiplier" x="{}" y="{}" text-anchor="end" font-size="{TICK_FONT}" fill="{TEXT}">×10{}</text>"#,
                px(p.x1),
                px(p.y1 + 36.0),
                ticks::superscript(k)
            )?;
        }
        if let Some(k) = l.y_ticks.multiplier_exp {
            writeln!(
                out,
                r#"<text class="multiplier" x="{}" y="{}" text-anchor="start" font-size="{TICK_FONT}" fill="{TEXT}">×10{}</text>"#,
                px(p.x0),
                px(p.y0 - 6.0),
                ticks::superscript(k)
            )?;
        }
        Ok(())
    }

    fn render_titles(&self, out: &mut String, l: &Layout) -> fmt::Result {
        let p = l.plot;
        let (lines, size) = self.title_lines(l.bx.x1 - l.bx.x0);
        for (i, line) in lines.iter().enumerate() {
            // Centred over the plot area, as far as the panel's edges allow.
            let half = text_width(line, size) / 2.0 + 10.0;
            let (lo, hi) = (l.bx.x0 + half, l.bx.x1 - half);
            let cx = if lo <= hi { ((p.x0 + p.x1) / 2.0).clamp(lo, hi) } else { (l.bx.x0 + l.bx.x1) / 2.0 };
            writeln!(
                out,
                r#"<text class="title" x="{}" y="{}" text-anchor="middle" font-size="{size}" font-weight="bold" fill="{TEXT}">{}</text>"#,
                px(cx),
                px(l.bx.y0 + 28.0 + TITLE_LINE * i as f64),
                escape(line)
            )?;
        }
        if !self.x_label.is_empty() {
            let (text, size) = fit_text(&self.x_label, LABEL_FONT, p.x1 - p.x0 - 80.0);
            writeln!(
                out,
                r#"<text class="axis-label" x="{}" y="{}" text-anchor="middle" font-size="{size}" fill="{TEXT}">{}</text>"#,
                px((p.x0 + p.x1) / 2.0),
                px(l.bx.y1 - 12.0),
                escape(&text)
            )?;
        }
        if !self.y_label.is_empty() {
            let (text, size) = fit_text(&self.y_label, LABEL_FONT, p.y1 - p.y0);
            let (x, y) = (px(l.bx.x0 + 20.0), px((p.y0 + p.y1) / 2.0));
            writeln!(
                out,
                r#"<text class="axis-label" x="{x}" y="{y}" transform="rotate(-90 {x} {y})" text-anchor="middle" font-size="{size}" fill="{TEXT}">{}</text>"#,
                escape(&text)
            )?;
        }
        Ok(())
    }

    /// The title as one line, or as two at a smaller size when it is too
    /// long; each line is shrunk or truncated if it still does not fit.
    fn title_lines(&self, width: f64) -> (Vec<String>, f64) {
        let max_w = width - 20.0;
        let title = self.title.trim();
        if title.is_empty() {
            return (Vec::new(), TITLE_FONT);
        }
        if text_width(title, TITLE_FONT) <= max_w {
            return (vec![title.to_string()], TITLE_FONT);
        }
        // Break at the space that makes the longer half shortest.
        let split = title
            .char_indices()
            .filter(|&(_, c)| c == ' ')
            .map(|(i, _)| i)
            .min_by_key(|&i| title[..i].chars().count().max(title[i..].chars().count()));
        let Some(i) = split else {
            let (t, size) = fit_text(title, TITLE_FONT, max_w);
            return (vec![t], size);
        };
        let size = TITLE_FONT - 2.0;
        let (a, sa) = fit_text(title[..i].trim(), size, max_w);
        let (b, sb) = fit_text(title[i..].trim(), size, max_w);
        (vec![a, b], sa.min(sb))
    }

    /// Visible vertical markers as (pixel x, label baseline y, anchor, label,
    /// colour). Labels that would overlap go one line lower, up to four lines.
    fn marker_labels(&self, l: &Layout) -> Vec<MarkerLabel> {
        let mut out = Vec::new();
        let mut taken: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 4];
        let mut markers: Vec<&VerticalMarker> =
            self.vertical_markers.iter().filter(|m| l.x.contains(m.x)).collect();
        markers.sort_by(|a, b| a.x.total_cmp(&b.x));
        for m in markers {
            let Some(mx) = l.x.map(m.x) else { continue };
            if m.label.is_empty() {
                out.push((mx, l.plot.y0, "start", String::new(), m.colour));
                continue;
            }
            let w = text_width(&m.label, MARKER_FONT);
            let (anchor, span) = if mx + 4.0 + w <= l.plot.x1 - 2.0 {
                ("start", (mx, mx + 4.0 + w))
            } else {
                ("end", (mx - 4.0 - w, mx))
            };
            let level = (0..taken.len())
                .find(|&k| taken[k].iter().all(|&(a, b)| span.1 + 4.0 < a || span.0 > b + 4.0))
                .unwrap_or(taken.len() - 1);
            taken[level].push(span);
            let y = l.plot.y0 + 14.0 + 14.0 * level as f64;
            out.push((mx, y, anchor, m.label.clone(), m.colour));
        }
        out
    }
}

fn range_ok(lo: f64, hi: f64, log: bool) -> bool {
    lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0)
}

/// The user's range if valid, else the data's span padded by `pad` of it on
/// each side (in log10 on a log axis).
fn resolve_range(
    user: Option<(f64, f64)>,
    log: bool,
    values: impl Iterator<Item = f64>,
    pad: f64,
) -> (f64, f64) {
    if let Some((lo, hi)) = user {
        if range_ok(lo, hi, log) {
            return (lo, hi);
        }
    }
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        if b - a < 1e-9 {
            return (lo / 2.0, hi * 2.0);
        }
        let p = (b - a) * pad;
        (10f64.powf(a - p), 10f64.powf(b + p))
    } else {
        let scale = lo.abs().max(hi.abs());
        if hi - lo <= 1e-12 * scale || scale == 0.0 {
            return if scale == 0.0 { (-1.0, 1.0) } else { (lo - 0.1 * scale, hi + 0.1 * scale) };
        }
        let p = (hi - lo) * pad;
        (lo - p, hi + p)
    }
}

/// x ticks whose labels do not run into each other across `width` px.
fn x_ticks_fitting(lo: f64, hi: f64, log: bool, width: f64) -> AxisTicks {
    let fits = |t: &AxisTicks| {
        let total: f64 = t.major.iter().map(|t| text_width(&t.label, TICK_FONT) + 14.0).sum();
        total <= width
    };
    if log {
        let mut max_labels = (width / 60.0) as usize;
        loop {
            let t = ticks::log_ticks(lo, hi, max_labels);
            if fits(&t) || max_labels <= 2 {
                return t;
            }
            max_labels -= 1;
        }
    }
    let Some(mut step) = ticks::nice_step(hi - lo, (width / 100.0).round() as usize) else {
        return AxisTicks::default();
    };
    loop {
        let t = ticks::linear_ticks_with_step(lo, hi, step);
        if fits(&t) || t.major.len() <= 2 {
            return t;
        }
        step = ticks::coarser_step(step);
    }
}

/// Shrinks the font (down to 10 px) and then truncates with "…" to fit `max_w`.
pub(super) fn fit_text(text: &str, size: f64, max_w: f64) -> (String, f64) {
    let mut size = size;
    while text_width(text, size) > max_w && size > 10.0 {
        size -= 1.0;
    }
    if text_width(text, size) <= max_w {
        return (text.to_string(), size);
    }
    let keep = ((max_w / (0.62 * size)) as usize).saturating_sub(1);
    let mut t: String = text.chars().take(keep).collect();
    t.push('…');
    (t, size)
}

/// Tick labels with U+2212 MINUS SIGN, which is as wide as a digit and sits
/// at the height of a plus; the ASCII hyphen looks stunted next to numbers.
fn minus(label: &str) -> String {
    label.replace('-', "\u{2212}")
}
