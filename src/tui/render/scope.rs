//! The live scope: up to three stacked charts (sensor volts, actuator
//! volts, and on the simulated bench the true tip displacement relative to
//! the base, on its own axis), drawn straight from the per-column min/max
//! fold so that every peak reaches the screen. Each fold column is one dot
//! column (two per cell in braille, one in ASCII); a column draws the span
//! from its minimum to its maximum joined to the previous column's last
//! value, like an oscilloscope's trace.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::style::{self, TRACE_MARKS};
use super::text;
use super::Y_LABEL_W;
use crate::tui::app::TRACES;
use crate::tui::app::{
    App, SweepMode, Theme, ACTUATOR_0, ACTUATOR_1, SENSOR_0, SENSOR_1, TIP_REL, TRACE_NAMES,
};
use crate::tui::fold::ColumnFold;

/// One chart: its title, traces and how its automatic range is shaped.
struct Chart {
    title: &'static str,
    traces: &'static [usize],
    /// Symmetric about 0 (bipolar signals) or from 0 up (actuators).
    symmetric: bool,
    min_half_span: f64,
}

const CHARTS: [Chart; 3] = [
    Chart { title: "sensor V", traces: &[SENSOR_0, SENSOR_1], symmetric: true, min_half_span: 0.1 },
    Chart { title: "actuator V", traces: &[ACTUATOR_0, ACTUATOR_1], symmetric: false, min_half_span: 1.0 },
    Chart {
        title: "tip - base mm (simulated truth)",
        traces: &[TIP_REL],
        symmetric: true,
        min_half_span: 0.01,
    },
];

fn chart_count(app: &App) -> usize {
    if app.config.simulated {
        3
    } else {
        2
    }
}

/// The 1-2-5 number at or above `x`.
fn nice_ceil(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let k = [1.0, 2.0, 5.0, 10.0].into_iter().find(|k| m <= *k + 1e-9).unwrap_or(10.0);
    k * p
}

fn auto_range(fold: &ColumnFold<TRACES>, chart: &Chart) -> (f64, f64) {
    let (lo, hi) = fold.range(chart.traces).unwrap_or((0.0, 0.0));
    if chart.symmetric {
        let m = nice_ceil(lo.abs().max(hi.abs()).max(chart.min_half_span));
        (-m, m)
    } else {
        (lo.min(0.0), nice_ceil(hi.max(chart.min_half_span)))
    }
}

/// The automatic Y ranges of the three charts now (what `y` holds).
pub fn auto_ranges(app: &App) -> [(f64, f64); 3] {
    [0, 1, 2].map(|i| auto_range(&app.scope.fold, &CHARTS[i]))
}

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let n = chart_count(app);
    let constraints: Vec<Constraint> = (0..n).map(|_| Constraint::Ratio(1, n as u32)).collect();
    let rects = Layout::vertical(constraints).split(area);
    let theme = app.config.theme;
    for (i, rect) in rects.iter().enumerate() {
        let last = i + 1 == n;
        let range = match app.scope.manual {
            Some(r) => r[i],
            None => auto_range(&app.scope.fold, &CHARTS[i]),
        };
        render_chart(frame.buffer_mut(), *rect, app, &CHARTS[i], range, last, theme);
    }
}

