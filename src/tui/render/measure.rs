//! The measurement panel (its state, the envelope against the band, the
//! result) and the history of results against Kp with the profile's
//! reference points.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::plot::{self, Axes, Draw, Mark, Series};
use super::{style, text};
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

/// Lines of `text` wrapped to `width`, each row in `style`.
fn wrapped(text: &str, width: u16, style: Style) -> Vec<Line<'static>> {
    text::wrap(text, usize::from(width), "  ").into_iter().map(|r| Line::styled(r, style)).collect()
}

pub fn render_measurement(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let title = match app.measure.as_ref().and_then(|m| m.request) {
        Some(Request::Settling { .. } | Request::StoppedNow { .. }) => "Measurement: settling",
        _ => "Measurement",
    };
    let mut lines = vec![Line::from(style::title_line(theme, title, area.width))];
    let Some(m) = &app.measure else {
        lines.extend(wrapped("none yet: S settling time, P percentage decrease", area.width, Style::new()));
        let phases = app.config.measure.settling.as_ref().map_or(1, |s| s.stop_phases.max(1));
        if let Some(p) = app.config.measure.phase_rad(app.stop_phase) {
            lines.extend(wrapped(
                &format!(
                    "next stop phase {}/{phases}: {:.0} deg (o: next)",
                    app.stop_phase % phases + 1,
                    p.to_degrees()
                ),
                area.width,
                style::dim(theme),
            ));
        }
        if let Some(r) = &app.resume {
            lines.extend(wrapped(&format!("r resumes: {}", r.brief(app)), area.width, style::good(theme)));
        }
        text::lines(frame, Rect { height: area.height.min(lines.len() as u16), ..area }, lines);
        return;
    };
    let what = match m.request {
        Some(Request::Settling { kp, phase_index, phase_rad, .. }) => {
            let n = app.config.measure.settling.as_ref().map_or(1, |s| s.stop_phases);
            match phase_rad {
                Some(p) => format!(
                    "Kp {}, stop phase {}/{n} ({:.0} deg)",
                    fmt_kp(kp),
                    phase_index + 1,
                    p.to_degrees()
                ),
                None => format!("Kp {}", fmt_kp(kp)),
            }
        }
        Some(Request::StoppedNow { kp, .. }) => {
            format!("Kp {} (stopped by the operator)", fmt_kp(kp))
        }
        Some(Request::Sustained { kp, .. }) => format!("steady amplitude Kp {}", fmt_kp(kp)),
        Some(Request::Sweep { kp, .. }) => format!("stepped-sine sweep Kp {} (FRF screen: 3)", fmt_kp(kp)),
        None => format!("settling Kp {} on the sensor reading", fmt_kp(app.kp_applied)),
    };
    let now = app.latest.map_or(m.started_s, |f| f.time_s);
    let label = format!(" {} ", m.state.label());
    let rows = text::wrap(&format!("{label} {what}"), usize::from(area.width), "  ");
    for (i, row) in rows.into_iter().enumerate() {
        lines.push(match row.strip_prefix(&label) {
            Some(rest) if i == 0 => Line::from(vec![
                Span::styled(label.clone(), state_style(theme, &m.state)),
                Span::raw(rest.to_string()),
            ]),
            _ => Line::raw(row),
        });
    }
    let detail = match &m.state {
        MeasureState::WaitingTrigger => match m.trigger.as_ref().map(|d| d.driven_level()) {
            Some(level) if level > 0.0 => format!("TRIGGER: envelope's fall or n ends it; {level:.2} V"),
            _ => "ARMED AS TRIGGER: stop the shaker / let the robot stop, then press n".to_string(),
        },
        MeasureState::Exciting => format!(
            "{} at t = {:.1} s (now {:.1} s)",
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
                "{} of {}..{} points, {}; now {}",
                v.points.len(),
                v.grid,
                v.max_points,
                v.progress(now),
                v.measuring_hz.map_or("choosing the next step".into(), |f| format!("at {f:.3} Hz"))
            ),
            None => "stepping".into(),
        },
        MeasureState::Done(text) => format!("RESULT: {text}"),
        MeasureState::Aborted(why) => format!("{why}: bench safe, history unchanged"),
    };
    lines.extend(wrapped(&detail, area.width, Style::new()));
    let ended = matches!(m.state, MeasureState::Done(_) | MeasureState::Aborted(_));
    if let (true, Some(r)) = (ended, &app.resume) {
        lines.extend(wrapped(&format!("r resumes: {}", r.brief(app)), area.width, style::good(theme)));
    }
    let (u, k) = unit(m.signal);
    let env: Vec<(f64, f64)> = m.envelope.iter().map(|&(t, v)| (t, v * k)).collect();
    let band = m.band.map(|b| b * k);
    let envelope_mark = Mark::line(theme, "*");
    let band_mark = Mark::Char("-");
    let stop_mark = Mark::char(theme, "│", "|");
    if let Some(b) = band {
        let legend = vec![
            Span::styled(
                format!("{} peak per {ENVELOPE_BIN_S} s", envelope_mark.sample(Draw::Line)),
                style::trace(theme, 4),
            ),
            Span::styled(
                format!("{} band {} {u}", band_mark.sample(Draw::Dashed), fmt_kp((b * 1e3).round() / 1e3)),
                style::warning(theme),
            ),
            Span::styled(format!("{} stop", stop_mark.sample(Draw::Points)), style::dim(theme)),
        ];
        lines.extend(text::pack(legend, usize::from(area.width)));
    }
    let head = (lines.len() as u16).min(area.height);
    text::lines(frame, Rect { height: head, ..area }, lines);
    if area.height < head + 4 {
        return;
    }
    let body = Rect { y: area.y + head, height: area.height - head, ..area };
    let t_end = (m.end_s - m.started_s).max(env.last().map_or(1.0, |p| p.0)).max(1.0);
    let switch = m.switch_s - m.started_s;
    let stopped = switch > 0.0 && band.is_some() && env.last().is_some_and(|p| p.0 >= switch);
    let zoom = stopped.then(|| zoom_window(&env, switch, band.unwrap_or(0.0), t_end));
    let (whole, part) = match zoom {
        Some(_) if body.width >= 60 => {
            let [a, _gap, b] =
                Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Length(1), Constraint::Ratio(1, 2)])
                    .areas(body);
            (Some(a), Some(b))
        }
        // Narrow: the decay alone once the stop is past.
        Some(_) => (None, Some(body)),
        None => (Some(body), None),
    };
    // The zoom's Y axis: up to 8 bands (the level before the stop goes off
    // the top), so the last of the decay into the band has rows to show in.
    let draw = |frame: &mut Frame, r: Rect, (t0, t1): (f64, f64), caption: Option<String>, zoomed: bool| {
        let r = match caption {
            Some(c) if r.height > 6 => {
                text::lines(frame, Rect { height: 1, ..r }, vec![Line::styled(c, style::dim(theme))]);
                Rect { y: r.y + 1, height: r.height - 1, ..r }
            }
            _ => r,
        };
        let in_window: Vec<(f64, f64)> =
            env.iter().copied().filter(|p| p.0 >= t0 - 1e-9 && p.0 <= t1).collect();
        let peak = in_window.iter().map(|p| p.1).fold(0.0, f64::max);
        let peak = match band {
            Some(b) if zoomed => peak.min(8.0 * b),
            _ => peak,
        };
        let y_hi = peak.max(band.unwrap_or(0.0) * 2.0).max(1e-9) * 1.05;
        let band_line: Vec<(f64, f64)> = band.map(|b| vec![(t0, b), (t1, b)]).unwrap_or_default();
        let stop_line = vec![(switch, 0.0), (switch, y_hi)];
        let mut series =
            vec![Series::new("envelope", &in_window, Draw::Line, envelope_mark, style::trace(theme, 4))];
        if band.is_some() {
            series.push(Series::new("band", &band_line, Draw::Dashed, band_mark, style::warning(theme)));
        }
        if switch > t0 && switch < t1 {
            series.push(Series::new("stop", &stop_line, Draw::Line, stop_mark, style::dim(theme)));
        }
        let axes = Axes {
            x: (t0, t1),
            y: (0.0, y_hi),
            x_ticks: {
                // Whole seconds, tenths on a window under 10 s.
                let d = usize::from(t1 - t0 < 10.0);
                [t0, (t0 + t1) / 2.0, t1].iter().map(|&t| (t, format!("{t:.d$} s"))).collect()
            },
            y_top: format!("{} {u}", fmt_sig(y_hi)),
            y_bottom: "0".into(),
        };
        plot::draw(frame.buffer_mut(), r, &axes, &series, theme);
    };
    if let Some(r) = whole {
        draw(frame, r, (0.0, t_end), zoom.map(|_| "whole record".to_string()), false);
    }
    if let (Some(r), Some(w)) = (part, zoom) {
        draw(frame, r, w, Some("the decay, zoomed".to_string()), true);
    }
}

