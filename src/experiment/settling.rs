//! Settling time (paper Figs 5 and 12; docs/model.md §5).
//!
//! Shaker form: excite with a sine at the natural frequency until steady, stop
//! the drive at a chosen phase of the base motion and arm the controller at
//! that instant; the settling time is the time from the stop until the signal
//! (`|tip − base|`, band 0.35 mm) enters the band for the last time. Because the
//! Pi's chain turns into a relay at high gain, a single run is discontinuous in
//! the stop phase, so the plan runs several phases and reports their mean and
//! spread.
//!
//! Robot form: a motion that ends by itself (joint 1 turning 10°) with the
//! controller armed throughout; settling is counted from the end of the motion,
//! on the sensor voltage returning to zero.

use serde::{Deserialize, Serialize};

use super::{unobservable, ActuatorUse, Signal};
use crate::bench::BaseMotion;
use crate::control::{Frame, LawStatus, LoopContext, Procedure, ProcedureStatus};
use crate::excitation::sine::{Sine, DEFAULT_STOP_RAMP_S};
use crate::measure::{AmplitudeMeter, DecayFit, PeakTracker, SettlingDetector};

/// How the oscillation that is to settle is produced.
pub enum SettlingStart {
    /// Sine for at least `excite_s`, then stopped where the base phase is
    /// `stop_phase_rad` (0 = base at its centre moving up); armed at the stop.
    StopSine { frequency_hz: f64, amplitude_m: f64, excite_s: f64, stop_phase_rad: f64 },
    /// A motion that ends by itself; armed from the start, settling counted
    /// from the motion's end.
    Transient { motion: Option<Box<dyn BaseMotion>> },
}

pub struct SettlingSpec {
    pub kp: f64,
    pub signal: Signal,
    /// Inside means `|signal| < band` (m or V).
    pub band: f64,
    /// Recording after the stop, s.
    pub record_s: f64,
    /// An honest settle stays inside the band at least this long before the record ends, s.
    pub min_inside_s: f64,
    pub limit_v: f64,
    pub start: SettlingStart,
    /// End the record early once the rest of it can no longer change the
    /// result: without control (Kp 0, every command 0 V) on the true
    /// relative tip, once the signal is inside the band early enough for the
    /// whole record to end with it inside for `min_inside_s`, and the
    /// bench's energy bound ([`crate::bench::Bench::relative_tip_bound_at_rest_m`])
    /// is inside the band too. The result is the one the whole record gives
    /// (the signal can never leave the band again, and every peak the free
    /// decay fit counts is past); the run's ticks and any trace are shorter.
    /// The figures fit asks for it (its hundreds of Kp 0 evaluations);
    /// headless plans and the terminal UI run their records whole.
    pub end_when_settled: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettlingResult {
    pub kp: f64,
    pub stop_phase_rad: Option<f64>,
    /// Loop time of the stop (or the end of the transient motion), s.
    pub stop_time_s: f64,
    /// From the stop; `None` if the signal had not settled (with margin) by the end of the record.
    pub settling_time_s: Option<f64>,
    /// The signal's amplitude (half peak-to-peak of the signed signal) over
    /// the period before the stop, m or V; `None` if no sample fell there.
    pub amplitude_at_stop: Option<f64>,
    /// Without control (Kp 0) on `|tip − base|`: ζ of the free decay after the
    /// stop, from a least-squares fit of the logarithmic decrement of its peaks
    /// above twice the band (the identification check: it should give back the
    /// profile's ζ₁).
    pub free_decay_damping_ratio: Option<f64>,
    pub actuators: ActuatorUse,
    /// The observer law: when it fell back to P (its readings disagreed
    /// with its model), s after the stop; absent when it did not (or the law is P).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fell_back_s: Option<f64>,
}

enum Stage {
    Exciting { stop_at_s: f64 },
    Recording { stop_at_s: f64, detector: SettlingDetector, decay: Option<Box<(PeakTracker, DecayFit)>> },
}

/// The signed signal whose peaks give the free decay.
fn signed(signal: Signal, frame: &Frame) -> Option<f64> {
    match signal {
        Signal::RelativeTip => frame.truth.map(|t| t.tip_m - t.base_m),
        Signal::SensorVoltage => Some(frame.sensor_v[0] - frame.sensor_v[1]),
    }
}

pub struct Settling {
    spec: SettlingSpec,
    stage: Option<Stage>,
    before_stop: AmplitudeMeter,
    /// The window of `before_stop`, s.
    before_stop_window_s: f64,
    actuators: ActuatorUse,
    /// Loop time at which the law was first seen fallen back to P.
    fell_back_at_s: Option<f64>,
    name: String,
}

impl Settling {
    pub fn new(spec: SettlingSpec) -> Result<Self, crate::measure::MeasureError> {
        let window = match &spec.start {
            SettlingStart::StopSine { frequency_hz, .. } => 1.0 / frequency_hz,
            SettlingStart::Transient { .. } => 0.5,
        };
        Ok(Self {
            name: format!("settling at Kp {}", spec.kp),
            before_stop: AmplitudeMeter::new(window)?,
            before_stop_window_s: window,
            stage: None,
            actuators: ActuatorUse::default(),
            fell_back_at_s: None,
            spec,
        })
    }

