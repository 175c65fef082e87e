//! The KUKA iiwa 7 R800 model and its excitation motions against hand
//! calculations, an independent product-of-exponentials formulation, and the
//! `avc-tui kinematics` binary.

use std::f64::consts::{FRAC_1_SQRT_2, PI, TAU};
use std::process::Command;

use nalgebra::{Matrix3, Rotation3, Vector3};

use avc_tui::bench::BaseMotion;
use avc_tui::profile::Excitation;
use avc_tui::robot::ik::pose_error;
use avc_tui::robot::joints_csv::{read_joints_csv, write_joints_csv};
use avc_tui::robot::limits::{range_rad, MAX_JOINT_VELOCITY_DEG_S};
use avc_tui::robot::motion::HelixPath;
use avc_tui::robot::trajectory::track_path;
use avc_tui::robot::{
    circle_motion, circle_radius_m, flange_pose, joint_move_motion, joints_from_deg,
    robot_motion_from_profile, rotation_from_rpy, rpy_from_rotation, solve_ik, IkOptions, Joints, RobotError,
    RobotMount, JOINTS,
};

/// splitmix64: a small deterministic generator so the random cases repeat.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in (−1, 1).
    fn sym(&mut self) -> f64 {
        2.0 * self.next_f64() - 1.0
    }
    /// Joints uniform over `fraction` of each Table 1 range.
    fn joints(&mut self, fraction: f64) -> Joints {
        Joints::from_fn(|i, _| fraction * range_rad(i) * self.sym())
    }
}

fn ry(deg: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), deg.to_radians()).into_inner()
}
fn rz(deg: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), deg.to_radians()).into_inner()
}

fn deg(q: [f64; 7]) -> Joints {
    joints_from_deg(&q)
}

#[test]
fn zero_joints_put_the_flange_at_1_266_m() {
    let pose = flange_pose(&Joints::zeros());
    // d1 + d3 + d5 + d7 = 0.34 + 0.4 + 0.4 + 0.126 = 1.266 m straight up.
    assert!((pose.translation.vector - Vector3::new(0.0, 0.0, 1.266)).norm() < 1e-15);
    assert!((pose.rotation.matrix() - Matrix3::identity()).abs().max() < 1e-15);
}

/// Joints (deg), flange position (m), flange rotation, name.
type PoseCase = ([f64; 7], Vector3<f64>, Matrix3<f64>, &'static str);

#[test]
fn hand_computed_poses() {
    // From Eq 20 at zero joints: z1 = Rx(−π/2)·ẑ = +y, so joint 2 turns about
    // +y through the shoulder (0, 0, 0.34); z3 = −y through the elbow
    // (0, 0, 0.74); z5 = +y through the wrist (0, 0, 1.14); joints 1, 3, 5, 7 turn
    // about the vertical. Ry(θ)·ẑ = (sin θ, 0, cos θ).
    let cases: [PoseCase; 7] = [
        // +90° about +y tips the 0.926 m above the shoulder onto +x.
        ([0.0, 90.0, 0.0, 0.0, 0.0, 0.0, 0.0], Vector3::new(0.926, 0.0, 0.34), ry(90.0), "q2 = +90"),
        ([0.0, -90.0, 0.0, 0.0, 0.0, 0.0, 0.0], Vector3::new(-0.926, 0.0, 0.34), ry(-90.0), "q2 = -90"),
        // +90° about −y tips the 0.526 m above the elbow onto −x.
        ([0.0, 0.0, 0.0, 90.0, 0.0, 0.0, 0.0], Vector3::new(-0.526, 0.0, 0.74), ry(-90.0), "q4 = +90"),
        // Joint 1 at 90° turns the q2 = 90 arm from +x onto +y.
        ([90.0, 90.0, 0.0, 0.0, 0.0, 0.0, 0.0], Vector3::new(0.0, 0.926, 0.34), rz(90.0) * ry(90.0), "q1 q2"),
        // Wrist (0.8, 0, 0.34) after q2 = 90; q6 = 90 about +y turns the 0.126 m
        // tool from +x to −z: flange (0.8, 0, 0.214), R = Ry(180).
        ([0.0, 90.0, 0.0, 0.0, 0.0, 90.0, 0.0], Vector3::new(0.8, 0.0, 0.214), ry(180.0), "q2 q6"),
        // Joint 3 turns about the upper arm itself: the flange stays put.
        ([0.0, 90.0, 90.0, 0.0, 0.0, 0.0, 0.0], Vector3::new(0.926, 0.0, 0.34), ry(90.0) * rz(90.0), "q2 q3"),
        ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 90.0], Vector3::new(0.0, 0.0, 1.266), rz(90.0), "q7 = 90"),
    ];
    for (q, p, r, name) in cases {
        let pose = flange_pose(&deg(q));
        assert!((pose.translation.vector - p).norm() < 1e-12, "{name}: {}", pose.translation.vector);
        assert!((pose.rotation.matrix() - r).abs().max() < 1e-12, "{name}");
    }
    // The default mount (45/−90/−45 in the plane of joint 1 at 90°):
    // out = 0.4 sin 45 + 0.4 sin 135 + 0.126 = 0.69169 m, up = 0.34 + 0.4 cos 45 + 0.4 cos 135 = 0.34 m.
    let p = flange_pose(&RobotMount::default().joints).translation.vector;
    assert!((p - Vector3::new(0.0, 0.8 * FRAC_1_SQRT_2 + 0.126, 0.34)).norm() < 1e-12);
}

