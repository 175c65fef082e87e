//! The FRF estimator of `avc-tui fit` (issue 24) on recordings made by a
//! simulator written here, independent of the program's model and bench:
//! one mode under base excitation, integrated by RK4 at 1 kHz,
//!
//! ```text
//! q̈ = −ω₁² q − 2ζ₁ω₁ q̇ − (φΓ) a_b        q: relative tip displacement
//! v̇ = −ω_c v + S q̇                       v/q = S·jω/(jω + ω_c)
//! ```
//!
//! stepped sine `b = Y sin ω_k(t − t_k)` per step, written at 250 Hz in the
//! CSV format headless writes, with seeded Gaussian noise on the recorded
//! base, tip and sensor. The model the fit starts from is bench_sweep's link
//! (one mode) with f₁, ζ₁ off; its `φΓ` sets the simulator's scale, times
//! 1.04 (the participation must come out free).

#[path = "support/bench_sweep.rs"]
mod bench_sweep;

use std::f64::consts::TAU;
use std::path::Path;

use avc_tui::identify::{
    fit, stepped_frf, Figure, FitOptions, FitReport, MeasuredFrf, Params, Recording, SensorSignal,
    StepSchedule,
};
use avc_tui::model::build::build_model;
use avc_tui::model::ModalModel;
use avc_tui::profile::load::parse_profile;

const F1_HZ: f64 = 3.59;
const ZETA1: f64 = 0.01;
const CORNER_HZ: f64 = 2.763;
const S_V_PER_M: f64 = 1508.0;
const PARTICIPATION: f64 = 1.04;
const BASE_M: f64 = 7.0e-5;
const RATE_HZ: f64 = 250.0;
const SAMPLE_RATE_HZ: f64 = 1500.0;

/// The simulated sweep.
#[derive(Clone, Copy)]
struct Sweep {
    start_hz: f64,
    stop_hz: f64,
    steps: usize,
    dwell_s: f64,
    settle_s: f64,
}

/// τ = 1/(ζω) = 4.43 s: the settle 23 s is 5.2 τ.
const SWEEP: Sweep = Sweep { start_hz: 3.3, stop_hz: 3.9, steps: 41, dwell_s: 28.0, settle_s: 23.0 };

/// What the simulated bench is and how it is recorded.
#[derive(Clone, Copy)]
struct Bench {
    zeta1: f64,
    sensor_v_per_m: f64,
    /// RMS noise on the recorded base, tip (m) and sensor (V).
    noise: (f64, f64, f64),
    seed: u64,
    /// Rest before the sweep and after it, s; the time of the first row.
    pre_roll_s: f64,
    rest_after_s: f64,
    time_offset_s: f64,
    /// The Pi chain's reading: a channel reads 0 below the diode drop.
    diode_drop_v: Option<f64>,
    tip_sign: f64,
    /// The mode's frequency, Hz, and the base amplitude, m.
    f1_hz: f64,
    base_m: f64,
    /// The sign of `v̇ = −ω_c v ± S q̇` (the model's own is −sign(s/φ)).
    sensor_sign: f64,
    /// A linear chirp from `start` to `stop` Hz over `duration` s in place
    /// of the stepped sine (the base then rests where it stopped).
    chirp: Option<(f64, f64, f64)>,
    /// The control loop: `u = Kp·v` clamped.
    control: Option<Control>,
    /// The integration step without a loop, s (a whole number of them per
    /// recorded row).
    step_s: f64,
}

/// A sampled loop at `SAMPLE_RATE_HZ` as the bench's: the reading `v` (plus
/// its noise) at sample k gives `u_k = clamp(Kp·v_k, ±limit)`, held over the
/// period after the next sample (one sample of delay, then the hold), acting
/// on the mode by `q̈ += coupling·u` (`coupling` = φ(L)·χ, m/(s²·V)).
#[derive(Clone, Copy)]
struct Control {
    kp: f64,
    coupling: f64,
    limit_v: f64,
}

const BENCH: Bench = Bench {
    zeta1: ZETA1,
    sensor_v_per_m: S_V_PER_M,
    noise: (6.0e-6, 2.0e-5, 0.01),
    seed: 1,
    pre_roll_s: 0.0,
    rest_after_s: 0.0,
    time_offset_s: 0.0,
    diode_drop_v: None,
    tip_sign: 1.0,
    f1_hz: F1_HZ,
    base_m: BASE_M,
    sensor_sign: 1.0,
    chirp: None,
    control: None,
    step_s: 1e-3,
};

struct Gauss(u64);

