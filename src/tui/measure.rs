//! Measurements started from the TUI: the same procedures headless runs,
//! built by the same constructor ([`crate::headless::cases::case_procedure`])
//! from the same profile experiment, so a settling time or a percentage
//! decrease measured here means what the `--headless` one means.
//!
//! The UI only asks for a [`Request`] (an experiment, a gain, a stop phase);
//! the run loop turns it into the procedure and sends it to the control
//! thread. What the UI shows while it runs (exciting, decaying, the envelope
//! against the band) is folded from the frames; the result is the
//! procedure's own, from `Telemetry::ProcedureDone`.

use std::path::Path;

use serde::Serialize;

use crossbeam_channel::Sender;

use crate::control::{Frame, LoopContext, Procedure, ProcedureStatus};
use crate::experiment::settling::{stop_time, SettlingResult};
use crate::experiment::sustained::SustainedResult;
use crate::experiment::sweep::{Sweep, SweepPoint, SweepResult};
use crate::experiment::{ActuatorUse, Signal};
use crate::headless::cases::{
    case_procedure, signal_of_criterion, sweep_procedure, Case, CaseKind, DEFAULT_RECORD_S,
    DEFAULT_SETTLING_EXCITE_S, DEFAULT_STOP_PHASES, DEFAULT_SUSTAINED_EXCITE_S,
};
use crate::measure::{half_power, percent_decrease, HalfPower, ResponseKind, SettlingDetector, SpreadStats};
use crate::profile::{Excitation, ExperimentKind, MeasureOn, Profile};

/// The profile's settling experiment, as the TUI runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct SettlingSetup {
    pub experiment: usize,
    pub name: String,
    /// Sine frequency (Hz) and excitation time (s) on the simulated bench.
    pub sine: Option<(f64, f64)>,
    pub stop_phases: usize,
    pub signal: Signal,
    /// Inside the band: `|signal| < band` (m or V, by `signal`).
    pub band: f64,
    pub record_s: f64,
    /// The profile's published points `[Kp, s]` and their label.
    pub reference: Option<(String, Vec<[f64; 2]>)>,
}

/// The profile's sustained experiment, as the TUI runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct SustainedSetup {
    pub experiment: usize,
    pub name: String,
    pub excite_s: f64,
    pub record_s: f64,
    pub signal: Signal,
    pub reference: Option<(String, Vec<[f64; 2]>)>,
}

/// The profile's sweep experiment (stepped sine), as the TUI runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSetup {
    pub experiment: usize,
    pub name: String,
    pub start_hz: f64,
    pub stop_hz: f64,
    /// Steps of the coarse grid, and the most points with the refinement.
    pub steps: usize,
    pub max_points: usize,
    pub dwell_s: f64,
}

/// What the measurement keys can run on this profile.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeasureSetup {
    pub settling: Option<SettlingSetup>,
    pub sustained: Option<SustainedSetup>,
    pub sweep: Option<SweepSetup>,
    /// Sensor volts per metre of relative tip at the first mode, Kp 0: turns
    /// a band in metres into volts on a real bench.
    pub sensor_v_per_m: Option<f64>,
}

