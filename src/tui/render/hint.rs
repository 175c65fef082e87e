//! The notice line (the latest message, its level in words; up to three
//! rows when the message needs them) and the one-line key hint of the
//! current mode (the longest wording that fits the width).

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::{style, text};
use crate::tui::app::{App, Mode, Screen};

/// Most rows the notice takes.
pub const NOTICE_ROWS: usize = 3;

fn notice_rows_text(app: &App, width: u16) -> Vec<String> {
    let Some(n) = &app.notice else { return Vec::new() };
    // One column spare: a word that ends at the edge reads as cut.
    text::wrap(&format!("{}: {}", n.level.label(), n.text), usize::from(width.saturating_sub(1)), "  ")
}

/// Rows the notice needs at this width (1 to [`NOTICE_ROWS`]).
pub fn notice_rows(app: &App, width: u16) -> u16 {
    notice_rows_text(app, width).len().clamp(1, NOTICE_ROWS) as u16
}

pub fn render_notice(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let Some(n) = &app.notice else { return };
    let label = format!("{}:", n.level.label());
    let lines: Vec<Line> = notice_rows_text(app, area.width)
        .into_iter()
        .enumerate()
        .map(|(i, row)| match row.strip_prefix(&label) {
            Some(rest) if i == 0 => Line::from(vec![
                Span::styled(label.clone(), style::notice(theme, n.level)),
                Span::raw(rest.to_string()),
            ]),
            _ => Line::raw(row),
        })
        .collect();
    text::lines(frame, area, lines);
}

/// The hint's wordings for the current mode and screen, longest first.
pub fn hint_texts(app: &App) -> Vec<String> {
    let waiting =
        app.measure.as_ref().is_some_and(|m| m.state == crate::tui::measure::MeasureState::WaitingTrigger);
    let resume = app.resume.is_some() && !app.measuring() && !waiting;
    let r = if resume { "r resume " } else { "" };
    let v: Vec<String> = match app.mode {
        Mode::KpEntry(_) => vec!["type a gain  Enter select  Backspace delete  Esc cancel".into()],
        Mode::ConfirmGain(_) => vec!["y apply PAST the stability limit   any other key cancels".into()],
        Mode::ConfirmResume => vec!["y resume PAST the stability limit   any other key cancels".into()],
        Mode::ConfirmQuit => vec!["y quit (disarms, 0 V)   any other key stays".into()],
        Mode::Normal if app.help => vec!["? or Esc closes the help".into()],
        Mode::Normal if app.screen == Screen::Measure => vec![
            format!("S settle  o phase  n stopped-now  P decrease  c abort  {r}R rec  d disarm  Tab screen  ? help  q quit"),
            format!("S settle o phase n stopped-now P decrease c abort {r}R rec d disarm Tab ? q"),
            format!("S settle o phase n stop-now P decr. c abort {r}d disarm Tab ? q"),
        ],
        Mode::Normal if app.screen == Screen::Frf => vec![
            format!("+/-[] Kp  k type  Enter apply  e sweep  c abort  {r}Tab/1-4 screens  R rec  d disarm  ? help  q quit"),
            format!("+/-[] Kp k type Enter apply e sweep c abort {r}Tab/1-4 R rec d disarm ? q"),
            format!("+/-[] Kp Enter apply e sweep c abort {r}Tab d disarm ? q"),
        ],
        Mode::Normal if app.screen == Screen::History => vec![
            format!("S settle  o phase  P decrease  {r}Tab/1-4 screens  R rec  d disarm  ? help  q quit"),
            format!("S settle o phase P decrease {r}Tab/1-4 screens R rec d disarm ? help q quit"),
            format!("S settle o phase P decrease {r}Tab/1-4 R rec d disarm ? help q quit"),
        ],
        Mode::Normal => vec![
            format!("a arm  d disarm  +/-[] Kp  k type  Enter apply  x/s sine  {r}Space freeze  Tab screens  ? help  q quit"),
            format!("a arm d disarm +/-[] Kp k type Enter apply x/s sine {r}Space freeze ? help q quit"),
            format!("a arm d disarm +/-[] Kp Enter apply x/s sine {r}Space freeze ? help q quit"),
        ],
    };
    v
}

/// The longest wording of the hint that fits `width` (the shortest if none does).
pub fn hint_text(app: &App, width: u16) -> String {
    let all = hint_texts(app);
    let w = usize::from(width);
    all.iter().find(|t| t.len() <= w).or(all.last()).cloned().unwrap_or_default()
}

pub fn render_hint(frame: &mut Frame, area: Rect, app: &App) {
    let hint = hint_text(app, area.width);
    text::lines(frame, area, vec![Line::styled(hint, style::dim(app.config.theme))]);
}