impl Gauss {
    fn uniform(&mut self) -> f64 {
        // SplitMix64.
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
}

/// The model the fit starts from (and φΓ of the simulator).
fn start_model() -> (String, ModalModel) {
    start_model_at(3.5, 0.013)
}

/// The start model calibrated to `first_mode_hz` with ζ1 `zeta1`.
fn start_model_at(first_mode_hz: f64, zeta1: f64) -> (String, ModalModel) {
    let head = bench_sweep::link_with_zeta1(zeta1);
    let text = format!(
        "{head}\n[sensor_circuit]\nkind = \"identified\"\ncorner_hz = 2.2\nvolts_per_tip_metre = 1200.0\n\n\
         [calibration]\nfirst_mode_hz = {first_mode_hz}\n\n\
         [controller]\nkp = 0.0\nactuator_limit_v = 350.0\nsample_rate_hz = {SAMPLE_RATE_HZ}\n\n\
         [chain]\nkind = \"ideal\"\n"
    );
    let profile = parse_profile(&text, Path::new("start.toml")).expect("start profile");
    let model = build_model(&profile).expect("model");
    (text, model)
}

/// The recording as headless writes it (same header and columns).
fn simulate(sweep: Sweep, bench: Bench, phi_gamma: f64) -> String {
    let (w1, wc) = (TAU * bench.f1_hz, TAU * CORNER_HZ);
    // Integrated at the loop's rate when there is one (so that u changes on
    // the step boundaries), else at `step_s`.
    let dt = if bench.control.is_some() { 1.0 / SAMPLE_RATE_HZ } else { bench.step_s };
    let per_row = (1.0 / (RATE_HZ * dt)).round() as usize;
    let grid_s = match bench.chirp {
        Some((_, _, duration)) => duration,
        None => sweep.dwell_s * sweep.steps as f64,
    };
    let total = bench.pre_roll_s + grid_s + bench.rest_after_s;
    let n = (total / dt).round() as usize;
    let df = (sweep.stop_hz - sweep.start_hz) / (sweep.steps - 1) as f64;
    let y = bench.base_m;
    // Base displacement, velocity and acceleration at time t from the
    // sweep's start.
    let base = |t: f64| -> (f64, f64, f64) {
        let t = t.min(grid_s);
        if t < 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if let Some((f0, f1, duration)) = bench.chirp {
            // θ = 2π (f0 t + k t²/2): at rest after the chirp, where it stopped.
            let k = (f1 - f0) / duration;
            let (th, w, wd) = (TAU * (f0 * t + 0.5 * k * t * t), TAU * (f0 + k * t), TAU * k);
            let (s, c) = th.sin_cos();
            return (y * s, y * w * c, if t >= grid_s { 0.0 } else { y * (wd * c - w * w * s) });
        }
        if t >= grid_s {
            return (0.0, 0.0, 0.0);
        }
        let k = ((t / sweep.dwell_s) as usize).min(sweep.steps - 1);
        let w = TAU * (sweep.start_hz + df * k as f64);
        let (s, c) = (w * (t - k as f64 * sweep.dwell_s)).sin_cos();
        (y * s, y * w * c, -w * w * y * s)
    };
    let deriv = |t: f64, x: [f64; 3], u: f64| -> [f64; 3] {
        let a_b = base(t).2;
        let coupling = bench.control.map_or(0.0, |c| c.coupling);
        let qdd = -w1 * w1 * x[0] - 2.0 * bench.zeta1 * w1 * x[1] - phi_gamma * a_b + coupling * u;
        [x[1], qdd, -wc * x[2] + bench.sensor_sign * bench.sensor_v_per_m * x[1]]
    };
    let mut noise = Gauss(bench.seed);
    let mut loop_noise = Gauss(bench.seed ^ 0x5eed);
    let read = |v: f64| match bench.diode_drop_v {
        Some(d) if v <= d => 0.0,
        _ => v,
    };
    let mut out = String::with_capacity(n / per_row * 120);
    out.push_str("time_s,base_m,tip_m,relative_tip_m,sensor_true_V,sensor0_read_V,sensor1_read_V,actuator0_cmd_V,actuator1_cmd_V\n");
    let mut x = [0.0; 3];
    // The command held now and the one computed at the last sample.
    let (mut u, mut u_next) = (0.0, 0.0);
    for i in 0..=n {
        let t = i as f64 * dt - bench.pre_roll_s;
        // The base's velocity jumps where a chirp starts and stops: the
        // impulse of a_b moves q̇ by −φΓ·Δḃ.
        if bench.chirp.is_some() {
            let t_prev = t - dt;
            if t_prev < 0.0 && t >= 0.0 {
                x[1] -= phi_gamma * base(0.0).1;
            }
            if t_prev < grid_s && t >= grid_s {
                x[1] += phi_gamma * base(grid_s - 1e-12).1;
            }
        }
        if let Some(c) = bench.control {
            u = u_next;
            let half_diff = x[2] + 0.5 * bench.noise.2 * (loop_noise.next() - loop_noise.next());
            u_next = (c.kp * half_diff).clamp(-c.limit_v, c.limit_v);
        }
        if i % per_row == 0 {
            let b = base(t).0;
            let (nb, nt, nv0, nv1) = (noise.next(), noise.next(), noise.next(), noise.next());
            let b_rec = b + bench.noise.0 * nb;
            let tip_rec = bench.tip_sign * (b + x[0]) + bench.noise.1 * nt;
            let v = x[2];
            out.push_str(&format!(
                "{},{b_rec:e},{tip_rec:e},{:e},{v:e},{:e},{:e},{:e},{:e}\n",
                i as f64 * dt + bench.time_offset_s,
                tip_rec - b_rec,
                read(v + bench.noise.2 * nv0),
                read(-v + bench.noise.2 * nv1),
                0.5 * u,
                -0.5 * u,
            ));
        }
        // RK4.
        let k1 = deriv(t, x, u);
        let mid = |k: [f64; 3], h: f64| [x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2]];
        let k2 = deriv(t + 0.5 * dt, mid(k1, 0.5 * dt), u);
        let k3 = deriv(t + 0.5 * dt, mid(k2, 0.5 * dt), u);
        let k4 = deriv(t + dt, mid(k3, dt), u);
        for j in 0..3 {
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
    }
    out
}

fn phi_gamma(model: &ModalModel) -> f64 {
    PARTICIPATION * model.modes[0].tip_shape * model.modes[0].participation
}

fn schedule(sweep: Sweep) -> StepSchedule {
    StepSchedule::linear(sweep.start_hz, sweep.stop_hz, sweep.steps, sweep.dwell_s, sweep.settle_s)
        .expect("schedule")
}

fn frf_of(name: &str, text: &str, sweep: Sweep, kp: f64, sensor: SensorSignal) -> MeasuredFrf {
    let rec = Recording::parse(text, Path::new(name)).expect("the simulated CSV reads");
    stepped_frf(&rec, &schedule(sweep), kp, Some(sensor)).expect("FRF")
}

fn fit_of(model: &ModalModel, frfs: &[MeasuredFrf], dead_zone_v: Option<f64>) -> FitReport {
    let options = FitOptions { delay_s: 1.5 / SAMPLE_RATE_HZ, initial: Params::of_model(model), dead_zone_v };
    fit(model, frfs, &options).expect("fit")
}

fn flags_on(r: &FitReport, figure: &Figure) -> Vec<String> {
    r.flags.iter().filter(|f| &f.figure == figure).map(|f| f.text.clone()).collect()
}

#[test]
fn damping_within_1_5_percent_on_every_seed_with_honest_errors() {
    let (_, model) = start_model();
    let pg = phi_gamma(&model);
    let mut rows = Vec::new();
    for seed in [1u64, 2, 3, 4, 5] {
        // Three times the other tests' noise: 26 % of the base amplitude per
        // sample on the base, 60 µm on the tip (1.3 % on the base phasor).
        let text = simulate(SWEEP, Bench { seed, noise: (1.8e-5, 6.0e-5, 0.03), ..BENCH }, pg);
        let frf = frf_of("sim_kp0.csv", &text, SWEEP, 0.0, SensorSignal::ReadHalfDifference);
        let r = fit_of(&model, &[frf], None);
        let p = r.params;
        let (ez, ef) = (p.zeta1 / ZETA1 - 1.0, p.first_mode_hz / F1_HZ - 1.0);
        rows.push(format!(
            "seed {seed}: ζ1 {:.6} ± {:.6} ({:+.2} %, {:+.1} σ), f1 {:.5} ± {:.5} ({:+.4} %), Γ {:.4} ± {:.4}, \
             √χ² {:.2}, half-power ζ1 {:.6}",
            p.zeta1,
            r.zeta1_sigma,
            100.0 * ez,
            (p.zeta1 - ZETA1) / r.zeta1_sigma,
            p.first_mode_hz,
            r.first_mode_sigma_hz,
            100.0 * ef,
            r.frf.participation,
            r.frf.participation_sigma,
            r.frf.chi2_reduced.sqrt(),
            r.eq25_zeta1
        ));
        eprintln!("{}", rows.last().expect("row"));
        assert!(ez.abs() < 0.015, "{rows:#?}");
        assert!(ef.abs() < 0.001, "{rows:#?}");
        // Honest errors: finite, not so wide that the check is empty, and
        // the truth within 3 σ.
        assert!(r.zeta1_sigma > 0.0 && r.zeta1_sigma < 0.01 * ZETA1, "{rows:#?}");
        assert!((p.zeta1 - ZETA1).abs() < 3.0 * r.zeta1_sigma, "{rows:#?}");
        assert!((p.first_mode_hz - F1_HZ).abs() < 3.0 * r.first_mode_sigma_hz, "{rows:#?}");
        assert!((r.frf.participation - PARTICIPATION).abs() < 3.0 * r.frf.participation_sigma, "{rows:#?}");
        // The point errors are the residual's: χ² about 1 (a little more:
        // 0.55 % of each step's transient is left after 5.2 decay times).
        assert!((0.7..2.0).contains(&r.frf.chi2_reduced), "{rows:#?}");
        assert!(r.frf.converged && r.flags.is_empty(), "{:?}", r.flags);
        let c = r.circuit;
        assert!((c.corner_hz / CORNER_HZ - 1.0).abs() < 0.01, "{c:?}");
        assert!((c.volts_per_tip_metre / S_V_PER_M - 1.0).abs() < 0.01, "{c:?}");
    }
}

#[test]
fn a_settle_too_short_for_the_fitted_decay_time_is_flagged_on_zeta1() {
    let (_, model) = start_model();
    // 10 s is 2.3 decay times.
    let short = Sweep { settle_s: 10.0, dwell_s: 15.0, ..SWEEP };
    let text = simulate(short, BENCH, phi_gamma(&model));
    let r =
        fit_of(&model, &[frf_of("short_kp0.csv", &text, short, 0.0, SensorSignal::ReadHalfDifference)], None);
    let on_zeta = flags_on(&r, &Figure::Zeta1);
    assert!(
        on_zeta.iter().any(|w| w.contains("transient left") && w.contains("settle time 10 s")),
        "{:?}",
        r.flags
    );
    // And the long settle of the other tests is not flagged.
    let text = simulate(SWEEP, BENCH, phi_gamma(&model));
    let r =
        fit_of(&model, &[frf_of("ok_kp0.csv", &text, SWEEP, 0.0, SensorSignal::ReadHalfDifference)], None);
    assert!(flags_on(&r, &Figure::Zeta1).is_empty(), "{:?}", r.flags);
}

#[test]
fn a_case_that_disagrees_with_its_errors_is_named() {
    let (_, model) = start_model();
    let pg = phi_gamma(&model);
    let good1 =
        frf_of("a_kp0.csv", &simulate(SWEEP, BENCH, pg), SWEEP, 0.0, SensorSignal::ReadHalfDifference);
    let good2 = frf_of(
        "b_kp0.csv",
        &simulate(SWEEP, Bench { seed: 9, ..BENCH }, pg),
        SWEEP,
        0.0,
        SensorSignal::ReadHalfDifference,
    );
    // The third bench's damping is 30 % higher: one model cannot fit all three.
    let odd = frf_of(
        "odd_kp0.csv",
        &simulate(SWEEP, Bench { zeta1: 1.3 * ZETA1, seed: 5, ..BENCH }, pg),
        SWEEP,
        0.0,
        SensorSignal::ReadHalfDifference,
    );
    let r = fit_of(&model, &[good1, good2, odd], None);
    let figure = Figure::Case { kp: 0.0, source: "odd_kp0.csv".into() };
    let on_odd = flags_on(&r, &figure);
    eprintln!("{:#?}", r.frf.cases);
    assert!(on_odd.iter().any(|w| w.contains("odd_kp0.csv") && w.contains("disagrees")), "{:?}", r.flags);
    for good in ["a_kp0.csv", "b_kp0.csv"] {
        assert!(flags_on(&r, &Figure::Case { kp: 0.0, source: good.into() }).is_empty(), "{:?}", r.flags);
    }
}

#[test]
fn a_sign_flipped_tip_is_flagged_on_its_case() {
    let (_, model) = start_model();
    let text = simulate(SWEEP, Bench { tip_sign: -1.0, ..BENCH }, phi_gamma(&model));
    let r =
        fit_of(&model, &[frf_of("flip_kp0.csv", &text, SWEEP, 0.0, SensorSignal::ReadHalfDifference)], None);
    let on_case = flags_on(&r, &Figure::Case { kp: 0.0, source: "flip_kp0.csv".into() });
    assert!(on_case.iter().any(|w| w.contains("sign-flipped")), "{:?}", r.flags);
    // The unflipped recording is not.
    let text = simulate(SWEEP, BENCH, phi_gamma(&model));
    let r =
        fit_of(&model, &[frf_of("ok_kp0.csv", &text, SWEEP, 0.0, SensorSignal::ReadHalfDifference)], None);
    assert!(r.flags.iter().all(|f| !f.text.contains("sign-flipped")), "{:?}", r.flags);
}

#[test]
fn readings_near_the_rectifier_dead_zone_are_left_out_or_flagged() {
    let (_, model) = start_model();
    let pg = phi_gamma(&model);
    // Pi chain reading (0 below 0.6 V). S = 1508 V/m gives 0.1–7 V over the
    // sweep: the steps below 2.4 V are left out and S stays within 2 %.
    let pi = Bench { diode_drop_v: Some(0.6), ..BENCH };
    let frf = frf_of("pi_kp0.csv", &simulate(SWEEP, pi, pg), SWEEP, 0.0, SensorSignal::ReadDifference);
    let r = fit_of(&model, std::slice::from_ref(&frf), Some(0.6));
    let c = r.circuit;
    assert!(c.near_dead_zone > 0 && !c.near_dead_zone_used, "{c:?}");
    assert!((c.volts_per_tip_metre / S_V_PER_M - 1.0).abs() < 0.02, "{c:?}");
    assert!(flags_on(&r, &Figure::Sensitivity)
        .iter()
        .any(|w| w.contains("dead zone") && w.contains("left out")));
    // A sensor 3× less sensitive: every reading near the drop (peak 1.6 V).
    // S is biased low (so the check is needed), and the flag names the dead zone.
    let weak = Bench { sensor_v_per_m: S_V_PER_M / 3.0, ..pi };
    let frf = frf_of("weak_kp0.csv", &simulate(SWEEP, weak, pg), SWEEP, 0.0, SensorSignal::ReadDifference);
    let r = fit_of(&model, &[frf], Some(0.6));
    assert!(r.circuit.near_dead_zone_used, "{:?}", r.circuit);
    assert!(r.circuit.volts_per_tip_metre < 0.98 * S_V_PER_M / 3.0, "{:?}", r.circuit);
    assert!(
        flags_on(&r, &Figure::Sensitivity)
            .iter()
            .any(|w| w.contains("dead zone") && w.contains("biased low")),
        "{:?}",
        r.flags
    );
}

#[test]
fn a_pre_roll_an_offset_time_axis_and_trailing_rest_are_aligned_from_the_base() {
    use avc_tui::identify::sweep_alignment;
    let (_, model) = start_model();
    let pg = phi_gamma(&model);
    let cases = [
        ("pre_roll_kp0.csv", Bench { pre_roll_s: 12.0, ..BENCH }, 12.0, 0.0),
        ("offset_kp0.csv", Bench { time_offset_s: 1000.0, ..BENCH }, 1000.0, 0.0),
        ("rest_kp0.csv", Bench { rest_after_s: 30.0, ..BENCH }, 0.0, 30.0),
        ("plain_kp0.csv", BENCH, 0.0, 0.0),
    ];
    for (name, bench, start, rest) in cases {
        let rec = Recording::parse(&simulate(SWEEP, bench, pg), Path::new(name)).expect("reads");
        let a = sweep_alignment(&rec, SWEEP.start_hz);
        // Within a fraction of the 0.3 s period, and the start never late
        // (it is taken a quarter period early: 0.076 s).
        assert!(a.start_s <= start + 0.01 && a.start_s > start - 0.15, "{name}: {a:?}");
        assert!((a.trailing_rest_s - rest).abs() < 0.1, "{name}: {a:?}");
        assert_eq!(a.trim_at_s.is_some(), rest > 0.0, "{name}: {a:?}");
        let rec = match a.trim_at_s {
            Some(t) => rec.trimmed(t),
            None => rec,
        };
        let mut s = schedule(SWEEP);
        s.t0_s = a.start_s;
        let s = s.with_inserted_steps(&rec, None, 1.0 / SAMPLE_RATE_HZ).expect("no step after the grid");
        assert!(s.inserted.is_empty(), "{name}: {:?}", s.inserted);
        let frf = stepped_frf(&rec, &s, 0.0, Some(SensorSignal::ReadHalfDifference)).expect("FRF");
        let r = fit_of(&model, &[frf], None);
        assert!((r.params.first_mode_hz / F1_HZ - 1.0).abs() < 0.001, "{name}: {:?}", r.params);
        assert!((r.params.zeta1 / ZETA1 - 1.0).abs() < 0.015, "{name}: {:?}", r.params);
    }
}

#[test]
fn the_command_aligns_trims_and_warns_on_the_line_of_the_figure() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (text, model) = start_model();
    // Settle 10 s (2.3 decay times) in 15 s dwells, 12 s of rest before and 30 s after.
    let short = Sweep { settle_s: 10.0, dwell_s: 15.0, ..SWEEP };
    let profile = format!(
        "{text}\n[[experiment]]\nname = \"frf\"\nkind = \"sweep\"\nkp = [0.0]\n\
         excitation = {{ kind = \"stepped_sine\", start_hz = {}, stop_hz = {}, steps = {}, dwell_s = {}, \
         settle_s = {}, amplitude_m = {BASE_M:e} }}\ncsv_rate_hz = {RATE_HZ}\n",
        short.start_hz, short.stop_hz, short.steps, short.dwell_s, short.settle_s
    );
    let profile_path = dir.path().join("bench.toml");
    std::fs::write(&profile_path, profile).expect("write profile");
    let rec = dir.path().join("frf_kp0.csv");
    let bench = Bench { pre_roll_s: 12.0, rest_after_s: 30.0, ..BENCH };
    std::fs::write(&rec, simulate(short, bench, phi_gamma(&model))).expect("write recording");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .arg("fit")
        .arg("--profile")
        .arg(&profile_path)
        .arg("--recording")
        .arg(&rec)
        .arg("--out")
        .arg(dir.path().join("fitted.toml"))
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("the sweep starts at 11.9"), "{stdout}");
    assert!(stdout.contains("of rest after the sweep (from the base signal) cut at"), "{stdout}");
    let lines: Vec<&str> = stdout.lines().collect();
    let zeta = lines.iter().position(|l| l.trim_start().starts_with("ζ1 ")).expect("a ζ1 line");
    assert!(lines[zeta + 1].contains("warning: transient left"), "{stdout}");
    assert!(lines[zeta].contains('±') && !stdout.contains("no uncertainty"), "{stdout}");
    let f1: f64 = lines
        .iter()
        .find_map(|l| l.trim_start().strip_prefix("first mode"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("first mode value");
    assert!((f1 / F1_HZ - 1.0).abs() < 0.001, "{stdout}");
}

/// `profile` with a sweep experiment of `sweep`, written to `dir/bench.toml`.
fn write_profile(dir: &Path, text: &str, sweep: Sweep) -> std::path::PathBuf {
    let profile = format!(
        "{text}\n[[experiment]]\nname = \"frf\"\nkind = \"sweep\"\nkp = [0.0]\n\
         excitation = {{ kind = \"stepped_sine\", start_hz = {}, stop_hz = {}, steps = {}, dwell_s = {}, \
         settle_s = {}, amplitude_m = {BASE_M:e} }}\ncsv_rate_hz = {RATE_HZ}\n",
        sweep.start_hz, sweep.stop_hz, sweep.steps, sweep.dwell_s, sweep.settle_s
    );
    let path = dir.join("bench.toml");
    std::fs::write(&path, profile).expect("write profile");
    path
}

#[test]
fn a_recording_of_time_base_and_tip_only_is_fitted_with_the_profiles_circuit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (text, model) = start_model();
    let profile_path = write_profile(dir.path(), &text, SWEEP);
    // Only the three required columns, as the README says suffice.
    let full = simulate(SWEEP, BENCH, phi_gamma(&model));
    let minimal: String =
        full.lines().map(|l| l.split(',').take(3).collect::<Vec<_>>().join(",") + "\n").collect();
    let rec = dir.path().join("laser_kp0.csv");
    std::fs::write(&rec, minimal).expect("write recording");
    let fitted = dir.path().join("fitted.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .args(["fit", "--profile"])
        .arg(&profile_path)
        .arg("--recording")
        .arg(&rec)
        .arg("--out")
        .arg(&fitted)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("no sensor voltage columns"), "{stdout}");
    assert!(stdout.contains("sensor corner     2.2000 Hz (the profile's"), "{stdout}");
    let written = std::fs::read_to_string(&fitted).expect("fitted profile");
    assert!(written.contains("# Sensor circuit: the profile's"), "{written}");
    let back = parse_profile(&written, &fitted).expect("the fitted profile loads");
    let p = Params::of_model(&build_model(&back).expect("model"));
    assert!((p.first_mode_hz / F1_HZ - 1.0).abs() < 0.001 && (p.zeta1 / ZETA1 - 1.0).abs() < 0.015, "{p:?}");
    assert!((p.corner_hz - 2.2).abs() < 1e-9 && (p.volts_per_tip_metre - 1200.0).abs() < 1e-6, "{p:?}");
}

