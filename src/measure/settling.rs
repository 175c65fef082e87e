//! Settling time after the excitation stops (paper section 3, Figs 5 and 12).
//!
//! The paper: "the time at which the amplitude of the error between the tip
//! and base displacements was less than 0.00035 m was taken to be the settling
//! time"; on the robot, the time for the sensor voltage to return to zero. Read
//! literally "was less than" would be the first time the signal passes through
//! the band — which an oscillation does at every zero crossing. The meaning is
//! the usual one: the time after which `|value|` stays inside the band, i.e.
//! the last entry into it. That is what [`SettlingDetector`] reports.
//!
//! Inside means `|value| < band` (strict), so a sample exactly on the band
//! counts as outside; a NaN counts as outside (it cannot show the signal
//! settled). The entry instant is interpolated linearly in `|value|` between
//! the last sample outside and the first inside, so the result is not
//! quantised to the sample period.
//!
//! For the Pi chain's sensor voltage, the diode reads exactly 0 V once the
//! vibration is below its dead zone, so a tiny band (say 1 µV) measures
//! "returned to zero" without a tolerance that hides anything.
//!
//! A record that ends soon after the last entry proves little: the signal may
//! have been about to leave again. [`SettlingDetector::settled_for`] says how
//! long it has stayed inside so far; a caller can insist on several periods
//! (see [`SettlingDetector::settling_time_with_margin`]).

use super::{require_positive, MeasureError};

/// Online settling detector. Memory is constant whatever the record length.
#[derive(Debug, Clone, PartialEq)]
pub struct SettlingDetector {
    start_s: f64,
    band: f64,
    /// Last sample at or after the start, `(t, |value|)`.
    last: Option<(f64, f64)>,
    inside: bool,
    /// Absolute time of the last entry into the band; `None` while the signal
    /// has never been outside (or is outside now).
    entered_at: Option<f64>,
}

impl SettlingDetector {
    /// A detector that measures from `start_time_s` (the stop instant, s) with
    /// the band `band` (same unit as the values, > 0). Samples before the start
    /// are ignored.
    pub fn new(start_time_s: f64, band: f64) -> Result<Self, MeasureError> {
        if !start_time_s.is_finite() {
            return Err(MeasureError::InvalidParameter {
                what: "settling start time (s)",
                value: start_time_s,
                expected: "finite",
            });
        }
        require_positive("settling band", band)?;
        Ok(Self { start_s: start_time_s, band, last: None, inside: false, entered_at: None })
    }

    /// Runs a detector over a recorded slice of `(t, value)` samples.
    pub fn over(
        start_time_s: f64,
        band: f64,
        samples: impl IntoIterator<Item = (f64, f64)>,
    ) -> Result<Self, MeasureError> {
        let mut d = Self::new(start_time_s, band)?;
        for (t, v) in samples {
            d.push(t, v);
        }
        Ok(d)
    }

    /// Adds one sample. Times must not decrease.
    pub fn push(&mut self, t: f64, value: f64) {
        if t.is_nan() || t < self.start_s {
            return;
        }
        let a = value.abs();
        let now_inside = a < self.band;
        match self.last {
            None => {
                // The first sample decides the state at the start: inside means
                // "never left" so far.
                self.inside = now_inside;
            }
            Some((t0, a0)) => {
                if now_inside && !self.inside {
                    // a0 ≥ band > a: the crossing lies in [t0, t). A NaN a0 gives
                    // no crossing to interpolate: take the inside sample's time.
                    let frac = (a0 - self.band) / (a0 - a);
                    let entry = if frac.is_finite() { t0 + (t - t0) * frac } else { t };
                    self.entered_at = Some(entry);
                } else if !now_inside {
                    self.entered_at = None;
                }
                self.inside = now_inside;
            }
        }
        self.last = Some((t, a));
    }

