//! The excitation panel and the loop-health panel (always visible).

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::{style, text};
use crate::control::LoopCpu;
use crate::tui::app::App;

pub fn render_excitation(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let mut lines = vec![Line::from(style::title_line(theme, "Excitation", area.width))];
    if app.config.simulated {
        match app.excitation_on {
            Some((f, a)) => lines.push(Line::from(vec![
                Span::styled(" ON ", style::warning(theme)),
                Span::raw(format!(" sine {f:.3} Hz {:.1} um", a * 1e6)),
            ])),
            None => match app.motion_on.and_then(|i| app.config.motions.get(i)) {
                _ if app.measuring() => lines.push(Line::from(vec![
                    Span::styled(" ON ", style::warning(theme)),
                    Span::raw(" driven by the measurement"),
                ])),
                Some(name) => lines.push(Line::from(vec![
                    Span::styled(" ON ", style::warning(theme)),
                    Span::raw(format!(" {name} (profile motion)")),
                ])),
                None => lines.push(Line::from(vec![
                    Span::styled("OFF", style::dim(theme)),
                    Span::raw("  base at rest"),
                ])),
            },
        }
        let (f, a) = app.excitation;
        lines.push(Line::styled(format!("x: sine {f:.3} Hz {:.1} um", a * 1e6), style::dim(theme)));
        if let Some(name) = app.config.motions.get(app.motion) {
            lines.push(Line::styled(
                format!("X: {name} (p: next of {})", app.config.motions.len()),
                style::dim(theme),
            ));
        }
    } else {
        lines.push(Line::raw("external: shaker or robot"));
        lines.push(Line::styled("(x/s do not drive it)", style::dim(theme)));
    }
    text::lines(frame, area, text::fit(lines, area.width));
}

pub fn render_health(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let mut lines = vec![Line::from(style::title_line(theme, "Loop health", area.width))];
    // The bench, shorter (without its parenthesis) when the panel is short.
    let full = text::wrap(&app.config.backend, usize::from(area.width), "  ");
    let short = app.config.backend.split(" (").next().unwrap_or_default().to_string();
    let rows_needed = 1 + full.len() + if app.stats.is_some() { 4 } else { 1 };
    if rows_needed <= usize::from(area.height) {
        lines.extend(full.into_iter().map(Line::raw));
    } else {
        lines.extend(text::wrap(&short, usize::from(area.width), "  ").into_iter().map(Line::raw));
    }
    let us = |v: f64| if v < 10.0 { format!("{v:.1}") } else { format!("{v:.0}") };
    match &app.stats {
        Some(s) => {
            let mut rate =
                vec![Span::raw(format!("rate {:.1} of {:.0} Hz", s.achieved_rate_hz, s.nominal_rate_hz))];
            // The CPU the loop has to itself, or that it did not get (the
            // notice and the exit line give the kernel's reason).
            match &app.config.loop_cpu {
                LoopCpu::Any => {}
                LoopCpu::Pinned(c) => rate.push(Span::styled(format!("  CPU {c}"), style::dim(theme))),
                LoopCpu::NotPinned { .. } => {
                    rate.extend([Span::raw("  "), Span::styled("unpinned", style::warning(theme))]);
                }
            }
            lines.push(Line::from(rate));
            lines.push(Line::raw(format!(
                "jitter p50 {} p99 {} us",
                us(s.jitter_p50_us),
                us(s.jitter_p99_us)
            )));
            let missed = Span::styled(
                format!("missed {}", s.missed_deadlines),
                if s.missed_deadlines > 0 { style::warning(theme) } else { Style::new() },
            );
            lines.push(Line::from(vec![Span::raw(format!("max {} us  ", us(s.jitter_max_us))), missed]));
            let dropped = Span::styled(
                format!("dropped frames {}", s.dropped_frames),
                if s.dropped_frames > 0 { style::at_zero(theme) } else { Style::new() },
            );
            lines.push(Line::from(vec![
                dropped,
                Span::styled(format!("  dead-man {:.1} s", app.config.dead_man_s), style::dim(theme)),
            ]));
        }
        None => lines.push(Line::styled("waiting for the first statistics", style::dim(theme))),
    }
    text::lines(frame, area, text::fit(lines, area.width));
}

use ratatui::style::Style;