/// Product of exponentials: the same arm from its zero-pose joint axes
/// (z, +y, z, −y, z, +y, z through the points on the vertical at 0, 0.34, 0.34,
/// 0.74, 1.14, 1.14, 1.14 m), independent of the DH tables.
fn poe_pose(q: &Joints) -> (Vector3<f64>, Matrix3<f64>) {
    let axes =
        [Vector3::z(), Vector3::y(), Vector3::z(), -Vector3::y(), Vector3::z(), Vector3::y(), Vector3::z()];
    let heights = [0.0, 0.34, 0.34, 0.74, 1.14, 1.14, 1.14];
    let mut p = Vector3::new(0.0, 0.0, 1.266);
    let mut r = Matrix3::identity();
    for i in (0..JOINTS).rev() {
        let rot = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(axes[i]), q[i]).into_inner();
        let c = Vector3::new(0.0, 0.0, heights[i]);
        p = c + rot * (p - c);
        r = rot * r;
    }
    (p, r)
}

#[test]
fn dh_chain_matches_product_of_exponentials_for_random_joints() {
    let mut rng = Rng(1);
    for _ in 0..500 {
        let q = rng.joints(1.0);
        let pose = flange_pose(&q);
        let (p, r) = poe_pose(&q);
        assert!((pose.translation.vector - p).norm() < 1e-12);
        assert!((pose.rotation.matrix() - r).abs().max() < 1e-12);
    }
}

#[test]
fn orientation_round_trip_for_random_joints_and_at_the_singularity() {
    let mut rng = Rng(2);
    for _ in 0..1000 {
        let r = *flange_pose(&rng.joints(1.0)).rotation.matrix();
        let back = rotation_from_rpy(&rpy_from_rotation(&r));
        assert!((back - r).abs().max() < 1e-12);
    }
    // Pitch exactly ±90°. With joints 3, 5, 7 at zero the arm is planar and
    // R = Rz(q1)·Ry(q2 − q4 + q6) (product of exponentials, below); the RPY
    // singular set Rz(yaw)·Ry(±90)·Rx(roll) = Rz(yaw ∓ roll)·Ry(±90) is reached
    // whenever q2 − q4 + q6 = ±90.
    for (q1, q2, q4, q6) in [
        (0.0, 90.0, 0.0, 0.0),
        (30.0, 45.0, -45.0, 0.0),
        (-120.0, -45.0, 45.0, 0.0),
        (10.0, 30.0, 30.0, -90.0),
    ] {
        let r = *flange_pose(&deg([q1, q2, 0.0, q4, 0.0, q6, 0.0])).rotation.matrix();
        let rpy = rpy_from_rotation(&r);
        assert_eq!(rpy.roll, 0.0, "roll is set to zero at the singularity");
        assert!((rpy.pitch.abs() - PI / 2.0).abs() < 1e-12);
        assert!((rotation_from_rpy(&rpy) - r).abs().max() < 1e-12);
        // With roll = 0 the yaw is joint 1's angle.
        assert!((rpy.yaw.to_degrees() - q1).abs() < 1e-9, "yaw {} vs q1 {q1}", rpy.yaw.to_degrees());
    }
}