impl MeasureSetup {
    /// The first settling and the first sustained experiment of the profile.
    pub fn from_profile(profile: &Profile) -> Self {
        let mut out = Self::default();
        for (i, e) in profile.experiments.iter().enumerate() {
            let reference = e.reference.as_ref().map(|r| (r.label.clone(), r.points.clone()));
            match e.kind {
                ExperimentKind::Settling if out.settling.is_none() => {
                    let Some(c) = e.criterion.as_ref() else { continue };
                    let (signal, band) = signal_of_criterion(c);
                    let excite_s = e.excite_s.unwrap_or(DEFAULT_SETTLING_EXCITE_S);
                    let sine = match e.excitation {
                        Excitation::Sine { frequency_hz, .. } => Some((frequency_hz, excite_s)),
                        _ => None,
                    };
                    out.settling = Some(SettlingSetup {
                        experiment: i,
                        name: e.name.clone(),
                        sine,
                        stop_phases: if sine.is_some() {
                            e.stop_phases.unwrap_or(DEFAULT_STOP_PHASES)
                        } else {
                            1
                        },
                        signal,
                        band,
                        record_s: e.record_s.unwrap_or(DEFAULT_RECORD_S),
                        reference,
                    });
                }
                ExperimentKind::Sustained if out.sustained.is_none() => {
                    out.sustained = Some(SustainedSetup {
                        experiment: i,
                        name: e.name.clone(),
                        excite_s: e.excite_s.unwrap_or(DEFAULT_SUSTAINED_EXCITE_S),
                        record_s: e.record_s.unwrap_or(DEFAULT_RECORD_S),
                        signal: Signal::from(e.measure.unwrap_or(MeasureOn::RelativeTip)),
                        reference,
                    });
                }
                ExperimentKind::Sweep if out.sweep.is_none() => {
                    let (start_hz, stop_hz, steps, dwell_s) = match e.excitation {
                        Excitation::SteppedSine { start_hz, stop_hz, steps, dwell_s, .. }
                        | Excitation::RobotCircleSweep { start_hz, stop_hz, steps, dwell_s, .. } => {
                            (start_hz, stop_hz, steps, dwell_s)
                        }
                        _ => continue,
                    };
                    out.sweep = Some(SweepSetup {
                        experiment: i,
                        name: e.name.clone(),
                        start_hz,
                        stop_hz,
                        steps,
                        // As headless: the grid alone when the bound is not above it.
                        max_points: e
                            .max_points
                            .unwrap_or(steps + crate::headless::cases::DEFAULT_REFINE_POINTS)
                            .max(steps),
                        dwell_s,
                    });
                }
                _ => {}
            }
        }
        out
    }

    /// With the sensor's volts per metre of relative tip at `frequency_hz`
    /// (the first mode), Kp 0, from the model.
    pub fn with_sensor_sensitivity(mut self, p: &super::Predictor, frequency_hz: f64) -> Self {
        let r = p.response(0.0, frequency_hz);
        let k = r.sensor_volts_per_m.norm() / r.relative_tip_over_base().norm();
        self.sensor_v_per_m = k.is_finite().then_some(k);
        self
    }

    /// The stop phase of index `i`, rad (as headless spreads them over a period).
    pub fn phase_rad(&self, i: usize) -> Option<f64> {
        let s = self.settling.as_ref()?;
        s.sine
            .map(|_| std::f64::consts::TAU * (i % s.stop_phases.max(1)) as f64 / s.stop_phases.max(1) as f64)
    }
}

/// What to measure: one headless case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// The profile's settling experiment at `kp`, stopped at the phase of `phase_index`.
    Settling { experiment: usize, kp: f64, phase_index: usize, phase_rad: Option<f64> },
    /// The profile's sustained experiment at `kp`.
    Sustained { experiment: usize, kp: f64 },
    /// Real bench: the operator says the excitation has stopped now; control
    /// on at `kp`, settling on the sensor reading against `band_v`.
    StoppedNow { kp: f64, band_v: f64, record_s: f64, limit_v: f64 },
    /// The profile's stepped-sine sweep at `kp`; `id` tags its live points.
    Sweep { experiment: usize, kp: f64, id: u64 },
}

impl Request {
    pub fn kp(&self) -> f64 {
        match *self {
            Request::Settling { kp, .. }
            | Request::Sustained { kp, .. }
            | Request::StoppedNow { kp, .. }
            | Request::Sweep { kp, .. } => kp,
        }
    }

    /// The headless case of this request (none for the manual stop).
    pub fn case(&self) -> Option<Case> {
        match *self {
            Request::Settling { experiment, kp, phase_index, phase_rad } => Some(Case {
                experiment,
                kp,
                kind: CaseKind::Settling { phase_index, phase_rad },
                reference_only: false,
                csv_rate_hz: None,
                end_when_settled: false,
            }),
            Request::Sustained { experiment, kp } => Some(Case {
                experiment,
                kp,
                kind: CaseKind::Sustained,
                reference_only: false,
                csv_rate_hz: None,
                end_when_settled: false,
            }),
            Request::Sweep { experiment, kp, .. } => Some(Case {
                experiment,
                kp,
                kind: CaseKind::Sweep,
                reference_only: false,
                csv_rate_hz: None,
                end_when_settled: false,
            }),
            Request::StoppedNow { .. } => None,
        }
    }
}

