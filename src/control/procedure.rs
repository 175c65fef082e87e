//! Measurements the loop runs on command. A [`Procedure`] sees every frame
//! and steers the loop through a [`LoopContext`] (gain, arming, base motion);
//! it ends by returning [`ProcedureStatus::Done`] with a JSON result.
//!
//! Timing of what a procedure does in `on_frame` for the frame at `t_k`:
//! a new base motion starts at `t_k` (its own time 0 is `t_k`; the first
//! period it drives is `[t_k, t_{k+1})`); arming or a new gain takes effect
//! on the next tick's sample `t_{k+1}`, whose command is applied over
//! `[t_{k+2}, t_{k+3})` (the one-sample delay); disarming also drives the
//! actuators to 0 V at once (`Bench::make_safe`). `on_start` acts at the
//! instant of the loop's latest sample, before the procedure's first frame.

use super::controller::{ControlError, Controller};
use super::messages::Frame;
use crate::bench::{BaseMotion, Bench, BenchError, PlantTruth};

#[derive(Debug, Clone, PartialEq)]
pub enum ProcedureStatus {
    Running,
    /// Finished, with its result.
    Done(serde_json::Value),
    /// Cannot go on; the message says why and what to change.
    Failed(String),
}

pub trait Procedure: Send {
    /// Short name for logs, telemetry and results.
    fn name(&self) -> &str;

    /// Called once before the procedure's first frame.
    fn on_start(&mut self, _ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        ProcedureStatus::Running
    }

    /// Called after every tick while the procedure runs.
    fn on_frame(&mut self, frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus;

    /// Loop time after which the runner gives up on the procedure, s. With
    /// `n = ⌈limit_s/T⌉`, a procedure that has not finished once `n` ticks
    /// have passed since its start has timed out: it sees exactly `n` frames.
    /// `run_procedure` and the control thread apply the same rule.
    fn time_limit_s(&self) -> Option<f64> {
        None
    }
}

/// A running procedure's time limit, and the one rule both runners
/// (`ControlLoop::run_procedure` and the control thread) apply: with a limit
/// of `n = ⌈limit_s/T⌉` ticks, a procedure that has not finished once `n`
/// ticks have passed since its start has timed out. Checked after `on_start`
/// and after every `on_frame` that returned `Running`, so the procedure sees
/// exactly `n` frames and no tick is taken for it after the `n`-th.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TimeLimit {
    start_tick: u64,
    limit_ticks: Option<u64>,
    limit_s: f64,
}

impl TimeLimit {
    /// The limit of `procedure` started when the loop had done `start_tick` ticks.
    pub(crate) fn new(procedure: &dyn Procedure, period_s: f64, start_tick: u64) -> Self {
        Self::of(procedure.time_limit_s(), period_s, start_tick)
    }

    /// A limit of `limit_s` (none: `None`) started at `start_tick`.
    pub(crate) fn of(limit_s: Option<f64>, period_s: f64, start_tick: u64) -> Self {
        // The tolerance keeps a limit that is a whole number of periods from
        // gaining a tick by rounding (1.1 s · 1500 Hz is 1650.0000000000002 in
        // floating point).
        let limit_ticks = limit_s.map(|s| (s / period_s * (1.0 - 1e-12)).ceil().max(0.0) as u64);
        Self { start_tick, limit_ticks, limit_s: limit_s.unwrap_or_default() }
    }

    /// Whether the procedure has timed out when the loop has done `ticks` ticks.
    pub(crate) fn expired(&self, ticks: u64) -> bool {
        self.limit_ticks.is_some_and(|n| ticks.saturating_sub(self.start_tick) >= n)
    }

    pub(crate) fn limit_s(&self) -> f64 {
        self.limit_s
    }

    /// Why the procedure was given up (the thread's `ProcedureFailed` message).
    pub(crate) fn message(&self) -> String {
        format!("did not finish within its limit of {} s", self.limit_s)
    }
}

/// What a procedure may change in the loop.
pub struct LoopContext<'a> {
    pub(crate) controller: &'a mut Controller,
    pub(crate) bench: &'a mut dyn Bench,
    /// Ticks done: the time is worked out only when asked for (most
    /// frames never ask).
    pub(crate) ticks: u64,
    pub(crate) period_s: f64,
}

impl LoopContext<'_> {
    /// The latest sample instant, s (loop time, as in [`Frame::time_s`]:
    /// the same `ticks·T`).
    pub fn time_s(&self) -> f64 {
        self.ticks as f64 * self.period_s
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    pub fn sample_rate_hz(&self) -> f64 {
        1.0 / self.period_s
    }

    pub fn kp(&self) -> f64 {
        self.controller.kp()
    }

    pub fn set_kp(&mut self, kp: f64) -> Result<(), ControlError> {
        self.controller.set_kp(kp)
    }

    pub fn is_armed(&self) -> bool {
        self.controller.is_armed()
    }

    pub fn arm(&mut self) {
        self.controller.arm();
    }

    /// Disarm and drive the actuators to 0 V at once.
    pub fn disarm(&mut self) -> Result<(), BenchError> {
        self.controller.disarm();
        self.bench.make_safe()
    }

    /// Start (or replace) the base motion at the latest sample instant.
    pub fn start_base_motion(&mut self, motion: Box<dyn BaseMotion>) -> Result<(), BenchError> {
        self.bench.set_base_motion(Some(motion))
    }

    /// Stop the base where it is (on the simulated bench: dead stop, with the
    /// exact impulse of the velocity jump).
    pub fn stop_base_motion(&mut self) -> Result<(), BenchError> {
        self.bench.set_base_motion(None)
    }

    /// The plant's true state at the latest sample (simulated benches only).
    pub fn truth(&self) -> Option<PlantTruth> {
        self.bench.truth()
    }

    /// What the bench's energy allows `|tip − base|` from now on, at rest
    /// and with no voltage ([`Bench::relative_tip_bound_at_rest_m`]).
    pub fn relative_tip_bound_at_rest_m(&self) -> Option<f64> {
        self.bench.relative_tip_bound_at_rest_m()
    }

    pub fn bench_description(&self) -> String {
        self.bench.describe()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Limited(Option<f64>);

    impl Procedure for Limited {
        fn name(&self) -> &str {
            "limited"
        }
        fn on_frame(&mut self, _frame: &Frame, _ctx: &mut LoopContext<'_>) -> ProcedureStatus {
            ProcedureStatus::Running
        }
        fn time_limit_s(&self) -> Option<f64> {
            self.0
        }
    }

    #[test]
    fn time_limit_counts_whole_ticks_from_the_start() {
        // 1.1 s at 1500 Hz: 1.1/(1/1500) = 1650.0000000000002 in floating point,
        // still 1650 ticks (not 1651), counted from the start at tick 40.
        let l = TimeLimit::new(&Limited(Some(1.1)), 1.0 / 1500.0, 40);
        assert!(!l.expired(1689));
        assert!(l.expired(1690));
        // 0.3005 s: 300.5 periods → the 301st tick is still allowed.
        let l = TimeLimit::new(&Limited(Some(0.3005)), 0.001, 0);
        assert!(!l.expired(300) && l.expired(301));
        assert_eq!(l.message(), "did not finish within its limit of 0.3005 s");
        // No limit, or a zero one (expired before the first tick).
        assert!(!TimeLimit::new(&Limited(None), 0.001, 0).expired(u64::MAX));
        assert!(TimeLimit::new(&Limited(Some(0.0)), 0.001, 7).expired(7));
    }
}
