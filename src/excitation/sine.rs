//! The shaker's sine, `A sin(2π f t)`, and its stop.
//!
//! Stop semantics ([`Sine::stopping_at`]): up to `stop_s` the base follows the
//! sine exactly. Over `[stop_s, stop_s + ramp_s]` it follows the unique quartic
//! that matches the sine's displacement, velocity and acceleration at `stop_s`
//! and reaches zero velocity and zero acceleration at `stop_s + ramp_s`: the
//! shaker table is brought to rest with continuous acceleration (only the
//! jerk jumps at `stop_s`). From `stop_s + ramp_s` on the base holds still at
//! the quartic's end point (within about `A·ω·ramp_s/2` of where it stopped).
//! With `ramp_s` much shorter than the link's period this is the "drive cut,
//! table stops" case: the link is kicked by the table's deceleration, so the
//! outcome depends on the stop phase (docs/model.md §4: average over phases).
//! The ramp should span at least ten control periods so the bench resolves
//! it; for a dead stop with no ramp at all, stop the motion on the bench
//! (`set_base_motion(None)`), which applies the exact velocity-jump impulse.

use crate::bench::{BaseMotion, BaseState};

use super::{check, ExcitationError};

/// A ramp of 50 ms: about a fifth of the first mode's period at 3.59 Hz; its
/// peak deceleration is about twice the sine's peak acceleration there.
pub const DEFAULT_STOP_RAMP_S: f64 = 0.05;

#[derive(Debug, Clone, Copy, PartialEq)]
struct StopRamp {
    at_s: f64,
    ramp_s: f64,
    d0: f64,
    v0: f64,
    a0: f64,
    c3: f64,
    c4: f64,
    rest_m: f64,
}

impl StopRamp {
    fn new(at_s: f64, ramp_s: f64, s: BaseState) -> Self {
        let (d0, v0, a0, tau) = (s.displacement_m, s.velocity_m_s, s.acceleration_m_s2, ramp_s);
        // v(τ) = v0 + a0 τ + 3c3 τ² + 4c4 τ³ = 0 and a(τ) = a0 + 6c3 τ + 12c4 τ² = 0.
        // τ³ and τ⁴ correctly rounded (`powf`, at run time or folded): with
        // `powi` the digits depended on inlining, since `powi` of a constant
        // folds to the correctly rounded power while at run time it multiplies
        // (τ = 0.05: 6.250000000000001e-6 against 6.250000000000003e-6 for τ⁴).
        let tau3 = tau.powf(3.0);
        let tau4 = tau.powf(4.0);
        let c4 = (v0 + a0 * tau / 2.0) / (2.0 * tau3);
        let c3 = -(a0 + 12.0 * c4 * tau * tau) / (6.0 * tau);
        let rest_m = d0 + v0 * tau + a0 * tau * tau / 2.0 + c3 * tau3 + c4 * tau4;
        Self { at_s, ramp_s, d0, v0, a0, c3, c4, rest_m }
    }

    fn state(&self, t: f64) -> BaseState {
        let s = (t - self.at_s).min(self.ramp_s);
        if s >= self.ramp_s {
            return BaseState { displacement_m: self.rest_m, ..BaseState::default() };
        }
        let (c3, c4) = (self.c3, self.c4);
        BaseState {
            displacement_m: self.d0 + s * (self.v0 + s * (self.a0 / 2.0 + s * (c3 + s * c4))),
            velocity_m_s: self.v0 + s * (self.a0 + s * (3.0 * c3 + s * 4.0 * c4)),
            acceleration_m_s2: self.a0 + s * (6.0 * c3 + s * 12.0 * c4),
        }
    }
}

/// Grid steps between two exact evaluations of the rotating sine: each
/// rotation adds at most about two ulps of error, so 256 steps stay below
/// 1e-13 of the amplitude (tested over 10⁷ steps to stay within 1e-12).
const REANCHOR_STEPS: u64 = 256;

/// `sin 2π f i h` and `cos 2π f i h` with the phase reduced to one cycle in
/// double-double arithmetic, so accurate to about 1e-16 at any `i`.
fn grid_sin_cos(frequency_hz: f64, i: u64, h: f64) -> (f64, f64) {
    let n = i as f64;
    let t = n * h;
    let t_lo = n.mul_add(h, -t);
    let c = frequency_hz * t;
    let c_lo = frequency_hz.mul_add(t, -c) + frequency_hz * t_lo;
    let cycles = (c - c.floor()) + c_lo;
    (std::f64::consts::TAU * cycles).sin_cos()
}

