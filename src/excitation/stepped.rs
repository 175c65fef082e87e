//! Stepped sine for measured FRFs (paper Figs 8, 9: 1.5–6.75 Hz).
//!
//! `steps` frequencies spaced linearly from `start_hz` to `stop_hz`, each held
//! for `dwell_s`; the first `settle_s` of each dwell is for the transient and
//! is to be discarded by the measurement ([`SteppedSine::step_at`] says which
//! part `t` is in). Amplitude: constant displacement `Y`, or constant
//! acceleration `a` with `Y_i = a/ω_i²`.
//!
//! The phase is continuous across steps. So that the base stays smooth
//! (continuous displacement, velocity and acceleration, which the simulated
//! bench needs), frequency and amplitude move from the previous step's values
//! to the new ones with the quintic smootherstep `S(s) = 6s⁵ − 15s⁴ + 10s³`
//! over the first `blend_s = min(settle_s/2, 1 s)` of each dwell, inside the
//! discarded part. The acceleration `Y''sin θ + 2Y'ω cos θ + Yω' cos θ − Yω² sin θ`
//! holds `Y''`, so its blend needs `S''` to vanish at both edges: with the
//! cubic smoothstep `3s² − 2s³` (`S'' = ±6` there) the constant-acceleration
//! mode's acceleration would jump by `6·ΔY/b²·sin θ` at each edge. The phase
//! through the blend is `θ₀ + ω_prev τ + Δω·b·∫₀^s S` with `∫₀^s S = s⁶ − 3s⁵ + 2.5s⁴`.
//! With `settle_s = 0` there is no blend and the velocity jumps at each step.
//! [`SteppedSine::single_from_rest`] (the steps an adaptive sweep inserts)
//! blends its one step in the same way from amplitude 0, so it starts at rest.
//! After the last dwell the base holds its final displacement at rest (the
//! simulated bench stops it there with the velocity-jump impulse).

use crate::bench::{BaseMotion, BaseState};

use super::{check, ExcitationError};

const MAX_BLEND_S: f64 = 1.0;

/// How the amplitude is held across the frequencies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SteppedAmplitude {
    /// Base displacement amplitude, m.
    Displacement(f64),
    /// Base acceleration amplitude, m/s².
    Acceleration(f64),
}

impl SteppedAmplitude {
    /// A profile's `stepped_sine` amplitude: its `constant_acceleration_m_s2`
    /// when given, else its `amplitude_m`.
    pub fn of(amplitude_m: f64, constant_acceleration_m_s2: Option<f64>) -> Self {
        match constant_acceleration_m_s2 {
            Some(a) => SteppedAmplitude::Acceleration(a),
            None => SteppedAmplitude::Displacement(amplitude_m),
        }
    }
}

/// Where `t` falls in the schedule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// 0-based step index.
    pub index: usize,
    pub frequency_hz: f64,
    /// Displacement amplitude of this step, m.
    pub amplitude_m: f64,
    /// Dwell start and end, s (motion time).
    pub start_s: f64,
    pub end_s: f64,
    /// `t` is in the first `settle_s` of the dwell (discard it).
    pub settling: bool,
}

#[derive(Debug, Clone)]
pub struct SteppedSine {
    frequencies_hz: Vec<f64>,
    omegas: Vec<f64>,
    amplitudes_m: Vec<f64>,
    /// Phase at the start of each dwell, rad.
    phase_start: Vec<f64>,
    dwell_s: f64,
    settle_s: f64,
    blend_s: f64,
    final_m: f64,
    /// The first step's amplitude blends in from 0 (the base starts at rest).
    from_rest: bool,
}

/// The quintic smootherstep `S = 6s⁵ − 15s⁴ + 10s³` and its first two
/// derivatives with respect to `s`: `S' = 30s²(1 − s)²`,
/// `S'' = 60s(1 − s)(1 − 2s)`. Both vanish at 0 and 1.
fn smoothstep(s: f64) -> (f64, f64, f64) {
    let r = 1.0 - s;
    (s * s * s * (10.0 + s * (6.0 * s - 15.0)), 30.0 * s * s * r * r, 60.0 * s * r * (1.0 - 2.0 * s))
}