#[test]
fn ik_reaches_random_reachable_poses_from_nearby_seeds() {
    let mut rng = Rng(3);
    let opts = IkOptions::default();
    let mut worst = (0.0f64, 0.0f64);
    let mut iterations = 0;
    for case in 0..300 {
        let q_true = rng.joints(0.95);
        let target = flange_pose(&q_true);
        let seed = Joints::from_fn(|i, _| (q_true[i] + 0.15 * rng.sym()).clamp(-range_rad(i), range_rad(i)));
        let sol = solve_ik(&target, &seed, &opts).unwrap_or_else(|e| panic!("case {case}: {e}"));
        // Check independently of the solver's own report.
        let e = pose_error(&target, &flange_pose(&sol.joints));
        let (ep, eo) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        assert!(ep < 1e-6 && eo < 1e-6, "case {case}: {ep:e} m, {eo:e} rad");
        for i in 0..JOINTS {
            assert!(sol.joints[i].abs() <= range_rad(i));
        }
        worst = (worst.0.max(ep), worst.1.max(eo));
        iterations = iterations.max(sol.iterations);
    }
    assert!(iterations < 200, "worst case took {iterations} iterations");
    println!("worst IK errors {:.2e} m, {:.2e} rad; at most {iterations} iterations", worst.0, worst.1);
}

#[test]
fn motions_beyond_a_velocity_limit_are_refused_with_the_joint_named() {
    let robot = RobotMount::default().to_profile();
    // Joint 2 by 30° at 120°/s, above its 98°/s. With the default 1000°/s² the
    // ramps take 120²/1000 = 14.4° of the 30°, so 120°/s is actually reached.
    match joint_move_motion(&robot, 2, 30.0, 120.0) {
        Err(RobotError::JointRateExceeded { joint: 2, limit_deg_s, value_deg_s, .. }) => {
            assert_eq!(limit_deg_s, 98.0);
            assert!((value_deg_s - 120.0).abs() < 1e-9);
        }
        other => panic!("expected joint 2 refused, got {other:?}"),
    }
    let msg = joint_move_motion(&robot, 2, 30.0, 120.0).expect_err("refused").to_string();
    assert!(msg.contains("joint 2") && msg.contains("98 deg/s") && msg.contains("120.000"), "{msg}");
    // Over only 10° the same command peaks at √(1000·10) = 100°/s: still refused, at 100.
    match joint_move_motion(&robot, 2, 10.0, 120.0) {
        Err(RobotError::JointRateExceeded { joint: 2, value_deg_s, .. }) => {
            assert!((value_deg_s - 100.0).abs() < 1e-9)
        }
        other => panic!("expected joint 2 refused at 100 deg/s, got {other:?}"),
    }
    // The paper's move, joint 1 at exactly its 98°/s, is allowed at 100 %.
    let ok = joint_move_motion(&robot, 1, 10.0, 98.0).expect("at the limit");
    assert!((ok.joint_rates().percent_of_limit[0] - 100.0).abs() < 1e-9);
    // A 1.5 Hz circle 13× too large (r = 0.02·(3.59/1.5)² = 0.1146 m, flange speed
    // 2π·1.5·0.1146 = 1.08 m/s) needs far more than any joint can give.
    match circle_motion(&robot, 1.5, 0.02, 3.59, 1.5) {
        Err(RobotError::JointRateExceeded { joint, limit_deg_s, value_deg_s, time_s }) => {
            assert_eq!(limit_deg_s, MAX_JOINT_VELOCITY_DEG_S[joint - 1]);
            assert!(value_deg_s > limit_deg_s && time_s > 0.0);
        }
        other => panic!("expected a rate refusal, got {other:?}"),
    }
}

