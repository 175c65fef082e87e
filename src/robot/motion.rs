//! The motions that excite the link (sections 3.3–3.4): a trapezoidal joint
//! move, circles of the flange in the world x–z plane (single or stepped over
//! frequency), and the helix used to validate the kinematic model.
//!
//! Circle (section 3.3): a sine along world x (the link's bending direction)
//! and a cosine along z (its stiff width), with the radius chosen per
//! frequency so the centripetal acceleration `(2πf)² r` is the same at every
//! frequency: `r(f) = r_ref (f_ref / f)²`, `r_ref = 1.5 mm` at `f_ref = 3.59 Hz`.
//! The circle passes through the mounting point at phase 0 (its centre is `r`
//! below it), so the offset from the mount is
//!
//! ```text
//! d(t) = w(t) · r · (sin ω(t − t₀), 0, cos ω(t − t₀) − 1)
//! ```
//!
//! The weight `w` starts the motion from rest: a quintic smoothstep over
//! [`BLEND_CYCLES`] periods, so position, velocity and acceleration are
//! continuous (a real arm cannot jump to the circle's speed, and a jump would
//! be an acceleration impulse the link model never sees). A stepped sweep
//! cross-fades each circle into the next over the same number of periods of
//! the new frequency, inside the new step's settling window when
//! `settle_s ≥ BLEND_CYCLES / f`; the flange never stops between steps.
//! Frequencies are spaced linearly from start to stop, both included.
//!
//! The motion also ends at rest: after the last window the last circle keeps
//! turning while `w` falls back to zero by the mirror image of its fade-in
//! (the same [`SweepStep::blend_s`]), so the flange comes back to the mounting
//! point with zero velocity and acceleration
//! ([`SweepSchedule::motion_end_s`]). The fade-out is appended, not cut out of
//! the last window: every window keeps its full circle, which the sustained
//! and sweep measurements rely on. Without it a circle stopped mid-period
//! would leave the base with a velocity jump to rest.
//!
//! The paper found the robot usable from 1.5 Hz to 6.75 Hz (section 3.1);
//! circles outside [`CIRCLE_FREQUENCY_RANGE_HZ`] are refused
//! ([`check_circle_frequency`]).

use std::f64::consts::TAU;

use nalgebra::{Translation3, Vector3};
use serde::Serialize;

use super::trajectory::CartesianPath;
use super::{Pose, RobotError};

/// Circle frequencies the robot can produce (section 3.1), Hz, both ends included.
pub const CIRCLE_FREQUENCY_RANGE_HZ: (f64, f64) = (1.5, 6.75);

/// Relative slack on [`CIRCLE_FREQUENCY_RANGE_HZ`], for the rounding of
/// linearly spaced sweep frequencies.
const FREQUENCY_SLACK: f64 = 1e-12;

/// Refuse a circle frequency outside [`CIRCLE_FREQUENCY_RANGE_HZ`].
pub fn check_circle_frequency(f_hz: f64) -> Result<(), RobotError> {
    let (lo, hi) = CIRCLE_FREQUENCY_RANGE_HZ;
    if f_hz.is_finite() && f_hz >= lo * (1.0 - FREQUENCY_SLACK) && f_hz <= hi * (1.0 + FREQUENCY_SLACK) {
        Ok(())
    } else {
        Err(RobotError::invalid(
            "circle frequency",
            format!("{f_hz} Hz is outside the robot's {lo}–{hi} Hz range (paper section 3.1)"),
        ))
    }
}

/// Periods over which a circle fades in (from rest or from the previous circle).
pub const BLEND_CYCLES: f64 = 2.0;

/// `r(f) = r_ref (f_ref / f)²`: the radius that keeps `(2πf)² r` equal to its
/// value at the reference.
pub fn circle_radius_m(frequency_hz: f64, radius_m_at_ref: f64, ref_frequency_hz: f64) -> f64 {
    radius_m_at_ref * (ref_frequency_hz / frequency_hz).powi(2)
}

/// Quintic smoothstep on [0, 1]: zero first and second derivatives at both ends.
pub fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

