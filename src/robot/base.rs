//! The link's base excitation from a robot motion: a [`BaseMotion`] whose
//! acceleration is the flange's acceleration along the link's bending
//! direction (docs/model.md §6, section 3.3).
//!
//! Pipeline: the motion becomes a joint trajectory sampled at
//! [`BASE_SAMPLE_RATE_HZ`] (analytic for a joint move, a spline through the
//! rows for a recording); it is checked against Table 1; the forward
//! kinematics give the flange position `p_k` and the bending axis
//! `n_k = R(q_k) b` (b in the flange frame) at every sample;
//!
//! ```text
//! a_k = n_k · (p_{k+1} − 2 p_k + p_{k−1}) / h²      (one-sided, 2nd order, at the ends)
//! ```
//!
//! Projection on the **moving** axis: the beam model is written in the link's
//! own frame, and what bends it is the clamp's acceleration across the link,
//! whichever way the flange currently faces. For a joint-1 move the flange
//! turns with the arm; projecting on the initial axis would let the
//! centripetal acceleration leak in and the tangential one fade as the arm
//! turns away from its start. For the circle (orientation held) the two are
//! the same.
//!
//! **Neglected: the base rotation (paper Eq 6).** Eq 6 writes the base motion
//! as `w_b(y, t) = g(t) + y r(t)`, a translation `g` plus a rotation `r` of the
//! clamp about the link's bending normal (the axis across its width), and the
//! paper drops the `y r` term ("tends to zero as y tends to zero"). The model
//! (docs/model.md §3) follows it: the forcing of mode n is `−Γₙ a_b` with
//! `Γₙ = ∫ρAφₙ dy + Mt φₙ(L)`, and `a_b` is what this module computes. With the
//! rotation the forcing is `−Γₙ g̈ − Σₙ r̈`, `Σₙ = ∫ρAφₙ y dy + Mt φₙ(L) L`.
//! That is wrong to drop for the joint-1 impulse: there the link points
//! radially, its clamp at `r₀ = 0.692 m` from the joint-1 axis (the lever arm
//! in [`MotionInfo::JointMove`]), so the section at `y` is at `r₀ + y` and
//! joint 1's angular acceleration `α` loads it with `α (r₀ + y)` along the
//! bending axis, not the uniform `α r₀` used here (`g̈ = α r₀`, `r̈ = α` in
//! magnitude; both along −x for a positive α at the default mount). For the
//! first mode of the shipped link (kuka_impulse: Table 2 with the tip mass,
//! L = 0.272 m) `Γ₁ = 0.130 √kg`, so `r₀ Γ₁ = 0.090 √kg·m`, and
//! `Σ₁ = 0.0336 √kg·m` is 37 % of that: the true modal forcing of the impulse,
//! `α (r₀ Γ₁ + Σ₁)`, is 37 % larger than the modelled `α r₀ Γ₁` (the model
//! misses 27 % of it), and the uncontrolled response scales with it. Adding
//! it needs `r̈`, the flange's angular acceleration about the bending normal
//! (`ẑ_flange × b` in the world, taking the link along the flange z axis as
//! the mount does), from the joint trajectory, and `Σₙ` from the FE modes,
//! passed through the bench as a second base input next to `a_b`. The circle
//! is unaffected: its orientation is held, `r̈ = 0`.
//! Coriolis and centripetal terms of the rotating frame are neglected too
//! (they load the link along its length, not across it).
//!
//! Velocity and displacement are the running integrals of that acceleration
//! (from rest at the mount, or from the initial velocity along `n₀` for a
//! recording), with the acceleration linear between samples: then
//! displacement, velocity and acceleration are mutually consistent at every
//! `t`, which the simulated bench relies on (`tip = base + w_rel`). For the
//! circle this integral equals the plain projection `n · (p − p₀)`.
//!
//! After the motion ends, [`RobotMotion::state`] holds the last displacement
//! with zero velocity and acceleration. That is continuous for a joint move
//! (it ends at rest, [`HOLD_SAMPLES`] after its deceleration) and for the
//! circles, which fade out to rest at the mounting point after their last
//! window ([`super::motion`]). A recording cut off mid-motion ends with a
//! velocity jump to zero there; the simulated bench applies such a jump as an
//! impulse on the modal velocities when the motion ends.
//!
//! **Circles** (a Cartesian path, orientation held) take `p_k` in closed
//! form: the schedule's offset from the mounting point at `t_k`
//! ([`super::motion::SweepSchedule::offset`]), and `n_k = n₀`, the mount's
//! bending axis, with the same second differences and integrals. Their
//! joints (warm-started IK, [`super::trajectory::PathTracker`]) are needed
//! only for Table 1, and are tracked only over the stretches whose joint path
//! does not repeat one already checked: every fade and one period of each
//! steady circle ([`circle_limits`]). Before, `p_k` and `n_k` were the forward
//! kinematics of those joints at every sample: the same numbers to the
//! tracker's residual (≤ 1e-11 m a sample; 1.3e-5 of the amplitude at most
//! in an acceleration sample, a second difference over h² = 1e-6 s²), at
//! 1.3 µs of inverse kinematics a sample.
//!
//! Memory does not grow with the motion's length. The samples are generated
//! in order from a small state (the last four flange positions and axes, and
//! what gives the next: a joint move's profile, a recording's spline
//! window, a circle's schedule), never as a whole joint
//! trajectory. Building a motion runs that generation once to the end (and
//! checks it against Table 1 and finds its peak rates on the way, but for a
//! circle, checked before), and keeps the first
//! [`CACHED_SAMPLES`] accelerations (8 MB, 17.5 min of motion) for the cases
//! that share the motion ([`RobotMotion::player`]). A case reads 1024 samples
//! at a time, in order, integrating velocity and displacement from the
//! chunk's start as the generation did (one integration step a sample), and
//! turns each interval into its polynomials once (a slope and three
//! coefficients); a read is then a comparison with the interval read last
//! (or the next one) and Horner's scheme: the per-tick cost of a tabulated
//! signal. Past the cache a case resumes the generation from a copy of its
//! state there, and goes on from that copy window after window. Every sample
//! is the same as if the whole trajectory had been kept (the same operations
//! in the same order); between samples, interval `k` holds
//! `k·dt ≤ t < (k + 1)·dt` (the rounded products), whichever way it is read.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use super::dh::flange_pose;
use super::joints_csv::read_joints_csv;
use super::joints_csv::Resampler;
use super::limits::{check_range, max_rate_rad_s, JointRateReport, MAX_JOINT_VELOCITY_DEG_S, RATE_SLACK};
use super::motion::{CirclePath, ScheduleWalk, SweepSchedule, Trapezoid};
use super::mount::RobotMount;
use super::trajectory::PathTracker;
use super::Joints;
use super::{RobotError, JOINTS};
use crate::bench::{BaseMotion, BaseState};
use crate::profile;
use nalgebra::Vector3;

/// Rate of the precomputed joint trajectory and base samples, Hz.
pub const BASE_SAMPLE_RATE_HZ: f64 = 1000.0;

/// Samples held after a joint move so its deceleration is differenced centrally.
const HOLD_SAMPLES: usize = 5;

/// What a [`RobotMotion`] was built from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MotionInfo {
    JointMove {
        /// 1-based.
        joint: usize,
        angle_deg: f64,
        velocity_deg_s: f64,
        /// Peak speed actually reached (less than the command on a triangular profile).
        peak_velocity_deg_s: f64,
        acceleration_deg_s2: f64,
        accel_time_s: f64,
        move_duration_s: f64,
        triangular: bool,
        /// Distance of the flange from the moving joint's axis, m.
        lever_arm_m: f64,
    },
    Circle {
        frequency_hz: f64,
        radius_m: f64,
        centripetal_m_s2: f64,
    },
    CircleSweep {
        schedule: SweepSchedule,
    },
    JointCsv {
        path: PathBuf,
        rows: usize,
    },
}

/// Accelerations kept when a motion is built, shared by every case (8 bytes each).
pub const CACHED_SAMPLES: usize = 1 << 20;

/// Samples generated between two looks at the stop flag: about a
/// millisecond of work unoptimised, against the seconds a long motion takes.
const STOP_EVERY: usize = 1024;

/// Joint samples solved by inverse kinematics between two looks at the stop
/// flag: each takes up to 50 iterations (hundreds of microseconds unoptimised
/// while the tracker is settling in).
const STOP_EVERY_IK: usize = 32;

/// [`RobotError::Cancelled`] once `stop` is set, looked at every `every` samples.
fn look(stop: &AtomicBool, k: usize, every: usize) -> Result<(), RobotError> {
    if k.is_multiple_of(every) && stop.load(Ordering::Relaxed) {
        return Err(RobotError::Cancelled);
    }
    Ok(())
}