fn fmt_axis(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

fn render_chart(
    buf: &mut Buffer,
    area: Rect,
    app: &App,
    chart: &Chart,
    (lo, hi): (f64, f64),
    x_axis: bool,
    theme: Theme,
) {
    if area.height < 2 || area.width <= Y_LABEL_W + 2 {
        return;
    }
    // Title line with the legend: the trace marks say which is which without colour.
    let mut spans = style::title_line(theme, chart.title, 0);
    spans.truncate(1);
    for &t in chart.traces {
        // One trace draws no mark of its own (braille, or ASCII levels): its name only.
        let entry = if chart.traces.len() == 1 {
            format!("{}  ", TRACE_NAMES[t])
        } else {
            format!("{} {}  ", TRACE_MARKS[t], TRACE_NAMES[t])
        };
        spans.push(Span::styled(entry, style::trace(theme, t)));
    }
    if app.scope.manual.is_some() {
        spans.push(Span::styled("Y held ", style::dim(theme)));
    }
    text::put_line(buf, area.x, area.y, &Line::from(spans), area.width);

    let plot_h = area.height - 1 - u16::from(x_axis);
    if plot_h == 0 {
        return;
    }
    let plot = Rect::new(area.x + Y_LABEL_W, area.y + 1, area.width - Y_LABEL_W, plot_h);
    // Y labels: top, middle, bottom.
    let label = |buf: &mut Buffer, row: u16, v: f64| {
        let s = format!("{:>w$} ", fmt_axis(v), w = usize::from(Y_LABEL_W) - 1);
        buf.set_stringn(area.x, row, s, usize::from(Y_LABEL_W), style::dim(theme));
    };
    label(buf, plot.y, hi);
    if plot_h >= 3 {
        label(buf, plot.y + plot_h / 2, 0.5 * (lo + hi));
    }
    if plot_h >= 2 {
        label(buf, plot.y + plot_h - 1, lo);
    }
    draw_traces(buf, plot, app, chart, (lo, hi), theme);
    if x_axis {
        let w = app.scope.window_s();
        let (left, right) = match app.scope.mode {
            SweepMode::Roll => (format!("-{} s", fmt_axis(w)), "now".to_string()),
            SweepMode::Sweep => ("0 s".to_string(), format!("{} s", fmt_axis(w))),
        };
        let row = area.y + area.height - 1;
        let mode = match app.scope.mode {
            SweepMode::Roll => "roll",
            SweepMode::Sweep => "sweep",
        };
        let frozen = if app.scope.frozen { "  FROZEN" } else { "" };
        let mid = format!("{mode} {} s{frozen}", fmt_axis(w));
        buf.set_stringn(plot.x, row, &left, usize::from(plot.width), style::dim(theme));
        let rx = plot.x + plot.width.saturating_sub(right.len() as u16);
        buf.set_string(rx, row, &right, style::dim(theme));
        let mx = plot.x + (plot.width.saturating_sub(mid.len() as u16)) / 2;
        let mid_style = if app.scope.frozen { style::warning(theme) } else { style::dim(theme) };
        buf.set_string(mx, row, &mid, mid_style);
    }
}

/// Braille dot bits, by (dot column 0..2, dot row 0..4).
const BRAILLE: [[u8; 4]; 2] = [[0x01, 0x02, 0x04, 0x40], [0x08, 0x10, 0x20, 0x80]];

fn draw_traces(buf: &mut Buffer, plot: Rect, app: &App, chart: &Chart, (lo, hi): (f64, f64), theme: Theme) {
    // Braille dots carry no mark of their own: with colours off, a chart of
    // several traces uses the ASCII marks so the traces stay told apart.
    let braille = theme.braille && (theme.color || chart.traces.len() == 1);
    // ASCII, one trace: three levels a cell (' - _), a span over levels |.
    let levels = !braille && chart.traces.len() == 1;
    let (sx, sy) = if braille {
        (2usize, 4usize)
    } else if levels {
        (1, 3)
    } else {
        (1, 1)
    };
    let dots_w = usize::from(plot.width) * sx;
    let dots_h = usize::from(plot.height) * sy;
    let cells = usize::from(plot.width) * usize::from(plot.height);
    // Per cell: braille bits and the trace drawn last there (ASCII: the mark).
    let mut bits = vec![0u8; cells];
    let mut owner: Vec<Option<usize>> = vec![None; cells];
    let span = if hi > lo { hi - lo } else { 1.0 };
    let to_row = |v: f64| -> usize {
        let r = ((hi - v) / span * (dots_h as f64 - 1.0)).round();
        r.clamp(0.0, dots_h as f64 - 1.0) as usize
    };
    // Zero line.
    if lo < 0.0 && hi > 0.0 {
        let row = to_row(0.0) / sy;
        let ch = if theme.braille { "·" } else { "." };
        for x in 0..plot.width {
            buf.set_string(plot.x + x, plot.y + row as u16, ch, style::dim(theme));
        }
    }
    let fold = &app.scope.fold;
    let cols = fold.columns();
    let Some(newest) = fold.newest().map(|c| c.index) else { return };
    let position = |index: i64| -> usize {
        match app.scope.mode {
            SweepMode::Roll => (cols as i64 - 1 - (newest - index)).max(0) as usize,
            SweepMode::Sweep => index.rem_euclid(cols as i64) as usize,
        }
    };
    let gap = (newest + 1).rem_euclid(cols as i64) as usize;
    for &t in chart.traces {
        let mut prev: Option<(i64, f64)> = None;
        for c in fold.iter() {
            if !c.has(t) {
                prev = None;
                continue;
            }
            let p = position(c.index);
            if app.scope.mode == SweepMode::Sweep && p == gap && c.index != newest {
                prev = None;
                continue;
            }
            let (mut vmin, mut vmax) = (c.min[t], c.max[t]);
            // Join to the previous column, but not across the sweep's wrap.
            if let Some((pi, last)) = prev {
                let wrapped = app.scope.mode == SweepMode::Sweep && p == 0;
                if pi + 1 == c.index && !wrapped {
                    vmin = vmin.min(last);
                    vmax = vmax.max(last);
                }
            }
            prev = Some((c.index, c.last[t]));
            let x = p * dots_w / cols.max(1);
            if x >= dots_w {
                continue;
            }
            let (r0, r1) = (to_row(vmax), to_row(vmin));
            for r in r0..=r1 {
                let cell = (r / sy) * usize::from(plot.width) + x / sx;
                bits[cell] |= if braille { BRAILLE[x % 2][r % 4] } else { 1 << (r % sy) };
                owner[cell] = Some(t);
            }
        }
    }
    for (i, o) in owner.iter().enumerate() {
        let Some(t) = *o else { continue };
        let x = plot.x + (i % usize::from(plot.width)) as u16;
        let y = plot.y + (i / usize::from(plot.width)) as u16;
        let mut tmp = [0u8; 4];
        let symbol: &str = if braille {
            char::from_u32(0x2800 + u32::from(bits[i])).unwrap_or(' ').encode_utf8(&mut tmp)
        } else {
            match bits[i] {
                _ if !levels => TRACE_MARKS[t].encode_utf8(&mut tmp),
                1 => "'",
                2 => "-",
                4 => "_",
                _ => "|",
            }
        };
        buf[(x, y)].set_symbol(symbol).set_style(style::trace(theme, t));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ceilings() {
        assert_eq!(nice_ceil(0.9), 1.0);
        assert_eq!(nice_ceil(1.2), 2.0);
        assert_eq!(nice_ceil(3.0), 5.0);
        assert_eq!(nice_ceil(7.0), 10.0);
        assert_eq!(nice_ceil(350.0), 500.0);
    }
}
