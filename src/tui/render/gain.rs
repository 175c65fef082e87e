//! The gain panel: Kp applied and selected, the steps and range, and what
//! the model predicts at the selected gain before it is applied.

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::{style, text};
use crate::tui::app::{App, Mode};
use crate::tui::update::{fmt_kp, fmt_limit};

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let p = &app.prediction;
    let (fine, coarse) = app.config.kp_steps();
    let mut lines = vec![Line::from(style::title_line(theme, "Gain Kp (V/V)", area.width))];
    lines.push(Line::from(vec![
        Span::raw(format!("applied {:<8}", fmt_kp(app.kp_applied))),
        match &app.mode {
            Mode::KpEntry(text) => Span::styled(format!("type Kp: {text}_"), style::warning(theme)),
            _ => Span::styled(format!("selected {}", fmt_kp(app.kp_selected)), style::title(theme)),
        },
    ]));
    lines.push(Line::styled(
        format!("step {}/{}  range 0..{}", fmt_kp(fine), fmt_kp(coarse), fmt_kp(app.config.kp_max)),
        style::dim(theme),
    ));
    let limit = fmt_limit(p.stability_limit);
    let verdict = if p.stable {
        Span::styled(" STABLE ", style::good(theme))
    } else {
        Span::styled(" UNSTABLE ", style::warning(theme))
    };
    lines.push(Line::from(vec![Span::raw(format!("model at {}:", fmt_kp(p.kp))), verdict]));
    lines.push(Line::raw(format!("  limit Kp {limit}  |z| {:.4}", p.spectral_radius)));
    if p.kp > 0.0 {
        let sat = format!("  at limit when |v| > {:.3} V", p.saturates_above_v);
        lines.push(Line::raw(sat));
    } else {
        lines.push(Line::raw("  Kp 0: actuators stay at 0 V"));
    }
    match (p.relay_from_kp, p.smallest_reading_v) {
        (Some(k), Some(v)) => {
            let text = format!("  relay from Kp {} (v_min {v:.2} V)", fmt_kp(k.round()));
            let s = if p.relay_like() { style::warning(theme) } else { style::dim(theme) };
            lines.push(Line::styled(if p.relay_like() { format!("{text}: NOW") } else { text }, s));
        }
        _ => lines.push(Line::styled("  ideal chain: no dead zone", style::dim(theme))),
    }
    match &p.excitation {
        Some(e) => {
            lines.push(Line::raw(format!(
                "  sine {:.2} Hz: |v| ~ {:.3} V",
                e.frequency_hz, e.sensor_amplitude_v
            )));
            let s = if e.at_limit_fraction > 0.0 { style::warning(theme) } else { Style::new() };
            lines.push(Line::styled(
                format!("  Kp*|v| {:.0} V, at limit {:.0}%", e.actuator_peak_v, 100.0 * e.at_limit_fraction),
                s,
            ));
        }
        None if !p.stable => lines.push(Line::styled("  no steady state: it grows", style::warning(theme))),
        None => {}
    }
    text::lines(frame, area, text::fit(lines, area.width));
}

use ratatui::style::Style;