/// Samples a case integrates at a time.
const CHUNK: usize = 1024;

/// Where the joint angles come from, one sample after the other.
#[derive(Debug, Clone)]
enum JointSource {
    /// Joint `joint` (0-based) follows `profile` from the mount pose.
    Move {
        mount: Joints,
        joint: usize,
        profile: Trapezoid,
    },
    Recording(Resampler),
}

/// Where a motion's flange positions and bending axes come from.
#[derive(Debug, Clone)]
enum Source {
    /// The forward kinematics of joint angles.
    Joints(JointSource),
    /// The flange's offset from the mounting point, in closed form
    /// ([`super::motion::SweepSchedule::offset`]), orientation held: the
    /// bending axis is the mount's, `axis`. The joints that follow it are
    /// tracked only to check them ([`circle_limits`]).
    Circle { walk: Box<ScheduleWalk>, axis: Vector3<f64> },
}

impl JointSource {
    fn joints(&mut self, k: usize) -> Result<Joints, RobotError> {
        match self {
            JointSource::Move { mount, joint, profile } => {
                let mut q = *mount;
                q[*joint] += profile.position(k as f64 / BASE_SAMPLE_RATE_HZ);
                Ok(q)
            }
            JointSource::Recording(grid) => Ok(grid.joints(k)),
        }
    }
}

/// The Table 1 checks of a trajectory, sample by sample
/// ([`super::trajectory::JointTrajectory::check_limits`] without keeping the trajectory).
#[derive(Debug)]
struct LimitCheck {
    dt: f64,
    /// Samples before this one are not counted (a re-seeded tracker's warm-up).
    from: usize,
    /// The first sample outside its range.
    range_error: Option<RobotError>,
    /// The last two joint samples (`k − 1`, `k − 2`).
    q1: Option<Joints>,
    q2: Option<Joints>,
    peak: [f64; JOINTS],
    at: [f64; JOINTS],
}

impl LimitCheck {
    fn new(dt: f64) -> Self {
        Self { dt, from: 0, range_error: None, q1: None, q2: None, peak: [0.0; JOINTS], at: [0.0; JOINTS] }
    }

    /// The next samples pushed start a new stretch; count from sample `from` on.
    fn restart(&mut self, from: usize) {
        self.from = from;
        self.q1 = None;
        self.q2 = None;
    }

    fn rate(&mut self, k: usize, a: &Joints, b: &Joints, span: f64) {
        let rate = (b - a) / span;
        for i in 0..JOINTS {
            let r = rate[i].abs().to_degrees();
            if r > self.peak[i] {
                self.peak[i] = r;
                self.at[i] = k as f64 * self.dt;
            }
        }
    }

    /// Sample `k`: its range now, the rate of sample `k − 1` (central differences,
    /// one-sided at the start) now that its successor is known.
    fn push(&mut self, k: usize, q: &Joints) {
        if self.range_error.is_none() && k >= self.from {
            if let Err(e) = check_range(q, Some(k as f64 * self.dt)) {
                self.range_error = Some(e);
            }
        }
        match (self.q1, self.q2) {
            (Some(q1), None) if k == 1 => self.rate(0, &q1, q, self.dt),
            (Some(_), Some(q2)) if k > self.from => self.rate(k - 1, &q2, q, 2.0 * self.dt),
            _ => {}
        }
        self.q2 = self.q1;
        self.q1 = Some(*q);
    }

    /// After the last sample `n − 1`: its one-sided rate, then the verdict.
    fn finish(mut self, n: usize) -> Result<JointRateReport, RobotError> {
        if let (Some(q1), Some(q2)) = (self.q1, self.q2) {
            self.rate(n - 1, &q2, &q1, self.dt);
        }
        if let Some(e) = self.range_error {
            return Err(e);
        }
        let report = JointRateReport::new(self.peak, self.at);
        report.check()?;
        Ok(report)
    }
}

/// One base sample: acceleration, velocity, displacement.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sample {
    a: f64,
    v: f64,
    d: f64,
}

/// The base samples of a motion in order (module docs): the joints of sample
/// `k + 1` are enough to emit sample `k`.
#[derive(Debug, Clone)]
struct Generator {
    source: Source,
    n: usize,
    h: f64,
    bending: Vector3<f64>,
    /// Joint samples pulled from the source so far.
    pulled: usize,
    /// Flange position and bending axis of the last four pulled samples, by `k % 4`.
    p: [Vector3<f64>; 4],
    axis: [Vector3<f64>; 4],
    /// The next sample to emit, and the one before it.
    next: usize,
    prev: Sample,
}

impl Generator {
    fn new(source: Source, n: usize, mount: &RobotMount) -> Self {
        Self {
            source,
            n,
            h: 1.0 / BASE_SAMPLE_RATE_HZ,
            bending: mount.bending_axis_flange.into_inner(),
            pulled: 0,
            p: [Vector3::zeros(); 4],
            axis: [Vector3::zeros(); 4],
            next: 0,
            prev: Sample::default(),
        }
    }

    fn pull(&mut self, check: &mut Option<LimitCheck>) -> Result<(), RobotError> {
        let k = self.pulled;
        let (p, axis) = match &mut self.source {
            Source::Joints(joints) => {
                let q = joints.joints(k)?;
                if let Some(c) = check {
                    c.push(k, &q);
                }
                let pose = flange_pose(&q);
                (pose.translation.vector, pose.rotation * self.bending)
            }
            // The same instant as the tracker's sample k (`k · (1 / rate)`).
            Source::Circle { walk, axis } => (walk.offset(k as f64 * self.h), *axis),
        };
        self.p[k % 4] = p;
        self.axis[k % 4] = axis;
        self.pulled += 1;
        Ok(())
    }

    /// Emit the next sample (`next < n`).
    fn emit(&mut self, check: &mut Option<LimitCheck>) -> Result<Sample, RobotError> {
        let (k, n, h) = (self.next, self.n, self.h);
        while self.pulled < (k + 2).max(4).min(n) {
            self.pull(check)?;
        }
        let p = |j: usize| self.p[j % 4];
        let d2 = match k {
            0 => 2.0 * p(0) - 5.0 * p(1) + 4.0 * p(2) - p(3),
            _ if k == n - 1 => 2.0 * p(k) - 5.0 * p(k - 1) + 4.0 * p(k - 2) - p(k - 3),
            _ => p(k + 1) - 2.0 * p(k) + p(k - 1),
        };
        let a = self.axis[k % 4].dot(&d2) / (h * h);
        let s = if k == 0 {
            let v0 = self.axis[0].dot(&(-3.0 * p(0) + 4.0 * p(1) - p(2))) / (2.0 * h);
            Sample { a, v: v0, d: 0.0 }
        } else {
            let (a0, v, d) = (self.prev.a, self.prev.v, self.prev.d);
            Sample { a, v: v + 0.5 * h * (a0 + a), d: d + v * h + h * h * (2.0 * a0 + a) / 6.0 }
        };
        self.prev = s;
        self.next += 1;
        Ok(s)
    }
}

/// A robot motion as the link's base excitation: what every case that follows
/// it shares (read through [`RobotMotion::player`]).
#[derive(Debug, Clone)]
pub struct RobotMotion {
    dt: f64,
    /// `1 / dt`, the sample rate.
    rate: f64,
    n: usize,
    /// The first [`CACHED_SAMPLES`] accelerations.
    accel: Vec<f64>,
    /// Velocity and displacement at every `CHUNK`-th cached sample.
    chunk_starts: Vec<(f64, f64)>,
    /// The generation just before the first sample past the cache.
    resume: Option<Generator>,
    /// Displacement at the last sample, where the base holds after the end.
    end_m: f64,
    rates: JointRateReport,
    info: MotionInfo,
}

/// How a motion's trajectory is checked while it is built.
enum Checks {
    /// Table 1 on every sample (circles, recordings).
    Limits,
    /// Already done analytically (a joint move).
    Given(JointRateReport),
}

impl RobotMotion {
    /// Generate `n` samples from `source` once: check them, keep the cache;
    /// [`RobotError::Cancelled`] as soon as `stop` is set.
    fn build(
        source: Source,
        n: usize,
        mount: &RobotMount,
        checks: Checks,
        info: MotionInfo,
        stop: &AtomicBool,
    ) -> Result<Self, RobotError> {
        Self::build_caching(source, n, mount, checks, info, CACHED_SAMPLES, stop)
    }

