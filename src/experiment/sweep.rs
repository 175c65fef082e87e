//! The measured FRF from a stepped sine (paper Figs 8, 9 and 16; docs/model.md §5).
//!
//! Step `k` occupies `[k·dwell, (k+1)·dwell)` of the motion's time; its first
//! `settle_s` carry the transient and are discarded, the rest is fitted by
//! least squares at the step frequency ([`crate::measure::FrfFit`]; the two
//! of a step as a [`crate::measure::FrfPair`]): the tip against the base
//! (Fig 8) and the sensor voltage against the base (Figs 9, 16). The sensor voltage is what the controller reads, channel 0 minus
//! channel 1 (each Pi channel carries its own half-wave). The damping comes
//! from the half-power bandwidth of |tip/base|.
//!
//! Adaptive (with [`SweepSpec::refine`]): after the coarse grid the sweep
//! inserts one step at a time where [`super::refine::next_frequency`] asks
//! (around the peak, then bisecting the bracket of each half-power
//! frequency) until the half-power analysis is resolved or the bound on
//! points is reached. Each inserted step is a new motion from rest
//! ([`SweepRefine::step_motion`]) held `dwell_s`, of which the first
//! `settle_s` (the same ≥ 4 τ as the grid's) are discarded before the fit.
//! The result says whether the band was resolved and, if not, why.

use serde::{Deserialize, Serialize};

use super::refine::{insert_sorted, next_frequency, Next};
use super::ActuatorUse;
use crate::bench::BaseMotion;
use crate::control::{Frame, LoopContext, Procedure, ProcedureStatus};
use crate::measure::{half_power, FrfPair, HalfPower, ResponseKind};

/// The motion of one inserted step at a frequency (Hz), starting from rest.
pub type StepMotion = Box<dyn FnMut(f64) -> Result<Box<dyn BaseMotion>, String> + Send>;

/// How an adaptive sweep refines after its coarse grid.
pub struct SweepRefine {
    /// Most points in all, the coarse grid included.
    pub max_points: usize,
    /// Builds the motion of an inserted step: at least `dwell_s` long,
    /// starting at rest (the base may be anywhere: the bench offsets it).
    pub step_motion: StepMotion,
}

pub struct SweepSpec {
    pub kp: f64,
    /// The stepped motion; its step `k` must span `[k·dwell_s, (k+1)·dwell_s)`.
    pub motion: Box<dyn BaseMotion>,
    pub frequencies_hz: Vec<f64>,
    pub dwell_s: f64,
    pub settle_s: f64,
    pub limit_v: f64,
    /// Refine after the grid (`None`: the grid only).
    pub refine: Option<SweepRefine>,
    /// Full scale of the sensor reading, V: a reading there is clipped
    /// ([`super::reading_full_scale_v`]); `None` when the chain has none.
    pub reading_full_scale_v: Option<f64>,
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
    /// Inserted by the refinement (not on the coarse grid).
    #[serde(default)]
    pub refined: bool,
    /// A sensor reading sat at full scale in the fitted window: the
    /// |v/base| of this point is clipped (too low); |tip/base| is unaffected.
    #[serde(default)]
    pub reading_clipped: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    pub kp: f64,
    /// Sorted by frequency.
    pub points: Vec<SweepPoint>,
    /// Half-power analysis of |tip/base|; `None` with the reason if it fails
    /// (a peak at the edge of the range, a flattened peak).
    pub half_power: Option<HalfPower>,
    pub half_power_problem: Option<String>,
    /// f_n from the half-power peak of a base-excited transmissibility.
    pub natural_frequency_hz: Option<f64>,
    /// The peak and both half-power frequencies rest on samples close enough
    /// together ([`super::refine`]'s rules).
    #[serde(default)]
    pub resolved: bool,
    /// Why they do not (out of points, peak at the edge, a crossing outside
    /// the range, ...).
    #[serde(default)]
    pub resolution_problem: Option<String>,
    /// Points the refinement inserted, and the bound it had.
    #[serde(default)]
    pub refined_points: usize,
    #[serde(default)]
    pub max_points: Option<usize>,
    pub actuators: ActuatorUse,
}

/// Which step is running.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Step `k` of the grid motion started at `t0`.
    Grid,
    /// An inserted step at `frequency_hz` whose motion started at `start_s`.
    Inserted { frequency_hz: f64, start_s: f64 },
}

