//! What the model predicts at a gain, shown before the gain is applied:
//! whether the sampled loop (one-sample delay, the profile's modes) is
//! stable there ([`SampledLoop::stability_limit`], the limit `avc-tui model`
//! reports), where the actuators saturate, and from which gain they work
//! like a relay.
//!
//! Saturation. Each actuator gets `clamp(Kp·v, 0, limit)`, so at gain `Kp`
//! it sits at its limit whenever the reading exceeds `limit / Kp`. The
//! chain cannot read a voltage between 0 and its smallest non-zero reading
//! `v_min` (the Pi chain's diode drop plus one ADC step; the dSPACE
//! converter's step), so from `Kp ≥ limit / v_min` every reading the
//! controller sees drives its actuator to the limit: the loop is a relay.
//! For a sine excitation the linear sampled loop gives the steady sensor
//! amplitude `A = |v/Y| · Y`; the fraction of each cycle one actuator spends
//! at its limit is then `½ − asin(limit/(Kp·A))/π` (the time a sine spends
//! above a threshold). Past saturation the linear amplitude is only an
//! estimate: the loop damps less than the linear model assumes.

use crate::bench::chain::{Conversion, SignalChain};
use crate::control::{Observer, ObserverLoop};
use crate::model::report::STABILITY_SEARCH_KP;
use crate::model::sampled::{SampledError, SampledLoop};
use crate::model::ModalModel;

/// The model's view of the loop, built once per run.
#[derive(Debug, Clone)]
pub struct Predictor {
    sampled: SampledLoop,
    stability_limit: Option<f64>,
    /// The observer law's loop and its stability limit, when the run offers that law.
    observer: Option<(ObserverLoop, Option<f64>)>,
    /// Predictions are the observer law's (else P's).
    observer_law: bool,
    limit_v: f64,
    smallest_reading_v: Option<f64>,
    /// The modes' natural frequencies, Hz (the FRF panel's range).
    mode_hz: Vec<f64>,
    sample_rate_hz: f64,
}

/// Prediction for a sine excitation at the gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationPrediction {
    pub frequency_hz: f64,
    pub amplitude_m: f64,
    /// Steady sensor amplitude of the linear sampled loop, V.
    pub sensor_amplitude_v: f64,
    /// `Kp × sensor amplitude`, before the clamp, V.
    pub actuator_peak_v: f64,
    /// Fraction of each cycle one actuator sits at its limit (0..0.5).
    pub at_limit_fraction: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    pub kp: f64,
    /// Smallest unstable gain, if below the search bound.
    pub stability_limit: Option<f64>,
    pub stable: bool,
    /// Largest |z| of the closed-loop poles at this gain (NaN if it could not be computed).
    pub spectral_radius: f64,
    /// Readings above this saturate an actuator at this gain, V (∞ at Kp 0).
    pub saturates_above_v: f64,
    /// The gain from which every non-zero reading saturates (None for an ideal chain).
    pub relay_from_kp: Option<f64>,
    pub smallest_reading_v: Option<f64>,
    pub excitation: Option<ExcitationPrediction>,
}

impl Prediction {
    pub fn relay_like(&self) -> bool {
        self.relay_from_kp.is_some_and(|k| self.kp >= k)
    }
}

impl Predictor {
    pub fn new(
        model: &ModalModel,
        sample_rate_hz: f64,
        chain: &SignalChain,
        limit_v: f64,
    ) -> Result<Self, SampledError> {
        let sampled = SampledLoop::new(model, 1.0 / sample_rate_hz)?;
        let stability_limit = sampled.stability_limit(STABILITY_SEARCH_KP)?;
        let smallest_reading_v = match chain.conversion() {
            Conversion::Rpi(c) => Some(c.smallest_reading_v()),
            Conversion::Dspace(c) => Some(c.lsb_v()),
            Conversion::Ideal { .. } => None,
        };
        let mode_hz = model.modes.iter().map(|m| m.frequency_hz).collect();
        Ok(Self {
            sampled,
            stability_limit,
            observer: None,
            observer_law: false,
            limit_v,
            smallest_reading_v,
            mode_hz,
            sample_rate_hz,
        })
    }

