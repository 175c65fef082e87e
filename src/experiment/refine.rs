//! Where an adaptive stepped sine measures next (as swept-sine analysers
//! refine around a resonance).
//!
//! After the coarse grid, [`next_frequency`] looks at the measured |H(f)| and
//! asks for one more frequency at a time until the half-power analysis
//! ([`crate::measure::half_power`]) rests on samples close enough together:
//!
//! 1. While fewer than two samples lie above the half-power level of the
//!    largest one (the peak falls between two samples), bisect the gap between
//!    the largest sample and its larger neighbour: the true peak is on that side.
//! 2. Then, with the bandwidth `B = f₂ − f₁` from the current estimate:
//!    - the peak: the gap on each side of the largest sample must be at most
//!      [`PEAK_GAP_OF_BANDWIDTH`]` · B`, so that the parabola of the peak fit
//!      spans no more than the band;
//!    - each half-power frequency must be bracketed by two measured samples
//!      (one above the level, one below) at most
//!      [`BRACKET_OF_BANDWIDTH`]` · B` apart. The crossing is interpolated
//!      linearly in dB inside that bracket, accurate to third order there (the
//!      log-magnitude's inflection point is at the half-power frequency).
//!
//!    The widest offender (relative to what it is allowed) is bisected first.
//!
//! Each request is a new step of the sweep, held and settled like the coarse
//! ones. The level and the bandwidth are re-estimated after every point, so
//! the rules apply to the final estimate. A peak at the edge of the range or a
//! half-power point outside it cannot be fixed by refining inside the range:
//! those come back as [`Next::Stuck`] with the reason, and so does a bracket
//! that can no longer be split.

use crate::measure::{half_power, MeasureError};

/// Largest gap either side of the peak sample, as a fraction of the half-power bandwidth.
pub const PEAK_GAP_OF_BANDWIDTH: f64 = 0.5;
/// Widest bracket of a half-power frequency, as a fraction of the half-power bandwidth.
pub const BRACKET_OF_BANDWIDTH: f64 = 0.2;
/// Two frequencies closer than this (relative) are the same step.
const MIN_RELATIVE_GAP: f64 = 1e-7;
/// The narrowest gap (relative) that is still split: 0.36 mHz at 3.6 Hz,
/// finer than a shaker's or a robot's frequency is held, and far above
/// [`MIN_RELATIVE_GAP`], so a midpoint is never taken for a step already
/// measured. A short or unsettled step whose magnitudes keep pointing at the
/// same sample stops here (as [`Next::Stuck`]) instead of halving forever.
pub const MIN_SPLIT_RELATIVE_GAP: f64 = 1e-4;

/// What the sweep should do after the points it has.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    /// Measure at this frequency, Hz, for this reason.
    Measure { frequency_hz: f64, why: &'static str },
    /// The peak and both half-power frequencies are resolved.
    Resolved,
    /// Refining inside the range cannot resolve it.
    Stuck(String),
}

