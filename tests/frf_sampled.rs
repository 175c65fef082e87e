//! Closed-loop frequency responses (continuous, Eqs 18/19/24) and the loop
//! sampled with its one-sample delay, checked against closed forms and
//! against each other.

use std::f64::consts::PI;

use avc_tui::model::frf::{
    continuous_response, continuous_response_weighted, eq18_modal_per_force, eq19_sensor_per_force,
    eq24_sensor_per_force, img, linear_grid, log_grid, phase_deg, re, unwrapped_phase_deg, ContinuousLoop,
    GridError, Lambda, Response,
};
use avc_tui::model::sampled::{
    closed_loop_poles, continuous_closed_loop_poles, equivalent_continuous_pole, spectral_radius,
    stability_limit, SampledError, SampledLoop,
};
use avc_tui::model::{CalibrationReport, ModalModel, Mode};
use num_complex::Complex64;

const CORNER: f64 = 17.4;

fn mode1() -> Mode {
    Mode {
        frequency_hz: 3.59,
        damping_ratio: 0.006,
        tip_shape: 8.0,
        participation: 0.12,
        actuator_coupling: 1e-3,
        sensor_coupling: 1e-6,
        sensor_sensitivity: 10.0,
    }
}

fn mode2() -> Mode {
    Mode {
        frequency_hz: 30.0,
        damping_ratio: 0.006,
        tip_shape: -7.0,
        participation: 0.05,
        actuator_coupling: 6e-3,
        sensor_coupling: 6e-6,
        sensor_sensitivity: 60.0,
    }
}

fn mode3() -> Mode {
    Mode {
        frequency_hz: 90.0,
        damping_ratio: 0.01,
        tip_shape: 6.0,
        participation: 0.03,
        actuator_coupling: 1.5e-2,
        sensor_coupling: 1.5e-5,
        sensor_sensitivity: 150.0,
    }
}

fn model(modes: Vec<Mode>) -> ModalModel {
    ModalModel {
        modes,
        sensor_corner_rad_s: CORNER,
        length_m: 0.272,
        calibration: CalibrationReport { uncalibrated_first_mode_hz: 3.1, stiffness_scale: 1.0 },
    }
}

fn rel(a: Complex64, b: Complex64) -> f64 {
    (a - b).norm() / b.norm()
}

fn omega(f: f64) -> f64 {
    2.0 * PI * f
}

/// Largest relative difference over all outputs of two responses.
fn max_rel(a: &Response, b: &Response) -> f64 {
    let mut e = rel(a.tip_over_base, b.tip_over_base).max(rel(a.sensor_volts_per_m, b.sensor_volts_per_m));
    for (x, y) in a.modal_per_m.iter().zip(&b.modal_per_m) {
        e = e.max(rel(*x, *y));
    }
    e
}

#[test]
fn eq18_and_eq19_match_the_single_mode_continuous_response() {
    let m = model(vec![mode1()]);
    let mode = mode1();
    let grid = log_grid(0.3, 30.0, 301).expect("valid grid");
    for kp in [0.0, 250.0, 1040.0, 5000.0] {
        for &f in &grid {
            let r = continuous_response(&m, kp, f);
            let w = omega(f);
            // Per metre of base displacement the modal force is Γ ω² (a_b = −ω² Y).
            let force = mode.participation * w * w;
            let p_over_f = r.modal_per_m[0] / force;
            let v_over_f = r.sensor_volts_per_m / force;
            let e18 = eq18_modal_per_force(&mode, CORNER, kp, w);
            let e19 = eq19_sensor_per_force(&mode, CORNER, kp, w);
            assert!(rel(p_over_f, e18) < 1e-9, "Eq 18 at {f} Hz, Kp {kp}: {p_over_f} vs {e18}");
            assert!(rel(v_over_f, e19) < 1e-9, "Eq 19 at {f} Hz, Kp {kp}: {v_over_f} vs {e19}");
        }
    }
}

