//! The top line: ARMED or DISARMED across the whole width (visible from
//! across the room), then the control law when it is not P (the observer,
//! its authority when reduced, or its fall-back to P), the profile, the
//! bench and the applied gain.

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;
use ratatui::Frame;

use super::{style, text};
use crate::control::LawStatus;
use crate::tui::app::App;
use crate::tui::update::fmt_kp;

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let banner = style::armed_banner(theme, app.armed);
    let state = if app.armed {
        format!(" ARMED  Kp {}  actuators driven ", fmt_kp(app.kp_applied))
    } else {
        " DISARMED  actuators at 0 V ".to_string()
    };
    let bench = if app.config.simulated { "simulated bench" } else { "real bench" };
    let rest = format!(" {} | {bench} | {:.0} Hz ", app.config.profile, app.config.sample_rate_hz);
    let stopped = app.stopped.as_ref().map(|r| format!(" LOOP STOPPED: {r} "));
    // The law, when it is not the paper's P (as the loop reports it; before
    // the first frame, as chosen).
    let law = match app.latest.as_ref().map(|f| f.law) {
        Some(LawStatus::FellBack { since_s, .. }) => {
            Some((format!(" OBSERVER FELL BACK TO P at {since_s:.1} s "), style::warning(theme)))
        }
        Some(LawStatus::Observer { authority, .. }) if authority < 1.0 => {
            Some((format!(" observer, authority {:.0} % ", 100.0 * authority), style::warning(theme)))
        }
        Some(LawStatus::Observer { .. }) => Some((" observer ".to_string(), banner)),
        None if app.predictor.observer_law() => Some((" observer ".to_string(), banner)),
        Some(LawStatus::P) | None => None,
    };
    let rec = app.recording.as_ref().map(|r| {
        let name =
            std::path::Path::new(&r.path).file_name().map_or(r.path.clone(), |n| n.to_string_lossy().into());
        (format!(" REC {name} {} ", fmt_bytes(r.bytes)), format!(" REC {} ", fmt_bytes(r.bytes)))
    });
    // The longest that fits: the profile and bench go first, then the file's name.
    let build = |rest: &str, rec_full: bool| {
        let mut spans = vec![Span::styled(state.clone(), banner)];
        if let Some((text, style)) = &law {
            spans.push(Span::styled(text.clone(), *style));
        }
        if let Some((full, short)) = &rec {
            spans.push(Span::styled(
                if rec_full { full.clone() } else { short.clone() },
                style::warning(theme),
            ));
        }
        spans.push(Span::styled(rest.to_string(), banner));
        if let Some(s) = &stopped {
            spans.push(Span::styled(s.clone(), style::warning(theme)));
        }
        Line::from(spans)
    };
    let short_rest = format!(" {} ", app.config.profile);
    let line = [build(&rest, true), build(&short_rest, true), build(&rest, false), build(&short_rest, false)]
        .into_iter()
        .find(|l| l.width() <= usize::from(area.width))
        .unwrap_or_else(|| build("", false));
    // The banner style fills the whole line.
    text::check(area, std::slice::from_ref(&line));
    frame.render_widget(Paragraph::new(line).style(banner), area);
}

/// A file size as shown: B, kB, MB.
pub fn fmt_bytes(b: u64) -> String {
    if b < 10_000 {
        format!("{b} B")
    } else if b < 10_000_000 {
        format!("{:.0} kB", b as f64 / 1e3)
    } else {
        format!("{:.1} MB", b as f64 / 1e6)
    }
}
