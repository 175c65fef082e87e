//! Least-squares sine fit at a known frequency, and frequency-response points
//! from it (paper section 3: the swept-sine FRFs of Figs 8, 9 and 16 are tip
//! over base displacement, or sensor voltage over base displacement, at each
//! excitation frequency).
//!
//! At a known angular frequency `ω` the model
//!
//! ```text
//! x(t) = c + p sin ωt + q cos ωt = c + A sin(ωt + φ),   p = A cos φ,  q = A sin φ
//! ```
//!
//! is linear in `(p, q, c)`, so ordinary least squares over the samples solves
//! it exactly from nine running sums: `Σ sin², Σ sin cos, Σ cos², Σ sin,
//! Σ cos, n` (shared by all channels) and `Σ x sin, Σ x cos, Σ x` per channel,
//! plus `Σ x²` for the residual. Unlike a single DFT bin (a lock-in amplifier's
//! average of `x sin`, `x cos`) this stays exact over a non-integer number of
//! cycles and with an offset, because the normal equations account for the
//! basis functions not being orthogonal over the window. The sample times may
//! be uneven or have gaps.
//!
//! The phase is referred to `t = 0` of the times given. The phasor
//! `X = A e^{jφ} = p + j q` follows `x = c + Im(X e^{jωt})`; for two channels
//! driven at the same frequency, `Y / X` is the complex frequency response
//! `H(jω)` from input to output (the exponential convention `e^{jωt}` of the
//! model's FRFs).
//!
//! Goodness is the coefficient of determination of the sine alone:
//! `1 − SSR / Σ(x − x̄)²`, the fraction of the variance about the mean that the
//! fitted sine explains (1 for a pure sine; `A²/2 / (A²/2 + σ²)` with white
//! noise of variance σ²; lower with harmonics, as from the Pi chain's relay).
//! A channel with no variance at all has goodness 0: nothing was measured.

use nalgebra::{Matrix3, Vector3};
use num_complex::Complex64;
use serde::{Serialize, Serializer};

use super::stats::CompensatedSum;
use super::{require_positive, MeasureError};

/// The fitted sine of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SineEstimate {
    pub frequency_hz: f64,
    /// `A ≥ 0` in `c + A sin(ωt + φ)`.
    pub amplitude: f64,
    /// `φ` in `(−π, π]`, referred to `t = 0`.
    pub phase_rad: f64,
    /// `c`.
    pub offset: f64,
    /// Fraction of the variance about the mean explained by the sine, 0..1.
    pub goodness: f64,
    pub samples: usize,
    /// Standard error of each of the phasor's parts `p`, `q` (the root mean
    /// of their two variances) from the residual: `s² = SSR/(n − 3)` times
    /// the diagonal of `(XᵀX)⁻¹` (≈ `2s²/n` over whole cycles). It assumes
    /// white residuals; NaN with 3 samples.
    pub phasor_sigma: f64,
}

impl SineEstimate {
    /// `A e^{jφ}`.
    pub fn phasor(&self) -> Complex64 {
        Complex64::from_polar(self.amplitude, self.phase_rad)
    }
}

/// One measured point of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrfPoint {
    pub frequency_hz: f64,
    /// Output phasor over input phasor; serialised as `{ "re": …, "im": … }`.
    #[serde(serialize_with = "serialize_complex")]
    pub ratio: Complex64,
    /// The lower of the two channels' goodness: a point is as trustworthy as
    /// its worse channel.
    pub goodness: f64,
}

impl FrfPoint {
    pub fn magnitude(&self) -> f64 {
        self.ratio.norm()
    }

    /// Phase of output relative to input, rad, in `(−π, π]`.
    pub fn phase_rad(&self) -> f64 {
        self.ratio.arg()
    }
}

fn serialize_complex<S: Serializer>(z: &Complex64, s: S) -> Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct ReIm {
        re: f64,
        im: f64,
    }
    ReIm { re: z.re, im: z.im }.serialize(s)
}

/// Sums over the basis `(sin ωt, cos ωt, 1)`, shared by every channel.
#[derive(Debug, Clone, Default)]
struct Basis {
    n: usize,
    s: CompensatedSum,
    c: CompensatedSum,
    ss: CompensatedSum,
    sc: CompensatedSum,
    cc: CompensatedSum,
}