#[test]
fn a_grid_too_coarse_for_the_half_power_start_is_refused_with_its_reason() {
    let (_, model) = start_model();
    // Six steps 0.12 Hz apart: no point inside the 0.07 Hz half-power band.
    let coarse = Sweep { steps: 6, ..SWEEP };
    let text = simulate(coarse, BENCH, phi_gamma(&model));
    let frf = frf_of("coarse_kp0.csv", &text, coarse, 0.0, SensorSignal::ReadHalfDifference);
    let problem = frf.half_power_problem.clone().expect("half-power fails on this grid");
    let options =
        FitOptions { delay_s: 1.5 / SAMPLE_RATE_HZ, initial: Params::of_model(&model), dead_zone_v: None };
    let e = fit(&model, &[frf], &options).expect_err("refused").to_string();
    assert!(e.contains("coarse_kp0.csv (Kp 0)") && e.contains(&problem), "{e}");
}

#[test]
fn chirp_damping_does_not_move_with_the_bins_averaged() {
    use avc_tui::identify::{chirp_frf, ChirpOptions};
    let (_, model) = start_model();
    // A 3.0–4.2 Hz chirp over 200 s and 30 s of rest after it (6.8 decay
    // times): bins of 1/230 Hz, 8 of them 0.035 Hz, half the 0.072 Hz
    // half-power band.
    let bench = Bench { chirp: Some((3.0, 4.2, 200.0)), rest_after_s: 30.0, ..BENCH };
    let text = simulate(SWEEP, bench, phi_gamma(&model));
    let rec = Recording::parse(&text, Path::new("chirp_kp0.csv")).expect("the simulated CSV reads");
    let mut rows = Vec::new();
    let mut fits = Vec::new();
    for m in [2usize, 4, 8] {
        let options = ChirpOptions { from_hz: 3.3, to_hz: 3.9, bins_per_point: m };
        let frf = chirp_frf(&rec, 0.0, Some(SensorSignal::ReadHalfDifference), &options).expect("chirp FRF");
        assert!(frf.bins.len() == frf.points.len() && frf.bins.iter().all(|b| b.len() == m));
        let r = fit_of(&model, std::slice::from_ref(&frf), None);
        // The model at each point's centre frequency instead: the bias the
        // bin weights remove.
        let mut centre = frf.clone();
        centre.bins.clear();
        let c = fit_of(&model, &[centre], None);
        rows.push(format!(
            "{m} bins: ζ1 {:.6} ± {:.6} ({:+.2} %), f1 {:+.4} %; at the bins' centre ζ1 {:+.2} %",
            r.params.zeta1,
            r.zeta1_sigma,
            100.0 * (r.params.zeta1 / ZETA1 - 1.0),
            100.0 * (r.params.first_mode_hz / F1_HZ - 1.0),
            100.0 * (c.params.zeta1 / ZETA1 - 1.0)
        ));
        eprintln!("{}", rows.last().expect("row"));
        fits.push((r, c));
    }
    let zetas: Vec<f64> = fits.iter().map(|(r, _)| r.params.zeta1).collect();
    let spread =
        zetas.iter().cloned().fold(f64::MIN, f64::max) - zetas.iter().cloned().fold(f64::MAX, f64::min);
    let sigma = fits.iter().map(|(r, _)| r.zeta1_sigma).fold(f64::MAX, f64::min);
    eprintln!(
        "ζ1 spread over 2, 4, 8 bins: {:.2} % ({:.2} of the smallest σ)",
        100.0 * spread / ZETA1,
        spread / sigma
    );
    // The same recording: the estimates must agree within their errors, and
    // each hold the truth within 3 σ (and 1.5 %) and f1 within 0.1 %.
    assert!(spread < sigma, "{rows:#?}");
    for (r, _) in &fits {
        assert!((r.params.zeta1 - ZETA1).abs() < 3.0 * r.zeta1_sigma, "{rows:#?}");
        assert!((r.params.zeta1 / ZETA1 - 1.0).abs() < 0.015, "{rows:#?}");
        assert!((r.params.first_mode_hz / F1_HZ - 1.0).abs() < 0.001, "{rows:#?}");
    }
    // Without the weights, 8 bins read ζ1 high by several σ: the check above
    // has something to catch.
    let (r8, c8) = &fits[2];
    assert!(c8.params.zeta1 - ZETA1 > 3.0 * r8.zeta1_sigma, "{rows:#?}");
}

