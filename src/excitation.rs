//! Excitation sources: base motions for the shaker (the robot's motions live
//! in `robot`). Every motion gives displacement, velocity and acceleration
//! consistently (analytic derivatives, or a cubic spline for recorded data),
//! because the simulated bench integrates the acceleration while the truth
//! reports the displacement (paper section 3: Figs 5–9 are shaker tests at the
//! first natural frequency and swept sines over 1.5–6.75 Hz).
//!
//! Time is the motion's own time, 0 at its start. Inside a motion the base is
//! smooth (at least continuous velocity and acceleration), because the
//! simulated bench samples the acceleration once per period; a velocity jump
//! at the start or at the end of a motion is handled by the bench itself
//! (`bench::sim`). After its `duration_s` a finite motion holds its final
//! displacement with zero velocity and acceleration; its `end_velocity_m_s`
//! (exact for the chirp, the stepped sine and the CSV spline) is the velocity
//! it had just before, from which the bench stops it with the impulse.
//!
//! - [`Sine`]: `A sin(2π f t)`, optionally stopping at `stop_s` with a short
//!   smooth ramp to rest (see [`Sine::stopping_at`] for the exact semantics).
//! - [`SteppedSine`]: frequencies stepped linearly, constant displacement or
//!   constant acceleration amplitude, blended between steps, with a schedule.
//! - [`Chirp`]: linear chirp.
//! - [`CsvMotion`]: recorded `time_s,displacement_m`, natural cubic spline.

pub mod chirp;
pub mod csv;
pub mod sine;
pub mod stepped;

use std::path::{Path, PathBuf};

pub use chirp::Chirp;
pub use csv::CsvMotion;
pub use sine::{Sine, DEFAULT_STOP_RAMP_S};
pub use stepped::{StepInfo, SteppedAmplitude, SteppedSine};

use crate::bench::BaseMotion;
use crate::profile::Excitation;

#[derive(Debug, thiserror::Error)]
pub enum ExcitationError {
    #[error("excitation {field} = {value}: {reason}")]
    InvalidParameter { field: &'static str, value: f64, reason: &'static str },
    #[error("cannot read the base motion file {}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Csv { path: PathBuf, line: usize, message: String },
}

pub(crate) fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), ExcitationError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ExcitationError::InvalidParameter { field, value, reason })
    }
}

/// The shaker motion of a profile's excitation; `None` for the robot kinds
/// (joint moves, circles, joint CSV), which the robot module builds. A CSV
/// path is taken relative to `base_dir` (the profile's directory) unless absolute.
/// A stepped sine with `constant_acceleration_m_s2` ignores `amplitude_m`.
pub fn from_profile(
    exc: &Excitation,
    base_dir: &Path,
) -> Result<Option<Box<dyn BaseMotion>>, ExcitationError> {
    let motion: Box<dyn BaseMotion> = match exc {
        Excitation::Sine { frequency_hz, amplitude_m } => Box::new(Sine::new(*frequency_hz, *amplitude_m)?),
        Excitation::SteppedSine {
            start_hz,
            stop_hz,
            steps,
            dwell_s,
            settle_s,
            amplitude_m,
            constant_acceleration_m_s2,
        } => {
            let amplitude = SteppedAmplitude::of(*amplitude_m, *constant_acceleration_m_s2);
            Box::new(SteppedSine::new(*start_hz, *stop_hz, *steps, *dwell_s, *settle_s, amplitude)?)
        }
        Excitation::Chirp { start_hz, stop_hz, duration_s, amplitude_m } => {
            Box::new(Chirp::new(*start_hz, *stop_hz, *duration_s, *amplitude_m)?)
        }
        Excitation::Csv { path } => Box::new(CsvMotion::from_file(&base_dir.join(path))?),
        Excitation::JointMove { .. }
        | Excitation::RobotCircle { .. }
        | Excitation::RobotCircleSweep { .. }
        | Excitation::JointCsv { .. } => return Ok(None),
    };
    Ok(Some(motion))
}

#[cfg(test)]
pub(crate) mod test_util {
    use crate::bench::BaseMotion;

    /// Central differences of displacement and velocity at `t` against the
    /// motion's own velocity and acceleration: the errors must stay below
    /// `tol` times the scales given (e.g. `Aω` and `Aω²`).
    pub fn assert_consistent(m: &dyn BaseMotion, t: f64, h: f64, v_scale: f64, a_scale: f64, tol: f64) {
        let (a, b, c) = (m.state(t - h), m.state(t), m.state(t + h));
        let v_fd = (c.displacement_m - a.displacement_m) / (2.0 * h);
        let a_fd = (c.velocity_m_s - a.velocity_m_s) / (2.0 * h);
        assert!((v_fd - b.velocity_m_s).abs() <= tol * v_scale, "t={t}: v {} vs fd {v_fd}", b.velocity_m_s);
        assert!(
            (a_fd - b.acceleration_m_s2).abs() <= tol * a_scale,
            "t={t}: a {} vs fd {a_fd}",
            b.acceleration_m_s2
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_kinds_are_left_to_the_robot_module() {
        let exc =
            Excitation::RobotCircle { frequency_hz: 3.59, radius_m_at_ref: 0.0015, ref_frequency_hz: 3.59 };
        assert!(from_profile(&exc, Path::new(".")).unwrap().is_none());
    }

    #[test]
    fn profile_sine_is_the_sine() {
        let exc = Excitation::Sine { frequency_hz: 2.0, amplitude_m: 0.003 };
        let m = from_profile(&exc, Path::new(".")).unwrap().unwrap();
        // 0.003·sin(2π·2·0.1) = 0.003·sin(0.4π) = 0.003·0.9510565 m.
        assert!((m.state(0.1).displacement_m - 0.003 * 0.951_056_516_295_153_6).abs() < 1e-15);
        assert!(m.duration_s().is_none());
    }

    #[test]
    fn bad_parameters_are_rejected_with_the_field() {
        let exc = Excitation::Chirp { start_hz: 1.0, stop_hz: 5.0, duration_s: -1.0, amplitude_m: 0.001 };
        let err = from_profile(&exc, Path::new(".")).err().unwrap();
        assert!(err.to_string().contains("duration_s"), "{err}");
        let exc = Excitation::Csv { path: "no/such/file.csv".into() };
        let err = from_profile(&exc, Path::new("/nonexistent")).err().unwrap();
        assert!(err.to_string().contains("/nonexistent/no/such/file.csv"), "{err}");
    }
}