/// The procedure of a request: headless's own for a case.
pub fn build_procedure(
    profile: &Profile,
    base_dir: &Path,
    request: Request,
) -> Result<Box<dyn Procedure>, String> {
    match (request.case(), request) {
        (Some(case), _) => case_procedure(profile, &case, base_dir),
        (None, Request::StoppedNow { kp, band_v, record_s, limit_v }) => {
            Ok(Box::new(ManualStop::new(kp, band_v, record_s, limit_v)?))
        }
        (None, _) => Err("no procedure for this request".into()),
    }
}

/// A sweep's points so far, sent by [`LiveSweep`] from the control thread
/// whenever a step closes or a new one starts.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepProgress {
    /// The [`Request::Sweep`] id.
    pub id: u64,
    pub points: Vec<SweepPoint>,
    pub measuring_hz: Option<f64>,
}

/// As [`build_procedure`], with a sweep's points sent to `live` as they
/// arrive (the same sweep: headless's, unboxed, watched after each frame).
pub fn build_procedure_live(
    profile: &Profile,
    base_dir: &Path,
    request: Request,
    live: &Sender<SweepProgress>,
) -> Result<Box<dyn Procedure>, String> {
    match (request.case(), request) {
        (Some(case), Request::Sweep { id, .. }) => Ok(Box::new(LiveSweep {
            inner: sweep_procedure(profile, &case, base_dir)?,
            id,
            seen: (0, None),
            live: live.clone(),
        })),
        _ => build_procedure(profile, base_dir, request),
    }
}

/// Headless's sweep, unchanged, plus a copy of its points to the UI each
/// time they change. `try_send`: the control thread never waits on the UI
/// (a full channel skips an update; the next one carries every point).
pub struct LiveSweep {
    inner: Sweep,
    id: u64,
    /// (points, step frequency) last sent.
    seen: (usize, Option<f64>),
    live: Sender<SweepProgress>,
}

impl LiveSweep {
    fn publish(&mut self) {
        let now = (self.inner.points().len(), self.inner.measuring_hz());
        if now != self.seen {
            self.seen = now;
            let _ = self.live.try_send(SweepProgress {
                id: self.id,
                points: self.inner.points().to_vec(),
                measuring_hz: now.1,
            });
        }
    }
}

impl Procedure for LiveSweep {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let s = self.inner.on_start(ctx);
        self.publish();
        s
    }

    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let s = self.inner.on_frame(frame, ctx);
        if s == ProcedureStatus::Running {
            self.publish();
        }
        s
    }

    fn time_limit_s(&self) -> Option<f64> {
        self.inner.time_limit_s()
    }
}

/// The sweep on the FRF screen: its points as they arrive, then its result.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepView {
    pub id: u64,
    pub kp: f64,
    pub points: Vec<SweepPoint>,
    pub measuring_hz: Option<f64>,
    /// Points of the grid, and the most with the refinement.
    pub grid: usize,
    pub max_points: usize,
    /// Each step's time, s: the grid takes `grid × dwell_s` in real time, a
    /// refined sweep up to `max_points × dwell_s`.
    pub dwell_s: f64,
    /// Loop time of its start, s.
    pub started_s: f64,
    pub result: Option<SweepResult>,
    /// Why it ended without a result.
    pub aborted: Option<String>,
}

impl SweepView {
    pub fn new(id: u64, kp: f64, setup: &SweepSetup, now_s: f64) -> Self {
        Self {
            id,
            kp,
            points: Vec::new(),
            measuring_hz: None,
            grid: setup.steps,
            max_points: setup.max_points,
            dwell_s: setup.dwell_s,
            started_s: now_s,
            result: None,
            aborted: None,
        }
    }

