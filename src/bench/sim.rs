//! The simulated bench: the modal plant of docs/model.md §3 behind the signal
//! chain of [`super::chain`], stepped with the exact zero-order hold
//! ([`state_space::zoh`]) at the control period.
//!
//! Each [`Bench::read`] (the sample instant `t_k`):
//!
//! 1. advances the plant from `t_{k−1}` to `t_k` with the actuator volts held
//!    over that period and the base acceleration evaluated at the middle of
//!    the period (`t_{k−1} + T/2`: second-order accurate for a smooth motion);
//! 2. latches the command written since the previous read, to apply over
//!    `[t_k, t_{k+1})` (the one-sample delay of docs/model.md §3);
//! 3. samples the sensor voltage through the chain.
//!
//! The plant input is `u = applied[0] − applied[1]`: channel `i` drives the
//! actuator opposite sensor `i`, so with `u = Kp v` (Eq 17) the wiring is the
//! stabilising one of `model/mod.rs`.
//!
//! Base motion. The relative coordinates see only the base acceleration, so a
//! jump in base *velocity* (a motion that starts from rest with a velocity,
//! like `sin`, or `set_base_motion(None)`, which stops the base dead) is an
//! impulse of acceleration. The bench applies it exactly at the switch:
//! `Ṗₙ ← Ṗₙ − Γₙ Δv_b`. The base displacement stays continuous: a new motion
//! starts from wherever the base is (its displacement is taken relative to its
//! own value at its start). A motion with a [`BaseMotion::duration_s`] is
//! stopped the same way at the first sample instant at or after its end, with
//! `Δv_b` from [`BaseMotion::end_velocity_m_s`] (the velocity just before the
//! end: at the end itself `state` already reports the hold state at rest), so
//! a motion that ends by itself kicks the link exactly as an explicit
//! `set_base_motion(None)` at that instant. A switch whose outgoing or
//! incoming base state is not finite (NaN velocity from a broken motion) is
//! refused with an error and changes nothing: the plant state stays finite.
//! Inside a motion the base must be smooth; the excitation module's motions are.
//!
//! The plant starts at rest at `t_0 = 0`; the first `read` returns the sample
//! at `t_1 = T`. The per-tick path works on flat arrays and allocates nothing.

use super::chain::SignalChain;
use super::{ActuatorCommand, BaseMotion, BaseState, Bench, BenchError, PlantTruth, SensorReading};
use crate::model::state_space::{self, ContinuousPlant, INPUT_BASE_ACCEL, INPUT_U};
use crate::model::ModalModel;
use crate::profile;

const DEVICE: &str = "simulated bench";

fn invalid(message: String) -> BenchError {
    BenchError::Device { device: DEVICE.into(), message }
}

struct ActiveMotion {
    motion: Box<dyn BaseMotion>,
    /// Sample index at which the motion's own time is 0.
    start_tick: u64,
    /// Added to the motion's displacement so the base is continuous at the start.
    offset_m: f64,
    /// First sample index at or after the motion's end.
    end_tick: Option<u64>,
}

/// The simulated twin of the bench.
pub struct SimBench {
    /// Φ, Γ, the tip's output row and the state.
    plant: Plant,
    /// Γₙ per mode, for the velocity-jump impulses.
    participation: Vec<f64>,
    /// Per mode: ωₙ (rad/s) and the tip's shape φₙ(L), for the energy bound.
    omega_and_tip: Vec<(f64, f64)>,
    period_s: f64,
    /// Index of the current sample instant: the plant is at `t = tick · T`.
    tick: u64,
    chain: SignalChain,
    /// Volts applied over `[t_k, t_{k+1})`.
    applied: [f64; 2],
    /// Volts applied over the period that ended at `t_k` (for the truth).
    last_applied: [f64; 2],
    /// Volts written since the last read, latched at the next one.
    pending: [f64; 2],
    motion: Option<ActiveMotion>,
    /// Base displacement while no motion is active, m.
    held_base_m: f64,
    /// The base at the current sample instant (what the truth reports),
    /// updated with the plant so the motion is evaluated on its grid.
    base_now: BaseState,
    modes: usize,
}

