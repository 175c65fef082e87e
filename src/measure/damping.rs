//! Damping ratio from a measured frequency response by the half-power
//! bandwidth (the paper, text under Eq 8: ζₙ "is obtained experimentally from
//! the frequency response function using the half-power bandwidth method";
//! used on the swept-sine FRFs of Figs 8, 9 and 16).
//!
//! ```text
//! ζ = (f₂ − f₁) / (2 f_peak),   |H(f₁)| = |H(f₂)| = |H|_peak / √2
//! ```
//!
//! Peak refinement: a parabola through the largest sample and its two
//! neighbours, fitted to `1/|H|²` against `f`. For a single mode `1/|H|²` is
//! exactly quadratic in `f²` (receptance: `(1 − r²)² + (2ζr)²`), so it is
//! very nearly a parabola in `f` over three samples, even when they span the
//! whole peak. A parabola on the magnitude in dB, tried first, underestimates
//! the peak of a sharp resonance (0.35 % at ζ = 0.006 with 500 points over
//! 1.5–6.75 Hz), which lowers the −3 dB level, widens the bandwidth and put ζ
//! 0.63 % high; on `1/|H|²` the same case comes out 0.11 % low.
//!
//! Crossings: linear interpolation of the magnitude in dB between the samples
//! either side of the −3.01 dB level. The log-magnitude of a resonance has
//! its inflection point at the half-power frequencies (`d²/dx² ln(1/(1+x²)) = 0`
//! at `x = ±1`), so a chord in dB is accurate there to third order.
//!
//! Resolution: the method needs a few samples across the bandwidth
//! `2 ζ f_n`; with 1.4 samples across (ζ = 0.002 at 500 points) ζ is still
//! within 1 %, but below one sample the peak is simply not resolved.
//!
//! Bias of the method itself, O(ζ²): the peak of a response is not at `f_n`,
//! and the half-power points are not at `f_n (1 ± ζ)`. For a receptance-type
//! single mode (`1/√((1 − r²)² + (2ζr)²)`) the peak is at `f_n √(1 − 2ζ²)` and
//! the half-power points at `r² = 1 − 2ζ² ± 2ζ√(1 − ζ²)`, which makes the
//! estimate ζ̂ ≈ ζ (1 + 2ζ²): +0.5 % at ζ = 0.05, negligible at 0.006.
//! [`HalfPower::natural_hz`] undoes the peak offset for the common response
//! types; the model fit of Eq 25 should compare like with like (the peak of
//! the analytical FRF with the peak of the measured one) or use it.

use serde::Serialize;

use super::{parabola_vertex, MeasureError};

/// What a measured |H| is, for the peak-to-natural-frequency correction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResponseKind {
    /// Displacement per force, relative tip per base acceleration:
    /// `1/(1 − r² + 2jζr)`. Peak at `r = √(1 − 2ζ²)`. (Not the sensor voltage:
    /// its RC high-pass, with a corner near `f_n`, moves the peak.)
    Receptance,
    /// Velocity per force: peak exactly at `r = 1`.
    Mobility,
    /// Relative tip over base displacement, `r²/(1 − r² + 2jζr)`. Peak at
    /// `r = 1/√(1 − 2ζ²)`.
    RelativeTransmissibility,
    /// Absolute tip over base displacement (Fig 8), `(1 + 2jζr)/(1 − r² + 2jζr)`.
    /// Peak at `r = √(√(1 + 8ζ²) − 1) / (2ζ)`.
    AbsoluteTransmissibility,
}

/// Result of the half-power method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct HalfPower {
    /// Refined peak frequency, Hz (the `f_n` of `ζ = (f₂ − f₁)/(2 f_n)`).
    pub peak_hz: f64,
    /// Refined peak magnitude, in the unit of the input magnitudes.
    pub peak_magnitude: f64,
    /// Lower and upper half-power (−3.01 dB) frequencies, Hz.
    pub lower_hz: f64,
    pub upper_hz: f64,
    pub damping_ratio: f64,
}

