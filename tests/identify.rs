//! Identification acceptance (issue 12): simulated stepped-sine recordings of
//! a bench with known constants, with noise, through the headless runner and
//! its CSV files; the fit must recover the first mode within 0.5 %, ζ₁ within
//! 10 % and the sensor corner within 10 %. And bad recordings are refused with
//! the file, line and problem, through the library and the binary.

#[path = "support/bench_sweep.rs"]
mod bench_sweep;
use std::path::{Path, PathBuf};
use std::process::Command;

use avc_tui::headless::{run_plan, HeadlessOptions};
use avc_tui::identify::{fit, stepped_frf, FitOptions, Params, Recording, SensorSignal, StepSchedule};
use avc_tui::model::build::build_model;
use avc_tui::profile::load::parse_profile;

/// Known constants of the simulated bench.
const TRUE_F1_HZ: f64 = 3.59;
const TRUE_ZETA1: f64 = 0.03;
const TRUE_CORNER_HZ: f64 = 2.763;
const TRUE_VOLTS_PER_TIP_METRE: f64 = 1508.0;

const SAMPLE_RATE_HZ: f64 = 1500.0;
const KPS: [f64; 3] = [0.0, 20.0, 40.0];
// Stepped sine: 3.0–5.1 Hz in 0.03 Hz steps (7 inside the uncontrolled
// half-power band 2ζf = 0.215 Hz; the control moves the peak up to about
// 4.1 Hz at Kp 40); each dwell 6 s, the first 4.5 s (3 time constants
// 1/(ζω) = 1.48 s of the uncontrolled link) discarded.
const START_HZ: f64 = 3.0;
const STOP_HZ: f64 = 5.1;
const STEPS: usize = 71;
const DWELL_S: f64 = 6.0;
const SETTLE_S: f64 = 4.5;

/// bench_sweep's link, patches and model, with the given constants and
/// without its free-decay damping calibration.
fn profile_text(f1: f64, zeta1: f64, corner: f64, vptm: f64, tail: &str) -> String {
    let head = bench_sweep::link_with_zeta1(zeta1);
    format!(
        "{head}\n[sensor_circuit]\nkind = \"identified\"\ncorner_hz = {corner}\nvolts_per_tip_metre = {vptm}\n\n\
         [calibration]\nfirst_mode_hz = {f1}\n\n\
         [controller]\nkp = 0.0\nactuator_limit_v = 350.0\nsample_rate_hz = {SAMPLE_RATE_HZ}\n\n{tail}"
    )
}

fn truth_profile_text() -> String {
    let kps: Vec<String> = KPS.iter().map(|k| format!("{k:.1}")).collect();
    profile_text(
        TRUE_F1_HZ,
        TRUE_ZETA1,
        TRUE_CORNER_HZ,
        TRUE_VOLTS_PER_TIP_METRE,
        &format!(
            "[chain]\nkind = \"ideal\"\nnoise = {{ rms_v = 0.02, seed = 11 }}\n\n\
             [[experiment]]\nname = \"frf\"\nkind = \"sweep\"\nkp = [{}]\n\
             excitation = {{ kind = \"stepped_sine\", start_hz = {START_HZ}, stop_hz = {STOP_HZ}, steps = {STEPS}, \
             dwell_s = {DWELL_S}, settle_s = {SETTLE_S}, amplitude_m = 3.0e-5 }}\ncsv_rate_hz = 250.0\n",
            kps.join(", ")
        ),
    )
}

/// Gaussian noise from a fixed LCG + Box–Muller (a laser sensor's noise on
/// the recorded displacements).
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

fn simulate(dir: &Path) -> Vec<PathBuf> {
    let profile_path = dir.join("truth.toml");
    let text = truth_profile_text();
    std::fs::write(&profile_path, &text).expect("write profile");
    let profile = parse_profile(&text, &profile_path).expect("truth profile parses");
    let out = dir.join("run");
    let options = HeadlessOptions { out_dir: out.clone(), jobs: 2, progress: false };
    run_plan(&profile, &profile_path, &options).expect("simulated sweep runs");
    KPS.iter().map(|k| out.join(format!("frf_kp{k}.csv"))).collect()
}