    /// [`Self::build`] keeping the first `cache` accelerations.
    fn build_caching(
        source: Source,
        n: usize,
        mount: &RobotMount,
        checks: Checks,
        info: MotionInfo,
        cache: usize,
        stop: &AtomicBool,
    ) -> Result<Self, RobotError> {
        if n < 4 {
            return Err(RobotError::invalid(
                "robot motion",
                format!("needs at least 4 samples at {BASE_SAMPLE_RATE_HZ} Hz, got {n}"),
            ));
        }
        let mut gen = Generator::new(source, n, mount);
        let mut check = match checks {
            Checks::Limits => Some(LimitCheck::new(1.0 / BASE_SAMPLE_RATE_HZ)),
            Checks::Given(_) => None,
        };
        let cached = n.min(cache);
        let mut accel = Vec::with_capacity(cached);
        let mut chunk_starts = Vec::with_capacity(cached.div_ceil(CHUNK));
        let mut resume = None;
        let mut last = Sample::default();
        for k in 0..n {
            look(stop, k, STOP_EVERY)?;
            if k == cache {
                // The checks stay here: a copy only regenerates.
                resume = Some(gen.clone());
            }
            last = gen.emit(&mut check)?;
            if k < cache {
                if k % CHUNK == 0 {
                    chunk_starts.push((last.v, last.d));
                }
                accel.push(last.a);
            }
        }
        let rates = match (check, checks) {
            (Some(c), _) => c.finish(n)?,
            (None, Checks::Given(r)) => r,
            (None, Checks::Limits) => unreachable!("limit checks are created for Checks::Limits"),
        };
        Ok(Self {
            dt: gen.h,
            rate: BASE_SAMPLE_RATE_HZ,
            n,
            accel,
            chunk_starts,
            resume,
            end_m: last.d,
            rates,
            info,
        })
    }

    /// This motion as one case's base excitation. Players share the motion's
    /// cache; each holds its own 1024-sample window (24 kB) and, past the
    /// cache, its own copy of the generation.
    pub fn player(self: &std::sync::Arc<Self>) -> MotionPlayer {
        MotionPlayer {
            motion: std::sync::Arc::clone(self),
            window: std::cell::RefCell::new(Window::default()),
        }
    }
    /// Peak joint rates against Table 1 (all below 100 % or it was refused).
    pub fn joint_rates(&self) -> &JointRateReport {
        &self.rates
    }

    pub fn info(&self) -> &MotionInfo {
        &self.info
    }

    pub fn sample_rate_hz(&self) -> f64 {
        1.0 / self.dt
    }

    /// Samples generated, at [`Self::sample_rate_hz`].
    pub fn samples(&self) -> usize {
        self.n
    }

    /// The stepped circles, for a sweep or a single circle's one step.
    pub fn schedule(&self) -> Option<&SweepSchedule> {
        match &self.info {
            MotionInfo::CircleSweep { schedule } => Some(schedule),
            _ => None,
        }
    }

    /// The circle frequency active at `t` (sweeps and single circles).
    pub fn frequency_at(&self, t: f64) -> Option<f64> {
        match &self.info {
            MotionInfo::CircleSweep { schedule } => schedule.frequency_at(t),
            MotionInfo::Circle { frequency_hz, .. } if (0.0..self.span_s()).contains(&t) => {
                Some(*frequency_hz)
            }
            _ => None,
        }
    }

    fn span_s(&self) -> f64 {
        (self.n - 1) as f64 * self.dt
    }

    /// One line for logs and the UI.
    pub fn describe(&self) -> String {
        let (j, pct) = self.rates.worst();
        let what = match &self.info {
            MotionInfo::JointMove { joint, angle_deg, peak_velocity_deg_s, .. } => {
                format!("joint {joint} moves {angle_deg}° at {peak_velocity_deg_s:.1}°/s")
            }
            MotionInfo::Circle { frequency_hz, radius_m, .. } => {
                format!("circle {frequency_hz} Hz, radius {:.3} mm", radius_m * 1e3)
            }
            MotionInfo::CircleSweep { schedule } => {
                format!("{} circles stepped in frequency", schedule.steps.len())
            }
            MotionInfo::JointCsv { path, rows } => {
                format!("recorded joints {} ({rows} rows)", path.display())
            }
        };
        format!("robot: {what}; peak joint rate {pct:.1} % of limit (joint {j})")
    }
}

/// Samples `start ..= start + CHUNK` (fewer at the end) of one player.
#[derive(Debug, Default)]
struct Window {
    start: usize,
    samples: Vec<Sample>,
    /// The intervals between them as polynomials: worked out once when the
    /// window is filled, not on every read.
    pieces: Vec<Piece>,
    /// The generation past the cache, at the sample after the window.
    gen: Option<Generator>,
    /// Where the last read was.
    at: Cursor,
}

/// The base state over one sample interval `k` as polynomials in
/// `τ = t − t_k`: the acceleration linear from sample `k` to sample `k + 1`
/// (slope `s`), its integrals from sample `k`'s velocity and displacement,
/// evaluated by Horner's scheme.
#[derive(Debug, Clone, Copy)]
struct Piece {
    /// Displacement `d + τ (v + τ (a/2 + τ s/6))`, velocity
    /// `v + τ (a + τ s/2)`, acceleration `a + τ s`.
    d: [f64; 4],
    v: [f64; 3],
    a: [f64; 2],
}

impl Piece {
    fn new(s: Sample, slope: f64) -> Self {
        Self { d: [s.d, s.v, 0.5 * s.a, slope / 6.0], v: [s.v, s.a, 0.5 * slope], a: [s.a, slope] }
    }

    #[inline]
    fn state(&self, tau: f64) -> BaseState {
        let (d, v, a) = (&self.d, &self.v, &self.a);
        BaseState {
            displacement_m: d[0] + tau * (d[1] + tau * (d[2] + tau * d[3])),
            velocity_m_s: v[0] + tau * (v[1] + tau * v[2]),
            acceleration_m_s2: a[0] + tau * a[1],
        }
    }
}

/// The interval `k` read last, `t_k ≤ t < t_{k+1}` with `t_k = k·dt` (the
/// rounded product), and where its piece is in the window.
#[derive(Debug, Clone, Copy)]
struct Cursor {
    /// Reads at `lo ≤ t < hi` are in this interval: `t_k` and `t_{k+1}`,
    /// but above 0 for the first (`t ≤ 0` is before the motion); empty
    /// until an interval is read.
    lo: f64,
    hi: f64,
    /// `t_k`, where `τ = 0`.
    t0: f64,
    k: usize,
    /// `k − start`.
    piece: usize,
}

impl Default for Cursor {
    fn default() -> Self {
        Self { lo: f64::INFINITY, hi: f64::INFINITY, t0: 0.0, k: 0, piece: usize::MAX - 1 }
    }
}

impl Cursor {
    fn new(k: usize, start: usize, dt: f64) -> Self {
        let t0 = k as f64 * dt;
        Self {
            lo: if k == 0 { f64::MIN_POSITIVE } else { t0 },
            hi: (k + 1) as f64 * dt,
            t0,
            k,
            piece: k - start,
        }
    }
}

/// One case's view of a shared [`RobotMotion`] (a [`BaseMotion`]). Reading
/// forward in time costs one window refill per 1024 samples; reading
/// backwards past the cache regenerates from the cache's end.
#[derive(Debug)]
pub struct MotionPlayer {
    motion: std::sync::Arc<RobotMotion>,
    window: std::cell::RefCell<Window>,
}

impl MotionPlayer {
    pub fn motion(&self) -> &RobotMotion {
        &self.motion
    }
}

impl RobotMotion {
    /// Fill `w` with the window that starts at sample `start` (a multiple of `CHUNK`).
    #[cold]
    #[inline(never)]
    fn fill(&self, w: &mut Window, start: usize) {
        let end = (start + CHUNK).min(self.n - 1);
        let h = self.dt;
        // The previous window's last sample is this one's first.
        let carried = (w.samples.len() > CHUNK && w.start + CHUNK == start).then(|| w.samples[CHUNK]);
        w.samples.clear();
        let mut k = start;
        if let Some(s) = carried {
            w.samples.push(s);
            k += 1;
        } else if start < self.accel.len() {
            let (v, d) = self.chunk_starts[start / CHUNK];
            w.samples.push(Sample { a: self.accel[start], v, d });
            k += 1;
        }
        while k <= end {
            let s = if k < self.accel.len() {
                let prev = w.samples[w.samples.len() - 1];
                let a = self.accel[k];
                let (a0, v, d) = (prev.a, prev.v, prev.d);
                Sample { a, v: v + 0.5 * h * (a0 + a), d: d + v * h + h * h * (2.0 * a0 + a) / 6.0 }
            } else {
                let gen = match &mut w.gen {
                    Some(g) if g.next == k => g,
                    slot => {
                        let mut g =
                            self.resume.clone().expect("a motion longer than its cache keeps a resume point");
                        while g.next < k {
                            // These samples were generated without error when the motion was built.
                            let _ = g.emit(&mut None);
                        }
                        slot.insert(g)
                    }
                };
                // Built once without error: the same generation cannot fail now;
                // a hold at the previous sample would be the safe answer if it did.
                gen.emit(&mut None).unwrap_or_else(|_| {
                    w.samples.last().map_or(Sample::default(), |p| Sample { a: 0.0, ..*p })
                })
            };
            w.samples.push(s);
            k += 1;
        }
        w.pieces.clear();
        w.pieces.extend(w.samples.windows(2).map(|p| Piece::new(p[0], (p[1].a - p[0].a) / h)));
        w.start = start;
    }
}

