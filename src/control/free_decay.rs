//! A simple procedure: record a free decay for a given time and estimate the
//! damping from its positive peaks (logarithmic decrement by least squares:
//! `ln Aᵢ = ln A₀ − σ tᵢ`, `ω_d = 2π/mean peak spacing`, `ζ = σ/√(σ² + ω_d²)`).
//!
//! At its start it stops the base motion (a dead stop on the simulated
//! bench) and sets the gain and arming it was built with. The signal is the
//! relative tip `tip − base` from the bench's truth (simulation), or sensor
//! channel 0 as the controller saw it (any bench). Peaks are refined with a
//! parabola through the three samples around each local maximum.

use serde::Serialize;

use super::messages::Frame;
use super::procedure::{LoopContext, Procedure, ProcedureStatus};

/// Which signal's peaks are tracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DecaySignal {
    /// `truth.tip_m − truth.base_m`, m (simulated benches only).
    RelativeTip,
    /// `sensor_v[0]` after the chain, V.
    SensorVoltage,
}

/// The result, also returned as JSON by the procedure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FreeDecayResult {
    pub signal: DecaySignal,
    pub duration_s: f64,
    pub samples: u64,
    pub kp: f64,
    pub armed: bool,
    /// Peak times, s after the procedure's start, and values.
    pub peak_times_s: Vec<f64>,
    pub peak_values: Vec<f64>,
    /// Fitted `σ` (1/s), damped frequency (Hz) and ζ; `None` with fewer than 3 peaks.
    pub decay_rate_per_s: Option<f64>,
    pub damped_frequency_hz: Option<f64>,
    pub damping_ratio: Option<f64>,
}

/// Most peaks kept: a 10 Hz mode for 10 minutes.
const MAX_PEAKS: usize = 6000;

#[derive(Debug, Clone)]
pub struct FreeDecay {
    duration_s: f64,
    kp: Option<f64>,
    armed: bool,
    signal: DecaySignal,
    skip_s: f64,
    start_s: f64,
    samples: u64,
    window: [f64; 3],
    peak_times_s: Vec<f64>,
    peak_values: Vec<f64>,
}

impl FreeDecay {
    /// Record `duration_s` of relative-tip decay, disarmed, at the loop's gain.
    pub fn new(duration_s: f64) -> Self {
        Self {
            duration_s,
            kp: None,
            armed: false,
            signal: DecaySignal::RelativeTip,
            skip_s: 0.0,
            start_s: 0.0,
            samples: 0,
            window: [f64::NAN; 3],
            peak_times_s: Vec::new(),
            peak_values: Vec::new(),
        }
    }

    /// Decay with the controller armed at `kp`.
    pub fn armed_at(mut self, kp: f64) -> Self {
        self.kp = Some(kp);
        self.armed = true;
        self
    }

    pub fn signal(mut self, signal: DecaySignal) -> Self {
        self.signal = signal;
        self
    }

    /// Ignore peaks in the first `skip_s` (e.g. the sensor's own transient).
    pub fn skip_s(mut self, skip_s: f64) -> Self {
        self.skip_s = skip_s;
        self
    }

    fn result(&self, kp: f64) -> FreeDecayResult {
        let (mut sigma, mut fd, mut zeta) = (None, None, None);
        let n = self.peak_values.len();
        if n >= 3 && self.peak_values.iter().all(|&v| v > 0.0) {
            let t = &self.peak_times_s;
            let y: Vec<f64> = self.peak_values.iter().map(|v| v.ln()).collect();
            let (tm, ym) = (t.iter().sum::<f64>() / n as f64, y.iter().sum::<f64>() / n as f64);
            let sxy: f64 = t.iter().zip(&y).map(|(a, b)| (a - tm) * (b - ym)).sum();
            let sxx: f64 = t.iter().map(|a| (a - tm) * (a - tm)).sum();
            let s = -sxy / sxx;
            let wd = std::f64::consts::TAU * (n - 1) as f64 / (t[n - 1] - t[0]);
            sigma = Some(s);
            fd = Some(wd / std::f64::consts::TAU);
            zeta = Some(s / (s * s + wd * wd).sqrt());
        }
        FreeDecayResult {
            signal: self.signal,
            duration_s: self.duration_s,
            samples: self.samples,
            kp,
            armed: self.armed,
            peak_times_s: self.peak_times_s.clone(),
            peak_values: self.peak_values.clone(),
            decay_rate_per_s: sigma,
            damped_frequency_hz: fd,
            damping_ratio: zeta,
        }
    }
}

impl Procedure for FreeDecay {
    fn name(&self) -> &str {
        "free_decay"
    }

    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return ProcedureStatus::Failed(format!("duration {} s must be > 0", self.duration_s));
        }
        if let Err(e) = ctx.stop_base_motion() {
            return ProcedureStatus::Failed(format!("cannot stop the base motion: {e}"));
        }
        if let Some(kp) = self.kp {
            if let Err(e) = ctx.set_kp(kp) {
                return ProcedureStatus::Failed(e.to_string());
            }
        }
        if self.armed {
            ctx.arm();
        } else if let Err(e) = ctx.disarm() {
            return ProcedureStatus::Failed(format!("cannot disarm: {e}"));
        }
        self.start_s = ctx.time_s();
        ProcedureStatus::Running
    }

    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        let value = match self.signal {
            DecaySignal::RelativeTip => match frame.truth {
                Some(t) => t.tip_m - t.base_m,
                None => {
                    return ProcedureStatus::Failed(
                        "the relative tip needs a simulated bench: use DecaySignal::SensorVoltage".into(),
                    )
                }
            },
            DecaySignal::SensorVoltage => frame.sensor_v[0],
        };
        self.samples += 1;
        let t = frame.time_s - self.start_s;
        self.window = [self.window[1], self.window[2], value];
        let [y0, y1, y2] = self.window;
        let t1 = t - ctx.period_s();
        if y1 > y0 && y1 >= y2 && y1 > 0.0 && t1 >= self.skip_s && self.peak_values.len() < MAX_PEAKS {
            let curv = y0 - 2.0 * y1 + y2;
            let delta = if curv < 0.0 { 0.5 * (y0 - y2) / curv } else { 0.0 };
            self.peak_times_s.push(t1 + delta * ctx.period_s());
            self.peak_values.push(y1 - 0.25 * (y0 - y2) * delta);
        }
        if t >= self.duration_s - 0.5 * ctx.period_s() {
            return match serde_json::to_value(self.result(frame.kp)) {
                Ok(v) => ProcedureStatus::Done(v),
                Err(e) => ProcedureStatus::Failed(format!("result does not serialise: {e}")),
            };
        }
        ProcedureStatus::Running
    }

    fn time_limit_s(&self) -> Option<f64> {
        Some(self.duration_s + 1.0)
    }
}