/// Peak |a| and |d| of a motion over `[t0, t1]`, sampled finely between the 1 kHz knots.
fn peaks(m: &dyn BaseMotion, t0: f64, t1: f64) -> (f64, f64) {
    let n = 20_000;
    (0..=n).fold((0.0f64, 0.0f64), |(a, d), k| {
        let s = m.state(t0 + (t1 - t0) * k as f64 / n as f64);
        (a.max(s.acceleration_m_s2.abs()), d.max(s.displacement_m.abs()))
    })
}

#[test]
fn circle_radius_law_and_base_acceleration_amplitude() {
    let robot = RobotMount::default().to_profile();
    // (2π·3.59)²·0.0015 = 508.80·0.0015 = 0.76320 m/s² at every frequency.
    let a_expected = (TAU * 3.59f64).powi(2) * 0.0015;
    for f in [1.5, 3.59, 6.75] {
        let r = circle_radius_m(f, 0.0015, 3.59);
        assert!(((TAU * f).powi(2) * r - a_expected).abs() < 1e-12);
        // Two periods of fade-in, then three full ones.
        let m = circle_motion(&robot, f, 0.0015, 3.59, 5.0 / f).expect("feasible");
        let (a, d) = peaks(&m, 2.5 / f, 5.0 / f);
        assert!((a / a_expected - 1.0).abs() < 0.01, "{f} Hz: |a| {a} vs {a_expected}");
        assert!((d / r - 1.0).abs() < 0.01, "{f} Hz: |d| {d} vs r {r}");
        // Bending axis along +x and x = r sin(2πf t): a quarter period into the
        // fourth cycle the base is at +r, accelerating at −(2πf)² r.
        let s = m.state(3.25 / f);
        assert!((s.displacement_m - r).abs() < 0.01 * r, "{f} Hz: d {}", s.displacement_m);
        assert!((s.acceleration_m_s2 + a_expected).abs() < 0.01 * a_expected);
        assert!(m.joint_rates().feasible());
    }
}

#[test]
fn circle_stopped_mid_period_comes_to_rest_without_a_jump() {
    let robot = RobotMount::default().to_profile();
    // 1.3 s at 3.59 Hz ends 4.667 periods in: at that instant the steady circle's
    // base velocity is ωr cos(2π·4.667) = 22.556·0.0015·(−0.5) = −0.0169 m/s,
    // which a stop there would drop to zero in one step. The circle fades out
    // over 2/3.59 = 0.5571 s instead, back to the mounting point at rest.
    let (f, r) = (3.59, 0.0015);
    let m = circle_motion(&robot, f, r, f, 1.3).expect("feasible");
    let end = m.duration_s().expect("finite");
    assert!((end - (1.3 + 2.0 / f)).abs() < 1e-3, "ends at {end} s");
    // Full radius up to the end of the requested 1.3 s: the base is at +r a
    // quarter period into the fifth cycle (t = 4.25/3.59 = 1.1838 s).
    assert!((m.state(4.25 / f).displacement_m - r).abs() < 0.01 * r);
    let before = m.state(end - 1e-6);
    let after = m.state(end + 1e-3);
    let v_peak = TAU * f * r;
    assert!(before.velocity_m_s.abs() < 1e-4 * v_peak, "{before:?}");
    assert!(before.acceleration_m_s2.abs() < 1e-3 * v_peak * TAU * f, "{before:?}");
    // Back at the mount, to the drift of integrating the sampled acceleration
    // (measured −6e-8 m, 4e-5 r).
    assert!(before.displacement_m.abs() < 1e-3 * r, "{before:?}");
    assert!((after.displacement_m - before.displacement_m).abs() < 1e-9, "{after:?}");
    assert_eq!(after.velocity_m_s, 0.0);
}

