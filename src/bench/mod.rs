//! The bench: everything the control loop touches in the outside world, behind
//! one trait. [`sim::SimBench`] is the simulated twin (modal plant plus the
//! signal chain of [`chain`]); [`rpi::RpiBench`] is the Raspberry Pi bench
//! (MCP3008 over SPI, hardware PWM into the DRV2700s) running the very same
//! [`chain::RpiConversion`]. The control core never knows which one it drives.
//!
//! Timing contract: the loop calls [`Bench::read`] once per control period at
//! the sample instant `t_k`, then [`Bench::write`] with the command computed
//! from that sample. The command takes effect at `t_{k+1}` and holds until
//! `t_{k+2}` (one-sample delay, docs/model.md §3). A simulated bench advances its
//! plant by exactly one period inside each `read`.

pub mod chain;
pub mod rpi;
pub mod sim;

use serde::Serialize;

/// Sensor voltages as the controller sees them, per channel: channel 0 is the
/// sensor on face A (it reads `+v`), channel 1 the sensor on face B (`−v`).
/// For the Pi chain these are the software's reconstruction from the ADC codes
/// (divider undone, diode drop added back when the code is non-zero).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SensorReading {
    pub volts: [f64; 2],
}

/// Actuator voltages requested, per channel. Channel `i` drives the actuator
/// on the face opposite sensor `i`. Each value is already clamped to
/// `0..=limit` by the controller; a bench clamps again at its own hardware
/// limit before anything reaches a driver.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ActuatorCommand {
    pub volts: [f64; 2],
}

impl ActuatorCommand {
    /// Both actuators at 0 V.
    pub const SAFE: Self = Self { volts: [0.0, 0.0] };
}

/// What only a simulated bench knows: the plant's true state at the last sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PlantTruth {
    /// Simulated time of the sample, s.
    pub time_s: f64,
    /// Base displacement, m.
    pub base_m: f64,
    /// Absolute tip displacement, m (base + w_rel(L)).
    pub tip_m: f64,
    /// Base acceleration, m/s².
    pub base_accel_m_s2: f64,
    /// True sensor voltage of channel 0 at the patch terminals, V (before the chain).
    pub sensor_v: f64,
    /// Actuator voltages actually applied over the last period, V.
    pub applied_v: [f64; 2],
}

/// A base motion the bench can apply (the shaker, or the robot's end effector).
/// Given as a function of time so that the same source drives the simulated
/// shaker and, later, a real one.
pub trait BaseMotion: Send {
    /// Base displacement (m), velocity (m/s) and acceleration (m/s²) at `t` seconds
    /// after the motion started.
    fn state(&self, t: f64) -> BaseState;
    /// When the motion ends by itself, if it does, s after its start. From
    /// then on `state` reports the hold state (final displacement, at rest).
    fn duration_s(&self) -> Option<f64> {
        None
    }
    /// The state at `t = i·h` on a grid of step `h`, for a caller that walks
    /// the grid forwards (the simulated bench: its sample instants and the
    /// middles of its periods, `h = T/2`). The default is `state(i·h)`, the
    /// same number; a motion with an exact recurrence cheaper than its closed
    /// form overrides it (the sine rotates instead of calling `sin_cos`).
    fn state_on_grid(&mut self, i: u64, h: f64) -> BaseState {
        self.state(i as f64 * h)
    }
    /// Both grid states of period `j` on the half-period grid `h = T/2`: at
    /// its middle, `state_on_grid(2j + 1, h)`, and at its end,
    /// `state_on_grid(2j + 2, h)`, in that order (one call per control tick
    /// for the simulated bench; the sine overrides it to rotate twice inline).
    fn period_on_grid(&mut self, j: u64, h: f64) -> (BaseState, BaseState) {
        (self.state_on_grid(2 * j + 1, h), self.state_on_grid(2 * j + 2, h))
    }
    /// The velocity the motion has just before it ends by itself (m/s), the
    /// left limit at [`Self::duration_s`]; `None` for a motion without an end.
    /// A bench applies the jump from this velocity to rest at the end, because
    /// `state` at the end already reports the hold state with velocity 0.
    ///
    /// The default evaluates `state` a hair before the end: 1 ns, or 1e-9 of
    /// the duration when that is longer, so that a motion tabulated on a grid
    /// (`t/dt` compared with the last index) is still inside its last
    /// interval. The velocity error is the acceleration times that, about
    /// 1e-9 relative. Motions with a closed form override it with the exact limit.
    fn end_velocity_m_s(&self) -> Option<f64> {
        self.duration_s().map(|d| self.state(d - 1e-9 * d.abs().max(1.0)).velocity_m_s)
    }
    /// This motion in its present state (caches included), but brought to
    /// rest at `stop_s` (its own time) over `ramp_s` instead of however it
    /// ends now: what a run that had asked for that stop from the start
    /// would hold at this point, for a caller that forks one run into
    /// several (headless cases that share their excitation). `None` when the
    /// motion cannot (the default), or when it has already been evaluated at
    /// or after `stop_s`, so that the two runs would not have agreed so far.
    fn restopped(&self, _stop_s: f64, _ramp_s: f64) -> Option<Box<dyn BaseMotion>> {
        None
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct BaseState {
    pub displacement_m: f64,
    pub velocity_m_s: f64,
    pub acceleration_m_s2: f64,
}

/// What the loop tells the bench at the start of each tick, before `read`:
/// a hardware bench's fault detectors need it (they act only while armed,
/// and count missed deadlines); a simulated bench ignores it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TickContext {
    /// The controller is armed (its commands may be non-zero).
    pub armed: bool,
    /// Period slots skipped just before this tick because the loop was late (0: on time).
    pub missed_slots: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{device}: {message}")]
    Device { device: String, message: String },
    #[error("this bench cannot {0}")]
    Unsupported(&'static str),
}

/// One trait in front of all bench I/O.
pub trait Bench: Send {
    /// Called by the loop once per tick, just before [`Bench::read`]. An
    /// error here is a fault: the loop stops and makes the bench safe.
    #[inline]
    fn begin_tick(&mut self, _ctx: TickContext) -> Result<(), BenchError> {
        Ok(())
    }
    /// Read both sensor channels at the next sample instant.
    fn read(&mut self) -> Result<SensorReading, BenchError>;
    /// Request actuator voltages (applied from the next sample instant on).
    fn write(&mut self, command: ActuatorCommand) -> Result<(), BenchError>;
    /// Drive both actuators to 0 V now. Must be safe to call at any time, repeatedly.
    fn make_safe(&mut self) -> Result<(), BenchError>;
    /// Start (or replace) the base motion; `None` stops it where it is.
    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError>;
    /// The plant's true state, where the bench knows it (simulation only).
    fn truth(&self) -> Option<PlantTruth> {
        None
    }
    /// A bound on `|tip − base|` at the current and every later sample,
    /// valid for as long as the base stays at rest and no voltage is
    /// applied, m: what the plant's stored energy allows. `None` where the
    /// bench cannot know it (hardware), or while the base moves or a voltage
    /// is applied or pending. A simulated bench only; a settling run without
    /// control uses it to end once it has settled for good
    /// ([`crate::experiment::settling::SettlingSpec::end_when_settled`]).
    fn relative_tip_bound_at_rest_m(&self) -> Option<f64> {
        None
    }
    /// A name for logs and the UI.
    fn describe(&self) -> String;
}
