//! How the link sits on the robot: the mounting pose, the link's bending axis
//! in the flange frame, and the acceleration of joint moves (`[robot]` in a
//! profile, [`crate::profile::Robot`]).
//!
//! The default mounting pose, `[90, 45, 0, -90, 0, -45, -90]` deg, follows from
//! the paper's set-up (section 3.3, Fig 1, Fig 11):
//! - the circle is in the world x–z plane and its x motion must bend the link
//!   while z runs along the link's width (section 3.3). So the link's thickness
//!   is along world x, its width along z, and its length along world y: the
//!   flange's tool axis must point along +y, horizontally (gravity then acts
//!   across the stiff width, as the paper assumes).
//! - joint 1's 10° impulse must also bend it: the flange moves tangentially
//!   about the world z axis, which is along x only if the flange sits on the y
//!   axis. Joint 1 at 90° turns the arm's plane onto y–z, and the link then
//!   points radially outwards like a camera boom.
//! - in that plane, shoulder 45°, elbow −90° and wrist −45° put the upper arm
//!   45° forward of vertical, the forearm 45° below horizontal and the flange
//!   horizontal (45 + 90 − 45 = 90°): wrist centre at shoulder height, flange at
//!   (0, 0.6917, 0.34) m.
//! - it is far from the iiwa's singularities, which are joints 2, 4 or 6 at 0°
//!   (axes 1–3, 3–5 or 5–7 line up; joint 4 at 0° is also the stretched arm)
//!   and the wrist centre on the joint 1 axis. Among the planar poses with a
//!   horizontal tool axis, 45/−90/−45 has a smallest Jacobian singular value of
//!   0.23 (condition number 8.2) against 0.17 (10.9) for 30/−90/−30 and 0.11
//!   for 30/−60/0; only poses pressed against the joint-4 limit do better. No
//!   joint is within 30° of its Table 1 range (checked by a test).
//! - joints 3 and 5 at 0° keep the arm planar. Joint 7 at −90° turns the
//!   flange about the tool axis so that its frame is the link's frame: flange x
//!   → world +x (the link's thickness, the bending axis), flange y → world −z
//!   (its width), flange z → world +y (its length). The default bending axis is
//!   therefore flange +x, and positive base displacement is along world +x.
//!   Joint 7 does not change the Jacobian (the flange origin is on its axis),
//!   but it keeps the flange clear of the RPY gimbal lock: with joint 7 at 0°
//!   the flange x axis would point straight down (pitch = 90°), and roll and
//!   yaw of a recorded path would follow the noise. Here the flange is at
//!   roll −90°, pitch 0°, yaw 0°.

use nalgebra::{Unit, Vector3};

use super::{joints_from_deg, limits, Joints, RobotError, JOINTS};
use crate::profile;

/// Default mounting pose, deg (module docs).
pub const DEFAULT_MOUNT_JOINTS_DEG: [f64; JOINTS] = [90.0, 45.0, 0.0, -90.0, 0.0, -45.0, -90.0];

/// Default bending axis in the flange frame (world +x at the default pose).
pub const DEFAULT_BENDING_AXIS_FLANGE: [f64; 3] = [1.0, 0.0, 0.0];

/// Smallest singular value of the 6×7 Jacobian at the default pose, rounded
/// down (m/rad for the linear rows; checked by a test).
pub const DEFAULT_MIN_SINGULAR_VALUE: f64 = 0.2;

/// Suggested joint acceleration for the shipped robot profiles, deg/s². KUKA
/// does not publish the iiwa's joint accelerations; 1000 deg/s² reaches
/// 98 deg/s in 0.098 s (a third of the link's 0.28 s period, so the 10° move
/// is impulse-like). Each ramp covers 98²/(2·1000) = 4.802°, which leaves
/// 10 − 2·4.802 = 0.396° (4 ms) at constant velocity.
pub const SUGGESTED_JOINT_ACCELERATION_DEG_S2: f64 = 1000.0;

/// A validated `[robot]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotMount {
    /// Mounting pose, rad.
    pub joints: Joints,
    /// Unit bending direction of the link in the flange frame.
    pub bending_axis_flange: Unit<Vector3<f64>>,
    /// Joint acceleration of trapezoidal moves, rad/s².
    pub joint_acceleration_rad_s2: f64,
}

impl Default for RobotMount {
    fn default() -> Self {
        Self {
            joints: joints_from_deg(&DEFAULT_MOUNT_JOINTS_DEG),
            bending_axis_flange: Unit::new_normalize(Vector3::from(DEFAULT_BENDING_AXIS_FLANGE)),
            joint_acceleration_rad_s2: SUGGESTED_JOINT_ACCELERATION_DEG_S2.to_radians(),
        }
    }
}

