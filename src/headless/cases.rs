//! The plan cut into independent cases, and the workers that run them.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use super::{HeadlessError, HeadlessOptions};
use crate::bench::sim::SimBench;
use crate::bench::BaseMotion;
use crate::control::{ControlLoop, Controller, Frame, LoopContext, Procedure, ProcedureStatus, SimClock};
use crate::excitation;
use crate::excitation::stepped::{SteppedAmplitude, SteppedSine};
use crate::experiment::settling::{Settling, SettlingResult, SettlingSpec, SettlingStart};
use crate::experiment::sustained::{Sustained, SustainedResult, SustainedSpec};
use crate::experiment::sweep::{StepMotion, Sweep, SweepRefine, SweepResult, SweepSpec};
use crate::experiment::{reading_full_scale_v, Signal};
use crate::model::ModalModel;
use crate::profile::{Excitation, ExperimentKind, MeasureOn, Profile, SettlingCriterion};
use crate::report::decimate::DecimatorPair;
use crate::report::{Column, CsvWriter};
use crate::robot::RobotMotion;

/// Defaults for what an experiment leaves out, s.
pub const DEFAULT_SETTLING_EXCITE_S: f64 = 40.0;
pub const DEFAULT_SUSTAINED_EXCITE_S: f64 = 20.0;
pub const DEFAULT_RECORD_S: f64 = 30.0;
pub const DEFAULT_STOP_PHASES: usize = 8;
/// Points a sweep may insert after its grid when the experiment gives no
/// `max_points` (the bound is `steps + 40`).
pub const DEFAULT_REFINE_POINTS: usize = 40;
/// Time series rate in the CSV files when the experiment does not say, Hz.
pub const DEFAULT_CSV_RATE_HZ: f64 = 100.0;
/// Columns of the traces kept in memory for the time plots (each column
/// keeps its first, min, max and last sample; see [`crate::report::decimate`]).
pub const TRACE_COLUMNS: usize = 4096;
/// A case looks at the stop flag once in this many control ticks: one
/// relaxed atomic load per 256 ticks costs nothing measurable, and even an
/// unoptimised build runs 256 ticks in well under a millisecond.
pub const CANCEL_CHECK_TICKS: u64 = 256;
/// Why a stopped case failed (never shown: the run reports `Cancelled`).
const STOPPED: &str = "stopped";

/// A procedure that gives up once the run's stop flag is set.
struct Stoppable<'a> {
    inner: Box<dyn Procedure>,
    stop: &'a AtomicBool,
    frames: u64,
}

impl Stoppable<'_> {
    fn status(&self, status: ProcedureStatus) -> ProcedureStatus {
        if matches!(status, ProcedureStatus::Running) && self.stop.load(Ordering::Relaxed) {
            ProcedureStatus::Failed(STOPPED.into())
        } else {
            status
        }
    }
}

impl Procedure for Stoppable<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let status = self.inner.on_start(ctx);
        self.status(status)
    }

    #[inline]
    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let status = self.inner.on_frame(frame, ctx);
        self.frames += 1;
        if self.frames % CANCEL_CHECK_TICKS == 0 {
            self.status(status)
        } else {
            status
        }
    }

    fn time_limit_s(&self) -> Option<f64> {
        self.inner.time_limit_s()
    }
}

/// A time series for plotting whose memory does not grow with the run: every
/// sample goes into a min/max decimator whose columns double in width when
/// the run outgrows them, so no peak is lost however long the run.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundedTrace {
    /// Relative tip and sensor reading.
    pair: DecimatorPair,
}

impl BoundedTrace {
    /// A trace of samples about `interval_s` apart.
    pub fn new(interval_s: f64) -> Self {
        Self::over(interval_s, 0.0)
    }

    /// A trace of samples `interval_s` apart over at least `least_span_s`
    /// (a lower bound of the run's length): the same trace as
    /// [`Self::new`], started at the column width it would double its way
    /// to ([`crate::report::Decimator::growing_over`]).
    pub fn over(interval_s: f64, least_span_s: f64) -> Self {
        Self { pair: DecimatorPair::growing_over(TRACE_COLUMNS, interval_s, least_span_s) }
    }

