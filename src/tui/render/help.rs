//! Overlays: the help listing every key, and the confirmations (a gain past
//! the stability limit, quitting while armed).

use ratatui::layout::{Constraint, Flex, Layout, Rect};
use ratatui::symbols::border;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph};
use ratatui::Frame;

use super::{style, text};
use crate::tui::app::{App, Mode, Theme};
use crate::tui::keymap::HELP;
use crate::tui::update::{fmt_kp, fmt_limit};

const ASCII_BORDER: border::Set = border::Set {
    top_left: "+",
    top_right: "+",
    bottom_left: "+",
    bottom_right: "+",
    vertical_left: "|",
    vertical_right: "|",
    horizontal_top: "-",
    horizontal_bottom: "-",
};

fn boxed(theme: Theme, title: &str) -> Block<'static> {
    let b = Block::bordered().title(format!(" {title} "));
    if theme.braille {
        b
    } else {
        b.border_set(ASCII_BORDER)
    }
}

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let [v] = Layout::vertical([Constraint::Length(h.min(area.height))]).flex(Flex::Center).areas(area);
    let [r] = Layout::horizontal([Constraint::Length(w.min(area.width))]).flex(Flex::Center).areas(v);
    r
}

pub fn render_overlays(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    match &app.mode {
        Mode::ConfirmGain(kp) => {
            let limit = fmt_limit(app.prediction.stability_limit);
            let lines = vec![
                Line::styled(" WARNING: PAST THE STABILITY LIMIT ", style::warning(theme)),
                Line::raw(format!("Kp {} >= limit Kp {limit} (sampled loop,", fmt_kp(*kp))),
                Line::raw("the profile's modes): the model says the"),
                Line::raw("loop goes unstable at this gain."),
                Line::raw(""),
                Line::from(vec![
                    Span::styled(" y ", style::warning(theme)),
                    Span::raw(" apply anyway   any other key: cancel"),
                ]),
            ];
            let r = centered(area, 50, lines.len() as u16 + 2);
            frame.render_widget(Clear, r);
            frame.render_widget(
                Paragraph::new(lines).block(boxed(theme, "Confirm gain").style(style::warning(theme))),
                r,
            );
            return;
        }
        Mode::ConfirmQuit => {
            let lines = vec![
                Line::styled(" ARMED ", style::armed_banner(theme, true)),
                Line::raw("Quitting disarms and drives both"),
                Line::raw("actuators to 0 V."),
                Line::from(vec![
                    Span::styled(" y ", style::warning(theme)),
                    Span::raw(" quit   any other key: stay"),
                ]),
            ];
            let r = centered(area, 40, lines.len() as u16 + 2);
            frame.render_widget(Clear, r);
            frame.render_widget(Paragraph::new(lines).block(boxed(theme, "Quit?")), r);
            return;
        }
        _ => {}
    }
    if app.help {
        let key_w = HELP.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        let mut lines: Vec<Line> = HELP
            .iter()
            .map(|(k, what)| {
                Line::from(vec![
                    Span::styled(format!("{k:<key_w$}  "), style::title(theme)),
                    Span::raw(*what),
                ])
            })
            .collect();
        // One line, so that the box leaves the header (the armed state) in
        // sight on an 80×24 terminal.
        lines.push(Line::styled(
            "Every way out disarms to 0 V. History: n runs at a gain, NS not settled.",
            style::dim(theme),
        ));
        let w = lines.iter().map(|l| l.width()).max().unwrap_or(40) as u16 + 2;
        let r = centered(area, w, lines.len() as u16 + 2);
        text::check(
            Rect::new(r.x + 1, r.y + 1, r.width.saturating_sub(2), r.height.saturating_sub(2)),
            &lines,
        );
        frame.render_widget(Clear, r);
        frame.render_widget(Paragraph::new(lines).block(boxed(theme, "Keys (? or Esc closes)")), r);
    }
}