impl SimBench {
    /// A simulated bench for `model` behind `chain`, stepped at `sample_rate_hz`.
    /// The actuators are limited only by the drivers (350 V); see
    /// [`SimBench::with_chain`] to pass a chain with a lower limit.
    pub fn new(model: &ModalModel, chain: &profile::Chain, sample_rate_hz: f64) -> Result<Self, BenchError> {
        Self::with_chain(model, SignalChain::new(chain)?, sample_rate_hz)
    }

    /// The simulated bench of a profile: its chain, held to the controller's
    /// `actuator_limit_v` as well, at the controller's `sample_rate_hz`.
    pub fn from_profile(model: &ModalModel, profile: &profile::Profile) -> Result<Self, BenchError> {
        let chain = SignalChain::for_profile(&profile.chain, &profile.controller)?;
        Self::with_chain(model, chain, profile.controller.sample_rate_hz)
    }

    pub fn with_chain(
        model: &ModalModel,
        chain: SignalChain,
        sample_rate_hz: f64,
    ) -> Result<Self, BenchError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(invalid(format!("sample rate {sample_rate_hz} Hz: must be a positive number")));
        }
        if model.modes.is_empty() {
            return Err(invalid("the modal model has no modes: build it with at least one".into()));
        }
        check_model(model)?;
        chain.check_rate(sample_rate_hz)?;
        let period_s = 1.0 / sample_rate_hz;
        let plant = ContinuousPlant::from_model(model);
        let d = state_space::zoh(&plant, period_s);
        let dim = plant.state_dim();
        let mut phi = Vec::with_capacity(dim * dim);
        for r in 0..dim {
            phi.extend((0..dim).map(|c| d.phi[(r, c)]));
        }
        if phi.iter().any(|v| !v.is_finite()) {
            return Err(invalid(format!("the discretised plant at {sample_rate_hz} Hz is not finite")));
        }
        let plant = Plant::new(Dynamic {
            dim,
            phi,
            gamma_u: d.gamma.column(INPUT_U).iter().copied().collect(),
            gamma_a: d.gamma.column(INPUT_BASE_ACCEL).iter().copied().collect(),
            c_tip: plant.c_tip.iter().copied().collect(),
            x: vec![0.0; dim],
            scratch: vec![0.0; dim],
        });
        Ok(Self {
            plant,
            participation: model.modes.iter().map(|m| m.participation).collect(),
            omega_and_tip: model.modes.iter().map(|m| (m.omega(), m.tip_shape)).collect(),
            period_s,
            tick: 0,
            chain,
            applied: [0.0; 2],
            last_applied: [0.0; 2],
            pending: [0.0; 2],
            motion: None,
            held_base_m: 0.0,
            base_now: BaseState::default(),
            modes: model.modes.len(),
        })
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Time of the current sample instant, s.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.period_s
    }

    pub fn chain(&self) -> &SignalChain {
        &self.chain
    }

    /// The plant state `[P₁, Ṗ₁, …, P_N, Ṗ_N, v]`.
    pub fn state(&self) -> &[f64] {
        self.plant.state()
    }

    /// Set mode `mode`'s coordinate (m·√kg) and its rate (m·√kg/s), e.g. for a
    /// free decay. The relative tip moves by `φₙ(L)·p`.
    pub fn set_modal_state(&mut self, mode: usize, p: f64, p_dot: f64) -> Result<(), BenchError> {
        if mode >= self.modes {
            return Err(invalid(format!("mode {mode} does not exist: the model has {} mode(s)", self.modes)));
        }
        if !(p.is_finite() && p_dot.is_finite()) {
            return Err(invalid(format!("modal state ({p}, {p_dot}) must be finite")));
        }
        let x = self.plant.state_mut();
        x[2 * mode] = p;
        x[2 * mode + 1] = p_dot;
        Ok(())
    }

    /// Set the sensor voltage state (channel 0), V.
    pub fn set_sensor_voltage(&mut self, v: f64) -> Result<(), BenchError> {
        if !v.is_finite() {
            return Err(invalid(format!("sensor voltage {v} must be finite")));
        }
        let x = self.plant.state_mut();
        x[x.len() - 1] = v;
        Ok(())
    }

    /// Back to rest at `t = 0`: zero state, no motion, base at 0, actuators at
    /// 0 V, noise restarted from its seed.
    pub fn reset(&mut self) {
        self.plant.state_mut().fill(0.0);
        self.tick = 0;
        self.applied = [0.0; 2];
        self.last_applied = [0.0; 2];
        self.pending = [0.0; 2];
        self.motion = None;
        self.held_base_m = 0.0;
        self.base_now = BaseState::default();
        self.chain.reset();
    }

    /// Base state at sample index `tick` (absolute displacement).
    fn base_at_tick(&self, tick: u64) -> BaseState {
        match &self.motion {
            Some(m) => {
                let mut s = m.motion.state((tick - m.start_tick) as f64 * self.period_s);
                s.displacement_m += m.offset_m;
                s
            }
            None => BaseState { displacement_m: self.held_base_m, ..BaseState::default() },
        }
    }

    /// Switch the base at the current sample instant, applying the impulse of
    /// the velocity jump to the modal velocities.
    fn switch_motion(&mut self, next: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        let switched = self.switch_motion_now(next);
        self.base_now = self.base_at_tick(self.tick);
        switched
    }

    fn switch_motion_now(&mut self, next: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        let now = self.base_at_tick(self.tick);
        check_base_state(&now, "the current base motion is at")?;
        match next {
            Some(motion) => {
                let s0 = motion.state(0.0);
                check_base_state(&s0, "the new base motion starts at")?;
                let end_tick = self.end_tick(self.tick, motion.as_ref())?;
                let offset_m = now.displacement_m - s0.displacement_m;
                self.kick(s0.velocity_m_s - now.velocity_m_s);
                self.motion = Some(ActiveMotion { motion, start_tick: self.tick, offset_m, end_tick });
                // A motion shorter than half a period ends where it starts.
                self.end_motion_if_due()
            }
            None => {
                self.kick(-now.velocity_m_s);
                self.held_base_m = now.displacement_m;
                self.motion = None;
                Ok(())
            }
        }
    }

    /// The first sample index at or after the end of `motion` started at
    /// sample `start_tick` (`None`: it does not end by itself).
    fn end_tick(&self, start_tick: u64, motion: &dyn BaseMotion) -> Result<Option<u64>, BenchError> {
        match motion.duration_s() {
            Some(d) if d.is_finite() && d >= 0.0 => {
                Ok(Some(start_tick + (d / self.period_s * (1.0 - 1e-12)).ceil() as u64))
            }
            Some(d) => Err(invalid(format!("base motion duration {d} s must be ≥ 0"))),
            None => Ok(None),
        }
    }

    /// A copy of this bench as it is now (plant, chain with its noise
    /// generator, actuators, base) whose base motion is the present one
    /// brought to rest at `stop_s` of its own time over `ramp_s`
    /// ([`BaseMotion::restopped`]): the bench a run that had started that
    /// stopping motion at the same tick would have now, bit for bit, as long
    /// as nothing so far reached `stop_s`. The end tick is the one
    /// [`Bench::set_base_motion`] gives a motion started at the motion's
    /// start tick. Refused when there is no motion, when it has ended, when
    /// the bench has already stepped to `stop_s` (its latest grid instant,
    /// `2(k − k₀)·T/2` after the motion's start, is not before it), or when
    /// the motion cannot be restopped.
    pub fn restopped(&self, stop_s: f64, ramp_s: f64) -> Result<Self, BenchError> {
        let Some(m) = &self.motion else {
            return Err(invalid("no base motion to bring to rest: the fork needs a running motion".into()));
        };
        if m.end_tick.is_some_and(|end| self.tick >= end) {
            return Err(invalid("the base motion has already ended: it cannot be stopped later".into()));
        }
        let latest_s = (2 * (self.tick - m.start_tick)) as f64 * (0.5 * self.period_s);
        if latest_s >= stop_s || stop_s.is_nan() {
            return Err(invalid(format!(
                "the bench has reached {latest_s} s of its base motion: a stop at {stop_s} s is in the past"
            )));
        }
        let motion = m.motion.restopped(stop_s, ramp_s).ok_or_else(|| {
            invalid(format!("the base motion cannot be brought to rest at {stop_s} s from where it is"))
        })?;
        let end_tick = self.end_tick(m.start_tick, motion.as_ref())?;
        if end_tick.is_some_and(|end| self.tick >= end) {
            return Err(invalid(format!("a stop at {stop_s} s would have ended the motion already")));
        }
        let motion = Some(ActiveMotion { motion, start_tick: m.start_tick, offset_m: m.offset_m, end_tick });
        Ok(Self {
            plant: self.plant.clone(),
            participation: self.participation.clone(),
            omega_and_tip: self.omega_and_tip.clone(),
            period_s: self.period_s,
            tick: self.tick,
            chain: self.chain.clone(),
            applied: self.applied,
            last_applied: self.last_applied,
            pending: self.pending,
            motion,
            held_base_m: self.held_base_m,
            base_now: self.base_now,
            modes: self.modes,
        })
    }

    /// Stop a motion that has reached its end, from the velocity it had just
    /// before the end (its `state` at the end already reports rest).
    #[cold]
    fn end_motion_if_due(&mut self) -> Result<(), BenchError> {
        let Some(m) = &self.motion else { return Ok(()) };
        if m.end_tick.is_none_or(|end| self.tick < end) {
            return Ok(());
        }
        let mut now = self.base_at_tick(self.tick);
        if let Some(v) = m.motion.end_velocity_m_s() {
            now.velocity_m_s = v;
        }
        check_base_state(&now, "the base motion ends at")?;
        self.kick(-now.velocity_m_s);
        self.held_base_m = now.displacement_m;
        self.motion = None;
        Ok(())
    }

    /// A base velocity jump `Δv`: an acceleration impulse `Δv δ(t)`, so
    /// `P̈ = −Γ a_b` makes `Ṗ` jump by `−Γ Δv`.
    fn kick(&mut self, dv: f64) {
        let x = self.plant.state_mut();
        for (n, gamma) in self.participation.iter().enumerate() {
            x[2 * n + 1] -= gamma * dv;
        }
    }

    fn step(&mut self) -> Result<(), BenchError> {
        let half_period_s = 0.5 * self.period_s;
        // Mid-period, (j + ½)·T = (2j + 1)·T/2 on the half-period grid, and the
        // next sample instant, (2j + 2)·T/2 (used unless the motion ends there).
        let (a_b, at_sample) = match &mut self.motion {
            Some(m) => {
                let (mid, end) = m.motion.period_on_grid(self.tick - m.start_tick, half_period_s);
                let a = mid.acceleration_m_s2;
                // A motion that returns NaN must not poison the plant.
                (if a.is_finite() { a } else { 0.0 }, end)
            }
            None => (0.0, BaseState::default()),
        };
        let u = self.applied[0] - self.applied[1];
        self.plant.advance(u, a_b);
        self.tick += 1;
        self.last_applied = self.applied;
        // At the sample instant the motion ends, so that the truth of this
        // sample and any switch from here on see the base already at rest.
        let ended = match &self.motion {
            Some(m) if m.end_tick.is_some_and(|end| self.tick >= end) => self.end_motion_if_due(),
            _ => Ok(()),
        };
        self.base_now = match &self.motion {
            Some(m) => {
                let mut s = at_sample;
                s.displacement_m += m.offset_m;
                s
            }
            None => BaseState { displacement_m: self.held_base_m, ..BaseState::default() },
        };
        ended
    }
}