/// RE and IMG at ω = ω_c both equal s/2, and at ω ≫ ω_c RE → s, IMG → s ω_c/ω.
#[test]
fn re_and_img_identified_form() {
    assert!((re(10.0, CORNER, CORNER) - 5.0).abs() < 1e-14);
    assert!((img(10.0, CORNER, CORNER) - 5.0).abs() < 1e-14);
    // ω = 1000 ω_c: RE = 10·1e6/(1e6 + 1) , IMG = 10·1000/(1e6 + 1).
    let w = 1000.0 * CORNER;
    assert!((re(10.0, CORNER, w) - 10.0 * 1e6 / (1e6 + 1.0)).abs() < 1e-12);
    assert!((img(10.0, CORNER, w) - 10.0 * 1e3 / (1e6 + 1.0)).abs() < 1e-12);
    // The physical form of Eqs 15–16 with C = 0.01 F, R = 2.88 Ω, κ = s C.
    let (c, r, s): (f64, f64, f64) = (0.01, 2.88, 10.0);
    let wc = 1.0 / (2.0 * r * c);
    let k = s * c;
    let w: f64 = 20.0;
    let den = (w * c).powi(2) + (1.0 / (2.0 * r)).powi(2);
    assert!((re(s, wc, w) - w * w * c * k / den).abs() < 1e-12);
    assert!((img(s, wc, w) - w * (1.0 / (2.0 * r)) * k / den).abs() < 1e-12);
}

#[test]
fn eq24_reduces_to_eq19_and_matches_a_hand_calculation() {
    let mode = mode1();
    for f in [1.0, 3.59, 6.0] {
        let w = omega(f);
        let a = eq24_sensor_per_force(&mode, CORNER, 520.0, w, Lambda::default());
        let b = eq19_sensor_per_force(&mode, CORNER, 520.0, w);
        assert!(rel(a, b) < 1e-14);
    }
    // At ω = ω_c = 17.4 rad/s: RE = IMG = s/2 = 5. With λ = (1.1, 0.8) and
    // Kp = 1000 (χ Kp = 1): λRE·RE = 5.5, λIMG·IMG = 4.
    // ωn = 2π·3.59 = 22.556635, ωn² = 508.80180, ω² = 302.76,
    // 2ζωnω = 2·0.006·22.556635·17.4 = 4.7098254.
    // D = (508.80180 − 302.76 + 5.5) + j(4.7098254 + 4) = 211.54180 + 8.7098254 j
    // v/F = −(5.5 + 4 j)/D.
    let wn = 2.0 * PI * 3.59;
    let d = Complex64::new(wn * wn - 302.76 + 5.5, 2.0 * 0.006 * wn * 17.4 + 4.0);
    assert!((d.re - 211.54180).abs() < 1e-4 && (d.im - 8.7098254).abs() < 1e-6);
    let expect = -Complex64::new(5.5, 4.0) / d;
    let got = eq24_sensor_per_force(&mode, CORNER, 1000.0, CORNER, Lambda::PAPER_FIT);
    assert!(rel(got, expect) < 1e-12, "{got} vs {expect}");
    // The multi-mode weighted solver reduces to Eq 24 for one mode.
    let m = model(vec![mode]);
    let f = CORNER / (2.0 * PI);
    let r = continuous_response_weighted(&m, 1000.0, f, Lambda::PAPER_FIT);
    let force = mode.participation * CORNER * CORNER;
    assert!(rel(r.sensor_volts_per_m / force, expect) < 1e-12);
    assert!(rel(r.modal_per_m[0] / force, 1.0 / d) < 1e-12);
}

