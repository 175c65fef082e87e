//! Settling time against Kp as a plot: every result since the start, the
//! mean and spread (min..max) at each gain, the profile's reference points
//! (the paper's values) and, when one was loaded, the headless prediction for
//! the same profile. The Kp axis is logarithmic when the positive gains span
//! a decade or more, as in the headless plots, with Kp 0 in a slot left of
//! the axis (ratatui's `Chart` is linear: x is `log10(Kp)`, labelled in Kp).

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::plot::{self, Axes, Draw, Mark, Series};
use super::{style, text};
use crate::tui::app::{App, Theme};
use crate::tui::measure::settling_by_gain;
use crate::tui::update::fmt_kp;

/// Positive gains spanning this ratio or more get a log axis (as headless).
pub const LOG_KP_SPAN: f64 = 10.0;
/// Where Kp 0 sits left of the smallest positive gain, decades.
const ZERO_SLOT_DECADES: f64 = 0.4;

/// The Kp axis: linear, or log10 with a slot for Kp 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KpAxis {
    log: bool,
    /// Axis bounds in chart x.
    pub x0: f64,
    pub x1: f64,
    /// Chart x of Kp 0 on a log axis.
    zero_x: f64,
}

impl KpAxis {
    pub fn new(kps: &[f64]) -> Self {
        let (lo, hi) =
            kps.iter().filter(|&&k| k > 0.0).fold((f64::INFINITY, 0.0f64), |(a, b), &k| (a.min(k), b.max(k)));
        if lo.is_finite() && hi / lo >= LOG_KP_SPAN {
            let (l, h) = (lo.log10(), hi.log10());
            let pad = 0.08 * (h - l);
            let zero_x = l - ZERO_SLOT_DECADES;
            let x0 = if kps.iter().any(|&k| k <= 0.0) { zero_x - pad } else { l - pad };
            Self { log: true, x0, x1: h + pad, zero_x }
        } else {
            let hi = if hi > 0.0 { hi } else { 1.0 };
            Self { log: false, x0: -0.05 * hi, x1: 1.05 * hi, zero_x: 0.0 }
        }
    }

    pub fn is_log(&self) -> bool {
        self.log
    }

    /// Chart x of a gain.
    pub fn x(&self, kp: f64) -> f64 {
        match (self.log, kp > 0.0) {
            (true, true) => kp.log10(),
            (true, false) => self.zero_x,
            (false, _) => kp,
        }
    }

    /// X ticks at the gains themselves: Kp 0 (in its slot), the smallest
    /// and the largest positive gain of `kps`, then the decades (log) or
    /// round steps (linear) between, in that order of importance.
    pub fn ticks(&self, kps: &[f64]) -> Vec<(f64, String)> {
        let pos: Vec<f64> = kps.iter().copied().filter(|&k| k > 0.0).collect();
        let lo = pos.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = pos.iter().copied().fold(0.0, f64::max);
        let mut out = Vec::new();
        if kps.iter().any(|&k| k <= 0.0) || !self.log {
            out.push((self.x(0.0), "0".to_string()));
        }
        if hi > 0.0 {
            out.push((self.x(lo), fmt_kp(lo)));
            out.push((self.x(hi), fmt_kp(hi)));
        }
        if self.log && hi > 0.0 {
            let mut d = 10f64.powf(lo.log10().ceil());
            while d < hi {
                if d > lo {
                    out.push((self.x(d), fmt_kp(d)));
                }
                d *= 10.0;
            }
        } else if hi > 0.0 {
            let step = crate::tui::app::nice_step(hi / 3.0);
            let mut v = step;
            while v < hi {
                out.push((v, fmt_kp(v)));
                v += step;
            }
        }
        out
    }
}

fn reference_style(theme: Theme) -> Style {
    if theme.color {
        Style::new().fg(Color::LightRed).add_modifier(Modifier::BOLD)
    } else {
        Style::new().add_modifier(Modifier::BOLD)
    }
}

fn prediction_style(theme: Theme) -> Style {
    if theme.color {
        Style::new().fg(Color::LightMagenta)
    } else {
        Style::new()
    }
}