/// The "likely N % off" of a disagreeing case's warning.
fn likely_off(w: &str) -> Option<f64> {
    let rest = &w[w.find("is likely ")? + "is likely ".len()..];
    rest.split_whitespace().next()?.parse().ok()
}

/// A bench with the control loop of the start model's actuator, its
/// coupling `chi_scale` times the model's, the sensor with the model's sign.
fn with_loop(model: &ModalModel, bench: Bench, kp: f64, chi_scale: f64) -> Bench {
    let m = &model.modes[0];
    Bench {
        sensor_sign: -(m.sensor_sensitivity / m.tip_shape).signum(),
        control: Some(Control {
            kp,
            coupling: chi_scale * m.tip_shape * m.actuator_coupling,
            limit_v: 350.0,
        }),
        ..bench
    }
}

#[test]
fn an_actuator_coupling_30_percent_off_is_named_on_the_kp_cases_and_leaves_kp0_alone() {
    let (_, model) = start_model();
    let pg = phi_gamma(&model);
    let sensor = SensorSignal::ReadHalfDifference;
    let kp0_bench = with_loop(&model, BENCH, 0.0, 1.0);
    let kp0 = frf_of("chi_kp0.csv", &simulate(SWEEP, kp0_bench, pg), SWEEP, 0.0, sensor);
    let alone = fit_of(&model, std::slice::from_ref(&kp0), None);
    for chi_scale in [1.0, 1.3] {
        let mut frfs = vec![kp0.clone()];
        for (kp, seed) in [(KP_A, 11u64), (KP_B, 12)] {
            let name = format!("chi{chi_scale}_kp{kp}.csv");
            let text = simulate(SWEEP, with_loop(&model, Bench { seed, ..BENCH }, kp, chi_scale), pg);
            frfs.push(frf_of(&name, &text, SWEEP, kp, sensor));
        }
        let r = fit_of(&model, &frfs, None);
        let p = r.params;
        eprintln!(
            "χ × {chi_scale}: f1 {:+.4} %, ζ1 {:+.2} % ± {:.2} %; Kp 0 alone ζ1 {:+.2} %; cases {:#?}; flags {:#?}",
            100.0 * (p.first_mode_hz / F1_HZ - 1.0),
            100.0 * (p.zeta1 / ZETA1 - 1.0),
            100.0 * r.zeta1_sigma / ZETA1,
            100.0 * (alone.params.zeta1 / ZETA1 - 1.0),
            r.frf.cases,
            r.flags
        );
        // Kp 0's values hold either way.
        assert!((p.first_mode_hz / F1_HZ - 1.0).abs() < 0.001, "{:?}", r.flags);
        assert!((p.zeta1 / ZETA1 - 1.0).abs() < 0.015, "{:?}", r.flags);
        for kp in [KP_A, KP_B] {
            let figure = Figure::Case { kp, source: format!("chi{chi_scale}_kp{kp}.csv") };
            let on_case = flags_on(&r, &figure);
            if chi_scale == 1.0 {
                assert!(on_case.is_empty(), "{:?}", r.flags);
            } else {
                assert!(
                    on_case.iter().any(|w| w.contains(&format!("(Kp {kp}) disagrees with the Kp 0"))
                        && w.contains("actuator coupling χ")
                        && likely_off(w).is_some_and(|pc| (pc - 30.0).abs() <= 3.0)),
                    "{:?}",
                    r.flags
                );
            }
        }
        if chi_scale == 1.0 {
            assert!(r.frf.cases.iter().all(|c| c.in_fit), "{:?}", r.frf.cases);
            assert!(r.flags.is_empty(), "{:?}", r.flags);
        } else {
            // Both left out: f1 and ζ1 are Kp 0's alone.
            assert!(r.frf.cases.iter().filter(|c| !c.in_fit).count() == 2, "{:?}", r.frf.cases);
            assert!(
                (p.zeta1 - alone.params.zeta1).abs() < 0.01 * alone.zeta1_sigma,
                "{:?} {:?}",
                p,
                alone.params
            );
            assert!(
                (p.first_mode_hz - alone.params.first_mode_hz).abs() < 0.01 * alone.first_mode_sigma_hz,
                "{:?} {:?}",
                p,
                alone.params
            );
            assert!(flags_on(&r, &Figure::FirstMode).iter().any(|w| w.contains("left out")), "{:?}", r.flags);
        }
    }
}

