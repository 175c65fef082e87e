//! The FRF of a chirp (swept-sine) recording, with its coherence per bin.
//!
//! A chirp passes through every frequency once, so the FRF comes from the
//! Fourier transforms of the whole record: `H = Σ Y X* / Σ |X|²` (the H1
//! estimator), its coherence `γ² = |Σ Y X*|² / (Σ |X|² Σ |Y|²)`, the sums
//! over `m` adjacent DFT bins (a Daniell average). One point is given per
//! block of `m` bins, so the points are independent. The relative standard
//! error of |H| is `√((1 − γ²)/(2 m γ²))` (Bendat and Piersol's random error of
//! a frequency-response magnitude with `m` averages).
//!
//! Before the transform each channel has the straight line through its first
//! and last samples removed: a chirp's base ends at rest away from zero and
//! the tip with it, and the jump that the transform's periodic wrap would
//! see there would leak into every bin. The record must cover the chirp and
//! the free decay after it (the response must have died away), and be evenly
//! sampled (checked: the transform assumes it).
//!
//! The DFT is evaluated only at the bins inside the band asked for, by a
//! rotating phasor (`O(N)` per bin, no FFT crate needed).
//!
//! An H1 average over `m` bins is `Σ H(f_k) |X_k|² / Σ |X_k|²` (with
//! `Y_k = H(f_k) X_k` for a record that starts and ends at rest), not `H` at
//! the block's centre: near a resonance narrower than a few blocks the two
//! differ (ζ₁ read several % high with 4–8 bins). So each point carries its
//! bins' frequencies and weights `|X_k|²/Σ|X|²` ([`MeasuredFrf::bins`]) and
//! the FRF fit averages the model over them the same way.
//!
//! What comes out is a [`MeasuredFrf`] like a stepped sine's, so
//! [`super::fit()`] takes it unchanged; each point's `goodness` is the lower of
//! its coherences and `samples` the number of bins averaged.

use num_complex::Complex64;

use super::estimate::{MeasuredFrf, MeasuredPoint};
use super::recording::{Recording, SensorSignal};
use super::IdentifyError;
use crate::measure::{half_power, ResponseKind};

/// Largest departure of a sample interval from the mean one, relative.
pub const MAX_SAMPLING_JITTER: f64 = 1e-3;

/// How to estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChirpOptions {
    /// The band the points are given in, Hz (inside the chirp's sweep).
    pub from_hz: f64,
    pub to_hz: f64,
    /// DFT bins averaged per point (odd or even, ≥ 1).
    pub bins_per_point: usize,
}

/// DFT of each channel (all of one length `n`) at bins `k0..k1` of an
/// `n`-point record: `out[c][k − k0]`. One rotating phasor per bin serves
/// every channel.
fn dft_bins(channels: &[&[f64]], k0: usize, k1: usize) -> Vec<Vec<Complex64>> {
    let n = channels.first().map_or(0, |c| c.len());
    let mut out = vec![Vec::with_capacity(k1.saturating_sub(k0)); channels.len()];
    let mut acc = vec![Complex64::new(0.0, 0.0); channels.len()];
    for k in k0..k1 {
        let step = Complex64::from_polar(1.0, -std::f64::consts::TAU * k as f64 / n as f64);
        let mut w = Complex64::new(1.0, 0.0);
        acc.iter_mut().for_each(|a| *a = Complex64::new(0.0, 0.0));
        for i in 0..n {
            for (a, c) in acc.iter_mut().zip(channels) {
                *a += c[i] * w;
            }
            w *= step;
            // Renormalise now and then: the recurrence's rounding grows
            // like i·ε in the modulus.
            if i % 1024 == 1023 {
                w /= w.norm();
            }
        }
        for (o, a) in out.iter_mut().zip(&acc) {
            o.push(*a);
        }
    }
    out
}