    /// Time after the start at which `|value|` entered the band for the last
    /// time (it has stayed inside through the last sample), s. `Some(0.0)` if
    /// it never left; `None` if it is outside at the last sample or no sample
    /// at or after the start has arrived.
    pub fn settling_time(&self) -> Option<f64> {
        if self.last.is_none() || !self.inside {
            return None;
        }
        Some(self.entered_at.map_or(0.0, |e| e - self.start_s))
    }

    /// How long the signal has been inside the band up to the last sample, s;
    /// 0 when it is outside now or nothing has arrived.
    pub fn settled_for(&self) -> f64 {
        match self.last {
            Some((t, _)) if self.inside => t - self.entered_at.unwrap_or(self.start_s),
            _ => 0.0,
        }
    }

    /// The settling time, but only if the signal then stayed inside for at
    /// least `min_inside_s` (e.g. a few periods of the first mode) before the
    /// record ended; `None` for a truncated or unsettled record.
    pub fn settling_time_with_margin(&self, min_inside_s: f64) -> Option<f64> {
        self.settling_time().filter(|_| self.settled_for() >= min_inside_s)
    }

    /// Whether the last sample was inside the band.
    pub fn is_inside(&self) -> bool {
        self.last.is_some() && self.inside
    }

    pub fn start_time_s(&self) -> f64 {
        self.start_s
    }

    pub fn band(&self) -> f64 {
        self.band
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(samples: &[(f64, f64)]) -> SettlingDetector {
        SettlingDetector::over(1.0, 0.5, samples.iter().copied()).expect("valid detector")
    }

    #[test]
    fn never_left_is_zero_and_settled_for_runs_from_start() {
        let d = run(&[(1.0, 0.1), (1.5, -0.2), (3.0, 0.4)]);
        assert_eq!(d.settling_time(), Some(0.0));
        assert_eq!(d.settled_for(), 2.0);
    }

    #[test]
    fn outside_at_the_end_is_none() {
        let d = run(&[(1.0, 2.0), (2.0, 0.1), (3.0, -0.6)]);
        assert_eq!(d.settling_time(), None);
        assert_eq!(d.settled_for(), 0.0);
        assert!(!d.is_inside());
    }

    #[test]
    fn entry_is_interpolated_and_earlier_entries_are_forgotten() {
        // In at ~2.x, out again at 3, last entry between (4, 1.0) and (5, 0.0):
        // |v| = 0.5 halfway, t = 4.5 → 3.5 s after the start at 1.0.
        let d = run(&[(1.0, 2.0), (2.0, 0.1), (3.0, -0.9), (4.0, 1.0), (5.0, 0.0), (6.0, 0.2)]);
        assert_eq!(d.settling_time(), Some(3.5));
        assert_eq!(d.settled_for(), 1.5);
        assert_eq!(d.settling_time_with_margin(1.5), Some(3.5));
        assert_eq!(d.settling_time_with_margin(1.6), None);
    }

    #[test]
    fn samples_before_start_are_ignored_and_band_edge_is_outside() {
        // The pre-start 9.0 does not count; 0.5 on the band is outside, so the
        // entry lies between (2, 0.5) and (3, 0.0): frac = 0 → t = 2.
        let d = run(&[(0.5, 9.0), (1.0, 0.2), (2.0, -0.5), (3.0, 0.0)]);
        assert_eq!(d.settling_time(), Some(1.0));
    }

    #[test]
    fn nan_counts_as_outside() {
        let d = run(&[(1.0, 0.0), (2.0, f64::NAN)]);
        assert_eq!(d.settling_time(), None);
        let d = run(&[(1.0, 0.0), (2.0, f64::NAN), (3.0, 0.0)]);
        assert_eq!(d.settling_time(), Some(2.0));
    }

    #[test]
    fn rejects_bad_band_and_start() {
        assert!(SettlingDetector::new(0.0, 0.0).is_err());
        assert!(SettlingDetector::new(0.0, f64::NAN).is_err());
        assert!(SettlingDetector::new(f64::INFINITY, 1.0).is_err());
        assert!(SettlingDetector::new(0.0, 1.0).expect("valid").settling_time().is_none());
    }
}