/// The marks of the plot, by what they show: each its own shape, so the
/// kinds stay apart without colour.
pub fn marks(theme: Theme) -> [(&'static str, Mark, Draw); 5] {
    [
        ("run", Mark::char(theme, "•", "o"), Draw::Points),
        ("mean", Mark::char(theme, "█", "#"), Draw::Points),
        ("range", Mark::char(theme, "│", "|"), Draw::Line),
        ("paper", Mark::char(theme, "▄", "x"), Draw::Points),
        ("headless", Mark::line(theme, "."), Draw::Line),
    ]
}

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let setup = app.config.measure.settling.as_ref();
    let reference = setup.and_then(|s| s.reference.as_ref());
    let rows = settling_by_gain(&app.history);
    let results: Vec<(f64, f64)> = app
        .history
        .iter()
        .filter(|h| h.kind == "settling")
        .filter_map(|h| h.value.map(|v| (h.kp, v)))
        .collect();
    let predicted: Vec<(f64, f64)> = app
        .headless
        .as_ref()
        .map(|p| p.points.iter().filter_map(|q| q.mean_s.map(|m| (q.kp, m))).collect())
        .unwrap_or_default();
    let mut kps: Vec<f64> = results.iter().map(|p| p.0).collect();
    kps.extend(reference.iter().flat_map(|r| r.1.iter().map(|q| q[0])));
    kps.extend(predicted.iter().map(|p| p.0));
    let axis = KpAxis::new(&kps);
    let x = |pts: &[(f64, f64)]| -> Vec<(f64, f64)> { pts.iter().map(|&(k, v)| (axis.x(k), v)).collect() };
    let dots = x(&results);
    let means: Vec<(f64, f64)> = rows.iter().filter_map(|r| r.1.map(|s| (axis.x(r.0), s.mean))).collect();
    let spreads: Vec<Vec<(f64, f64)>> = rows
        .iter()
        .filter_map(|r| r.1.filter(|s| s.n > 1).map(|s| vec![(axis.x(r.0), s.min), (axis.x(r.0), s.max)]))
        .collect();
    let refs: Vec<(f64, f64)> =
        reference.map(|r| r.1.iter().map(|q| (axis.x(q[0]), q[1])).collect()).unwrap_or_default();
    let pred = x(&predicted);
    let y_hi = dots
        .iter()
        .chain(&refs)
        .chain(&pred)
        .chain(spreads.iter().flatten())
        .map(|p| p.1)
        .fold(0.0, f64::max)
        .max(1.0)
        * 1.1;

    let [run, mean, range, paper, headless] = marks(theme);
    let entry = |(name, mark, draw): (&str, Mark, Draw), st: Style| {
        Span::styled(format!("{} {name}", mark.sample(draw)), st)
    };
    let mut legend = vec![
        entry(run, style::trace(theme, 0)),
        entry(mean, style::good(theme)),
        entry((range.0, range.1, Draw::Points), style::good(theme)),
    ];
    if reference.is_some() {
        legend.push(entry(paper, reference_style(theme)));
    }
    if app.headless.is_some() {
        legend.push(entry(headless, prediction_style(theme)));
    }
    let mut head = vec![Line::from(style::title_line(theme, "Settling time vs Kp (s)", area.width))];
    head.extend(text::pack(legend, usize::from(area.width)));
    let note = match (&app.headless, &app.headless_note) {
        (Some(h), _) => Some(format!("headless: {}", h.dir.display())),
        (None, Some(note)) => Some(format!("no headless prediction: {note}")),
        (None, None) => None,
    };
    if let Some(n) = note {
        head.extend(
            text::wrap(&n, usize::from(area.width), "  ")
                .into_iter()
                .map(|r| Line::styled(r, style::dim(theme))),
        );
    }
    let [h, body] = Layout::vertical([Constraint::Length(head.len() as u16), Constraint::Min(0)]).areas(area);
    text::lines(frame, h, head);
    if body.height < 4 {
        return;
    }
    let mut series = Vec::new();
    if !pred.is_empty() {
        series.push(Series::new(headless.0, &pred, headless.2, headless.1, prediction_style(theme)));
    }
    for s in &spreads {
        series.push(Series::new(range.0, s, range.2, range.1, style::good(theme)));
    }
    if !refs.is_empty() {
        series.push(Series::new(paper.0, &refs, paper.2, paper.1, reference_style(theme)));
    }
    // The mean last: on top of the results it is the mean of.
    series.push(Series::new(run.0, &dots, run.2, run.1, style::trace(theme, 0)));
    series.push(Series::new(mean.0, &means, mean.2, mean.1, style::good(theme)));
    let axes = Axes {
        x: (axis.x0, axis.x1),
        y: (0.0, y_hi),
        x_ticks: axis.ticks(&kps),
        y_top: format!("{y_hi:.0} s"),
        y_bottom: "0".into(),
    };
    plot::draw(frame.buffer_mut(), body, &axes, &series, theme);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_axis_with_a_slot_for_kp_0_when_the_gains_span_a_decade() {
        let a = KpAxis::new(&[0.0, 120.0, 3040.0]);
        assert!(a.is_log());
        assert_eq!(a.x(1000.0), 3.0);
        assert!(a.x(0.0) < a.x(120.0) - 0.3, "Kp 0 left of the smallest gain");
        assert!(a.x0 < a.x(0.0) && a.x1 > a.x(3040.0));
        // Ticks at the gains: 0 in its slot, 120 and 3040, then the decade between.
        let t = a.ticks(&[0.0, 120.0, 3040.0]);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0", "120", "3040", "1000"]);
        assert_eq!(t[0].0, a.x(0.0));
        assert_eq!(t[2].0, 3040f64.log10());
        // Within a decade: linear, round steps of 1-2-5 under a third of the top.
        let a = KpAxis::new(&[0.0, 500.0, 1000.0]);
        assert!(!a.is_log());
        assert_eq!(a.x(500.0), 500.0);
        let labels: Vec<String> = a.ticks(&[0.0, 500.0, 1000.0]).into_iter().map(|t| t.1).collect();
        assert_eq!(labels, ["0", "500", "1000", "200", "400", "600", "800"]);
    }
}
