//! Numeric readouts over the scope window: current, peak and RMS of every
//! trace, and per actuator an unmistakable SAT (at its limit) or 0V mark
//! with the fraction of the last second spent there.

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::{style, text};
use crate::tui::app::{App, ACTUATOR_0, ACTUATOR_1, SENSOR_0, SENSOR_1, TIP_REL};

fn num(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.4}")
    }
}

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let frozen = if app.scope.frozen { ", FROZEN" } else { "" };
    let columns = format!("{:<5}{:>8}{:>8}{:>8}  state lim% 0V%", "", "now", "peak", "RMS");
    // The window, where there is room (the scope's axis says it too).
    let window = format!("  (last {} s{frozen})", app.scope.window_s());
    let head =
        if columns.len() + window.len() <= usize::from(area.width) { columns + &window } else { columns };
    let mut lines = vec![Line::styled(head, style::dim(theme))];
    let mut rows = vec![(SENSOR_0, "s0 V"), (SENSOR_1, "s1 V"), (ACTUATOR_0, "a0 V"), (ACTUATOR_1, "a1 V")];
    if app.config.simulated {
        rows.push((TIP_REL, "tipmm"));
    }
    for (t, name) in rows {
        let s = app.scope.fold.stats(t);
        let (now, peak, rms) = s.map_or((f64::NAN, f64::NAN, f64::NAN), |s| (s.current, s.peak_abs, s.rms));
        let mut spans = vec![
            Span::styled(format!("{name:<5}"), style::trace(theme, t)),
            Span::raw(format!("{:>8}{:>8}{:>8}", num(now), num(peak), num(rms))),
        ];
        if t == ACTUATOR_0 || t == ACTUATOR_1 {
            let i = t - ACTUATOR_0;
            let sat = &app.saturation;
            let (zero, limit) = sat.fractions(i);
            spans.push(Span::raw("  "));
            if !app.armed {
                // Disarmed: at 0 V because the loop holds it there, not clipped.
                spans.push(Span::styled("off", style::dim(theme)));
            } else if sat.now_limit[i] {
                spans.push(Span::styled("SAT", style::saturated(theme)));
            } else if sat.now_zero[i] {
                spans.push(Span::styled("0V ", style::at_zero(theme)));
            } else {
                spans.push(Span::raw("ok "));
            }
            let lim_style = if limit > 0.0 { style::saturated(theme) } else { style::dim(theme) };
            spans.push(Span::styled(format!("{:>5.0}", 100.0 * limit), lim_style));
            spans.push(Span::styled(format!("{:>4.0}", 100.0 * zero), style::dim(theme)));
        }
        if t == TIP_REL {
            spans.push(Span::styled("  sim truth", style::dim(theme)));
        }
        lines.push(Line::from(spans));
    }
    text::lines(frame, area, lines);
}
