//! Identification beyond the stepped-sine grid (issue 12): the schedule an
//! adaptive sweep actually ran, chirp recordings (FRF and coherence per bin),
//! the λ weights of Eq 24, and bad recordings of these kinds. Each on a
//! simulated bench of known constants.

#[path = "support/bench_sweep.rs"]
mod bench_sweep;
use std::path::{Path, PathBuf};
use std::process::Command;

use avc_tui::headless::{run_plan, HeadlessOptions};
use avc_tui::identify::{
    chirp_frf, fit, fit_lambda, schedule_run, stepped_frf, summary::sweep_run, ChirpOptions, FitOptions,
    InsertedSource, Params, Recording, SensorSignal, StepSchedule,
};
use avc_tui::model::build::build_model;
use avc_tui::model::frf::{continuous_response_weighted_delayed, ContinuousLoop, Lambda};
use avc_tui::profile::load::parse_profile;
use num_complex::Complex64;

const TRUE_F1_HZ: f64 = 3.59;
const TRUE_ZETA1: f64 = 0.03;
const TRUE_CORNER_HZ: f64 = 2.763;
const TRUE_VOLTS_PER_TIP_METRE: f64 = 1508.0;
const SAMPLE_RATE_HZ: f64 = 1500.0;

/// bench_sweep's link and patches with the given constants, an ideal chain
/// with sensor noise, and `plan` as its experiments.
fn profile_text(plan: &str) -> String {
    let head = bench_sweep::link_with_zeta1(TRUE_ZETA1);
    format!(
        "{head}\n[sensor_circuit]\nkind = \"identified\"\ncorner_hz = {TRUE_CORNER_HZ}\n\
         volts_per_tip_metre = {TRUE_VOLTS_PER_TIP_METRE}\n\n[calibration]\nfirst_mode_hz = {TRUE_F1_HZ}\n\n\
         [controller]\nkp = 0.0\nactuator_limit_v = 350.0\nsample_rate_hz = {SAMPLE_RATE_HZ}\n\n\
         [chain]\nkind = \"ideal\"\nnoise = {{ rms_v = 0.02, seed = 7 }}\n\n{plan}"
    )
}

