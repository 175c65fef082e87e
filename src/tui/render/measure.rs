//! The measurement panel (its state, the envelope against the band, the
//! result) and the history of results against Kp with the profile's
//! reference points.

use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph};
use ratatui::Frame;

use super::style;
use crate::experiment::Signal;
use crate::tui::app::{App, Theme};
use crate::tui::measure::{settling_by_gain, MeasureState, Request, ENVELOPE_BIN_S};
use crate::tui::update::fmt_kp;

fn state_style(theme: Theme, s: &MeasureState) -> Style {
    match s {
        MeasureState::Done(_) => style::good(theme),
        MeasureState::Aborted(_) | MeasureState::WaitingTrigger => style::warning(theme),
        _ => style::title(theme),
    }
}

/// The signal's display unit and scale (mm for metres).
fn unit(signal: Signal) -> (&'static str, f64) {
    match signal {
        Signal::RelativeTip => ("mm", 1e3),
        Signal::SensorVoltage => ("V", 1.0),
    }
}

pub fn render_measurement(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let mut lines = vec![Line::from(style::title_line(theme, "Measurement", area.width))];
    let Some(m) = &app.measure else {
        lines.push(Line::raw("none yet: S settling time, P percentage decrease"));
        let phases = app.config.measure.settling.as_ref().map_or(1, |s| s.stop_phases.max(1));
        if let Some(p) = app.config.measure.phase_rad(app.stop_phase) {
            lines.push(Line::styled(
                format!(
                    "next stop phase {}/{phases}: {:.0} deg (o: next)",
                    app.stop_phase % phases + 1,
                    p.to_degrees()
                ),
                style::dim(theme),
            ));
        }
        frame.render_widget(Paragraph::new(lines), area);
        return;
    };
    let what = match m.request {
        Some(Request::Settling { kp, phase_index, phase_rad, .. }) => {
            let n = app.config.measure.settling.as_ref().map_or(1, |s| s.stop_phases);
            match phase_rad {
                Some(p) => format!(
                    "settling Kp {}  stop phase {}/{n} ({:.0} deg)",
                    fmt_kp(kp),
                    phase_index + 1,
                    p.to_degrees()
                ),
                None => format!("settling Kp {}", fmt_kp(kp)),
            }
        }
        Some(Request::StoppedNow { kp, .. }) => {
            format!("settling Kp {} (stopped by the operator)", fmt_kp(kp))
        }
        Some(Request::Sustained { kp, .. }) => format!("steady amplitude Kp {}", fmt_kp(kp)),
        Some(Request::Sweep { kp, .. }) => format!("stepped-sine sweep Kp {} (FRF screen: 3)", fmt_kp(kp)),
        None => format!("settling Kp {} on the sensor reading", fmt_kp(app.kp_applied)),
    };
    let now = app.latest.map_or(m.started_s, |f| f.time_s);
    lines.push(Line::from(vec![
        Span::styled(format!(" {} ", m.state.label()), state_style(theme, &m.state)),
        Span::raw(format!(" {what}")),
    ]));
    let detail = match &m.state {
        MeasureState::WaitingTrigger => match m.trigger.as_ref().map(|d| d.driven_level()) {
            Some(level) if level > 0.0 => format!("TRIGGER: envelope's fall or n ends it; {level:.2} V"),
            _ => "ARMED AS TRIGGER: stop the shaker / let the robot stop, then press n".to_string(),
        },
        MeasureState::Exciting => format!(
            "base excited; {} at t = {:.2} s (now {:.2} s)",
            if matches!(m.request, Some(Request::Sustained { .. })) {
                "window opens"
            } else {
                "stop, control on"
            },
            m.switch_s - m.started_s,
            now - m.started_s
        ),
        MeasureState::Decaying => {
            format!(
                "control on; record ends at t = {:.1} s (now {:.1} s)",
                m.end_s - m.started_s,
                now - m.started_s
            )
        }
        MeasureState::Recording => {
            format!("window until t = {:.1} s (now {:.1} s)", m.end_s - m.started_s, now - m.started_s)
        }
        MeasureState::Sweeping => match &app.sweep {
            Some(v) => format!(
                "{} of {}..{} points; now {}",
                v.points.len(),
                v.grid,
                v.max_points,
                v.measuring_hz.map_or("choosing the next step".into(), |f| format!("at {f:.3} Hz"))
            ),
            None => "stepping".into(),
        },
        MeasureState::Done(text) => format!("RESULT: {text}"),
        MeasureState::Aborted(why) => format!("{why}: bench safe, history unchanged"),
    };
    lines.push(Line::raw(detail));
    if let Some(b) = m.band {
        let (u, k) = unit(m.signal);
        lines.push(Line::styled(
            format!("envelope (max |signal| per {ENVELOPE_BIN_S} s) against the band {} {u}", b * k),
            style::dim(theme),
        ));
    }
    let head = lines.len() as u16;
    frame.render_widget(Paragraph::new(lines), Rect { height: head.min(area.height), ..area });
    if area.height <= head + 3 {
        return;
    }
    let chart_area = Rect { y: area.y + head, height: area.height - head, ..area };
    let (u, k) = unit(m.signal);
    let env: Vec<(f64, f64)> = m.envelope.iter().map(|&(t, v)| (t, v * k)).collect();
    let t_end = (m.end_s - m.started_s).max(env.last().map_or(1.0, |p| p.0)).max(1.0);
    let peak = env.iter().map(|p| p.1).fold(0.0, f64::max);
    let band = m.band.map(|b| b * k);
    let y_hi = peak.max(band.unwrap_or(0.0) * 2.0).max(1e-9) * 1.05;
    let band_line: Vec<(f64, f64)> = band.map(|b| vec![(0.0, b), (t_end, b)]).unwrap_or_default();
    let switch = m.switch_s - m.started_s;
    let stop_line = vec![(switch, 0.0), (switch, y_hi)];
    let marker = if theme.braille { Marker::Braille } else { Marker::Dot };
    let mut sets = vec![Dataset::default()
        .name(format!("envelope {u}"))
        .marker(marker)
        .graph_type(GraphType::Line)
        .style(style::trace(theme, 4))
        .data(&env)];
    if band.is_some() {
        sets.push(
            Dataset::default()
                .name("band")
                .marker(marker)
                .graph_type(GraphType::Line)
                .style(style::warning(theme))
                .data(&band_line),
        );
    }
    if switch > 0.0 {
        sets.push(
            Dataset::default()
                .name("stop")
                .marker(marker)
                .graph_type(GraphType::Line)
                .style(style::dim(theme))
                .data(&stop_line),
        );
    }
    let chart = Chart::new(sets)
        .x_axis(
            Axis::default()
                .bounds([0.0, t_end])
                .labels(vec![
                    Line::raw("0 s"),
                    Line::raw(format!("{:.0} s", t_end / 2.0)),
                    Line::raw(format!("{t_end:.0} s")),
                ])
                .style(style::dim(theme)),
        )
        .y_axis(
            Axis::default()
                .bounds([0.0, y_hi])
                .labels(vec![Line::raw("0"), Line::raw(format!("{y_hi:.2} {u}"))])
                .style(style::dim(theme)),
        )
        .legend_position(None);
    frame.render_widget(chart, chart_area);
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// The reference value at `kp`, if the profile has one there.
fn reference_at(points: Option<&(String, Vec<[f64; 2]>)>, kp: f64) -> Option<f64> {
    points.and_then(|(_, p)| p.iter().find(|q| q[0] == kp).map(|q| q[1]))
}

pub fn render_history(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let setup = &app.config.measure;
    let s_ref = setup.settling.as_ref().and_then(|s| s.reference.as_ref());
    let d_ref = setup.sustained.as_ref().and_then(|s| s.reference.as_ref());
    let mut lines = vec![Line::from(style::title_line(theme, "History: settling vs Kp", area.width))];
    if let Some(r) = s_ref {
        lines.push(Line::styled(format!("ref: {}", r.0), style::dim(theme)));
    }
    lines.push(Line::styled(
        format!("{:<7}{:>3}{:>8}{:>7}{:>4}  {}", "Kp", "n", "mean s", "std", "NS", "ref"),
        style::dim(theme),
    ));
    let head = lines.len();
    let rows = settling_by_gain(&app.history);
    let mut kps: Vec<f64> = rows.iter().map(|r| r.0).collect();
    if let Some((_, p)) = s_ref {
        kps.extend(p.iter().map(|q| q[0]));
    }
    kps.sort_by(f64::total_cmp);
    kps.dedup();
    for kp in kps {
        let row = rows.iter().find(|r| r.0 == kp);
        let n = row.map_or(0, |r| r.1.map_or(0, |s| s.n) + r.2);
        let mean = row.and_then(|r| r.1).map(|s| s.mean);
        let std = row.and_then(|r| r.1).filter(|s| s.n > 1).map(|s| s.std);
        let ns = row.map_or(0, |r| r.2);
        let text = format!(
            "{:<7}{:>3}{:>8}{:>7}{:>4}  {}",
            fmt_kp(kp),
            if n == 0 { "-".into() } else { n.to_string() },
            fmt_opt(mean, 3),
            fmt_opt(std, 3),
            if n == 0 { "-".into() } else { ns.to_string() },
            fmt_opt(reference_at(s_ref, kp), 1)
        );
        lines.push(if n == 0 { Line::styled(text, style::dim(theme)) } else { Line::raw(text) });
    }
    let mut more: Vec<Line> = Vec::new();
    let dec: Vec<_> = app.history.iter().filter(|h| h.kind == "decrease").collect();
    if !dec.is_empty() || d_ref.is_some() {
        more.push(Line::from(style::title_line(theme, "Percentage decrease vs Kp", area.width)));
        if let Some(r) = d_ref {
            more.push(Line::styled(format!("ref: {}", r.0), style::dim(theme)));
        }
        more.push(Line::styled(format!("{:<7}{:>9}  {}", "Kp", "decr. %", "ref"), style::dim(theme)));
        let mut kps: Vec<f64> = dec.iter().map(|h| h.kp).collect();
        if let Some((_, p)) = d_ref {
            kps.extend(p.iter().map(|q| q[0]));
        }
        kps.sort_by(f64::total_cmp);
        kps.dedup();
        for kp in kps {
            let last = dec.iter().rev().find(|h| h.kp == kp).and_then(|h| h.value);
            let text =
                format!("{:<7}{:>9}  {}", fmt_kp(kp), fmt_opt(last, 1), fmt_opt(reference_at(d_ref, kp), 1));
            more.push(if last.is_none() { Line::styled(text, style::dim(theme)) } else { Line::raw(text) });
        }
    }
    // Short panel: the decrease section only when it has results, and the
    // newest settling rows (after the headings).
    let h = usize::from(area.height);
    if lines.len() + more.len() > h && dec.is_empty() {
        more.clear();
    }
    let room = h.saturating_sub(more.len()).max(head + 1);
    if lines.len() > room {
        let tail = lines.split_off(lines.len() - (room - head));
        lines.truncate(head);
        lines.extend(tail);
    }
    lines.extend(more);
    frame.render_widget(Paragraph::new(lines), area);
}
