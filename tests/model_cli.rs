//! `avc-tui model` through the binary: the calibrated first mode and the JSON
//! a script reads.

use std::process::Command;

fn model_json(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .args(["model", "--profile", "bench_shaker", "--json"])
        .args(args)
        .output()
        .expect("run avc-tui");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn bench_shaker_first_mode_is_the_calibrated_3_59_hz() {
    let v = model_json(&[]);
    let f = v["modes"][0]["frequency_hz"].as_f64().expect("frequency_hz");
    // The issue asks for 3.59 ± 0.02 Hz; the calibration lands on it exactly.
    assert!((f - 3.59).abs() < 1e-9, "{f}");
    // The calibration is visible: Table 2 alone gives 3.119 Hz.
    let raw = v["calibration"]["uncalibrated_first_mode_hz"].as_f64().expect("uncalibrated");
    assert!((raw - 3.1187).abs() < 1e-3, "{raw}");
    for key in ["tip_shape", "participation", "actuator_coupling", "sensor_coupling"] {
        assert!(v["modes"][0][key].as_f64().expect(key).is_finite(), "{key}");
    }
}

#[test]
fn frf_rows_cover_every_gain_and_frequency_and_peak_at_resonance_without_control() {
    let v = model_json(&["--kp", "0,1040", "--from-hz", "3", "--to-hz", "4.2", "--points", "13"]);
    let rows = v["frf"].as_array().expect("frf array");
    assert_eq!(rows.len(), 2 * 13);
    let open: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r["kp"].as_f64() == Some(0.0))
        .map(|r| (r["frequency_hz"].as_f64().unwrap(), r["tip_over_base"].as_f64().unwrap()))
        .collect();
    let peak = open.iter().copied().fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    // Grid step 0.1 Hz: the uncontrolled peak sits on the 3.6 Hz point next to 3.59 Hz.
    assert!((peak.0 - 3.6).abs() < 1e-9, "{peak:?}");
    // One mode, no control: |1 + φΓω²/(ωn² − ω² + 2jζωnω)|, written out here
    // from the reported modal numbers.
    let m = &v["modes"][0];
    let (phi, gamma, zeta) = (
        m["tip_shape"].as_f64().unwrap(),
        m["participation"].as_f64().unwrap(),
        m["damping_ratio"].as_f64().unwrap(),
    );
    let (wn, w) = (2.0 * std::f64::consts::PI * 3.59, 2.0 * std::f64::consts::PI * 3.6);
    let (re, im) = (wn * wn - w * w, 2.0 * zeta * wn * w);
    let k = phi * gamma * w * w / (re * re + im * im);
    let closed_form = ((1.0 + k * re).powi(2) + (k * im).powi(2)).sqrt();
    assert!((peak.1 / closed_form - 1.0).abs() < 1e-9, "{} vs {closed_form}", peak.1);
    for r in rows {
        assert!(r["sensor_volts_per_m"].as_f64().unwrap() > 0.0);
        assert!(r["sensor_phase_deg"].as_f64().unwrap().abs() <= 180.0);
    }
}

#[test]
fn bad_gain_is_refused_with_status_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .args(["model", "--profile", "bench_shaker", "--kp=-5"])
        .output()
        .expect("run avc-tui");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--kp -5"));
}

#[test]
fn eq24_weights_of_one_give_back_eq19_and_the_papers_weights_change_it() {
    let unit = model_json(&["--lambda-re", "1", "--lambda-img", "1", "--kp", "0,520", "--points", "5"]);
    for r in unit["frf"].as_array().expect("frf") {
        let (w, v) =
            (r["weighted_sensor_volts_per_m"].as_f64().unwrap(), r["sensor_volts_per_m"].as_f64().unwrap());
        assert!((w / v - 1.0).abs() < 1e-9, "{w} vs {v}");
    }
    let paper = model_json(&["--lambda-re", "1.1", "--lambda-img", "0.8", "--kp", "0", "--points", "5"]);
    // At Kp 0 Eq 24's sensor response is λ_RE·RE + j λ_IMG·IMG times P: at
    // 1.5 Hz, well below the 2.763 Hz corner, IMG dominates, so |v| falls
    // towards 0.8 of Eq 19's; at 6.75 Hz RE dominates and it rises towards 1.1.
    let rows = paper["frf"].as_array().expect("frf");
    let ratio = |r: &serde_json::Value| {
        r["weighted_sensor_volts_per_m"].as_f64().unwrap() / r["sensor_volts_per_m"].as_f64().unwrap()
    };
    assert!(ratio(&rows[0]) < 0.9 && ratio(&rows[0]) > 0.8, "{}", ratio(&rows[0]));
    assert!(ratio(&rows[4]) > 1.05 && ratio(&rows[4]) < 1.1, "{}", ratio(&rows[4]));
    assert!(model_json(&[])["frf"][0].get("weighted_sensor_volts_per_m").is_none());
}