/// Gains that raise ζ of the loop to 0.0126 and 0.0177 (peaks 3.60 and 3.63 Hz,
/// under 8 V of command at the peak: the clamp does not act).
const KP_A: f64 = 1.0;
const KP_B: f64 = 3.0;

/// The issue's case: 5.1 Hz, ζ1 0.003 (decay time 10.4 s), the Pi chain's
/// reading (0 below the 0.6 V diode drop, s0 − s1), 21 steps of 0.01 Hz over
/// the 0.031 Hz half-power band, 54 s (5.2 decay times) of settle in 62 s.
const PI_F1_HZ: f64 = 5.1;
const PI_ZETA1: f64 = 0.003;
const PI_SWEEP: Sweep = Sweep { start_hz: 5.0, stop_hz: 5.2, steps: 21, dwell_s: 62.0, settle_s: 54.0 };
/// 25 µm of base: 4.5 mm of tip and 6.8 V of sensor at the peak.
const PI_BASE_M: f64 = 2.5e-5;
const PI_BENCH: Bench = Bench {
    zeta1: PI_ZETA1,
    f1_hz: PI_F1_HZ,
    base_m: PI_BASE_M,
    // The 3× noise of the seeds test relative to the base amplitude: 26 %
    // of it per sample on the base, 86 % on the tip; 30 mV on the sensor.
    noise: (0.26 * PI_BASE_M, 0.86 * PI_BASE_M, 0.03),
    diode_drop_v: Some(0.6),
    // RK4 at 500 Hz: its numerical damping at ω·h = 0.064 is ζ ~ 1e-8.
    step_s: 2e-3,
    ..BENCH
};

