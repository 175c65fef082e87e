//! The SVG plots of a headless run: settling time and percentage decrease
//! against Kp (with the published values beside them), the measured FRF with
//! the analytical curves, and representative time series.

use super::cases::{Case, CaseOutcome, CaseRun};
use super::summary::{ResultRow, Summary};
use crate::model::frf::{linear_grid, ContinuousLoop};
use crate::model::sampled::SampledLoop;
use crate::model::ModalModel;
use crate::profile::{Experiment, ExperimentKind, Profile, SettlingCriterion};
use crate::report::{Colour, LinePlot, Series, Style, OKABE_ITO};

/// Points of the analytical curves.
const CURVE_POINTS: usize = 400;

/// Every plot of the run as (file name, plot).
pub(crate) fn plots(
    profile: &Profile,
    model: &ModalModel,
    summary: &Summary,
    cases: &[Case],
    runs: &[CaseRun],
) -> Vec<(String, LinePlot)> {
    let mut out = Vec::new();
    for (i, e) in profile.experiments.iter().enumerate() {
        let rows: Vec<&ResultRow> = summary.results.iter().filter(|r| r.experiment == e.name).collect();
        match e.kind {
            ExperimentKind::Settling => {
                out.push((format!("{}.svg", e.name), settling_plot(profile, e, &rows)))
            }
            ExperimentKind::Sustained | ExperimentKind::Response => {
                out.push((format!("{}.svg", e.name), decrease_plot(e, &rows)))
            }
            ExperimentKind::Sweep => {
                let (tip, sensor) = frf_plots(profile, model, e, &rows);
                out.push((format!("{}.svg", e.name), tip));
                out.push((format!("{}_sensor.svg", e.name), sensor));
            }
        }
        if let Some(p) = time_plot(e, i, cases, runs) {
            out.push((format!("{}_time.svg", e.name), p));
        }
    }
    out
}

fn reference_series(e: &Experiment) -> Option<Series> {
    e.reference.as_ref().map(|r| {
        Series::new(r.label.clone(), r.points.iter().map(|p| (p[0], p[1])).collect(), Style::LineMarkers)
            .with_colour(OKABE_ITO[5])
    })
}

fn settling_plot(profile: &Profile, e: &Experiment, rows: &[&ResultRow]) -> LinePlot {
    let mut points = Vec::new();
    let mut bars = Vec::new();
    for r in rows {
        if let (Some(t), Some(s)) = (r.settling_time_s, &r.settling_spread_s) {
            points.push((r.kp, t));
            bars.push((s.min, s.max));
        }
    }
    let phases = rows.first().and_then(|r| r.stop_phases).unwrap_or(1);
    let label = if phases > 1 {
        format!("simulated: mean, range of {phases} stop phases")
    } else {
        "simulated".into()
    };
    let mut plot = LinePlot::new(
        format!("{}: settling time against Kp ({})", profile.name, e.name),
        "Kp (actuator V per sensor V)",
        "settling time (s)",
    )
    .with_series(
        Series::new(label, points, Style::LineMarkers).with_colour(OKABE_ITO[0]).with_error_bars(bars),
    );
    if let Some(s) = reference_series(e) {
        plot = plot.with_series(s);
    }
    plot
}

fn decrease_plot(e: &Experiment, rows: &[&ResultRow]) -> LinePlot {
    let points = rows.iter().filter_map(|r| r.percent_decrease.map(|d| (r.kp, d))).collect();
    let mut plot = LinePlot::new(
        format!("Percentage decrease of the steady amplitude ({})", e.name),
        "Kp (actuator V per sensor V)",
        "decrease (%)",
    )
    .with_series(Series::new("simulated", points, Style::LineMarkers).with_colour(OKABE_ITO[0]));
    if let Some(s) = reference_series(e) {
        plot = plot.with_series(s);
    }
    plot
}