#[test]
fn fit_recovers_known_constants_from_noisy_simulated_recordings() {
    let dir = tempfile::tempdir().expect("tempdir");
    let files = simulate(dir.path());
    let schedule = StepSchedule::linear(START_HZ, STOP_HZ, STEPS, DWELL_S, SETTLE_S).expect("schedule");
    let mut seed = 0x1234_5678_u64;
    let frfs: Vec<_> = files
        .iter()
        .zip(KPS)
        .map(|(path, kp)| {
            let mut rec = Recording::from_file(path).expect("the program's own CSV reads back");
            add_noise(&mut rec.base_m, 0.2e-6, &mut seed);
            add_noise(&mut rec.tip_m, 0.5e-6, &mut seed);
            rec.relative_tip_m = rec.tip_m.iter().zip(&rec.base_m).map(|(t, b)| t - b).collect();
            stepped_frf(&rec, &schedule, kp, Some(SensorSignal::ReadHalfDifference)).expect("FRF")
        })
        .collect();
    // The noise is real: no point is perfect.
    assert!(frfs.iter().flat_map(|f| &f.points).all(|p| p.goodness < 0.99999), "noise missing");

    // Start from a deliberately wrong model: every constant off by 8–35 %.
    let start_text = profile_text(3.3, 0.012, 1.8, 1000.0, "[chain]\nkind = \"ideal\"\n");
    let start_profile = parse_profile(&start_text, Path::new("start.toml")).expect("start profile");
    let base = build_model(&start_profile).expect("model");
    let options =
        FitOptions { delay_s: 1.5 / SAMPLE_RATE_HZ, initial: Params::of_model(&base), dead_zone_v: None };
    let report = fit(&base, &frfs, &options).expect("fit");
    let p = report.params;
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    assert!(rel(p.first_mode_hz, TRUE_F1_HZ) < 0.005, "f1 {} vs {TRUE_F1_HZ}: {report:#?}", p.first_mode_hz);
    assert!(rel(p.zeta1, TRUE_ZETA1) < 0.10, "ζ1 {} vs {TRUE_ZETA1}: {report:#?}", p.zeta1);
    assert!(
        rel(p.corner_hz, TRUE_CORNER_HZ) < 0.10,
        "corner {} vs {TRUE_CORNER_HZ}: {report:#?}",
        p.corner_hz
    );
    assert!(
        rel(p.volts_per_tip_metre, TRUE_VOLTS_PER_TIP_METRE) < 0.10,
        "S {} vs {TRUE_VOLTS_PER_TIP_METRE}: {report:#?}",
        p.volts_per_tip_metre
    );
    // One residual row per case, each small, and finite uncertainties.
    assert_eq!(report.cases.len(), KPS.len(), "{report:#?}");
    for c in &report.cases {
        assert!(c.frequency_residual.abs() < 0.01 && c.zeta_residual.abs() < 0.2, "{c:?}");
    }
    assert!(report.circuit.corner_sigma_hz.is_finite() && report.circuit.corner_sigma_hz > 0.0);
    assert!(report.zeta1_sigma.is_finite(), "{report:#?}");
    eprintln!("{report:#?}");
}

fn avc_tui() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-tui"))
}

#[test]
fn fit_command_writes_a_profile_that_rebuilds_to_the_fit_and_refuses_foreign_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let files = simulate(dir.path());
    let out = dir.path().join("fitted.toml");
    let svg = dir.path().join("fit.svg");
    let mut cmd = avc_tui();
    cmd.args(["fit", "--profile"]).arg(dir.path().join("truth.toml"));
    for f in &files {
        cmd.arg("--recording").arg(f);
    }
    cmd.arg("--out").arg(&out).arg("--svg").arg(&svg);
    let run = cmd.output().expect("run avc-tui fit");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("FRF residuals per case"), "{stdout}");
    let text = std::fs::read_to_string(&out).expect("fitted profile written");
    assert!(text.starts_with("# written by avc-tui"), "{text}");
    assert!(text.contains("frf_kp20.csv (Kp 20"), "provenance lists the recordings: {text}");
    let fitted = parse_profile(&text, &out).expect("the fitted profile loads");
    assert_eq!(fitted.name, "fitted");
    let p = Params::of_model(&build_model(&fitted).expect("model"));
    assert!((p.first_mode_hz / TRUE_F1_HZ - 1.0).abs() < 0.005, "{p:?}");
    assert!((p.zeta1 / TRUE_ZETA1 - 1.0).abs() < 0.10, "{p:?}");
    assert!((p.corner_hz / TRUE_CORNER_HZ - 1.0).abs() < 0.10, "{p:?}");
    let plot = std::fs::read_to_string(&svg).expect("svg written");

    // --decay: a free decay x = A e^{−ζωt} cos(ω_d t) after 2 s of base
    // motion, ζ = 0.012 at 3.5 Hz; the log decrement printed is ζ.
    let (zeta, w) = (0.012f64, std::f64::consts::TAU * 3.5);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let mut decay = String::from("time_s,base_m,tip_m");
    for i in 0..(30 * 400) {
        let t = i as f64 / 400.0;
        let (b, x) = if t < 2.0 {
            (1e-4 * (w * t).sin(), 0.0)
        } else {
            (0.0, 1e-3 * (-zeta * w * (t - 2.0)).exp() * (wd * (t - 2.0)).cos())
        };
        decay.push_str(&format!("\n{t},{b},{}", b + x));
    }
    let decay_path = dir.path().join("decay.csv");
    std::fs::write(&decay_path, decay).expect("decay csv");
    let with_decay = cmd.arg("--decay").arg(&decay_path).output().expect("run with --decay");
    let stdout = String::from_utf8_lossy(&with_decay.stdout);
    assert!(with_decay.status.success(), "{}", String::from_utf8_lossy(&with_decay.stderr));
    assert!(stdout.contains("decay.csv: ζ 0.01200 (log decrement"), "{stdout}");
    assert!(plot.contains("<svg") && plot.contains("fitted model, Kp 40"), "svg");

    // A second run replaces its own output; a file of the user's is refused
    // with status 2 and left as it was.
    let again = cmd.output().expect("rerun");
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    std::fs::write(&out, "mine\n").expect("user file");
    let refused = cmd.output().expect("run");
    assert_eq!(refused.status.code(), Some(2), "{}", String::from_utf8_lossy(&refused.stderr));
    assert_eq!(std::fs::read_to_string(&out).expect("kept"), "mine\n");
}