/// Gaussian noise from a fixed LCG + Box–Muller (a laser sensor's noise).
fn add_noise(values: &mut [f64], rms: f64, seed: &mut u64) {
    let mut uniform = || {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    for v in values.iter_mut() {
        let (u1, u2) = (uniform(), uniform());
        *v += rms * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
    }
}

/// Writes the profile into `dir` and runs its plan into `dir/run`.
fn simulate(dir: &Path, plan: &str) -> PathBuf {
    let profile_path = dir.join("truth.toml");
    let text = profile_text(plan);
    std::fs::write(&profile_path, &text).expect("write profile");
    let profile = parse_profile(&text, &profile_path).expect("truth profile parses");
    let out = dir.join("run");
    let options = HeadlessOptions { out_dir: out.clone(), jobs: 2, progress: false };
    run_plan(&profile, &profile_path, &options).expect("simulated plan runs");
    out
}

fn avc_tui() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-tui"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

// ---------------------------------------------------------------------------
// The adaptive sweep's schedule.

/// A coarse grid (0.15 Hz steps, under one half-power bandwidth 2ζf = 0.215 Hz)
/// that the sweep refines around the peak; each step settles 7.5 s (5 time
/// constants 1/(ζω) = 1.48 s) and is fitted over 1.5 s.
const ADAPTIVE_PLAN: &str = "[[experiment]]\nname = \"frf\"\nkind = \"sweep\"\nkp = [0.0]\nmax_points = 30\n\
     excitation = { kind = \"stepped_sine\", start_hz = 3.0, stop_hz = 4.2, steps = 9, dwell_s = 9.0, \
     settle_s = 7.5, amplitude_m = 3.0e-5 }\ncsv_rate_hz = 250.0\n";

#[test]
fn the_fit_reads_the_steps_an_adaptive_sweep_inserted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = simulate(dir.path(), ADAPTIVE_PLAN);
    let csv = run.join("frf_kp0.csv");
    let summary = sweep_run(&run.join("summary.json"), "frf", 0.0).expect("summary").expect("the case");
    assert_eq!(summary.grid_hz.len(), 9);
    assert!(summary.refined_hz.len() >= 3, "the sweep refined: {summary:?}");

    let rec = Recording::from_file(&csv).expect("recording");
    let grid = StepSchedule::linear(3.0, 4.2, 9, 9.0, 7.5).expect("grid");
    let period = 1.0 / SAMPLE_RATE_HZ;
    // With the summary beside the recording, its refined frequencies are used.
    let (ran, source) = schedule_run(&grid, &rec, "frf", 0.0, period, None).expect("schedule");
    assert_eq!(source, InsertedSource::Summary(run.join("summary.json")));
    assert_eq!(ran.inserted.len(), summary.refined_hz.len());
    // Without it, each inserted step's frequency is measured from its base
    // motion: the same frequencies, to 1e-6.
    let alone = grid.clone().with_inserted_steps(&rec, None, period).expect("measured schedule");
    let mut measured: Vec<f64> = alone.inserted.iter().map(|s| s.frequency_hz).collect();
    measured.sort_by(f64::total_cmp);
    for (m, s) in measured.iter().zip(&summary.refined_hz) {
        assert!(rel(*m, *s) < 1e-6, "measured {m} Hz vs the summary's {s} Hz");
    }
    // The FRF of the ran schedule has every point the sweep measured, and
    // each |tip/base| is the sweep's own (the CSV is decimated to 250 Hz).
    let frf = stepped_frf(&rec, &ran, 0.0, Some(SensorSignal::ReadHalfDifference)).expect("FRF");
    assert_eq!(frf.points.len(), 9 + summary.refined_hz.len());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).expect("read"))
            .expect("json");
    let sweep_points = v["results"][0]["frf"].as_array().expect("frf points");
    for (p, s) in frf.points.iter().zip(sweep_points) {
        assert!(rel(p.frequency_hz, s["frequency_hz"].as_f64().expect("f")) < 1e-9);
        let (mine, sweeps) = (p.tip_over_base.norm(), s["tip_over_base"].as_f64().expect("|H|"));
        assert!(rel(mine, sweeps) < 2e-3, "{} Hz: {mine} vs the sweep's {sweeps}", p.frequency_hz);
    }
    // The grid alone leaves the peak between two samples 0.15 Hz apart.
    let grid_only = stepped_frf(&rec, &grid, 0.0, None).expect("grid FRF");
    assert_eq!(grid_only.points.len(), 9);

    // Through the binary: the fit says where the inserted steps came from and
    // recovers the constants.
    let out = dir.path().join("fitted.toml");
    let fitted = avc_tui()
        .args(["fit", "--profile"])
        .arg(dir.path().join("truth.toml"))
        .arg("--recording")
        .arg(&csv)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run fit");
    let stdout = String::from_utf8_lossy(&fitted.stdout);
    assert!(fitted.status.success(), "{stdout}{}", String::from_utf8_lossy(&fitted.stderr));
    assert!(
        stdout.contains(&format!(
            "9 grid steps and {} inserted by the adaptive sweep",
            summary.refined_hz.len()
        )),
        "{stdout}"
    );
    let p = Params::of_model(
        &build_model(&parse_profile(&std::fs::read_to_string(&out).expect("out"), &out).expect("loads"))
            .expect("model"),
    );
    eprintln!("adaptive: {} inserted, fitted {p:?}", summary.refined_hz.len());
    assert!(rel(p.first_mode_hz, TRUE_F1_HZ) < 0.005, "{p:?}");
    assert!(rel(p.zeta1, TRUE_ZETA1) < 0.10, "{p:?}");
    assert!(rel(p.corner_hz, TRUE_CORNER_HZ) < 0.10, "{p:?}");
}

// ---------------------------------------------------------------------------
// Chirp recordings.

/// A 2.5–5 Hz chirp over 120 s and 20 s of decay (6 time constants
/// 1/(ζω) = 1.48 s), recorded at 100 Hz: bins of 1/140 Hz.
const CHIRP_PLAN: &str = "[[experiment]]\nname = \"chirp\"\nkind = \"response\"\nkp = [0.0, 20.0]\n\
     excitation = { kind = \"chirp\", start_hz = 2.5, stop_hz = 5.0, duration_s = 120.0, amplitude_m = 3.0e-5 }\n\
     excite_s = 120.0\nrecord_s = 20.0\ncsv_rate_hz = 100.0\n";

