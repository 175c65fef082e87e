//! The notice line (the latest message, its level in words) and the
//! one-line key hint of the current mode.

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;
use ratatui::Frame;

use super::style;
use crate::tui::app::{App, Mode, Screen};

pub fn render_notice(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let Some(n) = &app.notice else { return };
    let line = Line::from(vec![
        Span::styled(format!("{}: ", n.level.label()), style::notice(theme, n.level)),
        Span::raw(n.text.clone()),
    ]);
    frame.render_widget(Paragraph::new(line), area);
}

pub fn hint_text(app: &App) -> &'static str {
    match app.mode {
        Mode::KpEntry(_) => "type a gain  Enter select  Backspace delete  Esc cancel",
        Mode::ConfirmGain(_) => "y apply PAST the stability limit   any other key cancels",
        Mode::ConfirmQuit => "y quit (disarms, 0 V)   any other key stays",
        Mode::Normal if app.help => "? or Esc closes the help",
        Mode::Normal if app.screen == Screen::Measure => {
            "S settle o phase n stopped-now P decrease c abort R rec d disarm Tab screen ? q"
        }
        Mode::Normal if app.screen == Screen::Frf => {
            "+/-[] Kp k type Enter apply  e sweep c abort  Tab/1-4 screens  R rec  d disarm ? q"
        }
        Mode::Normal if app.screen == Screen::History => {
            "S settle o phase P decrease  Tab/1-4 screens  R rec  d disarm  ? help  q quit"
        }
        Mode::Normal => "a arm d disarm +/-[] Kp k type Enter apply x/s sine Space freeze ? help q quit",
    }
}

pub fn render_hint(frame: &mut Frame, area: Rect, app: &App) {
    frame.render_widget(Paragraph::new(Line::styled(hint_text(app), style::dim(app.config.theme))), area);
}