/// `∫₀^s S = s⁶ − 3s⁵ + 2.5s⁴` (1/2 at `s = 1`).
fn smoothstep_integral(s: f64) -> f64 {
    s.powi(4) * (2.5 + s * (s - 3.0))
}

impl SteppedSine {
    pub fn new(
        start_hz: f64,
        stop_hz: f64,
        steps: usize,
        dwell_s: f64,
        settle_s: f64,
        amplitude: SteppedAmplitude,
    ) -> Result<Self, ExcitationError> {
        check("start_hz", start_hz, start_hz > 0.0, "must be > 0")?;
        check("stop_hz", stop_hz, stop_hz > 0.0, "must be > 0")?;
        check("steps", steps as f64, steps >= 1, "must be ≥ 1")?;
        check("dwell_s", dwell_s, dwell_s > 0.0, "must be > 0")?;
        check(
            "settle_s",
            settle_s,
            (0.0..dwell_s).contains(&settle_s),
            "must be ≥ 0 and shorter than dwell_s",
        )?;
        let frequencies_hz: Vec<f64> = if steps == 1 {
            vec![start_hz]
        } else {
            let df = (stop_hz - start_hz) / (steps - 1) as f64;
            (0..steps).map(|i| start_hz + df * i as f64).collect()
        };
        let omegas: Vec<f64> = frequencies_hz.iter().map(|f| std::f64::consts::TAU * f).collect();
        let amplitudes_m: Vec<f64> = match amplitude {
            SteppedAmplitude::Displacement(y) => {
                check("amplitude_m", y, true, "must be finite")?;
                vec![y; steps]
            }
            SteppedAmplitude::Acceleration(a) => {
                check("constant_acceleration_m_s2", a, true, "must be finite")?;
                omegas.iter().map(|w| a / (w * w)).collect()
            }
        };
        let blend_s = (settle_s / 2.0).min(MAX_BLEND_S);
        let mut phase_start = Vec::with_capacity(steps);
        let mut phase = 0.0;
        for i in 0..steps {
            phase_start.push(phase);
            let w_prev = if i == 0 { omegas[0] } else { omegas[i - 1] };
            // ∫ over the blend of w_prev + Δω S(s) is b (w_prev + w_i)/2 (∫S = 1/2).
            phase += blend_s * (w_prev + omegas[i]) / 2.0 + omegas[i] * (dwell_s - blend_s);
        }
        let mut me = Self {
            frequencies_hz,
            omegas,
            amplitudes_m,
            phase_start,
            dwell_s,
            settle_s,
            blend_s,
            final_m: 0.0,
            from_rest: false,
        };
        me.final_m = me.running_state(steps - 1, dwell_s).displacement_m;
        Ok(me)
    }

    /// One step at `frequency_hz` whose amplitude blends in from 0 over the
    /// first `min(settle_s/2, 1 s)`: displacement, velocity and acceleration
    /// start at 0, so the motion can follow a base at rest. `settle_s` must
    /// be > 0 (else it would start with a velocity jump).
    pub fn single_from_rest(
        frequency_hz: f64,
        dwell_s: f64,
        settle_s: f64,
        amplitude: SteppedAmplitude,
    ) -> Result<Self, ExcitationError> {
        check("settle_s", settle_s, settle_s > 0.0, "must be > 0 to start from rest")?;
        let mut me = Self::new(frequency_hz, frequency_hz, 1, dwell_s, settle_s, amplitude)?;
        me.from_rest = true;
        me.final_m = me.running_state(0, dwell_s).displacement_m;
        Ok(me)
    }

