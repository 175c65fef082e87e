//! The plan cut into independent cases, and the workers that run them.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock};

use super::{HeadlessError, HeadlessOptions};
use crate::bench::sim::SimBench;
use crate::bench::BaseMotion;
use crate::control::{
    ControlLoop, Controller, Frame, LoopContext, Procedure, ProcedureStatus, RunPart, SimClock,
};
use crate::excitation;
use crate::excitation::stepped::{SteppedAmplitude, SteppedSine};
use crate::experiment::settling::{Settling, SettlingResult, SettlingSpec, SettlingStart, SharedExcitation};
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
/// Most CSV rows a shared excitation holds in memory for the cases forked
/// from it (about 2–4 MB, within the cost estimate's slack: 164 s at 100 Hz);
/// a longer excitation is not shared, so memory stays independent of the
/// simulated length.
pub const SHARED_CSV_MAX_ROWS: u64 = 1 << 14;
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
        if self.frames.is_multiple_of(CANCEL_CHECK_TICKS) {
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
    /// A trace of samples `interval_s` apart over at least `least_span_s`
    /// (a lower bound of the run's length, 0 if unknown), started at the
    /// column width it would double its way to
    /// ([`crate::report::Decimator::growing_over`]): the same columns as
    /// from the sample interval up.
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
    /// A settling case without control ends its record once it has settled
    /// for good (same result, fewer ticks, a shorter trace:
    /// [`SettlingSpec::end_when_settled`]). Only the figures fit asks for it
    /// (`identify::figures`); a plan reports its cases' ticks and traces whole.
    pub end_when_settled: bool,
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
    /// Control ticks of the case, from its t = 0 (those it shared included).
    pub ticks: u64,
    /// The first of them, run once for all the cases of its experiment that
    /// share their excitation (settling on a sine; [`SharedExcitation`]) and
    /// forked from there: 0 for a case run whole.
    pub shared_ticks: u64,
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
            end_when_settled: false,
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
/// The generation stops as soon as the run's stop flag is set (a signal):
/// a long motion takes seconds to build, before the first tick of its case.
pub(crate) struct RobotMotions<'a> {
    cells: Vec<OnceLock<Result<Arc<RobotMotion>, String>>>,
    stop: &'a AtomicBool,
    /// Say on stderr when a motion starts being generated (the binary's run).
    announce: bool,
}

/// The flag of runs that are never stopped.
static NEVER: AtomicBool = AtomicBool::new(false);

impl<'a> RobotMotions<'a> {
    /// None built yet, one per experiment of `profile`.
    fn new(profile: &Profile, stop: &'a AtomicBool, announce: bool) -> Self {
        Self { cells: profile.experiments.iter().map(|_| OnceLock::new()).collect(), stop, announce }
    }
}

