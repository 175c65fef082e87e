//! Pure views: `render(frame, &App)` draws the state and changes nothing.
//! One file per region:
//!
//! ```text
//! ┌ header: ARMED / DISARMED, profile, bench, Kp applied ─────────────────────┐
//! │ scope (scope.rs)                          │ gain & prediction (gain.rs)   │
//! │   sensor V                                │                               │
//! │   actuator V                              │ excitation (status.rs)        │
//! │   tip − base mm (simulated truth)         │                               │
//! │ readouts: now, peak, RMS, SAT (readouts.rs)│ loop health (status.rs)      │
//! ├ notice line (hint.rs) ─────────────────────────────────────────────────────┤
//! └ key hint line (hint.rs) ───────────────────────────────────────────────────┘
//!   overlays: help (help.rs), confirmations (help.rs); too small: a message
//! ```
//!
//! The measurement panels of the next issue take the right column's place
//! (or a screen of their own) through [`layout`]; nothing else moves.

pub mod frf;
pub mod gain;
pub mod header;
pub mod help;
pub mod hint;
pub mod measure;
pub mod plot;
pub mod readouts;
pub mod scope;
pub mod settling_plot;
pub mod status;
pub mod style;
pub mod text;

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;

use super::app::{App, Screen, Theme};

/// Smallest usable terminal.
pub const MIN_SIZE: (u16, u16) = (80, 24);
/// Width of the scope's Y labels, columns.
pub const Y_LABEL_W: u16 = 8;

/// Where each region goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Areas {
    pub header: Rect,
    pub scope: Rect,
    pub readouts: Rect,
    pub gain: Rect,
    pub excitation: Rect,
    pub health: Rect,
    pub notice: Rect,
    pub hint: Rect,
}

/// The regions at this size; `notice_rows` (1 to 3) for the notice line,
/// which takes more rows when its message needs them.
pub fn layout(area: Rect, simulated: bool, notice_rows: u16) -> Areas {
    let [header, body, notice, hint] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(0),
        Constraint::Length(notice_rows.clamp(1, 3)),
        Constraint::Length(1),
    ])
    .areas(area);
    let right_w = if area.width >= 120 { 46 } else { 34 };
    let [left, _gap, right] =
        Layout::horizontal([Constraint::Min(0), Constraint::Length(1), Constraint::Length(right_w)])
            .areas(body);
    let readout_rows = if simulated { 6 } else { 5 };
    let [scope, readouts] =
        Layout::vertical([Constraint::Min(0), Constraint::Length(readout_rows)]).areas(left);
    let gain_h = if area.height >= 40 { 12 } else { 9 };
    let [gain, excitation, health] =
        Layout::vertical([Constraint::Length(gain_h), Constraint::Length(5), Constraint::Min(0)])
            .areas(right);
    Areas { header, scope, readouts, gain, excitation, health, notice, hint }
}

/// Fold columns of the scope at this size: one per dot column.
pub fn scope_columns(size: (u16, u16), theme: Theme, simulated: bool) -> usize {
    let area = Rect::new(0, 0, size.0.max(MIN_SIZE.0), size.1.max(MIN_SIZE.1));
    let w = layout(area, simulated, 1).scope.width.saturating_sub(Y_LABEL_W).max(1);
    usize::from(w) * if theme.braille { 2 } else { 1 }
}

pub fn render(frame: &mut Frame, app: &App) {
    text::reset();
    plot::reset();
    let area = frame.area();
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        too_small(frame, area, app);
        return;
    }
    let a = layout(area, app.config.simulated, hint::notice_rows(app, area.width));
    header::render(frame, a.header, app);
    let left = a.scope.union(a.readouts);
    let right_rest = a.excitation.union(a.health);
    match app.screen {
        Screen::Live => {
            scope::render(frame, a.scope, app);
            readouts::render(frame, a.readouts, app);
        }
        Screen::Measure if area.height >= 40 => {
            // Scope, gain, current measurement and history together.
            let [top, bottom] =
                Layout::vertical([Constraint::Percentage(45), Constraint::Min(0)]).areas(left);
            scope::render(frame, top, app);
            measure::render_measurement(frame, bottom, app);
        }
        Screen::Measure => {
            let [top, bottom] =
                Layout::vertical([Constraint::Percentage(55), Constraint::Min(0)]).areas(left);
            measure::render_measurement(frame, top, app);
            measure::render_history(frame, bottom, app);
        }
        Screen::Frf => frf::render(frame, left, app),
        Screen::History if left.width >= 70 => {
            let [table, _gap, plot] =
                Layout::horizontal([Constraint::Length(36), Constraint::Length(1), Constraint::Min(0)])
                    .areas(left);
            measure::render_history(frame, table, app);
            settling_plot::render(frame, plot, app);
        }
        Screen::History => {
            let [table, plot] =
                Layout::vertical([Constraint::Percentage(40), Constraint::Min(0)]).areas(left);
            measure::render_history(frame, table, app);
            settling_plot::render(frame, plot, app);
        }
    }
    gain::render(frame, a.gain, app);
    if app.screen == Screen::Measure && area.height >= 40 {
        // The table, and the plot under it.
        let [table, plot] =
            Layout::vertical([Constraint::Percentage(45), Constraint::Min(0)]).areas(right_rest);
        measure::render_history(frame, table, app);
        settling_plot::render(frame, plot, app);
    } else {
        status::render_excitation(frame, a.excitation, app);
        status::render_health(frame, a.health, app);
    }
    hint::render_notice(frame, a.notice, app);
    hint::render_hint(frame, a.hint, app);
    help::render_overlays(frame, area, app);
}

fn too_small(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let state = if app.armed { "ARMED" } else { "DISARMED" };
    let lines = vec![
        Line::styled(
            format!("{state}  Kp {}", super::update::fmt_kp(app.kp_applied)),
            style::armed_banner(theme, app.armed),
        ),
        Line::raw(format!(
            "The terminal is {}x{}: avc-tui needs at least {}x{}.",
            area.width, area.height, MIN_SIZE.0, MIN_SIZE.1
        )),
        Line::raw("Enlarge the window. The loop keeps running: d disarms, q quits."),
    ];
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: true }), area);
}