    /// The procedure of a sine-stop case in the state it has after
    /// `on_start` on a fresh loop (loop time 0) of period `period_s` and its
    /// first `frames` frames, all of them spent waiting for the stop: the
    /// stop scheduled, nothing measured, never armed. The loop is not
    /// touched (it comes from [`SharedExcitation`] and a fork). Refused
    /// (with why) for a transient start or when frame `frames` would already
    /// feed the meter or arm.
    pub fn after_shared_excitation(spec: SettlingSpec, period_s: f64, frames: u64) -> Result<Self, String> {
        let (_, _, stop) =
            sine_and_stop(&spec).ok_or("only a sine-stop settling run shares its excitation")?;
        let mut settling = Self::new(spec).map_err(|e| e.to_string())?;
        // `on_frame`'s conditions for frame `frames`, as it computes them.
        let stop_at_s = 0.0 + stop;
        let counts_from_s = stop_at_s - settling.before_stop_window_s - 2.0 * period_s;
        let t = frames as f64 * period_s;
        if !(t <= counts_from_s && t + 0.5 * period_s < stop_at_s) {
            return Err(format!(
                "frame {frames} at {t} s is not before the stop at {stop_at_s} s and its meter window"
            ));
        }
        settling.stage = Some(Stage::Exciting { stop_at_s });
        Ok(settling)
    }

    /// Where a sine-stop case stops its sine, s of the motion's own time
    /// (its start on a fresh loop is loop time 0), and the ramp.
    pub fn sine_stop(&self) -> Option<(f64, f64)> {
        sine_and_stop(&self.spec).map(|(_, _, stop)| (stop, DEFAULT_STOP_RAMP_S))
    }