impl Basis {
    fn add(&mut self, s: f64, c: f64) {
        self.n += 1;
        self.s.add(s);
        self.c.add(c);
        self.ss.add(s * s);
        self.sc.add(s * c);
        self.cc.add(c * c);
    }

    fn normal_matrix(&self) -> Matrix3<f64> {
        let n = self.n as f64;
        let (s, c) = (self.s.value(), self.c.value());
        let (ss, sc, cc) = (self.ss.value(), self.sc.value(), self.cc.value());
        Matrix3::new(ss, sc, s, sc, cc, c, s, c, n)
    }
}

/// Per-channel sums.
#[derive(Debug, Clone, Default)]
struct Channel {
    x: CompensatedSum,
    xx: CompensatedSum,
    xs: CompensatedSum,
    xc: CompensatedSum,
}

impl Channel {
    fn add(&mut self, x: f64, s: f64, c: f64) {
        self.x.add(x);
        self.xx.add(x * x);
        self.xs.add(x * s);
        self.xc.add(x * c);
    }
}

/// Shared solver: one symmetric 3×3 system per channel.
fn solve(frequency_hz: f64, basis: &Basis, ch: &Channel) -> Result<SineEstimate, MeasureError> {
    if basis.n < 3 {
        return Err(MeasureError::TooFewSamples { what: "sine fit", needed: 3, got: basis.n });
    }
    let m = basis.normal_matrix();
    // Scale-free conditioning test: over a whole cycle the eigenvalues of M/n
    // are ½, ½, 1; they collapse only for a small fraction of a cycle.
    let eig = (m / basis.n as f64).symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo.is_nan() || lo <= 1e-9 * hi {
        return Err(MeasureError::IllConditioned { frequency_hz });
    }
    let rhs = Vector3::new(ch.xs.value(), ch.xc.value(), ch.x.value());
    let beta = m.cholesky().ok_or(MeasureError::IllConditioned { frequency_hz })?.solve(&rhs);
    let (p, q, offset) = (beta[0], beta[1], beta[2]);
    if ![p, q, offset].iter().all(|v| v.is_finite()) {
        return Err(MeasureError::NonFinite { what: "sine fit coefficients", index: 0 });
    }
    let n = basis.n as f64;
    let xx = ch.xx.value();
    let sst = xx - ch.x.value() * ch.x.value() / n;
    // For the least-squares β, SSR = xᵀx − βᵀ Xᵀx.
    let ssr = xx - beta.dot(&rhs);
    let goodness = if sst > 0.0 { (1.0 - ssr / sst).clamp(0.0, 1.0) } else { 0.0 };
    let phasor_sigma = match m.try_inverse() {
        Some(inv) if basis.n > 3 => {
            let s2 = ssr.max(0.0) / (n - 3.0);
            (s2 * 0.5 * (inv[(0, 0)] + inv[(1, 1)])).sqrt()
        }
        _ => f64::NAN,
    };
    Ok(SineEstimate {
        frequency_hz,
        amplitude: p.hypot(q),
        phase_rad: q.atan2(p),
        offset,
        goodness,
        samples: basis.n,
        phasor_sigma,
    })
}

fn basis_at(omega: f64, t: f64) -> (f64, f64) {
    (omega * t).sin_cos()
}

/// Online least-squares fit of one channel at a known frequency. Constant
/// memory.
#[derive(Debug, Clone)]
pub struct SineFit {
    frequency_hz: f64,
    omega: f64,
    basis: Basis,
    channel: Channel,
    skipped_non_finite: u64,
}

impl SineFit {
    pub fn new(frequency_hz: f64) -> Result<Self, MeasureError> {
        require_positive("sine fit frequency (Hz)", frequency_hz)?;
        Ok(Self {
            frequency_hz,
            omega: 2.0 * std::f64::consts::PI * frequency_hz,
            basis: Basis::default(),
            channel: Channel::default(),
            skipped_non_finite: 0,
        })
    }