impl RobotMotion {
    /// The interval `k` with `t_k ≤ t < t_{k+1}` (`t_k = k·dt` rounded) for
    /// `t > 0`; `None` past `usize`. `t · rate` truncated is `k` or one off
    /// (its rounding and `dt`'s are a few units in the last place), and the
    /// two products decide; a search if ever not.
    #[inline]
    fn interval_of(&self, t: f64) -> Option<usize> {
        let y = t * self.rate;
        // Below 2^53 the (signed: one instruction) conversion truncates exactly.
        const EXACT: f64 = 9.0e15;
        if y.is_nan() || y >= EXACT {
            return None;
        }
        let k = y as i64;
        let k = if k as f64 * self.dt > t {
            k - 1
        } else if (k + 1) as f64 * self.dt <= t {
            k + 1
        } else {
            k
        };
        if k >= 0 && k as f64 * self.dt <= t && t < (k + 1) as f64 * self.dt {
            return usize::try_from(k).ok();
        }
        self.interval_searched(t, k)
    }

    /// [`Self::interval_of`] when one step from the estimate `k` was not enough.
    #[cold]
    #[inline(never)]
    fn interval_searched(&self, t: f64, mut k: i64) -> Option<usize> {
        while k > 0 && k as f64 * self.dt > t {
            k -= 1;
        }
        while ((k + 1) as f64 * self.dt) <= t {
            k += 1;
        }
        usize::try_from(k).ok()
    }

    /// The state at `t` through the window `w`: in the interval read last
    /// or the next one (reading forwards), from its piece; otherwise
    /// [`Self::state_elsewhere`].
    #[inline(always)]
    fn state_in(&self, w: &mut Window, t: f64) -> BaseState {
        let at = &mut w.at;
        if !(at.lo <= t && t < at.hi) {
            // `t ≥ t_{k+1}`: the next interval if `t < t_{k+2}` and its piece is in the window.
            let hi = (at.k + 2) as f64 * self.dt;
            if !(t >= at.hi && t < hi && at.piece + 1 < w.pieces.len()) {
                return self.state_elsewhere(w, t);
            }
            *at = Cursor { lo: at.hi, hi, t0: at.hi, k: at.k + 1, piece: at.piece + 1 };
        }
        w.pieces[at.piece].state(t - at.t0)
    }

    /// [`Self::state_in`] elsewhere: before the start (or NaN) at rest at
    /// 0, at and after the last sample held there; otherwise the interval of
    /// `t`, the window refilled when it is not in it.
    #[inline(never)]
    fn state_elsewhere(&self, w: &mut Window, t: f64) -> BaseState {
        if t.is_nan() || t <= 0.0 {
            return BaseState::default();
        }
        let last = self.n - 1;
        let k = match self.interval_of(t) {
            Some(k) if k < last => k,
            _ => return BaseState { displacement_m: self.end_m, velocity_m_s: 0.0, acceleration_m_s2: 0.0 },
        };
        if w.samples.is_empty() || k < w.start || k >= w.start + CHUNK {
            self.fill(w, k - k % CHUNK);
        }
        w.at = Cursor::new(k, w.start, self.dt);
        w.pieces[w.at.piece].state(t - w.at.t0)
    }
}

/// `i · h`: `i as f64` by the signed conversion (one instruction, exact
/// below 2^53, as `i as f64` is there).
#[inline]
fn grid_time(i: u64, h: f64) -> f64 {
    if i < 1 << 53 {
        i as i64 as f64 * h
    } else {
        grid_time_far(i, h)
    }
}

/// [`grid_time`] from 2^53 on (out of line, or the compiler merges the two
/// conversions back into the unsigned one).
#[cold]
#[inline(never)]
fn grid_time_far(i: u64, h: f64) -> f64 {
    i as f64 * h
}

impl BaseMotion for MotionPlayer {
    fn state(&self, t: f64) -> BaseState {
        self.motion.state_in(&mut self.window.borrow_mut(), t)
    }

    /// `state(i·h)` without the run-time borrow (the player is borrowed mutably).
    fn state_on_grid(&mut self, i: u64, h: f64) -> BaseState {
        self.motion.state_in(self.window.get_mut(), grid_time(i, h))
    }

    /// Both instants inline: mostly in the interval read last.
    fn period_on_grid(&mut self, j: u64, h: f64) -> (BaseState, BaseState) {
        let w = self.window.get_mut();
        let mid = self.motion.state_in(w, grid_time(2 * j + 1, h));
        (mid, self.motion.state_in(w, grid_time(2 * j + 2, h)))
    }

    fn duration_s(&self) -> Option<f64> {
        Some(self.motion.span_s())
    }
}

/// One-off evaluation (tools, tests): the same numbers as a
/// [`MotionPlayer`], but every call integrates its window afresh (up to 1024
/// samples, and past the cache regenerates from the cache's end). A run
/// reads through [`RobotMotion::player`].
impl BaseMotion for RobotMotion {
    fn state(&self, t: f64) -> BaseState {
        self.state_in(&mut Window::default(), t)
    }

    fn duration_s(&self) -> Option<f64> {
        Some(self.span_s())
    }
}

/// Joint `joint` (1-based) turns `angle_deg` from the mount pose at
/// `velocity_deg_s`, trapezoidal with the profile's joint acceleration
/// (section 3.3: joint 1, 10° at 98°/s). Refused if the speed reached exceeds
/// the joint's MJV or the end pose leaves its ROM.
pub fn joint_move_motion(
    robot: &profile::Robot,
    joint: usize,
    angle_deg: f64,
    velocity_deg_s: f64,
) -> Result<RobotMotion, RobotError> {
    joint_move_motion_until(robot, joint, angle_deg, velocity_deg_s, &AtomicBool::new(false))
}

/// [`joint_move_motion`], [`RobotError::Cancelled`] as soon as `stop` is set.
fn joint_move_motion_until(
    robot: &profile::Robot,
    joint: usize,
    angle_deg: f64,
    velocity_deg_s: f64,
    stop: &AtomicBool,
) -> Result<RobotMotion, RobotError> {
    let mount = RobotMount::from_profile(robot)?;
    if !(1..=JOINTS).contains(&joint) {
        return Err(RobotError::invalid("joint move", format!("joint must be 1..=7, got {joint}")));
    }
    let i = joint - 1;
    let profile =
        Trapezoid::new(angle_deg.to_radians(), velocity_deg_s.to_radians(), mount.joint_acceleration_rad_s2)?;
    let peak_deg_s = profile.peak_velocity.to_degrees();
    if peak_deg_s > MAX_JOINT_VELOCITY_DEG_S[i] * (1.0 + RATE_SLACK) {
        return Err(RobotError::JointRateExceeded {
            joint,
            value_deg_s: peak_deg_s,
            limit_deg_s: MAX_JOINT_VELOCITY_DEG_S[i],
            time_s: profile.accel_time_s,
        });
    }
    let move_s = profile.duration_s();
    let mut end = mount.joints;
    end[i] += profile.distance;
    check_range(&end, Some(move_s))?;
    let n = (move_s * BASE_SAMPLE_RATE_HZ).ceil() as usize + 1 + HOLD_SAMPLES;
    let mut peak = [0.0; JOINTS];
    let mut at = [0.0; JOINTS];
    peak[i] = peak_deg_s;
    at[i] = profile.accel_time_s;
    let rates = JointRateReport::new(peak, at);
    debug_assert!(profile.peak_velocity <= max_rate_rad_s(i) * (1.0 + RATE_SLACK));
    let frames = super::dh::frames(&mount.joints);
    let axis = frames[i].rotation * nalgebra::Vector3::z();
    let r = frames[JOINTS].translation.vector - frames[i].translation.vector;
    let lever_arm_m = (r - axis * axis.dot(&r)).norm();
    let info = MotionInfo::JointMove {
        joint,
        angle_deg,
        velocity_deg_s,
        peak_velocity_deg_s: peak_deg_s,
        acceleration_deg_s2: mount.joint_acceleration_rad_s2.to_degrees(),
        accel_time_s: profile.accel_time_s,
        move_duration_s: move_s,
        triangular: profile.is_triangular(),
        lever_arm_m,
    };
    let source = Source::Joints(JointSource::Move { mount: mount.joints, joint: i, profile });
    RobotMotion::build(source, n, &mount, Checks::Given(rates), info, stop)
}