#[test]
fn joint_1_move_accelerates_the_base_tangentially() {
    let robot = RobotMount::default().to_profile();
    let m = joint_move_motion(&robot, 1, 10.0, 98.0).expect("feasible");
    // Lever arm 0.69169 m (hand_computed_poses). Joint 1 at +1000°/s² = 17.453 rad/s²
    // moves the flange along −x (ẑ × ŷ = −x̂) at 0.69169·17.453 = 12.072 m/s²; the
    // bending axis turns with it, so the moving-axis projection stays −12.072.
    let lever = 0.8 * FRAC_1_SQRT_2 + 0.126;
    let a = lever * 1000f64.to_radians();
    for t in [0.02, 0.05, 0.09] {
        assert!((m.state(t).acceleration_m_s2 + a).abs() < 0.01 * a, "t {t}: {:?}", m.state(t));
    }
    assert!(m.state(0.099).acceleration_m_s2.abs() < 1e-6 * a, "cruise");
    assert!((m.state(0.15).acceleration_m_s2 - a).abs() < 0.01 * a, "braking");
    // After the move: the arc length lever·10° = 0.69169·0.174533 = 0.12072 m, at
    // rest (to 0.01 %: the acceleration steps at the ramp corners are smeared over
    // one 1 ms sample before it is integrated).
    let end = m.state(1.0);
    let arc = lever * 10f64.to_radians();
    assert!((end.displacement_m + arc).abs() < 1e-4 * arc, "{end:?}");
    assert_eq!(end.velocity_m_s, 0.0);
}

#[test]
fn profile_excitations_map_to_robot_motions() {
    let robot = RobotMount::default().to_profile();
    let dir = std::path::Path::new(".");
    let sweep = Excitation::RobotCircleSweep {
        start_hz: 3.0,
        stop_hz: 4.0,
        steps: 2,
        dwell_s: 1.5,
        settle_s: 0.7,
        radius_m_at_ref: 0.0015,
        ref_frequency_hz: 3.59,
    };
    let m = robot_motion_from_profile(&sweep, &robot, 99.0, dir).expect("feasible").expect("a robot kind");
    assert_eq!(m.frequency_at(0.3), Some(3.0));
    assert_eq!(m.frequency_at(2.0), Some(4.0));
    // Two 1.5 s windows, then the 4 Hz circle fades out over its 2/4 = 0.5 s fade-in length.
    assert!((m.duration_s().expect("finite") - 3.5).abs() < 1e-9, "{:?}", m.duration_s());
    assert_eq!(m.frequency_at(3.2), None);
    // Continuous through the step at 1.5 s (cross-fade, no jump).
    let (before, after) = (m.state(1.4995), m.state(1.5005));
    assert!((after.velocity_m_s - before.velocity_m_s).abs() < 1e-4);
    assert!((after.acceleration_m_s2 - before.acceleration_m_s2).abs() < 0.02);
    let sine = Excitation::Sine { frequency_hz: 3.59, amplitude_m: 0.001 };
    assert!(robot_motion_from_profile(&sine, &robot, 1.0, dir).expect("no robot needed").is_none());
    let far = Excitation::RobotCircle { frequency_hz: 9.0, radius_m_at_ref: 0.0015, ref_frequency_hz: 3.59 };
    let msg = robot_motion_from_profile(&far, &robot, 1.0, dir).expect_err("outside 1.5–6.75 Hz").to_string();
    assert!(msg.contains("9 Hz") && msg.contains("6.75"), "{msg}");
}

