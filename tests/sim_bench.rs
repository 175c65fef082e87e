//! The simulated bench against closed-form mechanics: free decay, harmonic
//! base excitation (tip/base transmissibility), base-velocity jumps, the
//! one-sample actuator delay and the smooth stop of the shaker sine.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use avc_tui::bench::sim::SimBench;
use avc_tui::bench::{ActuatorCommand, BaseMotion, BaseState, Bench};
use avc_tui::excitation::Sine;
use avc_tui::model::{CalibrationReport, ModalModel, Mode};
use avc_tui::profile::{Chain, IdealChain};
use num_complex::Complex64;

const RATE: f64 = 1000.0;
const TAU: f64 = std::f64::consts::TAU;

fn mode(frequency_hz: f64, zeta: f64) -> Mode {
    Mode {
        frequency_hz,
        damping_ratio: zeta,
        tip_shape: 8.0,
        participation: 0.12,
        actuator_coupling: 1e-3,
        sensor_coupling: 1e-6,
        sensor_sensitivity: 10.0,
    }
}

fn model(modes: Vec<Mode>) -> ModalModel {
    ModalModel {
        modes,
        sensor_corner_rad_s: 17.4,
        length_m: 0.272,
        calibration: CalibrationReport { uncalibrated_first_mode_hz: 3.1, stiffness_scale: 1.34 },
    }
}

fn ideal() -> Chain {
    Chain::Ideal(IdealChain { noise: None })
}

/// Free response of one damped mode from `(p0, 0)`.
fn free_p(p0: f64, wn: f64, zeta: f64, t: f64) -> f64 {
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    p0 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin())
}

#[test]
fn free_decay_follows_the_analytic_envelope_at_its_peaks() {
    let (f, zeta, phi, p0) = (3.59, 0.006, 8.0, 1.0e-3 / 8.0);
    let m = model(vec![mode(f, zeta)]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    bench.set_modal_state(0, p0, 0.0).unwrap();
    let wn = TAU * f;
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let mut rel = vec![phi * p0];
    for _ in 0..30_000 {
        bench.read().unwrap();
        let t = bench.truth().unwrap();
        // The whole trajectory, sample by sample: the ZOH of a free system is exact.
        let expect = phi * free_p(p0, wn, zeta, t.time_s);
        assert!((t.tip_m - t.base_m - expect).abs() < 1e-12, "t = {}: {} vs {expect}", t.time_s, t.tip_m);
        rel.push(t.tip_m - t.base_m);
    }
    // Positive peaks, refined with a parabola, against φ P0 e^{−ζωt} at t = 2πm/ω_d.
    let mut peaks = 0;
    for k in 1..rel.len() - 1 {
        let (y0, y1, y2) = (rel[k - 1], rel[k], rel[k + 1]);
        if y1 > y0 && y1 >= y2 && y1 > 0.0 {
            let delta = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2);
            let t_peak = (k as f64 + delta) / RATE;
            let y_peak = y1 - 0.25 * (y0 - y2) * delta;
            let m_index = (t_peak * wd / TAU).round();
            assert!((t_peak - m_index * TAU / wd).abs() < 2e-6, "peak {m_index} at {t_peak}");
            let envelope = phi * p0 * (-zeta * wn * m_index * TAU / wd).exp();
            assert!((y_peak / envelope - 1.0).abs() < 1e-6, "peak {m_index}: {y_peak} vs {envelope}");
            peaks += 1;
        }
    }
    // 30 s at 3.5899 Hz: 107 positive peaks after the initial one.
    assert_eq!(peaks, 107);
}