/// The discretised plant: Φ (row-major), Γ_u, Γ_a, the tip's output row
/// and the state `[P₁, Ṗ₁, …, P_N, Ṗ_N, v]`. One, two and three modes have
/// their sizes known at compile time (the products unrolled, no bounds
/// checks, no indirection); every size sums the same terms in the same order.
#[derive(Debug, Clone)]
// One per bench, kept inline on purpose: the per-tick arrays without an indirection.
#[allow(clippy::large_enum_variant)]
enum Plant {
    Modes1(Fixed<3>),
    Modes2(Fixed<5>),
    Modes3(Fixed<7>),
    Any(Dynamic),
}

#[derive(Debug, Clone)]
struct Fixed<const D: usize> {
    phi: [[f64; D]; D],
    gamma_u: [f64; D],
    gamma_a: [f64; D],
    c_tip: [f64; D],
    x: [f64; D],
}

#[derive(Debug, Clone)]
struct Dynamic {
    dim: usize,
    /// Row-major `dim × dim`.
    phi: Vec<f64>,
    gamma_u: Vec<f64>,
    gamma_a: Vec<f64>,
    c_tip: Vec<f64>,
    x: Vec<f64>,
    scratch: Vec<f64>,
}

impl<const D: usize> Fixed<D> {
    /// `d`'s plant if it has `D` states.
    fn from(d: &Dynamic) -> Option<Self> {
        if d.dim != D || d.c_tip.len() != D {
            return None;
        }
        let mut phi = [[0.0; D]; D];
        for (r, row) in phi.iter_mut().enumerate() {
            row.copy_from_slice(&d.phi[r * D..(r + 1) * D]);
        }
        Some(Self {
            phi,
            gamma_u: d.gamma_u.as_slice().try_into().ok()?,
            gamma_a: d.gamma_a.as_slice().try_into().ok()?,
            c_tip: d.c_tip.as_slice().try_into().ok()?,
            x: d.x.as_slice().try_into().ok()?,
        })
    }

