//! Inverse kinematics by damped least squares on the 6×7 geometric Jacobian.
//!
//! The paper leaves the inverse kinematics to the KUKA Sunrise software
//! (section 2.3). Here it is solved numerically so that a Cartesian excitation
//! can be checked against Table 1 before it runs. Each iteration takes
//!
//! ```text
//! Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e  +  (I − J⁺J) k (q_rest − q)
//! ```
//!
//! with `e = [p_target − p; log(R_target Rᵀ)]` (position in m, rotation vector
//! in rad, both world frame, so the geometric Jacobian is the right one). The
//! damping shrinks with the error, `λ = min(λ₀, |e|)`: heavily damped steps far
//! from the target (robust near singularities), practically undamped
//! Gauss–Newton steps close to it, so the last iterations converge
//! quadratically to the tolerance. The optional null-space term pulls the
//! redundant seventh degree of freedom towards a rest pose without disturbing
//! the pose; along a trajectory that keeps the joints a function of the pose, so
//! a closed Cartesian path gives a closed joint path.
//!
//! Joint limits: a joint that reaches its Table 1 range is held there and its
//! column removed while the step would push it further out (an active set);
//! the other joints then do the work. Steps are capped at `max_step_rad` per
//! joint to stay in the region where the linearisation holds.

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};

use super::jacobian::jacobian_with_pose;
use super::limits::range_rad;
use super::{Joints, Pose, RobotError, JOINTS};

/// Settings of [`solve_ik`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Converged when the position error is below this, m.
    pub position_tolerance_m: f64,
    /// … and the orientation error (rotation angle) below this, rad.
    pub orientation_tolerance_rad: f64,
    pub max_iterations: usize,
    /// Largest damping λ₀ (units of the error: m and rad).
    pub damping: f64,
    /// Largest change of any joint per iteration, rad.
    pub max_step_rad: f64,
    /// Pose the redundancy is pulled towards, if any.
    pub rest_pose: Option<Joints>,
    /// Fraction of `q_rest − q` taken per iteration in the null space (0..1).
    pub null_space_gain: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-6,
            orientation_tolerance_rad: 1e-6,
            max_iterations: 200,
            damping: 0.05,
            max_step_rad: 0.3,
            rest_pose: None,
            null_space_gain: 0.0,
        }
    }
}

/// A converged solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    pub joints: Joints,
    pub iterations: usize,
    pub position_error_m: f64,
    pub orientation_error_rad: f64,
}

/// Rotation vector `θ·axis` of `r` (the matrix logarithm), accurate for small
/// angles where `acos((tr − 1)/2)` loses all digits.
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = 0.5 * Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    let s = v.norm();
    let c = 0.5 * (r.trace() - 1.0);
    if c > -0.99 {
        let theta = s.atan2(c);
        // θ / sin θ → 1 as θ → 0.
        let factor = if s > 1e-300 { theta / s } else { 1.0 };
        return v * factor;
    }
    // Close to a half turn: the antisymmetric part vanishes; take the axis from
    // the symmetric part R + Rᵀ − (tr − 1) I = 2 (1 − cos θ) a aᵀ.
    let theta = s.atan2(c);
    let b = r + r.transpose() - Matrix3::identity() * (r.trace() - 1.0);
    let (mut best, mut col) = (0.0, 0);
    for i in 0..3 {
        if b[(i, i)] > best {
            best = b[(i, i)];
            col = i;
        }
    }
    let mut axis = b.column(col).into_owned();
    let n = axis.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    axis /= n;
    // Choose the axis sign that agrees with the (small) antisymmetric part.
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// The 6-vector error `[p_target − p; log(R_target Rᵀ)]`.
pub fn pose_error(target: &Pose, current: &Pose) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let re = target.rotation.matrix() * current.rotation.matrix().transpose();
    let dw = rotation_vector(&re);
    Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z)
}