/// The sine on a grid `t = i·h` walked forwards: a rotation by `2π f h` per
/// step instead of a `sin_cos` per call, re-anchored every [`REANCHOR_STEPS`].
#[derive(Debug, Clone, Copy, Default)]
struct Rotor {
    h: f64,
    i: u64,
    sin: f64,
    cos: f64,
    step_sin: f64,
    step_cos: f64,
    /// Steps left before the next exact evaluation.
    left: u64,
}

impl Rotor {
    #[inline]
    fn at(&mut self, frequency_hz: f64, i: u64, h: f64) -> (f64, f64) {
        let ahead = i.wrapping_sub(self.i);
        // `ahead` wraps to a huge number when i < self.i.
        if self.h != h || ahead > self.left.min(4) {
            if self.h != h {
                (self.step_sin, self.step_cos) = grid_sin_cos(frequency_hz, 1, h);
                self.h = h;
            }
            (self.sin, self.cos) = grid_sin_cos(frequency_hz, i, h);
            self.i = i;
            self.left = REANCHOR_STEPS;
        } else {
            for _ in 0..ahead {
                let (s, c) = (self.sin, self.cos);
                self.sin = s * self.step_cos + c * self.step_sin;
                self.cos = c * self.step_cos - s * self.step_sin;
            }
            self.i = i;
            self.left -= ahead;
        }
        (self.sin, self.cos)
    }

    /// `at(i + 1)` and `at(i + 2)` when both are plain rotations from `i`
    /// (the rotor is at `i` on this grid with two steps left before its
    /// next anchor): the same two rotations, without the general path's
    /// checks and loop. `None` when `at` would do anything else.
    #[inline]
    fn two_steps_from(&mut self, i: u64, h: f64) -> Option<((f64, f64), (f64, f64))> {
        if self.i != i || self.h != h || self.left < 2 {
            return None;
        }
        let (s, c) = (self.sin, self.cos);
        let (s1, c1) = (s * self.step_cos + c * self.step_sin, c * self.step_cos - s * self.step_sin);
        let (s2, c2) = (s1 * self.step_cos + c1 * self.step_sin, c1 * self.step_cos - s1 * self.step_sin);
        (self.sin, self.cos) = (s2, c2);
        self.i = i + 2;
        self.left -= 2;
        Some(((s1, c1), (s2, c2)))
    }
}

/// `A sin(2π f t)`, forever or until its stop.
#[derive(Debug, Clone, Copy)]
pub struct Sine {
    frequency_hz: f64,
    amplitude_m: f64,
    omega: f64,
    /// `A·ω` and `−A·ω²`, the factors of the velocity and the acceleration
    /// (rounded as the products `A·ω·c` and `−A·ω·ω·s` round from the left).
    a_omega: f64,
    neg_a_omega2: f64,
    stop: Option<StopRamp>,
    /// The grid evaluation's state (a cache: not part of the value).
    rotor: Rotor,
}

impl PartialEq for Sine {
    fn eq(&self, other: &Self) -> bool {
        (self.frequency_hz, self.amplitude_m, self.omega, self.stop)
            == (other.frequency_hz, other.amplitude_m, other.omega, other.stop)
    }
}

impl Sine {
    pub fn new(frequency_hz: f64, amplitude_m: f64) -> Result<Self, ExcitationError> {
        check("frequency_hz", frequency_hz, frequency_hz > 0.0, "must be > 0")?;
        check("amplitude_m", amplitude_m, true, "must be finite")?;
        let omega = std::f64::consts::TAU * frequency_hz;
        Ok(Self {
            frequency_hz,
            amplitude_m,
            omega,
            a_omega: amplitude_m * omega,
            neg_a_omega2: -amplitude_m * omega * omega,
            stop: None,
            rotor: Rotor::default(),
        })
    }