impl RobotMotions<'static> {
    /// For a run that is never stopped, silent.
    fn unstopped(profile: &Profile) -> Self {
        Self::new(profile, &NEVER, false)
    }
}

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
    let shared = robot_motions.cells[index].get_or_init(|| {
        if robot_motions.announce {
            use std::io::Write;
            // What a user waits for before the first case moves; a test's
            // moment to interrupt the generation. stderr may be gone.
            let _ = writeln!(
                std::io::stderr().lock(),
                "avc-tui: experiment {:?}: generating its {} robot motion; Ctrl-C stops it",
                e.name,
                e.excitation.kind_name()
            );
        }
        let stop = robot_motions.stop;
        let m =
            crate::robot::robot_motion_from_profile_until(&e.excitation, robot, duration_s, base_dir, stop)
                .map_err(|err| err.to_string())?
                .ok_or_else(|| format!("no motion for the excitation {:?}", e.excitation))?;
        if robot_motions.announce {
            use std::io::Write;
            let (joint, percent) = m.joint_rates().worst();
            let _ = writeln!(
                std::io::stderr().lock(),
                "avc-tui: experiment {:?}: robot motion generated, {} samples at {} Hz, peak joint rate \
                 {percent:.1} % of limit (joint {joint})",
                e.name,
                m.samples(),
                m.sample_rate_hz()
            );
        }
        Ok(Arc::new(m))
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
        CaseKind::Settling { .. } => {
            let spec = settling_spec(profile, case, base_dir, robot_motions)?;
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

/// The spec of a `CaseKind::Settling` case.
fn settling_spec(
    profile: &Profile,
    case: &Case,
    base_dir: &Path,
    robot_motions: &RobotMotions,
) -> Result<SettlingSpec, String> {
    let motion = |duration_s: f64| motion(profile, case.experiment, base_dir, duration_s, robot_motions);
    let e = &profile.experiments[case.experiment];
    let limit_v = profile.controller.actuator_limit_v;
    let record_s = e.record_s.unwrap_or(DEFAULT_RECORD_S);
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
            Ok(SettlingSpec {
                kp: case.kp,
                signal,
                band,
                record_s,
                min_inside_s: (0.25 * record_s).min(2.0),
                limit_v,
                start,
                // The P law only: the observer's fall-back could still come later.
                end_when_settled: case.end_when_settled && profile.controller.law.is_p(),
            })
        }
        _ => Err("not a settling case".into()),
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
                let amplitude = SteppedAmplitude::of(amplitude_m, constant_acceleration_m_s2);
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
                        .map(|m| Box::new(Arc::new(m).player()) as Box<dyn BaseMotion>)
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

/// Where a case's time series goes, behind its write buffer: its file, or
/// memory for a shared excitation (copied into the file of every case forked
/// from it). Only a full buffer's write looks at which.
enum CsvSink {
    File(File),
    Memory(Vec<u8>),
}

impl Write for CsvSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            CsvSink::File(f) => f.write(buf),
            CsvSink::Memory(m) => m.write(buf),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match self {
            CsvSink::File(f) => f.write_all(buf),
            CsvSink::Memory(m) => m.write_all(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            CsvSink::File(f) => f.flush(),
            CsvSink::Memory(m) => m.flush(),
        }
    }
}

/// A shared excitation that has run ([`SharedExcitation`]): the loop to fork
/// each case from, and what the cases' sinks would have made of its frames.
pub(crate) struct Prefix {
    /// Behind a lock only to be shared between the workers (a base motion is
    /// `Send`, not `Sync`); each fork takes it for the copy.
    lp: Mutex<ControlLoop<SimBench, SimClock>>,
    /// Frames (= ticks) of the excitation.
    frames: u64,
    /// The plot trace of the frames, for the cases that keep one.
    trace: BoundedTrace,
    /// The CSV of the frames, header included, its rows and the sink's next
    /// row tick, for the cases that write one.
    csv: Option<(Vec<u8>, u64, u64)>,
}

/// How a case's run begins.
enum Start<'a> {
    /// At t = 0, the whole case.
    Fresh,
    /// A shared excitation, run for its ticks and kept as a [`Prefix`]
    /// (`case` stands for the family: its CSV rate and trace).
    Shared(SharedExcitation),
    /// Forked from a shared excitation.
    Fork(&'a Prefix),
}

/// What [`run_case`] gives for each [`Start`] (one per case: the size does not matter).
#[allow(clippy::large_enum_variant)]
enum Ran {
    Case(CaseRun),
    Prefix(Prefix),
}

#[allow(clippy::too_many_arguments)]
fn run_case(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    case: &Case,
    csv_dir: &Path,
    robot_motions: &RobotMotions,
    stop: &AtomicBool,
    start: Start<'_>,
) -> Result<Ran, String> {
    let rate = profile.controller.sample_rate_hz;
    let keep_trace = match case.kind {
        CaseKind::Settling { phase_index, .. } => phase_index == 0,
        _ => !case.reference_only,
    };
    let csv_path = || csv_dir.join(format!("{}.csv", case.csv_stem(profile)));
    let buffered = |sink: CsvSink| BufWriter::with_capacity(crate::report::csv::WRITE_BUFFER_BYTES, sink);
    let create_csv = |path: &Path| {
        File::create(path)
            .map(|f| buffered(CsvSink::File(f)))
            .map_err(|e| format!("{}: could not create CSV file `{}`: {e}", path.display(), path.display()))
    };
    let every = |r: f64| ((rate / r).round() as u64).max(1);
    // One way to start a trace, whichever way the case starts (an unused
    // one compares equal to an unused one).
    let new_trace = || BoundedTrace::over(1.0 / rate, least_span_s(profile, case) - 2.0 / rate);
    let (mut lp, mut procedure, mut trace, mut csv, frames) = match &start {
        Start::Fresh | Start::Shared(_) => {
            let inner: Box<dyn Procedure> = match &start {
                Start::Shared(shared) => Box::new(shared.clone()),
                _ => procedure(profile, case, base_dir, robot_motions)?,
            };
            let bench = SimBench::from_profile(model, profile).map_err(|e| e.to_string())?;
            let controller = Controller::for_profile(model, profile).map_err(|e| e.to_string())?;
            let lp = ControlLoop::new(bench, SimClock::new(), controller, rate).map_err(|e| e.to_string())?;
            let csv = match case.csv_rate_hz {
                Some(r) => {
                    let path = csv_path();
                    let out = match &start {
                        Start::Shared(_) => buffered(CsvSink::Memory(Vec::new())),
                        _ => create_csv(&path)?,
                    };
                    let w = CsvWriter::from_writer(out, &CSV_COLUMNS, &path)
                        .map_err(|e| format!("{}: {e}", path.display()))?;
                    Some((w, every(r), 0u64))
                }
                None => None,
            };
            let trace = new_trace();
            (lp, Stoppable { inner, stop, frames: 0 }, trace, csv, 0)
        }
        Start::Fork(prefix) => {
            let spec = settling_spec(profile, case, base_dir, robot_motions)?;
            let period_s = 1.0 / rate;
            let settling = Settling::after_shared_excitation(spec, period_s, prefix.frames)?;
            let (stop_s, ramp_s) = settling.sine_stop().ok_or("a shared excitation forks only sine stops")?;
            let lp = prefix
                .lp
                .lock()
                .map_err(|_| "a worker panicked while forking".to_string())?
                .fork_restopped(case.kp, stop_s, ramp_s)
                .map_err(|e| e.to_string())?;
            let trace = if keep_trace { prefix.trace.clone() } else { new_trace() };
            let csv = match (case.csv_rate_hz, &prefix.csv) {
                (Some(r), Some((bytes, rows, next))) => {
                    let path = csv_path();
                    let mut file = create_csv(&path)?;
                    file.write_all(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
                    let w = CsvWriter::resume(file, &CSV_COLUMNS, &path, *rows)
                        .map_err(|e| format!("{}: {e}", path.display()))?;
                    Some((w, every(r), *next))
                }
                (None, _) => None,
                (Some(_), None) => return Err("the shared excitation kept no time series".into()),
            };
            let inner: Box<dyn Procedure> = Box::new(settling);
            (lp, Stoppable { inner, stop, frames: prefix.frames }, trace, csv, prefix.frames)
        }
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
                let on_row = f.tick.is_multiple_of(*every);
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
    // One call for the three ways, so that the loop is compiled once with the sink inlined.
    let part = match &start {
        Start::Fresh => RunPart { start: true, started_at_tick: 0, frames: None },
        Start::Shared(shared) => RunPart { start: true, started_at_tick: 0, frames: Some(shared.ticks()) },
        Start::Fork(_) => RunPart { start: false, started_at_tick: 0, frames: None },
    };
    let ran = lp.run_part(&mut procedure, part, &mut sink).map_err(|e| e.to_string())?;
    let value = match (ran, start) {
        (None, Start::Shared(shared)) => {
            if let Some(e) = csv_error {
                return Err(format!("writing the time series: {e}"));
            }
            let csv = match csv {
                Some((w, _, next)) => {
                    let rows = w.rows();
                    let sink = w.into_inner().and_then(|b| b.into_inner().map_err(|e| e.into_error()));
                    match sink.map_err(|e| format!("writing the time series: {e}"))? {
                        CsvSink::Memory(bytes) => Some((bytes, rows, next)),
                        CsvSink::File(_) => return Err("a shared excitation writes no file".into()),
                    }
                }
                None => None,
            };
            let frames = shared.ticks();
            return Ok(Ran::Prefix(Prefix { lp: Mutex::new(lp), frames, trace, csv }));
        }
        (Some(_), Start::Shared(shared)) => {
            return Err(format!("the shared excitation finished within its {} ticks", shared.ticks()))
        }
        (value, _) => value.unwrap_or_default(),
    };
    if let Some(e) = csv_error {
        return Err(format!("writing the time series: {e}"));
    }
    if let Some((w, _, _)) = csv {
        let sink = w.into_inner().and_then(|b| b.into_inner().map_err(|e| e.into_error()));
        match sink.map_err(|e| format!("writing the time series: {e}"))? {
            // The run's commit syncs it; the device can start on it now.
            CsvSink::File(file) => crate::report::sync_soon(file),
            CsvSink::Memory(_) => return Err("a case's time series went to memory".into()),
        }
    }
    let outcome = match case.kind {
        CaseKind::Settling { .. } => serde_json::from_value(value).map(CaseOutcome::Settling),
        CaseKind::Sustained => serde_json::from_value(value).map(CaseOutcome::Sustained),
        CaseKind::Sweep => serde_json::from_value(value).map(CaseOutcome::Sweep),
    }
    .map_err(|e| format!("reading the procedure's result: {e}"))?;
    trace.close();
    Ok(Ran::Case(CaseRun {
        outcome,
        trace,
        ticks: lp.ticks(),
        shared_ticks: frames,
        simulated_s: lp.time_s(),
    }))
}

/// A run of `case` from t = 0.
fn run_whole(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    case: &Case,
    csv_dir: &Path,
    robot_motions: &RobotMotions,
    stop: &AtomicBool,
) -> Result<CaseRun, String> {
    match run_case(profile, model, base_dir, case, csv_dir, robot_motions, stop, Start::Fresh)? {
        Ran::Case(run) => Ok(run),
        Ran::Prefix(_) => Err("a case ran as a shared excitation".into()),
    }
}

/// One case exactly as a headless run does it, without its CSV: for other
/// clients (the TUI) to compare with.
pub fn run_one(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    case: &Case,
) -> Result<CaseRun, String> {
    let robot_motions = RobotMotions::unstopped(profile);
    let case = Case { csv_rate_hz: None, ..case.clone() };
    run_whole(profile, model, base_dir, &case, base_dir, &robot_motions, &AtomicBool::new(false))
}

/// The procedure a headless run builds for `case`: the TUI starts the same one.
pub fn case_procedure(profile: &Profile, case: &Case, base_dir: &Path) -> Result<Box<dyn Procedure>, String> {
    procedure(profile, case, base_dir, &RobotMotions::unstopped(profile))
}

/// The sweep headless builds for a `CaseKind::Sweep` case, unboxed: the TUI
/// starts the same one and watches [`Sweep::points`] as they arrive.
pub fn sweep_procedure(profile: &Profile, case: &Case, base_dir: &Path) -> Result<Sweep, String> {
    sweep(profile, case, base_dir, &RobotMotions::unstopped(profile))
}

/// Whether cases that can share their excitation do ([`SharedExcitation`]).
/// The results are the same either way, bit for bit; `Off` is for the tests
/// that check it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sharing {
    On,
    Off,
}

/// Settling cases of one experiment that share their excitation.
struct Family {
    /// Indices into the plan's cases, in plan order.
    cases: Vec<usize>,
    shared: SharedExcitation,
    /// The family's stand-in for its prefix run: its CSV rate and trace.
    stand_in: Case,
}

/// The families of `cases`: for each settling experiment on a sine, its
/// cases if [`SharedExcitation::new`] proves they share a prefix.
fn families(profile: &Profile, base_dir: &Path, cases: &[Case], robot_motions: &RobotMotions) -> Vec<Family> {
    let period_s = 1.0 / profile.controller.sample_rate_hz;
    let mut out = Vec::new();
    for (e, experiment) in profile.experiments.iter().enumerate() {
        // Only a sine is shared (a transient's motion is not even built here).
        if !matches!(experiment.excitation, Excitation::Sine { .. }) {
            continue;
        }
        let members: Vec<usize> = (0..cases.len())
            .filter(|&i| cases[i].experiment == e && matches!(cases[i].kind, CaseKind::Settling { .. }))
            .collect();
        if members.len() < 2 {
            continue;
        }
        let Ok(specs) = members
            .iter()
            .map(|&i| settling_spec(profile, &cases[i], base_dir, robot_motions))
            .collect::<Result<Vec<_>, _>>()
        else {
            continue; // each case fails on its own
        };
        let refs: Vec<&SettlingSpec> = specs.iter().collect();
        let Some(shared) = SharedExcitation::new(&refs, period_s) else { continue };
        // One CSV rate for the cases that write one (the experiment's), and
        // the shared rows few enough to hold in memory.
        let mut rates = members.iter().filter_map(|&i| cases[i].csv_rate_hz);
        let rate = rates.next();
        if rates.any(|r| Some(r) != rate) {
            continue;
        }
        let every = rate.map(|r| ((profile.controller.sample_rate_hz / r).round() as u64).max(1));
        if every.is_some_and(|every| shared.ticks() / every > SHARED_CSV_MAX_ROWS) {
            continue;
        }
        let keeps_trace =
            members.iter().any(|&i| matches!(cases[i].kind, CaseKind::Settling { phase_index: 0, .. }));
        let first = &cases[members[0]];
        let stand_in = Case {
            kind: CaseKind::Settling {
                phase_index: if keeps_trace { 0 } else { 1 },
                phase_rad: first.kind_phase(),
            },
            csv_rate_hz: rate,
            ..first.clone()
        };
        out.push(Family { cases: members, shared, stand_in });
    }
    out
}

impl Case {
    fn kind_phase(&self) -> Option<f64> {
        match self.kind {
            CaseKind::Settling { phase_rad, .. } => phase_rad,
            _ => None,
        }
    }
}

/// Work for a worker.
enum Task {
    /// Plan case `i` from t = 0.
    Whole(usize),
    /// The shared excitation of family `f`.
    Shared(usize),
    /// Plan case `i` forked from its family's shared excitation.
    Fork(usize, Arc<Prefix>),
}

/// The tasks ready to run, the biggest first, and the shared excitations
/// still running (their forks are yet to come).
struct Queue {
    /// (estimated seconds, plan order, task).
    ready: Vec<(f64, usize, Task)>,
    running_shared: usize,
    failed: bool,
}

impl Queue {
    /// The biggest ready task; the earliest in plan order among equals.
    fn pop(&mut self) -> Option<Task> {
        let best = (0..self.ready.len()).reduce(|a, b| {
            let (x, y) = (&self.ready[a], &self.ready[b]);
            if y.0 > x.0 || (y.0 == x.0 && y.1 < x.1) {
                b
            } else {
                a
            }
        })?;
        Some(self.ready.swap_remove(best).2)
    }
}

fn lock_queue(q: &Mutex<Queue>) -> std::sync::MutexGuard<'_, Queue> {
    q.lock().unwrap_or_else(|p| p.into_inner())
}

/// Marks a shared excitation finished when dropped, panicking included, so
/// that no worker waits for forks that will never come.
struct SharedDone<'a> {
    queue: &'a Mutex<Queue>,
    wake: &'a Condvar,
}

impl Drop for SharedDone<'_> {
    fn drop(&mut self) {
        let mut q = lock_queue(self.queue);
        q.running_shared -= 1;
        drop(q);
        self.wake.notify_all();
    }
}