#[test]
fn recorded_helix_round_trip_validates_the_model() {
    // Section 3.4: program a helix, record the joints, rebuild the flange path.
    let mount = RobotMount::default();
    let start = flange_pose(&mount.joints);
    let helix = HelixPath::new(start, 0.05, 0.02, 2.0, 10.0).expect("valid");
    let traj = track_path(&helix, &mount.joints, 20.0).expect("reachable");
    traj.check_limits().expect("slow enough");
    let times: Vec<f64> = (0..traj.joints.len()).map(|k| k as f64 / 20.0).collect();
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("helix_joints.csv");
    write_joints_csv(&file, &times, &traj.joints).expect("written");
    let samples = read_joints_csv(&file).expect("valid file");
    let path = samples.end_effector_path();
    assert_eq!(path.len(), 201);
    for p in &path {
        let want = start.translation.vector + helix.offset(p.time_s);
        let got = Vector3::from(p.position_m);
        assert!((got - want).norm() < 1e-9, "t {}: {got} vs {want}", p.time_s);
    }
    // Half-way (t = 5 s, smoothstep 0.5, one full turn) the helix is back above
    // the start, one rise (0.02 m) higher.
    let mid = Vector3::from(path[100].position_m) - start.translation.vector;
    assert!((mid - Vector3::new(0.0, 0.0, 0.02)).norm() < 1e-9, "{mid}");
    // The same file as an experiment's excitation, relative to the profile's directory.
    let exc = Excitation::JointCsv { path: "helix_joints.csv".into() };
    let m = robot_motion_from_profile(&exc, &mount.to_profile(), 0.0, dir.path())
        .expect("ok")
        .expect("robot kind");
    assert!((m.duration_s().expect("finite") - 10.0).abs() < 1e-9);
    // The helix moves −x by r (1 − cos θ): at one full turn x is back to 0.
    assert!(m.state(5.0).displacement_m.abs() < 1e-4);
}

fn binary() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-tui"))
}

#[test]
fn fk_cli_text_and_json() {
    let out = binary().args(["kinematics", "fk", "--deg", "0,0,0,0,0,0,0"]).output().expect("runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("x = 0.000000  y = 0.000000  z = 1.266000"), "{text}");
    assert!(text.contains("roll = 0.000000  pitch = 0.000000  yaw = 0.000000"), "{text}");

    let out =
        binary().args(["kinematics", "fk", "--deg", "0,90,0,0,0,90,0", "--json"]).output().expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let pos: Vec<f64> = serde_json::from_value(v["position"].clone()).expect("position");
    // q2 = 90, q6 = 90: flange (0.8, 0, 0.214), R = Ry(180) (hand_computed_poses).
    assert!((Vector3::from_column_slice(&pos) - Vector3::new(0.8, 0.0, 0.214)).norm() < 1e-12);
    let rot: Vec<Vec<f64>> = serde_json::from_value(v["rotation"].clone()).expect("rotation");
    let r = Matrix3::from_fn(|i, j| rot[i][j]);
    assert!((r - ry(180.0)).abs().max() < 1e-12);
    let rpy: Vec<f64> = serde_json::from_value(v["rpy_deg"].clone()).expect("rpy");
    assert_eq!(rpy.len(), 3);
    // Rounded to 1e-12 (1e-9 degrees): no 6.4e-17 where the value is zero.
    assert_eq!(pos, [0.8, 0.0, 0.214]);
    assert_eq!(rot, [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]);
    assert_eq!(rpy, [180.0, 0.0, 180.0]);
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(!printed.contains("e-"), "{printed}");
    assert!(
        (rotation_from_rpy(&avc_tui::robot::Rpy::from_deg([rpy[0], rpy[1], rpy[2]])) - r).abs().max() < 1e-12
    );

    let out = binary().args(["kinematics", "fk", "--deg", "0,0,0,-121,0,0,0"]).output().expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("joint 4") && err.contains("±120"), "{err}");
}

#[test]
fn path_cli_turns_a_joints_csv_into_the_flange_path() {
    let dir = tempfile::tempdir().expect("temp dir");
    let joints = dir.path().join("rec.csv");
    std::fs::write(&joints, "time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n1,0,90,0,0,0,0,0\n")
        .expect("write");
    let out = binary().args(["kinematics", "path", "--joints"]).arg(&joints).output().expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let last: Vec<f64> =
        text.lines().nth(2).expect("two rows").split(',').map(|v| v.parse().expect("number")).collect();
    assert!((last[1] - 0.926).abs() < 1e-12 && (last[3] - 0.34).abs() < 1e-12, "{text}");
    std::fs::write(&joints, "time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n1,0,0,0,0,0,abc,0\n")
        .expect("write");
    let out = binary().args(["kinematics", "path", "--joints"]).arg(&joints).output().expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    // The file's text is never echoed (it may be any readable file): line, column, what is wrong.
    assert!(err.contains("rec.csv:3:7") && err.contains("not a finite number"), "{err}");
}
