//! Linear chirp of base displacement: `A sin θ(t)`, `θ = 2π (f₀ t + k t²/2)`,
//! `k = (f₁ − f₀)/T`, so the instantaneous frequency runs linearly from `f₀`
//! to `f₁` over `T`. After `T` the base holds its final displacement at rest
//! (the simulated bench stops it there with the velocity-jump impulse).

use crate::bench::{BaseMotion, BaseState};

use super::{check, ExcitationError};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chirp {
    start_hz: f64,
    stop_hz: f64,
    duration_s: f64,
    amplitude_m: f64,
    final_m: f64,
}

impl Chirp {
    pub fn new(
        start_hz: f64,
        stop_hz: f64,
        duration_s: f64,
        amplitude_m: f64,
    ) -> Result<Self, ExcitationError> {
        check("start_hz", start_hz, start_hz > 0.0, "must be > 0")?;
        check("stop_hz", stop_hz, stop_hz > 0.0, "must be > 0")?;
        check("duration_s", duration_s, duration_s > 0.0, "must be > 0")?;
        check("amplitude_m", amplitude_m, true, "must be finite")?;
        let mut c = Self { start_hz, stop_hz, duration_s, amplitude_m, final_m: 0.0 };
        c.final_m = c.running(duration_s).displacement_m;
        Ok(c)
    }

    /// Instantaneous frequency at `t`, Hz.
    pub fn frequency_at(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration_s);
        self.start_hz + (self.stop_hz - self.start_hz) * t / self.duration_s
    }

    fn running(&self, t: f64) -> BaseState {
        let tau = std::f64::consts::TAU;
        let k = (self.stop_hz - self.start_hz) / self.duration_s;
        let theta = tau * (self.start_hz * t + 0.5 * k * t * t);
        let om = tau * (self.start_hz + k * t);
        let om_dot = tau * k;
        let (s, c) = theta.sin_cos();
        let a = self.amplitude_m;
        BaseState {
            displacement_m: a * s,
            velocity_m_s: a * om * c,
            acceleration_m_s2: a * (om_dot * c - om * om * s),
        }
    }
}

impl BaseMotion for Chirp {
    fn state(&self, t: f64) -> BaseState {
        if t >= self.duration_s {
            BaseState { displacement_m: self.final_m, ..BaseState::default() }
        } else {
            self.running(t.max(0.0))
        }
    }

    fn duration_s(&self) -> Option<f64> {
        Some(self.duration_s)
    }

    /// Exactly the sweep's velocity at `T` (the hold state reports 0 there).
    fn end_velocity_m_s(&self) -> Option<f64> {
        Some(self.running(self.duration_s).velocity_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::test_util::assert_consistent;

    #[test]
    fn chirp_phase_and_derivatives() {
        let c = Chirp::new(1.5, 6.75, 60.0, 0.001).unwrap();
        // k = 5.25/60 = 0.0875 Hz/s; at t = 30 s: θ = 2π(1.5·30 + 0.04375·900) = 2π·84.375.
        let theta = std::f64::consts::TAU * 84.375;
        assert!((c.state(30.0).displacement_m - 0.001 * theta.sin()).abs() < 1e-15);
        assert!((c.frequency_at(30.0) - 4.125).abs() < 1e-12);
        let w = std::f64::consts::TAU * 6.75;
        for t in [0.5, 12.0, 30.0, 59.9] {
            assert_consistent(&c, t, 1e-6, 0.001 * w, 0.001 * w * w, 1e-5);
        }
        assert_eq!(c.state(61.0).velocity_m_s, 0.0);
    }
}
