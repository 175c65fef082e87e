//! Steady-state amplitude and the percentage decrease (paper section 3, Figs 7
//! and 13: "the percentage decrease was calculated based on the uncontrolled
//! amplitude of the error").
//!
//! [`AmplitudeMeter`] keeps the samples of a sliding time window and reports
//! two amplitude estimates over it:
//!
//! - half the peak-to-peak, `(max − min)/2`: what one reads off a scope trace.
//!   For a sine sampled at `fs` it is low by at most a factor
//!   `cos(π f / fs)` (6.4e-5 at 3.59 Hz and 1 kHz); noise raises it.
//! - `√2 · RMS` about the window mean: exact for a pure sine over a whole
//!   number of periods, and much less sensitive to noise; over `N` periods
//!   that are not a whole number it is off by at most about `1/(4π N)`
//!   relatively (the mean of `sin²` over `L = 2πN` radians is
//!   `1/2 ± 1/(2L)`).
//!
//! For a clean steady response the two agree; when they do not, harmonics
//! (the Pi chain's relay) or noise are present, which is itself worth
//! reporting.
//!
//! Memory: the window holds `window_s × sample rate` samples and no more; the
//! running maximum and minimum use monotonic queues (O(1) amortised per
//! sample), the running sums are rebuilt from the window each time it has been
//! replaced once, so rounding does not accumulate over a long run.

use std::collections::VecDeque;

use serde::Serialize;

use super::{require_positive, MeasureError};

/// Amplitude estimates over a set of samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AmplitudeSummary {
    /// `(max − min) / 2`.
    pub half_peak_to_peak: f64,
    /// `√2 × RMS(value − mean)`.
    pub rms_amplitude: f64,
    /// Mean of the window (the offset the RMS estimate removes).
    pub mean: f64,
    pub samples: usize,
}

impl AmplitudeSummary {
    /// Amplitude of a recorded slice of values (no time needed: the slice is
    /// the window).
    pub fn from_values(values: &[f64]) -> Result<Self, MeasureError> {
        if values.is_empty() {
            return Err(MeasureError::TooFewSamples { what: "amplitude", needed: 1, got: 0 });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(MeasureError::NonFinite { what: "amplitude", index });
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(Self {
            half_peak_to_peak: 0.5 * (max - min),
            rms_amplitude: (2.0 * var).sqrt(),
            mean,
            samples: values.len(),
        })
    }
}

/// Sliding-window amplitude of an oscillation.
#[derive(Debug, Clone)]
pub struct AmplitudeMeter {
    window_s: f64,
    samples: VecDeque<(f64, f64)>,
    /// Candidates for the maximum: values strictly decreasing front to back.
    max_q: VecDeque<(f64, f64)>,
    /// Candidates for the minimum: values strictly increasing front to back.
    min_q: VecDeque<(f64, f64)>,
    /// Sums of `value − shift` and its square; `shift` is the window mean at
    /// the last rebuild, which keeps the variance free of cancellation.
    shift: f64,
    sum: f64,
    sum_sq: f64,
    evicted_since_rebuild: usize,
    evicted_any: bool,
    skipped_non_finite: u64,
}

impl AmplitudeMeter {
    /// A meter over the last `window_s` seconds (> 0): samples with
    /// `t > t_last − window_s` are kept. Choose a whole number of periods of
    /// the excitation for the RMS estimate.
    pub fn new(window_s: f64) -> Result<Self, MeasureError> {
        require_positive("amplitude window (s)", window_s)?;
        Ok(Self {
            window_s,
            samples: VecDeque::new(),
            max_q: VecDeque::new(),
            min_q: VecDeque::new(),
            shift: 0.0,
            sum: 0.0,
            sum_sq: 0.0,
            evicted_since_rebuild: 0,
            evicted_any: false,
            skipped_non_finite: 0,
        })
    }

    /// Adds one sample. Times must not decrease. A non-finite value is skipped
    /// and counted ([`Self::skipped_non_finite`]) so it cannot poison the
    /// window.
    pub fn push(&mut self, t: f64, value: f64) {
        if !(value.is_finite() && t.is_finite()) {
            self.skipped_non_finite += 1;
            return;
        }
        if self.samples.is_empty() {
            self.shift = value;
        }
        self.samples.push_back((t, value));
        let d = value - self.shift;
        self.sum += d;
        self.sum_sq += d * d;
        while self.max_q.back().is_some_and(|&(_, v)| v <= value) {
            self.max_q.pop_back();
        }
        self.max_q.push_back((t, value));
        while self.min_q.back().is_some_and(|&(_, v)| v >= value) {
            self.min_q.pop_back();
        }
        self.min_q.push_back((t, value));

        let oldest_kept = t - self.window_s;
        while let Some(&(t0, v0)) = self.samples.front() {
            if t0 > oldest_kept {
                break;
            }
            self.samples.pop_front();
            let d = v0 - self.shift;
            self.sum -= d;
            self.sum_sq -= d * d;
            self.evicted_since_rebuild += 1;
            self.evicted_any = true;
        }
        while self.max_q.front().is_some_and(|&(tq, _)| tq <= oldest_kept) {
            self.max_q.pop_front();
        }
        while self.min_q.front().is_some_and(|&(tq, _)| tq <= oldest_kept) {
            self.min_q.pop_front();
        }
        if self.evicted_since_rebuild >= self.samples.len() {
            self.rebuild_sums();
        }
    }