    /// The same sine, brought to rest over `[stop_s, stop_s + ramp_s]` (see the
    /// module doc). `ramp_s` must be > 0; [`DEFAULT_STOP_RAMP_S`] is a sensible one.
    pub fn stopping_at(self, stop_s: f64, ramp_s: f64) -> Result<Self, ExcitationError> {
        check("stop_s", stop_s, stop_s >= 0.0, "must be ≥ 0")?;
        check("ramp_s", ramp_s, ramp_s > 0.0, "must be > 0 (stop the motion on the bench for a dead stop)")?;
        let at = self.sine_state(stop_s);
        Ok(Self { stop: Some(StopRamp::new(stop_s, ramp_s, at)), ..self })
    }

    fn sine_state(&self, t: f64) -> BaseState {
        let (s, c) = (self.omega * t).sin_cos();
        self.state_from(s, c)
    }

    #[inline]
    fn state_from(&self, s: f64, c: f64) -> BaseState {
        BaseState {
            displacement_m: self.amplitude_m * s,
            velocity_m_s: self.a_omega * c,
            acceleration_m_s2: self.neg_a_omega2 * s,
        }
    }

    pub fn frequency_hz(&self) -> f64 {
        self.frequency_hz
    }

    pub fn amplitude_m(&self) -> f64 {
        self.amplitude_m
    }

    /// [`BaseMotion::period_on_grid`] off its common path (re-anchoring the
    /// rotor, or past the stop), out of line so that path stays short.
    #[cold]
    #[inline(never)]
    fn period_on_grid_otherwise(&mut self, j: u64, h: f64, rotating: bool) -> (BaseState, BaseState) {
        if rotating {
            let (s, c) = self.rotor.at(self.frequency_hz, 2 * j + 1, h);
            let mid = self.state_from(s, c);
            let (s, c) = self.rotor.at(self.frequency_hz, 2 * j + 2, h);
            (mid, self.state_from(s, c))
        } else {
            (self.state_on_grid(2 * j + 1, h), self.state_on_grid(2 * j + 2, h))
        }
    }

    /// The instant of the latest grid evaluation, `i·h` (`None` before the
    /// first): the grid is walked forwards, so nothing later was evaluated.
    fn latest_on_grid_s(&self) -> Option<f64> {
        (self.rotor.h != 0.0).then_some(self.rotor.i as f64 * self.rotor.h)
    }

    /// When the drive stops (start of the ramp), s.
    pub fn stop_s(&self) -> Option<f64> {
        self.stop.map(|s| s.at_s)
    }

    /// Where the base comes to rest after the stop, m.
    pub fn rest_position_m(&self) -> Option<f64> {
        self.stop.map(|s| s.rest_m)
    }
}

impl BaseMotion for Sine {
    #[inline]
    fn state(&self, t: f64) -> BaseState {
        match &self.stop {
            Some(stop) if t >= stop.at_s => stop.state(t),
            _ => self.sine_state(t),
        }
    }

    fn duration_s(&self) -> Option<f64> {
        self.stop.map(|s| s.at_s + s.ramp_s)
    }

    /// The sine by rotation ([`Rotor`]); the stop ramp as `state`.
    fn period_on_grid(&mut self, j: u64, h: f64) -> (BaseState, BaseState) {
        // Both instants before the stop (the later one decides): rotations.
        let rotating = match &self.stop {
            None => true,
            Some(stop) => ((2 * j + 2) as f64 * h) < stop.at_s,
        };
        if rotating {
            if let Some(((s1, c1), (s2, c2))) = self.rotor.two_steps_from(2 * j, h) {
                return (self.state_from(s1, c1), self.state_from(s2, c2));
            }
        }
        self.period_on_grid_otherwise(j, h, rotating)
    }

    /// A sine without a stop, brought to rest at `stop_s`: `stopping_at` on
    /// a copy, rotor included. Before its stop a stopped sine makes exactly
    /// the evaluations of the unstopped one (a period rotates while its later
    /// instant `(2j + 2)·h` is before the stop), so as long as the latest
    /// one, `i·h`, is before `stop_s`, the copy is bit for bit the sine that
    /// had been stopping at `stop_s` from the start. A sine that already has
    /// a stop is refused: it may have started its ramp, which leaves no trace
    /// in the rotor.
    fn restopped(&self, stop_s: f64, ramp_s: f64) -> Option<Box<dyn BaseMotion>> {
        if self.stop.is_some() || self.latest_on_grid_s().is_some_and(|t| t >= stop_s) {
            return None;
        }
        let stopped = (*self).stopping_at(stop_s, ramp_s).ok()?;
        Some(Box::new(stopped))
    }