/// What [`run_pool`] gives: every case's run (`None`: not run, because
/// another failed or the run was stopped) and the ticks of the shared
/// excitations.
pub(crate) struct PoolRuns {
    pub runs: Vec<Option<Result<CaseRun, String>>>,
    pub shared_ticks: u64,
}

/// Run `cases` on `jobs` workers. Settling cases that share their
/// excitation (with [`Sharing::On`]) run it once: that task goes first, and
/// once it is done every case of the family is forked from it and handed
/// out like the others; the biggest tasks go first, so both cores stay busy
/// to the end. A shared excitation that fails gives its cases back to be run
/// whole (each then fails or not on its own), and so does a fork that fails
/// (its run then has `CaseRun::shared_ticks` 0). With `stop_on_failure` the
/// first failure stops handing out work.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_pool(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    cases: &[Case],
    jobs: usize,
    csv_dir: &Path,
    stop: &AtomicBool,
    sharing: Sharing,
    stop_on_failure: bool,
    announce_motions: bool,
    on_case_done: &(dyn Fn() + Sync),
) -> PoolRuns {
    let robot_motions = RobotMotions::new(profile, stop, announce_motions);
    let families = match sharing {
        Sharing::On => families(profile, base_dir, cases, &robot_motions),
        Sharing::Off => Vec::new(),
    };
    let seconds = |i: usize| super::cost::case_seconds(profile, cases[i].experiment, &cases[i].kind, None);
    let period_s = 1.0 / profile.controller.sample_rate_hz;
    let mut ready = Vec::new();
    let mut in_family = vec![false; cases.len()];
    for (f, family) in families.iter().enumerate() {
        family.cases.iter().for_each(|&i| in_family[i] = true);
        ready.push((f64::INFINITY, family.cases[0], Task::Shared(f)));
    }
    for i in (0..cases.len()).filter(|&i| !in_family[i]) {
        ready.push((seconds(i), i, Task::Whole(i)));
    }
    let queue = Mutex::new(Queue { ready, running_shared: 0, failed: false });
    let wake = Condvar::new();
    let results: Mutex<Vec<Option<Result<CaseRun, String>>>> = Mutex::new(vec![None; cases.len()]);
    let shared_ticks = AtomicU64::new(0);
    let workers = jobs.clamp(1, cases.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let task = {
                    let mut q = lock_queue(&queue);
                    loop {
                        if stop.load(Ordering::Relaxed) || q.failed {
                            break None;
                        }
                        if let Some(task) = q.pop() {
                            if matches!(task, Task::Shared(_)) {
                                q.running_shared += 1;
                            }
                            break Some(task);
                        }
                        if q.running_shared == 0 {
                            break None;
                        }
                        q = wake.wait(q).unwrap_or_else(|p| p.into_inner());
                    }
                };
                let Some(task) = task else { break };
                let finished = |i: usize, r: Result<CaseRun, String>| {
                    let failed = r.is_err();
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                    on_case_done();
                    if failed && stop_on_failure {
                        // Stop handing out work: the run fails anyway.
                        lock_queue(&queue).failed = true;
                        wake.notify_all();
                    }
                };
                match task {
                    Task::Whole(i) => {
                        let r = run_whole(profile, model, base_dir, &cases[i], csv_dir, &robot_motions, stop);
                        finished(i, r);
                    }
                    Task::Fork(i, prefix) => {
                        let case = &cases[i];
                        let start = Start::Fork(&prefix);
                        let r = match run_case(
                            profile,
                            model,
                            base_dir,
                            case,
                            csv_dir,
                            &robot_motions,
                            stop,
                            start,
                        ) {
                            Ok(Ran::Case(run)) => Ok(run),
                            Ok(Ran::Prefix(_)) => Err("a fork ran as a shared excitation".into()),
                            Err(e) => Err(e),
                        };
                        // A fork that fails (it should not: the fork point is
                        // proven) gives way to the case run whole, whose
                        // result is the one that counts.
                        let r = match r {
                            Err(_) if !stop.load(Ordering::Relaxed) => {
                                run_whole(profile, model, base_dir, case, csv_dir, &robot_motions, stop)
                            }
                            r => r,
                        };
                        finished(i, r);
                    }
                    Task::Shared(f) => {
                        let _done = SharedDone { queue: &queue, wake: &wake };
                        let family = &families[f];
                        let start = Start::Shared(family.shared.clone());
                        let stand_in = &family.stand_in;
                        let r = run_case(
                            profile,
                            model,
                            base_dir,
                            stand_in,
                            csv_dir,
                            &robot_motions,
                            stop,
                            start,
                        );
                        let mut q = lock_queue(&queue);
                        match r {
                            Ok(Ran::Prefix(prefix)) => {
                                shared_ticks.fetch_add(prefix.frames, Ordering::Relaxed);
                                let shared_s = prefix.frames as f64 * period_s;
                                let prefix = Arc::new(prefix);
                                for &i in &family.cases {
                                    q.ready.push((
                                        seconds(i) - shared_s,
                                        i,
                                        Task::Fork(i, Arc::clone(&prefix)),
                                    ));
                                }
                            }
                            // Cancelled, or something the cases will meet on their own.
                            _ => {
                                for &i in &family.cases {
                                    q.ready.push((seconds(i), i, Task::Whole(i)));
                                }
                            }
                        }
                    }
                }
            });
        }
    });
    let runs = results.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner());
    PoolRuns { runs, shared_ticks: shared_ticks.into_inner() }
}