#[test]
fn held_out_pi_chain_recordings_give_zeta1_within_1_5_percent_on_every_seed() {
    let (_, model) = start_model_at(5.0, 0.004);
    let pg = phi_gamma(&model);
    let mut rows = Vec::new();
    for seed in [1u64, 2, 3, 4, 5] {
        let text = simulate(PI_SWEEP, Bench { seed, ..PI_BENCH }, pg);
        let frf = frf_of("pi_kp0.csv", &text, PI_SWEEP, 0.0, SensorSignal::ReadDifference);
        let r = fit_of(&model, &[frf], Some(0.6));
        let (p, c) = (r.params, r.circuit);
        let (ez, ef, es) = (
            p.zeta1 / PI_ZETA1 - 1.0,
            p.first_mode_hz / PI_F1_HZ - 1.0,
            c.volts_per_tip_metre / S_V_PER_M - 1.0,
        );
        rows.push(format!(
            "seed {seed}: ζ1 {:+.2} % ± {:.2} %, f1 {:+.4} % ± {:.4} %, S {:+.2} % ({} points near the dead zone left \
             out), half-power ζ1 {:+.2} %, √χ² {:.2}",
            100.0 * ez,
            100.0 * r.zeta1_sigma / PI_ZETA1,
            100.0 * ef,
            100.0 * r.first_mode_sigma_hz / PI_F1_HZ,
            100.0 * es,
            c.near_dead_zone,
            100.0 * (r.eq25_zeta1 / PI_ZETA1 - 1.0),
            r.frf.chi2_reduced.sqrt()
        ));
        eprintln!("{}", rows.last().expect("row"));
        assert!(ez.abs() < 0.015 && ef.abs() < 0.001, "{rows:#?}");
        assert!((p.zeta1 - PI_ZETA1).abs() < 3.0 * r.zeta1_sigma, "{rows:#?}");
        // S within 2 % (the points near the drop left out, and said).
        assert!(es.abs() < 0.02, "{rows:#?}");
        assert!(
            c.near_dead_zone > 0
                && flags_on(&r, &Figure::Sensitivity)
                    .iter()
                    .any(|w| w.contains("dead zone") && w.contains("left out")),
            "{:?}",
            r.flags
        );
        assert!(flags_on(&r, &Figure::Zeta1).is_empty(), "{:?}", r.flags);
    }
    // A sensor peak near the drop (S/9: 0.75 V at the peak): S within 2 % or
    // the dead zone named on the sensitivity line.
    let weak = Bench { sensor_v_per_m: S_V_PER_M / 9.0, ..PI_BENCH };
    let frf =
        frf_of("weak_kp0.csv", &simulate(PI_SWEEP, weak, pg), PI_SWEEP, 0.0, SensorSignal::ReadDifference);
    let r = fit_of(&model, &[frf], Some(0.6));
    let es = r.circuit.volts_per_tip_metre / (S_V_PER_M / 9.0) - 1.0;
    eprintln!("peak near the drop: S {:+.1} %, flags {:?}", 100.0 * es, flags_on(&r, &Figure::Sensitivity));
    assert!(
        es.abs() < 0.02 || flags_on(&r, &Figure::Sensitivity).iter().any(|w| w.contains("dead zone")),
        "{:?}",
        r.flags
    );
    // A settle of 3 decay times (31 s in 39 s): flagged on ζ1.
    let short = Sweep { settle_s: 31.0, dwell_s: 39.0, ..PI_SWEEP };
    let frf =
        frf_of("short_kp0.csv", &simulate(short, PI_BENCH, pg), short, 0.0, SensorSignal::ReadDifference);
    let r = fit_of(&model, &[frf], Some(0.6));
    eprintln!(
        "settle 3τ: ζ1 {:+.2} %, flags {:?}",
        100.0 * (r.params.zeta1 / PI_ZETA1 - 1.0),
        flags_on(&r, &Figure::Zeta1)
    );
    assert!(
        flags_on(&r, &Figure::Zeta1)
            .iter()
            .any(|w| w.contains("transient left") && w.contains("settle time 31 s")),
        "{:?}",
        r.flags
    );
}
