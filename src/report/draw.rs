//! Drawing one series: data points resolved to pixels (clipped lines,
//! visible markers, error bars cut at the plot edge), then written as one
//! `<path>` each for line, error bars and markers.

use std::fmt::{self, Write as _};

use super::geom::{polylines, Axis, Rect};
use super::svg::{MarkerShape, Series, Style, OKABE_ITO};
use super::xml::{push_px, px};

/// A series resolved to pixels.
pub(super) struct Drawn {
    pub colour: String,
    pub lines: Vec<Vec<(f64, f64)>>,
    pub markers: Vec<(f64, f64)>,
    /// x, y of the low and high end, and whether each end is a real end
    /// (gets a cap) rather than cut at the plot edge.
    pub bars: Vec<(f64, f64, f64, bool, bool)>,
}

/// Markers closer than this on average (px along x) are drawn small.
const DENSE_PX: f64 = 6.0;

pub(super) fn marker_radius(style: Style, shape: MarkerShape, dense: bool) -> f64 {
    let r = if dense {
        2.2
    } else if style == Style::Markers {
        4.0
    } else {
        3.0
    };
    // Same area as the circle would have, roughly: corners reach further.
    match shape {
        MarkerShape::Circle => r,
        MarkerShape::Square => 0.9 * r,
        MarkerShape::Diamond => 1.3 * r,
        MarkerShape::Triangle => 1.3 * r,
    }
}

/// Fill and stroke attributes of markers: solid with a thin white edge
/// (none when dense, where edges would grey the colour), or hollow (an
/// outline only, so what lies under it shows).
pub(super) fn marker_paint(colour: &str, hollow: bool, dense: bool) -> String {
    if hollow {
        format!(r#"fill="none" stroke="{colour}" stroke-width="1.8""#)
    } else if dense {
        format!(r#"fill="{colour}" stroke="none""#)
    } else {
        format!(r#"fill="{colour}" stroke="white" stroke-width="0.8""#)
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

/// One marker of `shape` centred on (x, y) with "radius" r, as path data.
pub(super) fn marker_path(shape: MarkerShape, x: f64, y: f64, r: f64) -> String {
    match shape {
        MarkerShape::Circle => circle(x, y, r),
        MarkerShape::Square => {
            format!("M{} {}H{}V{}H{}Z", px(x - r), px(y - r), px(x + r), px(y + r), px(x - r))
        }
        MarkerShape::Diamond => format!(
            "M{} {}L{} {}L{} {}L{} {}Z",
            px(x),
            px(y - r),
            px(x + r),
            px(y),
            px(x),
            px(y + r),
            px(x - r),
            px(y)
        ),
        MarkerShape::Triangle => format!(
            "M{} {}L{} {}L{} {}Z",
            px(x),
            px(y - r),
            px(x + 0.87 * r),
            px(y + 0.5 * r),
            px(x - 0.87 * r),
            px(y + 0.5 * r)
        ),
    }
}

pub(super) fn resolve_series(s: &Series, index: usize, x: &Axis, y: &Axis, plot: &Rect) -> Drawn {
    let colour = s.colour.unwrap_or(OKABE_ITO[index % OKABE_ITO.len()]).hex();
    let mapped: Vec<Option<(f64, f64)>> =
        s.points.iter().map(|&(dx, dy)| Some((x.map(dx)?, y.map(dy)?))).collect();
    // A point in the zero slot of a log axis stands apart: no line joins it.
    let lines = if s.style.has_line() {
        let unjoined: Vec<Option<(f64, f64)>> = s
            .points
            .iter()
            .zip(&mapped)
            .map(|(&(dx, _), m)| if x.is_zero_slot(dx) { None } else { *m })
            .collect();
        polylines(&unjoined, plot)
    } else {
        Vec::new()
    };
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
                path.push(if i == 0 { 'M' } else { 'L' });
                push_px(&mut path, p.0);
                path.push(' ');
                push_px(&mut path, p.1);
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
        let (lo, hi) =
            d.markers.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let dense = d.markers.len() > 1 && (hi - lo) / (d.markers.len() - 1) as f64 <= DENSE_PX;
        let r = marker_radius(s.style, s.marker, dense);
        let path: String = d.markers.iter().map(|&(x, y)| marker_path(s.marker, x, y, r)).collect();
        writeln!(
            out,
            r#"<path class="series-markers" data-shape="{}" d="{path}" {}/>"#,
            s.marker.name(),
            marker_paint(&d.colour, s.hollow, dense)
        )?;
    }
    Ok(())
}