    /// `x ← Φ x + Γ_u u + Γ_a a_b`.
    #[inline(always)]
    fn advance(&mut self, u: f64, a_b: f64) {
        let mut next = [0.0; D];
        for (r, (out, row)) in next.iter_mut().zip(&self.phi).enumerate() {
            let mut acc = self.gamma_u[r] * u + self.gamma_a[r] * a_b;
            for (p, x) in row.iter().zip(&self.x) {
                acc += p * x;
            }
            *out = acc;
        }
        self.x = next;
    }
}

impl Dynamic {
    fn advance(&mut self, u: f64, a_b: f64) {
        let dim = self.dim;
        for (r, out) in self.scratch.iter_mut().enumerate() {
            let row = &self.phi[r * dim..(r + 1) * dim];
            let mut acc = self.gamma_u[r] * u + self.gamma_a[r] * a_b;
            for (p, x) in row.iter().zip(&self.x) {
                acc += p * x;
            }
            *out = acc;
        }
        std::mem::swap(&mut self.x, &mut self.scratch);
    }
}

impl Plant {
    fn new(d: Dynamic) -> Self {
        if let Some(f) = Fixed::<3>::from(&d) {
            Plant::Modes1(f)
        } else if let Some(f) = Fixed::<5>::from(&d) {
            Plant::Modes2(f)
        } else if let Some(f) = Fixed::<7>::from(&d) {
            Plant::Modes3(f)
        } else {
            Plant::Any(d)
        }
    }

