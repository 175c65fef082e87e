//! Joint trajectories sampled at a fixed rate: from a Cartesian path by
//! warm-started inverse kinematics, and their joint-rate check against Table 1.
//!
//! Tracking: sample `k` is solved from a seed extrapolated linearly from the
//! two previous solutions, so each solve starts within a second-order error of
//! the answer and finishes in one or two Gauss–Newton steps. The tolerance is
//! far tighter than the 1 µm / 1 µrad of a single pose ([`TRACKING_TOLERANCE`])
//! because the base acceleration is a second difference of these samples: at
//! 1 kHz a 1 µm error would become a 1 m/s² error. The redundancy is pulled
//! towards the mounting pose in the null space, so the joints stay a function
//! of the pose and repeated circles do not drift.

use super::ik::{solve_ik, IkOptions};
use super::limits::{check_range, JointRateReport};
use super::{Joints, Pose, RobotError, JOINTS};

/// Position (m) and orientation (rad) tolerance of trajectory samples.
pub const TRACKING_TOLERANCE: f64 = 1e-11;

/// A flange pose as a function of time, for `0 ≤ t ≤ duration_s()`.
pub trait CartesianPath {
    fn pose(&self, t: f64) -> Pose;
    fn duration_s(&self) -> f64;
}

/// Joint angles sampled every `1 / sample_rate_hz` seconds from t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    pub sample_rate_hz: f64,
    /// Sample `k` is at `t = k / sample_rate_hz`.
    pub joints: Vec<Joints>,
}

impl JointTrajectory {
    pub fn dt(&self) -> f64 {
        1.0 / self.sample_rate_hz
    }

    pub fn duration_s(&self) -> f64 {
        self.joints.len().saturating_sub(1) as f64 * self.dt()
    }

    /// Peak joint rates by central differences (one-sided at the ends).
    pub fn rate_report(&self) -> JointRateReport {
        let n = self.joints.len();
        let dt = self.dt();
        let mut peak = [0.0; JOINTS];
        let mut at = [0.0; JOINTS];
        if n < 2 {
            return JointRateReport::new(peak, at);
        }
        for k in 0..n {
            let (a, b, span) = match k {
                0 => (0, 1, dt),
                _ if k == n - 1 => (n - 2, n - 1, dt),
                _ => (k - 1, k + 1, 2.0 * dt),
            };
            let rate = (self.joints[b] - self.joints[a]) / span;
            for i in 0..JOINTS {
                let r = rate[i].abs().to_degrees();
                if r > peak[i] {
                    peak[i] = r;
                    at[i] = k as f64 * dt;
                }
            }
        }
        JointRateReport::new(peak, at)
    }

    /// Refuse the trajectory if any sample leaves the ROM or any rate exceeds the MJV.
    pub fn check_limits(&self) -> Result<JointRateReport, RobotError> {
        for (k, q) in self.joints.iter().enumerate() {
            check_range(q, Some(k as f64 * self.dt()))?;
        }
        let report = self.rate_report();
        report.check()?;
        Ok(report)
    }
}

/// A path followed sample by sample: `next` solves sample `k = 0, 1, 2, …`
/// in turn, seeded from the two previous solutions (module docs). It holds
/// only those two, so a caller can consume a path of any length in constant
/// memory; a clone resumes from the same point with identical results.
#[derive(Debug, Clone)]
pub struct PathTracker<P> {
    path: P,
    start: Joints,
    dt: f64,
    sample_rate_hz: f64,
    opts: IkOptions,
    /// The next sample to solve.
    k: usize,
    /// The solutions of samples `k − 1` and `k − 2`, when they exist.
    last: Option<Joints>,
    before: Option<Joints>,
}

impl<T: CartesianPath + ?Sized> CartesianPath for &T {
    fn pose(&self, t: f64) -> Pose {
        (**self).pose(t)
    }
    fn duration_s(&self) -> f64 {
        (**self).duration_s()
    }
}

