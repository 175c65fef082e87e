//! Percentage decrease with the excitation kept on (paper Figs 7 and 13).
//!
//! The base motion runs throughout with the controller armed from the start;
//! after `excite_s` for the transient the steady amplitude is the peak of the
//! signal over `record_s`. The plan runs Kp = 0 as the reference and reports
//! `100·(1 − controlled/uncontrolled)` ([`crate::measure::percent_decrease`]).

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
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SustainedResult {
    pub kp: f64,
    /// Peak of the signal over the window (m or V).
    pub amplitude: f64,
    pub actuators: ActuatorUse,
}

pub struct Sustained {
    kp: f64,
    signal: Signal,
    motion: Option<Box<dyn BaseMotion>>,
    excite_s: f64,
    record_s: f64,
    limit_v: f64,
    window_from_s: f64,
    peak: f64,
    actuators: ActuatorUse,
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
            window_from_s: f64::INFINITY,
            peak: 0.0,
            actuators: ActuatorUse::default(),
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
        if frame.time_s < self.window_from_s {
            return ProcedureStatus::Running;
        }
        self.actuators.push(frame, self.limit_v);
        self.peak = self.peak.max(value);
        if frame.time_s < self.window_from_s + self.record_s {
            return ProcedureStatus::Running;
        }
        let result =
            SustainedResult { kp: self.kp, amplitude: self.peak, actuators: self.actuators.summary() };
        match serde_json::to_value(result) {
            Ok(v) => ProcedureStatus::Done(v),
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }
}