/// Two significant figures, as the axis says it.
fn fmt_sig(v: f64) -> String {
    if v >= 10.0 {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// The zoom on the decay: from 1 s before the stop to twice the time the
/// envelope took to stay in the band (at least 4 s, at most the record).
pub fn zoom_window(env: &[(f64, f64)], switch: f64, band: f64, t_end: f64) -> (f64, f64) {
    let last_out = env
        .iter()
        .filter(|p| p.0 >= switch && p.1 >= band)
        .map(|p| p.0 + ENVELOPE_BIN_S)
        .fold(switch, f64::max);
    let span = (2.0 * (last_out - switch)).max(4.0);
    ((switch - 1.0).max(0.0), (switch + span).min(t_end))
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// The reference value at `kp`, if the profile has one there.
fn reference_at(points: Option<&(String, Vec<[f64; 2]>)>, kp: f64) -> Option<f64> {
    points.and_then(|(_, p)| p.iter().find(|q| q[0] == kp).map(|q| q[1]))
}

/// Rows of a table, the ones with results kept first when there is no room
/// for all: (has a result, line).
fn keep_rows(rows: Vec<(bool, Line<'static>)>, room: usize) -> (Vec<Line<'static>>, usize) {
    if rows.len() <= room {
        return (rows.into_iter().map(|r| r.1).collect(), 0);
    }
    let measured = rows.iter().filter(|r| r.0).count();
    let mut reference_room = room.saturating_sub(measured);
    let mut measured_room = room.min(measured);
    let mut out = Vec::new();
    let n = rows.len();
    // The newest results are the last measured rows: keep from the end.
    for (has, line) in rows.into_iter().rev() {
        let keep = if has { measured_room > 0 } else { reference_room > 0 };
        if keep {
            if has {
                measured_room -= 1;
            } else {
                reference_room -= 1;
            }
            out.push(line);
        }
    }
    out.reverse();
    let dropped = n - out.len();
    (out, dropped)
}

/// The settling table (per gain: runs, mean, spread, runs that did not
/// settle, the reference) and, when the profile has a sustained experiment,
/// the percentage decrease table. Both stay on screen however short the
/// panel: first the "ref:" labels go, then reference-only rows, then the
/// oldest results, and a title says how many rows are left out.
pub fn render_history(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let setup = &app.config.measure;
    let s_ref = setup.settling.as_ref().and_then(|s| s.reference.as_ref());
    let d_ref = setup.sustained.as_ref().and_then(|s| s.reference.as_ref());
    let s_head = Line::styled(
        format!("{:<7}{:>3}{:>8}{:>7}{:>4}  {}", "Kp", "n", "mean s", "std", "NS", "ref"),
        style::dim(theme),
    );
    let rows = settling_by_gain(&app.history);
    let mut kps: Vec<f64> = rows.iter().map(|r| r.0).collect();
    if let Some((_, p)) = s_ref {
        kps.extend(p.iter().map(|q| q[0]));
    }
    kps.sort_by(f64::total_cmp);
    kps.dedup();
    let mut s_rows = Vec::new();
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
        s_rows.push((n > 0, if n == 0 { Line::styled(text, style::dim(theme)) } else { Line::raw(text) }));
    }
    let dec: Vec<_> = app.history.iter().filter(|h| h.kind == "decrease").collect();
    let with_decrease = !dec.is_empty() || d_ref.is_some();
    let mut d_rows = Vec::new();
    if with_decrease {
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
            d_rows.push((
                last.is_some(),
                if last.is_none() { Line::styled(text, style::dim(theme)) } else { Line::raw(text) },
            ));
        }
    }
    let h = usize::from(area.height);
    let heads = 2 + if with_decrease { 2 } else { 0 };
    let refs = usize::from(s_ref.is_some()) + usize::from(with_decrease && d_ref.is_some());
    let show_refs = heads + refs + s_rows.len() + d_rows.len() <= h;
    let room = h.saturating_sub(heads + if show_refs { refs } else { 0 });
    // The decrease rows first (fewer), at least one settling row.
    let d_room = d_rows.len().min(room.saturating_sub(1.min(s_rows.len())));
    let (d_kept, d_dropped) = keep_rows(d_rows, d_room);
    let (s_kept, s_dropped) = keep_rows(s_rows, room - d_kept.len());
    let title = |name: &str, dropped: usize| {
        let t = if dropped > 0 { format!("{name} (+{dropped} rows)") } else { name.to_string() };
        Line::from(style::title_line(theme, &t, area.width))
    };
    let mut lines = vec![title("History: settling vs Kp", s_dropped)];
    if let (true, Some(r)) = (show_refs, s_ref) {
        lines.push(Line::styled(format!("ref: {}", r.0), style::dim(theme)));
    }
    lines.push(s_head);
    lines.extend(s_kept);
    if with_decrease {
        lines.push(title("Percentage decrease vs Kp", d_dropped));
        if let (true, Some(r)) = (show_refs, d_ref) {
            lines.push(Line::styled(format!("ref: {}", r.0), style::dim(theme)));
        }
        lines.push(Line::styled(format!("{:<7}{:>9}  {}", "Kp", "decr. %", "ref"), style::dim(theme)));
        lines.extend(d_kept);
    }
    text::lines(frame, area, lines);
}