/// The next frequency to measure, from `points = [(f_hz, |H|)]` with the
/// frequencies strictly increasing (what [`half_power`] takes).
pub fn next_frequency(points: &[(f64, f64)]) -> Next {
    let Some(i) = argmax(points) else {
        return Next::Stuck("no points".into());
    };
    if i == 0 || i + 1 == points.len() {
        return Next::Stuck(MeasureError::PeakAtEdge { peak_hz: points[i].0 }.to_string());
    }
    let bisect = |a: usize, b: usize, why: &'static str| {
        let (fa, fb) = (points[a].0, points[b].0);
        if (fb - fa).abs() <= MIN_SPLIT_RELATIVE_GAP * fa.abs().max(fb.abs()) {
            Next::Stuck(format!("the samples at {fa:.6} and {fb:.6} Hz cannot be split further ({why})"))
        } else {
            Next::Measure { frequency_hz: 0.5 * (fa + fb), why }
        }
    };
    let larger_side = if points[i - 1].1 >= points[i + 1].1 { i - 1 } else { i + 1 };
    let hp = match half_power(points) {
        Ok(hp) => hp,
        Err(MeasureError::PeakUnresolved { .. }) => {
            let (a, b) = (i.min(larger_side), i.max(larger_side));
            return bisect(a, b, "the peak falls between two samples");
        }
        Err(e) => return Next::Stuck(e.to_string()),
    };
    let band = hp.upper_hz - hp.lower_hz;
    if band.is_nan() || band <= 0.0 {
        return Next::Stuck(format!("the half-power bandwidth {band} Hz is not positive"));
    }
    let level = hp.peak_magnitude / std::f64::consts::SQRT_2;
    // (excess over what is allowed, lower index, why)
    let mut worst: Option<(f64, usize, &'static str)> = None;
    let mut consider = |excess: f64, a: usize, why: &'static str| {
        if excess > 1.0 && worst.is_none_or(|w| excess > w.0) {
            worst = Some((excess, a, why));
        }
    };
    let peak_allowed = PEAK_GAP_OF_BANDWIDTH * band;
    consider((points[i].0 - points[i - 1].0) / peak_allowed, i - 1, "the peak's lower neighbour is too far");
    consider((points[i + 1].0 - points[i].0) / peak_allowed, i, "the peak's upper neighbour is too far");
    let bracket_allowed = BRACKET_OF_BANDWIDTH * band;
    // The samples either side of each crossing (the ones `half_power` interpolates between).
    if let Some(k) = (0..i).rev().find(|&k| points[k].1 <= level) {
        consider(
            (points[k + 1].0 - points[k].0) / bracket_allowed,
            k,
            "the lower half-power bracket is too wide",
        );
    }
    if let Some(k) = (i + 1..points.len()).find(|&k| points[k].1 <= level) {
        consider(
            (points[k].0 - points[k - 1].0) / bracket_allowed,
            k - 1,
            "the upper half-power bracket is too wide",
        );
    }
    match worst {
        Some((_, a, why)) => bisect(a, a + 1, why),
        None => Next::Resolved,
    }
}

fn argmax(points: &[(f64, f64)]) -> Option<usize> {
    points.iter().enumerate().max_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i)
}