fn frf_plots(
    profile: &Profile,
    model: &ModalModel,
    e: &Experiment,
    rows: &[&ResultRow],
) -> (LinePlot, LinePlot) {
    let freqs: Vec<f64> =
        rows.iter().filter_map(|r| r.frf.as_ref()).flat_map(|p| p.iter().map(|q| q.frequency_hz)).collect();
    let lo = freqs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = freqs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let grid = linear_grid(lo, hi, CURVE_POINTS).unwrap_or_default();
    let kps: Vec<f64> = rows.iter().map(|r| r.kp).collect();
    let continuous = ContinuousLoop::new(model).sweep(&kps, &grid);
    let sampled = SampledLoop::new(model, 1.0 / profile.controller.sample_rate_hz)
        .map(|s| s.sweep(&kps, &grid))
        .unwrap_or_default();
    let mut tip = LinePlot::new(
        format!("{}: |tip/base|, measured (markers) and analytical ({})", profile.name, e.name),
        "frequency (Hz)",
        "|tip / base|",
    );
    tip.y_log = true;
    let mut sensor = LinePlot::new(
        format!("{}: sensor volts per metre of base motion ({})", profile.name, e.name),
        "frequency (Hz)",
        "|v / base| (V/m)",
    );
    sensor.y_log = true;
    for (g, r) in rows.iter().enumerate() {
        let colour = OKABE_ITO[g % OKABE_ITO.len()];
        let pts = r.frf.as_deref().unwrap_or_default();
        let kp = r.kp;
        tip.series.push(
            Series::markers(
                format!("Kp {kp} simulated bench"),
                pts.iter().map(|p| (p.frequency_hz, p.tip_over_base)).collect(),
            )
            .with_colour(colour),
        );
        sensor.series.push(
            Series::markers(
                format!("Kp {kp} simulated bench"),
                pts.iter().map(|p| (p.frequency_hz, p.sensor_volts_per_m)).collect(),
            )
            .with_colour(colour),
        );
        if let Some(curve) = sampled.get(g) {
            tip.series.push(
                Series::line(
                    format!("Kp {kp} sampled loop"),
                    curve.iter().map(|c| (c.frequency_hz, c.tip_over_base.norm())).collect(),
                )
                .with_colour(colour),
            );
            sensor.series.push(
                Series::line(
                    format!("Kp {kp} sampled loop"),
                    curve.iter().map(|c| (c.frequency_hz, c.sensor_volts_per_m.norm())).collect(),
                )
                .with_colour(colour),
            );
        }
        if let Some(curve) = continuous.get(g) {
            tip.series.push(
                Series::new(
                    String::new(),
                    curve.iter().map(|c| (c.frequency_hz, c.tip_over_base.norm())).collect(),
                    Style::Dashed,
                )
                .with_colour(colour),
            );
        }
    }
    tip.vertical_markers.push((model.first().frequency_hz, format!("{:.2} Hz", model.first().frequency_hz)));
    (tip, sensor)
}

/// Up to three gains of the experiment (lowest, middle, highest) over time.
fn time_plot(e: &Experiment, index: usize, cases: &[Case], runs: &[CaseRun]) -> Option<LinePlot> {
    let traced: Vec<(f64, &CaseRun)> = cases
        .iter()
        .zip(runs)
        .filter(|(c, r)| c.experiment == index && !r.trace.points().is_empty())
        .map(|(c, r)| (c.kp, r))
        .collect();
    if traced.is_empty() {
        return None;
    }
    let mut band_span = None;
    let mut pick = vec![0, traced.len() / 2, traced.len() - 1];
    pick.dedup();
    let mut plot = LinePlot::new(
        format!("Relative tip displacement over time ({})", e.name),
        "time (s)",
        "tip − base (mm)",
    );
    for (n, &i) in pick.iter().enumerate() {
        let (kp, run) = traced[i];
        let stop = match &run.outcome {
            CaseOutcome::Settling(s) => Some(s.stop_time_s),
            _ => None,
        };
        if let (Some(t), 0) = (stop, n) {
            plot.vertical_markers.push((t, "stop, control on".into()));
            // The excitation is the same for every gain: show the settling.
            let end = run.trace.points().last().map_or(t, |p| p[0]);
            plot.x_range = Some(((t - 2.0).max(0.0), end));
            band_span = Some((t, end));
        }
        plot.series.push(
            Series::line(format!("Kp {kp}"), run.trace.points().iter().map(|p| (p[0], 1e3 * p[1])).collect())
                .with_colour(OKABE_ITO[n]),
        );
    }
    // The band on top of the traces, where it can be seen.
    if let (Some((t, end)), Some(SettlingCriterion::RelativeTip { band_m })) = (band_span, &e.criterion) {
        let b = 1e3 * band_m;
        let black = Colour::rgb(0, 0, 0);
        plot.series.push(
            Series::new(format!("±{b} mm band"), vec![(t, b), (end, b)], Style::Dashed).with_colour(black),
        );
        plot.series
            .push(Series::new(String::new(), vec![(t, -b), (end, -b)], Style::Dashed).with_colour(black));
    }
    Some(plot)
}
