//! The control loop: one [`ControlLoop::tick`] per period does
//! wait for the deadline → `Bench::read` → `Controller::command` →
//! `Bench::write`, and returns the [`Frame`]. Generic over the bench and the
//! clock so the per-tick path is monomorphised (no dynamic dispatch).
//!
//! Deadlines are absolute: tick `k` is due at `t0 + k·T` (t0: the clock at
//! the first tick). A tick that starts late runs at once; when the loop has
//! fallen a whole period or more behind, the missed slots are skipped and
//! counted (the plant of a simulated bench still advances one period per
//! read, so simulated time then lags wall time).

use std::time::Duration;

use super::clock::{Clock, SimClock};
use super::controller::{ControlError, Controller};
use super::messages::Frame;
use super::procedure::{LoopContext, Procedure, ProcedureStatus};
use super::stats::LoopStats;
use crate::bench::sim::SimBench;
use crate::bench::{Bench, BenchError};
use crate::model::ModalModel;
use crate::profile::Profile;

#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error(transparent)]
    Bench(#[from] BenchError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("procedure {name}: {message}")]
    Procedure { name: String, message: String },
    #[error("procedure {name} did not finish within its limit of {limit_s} s")]
    TimedOut { name: String, limit_s: f64 },
    #[error("could not make the bench safe: {0} (switch the drivers off by hand)")]
    MakeSafe(BenchError),
    #[error("the control thread panicked: {0}")]
    Panicked(String),
    #[error("cannot start the control thread: {0}")]
    Spawn(std::io::Error),
    #[error("the control thread has stopped; the command was not delivered")]
    Stopped,
}

pub struct ControlLoop<B: Bench, C: Clock> {
    pub(crate) bench: B,
    pub(crate) clock: C,
    pub(crate) controller: Controller,
    period: Duration,
    period_s: f64,
    /// Ticks done so far.
    ticks: u64,
    next_deadline: Option<Duration>,
    pub(crate) stats: LoopStats,
    record_truth: bool,
}

/// Disarms and makes the bench safe when dropped, unless `finish` ran: the
/// error and panic paths of a run.
struct SafeExit<'a, B: Bench, C: Clock> {
    lp: &'a mut ControlLoop<B, C>,
    done: bool,
}

impl<B: Bench, C: Clock> SafeExit<'_, B, C> {
    fn finish(mut self) -> Result<(), LoopError> {
        self.done = true;
        self.lp.make_safe()
    }
}

impl<B: Bench, C: Clock> Drop for SafeExit<'_, B, C> {
    fn drop(&mut self) {
        if !self.done {
            self.lp.controller.disarm();
            // Nothing to report to while unwinding; the caller sees the original error or panic.
            let _ = self.lp.bench.make_safe();
        }
    }
}

