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
use crate::control::{Frame, LoopContext, Procedure, ProcedureStatus};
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
            spec,
        })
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
                if frame.time_s < *stop_at_s + self.spec.record_s {
                    return ProcedureStatus::Running;
                }
                let result = SettlingResult {
                    kp: self.spec.kp,
                    stop_phase_rad: match self.spec.start {
                        SettlingStart::StopSine { stop_phase_rad, .. } => Some(stop_phase_rad),
                        SettlingStart::Transient { .. } => None,
                    },
                    stop_time_s: *stop_at_s,
                    settling_time_s: detector.settling_time_with_margin(self.spec.min_inside_s),
                    amplitude_at_stop: self.before_stop.half_peak_to_peak(),
                    free_decay_damping_ratio: decay
                        .as_ref()
                        .and_then(|d| d.1.result().ok())
                        .map(|r| r.damping_ratio_from_spacing()),
                    actuators: self.actuators.summary(),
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
    use super::stop_time;

    #[test]
    fn stop_time_lands_on_the_phase_after_the_excitation() {
        // 3.59 Hz, 40 s: 143.6 cycles. Phase 0 → cycle 144 → 144/3.59 = 40.1114 s;
        // phase π → 143.5 cycles is before 40 s, so 144.5/3.59 = 40.2507 s.
        assert!((stop_time(3.59, 40.0, 0.0) - 144.0 / 3.59).abs() < 1e-12);
        assert!((stop_time(3.59, 40.0, std::f64::consts::PI) - 144.5 / 3.59).abs() < 1e-12);
        assert!((stop_time(2.0, 1.0, 0.0) - 1.0).abs() < 1e-12);
    }
}