    pub fn running(&self) -> bool {
        self.result.is_none() && self.aborted.is_none()
    }

    /// Its time in words at loop time `now_s`: "1:12 of 13:12..24:00, 36 s
    /// a step" (the grid's time, and the most with the refinement).
    pub fn progress(&self, now_s: f64) -> String {
        use super::update::fmt_duration;
        let total = fmt_duration(self.grid as f64 * self.dwell_s);
        let total = if self.max_points > self.grid {
            format!("{total}..{}", fmt_duration(self.max_points as f64 * self.dwell_s))
        } else {
            total
        };
        format!("{} of {total}, {:.0} s a step", fmt_duration(now_s - self.started_s), self.dwell_s)
    }

    /// The half-power analysis of |tip/base|: the result's once done, else
    /// the same analysis on the points so far (`None` while the peak is not
    /// bracketed).
    pub fn half_power(&self) -> Option<HalfPower> {
        if let Some(r) = &self.result {
            return r.half_power;
        }
        let curve: Vec<(f64, f64)> = self.points.iter().map(|p| (p.frequency_hz, p.tip_over_base)).collect();
        half_power(&curve).ok()
    }

    /// f_n from the half-power peak (base-excited, absolute tip over base).
    pub fn natural_hz(&self) -> Option<f64> {
        match &self.result {
            Some(r) => r.natural_frequency_hz,
            None => self.half_power().map(|h| h.natural_hz(ResponseKind::AbsoluteTransmissibility)),
        }
    }
}

/// Real bench: the excitation (shaker or robot) is external and has just
/// stopped. Arms at the start and times the sensor reading back into the band
/// with the same detector and margin rule the headless settling uses.
pub struct ManualStop {
    kp: f64,
    record_s: f64,
    min_inside_s: f64,
    limit_v: f64,
    detector: Option<SettlingDetector>,
    band_v: f64,
    stop_at_s: f64,
    actuators: ActuatorUse,
    name: String,
}

impl ManualStop {
    pub fn new(kp: f64, band_v: f64, record_s: f64, limit_v: f64) -> Result<Self, String> {
        if !(band_v.is_finite() && band_v > 0.0) {
            return Err(format!("settling band {band_v} V: give a positive band"));
        }
        Ok(Self {
            kp,
            record_s,
            min_inside_s: (0.25 * record_s).min(2.0),
            limit_v,
            detector: None,
            band_v,
            stop_at_s: 0.0,
            actuators: ActuatorUse::default(),
            name: format!("settling (stopped by the operator) at Kp {kp}"),
        })
    }
}

impl Procedure for ManualStop {
    fn name(&self) -> &str {
        &self.name
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        if let Err(e) = ctx.set_kp(self.kp) {
            return ProcedureStatus::Failed(e.to_string());
        }
        self.stop_at_s = ctx.time_s();
        match SettlingDetector::new(self.stop_at_s, self.band_v) {
            Ok(d) => self.detector = Some(d),
            Err(e) => return ProcedureStatus::Failed(e.to_string()),
        }
        ctx.arm();
        ProcedureStatus::Running
    }

    fn on_frame(&mut self, frame: &Frame, _ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let Some(d) = self.detector.as_mut() else {
            return ProcedureStatus::Failed("not started".into());
        };
        if frame.armed {
            self.actuators.push(frame, self.limit_v);
        }
        d.push(frame.time_s, Signal::SensorVoltage.value(frame).unwrap_or(f64::NAN));
        if frame.time_s < self.stop_at_s + self.record_s {
            return ProcedureStatus::Running;
        }
        let result = SettlingResult {
            kp: self.kp,
            stop_phase_rad: None,
            stop_time_s: self.stop_at_s,
            settling_time_s: d.settling_time_with_margin(self.min_inside_s),
            amplitude_at_stop: None,
            free_decay_damping_ratio: None,
            actuators: self.actuators.summary(),
            fell_back_s: None,
        };
        match serde_json::to_value(result) {
            Ok(v) => ProcedureStatus::Done(v),
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }
}

/// Where a measurement is.
#[derive(Debug, Clone, PartialEq)]
pub enum MeasureState {
    /// Real bench: armed as a trigger, waiting for the operator's "stopped now".
    WaitingTrigger,
    /// Simulated shaker running until the stop (or a sustained transient).
    Exciting,
    /// Control on after the stop; the envelope decays towards the band.
    Decaying,
    /// Sustained: the measurement window.
    Recording,
    /// A stepped-sine sweep stepping through its frequencies.
    Sweeping,
    Done(String),
    Aborted(String),
}

impl MeasureState {
    pub fn label(&self) -> &'static str {
        match self {
            MeasureState::WaitingTrigger => "WAITING FOR TRIGGER",
            MeasureState::Exciting => "EXCITING",
            MeasureState::Decaying => "DECAYING",
            MeasureState::Recording => "MEASURING",
            MeasureState::Sweeping => "SWEEPING",
            MeasureState::Done(_) => "DONE",
            MeasureState::Aborted(_) => "ABORTED",
        }
    }

