//! A serialisable summary of a model: its modes, the analytical closed-loop
//! FRF at a few gains (continuous, Eq 18 generalised to N modes, and sampled at
//! the control rate with the one-sample delay) and the sampled loop's
//! stability. `avc-tui model` prints it; headless runs embed it in
//! `summary.json` and overlay its curves on the measured ones.

use num_complex::Complex64;
use serde::Serialize;

use super::frf::{continuous_response_weighted, phase_deg, ContinuousLoop, Lambda};
use super::sampled::{continuous_closed_loop_poles, equivalent_continuous_pole, SampledError, SampledLoop};
use super::{CalibrationReport, ModalModel, Mode};

/// One analytical FRF point. Magnitudes are absolute values of the complex
/// ratios; phases in degrees. Per metre of base displacement.
///
/// A loop that is unstable at the row's gain has no steady-state response:
/// its values are the formal transfer function, not what a bench would show
/// (it diverges). `continuous_stable` and `sampled_stable` say which.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfRow {
    pub frequency_hz: f64,
    pub kp: f64,
    /// |tip/base| of the continuous loop (Fig 8).
    pub tip_over_base: f64,
    pub tip_over_base_phase_deg: f64,
    /// |v/base| of the continuous loop, V/m (Fig 9).
    pub sensor_volts_per_m: f64,
    pub sensor_phase_deg: f64,
    /// The same two magnitudes for the loop sampled at the control rate.
    pub sampled_tip_over_base: f64,
    pub sampled_tip_over_base_phase_deg: f64,
    pub sampled_sensor_volts_per_m: f64,
    pub sampled_sensor_phase_deg: f64,
    /// Every pole of the continuous closed loop in the left half-plane at this gain.
    pub continuous_stable: bool,
    /// The sampled loop's spectral radius below 1 at this gain.
    pub sampled_stable: bool,
    /// |v/base| of Eq 24 generalised to N modes, with the λ weights on RE and
    /// IMG (only when weights are given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weighted_sensor_volts_per_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weighted_sensor_phase_deg: Option<f64>,
}

/// The dominant closed-loop pole of the sampled loop at one gain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoleRow {
    pub kp: f64,
    /// Largest |z| of the closed-loop transition: below 1 is stable.
    pub spectral_radius: f64,
    /// The first mode's closed-loop pole as a continuous equivalent.
    pub first_mode_hz: f64,
    pub first_mode_damping_ratio: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stability {
    pub sample_rate_hz: f64,
    /// Smallest gain at which the sampled loop goes unstable, if below `searched_up_to_kp`.
    pub unstable_from_kp: Option<f64>,
    pub searched_up_to_kp: f64,
    pub poles: Vec<PoleRow>,
}

/// The tip load the modes were solved with (from the profile's link).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TipLoad {
    pub tip_mass_kg: f64,
    /// Rotary inertia of the tip mass, kg·m² (0: a point mass).
    pub tip_inertia_kg_m2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    pub natural_frequency_hz: f64,
    /// Set by callers that know the profile (`avc-tui model`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip: Option<TipLoad>,
    pub sensor_corner_hz: f64,
    pub calibration: CalibrationReport,
    pub modes: Vec<Mode>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub frf: Vec<FrfRow>,
    pub stability: Stability,
}

/// Gains up to which the stability limit is searched.
pub const STABILITY_SEARCH_KP: f64 = 1.0e6;

impl ModelReport {
    /// The report at the given gains and frequencies; `lambda` adds the
    /// sensor response of Eq 24 with those weights.
    pub fn new(
        model: &ModalModel,
        sample_rate_hz: f64,
        kps: &[f64],
        frequencies_hz: &[f64],
        lambda: Option<Lambda>,
    ) -> Result<Self, SampledError> {
        let period_s = 1.0 / sample_rate_hz;
        let continuous = ContinuousLoop::new(model);
        let sampled = SampledLoop::new(model, period_s)?;
        let c = continuous.sweep(kps, frequencies_hz);
        let s = sampled.sweep(kps, frequencies_hz);
        let mut poles = Vec::with_capacity(kps.len());
        let mut stable = Vec::with_capacity(kps.len());
        for &kp in kps {
            let z = sampled.closed_loop_poles(kp)?;
            let spectral_radius = z.iter().map(|p| p.norm()).fold(0.0, f64::max);
            let first = first_mode_pole(&z, model.first().frequency_hz, period_s);
            poles.push(PoleRow {
                kp,
                spectral_radius,
                first_mode_hz: first.map_or(f64::NAN, |p| p.0),
                first_mode_damping_ratio: first.map_or(f64::NAN, |p| p.1),
            });
            let continuous_stable = continuous_closed_loop_poles(model, kp)?.iter().all(|s| s.re < 0.0);
            stable.push((continuous_stable, spectral_radius < 1.0));
        }
        let mut frf = Vec::with_capacity(kps.len() * frequencies_hz.len());
        for ((cg, sg), &(continuous_stable, sampled_stable)) in c.iter().zip(&s).zip(&stable) {
            for (cr, sr) in cg.iter().zip(sg) {
                let weighted = lambda.map(|l| {
                    continuous_response_weighted(model, cr.kp, cr.frequency_hz, l).sensor_volts_per_m
                });
                frf.push(FrfRow {
                    frequency_hz: cr.frequency_hz,
                    kp: cr.kp,
                    tip_over_base: cr.tip_over_base.norm(),
                    tip_over_base_phase_deg: phase_deg(cr.tip_over_base),
                    sensor_volts_per_m: cr.sensor_volts_per_m.norm(),
                    sensor_phase_deg: phase_deg(cr.sensor_volts_per_m),
                    sampled_tip_over_base: sr.tip_over_base.norm(),
                    sampled_tip_over_base_phase_deg: phase_deg(sr.tip_over_base),
                    sampled_sensor_volts_per_m: sr.sensor_volts_per_m.norm(),
                    sampled_sensor_phase_deg: phase_deg(sr.sensor_volts_per_m),
                    continuous_stable,
                    sampled_stable,
                    weighted_sensor_volts_per_m: weighted.map(|w| w.norm()),
                    weighted_sensor_phase_deg: weighted.map(phase_deg),
                });
            }
        }
        Ok(Self {
            natural_frequency_hz: model.first().frequency_hz,
            tip: None,
            sensor_corner_hz: model.sensor_corner_rad_s / (2.0 * std::f64::consts::PI),
            calibration: model.calibration,
            modes: model.modes.clone(),
            frf,
            stability: Stability {
                sample_rate_hz,
                unstable_from_kp: sampled.stability_limit(STABILITY_SEARCH_KP)?,
                searched_up_to_kp: STABILITY_SEARCH_KP,
                poles,
            },
        })
    }
}

/// The oscillatory pole closest in frequency to the open-loop first mode,
/// as (frequency Hz, damping ratio).
fn first_mode_pole(z: &[Complex64], first_hz: f64, period_s: f64) -> Option<(f64, f64)> {
    z.iter()
        .filter(|p| p.im > 0.0)
        .filter_map(|&p| equivalent_continuous_pole(p, period_s))
        .map(|e| (e.natural_frequency_hz, e.damping_ratio))
        .min_by(|a, b| (a.0 - first_hz).abs().total_cmp(&(b.0 - first_hz).abs()))
}