    fn begin_recording(&mut self, stop_at_s: f64) -> Result<(), String> {
        let detector = SettlingDetector::new(stop_at_s, self.spec.band).map_err(|e| e.to_string())?;
        // Only without control and on the true relative tip: a sensor reading
        // through the Pi chain clips at full scale and vanishes in the dead
        // zone, which would bend the envelope. Only peaks well above the band.
        let decay = if self.spec.kp == 0.0 && self.spec.signal == Signal::RelativeTip {
            let b = self.spec.band;
            Some(Box::new((PeakTracker::new(2.0 * b, b).map_err(|e| e.to_string())?, DecayFit::new())))
        } else {
            None
        };
        self.stage = Some(Stage::Recording { stop_at_s, detector, decay });
        Ok(())
    }
}

/// Whether the rest of a record can no longer change its result
/// ([`SettlingSpec::end_when_settled`]), at `frame` of the recording: the
/// actuators have had 0 V since the arming and keep it (Kp 0), the signal
/// is inside the band early enough for the whole record to end with it
/// inside for the margin, and the plant's energy keeps it inside. The
/// result is then what the whole record gives: the same last entry, inside
/// at the end for at least the margin, the same peaks (each closed when the
/// signal fell inside), the same actuator use (0 V throughout).
fn settled_for_good(
    spec: &SettlingSpec,
    actuators: &ActuatorUse,
    detector: &SettlingDetector,
    frame: &Frame,
    ctx: &LoopContext<'_>,
) -> bool {
    spec.end_when_settled
        && spec.kp == 0.0
        && frame.kp == 0.0
        // The P law (the headless case sets the flag only for a P profile):
        // an observer's fall-back could still come later.
        && frame.law == LawStatus::P
        && spec.signal == Signal::RelativeTip
        && actuators.peak_v == 0.0
        && frame.actuator_v == [0.0; 2]
        // The whole record would end inside for its margin (a tick of slack
        // for the rounding of the end's time).
        && detector.settling_time().is_some_and(|t| t + spec.min_inside_s + ctx.period_s() <= spec.record_s)
        && ctx.relative_tip_bound_at_rest_m().is_some_and(|bound| bound < spec.band)
}

/// Ticks kept in hand below the last tick the cases are proven to share
/// ([`shared_excitation_ticks`]). The proof re-derives, from the stop times,
/// three thresholds that other code evaluates on its own terms: the sine's
/// test of whether a period is still before its stop (`excitation::sine`),
/// and the procedure's tests of when to start feeding its meter and when to
/// arm ([`Settling`]'s `on_frame`). They are computed here with the same
/// expressions, but a few ticks of margin keep the fork point safe if one of
/// them is ever rewritten in a way that moves it by a rounding, at the cost
/// of four ticks of each case simulated again; the forks check the bench's
/// and the procedure's own conditions exactly ([`crate::bench::sim::SimBench::restopped`],
/// [`Settling::after_shared_excitation`]).
pub const SHARED_EXCITATION_MARGIN_TICKS: u64 = 4;

/// The largest `k` for which `holds(1..=k)` all hold, for a predicate that
/// holds up to some `k` and not after, starting the search at `estimate`.
fn last_tick_where(estimate: f64, holds: impl Fn(u64) -> bool) -> u64 {
    let mut k = if estimate.is_finite() { estimate.clamp(0.0, 1e15) as u64 } else { 0 };
    while k > 0 && !holds(k) {
        k -= 1;
    }
    while holds(k + 1) {
        k += 1;
    }
    k
}

/// The sine a sine-stop settling case drives, and its stop (motion time, s).
fn sine_and_stop(spec: &SettlingSpec) -> Option<(f64, f64, f64)> {
    match spec.start {
        SettlingStart::StopSine { frequency_hz, amplitude_m, excite_s, stop_phase_rad } => {
            Some((frequency_hz, amplitude_m, stop_time(frequency_hz, excite_s, stop_phase_rad)))
        }
        SettlingStart::Transient { .. } => None,
    }
}

/// The last frame `k` of a sine-stop settling case started on a fresh loop
/// (loop time 0) whose frames `1..=k` the procedure and the bench spend
/// waiting: frame `k` (at `k·T`) is before the meter's window
/// (`counts_from_s`) and before the arming condition, and the bench's
/// latest grid instant after it, `2k·T/2`, is before the stop.
fn waiting_frames(stop_s: f64, frequency_hz: f64, period_s: f64) -> u64 {
    // `Settling::on_frame`'s thresholds, as it computes them (`t0 = 0`).
    let stop_at_s = 0.0 + stop_s;
    let counts_from_s = stop_at_s - 1.0 / frequency_hz - 2.0 * period_s;
    let frame_s = |k: u64| k as f64 * period_s;
    let waiting = last_tick_where(counts_from_s / period_s, |k| {
        frame_s(k) <= counts_from_s && frame_s(k) + 0.5 * period_s < stop_at_s
    });
    // `SimBench::step` of frame k walks `period_on_grid(k − 1, T/2)`, whose
    // later instant is `(2(k − 1) + 2)·T/2`: the sine rotates while it is before the stop.
    let h = 0.5 * period_s;
    let rotating = last_tick_where(stop_s / period_s, |k| ((2 * (k - 1) + 2) as f64 * h) < stop_s);
    waiting.min(rotating)
}

/// The last tick `F` up to which every case of `specs` — sine-stop settling
/// cases run on the same bench, each on a fresh loop of period `period_s` —
/// computes exactly the same thing, so that one run of the first `F`
/// ticks can be forked into all of them ([`SharedExcitation`]). `None`
/// when they do not qualify: fewer than two cases, a transient start, a
/// different sine (frequency or amplitude) or signal, a gain the controller
/// refuses, or no tick to share.
///
/// Why the cases agree up to `F`: they set their own gain, disarm, and start
/// the same sine with its own stop (`on_start`). While disarmed the
/// controller commands 0 V whatever the gain (only `Frame::kp` differs, which
/// nothing reads before the stop), the chain sees the same plant (its noise
/// generator included), and a stopped sine evaluates exactly what the
/// unstopped one does before its stop. The procedure only waits: no meter
/// sample before `counts_from_s`, no actuator use while disarmed, no arming
/// before the stop. So `F` is the least over the cases of their last such
/// frame ([`waiting_frames`]), less [`SHARED_EXCITATION_MARGIN_TICKS`]. The
/// band, the record length, the margin inside and the actuator limit are
/// used only from the stop on, so they may differ; so may `excite_s` and the
/// stop phase, which only move the stop.
pub fn shared_excitation_ticks(specs: &[&SettlingSpec], period_s: f64) -> Option<u64> {
    if specs.len() < 2 || !(period_s.is_finite() && period_s > 0.0) {
        return None;
    }
    let (f0, a0, _) = sine_and_stop(specs[0])?;
    let mut shared = u64::MAX;
    for spec in specs {
        let (f, a, stop_s) = sine_and_stop(spec)?;
        let same =
            f.to_bits() == f0.to_bits() && a.to_bits() == a0.to_bits() && spec.signal == specs[0].signal;
        let valid = crate::control::Controller::new(spec.kp, 0.0).is_ok()
            && stop_s.is_finite()
            && stop_s > 0.0
            && Sine::new(f, a).and_then(|s| s.stopping_at(stop_s, DEFAULT_STOP_RAMP_S)).is_ok()
            && (1.0 / f).is_finite();
        if !(same && valid) {
            return None;
        }
        shared = shared.min(waiting_frames(stop_s, f, period_s));
    }
    shared.checked_sub(SHARED_EXCITATION_MARGIN_TICKS).filter(|&f| f >= 1)
}

/// The excitation a family of sine-stop settling cases shares
/// ([`shared_excitation_ticks`]), as a procedure: its `on_start` does to the
/// loop what theirs does (the gain of the first case set, disarmed, the sine
/// started, but without a stop: each case's fork puts its own in,
/// [`crate::control::ControlLoop::fork_restopped`]), and its frames check
/// what theirs check before the stop (the signal is observable). It never
/// finishes: run its [`Self::ticks`] with
/// [`crate::control::ControlLoop::start_procedure`], fork the loop for each
/// case, and resume each case's [`Settling::after_shared_excitation`].
#[derive(Debug, Clone)]
pub struct SharedExcitation {
    kp: f64,
    frequency_hz: f64,
    amplitude_m: f64,
    signal: Signal,
    ticks: u64,
    name: String,
}

impl SharedExcitation {
    /// The shared excitation of `specs`, or `None` when they share none.
    pub fn new(specs: &[&SettlingSpec], period_s: f64) -> Option<Self> {
        let ticks = shared_excitation_ticks(specs, period_s)?;
        let (frequency_hz, amplitude_m, _) = sine_and_stop(specs[0])?;
        Some(Self {
            kp: specs[0].kp,
            frequency_hz,
            amplitude_m,
            signal: specs[0].signal,
            ticks,
            name: format!("shared excitation of {} settling runs", specs.len()),
        })
    }