#[test]
fn two_modes_decay_independently() {
    let (f1, f2, z1, z2) = (3.59, 22.8, 0.006, 0.01);
    let mut m2 = mode(f2, z2);
    m2.tip_shape = -7.5;
    let m = model(vec![mode(f1, z1), m2]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    let (p1, p2) = (1e-4, 2e-5);
    bench.set_modal_state(0, p1, 0.0).unwrap();
    bench.set_modal_state(1, p2, 0.0).unwrap();
    assert!(bench.set_modal_state(2, 1.0, 0.0).is_err());
    for _ in 0..5000 {
        bench.read().unwrap();
        let t = bench.truth().unwrap();
        let expect = 8.0 * free_p(p1, TAU * f1, z1, t.time_s) - 7.5 * free_p(p2, TAU * f2, z2, t.time_s);
        assert!((t.tip_m - expect).abs() < 1e-12, "t = {}", t.time_s);
    }
}

/// Least-squares amplitude of `a sin ωt + b cos ωt` through the samples.
fn fitted_amplitude(t: &[f64], y: &[f64], w: f64) -> f64 {
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&ti, &yi) in t.iter().zip(y) {
        let (s, c) = (w * ti).sin_cos();
        ss += s * s;
        sc += s * c;
        cc += c * c;
        ys += yi * s;
        yc += yi * c;
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det;
    let b = (yc * ss - ys * sc) / det;
    a.hypot(b)
}

#[test]
fn kp_zero_sine_response_matches_the_transmissibility() {
    let (fn_hz, zeta, phi, gamma) = (3.59, 0.006, 8.0, 0.12);
    let m = model(vec![mode(fn_hz, zeta)]);
    let wn = TAU * fn_hz;
    let amplitude = 1.0e-3;
    for f in [1.5, 3.0, 3.59, 4.2, 6.75] {
        let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
        bench.set_base_motion(Some(Box::new(Sine::new(f, amplitude).unwrap()))).unwrap();
        // 150 s: the start transient decays by e^{−ζωₙ·150} ≈ 2e-9.
        let (mut ts, mut tips) = (Vec::new(), Vec::new());
        for k in 0..160_000 {
            bench.read().unwrap();
            bench.write(ActuatorCommand::SAFE).unwrap();
            if k >= 150_000 {
                let t = bench.truth().unwrap();
                ts.push(t.time_s);
                tips.push(t.tip_m);
            }
        }
        let w = TAU * f;
        let measured = fitted_amplitude(&ts, &tips, w) / amplitude;
        // |1 + φΓω²/(ωₙ² − ω² + 2jζωₙω)| (model notes §3, Fig 8).
        let expect = (Complex64::new(1.0, 0.0)
            + phi * gamma * w * w / Complex64::new(wn * wn - w * w, 2.0 * zeta * wn * w))
        .norm();
        assert!((measured / expect - 1.0).abs() < 0.005, "{f} Hz: {measured} vs {expect}");
    }
}

/// A base moving at constant velocity from its start: no acceleration at all,
/// only the velocity jump at the start.
struct ConstantVelocity(f64);

impl BaseMotion for ConstantVelocity {
    fn state(&self, t: f64) -> BaseState {
        BaseState { displacement_m: self.0 * t, velocity_m_s: self.0, acceleration_m_s2: 0.0 }
    }
}

#[test]
fn base_velocity_jumps_are_exact_impulses() {
    // Undamped mode, no sensor feedback: P̈ = −ωₙ²P − Γ a_b.
    let (f, gamma, phi, v) = (3.59, 0.12, 8.0, 0.01);
    let m = model(vec![mode(f, 0.0)]);
    let wn = TAU * f;
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    bench.set_base_motion(Some(Box::new(ConstantVelocity(v)))).unwrap();
    // The start is an acceleration impulse v·δ(t): Ṗ(0⁺) = −Γ v, so P = −Γ v sin(ωₙt)/ωₙ.
    assert!((bench.state()[1] + gamma * v).abs() < 1e-15);
    for _ in 0..1000 {
        bench.read().unwrap();
        let t = bench.truth().unwrap();
        let p = -gamma * v * (wn * t.time_s).sin() / wn;
        assert!((t.base_m - v * t.time_s).abs() < 1e-15);
        assert!((t.tip_m - t.base_m - phi * p).abs() < 1e-12, "t = {}", t.time_s);
    }
    // Dead stop at t_s = 1 s: Ṗ jumps by +Γ v, the base stays at v·t_s.
    let ts = bench.time_s();
    let p_s = -gamma * v * (wn * ts).sin() / wn;
    let pd_s = -gamma * v * (wn * ts).cos() + gamma * v;
    bench.set_base_motion(None).unwrap();
    for _ in 0..1000 {
        bench.read().unwrap();
        let t = bench.truth().unwrap();
        let tau = t.time_s - ts;
        let p = p_s * (wn * tau).cos() + pd_s / wn * (wn * tau).sin();
        assert!((t.base_m - v * ts).abs() < 1e-15);
        assert_eq!(t.base_accel_m_s2, 0.0);
        assert!((t.tip_m - t.base_m - phi * p).abs() < 1e-12, "t = {}", t.time_s);
    }
}

#[test]
fn commands_act_one_sample_late() {
    // ζ = 0 and Kp-free: from rest, a command held over one period gives
    // P = χ u (1 − cos ωₙT)/ωₙ² (the ZOH step response of the oscillator).
    let (f, chi) = (3.59, 1e-3);
    let m = model(vec![mode(f, 0.0)]);
    let wn = TAU * f;
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    bench.read().unwrap(); // sample t₁
    bench.write(ActuatorCommand { volts: [100.0, 20.0] }).unwrap();
    bench.read().unwrap(); // t₂: the period t₁→t₂ still had 0 V
    assert_eq!(bench.truth().unwrap().applied_v, [0.0, 0.0]);
    assert_eq!(bench.state()[0], 0.0);
    bench.write(ActuatorCommand::SAFE).unwrap();
    bench.read().unwrap(); // t₃: the command held over [t₂, t₃)
    assert_eq!(bench.truth().unwrap().applied_v, [100.0, 20.0]);
    let expect = chi * 80.0 * (1.0 - (wn / RATE).cos()) / (wn * wn);
    assert!((bench.state()[0] / expect - 1.0).abs() < 1e-9, "{} vs {expect}", bench.state()[0]);
    bench.read().unwrap();
    assert_eq!(bench.truth().unwrap().applied_v, [0.0, 0.0]);
}

#[test]
fn make_safe_zeroes_the_applied_and_the_pending_command() {
    let m = model(vec![mode(3.59, 0.006)]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    bench.read().unwrap();
    bench.write(ActuatorCommand { volts: [50.0, 0.0] }).unwrap();
    bench.read().unwrap();
    bench.make_safe().unwrap();
    bench.make_safe().unwrap();
    bench.read().unwrap();
    bench.read().unwrap();
    assert_eq!(bench.truth().unwrap().applied_v, [0.0, 0.0]);
    assert_eq!(bench.state()[0], 0.0, "the 50 V never reached the plant");
}

#[test]
fn stopping_sine_brings_the_base_to_rest_and_ends_the_motion() {
    let m = model(vec![mode(3.59, 0.006)]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    let sine = Sine::new(3.59, 1e-3).unwrap().stopping_at(2.0, 0.05).unwrap();
    let rest = sine.rest_position_m().unwrap();
    bench.set_base_motion(Some(Box::new(sine))).unwrap();
    let mut max_accel: f64 = 0.0;
    for _ in 0..3000 {
        bench.read().unwrap();
        let t = bench.truth().unwrap();
        max_accel = max_accel.max(t.base_accel_m_s2.abs());
        if t.time_s >= 2.05 - 1e-9 {
            assert!((t.base_m - rest).abs() < 1e-18, "{} vs {rest}", t.base_m);
            assert!(t.base_accel_m_s2.abs() < 1e-9, "{}", t.base_accel_m_s2);
        }
    }
    // Sine peak acceleration A ω² = 1e-3·(2π·3.59)² = 0.5088 m/s²; the ramp's
    // deceleration stays within a few times that.
    let aw2 = 1e-3 * (TAU * 3.59).powi(2);
    assert!(max_accel < 4.0 * aw2, "{max_accel}");
}

#[test]
fn reset_returns_to_rest() {
    let m = model(vec![mode(3.59, 0.006)]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    bench.set_base_motion(Some(Box::new(Sine::new(3.0, 1e-3).unwrap()))).unwrap();
    for _ in 0..100 {
        bench.read().unwrap();
    }
    bench.reset();
    assert_eq!(bench.time_s(), 0.0);
    assert!(bench.state().iter().all(|&x| x == 0.0));
    bench.read().unwrap();
    let t = bench.truth().unwrap();
    assert_eq!((t.base_m, t.tip_m), (0.0, 0.0));
}

#[test]
fn invalid_set_ups_are_errors() {
    let m = model(vec![mode(3.59, 0.006)]);
    assert!(SimBench::new(&m, &ideal(), 0.0).is_err());
    assert!(SimBench::new(&m, &ideal(), f64::NAN).is_err());
    let empty = model(vec![]);
    let err = SimBench::new(&empty, &ideal(), RATE).err().unwrap();
    assert!(err.to_string().contains("no modes"), "{err}");
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    assert!(bench.set_modal_state(0, f64::NAN, 0.0).is_err());
    assert!(bench.describe().contains("ideal"));
}

#[test]
fn the_shipped_profile_builds_a_simulated_loop() {
    use avc_tui::control::{ControlLoop, FreeDecay};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml");
    let profile: avc_tui::profile::Profile = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let m = model(vec![mode(3.59, 0.006)]);
    let mut lp = ControlLoop::simulated(&m, &profile).unwrap();
    assert_eq!(lp.sample_rate_hz(), 1500.0);
    assert_eq!(lp.controller().kp(), 120.0);
    assert!(!lp.controller().is_armed());
    assert!(lp.bench().describe().contains("rpi chain"));
    // The profile's 350 V limit sits just below the Pi's PWM full scale
    // 3.3·106.07 = 350.031 V: the highest duty step at or below it is 999/1000,
    // i.e. 349.681 V.
    assert!((lp.bench().chain().output_limit_v() - 0.999 * 3.3 * 106.07).abs() < 1e-9);
    let v = lp.run_procedure(&mut FreeDecay::new(1.0), &mut |_| {}).unwrap();
    assert_eq!(v["samples"], 1500);
}

/// The base at constant velocity for `end_s`, then at rest where it got to:
/// a motion that relies on the default `BaseMotion::end_velocity_m_s`.
struct ConstantVelocityFor {
    v: f64,
    end_s: f64,
    /// `false`: the same motion without an end (for the explicit stop).
    ends: bool,
}

impl BaseMotion for ConstantVelocityFor {
    fn state(&self, t: f64) -> BaseState {
        if self.ends && t >= self.end_s {
            BaseState { displacement_m: self.v * self.end_s, ..BaseState::default() }
        } else {
            BaseState { displacement_m: self.v * t.max(0.0), velocity_m_s: self.v, acceleration_m_s2: 0.0 }
        }
    }
    fn duration_s(&self) -> Option<f64> {
        self.ends.then_some(self.end_s)
    }
}

/// Runs `ends_itself` for `total_s` on one bench and `endless` on another,
/// stopping the second explicitly at `stop_s`; returns the largest difference
/// of the relative tip, and the relative tip of the first at the end.
fn own_end_against_explicit_stop(
    ends_itself: Box<dyn BaseMotion>,
    endless: Box<dyn BaseMotion>,
    stop_s: f64,
    total_s: f64,
) -> (f64, f64) {
    let m = model(vec![mode(3.59, 0.006)]);
    let mut own = SimBench::new(&m, &ideal(), RATE).unwrap();
    let mut explicit = SimBench::new(&m, &ideal(), RATE).unwrap();
    own.set_base_motion(Some(ends_itself)).unwrap();
    explicit.set_base_motion(Some(endless)).unwrap();
    let stop_tick = (stop_s * RATE).round() as u64;
    let (mut worst, mut last_rel): (f64, f64) = (0.0, 0.0);
    for k in 1..=(total_s * RATE).round() as u64 {
        own.read().unwrap();
        explicit.read().unwrap();
        if k == stop_tick {
            explicit.set_base_motion(None).unwrap();
        }
        let (a, b) = (own.truth().unwrap(), explicit.truth().unwrap());
        last_rel = a.tip_m - a.base_m;
        worst = worst.max((last_rel - (b.tip_m - b.base_m)).abs()).max((a.base_m - b.base_m).abs());
    }
    (worst, last_rel)
}

#[test]
fn a_motion_that_ends_by_itself_kicks_like_an_explicit_stop() {
    use avc_tui::excitation::Chirp;
    // Chirp 1 → 2 Hz over 2 s, 1 mm: θ(2) = 2π(1·2 + 0.25·2²) = 6π, so it ends
    // at full speed, v = A·2π·2 Hz = 12.566 mm/s. The same sweep rate over 4 s
    // (1 → 3 Hz) is the same motion up to 2 s; stopped there by hand it is the
    // dead stop the first one must make by itself.
    let ends = Chirp::new(1.0, 2.0, 2.0, 1e-3).unwrap();
    assert!((ends.end_velocity_m_s().unwrap() - 1e-3 * TAU * 2.0).abs() < 1e-15);
    let endless = Chirp::new(1.0, 3.0, 4.0, 1e-3).unwrap();
    let (worst, last) = own_end_against_explicit_stop(Box::new(ends), Box::new(endless), 2.0, 3.0);
    assert!(worst < 1e-12, "own end and explicit stop differ by {worst} m");
    // The kick is not small: the link swings at the millimetre scale afterwards.
    assert!(last.abs() > 1e-4, "{last}");

    // The trait's default end velocity, with an end between two samples
    // (0.5004 s: the bench stops it at the next sample, 0.501 s).
    let v = 0.01;
    let ends = ConstantVelocityFor { v, end_s: 0.5004, ends: true };
    assert!((ends.end_velocity_m_s().unwrap() - v).abs() < 1e-15);
    let (worst, _) = own_end_against_explicit_stop(
        Box::new(ends),
        Box::new(ConstantVelocityFor { v, end_s: 0.5004, ends: false }),
        0.501,
        1.5,
    );
    // The base itself differs by v·(0.501 − 0.5004) = 6 µm (one holds where the
    // motion ended, the other where it was stopped); the kick is the same.
    assert!((worst - v * 0.0006).abs() < 1e-12, "{worst}");
}

/// A motion whose velocity turns NaN after 10 ms.
struct GoesBad;

impl BaseMotion for GoesBad {
    fn state(&self, t: f64) -> BaseState {
        let v = if t > 0.01 { f64::NAN } else { 0.0 };
        BaseState { displacement_m: 0.0, velocity_m_s: v, acceleration_m_s2: 0.0 }
    }
}

#[test]
fn a_non_finite_outgoing_state_refuses_the_switch() {
    let m = model(vec![mode(3.59, 0.006)]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    bench.set_base_motion(Some(Box::new(GoesBad))).unwrap();
    for _ in 0..20 {
        bench.read().unwrap();
    }
    let err = bench.set_base_motion(None).unwrap_err().to_string();
    assert!(err.contains("non-finite"), "{err}");
    assert!(bench.state().iter().all(|x| x.is_finite()), "{:?}", bench.state());
    let err = bench.set_base_motion(Some(Box::new(Sine::new(3.0, 1e-3).unwrap()))).unwrap_err();
    assert!(err.to_string().contains("non-finite"), "{err}");
    assert!(bench.state().iter().all(|x| x.is_finite()), "{:?}", bench.state());
}

#[test]
fn the_energy_bound_at_rest_is_the_closed_form_and_holds_at_every_later_sample() {
    // Two modes, at rest on a still base: the bound is Σ |φₙ| √(Pₙ² + Ṗₙ²/ωₙ²)
    // (raised by 10⁻⁶ of itself), it never grows, and |tip − base| never
    // exceeds it at any later sample.
    let m = model(vec![mode(3.59, 0.006), mode(22.5, 0.01)]);
    let mut bench = SimBench::new(&m, &ideal(), RATE).unwrap();
    let (p1, v1, p2, v2) = (1.0e-4, -2.0e-3, -3.0e-6, 5.0e-4);
    bench.set_modal_state(0, p1, v1).unwrap();
    bench.set_modal_state(1, p2, v2).unwrap();
    let (w1, w2) = (TAU * 3.59, TAU * 22.5);
    // By hand: mode 1 √(1e-8 + (2e-3/22.5566)²) = 1.33647e-4, mode 2
    // √(9e-12 + (5e-4/141.372)²) = 4.63776e-6; both times φ = 8.
    let by_hand = 8.0 * ((p1 * p1 + (v1 / w1).powi(2)).sqrt() + (p2 * p2 + (v2 / w2).powi(2)).sqrt());
    assert!((by_hand / (8.0 * (1.33647e-4 + 4.63776e-6)) - 1.0).abs() < 1e-5, "{by_hand}");
    let first = bench.relative_tip_bound_at_rest_m().expect("at rest, no voltage: a bound");
    assert!((first / (by_hand * (1.0 + 1e-6)) - 1.0).abs() < 1e-12, "{first} vs {by_hand}");
    let mut last = first;
    let mut closest = f64::INFINITY;
    for _ in 0..20_000 {
        bench.read().unwrap();
        let t = bench.truth().unwrap();
        let bound = bench.relative_tip_bound_at_rest_m().unwrap();
        assert!(bound <= last, "the bound grew: {bound} after {last}");
        let rel = (t.tip_m - t.base_m).abs();
        assert!(rel <= first && rel <= bound, "|tip − base| {rel} above the bound {bound}");
        closest = closest.min(bound - rel);
        last = bound;
    }
    // It is tight: at a peak the tip comes within a few % of it.
    assert!(closest < 0.05 * last, "{closest} vs {last}");
    // After 20 s mode 2 is gone (e^(−0.01·141.37·20) ≈ 10⁻¹²) and mode 1's
    // energy norm has decayed as its envelope, e^(−ζωt) = e^(−0.006·22.557·20) = 0.0667.
    let envelope = 8.0 * 1.33647e-4 * (-0.006 * w1 * 20.0_f64).exp();
    // (The norm wobbles about the envelope by about ζ within each period.)
    assert!((last / envelope - 1.0).abs() < 0.01, "{last} vs the envelope {envelope}");
    // No bound while a voltage is pending or applied, or while the base moves.
    bench.write(ActuatorCommand { volts: [1.0, 0.0] }).unwrap();
    assert_eq!(bench.relative_tip_bound_at_rest_m(), None, "a voltage pending");
    bench.read().unwrap();
    assert_eq!(bench.relative_tip_bound_at_rest_m(), None, "a voltage applied");
    bench.make_safe().unwrap();
    assert!(bench.relative_tip_bound_at_rest_m().is_some());
    bench.set_base_motion(Some(Box::new(Sine::new(3.59, 1e-4).unwrap()))).unwrap();
    assert_eq!(bench.relative_tip_bound_at_rest_m(), None, "the base moving");
    bench.set_base_motion(None).unwrap();
    assert!(bench.relative_tip_bound_at_rest_m().is_some(), "the base stopped again");
}