    /// State `tau` seconds into dwell `i` (0 ≤ tau ≤ dwell).
    fn running_state(&self, i: usize, tau: f64) -> BaseState {
        let (w, y) = (self.omegas[i], self.amplitudes_m[i]);
        let (w_prev, y_prev) = match i {
            0 if self.from_rest => (w, 0.0),
            0 => (w, y),
            _ => (self.omegas[i - 1], self.amplitudes_m[i - 1]),
        };
        let b = self.blend_s;
        // θ, θ' = ω, θ'' and Y, Y', Y''.
        let (theta, om, om_dot, amp, amp_dot, amp_ddot) = if tau < b {
            let s = tau / b;
            let (sm, sm1, sm2) = smoothstep(s);
            let (dw, dy) = (w - w_prev, y - y_prev);
            let theta = self.phase_start[i] + w_prev * tau + dw * b * smoothstep_integral(s);
            (theta, w_prev + dw * sm, dw * sm1 / b, y_prev + dy * sm, dy * sm1 / b, dy * sm2 / (b * b))
        } else {
            let theta = self.phase_start[i] + b * (w_prev + w) / 2.0 + w * (tau - b);
            (theta, w, 0.0, y, 0.0, 0.0)
        };
        let (sn, cs) = theta.sin_cos();
        BaseState {
            displacement_m: amp * sn,
            velocity_m_s: amp_dot * sn + amp * om * cs,
            acceleration_m_s2: amp_ddot * sn + 2.0 * amp_dot * om * cs + amp * om_dot * cs
                - amp * om * om * sn,
        }
    }

    /// The step active at `t`, or `None` before 0 and from the end on.
    pub fn step_at(&self, t: f64) -> Option<StepInfo> {
        if t.is_nan() || t < 0.0 {
            return None;
        }
        let index = (t / self.dwell_s).floor() as usize;
        if index >= self.frequencies_hz.len() {
            return None;
        }
        let start_s = index as f64 * self.dwell_s;
        Some(StepInfo {
            index,
            frequency_hz: self.frequencies_hz[index],
            amplitude_m: self.amplitudes_m[index],
            start_s,
            end_s: start_s + self.dwell_s,
            settling: t - start_s < self.settle_s,
        })
    }

    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// Displacement amplitude per step, m.
    pub fn amplitudes_m(&self) -> &[f64] {
        &self.amplitudes_m
    }

    pub fn steps(&self) -> usize {
        self.frequencies_hz.len()
    }

    pub fn dwell_s(&self) -> f64 {
        self.dwell_s
    }

    pub fn settle_s(&self) -> f64 {
        self.settle_s
    }

    pub fn blend_s(&self) -> f64 {
        self.blend_s
    }
}

impl BaseMotion for SteppedSine {
    fn state(&self, t: f64) -> BaseState {
        let t = t.max(0.0);
        let index = (t / self.dwell_s).floor() as usize;
        if index >= self.steps() {
            return BaseState { displacement_m: self.final_m, ..BaseState::default() };
        }
        self.running_state(index, t - index as f64 * self.dwell_s)
    }

    fn duration_s(&self) -> Option<f64> {
        Some(self.steps() as f64 * self.dwell_s)
    }