fn positive(what: &str, v: f64, unit: &str) -> Result<(), RobotError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(RobotError::invalid(what, format!("must be a positive number of {unit}, got {v}")))
    }
}

/// A joint turning `distance` with a trapezoidal velocity profile (triangular
/// when the distance is too short to reach the velocity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Trapezoid {
    /// Signed distance, rad.
    pub distance: f64,
    /// Peak speed actually reached, rad/s (≤ the commanded one).
    pub peak_velocity: f64,
    /// Acceleration, rad/s².
    pub acceleration: f64,
    /// Duration of the acceleration (and of the deceleration), s.
    pub accel_time_s: f64,
    /// Duration at constant speed, s.
    pub cruise_time_s: f64,
}

impl Trapezoid {
    pub fn new(distance: f64, velocity: f64, acceleration: f64) -> Result<Self, RobotError> {
        if !distance.is_finite() || distance == 0.0 {
            return Err(RobotError::invalid("joint move angle", format!("must be non-zero, got {distance}")));
        }
        positive("joint move velocity", velocity, "rad/s")?;
        positive("joint acceleration", acceleration, "rad/s²")?;
        let d = distance.abs();
        let (peak, cruise) = if d >= velocity * velocity / acceleration {
            (velocity, d / velocity - velocity / acceleration)
        } else {
            ((acceleration * d).sqrt(), 0.0)
        };
        Ok(Self {
            distance,
            peak_velocity: peak,
            acceleration,
            accel_time_s: peak / acceleration,
            cruise_time_s: cruise,
        })
    }

    pub fn duration_s(&self) -> f64 {
        2.0 * self.accel_time_s + self.cruise_time_s
    }

    /// True when the commanded velocity is never reached.
    pub fn is_triangular(&self) -> bool {
        self.cruise_time_s == 0.0
    }

    /// Angle travelled at `t`, rad (signed like `distance`).
    pub fn position(&self, t: f64) -> f64 {
        let (ta, tc, a, v) = (self.accel_time_s, self.cruise_time_s, self.acceleration, self.peak_velocity);
        let s = if t <= 0.0 {
            0.0
        } else if t < ta {
            0.5 * a * t * t
        } else if t < ta + tc {
            0.5 * a * ta * ta + v * (t - ta)
        } else if t < 2.0 * ta + tc {
            let r = 2.0 * ta + tc - t;
            self.distance.abs() - 0.5 * a * r * r
        } else {
            self.distance.abs()
        };
        s * self.distance.signum()
    }

    /// Angular velocity at `t`, rad/s (signed).
    pub fn velocity(&self, t: f64) -> f64 {
        let (ta, tc) = (self.accel_time_s, self.cruise_time_s);
        let v = if t <= 0.0 || t >= 2.0 * ta + tc {
            0.0
        } else if t < ta {
            self.acceleration * t
        } else if t < ta + tc {
            self.peak_velocity
        } else {
            self.acceleration * (2.0 * ta + tc - t)
        };
        v * self.distance.signum()
    }
}

/// One circle of a (possibly one-step) sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepStep {
    /// 0-based.
    pub index: usize,
    pub frequency_hz: f64,
    pub radius_m: f64,
    /// The step's window `[start_s, end_s)` after the motion started.
    pub start_s: f64,
    pub end_s: f64,
    /// End of the part of the window to discard before measuring.
    pub settle_end_s: f64,
    /// Cross-fade from the previous circle (or from rest) at the window start, s.
    pub blend_s: f64,
}

impl SweepStep {
    fn omega(&self) -> f64 {
        TAU * self.frequency_hz
    }

    /// This circle's own offset from the mounting point (weight 1).
    fn offset(&self, t: f64) -> Vector3<f64> {
        let (s, c) = (self.omega() * (t - self.start_s)).sin_cos();
        self.radius_m * Vector3::new(s, 0.0, c - 1.0)
    }

    /// Centripetal acceleration of the steady circle, m/s².
    pub fn centripetal_m_s2(&self) -> f64 {
        self.omega().powi(2) * self.radius_m
    }
}

/// Circles stepped over frequency, each held `dwell_s` (one step for a plain circle).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepSchedule {
    pub steps: Vec<SweepStep>,
}

