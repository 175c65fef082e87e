//! Forward kinematics of the KUKA iiwa 7 R800 with standard Denavit–Hartenberg
//! parameters (paper Eq 20, Eq 21, Table 1).
//!
//! Frame `i` follows from frame `i−1` by `Rz(θᵢ) · Tz(dᵢ) · Tx(aᵢ) · Rx(αᵢ)`
//! (Eq 20); the flange pose is the product of the seven (Eq 21). Table 1 moves
//! the origins of frames 1, 3, 5 onto frames 2, 4, 6 (section 2.3), so every
//! `a` is zero and only `d₁ = 0.34`, `d₃ = 0.4`, `d₅ = 0.4`, `d₇ = 0.126` m are
//! non-zero: at all-zero joints the arm stands straight up and the flange is at
//! `(0, 0, 1.266)` m with the world's orientation.
//!
//! Joint `i` turns about the z axis of frame `i−1`. At zero joints those axes
//! are, in the world: z, +y, z, −y, z, +y, z.

use nalgebra::{Matrix3, Matrix4, Rotation3, Translation3};

use super::{Joints, JOINTS};

/// A rigid transform with an exact rotation matrix (no quaternion round trip).
pub type Pose = nalgebra::IsometryMatrix3<f64>;

/// One row of Table 1 (θ is the joint variable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    pub d_m: f64,
    pub a_m: f64,
    pub alpha_rad: f64,
}

const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;

/// Table 1: the D-H parameters of the iiwa 7 R800.
pub const IIWA7_DH: [DhRow; JOINTS] = [
    DhRow { d_m: 0.34, a_m: 0.0, alpha_rad: -HALF_PI },
    DhRow { d_m: 0.0, a_m: 0.0, alpha_rad: HALF_PI },
    DhRow { d_m: 0.4, a_m: 0.0, alpha_rad: HALF_PI },
    DhRow { d_m: 0.0, a_m: 0.0, alpha_rad: -HALF_PI },
    DhRow { d_m: 0.4, a_m: 0.0, alpha_rad: -HALF_PI },
    DhRow { d_m: 0.0, a_m: 0.0, alpha_rad: HALF_PI },
    DhRow { d_m: 0.126, a_m: 0.0, alpha_rad: 0.0 },
];

/// Eq 20 written out as the paper prints it: the homogeneous transform from
/// frame `i−1` to frame `i`.
pub fn dh_matrix(row: &DhRow, theta: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = row.alpha_rad.sin_cos();
    Matrix4::new(
        ct,
        -ca * st,
        sa * st,
        row.a_m * ct,
        st,
        ca * ct,
        -sa * ct,
        row.a_m * st,
        0.0,
        sa,
        ca,
        row.d_m,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Eq 20 as a rigid transform (the same entries, kept orthonormal by construction).
pub fn dh_pose(row: &DhRow, theta: f64) -> Pose {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = row.alpha_rad.sin_cos();
    let r = Matrix3::new(ct, -ca * st, sa * st, st, ca * ct, -sa * ct, 0.0, sa, ca);
    Pose::from_parts(
        Translation3::new(row.a_m * ct, row.a_m * st, row.d_m),
        Rotation3::from_matrix_unchecked(r),
    )
}

/// All frames `T₀⁰ … T₀⁷` (Eq 21 partial products): index 0 is the world,
/// index 7 the flange.
pub fn frames(q: &Joints) -> [Pose; JOINTS + 1] {
    let mut out = [Pose::identity(); JOINTS + 1];
    for (i, row) in IIWA7_DH.iter().enumerate() {
        out[i + 1] = out[i] * dh_pose(row, q[i]);
    }
    out
}

/// The flange pose `T₀⁷` in the world frame (Eq 21).
pub fn flange_pose(q: &Joints) -> Pose {
    IIWA7_DH.iter().zip(q.iter()).fold(Pose::identity(), |t, (row, &theta)| t * dh_pose(row, theta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn pose_and_matrix_forms_of_eq20_agree() {
        for (i, row) in IIWA7_DH.iter().enumerate() {
            let theta = 0.3 + 0.7 * i as f64;
            let m = dh_matrix(row, theta);
            let p = dh_pose(row, theta).to_homogeneous();
            assert!((m - p).abs().max() < 1e-15, "row {i}");
        }
    }

    #[test]
    fn frames_end_at_the_flange_and_start_at_the_world() {
        let q = Joints::from_column_slice(&[0.1, -0.4, 0.7, 1.1, -0.3, 0.9, 2.0]);
        let f = frames(&q);
        assert_eq!(f[0], Pose::identity());
        assert!((f[7].to_homogeneous() - flange_pose(&q).to_homogeneous()).abs().max() < 1e-15);
    }

    #[test]
    fn zero_pose_frame_origins_follow_table1_offsets() {
        // At zero joints every frame sits on the z axis at the running sum of d:
        // 0.34, 0.34, 0.74, 0.74, 1.14, 1.14, 1.266 m.
        let f = frames(&Joints::zeros());
        let expected = [0.0, 0.34, 0.34, 0.74, 0.74, 1.14, 1.14, 1.266];
        for (frame, z) in f.iter().zip(expected) {
            let o = frame.translation.vector;
            assert!((o - Vector3::new(0.0, 0.0, z)).norm() < 1e-15);
        }
    }
}
