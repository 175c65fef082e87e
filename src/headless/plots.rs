//! The SVG plots of a headless run: settling time and percentage decrease
//! against Kp (the published values beside them as markers of their own),
//! the measured FRF with the analytical curves (magnitude above phase), and
//! representative time series (decimated by min/max per pixel column, so no
//! peak is lost), with a zoom on the controlled gains, the settling instants
//! and the band, or the window a sustained amplitude is measured over.

use super::cases::{Case, CaseOutcome, CaseRun, DEFAULT_RECORD_S, DEFAULT_SUSTAINED_EXCITE_S};
use super::summary::{ResultRow, Summary};
use crate::experiment::sweep::SweepPoint;
use crate::model::frf::{linear_grid, ContinuousLoop, Response};
use crate::model::sampled::SampledLoop;
use crate::model::ModalModel;
use crate::profile::{Experiment, ExperimentKind, MeasureOn, Profile, SettlingCriterion};
use crate::report::{
    Colour, Figure, LegendPlace, LinePlot, MarkerShape, Series, Span, Style, VerticalMarker, OKABE_ITO,
};

/// Points of the analytical curves.
const CURVE_POINTS: usize = 400;
/// A Kp axis goes logarithmic when its positive gains span this factor or more.
const LOG_KP_SPAN: f64 = 10.0;
/// The published values: vermillion diamonds, apart from the simulation's blue circles.
const REFERENCE_COLOUR: Colour = OKABE_ITO[1];
const BLACK: Colour = Colour::rgb(0, 0, 0);
/// Colours of the time traces: Kp 0, then the controlled gains.
/// Width of figures with the legend beside the plot, px.
const WIDE: f64 = 1000.0;
const TRACE_COLOURS: [Colour; 4] = [OKABE_ITO[0], OKABE_ITO[1], OKABE_ITO[2], OKABE_ITO[4]];