fn circle_path_motion(
    mount: &RobotMount,
    schedule: SweepSchedule,
    info: MotionInfo,
    stop: &AtomicBool,
) -> Result<RobotMotion, RobotError> {
    circle_path_motion_caching(mount, schedule, info, CACHED_SAMPLES, stop)
}

fn circle_path_motion_caching(
    mount: &RobotMount,
    schedule: SweepSchedule,
    info: MotionInfo,
    cache: usize,
    stop: &AtomicBool,
) -> Result<RobotMotion, RobotError> {
    let pose = flange_pose(&mount.joints);
    let path = CirclePath { mount: pose, schedule };
    let rates = circle_limits(&path, &mount.joints, stop)?;
    let n = PathTracker::new(&path, &mount.joints, BASE_SAMPLE_RATE_HZ)?.samples();
    let axis = pose.rotation * mount.bending_axis_flange.into_inner();
    let source = Source::Circle { walk: Box::new(ScheduleWalk::new(path.schedule)), axis };
    RobotMotion::build_caching(source, n, mount, Checks::Given(rates), info, cache, stop)
}

/// Warm-up of a re-seeded stretch of [`circle_limits`], samples.
const CHECK_WARM_UP: usize = 800;

/// The stretches of a circle schedule whose joint path [`circle_limits`]
/// checks, as `(first, last)` sample indices, in order and disjoint: each
/// step's fade-in (or cross-fade) and one full period of its steady circle
/// after it, and the fade-out to rest; a sample beyond at each end.
fn circle_check_spans(schedule: &SweepSchedule, n: usize) -> Vec<(usize, usize)> {
    let rate = BASE_SAMPLE_RATE_HZ;
    let last = n - 1;
    let index = |t: f64| ((t * rate).max(0.0) as usize).min(last);
    let mut spans: Vec<(usize, usize)> = Vec::with_capacity(schedule.steps.len() + 1);
    for s in &schedule.steps {
        let first = index(s.start_s).saturating_sub(1);
        let end = index(s.start_s + s.blend_s + 1.0 / s.frequency_hz).saturating_add(2).min(last);
        spans.push((first, end));
    }
    spans.push((index(schedule.duration_s()).saturating_sub(1), last));
    // Merge spans whose warm-up would reach into the previous one: tracked through.
    let mut merged: Vec<(usize, usize)> = Vec::with_capacity(spans.len());
    for (a, b) in spans {
        match merged.last_mut() {
            Some((_, e)) if a <= e.saturating_add(CHECK_WARM_UP + 1) => *e = (*e).max(b),
            _ => merged.push((a, b)),
        }
    }
    merged
}

/// Table 1 on the joints that follow a circle schedule. The flange's pose
/// repeats every period of a steady circle, and the tracked joints are a
/// function of the pose (the null-space pull to the mounting pose,
/// [`super::trajectory`]), so the joint path of a steady circle repeats too:
/// one period of it has every joint angle and every rate the rest of the
/// window has. So only the stretches of [`circle_check_spans`] are tracked,
/// each (but the first) re-seeded at the mounting pose [`CHECK_WARM_UP`]
/// samples before it and counted from there: the tracker has converged to
/// the tracked solution by then (the pull on the seed extrapolated from the
/// two previous samples, `z_k = 0.95 (2 z_{k−1} − z_{k−2})`, decays as
/// `√0.95ᵏ`: 1e-9 after 800 samples, of a start within a few mrad). A
/// motion whose stretches join is tracked whole, sample by sample, as is any
/// motion this check refuses (then the error is the whole track's). The
/// peak of one period sampled at 1 kHz can sit below that of many periods
/// by the sampling's phase: for a sinusoidal rate `(2πf·1 ms)²/8` of it
/// (5.6e-5 at 6.75 Hz, far inside the limits' margin); more of its own for
/// a joint that barely moves, whose rate has harmonics (joint 3 of the
/// default mount: 1e-4 of its 0.02–0.03 °/s).
fn circle_limits(
    path: &CirclePath,
    mount_joints: &Joints,
    stop: &AtomicBool,
) -> Result<JointRateReport, RobotError> {
    let whole = || {
        let mut tracker = PathTracker::new(path, mount_joints, BASE_SAMPLE_RATE_HZ)?;
        let n = tracker.samples();
        let mut check = LimitCheck::new(1.0 / BASE_SAMPLE_RATE_HZ);
        for k in 0..n {
            look(stop, k, STOP_EVERY_IK)?;
            check.push(k, &tracker.next_joints()?);
        }
        check.finish(n)
    };
    let mut tracker = PathTracker::new(path, mount_joints, BASE_SAMPLE_RATE_HZ)?;
    let n = tracker.samples();
    if n < 4 {
        return whole();
    }
    let spans = circle_check_spans(&path.schedule, n);
    if spans.len() == 1 {
        return whole();
    }
    let mut check = LimitCheck::new(1.0 / BASE_SAMPLE_RATE_HZ);
    let spanned = || -> Result<JointRateReport, RobotError> {
        for &(a, b) in &spans {
            let start = a.saturating_sub(CHECK_WARM_UP);
            tracker.restart_at(start);
            check.restart(a);
            for k in start..=b {
                look(stop, k, STOP_EVERY_IK)?;
                check.push(k, &tracker.next_joints()?);
            }
        }
        check.finish(n)
    };
    match spanned() {
        Err(RobotError::Cancelled) => Err(RobotError::Cancelled),
        Ok(report) => Ok(report),
        Err(_) => whole(),
    }
}

/// The flange circles in the world x–z plane at `frequency_hz` for
/// `duration_s`, radius `r_ref (f_ref/f)²` (section 3.3), starting from rest at
/// the mount (fade-in over two periods, [`super::motion`]). Refused when a
/// joint would leave its ROM or exceed its MJV; the peak rates are in
/// [`RobotMotion::joint_rates`].
pub fn circle_motion(
    robot: &profile::Robot,
    frequency_hz: f64,
    radius_m_at_ref: f64,
    ref_frequency_hz: f64,
    duration_s: f64,
) -> Result<RobotMotion, RobotError> {
    circle_motion_until(
        robot,
        frequency_hz,
        radius_m_at_ref,
        ref_frequency_hz,
        duration_s,
        &AtomicBool::new(false),
    )
}

/// [`circle_motion`], [`RobotError::Cancelled`] as soon as `stop` is set.
fn circle_motion_until(
    robot: &profile::Robot,
    frequency_hz: f64,
    radius_m_at_ref: f64,
    ref_frequency_hz: f64,
    duration_s: f64,
    stop: &AtomicBool,
) -> Result<RobotMotion, RobotError> {
    let mount = RobotMount::from_profile(robot)?;
    let schedule = SweepSchedule::single(frequency_hz, radius_m_at_ref, ref_frequency_hz, duration_s)?;
    let step = schedule.steps[0];
    let info = MotionInfo::Circle {
        frequency_hz,
        radius_m: step.radius_m,
        centripetal_m_s2: step.centripetal_m_s2(),
    };
    circle_path_motion(&mount, schedule, info, stop)
}

/// Circles stepped over `steps` frequencies from `start_hz` to `stop_hz`, each
/// `dwell_s` long, cross-faded into each other ([`super::motion`]); the
/// schedule is in [`RobotMotion::schedule`].
#[allow(clippy::too_many_arguments)]
pub fn circle_sweep_motion(
    robot: &profile::Robot,
    start_hz: f64,
    stop_hz: f64,
    steps: usize,
    dwell_s: f64,
    settle_s: f64,
    radius_m_at_ref: f64,
    ref_frequency_hz: f64,
) -> Result<RobotMotion, RobotError> {
    let never = AtomicBool::new(false);
    let sweep = (start_hz, stop_hz, steps, dwell_s, settle_s, radius_m_at_ref, ref_frequency_hz);
    circle_sweep_motion_until(robot, sweep, &never)
}

/// [`circle_sweep_motion`] (its arguments in order after `robot`),
/// [`RobotError::Cancelled`] as soon as `stop` is set.
fn circle_sweep_motion_until(
    robot: &profile::Robot,
    (start_hz, stop_hz, steps, dwell_s, settle_s, radius_m_at_ref, ref_frequency_hz): (
        f64,
        f64,
        usize,
        f64,
        f64,
        f64,
        f64,
    ),
    stop: &AtomicBool,
) -> Result<RobotMotion, RobotError> {
    let mount = RobotMount::from_profile(robot)?;
    let schedule = SweepSchedule::linear(
        start_hz,
        stop_hz,
        steps,
        dwell_s,
        settle_s,
        radius_m_at_ref,
        ref_frequency_hz,
    )?;
    circle_path_motion(&mount, schedule.clone(), MotionInfo::CircleSweep { schedule }, stop)
}

