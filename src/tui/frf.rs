//! The FRF panel's curves: the model's closed-loop response of the sampled
//! loop (one-sample delay, the profile's modes; what the stability limit and
//! the predictions come from) at the selected gain and at Kp 0, on a
//! logarithmic frequency grid, for the law the run uses (P's loop, or the
//! observer law's where it is linear: `control::ObserverLoop`). Recomputed
//! only when the selected gain or the law changes.

use super::predict::Predictor;
use crate::model::frf::{log_grid, unwrapped_phase_deg};

/// Points of each curve.
pub const FRF_POINTS: usize = 200;

/// One gain's curves, on the grid of [`FrfCurves::frequencies_hz`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Curve {
    /// |tip / base|, dB.
    pub tip_db: Vec<f64>,
    /// ∠ tip / base, degrees (unwrapped).
    pub tip_phase_deg: Vec<f64>,
    /// |sensor / base|, dB re 1 V/m.
    pub sensor_db: Vec<f64>,
    pub sensor_phase_deg: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FrfCurves {
    pub kp: f64,
    /// The gain is below the stability limit (else the curve is no steady state).
    pub stable: bool,
    pub stability_limit: Option<f64>,
    pub frequencies_hz: Vec<f64>,
    pub at_kp: Curve,
    /// Kp 0, the faint reference.
    pub open: Curve,
}

fn db(x: f64) -> f64 {
    20.0 * x.max(1e-300).log10()
}

fn curve(p: &Predictor, kp: f64, f: &[f64]) -> Curve {
    let r: Vec<_> = f.iter().map(|&f| p.response(kp, f)).collect();
    let tip: Vec<_> = r.iter().map(|r| r.tip_over_base).collect();
    let v: Vec<_> = r.iter().map(|r| r.sensor_volts_per_m).collect();
    Curve {
        tip_db: tip.iter().map(|c| db(c.norm())).collect(),
        tip_phase_deg: unwrapped_phase_deg(&tip),
        sensor_db: v.iter().map(|c| db(c.norm())).collect(),
        sensor_phase_deg: unwrapped_phase_deg(&v),
    }
}

impl FrfCurves {
    pub fn new(p: &Predictor, kp: f64) -> Self {
        let (lo, hi) = p.frequency_range();
        let frequencies_hz = log_grid(lo, hi, FRF_POINTS).unwrap_or_default();
        let at_kp = curve(p, kp, &frequencies_hz);
        let open = if kp == 0.0 { at_kp.clone() } else { curve(p, 0.0, &frequencies_hz) };
        let stability_limit = p.stability_limit();
        Self {
            kp,
            stable: stability_limit.is_none_or(|l| kp < l),
            stability_limit,
            frequencies_hz,
            at_kp,
            open,
        }
    }

    /// Everything again, for the law the predictor now predicts for (its
    /// stability limit and curves; Kp 0 is the open loop either way).
    pub fn rebuild(&mut self, p: &Predictor, kp: f64) {
        *self = Self::new(p, kp);
    }

    /// The curves at a new gain, keeping the Kp 0 reference and the grid.
    pub fn retarget(&mut self, p: &Predictor, kp: f64) {
        self.at_kp = curve(p, kp, &self.frequencies_hz);
        self.kp = kp;
        self.stable = self.stability_limit.is_none_or(|l| kp < l);
    }
}