/// How far `robot.bending_axis_flange` may be from unit length; within it the
/// axis is normalised, beyond it the profile is refused.
pub const BENDING_AXIS_UNIT_TOLERANCE: f64 = 1e-3;

/// The rule for `robot.model`: the name, lowercased with everything but
/// letters and digits removed, contains both "iiwa7" and "r800" ("KUKA iiwa 7
/// R800", "kuka_iiwa7_r800", "LBR iiwa 7 R800" all pass; "iiwa 14 R820" does not).
pub fn is_supported_model(name: &str) -> bool {
    let key: String = name.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect();
    key.contains("iiwa7") && key.contains("r800")
}

/// Everything [`RobotMount::from_profile`] checks, for the profile validator,
/// so that a bad `[robot]` table is refused when the profile loads rather
/// than when a robot experiment starts: the model name
/// ([`is_supported_model`]), seven mount joints inside the Table 1 ranges
/// ([`super::limits::RANGE_OF_MOTION_DEG`]), a bending axis of unit length
/// within [`BENDING_AXIS_UNIT_TOLERANCE`] (normalised, not refused, inside
/// it), and a positive finite joint acceleration.
pub fn check_robot_profile(robot: &profile::Robot) -> Result<(), RobotError> {
    RobotMount::from_profile(robot).map(|_| ())
}

impl RobotMount {
    /// Check and convert a profile's `[robot]` table ([`check_robot_profile`]
    /// lists the checks).
    pub fn from_profile(robot: &profile::Robot) -> Result<Self, RobotError> {
        if !is_supported_model(&robot.model) {
            return Err(RobotError::UnsupportedModel(robot.model.clone()));
        }
        if robot.mount_joints_deg.len() != JOINTS {
            return Err(RobotError::invalid(
                "robot.mount_joints_deg",
                format!("needs 7 joint angles in degrees, got {}", robot.mount_joints_deg.len()),
            ));
        }
        let mut deg = [0.0; JOINTS];
        deg.copy_from_slice(&robot.mount_joints_deg);
        let joints = joints_from_deg(&deg);
        limits::check_range(&joints, None)
            .map_err(|e| RobotError::invalid("robot.mount_joints_deg", e.to_string()))?;
        let axis = Vector3::from(robot.bending_axis_flange);
        let norm = axis.norm();
        if !norm.is_finite() || (norm - 1.0).abs() > BENDING_AXIS_UNIT_TOLERANCE {
            return Err(RobotError::invalid(
                "robot.bending_axis_flange",
                format!(
                    "must be a unit vector in the flange frame, got {:?} (length {norm:.4})",
                    robot.bending_axis_flange
                ),
            ));
        }
        let acc = robot.joint_acceleration_deg_s2;
        if !(acc.is_finite() && acc > 0.0) {
            return Err(RobotError::invalid(
                "robot.joint_acceleration_deg_s2",
                format!("must be a positive acceleration in deg/s², got {acc}"),
            ));
        }
        Ok(Self {
            joints,
            bending_axis_flange: Unit::new_normalize(axis),
            joint_acceleration_rad_s2: acc.to_radians(),
        })
    }

    /// The `[robot]` table of this mount (for writing profiles and tests).
    pub fn to_profile(&self) -> profile::Robot {
        profile::Robot {
            model: "KUKA iiwa 7 R800".into(),
            mount_joints_deg: super::joints_to_deg(&self.joints).to_vec(),
            bending_axis_flange: [
                self.bending_axis_flange.x,
                self.bending_axis_flange.y,
                self.bending_axis_flange.z,
            ],
            joint_acceleration_deg_s2: self.joint_acceleration_rad_s2.to_degrees(),
        }
    }

