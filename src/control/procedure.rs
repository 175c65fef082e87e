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

    /// Loop time after which the runner gives up on the procedure, s.
    fn time_limit_s(&self) -> Option<f64> {
        None
    }
}

/// What a procedure may change in the loop.
pub struct LoopContext<'a> {
    pub(crate) controller: &'a mut Controller,
    pub(crate) bench: &'a mut dyn Bench,
    pub(crate) time_s: f64,
    pub(crate) period_s: f64,
}

impl LoopContext<'_> {
    /// The latest sample instant, s (loop time, as in [`Frame::time_s`]).
    pub fn time_s(&self) -> f64 {
        self.time_s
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

    pub fn bench_description(&self) -> String {
        self.bench.describe()
    }
}