/// Two independent formulations: the state space (2N+1 unknowns) and the
/// modal equations with v eliminated through RE/IMG (N+1 unknowns).
#[test]
fn weighted_modal_solver_with_unit_weights_equals_state_space() {
    let m = model(vec![mode1(), mode2(), mode3()]);
    let lp = ContinuousLoop::new(&m);
    for kp in [0.0, 300.0, 3000.0] {
        for f in log_grid(0.5, 150.0, 120).expect("valid grid") {
            let a = lp.response(kp, f);
            let b = continuous_response_weighted(&m, kp, f, Lambda::default());
            assert!(max_rel(&a, &b) < 1e-9, "{f} Hz Kp {kp}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn without_feedback_sampled_equals_continuous_and_the_closed_form() {
    let m3 = model(vec![mode1(), mode2(), mode3()]);
    for period in [1e-3, 1.0 / 1500.0, 1e-2] {
        let s = SampledLoop::new(&m3, period).expect("valid period");
        for f in log_grid(0.5, 40.0, 150).expect("valid grid") {
            let a = s.response(0.0, f);
            let b = continuous_response(&m3, 0.0, f);
            assert!(max_rel(&a, &b) < 1e-9, "T {period} at {f} Hz: {a:?} vs {b:?}");
        }
    }
    // One mode: T(ω) = 1 + φΓω²/(ωn² − ω² + 2jζωnω), and the sensor
    // v = −s jω/(jω + ω_c) P.
    let mode = mode1();
    let m1 = model(vec![mode]);
    let s = SampledLoop::new(&m1, 1e-3).expect("valid period");
    let wn = mode.omega();
    for f in linear_grid(1.5, 6.75, 200).expect("valid grid") {
        let w = omega(f);
        let p =
            mode.participation * w * w / Complex64::new(wn * wn - w * w, 2.0 * mode.damping_ratio * wn * w);
        let t = 1.0 + mode.tip_shape * p;
        let jw = Complex64::new(0.0, w);
        let v = -mode.sensor_sensitivity * jw / (jw + CORNER) * p;
        let r = s.response(0.0, f);
        assert!(rel(r.tip_over_base, t) < 1e-9, "{f} Hz: {} vs {t}", r.tip_over_base);
        assert!(rel(r.sensor_volts_per_m, v) < 1e-9);
    }
    // Sanity of the closed form itself at resonance: |T| ≈ φΓ/(2ζ) = 8·0.12/0.012 = 80.
    let r = s.response(0.0, 3.59);
    assert!((r.tip_over_base.norm() - 80.0).abs() < 1.5, "{}", r.tip_over_base.norm());
}

/// With feedback the sampled loop differs from the continuous one by the
/// delay: the error falls about ∝ T, and the continuous loop with the gain
/// delayed by e^{−jω·1.5T} (ZOH half sample plus one sample) matches it to
/// O(T²).
#[test]
fn with_feedback_the_difference_is_the_delay() {
    for m in [model(vec![mode1()]), model(vec![mode1(), mode2()])] {
        let lp = ContinuousLoop::new(&m);
        let grid = linear_grid(1.5, 6.75, 80).expect("valid grid");
        let kp = 1040.0;
        let mut undelayed = Vec::new();
        let mut delayed = Vec::new();
        for period in [1e-2, 1e-3, 1e-4] {
            let s = SampledLoop::new(&m, period).expect("valid period");
            let (mut e0, mut e1) = (0.0_f64, 0.0_f64);
            for &f in &grid {
                let r = s.response(kp, f);
                e0 = e0.max(max_rel(&r, &lp.response(kp, f)));
                e1 = e1.max(max_rel(&r, &lp.response_delayed(kp, f, 1.5 * period)));
            }
            undelayed.push(e0);
            delayed.push(e1);
        }
        // The sample delay is measurable at the RPi-like rate.
        assert!(undelayed[1] > 5e-3, "{undelayed:?}");
        for i in 0..2 {
            let ratio = undelayed[i] / undelayed[i + 1];
            assert!((6.0..16.0).contains(&ratio), "error not ∝ T: {undelayed:?}");
            let ratio = delayed[i] / delayed[i + 1];
            assert!(ratio > 50.0, "delayed model not O(T²): {delayed:?}");
        }
        for i in 0..3 {
            assert!(delayed[i] < undelayed[i] / 20.0, "{delayed:?} vs {undelayed:?}");
        }
    }
}

#[test]
fn poles_without_feedback_are_the_discretised_open_loop_eigenvalues() {
    let m = model(vec![mode1(), mode2()]);
    let period = 1e-3;
    let poles = closed_loop_poles(&m, 0.0, period).expect("eigenvalues");
    assert_eq!(poles.len(), 6);
    // Open-loop eigenvalues: −ζωn ± jωn√(1−ζ²) per mode, and −ω_c.
    let mut expect = vec![Complex64::new(0.0, 0.0), Complex64::from((-CORNER * period).exp())];
    for mode in [mode1(), mode2()] {
        let (wn, z) = (mode.omega(), mode.damping_ratio);
        for sign in [1.0, -1.0] {
            let lambda = Complex64::new(-z * wn, sign * wn * (1.0 - z * z).sqrt());
            expect.push((lambda * period).exp());
        }
    }
    for e in &expect {
        let nearest = poles.iter().map(|p| (p - e).norm()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 1e-12, "pole {e} missing from {poles:?}");
    }
    // ...and the equivalent continuous poles give back ωn and ζ.
    let eq: Vec<_> = poles.iter().filter_map(|z| equivalent_continuous_pole(*z, period)).collect();
    for mode in [mode1(), mode2()] {
        let hit = eq.iter().any(|p| {
            (p.natural_frequency_hz - mode.frequency_hz).abs() < 1e-9 * mode.frequency_hz
                && (p.damping_ratio - mode.damping_ratio).abs() < 1e-9
        });
        assert!(hit, "mode {} Hz not in {eq:?}", mode.frequency_hz);
    }
    let radius = spectral_radius(&m, 0.0, period).expect("eigenvalues");
    assert!((radius - (-0.006 * mode1().omega() * period).exp()).abs() < 1e-12);
}

#[test]
fn equivalent_pole_inverts_exp() {
    // s = −2 + 30j, T = 1e-3: z = e^{sT}; ωn = √(4 + 900) = 30.0666, ζ = 2/30.0666.
    let s = Complex64::new(-2.0, 30.0);
    let p = equivalent_continuous_pole((s * 1e-3).exp(), 1e-3).expect("non-zero z");
    assert!((p.s - s).norm() < 1e-9);
    assert!((p.natural_frequency_hz - 904f64.sqrt() / (2.0 * PI)).abs() < 1e-9);
    assert!((p.damping_ratio - 2.0 / 904f64.sqrt()).abs() < 1e-12);
    assert!(equivalent_continuous_pole(Complex64::new(0.0, 0.0), 1e-3).is_none());
}

/// At a fine period the sampled closed-loop poles approach e^{sT} of the
/// continuous closed-loop poles (the delay vanishes).
#[test]
fn sampled_poles_approach_continuous_poles_as_period_shrinks() {
    let m = model(vec![mode1(), mode2()]);
    let kp = 3000.0;
    let cont = continuous_closed_loop_poles(&m, kp).expect("eigenvalues");
    let period = 1e-5;
    let disc: Vec<_> = closed_loop_poles(&m, kp, period)
        .expect("eigenvalues")
        .iter()
        .filter_map(|z| equivalent_continuous_pole(*z, period))
        .map(|p| p.s)
        .collect();
    for s in &cont {
        let nearest = disc.iter().map(|d| (d - s).norm() / s.norm()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 2e-3, "continuous pole {s} vs {disc:?}");
    }
}

/// Mode 2 (30 Hz) under the 1.5 T delay: near ωn the loop adds
/// g·H e^{−jθ} with H ≈ 1 + jω_c/ω, θ = 1.5 ω T, g = χ₂ s₂ Kp; the damping
/// vanishes when 2ζωn² = g (θ − ω_c/ω).
/// θ = 1.5·188.496·1e-3 = 0.28274, ω_c/ω = 17.4/188.496 = 0.092310,
/// 2ζωn² = 0.012·35530.6 = 426.37, g* = 426.37/0.19043 = 2239,
/// Kp* = g*/(6e-3·60) = 6219 (first-order estimate, frequency shift ignored).
#[test]
fn two_mode_sampled_loop_has_a_finite_stability_limit() {
    let m = model(vec![mode1(), mode2()]);
    let period = 1e-3;
    let s = SampledLoop::new(&m, period).expect("valid period");
    let limit = s.stability_limit(1e6).expect("eigenvalues").expect("unstable below 1e6");
    assert!((limit / 6219.0 - 1.0).abs() < 0.2, "limit {limit}");
    let below = s.spectral_radius(0.999 * limit).expect("eigenvalues");
    let above = s.spectral_radius(1.001 * limit).expect("eigenvalues");
    assert!(below < 1.0 && above > 1.0, "ρ {below} / {above} around Kp {limit}");
    // The pole that leaves the unit circle is the second mode's.
    let poles = s.closed_loop_poles(1.001 * limit).expect("eigenvalues");
    let p = equivalent_continuous_pole(poles[0], period).expect("non-zero");
    assert!((p.natural_frequency_hz - 30.0).abs() < 3.0 && p.damping_ratio < 0.0, "{p:?}");
    // Independent of the eigenvalue solver: iterate the closed loop itself and
    // compare the peak state over 1 s windows (30 periods of mode 2, 3.6 of
    // mode 1) 20 s apart.
    let growth = |kp: f64| {
        let t = s.transition(kp);
        let mut x = nalgebra::DVector::from_element(t.nrows(), 1e-3);
        let (mut early, mut late) = (0.0_f64, 0.0_f64);
        for k in 0..31_000 {
            x = &t * x;
            if (10_000..11_000).contains(&k) {
                early = early.max(x.norm());
            } else if k >= 30_000 {
                late = late.max(x.norm());
            }
        }
        late / early
    };
    let (g_below, g_above) = (growth(0.9 * limit), growth(1.1 * limit));
    assert!(g_below < 0.5 && g_above > 2.0, "20 s growth {g_below} below, {g_above} above the limit");
    // The same through the free function, and a lower kp_max sees no limit.
    assert_eq!(stability_limit(&m, period, 1e6).expect("eigenvalues"), Some(limit));
    assert_eq!(stability_limit(&m, period, 0.5 * limit).expect("eigenvalues"), None);
}

/// One mode, continuous, u = Kp v: the characteristic polynomial is
/// (s² + 2ζωs + ω²)(s + ω_c) + g s = s³ + (2ζω + ω_c)s² + (ω² + 2ζωω_c + g)s + ω²ω_c,
/// g = χ s_s Kp. Routh–Hurwitz: a₂a₁ − a₀ = (2ζω + ω_c)(ω² + 2ζωω_c + g) − ω²ω_c
/// = 2ζω³ + (2ζω + ω_c)(2ζωω_c + g) > 0 for every g ≥ 0: stable at any gain.
#[test]
fn single_mode_continuous_loop_is_stable_at_any_gain() {
    let mode = mode1();
    let m = model(vec![mode]);
    let (w, z) = (mode.omega(), mode.damping_ratio);
    for i in 0..=44 {
        let kp = 10f64.powf(-2.0 + 0.25 * i as f64); // 1e-2 … 1e9
        let g = mode.actuator_coupling * mode.sensor_sensitivity * kp;
        let poles = continuous_closed_loop_poles(&m, kp).expect("eigenvalues");
        assert_eq!(poles.len(), 3);
        let a2 = 2.0 * z * w + CORNER;
        let a1 = w * w + 2.0 * z * w * CORNER + g;
        let a0 = w * w * CORNER;
        for s in &poles {
            assert!(s.re < 0.0, "Kp {kp}: pole {s}");
            let resid = ((s + a2) * s + a1) * s + a0;
            let scale = s.norm().powi(3) + a2 * s.norm_sqr() + a1 * s.norm() + a0;
            assert!(resid.norm() < 1e-10 * scale, "Kp {kp}: {s} not a root ({resid})");
        }
    }
}

#[test]
fn grids_and_phase_helpers() {
    assert_eq!(linear_grid(1.0, 2.0, 3), Ok(vec![1.0, 1.5, 2.0]));
    let g = log_grid(1.0, 100.0, 3).expect("valid grid");
    assert!((g[1] - 10.0).abs() < 1e-12 && g[2] == 100.0);
    assert_eq!(linear_grid(1.0, 2.0, 1), Err(GridError::TooFewPoints(1)));
    assert_eq!(linear_grid(2.0, 1.0, 5), Err(GridError::BadRange { start: 2.0, stop: 1.0 }));
    assert_eq!(log_grid(0.0, 1.0, 5), Err(GridError::NonPositiveLogStart(0.0)));
    assert!((phase_deg(Complex64::new(0.0, 1.0)) - 90.0).abs() < 1e-12);
    // 170°, −170°, −150° unwrap to 170°, 190°, 210°.
    let c: Vec<_> =
        [170.0_f64, -170.0, -150.0].iter().map(|d| Complex64::from_polar(1.0, d.to_radians())).collect();
    let u = unwrapped_phase_deg(&c);
    for (a, b) in u.iter().zip([170.0, 190.0, 210.0]) {
        assert!((a - b).abs() < 1e-9, "{u:?}");
    }
}

#[test]
fn bad_period_and_gain_limit_are_rejected() {
    let m = model(vec![mode1()]);
    assert_eq!(SampledLoop::new(&m, 0.0).err(), Some(SampledError::InvalidPeriod(0.0)));
    assert!(matches!(SampledLoop::new(&m, f64::NAN), Err(SampledError::InvalidPeriod(_))));
    assert_eq!(stability_limit(&m, 1e-3, -1.0), Err(SampledError::InvalidKpMax(-1.0)));
}

/// The sampled steady state against a direct solve of the augmented
/// recursion `[x; d]_{k+1} = [[Φ, KpΓ_u], [c_sᵀ, 0]] [x; d]_k + [G_a; 0] e^{jωt_k}`,
/// with `G_a` from an independent route: the plant driven by a sinusoid
/// generator `ė = [[0, −ω], [ω, 0]] e`, `a_b = −ω² e₁`, whose complex
/// solution `e = [1, −j] e^{jωt}` gives `a_b = −ω² e^{jωt}`; the exponential
/// of `[[A, B_a(−ω²)e₁ᵀ], [0, Ω]] T` maps `e(t_k)` to the forced part of `x_{k+1}`.
#[test]
fn sampled_response_matches_direct_solve_with_exact_sinusoid_forcing() {
    use avc_tui::model::state_space::{zoh, ContinuousPlant, INPUT_BASE_ACCEL, INPUT_U};
    use nalgebra::{DMatrix, DVector};
    let m = model(vec![mode1(), mode2(), mode3()]);
    let plant = ContinuousPlant::from_model(&m);
    let n = plant.state_dim();
    for period in [1e-3, 1e-2] {
        let s = SampledLoop::new(&m, period).expect("valid period");
        let d = zoh(&plant, period);
        for f in [1.5, 3.59, 5.0, 29.0, 31.0, 45.0] {
            let w = omega(f);
            let mut aug = DMatrix::<f64>::zeros(n + 2, n + 2);
            aug.view_mut((0, 0), (n, n)).copy_from(&plant.a);
            for i in 0..n {
                aug[(i, n)] = -w * w * plant.b[(i, INPUT_BASE_ACCEL)];
            }
            aug[(n, n + 1)] = -w;
            aug[(n + 1, n)] = w;
            let e = (aug * period).exp();
            let g_a = DVector::<Complex64>::from_fn(n, |i, _| {
                e[(i, n)] * Complex64::from(1.0) + e[(i, n + 1)] * Complex64::new(0.0, -1.0)
            });
            for kp in [0.0, 260.0, 3000.0] {
                let mut mt = DMatrix::<f64>::zeros(n + 1, n + 1);
                mt.view_mut((0, 0), (n, n)).copy_from(&d.phi);
                for i in 0..n {
                    mt[(i, n)] = kp * d.gamma[(i, INPUT_U)];
                    mt[(n, i)] = plant.c_sensor[i];
                }
                assert_eq!(mt, s.transition(kp));
                let z = Complex64::from_polar(1.0, w * period);
                let mut lhs = mt.map(|x| -Complex64::from(x));
                for i in 0..=n {
                    lhs[(i, i)] += z;
                }
                let rhs =
                    DVector::<Complex64>::from_fn(n + 1, |i, _| if i < n { g_a[i] } else { 0.0.into() });
                let x = lhs.lu().solve(&rhs).expect("z not a closed-loop pole");
                let tip = 1.0 + (0..n).map(|i| x[i] * plant.c_tip[i]).sum::<Complex64>();
                let v = (0..n).map(|i| x[i] * plant.c_sensor[i]).sum::<Complex64>();
                let r = s.response(kp, f);
                assert!(
                    rel(r.tip_over_base, tip) < 1e-9,
                    "T {period}, {f} Hz, Kp {kp}: {} vs {tip}",
                    r.tip_over_base
                );
                assert!(rel(r.sensor_volts_per_m, v) < 1e-9, "T {period}, {f} Hz, Kp {kp}");
                for k in 0..3 {
                    assert!(rel(r.modal_per_m[k], x[2 * k]) < 1e-9);
                }
                // The delay state holds the previous sample: D = v / z.
                assert!(rel(x[n], v / z) < 1e-9);
            }
        }
    }
}

#[test]
fn sweeps_equal_pointwise_responses() {
    let m = model(vec![mode1(), mode2(), mode3()]);
    let grid = linear_grid(1.5, 6.75, 25).expect("valid grid");
    let gains = [0.0, 260.0, 1040.0];
    let s = SampledLoop::new(&m, 1.0 / 1500.0).expect("valid period");
    let c = ContinuousLoop::new(&m);
    let (ss, cs) = (s.sweep(&gains, &grid), c.sweep(&gains, &grid));
    assert_eq!((ss.len(), ss[0].len()), (3, 25));
    for (g, &kp) in gains.iter().enumerate() {
        for (i, &f) in grid.iter().enumerate() {
            assert_eq!(ss[g][i], s.response(kp, f));
            assert_eq!(cs[g][i], c.response(kp, f));
            assert_eq!((ss[g][i].kp, ss[g][i].frequency_hz), (kp, f));
        }
    }
}