    /// The bending axis in the world frame at joints `q`.
    pub fn bending_axis_world(&self, q: &Joints) -> Vector3<f64> {
        super::dh::flange_pose(q).rotation * self.bending_axis_flange.into_inner()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::dh::flange_pose;
    use crate::robot::jacobian::jacobian;

    #[test]
    fn default_pose_puts_the_link_along_y_and_bending_along_x() {
        let m = RobotMount::default();
        let pose = flange_pose(&m.joints);
        // Planar chain in the arm plane (module docs): out = 0.4 sin 45 + 0.4 sin 135
        // + 0.126 = 0.28284 + 0.28284 + 0.126 = 0.69169; up = 0.34 + 0.4 cos 45
        // + 0.4 cos 135 = 0.34. Joint 1 at 90° puts "out" on +y.
        let p = pose.translation.vector;
        let out = 0.8 * std::f64::consts::FRAC_1_SQRT_2 + 0.126;
        assert!((p - Vector3::new(0.0, out, 0.34)).norm() < 1e-12, "{p}");
        let r = pose.rotation;
        assert!((r * Vector3::z() - Vector3::y()).norm() < 1e-12, "tool axis along +y");
        assert!((r * Vector3::x() - Vector3::x()).norm() < 1e-12, "flange x along +x");
        assert!((r * Vector3::y() + Vector3::z()).norm() < 1e-12, "flange y along -z");
        assert!((m.bending_axis_world(&m.joints) - Vector3::x()).norm() < 1e-12, "bending along +x");
        let rpy = crate::robot::rpy_from_rotation(r.matrix()).to_deg();
        assert!((rpy[0] + 90.0).abs() < 1e-9 && rpy[1].abs() < 1e-9 && rpy[2].abs() < 1e-9, "{rpy:?}");
    }

    #[test]
    fn default_pose_is_well_conditioned_and_inside_the_limits() {
        let m = RobotMount::default();
        let sv = jacobian(&m.joints).svd(false, false).singular_values;
        assert!(sv.min() > DEFAULT_MIN_SINGULAR_VALUE, "smallest singular value {}", sv.min());
        for (i, q) in DEFAULT_MOUNT_JOINTS_DEG.iter().enumerate() {
            assert!(limits::RANGE_OF_MOTION_DEG[i] - q.abs() >= 30.0, "joint {}", i + 1);
        }
    }

    #[test]
    fn profile_round_trip_and_refusals() {
        let m = RobotMount::default();
        let back = RobotMount::from_profile(&m.to_profile()).expect("default mount is valid");
        assert!((back.joints - m.joints).norm() < 1e-15);
        let mut bad = m.to_profile();
        bad.model = "UR5".into();
        assert!(matches!(RobotMount::from_profile(&bad), Err(RobotError::UnsupportedModel(_))));
        let mut bad = m.to_profile();
        bad.mount_joints_deg[3] = 125.0;
        let msg = RobotMount::from_profile(&bad).expect_err("joint 4 past 120").to_string();
        assert!(msg.contains("mount_joints_deg") && msg.contains("joint 4"), "{msg}");
        let mut bad = m.to_profile();
        bad.bending_axis_flange = [0.0, 2.0, 0.0];
        assert!(RobotMount::from_profile(&bad).is_err());
    }

    #[test]
    fn one_model_name_rule() {
        // Spellings the validator accepted but the mount refused before (the
        // mount compared against four exact spellings).
        for name in
            ["KUKA iiwa 7 R800", "kuka_iiwa7_r800", "LBR iiwa 7 R800 CR", "KUKA LBR-iiwa-7-R800", "IIWA7R800"]
        {
            assert!(is_supported_model(name), "{name}");
            let mut robot = RobotMount::default().to_profile();
            robot.model = name.into();
            assert!(check_robot_profile(&robot).is_ok(), "{name}");
        }
        for name in ["iiwa 14 R820", "UR5", "iiwa7", "R800", ""] {
            assert!(!is_supported_model(name), "{name}");
        }
    }

    #[test]
    fn check_robot_profile_refuses_what_the_mount_refuses() {
        let good = RobotMount::default().to_profile();
        assert!(check_robot_profile(&good).is_ok());
        let mut six = good.clone();
        six.mount_joints_deg.pop();
        let mut past = good.clone();
        past.mount_joints_deg[6] = -175.5; // joint 7's range is ±175
                                           // Non-zero but not unit: the validator's old rule (non-zero, finite) let it through.
        let mut long = good.clone();
        long.bending_axis_flange = [1.01, 0.0, 0.0];
        let mut slow = good.clone();
        slow.joint_acceleration_deg_s2 = 0.0;
        for (bad, field) in [
            (six, "mount_joints_deg"),
            (past, "joint 7"),
            (long, "bending_axis_flange"),
            (slow, "joint_acceleration_deg_s2"),
        ] {
            let msg = check_robot_profile(&bad).expect_err(field).to_string();
            assert!(msg.contains(field), "{msg}");
        }
        // Inside the tolerance the axis is normalised.
        let mut near = good;
        near.bending_axis_flange = [1.0 + 0.5 * BENDING_AXIS_UNIT_TOLERANCE, 0.0, 0.0];
        let m = RobotMount::from_profile(&near).expect("within the unit tolerance");
        assert!((m.bending_axis_flange.norm() - 1.0).abs() < 1e-15);
    }
}