    /// Adds one sample. A non-finite time or value is skipped and counted;
    /// least squares does not need evenly spaced samples.
    pub fn push(&mut self, t: f64, x: f64) {
        if !(t.is_finite() && x.is_finite()) {
            self.skipped_non_finite += 1;
            return;
        }
        let (s, c) = basis_at(self.omega, t);
        self.basis.add(s, c);
        self.channel.add(x, s, c);
    }

    pub fn estimate(&self) -> Result<SineEstimate, MeasureError> {
        solve(self.frequency_hz, &self.basis, &self.channel)
    }

    pub fn samples(&self) -> usize {
        self.basis.n
    }

    pub fn skipped_non_finite(&self) -> u64 {
        self.skipped_non_finite
    }
}

/// Online fit of an input and an output channel sampled together: one FRF
/// point. The basis is computed once for both.
#[derive(Debug, Clone)]
pub struct FrfFit {
    frequency_hz: f64,
    omega: f64,
    basis: Basis,
    input: Channel,
    output: Channel,
    skipped_non_finite: u64,
}

impl FrfFit {
    pub fn new(frequency_hz: f64) -> Result<Self, MeasureError> {
        require_positive("FRF frequency (Hz)", frequency_hz)?;
        Ok(Self {
            frequency_hz,
            omega: 2.0 * std::f64::consts::PI * frequency_hz,
            basis: Basis::default(),
            input: Channel::default(),
            output: Channel::default(),
            skipped_non_finite: 0,
        })
    }

    /// Adds one sample of both channels; skipped (and counted) if any of the
    /// three numbers is not finite.
    pub fn push(&mut self, t: f64, input: f64, output: f64) {
        if !(t.is_finite() && input.is_finite() && output.is_finite()) {
            self.skipped_non_finite += 1;
            return;
        }
        let (s, c) = basis_at(self.omega, t);
        self.basis.add(s, c);
        self.input.add(input, s, c);
        self.output.add(output, s, c);
    }

    pub fn input(&self) -> Result<SineEstimate, MeasureError> {
        solve(self.frequency_hz, &self.basis, &self.input)
    }

    pub fn output(&self) -> Result<SineEstimate, MeasureError> {
        solve(self.frequency_hz, &self.basis, &self.output)
    }

    /// Output over input at this frequency.
    pub fn point(&self) -> Result<FrfPoint, MeasureError> {
        frf_point(&self.output()?, &self.input()?)
    }

    pub fn samples(&self) -> usize {
        self.basis.n
    }

    pub fn skipped_non_finite(&self) -> u64 {
        self.skipped_non_finite
    }
}

/// Two FRF points at one frequency from the same samples of one input (a
/// sweep's tip and sensor voltage against the base): exactly the two
/// [`FrfFit`]s that would be pushed the same samples, but the basis (its
/// `sin_cos`) and the input's sums are worked out once a sample while every
/// sample is finite in both. The second fit's copies of them are brought up
/// to date when it is taken out, or when a sample counts for one fit and
/// not the other (from then on the two are pushed apart).
#[derive(Debug, Clone)]
pub struct FrfPair {
    fits: [FrfFit; 2],
    /// The second fit's basis and input are the first's (not yet copied).
    shared: bool,
}

impl FrfPair {
    pub fn new(frequency_hz: f64) -> Result<Self, MeasureError> {
        let fit = FrfFit::new(frequency_hz)?;
        Ok(Self { fits: [fit.clone(), fit], shared: true })
    }

    /// [`FrfFit::push`] of `(t, input, outputs[i])` into fit `i`.
    pub fn push(&mut self, t: f64, input: f64, outputs: [f64; 2]) {
        let common = t.is_finite() && input.is_finite();
        let ok = [common && outputs[0].is_finite(), common && outputs[1].is_finite()];
        if self.shared && ok[0] == ok[1] {
            let [a, b] = &mut self.fits;
            if !ok[0] {
                a.skipped_non_finite += 1;
                b.skipped_non_finite += 1;
                return;
            }
            let (s, c) = basis_at(a.omega, t);
            a.basis.add(s, c);
            a.input.add(input, s, c);
            a.output.add(outputs[0], s, c);
            b.output.add(outputs[1], s, c);
            return;
        }
        self.unshare();
        for (fit, y) in self.fits.iter_mut().zip(outputs) {
            fit.push(t, input, y);
        }
    }

