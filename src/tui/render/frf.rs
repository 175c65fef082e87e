//! The FRF panel: the model's closed-loop response at the selected gain
//! (tip over base, and sensor volts per metre of base) in dB and, when
//! there is room, phase, on a logarithmic frequency axis (ratatui's `Chart`
//! is linear: x is `log10(f)`, labelled in Hz). Kp 0 is the faint reference.
//! A stepped-sine sweep's measured points go over the curves as they arrive
//! (a poor fit marked apart), with the half-power f_n and damping once the
//! peak is bracketed. A measured phase (wrapped, ±180°) is drawn at the turn
//! nearest the curve's unwrapped phase at its frequency.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::plot::{self, Axes, Draw, Mark, Series};
use super::{style, text};
use crate::experiment::sweep::SweepPoint;
use crate::tui::app::App;
use crate::tui::app::Theme;
use crate::tui::update::{fmt_kp, fmt_limit};

/// A measured point whose fit explains less than this fraction of the
/// variance is drawn as a poor fit.
pub const POOR_FIT: f64 = 0.95;

/// The marks of the FRF charts, by what they show: the model at the
/// selected gain (solid), at Kp 0 (dashed, another mark), measured points
/// (a good fit, a poor one). Shapes tell them apart without colour.
pub fn marks(theme: Theme) -> [(&'static str, Mark, Draw); 4] {
    [
        ("selected Kp", Mark::line(theme, "*"), Draw::Line),
        ("Kp 0", Mark::char(theme, "·", "."), Draw::Dashed),
        ("measured", Mark::char(theme, "•", "o"), Draw::Points),
        ("poor fit", Mark::char(theme, "▄", "x"), Draw::Points),
    ]
}

/// A poor fit's mark (a chart colours only the mark: no background).
fn poor_style(theme: crate::tui::app::Theme) -> Style {
    if theme.color {
        Style::new().fg(ratatui::style::Color::Yellow).add_modifier(ratatui::style::Modifier::BOLD)
    } else {
        Style::new().add_modifier(ratatui::style::Modifier::BOLD)
    }
}

/// Which quantity of a measured point a chart shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Of {
    TipDb,
    TipPhase,
    SensorDb,
    SensorPhase,
}

fn db(x: f64) -> f64 {
    20.0 * x.max(1e-300).log10()
}

/// `phase` (deg) moved by whole turns to the nearest of `reference`.
fn nearest_turn(phase: f64, reference: f64) -> f64 {
    if !reference.is_finite() {
        return phase;
    }
    phase + 360.0 * ((reference - phase) / 360.0).round()
}

/// `values` on the grid `xs` (ascending), linearly at `x`.
fn at(xs: &[f64], values: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&v| v < x).clamp(1, xs.len().saturating_sub(1).max(1));
    match (xs.get(i - 1), xs.get(i), values.get(i - 1), values.get(i)) {
        (Some(&x0), Some(&x1), Some(&y0), Some(&y1)) if x1 > x0 => y0 + (y1 - y0) * (x - x0) / (x1 - x0),
        _ => values.first().copied().unwrap_or(f64::NAN),
    }
}

/// Chart points, (x, y).
type Points = Vec<(f64, f64)>;

/// The measured points of a chart, (log10 f, value): good fits, poor fits.
fn measured(points: &[SweepPoint], of: Of, xs: &[f64], curve: &[f64]) -> (Points, Points) {
    let mut good = Vec::new();
    let mut poor = Vec::new();
    for p in points {
        let x = p.frequency_hz.log10();
        // No reading at all (under the chain's smallest reading): no dB, no phase.
        let magnitude = match of {
            Of::TipDb | Of::TipPhase => p.tip_over_base,
            Of::SensorDb | Of::SensorPhase => p.sensor_volts_per_m,
        };
        if magnitude.is_nan() || magnitude <= 0.0 {
            continue;
        }
        let y = match of {
            Of::TipDb => db(p.tip_over_base),
            Of::SensorDb => db(p.sensor_volts_per_m),
            Of::TipPhase => nearest_turn(p.tip_phase_deg, at(xs, curve, x)),
            Of::SensorPhase => nearest_turn(p.sensor_phase_deg, at(xs, curve, x)),
        };
        if !y.is_finite() {
            continue;
        }
        if p.goodness >= POOR_FIT {
            good.push((x, y));
        } else {
            poor.push((x, y));
        }
    }
    (good, poor)
}

/// Rows from which the phase charts are drawn too.
pub const PHASE_FROM_ROWS: u16 = 30;