#[test]
fn a_simulated_chirp_gives_the_natural_frequency_and_damping_with_coherence() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = simulate(dir.path(), CHIRP_PLAN);
    let mut seed = 0xC0FFEE_u64;
    let options = ChirpOptions { from_hz: 2.75, to_hz: 4.75, bins_per_point: 4 };
    let mut frfs = Vec::new();
    for kp in [0.0, 20.0] {
        let mut rec = Recording::from_file(&run.join(format!("chirp_kp{kp}.csv"))).expect("recording");
        add_noise(&mut rec.base_m, 0.2e-6, &mut seed);
        add_noise(&mut rec.tip_m, 0.5e-6, &mut seed);
        rec.relative_tip_m = rec.tip_m.iter().zip(&rec.base_m).map(|(t, b)| t - b).collect();
        frfs.push(chirp_frf(&rec, kp, Some(SensorSignal::ReadHalfDifference), &options).expect("chirp FRF"));
    }
    let f0 = &frfs[0];
    // 1/140 Hz bins, 4 per point, over 2 Hz: 70 points.
    assert_eq!(f0.points.len(), 70);
    // Coherence: high where the chirp drives the link, below 1 (the noise is real).
    assert!(f0.points.iter().all(|p| p.goodness > 0.95 && p.goodness < 1.0), "{:?}", f0.points);
    let fn_hz = f0.natural_hz.expect("a half-power peak");
    let zeta = f0.half_power.expect("half power").damping_ratio;
    // The half-power ζ of an absolute transmissibility reads a few % high at
    // ζ = 0.03 (its numerator 1 + 2jζr); the test's 10 % holds all the same.
    let min_coherence = f0.points.iter().map(|p| p.goodness).fold(1.0, f64::min);
    eprintln!("chirp: f_n {fn_hz} Hz, ζ {zeta}, lowest coherence {min_coherence}");
    assert!(rel(fn_hz, TRUE_F1_HZ) < 0.005, "f_n {fn_hz} vs {TRUE_F1_HZ}");
    assert!(rel(zeta, TRUE_ZETA1) < 0.10, "ζ {zeta} vs {TRUE_ZETA1}");
    // Against the model: |tip/base| within a few % over the band.
    let model = build_model(&parse_profile(&profile_text(CHIRP_PLAN), Path::new("t.toml")).expect("profile"))
        .expect("model");
    let lp = ContinuousLoop::new(&model);
    for p in &f0.points {
        let want = lp.response_delayed(0.0, p.frequency_hz, 1.5 / SAMPLE_RATE_HZ).tip_over_base.norm();
        assert!(
            rel(p.tip_over_base.norm(), want) < 0.03,
            "{} Hz: {} vs {want}",
            p.frequency_hz,
            p.tip_over_base.norm()
        );
    }
    // The chirp FRFs are fit input: the whole fit recovers the constants.
    let start = parse_profile(
        &profile_text(CHIRP_PLAN).replace(&format!("first_mode_hz = {TRUE_F1_HZ}"), "first_mode_hz = 3.3"),
        Path::new("s.toml"),
    )
    .expect("start");
    let base = build_model(&start).expect("model");
    let report = fit(
        &base,
        &frfs,
        &FitOptions { delay_s: 1.5 / SAMPLE_RATE_HZ, initial: Params::of_model(&base), dead_zone_v: None },
    )
    .expect("fit");
    let p = report.params;
    assert!(rel(p.first_mode_hz, TRUE_F1_HZ) < 0.005, "{report:#?}");
    assert!(rel(p.zeta1, TRUE_ZETA1) < 0.10, "{report:#?}");
    assert!(rel(p.corner_hz, TRUE_CORNER_HZ) < 0.10, "{report:#?}");
    assert_eq!(report.cases.len(), 2, "{report:#?}");
    eprintln!("chirp fit: {p:?}");
}

// ---------------------------------------------------------------------------
// The λ weights of Eq 24.