    pub fn running(&self) -> bool {
        matches!(
            self,
            MeasureState::Exciting
                | MeasureState::Decaying
                | MeasureState::Recording
                | MeasureState::Sweeping
        )
    }
}

/// Width of one envelope bin, s.
pub const ENVELOPE_BIN_S: f64 = 0.25;

/// The measurement on screen.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub request: Option<Request>,
    pub state: MeasureState,
    /// Loop time when it started (the latest frame then), s.
    pub started_s: f64,
    /// Loop time of the stop (settling) or of the window's start (sustained), s.
    pub switch_s: f64,
    /// Loop time at which it should end, s.
    pub end_s: f64,
    pub signal: Signal,
    /// The band (settling), in the signal's unit.
    pub band: Option<f64>,
    /// Largest |signal| per bin since the start: (bin start − start s, value).
    pub envelope: Vec<(f64, f64)>,
    /// Sustained at a gain: the Kp 0 run comes first, then this gain.
    pub then: Option<Request>,
    /// Armed as a trigger: finds the end of the external motion from the envelope.
    pub trigger: Option<super::trigger::MotionEnd>,
    /// The trigger fired on this frame (taken by `update`).
    pub detected: Option<super::trigger::Detected>,
}

impl Measurement {
    pub fn new(request: Request, setup: &MeasureSetup, now_s: f64, then: Option<Request>) -> Self {
        let (state, switch, end, signal, band) = match request {
            Request::Settling { phase_rad, .. } => {
                let s = setup.settling.as_ref();
                let (f, excite) = s.and_then(|s| s.sine).unwrap_or((1.0, 0.0));
                let stop = stop_time(f, excite, phase_rad.unwrap_or(0.0));
                let record = s.map_or(0.0, |s| s.record_s);
                (
                    MeasureState::Exciting,
                    now_s + stop,
                    now_s + stop + record,
                    s.map_or(Signal::RelativeTip, |s| s.signal),
                    s.map(|s| s.band),
                )
            }
            Request::Sustained { .. } => {
                let s = setup.sustained.as_ref();
                let (e, r) = s.map_or((0.0, 0.0), |s| (s.excite_s, s.record_s));
                (
                    MeasureState::Exciting,
                    now_s + e,
                    now_s + e + r,
                    s.map_or(Signal::RelativeTip, |s| s.signal),
                    None,
                )
            }
            Request::StoppedNow { band_v, record_s, .. } => {
                (MeasureState::Decaying, now_s, now_s + record_s, Signal::SensorVoltage, Some(band_v))
            }
            Request::Sweep { .. } => {
                // The grid's end (the refinement adds steps after it).
                let grid_s = setup.sweep.as_ref().map_or(0.0, |s| s.steps as f64 * s.dwell_s);
                (MeasureState::Sweeping, now_s, now_s + grid_s, Signal::RelativeTip, None)
            }
        };
        Self {
            request: Some(request),
            state,
            started_s: now_s,
            switch_s: switch,
            end_s: end,
            signal,
            band,
            envelope: Vec::new(),
            then,
            trigger: None,
            detected: None,
        }
    }