impl SweepSchedule {
    /// `steps` frequencies spaced linearly from `start_hz` to `stop_hz`
    /// (both included), each `dwell_s` long.
    pub fn linear(
        start_hz: f64,
        stop_hz: f64,
        steps: usize,
        dwell_s: f64,
        settle_s: f64,
        radius_m_at_ref: f64,
        ref_frequency_hz: f64,
    ) -> Result<Self, RobotError> {
        if steps == 0 {
            return Err(RobotError::invalid("circle sweep steps", "needs at least one step"));
        }
        positive("circle sweep dwell_s", dwell_s, "seconds")?;
        positive("circle radius_m_at_ref", radius_m_at_ref, "metres")?;
        positive("circle ref_frequency_hz", ref_frequency_hz, "hertz")?;
        if !(settle_s.is_finite() && (0.0..dwell_s).contains(&settle_s)) {
            return Err(RobotError::invalid(
                "circle sweep settle_s",
                format!("must be in [0, dwell_s = {dwell_s}) s, got {settle_s}"),
            ));
        }
        let mut out = Vec::with_capacity(steps);
        for index in 0..steps {
            let f = if steps == 1 {
                start_hz
            } else {
                start_hz + (stop_hz - start_hz) * index as f64 / (steps - 1) as f64
            };
            check_circle_frequency(f)?;
            let start_s = index as f64 * dwell_s;
            out.push(SweepStep {
                index,
                frequency_hz: f,
                radius_m: circle_radius_m(f, radius_m_at_ref, ref_frequency_hz),
                start_s,
                end_s: start_s + dwell_s,
                settle_end_s: start_s + settle_s,
                blend_s: (BLEND_CYCLES / f).min(0.5 * dwell_s),
            });
        }
        Ok(Self { steps: out })
    }

    /// A single circle held for `duration_s`.
    pub fn single(
        frequency_hz: f64,
        radius_m_at_ref: f64,
        ref_frequency_hz: f64,
        duration_s: f64,
    ) -> Result<Self, RobotError> {
        Self::linear(frequency_hz, frequency_hz, 1, duration_s, 0.0, radius_m_at_ref, ref_frequency_hz)
    }

    /// End of the last step's window, s (where the fade-out starts).
    pub fn duration_s(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.end_s)
    }

    /// Length of the fade-out to rest after [`Self::duration_s`], s: the last
    /// step's fade-in length.
    pub fn fade_out_s(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.blend_s)
    }

    /// When the flange is back at the mounting point at rest, s.
    pub fn motion_end_s(&self) -> f64 {
        self.duration_s() + self.fade_out_s()
    }

    /// The step whose window contains `t` (None before 0 and after the end).
    pub fn step_at(&self, t: f64) -> Option<&SweepStep> {
        if t < 0.0 {
            return None;
        }
        self.steps.iter().find(|s| t >= s.start_s && t < s.end_s)
    }

    /// The frequency whose window contains `t`.
    pub fn frequency_at(&self, t: f64) -> Option<f64> {
        self.step_at(t).map(|s| s.frequency_hz)
    }

    /// Weight of step `k` at `t` (fade in at its start, fade out into the
    /// next, or to rest after the last window).
    fn weight(&self, k: usize, t: f64) -> f64 {
        let s = &self.steps[k];
        if t < s.start_s {
            return 0.0;
        }
        if t < s.end_s {
            return smoothstep((t - s.start_s) / s.blend_s);
        }
        match self.steps.get(k + 1) {
            Some(next) if t < next.start_s + next.blend_s => {
                1.0 - smoothstep((t - next.start_s) / next.blend_s)
            }
            None => 1.0 - smoothstep((t - s.end_s) / s.blend_s),
            Some(_) => 0.0,
        }
    }

    /// Offset of the flange from the mounting point in the world frame at `t`, m.
    pub fn offset(&self, t: f64) -> Vector3<f64> {
        self.offset_from(t, 0)
    }

    /// [`Self::offset`] summing from step `first` on: the same number when
    /// every step before `first` has weight 0 at `t` (the same terms added in
    /// the same order; the steps that start after `t` are not visited).
    fn offset_from(&self, t: f64, first: usize) -> Vector3<f64> {
        let mut d = Vector3::zeros();
        if t <= 0.0 {
            return d;
        }
        for k in first..self.steps.len() {
            if t < self.steps[k].start_s {
                break;
            }
            let w = self.weight(k, t);
            if w > 0.0 {
                d += w * self.steps[k].offset(t);
            }
        }
        d
    }

    /// From when on step `k` has weight 0 for good: after its window and the
    /// next step's fade-in (after its own fade-out for the last step).
    fn faded_s(&self, k: usize) -> f64 {
        let s = &self.steps[k];
        match self.steps.get(k + 1) {
            Some(next) => s.end_s.max(next.start_s + next.blend_s),
            None => s.end_s + s.blend_s,
        }
    }
}

