//! Small statistics for the measurements.
//!
//! [`SpreadStats`] summarises a handful of repeated results — typically the
//! settling times of several stop phases. Model notes §4 explain why one run is
//! not enough: once the Pi chain acts as a relay, the settling time after a
//! stop is discontinuous in the phase at which the excitation stopped, so the
//! paper-comparable number is the mean over phases, reported with its spread.
//!
//! [`CompensatedSum`] is Neumaier's variant of Kahan summation. The online
//! accumulators (sine fit, decay fit, sliding amplitude) add up to millions of
//! terms over a long headless run; compensation keeps the sums accurate to
//! about one rounding error instead of one per thousand terms.

use serde::Serialize;

use super::MeasureError;

/// A running sum with Neumaier compensation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CompensatedSum {
    sum: f64,
    compensation: f64,
}

impl CompensatedSum {
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        // Whichever operand is larger lost the low bits of the other.
        if self.sum.abs() >= x.abs() {
            self.compensation += (self.sum - t) + x;
        } else {
            self.compensation += (x - t) + self.sum;
        }
        self.sum = t;
    }

    pub fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

/// Count, mean, sample standard deviation, extremes and median of a set of
/// repeated results.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpreadStats {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (divisor `n − 1`); 0 when `n = 1`, where no
    /// spread can be estimated (look at `n`).
    pub std: f64,
    pub min: f64,
    pub max: f64,
    /// Middle value; the mean of the two middle values when `n` is even.
    pub median: f64,
}

impl SpreadStats {
    /// Summarises `values`. Fails on an empty slice or a non-finite value (a
    /// phase that did not settle has no time: count it separately rather than
    /// pass a NaN or an infinity here).
    pub fn from_values(values: &[f64]) -> Result<Self, MeasureError> {
        if values.is_empty() {
            return Err(MeasureError::TooFewSamples { what: "spread statistics", needed: 1, got: 0 });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(MeasureError::NonFinite { what: "spread statistics", index });
        }
        // Welford's update: stable even when the spread is tiny next to the mean.
        let mut mean = 0.0;
        let mut m2 = 0.0;
        for (k, &v) in values.iter().enumerate() {
            let delta = v - mean;
            mean += delta / (k + 1) as f64;
            m2 += delta * (v - mean);
        }
        let n = values.len();
        let std = if n > 1 { (m2 / (n - 1) as f64).sqrt() } else { 0.0 };
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
        Ok(Self { n, mean, std, min: sorted[0], max: sorted[n - 1], median })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensated_sum_keeps_small_terms_next_to_a_large_one() {
        // 1e16 + 1 + 1 + … : plain f64 addition drops every 1 (spacing of f64 at
        // 1e16 is 2); the compensated sum keeps them all.
        let mut s = CompensatedSum::default();
        s.add(1e16);
        for _ in 0..1000 {
            s.add(1.0);
        }
        s.add(-1e16);
        assert_eq!(s.value(), 1000.0);
    }

    #[test]
    fn single_value_has_zero_spread() {
        let s = SpreadStats::from_values(&[2.3]).expect("one value");
        assert_eq!((s.n, s.mean, s.std, s.min, s.max, s.median), (1, 2.3, 0.0, 2.3, 2.3, 2.3));
    }

    #[test]
    fn rejects_empty_and_non_finite() {
        assert!(matches!(SpreadStats::from_values(&[]), Err(MeasureError::TooFewSamples { .. })));
        assert!(matches!(
            SpreadStats::from_values(&[1.0, f64::NAN]),
            Err(MeasureError::NonFinite { index: 1, .. })
        ));
    }
}
