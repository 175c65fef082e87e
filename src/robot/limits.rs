//! Joint limits of the iiwa 7 R800 from Table 1: range of motion (ROM, ±deg)
//! and maximum joint velocity (MJV, deg/s), and the checks every planned
//! motion passes before it may drive the link.
//!
//! A motion is refused, not clipped: the error names the joint (1-based, as in
//! Table 1), the limit, the value reached and when. Rates are compared with a
//! relative slack of [`RATE_SLACK`] so that a move commanded exactly at the
//! limit (joint 1 at 98°/s, section 3.3) is accepted despite rounding.

use serde::Serialize;

use super::{Joints, RobotError, JOINTS};

/// Table 1, ROM: each joint may turn ±this many degrees.
pub const RANGE_OF_MOTION_DEG: [f64; JOINTS] = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];

/// Table 1, MJV, deg/s.
pub const MAX_JOINT_VELOCITY_DEG_S: [f64; JOINTS] = [98.0, 98.0, 100.0, 130.0, 140.0, 180.0, 180.0];

/// Relative slack on the velocity limit (rounding only, not a margin).
pub const RATE_SLACK: f64 = 1e-9;

/// ROM of joint `i` (0-based), radians.
pub fn range_rad(i: usize) -> f64 {
    RANGE_OF_MOTION_DEG[i].to_radians()
}

/// MJV of joint `i` (0-based), rad/s.
pub fn max_rate_rad_s(i: usize) -> f64 {
    MAX_JOINT_VELOCITY_DEG_S[i].to_radians()
}

/// Refuse a joint vector outside the ROM. `time_s` goes into the message.
pub fn check_range(q: &Joints, time_s: Option<f64>) -> Result<(), RobotError> {
    for (i, &v) in q.iter().enumerate() {
        let value_deg = v.to_degrees();
        // The same slack as the rates: a pose exactly on the limit is allowed.
        if !value_deg.is_finite() || value_deg.abs() > RANGE_OF_MOTION_DEG[i] * (1.0 + RATE_SLACK) {
            return Err(RobotError::JointOutOfRange {
                joint: i + 1,
                value_deg,
                limit_deg: RANGE_OF_MOTION_DEG[i],
                time_s,
            });
        }
    }
    Ok(())
}

/// Peak joint rates of a trajectory against Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointRateReport {
    /// Peak |q̇| per joint, deg/s.
    pub peak_deg_s: [f64; JOINTS],
    /// Time of each peak, s after the motion started.
    pub at_s: [f64; JOINTS],
    /// Peak as a percentage of the joint's MJV.
    pub percent_of_limit: [f64; JOINTS],
}

impl JointRateReport {
    /// A report from peak rates (deg/s) and their times.
    pub fn new(peak_deg_s: [f64; JOINTS], at_s: [f64; JOINTS]) -> Self {
        let mut percent_of_limit = [0.0; JOINTS];
        for (i, p) in percent_of_limit.iter_mut().enumerate() {
            *p = 100.0 * peak_deg_s[i] / MAX_JOINT_VELOCITY_DEG_S[i];
        }
        Self { peak_deg_s, at_s, percent_of_limit }
    }

    /// The joint (1-based) closest to its limit and its percentage.
    pub fn worst(&self) -> (usize, f64) {
        let (i, p) = self
            .percent_of_limit
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, &p)| if p > best.1 { (i, p) } else { best });
        (i + 1, p)
    }

    /// True when no joint exceeds its MJV.
    pub fn feasible(&self) -> bool {
        self.check().is_ok()
    }

    /// Refuse the motion if any joint exceeds its MJV (the first such joint is named).
    pub fn check(&self) -> Result<(), RobotError> {
        for (i, &limit) in MAX_JOINT_VELOCITY_DEG_S.iter().enumerate() {
            if !self.peak_deg_s[i].is_finite() || self.peak_deg_s[i] > limit * (1.0 + RATE_SLACK) {
                return Err(RobotError::JointRateExceeded {
                    joint: i + 1,
                    value_deg_s: self.peak_deg_s[i],
                    limit_deg_s: limit,
                    time_s: self.at_s[i],
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_check_names_the_joint_and_accepts_the_limit_itself() {
        let mut q = Joints::zeros();
        q[3] = 120f64.to_radians();
        assert!(check_range(&q, None).is_ok());
        q[3] = 121f64.to_radians();
        match check_range(&q, Some(0.5)) {
            Err(RobotError::JointOutOfRange { joint: 4, limit_deg, value_deg, time_s: Some(t) }) => {
                assert_eq!(limit_deg, 120.0);
                assert!((value_deg - 121.0).abs() < 1e-9);
                assert_eq!(t, 0.5);
            }
            other => panic!("expected joint 4 out of range, got {other:?}"),
        }
    }

    #[test]
    fn rate_report_percentages_and_refusal() {
        let mut peak = [0.0; JOINTS];
        peak[0] = 98.0; // exactly the MJV of joint 1: allowed
        peak[5] = 90.0; // half of joint 6's 180
        let r = JointRateReport::new(peak, [0.1; JOINTS]);
        assert!((r.percent_of_limit[0] - 100.0).abs() < 1e-12);
        assert!((r.percent_of_limit[5] - 50.0).abs() < 1e-12);
        assert_eq!(r.worst().0, 1);
        assert!(r.feasible());
        peak[1] = 99.0;
        let err = JointRateReport::new(peak, [0.2; JOINTS]).check().expect_err("joint 2 above 98");
        let msg = err.to_string();
        assert!(msg.contains("joint 2") && msg.contains("98 deg/s") && msg.contains("99.000"), "{msg}");
    }
}
