//! Orientation of the flange as roll–pitch–yaw angles. This replaces the
//! paper's Eqs 22–23, which cannot be used as printed.
//!
//! Convention: rotations about the fixed world axes x, then y, then z,
//!
//! ```text
//! R = Rz(yaw) · Ry(pitch) · Rx(roll)
//! ```
//!
//! which is also the KUKA A-B-C convention (A = yaw about z, B = pitch about
//! y', C = roll about x'' as intrinsic rotations give the same matrix). Ranges:
//! roll, yaw ∈ (−π, π], pitch ∈ [−π/2, π/2].
//!
//! What is wrong in the paper:
//! - Eq 22 takes `atan2(Γ13, Γ34)`, but `Γ34` is the fourth column of the
//!   homogeneous transform: the z *position* of the flange, not a rotation entry.
//! - The singularity test (Eq 22 when `|Γ11| = 1`) looks at the wrong entry.
//!   Eq 23 reads the angle it calls Γx from `asin(Γ21)`, so its gimbal lock is
//!   at `|Γ21| = 1`; `|Γ11| = 1` only says the flange x axis is along the world
//!   x axis, where Eq 23 is perfectly regular. Eq 23 also mixes its labels (its
//!   "Γx" is a rotation about z in the decomposition it implies) and the sign
//!   of its last angle.
//!
//! Here the singular case is `cos(pitch) = 0`, i.e. `r31 = ∓1` (|pitch| = 90°):
//! only `yaw − roll` (pitch = +90°) or `yaw + roll` (pitch = −90°) is defined.
//! Below [`GIMBAL_TOLERANCE`] we set roll = 0 and recover yaw from
//! `atan2(−r12, r22)`, which holds in both cases. Away from it yaw comes from
//! the first column and roll from `Rz(−yaw)·R`, so that the returned angles
//! rebuild the matrix to rounding error even close to the singularity (where
//! yaw and roll separately are ill-conditioned, their combination is not).
//! Any Euler convention has this: within a few times the data's noise of
//! |pitch| = 90°, roll and yaw individually follow the noise while `yaw ∓ roll`
//! stays put. Choose frames (the mount's joint 7, [`super::mount`]) that keep
//! the poses of interest away from it.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Serialize;

/// Below this `cos(pitch)` the angles are treated as singular. Snapping to
/// ±90° there changes the rebuilt matrix by at most about this much.
pub const GIMBAL_TOLERANCE: f64 = 1e-12;

/// Roll, pitch, yaw in radians (see the module docs for the convention).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rpy {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl Rpy {
    /// `[roll, pitch, yaw]` in degrees.
    pub fn to_deg(&self) -> [f64; 3] {
        [self.roll.to_degrees(), self.pitch.to_degrees(), self.yaw.to_degrees()]
    }

    /// From `[roll, pitch, yaw]` in degrees.
    pub fn from_deg(deg: [f64; 3]) -> Self {
        Self { roll: deg[0].to_radians(), pitch: deg[1].to_radians(), yaw: deg[2].to_radians() }
    }

    /// True when the angles came from the singular branch (|pitch| = 90°, roll set to 0).
    pub fn is_gimbal_locked(&self) -> bool {
        self.pitch.cos() < GIMBAL_TOLERANCE
    }
}

/// `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
pub fn rotation_from_rpy(rpy: &Rpy) -> Matrix3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), rpy.yaw);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), rpy.pitch);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), rpy.roll);
    (rz * ry * rx).into_inner()
}

/// Roll–pitch–yaw of a rotation matrix, with the gimbal singularity handled
/// explicitly (module docs).
pub fn rpy_from_rotation(r: &Matrix3<f64>) -> Rpy {
    let cos_pitch = r[(0, 0)].hypot(r[(1, 0)]);
    if cos_pitch < GIMBAL_TOLERANCE {
        let pitch =
            if -r[(2, 0)] >= 0.0 { std::f64::consts::FRAC_PI_2 } else { -std::f64::consts::FRAC_PI_2 };
        // With roll = 0 both singular cases give r12 = −sin(yaw), r22 = cos(yaw).
        let yaw = (-r[(0, 1)]).atan2(r[(1, 1)]);
        return Rpy { roll: 0.0, pitch, yaw };
    }
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let pitch = (-r[(2, 0)]).atan2(cos_pitch);
    let (sy, cy) = yaw.sin_cos();
    // Row 2 of Rz(−yaw)·R = Ry(pitch)·Rx(roll) is [0, cos roll, −sin roll].
    let m22 = -sy * r[(0, 1)] + cy * r[(1, 1)];
    let m23 = -sy * r[(0, 2)] + cy * r[(1, 2)];
    let roll = (-m23).atan2(m22);
    Rpy { roll, pitch, yaw }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_diff(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        (a - b).abs().max()
    }

    #[test]
    fn known_angles_come_back() {
        let rpy = Rpy::from_deg([10.0, -20.0, 30.0]);
        let back = rpy_from_rotation(&rotation_from_rpy(&rpy));
        assert!((back.roll - rpy.roll).abs() < 1e-14);
        assert!((back.pitch - rpy.pitch).abs() < 1e-14);
        assert!((back.yaw - rpy.yaw).abs() < 1e-14);
    }

    #[test]
    fn hand_built_matrix_for_yaw_90() {
        // Rz(90°) maps x → y and y → −x: columns (0,1,0), (−1,0,0), (0,0,1).
        let r = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let rpy = rpy_from_rotation(&r);
        assert!((rpy.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!(rpy.roll.abs() < 1e-15 && rpy.pitch.abs() < 1e-15);
    }

    #[test]
    fn both_singular_cases_set_roll_zero_and_rebuild() {
        for pitch_deg in [90.0, -90.0] {
            for (roll_deg, yaw_deg) in [(0.0, 0.0), (25.0, -70.0), (-160.0, 120.0), (90.0, 90.0)] {
                let r = rotation_from_rpy(&Rpy::from_deg([roll_deg, pitch_deg, yaw_deg]));
                let rpy = rpy_from_rotation(&r);
                assert_eq!(rpy.roll, 0.0);
                assert!(rpy.is_gimbal_locked());
                assert!((rpy.pitch.to_degrees() - pitch_deg).abs() < 1e-12);
                assert!(max_diff(&rotation_from_rpy(&rpy), &r) < 1e-12, "{roll_deg} {pitch_deg} {yaw_deg}");
                // Only yaw − roll (pitch +90) or yaw + roll (pitch −90) is defined.
                let combo = if pitch_deg > 0.0 { yaw_deg - roll_deg } else { yaw_deg + roll_deg };
                let diff = (rpy.yaw.to_degrees() - combo).rem_euclid(360.0);
                assert!(!(1e-9..=360.0 - 1e-9).contains(&diff), "yaw {} vs {combo}", rpy.yaw.to_degrees());
            }
        }
    }

    #[test]
    fn near_singular_matrices_rebuild_to_rounding_error() {
        // cos(pitch) from 1e-4 down to below the tolerance: the regular branch
        // must stay exact as it approaches the singular one.
        for eps in [1e-4, 1e-7, 1e-9, 1e-11, 5e-13] {
            for sign in [1.0, -1.0] {
                let pitch = sign * (std::f64::consts::FRAC_PI_2 - eps);
                let r = rotation_from_rpy(&Rpy { roll: 0.7, pitch, yaw: -2.1 });
                let back = rotation_from_rpy(&rpy_from_rotation(&r));
                assert!(max_diff(&back, &r) < 1e-12, "eps {eps}: {}", max_diff(&back, &r));
            }
        }
    }
}
