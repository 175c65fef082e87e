//! The measured FRF from a stepped sine (paper Figs 8, 9 and 16; model notes §5).
//!
//! Step `k` occupies `[k·dwell, (k+1)·dwell)` of the motion's time; its first
//! `settle_s` carry the transient and are discarded, the rest is fitted by
//! least squares at the step frequency ([`crate::measure::FrfFit`]): the tip
//! against the base (Fig 8) and the sensor voltage against the base (Figs 9,
//! 16). The sensor voltage is what the controller reads, channel 0 minus
//! channel 1 (each Pi channel carries its own half-wave). The damping comes
//! from the half-power bandwidth of |tip/base|.

use serde::{Deserialize, Serialize};

use super::ActuatorUse;
use crate::bench::BaseMotion;
use crate::control::{Frame, LoopContext, Procedure, ProcedureStatus};
use crate::measure::{half_power, FrfFit, HalfPower, ResponseKind};

pub struct SweepSpec {
    pub kp: f64,
    /// The stepped motion; its step `k` must span `[k·dwell_s, (k+1)·dwell_s)`.
    pub motion: Box<dyn BaseMotion>,
    pub frequencies_hz: Vec<f64>,
    pub dwell_s: f64,
    pub settle_s: f64,
    pub limit_v: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    pub frequency_hz: f64,
    /// |tip/base| and its phase (absolute tip over base displacement).
    pub tip_over_base: f64,
    pub tip_phase_deg: f64,
    /// |v/base|, V/m, and its phase.
    pub sensor_volts_per_m: f64,
    pub sensor_phase_deg: f64,
    /// The lower of the two fits' goodness (fraction of variance explained).
    pub goodness: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    pub kp: f64,
    pub points: Vec<SweepPoint>,
    /// Half-power analysis of |tip/base|; `None` with the reason if it fails
    /// (a peak at the edge of the range, a flattened peak).
    pub half_power: Option<HalfPower>,
    pub half_power_problem: Option<String>,
    /// f_n from the half-power peak of a base-excited transmissibility.
    pub natural_frequency_hz: Option<f64>,
    pub actuators: ActuatorUse,
}

pub struct Sweep {
    spec_kp: f64,
    motion: Option<Box<dyn BaseMotion>>,
    frequencies_hz: Vec<f64>,
    dwell_s: f64,
    settle_s: f64,
    limit_v: f64,
    t0: f64,
    step: usize,
    tip: Option<FrfFit>,
    sensor: Option<FrfFit>,
    points: Vec<SweepPoint>,
    actuators: ActuatorUse,
    name: String,
}

impl Sweep {
    pub fn new(spec: SweepSpec) -> Self {
        Self {
            name: format!("sweep at Kp {}", spec.kp),
            spec_kp: spec.kp,
            motion: Some(spec.motion),
            frequencies_hz: spec.frequencies_hz,
            dwell_s: spec.dwell_s,
            settle_s: spec.settle_s,
            limit_v: spec.limit_v,
            t0: 0.0,
            step: 0,
            tip: None,
            sensor: None,
            points: Vec::new(),
            actuators: ActuatorUse::default(),
        }
    }

    fn close_step(&mut self) -> Result<(), String> {
        let (Some(tip), Some(sensor)) = (self.tip.take(), self.sensor.take()) else {
            return Err(format!("step {} had no samples after its settle time", self.step));
        };
        let t = tip.point().map_err(|e| e.to_string())?;
        let v = sensor.point().map_err(|e| e.to_string())?;
        self.points.push(SweepPoint {
            frequency_hz: t.frequency_hz,
            tip_over_base: t.ratio.norm(),
            tip_phase_deg: t.ratio.arg().to_degrees(),
            sensor_volts_per_m: v.ratio.norm(),
            sensor_phase_deg: v.ratio.arg().to_degrees(),
            goodness: t.goodness.min(v.goodness),
        });
        Ok(())
    }

    fn finish(&mut self) -> ProcedureStatus {
        let curve: Vec<(f64, f64)> = self.points.iter().map(|p| (p.frequency_hz, p.tip_over_base)).collect();
        let (hp, problem) = match half_power(&curve) {
            Ok(h) => (Some(h), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let result = SweepResult {
            kp: self.spec_kp,
            natural_frequency_hz: hp.as_ref().map(|h| h.natural_hz(ResponseKind::AbsoluteTransmissibility)),
            half_power: hp,
            half_power_problem: problem,
            points: std::mem::take(&mut self.points),
            actuators: self.actuators.summary(),
        };
        match serde_json::to_value(result) {
            Ok(v) => ProcedureStatus::Done(v),
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }
}

impl Procedure for Sweep {
    fn name(&self) -> &str {
        &self.name
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let Some(motion) = self.motion.take() else {
            return ProcedureStatus::Failed("sweep started twice".into());
        };
        if self.frequencies_hz.is_empty() {
            return ProcedureStatus::Failed("a sweep needs at least one frequency".into());
        }
        if let Err(e) = ctx.set_kp(self.spec_kp) {
            return ProcedureStatus::Failed(e.to_string());
        }
        self.t0 = ctx.time_s();
        ctx.arm();
        match ctx.start_base_motion(motion) {
            Ok(()) => ProcedureStatus::Running,
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }

    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let Some(truth) = frame.truth else {
            return ProcedureStatus::Failed(format!(
                "{} gives no base and tip displacement: the FRF needs the laser sensors",
                ctx.bench_description()
            ));
        };
        self.actuators.push(frame, self.limit_v);
        // The motion's time of this sample instant.
        let t = frame.time_s - self.t0;
        let step = (t / self.dwell_s).floor() as usize;
        if step > self.step {
            if let Err(e) = self.close_step() {
                return ProcedureStatus::Failed(e);
            }
            self.step = step;
            if step >= self.frequencies_hz.len() {
                return self.finish();
            }
        }
        if t - step as f64 * self.dwell_s < self.settle_s {
            return ProcedureStatus::Running;
        }
        let f = self.frequencies_hz[self.step];
        if self.tip.is_none() {
            match (FrfFit::new(f), FrfFit::new(f)) {
                (Ok(a), Ok(b)) => (self.tip, self.sensor) = (Some(a), Some(b)),
                (Err(e), _) | (_, Err(e)) => return ProcedureStatus::Failed(e.to_string()),
            }
        }
        let v = frame.sensor_v[0] - frame.sensor_v[1];
        if let (Some(tip), Some(sensor)) = (&mut self.tip, &mut self.sensor) {
            tip.push(t, truth.base_m, truth.tip_m);
            sensor.push(t, truth.base_m, v);
        }
        ProcedureStatus::Running
    }
}
