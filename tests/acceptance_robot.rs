//! The robot experiments through the headless runner (issue «The robot: KUKA
//! iiwa 7 R800 kinematics and the robot profiles»).

use avc_tui::experiment::Signal;
use avc_tui::headless::{run_plan, HeadlessOptions, Summary};
use avc_tui::profile::{load_profile, resolve_profile_path, Excitation, Profile};

fn run(mut p: Profile, name: &str, edit: impl FnOnce(&mut Profile)) -> (Summary, tempfile::TempDir) {
    edit(&mut p);
    let out = tempfile::tempdir().expect("temp dir");
    let options = HeadlessOptions { out_dir: out.path().join("run"), jobs: 2, progress: false };
    let summary = run_plan(&p, &resolve_profile_path(name).expect("path"), &options).expect("plan runs");
    (summary, out)
}

#[test]
fn joint_one_impulse_settles_faster_with_control_and_the_gain_stops_mattering() {
    let (s, _dir) = run(load_profile("kuka_impulse").expect("profile"), "kuka_impulse", |p| {
        p.experiments[0].kp = vec![0.0, 200.0, 400.0];
    });
    let t = |kp: f64| {
        s.results.iter().find(|r| r.kp == kp).and_then(|r| r.settling_time_s).expect("settles in the record")
    };
    // Paper Fig 12: 9.04 s without control, 2.76 s from Kp 340 on, no gain
    // beyond that helps. The model's uncontrolled value rests on an assumed
    // joint acceleration (see the README); the controlled floor does not.
    assert!(t(0.0) > 3.0 * t(200.0), "{} vs {}", t(0.0), t(200.0));
    assert!((t(400.0) - 2.76).abs() < 1.0, "{}", t(400.0));
    assert!((t(400.0) - t(200.0)).abs() < 0.1, "{} vs {}", t(400.0), t(200.0));
}