    fn unshare(&mut self) {
        if std::mem::take(&mut self.shared) {
            let [a, b] = &mut self.fits;
            b.basis = a.basis.clone();
            b.input = a.input.clone();
        }
    }

    /// The two fits, as if each had been pushed its samples on its own.
    pub fn into_fits(mut self) -> [FrfFit; 2] {
        self.unshare();
        self.fits
    }
}

/// `Y / X`: the output phasor over the input phasor. Fails if the input has
/// no amplitude or the two were fitted at different frequencies.
pub fn ratio(output: &SineEstimate, input: &SineEstimate) -> Result<Complex64, MeasureError> {
    if output.frequency_hz != input.frequency_hz {
        return Err(MeasureError::InvalidParameter {
            what: "output fit frequency (Hz)",
            value: output.frequency_hz,
            expected: "the same as the input fit's frequency",
        });
    }
    if input.amplitude.is_nan() || input.amplitude <= 0.0 {
        return Err(MeasureError::ZeroReference {
            what: "input amplitude",
            hint: "the base did not move at this frequency: check the excitation",
        });
    }
    Ok(output.phasor() / input.phasor())
}

/// One FRF point from two fits at the same frequency; goodness is the lower of
/// the two.
pub fn frf_point(output: &SineEstimate, input: &SineEstimate) -> Result<FrfPoint, MeasureError> {
    Ok(FrfPoint {
        frequency_hz: input.frequency_hz,
        ratio: ratio(output, input)?,
        goodness: output.goodness.min(input.goodness),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn a_pair_is_the_two_fits_pushed_apart_bit_for_bit() {
        // Two outputs of one input at 3.59 Hz over 2 s at 1500 Hz, with
        // non-finite samples: in both outputs at once (both skip it, still
        // shared), in the input, and late in one output only (the pair
        // splits there). And a pair that never splits.
        let f = 3.59;
        let sample = |k: u32| {
            let t = f64::from(k) / 1500.0;
            let x = 1e-3 * (TAU * f * t).sin() + 2e-5 * (TAU * 11.0 * t).cos();
            (t, x, 3.0 * x + 1e-4 * (TAU * f * t + 0.4).sin(), -250.0 * x + 0.01)
        };
        for split_at in [Some(2400), None] {
            let mut pair = FrfPair::new(f).expect("valid");
            let (mut a, mut b) = (FrfFit::new(f).expect("valid"), FrfFit::new(f).expect("valid"));
            for k in 0..3000 {
                let (t, mut x, mut y0, mut y1) = sample(k);
                match k {
                    100 => (y0, y1) = (f64::NAN, f64::INFINITY),
                    200 => x = f64::NAN,
                    _ if Some(k) == split_at => y1 = f64::NAN,
                    _ => {}
                }
                pair.push(t, x, [y0, y1]);
                a.push(t, x, y0);
                b.push(t, x, y1);
            }
            let [pa, pb] = pair.into_fits();
            assert_eq!(format!("{pa:?}"), format!("{a:?}"), "split at {split_at:?}");
            assert_eq!(format!("{pb:?}"), format!("{b:?}"), "split at {split_at:?}");
            assert_eq!(
                (pb.samples(), pb.skipped_non_finite()),
                (2998 - usize::from(split_at.is_some()), 2 + u64::from(split_at.is_some()))
            );
            assert_eq!(pa.point().expect("fits"), a.point().expect("fits"));
            // The second output is −250 times the input (plus an offset): its ratio.
            let p = pb.point().expect("fits");
            assert!((p.ratio.re + 250.0).abs() < 1e-9 && p.ratio.im.abs() < 1e-9, "{p:?}");
        }
    }

    #[test]
    fn offset_and_phase_on_uneven_samples() {
        // x = 0.3 + 2 sin(2π·5 t − 1) at irregular times over 0.73 s
        // (3.65 cycles): exact recovery needs the full normal equations.
        let mut fit = SineFit::new(5.0).expect("valid");
        let mut t = 0.0;
        let mut k = 0u32;
        while t < 0.73 {
            fit.push(t, 0.3 + 2.0 * (2.0 * PI * 5.0 * t - 1.0).sin());
            k += 1;
            t += 0.001 + 0.0007 * f64::from(k % 3);
        }
        let e = fit.estimate().expect("fit");
        assert!((e.amplitude - 2.0).abs() < 1e-10, "{e:?}");
        assert!((e.phase_rad + 1.0).abs() < 1e-10, "{e:?}");
        assert!((e.offset - 0.3).abs() < 1e-10, "{e:?}");
    }

    #[test]
    fn too_short_or_too_few_is_an_error() {
        let mut fit = SineFit::new(1.0).expect("valid");
        fit.push(0.0, 1.0);
        assert!(matches!(fit.estimate(), Err(MeasureError::TooFewSamples { .. })));
        // 1e-6 of a cycle: sin, cos and 1 are indistinguishable.
        let mut fit = SineFit::new(1.0).expect("valid");
        for k in 0..10 {
            fit.push(f64::from(k) * 1e-7, 1.0 + f64::from(k));
        }
        assert!(matches!(fit.estimate(), Err(MeasureError::IllConditioned { .. })));
    }

    #[test]
    fn phasor_sigma_is_the_scatter_of_repeated_fits() {
        // 400 fits of 1 + 0.3 sin(ωt + 0.4) with white noise of σ = 0.05 over
        // 1000 samples (5.3 cycles): the spread of p about its mean must be
        // the reported σ ≈ σ√(2/n) = 2.236e-3 within the sampling error of
        // 400 draws (±3.5 %; 10 % allowed).
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut ps, mut reported) = (Vec::new(), 0.0);
        for _ in 0..400 {
            let mut fit = SineFit::new(2.1).expect("valid");
            for k in 0..1000 {
                let t = f64::from(k) * 2.5e-3;
                let g = (-2.0 * uniform().max(1e-300).ln()).sqrt() * (TAU * uniform()).cos();
                fit.push(t, 1.0 + 0.3 * (TAU * 2.1 * t + 0.4).sin() + 0.05 * g);
            }
            let e = fit.estimate().expect("fit");
            ps.push(e.phasor().re);
            reported += e.phasor_sigma / 400.0;
        }
        let mean = ps.iter().sum::<f64>() / 400.0;
        let sd = (ps.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / 399.0).sqrt();
        assert!((reported / (0.05 * (2.0f64 / 1000.0).sqrt()) - 1.0).abs() < 0.05, "{reported}");
        assert!((sd / reported - 1.0).abs() < 0.10, "scatter {sd} vs reported {reported}");
    }

    #[test]
    fn constant_channel_has_zero_goodness() {
        let mut fit = SineFit::new(2.0).expect("valid");
        for k in 0..1000 {
            fit.push(f64::from(k) * 1e-3, 4.0);
        }
        let e = fit.estimate().expect("fit");
        assert_eq!(e.goodness, 0.0);
        assert!(e.amplitude < 1e-12 && (e.offset - 4.0).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn ratio_needs_an_input_and_a_common_frequency() {
        let a = SineEstimate {
            frequency_hz: 3.0,
            amplitude: 0.0,
            phase_rad: 0.0,
            offset: 0.0,
            goodness: 1.0,
            samples: 10,
            phasor_sigma: 0.0,
        };
        let b = SineEstimate { amplitude: 1.0, ..a };
        let c = SineEstimate { frequency_hz: 3.1, ..b };
        assert!(matches!(ratio(&b, &a), Err(MeasureError::ZeroReference { .. })));
        assert!(ratio(&b, &c).is_err());
    }

    #[test]
    fn frf_point_serialises_ratio_as_re_im() {
        let p = FrfPoint { frequency_hz: 3.59, ratio: Complex64::new(1.5, -2.0), goodness: 0.99 };
        let v = serde_json::to_value(p).expect("serialise");
        assert_eq!(v["ratio"]["re"], 1.5);
        assert_eq!(v["ratio"]["im"], -2.0);
        assert_eq!(p.magnitude(), 2.5);
    }
}
