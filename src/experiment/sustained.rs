//! Percentage decrease with the excitation kept on (paper Figs 7 and 13).
//!
//! The base motion runs throughout with the controller armed from the start;
//! after `excite_s` for the transient the steady amplitude is the peak of the
//! signal over `record_s`. The plan runs Kp = 0 as the reference and reports
//! `100·(1 − controlled/uncontrolled)` ([`crate::measure::percent_decrease`]).
//!
//! Beside the requested signal the procedure keeps what tells whether that
//! number can be trusted: the peak sensor reading and whether it sat at the
//! chain's full scale (a clipped reading is not the vibration's amplitude),
//! and, on a simulated bench, the peak of the true `|tip − base|`, on which
//! the decrease can be taken instead when the reading clips.

use serde::{Deserialize, Serialize};

use super::{unobservable, ActuatorUse, Signal};
use crate::bench::BaseMotion;
use crate::control::{Frame, LoopContext, Procedure, ProcedureStatus};

pub struct SustainedSpec {
    pub kp: f64,
    pub signal: Signal,
    pub motion: Box<dyn BaseMotion>,
    /// Transient before the measurement window, s.
    pub excite_s: f64,
    pub record_s: f64,
    pub limit_v: f64,
    /// Full scale of the sensor reading, V ([`super::reading_full_scale_v`]).
    pub reading_full_scale_v: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SustainedResult {
    pub kp: f64,
    /// Peak of the signal over the window (m or V).
    pub amplitude: f64,
    /// Peak of the larger sensor reading over the window, V (0 while the
    /// Pi's diode dead zone passes nothing).
    #[serde(default)]
    pub reading_peak_v: f64,
    /// The reading sat at the chain's full scale in the window.
    #[serde(default)]
    pub reading_clipped: bool,
    /// Peak of the true `|tip − base|` over the window, m (simulated benches).
    #[serde(default)]
    pub relative_tip_peak_m: Option<f64>,
    pub actuators: ActuatorUse,
    /// The observer law: loop time at which it was first seen fallen back
    /// to P (its readings disagreed with its model), s; absent when it did
    /// not (or the law is P).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fell_back_at_s: Option<f64>,
}

pub struct Sustained {
    kp: f64,
    signal: Signal,
    motion: Option<Box<dyn BaseMotion>>,
    excite_s: f64,
    record_s: f64,
    limit_v: f64,
    full_scale_v: Option<f64>,
    window_from_s: f64,
    peak: f64,
    reading_peak: f64,
    clipped: bool,
    tip_peak: Option<f64>,
    actuators: ActuatorUse,
    fell_back_at_s: Option<f64>,
    name: String,
}

impl Sustained {
    pub fn new(spec: SustainedSpec) -> Self {
        Self {
            name: format!("sustained at Kp {}", spec.kp),
            kp: spec.kp,
            signal: spec.signal,
            motion: Some(spec.motion),
            excite_s: spec.excite_s,
            record_s: spec.record_s,
            limit_v: spec.limit_v,
            full_scale_v: spec.reading_full_scale_v,
            window_from_s: f64::INFINITY,
            peak: 0.0,
            reading_peak: 0.0,
            clipped: false,
            tip_peak: None,
            actuators: ActuatorUse::default(),
            fell_back_at_s: None,
        }
    }
}

impl Procedure for Sustained {
    fn name(&self) -> &str {
        &self.name
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let Some(motion) = self.motion.take() else {
            return ProcedureStatus::Failed("sustained procedure started twice".into());
        };
        if let Err(e) = ctx.set_kp(self.kp) {
            return ProcedureStatus::Failed(e.to_string());
        }
        self.window_from_s = ctx.time_s() + self.excite_s;
        ctx.arm();
        match ctx.start_base_motion(motion) {
            Ok(()) => ProcedureStatus::Running,
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }

    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let Some(value) = self.signal.value(frame) else {
            return ProcedureStatus::Failed(unobservable(self.signal, &ctx.bench_description()));
        };
        if self.fell_back_at_s.is_none() && frame.law.fell_back() {
            self.fell_back_at_s = Some(frame.time_s);
        }
        if frame.time_s < self.window_from_s {
            return ProcedureStatus::Running;
        }
        self.actuators.push(frame, self.limit_v);
        self.peak = self.peak.max(value);
        if let Some(reading) = Signal::SensorVoltage.value(frame) {
            self.reading_peak = self.reading_peak.max(reading);
        }
        if let Some(fs) = self.full_scale_v {
            self.clipped |= super::at_full_scale(frame, fs);
        }
        if let Some(tip) = Signal::RelativeTip.value(frame) {
            self.tip_peak = Some(self.tip_peak.unwrap_or(0.0).max(tip));
        }
        if frame.time_s < self.window_from_s + self.record_s {
            return ProcedureStatus::Running;
        }
        let result = SustainedResult {
            kp: self.kp,
            amplitude: self.peak,
            reading_peak_v: self.reading_peak,
            reading_clipped: self.clipped,
            relative_tip_peak_m: self.tip_peak,
            actuators: self.actuators.summary(),
            fell_back_at_s: self.fell_back_at_s,
        };
        match serde_json::to_value(result) {
            Ok(v) => ProcedureStatus::Done(v),
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }
}