/// Recorded joint angles (section 3.4) as the base excitation, with the
/// profile's bending axis. The rows are checked on reading
/// ([`super::joints_csv`]) and the spline-resampled trajectory again, since a
/// cubic spline can overshoot between rows that are inside Table 1
/// ([`RobotError::SplineOutsideLimits`]); the motion starts at the first
/// row's time.
pub fn joint_csv_motion(robot: &profile::Robot, path: &Path) -> Result<RobotMotion, RobotError> {
    joint_csv_motion_until(robot, path, &AtomicBool::new(false))
}

/// [`joint_csv_motion`] that stops generating as soon as `stop` is set
/// ([`RobotError::Cancelled`]; the file is read and its spline set up first,
/// both bounded by the input's size cap).
pub fn joint_csv_motion_until(
    robot: &profile::Robot,
    path: &Path,
    stop: &AtomicBool,
) -> Result<RobotMotion, RobotError> {
    if stop.load(Ordering::Relaxed) {
        return Err(RobotError::Cancelled);
    }
    let mount = RobotMount::from_profile(robot)?;
    let samples = read_joints_csv(path)?;
    let grid = samples.resampler(BASE_SAMPLE_RATE_HZ);
    let t0 = samples.times_s[0];
    let info = MotionInfo::JointCsv { path: path.to_path_buf(), rows: samples.joints.len() };
    let n = grid.samples();
    RobotMotion::build(Source::Joints(JointSource::Recording(grid)), n, &mount, Checks::Limits, info, stop)
        .map_err(|e| spline_outside_limits(e, path, t0))
}

/// A limit error of the resampled recording, with the file and the file's time.
fn spline_outside_limits(e: RobotError, path: &Path, t0: f64) -> RobotError {
    let (joint, time_s, problem) = match e {
        RobotError::JointOutOfRange { joint, value_deg, limit_deg, time_s } => (
            joint,
            time_s.unwrap_or(0.0),
            format!("to {value_deg:.3} deg, outside its range ±{limit_deg} deg"),
        ),
        RobotError::JointRateExceeded { joint, value_deg_s, limit_deg_s, time_s } => {
            (joint, time_s, format!("to {value_deg_s:.3} deg/s, above its maximum {limit_deg_s} deg/s"))
        }
        other => return other,
    };
    RobotError::SplineOutsideLimits { path: path.to_path_buf(), joint, time_s: t0 + time_s, problem }
}

/// The robot kinds of [`profile::Excitation`] as a [`RobotMotion`]; `None` for
/// the shaker kinds. `duration_s` is the length of a single circle at full
/// radius, after which it fades out to rest over its fade-in length (2
/// periods); a sweep's windows last `steps · dwell_s`, followed by the same
/// fade-out; a joint move and a recording last their own length.
/// A JointCsv path is relative to `base_dir` (the profile's directory).
pub fn robot_motion_from_profile(
    exc: &profile::Excitation,
    robot: &profile::Robot,
    duration_s: f64,
    base_dir: &Path,
) -> Result<Option<RobotMotion>, RobotError> {
    robot_motion_from_profile_until(exc, robot, duration_s, base_dir, &AtomicBool::new(false))
}

/// [`robot_motion_from_profile`] that stops generating as soon as `stop` is
/// set ([`RobotError::Cancelled`]): a long motion (minutes of circles, a long
/// recording) takes seconds to build, and a signal must not wait for it.
pub fn robot_motion_from_profile_until(
    exc: &profile::Excitation,
    robot: &profile::Robot,
    duration_s: f64,
    base_dir: &Path,
    stop: &AtomicBool,
) -> Result<Option<RobotMotion>, RobotError> {
    use profile::Excitation as E;
    let motion = match exc {
        E::JointMove { joint, angle_deg, velocity_deg_s } => {
            joint_move_motion_until(robot, *joint, *angle_deg, *velocity_deg_s, stop)?
        }
        E::RobotCircle { frequency_hz, radius_m_at_ref, ref_frequency_hz } => {
            circle_motion_until(robot, *frequency_hz, *radius_m_at_ref, *ref_frequency_hz, duration_s, stop)?
        }
        E::RobotCircleSweep {
            start_hz,
            stop_hz,
            steps,
            dwell_s,
            settle_s,
            radius_m_at_ref,
            ref_frequency_hz,
        } => circle_sweep_motion_until(
            robot,
            (*start_hz, *stop_hz, *steps, *dwell_s, *settle_s, *radius_m_at_ref, *ref_frequency_hz),
            stop,
        )?,
        E::JointCsv { path } => joint_csv_motion_until(robot, &base_dir.join(path), stop)?,
        E::Sine { .. } | E::SteppedSine { .. } | E::Chirp { .. } | E::Csv { .. } => return Ok(None),
    };
    Ok(Some(motion))
}

