//! The KUKA iiwa 7 R800 that carries the link, and the motions it uses to
//! excite it (paper section 2.3, Table 1, sections 3.3–3.4; docs/model.md §6).
//!
//! ```text
//!  dh (Eq 20–21, Table 1) ──► jacobian (6×7 geometric) ──► ik (damped least squares)
//!       │                                                     │
//!  orientation (RPY, replaces Eqs 22–23)         trajectory (Cartesian path → joints)
//!       │                                                     │
//!  limits (Table 1 ROM and MJV) ◄──────────── motion (joint move, circle, sweep, helix)
//!                                                             │
//!  joints_csv (Sunrise recordings) ──────────► base (BaseMotion along the bending axis)
//! ```
//!
//! Units: joint angles are radians inside the maths ([`Joints`]) and degrees at
//! the edges (profiles, CSV files, the command line, error messages), because
//! Table 1 and the KUKA tools speak degrees. Lengths are metres; the world
//! frame is the robot's frame 0 (Fig 2), z up along joint 1.
//!
//! The paper lets the KUKA Sunrise software do the inverse kinematics; here
//! [`ik`] does it so that a Cartesian excitation can be checked against the
//! joint limits before anything runs, and turned into the base excitation of
//! the link. The paper found that the link does not disturb the robot
//! (section 3.4), so the robot is purely kinematic: nothing flows back from
//! the link.

pub mod base;
pub mod dh;
pub mod ik;
pub mod jacobian;
pub mod joints_csv;
pub mod limits;
pub mod motion;
pub mod mount;
pub mod orientation;
mod spline;
pub mod trajectory;

use std::path::PathBuf;

pub use base::{
    circle_motion, circle_sweep_motion, from_profile, joint_csv_motion, joint_csv_motion_until,
    joint_move_motion, robot_motion_from_profile, robot_motion_from_profile_until, MotionInfo, RobotMotion,
    BASE_SAMPLE_RATE_HZ,
};
pub use dh::{flange_pose, frames, Pose};
pub use ik::{solve_ik, IkOptions, IkSolution};
pub use limits::{JointRateReport, MAX_JOINT_VELOCITY_DEG_S, RANGE_OF_MOTION_DEG};
pub use motion::{
    check_circle_frequency, circle_radius_m, SweepSchedule, SweepStep, CIRCLE_FREQUENCY_RANGE_HZ,
};
pub use mount::{
    check_robot_profile, is_supported_model, RobotMount, BENDING_AXIS_UNIT_TOLERANCE,
    DEFAULT_BENDING_AXIS_FLANGE, DEFAULT_MOUNT_JOINTS_DEG,
};
pub use orientation::{rotation_from_rpy, rpy_from_rotation, Rpy};

/// Seven joint angles, radians, joint 1 first.
pub type Joints = nalgebra::SVector<f64, 7>;

/// Number of joints of the iiwa.
pub const JOINTS: usize = 7;

/// Joint angles in degrees → [`Joints`] in radians.
pub fn joints_from_deg(deg: &[f64; JOINTS]) -> Joints {
    Joints::from_iterator(deg.iter().map(|d| d.to_radians()))
}

/// [`Joints`] in radians → degrees.
pub fn joints_to_deg(q: &Joints) -> [f64; JOINTS] {
    let mut out = [0.0; JOINTS];
    for (o, v) in out.iter_mut().zip(q.iter()) {
        *o = v.to_degrees();
    }
    out
}

/// Everything that can go wrong planning a robot motion. Joints are numbered
/// 1..=7 as in Table 1; angles in messages are degrees.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(
        "joint {joint} reaches {value_deg:.3} deg{}, outside its range of motion ±{limit_deg} deg (Table 1); \
         choose a mount pose or motion that keeps it inside",
        at_time(*time_s)
    )]
    JointOutOfRange { joint: usize, value_deg: f64, limit_deg: f64, time_s: Option<f64> },
    #[error(
        "joint {joint} needs {value_deg_s:.3} deg/s{}, above its maximum velocity {limit_deg_s} deg/s (Table 1); \
         slow the motion down (lower velocity, radius or frequency)",
        at_time(Some(*time_s))
    )]
    JointRateExceeded { joint: usize, value_deg_s: f64, limit_deg_s: f64, time_s: f64 },
    /// A recording whose rows all pass Table 1 but whose resampled curve does
    /// not: the cubic spline overshoots between rows. `time_s` is in the file's
    /// own time column.
    #[error(
        "{}: near t = {time_s:.4} s the cubic spline through the recorded rows takes joint {joint} {problem} \
         (Table 1), although every row is inside; record the path more densely there or keep it further \
         from the limit",
        path.display()
    )]
    SplineOutsideLimits { path: PathBuf, joint: usize, time_s: f64, problem: String },
    #[error(
        "the pose is out of the arm's reach{}: its wrist point would be {wrist_distance_m:.4} m from the shoulder, \
         and the arm spans {min_m:.4}–{max_m:.4} m (two 0.4 m links, joint 4 within its Table 1 range); \
         choose a smaller motion or another mount pose",
        at_time(*time_s)
    )]
    OutOfReach { time_s: Option<f64>, wrist_distance_m: f64, min_m: f64, max_m: f64 },
    #[error(
        "inverse kinematics did not reach the pose{} in {iterations} iterations: position error {position_error_m:.3e} m \
         (tolerance {position_tolerance_m:.0e} m), orientation error {orientation_error_rad:.3e} rad (tolerance \
         {orientation_tolerance_rad:.0e} rad){}",
        at_time(*time_s),
        unreachable_reason(*limited_joint, *position_error_m / *position_tolerance_m,
            *orientation_error_rad / *orientation_tolerance_rad)
    )]
    Unreachable {
        time_s: Option<f64>,
        iterations: usize,
        position_error_m: f64,
        orientation_error_rad: f64,
        position_tolerance_m: f64,
        orientation_tolerance_rad: f64,
        /// A joint (1-based) that sat at its range limit when the solver gave up.
        limited_joint: Option<usize>,
    },
    /// The stop flag was set while the motion was being generated (a signal).
    #[error("stopped while the robot motion was being generated")]
    Cancelled,
    #[error("{what}: {message}")]
    InvalidParameter { what: String, message: String },
    #[error("robot model \"{0}\" is not built in; the only model is \"KUKA iiwa 7 R800\"")]
    UnsupportedModel(String),
    #[error("{}:{line}:{column}: {message}", path.display())]
    Csv { path: PathBuf, line: usize, column: usize, message: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn at_time(t: Option<f64>) -> String {
    match t {
        Some(t) => format!(" at t = {t:.4} s"),
        None => String::new(),
    }
}

/// Why the solver stopped, from what it saw last: a joint at its limit, an
/// error still far from the tolerance (stuck: the reach was checked before
/// iterating, [`RobotError::OutOfReach`]), or an error within 1000
/// tolerances (it was still closing in).
fn unreachable_reason(joint: Option<usize>, position_ratio: f64, orientation_ratio: f64) -> String {
    let worst = position_ratio.max(orientation_ratio);
    match joint {
        Some(j) => format!(
            "; joint {j} was held at its range limit (Table 1): from this seed the pose needs it further out"
        ),
        None if worst <= 1e3 => "; it was still closing in when the iteration limit was reached".to_string(),
        None => "; the wrist is within reach, so from this seed the solver is stuck (a singularity or joint limits \
                 in the way): try another seed or mount pose"
            .to_string(),
    }
}

impl RobotError {
    pub(crate) fn invalid(what: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidParameter { what: what.into(), message: message.into() }
    }
}