    fn rebuild_sums(&mut self) {
        let n = self.samples.len() as f64;
        self.shift = self.samples.iter().map(|&(_, v)| v).sum::<f64>() / n;
        self.sum = 0.0;
        self.sum_sq = 0.0;
        for &(_, v) in &self.samples {
            let d = v - self.shift;
            self.sum += d;
            self.sum_sq += d * d;
        }
        self.evicted_since_rebuild = 0;
    }

    /// The amplitude estimates over the current window; `None` before the
    /// first sample.
    pub fn summary(&self) -> Option<AmplitudeSummary> {
        let (&(_, max), &(_, min)) = (self.max_q.front()?, self.min_q.front()?);
        let n = self.samples.len() as f64;
        let mean_d = self.sum / n;
        // Clamp: rounding can leave a hair below zero for a constant signal.
        let var = (self.sum_sq / n - mean_d * mean_d).max(0.0);
        Some(AmplitudeSummary {
            half_peak_to_peak: 0.5 * (max - min),
            rms_amplitude: (2.0 * var).sqrt(),
            mean: self.shift + mean_d,
            samples: self.samples.len(),
        })
    }

    /// `(max − min)/2` over the window.
    pub fn half_peak_to_peak(&self) -> Option<f64> {
        self.summary().map(|s| s.half_peak_to_peak)
    }

    /// `√2 × RMS` about the mean over the window.
    pub fn rms_amplitude(&self) -> Option<f64> {
        self.summary().map(|s| s.rms_amplitude)
    }

    /// True once the record is longer than the window (a sample has been
    /// dropped off its far end), so the estimates cover the full window.
    pub fn is_full(&self) -> bool {
        self.evicted_any
    }

    /// Samples held now (bounded by the window times the sample rate).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Non-finite samples skipped so far.
    pub fn skipped_non_finite(&self) -> u64 {
        self.skipped_non_finite
    }
}

/// Percentage decrease of a controlled amplitude against the uncontrolled one:
/// `100 · (1 − controlled / uncontrolled)`. Negative when control made it
/// worse. Both in the same unit.
pub fn percent_decrease(uncontrolled: f64, controlled: f64) -> Result<f64, MeasureError> {
    if uncontrolled == 0.0 {
        return Err(MeasureError::ZeroReference {
            what: "uncontrolled amplitude",
            hint: "measure the Kp = 0 run with the excitation on",
        });
    }
    require_positive("uncontrolled amplitude", uncontrolled)?;
    if !(controlled.is_finite() && controlled >= 0.0) {
        return Err(MeasureError::InvalidParameter {
            what: "controlled amplitude",
            value: controlled,
            expected: "finite and ≥ 0",
        });
    }
    Ok(100.0 * (1.0 - controlled / uncontrolled))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_and_min_follow_the_window() {
        let mut m = AmplitudeMeter::new(2.5).expect("valid window");
        // Window (t − 2.5, t]: at t = 3 it holds t = 1, 2, 3.
        for (t, v) in [(0.0, 10.0), (1.0, -4.0), (2.0, 1.0), (3.0, 2.0)] {
            m.push(t, v);
        }
        let s = m.summary().expect("samples");
        assert_eq!(s.samples, 3);
        assert_eq!(s.half_peak_to_peak, 3.0); // (2 − (−4))/2
        assert!((s.mean - (-1.0 / 3.0)).abs() < 1e-15);
        assert!(m.is_full());
        m.push(4.0, 0.0); // −4 at t = 1 leaves: window {1, 2, 0}
        assert_eq!(m.half_peak_to_peak(), Some(1.0));
    }

    #[test]
    fn rms_amplitude_of_a_square_wave_is_its_height() {
        // ±3 alternating: RMS 3, so √2·RMS = 3√2 while half p-p = 3.
        let vals: Vec<f64> = (0..100).map(|k| if k % 2 == 0 { 3.0 } else { -3.0 }).collect();
        let s = AmplitudeSummary::from_values(&vals).expect("values");
        assert!((s.rms_amplitude - 3.0 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.half_peak_to_peak, 3.0);
    }

    #[test]
    fn non_finite_samples_are_skipped_and_counted() {
        let mut m = AmplitudeMeter::new(10.0).expect("valid window");
        m.push(0.0, 1.0);
        m.push(1.0, f64::NAN);
        m.push(2.0, -1.0);
        assert_eq!(m.skipped_non_finite(), 1);
        assert_eq!(m.half_peak_to_peak(), Some(1.0));
        assert!(AmplitudeSummary::from_values(&[1.0, f64::INFINITY]).is_err());
    }

    #[test]
    fn percent_decrease_rejects_bad_references() {
        assert!(matches!(percent_decrease(0.0, 1.0), Err(MeasureError::ZeroReference { .. })));
        assert!(percent_decrease(-1.0, 1.0).is_err());
        assert!(percent_decrease(1.0, f64::NAN).is_err());
        // Control made it worse: 1 → 1.5 is −50 %.
        assert!((percent_decrease(1.0, 1.5).expect("valid") + 50.0).abs() < 1e-12);
    }
}