impl HalfPower {
    /// The undamped natural frequency implied by the peak, for a single mode
    /// of the given response type with the estimated ζ, Hz.
    pub fn natural_hz(&self, kind: ResponseKind) -> f64 {
        let z = self.damping_ratio;
        let r_peak = match kind {
            ResponseKind::Receptance => (1.0 - 2.0 * z * z).sqrt(),
            ResponseKind::Mobility => 1.0,
            ResponseKind::RelativeTransmissibility => 1.0 / (1.0 - 2.0 * z * z).sqrt(),
            ResponseKind::AbsoluteTransmissibility if z > 0.0 => {
                ((1.0 + 8.0 * z * z).sqrt() - 1.0).sqrt() / (2.0 * z)
            }
            ResponseKind::AbsoluteTransmissibility => 1.0,
        };
        self.peak_hz / r_peak
    }
}

/// Half-power bandwidth of the largest peak of `points = [(f_hz, |H|)]`,
/// frequencies strictly increasing, magnitudes finite and > 0.
pub fn half_power(points: &[(f64, f64)]) -> Result<HalfPower, MeasureError> {
    const WHAT: &str = "half-power bandwidth";
    if points.len() < 3 {
        return Err(MeasureError::TooFewSamples { what: WHAT, needed: 3, got: points.len() });
    }
    for (index, &(f, m)) in points.iter().enumerate() {
        if !(f.is_finite() && m.is_finite()) {
            return Err(MeasureError::NonFinite { what: WHAT, index });
        }
        if m <= 0.0 {
            return Err(MeasureError::InvalidParameter {
                what: "FRF magnitude",
                value: m,
                expected: "> 0 (a magnitude, not dB)",
            });
        }
        if index > 0 && f <= points[index - 1].0 {
            return Err(MeasureError::NotIncreasing { what: WHAT, index });
        }
    }
    let (i, _) = points
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .ok_or(MeasureError::TooFewSamples { what: WHAT, needed: 3, got: 0 })?;
    if i == 0 || i == points.len() - 1 {
        return Err(MeasureError::PeakAtEdge { peak_hz: points[i].0 });
    }
    let inv_sq = |k: usize| {
        let (f, m) = points[k];
        (f, 1.0 / (m * m))
    };
    // Collinear 1/|H|² (a flat top) has no vertex: the sample is the peak then.
    let (peak_hz, min_inv_sq) = parabola_vertex(inv_sq(i - 1), inv_sq(i), inv_sq(i + 1)).unwrap_or(inv_sq(i));
    // A vertex at or below zero, or one that puts the sampled peak itself below
    // the half-power level, means the band lies between two samples.
    if min_inv_sq.is_nan()
        || min_inv_sq <= 0.0
        || min_inv_sq.sqrt().recip() >= std::f64::consts::SQRT_2 * points[i].1
    {
        return Err(MeasureError::PeakUnresolved { peak_hz: points[i].0 });
    }
    let peak_magnitude = min_inv_sq.sqrt().recip();
    // One sample above the level leaves both crossings to interpolation alone.
    let level = peak_magnitude / std::f64::consts::SQRT_2;
    if points.iter().filter(|p| p.1 >= level).count() < 2 {
        return Err(MeasureError::PeakUnresolved { peak_hz: points[i].0 });
    }
    let db = |k: usize| 20.0 * points[k].1.log10();
    let threshold_db = 20.0 * (peak_magnitude / std::f64::consts::SQRT_2).log10();
    let crossing = |inside: usize, outside: usize| {
        let (fi, fo) = (points[inside].0, points[outside].0);
        let (di, dout) = (db(inside), db(outside));
        fi + (fo - fi) * (di - threshold_db) / (di - dout)
    };

    let lower_hz = (0..i)
        .rev()
        .find(|&k| db(k) <= threshold_db)
        .map(|k| crossing(k + 1, k))
        .ok_or(MeasureError::NoHalfPowerCrossing { side: "below", peak_hz })?;
    let upper_hz = (i + 1..points.len())
        .find(|&k| db(k) <= threshold_db)
        .map(|k| crossing(k - 1, k))
        .ok_or(MeasureError::NoHalfPowerCrossing { side: "above", peak_hz })?;
    Ok(HalfPower {
        peak_hz,
        peak_magnitude,
        lower_hz,
        upper_hz,
        damping_ratio: (upper_hz - lower_hz) / (2.0 * peak_hz),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Triangle in dB: peak 0 dB at 10 Hz, falling 1 dB per Hz each side.
    fn triangle() -> Vec<(f64, f64)> {
        (0..21).map(f64::from).map(|f| (f, 10f64.powf(-(f - 10.0).abs() / 20.0))).collect()
    }

    #[test]
    fn crossings_are_linear_in_db() {
        // 1/|H|² at 9, 10, 11 Hz is 10^0.1, 1, 10^0.1: symmetric, so the
        // vertex is the middle sample, (10 Hz, 1). The level 10 log10 2 =
        // 3.0103 dB down is crossed at 10 ∓ 3.0103 Hz on the 1 dB/Hz flanks.
        let hp = half_power(&triangle()).expect("resolved");
        assert!((hp.peak_hz - 10.0).abs() < 1e-12);
        assert!((hp.peak_magnitude - 1.0).abs() < 1e-12);
        let drop = 10.0 * 2f64.log10();
        assert!((hp.lower_hz - (10.0 - drop)).abs() < 1e-9, "{hp:?}");
        assert!((hp.upper_hz - (10.0 + drop)).abs() < 1e-9, "{hp:?}");
        assert!((hp.damping_ratio - drop / 10.0).abs() < 1e-9);
    }

    #[test]
    fn errors_name_the_problem() {
        let mut pts = triangle();
        assert!(matches!(half_power(&pts[10..]), Err(MeasureError::PeakAtEdge { .. })));
        // Keep 8..=20: the lower side reaches only −2 dB.
        assert!(matches!(
            half_power(&pts[8..]),
            Err(MeasureError::NoHalfPowerCrossing { side: "below", .. })
        ));
        assert!(matches!(half_power(&pts[..2]), Err(MeasureError::TooFewSamples { .. })));
        // A resonance far sharper than the 1 Hz grid: 1 at 9 and 11 Hz, 30 at 10 Hz.
        let spike = [(8.0, 0.5), (9.0, 1.0), (10.0, 30.0), (11.0, 1.0), (12.0, 0.5)];
        assert!(matches!(half_power(&spike), Err(MeasureError::PeakUnresolved { .. })));
        pts[5].0 = pts[4].0;
        assert!(matches!(half_power(&pts), Err(MeasureError::NotIncreasing { index: 5, .. })));
        pts[5] = (5.0, 0.0);
        assert!(half_power(&pts).is_err());
    }

    #[test]
    fn natural_frequency_corrections_match_their_peaks() {
        // ζ = 0.1 from a made-up bandwidth; check each r_peak by the formula
        // it stands for, evaluated independently here.
        let hp =
            HalfPower { peak_hz: 3.0, peak_magnitude: 1.0, lower_hz: 2.7, upper_hz: 3.3, damping_ratio: 0.1 };
        let z: f64 = 0.1;
        // Receptance: √(1 − 0.02) = 0.98994949
        assert!((hp.natural_hz(ResponseKind::Receptance) - 3.0 / 0.989_949_493_661_166_5).abs() < 1e-12);
        assert_eq!(hp.natural_hz(ResponseKind::Mobility), 3.0);
        assert!((hp.natural_hz(ResponseKind::RelativeTransmissibility) - 3.0 * 0.98f64.sqrt()).abs() < 1e-12);
        // Absolute transmissibility: maximise |T|² = (1 + 4ζ²r²)/((1 − r²)² + 4ζ²r²)
        // by brute force on a fine grid.
        let t2 = |r: f64| (1.0 + 4.0 * z * z * r * r) / ((1.0 - r * r).powi(2) + 4.0 * z * z * r * r);
        let r_best = (0..200_001)
            .map(|k| 0.9 + 0.2 * f64::from(k) / 200_000.0)
            .max_by(|a, b| t2(*a).total_cmp(&t2(*b)))
            .expect("grid");
        assert!((hp.natural_hz(ResponseKind::AbsoluteTransmissibility) - 3.0 / r_best).abs() < 1e-5);
    }
}
