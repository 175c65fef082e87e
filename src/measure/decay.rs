//! Damping from a free decay: positive peaks, the logarithmic decrement and a
//! least-squares fit of the envelope. Used to identify ζ of the first mode
//! from the uncontrolled settling record (profile `calibration.damping`), and
//! to cross-check the half-power estimate.
//!
//! For `x = A e^{−σt} sin(ω_d t + θ)` with `σ = ζ ωₙ`, `ω_d = ωₙ √(1 − ζ²)`,
//! successive positive peaks are exactly one damped period `T_d = 2π/ω_d`
//! apart and their ratio is exactly `e^{σ T_d}` (the peaks sit where
//! `tan(ω_d t + θ) = ω_d/σ`, the same phase every cycle). Hence
//!
//! ```text
//! δ = ln(x₀ / x_n) / n = σ T_d = 2πζ / √(1 − ζ²)   ⇒   ζ = δ / √(4π² + δ²)
//! ```
//!
//! exactly, not only for small ζ. The least-squares line through
//! `(t_k, ln x_k)` has slope `−σ`; with the natural frequency known,
//! `ζ = σ / ωₙ`, or with only the peak spacing, `ζ = σ / √(ω_d² + σ²)`.
//! The fit uses every peak, so it is less sensitive to noise on the first and
//! last than δ from two peaks.
//!
//! [`PeakTracker`] finds one peak per positive excursion with hysteresis: a
//! region opens when the value rises above `arm_level` and closes when it
//! falls below `rearm_level`; the largest sample of the region, refined by the
//! parabola through it and its two neighbours, is the peak. Noise smaller than
//! the hysteresis cannot split a cycle into two peaks. For a zero-mean decay
//! use levels `±h`; for the Pi chain's half-wave sensor reading (0 below the
//! dead zone) use e.g. `(h, h/2)`.

use serde::Serialize;

use super::stats::CompensatedSum;
use super::{parabola_vertex, require_positive, MeasureError};

/// A refined peak.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    pub time_s: f64,
    pub value: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    before: Option<(f64, f64)>,
    at: (f64, f64),
    after: Option<(f64, f64)>,
}

impl Candidate {
    fn refined(&self) -> Peak {
        let vertex = match (self.before, self.after) {
            (Some(b), Some(a)) => parabola_vertex(b, self.at, a),
            _ => None,
        };
        let (time_s, value) = vertex.unwrap_or(self.at);
        Peak { time_s, value }
    }
}

/// Online detector of positive peaks. Constant memory: peaks are handed back
/// from [`PeakTracker::push`] as they complete.
#[derive(Debug, Clone, PartialEq)]
pub struct PeakTracker {
    arm_level: f64,
    rearm_level: f64,
    prev: Option<(f64, f64)>,
    region: Option<Candidate>,
}

impl PeakTracker {
    /// `arm_level > rearm_level`, both finite.
    pub fn new(arm_level: f64, rearm_level: f64) -> Result<Self, MeasureError> {
        if !(arm_level.is_finite() && rearm_level.is_finite() && arm_level > rearm_level) {
            return Err(MeasureError::InvalidParameter {
                what: "peak tracker arm level",
                value: arm_level,
                expected: "finite and above the rearm level",
            });
        }
        Ok(Self { arm_level, rearm_level, prev: None, region: None })
    }

    /// Levels `+hysteresis` and `−hysteresis`, for a zero-mean oscillation.
    pub fn symmetric(hysteresis: f64) -> Result<Self, MeasureError> {
        require_positive("peak tracker hysteresis", hysteresis)?;
        Self::new(hysteresis, -hysteresis)
    }

    /// Adds a sample; returns a peak when its region has just closed. A
    /// non-finite sample breaks the neighbour chain (no refinement across it)
    /// and is otherwise ignored.
    pub fn push(&mut self, t: f64, x: f64) -> Option<Peak> {
        if !(t.is_finite() && x.is_finite()) {
            self.prev = None;
            return None;
        }
        let mut done = None;
        match &mut self.region {
            Some(c) => {
                if x > c.at.1 {
                    *c = Candidate { before: self.prev, at: (t, x), after: None };
                } else if c.after.is_none() {
                    c.after = Some((t, x));
                }
                if x < self.rearm_level {
                    done = Some(c.refined());
                    self.region = None;
                }
            }
            None if x > self.arm_level => {
                self.region = Some(Candidate { before: self.prev, at: (t, x), after: None });
            }
            None => {}
        }
        self.prev = Some((t, x));
        done
    }