    /// Armed as a trigger on a real bench (nothing sent yet); the end of the
    /// motion is looked for in blocks of two periods of `mode_hz`.
    pub fn waiting(band_v: f64, now_s: f64, mode_hz: f64) -> Self {
        Self {
            request: None,
            state: MeasureState::WaitingTrigger,
            started_s: now_s,
            switch_s: 0.0,
            end_s: 0.0,
            signal: Signal::SensorVoltage,
            band: Some(band_v),
            envelope: Vec::new(),
            then: None,
            trigger: super::trigger::MotionEnd::for_mode(mode_hz, band_v),
            detected: None,
        }
    }

    /// Fold one frame: the envelope, and the phase from the loop time.
    pub fn push(&mut self, frame: &Frame) {
        if !self.state.running() && self.state != MeasureState::WaitingTrigger {
            return;
        }
        if let (Some(d), Some(v)) = (self.trigger.as_mut(), Signal::SensorVoltage.value(frame)) {
            if self.state == MeasureState::WaitingTrigger {
                if let Some(hit) = d.push(frame.time_s, v) {
                    self.detected = Some(hit);
                }
            }
        }
        if let Some(v) = self.signal.value(frame) {
            let rel = (frame.time_s - self.started_s).max(0.0);
            let bin = (rel / ENVELOPE_BIN_S).floor() * ENVELOPE_BIN_S;
            match self.envelope.last_mut() {
                Some((b, m)) if *b == bin => *m = m.max(v),
                _ => self.envelope.push((bin, v)),
            }
            if self.state == MeasureState::WaitingTrigger && self.envelope.len() > 240 {
                self.envelope.remove(0);
            }
        }
        if self.state == MeasureState::Exciting && frame.time_s >= self.switch_s {
            self.state = match self.request {
                Some(Request::Sustained { .. }) => MeasureState::Recording,
                _ => MeasureState::Decaying,
            };
        }
    }
}

/// One result in the history.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HistoryEntry {
    /// "settling" or "decrease".
    pub kind: &'static str,
    pub kp: f64,
    pub stop_phase_rad: Option<f64>,
    /// Settling time s (None: did not settle) or percentage decrease %.
    pub value: Option<f64>,
    /// What the value is measured on, e.g. "relative tip, band 0.35 mm".
    pub on: String,
    /// Loop time of the result, s.
    pub time_s: f64,
    /// The procedure's result as it came.
    pub result: serde_json::Value,
}

/// Settling results at one gain: (Kp, n, stats of those that settled, not settled).
pub fn settling_by_gain(history: &[HistoryEntry]) -> Vec<(f64, Option<SpreadStats>, usize)> {
    let mut kps: Vec<f64> = history.iter().filter(|h| h.kind == "settling").map(|h| h.kp).collect();
    kps.sort_by(f64::total_cmp);
    kps.dedup();
    kps.into_iter()
        .map(|kp| {
            let at: Vec<&HistoryEntry> =
                history.iter().filter(|h| h.kind == "settling" && h.kp == kp).collect();
            let values: Vec<f64> = at.iter().filter_map(|h| h.value).collect();
            (kp, SpreadStats::from_values(&values).ok(), at.len() - values.len())
        })
        .collect()
}

/// A settling result as a history entry.
pub fn settling_entry(r: &SettlingResult, on: String, time_s: f64, value: serde_json::Value) -> HistoryEntry {
    HistoryEntry {
        kind: "settling",
        kp: r.kp,
        stop_phase_rad: r.stop_phase_rad,
        value: r.settling_time_s,
        on,
        time_s,
        result: value,
    }
}

/// The percentage decrease of `r` against the Kp 0 reference `reference`.
pub fn decrease_entry(
    r: &SustainedResult,
    reference: &SustainedResult,
    on: String,
    time_s: f64,
    value: serde_json::Value,
) -> HistoryEntry {
    HistoryEntry {
        kind: "decrease",
        kp: r.kp,
        stop_phase_rad: None,
        value: percent_decrease(reference.amplitude, r.amplitude).ok(),
        on,
        time_s,
        result: value,
    }
}