    /// The same, offering the observer law's predictions too (its loop where
    /// it is linear: [`ObserverLoop`]), P's still the ones given until
    /// [`Self::set_observer_law`].
    pub fn with_observer(mut self, model: &ModalModel, observer: &Observer) -> Result<Self, SampledError> {
        let l = ObserverLoop::new(model, observer, 1.0 / self.sample_rate_hz)?;
        let limit = l.stability_limit(STABILITY_SEARCH_KP)?;
        self.observer = Some((l, limit));
        Ok(self)
    }

    /// Predict for the observer law (`true`, if offered) or P. Returns the law now predicted for.
    pub fn set_observer_law(&mut self, on: bool) -> bool {
        self.observer_law = on && self.observer.is_some();
        self.observer_law
    }

    /// The predictions are the observer law's.
    pub fn observer_law(&self) -> bool {
        self.observer_law
    }

    fn observer_loop(&self) -> Option<&(ObserverLoop, Option<f64>)> {
        self.observer.as_ref().filter(|_| self.observer_law)
    }

    /// The sampled loop's steady response at `kp` and `frequency_hz` (one-sample
    /// delay), for the law predicted for.
    pub fn response(&self, kp: f64, frequency_hz: f64) -> crate::model::frf::Response {
        match self.observer_loop() {
            Some((l, _)) => l.response(kp, frequency_hz),
            None => self.sampled.response(kp, frequency_hz),
        }
    }

    fn spectral_radius(&self, kp: f64) -> Result<f64, SampledError> {
        match self.observer_loop() {
            Some((l, _)) => l.spectral_radius(kp),
            None => self.sampled.spectral_radius(kp),
        }
    }

    /// The FRF panel's frequency range, Hz: a decade-ish around the modes, below Nyquist.
    pub fn frequency_range(&self) -> (f64, f64) {
        let lo = self.mode_hz.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = self.mode_hz.iter().copied().fold(0.0, f64::max);
        let lo = if lo.is_finite() { 0.3 * lo } else { 0.1 };
        let hi = (2.0 * hi).min(0.45 * self.sample_rate_hz).max(lo * 10.0);
        (lo, hi)
    }

    /// The smallest unstable gain of the law predicted for.
    pub fn stability_limit(&self) -> Option<f64> {
        self.observer_loop().map_or(self.stability_limit, |(_, limit)| *limit)
    }

    /// The prediction at `kp`, with a sine of `excitation` (Hz, m) if given.
    pub fn predict(&self, kp: f64, excitation: Option<(f64, f64)>) -> Prediction {
        let stability_limit = self.stability_limit();
        let stable = stability_limit.is_none_or(|limit| kp < limit);
        let spectral_radius = self.spectral_radius(kp).unwrap_or(f64::NAN);
        let saturates_above_v = if kp > 0.0 { self.limit_v / kp } else { f64::INFINITY };
        let relay_from_kp = self.smallest_reading_v.filter(|v| *v > 0.0).map(|v| self.limit_v / v);
        let excitation = excitation.filter(|_| stable).map(|(frequency_hz, amplitude_m)| {
            let r = self.response(kp, frequency_hz);
            let sensor_amplitude_v = r.sensor_volts_per_m.norm() * amplitude_m;
            let actuator_peak_v = kp * sensor_amplitude_v;
            let at_limit_fraction = if actuator_peak_v > self.limit_v {
                0.5 - (self.limit_v / actuator_peak_v).asin() / std::f64::consts::PI
            } else {
                0.0
            };
            ExcitationPrediction {
                frequency_hz,
                amplitude_m,
                sensor_amplitude_v,
                actuator_peak_v,
                at_limit_fraction,
            }
        });
        Prediction {
            kp,
            stability_limit,
            stable,
            spectral_radius,
            saturates_above_v,
            relay_from_kp,
            smallest_reading_v: self.smallest_reading_v,
            excitation,
        }
    }
}