fn fmt_hz(f: f64) -> String {
    if f >= 100.0 {
        format!("{f:.0} Hz")
    } else if f >= 10.0 {
        format!("{f:.1} Hz")
    } else {
        format!("{f:.2} Hz")
    }
}

#[allow(clippy::too_many_arguments)]
fn chart(
    frame: &mut Frame,
    area: Rect,
    app: &App,
    title: &str,
    at_kp: &[f64],
    open: &[f64],
    unit: &str,
    of: Of,
) {
    let theme = app.config.theme;
    let c = &app.frf;
    let xs: Vec<f64> = c.frequencies_hz.iter().map(|f| f.log10()).collect();
    let cur: Vec<(f64, f64)> =
        xs.iter().copied().zip(at_kp.iter().copied()).filter(|p| p.1.is_finite()).collect();
    let refp: Vec<(f64, f64)> =
        xs.iter().copied().zip(open.iter().copied()).filter(|p| p.1.is_finite()).collect();
    let (x0, x1) = (xs.first().copied().unwrap_or(0.0), xs.last().copied().unwrap_or(1.0));
    let (good, poor) = match &app.sweep {
        Some(v) => measured(&v.points, of, &xs, at_kp),
        None => (Vec::new(), Vec::new()),
    };
    let in_range = |p: &&(f64, f64)| p.0 >= x0 && p.0 <= x1;
    let (lo, hi) = cur
        .iter()
        .chain(&refp)
        .chain(good.iter().filter(in_range))
        .chain(poor.iter().filter(in_range))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (-1.0, 1.0) };
    let pad = 0.05 * (hi - lo);
    let [sel, open_m, good_m, poor_m] = marks(theme);
    let mut series = vec![
        Series::new(open_m.0, &refp, open_m.2, open_m.1, style::dim(theme)),
        Series::new(sel.0, &cur, sel.2, sel.1, style::trace(theme, 4)),
    ];
    // Measured points last: drawn over the curves.
    series.push(Series::new(good_m.0, &good, good_m.2, good_m.1, style::good(theme)));
    series.push(Series::new(poor_m.0, &poor, poor_m.2, poor_m.1, poor_style(theme)));
    let x_ticks =
        [0.0, 0.5, 1.0].iter().map(|k| x0 + k * (x1 - x0)).map(|x| (x, fmt_hz(10f64.powf(x)))).collect();
    let [t, body] = Layout::vertical([Constraint::Length(1), Constraint::Min(0)]).areas(area);
    text::lines(frame, t, vec![Line::styled(title.to_string(), style::title(theme))]);
    let axes = Axes {
        x: (x0, x1),
        y: (lo - pad, hi + pad),
        x_ticks,
        y_top: format!("{:.0} {unit}", hi + pad),
        y_bottom: format!("{:.0}", lo - pad),
    };
    plot::draw(frame.buffer_mut(), body, &axes, &series, theme);
}