    fn state_on_grid(&mut self, i: u64, h: f64) -> BaseState {
        if let Some(stop) = &self.stop {
            let t = i as f64 * h;
            if t >= stop.at_s {
                return stop.state(t);
            }
        }
        let (s, c) = self.rotor.at(self.frequency_hz, i, h);
        self.state_from(s, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::test_util::assert_consistent;

    #[test]
    fn sine_derivatives_are_consistent() {
        let s = Sine::new(3.59, 0.002).unwrap();
        let w = s.omega;
        for t in [0.0, 0.1, 0.37, 2.0] {
            assert_consistent(&s, t, 1e-5, 0.002 * w, 0.002 * w * w, 1e-6);
        }
        // Hand value: 2π·0.359 = 2.2556635252774715 rad.
        assert!((s.state(0.1).displacement_m - 0.002 * (2.255_663_525_277_471_5_f64).sin()).abs() < 1e-15);
    }

    #[test]
    fn stop_ramp_reaches_rest_smoothly() {
        let f = 3.59;
        let s = Sine::new(f, 0.002).unwrap().stopping_at(1.0, 0.05).unwrap();
        let w = s.omega;
        let before = s.sine_state(1.0);
        // Continuous displacement, velocity and acceleration at the stop.
        let at = s.state(1.0);
        assert!((at.displacement_m - before.displacement_m).abs() < 1e-15);
        assert!((at.velocity_m_s - before.velocity_m_s).abs() < 1e-15);
        assert!((at.acceleration_m_s2 - before.acceleration_m_s2).abs() < 1e-12);
        // At rest at the end of the ramp: the polynomial's own v and a vanish there.
        let end = s.stop.unwrap().state(1.05 - 1e-12);
        assert!(end.velocity_m_s.abs() < 1e-9 && end.acceleration_m_s2.abs() < 1e-6, "{end:?}");
        let after = s.state(1.2);
        assert_eq!(after.velocity_m_s, 0.0);
        assert!((after.displacement_m - s.rest_position_m().unwrap()).abs() < 1e-15);
        assert_eq!(s.duration_s(), Some(1.05));
        for t in [1.01, 1.025, 1.04] {
            assert_consistent(&s, t, 1e-6, 0.002 * w, 0.002 * w * w, 1e-5);
        }
    }

    #[test]
    fn stop_ramp_hand_case() {
        // Stop at t = 0 (d0 = 0, v0 = Aω, a0 = 0) with τ: c4 = v0/(2τ³), c3 = −v0/τ²,
        // rest = v0 τ − v0 τ + v0 τ/2 = v0 τ/2.
        let s = Sine::new(1.0, 0.01).unwrap().stopping_at(0.0, 0.1).unwrap();
        let v0 = 0.01 * std::f64::consts::TAU;
        assert!((s.rest_position_m().unwrap() - v0 * 0.1 / 2.0).abs() < 1e-15);
        // Halfway: d = v0 s − v0 s³/τ² + v0 s⁴/(2τ³) at s = τ/2: v0 τ (1/2 − 1/8 + 1/32) = 0.40625 v0 τ.
        assert!((s.state(0.05).displacement_m - 0.40625 * v0 * 0.1).abs() < 1e-15);
    }

    #[test]
    fn rotation_stays_within_1e_12_over_ten_million_steps() {
        // 3.5 Hz on a grid of 2⁻¹¹ s (the half-periods of a 1024 Hz loop):
        // f·i·h = 7i/4096 cycles exactly, so the reference phase is an integer
        // reduction, independent of the code under test. 10⁷ steps = 4883 s.
        let mut s = Sine::new(3.5, 0.002).expect("valid");
        let h = 1.0 / 2048.0;
        let (a, w) = (0.002, std::f64::consts::TAU * 3.5);
        let mut worst: f64 = 0.0;
        for i in 0..10_000_000u64 {
            let st = s.state_on_grid(i, h);
            let phase = std::f64::consts::TAU * ((7 * i) % 4096) as f64 / 4096.0;
            let (rs, rc) = phase.sin_cos();
            worst = worst
                .max((st.displacement_m / a - rs).abs())
                .max((st.velocity_m_s / (a * w) - rc).abs())
                .max((st.acceleration_m_s2 / (a * w * w) + rs).abs());
        }
        assert!(worst < 1e-12, "worst relative error {worst:e}");
    }

    #[test]
    fn rotation_matches_the_closed_form_on_a_loop_grid() {
        // 3.59 Hz at the mid-periods and samples of a 1500 Hz loop for 100 s:
        // there sin_cos(ω t) itself is good to ω t ε ≈ 2255 · 1.1e-16 = 2.5e-13.
        let mut grid = Sine::new(3.59, 0.002).expect("valid");
        let closed = grid;
        let h = 0.5 / 1500.0;
        let mut worst: f64 = 0.0;
        for i in (0..300_000u64).chain([7, 8, 9, 400_000, 1]) {
            let (g, c) = (grid.state_on_grid(i, h), closed.state(i as f64 * h));
            worst = worst.max((g.displacement_m - c.displacement_m).abs() / 0.002);
        }
        assert!(worst < 1e-12, "{worst:e}");
        // The stop ramp is the same function on the grid.
        let mut stopping = Sine::new(3.59, 0.002).expect("valid").stopping_at(1.0, 0.05).expect("valid");
        let i = (1.02 / h) as u64;
        assert_eq!(stopping.state_on_grid(i, h), stopping.state(i as f64 * h));
    }

    #[test]
    fn a_period_on_the_grid_is_its_two_grid_states_bit_for_bit() {
        // 1500 Hz periods through a stop at 1 s and its 50 ms ramp, and a sine without a stop.
        let h = 0.5 / 1500.0;
        for sine in [
            Sine::new(3.59, 7.04e-5).expect("valid"),
            Sine::new(3.59, 7.04e-5).expect("valid").stopping_at(1.0, 0.05).expect("valid"),
        ] {
            let (mut by_period, mut by_state) = (sine, sine);
            for j in 0..2000 {
                let pair = by_period.period_on_grid(j, h);
                let single = (by_state.state_on_grid(2 * j + 1, h), by_state.state_on_grid(2 * j + 2, h));
                assert_eq!(pair, single, "period {j}");
            }
        }
    }

    #[test]
    fn a_restopped_sine_is_the_sine_stopped_from_the_start() {
        // 1500 Hz periods: the stop at 1 s is the grid instant 3000 of T/2.
        let h = 0.5 / 1500.0;
        let sine = Sine::new(3.59, 7.04e-5).expect("valid");
        let mut stopped = sine.stopping_at(1.0, 0.05).expect("valid");
        let mut unstopped = sine;
        assert!(unstopped.restopped(1.0, 0.05).is_some(), "nothing evaluated yet");
        // Periods 0..1499 end at instants 2..=3000: the last one at the stop.
        for j in 0..1499 {
            assert_eq!(stopped.period_on_grid(j, h), unstopped.period_on_grid(j, h));
        }
        let mut copy = unstopped.restopped(1.0, 0.05).expect("latest instant 2998·h, before 1 s");
        assert_eq!(copy.duration_s(), Some(1.05));
        for j in 1499..1700 {
            assert_eq!(copy.period_on_grid(j, h), stopped.period_on_grid(j, h), "period {j}");
        }
        assert_eq!(copy.end_velocity_m_s(), stopped.end_velocity_m_s());
        // Once an instant at the stop was evaluated, it is too late; a
        // stopped sine is refused whatever the stop.
        unstopped.period_on_grid(1499, h);
        assert!(unstopped.restopped(1.0, 0.05).is_none());
        assert!(unstopped.restopped(1.0 + 1e-9, 0.05).is_some());
        assert!(stopped.restopped(2.0, 0.05).is_none());
        assert!(unstopped.restopped(2.0, 0.0).is_none(), "a bad ramp");
    }

    #[test]
    fn invalid_stop_is_rejected() {
        assert!(Sine::new(1.0, 0.01).unwrap().stopping_at(1.0, 0.0).is_err());
        assert!(Sine::new(0.0, 0.01).is_err());
    }
}
