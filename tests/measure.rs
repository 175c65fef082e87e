//! The measurement analyzers against independent numbers: closed-form decays
//! and resonances, hand arithmetic, and brute-force reference computations.

use std::f64::consts::PI;

use avc_tui::measure::{
    half_power, log_decrement, percent_decrease, AmplitudeMeter, AmplitudeSummary, DecayFit, FrfFit,
    PeakTracker, ResponseKind, SettlingDetector, SineFit, SpreadStats,
};
use num_complex::Complex64;
use proptest::prelude::*;

const FN_HZ: f64 = 3.59;
const FS_HZ: f64 = 1000.0;

/// The bench's first mode after a stop: `A e^{−ζωt} sin(ω_d t)`.
struct Decay {
    amplitude: f64,
    zeta: f64,
}

impl Decay {
    fn omega(&self) -> f64 {
        2.0 * PI * FN_HZ
    }
    fn sigma(&self) -> f64 {
        self.zeta * self.omega()
    }
    fn omega_d(&self) -> f64 {
        self.omega() * (1.0 - self.zeta * self.zeta).sqrt()
    }
    fn at(&self, t: f64) -> f64 {
        self.amplitude * (-self.sigma() * t).exp() * (self.omega_d() * t).sin()
    }
    /// Samples at 1 kHz over `[0, duration_s]`.
    fn samples(&self, duration_s: f64) -> Vec<(f64, f64)> {
        let n = (duration_s * FS_HZ).round() as usize;
        (0..=n).map(|k| k as f64 / FS_HZ).map(|t| (t, self.at(t))).collect()
    }
}

const BENCH_DECAY: Decay = Decay { amplitude: 7.0e-3, zeta: 0.006 };