impl<P: CartesianPath> PathTracker<P> {
    /// Track `path` from the joints `start` (which must already put the flange on
    /// `path.pose(0)` within tolerance, or close enough for the solver), sampling
    /// at `sample_rate_hz`. The redundancy is pulled towards `start`.
    pub fn new(path: P, start: &Joints, sample_rate_hz: f64) -> Result<Self, RobotError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(RobotError::invalid(
                "sample rate",
                format!("must be positive, got {sample_rate_hz} Hz"),
            ));
        }
        let duration = path.duration_s();
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(RobotError::invalid("path duration", format!("must be ≥ 0 s, got {duration}")));
        }
        let opts = IkOptions {
            position_tolerance_m: TRACKING_TOLERANCE,
            orientation_tolerance_rad: TRACKING_TOLERANCE,
            max_iterations: 50,
            rest_pose: Some(*start),
            null_space_gain: 0.05,
            ..IkOptions::default()
        };
        Ok(Self {
            path,
            start: *start,
            dt: 1.0 / sample_rate_hz,
            sample_rate_hz,
            opts,
            k: 0,
            last: None,
            before: None,
        })
    }

    /// Samples from t = 0 to the path's end, both included.
    pub fn samples(&self) -> usize {
        (self.path.duration_s() * self.sample_rate_hz).round() as usize + 1
    }

    /// Start again at sample `k` as if it were the first: seeded with the
    /// start joints (the redundancy still pulled towards them).
    pub fn restart_at(&mut self, k: usize) {
        self.k = k;
        self.last = None;
        self.before = None;
    }

    /// Solve the next sample.
    pub fn next_joints(&mut self) -> Result<Joints, RobotError> {
        let t = self.k as f64 * self.dt;
        let seed = match (self.last, self.before) {
            (None, _) => self.start,
            (Some(q), None) => q,
            (Some(q1), Some(q2)) => 2.0 * q1 - q2,
        };
        let sol = solve_ik(&self.path.pose(t), &seed, &self.opts).map_err(|mut e| {
            if let RobotError::Unreachable { time_s, .. } | RobotError::OutOfReach { time_s, .. } = &mut e {
                *time_s = Some(t);
            }
            e
        })?;
        self.before = self.last;
        self.last = Some(sol.joints);
        self.k += 1;
        Ok(sol.joints)
    }
}

/// Track `path` from the joints `start` at `sample_rate_hz` and keep every
/// sample ([`PathTracker`] without the memory bound, for short paths and tools).
pub fn track_path(
    path: &dyn CartesianPath,
    start: &Joints,
    sample_rate_hz: f64,
) -> Result<JointTrajectory, RobotError> {
    let mut tracker = PathTracker::new(path, start, sample_rate_hz)?;
    let n = tracker.samples();
    let mut joints: Vec<Joints> = Vec::with_capacity(n);
    for _ in 0..n {
        joints.push(tracker.next_joints()?);
    }
    Ok(JointTrajectory { sample_rate_hz, joints })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::dh::flange_pose;
    use crate::robot::mount::RobotMount;
    use nalgebra::Translation3;

    /// A straight line along world x at constant speed from the mount pose.
    struct Line {
        start: Pose,
        speed: f64,
        duration: f64,
    }
    impl CartesianPath for Line {
        fn pose(&self, t: f64) -> Pose {
            Translation3::new(self.speed * t, 0.0, 0.0) * self.start
        }
        fn duration_s(&self) -> f64 {
            self.duration
        }
    }

    #[test]
    fn tracks_a_line_and_reports_rates_that_scale_with_speed() {
        let q0 = RobotMount::default().joints;
        let start = flange_pose(&q0);
        let slow = track_path(&Line { start, speed: 0.01, duration: 0.2 }, &q0, 1000.0).expect("reachable");
        let fast = track_path(&Line { start, speed: 0.02, duration: 0.2 }, &q0, 1000.0).expect("reachable");
        assert_eq!(slow.joints.len(), 201);
        for (k, q) in slow.joints.iter().enumerate() {
            let p = flange_pose(q).translation.vector;
            let want = start.translation.vector + nalgebra::Vector3::new(0.01 * k as f64 * 1e-3, 0.0, 0.0);
            assert!((p - want).norm() < 1e-10);
        }
        // Doubling the speed over a 2 mm stretch doubles the joint rates (the
        // Jacobian barely changes over 4 mm).
        let (rs, rf) = (slow.rate_report(), fast.rate_report());
        let (j, _) = rs.worst();
        let ratio = rf.peak_deg_s[j - 1] / rs.peak_deg_s[j - 1];
        assert!((ratio - 2.0).abs() < 0.01, "ratio {ratio}");
        assert!(slow.check_limits().is_ok());
    }
}