    /// The ticks the cases share.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }
}

impl Procedure for SharedExcitation {
    fn name(&self) -> &str {
        &self.name
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        // `Settling::on_start` with a `StopSine`, in the same order.
        if let Err(e) = ctx.set_kp(self.kp) {
            return ProcedureStatus::Failed(e.to_string());
        }
        let started =
            Sine::new(self.frequency_hz, self.amplitude_m).map_err(|e| e.to_string()).and_then(|m| {
                ctx.disarm().and_then(|()| ctx.start_base_motion(Box::new(m))).map_err(|e| e.to_string())
            });
        match started {
            Ok(()) => ProcedureStatus::Running,
            Err(e) => ProcedureStatus::Failed(e),
        }
    }

    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        if self.signal.value(frame).is_none() {
            return ProcedureStatus::Failed(unobservable(self.signal, &ctx.bench_description()));
        }
        ProcedureStatus::Running
    }
}

/// The first instant at or after `excite_s` where `sin(2π f t)` has phase `phase`.
pub fn stop_time(frequency_hz: f64, excite_s: f64, phase_rad: f64) -> f64 {
    let cycles = phase_rad.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
    let n = (excite_s * frequency_hz - cycles).ceil().max(0.0);
    (n + cycles) / frequency_hz
}

impl Procedure for Settling {
    fn name(&self) -> &str {
        &self.name
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        if let Err(e) = ctx.set_kp(self.spec.kp) {
            return ProcedureStatus::Failed(e.to_string());
        }
        let t0 = ctx.time_s();
        let started = match &mut self.spec.start {
            SettlingStart::StopSine { frequency_hz, amplitude_m, excite_s, stop_phase_rad } => {
                let stop = stop_time(*frequency_hz, *excite_s, *stop_phase_rad);
                let motion = Sine::new(*frequency_hz, *amplitude_m)
                    .and_then(|s| s.stopping_at(stop, DEFAULT_STOP_RAMP_S));
                match motion {
                    Ok(m) => ctx
                        .disarm()
                        .and_then(|()| ctx.start_base_motion(Box::new(m)))
                        .map(|()| Stage::Exciting { stop_at_s: t0 + stop }),
                    Err(e) => return ProcedureStatus::Failed(e.to_string()),
                }
            }
            SettlingStart::Transient { motion } => {
                let Some(motion) = motion.take() else {
                    return ProcedureStatus::Failed("settling procedure started twice".into());
                };
                let Some(end) = motion.duration_s() else {
                    return ProcedureStatus::Failed(
                        "a transient settling motion must end by itself (it has no duration)".into(),
                    );
                };
                ctx.arm();
                ctx.start_base_motion(motion).map(|()| Stage::Exciting { stop_at_s: t0 + end })
            }
        };
        match started {
            Ok(stage) => {
                self.stage = Some(stage);
                ProcedureStatus::Running
            }
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }

    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let Some(value) = self.spec.signal.value(frame) else {
            return ProcedureStatus::Failed(unobservable(self.spec.signal, &ctx.bench_description()));
        };
        if frame.armed {
            self.actuators.push(frame, self.spec.limit_v);
            if self.fell_back_at_s.is_none() && frame.law.fell_back() {
                self.fell_back_at_s = Some(frame.time_s);
            }
        }
        match &mut self.stage {
            None => ProcedureStatus::Failed("settling procedure was not started".into()),
            Some(Stage::Exciting { stop_at_s }) => {
                let stop_at_s = *stop_at_s;
                // The amplitude at the stop is the meter's max and min over
                // its window before the last sample of this stage (at or after
                // stop − T/2): earlier samples would only be evicted again.
                let counts_from_s = stop_at_s - self.before_stop_window_s - 2.0 * ctx.period_s();
                if frame.time_s > counts_from_s {
                    if let Some(x) = signed(self.spec.signal, frame) {
                        self.before_stop.push(frame.time_s, x);
                    }
                }
                // The stop falls inside the period that ends at this sample.
                if frame.time_s + 0.5 * ctx.period_s() >= stop_at_s {
                    ctx.arm();
                    if let Err(e) = self.begin_recording(stop_at_s) {
                        return ProcedureStatus::Failed(e);
                    }
                }
                ProcedureStatus::Running
            }
            Some(Stage::Recording { stop_at_s, detector, decay }) => {
                detector.push(frame.time_s, value);
                if let (Some(d), Some(x)) = (decay.as_deref_mut(), signed(self.spec.signal, frame)) {
                    let (tracker, fit) = d;
                    if let Some(peak) = tracker.push(frame.time_s, x) {
                        fit.push(peak);
                    }
                }
                // Before the record's end, only a run settled for good ends (early).
                let ended_early = frame.time_s < *stop_at_s + self.spec.record_s;
                if ended_early && !settled_for_good(&self.spec, &self.actuators, detector, frame, ctx) {
                    return ProcedureStatus::Running;
                }
                let result = SettlingResult {
                    kp: self.spec.kp,
                    stop_phase_rad: match self.spec.start {
                        SettlingStart::StopSine { stop_phase_rad, .. } => Some(stop_phase_rad),
                        SettlingStart::Transient { .. } => None,
                    },
                    stop_time_s: *stop_at_s,
                    // Ended early, the margin is the whole record's: proven, not yet seen.
                    settling_time_s: if ended_early {
                        detector.settling_time()
                    } else {
                        detector.settling_time_with_margin(self.spec.min_inside_s)
                    },
                    amplitude_at_stop: self.before_stop.half_peak_to_peak(),
                    free_decay_damping_ratio: decay
                        .as_ref()
                        .and_then(|d| d.1.result().ok())
                        .map(|r| r.damping_ratio_from_spacing()),
                    actuators: self.actuators.summary(),
                    fell_back_s: self.fell_back_at_s.map(|t| t - *stop_at_s),
                };
                match serde_json::to_value(result) {
                    Ok(v) => ProcedureStatus::Done(v),
                    Err(e) => ProcedureStatus::Failed(e.to_string()),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine_spec(kp: f64, frequency_hz: f64, amplitude_m: f64, excite_s: f64, phase: f64) -> SettlingSpec {
        SettlingSpec {
            kp,
            signal: Signal::RelativeTip,
            band: 1e-3,
            record_s: 1.0,
            min_inside_s: 0.25,
            limit_v: 350.0,
            start: SettlingStart::StopSine { frequency_hz, amplitude_m, excite_s, stop_phase_rad: phase },
            end_when_settled: false,
        }
    }

    #[test]
    fn the_fork_point_by_hand() {
        // Numbers exact in binary: 4 Hz (a period of 0.25 s), 1024 Hz
        // (T = 2⁻¹⁰ s), excite 2 s. Phase 0 stops at ⌈8⌉ = 8 cycles, 2 s;
        // phase π at ⌈7.5⌉ + 0.5 = 8.5 cycles, 2.125 s. Phase 0's meter
        // counts after 2 − 0.25 − 2/1024 = 1790/1024 s: frames 1..=1790 wait
        // (frame 1790 is at the threshold, `>` counts only after it). The
        // sine would rotate up to frame 2047 (2k/2048 < 2). F = 1790 − 4.
        let (a, b) =
            (sine_spec(0.0, 4.0, 1e-4, 2.0, 0.0), sine_spec(520.0, 4.0, 1e-4, 2.0, std::f64::consts::PI));
        let period_s = 1.0 / 1024.0;
        assert_eq!(shared_excitation_ticks(&[&a, &b], period_s), Some(1786));
        assert_eq!(shared_excitation_ticks(&[&b, &a], period_s), Some(1786), "order does not matter");
        // Phase π alone (with a copy): 2.125 − 0.25 − 2/1024 = 1918/1024 s.
        let b2 = sine_spec(40.0, 4.0, 1e-4, 2.0, std::f64::consts::PI);
        assert_eq!(shared_excitation_ticks(&[&b, &b2], period_s), Some(1914));
        // What only matters after the stop may differ: band, record, limit.
        let c = SettlingSpec {
            band: 5.0,
            record_s: 9.0,
            min_inside_s: 1.0,
            limit_v: 10.0,
            ..sine_spec(1.0, 4.0, 1e-4, 2.0, 0.0)
        };
        assert_eq!(shared_excitation_ticks(&[&a, &b, &c], period_s), Some(1786));
        let shared = SharedExcitation::new(&[&a, &b], period_s).expect("shares");
        assert_eq!(shared.ticks(), 1786);
        // The procedure after F frames, and refused one frame past the wait.
        let after =
            |frames| Settling::after_shared_excitation(sine_spec(0.0, 4.0, 1e-4, 2.0, 0.0), period_s, frames);
        assert!(after(1790).is_ok());
        assert!(after(1791).is_err());
        assert_eq!(after(1786).expect("waiting").sine_stop(), Some((2.0, DEFAULT_STOP_RAMP_S)));
    }

    #[test]
    fn cases_that_do_not_share() {
        let period_s = 1.0 / 1024.0;
        let a = sine_spec(0.0, 4.0, 1e-4, 2.0, 0.0);
        let one = |s: SettlingSpec| shared_excitation_ticks(&[&a, &s], period_s);
        assert_eq!(shared_excitation_ticks(&[&a], period_s), None, "one case");
        assert_eq!(shared_excitation_ticks(&[], period_s), None, "none");
        assert_eq!(one(sine_spec(0.0, 4.5, 1e-4, 2.0, 0.0)), None, "another frequency");
        assert_eq!(one(sine_spec(0.0, 4.0, 2e-4, 2.0, 0.0)), None, "another amplitude");
        assert_eq!(
            one(SettlingSpec { signal: Signal::SensorVoltage, ..sine_spec(0.0, 4.0, 1e-4, 2.0, 0.0) }),
            None
        );
        assert_eq!(one(sine_spec(-1.0, 4.0, 1e-4, 2.0, 0.0)), None, "a gain the controller refuses");
        assert_eq!(one(sine_spec(f64::NAN, 4.0, 1e-4, 2.0, 0.0)), None);
        let transient = SettlingSpec {
            start: SettlingStart::Transient { motion: None },
            ..sine_spec(0.0, 4.0, 1e-4, 2.0, 0.0)
        };
        assert_eq!(one(transient), None, "a transient start");
        // Stop at 0.25 s, the meter counts from before the first frame.
        let short = sine_spec(0.0, 4.0, 1e-4, 0.1, 0.0);
        assert_eq!(shared_excitation_ticks(&[&short, &a], period_s), None, "nothing to share");
        // Stop at 0.5 s: the meter counts after 0.25 − 2/1024 s, frames 1..=254
        // wait: 250 to share.
        let half = sine_spec(0.0, 4.0, 1e-4, 0.3, 0.0);
        assert_eq!(shared_excitation_ticks(&[&half, &a], period_s), Some(250));
        assert_eq!(shared_excitation_ticks(&[&a, &a], 0.0), None, "no period");
        assert!(Settling::after_shared_excitation(sine_spec(0.0, 4.0, 1e-4, 0.1, 0.0), period_s, 1).is_err());
    }

    #[test]
    fn stop_time_lands_on_the_phase_after_the_excitation() {
        // 3.59 Hz, 40 s: 143.6 cycles. Phase 0 → cycle 144 → 144/3.59 = 40.1114 s;
        // phase π → 143.5 cycles is before 40 s, so 144.5/3.59 = 40.2507 s.
        assert!((stop_time(3.59, 40.0, 0.0) - 144.0 / 3.59).abs() < 1e-12);
        assert!((stop_time(3.59, 40.0, std::f64::consts::PI) - 144.5 / 3.59).abs() < 1e-12);
        assert!((stop_time(2.0, 1.0, 0.0) - 1.0).abs() < 1e-12);
    }
}