/// Relative standard errors (each part) of the H1 points `Σ b a*/Σ |a|²` of
/// output `b` over input `a`, one per block of `m` bins, from the residual
/// noise pooled over every block rather than from each block's coherence
/// (a coherence of 2–4 bins is itself so noisy that weighting by it biases
/// the fit: ζ₁ +1.6 % with 2 bins). Per bin the residual is
/// `e_k = b_k − H a_k = n_b − H n_a` (white noise on both channels), of
/// variance `σ_b² + |H|² σ_a²`; a block's `Σ |e_k|²` has `m − 1` degrees of
/// freedom. `σ_b², σ_a²` are fitted across the blocks by weighted least
/// squares (twice, the weights from the first pass), and a point's error
/// is `√((σ_b² + |H|² σ_a²)/(2 Σ |a|²))`. Empty for `m` = 1 (no residual).
fn pooled_rel_sigmas(a: &[Complex64], b: &[Complex64], m: usize) -> Vec<f64> {
    if m < 2 {
        return Vec::new();
    }
    // Per block: |H|², Σ|e|²/(m − 1), Σ|a|².
    let blocks: Vec<(f64, f64, f64, f64)> = a
        .chunks_exact(m)
        .zip(b.chunks_exact(m))
        .map(|(a, b)| {
            let saa: f64 = a.iter().map(|a| a.norm_sqr()).sum();
            let h: Complex64 = if saa > 0.0 {
                a.iter().zip(b).map(|(a, b)| b * a.conj()).sum::<Complex64>() / saa
            } else {
                0.0.into()
            };
            let e2: f64 = a.iter().zip(b).map(|(a, b)| (b - h * a).norm_sqr()).sum::<f64>() / (m - 1) as f64;
            (h.norm_sqr(), e2, saa, h.norm())
        })
        .collect();
    let (mut sb, mut sa) = (f64::NAN, 0.0);
    for pass in 0..2 {
        // Minimise Σ w (e2 − sb − h2 sa)², w = 1/var(e2) ∝ 1/(sb + h2 sa)².
        let (mut s00, mut s01, mut s11, mut t0, mut t1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(h2, e2, _, _) in &blocks {
            let model: f64 =
                if pass == 0 { e2.max(f64::MIN_POSITIVE) } else { (sb + h2 * sa).max(f64::MIN_POSITIVE) };
            let w = 1.0 / (model * model);
            s00 += w;
            s01 += w * h2;
            s11 += w * h2 * h2;
            t0 += w * e2;
            t1 += w * e2 * h2;
        }
        let det = s00 * s11 - s01 * s01;
        let (b0, a0) = if det > 0.0 {
            ((t0 * s11 - t1 * s01) / det, (s00 * t1 - s01 * t0) / det)
        } else {
            (t0 / s00, 0.0)
        };
        (sb, sa) = match (b0 >= 0.0, a0 >= 0.0) {
            (true, true) => (b0, a0),
            (true, false) => (t0 / s00, 0.0),
            (false, _) => (0.0, if s11 > 0.0 { t1 / s11 } else { 0.0 }),
        };
    }
    blocks
        .iter()
        .map(|&(h2, _, saa, h)| {
            let s = ((sb + h2 * sa) / (2.0 * saa)).sqrt();
            if h > 0.0 && s.is_finite() && s > 0.0 {
                s / h
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// `x` minus the line through its first and last samples.
fn detrended(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let (a, b) = (x[0], x[n - 1]);
    x.iter().enumerate().map(|(i, v)| v - a - (b - a) * i as f64 / (n - 1) as f64).collect()
}

/// The chirp FRF of `rec` at gain `kp`.
pub fn chirp_frf(
    rec: &Recording,
    kp: f64,
    sensor: Option<SensorSignal>,
    options: &ChirpOptions,
) -> Result<MeasuredFrf, IdentifyError> {
    let analysis = |problem: String| IdentifyError::Analysis { path: rec.path.clone(), problem };
    let ChirpOptions { from_hz, to_hz, bins_per_point: m } = *options;
    if !(from_hz > 0.0 && to_hz > from_hz && to_hz.is_finite() && m >= 1) {
        return Err(IdentifyError::Input(format!(
            "chirp band {from_hz}–{to_hz} Hz with {m} bins per point: need 0 < from < to and at least 1 bin"
        )));
    }
    let n = rec.len();
    let dt = rec.duration_s() / (n - 1) as f64;
    // Evenly sampled: the transform assumes it.
    for (i, w) in rec.time_s.windows(2).enumerate() {
        let step = w[1] - w[0];
        if (step / dt - 1.0).abs() > MAX_SAMPLING_JITTER {
            return Err(IdentifyError::Recording {
                path: rec.path.clone(),
                line: i + 3,
                problem: format!(
                    "time step {step} s differs from the record's mean {dt} s by more than {} %: a chirp's FRF needs \
                     evenly spaced samples (resample the recording, or record at a fixed rate)",
                    100.0 * MAX_SAMPLING_JITTER
                ),
            });
        }
    }
    let nyquist = 0.5 / dt;
    if to_hz >= nyquist {
        return Err(analysis(format!(
            "the band's top {to_hz} Hz is at or above the recording's Nyquist frequency {nyquist} Hz: record faster"
        )));
    }
    let df = 1.0 / (n as f64 * dt);
    let k0 = (from_hz / df).ceil() as usize;
    let k1 = (to_hz / df).floor() as usize + 1;
    let blocks = k1.saturating_sub(k0) / m;
    if blocks < 5 {
        return Err(analysis(format!(
            "too short for a chirp FRF: {:.1} s gives bins of {df:.4} Hz, so {from_hz}–{to_hz} Hz holds {} point(s) of \
             {m} bins (at least 5 needed): record a longer chirp (and its decay)",
            rec.duration_s(),
            blocks
        )));
    }
    let sensor_v = sensor.map(|s| rec.sensor_v(s)).transpose()?;
    let k1 = k0 + blocks * m;
    let mut signals = vec![detrended(&rec.base_m), detrended(&rec.tip_m), detrended(&rec.relative_tip_m)];
    if let Some(v) = &sensor_v {
        signals.push(detrended(v));
    }
    let refs: Vec<&[f64]> = signals.iter().map(Vec::as_slice).collect();
    let mut spectra = dft_bins(&refs, k0, k1).into_iter();
    let (x, y, r) = (
        spectra.next().unwrap_or_default(),
        spectra.next().unwrap_or_default(),
        spectra.next().unwrap_or_default(),
    );
    let v = spectra.next();
    let sigma = |g2: f64| ((1.0 - g2).max(0.0) / (2.0 * m as f64 * g2.max(1e-12))).sqrt();
    // H1 and coherence of output `b` over input `a` for one block.
    let h1 = |a: &[Complex64], b: &[Complex64]| {
        let sab: Complex64 = a.iter().zip(b).map(|(a, b)| b * a.conj()).sum();
        let saa: f64 = a.iter().map(|a| a.norm_sqr()).sum();
        let sbb: f64 = b.iter().map(|b| b.norm_sqr()).sum();
        let g2 = if saa > 0.0 && sbb > 0.0 { sab.norm_sqr() / (saa * sbb) } else { 0.0 };
        (if saa > 0.0 { sab / saa } else { Complex64::new(f64::NAN, f64::NAN) }, g2)
    };
    let tip_sigma = pooled_rel_sigmas(&x, &y, m);
    let sensor_sigma = v.as_ref().map(|v| pooled_rel_sigmas(&r, v, m));
    let mut points = Vec::with_capacity(blocks);
    let mut bins = Vec::with_capacity(blocks);
    for b in 0..blocks {
        let s = b * m..(b + 1) * m;
        let f = (k0 as f64 + b as f64 * m as f64 + 0.5 * (m as f64 - 1.0)) * df;
        // The H1 average is Σ H_k |B_k|²/Σ |B|² over the block's bins: the
        // model is averaged with the same weights (no bias from comparing it
        // at the block's centre).
        let power: f64 = x[s.clone()].iter().map(|a| a.norm_sqr()).sum();
        bins.push(
            s.clone()
                .map(|k| {
                    ((k0 + k) as f64 * df, if power > 0.0 { x[k].norm_sqr() / power } else { 1.0 / m as f64 })
                })
                .collect::<Vec<(f64, f64)>>(),
        );
        let (tip, g_tip) = h1(&x[s.clone()], &y[s.clone()]);
        let (sensor_over_relative, sensor_rel_sigma, sensor_goodness) = match (&v, &sensor_sigma) {
            (Some(v), Some(ss)) => {
                let (h, g) = h1(&r[s.clone()], &v[s.clone()]);
                (Some(h), Some(ss.get(b).copied().unwrap_or_else(|| sigma(g))), Some(g))
            }
            _ => (None, None, None),
        };
        if !(tip.re.is_finite() && tip.im.is_finite()) {
            return Err(analysis(format!(
                "the base has no motion at {f:.4} Hz: is this a chirp over {from_hz}–{to_hz} Hz?"
            )));
        }
        points.push(MeasuredPoint {
            frequency_hz: f,
            tip_over_base: tip,
            tip_rel_sigma: tip_sigma.get(b).copied().unwrap_or_else(|| sigma(g_tip)),
            sensor_over_relative,
            sensor_rel_sigma,
            sensor_goodness,
            sensor_amplitude_v: None,
            goodness: sensor_goodness.map_or(g_tip, |g| g.min(g_tip)),
            samples: m,
        });
    }
    let mags: Vec<(f64, f64)> = points.iter().map(|p| (p.frequency_hz, p.tip_over_base.norm())).collect();
    let (half_power, half_power_problem) = match half_power(&mags) {
        Ok(h) => (Some(h), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let natural_hz = half_power.map(|h| h.natural_hz(ResponseKind::AbsoluteTransmissibility));
    Ok(MeasuredFrf {
        source: rec.path.clone(),
        kp,
        points,
        half_power,
        half_power_problem,
        natural_hz,
        settle_s: None,
        bins,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dft_bins_match_the_direct_sum() {
        let x: Vec<f64> = (0..3000).map(|i| ((i * 7919) % 113) as f64 / 113.0 - 0.5).collect();
        let n = x.len() as f64;
        let twice: Vec<f64> = x.iter().map(|v| 2.0 * v).collect();
        let both = dft_bins(&[&x, &twice], 40, 44);
        for ((k, got), got2) in (40..44).zip(both[0].iter().copied()).zip(&both[1]) {
            assert!((got2 - 2.0 * got).norm() < 1e-12 * got.norm().max(1.0));
            let direct: Complex64 = x
                .iter()
                .enumerate()
                .map(|(i, &v)| v * Complex64::from_polar(1.0, -std::f64::consts::TAU * (k * i) as f64 / n))
                .sum();
            assert!((got - direct).norm() < 1e-9 * direct.norm().max(1.0), "bin {k}: {got} vs {direct}");
        }
    }

    #[test]
    fn uneven_sampling_and_a_short_record_are_refused() {
        let mut text = String::from("time_s,base_m,tip_m");
        for i in 0..200 {
            let t = if i == 50 { 0.5025 } else { i as f64 * 0.01 };
            text.push_str(&format!("\n{t},{},{}", (t * 20.0).sin(), (t * 20.0).sin()));
        }
        let rec = Recording::parse(&text, std::path::Path::new("c.csv")).expect("valid");
        let o = ChirpOptions { from_hz: 1.0, to_hz: 5.0, bins_per_point: 1 };
        let e = chirp_frf(&rec, 0.0, None, &o).expect_err("uneven").to_string();
        assert!(e.starts_with("c.csv:52:") && e.contains("evenly spaced"), "{e}");
        let text: String = std::iter::once("time_s,base_m,tip_m".to_string())
            .chain((0..200).map(|i| format!("{},{},0", i as f64 * 0.01, (i as f64 * 0.2).sin())))
            .collect::<Vec<_>>()
            .join("\n");
        let rec = Recording::parse(&text, std::path::Path::new("c.csv")).expect("valid");
        let o = ChirpOptions { from_hz: 1.0, to_hz: 2.0, bins_per_point: 3 };
        let e = chirp_frf(&rec, 0.0, None, &o).expect_err("short").to_string();
        assert!(e.contains("too short for a chirp FRF"), "{e}");
    }
}