fn split_norms(e: &Vector6<f64>) -> (f64, f64) {
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

/// Solve for joints that put the flange at `target`, starting from `seed`
/// (which must be inside the joint ranges). Fails with
/// [`RobotError::Unreachable`] when the tolerances are not met in
/// `max_iterations`.
pub fn solve_ik(target: &Pose, seed: &Joints, opts: &IkOptions) -> Result<IkSolution, RobotError> {
    let lo_hi: [f64; JOINTS] = std::array::from_fn(range_rad);
    let mut q = *seed;
    for (i, v) in q.iter_mut().enumerate() {
        *v = v.clamp(-lo_hi[i], lo_hi[i]);
    }
    let mut last = (f64::INFINITY, f64::INFINITY);
    let mut limited = None;
    for iteration in 0..=opts.max_iterations {
        let (j, pose) = jacobian_with_pose(&q);
        let e = pose_error(target, &pose);
        let (ep, eo) = split_norms(&e);
        last = (ep, eo);
        if ep < opts.position_tolerance_m && eo < opts.orientation_tolerance_rad {
            return Ok(IkSolution {
                joints: q,
                iterations: iteration,
                position_error_m: ep,
                orientation_error_rad: eo,
            });
        }
        if iteration == opts.max_iterations {
            break;
        }
        let lambda = opts.damping.min(e.norm());
        let mut free = [true; JOINTS];
        let mut dq = Joints::zeros();
        // Active set: re-solve without the joints the step would push past their limit.
        for _ in 0..=JOINTS {
            dq = step(&j, &e, lambda, &free, &q, opts);
            let mut changed = false;
            for i in 0..JOINTS {
                let at_hi = q[i] >= lo_hi[i] - 1e-12 && dq[i] > 0.0;
                let at_lo = q[i] <= -lo_hi[i] + 1e-12 && dq[i] < 0.0;
                if free[i] && (at_hi || at_lo) {
                    free[i] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let biggest = dq.amax();
        if biggest > opts.max_step_rad {
            dq *= opts.max_step_rad / biggest;
        }
        limited = None;
        for i in 0..JOINTS {
            q[i] = (q[i] + dq[i]).clamp(-lo_hi[i], lo_hi[i]);
            if !free[i] || q[i].abs() >= lo_hi[i] {
                limited = Some(i + 1);
            }
        }
    }
    Err(RobotError::Unreachable {
        time_s: None,
        iterations: opts.max_iterations,
        position_error_m: last.0,
        orientation_error_rad: last.1,
        limited_joint: limited,
    })
}

/// One damped least-squares step with the columns of locked joints removed.
fn step(
    j: &SMatrix<f64, 6, JOINTS>,
    e: &Vector6<f64>,
    lambda: f64,
    free: &[bool; JOINTS],
    q: &Joints,
    opts: &IkOptions,
) -> Joints {
    let mut jf = *j;
    for (i, &f) in free.iter().enumerate() {
        if !f {
            jf.column_mut(i).fill(0.0);
        }
    }
    let jjt = jf * jf.transpose();
    let damped = jjt + Matrix6::identity() * (lambda * lambda);
    // J Jᵀ + λ² I is symmetric positive definite unless λ = 0 and J loses rank;
    // fall back to a little damping then.
    let chol = damped.cholesky().or_else(|| (jjt + Matrix6::identity() * 1e-12).cholesky());
    let Some(chol) = chol else {
        return Joints::zeros();
    };
    let mut dq = jf.transpose() * chol.solve(e);
    if let Some(rest) = opts.rest_pose {
        if opts.null_space_gain > 0.0 {
            let mut pull = (rest - q) * opts.null_space_gain;
            for (i, &f) in free.iter().enumerate() {
                if !f {
                    pull[i] = 0.0;
                }
            }
            // (I − J⁺J) pull with J⁺ = Jᵀ (J Jᵀ + λ²I)⁻¹.
            let along = jf.transpose() * chol.solve(&(jf * pull));
            dq += pull - along;
        }
    }
    dq
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::dh::flange_pose;
    use nalgebra::Rotation3;

    #[test]
    fn rotation_vector_small_and_half_turn() {
        let w = Vector3::new(1e-9, -2e-9, 3e-10);
        let r = Rotation3::new(w);
        assert!((rotation_vector(r.matrix()) - w).norm() < 1e-22);
        let w = Vector3::new(0.3, -0.2, 0.9).normalize() * 3.1;
        let r = Rotation3::new(w);
        assert!((rotation_vector(r.matrix()) - w).norm() < 1e-12);
        let w = Vector3::new(-1.2, 0.4, 2.7);
        assert!((rotation_vector(Rotation3::new(w).matrix()) - w).norm() < 1e-12);
    }

    #[test]
    fn converges_quadratically_to_a_nearby_target() {
        let q_true = Joints::from_column_slice(&[0.4, 0.6, -0.3, -1.3, 0.5, 0.8, 0.1]);
        let target = flange_pose(&q_true);
        let seed = q_true + Joints::repeat(0.05);
        let opts =
            IkOptions { position_tolerance_m: 1e-13, orientation_tolerance_rad: 1e-13, ..Default::default() };
        let sol = solve_ik(&target, &seed, &opts).expect("reachable");
        assert!(sol.iterations < 15, "took {} iterations", sol.iterations);
        assert!(sol.position_error_m < 1e-13 && sol.orientation_error_rad < 1e-13);
    }

    #[test]
    fn respects_joint_limits_and_reports_unreachable() {
        // 1.5 m from the shoulder is beyond the 0.926 m reach.
        let target = Pose::translation(1.5, 0.0, 0.34);
        let err = solve_ik(&target, &Joints::repeat(0.2), &IkOptions::default()).expect_err("out of reach");
        assert!(matches!(err, RobotError::Unreachable { .. }), "{err}");
    }

    #[test]
    fn redundancy_reaches_a_pose_past_joint_1_limit_with_joint_1_held_at_it() {
        // A pose reached with joint 1 at 175°, 5° past its ±170° range. The arm
        // has one redundant degree of freedom: its self-motion (the elbow
        // swinging about the shoulder–wrist line, joints 2, 3, 5, 6, 7 moving
        // together) also turns the arm about the vertical, so the pose is
        // reachable with joint 1 inside its range. The active set must find it:
        // joint 1 driven out, held at 170° and its column removed, the other
        // joints doing the rest. Seeded inside the range (168°) and outside it
        // (175°, clamped to 170° before the first step).
        let q_true = Joints::from_column_slice(&[175f64.to_radians(), 0.6, -0.5, -1.2, 0.3, 0.9, 0.2]);
        let target = flange_pose(&q_true);
        for seed_deg in [168.0, 175.0] {
            let mut seed = q_true;
            seed[0] = f64::to_radians(seed_deg);
            let sol = solve_ik(&target, &seed, &IkOptions::default())
                .unwrap_or_else(|e| panic!("seed {seed_deg}°: reachable through the self-motion, got {e}"));
            for i in 0..JOINTS {
                assert!(
                    sol.joints[i].abs() <= range_rad(i),
                    "seed {seed_deg}°: joint {} out of range",
                    i + 1
                );
            }
            let q1 = sol.joints[0].to_degrees();
            assert!(170.0 - q1 < 0.01, "seed {seed_deg}°: joint 1 at {q1}°, not held at its limit");
            // Checked independently of the solver's report.
            let e = pose_error(&target, &flange_pose(&sol.joints));
            assert!(e.norm() < 2e-6, "seed {seed_deg}°: error {e}");
            // Only joint 4 sets the shoulder–wrist distance, 2·0.4·cos(q4/2)
            // (the wrist is fixed by the pose: 0.126 m back from the flange along
            // its tool axis), so the self-motion must leave it at −1.2 rad.
            assert!((sol.joints[3] + 1.2).abs() < 1e-5, "seed {seed_deg}°: joint 4 at {}", sol.joints[3]);
        }
    }
}
