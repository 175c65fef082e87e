//! The 6×7 geometric Jacobian of the flange: rows 0–2 linear velocity, rows
//! 3–5 angular velocity, both in the world frame. Joint `i` turns about
//! `zᵢ₋₁` through `oᵢ₋₁` (frames of [`super::dh`]), so its column is
//! `[zᵢ₋₁ × (p − oᵢ₋₁); zᵢ₋₁]` with `p` the flange origin.

use nalgebra::{SMatrix, Vector3};

/// The 6×7 Jacobian type.
pub type Matrix6x7 = SMatrix<f64, 6, JOINTS>;

use super::dh::frames;
use super::{Joints, JOINTS};

/// The geometric Jacobian at `q`, and the flange pose it was built from.
pub fn jacobian(q: &Joints) -> Matrix6x7 {
    jacobian_with_pose(q).0
}

/// The Jacobian together with the flange pose (both need the same frames).
pub fn jacobian_with_pose(q: &Joints) -> (Matrix6x7, super::Pose) {
    let f = frames(q);
    let p = f[JOINTS].translation.vector;
    let mut j = Matrix6x7::zeros();
    for (i, frame) in f.iter().take(JOINTS).enumerate() {
        let z: Vector3<f64> = frame.rotation.matrix().column(2).into_owned();
        let v = z.cross(&(p - frame.translation.vector));
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    (j, f[JOINTS])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::dh::flange_pose;
    use crate::robot::ik::rotation_vector;

    #[test]
    fn columns_match_finite_differences_of_forward_kinematics() {
        let q = Joints::from_column_slice(&[0.3, 0.5, -0.4, -1.2, 0.8, 0.6, -0.2]);
        let j = jacobian(&q);
        let h = 1e-6;
        let t0 = flange_pose(&q);
        for i in 0..JOINTS {
            let mut qp = q;
            qp[i] += h;
            let mut qm = q;
            qm[i] -= h;
            let (tp, tm) = (flange_pose(&qp), flange_pose(&qm));
            let dv = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            // Angular: R(q+h) R(q)ᵀ ≈ exp([ω h]×).
            let w = rotation_vector((tp.rotation * t0.rotation.inverse()).matrix())
                - rotation_vector((tm.rotation * t0.rotation.inverse()).matrix());
            let dw = w / (2.0 * h);
            for r in 0..3 {
                assert!((j[(r, i)] - dv[r]).abs() < 1e-8, "linear row {r} col {i}");
                assert!((j[(r + 3, i)] - dw[r]).abs() < 1e-8, "angular row {r} col {i}");
            }
        }
    }

    #[test]
    fn zero_pose_columns_by_hand() {
        // At zero joints the arm is straight up (flange at z = 1.266). Joint 2
        // turns about +y through z = 0.34: v = y × (0, 0, 0.926) = (0.926, 0, 0).
        // Joint 4 about −y through z = 0.74: v = −y × (0, 0, 0.526) = (−0.526, 0, 0).
        // Joint 6 about +y through z = 1.14: v = (0.126, 0, 0).
        let j = jacobian(&Joints::zeros());
        let expect = [(1, 0.926), (3, -0.526), (5, 0.126)];
        for (col, vx) in expect {
            assert!((j[(0, col)] - vx).abs() < 1e-15, "col {col}");
            assert!(j[(1, col)].abs() < 1e-15 && j[(2, col)].abs() < 1e-15);
        }
        // Joints 1, 3, 5, 7 lie on the vertical through the flange: no linear part.
        for col in [0, 2, 4, 6] {
            assert!(j.fixed_view::<3, 1>(0, col).norm() < 1e-15);
            assert!((j[(5, col)] - 1.0).abs() < 1e-15);
        }
    }
}
