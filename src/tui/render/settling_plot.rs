//! Settling time against Kp as a plot: every result since the start, the
//! mean and spread (min..max) at each gain, the profile's reference points
//! (the paper's values) and, when one was loaded, the headless prediction for
//! the same profile. The Kp axis is logarithmic when the positive gains span
//! a decade or more, as in the headless plots, with Kp 0 in a slot left of
//! the axis (ratatui's `Chart` is linear: x is `log10(Kp)`, labelled in Kp).

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph};
use ratatui::Frame;

use super::style;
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

    /// Labels at evenly spaced positions (as `Chart` places them): the Kp there.
    pub fn labels(&self, n: usize) -> Vec<String> {
        (0..n)
            .map(|i| {
                let x = self.x0 + (self.x1 - self.x0) * i as f64 / (n.max(2) - 1) as f64;
                match self.log {
                    true if x < self.zero_x + 0.5 * ZERO_SLOT_DECADES => {
                        if i == 0 && self.x0 <= self.zero_x {
                            "0 |".to_string()
                        } else {
                            String::new()
                        }
                    }
                    true => fmt_kp(round2(10f64.powf(x))),
                    false => fmt_kp(round2(x.max(0.0))),
                }
            })
            .collect()
    }
}

/// Two significant figures.
fn round2(v: f64) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return 0.0;
    }
    let p = 10f64.powf(v.log10().floor() - 1.0);
    (v / p).round() * p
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

/// Marks of each kind, as the legend names them.
pub const MARK_RESULT: &str = "•";
pub const MARK_MEAN: &str = "█";
pub const MARK_REFERENCE: &str = "▄";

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

    let mut legend = vec![
        Span::styled(format!("{MARK_RESULT} run "), style::trace(theme, 0)),
        Span::styled(format!("{MARK_MEAN} mean | range "), style::good(theme)),
    ];
    if reference.is_some() {
        legend.push(Span::styled(format!("{MARK_REFERENCE} paper "), reference_style(theme)));
    }
    if app.headless.is_some() {
        legend.push(Span::styled("— headless", prediction_style(theme)));
    }
    let mut head =
        vec![Line::from(style::title_line(theme, "Settling time vs Kp (s)", area.width)), Line::from(legend)];
    match (&app.headless, &app.headless_note) {
        (Some(h), _) => head.push(Line::styled(format!("headless: {}", h.dir.display()), style::dim(theme))),
        (None, Some(note)) => {
            head.push(Line::styled(format!("no headless prediction: {note}"), style::dim(theme)))
        }
        (None, None) => {}
    }
    let [h, body] = Layout::vertical([Constraint::Length(head.len() as u16), Constraint::Min(0)]).areas(area);
    frame.render_widget(Paragraph::new(head), h);
    if body.height < 4 {
        return;
    }
    let line_marker = if theme.braille { Marker::Braille } else { Marker::Dot };
    let mut sets = Vec::new();
    if !pred.is_empty() {
        sets.push(
            Dataset::default()
                .name("headless")
                .marker(line_marker)
                .graph_type(GraphType::Line)
                .style(prediction_style(theme))
                .data(&pred),
        );
    }
    for s in &spreads {
        sets.push(
            Dataset::default()
                .marker(line_marker)
                .graph_type(GraphType::Line)
                .style(style::good(theme))
                .data(s),
        );
    }
    if !refs.is_empty() {
        sets.push(
            Dataset::default()
                .name("paper")
                .marker(Marker::HalfBlock)
                .graph_type(GraphType::Scatter)
                .style(reference_style(theme))
                .data(&refs),
        );
    }
    // The mean last: on top of the results it is the mean of.
    sets.push(
        Dataset::default()
            .name("this run")
            .marker(Marker::Dot)
            .graph_type(GraphType::Scatter)
            .style(style::trace(theme, 0))
            .data(&dots),
    );
    sets.push(
        Dataset::default()
            .name("mean")
            .marker(Marker::Block)
            .graph_type(GraphType::Scatter)
            .style(style::good(theme))
            .data(&means),
    );
    let xl: Vec<Line> = axis.labels(3).into_iter().map(Line::raw).collect();
    let chart = Chart::new(sets)
        .x_axis(Axis::default().bounds([axis.x0, axis.x1]).labels(xl).style(style::dim(theme)))
        .y_axis(
            Axis::default()
                .bounds([0.0, y_hi])
                .labels(vec![Line::raw("0"), Line::raw(format!("{y_hi:.0} s"))])
                .style(style::dim(theme)),
        )
        .legend_position(None);
    frame.render_widget(chart, body);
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
        let l = a.labels(3);
        assert_eq!(l[0], "0 |");
        // The right end: 10^(log10 3040 + 0.08·(log10 3040 − log10 120)) = 3920 → 3900.
        assert_eq!(l[2], "3900");
        // Within a decade: linear.
        let a = KpAxis::new(&[0.0, 500.0, 1000.0]);
        assert!(!a.is_log());
        assert_eq!(a.x(500.0), 500.0);
        assert_eq!(a.labels(3), ["0", "500", "1100"]);
    }
}