    /// Every peak of a recorded slice.
    pub fn peaks_in(
        arm_level: f64,
        rearm_level: f64,
        samples: impl IntoIterator<Item = (f64, f64)>,
    ) -> Result<Vec<Peak>, MeasureError> {
        let mut tracker = Self::new(arm_level, rearm_level)?;
        Ok(samples.into_iter().filter_map(|(t, x)| tracker.push(t, x)).collect())
    }
}

/// The logarithmic decrement over a run of successive peaks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LogDecrement {
    /// δ = ln(x₀ / x_n) / n.
    pub decrement: f64,
    /// ζ = δ / √(4π² + δ²).
    pub damping_ratio: f64,
    /// n: the number of periods between the first and last peak.
    pub cycles: usize,
}

/// Logarithmic decrement from successive positive peak heights (one per
/// period, none missing), first to last.
pub fn log_decrement(peaks: &[f64]) -> Result<LogDecrement, MeasureError> {
    const WHAT: &str = "logarithmic decrement";
    if peaks.len() < 2 {
        return Err(MeasureError::TooFewSamples { what: WHAT, needed: 2, got: peaks.len() });
    }
    if let Some(index) = peaks.iter().position(|p| !p.is_finite()) {
        return Err(MeasureError::NonFinite { what: WHAT, index });
    }
    if let Some(&bad) = peaks.iter().find(|&&p| p <= 0.0) {
        return Err(MeasureError::InvalidParameter {
            what: "decay peak height",
            value: bad,
            expected: "> 0 (positive peaks only)",
        });
    }
    let cycles = peaks.len() - 1;
    let decrement = (peaks[0] / peaks[cycles]).ln() / cycles as f64;
    let two_pi = 2.0 * std::f64::consts::PI;
    let damping_ratio = decrement / (two_pi * two_pi + decrement * decrement).sqrt();
    Ok(LogDecrement { decrement, damping_ratio, cycles })
}

/// Least-squares envelope of a decay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DecayRate {
    /// σ = ζ ωₙ, 1/s: positive for a decay.
    pub rate_per_s: f64,
    /// Envelope at the first peak's time from the fit.
    pub initial_amplitude: f64,
    /// Mean spacing of the peaks, as a frequency, Hz: ω_d/2π if none was missed.
    pub damped_frequency_hz: f64,
    /// R² of the straight line through `ln(peak)` against time.
    pub r_squared: f64,
    pub peaks: usize,
}

impl DecayRate {
    /// ζ = σ / ωₙ with the natural frequency known (e.g. from the FRF).
    pub fn damping_ratio(&self, natural_frequency_hz: f64) -> f64 {
        self.rate_per_s / (2.0 * std::f64::consts::PI * natural_frequency_hz)
    }

    /// ζ = σ / √(ω_d² + σ²), with ω_d from the peak spacing alone.
    pub fn damping_ratio_from_spacing(&self) -> f64 {
        let wd = 2.0 * std::f64::consts::PI * self.damped_frequency_hz;
        self.rate_per_s / wd.hypot(self.rate_per_s)
    }
}

/// Online least-squares fit of `ln(peak)` against time. Constant memory.
#[derive(Debug, Clone, Default)]
pub struct DecayFit {
    /// Times are taken relative to the first peak so that Σt² does not lose
    /// digits when the decay starts minutes into a run.
    t0: Option<f64>,
    last_tau: f64,
    n: usize,
    st: CompensatedSum,
    stt: CompensatedSum,
    sy: CompensatedSum,
    sty: CompensatedSum,
    syy: CompensatedSum,
    skipped: u64,
}

impl DecayFit {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a peak. A peak that is not finite and positive is skipped and
    /// counted ([`Self::skipped`]): its logarithm does not exist.
    pub fn push(&mut self, peak: Peak) {
        if !(peak.time_s.is_finite() && peak.value.is_finite() && peak.value > 0.0) {
            self.skipped += 1;
            return;
        }
        let t0 = *self.t0.get_or_insert(peak.time_s);
        let tau = peak.time_s - t0;
        let y = peak.value.ln();
        self.n += 1;
        self.last_tau = tau;
        self.st.add(tau);
        self.stt.add(tau * tau);
        self.sy.add(y);
        self.sty.add(tau * y);
        self.syy.add(y * y);
    }

    /// Fits a recorded list of peaks.
    pub fn over(peaks: &[Peak]) -> Result<DecayRate, MeasureError> {
        let mut fit = Self::new();
        peaks.iter().for_each(|&p| fit.push(p));
        fit.result()
    }