    /// The last step's velocity at the end of its dwell (the hold state reports 0).
    fn end_velocity_m_s(&self) -> Option<f64> {
        Some(self.running_state(self.steps() - 1, self.dwell_s).velocity_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::test_util::assert_consistent;

    #[test]
    fn a_profiles_amplitude_is_its_acceleration_when_given() {
        assert_eq!(SteppedAmplitude::of(7e-5, None), SteppedAmplitude::Displacement(7e-5));
        assert_eq!(SteppedAmplitude::of(7e-5, Some(2.5)), SteppedAmplitude::Acceleration(2.5));
    }

    #[test]
    fn schedule_hand_numbers() {
        // 1.5..6.75 Hz in 8 steps: Δf = 5.25/7 = 0.75 Hz.
        let s = SteppedSine::new(1.5, 6.75, 8, 10.0, 4.0, SteppedAmplitude::Displacement(0.001)).unwrap();
        assert_eq!(s.steps(), 8);
        assert!((s.frequencies_hz()[3] - 3.75).abs() < 1e-12);
        let st = s.step_at(35.0).unwrap();
        assert_eq!(st.index, 3);
        assert!(!st.settling);
        assert!((st.frequency_hz - 3.75).abs() < 1e-12);
        assert!(s.step_at(33.0).unwrap().settling);
        assert!(s.step_at(80.0).is_none());
        assert_eq!(s.duration_s(), Some(80.0));
        assert_eq!(s.blend_s(), 1.0);
    }

    #[test]
    fn constant_acceleration_amplitudes() {
        let a = 0.0015 * (std::f64::consts::TAU * 3.59_f64).powi(2);
        let s = SteppedSine::new(1.5, 6.75, 8, 10.0, 4.0, SteppedAmplitude::Acceleration(a)).unwrap();
        // At 3.75 Hz: Y = a/(2π·3.75)² = 0.0015·(3.59/3.75)² = 0.0015·0.916485 m.
        assert!((s.amplitudes_m()[3] - 0.0015 * (3.59_f64 / 3.75).powi(2)).abs() < 1e-15);
        // After the blend the acceleration amplitude is a: at the displacement peak a = −a_amp.
        let st = s.step_at(35.0).unwrap();
        let peak =
            (0..20_000).map(|k| s.state(35.0 + k as f64 * 1e-4).acceleration_m_s2.abs()).fold(0.0, f64::max);
        assert!((peak / a - 1.0).abs() < 1e-6, "{peak} vs {a} in step {}", st.index);
    }

    #[test]
    fn smooth_across_steps() {
        // Dwell 3.1 s, so that the blends' edges do not fall on whole cycles
        // (at 2 Hz the first boundary is at θ = 2π·2·3.1 = 12.4π, sin θ = 0.951;
        // the first blend ends at θ = 12.4π + 0.5·(4π + 6π)/2 = 14.9π,
        // sin θ = 0.309). A blend whose S'' jumps at its edges would make the
        // acceleration jump there by 6·ΔY/b²·sin θ: at 3.1 s with
        // ΔY = 1/(6π)² − 1/(4π)² = −3.518e-3 m and b = 0.5 s, by −0.080 m/s².
        let s = SteppedSine::new(2.0, 5.0, 4, 3.1, 1.0, SteppedAmplitude::Acceleration(1.0)).unwrap();
        assert_eq!(s.blend_s(), 0.5);
        let w = std::f64::consts::TAU * 5.0;
        let y = 1.0 / (std::f64::consts::TAU * 2.0_f64).powi(2);
        for t in [0.5, 3.099, 3.1001, 3.2, 3.5999, 6.3, 7.0, 9.5] {
            assert_consistent(&s, t, 1e-6, y * w, 1.0, 1e-5);
        }
        // Continuity at the step boundaries and the blends' ends, to first order in the gap.
        for edge in [3.1, 3.6, 6.2, 6.7, 9.3, 9.8] {
            let (l, r) = (s.state(edge - 1e-9), s.state(edge + 1e-9));
            assert!((l.displacement_m - r.displacement_m).abs() < 1e-9, "d at {edge}");
            assert!((l.velocity_m_s - r.velocity_m_s).abs() < 1e-7, "v at {edge}");
            assert!(
                (l.acceleration_m_s2 - r.acceleration_m_s2).abs() < 1e-6,
                "a at {edge}: {} vs {}",
                l.acceleration_m_s2,
                r.acceleration_m_s2
            );
        }
        // After the end: at rest where it stopped.
        assert_eq!(s.state(20.0).velocity_m_s, 0.0);
        assert_eq!(s.state(20.0).displacement_m, s.state(12.4).displacement_m);
        assert_eq!(s.end_velocity_m_s(), Some(s.running_state(3, 3.1).velocity_m_s));
    }

    #[test]
    fn smootherstep_hand_numbers() {
        // S = 6s⁵ − 15s⁴ + 10s³, S' = 30s²(1 − s)², S'' = 60s(1 − s)(1 − 2s).
        assert_eq!(smoothstep(0.0), (0.0, 0.0, 0.0));
        assert_eq!(smoothstep(1.0), (1.0, 0.0, 0.0));
        // s = 1/2: 6/32 − 15/16 + 10/8 = 0.5; 30·(1/4)·(1/4) = 1.875; S'' = 0.
        let (v, d1, d2) = smoothstep(0.5);
        assert!((v - 0.5).abs() < 1e-15 && (d1 - 1.875).abs() < 1e-15 && d2.abs() < 1e-15);
        // s = 1/4: 6/1024 − 15/256 + 10/64 = 0.103515625; 30·(1/16)(9/16) = 1.0546875;
        // 60·(1/4)(3/4)(1/2) = 5.625.
        let (v, d1, d2) = smoothstep(0.25);
        assert!((v - 0.103_515_625).abs() < 1e-15);
        assert!((d1 - 1.054_687_5).abs() < 1e-15 && (d2 - 5.625).abs() < 1e-13);
        // ∫₀¹ S = 1 − 3 + 2.5 = 1/2, the blend's mean that sets the phase.
        assert!((smoothstep_integral(1.0) - 0.5).abs() < 1e-15);
        // ∫₀^¼ S by Simpson on 512 panels against s⁶ − 3s⁵ + 2.5s⁴
        // = 1/4096 − 3/1024 + 2.5/256 = 0.007080078125.
        let n = 512;
        let h = 0.25 / n as f64;
        let simpson: f64 = (0..=n)
            .map(|k| {
                let wgt = if k == 0 || k == n {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                wgt * smoothstep(k as f64 * h).0
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert!((smoothstep_integral(0.25) - 0.007_080_078_125).abs() < 1e-15);
        assert!((simpson - 0.007_080_078_125).abs() < 1e-12, "{simpson}");
    }

    #[test]
    fn a_step_from_rest_starts_at_rest_and_reaches_its_amplitude() {
        // 2 Hz, 1 mm, settle 4 s: blend 1 s. At t = 0 everything is 0. The
        // frequency does not change, so θ = 4π t throughout, and after the
        // blend the displacement is Y sin 4πt.
        let s = SteppedSine::single_from_rest(2.0, 10.0, 4.0, SteppedAmplitude::Displacement(1e-3)).unwrap();
        assert_eq!(s.state(0.0), BaseState::default());
        let t = 2.3;
        let expect = 1e-3 * (4.0 * std::f64::consts::PI * t).sin();
        assert!((s.state(t).displacement_m - expect).abs() < 1e-15);
        // Half way through the blend the amplitude is Y·S(1/2) = Y/2.
        let t = 0.5;
        let expect = 0.5e-3 * (4.0 * std::f64::consts::PI * t).sin();
        assert!((s.state(t).displacement_m - expect).abs() < 1e-15);
        let w = 4.0 * std::f64::consts::PI;
        for t in [0.01, 0.3, 0.99, 1.01, 5.0] {
            assert_consistent(&s, t, 1e-6, 1e-3 * w, 1e-3 * w * w, 1e-5);
        }
        assert!(SteppedSine::single_from_rest(2.0, 10.0, 0.0, SteppedAmplitude::Displacement(1e-3)).is_err());
        assert_eq!(s.end_velocity_m_s(), Some(s.running_state(0, 10.0).velocity_m_s));
    }

    #[test]
    fn a_single_step_ends_at_its_own_velocity() {
        // One step, no blend: Y sin(2π·2·t) up to 1.1 s. The end velocity is
        // Y·4π·cos(4.4π) = Y·4π·cos(0.4π) = Y·4π·0.30901699.
        let s = SteppedSine::new(2.0, 2.0, 1, 1.1, 0.0, SteppedAmplitude::Displacement(1e-3)).unwrap();
        let expect = 1e-3 * 4.0 * std::f64::consts::PI * 0.309_016_994_374_947_4;
        assert!((s.end_velocity_m_s().unwrap() - expect).abs() < 1e-15);
        assert_eq!(s.state(1.1).velocity_m_s, 0.0, "the hold state");
    }
}