    fn state(&self) -> &[f64] {
        match self {
            Plant::Modes1(p) => &p.x,
            Plant::Modes2(p) => &p.x,
            Plant::Modes3(p) => &p.x,
            Plant::Any(p) => &p.x,
        }
    }

    fn state_mut(&mut self) -> &mut [f64] {
        match self {
            Plant::Modes1(p) => &mut p.x,
            Plant::Modes2(p) => &mut p.x,
            Plant::Modes3(p) => &mut p.x,
            Plant::Any(p) => &mut p.x,
        }
    }

    #[inline(always)]
    fn advance(&mut self, u: f64, a_b: f64) {
        match self {
            Plant::Modes1(p) => p.advance(u, a_b),
            Plant::Modes2(p) => p.advance(u, a_b),
            Plant::Modes3(p) => p.advance(u, a_b),
            Plant::Any(p) => p.advance(u, a_b),
        }
    }

    /// The sensor voltage state (the last one), V.
    #[inline]
    fn sensor_v(&self) -> f64 {
        match self {
            Plant::Modes1(p) => p.x[2],
            Plant::Modes2(p) => p.x[4],
            Plant::Modes3(p) => p.x[6],
            Plant::Any(p) => p.x[p.dim - 1],
        }
    }

    /// The tip relative to the base, `c_tip · x`, m.
    #[inline]
    fn relative_tip_m(&self) -> f64 {
        let dot = |c: &[f64], x: &[f64]| -> f64 { c.iter().zip(x).map(|(c, x)| c * x).sum() };
        match self {
            Plant::Modes1(p) => dot(&p.c_tip, &p.x),
            Plant::Modes2(p) => dot(&p.c_tip, &p.x),
            Plant::Modes3(p) => dot(&p.c_tip, &p.x),
            Plant::Any(p) => dot(&p.c_tip, &p.x),
        }
    }
}