    /// One sample: time s, relative tip m, sensor reading (channel 0 − 1) V.
    #[inline]
    pub fn push(&mut self, time_s: f64, tip_m: f64, sensor_v: f64) {
        self.pair.push(time_s, tip_m, sensor_v);
    }

    /// Done with pushing: reading the trace from here on copies nothing.
    pub fn close(&mut self) {
        self.pair.close();
    }

    /// (time s, relative tip m), decimated.
    pub fn tip(&self) -> Vec<(f64, f64)> {
        self.pair.points_a()
    }

    /// (time s, sensor reading V), decimated.
    pub fn sensor(&self) -> Vec<(f64, f64)> {
        self.pair.points_b()
    }

    pub fn is_empty(&self) -> bool {
        self.pair.is_empty()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CaseKind {
    /// `phase_rad` is the base phase at the stop (`None` for a transient motion).
    Settling {
        phase_index: usize,
        phase_rad: Option<f64>,
    },
    Sustained,
    Sweep,
}

/// One independent run: an experiment at one gain (and one stop phase).
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub experiment: usize,
    pub kp: f64,
    pub kind: CaseKind,
    /// The Kp = 0 run a sustained experiment needs as its reference, added
    /// when the plan's gains do not include 0.
    pub reference_only: bool,
    /// Write this case's time series, at this rate (Hz).
    pub csv_rate_hz: Option<f64>,
}

impl Case {
    /// The file stem of this case's CSV.
    pub fn csv_stem(&self, profile: &Profile) -> String {
        format!("{}_kp{}", profile.experiments[self.experiment].name, self.kp)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum CaseOutcome {
    Settling(SettlingResult),
    Sustained(SustainedResult),
    Sweep(SweepResult),
}

/// What a case produced.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRun {
    pub outcome: CaseOutcome,
    /// Relative tip and sensor reading (channel 0 − channel 1) over time,
    /// min/max-decimated, kept for the time plots of the first stop phase.
    pub trace: BoundedTrace,
    pub ticks: u64,
    pub simulated_s: f64,
}

pub fn plan_cases(profile: &Profile) -> Vec<Case> {
    let mut cases = Vec::new();
    for (i, e) in profile.experiments.iter().enumerate() {
        let csv_rate = match e.kind {
            ExperimentKind::Sweep => e.csv_rate_hz,
            _ => Some(e.csv_rate_hz.unwrap_or(DEFAULT_CSV_RATE_HZ)),
        };
        let case = |kp: f64, kind: CaseKind, first: bool, reference_only: bool| Case {
            experiment: i,
            kp,
            kind,
            reference_only,
            csv_rate_hz: if first { csv_rate } else { None },
        };
        match e.kind {
            ExperimentKind::Settling => {
                let phases = match e.excitation {
                    Excitation::Sine { .. } => e.stop_phases.unwrap_or(DEFAULT_STOP_PHASES),
                    _ => 1,
                };
                for &kp in &e.kp {
                    for p in 0..phases {
                        let phase_rad = matches!(e.excitation, Excitation::Sine { .. })
                            .then(|| std::f64::consts::TAU * p as f64 / phases as f64);
                        cases.push(case(kp, CaseKind::Settling { phase_index: p, phase_rad }, p == 0, false));
                    }
                }
            }
            ExperimentKind::Sustained | ExperimentKind::Response => {
                if !e.kp.contains(&0.0) {
                    cases.push(case(0.0, CaseKind::Sustained, false, true));
                }
                for &kp in &e.kp {
                    cases.push(case(kp, CaseKind::Sustained, true, false));
                }
            }
            ExperimentKind::Sweep => {
                for &kp in &e.kp {
                    cases.push(case(kp, CaseKind::Sweep, true, false));
                }
            }
        }
    }
    cases
}

/// Robot motions of a run, one per experiment, built by the first case that
/// needs one and shared by the others: every gain of an experiment follows the
/// same trajectory, and its inverse kinematics is the expensive part.
pub(crate) type RobotMotions = [OnceLock<Result<Arc<RobotMotion>, String>>];

/// The base motion an experiment asks for, lasting at least `duration_s`
/// (the same for every case of the experiment).
fn motion(
    profile: &Profile,
    index: usize,
    base_dir: &Path,
    duration_s: f64,
    robot_motions: &RobotMotions,
) -> Result<Box<dyn BaseMotion>, String> {
    let e = &profile.experiments[index];
    if let Some(m) = excitation::from_profile(&e.excitation, base_dir).map_err(|err| err.to_string())? {
        return Ok(m);
    }
    let robot = profile.robot.as_ref().ok_or("this excitation needs the profile's [robot] table")?;
    let shared = robot_motions[index].get_or_init(|| {
        crate::robot::robot_motion_from_profile(&e.excitation, robot, duration_s, base_dir)
            .map_err(|err| err.to_string())?
            .map(Arc::new)
            .ok_or_else(|| format!("no motion for the excitation {:?}", e.excitation))
    });
    Ok(Box::new(shared.as_ref().map_err(Clone::clone)?.player()))
}

/// The signal a settling criterion watches, and its band.
pub(crate) fn signal_of_criterion(c: &SettlingCriterion) -> (Signal, f64) {
    match *c {
        SettlingCriterion::RelativeTip { band_m } => (Signal::RelativeTip, band_m),
        SettlingCriterion::SensorVoltage { band_v } => (Signal::SensorVoltage, band_v),
    }
}

/// Build the procedure of a case.
fn procedure(
    profile: &Profile,
    case: &Case,
    base_dir: &Path,
    robot_motions: &RobotMotions,
) -> Result<Box<dyn Procedure>, String> {
    let motion = |duration_s: f64| motion(profile, case.experiment, base_dir, duration_s, robot_motions);
    let e = &profile.experiments[case.experiment];
    let limit_v = profile.controller.actuator_limit_v;
    let record_s = e.record_s.unwrap_or(DEFAULT_RECORD_S);
    let chain = crate::bench::chain::SignalChain::for_profile(&profile.chain, &profile.controller)
        .map_err(|err| err.to_string())?;
    let full_scale_v = reading_full_scale_v(&chain);
    match case.kind {
        CaseKind::Settling { phase_rad, .. } => {
            let criterion = e.criterion.as_ref().ok_or("a settling experiment needs a criterion")?;
            let (signal, band) = signal_of_criterion(criterion);
            let excite_s = e.excite_s.unwrap_or(DEFAULT_SETTLING_EXCITE_S);
            let start = match (&e.excitation, phase_rad) {
                (Excitation::Sine { frequency_hz, amplitude_m }, Some(phase)) => SettlingStart::StopSine {
                    frequency_hz: *frequency_hz,
                    amplitude_m: *amplitude_m,
                    excite_s,
                    stop_phase_rad: phase,
                },
                _ => {
                    let m = motion(excite_s)?;
                    if m.duration_s().is_none() {
                        return Err("this excitation does not end by itself: use a sine".into());
                    }
                    SettlingStart::Transient { motion: Some(m) }
                }
            };
            let spec = SettlingSpec {
                kp: case.kp,
                signal,
                band,
                record_s,
                min_inside_s: (0.25 * record_s).min(2.0),
                limit_v,
                start,
            };
            Ok(Box::new(Settling::new(spec).map_err(|err| err.to_string())?))
        }
        CaseKind::Sustained => {
            let excite_s = e.excite_s.unwrap_or(DEFAULT_SUSTAINED_EXCITE_S);
            let signal = Signal::from(e.measure.unwrap_or(MeasureOn::RelativeTip));
            let total = excite_s + record_s;
            let spec = SustainedSpec {
                kp: case.kp,
                signal,
                motion: motion(total + 1.0)?,
                excite_s,
                record_s,
                limit_v,
                reading_full_scale_v: full_scale_v,
            };
            Ok(Box::new(Sustained::new(spec)))
        }
        CaseKind::Sweep => Ok(Box::new(sweep(profile, case, base_dir, robot_motions)?)),
    }
}

/// The sweep of a `CaseKind::Sweep` case, unboxed (the procedure a headless
/// run builds for it; the TUI shows its points as they arrive).
fn sweep(
    profile: &Profile,
    case: &Case,
    base_dir: &Path,
    robot_motions: &RobotMotions,
) -> Result<Sweep, String> {
    let motion = |duration_s: f64| motion(profile, case.experiment, base_dir, duration_s, robot_motions);
    let e = &profile.experiments[case.experiment];
    let limit_v = profile.controller.actuator_limit_v;
    let chain = crate::bench::chain::SignalChain::for_profile(&profile.chain, &profile.controller)
        .map_err(|err| err.to_string())?;
    let full_scale_v = reading_full_scale_v(&chain);
    // The grid, and the motion of one inserted step (from rest) for the refinement.
    let (start_hz, stop_hz, steps, dwell_s, settle_s, step_motion): (_, _, _, _, _, StepMotion) =
        match e.excitation {
            Excitation::SteppedSine {
                start_hz,
                stop_hz,
                steps,
                dwell_s,
                settle_s,
                amplitude_m,
                constant_acceleration_m_s2,
            } => {
                let amplitude = match constant_acceleration_m_s2 {
                    Some(a) => SteppedAmplitude::Acceleration(a),
                    None => SteppedAmplitude::Displacement(amplitude_m),
                };
                let step = move |f: f64| {
                    SteppedSine::single_from_rest(f, dwell_s, settle_s, amplitude)
                        .map(|m| Box::new(m) as Box<dyn BaseMotion>)
                        .map_err(|err| err.to_string())
                };
                (start_hz, stop_hz, steps, dwell_s, settle_s, Box::new(step))
            }
            Excitation::RobotCircleSweep {
                start_hz,
                stop_hz,
                steps,
                dwell_s,
                settle_s,
                radius_m_at_ref,
                ref_frequency_hz,
            } => {
                let robot = profile.robot.clone().ok_or("a robot sweep needs the profile's [robot] table")?;
                // A circle fades in from rest over two periods, inside settle_s.
                let step = move |f: f64| {
                    crate::robot::base::circle_motion(&robot, f, radius_m_at_ref, ref_frequency_hz, dwell_s)
                        .map(|m| Box::new(m) as Box<dyn BaseMotion>)
                        .map_err(|err| err.to_string())
                };
                (start_hz, stop_hz, steps, dwell_s, settle_s, Box::new(step))
            }
            _ => return Err("a sweep needs a stepped_sine or robot_circle_sweep excitation".into()),
        };
    let frequencies_hz =
        crate::model::frf::linear_grid(start_hz, stop_hz, steps).map_err(|e| e.to_string())?;
    let total = steps as f64 * dwell_s;
    let max_points = e.max_points.unwrap_or(steps + DEFAULT_REFINE_POINTS);
    let spec = SweepSpec {
        kp: case.kp,
        motion: motion(total + 1.0)?,
        frequencies_hz,
        dwell_s,
        settle_s,
        limit_v,
        refine: (max_points > steps).then_some(SweepRefine { max_points, step_motion }),
        reading_full_scale_v: full_scale_v,
    };
    Ok(Sweep::new(spec))
}

/// A lower bound of a case's simulated length, s: what its procedure runs
/// at least when it succeeds (0 where it cannot be told from the profile).
fn least_span_s(profile: &Profile, case: &Case) -> f64 {
    let e = &profile.experiments[case.experiment];
    let record_s = e.record_s.unwrap_or(DEFAULT_RECORD_S);
    match (case.kind, &e.excitation) {
        // The stop comes at or after excite_s, the record after the stop.
        (CaseKind::Settling { phase_rad: Some(_), .. }, _) => {
            e.excite_s.unwrap_or(DEFAULT_SETTLING_EXCITE_S) + record_s
        }
        (CaseKind::Settling { .. }, _) => record_s,
        (CaseKind::Sustained, _) => e.excite_s.unwrap_or(DEFAULT_SUSTAINED_EXCITE_S) + record_s,
        (
            CaseKind::Sweep,
            Excitation::SteppedSine { steps, dwell_s, .. }
            | Excitation::RobotCircleSweep { steps, dwell_s, .. },
        ) => *steps as f64 * dwell_s,
        (CaseKind::Sweep, _) => 0.0,
    }
}

/// The columns of a case's time series CSV (the TUI's recordings use them too).
pub const CSV_COLUMNS: [Column<'static>; 9] = [
    Column::new("time", "s"),
    Column::new("base", "m"),
    Column::new("tip", "m"),
    Column::new("relative_tip", "m"),
    Column::new("sensor_true", "V"),
    Column::new("sensor0_read", "V"),
    Column::new("sensor1_read", "V"),
    Column::new("actuator0_cmd", "V"),
    Column::new("actuator1_cmd", "V"),
];

fn run_case(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    case: &Case,
    csv_dir: &Path,
    robot_motions: &RobotMotions,
    stop: &AtomicBool,
) -> Result<CaseRun, String> {
    let inner = procedure(profile, case, base_dir, robot_motions)?;
    let mut procedure = Stoppable { inner, stop, frames: 0 };
    let bench = SimBench::from_profile(model, profile).map_err(|e| e.to_string())?;
    let controller = Controller::from_profile(&profile.controller).map_err(|e| e.to_string())?;
    let rate = profile.controller.sample_rate_hz;
    let mut lp = ControlLoop::new(bench, SimClock::new(), controller, rate).map_err(|e| e.to_string())?;

    let keep_trace = match case.kind {
        CaseKind::Settling { phase_index, .. } => phase_index == 0,
        _ => !case.reference_only,
    };
    let mut trace = BoundedTrace::over(1.0 / rate, least_span_s(profile, case) - 2.0 / rate);
    let mut csv = match case.csv_rate_hz {
        Some(r) => {
            let path = csv_dir.join(format!("{}.csv", case.csv_stem(profile)));
            let w = CsvWriter::create(&path, &CSV_COLUMNS).map_err(|e| format!("{}: {e}", path.display()))?;
            Some((w, ((rate / r).round() as u64).max(1), 0u64))
        }
        None => None,
    };
    let mut csv_error: Option<std::io::Error> = None;
    let mut sink = |f: &Frame| {
        let Some(t) = f.truth else { return };
        if keep_trace {
            trace.push(f.time_s, t.tip_m - t.base_m, f.sensor_v[0] - f.sensor_v[1]);
        }
        if let Some((w, every, next)) = csv.as_mut() {
            // Rows at the ticks that are multiples of `every`, found
            // without a division per tick.
            if f.tick >= *next && csv_error.is_none() {
                let on_row = f.tick % *every == 0;
                *next = (f.tick / *every + 1) * *every;
                if on_row {
                    let row = [
                        f.time_s,
                        t.base_m,
                        t.tip_m,
                        t.tip_m - t.base_m,
                        t.sensor_v,
                        f.sensor_v[0],
                        f.sensor_v[1],
                        f.actuator_v[0],
                        f.actuator_v[1],
                    ];
                    if let Err(e) = w.write_row(&row) {
                        csv_error = Some(e);
                    }
                }
            }
        }
    };
    let value = lp.run_procedure(&mut procedure, &mut sink).map_err(|e| e.to_string())?;
    if let Some(e) = csv_error {
        return Err(format!("writing the time series: {e}"));
    }
    if let Some((w, _, _)) = csv {
        // The run's commit syncs it; the device can start on it now.
        w.finish_syncing_soon().map_err(|e| format!("writing the time series: {e}"))?;
    }
    let outcome = match case.kind {
        CaseKind::Settling { .. } => serde_json::from_value(value).map(CaseOutcome::Settling),
        CaseKind::Sustained => serde_json::from_value(value).map(CaseOutcome::Sustained),
        CaseKind::Sweep => serde_json::from_value(value).map(CaseOutcome::Sweep),
    }
    .map_err(|e| format!("reading the procedure's result: {e}"))?;
    trace.close();
    Ok(CaseRun { outcome, trace, ticks: lp.ticks(), simulated_s: lp.time_s() })
}

/// One case exactly as a headless run does it, without its CSV: for other
/// clients (the TUI) to compare with.
pub fn run_one(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    case: &Case,
) -> Result<CaseRun, String> {
    let robot_motions: Vec<_> = profile.experiments.iter().map(|_| OnceLock::new()).collect();
    let case = Case { csv_rate_hz: None, ..case.clone() };
    run_case(profile, model, base_dir, &case, base_dir, &robot_motions, &AtomicBool::new(false))
}

/// The procedure a headless run builds for `case`: the TUI starts the same one.
pub fn case_procedure(profile: &Profile, case: &Case, base_dir: &Path) -> Result<Box<dyn Procedure>, String> {
    let robot_motions: Vec<_> = profile.experiments.iter().map(|_| OnceLock::new()).collect();
    procedure(profile, case, base_dir, &robot_motions)
}

/// The sweep headless builds for a `CaseKind::Sweep` case, unboxed: the TUI
/// starts the same one and watches [`Sweep::points`] as they arrive.
pub fn sweep_procedure(profile: &Profile, case: &Case, base_dir: &Path) -> Result<Sweep, String> {
    let robot_motions: Vec<_> = profile.experiments.iter().map(|_| OnceLock::new()).collect();
    sweep(profile, case, base_dir, &robot_motions)
}

/// Run every case on `options.jobs` workers; the first failure fails the run,
/// and so does `stop` being set ([`HeadlessError::Cancelled`]).
pub(crate) fn run_cases(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    cases: &[Case],
    options: &HeadlessOptions,
    csv_dir: &Path,
    stop: &AtomicBool,
) -> Result<Vec<CaseRun>, HeadlessError> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<CaseRun, String>>>> = Mutex::new(vec![None; cases.len()]);
    let progress = super::output::Progress::new(options.progress, cases.len());
    let workers = options.jobs.clamp(1, cases.len().max(1)); // as reported in the summary
    let robot_motions: Vec<_> = profile.experiments.iter().map(|_| OnceLock::new()).collect();
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(i) else { break };
                let r = run_case(profile, model, base_dir, case, csv_dir, &robot_motions, stop);
                let failed = r.is_err();
                if let Ok(mut all) = results.lock() {
                    all[i] = Some(r);
                }
                progress.update(done.fetch_add(1, Ordering::Relaxed) + 1);
                if failed {
                    // Stop handing out work: the run fails anyway.
                    next.store(cases.len(), Ordering::Relaxed);
                }
            });
        }
    });
    progress.finish();
    if stop.load(Ordering::Relaxed) {
        return Err(HeadlessError::Cancelled);
    }
    let results = results.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner());
    let mut runs = Vec::with_capacity(cases.len());
    for (case, r) in cases.iter().zip(results) {
        match r {
            Some(Ok(run)) => runs.push(run),
            Some(Err(message)) => {
                return Err(HeadlessError::Case {
                    experiment: profile.experiments[case.experiment].name.clone(),
                    kp: case.kp,
                    message,
                })
            }
            None => {}
        }
    }
    if runs.len() != cases.len() {
        // A failure above stopped the others; the loop has already returned it.
        return Err(HeadlessError::Case {
            experiment: "plan".into(),
            kp: f64::NAN,
            message: "not every case ran".into(),
        });
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::{BoundedTrace, TRACE_COLUMNS};

    #[test]
    fn trace_memory_is_bounded_and_keeps_the_whole_span_and_every_peak() {
        // 100 s at 1 kHz into 4096 columns: the width doubles from 1 ms to
        // 32 ms (4096 · 32 ms = 131 s ≥ 100 s > 65.5 s). One spike of 1 m
        // at t = 57.3 s in a 0.1 m sine must survive.
        let mut t = BoundedTrace::new(1e-3);
        let n = 100_000;
        for i in 0..n {
            let time = i as f64 * 1e-3;
            let y = if i == 57_300 { 1.0 } else { 0.1 * (std::f64::consts::TAU * 3.59 * time).sin() };
            t.push(time, y, -y);
        }
        let p = t.tip();
        assert!(p.len() <= 4 * TRACE_COLUMNS, "{}", p.len());
        assert_eq!(p[0].0, 0.0);
        assert_eq!(p[p.len() - 1].0, (n - 1) as f64 * 1e-3, "the end of the run is kept");
        assert!(p.iter().any(|&(x, y)| y == 1.0 && (x - 57.3).abs() < 1e-9), "the spike is kept");
        assert!(t.sensor().iter().any(|&(_, y)| y == -1.0));
        assert!(p.windows(2).all(|w| w[1].0 >= w[0].0), "in time order");
    }
}