/// Insert `(f, value)` into a list sorted by `f`; a frequency already present
/// (within [`MIN_RELATIVE_GAP`]) replaces nothing and returns `false`.
pub fn insert_sorted<T>(list: &mut Vec<T>, f: f64, value: T, key: impl Fn(&T) -> f64) -> bool {
    let at = list.partition_point(|p| key(p) < f);
    let near = |k: usize| list.get(k).is_some_and(|p| (key(p) - f).abs() <= MIN_RELATIVE_GAP * f.abs());
    if near(at) || (at > 0 && near(at - 1)) {
        return false;
    }
    list.insert(at, value);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |T| of a single mode base-excited, absolute tip over base:
    /// |(1 + 2jζr)/(1 − r² + 2jζr)|.
    fn transmissibility(f: f64, fnat: f64, z: f64) -> f64 {
        let r = f / fnat;
        let num = 1.0 + (2.0 * z * r).powi(2);
        let den = (1.0 - r * r).powi(2) + (2.0 * z * r).powi(2);
        (num / den).sqrt()
    }

    /// Run the planner to completion on a closed-form curve.
    fn refine(mut f: Vec<f64>, fnat: f64, z: f64, max: usize) -> (Vec<(f64, f64)>, Next) {
        f.sort_by(f64::total_cmp);
        let mut pts: Vec<(f64, f64)> = f.iter().map(|&x| (x, transmissibility(x, fnat, z))).collect();
        loop {
            let next = next_frequency(&pts);
            match next {
                Next::Measure { frequency_hz, .. } if pts.len() < max => {
                    assert!(insert_sorted(
                        &mut pts,
                        frequency_hz,
                        (frequency_hz, transmissibility(frequency_hz, fnat, z)),
                        |p| p.0
                    ));
                }
                other => return (pts, other),
            }
        }
    }

    #[test]
    fn a_coarse_grid_is_refined_until_the_band_is_resolved() {
        // ζ = 0.005, f_n = 3.59 Hz: bandwidth 2ζf = 0.0359 Hz, seven times
        // narrower than the 0.25 Hz grid; alone the grid fails.
        let grid: Vec<f64> = (0..22).map(|k| 1.5 + 0.25 * f64::from(k)).collect();
        let coarse: Vec<(f64, f64)> = grid.iter().map(|&x| (x, transmissibility(x, 3.59, 0.005))).collect();
        assert!(half_power(&coarse).is_err());
        let (pts, end) = refine(grid, 3.59, 0.005, 200);
        assert_eq!(end, Next::Resolved);
        let hp = half_power(&pts).expect("resolved");
        let band = hp.upper_hz - hp.lower_hz;
        // Every rule holds at the end: brackets ≤ 0.2 B, peak gaps ≤ 0.5 B.
        let level = hp.peak_magnitude / 2f64.sqrt();
        let lo = pts.iter().rposition(|p| p.0 < hp.lower_hz).expect("below");
        assert!(pts[lo].1 <= level && pts[lo + 1].1 > level);
        assert!(pts[lo + 1].0 - pts[lo].0 <= 0.2 * band);
        // The closed form's f_n and ζ come back (the method's own bias is
        // O(ζ²), 5e-5 here).
        assert!(
            (hp.natural_hz(crate::measure::ResponseKind::AbsoluteTransmissibility) / 3.59 - 1.0).abs() < 1e-3
        );
        assert!((hp.damping_ratio / 0.005 - 1.0).abs() < 0.03, "{hp:?}");
        assert!(pts.len() < 22 + 30, "{} points", pts.len());
    }

    #[test]
    fn edges_and_missing_crossings_are_stuck_with_the_reason() {
        // Peak above the range.
        let grid: Vec<f64> = (0..10).map(|k| 1.0 + 0.2 * f64::from(k)).collect();
        let (_, end) = refine(grid, 8.0, 0.2, 100);
        assert!(matches!(&end, Next::Stuck(s) if s.contains("edge")), "{end:?}");
        // Peak inside, upper crossing outside: 2.5..4.0 Hz around 3.6 Hz at ζ = 0.2.
        let grid: Vec<f64> = (0..16).map(|k| 2.5 + 0.1 * f64::from(k)).collect();
        let (_, end) = refine(grid, 3.6, 0.2, 100);
        assert!(matches!(&end, Next::Stuck(s) if s.contains("above")), "{end:?}");
    }

    #[test]
    fn magnitudes_that_keep_pointing_at_one_sample_stop_instead_of_halving_forever() {
        // An unsettled step can measure every new neighbour of the largest
        // sample a little lower, whatever its frequency: the peak then seems to
        // lie between that sample and its newest neighbour for ever. The
        // planner must give up with a reason once the gap is at its floor, and
        // never ask again for a frequency already measured (the sweep refuses
        // a step measured twice).
        let mut pts: Vec<(f64, f64)> = vec![(3.0, 1.0), (3.3, 2.0), (3.6, 10.0), (3.9, 2.0), (4.2, 1.0)];
        let mut asked = 0;
        let end = loop {
            match next_frequency(&pts) {
                Next::Measure { frequency_hz, .. } => {
                    asked += 1;
                    assert!(asked < 100, "still halving after {asked} steps");
                    // Always just under the peak's half-power level.
                    assert!(insert_sorted(&mut pts, frequency_hz, (frequency_hz, 7.0), |p| p.0));
                }
                other => break other,
            }
        };
        assert!(matches!(&end, Next::Stuck(s) if s.contains("cannot be split")), "{end:?}");
        // 0.3 Hz halved down to 3.6e-4 Hz: about ten requests, not sixty.
        assert!(asked <= 12, "{asked} requests");
    }

    #[test]
    fn insert_keeps_order_and_refuses_duplicates() {
        let mut v = vec![1.0, 2.0, 3.0];
        assert!(insert_sorted(&mut v, 2.5, 2.5, |x| *x));
        assert_eq!(v, [1.0, 2.0, 2.5, 3.0]);
        assert!(!insert_sorted(&mut v, 2.0 + 1e-9, 9.0, |x| *x));
        assert!(insert_sorted(&mut v, 0.5, 0.5, |x| *x));
        assert_eq!(v, [0.5, 1.0, 2.0, 2.5, 3.0]);
    }
}