/// [`robot_motion_from_profile`] boxed for [`crate::bench::Bench::set_base_motion`].
pub fn from_profile(
    exc: &profile::Excitation,
    robot: &profile::Robot,
    duration_s: f64,
    base_dir: &Path,
) -> Result<Option<Box<dyn BaseMotion>>, RobotError> {
    Ok(robot_motion_from_profile(exc, robot, duration_s, base_dir)?
        .map(|m| Box::new(std::sync::Arc::new(m).player()) as Box<dyn BaseMotion>))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::trajectory::JointTrajectory;
    use std::f64::consts::TAU;

    /// Four rows of joint `joint` (1-based) at 1 s spacing from `t0`, the other
    /// joints at the mount pose, written to a temporary file.
    fn recording(joint: usize, values_deg: [f64; 4], t0: f64) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("rec.csv");
        let mut text = String::from("time_s,a1,a2,a3,a4,a5,a6,a7\n");
        for (k, v) in values_deg.iter().enumerate() {
            let mut q = crate::robot::DEFAULT_MOUNT_JOINTS_DEG;
            q[joint - 1] = *v;
            let row: Vec<String> = q.iter().map(f64::to_string).collect();
            text.push_str(&format!("{},{}\n", t0 + k as f64, row.join(",")));
        }
        std::fs::write(&file, text).expect("write");
        (dir, file)
    }

    /// The base samples as they were computed before the motion was streamed:
    /// the whole joint trajectory first, then every position and axis, then
    /// the accelerations and their running integrals.
    fn whole_trajectory_samples(traj: &JointTrajectory, mount: &RobotMount) -> Vec<(f64, f64, f64)> {
        let b = mount.bending_axis_flange.into_inner();
        let poses: Vec<_> = traj.joints.iter().map(flange_pose).collect();
        let p: Vec<_> = poses.iter().map(|x| x.translation.vector).collect();
        let axis: Vec<_> = poses.iter().map(|x| x.rotation * b).collect();
        whole_samples(&p, &axis)
    }

    /// The base samples of whole arrays of flange positions and bending axes
    /// at 1 kHz (second differences, then their running integrals).
    fn whole_samples(p: &[Vector3<f64>], axis: &[Vector3<f64>]) -> Vec<(f64, f64, f64)> {
        let n = p.len();
        let h = 1.0 / BASE_SAMPLE_RATE_HZ;
        let accel: Vec<f64> = (0..n)
            .map(|k| {
                let d2 = match k {
                    0 => 2.0 * p[0] - 5.0 * p[1] + 4.0 * p[2] - p[3],
                    _ if k == n - 1 => 2.0 * p[k] - 5.0 * p[k - 1] + 4.0 * p[k - 2] - p[k - 3],
                    _ => p[k + 1] - 2.0 * p[k] + p[k - 1],
                };
                axis[k].dot(&d2) / (h * h)
            })
            .collect();
        let mut out = vec![(accel[0], axis[0].dot(&(-3.0 * p[0] + 4.0 * p[1] - p[2])) / (2.0 * h), 0.0)];
        for k in 0..n - 1 {
            let (a0, v, d) = out[k];
            let a1 = accel[k + 1];
            out.push((a1, v + 0.5 * h * (a0 + a1), d + v * h + h * h * (2.0 * a0 + a1) / 6.0));
        }
        out
    }

    /// The state between samples from the whole arrays, written out on its
    /// own: interval `k` holds `k·dt ≤ t < (k + 1)·dt` (rounded products), the
    /// acceleration is linear over it and the cubic is evaluated by Horner's
    /// scheme from sample `k`.
    fn whole_trajectory_state(samples: &[(f64, f64, f64)], t: f64) -> BaseState {
        let dt = 1.0 / BASE_SAMPLE_RATE_HZ;
        if t.is_nan() || t <= 0.0 {
            return BaseState::default();
        }
        let last = samples.len() - 1;
        if t >= last as f64 * dt {
            return BaseState { displacement_m: samples[last].2, velocity_m_s: 0.0, acceleration_m_s2: 0.0 };
        }
        let mut k = ((t / dt).floor() as usize).min(last - 1);
        while k > 0 && k as f64 * dt > t {
            k -= 1;
        }
        while (k + 1) as f64 * dt <= t {
            k += 1;
        }
        let tau = t - k as f64 * dt;
        let ((a0, v, d), a1) = (samples[k], samples[k + 1].0);
        let slope = (a1 - a0) / dt;
        BaseState {
            displacement_m: d + tau * (v + tau * (0.5 * a0 + tau * (slope / 6.0))),
            velocity_m_s: v + tau * (a0 + tau * (0.5 * slope)),
            acceleration_m_s2: a0 + tau * slope,
        }
    }

    /// The circle's base samples from the whole array of its closed-form
    /// offsets (world frame, from the mounting point) on the mount's bending axis.
    fn closed_form_circle_samples(
        schedule: &SweepSchedule,
        mount: &RobotMount,
        n: usize,
    ) -> Vec<(f64, f64, f64)> {
        // At the tracker's instants, `k · (1 / rate)`.
        let p: Vec<_> = (0..n).map(|k| schedule.offset(k as f64 * (1.0 / BASE_SAMPLE_RATE_HZ))).collect();
        let axis = flange_pose(&mount.joints).rotation * mount.bending_axis_flange.into_inner();
        whole_samples(&p, &vec![axis; n])
    }

    #[test]
    fn streamed_circle_is_its_closed_form_samples_bit_for_bit_whatever_the_cache() {
        // A 2.6 s circle at 3.59 Hz (2 s + the 0.557 s fade-out): 2558 samples.
        let robot = RobotMount::default().to_profile();
        let mount = RobotMount::from_profile(&robot).expect("mount");
        let schedule = SweepSchedule::single(3.59, 0.0015, 3.59, 2.0).expect("valid");
        let path = CirclePath { mount: flange_pose(&mount.joints), schedule: schedule.clone() };
        let traj = crate::robot::trajectory::track_path(&path, &mount.joints, BASE_SAMPLE_RATE_HZ)
            .expect("reachable");
        let n = traj.joints.len();
        assert_eq!(n, 2558);
        let want = closed_form_circle_samples(&schedule, &mount, n);
        // The samples of the tracked joints' forward kinematics (what the
        // motion was built from before): the same to the tracker's residual
        // (≤ 1e-11 m a sample, divided by h² = 1e-6 s² in a second
        // difference). Measured: 9.8e-6 m/s² at most, 1.3e-5 of the 0.763 m/s²
        // amplitude; its running integrals 3.9e-9 m/s and 7.5e-9 m (5e-6 of the
        // 1.5 mm radius).
        let tracked = whole_trajectory_samples(&traj, &mount);
        let worst = want.iter().zip(&tracked).map(|(w, t)| (w.0 - t.0).abs()).fold(0.0, f64::max);
        assert!(worst < 2e-5 && worst > 0.0, "largest acceleration difference {worst} m/s²");
        let (dv, dd) = want
            .iter()
            .zip(&tracked)
            .fold((0.0f64, 0.0f64), |(v, d), (w, t)| (v.max((w.1 - t.1).abs()), d.max((w.2 - t.2).abs())));
        assert!(dv < 1e-8 && dd < 2e-8, "velocity {dv} m/s, displacement {dd} m");
        let rates = traj.check_limits().expect("inside Table 1");
        let info = MotionInfo::CircleSweep { schedule: schedule.clone() };
        // Everything cached, the cache ending inside the second window, nothing cached.
        for cache in [CACHED_SAMPLES, 1500, 0] {
            let m = circle_path_motion_caching(
                &mount,
                schedule.clone(),
                info.clone(),
                cache,
                &AtomicBool::new(false),
            )
            .expect("valid");
            assert_eq!(m.accel.len(), n.min(cache));
            assert_eq!(m.resume.is_some(), cache < n);
            // The peak rates of the whole track, to the sampling's phase over
            // one period (`circle_limits`): (2π·3.59 Hz·1 ms)²/8 = 6.4e-5 of
            // the largest. Joint 3 barely moves (0.019 °/s; its rate has
            // harmonics): 1.8e-6 °/s below, 9.4e-5 of its own.
            let largest = rates.peak_deg_s.iter().copied().fold(0.0, f64::max);
            for j in 0..JOINTS {
                let (whole, got) = (rates.peak_deg_s[j], m.joint_rates().peak_deg_s[j]);
                assert!((got - whole).abs() < 6.4e-5 * largest, "joint {}: {got} vs {whole}", j + 1);
            }
            let m = std::sync::Arc::new(m);
            let player = m.player();
            // At a 1500 Hz loop's sample and mid-period instants, the state
            // the whole trajectory gave (the cubic on the same samples).
            for i in 0..2 * 3000 * n / 1000 {
                let t = i as f64 / 3000.0;
                assert_eq!(player.state(t), whole_trajectory_state(&want, t), "t {t}, cache {cache}");
            }
            // Walking the half-period grid as the bench does (h = T/2 at
            // 1500 Hz, three reads an interval), past the end: the same numbers.
            let mut walker = m.player();
            let h = 0.5 / 1500.0;
            for j in 0..(3000 * n / 1000 / 2 + 10) as u64 {
                let (mid, end) = walker.period_on_grid(j, h);
                let (t1, t2) = ((2 * j + 1) as f64 * h, (2 * j + 2) as f64 * h);
                assert_eq!(mid, whole_trajectory_state(&want, t1), "t {t1}, cache {cache}");
                assert_eq!(end, whole_trajectory_state(&want, t2), "t {t2}, cache {cache}");
                assert_eq!(walker.state_on_grid(2 * j + 2, h), end);
            }
            // Backwards past the cache: regenerated, still the same numbers.
            let t = 1.7003;
            assert_eq!(player.state(t), whole_trajectory_state(&want, t), "cache {cache}");
            let end = player.state(10.0);
            assert_eq!((end.displacement_m, end.velocity_m_s), (want[n - 1].2, 0.0));
            // A second player sees the same numbers from the start.
            let other = m.player();
            let t = 0.4567;
            assert_eq!(other.state(t), m.player().state(t));
        }
    }

    #[test]
    fn the_interval_of_an_instant_is_between_its_two_rounded_sample_times() {
        let robot = RobotMount::default().to_profile();
        let m = circle_motion(&robot, 3.59, 0.0015, 3.59, 1.0).expect("feasible");
        let dt = 1.0 / BASE_SAMPLE_RATE_HZ;
        let near = |t: f64| [t, f64::from_bits(t.to_bits() + 1), f64::from_bits(t.to_bits() - 1)];
        let mut times = Vec::new();
        for k in (1..30_000u64).chain([1 << 20, (1 << 24) + 7, 123_456_789, 1 << 40]) {
            let x = k as f64;
            for t in
                [x * dt, x / 1000.0, (x + 0.5) * dt, x / 3000.0, x * (1.0 / 3000.0), x * 1e-3 * (1.0 - 1e-16)]
            {
                times.extend(near(t));
            }
        }
        let mut on_knot = 0;
        for t in times {
            let Some(k) = m.interval_of(t) else {
                // On a 32-bit target (armv7 Raspberry Pi OS) an interval
                // past usize::MAX has no index: 2⁴⁰ samples, 35 years in.
                assert!(t / dt >= usize::MAX as f64, "t {t:e}: no interval");
                continue;
            };
            assert!(k as f64 * dt <= t && t < (k + 1) as f64 * dt, "t {t:e}: interval {k}");
            // Away from a sample time it is the floor of `t / dt`.
            let x = t / dt;
            if (x - x.round()).abs() > 1e-6 * x.max(1.0) {
                assert_eq!(k, x.floor() as usize, "t {t:e}");
            } else {
                on_knot += 1;
            }
        }
        assert!(on_knot > 100_000, "{on_knot} instants on a sample time");
        assert_eq!(m.interval_of(1e300), None);
    }

    #[test]
    fn steady_circle_samples_are_the_second_difference_of_its_sine() {
        // After the two-period fade-in the offset along world x (the default
        // mount's bending axis) is r sin ωt, whose second difference over
        // h is exactly −(4/h²) sin²(ωh/2) · r sin ωt: at 3.59 Hz and 1 kHz
        // (ωh = 0.0225566) 0.999958 of the centripetal (2πf)² r = 0.763 m/s².
        let robot = RobotMount::default().to_profile();
        let m = circle_motion(&robot, 3.59, 0.0015, 3.59, 3.0).expect("feasible");
        let (w, h, r) = (TAU * 3.59, 1e-3, 0.0015);
        let gain = 4.0 / (h * h) * (0.5 * w * h).sin().powi(2);
        assert!((gain / (w * w) - 0.999_958).abs() < 1e-6, "{}", gain / (w * w));
        for k in [600, 601, 777, 1000, 1500, 2345, 2999] {
            let t = k as f64 * h;
            let want = -gain * r * (w * t).sin();
            assert!((m.accel[k] - want).abs() < 1e-10, "sample {k}: {} vs {want}", m.accel[k]);
        }
        // The velocity and displacement integrate it from rest: at t = 2.5 s,
        // ω r cos ωt and r sin ωt to the integration's O(h²) (4e-5 of them).
        let s = m.state(2.5);
        assert!((s.velocity_m_s - w * r * (w * 2.5).cos()).abs() < 1e-4 * w * r, "{s:?}");
        assert!((s.displacement_m - r * (w * 2.5).sin()).abs() < 1e-4 * r, "{s:?}");
    }

    #[test]
    fn a_long_sweep_is_checked_on_its_fades_and_one_period_each_as_if_tracked_whole() {
        // Three circles of 6 s, 3 to 4 Hz: stretches of about 1 s at each
        // fade, 5 s apart, so the check tracks the first from the start, the
        // other two and the fade-out re-seeded, with their warm-ups: about
        // 6 700 of the 18 501 samples.
        let mount = RobotMount::default();
        let schedule = SweepSchedule::linear(3.0, 4.0, 3, 6.0, 2.0, 0.0015, 3.59).expect("valid");
        let path = CirclePath { mount: flange_pose(&mount.joints), schedule: schedule.clone() };
        let tracker = PathTracker::new(&path, &mount.joints, BASE_SAMPLE_RATE_HZ).expect("valid");
        let n = tracker.samples();
        let spans = circle_check_spans(&schedule, n);
        assert_eq!(spans.len(), 4, "{spans:?}");
        let whole = crate::robot::trajectory::track_path(&path, &mount.joints, BASE_SAMPLE_RATE_HZ)
            .expect("reachable")
            .check_limits()
            .expect("inside Table 1");
        let spanned = circle_limits(&path, &mount.joints, &AtomicBool::new(false)).expect("inside Table 1");
        // Every joint's peak rate within the sampling-phase bound of the
        // largest, (2π·4 Hz·1 ms)²/8 = 7.9e-5 (measured with a 2000-sample
        // warm-up: 3e-12 above on joints 2, 4, 6 and the same on 1, 5, 7; joint 3,
        // 0.033 °/s, 5e-5 of its own below).
        let bound = (TAU * 4.0 * 1e-3f64).powi(2) / 8.0;
        let largest = whole.peak_deg_s.iter().copied().fold(0.0, f64::max);
        for j in 0..JOINTS {
            let (a, b) = (whole.peak_deg_s[j], spanned.peak_deg_s[j]);
            assert!(b <= a + 1e-9 * largest && b >= a - bound * largest, "joint {}: {b} vs {a}", j + 1);
        }
        // A sweep too large for joint rates is still refused (the whole track's error).
        let big = SweepSchedule::linear(1.5, 1.6, 2, 5.0, 2.0, 0.02, 3.59).expect("valid");
        let path = CirclePath { mount: flange_pose(&mount.joints), schedule: big };
        match circle_limits(&path, &mount.joints, &AtomicBool::new(false)) {
            Err(RobotError::JointRateExceeded { .. }) => {}
            other => panic!("expected a rate refusal, got {other:?}"),
        }
    }

    // The natural cubic spline through (0, 0), (1, c), (2, c), (3, 0), 1 s apart:
    // the interior second derivatives solve (2/3) M₁ + (1/6) M₂ = c − 2c + 0 and
    // its mirror image, so M₁ = M₂ = −(6/5) c = −1.2 c. On [0, 1]
    // S(t) = c t + (t³ − t) M/6 = 1.2 c t − 0.2 c t³, so S'(0) = 1.2 c per
    // second; at t = 1.5 (a = b = ½) S = c + 2·(⅛ − ½)·M/6 = c + 0.15 c = 1.15 c.

    #[test]
    fn a_stop_flag_already_set_cancels_every_kind_of_motion_before_its_first_sample() {
        let robot = RobotMount::default().to_profile();
        let stop = AtomicBool::new(true);
        let (_dir, file) = recording(2, [45.0, 46.0, 47.0, 48.0], 0.0);
        let kinds = [
            profile::Excitation::JointMove { joint: 1, angle_deg: 10.0, velocity_deg_s: 98.0 },
            profile::Excitation::RobotCircle {
                frequency_hz: 3.59,
                radius_m_at_ref: 0.0015,
                ref_frequency_hz: 3.59,
            },
            profile::Excitation::RobotCircleSweep {
                start_hz: 1.5,
                stop_hz: 6.75,
                steps: 3,
                dwell_s: 10.0,
                settle_s: 5.0,
                radius_m_at_ref: 0.0015,
                ref_frequency_hz: 3.59,
            },
            profile::Excitation::JointCsv { path: file.to_string_lossy().into_owned() },
        ];
        for exc in &kinds {
            match robot_motion_from_profile_until(exc, &robot, 5.0, Path::new("."), &stop) {
                Err(RobotError::Cancelled) => {}
                other => panic!("{}: expected Cancelled, got {other:?}", exc.kind_name()),
            }
            // The same motion unstopped is built (so the refusal above was the flag's).
            robot_motion_from_profile(exc, &robot, 5.0, Path::new(".")).expect("feasible").expect("robot");
        }
        // A circle's limit check stopped is not retried over the whole track.
        let mount = RobotMount::default();
        let schedule = SweepSchedule::linear(1.5, 6.75, 3, 10.0, 5.0, 0.0015, 3.59).expect("valid");
        let path = CirclePath { mount: flange_pose(&mount.joints), schedule };
        assert!(matches!(circle_limits(&path, &mount.joints, &stop), Err(RobotError::Cancelled)));
    }

    #[test]
    fn recording_whose_spline_overshoots_the_range_is_refused() {
        // Joint 4 rows 0, 120, 120, 0°: every row at most on the ±120° limit and
        // every row-to-row rate 120°/s below its 130°/s, but the spline between
        // the two 120° rows rises to 1.15·120 = 138°. Starts at t = 10 s in the
        // file: the error gives the file's own time, just after 11 s.
        let (_dir, file) = recording(4, [0.0, 120.0, 120.0, 0.0], 10.0);
        read_joints_csv(&file).expect("every row is inside Table 1");
        let robot = RobotMount::default().to_profile();
        match joint_csv_motion(&robot, &file) {
            Err(RobotError::SplineOutsideLimits { joint: 4, time_s, ref problem, .. }) => {
                assert!(time_s > 11.0 && time_s < 11.01, "{time_s}");
                assert!(problem.contains("±120 deg"), "{problem}");
            }
            other => panic!("expected joint 4 refused, got {other:?}"),
        }
        let msg = joint_csv_motion(&robot, &file).expect_err("refused").to_string();
        assert!(msg.contains("rec.csv") && msg.contains("joint 4") && msg.contains("spline"), "{msg}");
    }

    #[test]
    fn recording_whose_spline_is_too_fast_is_refused() {
        // Joint 1 rows −45, 45, 45, −45° (c = 90° on top of −45°): rows inside
        // ±170°, row-to-row rates 90°/s below its 98°/s, but the spline's end
        // slopes are 1.2·90 = 108°/s; its peak −45 + 1.15·90 = 58.5° is in range.
        let (_dir, file) = recording(1, [-45.0, 45.0, 45.0, -45.0], 0.0);
        read_joints_csv(&file).expect("every row is inside Table 1");
        let robot = RobotMount::default().to_profile();
        match joint_csv_motion(&robot, &file) {
            Err(RobotError::SplineOutsideLimits { joint: 1, time_s, ref problem, .. }) => {
                // One-sided difference over the first (or last) 1 ms:
                // 108 − 0.2·90·(1e-3)² ≈ 108 − 2e-5.
                assert!(!(0.01..=2.99).contains(&time_s), "{time_s}");
                let rate: f64 = problem
                    .trim_start_matches("to ")
                    .split(' ')
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("a rate in the message");
                assert!((rate - 108.0).abs() < 0.01, "{problem}");
                assert!(problem.contains("98 deg/s"), "{problem}");
            }
            other => panic!("expected joint 1 refused, got {other:?}"),
        }
    }
}