impl<B: Bench, C: Clock> ControlLoop<B, C> {
    /// A loop at `sample_rate_hz` (the simulated bench must be stepped at the same rate).
    pub fn new(bench: B, clock: C, controller: Controller, sample_rate_hz: f64) -> Result<Self, LoopError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(ControlError::InvalidRate(sample_rate_hz).into());
        }
        let period = Duration::from_secs_f64(1.0 / sample_rate_hz);
        if period.is_zero() {
            return Err(ControlError::InvalidRate(sample_rate_hz).into());
        }
        Ok(Self {
            bench,
            clock,
            controller,
            period,
            period_s: 1.0 / sample_rate_hz,
            ticks: 0,
            next_deadline: None,
            stats: LoopStats::new(period),
            record_truth: true,
        })
    }

    /// Whether frames carry the bench's truth (on by default; off saves a
    /// little time per tick).
    pub fn set_record_truth(&mut self, on: bool) {
        self.record_truth = on;
    }

    /// One control period: wait for the deadline, read, command, write.
    #[inline]
    pub fn tick(&mut self) -> Result<Frame, LoopError> {
        let deadline = match self.next_deadline {
            Some(d) => {
                let now = self.clock.now();
                if now >= d + self.period {
                    let behind = ((now - d).as_nanos() / self.period.as_nanos()) as u64;
                    self.stats.record_missed(behind);
                    d + Duration::from_nanos((self.period.as_nanos() as u64).saturating_mul(behind))
                } else {
                    d
                }
            }
            None => self.clock.now(),
        };
        self.clock.wait_until(deadline);
        self.stats.record_tick(self.clock.now());
        self.next_deadline = Some(deadline + self.period);

        let reading = self.bench.read()?;
        let command = self.controller.command(&reading);
        self.bench.write(command)?;
        self.ticks += 1;
        Ok(Frame {
            tick: self.ticks - 1,
            time_s: self.ticks as f64 * self.period_s,
            sensor_v: reading.volts,
            actuator_v: command.volts,
            truth: if self.record_truth { self.bench.truth() } else { None },
            kp: self.controller.kp(),
            armed: self.controller.is_armed(),
        })
    }

    /// Tick for `duration_s` of loop time, every frame to `sink`. The bench
    /// is left as it is (armed if armed): use [`Self::run_procedure`] for a
    /// run that ends safe.
    pub fn run_for(&mut self, duration_s: f64, sink: &mut dyn FnMut(&Frame)) -> Result<(), LoopError> {
        let n = (duration_s / self.period_s).round().max(0.0) as u64;
        for _ in 0..n {
            let frame = self.tick()?;
            sink(&frame);
        }
        Ok(())
    }

    /// Run `procedure` to its end at the clock's pace (unpaced on a
    /// `SimClock`), every frame to `sink`, and return its result. On every
    /// way out — done, failed, timed out, bench error, panic — the controller
    /// is disarmed and the bench made safe.
    pub fn run_procedure(
        &mut self,
        procedure: &mut dyn Procedure,
        sink: &mut dyn FnMut(&Frame),
    ) -> Result<serde_json::Value, LoopError> {
        let guard = SafeExit { lp: self, done: false };
        let result = drive(guard.lp, procedure, sink);
        let safe = guard.finish();
        let value = result?;
        safe?;
        Ok(value)
    }

    /// Disarm and drive both actuators to 0 V now.
    pub fn make_safe(&mut self) -> Result<(), LoopError> {
        self.controller.disarm();
        self.bench.make_safe().map_err(LoopError::MakeSafe)
    }

    /// The procedure's view of the loop, at the latest sample.
    pub fn context(&mut self) -> LoopContext<'_> {
        let time_s = self.time_s();
        LoopContext {
            controller: &mut self.controller,
            bench: &mut self.bench,
            time_s,
            period_s: self.period_s,
        }
    }

    /// Latest sample instant, s (0 before the first tick).
    pub fn time_s(&self) -> f64 {
        self.ticks as f64 * self.period_s
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    pub fn sample_rate_hz(&self) -> f64 {
        1.0 / self.period_s
    }

    pub fn bench(&self) -> &B {
        &self.bench
    }

    pub fn bench_mut(&mut self) -> &mut B {
        &mut self.bench
    }

    pub fn clock(&self) -> &C {
        &self.clock
    }

    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    pub fn stats_mut(&mut self) -> &mut LoopStats {
        &mut self.stats
    }

    pub fn into_parts(self) -> (B, C, Controller) {
        (self.bench, self.clock, self.controller)
    }
}

impl ControlLoop<SimBench, SimClock> {
    /// The headless loop of a profile: its simulated bench (chain held to the
    /// controller's limit) at its sample rate, its controller (disarmed), in
    /// simulated time.
    pub fn simulated(model: &ModalModel, profile: &Profile) -> Result<Self, LoopError> {
        let bench = SimBench::from_profile(model, profile)?;
        let controller = Controller::from_profile(&profile.controller)?;
        Self::new(bench, SimClock::new(), controller, profile.controller.sample_rate_hz)
    }
}

fn drive<B: Bench, C: Clock>(
    lp: &mut ControlLoop<B, C>,
    procedure: &mut dyn Procedure,
    sink: &mut dyn FnMut(&Frame),
) -> Result<serde_json::Value, LoopError> {
    let name = procedure.name().to_string();
    let limit_ticks = procedure.time_limit_s().map(|s| (s / lp.period_s).ceil().max(0.0) as u64);
    let start = lp.ticks;
    let mut status = procedure.on_start(&mut lp.context());
    loop {
        match status {
            ProcedureStatus::Running => {}
            ProcedureStatus::Done(value) => return Ok(value),
            ProcedureStatus::Failed(message) => return Err(LoopError::Procedure { name, message }),
        }
        if let Some(limit) = limit_ticks {
            if lp.ticks - start >= limit {
                let limit_s = procedure.time_limit_s().unwrap_or_default();
                return Err(LoopError::TimedOut { name, limit_s });
            }
        }
        let frame = lp.tick()?;
        sink(&frame);
        status = procedure.on_frame(&frame, &mut lp.context());
    }
}