/// [`SweepSchedule::offset`] at increasing times, visiting only the one or
/// two steps that move the flange then: the same numbers, bit for bit
/// (`offset_from`), at a cost that does not grow with the number of steps.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleWalk {
    schedule: SweepSchedule,
    /// Every step before this one has faded for good at the last time asked.
    first: usize,
    last_t: f64,
}

impl ScheduleWalk {
    pub fn new(schedule: SweepSchedule) -> Self {
        Self { schedule, first: 0, last_t: f64::NEG_INFINITY }
    }

    /// The offset at `t`; `t` at or after the previous call's is the cheap
    /// path, an earlier `t` starts again from the first step.
    pub fn offset(&mut self, t: f64) -> Vector3<f64> {
        if t < self.last_t {
            self.first = 0;
        }
        self.last_t = t;
        while self.first + 1 < self.schedule.steps.len() && t >= self.schedule.faded_s(self.first) {
            self.first += 1;
        }
        self.schedule.offset_from(t, self.first)
    }

    pub fn schedule(&self) -> &SweepSchedule {
        &self.schedule
    }
}

/// The flange following a [`SweepSchedule`] from the mounting pose, orientation held.
#[derive(Debug, Clone, PartialEq)]
pub struct CirclePath {
    pub mount: Pose,
    pub schedule: SweepSchedule,
}

impl CartesianPath for CirclePath {
    fn pose(&self, t: f64) -> Pose {
        let d = self.schedule.offset(t);
        Translation3::new(d.x, d.y, d.z) * self.mount
    }
    /// Including the fade-out to rest.
    fn duration_s(&self) -> f64 {
        self.schedule.motion_end_s()
    }
}

/// The validation helix of section 3.4: `turns` turns of `radius_m` about a
/// vertical axis, rising `rise_per_turn_m` per turn, orientation held. It
/// starts at rest at the mounting point and ends at rest `turns ·
/// rise_per_turn_m` above it (40 mm with the `avc-tui kinematics helix`
/// defaults, 2 turns of 20 mm); it is straight above the mounting point only
/// when `turns` is whole. The angle follows a
/// quintic smoothstep over `duration_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct HelixPath {
    pub mount: Pose,
    pub radius_m: f64,
    pub rise_per_turn_m: f64,
    pub turns: f64,
    pub duration_s: f64,
}

impl HelixPath {
    pub fn new(
        mount: Pose,
        radius_m: f64,
        rise_per_turn_m: f64,
        turns: f64,
        duration_s: f64,
    ) -> Result<Self, RobotError> {
        positive("helix radius", radius_m, "metres")?;
        positive("helix turns", turns, "turns")?;
        positive("helix duration", duration_s, "seconds")?;
        if !rise_per_turn_m.is_finite() {
            return Err(RobotError::invalid(
                "helix rise per turn",
                format!("must be finite, got {rise_per_turn_m}"),
            ));
        }
        Ok(Self { mount, radius_m, rise_per_turn_m, turns, duration_s })
    }

    /// Offset from the mounting point at `t`, m (the axis is `radius_m` along −x).
    pub fn offset(&self, t: f64) -> Vector3<f64> {
        let theta = TAU * self.turns * smoothstep(t / self.duration_s);
        let (s, c) = theta.sin_cos();
        Vector3::new(self.radius_m * (c - 1.0), self.radius_m * s, self.rise_per_turn_m * theta / TAU)
    }
}

