//! Drawing one series: data points resolved to pixels (clipped lines,
//! visible markers, error bars cut at the plot edge), then written as one
//! `<path>` each for line, error bars and markers.

use std::fmt::{self, Write as _};

use super::geom::{polylines, Axis, Rect};
use super::svg::{Series, Style, OKABE_ITO};
use super::xml::px;

/// A series resolved to pixels.
pub(super) struct Drawn {
    pub colour: String,
    pub lines: Vec<Vec<(f64, f64)>>,
    pub markers: Vec<(f64, f64)>,
    /// x, y of the low and high end, and whether each end is a real end
    /// (gets a cap) rather than cut at the plot edge.
    pub bars: Vec<(f64, f64, f64, bool, bool)>,
}

pub(super) fn marker_radius(style: Style) -> f64 {
    if style == Style::Markers {
        4.0
    } else {
        3.0
    }
}

pub(super) fn dash(style: Style) -> &'static str {
    if style == Style::Dashed {
        r#" stroke-dasharray="7 4""#
    } else {
        ""
    }
}

/// A circle as two arcs, so all markers of a series fit in one `<path>`.
pub(super) fn circle(x: f64, y: f64, r: f64) -> String {
    format!("M{} {}a{r} {r} 0 1 0 {d} 0a{r} {r} 0 1 0 -{d} 0", px(x - r), px(y), d = 2.0 * r)
}

pub(super) fn resolve_series(s: &Series, index: usize, x: &Axis, y: &Axis, plot: &Rect) -> Drawn {
    let colour = s.colour.unwrap_or(OKABE_ITO[index % OKABE_ITO.len()]).hex();
    let mapped: Vec<Option<(f64, f64)>> =
        s.points.iter().map(|&(dx, dy)| Some((x.map(dx)?, y.map(dy)?))).collect();
    let lines = if s.style.has_line() { polylines(&mapped, plot) } else { Vec::new() };
    let markers = if s.style.has_markers() {
        mapped.iter().flatten().copied().filter(|&p| plot.contains(p)).collect()
    } else {
        Vec::new()
    };
    let mut bars = Vec::new();
    if let Some(eb) = &s.error_bars {
        for (m, &(lo, hi)) in mapped.iter().zip(eb) {
            let Some((bx, _)) = m else { continue };
            if !(plot.x0..=plot.x1).contains(bx) || lo.is_nan() || hi.is_nan() {
                continue;
            }
            // Below zero on a log axis, or beyond the range: run to the edge, no cap.
            let y_lo = y.map(lo).unwrap_or(f64::INFINITY);
            let y_hi = y.map(hi).unwrap_or(f64::NEG_INFINITY);
            let (a, b) = (y_lo.min(plot.y1), y_hi.max(plot.y0));
            if a < plot.y0 || b > plot.y1 {
                continue;
            }
            bars.push((*bx, a, b, y_lo <= plot.y1, y_hi >= plot.y0));
        }
    }
    Drawn { colour, lines, markers, bars }
}

pub(super) fn render_series(out: &mut String, s: &Series, d: &Drawn) -> fmt::Result {
    if !d.lines.is_empty() {
        let mut path = String::new();
        for line in &d.lines {
            for (i, p) in line.iter().enumerate() {
                write!(path, "{}{} {}", if i == 0 { 'M' } else { 'L' }, px(p.0), px(p.1))?;
            }
        }
        writeln!(
            out,
            r#"<path class="series-line" d="{path}" stroke="{}" stroke-width="1.8"{} stroke-linejoin="round" stroke-linecap="round" fill="none"/>"#,
            d.colour,
            dash(s.style)
        )?;
    }
    if !d.bars.is_empty() {
        let mut path = String::new();
        for &(x, lo, hi, cap_lo, cap_hi) in &d.bars {
            write!(path, "M{} {}V{}", px(x), px(lo), px(hi))?;
            for (cap, y) in [(cap_lo, lo), (cap_hi, hi)] {
                if cap {
                    write!(path, "M{} {}h8", px(x - 4.0), px(y))?;
                }
            }
        }
        writeln!(
            out,
            r#"<path class="error-bars" d="{path}" stroke="{}" stroke-width="1.5" fill="none"/>"#,
            d.colour
        )?;
    }
    if !d.markers.is_empty() {
        let r = marker_radius(s.style);
        let path: String = d.markers.iter().map(|&(x, y)| circle(x, y, r)).collect();
        writeln!(
            out,
            r#"<path class="series-markers" d="{path}" fill="{}" stroke="white" stroke-width="0.8"/>"#,
            d.colour
        )?;
    }
    Ok(())
}