/// A bad recording through the binary: status 2, the file, line and problem
/// named on stderr, nothing written.
fn refused(dir: &Path, name: &str, csv: &str, expect: &str) {
    let profile = dir.join("truth.toml");
    std::fs::write(&profile, truth_profile_text()).expect("profile");
    let rec = dir.join(name);
    std::fs::write(&rec, csv).expect("recording");
    let out = dir.join("never.toml");
    let run = avc_tui()
        .args(["fit", "--profile"])
        .arg(&profile)
        .arg("--recording")
        .arg(format!("{}@0", rec.display()))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run avc-tui fit");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{name}: {stderr}");
    assert!(stderr.contains(&format!("{}", rec.display())) && stderr.contains(expect), "{name}: {stderr}");
    assert!(!out.exists(), "{name}: nothing may be written");
}

#[test]
fn bad_recordings_exit_2_naming_file_line_and_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    let header = "time_s,base_m,tip_m,relative_tip_m,sensor_true_V,sensor0_read_V,sensor1_read_V,actuator0_cmd_V,actuator1_cmd_V";
    let row = |t: f64| format!("{t},1e-5,2e-5,1e-5,0.1,0.1,-0.1,0,0");
    let good: Vec<String> = (0..40).map(|i| row(i as f64 * 0.004)).collect();
    let with = |lines: &[String]| format!("{header}\n{}\n", lines.join("\n"));

    let missing = with(&good).replacen("tip_m,", "", 1).replace(",2e-5,", ",");
    refused(dir.path(), "missing.csv", &missing, "missing.csv:1: missing column `tip_m`");
    let units = with(&good).replacen("base_m", "base_mm", 1);
    refused(dir.path(), "units.csv", &units, "units.csv:1: column 2 `base_mm` is in unit `mm`");
    refused(dir.path(), "short.csv", &with(&good[..5]), "only 5 data rows");
    let mut nan = good.clone();
    nan[6] = nan[6].replacen("2e-5", "NaN", 1);
    refused(dir.path(), "nan.csv", &with(&nan), "nan.csv:8: `tip_m` = `NaN` is not finite");
    let mut back = good.clone();
    back[9] = row(0.0);
    refused(dir.path(), "time.csv", &with(&back), "time.csv:11: time 0 s is not after");
    // Valid rows, but far too short for the profile's stepped sine (426 s).
    refused(dir.path(), "sched.csv", &with(&good), "too short for the stepped sine");
}

/// The committed figures file loads, every figure has a value, a unit and a
/// source, and the values are the paper's (typed here from its text).
#[test]
fn paper_figures_file_is_complete() {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Figure {
        id: String,
        quantity: String,
        value: f64,
        unit: String,
        bench: String,
        kp: f64,
        #[serde(default)]
        band_m: Option<f64>,
        #[serde(default)]
        chain: Option<String>,
        #[serde(default)]
        weight: Option<f64>,
        source: String,
    }
    #[derive(serde::Deserialize)]
    struct Figures {
        figure: Vec<Figure>,
    }
    let text = include_str!("../profiles/data/paper_figures.toml");
    let f: Figures = toml::from_str(text).expect("figures file parses");
    let expected = [
        ("first_mode", 3.59),
        ("settling_uncontrolled", 22.7),
        ("settling_controlled", 2.3),
        ("decrease_optimal", 89.9),
        ("decrease_converged", 85.4),
        ("gamma_v_uncontrolled", 0.0837),
        ("sensor_amplitude", 8.0),
        ("sensor_corner", 2.763),
        ("robot_settling_uncontrolled", 9.04),
        ("robot_settling_controlled", 2.76),
        ("robot_decrease_circle", 74.93),
        ("robot_sensor_corner", 5.024),
    ];
    assert_eq!(f.figure.len(), expected.len());
    for (fig, (id, value)) in f.figure.iter().zip(expected) {
        assert_eq!(fig.id, id);
        assert_eq!(fig.value, value, "{id}");
        assert!(!fig.unit.is_empty() && !fig.source.is_empty() && !fig.quantity.is_empty(), "{id}");
        assert!(fig.bench == "shaker" || fig.bench == "robot", "{id}");
        assert!(fig.kp >= 0.0 && fig.band_m.is_none_or(|b| b > 0.0), "{id}");
        assert!(fig.chain.as_deref().is_none_or(|c| c == "rpi"), "{id}");
        assert!(fig.weight.is_none_or(|w| w == 0.0), "{id}: the shipped file weights a figure 1 or 0");
    }
}
