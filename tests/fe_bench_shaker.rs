//! `build_model` on the shipped bench_shaker profile, against an independent
//! implementation of the same stepped-beam model and against the model notes'
//! claims about Table 2.
//!
//! The reference numbers come from a separate NumPy/SciPy script (Hermite
//! elements assembled by hand, `scipy.linalg.eigh(K, M)`, 200 elements, the
//! same sandwich sections): with the patches at sensor 5–21 mm,
//! actuator 25–91 mm) the uncalibrated modes are 2.935490, 23.28062 and
//! 62.21349 Hz; with the actuator flush at the clamp (0–66 mm, sensor 66–82 mm)
//! 3.118669 Hz, and with the sensor flush (0–16 mm, actuator 16–82 mm) 3.096139 Hz.

use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, Profile};

/// The shipped profile with three modes kept (it ships with one, as the paper).
fn shaker() -> Profile {
    let mut p = load_profile("bench_shaker").expect("shipped profile");
    p.model.modes = 3;
    p
}

fn place(p: &mut Profile, sensor_start: f64, actuator_start: f64) {
    p.patches[0].end_m = sensor_start + (p.patches[0].end_m - p.patches[0].start_m);
    p.patches[0].start_m = sensor_start;
    p.patches[1].end_m = actuator_start + (p.patches[1].end_m - p.patches[1].start_m);
    p.patches[1].start_m = actuator_start;
}

#[test]
fn shipped_profile_calibrates_from_the_notes_value() {
    // The shipped profile has the actuator pair flush at the clamp (0–66 mm)
    // and the sensor pair next to it (66–82 mm): SciPy gives 3.118669 Hz.
    let m = build_model(&shaker()).unwrap();
    assert_eq!(m.modes.len(), 3);
    assert!((m.first().frequency_hz - 3.59).abs() < 0.02);
    let cal = m.calibration;
    assert!((cal.uncalibrated_first_mode_hz - 3.118669).abs() < 1e-5, "{}", cal.uncalibrated_first_mode_hz);
    // (3.59/3.118669)^2 = 1.325105.
    assert!((cal.stiffness_scale - 1.325105).abs() < 1e-5, "{}", cal.stiffness_scale);
}

#[test]
fn calibration_scales_every_mode_of_the_scipy_reference() {
    let mut p = shaker();
    // The placement the SciPy reference was run with: sensor 5–21 mm, actuator 25–91 mm.
    place(&mut p, 0.005, 0.025);
    let m = build_model(&p).unwrap();
    assert!((m.first().frequency_hz - 3.59).abs() < 0.02);
    let cal = m.calibration;
    assert!(cal.stiffness_scale > 1.0);
    // 3.59/2.935490 squared = 1.495642.
    assert!((cal.stiffness_scale - 1.495642).abs() < 1e-5, "{}", cal.stiffness_scale);
    // This placement (gaps of 5 mm at the clamp and 4 mm between the pairs)
    // gives 2.94 Hz, matched by the SciPy model.
    assert!((cal.uncalibrated_first_mode_hz - 2.935490).abs() < 1e-5, "{}", cal.uncalibrated_first_mode_hz);
    for (mode, raw_hz) in m.modes.iter().zip([2.935490, 23.28062, 62.21349]) {
        let calibrated_hz = raw_hz * cal.stiffness_scale.sqrt();
        assert!(
            (mode.frequency_hz / calibrated_hz - 1.0).abs() < 2e-6,
            "{} vs {calibrated_hz}",
            mode.frequency_hz
        );
    }
    assert_eq!(m.length_m, 0.272);
}

#[test]
fn patches_flush_at_the_clamp_give_the_notes_value() {
    // Model notes §1: "with the patches at the root the first mode comes out a
    // little above 3.1 Hz".
    let mut p = shaker();
    p.calibration = None;
    for (sensor, actuator, scipy_hz) in [(0.066, 0.0, 3.118669), (0.0, 0.016, 3.096139)] {
        place(&mut p, sensor, actuator);
        let f = build_model(&p).unwrap().first().frequency_hz;
        assert!((3.0..3.3).contains(&f), "{f}");
        assert!((f - scipy_hz).abs() < 1e-5, "{f} vs {scipy_hz}");
    }
}

#[test]
fn no_placement_reaches_the_measured_first_mode() {
    // Model notes §1: no placement of the Table 2 patches reaches 3.59 Hz.
    let mut p = shaker();
    p.calibration = None;
    p.model.elements = 30;
    let mut highest: f64 = 0.0;
    for step in 0..=18 {
        let a = 0.01 * step as f64;
        for (sensor, actuator) in [(a + 0.066, a), (a, a + 0.016)] {
            place(&mut p, sensor, actuator);
            highest = highest.max(build_model(&p).unwrap().first().frequency_hz);
        }
    }
    assert!(highest < 3.2 && highest > 3.1, "highest first mode over placements {highest}");
}

#[test]
fn mode_one_is_wired_to_stabilise_and_shapes_are_signed() {
    let m = build_model(&shaker()).unwrap();
    for mode in &m.modes {
        assert!(mode.tip_shape > 0.0);
    }
    let first = m.first();
    assert!(first.actuator_coupling * first.sensor_coupling > 0.0);
    assert!(first.actuator_coupling * first.sensor_sensitivity > 0.0);
    // The identified circuit: s₁/φ₁(L) is the profile's volts per tip metre
    // (1507.6, fitted to the paper's figures).
    let volts_per_mm = first.sensor_sensitivity / first.tip_shape / 1000.0;
    assert!((volts_per_mm - 1.5076).abs() < 1e-9, "{volts_per_mm}");
    // The physical patch (R 15 MΩ, C 7.89 nF at the shipped layout) gives
    // κ₁/(C φ₁(L)) = 4.0646e-5 / 7.89e-9 / 8.4197 = 0.6118 V/mm (the
    // reviewer's independent FE gives the same): below the identified value.
    let mut p = shaker();
    p.sensor_circuit =
        avc_tui::profile::SensorCircuit::Physical { resistance_ohm: 15.0e6, capacitance_f: 7.89e-9 };
    let physical = build_model(&p).unwrap();
    let volts_per_mm = physical.first().sensor_sensitivity / physical.first().tip_shape / 1000.0;
    assert!((volts_per_mm - 0.6118).abs() < 5e-4, "{volts_per_mm}");
}