pub struct Sweep {
    spec_kp: f64,
    motion: Option<Box<dyn BaseMotion>>,
    frequencies_hz: Vec<f64>,
    dwell_s: f64,
    settle_s: f64,
    limit_v: f64,
    refine: Option<SweepRefine>,
    full_scale_v: Option<f64>,
    t0: f64,
    step: usize,
    phase: Phase,
    /// The tip and the sensor voltage against the base.
    fits: Option<FrfPair>,
    step_clipped: bool,
    points: Vec<SweepPoint>,
    refined_points: usize,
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
            refine: spec.refine,
            full_scale_v: spec.reading_full_scale_v,
            t0: 0.0,
            step: 0,
            phase: Phase::Grid,
            fits: None,
            step_clipped: false,
            points: Vec::new(),
            refined_points: 0,
            actuators: ActuatorUse::default(),
        }
    }

    /// The points measured so far, sorted by frequency (a live view; the
    /// result holds the same points).
    pub fn points(&self) -> &[SweepPoint] {
        &self.points
    }

    /// The frequency of the step running now, Hz (`None` before the start
    /// and once the grid is past its end while the next step is chosen).
    pub fn measuring_hz(&self) -> Option<f64> {
        match self.phase {
            Phase::Grid => self.frequencies_hz.get(self.step).copied().filter(|_| self.motion.is_none()),
            Phase::Inserted { frequency_hz, .. } => Some(frequency_hz),
        }
    }

    fn close_step(&mut self, refined: bool) -> Result<(), String> {
        let Some([tip, sensor]) = self.fits.take().map(FrfPair::into_fits) else {
            return Err(format!("step {} had no samples after its settle time", self.step));
        };
        let t = tip.point().map_err(|e| e.to_string())?;
        let v = sensor.point().map_err(|e| e.to_string())?;
        let point = SweepPoint {
            frequency_hz: t.frequency_hz,
            tip_over_base: t.ratio.norm(),
            tip_phase_deg: t.ratio.arg().to_degrees(),
            sensor_volts_per_m: v.ratio.norm(),
            sensor_phase_deg: v.ratio.arg().to_degrees(),
            goodness: t.goodness.min(v.goodness),
            refined,
            reading_clipped: std::mem::take(&mut self.step_clipped),
        };
        if !insert_sorted(&mut self.points, point.frequency_hz, point, |p| p.frequency_hz) {
            return Err(format!("a sweep step at {:.6} Hz was measured twice", t.frequency_hz));
        }
        Ok(())
    }

    fn curve(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|p| (p.frequency_hz, p.tip_over_base)).collect()
    }

    /// After a step: the next inserted step, or the result.
    fn next_step(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let next = next_frequency(&self.curve());
        let n = self.points.len();
        let Some(refine) = self.refine.as_mut() else { return self.finish() };
        let Next::Measure { frequency_hz, .. } = next else { return self.finish() };
        if n >= refine.max_points {
            return self.finish();
        }
        let motion = match (refine.step_motion)(frequency_hz) {
            Ok(m) => m,
            Err(e) => return ProcedureStatus::Failed(format!("inserted step at {frequency_hz:.4} Hz: {e}")),
        };
        if let Err(e) = ctx.start_base_motion(motion) {
            return ProcedureStatus::Failed(e.to_string());
        }
        self.refined_points += 1;
        self.phase = Phase::Inserted { frequency_hz, start_s: ctx.time_s() };
        ProcedureStatus::Running
    }

    fn finish(&mut self) -> ProcedureStatus {
        let curve = self.curve();
        let (hp, problem) = match half_power(&curve) {
            Ok(h) => (Some(h), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let max_points = self.refine.as_ref().map(|r| r.max_points);
        let resolution_problem = match next_frequency(&curve) {
            Next::Resolved => None,
            Next::Stuck(why) => Some(why),
            Next::Measure { why, .. } => Some(match max_points {
                Some(n) => format!("not resolved within max_points = {n}: {why}"),
                None => format!("not resolved by the fixed grid: {why}"),
            }),
        };
        let result = SweepResult {
            kp: self.spec_kp,
            natural_frequency_hz: hp.as_ref().map(|h| h.natural_hz(ResponseKind::AbsoluteTransmissibility)),
            half_power: hp,
            half_power_problem: problem,
            resolved: resolution_problem.is_none(),
            resolution_problem,
            refined_points: self.refined_points,
            max_points,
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
        // The motion's time of this sample instant, and the step's frequency.
        let (t, f) = match self.phase {
            Phase::Grid => {
                let t = frame.time_s - self.t0;
                // `as usize` floors here as `floor` would (below 0 both give
                // 0), without the C library's call.
                let step = (t / self.dwell_s) as usize;
                if step > self.step {
                    if let Err(e) = self.close_step(false) {
                        return ProcedureStatus::Failed(e);
                    }
                    self.step = step;
                    if step >= self.frequencies_hz.len() {
                        return self.next_step(ctx);
                    }
                }
                if t - step as f64 * self.dwell_s < self.settle_s {
                    return ProcedureStatus::Running;
                }
                (t, self.frequencies_hz[self.step])
            }
            Phase::Inserted { frequency_hz, start_s } => {
                let t = frame.time_s - start_s;
                if t >= self.dwell_s {
                    if let Err(e) = self.close_step(true) {
                        return ProcedureStatus::Failed(e);
                    }
                    return self.next_step(ctx);
                }
                if t < self.settle_s {
                    return ProcedureStatus::Running;
                }
                (t, frequency_hz)
            }
        };
        if self.fits.is_none() {
            match FrfPair::new(f) {
                Ok(p) => self.fits = Some(p),
                Err(e) => return ProcedureStatus::Failed(e.to_string()),
            }
        }
        if let Some(fs) = self.full_scale_v {
            self.step_clipped |= super::at_full_scale(frame, fs);
        }
        let v = frame.sensor_v[0] - frame.sensor_v[1];
        if let Some(fits) = &mut self.fits {
            fits.push(t, truth.base_m, [truth.tip_m, v]);
        }
        ProcedureStatus::Running
    }
}