/// Every plot of the run as (file name, figure).
pub(crate) fn plots(
    profile: &Profile,
    model: &ModalModel,
    summary: &Summary,
    cases: &[Case],
    runs: &[CaseRun],
) -> Vec<(String, Figure)> {
    let mut out = Vec::new();
    for (i, e) in profile.experiments.iter().enumerate() {
        let rows: Vec<&ResultRow> = summary.results.iter().filter(|r| r.experiment == e.name).collect();
        match e.kind {
            ExperimentKind::Settling => {
                out.push((format!("{}.svg", e.name), single(settling_plot(profile, e, &rows))))
            }
            ExperimentKind::Sustained | ExperimentKind::Response => {
                out.push((format!("{}.svg", e.name), single(decrease_plot(e, &rows))))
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

fn single(plot: LinePlot) -> Figure {
    Figure::new(plot.title.clone()).with_panel(plot, crate::report::svg::HEIGHT)
}

fn reference_series(e: &Experiment) -> Option<Series> {
    e.reference.as_ref().map(|r| {
        Series::markers(r.label.clone(), r.points.iter().map(|p| (p[0], p[1])).collect())
            .with_colour(REFERENCE_COLOUR)
            .with_marker(MarkerShape::Diamond)
            .hollow()
    })
}

/// A log Kp axis when the positive gains span [`LOG_KP_SPAN`] or more; Kp 0
/// then goes into the slot left of the axis break.
fn kp_axis(plot: &mut LinePlot, kps: impl Iterator<Item = f64>) {
    let (lo, hi) = kps.filter(|&k| k > 0.0).fold((f64::INFINITY, 0.0f64), |(a, b), k| (a.min(k), b.max(k)));
    if hi / lo >= LOG_KP_SPAN {
        plot.x_log = true;
        plot.x_zero_slot = true;
        plot.x_label = "Kp (actuator V per sensor V), log scale; Kp 0 left of the break".into();
    } else {
        plot.x_label = "Kp (actuator V per sensor V)".into();
    }
}

fn reference_kps(e: &Experiment) -> Vec<f64> {
    e.reference.iter().flat_map(|r| r.points.iter().map(|p| p[0])).collect()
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
    let law = match profile.controller.law {
        crate::profile::ControlLaw::Observer => ", observer law",
        crate::profile::ControlLaw::P => "",
    };
    let mut plot = LinePlot::new(
        format!("{}: settling time against Kp ({}{law})", profile.name, e.name),
        "",
        "settling time (s)",
    )
    .with_series(
        Series::new(label, points, Style::LineMarkers).with_colour(OKABE_ITO[0]).with_error_bars(bars),
    );
    kp_axis(&mut plot, rows.iter().map(|r| r.kp).chain(reference_kps(e)));
    if let Some(s) = reference_series(e) {
        plot = plot.with_series(s);
    }
    plot
}

fn decrease_plot(e: &Experiment, rows: &[&ResultRow]) -> LinePlot {
    let points = rows.iter().filter_map(|r| r.percent_decrease.map(|d| (r.kp, d))).collect();
    let mut plot = LinePlot::new(
        format!("Percentage decrease of the steady amplitude ({})", e.name),
        "",
        "decrease (%)",
    )
    .with_series(Series::new("simulated", points, Style::LineMarkers).with_colour(OKABE_ITO[0]));
    kp_axis(&mut plot, rows.iter().map(|r| r.kp).chain(reference_kps(e)));
    if let Some(s) = reference_series(e) {
        plot = plot.with_series(s);
    }
    plot
}

/// Phases in degrees made continuous along the list (no ±360° jumps).
fn unwrap_deg(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for v in values {
        let v = match out.last() {
            Some(&prev) if v.is_finite() && prev.is_finite() => v - 360.0 * ((v - prev) / 360.0).round(),
            _ => v,
        };
        out.push(v);
    }
    out
}

/// `v` moved by whole turns to lie within 180° of `reference`.
fn nearest_turn(v: f64, reference: f64) -> f64 {
    if v.is_finite() && reference.is_finite() {
        v - 360.0 * ((v - reference) / 360.0).round()
    } else {
        v
    }
}

/// The unwrapped curve's phase at `f` (linear interpolation), if inside it.
fn phase_at(curve: &[(f64, f64)], f: f64) -> Option<f64> {
    let i = curve.partition_point(|p| p.0 < f);
    match (curve.get(i.wrapping_sub(1)), curve.get(i)) {
        (Some(a), Some(b)) if b.0 > a.0 => Some(a.1 + (b.1 - a.1) * (f - a.0) / (b.0 - a.0)),
        (_, Some(b)) if b.0 == f => Some(b.1),
        _ => None,
    }
}

/// One quantity of the FRF (tip over base, or sensor volts per metre).
struct Quantity {
    title: String,
    y_label: &'static str,
    measured: fn(&SweepPoint) -> (f64, f64),
    model: fn(&Response) -> num_complex::Complex64,
    /// Points whose sensor reading clipped drawn apart (triangles, their own
    /// legend entry): their |v/base| is the ADC's full scale, too low.
    clipped_apart: bool,
}

fn frf_plots(profile: &Profile, model: &ModalModel, e: &Experiment, rows: &[&ResultRow]) -> (Figure, Figure) {
    let freqs: Vec<f64> =
        rows.iter().filter_map(|r| r.frf.as_ref()).flat_map(|p| p.iter().map(|q| q.frequency_hz)).collect();
    let lo = freqs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = freqs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let grid = linear_grid(lo, hi, CURVE_POINTS).unwrap_or_default();
    let kps: Vec<f64> = rows.iter().map(|r| r.kp).collect();
    let rate = profile.controller.sample_rate_hz;
    // The analytical curves of the law the bench ran: P's sampled and
    // continuous loops, or the observer law's sampled loop where it is linear
    // (it has no continuous counterpart: the observer is discrete).
    let observer = profile.controller.law == crate::profile::ControlLaw::Observer;
    let (sampled, continuous, sampled_name) = if observer {
        let curves = crate::control::Controller::observer_for_profile(model, profile)
            .ok()
            .and_then(|o| crate::control::ObserverLoop::new(model, &o, 1.0 / rate).ok())
            .map(|l| l.sweep(&kps, &grid))
            .unwrap_or_default();
        (curves, Vec::new(), "observer law's loop")
    } else {
        let sampled = SampledLoop::new(model, 1.0 / rate).map(|s| s.sweep(&kps, &grid)).unwrap_or_default();
        (sampled, ContinuousLoop::new(model).sweep(&kps, &grid), "sampled loop")
    };
    let quantities = [
        Quantity {
            title: format!(
                "{}: |tip/base|, measured (markers) and analytical (lines) ({})",
                profile.name, e.name
            ),
            y_label: "|tip / base|",
            measured: |p| (p.tip_over_base, p.tip_phase_deg),
            model: |r| r.tip_over_base,
            clipped_apart: false,
        },
        Quantity {
            title: format!("{}: sensor volts per metre of base motion ({})", profile.name, e.name),
            y_label: "|v / base| (V/m)",
            measured: |p| (p.sensor_volts_per_m, p.sensor_phase_deg),
            model: |r| r.sensor_volts_per_m,
            clipped_apart: true,
        },
    ];
    let f1 = model.first().frequency_hz;
    let mut figures = quantities.iter().map(|q| {
        let mut mag = LinePlot::new(q.title.clone(), "", q.y_label);
        mag.y_log = true;
        mag.legend = LegendPlace::Right;
        let mut phase = LinePlot::new("", "frequency (Hz)", "phase (°)");
        phase.legend = LegendPlace::Hidden;
        for (g, r) in rows.iter().enumerate() {
            let colour = OKABE_ITO[g % OKABE_ITO.len()];
            let kp = r.kp;
            let mut reference_phase: Vec<(f64, f64)> = Vec::new();
            for (name, curves, style) in [
                (format!("Kp {kp} {sampled_name} ({rate} Hz)"), &sampled, Style::Line),
                (format!("Kp {kp} continuous loop"), &continuous, Style::Dashed),
            ] {
                let Some(curve) = curves.get(g) else { continue };
                let values: Vec<num_complex::Complex64> = curve.iter().map(q.model).collect();
                let ph = unwrap_deg(values.iter().map(|v| v.arg().to_degrees()));
                let ph: Vec<(f64, f64)> = curve.iter().map(|c| c.frequency_hz).zip(ph).collect();
                // Start within 180° of −90°, where a base-excited resonance passes.
                let shift = ph.first().map_or(0.0, |p| nearest_turn(p.1, -90.0) - p.1);
                let ph: Vec<(f64, f64)> = ph.into_iter().map(|(f, p)| (f, p + shift)).collect();
                mag.series.push(
                    Series::new(
                        name,
                        curve.iter().zip(&values).map(|(c, v)| (c.frequency_hz, v.norm())).collect(),
                        style,
                    )
                    .with_colour(colour),
                );
                phase.series.push(Series::new("", ph.clone(), style).with_colour(colour));
                if reference_phase.is_empty() {
                    reference_phase = ph;
                }
            }
            let pts = r.frf.as_deref().unwrap_or_default();
            let measured: Vec<(f64, f64, f64)> = pts
                .iter()
                .map(|p| {
                    let (m, a) = (q.measured)(p);
                    (p.frequency_hz, m, a)
                })
                .collect();
            let unwrapped = unwrap_deg(measured.iter().map(|m| m.2));
            let measured_phase = measured
                .iter()
                .zip(unwrapped)
                .map(|(m, u)| {
                    let near = phase_at(&reference_phase, m.0).unwrap_or(-90.0);
                    (
                        m.0,
                        if reference_phase.is_empty() {
                            nearest_turn(u, -90.0)
                        } else {
                            nearest_turn(m.2, near)
                        },
                    )
                })
                .collect();
            // Markers last, on top of the curves.
            let clipped = |i: usize| q.clipped_apart && pts[i].reading_clipped;
            let (kept, cut): (Vec<_>, Vec<_>) = measured.iter().enumerate().partition(|(i, _)| !clipped(*i));
            let measured_phase: Vec<(f64, f64)> = measured_phase;
            mag.series.push(
                Series::markers(
                    format!("Kp {kp} simulated bench"),
                    kept.iter().map(|(_, m)| (m.0, m.1)).collect(),
                )
                .with_colour(colour),
            );
            phase.series.push(
                Series::markers("", kept.iter().map(|(i, _)| measured_phase[*i]).collect())
                    .with_colour(colour),
            );
            if !cut.is_empty() {
                mag.series.push(
                    Series::markers(
                        format!("Kp {kp} clipped, {} points (too low)", cut.len()),
                        cut.iter().map(|(_, m)| (m.0, m.1)).collect(),
                    )
                    .with_colour(colour)
                    .with_marker(MarkerShape::Triangle),
                );
                phase.series.push(
                    Series::markers("", cut.iter().map(|(i, _)| measured_phase[*i]).collect())
                        .with_colour(colour)
                        .with_marker(MarkerShape::Triangle),
                );
            }
        }
        mag.vertical_markers.push(VerticalMarker::new(f1, format!("model f₁ {f1:.2} Hz")));
        phase.vertical_markers.push(VerticalMarker::new(f1, ""));
        let mut fig = Figure::new(q.title.clone()).with_panel(mag, 460.0).with_panel(phase, 280.0);
        fig.width = WIDE;
        fig
    });
    let tip = figures.next().unwrap_or_default();
    let sensor = figures.next().unwrap_or_default();
    (tip, sensor)
}

/// The signal a time plot shows: what the experiment measures.
struct Shown {
    sensor: bool,
    label: &'static str,
    scale: f64,
    unit: &'static str,
}

fn shown(e: &Experiment) -> Shown {
    let sensor = match e.kind {
        ExperimentKind::Settling => matches!(e.criterion, Some(SettlingCriterion::SensorVoltage { .. })),
        ExperimentKind::Sustained | ExperimentKind::Response => e.measure == Some(MeasureOn::SensorVoltage),
        ExperimentKind::Sweep => false,
    };
    if sensor {
        Shown { sensor, label: "sensor, ch 0 − ch 1 (V)", scale: 1.0, unit: "V" }
    } else {
        Shown { sensor, label: "tip − base (mm)", scale: 1e3, unit: "mm" }
    }
}

fn trace_points(run: &CaseRun, s: &Shown) -> Vec<(f64, f64)> {
    let raw = if s.sensor { run.trace.sensor() } else { run.trace.tip() };
    raw.into_iter().map(|(t, y)| (t, s.scale * y)).collect()
}

/// Up to four gains: Kp 0 (if run) and the lowest, middle and highest of the others.
fn pick<'a>(traced: &[(f64, &'a CaseRun)]) -> Vec<(f64, &'a CaseRun)> {
    let (zero, controlled): (Vec<_>, Vec<_>) = traced.iter().copied().partition(|(kp, _)| *kp == 0.0);
    let mut out: Vec<(f64, &CaseRun)> = zero.into_iter().take(1).collect();
    if !controlled.is_empty() {
        let mut idx = vec![0, controlled.len() / 2, controlled.len() - 1];
        idx.dedup();
        out.extend(idx.into_iter().map(|i| controlled[i]));
    }
    out
}

/// A figure of an overview panel with the legend beside it and, below, a
/// zoom on the controlled gains sharing its colours.
fn with_zoom(title: String, mut overview: LinePlot, zoom: Option<LinePlot>) -> Figure {
    overview.legend = LegendPlace::Right;
    let mut fig = Figure::new(title);
    fig.width = WIDE;
    match zoom {
        Some(mut z) => {
            z.legend = LegendPlace::Hidden;
            fig.with_panel(overview, 420.0).with_panel(z, 360.0)
        }
        None => fig.with_panel(overview, crate::report::svg::HEIGHT),
    }
}

fn time_plot(e: &Experiment, index: usize, cases: &[Case], runs: &[CaseRun]) -> Option<Figure> {
    let traced: Vec<(f64, &CaseRun)> = cases
        .iter()
        .zip(runs)
        .filter(|(c, r)| c.experiment == index && !r.trace.is_empty())
        .map(|(c, r)| (c.kp, r))
        .collect();
    if traced.is_empty() {
        return None;
    }
    let picks = pick(&traced);
    let s = shown(e);
    let what = if s.sensor { "Sensor reading" } else { "Relative tip displacement" };
    let title = match e.kind {
        ExperimentKind::Settling => format!("Decay after the stop, first stop phase ({})", e.name),
        ExperimentKind::Sweep => format!("{what} over the sweep ({})", e.name),
        _ => format!("{what} over time ({})", e.name),
    };
    let mut overview = LinePlot::new(title.clone(), "time (s)", s.label);
    overview.series = picks
        .iter()
        .enumerate()
        .map(|(n, &(kp, run))| {
            Series::line(format!("Kp {kp}"), trace_points(run, &s))
                .with_colour(TRACE_COLOURS[n % TRACE_COLOURS.len()])
        })
        .collect();
    let zoom_of = |overview: &LinePlot, title: String| {
        let mut z = LinePlot::new(title, "time (s)", s.label);
        z.series = overview
            .series
            .iter()
            .zip(&picks)
            .filter(|(_, (kp, _))| *kp != 0.0)
            .map(|(s, _)| s.clone())
            .collect();
        (!z.series.is_empty()).then_some(z)
    };
    match e.kind {
        ExperimentKind::Settling => Some(settling_time_plot(e, &s, &picks, title, overview)),
        ExperimentKind::Sustained | ExperimentKind::Response => {
            let excite = e.excite_s.unwrap_or(DEFAULT_SUSTAINED_EXCITE_S);
            let record = e.record_s.unwrap_or(DEFAULT_RECORD_S);
            let span = Span {
                lo: excite,
                hi: excite + record,
                label: format!("amplitude window {excite}–{} s", excite + record),
                colour: OKABE_ITO[3],
            };
            overview.x_spans.push(span.clone());
            let zoom =
                zoom_of(&overview, "Controlled gains only, over the amplitude window".into()).map(|mut z| {
                    z.x_range = Some((excite - 0.05 * record, excite + 1.05 * record));
                    z.x_spans.push(span);
                    z
                });
            Some(with_zoom(title, overview, zoom))
        }
        ExperimentKind::Sweep => {
            // The grid's steps come first; the steps the refinement inserts
            // (at the peak, around the half-power points) are appended after
            // them, often at a higher amplitude: mark where they start.
            let grid_end = match &e.excitation {
                crate::profile::Excitation::SteppedSine { steps, dwell_s, .. }
                | crate::profile::Excitation::RobotCircleSweep { steps, dwell_s, .. } => {
                    Some(*steps as f64 * dwell_s)
                }
                _ => None,
            };
            let last =
                overview.series.iter().flat_map(|s| s.points.last()).map(|p| p.0).fold(f64::NAN, f64::max);
            let refine = grid_end.filter(|&t| last > t + 1e-9);
            if let Some(t) = refine {
                overview.vertical_markers.push(VerticalMarker::new(t, "refinement steps from here"));
            }
            let zoom = zoom_of(&overview, "Controlled gains only".into()).map(|mut z| {
                if let Some(t) = refine {
                    z.vertical_markers.push(VerticalMarker::new(t, "refinement"));
                }
                z
            });
            Some(with_zoom(title, overview, zoom))
        }
    }
}

fn settling_time_plot(
    e: &Experiment,
    s: &Shown,
    picks: &[(f64, &CaseRun)],
    title: String,
    mut overview: LinePlot,
) -> Figure {
    let settled = |run: &CaseRun| match &run.outcome {
        CaseOutcome::Settling(r) => Some((r.stop_time_s, r.settling_time_s)),
        _ => None,
    };
    let Some(t) = picks.iter().find_map(|(_, r)| settled(r)).map(|x| x.0) else {
        return with_zoom(title, overview, None);
    };
    let end = overview.series.iter().filter_map(|s| s.points.last().map(|p| p.0)).fold(t + 1.0, f64::max);
    // Each gain's settling instant, and the name that says it.
    let mut instants = Vec::new();
    let mut longest_controlled: f64 = 0.0;
    for (n, &(kp, run)) in picks.iter().enumerate() {
        let colour = TRACE_COLOURS[n % TRACE_COLOURS.len()];
        let Some((t0, settling)) = settled(run) else { continue };
        let name = match settling {
            Some(ts) => {
                instants.push((
                    kp,
                    VerticalMarker::instant(t0 + ts, format!("Kp {kp} settled: {ts:.2} s"), colour),
                ));
                if kp != 0.0 {
                    longest_controlled = longest_controlled.max(ts);
                }
                format!("Kp {kp}: settled in {ts:.2} s")
            }
            None => format!("Kp {kp}: not settled"),
        };
        if let Some(ser) = overview.series.get_mut(n) {
            ser.name = name;
        }
    }
    let band = e.criterion.as_ref().and_then(|c| match *c {
        SettlingCriterion::RelativeTip { band_m } => (!s.sensor).then_some(band_m * 1e3),
        SettlingCriterion::SensorVoltage { band_v } => s.sensor.then_some(band_v),
    });
    let add_band = |p: &mut LinePlot, from: f64, to: f64| {
        if let Some(b) = band {
            p.series.push(
                Series::new(format!("±{b} {} band", s.unit), vec![(from, b), (to, b)], Style::Dashed)
                    .with_colour(BLACK),
            );
            p.series.push(
                Series::new(String::new(), vec![(from, -b), (to, -b)], Style::Dashed).with_colour(BLACK),
            );
        }
    };
    let span = if longest_controlled > 0.0 { (1.4 * longest_controlled).max(1.0) } else { 5.0 };
    let mut zoom = LinePlot::new(
        format!("Zoom on the controlled gains, {span:.1} s after the stop"),
        "time (s)",
        s.label,
    );
    zoom.series =
        overview.series.iter().zip(picks).filter(|(_, (kp, _))| *kp != 0.0).map(|(s, _)| s.clone()).collect();
    overview.vertical_markers.push(VerticalMarker::new(t, "stop, control on"));
    // In the overview, label only the instants the zoom does not show.
    for (kp, m) in &instants {
        let mut m = m.clone();
        if *kp != 0.0 {
            m.label.clear();
        }
        overview.vertical_markers.push(m);
    }
    // The excitation is the same for every gain: show the settling.
    overview.x_range = Some(((t - 2.0).max(0.0), end));
    add_band(&mut overview, t, end);
    if zoom.series.is_empty() {
        return with_zoom(title, overview, None);
    }
    zoom.x_range = Some(((t - 0.1 * span).max(0.0), t + span));
    zoom.vertical_markers.push(VerticalMarker::new(t, "stop"));
    zoom.vertical_markers.extend(instants.into_iter().filter(|(kp, _)| *kp != 0.0).map(|(_, m)| m));
    add_band(&mut zoom, t, t + span);
    with_zoom(title, overview, Some(zoom))
}