    pub fn result(&self) -> Result<DecayRate, MeasureError> {
        if self.n < 2 {
            return Err(MeasureError::TooFewSamples { what: "decay fit", needed: 2, got: self.n });
        }
        let n = self.n as f64;
        let (st, stt, sy, sty, syy) =
            (self.st.value(), self.stt.value(), self.sy.value(), self.sty.value(), self.syy.value());
        let sxx = stt - st * st / n;
        if sxx.is_nan() || sxx <= 0.0 {
            return Err(MeasureError::InvalidParameter {
                what: "decay fit time span (s)",
                value: self.last_tau,
                expected: "> 0: the peaks must be at different times",
            });
        }
        let sxy = sty - st * sy / n;
        let syy_c = syy - sy * sy / n;
        let slope = sxy / sxx;
        let intercept = (sy - slope * st) / n;
        let r_squared = if syy_c > 0.0 { (sxy * sxy / (sxx * syy_c)).min(1.0) } else { 1.0 };
        Ok(DecayRate {
            rate_per_s: -slope,
            initial_amplitude: intercept.exp(),
            damped_frequency_hz: (n - 1.0) / self.last_tau,
            r_squared,
            peaks: self.n,
        })
    }

    pub fn peaks(&self) -> usize {
        self.n
    }

    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_peak_per_excursion_despite_ripple() {
        // Excursion 1: 0.5, 2.0, 1.8, 2.2 (ripple), 1.0, −0.5 closes it.
        // Excursion 2: 3.0 then −1.0. Hysteresis ±0.4.
        let xs = [0.0, 0.5, 2.0, 1.8, 2.2, 1.0, -0.5, 0.2, 3.0, -1.0, 0.0];
        let peaks = PeakTracker::peaks_in(0.4, -0.4, xs.iter().enumerate().map(|(k, &x)| (k as f64, x)))
            .expect("valid levels");
        assert_eq!(peaks.len(), 2);
        // Parabola through (3, 1.8), (4, 2.2), (5, 1.0): a = ((−1.2) − 0.4)/2 = −0.8,
        // slope at 4: b = 0.4 + (−0.8)(1) = −0.4, dx = −b/(2a) = −0.25,
        // peak 2.2 + (−0.4)(−0.25) + (−0.8)(0.0625) = 2.25 at t = 3.75.
        assert!((peaks[0].time_s - 3.75).abs() < 1e-12 && (peaks[0].value - 2.25).abs() < 1e-12);
        // (7, 0.2), (8, 3.0), (9, −1.0): a = (−4 − 2.8)/2 = −3.4, b = 2.8 − 3.4 = −0.6,
        // dx = −0.6/6.8 = −0.0882353, value 3 + 0.6·0.0882353 − 3.4·0.0077855 = 3.0264706.
        assert!((peaks[1].time_s - (8.0 - 0.6 / 6.8)).abs() < 1e-12);
        assert!((peaks[1].value - (3.0 + 0.36 / 13.6)).abs() < 1e-12);
    }

    #[test]
    fn log_decrement_of_halving_peaks() {
        // Peaks halve every cycle: δ = ln 2 = 0.693147, ζ = δ/√(4π² + δ²)
        // = 0.693147/√(39.478418 + 0.480453) = 0.693147/6.321303 = 0.109652.
        let d = log_decrement(&[8.0, 4.0, 2.0, 1.0]).expect("valid");
        assert_eq!(d.cycles, 3);
        assert!((d.decrement - 2f64.ln()).abs() < 1e-15);
        assert!((d.damping_ratio - 0.109_652).abs() < 1e-6, "{d:?}");
        assert!(log_decrement(&[1.0]).is_err());
        assert!(log_decrement(&[1.0, -0.5]).is_err());
    }

    #[test]
    fn decay_fit_of_an_exact_exponential() {
        // ln x = ln 5 − 0.3 t at t = 10, 10.5, …: slope −0.3, spacing 0.5 s → 2 Hz.
        let peaks: Vec<Peak> = (0..12)
            .map(|k| 10.0 + 0.5 * f64::from(k))
            .map(|t| Peak { time_s: t, value: 5.0 * (-0.3 * (t - 10.0)).exp() })
            .collect();
        let r = DecayFit::over(&peaks).expect("fit");
        assert!((r.rate_per_s - 0.3).abs() < 1e-12);
        assert!((r.initial_amplitude - 5.0).abs() < 1e-12);
        assert!((r.damped_frequency_hz - 2.0).abs() < 1e-12);
        assert!((r.r_squared - 1.0).abs() < 1e-12);
        assert!(DecayFit::over(&peaks[..1]).is_err());
    }
}
