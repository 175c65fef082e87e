//! The robot experiments through the headless runner (issue «The robot: KUKA
//! iiwa 7 R800 kinematics and the robot profiles»).

use avc_tui::headless::{run_plan, HeadlessOptions, Summary};
use avc_tui::profile::{load_profile, resolve_profile_path, Profile};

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
fn circling_at_resonance_loses_most_of_the_sensor_voltage_under_control() {
    let (s, dir) = run(load_profile("kuka_circle").expect("profile"), "kuka_circle", |p| {
        p.experiments.truncate(1);
        p.experiments[0].kp = vec![0.0, 200.0];
    });
    let d = s.results.iter().find(|r| r.kp == 200.0).and_then(|r| r.percent_decrease).expect("decrease");
    // Paper Fig 13: 74.93 % from Kp 200. The model's Kp 0 reading is clipped
    // at the ADC's 10.6 V, so its decrease is a lower bound of the true one.
    assert!(d > 70.0, "{d}");
    let clipped = s.results.iter().find(|r| r.kp == 0.0).and_then(|r| r.amplitude).expect("amplitude");
    // Full scale of the Pi chain: 1023·5/1024/0.5 + 0.6 = 10.590 V.
    assert!((clipped - 10.590).abs() < 1e-3, "{clipped}");
    assert!(dir.path().join("run/decrease_kp200.csv").exists());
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
    let csv = std::fs::read_to_string(dir.path().join("run/helix_kp0.csv")).expect("time series");
    assert!(csv.lines().count() > 2000, "22 s at 100 Hz");
}