#[test]
fn weighted_response_with_unit_weights_is_the_state_space_loop() {
    let model = build_model(&parse_profile(&profile_text(CHIRP_PLAN), Path::new("t.toml")).expect("profile"))
        .expect("model");
    let lp = ContinuousLoop::new(&model);
    for (kp, f) in [(0.0, 3.0), (50.0, 3.6), (200.0, 4.4)] {
        let a = lp.response_delayed(kp, f, 1e-3).sensor_volts_per_m;
        let b =
            continuous_response_weighted_delayed(&model, kp, f, Lambda::default(), 1e-3).sensor_volts_per_m;
        assert!((a - b).norm() < 1e-9 * a.norm(), "Kp {kp}, {f} Hz: {a} vs {b}");
    }
}

/// A stepped-sine recording in steady state (each step's steady response
/// written directly), of the paper's model: the tip by Eq 18 (no weights) and
/// the sensor voltage by Eq 24 with the weights `lambda` — what the paper's
/// λ were fitted to.
fn paper_model_recording(kp: f64, lambda: Lambda, seed: &mut u64) -> String {
    let model = build_model(&parse_profile(&profile_text(CHIRP_PLAN), Path::new("t.toml")).expect("profile"))
        .expect("model");
    let lp = ContinuousLoop::new(&model);
    let delay = 1.5 / SAMPLE_RATE_HZ;
    let (rate, dwell, y) = (200.0, 2.0, 3e-5);
    let freqs: Vec<f64> = (0..31).map(|i| 3.0 + 0.04 * i as f64).collect();
    let mut cols = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut time = Vec::new();
    for (k, &f) in freqs.iter().enumerate() {
        let tip = lp.response_delayed(kp, f, delay).tip_over_base;
        let v = continuous_response_weighted_delayed(&model, kp, f, lambda, delay).sensor_volts_per_m;
        let w = std::f64::consts::TAU * f;
        for i in 0..(dwell * rate) as usize {
            let t = k as f64 * dwell + i as f64 / rate;
            let at = |h: Complex64| y * h.norm() * (w * t + h.arg()).sin();
            time.push(t);
            cols[0].push(y * (w * t).sin());
            cols[1].push(at(tip));
            cols[2].push(at(v));
        }
    }
    add_noise(&mut cols[0], 0.05e-6, seed);
    add_noise(&mut cols[1], 0.1e-6, seed);
    add_noise(&mut cols[2], 1e-3, seed);
    let mut s = String::from("time_s,base_m,tip_m,sensor0_read_V,sensor1_read_V");
    for i in 0..time.len() {
        s.push_str(&format!("\n{},{},{},{},{}", time[i], cols[0][i], cols[1][i], cols[2][i], -cols[2][i]));
    }
    s
}

