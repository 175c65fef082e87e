//! The proportional controller of Eq 17, per channel, with its clamps.
//!
//! Each channel drives the actuator opposite its sensor with
//! `clamp(Kp·v̂ᵢ, 0, limit)`: the drivers are unipolar (0..350 V), so a face
//! only pushes on its own half-cycle. Whatever the input — NaN, ±∞, a huge
//! gain times a huge reading — the output is inside `[0, limit]` (NaN → 0).
//! A bad gain or limit is an error, never a quiet default.
//!
//! With `[controller] law = "observer"` the same outputs are driven by a
//! Kalman estimate of the sensor voltage instead of the reading
//! ([`super::observer`]); the clamps are the same.

use super::observer::{LawStatus, Observer};
use crate::bench::chain::{SignalChain, DRIVER_MAX_V};
use crate::bench::{ActuatorCommand, SensorReading};
use crate::model::ModalModel;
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
    #[error(transparent)]
    Observer(#[from] super::observer::ObserverError),
    #[error("the control law changes only while disarmed (actuators at 0 V): disarm first")]
    LawWhileArmed,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    kp: f64,
    limit_v: f64,
    armed: bool,
    /// The observer law's state (`None`: P on the reading).
    observer: Option<Box<Observer>>,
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
        Ok(Self { kp, limit_v, armed: false, observer: None })
    }

    /// The profile's gain and limit, disarmed, with the P law whatever the
    /// profile's `law` (callers that do not have the model at hand).
    pub fn from_profile(c: &profile::Controller) -> Result<Self, ControlError> {
        Self::new(c.kp, c.actuator_limit_v)
    }

    /// The profile's controller with its law: the observer built from
    /// `model` (the profile's), `[controller.observer]` and the profile's chain.
    pub fn for_profile(model: &ModalModel, p: &profile::Profile) -> Result<Self, ControlError> {
        let mut c = Self::from_profile(&p.controller)?;
        if p.controller.law == profile::ControlLaw::Observer {
            c.observer = Some(Box::new(Self::observer_for_profile(model, p)?));
        }
        Ok(c)
    }

    /// The observer law's state for this profile whatever its `law`: built
    /// from `model` (the profile's), `[controller.observer]` and the
    /// profile's chain and noise.
    pub fn observer_for_profile(model: &ModalModel, p: &profile::Profile) -> Result<Observer, ControlError> {
        let chain = SignalChain::for_profile(&p.chain, &p.controller)
            .map_err(|e| super::observer::ObserverError(e.to_string()))?;
        let noise = match &p.chain {
            profile::Chain::Rpi(r) => r.noise.as_ref(),
            profile::Chain::Dspace(d) => d.noise.as_ref(),
            profile::Chain::Ideal(i) => i.noise.as_ref(),
        }
        .map_or(0.0, |n| n.rms_v);
        let rate = p.controller.sample_rate_hz;
        Ok(Observer::new(model, &p.controller.observer, &chain, noise, rate)?)
    }

    /// What the law is doing: P, the observer with its authority, or the
    /// observer fallen back to P.
    pub fn law_status(&self) -> LawStatus {
        self.observer.as_ref().map_or(LawStatus::P, |o| o.status())
    }

    /// Change the law while disarmed: `Some` the observer (fresh from
    /// [`Observer::new`] or a clone of one), `None` P on the reading.
    /// Refused while armed: the outputs would jump from one law's command to
    /// the other's.
    pub fn set_observer(&mut self, observer: Option<Box<Observer>>) -> Result<(), ControlError> {
        if self.armed {
            return Err(ControlError::LawWhileArmed);
        }
        self.observer = observer;
        Ok(())
    }

    /// The observer, when the law is the observer's.
    pub fn observer(&self) -> Option<&Observer> {
        self.observer.as_deref()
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
        if !self.armed {
            if let Some(o) = &mut self.observer {
                o.on_arm();
            }
        }
        self.armed = true;
    }

    pub fn disarm(&mut self) {
        self.armed = false;
        if let Some(o) = &mut self.observer {
            o.on_disarm();
        }
    }

    /// The actuator command for a reading: 0 V when disarmed. The observer
    /// law also advances its estimate (armed or not), so this is called
    /// once per sample.
    #[inline]
    pub fn command(&mut self, reading: &SensorReading) -> ActuatorCommand {
        if let Some(o) = &mut self.observer {
            return o.command(reading, self.kp, self.limit_v, self.armed);
        }
        if !self.armed {
            return ActuatorCommand::SAFE;
        }
        ActuatorCommand { volts: reading.volts.map(|v| clamp_output(self.kp * v, self.limit_v)) }
    }
}

#[inline]
pub(crate) fn clamp_output(v: f64, limit_v: f64) -> f64 {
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