#[test]
fn circling_at_resonance_loses_most_of_the_vibration_under_control_and_the_clipped_reference_is_marked() {
    let (s, dir) = run(load_profile("kuka_circle").expect("profile"), "kuka_circle", |p| {
        p.experiments.truncate(1);
        p.experiments[0].kp = vec![0.0, 200.0];
    });
    let row = |kp: f64| s.results.iter().find(|r| r.kp == kp).expect("row").clone();
    // The Kp 0 reading sits at the Pi chain's full scale,
    // 1023·5/1024/0.5 + 0.6 = 10.590 V: it is the ADC, not the vibration.
    let r0 = row(0.0);
    let reading = r0.sensor_reading_peak_v.expect("reading");
    assert!((reading - 10.590).abs() < 1e-3, "{reading}");
    assert_eq!(r0.reading_clipped, Some(true));
    // So the decrease is taken on the true |tip − base| of the simulated
    // bench, for every gain of the experiment, and every row says so.
    for r in [&r0, &row(200.0)] {
        assert_eq!(r.measured_on, Some(Signal::RelativeTip), "Kp {}", r.kp);
        assert_eq!(r.unit, Some("m"));
        assert_eq!(r.reference_clipped, Some(true));
        assert!(r.notes.iter().any(|n| n.contains("true |tip − base|")), "{:?}", r.notes);
    }
    assert_eq!(row(200.0).reading_clipped, Some(false));
    // Paper Fig 13: 74.93 % from Kp 200 (on the sensor). On the tip the model
    // loses more: without control the 0.763 m/s² circle drives the tip
    // ±38 mm (the linear model's resonance with the fitted robot-mounted
    // ζ₁ = 0.020547: φ₁(L)Γ₁/(2ζ₁) = 8.4197 × 0.13019 / 0.041094 = 26.67,
    // times 1.44 mm of base x motion).
    let d = row(200.0).percent_decrease.expect("decrease");
    assert!(d > 70.0, "{d}");
    let tip0 = r0.amplitude.expect("amplitude");
    assert!((tip0 / (26.67 * 1.44e-3) - 1.0).abs() < 0.1, "{tip0}");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("run/summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    assert_eq!(json["results"][0]["measured_on"], "relative_tip");
    assert_eq!(json["results"][0]["reference_clipped"], true);
    assert!(dir.path().join("run/decrease_kp200.csv").exists());
}

/// kuka_circle's FRF experiment with the circle's base motion as the
/// equivalent shaker motion: the circle's x component (the link's bending
/// axis) at constant centripetal acceleration (2π·3.59)²·1.5 mm = 0.7632 m/s²
/// is a stepped sine of that constant acceleration. The robot's inverse
/// kinematics for 29 steps of 36 s takes minutes in a debug build; the sweep,
/// its refinement and the Pi chain are the same.
#[test]
fn the_robot_frf_settings_resolve_natural_frequency_and_damping_at_every_shipped_gain() {
    let (s, _dir) = run(load_profile("kuka_circle").expect("profile"), "kuka_circle", |p| {
        p.experiments.remove(0);
        let e = &mut p.experiments[0];
        assert_eq!(e.kp, [0.0, 50.0, 120.0], "the shipped gains");
        let Excitation::RobotCircleSweep {
            start_hz,
            stop_hz,
            steps,
            dwell_s,
            settle_s,
            radius_m_at_ref,
            ref_frequency_hz,
        } = e.excitation
        else {
            panic!("the shipped FRF is a robot circle sweep")
        };
        let a = (std::f64::consts::TAU * ref_frequency_hz).powi(2) * radius_m_at_ref;
        assert!((a - 0.7632).abs() < 1e-4, "{a}");
        e.excitation = Excitation::SteppedSine {
            start_hz,
            stop_hz,
            steps,
            dwell_s,
            settle_s,
            amplitude_m: radius_m_at_ref,
            constant_acceleration_m_s2: Some(a),
        };
    });
    for r in &s.results {
        assert_eq!(r.resolved, Some(true), "Kp {}: {:?}", r.kp, r.notes);
        assert!(r.frf.as_ref().expect("points").len() <= 40, "max_points");
        let f_n = r.natural_frequency_hz.expect("f_n");
        let zeta = r.damping_ratio.expect("ζ");
        if r.kp == 0.0 {
            // Uncontrolled: the calibrated mode, 3.59 Hz, and the robot-mounted
            // ζ₁ = 0.020547 fitted to the paper's robot figures (the settle is
            // 15τ at this damping; the 5 % is the grid's half-power resolution).
            assert!((f_n / 3.59 - 1.0).abs() < 1e-3, "{f_n}");
            assert!((zeta / 0.020547 - 1.0).abs() < 0.05, "{zeta}");
            assert!(r.refined_points.expect("refined") > 0, "the 0.25 Hz grid alone cannot");
        } else {
            // Controlled: stiffer and far more damped (the linear model's
            // sampled loop: Kp 50 4.02 Hz, ζ 0.127; Kp 120 4.92 Hz, ζ 0.232).
            assert!(f_n > 3.8 && f_n < 5.5, "Kp {}: {f_n}", r.kp);
            assert!(zeta > 0.08 && zeta < 0.35, "Kp {}: {zeta}", r.kp);
            assert!(r.notes.iter().any(|n| n.contains("amplitude dependent")), "{:?}", r.notes);
        }
    }
}

#[test]
fn recorded_joint_angles_drive_the_link_through_the_kinematics() {
    let (s, dir) = run(load_profile("kuka_helix").expect("profile"), "kuka_helix", |_| {});
    let peak = |kp: f64| s.results.iter().find(|r| r.kp == kp).and_then(|r| r.amplitude).expect("peak");
    // The helix turns at 0.1 Hz, far below the 3.59 Hz mode: the link follows
    // quasi-statically, a fraction of a millimetre, well inside the linear range.
    assert!(peak(0.0) > 1e-6 && peak(0.0) < 2e-3, "{}", peak(0.0));
    // 0.15 mm of tip is 0.18 V at the sensor, inside the Pi's 0.6 V dead zone:
    // the controller sees nothing and the response is the same at any gain.
    assert!(peak(0.0) * 1.195e3 < 0.6, "{}", peak(0.0));
    assert_eq!(peak(0.0), peak(340.0));
    // ... and the row says so: the actuators never left 0 V.
    let r340 = s.results.iter().find(|r| r.kp == 340.0).expect("row");
    assert_eq!(r340.peak_actuator_v, 0.0);
    assert_eq!(r340.sensor_reading_peak_v, Some(0.0));
    assert!(r340.notes.iter().any(|n| n.contains("dead zone")), "{:?}", r340.notes);
    let csv = std::fs::read_to_string(dir.path().join("run/helix_kp0.csv")).expect("time series");
    assert!(csv.lines().count() > 2000, "22 s at 100 Hz");
}