/// The sweep's lines: progress, the worst fit, the half-power analysis, and
/// why it is not resolved or was aborted.
fn sweep_lines(app: &App) -> Vec<Line<'static>> {
    let theme = app.config.theme;
    let Some(v) = &app.sweep else { return Vec::new() };
    let [_, _, good_m, poor_m] = marks(theme);
    let mut progress = vec![Span::styled(
        format!(
            "{} measured Kp {}: {} of {}..{} pts",
            good_m.1.sample(good_m.2),
            fmt_kp(v.kp),
            v.points.len(),
            v.grid,
            v.max_points
        ),
        style::good(theme),
    )];
    if let (true, Some(f)) = (v.running(), v.measuring_hz) {
        progress.push(Span::raw(format!(", now {f:.3} Hz")));
    }
    if v.kp != app.frf.kp {
        progress.push(Span::styled(format!(" (curves at Kp {})", fmt_kp(app.frf.kp)), style::dim(theme)));
    }
    let mut time = Vec::new();
    if v.running() {
        let now = app.latest.map_or(v.started_s, |f| f.time_s);
        time.push(Line::styled(format!("time {}", v.progress(now)), style::dim(theme)));
    }
    let worst = v.points.iter().map(|p| p.goodness).fold(f64::INFINITY, f64::min);
    let fit = if !worst.is_finite() {
        Line::styled("fit: no point yet", style::dim(theme))
    } else if worst < POOR_FIT {
        let poor = v.points.iter().filter(|p| p.goodness < POOR_FIT).count();
        Line::styled(
            format!("worst fit {worst:.4} (tip/sensor): {poor} POOR, marked {}", poor_m.1.sample(poor_m.2)),
            style::warning(theme),
        )
    } else {
        Line::raw(format!("worst fit {worst:.4} (tip/sensor, variance explained)"))
    };
    let mut lines = vec![Line::from(progress)];
    lines.extend(time);
    lines.push(fit);
    let problem = match (&v.result, &v.aborted) {
        (Some(r), _) if !r.resolved => r.resolution_problem.clone().map(|w| format!("NOT resolved: {w}")),
        (_, Some(why)) => Some(format!("sweep ABORTED: {why}")),
        _ => None,
    };
    match (v.half_power(), v.natural_hz()) {
        (Some(h), Some(f)) => {
            let (state, st) = match (&v.result, &v.aborted) {
                (Some(r), _) if r.resolved => ("resolved", style::good(theme)),
                (Some(_), _) => ("NOT resolved", style::warning(theme)),
                (None, Some(_)) => ("before the abort", Style::new()),
                (None, None) => ("so far", Style::new()),
            };
            lines.push(Line::styled(
                format!("half-power f_n {f:.3} Hz damping {:.4} {state}", h.damping_ratio),
                st,
            ));
        }
        _ => lines.push(match &v.result {
            Some(r) => Line::styled(
                format!("no half-power damping: {}", r.half_power_problem.as_deref().unwrap_or("?")),
                style::warning(theme),
            ),
            None => Line::styled("half-power: the peak is not bracketed yet", style::dim(theme)),
        }),
    }
    if let Some(p) = problem {
        lines.push(Line::styled(p, style::warning(theme)));
    }
    lines
}

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let theme = app.config.theme;
    let c = &app.frf;
    let [sel, open_m, _, _] = marks(theme);
    let legend = vec![
        Span::styled(format!("{} Kp {}", sel.1.sample(sel.2), fmt_kp(c.kp)), style::trace(theme, 4)),
        Span::styled(format!("{} Kp 0", open_m.1.sample(open_m.2)), style::dim(theme)),
        Span::styled("(one-sample delay)", style::dim(theme)),
    ];
    let mut head = vec![Line::from(style::title_line(theme, "FRF: model, sampled loop", area.width))];
    head.extend(text::pack(legend, usize::from(area.width)));
    head.push(if c.stable {
        Line::styled(
            format!("stability limit Kp {}: below it", fmt_limit(c.stability_limit)),
            style::good(theme),
        )
    } else {
        Line::styled(
            format!("PAST THE STABILITY LIMIT Kp {}: no steady state", fmt_limit(c.stability_limit)),
            style::warning(theme),
        )
    });
    head.extend(sweep_lines(app));
    let head = text::fit(head, area.width);
    let [h, body] = Layout::vertical([Constraint::Length(head.len() as u16), Constraint::Min(0)]).areas(area);
    text::lines(frame, h, head);
    if area.height >= PHASE_FROM_ROWS {
        let [a, b, cc, d] = Layout::vertical([Constraint::Ratio(1, 4); 4]).areas(body);
        chart(frame, a, app, "|tip / base| dB", &c.at_kp.tip_db, &c.open.tip_db, "dB", Of::TipDb);
        chart(
            frame,
            b,
            app,
            "phase tip / base deg",
            &c.at_kp.tip_phase_deg,
            &c.open.tip_phase_deg,
            "deg",
            Of::TipPhase,
        );
        chart(
            frame,
            cc,
            app,
            "|sensor / base| dB re 1 V/m",
            &c.at_kp.sensor_db,
            &c.open.sensor_db,
            "dB",
            Of::SensorDb,
        );
        chart(
            frame,
            d,
            app,
            "phase sensor / base deg",
            &c.at_kp.sensor_phase_deg,
            &c.open.sensor_phase_deg,
            "deg",
            Of::SensorPhase,
        );
    } else {
        let [a, b] = Layout::vertical([Constraint::Ratio(1, 2); 2]).areas(body);
        chart(
            frame,
            a,
            app,
            "|tip / base| dB  (phase: a taller terminal)",
            &c.at_kp.tip_db,
            &c.open.tip_db,
            "dB",
            Of::TipDb,
        );
        chart(
            frame,
            b,
            app,
            "|sensor / base| dB re 1 V/m",
            &c.at_kp.sensor_db,
            &c.open.sensor_db,
            "dB",
            Of::SensorDb,
        );
    }
}