/// Tiny deterministic generator (Knuth's MMIX LCG), top 53 bits → [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform on [−h, h]: variance h²/3.
    fn uniform(&mut self, h: f64) -> f64 {
        h * (2.0 * self.next_unit() - 1.0)
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------- free decay

#[test]
fn log_decrement_and_decay_fit_recover_zeta_of_a_sampled_decay() {
    let d = &BENCH_DECAY;
    let peaks = PeakTracker::peaks_in(1e-5, -1e-5, d.samples(30.0)).expect("valid levels");
    // 3.59 Hz × 30 s ≈ 107.7 periods; the last excursion may still be open.
    assert!((106..=108).contains(&peaks.len()), "{} peaks", peaks.len());

    // First peak where tan(ω_d t) = ω_d/σ (derivative of e^{−σt} sin ω_d t is zero).
    let t_peak = (d.omega_d() / d.sigma()).atan() / d.omega_d();
    assert!((peaks[0].time_s - t_peak).abs() < 1e-6, "{} vs {t_peak}", peaks[0].time_s);
    assert!(rel(peaks[0].value, d.at(t_peak)) < 1e-8);

    let heights: Vec<f64> = peaks.iter().map(|p| p.value).collect();
    let ld = log_decrement(&heights).expect("decrement");
    assert_eq!(ld.cycles, peaks.len() - 1);
    // δ = 2πζ/√(1 − ζ²) = 2π·0.006/0.999982 = 0.0376998.
    assert!(rel(ld.decrement, 2.0 * PI * 0.006 / (1.0 - 0.006f64.powi(2)).sqrt()) < 5e-3);
    assert!(rel(ld.damping_ratio, 0.006) < 5e-3, "ζ = {}", ld.damping_ratio);
    // The relation is exact for a viscous decay; what is left is the parabolic
    // peak refinement at 279 samples a period (measured 1.3e-9).
    assert!(rel(ld.damping_ratio, 0.006) < 1e-6, "ζ = {}", ld.damping_ratio);

    let fit = DecayFit::over(&peaks).expect("fit");
    // σ = ζω = 0.006 · 2π · 3.59 = 0.135342 1/s.
    assert!(rel(fit.rate_per_s, 0.135_342) < 5e-3, "σ = {}", fit.rate_per_s);
    assert!(rel(fit.damping_ratio(FN_HZ), 0.006) < 5e-3);
    assert!(rel(fit.damping_ratio_from_spacing(), 0.006) < 5e-3);
    // f_d = 3.59 √(1 − 0.006²) = 3.589935 Hz.
    assert!(rel(fit.damped_frequency_hz, 3.589_935) < 1e-5);
    assert!(fit.r_squared > 0.999_999);
}

#[test]
fn peak_tracker_online_finds_the_same_peaks_as_offline() {
    let d = &BENCH_DECAY;
    let mut tracker = PeakTracker::symmetric(1e-5).expect("valid");
    let mut fit = DecayFit::new();
    let mut n = 0;
    for (t, x) in d.samples(10.0) {
        if let Some(p) = tracker.push(t, x) {
            fit.push(p);
            n += 1;
        }
    }
    let offline =
        DecayFit::over(&PeakTracker::peaks_in(1e-5, -1e-5, d.samples(10.0)).expect("valid")).expect("fit");
    assert_eq!(fit.peaks(), n);
    assert_eq!(fit.result().expect("fit"), offline);
}

// ------------------------------------------------------------------ settling

/// Brute force: the last sample outside the band, then interpolate the entry.
fn settling_reference(samples: &[(f64, f64)], start: f64, band: f64) -> Option<f64> {
    let s: Vec<(f64, f64)> = samples.iter().copied().filter(|&(t, _)| t >= start).collect();
    let last = s.last()?;
    if last.1.abs() >= band {
        return None;
    }
    match s.iter().rposition(|&(_, v)| v.abs() >= band) {
        None => Some(0.0),
        Some(k) => {
            let ((t0, a0), (t1, a1)) = ((s[k].0, s[k].1.abs()), (s[k + 1].0, s[k + 1].1.abs()));
            Some(t0 + (t1 - t0) * (a0 - band) / (a0 - a1) - start)
        }
    }
}

#[test]
fn settling_time_of_a_free_decay_matches_the_envelope_crossing() {
    let d = &BENCH_DECAY;
    let band = 0.35e-3;
    let samples = d.samples(30.0);
    let det = SettlingDetector::over(0.0, band, samples.iter().copied()).expect("valid");
    let ts = det.settling_time().expect("settled");
    // Envelope crossing: t* = ln(A/band)/(ζω) = ln(20)/0.135342 = 2.995732/0.135342 = 22.134 s.
    let t_star = (d.amplitude / band).ln() / d.sigma();
    assert!((t_star - 22.134).abs() < 1e-3);
    let period = 1.0 / FN_HZ;
    assert!((ts - t_star).abs() < period, "ts = {ts}, t* = {t_star}");
    // Tighter: |x| ≤ envelope, so ts ≤ t*; |x| peaks every half period, so the
    // last one above the band is less than T/2 before t*.
    assert!(ts <= t_star + 1.0 / FS_HZ && ts > t_star - 0.5 * period, "ts = {ts}");
    assert!((ts - settling_reference(&samples, 0.0, band).expect("settled")).abs() < 1e-12);
    // 30 s record: inside for 30 − ts ≈ 7.9 s, far more than 3 periods.
    assert!((det.settled_for() - (30.0 - ts)).abs() < 1e-9);
    assert_eq!(det.settling_time_with_margin(3.0 * period), Some(ts));

    // The same decay cut 50 ms after the entry: settled, but not honestly.
    let cut: Vec<(f64, f64)> = samples.iter().copied().filter(|&(t, _)| t <= ts + 0.05).collect();
    let short = SettlingDetector::over(0.0, band, cut).expect("valid");
    assert_eq!(short.settling_time(), Some(ts));
    assert!(short.settled_for() < 0.051);
    assert_eq!(short.settling_time_with_margin(3.0 * period), None);
}

#[test]
fn settling_measured_from_a_later_stop_is_relative_to_it() {
    // The decay starts at 12.5 s into the run: same settling time, shifted clock.
    let d = &BENCH_DECAY;
    let shifted = d.samples(30.0).into_iter().map(|(t, x)| (t + 12.5, x));
    let mut pre: Vec<(f64, f64)> = (0..12_500).map(|k| (k as f64 / FS_HZ, 5e-3)).collect();
    pre.extend(shifted);
    let base = SettlingDetector::over(0.0, 0.35e-3, d.samples(30.0)).expect("valid");
    let late = SettlingDetector::over(12.5, 0.35e-3, pre).expect("valid");
    let (a, b) = (base.settling_time().expect("settled"), late.settling_time().expect("settled"));
    assert!((a - b).abs() < 1e-9, "{a} vs {b}");
}

#[test]
fn settling_on_a_dead_zone_sensor_voltage_with_a_tiny_band() {
    // The Pi chain's channel: only what exceeds the 0.6 V diode drop passes,
    // exactly 0 otherwise. 7 V start (≈ 1 V/mm × 7 mm), same ζ.
    let v = Decay { amplitude: 7.0, zeta: 0.006 };
    let drop = 0.6;
    let samples: Vec<(f64, f64)> =
        v.samples(30.0).into_iter().map(|(t, x)| (t, if x > drop { x } else { 0.0 })).collect();
    let det = SettlingDetector::over(0.0, 1e-6, samples.iter().copied()).expect("valid");
    let ts = det.settling_time().expect("settled");
    // The positive envelope reaches the drop at ln(7/0.6)/σ = 2.456736/0.135342 = 18.152 s;
    // the last excursion above it ends less than one period before that.
    let t_d = (7.0f64 / drop).ln() / v.sigma();
    assert!((t_d - 18.152).abs() < 1e-3);
    assert!(ts <= t_d && ts > t_d - 1.0 / FN_HZ, "ts = {ts}, t_d = {t_d}");
    assert!((ts - settling_reference(&samples, 0.0, 1e-6).expect("settled")).abs() < 1e-12);
}

proptest! {
    #[test]
    fn settling_online_equals_brute_force(
        values in prop::collection::vec(-2.0f64..2.0, 1..200),
        start in 0.0f64..50.0,
        band in 0.05f64..1.5,
    ) {
        let samples: Vec<(f64, f64)> =
            values.iter().enumerate().map(|(k, &v)| (k as f64 * 0.5, v)).collect();
        let det = SettlingDetector::over(start, band, samples.iter().copied()).expect("valid");
        let want = settling_reference(&samples, start, band);
        match (det.settling_time(), want) {
            (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
            (a, b) => prop_assert_eq!(a, b),
        }
    }
}

// ----------------------------------------------------------- spread, decrease

#[test]
fn spread_stats_hand_numbers() {
    // Mean 12.0/5 = 2.4; deviations −0.3, 0.1, −0.1, 0.5, −0.2; squares sum to
    // 0.09 + 0.01 + 0.01 + 0.25 + 0.04 = 0.40; sample variance 0.40/4 = 0.1.
    let s = SpreadStats::from_values(&[2.1, 2.5, 2.3, 2.9, 2.2]).expect("values");
    assert_eq!(s.n, 5);
    assert!((s.mean - 2.4).abs() < 1e-12);
    assert!((s.std - 0.1f64.sqrt()).abs() < 1e-12);
    assert_eq!((s.min, s.max, s.median), (2.1, 2.9, 2.3));
    // Even count: median of 2 and 3; deviations ±1.5, ±0.5 → 5/3.
    let s = SpreadStats::from_values(&[1.0, 4.0, 2.0, 3.0]).expect("values");
    assert_eq!((s.mean, s.median), (2.5, 2.5));
    assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
}

#[test]
fn percent_decrease_hand_numbers() {
    // 100 (1 − 0.71/7.0) = 100 · 6.29/7 = 89.857142857 %.
    assert!((percent_decrease(7.0, 0.71).expect("valid") - 89.857_142_857).abs() < 1e-8);
    // The paper's 85.4 % at Kp = 3040: 7.0 mm → 1.022 mm, 100 · 5.978/7 = 85.4 %.
    assert!((percent_decrease(7.0e-3, 1.022e-3).expect("valid") - 85.4).abs() < 1e-9);
    assert_eq!(percent_decrease(3.0, 0.0).expect("valid"), 100.0);
}

// ----------------------------------------------------------------- amplitude

#[test]
fn amplitude_meter_follows_a_drop_and_gives_the_decrease() {
    // 7 mm until 10 s, then 0.71 mm, phase-continuous, at the bench frequency.
    let w = 2.0 * PI * FN_HZ;
    let window = 5.0 / FN_HZ;
    let mut m = AmplitudeMeter::new(window).expect("valid");
    let mut before = None;
    for k in 0..20_000 {
        let t = k as f64 / FS_HZ;
        let a = if t < 10.0 { 7.0e-3 } else { 0.71e-3 };
        m.push(t, a * (w * t).sin());
        if k == 9_999 {
            before = m.summary();
        }
    }
    let (before, after) = (before.expect("samples"), m.summary().expect("samples"));
    // Sampling can miss the crest by half a sample: cos(π f/fs) = cos(0.011278) = 0.999936.
    let crest = (PI * FN_HZ / FS_HZ).cos();
    for (s, a) in [(before, 7.0e-3), (after, 0.71e-3)] {
        assert!(s.half_peak_to_peak <= a * (1.0 + 1e-12) && s.half_peak_to_peak >= a * crest, "{s:?}");
        // 5 periods, not quite a whole number of samples: within 1/(4π·5) = 1.6 %.
        assert!(rel(s.rms_amplitude, a) < 1.0 / (4.0 * PI * 5.0), "{s:?}");
    }
    // The window holds samples with t > t_last − 5 T: 1392 or 1393 of them.
    assert!((1392..=1393).contains(&after.samples), "{}", after.samples);
    let dec = percent_decrease(before.rms_amplitude, after.rms_amplitude).expect("valid");
    assert!((dec - 89.857).abs() < 0.01, "{dec}");
}

#[test]
fn amplitude_meter_memory_stays_bounded_and_sums_do_not_drift() {
    // Ten simulated minutes at 1 kHz of a 1 mV ripple on a 2 V offset: the
    // window stays one period long and its RMS agrees with a fresh two-pass
    // computation over the same samples.
    let w = 2.0 * PI * FN_HZ;
    let window = 1.0 / FN_HZ;
    let mut m = AmplitudeMeter::new(window).expect("valid");
    let mut largest = 0;
    let n = 600_000;
    let x = |k: usize| {
        let t = k as f64 / FS_HZ;
        (t, 2.0 + 1e-3 * (w * t).sin())
    };
    for k in 0..n {
        let (t, v) = x(k);
        m.push(t, v);
        largest = largest.max(m.len());
    }
    assert!(largest <= (window * FS_HZ).ceil() as usize + 1, "{largest}");
    let kept: Vec<f64> = (n - m.len()..n).map(|k| x(k).1).collect();
    let fresh = AmplitudeSummary::from_values(&kept).expect("values");
    let online = m.summary().expect("samples");
    assert!(rel(online.rms_amplitude, fresh.rms_amplitude) < 1e-9, "{online:?} vs {fresh:?}");
    assert!(rel(online.mean, 2.0) < 1e-6);
    assert_eq!(online.half_peak_to_peak, fresh.half_peak_to_peak);
}

// ------------------------------------------------------------------ sine fit

/// Samples of `x(t)` at 1 kHz over `cycles` periods of `f`.
fn sampled(f: f64, cycles: f64, mut x: impl FnMut(f64) -> f64) -> Vec<(f64, f64)> {
    let n = (cycles / f * FS_HZ).floor() as usize;
    (0..n).map(|k| k as f64 / FS_HZ).map(|t| (t, x(t))).collect()
}

#[test]
fn sine_fit_of_a_pure_sine_over_a_fractional_number_of_cycles() {
    let w = 2.0 * PI * FN_HZ;
    let samples = sampled(FN_HZ, 3.3, |t| 0.2 + 1.7 * (w * t + 0.8).sin());
    let mut fit = SineFit::new(FN_HZ).expect("valid");
    samples.iter().for_each(|&(t, x)| fit.push(t, x));
    let e = fit.estimate().expect("fit");
    assert!((e.amplitude - 1.7).abs() < 1e-9, "{e:?}");
    assert!((e.phase_rad - 0.8).abs() < 1e-9, "{e:?}");
    assert!((e.offset - 0.2).abs() < 1e-9, "{e:?}");
    assert!(e.goodness > 0.999_999, "{e:?}");
    assert_eq!(e.samples, samples.len());

    // Why least squares: the lock-in average (2/n) Σ x·sin, (2/n) Σ x·cos over
    // 3.3 cycles with that offset is off by more than a percent.
    let n = samples.len() as f64;
    let p: f64 = samples.iter().map(|&(t, x)| x * (w * t).sin()).sum::<f64>() * 2.0 / n;
    let q: f64 = samples.iter().map(|&(t, x)| x * (w * t).cos()).sum::<f64>() * 2.0 / n;
    assert!(rel(p.hypot(q), 1.7) > 0.01);
}

#[test]
fn sine_fit_with_pseudo_noise_stays_within_its_statistical_bound() {
    // Uniform noise on ±0.1 around a unit sine: σ² = 0.01/3 = 0.003333.
    // Expected goodness = (A²/2)/(A²/2 + σ²) = 0.5/0.503333 = 0.993377.
    // Least squares with n samples over several cycles: each of p, q has
    // standard error σ √(2/n); n = 919 → 0.057735 · 0.046651 = 0.0026934, so
    // amplitude error and (amplitude × phase error) are bounded at 5 standard
    // errors by 0.0135. The residual variance of n uniform draws has relative
    // standard error √(4/45)/√n ·3 = 0.0295, i.e. 0.0002 in goodness: 0.001 is 5σ.
    let w = 2.0 * PI * FN_HZ;
    let mut rng = Lcg(0x5eed_1234);
    let samples = sampled(FN_HZ, 3.3, |t| (w * t - 0.4).sin() + rng.uniform(0.1));
    assert_eq!(samples.len(), 919);
    let mut fit = SineFit::new(FN_HZ).expect("valid");
    samples.iter().for_each(|&(t, x)| fit.push(t, x));
    let e = fit.estimate().expect("fit");
    assert!(e.goodness < 1.0 - 1e-3);
    assert!((e.goodness - 0.993_377).abs() < 1e-3, "{e:?}");
    assert!((e.amplitude - 1.0).abs() < 0.0135, "{e:?}");
    assert!((e.phase_rad + 0.4).abs() < 0.0135, "{e:?}");
    assert!(e.offset.abs() < 5.0 * 0.057_735 / (919f64).sqrt(), "{e:?}");
}

#[test]
fn sine_fit_goodness_with_a_third_harmonic() {
    // 4 Hz at 1 kHz: 250 samples a cycle, 10 whole cycles, so the discrete
    // sines are exactly orthogonal. Variance 0.5 + 0.005, the fit explains
    // 0.5: goodness 0.5/0.505 = 0.990099.
    let w = 2.0 * PI * 4.0;
    let samples = sampled(4.0, 10.0, |t| (w * t).sin() + 0.1 * (3.0 * w * t).sin());
    assert_eq!(samples.len(), 2500);
    let mut fit = SineFit::new(4.0).expect("valid");
    samples.iter().for_each(|&(t, x)| fit.push(t, x));
    let e = fit.estimate().expect("fit");
    assert!((e.goodness - 0.5 / 0.505).abs() < 1e-9, "{e:?}");
    assert!((e.amplitude - 1.0).abs() < 1e-9 && e.phase_rad.abs() < 1e-9, "{e:?}");
}

#[test]
fn frf_point_of_a_known_transfer() {
    // Base 1.5 mm at phase 0.3; tip |H| = 12.5 lagging by 1.1 rad.
    let w = 2.0 * PI * FN_HZ;
    let h = Complex64::from_polar(12.5, -1.1);
    let mut fit = FrfFit::new(FN_HZ).expect("valid");
    for (t, _) in sampled(FN_HZ, 4.7, |_| 0.0) {
        let base = 1.5e-3 * (w * t + 0.3).sin();
        let tip = 1.5e-3 * h.norm() * (w * t + 0.3 + h.arg()).sin();
        fit.push(t, base, tip);
    }
    let p = fit.point().expect("point");
    assert_eq!(p.frequency_hz, FN_HZ);
    assert!((p.ratio - h).norm() / h.norm() < 1e-9, "{p:?}");
    assert!((p.magnitude() - 12.5).abs() < 1e-8 && (p.phase_rad() + 1.1).abs() < 1e-9);
    assert!(p.goodness > 0.999_999);

    // Noise on the output only: the point is as good as its worse channel.
    let mut rng = Lcg(7);
    let mut fit = FrfFit::new(FN_HZ).expect("valid");
    for (t, _) in sampled(FN_HZ, 4.7, |_| 0.0) {
        fit.push(t, (w * t).sin(), 2.0 * (w * t).sin() + rng.uniform(0.5));
    }
    let (i, o, p) = (fit.input().expect("fit"), fit.output().expect("fit"), fit.point().expect("point"));
    assert!(o.goodness < i.goodness);
    assert_eq!(p.goodness, o.goodness);
}

proptest! {
    #[test]
    fn sine_fit_recovers_any_sine_over_at_least_one_and_a_half_cycles(
        f in 0.5f64..20.0,
        cycles in 1.5f64..8.0,
        amplitude in 1e-4f64..10.0,
        phase in -3.1f64..3.1,
        offset in -5.0f64..5.0,
    ) {
        let w = 2.0 * PI * f;
        let mut fit = SineFit::new(f).expect("valid");
        for (t, x) in sampled(f, cycles, |t| offset + amplitude * (w * t + phase).sin()) {
            fit.push(t, x);
        }
        let e = fit.estimate().expect("fit");
        prop_assert!(rel(e.amplitude, amplitude) < 1e-7, "{:?}", e);
        prop_assert!((e.phase_rad - phase).abs() < 1e-7, "{:?}", e);
        prop_assert!((e.offset - offset).abs() < 1e-7 * (1.0 + amplitude), "{:?}", e);
    }
}

// ---------------------------------------------------------------- half-power

/// Receptance of one mode, `1/√((1 − r²)² + (2ζr)²)`, 500 points over 1.5–6.75 Hz.
fn sdof_points(zeta: f64) -> Vec<(f64, f64)> {
    (0..500)
        .map(|k| 1.5 + 5.25 * k as f64 / 499.0)
        .map(|f| {
            let r = f / FN_HZ;
            (f, 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt())
        })
        .collect()
}

#[test]
fn half_power_on_the_analytic_sdof_response() {
    // (ζ, tolerance on ζ, tolerance against the method's closed form): 2 % as
    // asked at ζ = 0.006 and 0.05; at ζ = 0.002 the bandwidth 2ζ f_n = 0.0144 Hz
    // is only 1.4 sample spacings (0.0105 Hz), and the module claims 1 %.
    for (zeta, tol, tol_method) in [(0.006, 0.02, 2e-3), (0.05, 0.02, 1e-4), (0.002, 0.01, 0.01)] {
        let hp = half_power(&sdof_points(zeta)).expect("resolved");
        // Closed form: peak at r = √(1 − 2ζ²), height 1/(2ζ√(1 − ζ²)); half-power
        // points at r² = 1 − 2ζ² ∓ 2ζ√(1 − ζ²).
        let rp = (1.0 - 2.0 * zeta * zeta).sqrt();
        let root = 2.0 * zeta * (1.0 - zeta * zeta).sqrt();
        let (r1, r2) = ((1.0 - 2.0 * zeta * zeta - root).sqrt(), (1.0 - 2.0 * zeta * zeta + root).sqrt());
        let zeta_method = (r2 - r1) / (2.0 * rp);
        assert!(rel(hp.peak_hz, FN_HZ * rp) < 1e-4, "ζ = {zeta}: {hp:?}");
        assert!(rel(hp.natural_hz(ResponseKind::Receptance), FN_HZ) < 1e-3, "ζ = {zeta}: {hp:?}");
        assert!(rel(hp.peak_magnitude, 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt())) < 1e-3);
        assert!(rel(hp.damping_ratio, zeta) < tol, "ζ = {zeta}: {hp:?}");
        // The interpolation against the method's own closed-form result, its
        // O(ζ²) bias excluded: what is left is the sampling of the curve.
        assert!(rel(hp.damping_ratio, zeta_method) < tol_method, "ζ = {zeta}: {hp:?}");
        assert!(rel(hp.lower_hz, FN_HZ * r1) < 1e-3 && rel(hp.upper_hz, FN_HZ * r2) < 1e-3);
    }
    // At ζ = 0.006 the raw peak is already within 0.1 % of f_n
    // (√(1 − 2·0.006²) = 0.999964).
    let hp = half_power(&sdof_points(0.006)).expect("resolved");
    assert!(rel(hp.peak_hz, FN_HZ) < 1e-3);
}

#[test]
fn half_power_bias_at_zeta_005_is_order_zeta_squared() {
    // The method's own bias for a receptance at ζ = 0.05: ζ̂/ζ − 1 ≈ 2ζ² = 0.5 %.
    // Worked: r² = 0.995 ∓ 0.0998749 → r1 = 0.9461105, r2 = 1.0463627,
    // (r2 − r1)/(2·0.9974969) = 0.0502519 → +0.504 %.
    let hp = half_power(&sdof_points(0.05)).expect("resolved");
    assert!((hp.damping_ratio - 0.050_251_9).abs() < 2e-6, "{hp:?}");
}