#[test]
fn eq24_weights_are_recovered_from_recordings_at_several_gains() {
    let truth = Lambda { re: 1.1, img: 0.8 };
    let mut seed = 42u64;
    let schedule = StepSchedule::linear(3.0, 4.2, 31, 2.0, 0.0).expect("schedule");
    let frfs: Vec<_> = [0.0, 10.0, 20.0]
        .iter()
        .map(|&kp| {
            let text = paper_model_recording(kp, truth, &mut seed);
            let rec = Recording::parse(&text, Path::new(&format!("paper_kp{kp}.csv"))).expect("recording");
            stepped_frf(&rec, &schedule, kp, Some(SensorSignal::ReadHalfDifference)).expect("FRF")
        })
        .collect();
    let model = build_model(&parse_profile(&profile_text(CHIRP_PLAN), Path::new("t.toml")).expect("profile"))
        .expect("model");
    let params = Params::of_model(&model);
    let l = fit_lambda(&model, &params, &frfs, 1.5 / SAMPLE_RATE_HZ).expect("λ fit");
    eprintln!("λ fit: {l:#?}");
    assert!(rel(l.lambda_re, 1.1) < 0.01, "{l:#?}");
    assert!(rel(l.lambda_img, 0.8) < 0.01, "{l:#?}");
    assert!(l.lambda_re_sigma > 0.0 && l.lambda_re_sigma < 0.01, "{l:#?}");
    assert_eq!(l.cases.len(), 3);
    for c in &l.cases {
        // The weights explain the sensor voltage far better than λ = 1.
        assert!(c.rms_log_residual < 0.5 * c.rms_log_residual_unweighted, "{c:?}");
    }
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    // From the uncontrolled case alone the weights act on the numerator only:
    // the fit says it had one gain.
    let one = fit_lambda(&model, &params, &frfs[..1], 1.5 / SAMPLE_RATE_HZ).expect("λ fit");
    assert!(one.warnings.iter().any(|w| w.contains("one gain only")), "{:?}", one.warnings);
    assert!(l.usable);

    // Through the binary: `--lambda` writes the weights into [model].
    let dir = tempfile::tempdir().expect("tempdir");
    let plan = "[[experiment]]\nname = \"frf\"\nkind = \"sweep\"\nkp = [0.0, 10.0, 20.0]\nmax_points = 31\n\
         excitation = { kind = \"stepped_sine\", start_hz = 3.0, stop_hz = 4.2, steps = 31, dwell_s = 2.0, \
         settle_s = 0.0, amplitude_m = 3.0e-5 }\n";
    std::fs::write(dir.path().join("truth.toml"), profile_text(plan)).expect("profile");
    let mut seed = 43u64;
    let mut cmd = avc_tui();
    cmd.args(["fit", "--lambda", "--profile"]).arg(dir.path().join("truth.toml"));
    for kp in [0.0, 10.0, 20.0] {
        let path = dir.path().join(format!("paper_kp{kp}.csv"));
        std::fs::write(&path, paper_model_recording(kp, truth, &mut seed)).expect("recording");
        cmd.arg("--recording").arg(&path);
    }
    let out = dir.path().join("fitted.toml");
    let run = cmd.arg("--out").arg(&out).output().expect("run fit --lambda");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("Eq 24 weights (sensor voltage over 3 case(s))"), "{stdout}");
    let text = std::fs::read_to_string(&out).expect("written");
    let model_table = &text[text.find("\n[model]").expect("a [model] table")..];
    assert!(model_table.contains("# λ weights of Eq 24 fitted by avc-tui fit --lambda"), "{text}");
    assert_eq!(text.matches("lambda_re =").count(), 1, "{text}");
    let fitted = parse_profile(&text, &out).expect("loads");
    let (re, img) =
        (fitted.model.lambda_re.expect("λ_RE written"), fitted.model.lambda_img.expect("λ_IMG written"));
    eprintln!("fit --lambda: λ = ({re}, {img}); stdout:\n{stdout}{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains(&format!("λ_RE {re:.4}")), "{stdout}");
    assert!(stdout.contains(&format!("λ_IMG {img:.4}")), "{stdout}");
    // The paper's procedure: in this model v/w_rel changes with Kp, so the
    // high-pass fit of stage 1 is off (its corner comes out near 2.1 Hz); the
    // circuit is taken from Eq 25 with it free (the tip's response at three
    // gains), and the weights relative to it are the true ones.
    assert!(rel(re, 1.1) < 0.01 && rel(img, 0.8) < 0.01, "λ ({re}, {img})");
    let p = Params::of_model(&build_model(&fitted).expect("model"));
    assert!(rel(p.corner_hz, TRUE_CORNER_HZ) < 0.01, "{p:?}");
    assert!(rel(p.volts_per_tip_metre, TRUE_VOLTS_PER_TIP_METRE) < 0.01, "{p:?}");
    assert!(rel(p.first_mode_hz, TRUE_F1_HZ) < 0.005 && rel(p.zeta1, TRUE_ZETA1) < 0.10, "{p:?}");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("from Eq 25 with the circuit free"), "{stderr}");
}

// ---------------------------------------------------------------------------
// Bad inputs of the new kinds: status 2, the file, line and problem named,
// nothing written.

fn refused(dir: &Path, args: &[&str], expect: &[&str]) {
    let out = dir.join("never.toml");
    let run = avc_tui()
        .args(["fit", "--profile"])
        .arg(dir.join("truth.toml"))
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run avc-tui fit");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{args:?}: {stderr}");
    for e in expect {
        assert!(stderr.contains(e), "{args:?}: expected `{e}` in: {stderr}");
    }
    assert!(!out.exists(), "{args:?}: nothing may be written");
}

