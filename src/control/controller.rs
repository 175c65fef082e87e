//! The proportional controller of Eq 17, per channel, with its clamps.
//!
//! Each channel drives the actuator opposite its sensor with
//! `clamp(Kp·v̂ᵢ, 0, limit)`: the drivers are unipolar (0..350 V), so a face
//! only pushes on its own half-cycle. Whatever the input — NaN, ±∞, a huge
//! gain times a huge reading — the output is inside `[0, limit]` (NaN → 0).
//! A bad gain or limit is an error, never a quiet default.

use crate::bench::chain::DRIVER_MAX_V;
use crate::bench::{ActuatorCommand, SensorReading};
use crate::profile;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("Kp = {0}: the gain (sensor volts to actuator volts, Eq 17) must be a finite number ≥ 0")]
    InvalidGain(f64),
    #[error(
        "actuator limit {0} V: must be a finite number in 0..=350 (the DRV2700 drivers give at most 350 V)"
    )]
    InvalidLimit(f64),
    #[error("sample rate {0} Hz: must be a finite number > 0")]
    InvalidRate(f64),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    kp: f64,
    limit_v: f64,
    armed: bool,
}

fn check_gain(kp: f64) -> Result<(), ControlError> {
    if kp.is_finite() && kp >= 0.0 {
        Ok(())
    } else {
        Err(ControlError::InvalidGain(kp))
    }
}

fn check_limit(limit_v: f64) -> Result<(), ControlError> {
    if limit_v.is_finite() && (0.0..=DRIVER_MAX_V).contains(&limit_v) {
        Ok(())
    } else {
        Err(ControlError::InvalidLimit(limit_v))
    }
}

impl Controller {
    /// A disarmed controller.
    pub fn new(kp: f64, limit_v: f64) -> Result<Self, ControlError> {
        check_gain(kp)?;
        check_limit(limit_v)?;
        Ok(Self { kp, limit_v, armed: false })
    }

    /// The profile's gain and limit, disarmed.
    pub fn from_profile(c: &profile::Controller) -> Result<Self, ControlError> {
        Self::new(c.kp, c.actuator_limit_v)
    }

    pub fn kp(&self) -> f64 {
        self.kp
    }

    pub fn limit_v(&self) -> f64 {
        self.limit_v
    }

    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// Change the gain; a negative, NaN or infinite gain is rejected and the
    /// old one kept.
    pub fn set_kp(&mut self, kp: f64) -> Result<(), ControlError> {
        check_gain(kp)?;
        self.kp = kp;
        Ok(())
    }

    pub fn set_limit_v(&mut self, limit_v: f64) -> Result<(), ControlError> {
        check_limit(limit_v)?;
        self.limit_v = limit_v;
        Ok(())
    }

    pub fn arm(&mut self) {
        self.armed = true;
    }

    pub fn disarm(&mut self) {
        self.armed = false;
    }

    /// The actuator command for a reading: 0 V when disarmed.
    #[inline]
    pub fn command(&self, reading: &SensorReading) -> ActuatorCommand {
        if !self.armed {
            return ActuatorCommand::SAFE;
        }
        ActuatorCommand { volts: reading.volts.map(|v| clamp_output(self.kp * v, self.limit_v)) }
    }
}

#[inline]
fn clamp_output(v: f64, limit_v: f64) -> f64 {
    // `max`/`min` return the other operand for NaN, so a NaN limit (impossible
    // through the setters) would still give 0.
    if v.is_nan() {
        0.0
    } else {
        v.max(0.0).min(limit_v).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_with_clamps() {
        let mut c = Controller::new(120.0, 350.0).unwrap();
        let r = SensorReading { volts: [0.9, 0.0] };
        assert_eq!(c.command(&r), ActuatorCommand::SAFE, "disarmed");
        c.arm();
        // 120·0.9 = 108 V on channel 0; channel 1 reads 0.
        assert_eq!(c.command(&r).volts, [108.0, 0.0]);
        // 120·3 = 360 → 350; a negative reading → 0.
        assert_eq!(c.command(&SensorReading { volts: [3.0, -3.0] }).volts, [350.0, 0.0]);
        let odd = SensorReading { volts: [f64::NAN, f64::INFINITY] };
        assert_eq!(c.command(&odd).volts, [0.0, 350.0]);
        c.set_kp(0.0).unwrap();
        // 0·∞ is NaN: 0 V.
        assert_eq!(c.command(&odd).volts, [0.0, 0.0]);
    }

    #[test]
    fn bad_gains_and_limits_are_rejected() {
        let mut c = Controller::new(10.0, 100.0).unwrap();
        for kp in [-1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let err = c.set_kp(kp).unwrap_err();
            assert!(err.to_string().contains("Kp"), "{err}");
            assert_eq!(c.kp(), 10.0, "old gain kept");
        }
        assert!(Controller::new(1.0, 351.0).is_err());
        assert!(Controller::new(1.0, -0.1).is_err());
        assert!(c.set_limit_v(f64::NAN).is_err());
    }
}