fn check_model(model: &ModalModel) -> Result<(), BenchError> {
    for (n, m) in model.modes.iter().enumerate() {
        let fields = [
            m.frequency_hz,
            m.damping_ratio,
            m.tip_shape,
            m.participation,
            m.actuator_coupling,
            m.sensor_sensitivity,
        ];
        if fields.iter().any(|v| !v.is_finite()) || m.frequency_hz <= 0.0 || m.damping_ratio < 0.0 {
            return Err(invalid(format!("mode {n} is not a valid mode: {m:?}")));
        }
    }
    let wc = model.sensor_corner_rad_s;
    if !(wc.is_finite() && wc >= 0.0) {
        return Err(invalid(format!("sensor corner {wc} rad/s must be ≥ 0")));
    }
    Ok(())
}

/// Refuse a switch from or to a base state that is not finite: its velocity
/// jump would make the modal velocities NaN for good.
fn check_base_state(s: &BaseState, what: &str) -> Result<(), BenchError> {
    if s.displacement_m.is_finite() && s.velocity_m_s.is_finite() && s.acceleration_m_s2.is_finite() {
        Ok(())
    } else {
        Err(invalid(format!(
            "{what} a non-finite state {s:?}: the switch is refused (the motion is broken; \
             fix it, or reset the bench to drop it)"
        )))
    }
}

impl Bench for SimBench {
    #[inline]
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        let ended = self.step();
        self.applied = self.pending;
        ended?;
        Ok(self.chain.sense(self.plant.sensor_v()))
    }

    #[inline]
    fn write(&mut self, command: ActuatorCommand) -> Result<(), BenchError> {
        self.pending = self.chain.actuate(command);
        Ok(())
    }

    fn make_safe(&mut self) -> Result<(), BenchError> {
        self.pending = [0.0; 2];
        self.applied = [0.0; 2];
        Ok(())
    }

    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        self.switch_motion(motion)
    }

    #[inline]
    fn truth(&self) -> Option<PlantTruth> {
        let base = self.base_now;
        Some(PlantTruth {
            time_s: self.time_s(),
            base_m: base.displacement_m,
            tip_m: base.displacement_m + self.plant.relative_tip_m(),
            base_accel_m_s2: base.acceleration_m_s2,
            sensor_v: self.plant.sensor_v(),
            applied_v: self.last_applied,
        })
    }

    /// Free decay: each mode obeys `P̈ + 2ζωṖ + ω²P = 0` on its own (modal
    /// damping; the sensor state does not act back on the modes), so
    /// `Eₙ = Pₙ² + Ṗₙ²/ωₙ²` never grows (`dEₙ/dt = −4ζₙṖₙ²/ωₙ ≤ 0`) and
    /// `|Pₙ| ≤ √Eₙ` at every later instant. The plant is the exact
    /// zero-order-hold discretisation, so its samples lie on that
    /// trajectory; the bound is `Σ |φₙ(L)| √Eₙ`, raised by 10⁻⁶ of itself
    /// for round-off (Φ keeps the modes apart exactly, its rounding adds
    /// ~10⁻¹³ of the norm a step at most, and even an undamped mode would
    /// take some 10⁷ steps to use the margin up).
    fn relative_tip_bound_at_rest_m(&self) -> Option<f64> {
        if self.motion.is_some() || self.applied != [0.0; 2] || self.pending != [0.0; 2] {
            return None;
        }
        let x = self.plant.state();
        let mut bound = 0.0;
        for (n, &(omega, tip)) in self.omega_and_tip.iter().enumerate() {
            let (p, p_dot) = (x[2 * n], x[2 * n + 1] / omega);
            bound += tip.abs() * (p * p + p_dot * p_dot).sqrt();
        }
        (bound.is_finite()).then_some(bound * (1.0 + 1e-6))
    }

    fn describe(&self) -> String {
        format!(
            "simulated bench ({} mode(s), {} chain, {:.0} Hz)",
            self.modes,
            self.chain.kind_name(),
            1.0 / self.period_s
        )
    }
}