impl CartesianPath for HelixPath {
    fn pose(&self, t: f64) -> Pose {
        let d = self.offset(t);
        Translation3::new(d.x, d.y, d.z) * self.mount
    }
    fn duration_s(&self) -> f64 {
        self.duration_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_law_keeps_centripetal_acceleration() {
        // (2π·3.59)²·0.0015 = (22.5566)²·0.0015 = 508.80·0.0015 = 0.76320 m/s².
        let a_ref = (TAU * 3.59f64).powi(2) * 0.0015;
        assert!((a_ref - 0.763_20).abs() < 1e-4);
        for f in [1.5, 2.0, 3.59, 5.0, 6.75] {
            let r = circle_radius_m(f, 0.0015, 3.59);
            assert!(((TAU * f).powi(2) * r - a_ref).abs() < 1e-12);
        }
        // By hand: 1.5 Hz → 0.0015·(3.59/1.5)² = 0.0015·5.72804 = 8.592 mm;
        // 6.75 Hz → 0.0015·(3.59/6.75)² = 0.0015·0.282868 = 0.4243 mm.
        assert!((circle_radius_m(1.5, 0.0015, 3.59) - 0.008_592_07).abs() < 1e-8);
        assert!((circle_radius_m(6.75, 0.0015, 3.59) - 0.000_424_30).abs() < 1e-8);
    }

    #[test]
    fn trapezoid_by_hand() {
        // 10° at 98°/s with 1000°/s²: ramps of 0.098 s covering 4.802° each,
        // 10 − 9.604 = 0.396° at cruise → 0.004041 s; total 0.200041 s.
        let p = Trapezoid::new(10f64.to_radians(), 98f64.to_radians(), 1000f64.to_radians()).expect("valid");
        assert!(!p.is_triangular());
        assert!((p.accel_time_s - 0.098).abs() < 1e-12);
        assert!((p.duration_s() - 0.200_040_816).abs() < 1e-9);
        assert!((p.position(p.duration_s()) - 10f64.to_radians()).abs() < 1e-15);
        assert!((p.position(0.05).to_degrees() - 0.5 * 1000.0 * 0.05 * 0.05).abs() < 1e-9);
        assert!((p.velocity(0.1).to_degrees() - 98.0).abs() < 1e-9);
        // 10° with 500°/s²: 98²/500 = 19.2° > 10°, so triangular with peak √(500·10) = 70.71°/s.
        let tri =
            Trapezoid::new(-10f64.to_radians(), 98f64.to_radians(), 500f64.to_radians()).expect("valid");
        assert!(tri.is_triangular());
        assert!((tri.peak_velocity.to_degrees() - 5000f64.sqrt()).abs() < 1e-9);
        assert!((tri.position(1.0) + 10f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn sweep_schedule_and_continuity() {
        let s = SweepSchedule::linear(1.5, 6.75, 4, 5.0, 2.0, 0.0015, 3.59).expect("valid");
        // Linear steps of (6.75 − 1.5)/3 = 1.75 Hz.
        let f: Vec<f64> = s.steps.iter().map(|x| x.frequency_hz).collect();
        assert!((f[1] - 3.25).abs() < 1e-12 && (f[3] - 6.75).abs() < 1e-12);
        assert_eq!(s.frequency_at(4.99), Some(1.5));
        assert_eq!(s.frequency_at(5.0), Some(3.25));
        assert_eq!(s.step_at(12.0).map(|x| x.settle_end_s), Some(12.0));
        assert_eq!(s.frequency_at(20.0), None);
        // The offset is continuous across the step boundaries and starts at rest.
        assert!(s.offset(0.0).norm() == 0.0 && s.offset(1e-4).norm() < 1e-12);
        for b in [5.0, 10.0, 15.0] {
            let jump = (s.offset(b + 1e-9) - s.offset(b - 1e-9)).norm();
            assert!(jump < 1e-9, "jump {jump} at {b}");
        }
        assert!(SweepSchedule::single(8.0, 0.0015, 3.59, 10.0).is_err());
        assert!(SweepSchedule::linear(1.5, 6.75, 0, 5.0, 2.0, 0.0015, 3.59).is_err());
    }

    #[test]
    fn circle_fades_out_to_rest_after_its_window() {
        // 1.3 s at 3.59 Hz stops 1.3·3.59 = 4.667 periods in, mid-circle, where
        // the x velocity is ωr cos(2π·4.667) = −ωr/2. The fade-out takes the fade-in's
        // 2/3.59 = 0.55710 s after the window, with the weight falling as the
        // mirror image of the quintic: ½ half-way, 0 (with zero slope) at the end.
        let s = SweepSchedule::single(3.59, 0.0015, 3.59, 1.3).expect("valid");
        let blend = 2.0 / 3.59;
        assert!((s.fade_out_s() - blend).abs() < 1e-15);
        assert!((s.motion_end_s() - (1.3 + blend)).abs() < 1e-15);
        let full = |t: f64| {
            let ph = TAU * 3.59 * t;
            0.0015 * Vector3::new(ph.sin(), 0.0, ph.cos() - 1.0)
        };
        // The whole window keeps the full circle.
        assert!((s.offset(1.3 - 1e-9) - full(1.3 - 1e-9)).norm() < 1e-15);
        let mid = 1.3 + 0.5 * blend;
        assert!((s.offset(mid) - 0.5 * full(mid)).norm() < 1e-15);
        let end = s.motion_end_s();
        assert_eq!(s.offset(end).norm(), 0.0);
        assert_eq!(s.offset(end + 1.0).norm(), 0.0);
        // At rest: 1 − smoothstep(1 − ε) = 10 ε³ − …, so the offset and its
        // velocity (central difference over ±1 µs) vanish as ε³ and ε².
        let h = 1e-6;
        let v = (s.offset(end - h) - s.offset(end - 3.0 * h)) / (2.0 * h);
        assert!(s.offset(end - h).norm() < 1e-18 && v.norm() < 1e-9, "{v}");
    }

    #[test]
    fn schedule_walk_is_the_offset_bit_for_bit() {
        // 22 steps of 1 s (fades of 0.5 s at the low end, cross-fades
        // reaching into the next window's half), every 1 kHz sample through
        // the fade-out, then a few times out of order.
        let s = SweepSchedule::linear(1.5, 6.75, 22, 1.0, 0.6, 0.0015, 3.59).expect("valid");
        let mut walk = ScheduleWalk::new(s.clone());
        let n = (s.motion_end_s() * 1000.0).round() as usize + 3;
        for k in 0..n {
            let t = k as f64 * (1.0 / 1000.0);
            assert_eq!(walk.offset(t), s.offset(t), "t {t}");
        }
        assert!(walk.first == 21, "walked to the last step, at {}", walk.first);
        for t in [3.7, 0.0, -1.0, 21.25, 21.9999, 22.5, 1.0, 1.0 + 1e-12] {
            assert_eq!(walk.offset(t), s.offset(t), "t {t}");
        }
    }

    #[test]
    fn circle_frequency_range_is_the_papers() {
        assert_eq!(CIRCLE_FREQUENCY_RANGE_HZ, (1.5, 6.75));
        for f in [1.5, 3.59, 6.75, 6.75 * (1.0 + 1e-13)] {
            assert!(check_circle_frequency(f).is_ok(), "{f}");
        }
        for f in [1.49, 6.76, 0.0, f64::NAN, f64::INFINITY] {
            let msg = check_circle_frequency(f).expect_err("outside").to_string();
            assert!(msg.contains("1.5–6.75 Hz"), "{msg}");
        }
    }

    #[test]
    fn steady_circle_is_a_sine_in_x_and_a_cosine_in_z() {
        let s = SweepSchedule::single(3.59, 0.0015, 3.59, 10.0).expect("valid");
        let t = 3.0; // after the 2-period (0.557 s) fade-in
        let d = s.offset(t);
        let ph = TAU * 3.59 * t;
        assert!((d.x - 0.0015 * ph.sin()).abs() < 1e-15);
        assert!((d.z - 0.0015 * (ph.cos() - 1.0)).abs() < 1e-15);
        assert_eq!(d.y, 0.0);
    }
}