#[test]
fn bad_chirp_recordings_and_summaries_exit_2_naming_the_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("truth.toml"), profile_text(CHIRP_PLAN)).expect("profile");
    let header = "time_s,base_m,tip_m,sensor0_read_V,sensor1_read_V";
    let row = |t: f64| format!("{t},{},{},0.1,-0.1", 1e-5 * (20.0 * t).sin(), 2e-5 * (20.0 * t).sin());
    let good: Vec<String> = (0..400).map(|i| row(i as f64 * 0.01)).collect();
    let with = |lines: &[String]| format!("{header}\n{}\n", lines.join("\n"));
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).expect("write");
        format!("{}@0", p.display())
    };

    let missing = write("missing.csv", &with(&good).replacen("base_m,", "", 1));
    refused(dir.path(), &["--chirp", &missing], &["missing.csv:1:", "missing column `base_m`"]);
    let units = write("units.csv", &with(&good).replacen("tip_m", "tip_um", 1));
    refused(dir.path(), &["--chirp", &units], &["units.csv:1:", "unit `um`"]);
    let mut nan = good.clone();
    nan[10] = nan[10].replacen("0.1", "nan", 1);
    let nan = write("nan.csv", &with(&nan));
    refused(dir.path(), &["--chirp", &nan], &["nan.csv:12:", "not finite"]);
    let mut back = good.clone();
    back[20] = row(0.1);
    let back = write("back.csv", &with(&back));
    refused(dir.path(), &["--chirp", &back], &["back.csv:22:", "increase strictly"]);
    let mut uneven = good.clone();
    uneven[30] = row(0.3004);
    let uneven = write("uneven.csv", &with(&uneven));
    refused(dir.path(), &["--chirp", &uneven], &["uneven.csv:32:", "evenly spaced"]);
    // 4 s at 100 Hz: bins of 0.25 Hz, so 2.75–4.75 Hz holds 2 points of 4 bins.
    let short = write("short.csv", &with(&good));
    refused(dir.path(), &["--chirp", &short], &["short.csv:", "too short for a chirp FRF"]);
    refused(
        dir.path(),
        &["--chirp", &write("tiny.csv", &with(&good[..5]))],
        &["tiny.csv:", "only 5 data rows"],
    );
    refused(
        dir.path(),
        &["--chirp", &short, "--chirp-bins", "1"],
        &["--chirp-bins <N>", "1 is not in 2..=1024"],
    );

    // A summary that is not of the recording's run.
    std::fs::write(dir.path().join("truth.toml"), profile_text(ADAPTIVE_PLAN)).expect("profile");
    let rec =
        write("frf_kp0.csv", &with(&(0..(9 * 900 + 700)).map(|i| row(i as f64 * 0.01)).collect::<Vec<_>>()));
    let summary = dir.path().join("summary.json");
    std::fs::write(
        &summary,
        r#"{"results": [{"experiment": "frf", "kind": "sweep", "kp": 0.0, "frf": [{"frequency_hz": 3.0, "refined": false}]}]}"#,
    )
    .expect("summary");
    refused(dir.path(), &["--recording", &rec], &["summary.json:", "ran a grid of 1 frequencies"]);
    std::fs::write(&summary, "not json").expect("summary");
    refused(dir.path(), &["--recording", &rec], &["summary.json:", "not a summary.json this program wrote"]);
    refused(
        dir.path(),
        &["--recording", &rec, "--summary", &dir.path().join("absent.json").display().to_string()],
        &["absent.json: cannot read"],
    );
}

// ---------------------------------------------------------------------------
// The tip's rotary inertia in `avc-tui model`.

#[test]
fn model_json_carries_the_tip_inertia() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = profile_text(CHIRP_PLAN).replacen("tip_mass_kg", "tip_inertia_kg_m2 = 2e-6\ntip_mass_kg", 1);
    let path = dir.path().join("j.toml");
    std::fs::write(&path, text).expect("profile");
    let run = avc_tui().args(["model", "--json", "--profile"]).arg(&path).output().expect("model");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).expect("json");
    assert_eq!(v["tip"]["tip_inertia_kg_m2"].as_f64(), Some(2e-6));
    assert_eq!(v["tip"]["tip_mass_kg"].as_f64(), Some(0.012));
    let plain = avc_tui().args(["model", "--profile"]).arg(&path).output().expect("model");
    assert!(String::from_utf8_lossy(&plain.stdout).contains("rotary inertia 0.000002 kg·m²"));
}
