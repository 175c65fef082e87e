//! The legend: one entry per named series (line sample, error bar, marker
//! as drawn), in the plot corner that hides the fewest data points.

use std::fmt::{self, Write as _};

use super::draw::{circle, dash, marker_radius, Drawn};
use super::geom::Rect;
use super::svg::{fit_text, MarkerLabel, Series, LEGEND_FONT, MARKER_FONT, TEXT};
use super::xml::{escape, px, text_width};

pub(super) fn render(
    out: &mut String,
    series: &[Series],
    plot: Rect,
    drawn: &[Drawn],
    marker_labels: &[MarkerLabel],
) -> fmt::Result {
    let entries: Vec<(&Series, &Drawn, String)> = series
        .iter()
        .zip(drawn)
        .filter(|(s, _)| !s.name.is_empty())
        .map(|(s, d)| (s, d, fit_text(&s.name, LEGEND_FONT, 260.0).0))
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    const ROW: f64 = 18.0;
    const SAMPLE: f64 = 26.0;
    let text_w = entries.iter().map(|e| text_width(&e.2, LEGEND_FONT)).fold(0.0, f64::max);
    let w = 8.0 + SAMPLE + 6.0 + text_w + 8.0;
    let h = 6.0 + ROW * entries.len() as f64 + 2.0;
    let b = place(plot, w, h, drawn, marker_labels);
    writeln!(out, r#"<g class="legend">"#)?;
    writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" rx="3" fill="white" fill-opacity="0.9" stroke="#bbbbbb" stroke-width="1"/>"##,
        px(b.x0),
        px(b.y0),
        px(w),
        px(h)
    )?;
    for (i, (s, d, name)) in entries.iter().enumerate() {
        let cy = b.y0 + 6.0 + ROW * (i as f64 + 0.5);
        let x0 = b.x0 + 8.0;
        writeln!(out, r#"<g class="legend-entry">"#)?;
        if s.style.has_line() {
            writeln!(
                out,
                r#"<path class="legend-sample" d="M{} {}h{SAMPLE}" stroke="{}" stroke-width="2"{} fill="none"/>"#,
                px(x0),
                px(cy),
                d.colour,
                dash(s.style)
            )?;
        }
        if s.error_bars.is_some() {
            writeln!(
                out,
                r#"<path class="legend-sample" d="M{x} {}V{}M{} {}h8M{} {}h8" stroke="{}" stroke-width="1.5" fill="none"/>"#,
                px(cy - 6.0),
                px(cy + 6.0),
                px(x0 + SAMPLE / 2.0 - 4.0),
                px(cy - 6.0),
                px(x0 + SAMPLE / 2.0 - 4.0),
                px(cy + 6.0),
                d.colour,
                x = px(x0 + SAMPLE / 2.0)
            )?;
        }
        if s.style.has_markers() {
            writeln!(
                out,
                r#"<path class="legend-sample" d="{}" fill="{}" stroke="white" stroke-width="0.8"/>"#,
                circle(x0 + SAMPLE / 2.0, cy, marker_radius(s.style)),
                d.colour
            )?;
        }
        writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="{LEGEND_FONT}" fill="{TEXT}">{}</text>"#,
            px(x0 + SAMPLE + 6.0),
            px(cy + 4.0),
            escape(name)
        )?;
        writeln!(out, "</g>")?;
    }
    writeln!(out, "</g>")
}

/// The corner (top-right, top-left, bottom-right, bottom-left) where a
/// `w`×`h` legend covers the fewest drawn points; marker labels count heavily.
fn place(plot: Rect, w: f64, h: f64, drawn: &[Drawn], marker_labels: &[MarkerLabel]) -> Rect {
    const INSET: f64 = 10.0;
    let corners = [
        (plot.x1 - INSET - w, plot.y0 + INSET),
        (plot.x0 + INSET, plot.y0 + INSET),
        (plot.x1 - INSET - w, plot.y1 - INSET - h),
        (plot.x0 + INSET, plot.y1 - INSET - h),
    ];
    let mut samples: Vec<(f64, f64)> = Vec::new();
    for d in drawn {
        for line in &d.lines {
            for seg in line.windows(2) {
                let (a, b) = (seg[0], seg[1]);
                let n = ((b.0 - a.0).hypot(b.1 - a.1) / 8.0).ceil().max(1.0) as usize;
                samples.extend((0..n).map(|k| {
                    let t = k as f64 / n as f64;
                    (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
                }));
            }
            samples.extend(line.last().copied());
        }
        samples.extend(&d.markers);
        samples.extend(d.bars.iter().flat_map(|b| [(b.0, b.1), (b.0, b.2)]));
    }
    let label_boxes: Vec<Rect> = marker_labels
        .iter()
        .map(|(mx, y, anchor, label)| {
            let tw = text_width(label, MARKER_FONT);
            let x0 = if *anchor == "start" { mx + 4.0 } else { mx - 4.0 - tw };
            Rect { x0, y0: y - MARKER_FONT, x1: x0 + tw, y1: y + 3.0 }
        })
        .collect();
    let mut best = (usize::MAX, corners[0]);
    for (x0, y0) in corners {
        let r = Rect { x0, y0, x1: x0 + w, y1: y0 + h };
        let score = samples.iter().filter(|&&p| r.contains(p)).count()
            + 1000 * label_boxes.iter().filter(|b| b.overlaps(&r)).count();
        if score < best.0 {
            best = (score, (x0, y0));
        }
    }
    let (x0, y0) = best.1;
    Rect { x0, y0, x1: x0 + w, y1: y0 + h }
}