/// Every case run as a headless plan runs it, without CSV files, sharing
/// the excitation where it can, on up to `jobs` threads; every case runs
/// even when another fails (for the identification, which reruns settling
/// plans for each trial).
pub fn run_all(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    cases: &[Case],
    jobs: usize,
) -> Vec<Result<CaseRun, String>> {
    let cases: Vec<Case> = cases.iter().map(|c| Case { csv_rate_hz: None, ..c.clone() }).collect();
    let stop = AtomicBool::new(false);
    let pool =
        run_pool(profile, model, base_dir, &cases, jobs, base_dir, &stop, Sharing::On, false, false, &|| {});
    pool.runs.into_iter().map(|r| r.unwrap_or_else(|| Err("not run".into()))).collect()
}

/// The runs of a plan's cases, and the ticks they shared.
pub(crate) struct PlanRuns {
    pub runs: Vec<CaseRun>,
    /// Ticks of the shared excitations, each run once for its cases.
    pub shared_ticks: u64,
}

/// Run every case on `options.jobs` workers; the first failure fails the run,
/// and so does `stop` being set ([`HeadlessError::Cancelled`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_cases(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    cases: &[Case],
    options: &HeadlessOptions,
    csv_dir: &Path,
    stop: &AtomicBool,
    sharing: Sharing,
) -> Result<PlanRuns, HeadlessError> {
    let done = AtomicUsize::new(0);
    let progress = super::output::Progress::new(options.progress, cases.len());
    let on_done = || progress.update(done.fetch_add(1, Ordering::Relaxed) + 1);
    let pool = run_pool(
        profile,
        model,
        base_dir,
        cases,
        options.jobs,
        csv_dir,
        stop,
        sharing,
        true,
        options.progress,
        &on_done,
    );
    progress.finish();
    if stop.load(Ordering::Relaxed) {
        return Err(HeadlessError::Cancelled);
    }
    let mut runs = Vec::with_capacity(cases.len());
    for (case, r) in cases.iter().zip(pool.runs) {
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
    Ok(PlanRuns { runs, shared_ticks: pool.shared_ticks })
}

#[cfg(test)]
mod tests {
    use super::{BoundedTrace, TRACE_COLUMNS};

    #[test]
    fn trace_memory_is_bounded_and_keeps_the_whole_span_and_every_peak() {
        // 100 s at 1 kHz into 4096 columns: the width doubles from 1 ms to
        // 32 ms (4096 · 32 ms = 131 s ≥ 100 s > 65.5 s). One spike of 1 m
        // at t = 57.3 s in a 0.1 m sine must survive.
        let mut t = BoundedTrace::over(1e-3, 0.0);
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
