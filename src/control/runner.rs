//! The control loop: one [`ControlLoop::tick`] per period does
//! wait for the deadline → `Bench::read` → `Controller::command` →
//! `Bench::write`, and returns the [`Frame`]. Generic over the bench and the
//! clock so the per-tick path is monomorphised (no dynamic dispatch).
//!
//! Deadlines are absolute: slot `j` is due at `t0 + j·T` (t0: the clock at
//! the first tick). A tick that starts late runs at once; when the loop has
//! fallen a whole period or more behind, the missed slots are skipped and
//! counted ([`LoopStats`]'s `missed_deadlines`), so after `m` missed slots
//! tick `k` runs in slot `k + m`.
//!
//! Loop time is a tick count, not a clock reading: [`Frame::time_s`],
//! [`ControlLoop::time_s`] and `LoopContext::time_s` are `(ticks done)·T`
//! (the first tick's sample is at `T`). That is exact for a simulated bench,
//! whose plant advances one period per read whatever the wall clock does; on
//! a wall clock with missed deadlines it falls behind real time by `m·T`. A
//! real backend (the Raspberry Pi issue) whose measurements need true sample
//! instants must take them from the slot index, `t0 + (k + m)·T` with `m` the
//! slots missed before tick `k` (or read its own clock at the sample); the
//! loop does not change `time_s` for it, because procedures and the
//! simulated plant rely on it advancing exactly `T` per tick.
//!
//! Safety. [`ControlLoop::run_procedure`] disarms, drives the actuators to
//! 0 V and stops the base on every way out ([`ControlLoop::safe_stop`]), and
//! so does dropping a `ControlLoop` (an owner that ticks by hand with
//! [`ControlLoop::tick`] or [`ControlLoop::run_for`] and then lets go of the
//! loop). Drop does not run on SIGINT/SIGHUP or with `panic = "abort"`, and
//! [`ControlLoop::into_parts`] hands the bench on without touching it: a real
//! bench backend must also make itself safe on its own `Drop`.

use std::time::Duration;

use super::clock::{Clock, SimClock};
use super::controller::{ControlError, Controller};
use super::messages::Frame;
use super::procedure::{LoopContext, Procedure, ProcedureStatus, TimeLimit};
use super::stats::LoopStats;
use crate::bench::sim::SimBench;
use crate::bench::{Bench, BenchError, TickContext};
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
    #[error("could not stop the base motion: {0} (stop the shaker or the robot by hand)")]
    StopBase(BenchError),
    #[error("the control thread panicked: {0}")]
    Panicked(String),
    #[error("cannot start the control thread: {0}")]
    Spawn(std::io::Error),
    #[error("the control thread has stopped; the command was not delivered")]
    Stopped,
}

pub struct ControlLoop<B: Bench, C: Clock> {
    /// `None` only once [`ControlLoop::into_parts`] has taken them, which
    /// consumes the loop: every method sees `Some`.
    io: Option<Io<B, C>>,
    pub(crate) controller: Controller,
    period: Duration,
    period_s: f64,
    /// Ticks done so far.
    ticks: u64,
    next_deadline: Option<Duration>,
    /// Ticks on an exact clock ([`Clock::EXACT`]) that the clock and the
    /// statistics have not been brought up to yet: nonzero only while
    /// [`Self::run_procedure`] runs, where nothing can look at either.
    deferred: u64,
    pub(crate) stats: LoopStats,
    record_truth: bool,
}

struct Io<B, C> {
    bench: B,
    clock: C,
}

const IO_PRESENT: &str = "the bench and the clock leave the loop only through into_parts, which consumes it";

/// Makes the loop safe ([`ControlLoop::safe_stop`]) when dropped, unless
/// `finish` ran: the error and panic paths of a run.
struct SafeExit<'a, B: Bench, C: Clock> {
    lp: &'a mut ControlLoop<B, C>,
    done: bool,
}

impl<B: Bench, C: Clock> SafeExit<'_, B, C> {
    /// Safe first, bookkeeping after: nothing may stand between a run's end
    /// and the zeroing (a panic in the catch-up would otherwise skip it).
    fn finish(mut self) -> Result<(), LoopError> {
        let safe = self.lp.safe_stop();
        self.done = true;
        self.lp.catch_up();
        safe
    }
}

impl<B: Bench, C: Clock> Drop for SafeExit<'_, B, C> {
    fn drop(&mut self) {
        if !self.done {
            // Nothing to report to while unwinding; the caller sees the original error or panic.
            let _ = self.lp.safe_stop();
            self.lp.catch_up();
        }
    }
}

impl<B: Bench, C: Clock> Drop for ControlLoop<B, C> {
    /// A loop let go of while armed (after `run_for`, or `controller_mut().arm()`)
    /// must not leave the actuators driven or the base moving.
    fn drop(&mut self) {
        if let Some(io) = &mut self.io {
            self.controller.disarm();
            // Nobody to report to: each step is tried on its own.
            let _ = io.bench.make_safe();
            let _ = io.bench.set_base_motion(None);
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
            io: Some(Io { bench, clock }),
            controller,
            period,
            period_s: 1.0 / sample_rate_hz,
            ticks: 0,
            next_deadline: None,
            deferred: 0,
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
        let missed_slots = self.wait_for_slot();
        self.step(missed_slots)
    }

    /// Wait for the next slot and record its start; the slots missed before it.
    #[inline]
    fn wait_for_slot(&mut self) -> u64 {
        let io = self.io.as_mut().expect(IO_PRESENT);
        if C::EXACT && self.deferred == 0 {
            if let Some(d) = self.next_deadline {
                // On its slot: no reading to compare, no interval to measure.
                io.clock.wait_until(d);
                self.stats.record_on_slot(d);
                self.next_deadline = Some(d + self.period);
                return 0;
            }
        }
        let mut missed_slots = 0;
        let deadline = match self.next_deadline {
            Some(d) => {
                let now = io.clock.now();
                if now >= d + self.period {
                    let behind = ((now - d).as_nanos() / self.period.as_nanos()) as u64;
                    self.stats.record_missed(behind);
                    missed_slots = behind;
                    d + Duration::from_nanos((self.period.as_nanos() as u64).saturating_mul(behind))
                } else {
                    d
                }
            }
            None => io.clock.now(),
        };
        io.clock.wait_until(deadline);
        self.stats.record_tick(io.clock.now());
        self.next_deadline = Some(deadline + self.period);
        missed_slots
    }

    /// A tick on an exact clock whose first tick is done: its slot is the
    /// next one, left for [`Self::catch_up`] to record.
    ///
    /// The frame is written where the caller keeps it: moving a whole frame
    /// out of a returned `Result` each tick showed in the profile.
    #[inline]
    fn tick_on_slot_into(&mut self, frame: &mut Frame) -> Result<(), LoopError> {
        debug_assert!(C::EXACT && self.next_deadline.is_some());
        self.deferred += 1;
        self.step_into(0, frame)
    }

    /// Bring the clock and the statistics up to the deferred ticks: the
    /// same clock, statistics and next deadline as had each tick waited and
    /// recorded its slot ([`Self::tick`]).
    fn catch_up(&mut self) {
        let n = std::mem::take(&mut self.deferred);
        let Some(first) = self.next_deadline.filter(|_| n > 0) else { return };
        let period_ns = self.period.as_nanos() as u64;
        let last = first + Duration::from_nanos(period_ns.saturating_mul(n - 1));
        let io = self.io.as_mut().expect(IO_PRESENT);
        io.clock.wait_until(last);
        self.stats.record_on_slots(first, n);
        self.next_deadline = Some(last + self.period);
    }

    /// Read, command, write, and the frame.
    #[inline]
    fn step(&mut self, missed_slots: u64) -> Result<Frame, LoopError> {
        let mut frame = Frame::default();
        self.step_into(missed_slots, &mut frame)?;
        Ok(frame)
    }

    /// [`Self::step`] with the frame written into `frame` (left as it was
    /// on an error).
    #[inline]
    fn step_into(&mut self, missed_slots: u64, frame: &mut Frame) -> Result<(), LoopError> {
        let io = self.io.as_mut().expect(IO_PRESENT);
        io.bench.begin_tick(TickContext { armed: self.controller.is_armed(), missed_slots })?;
        let reading = io.bench.read()?;
        let command = self.controller.command(&reading);
        io.bench.write(command)?;
        self.ticks += 1;
        *frame = Frame {
            tick: self.ticks - 1,
            // A tick count, not the clock: see the module doc.
            time_s: self.ticks as f64 * self.period_s,
            sensor_v: reading.volts,
            actuator_v: command.volts,
            truth: if self.record_truth { io.bench.truth() } else { None },
            kp: self.controller.kp(),
            armed: self.controller.is_armed(),
            law: self.controller.law_status(),
        };
        Ok(())
    }

    /// Tick for `duration_s` of loop time, every frame to `sink`. The bench
    /// is left as it is (armed if armed): use [`Self::run_procedure`] for a
    /// run that ends safe, or [`Self::safe_stop`] after it (dropping the loop
    /// does that too).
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
    /// is disarmed, the actuators driven to 0 V and the base stopped
    /// ([`Self::safe_stop`]).
    pub fn run_procedure<P: Procedure + ?Sized, S: FnMut(&Frame) + ?Sized>(
        &mut self,
        procedure: &mut P,
        sink: &mut S,
    ) -> Result<serde_json::Value, LoopError> {
        // The whole run: a part that starts the procedure and has no frame limit.
        let whole = RunPart { start: true, started_at_tick: 0, frames: None };
        Ok(self.run_part(procedure, whole, sink)?.unwrap_or_default())
    }

    /// Disarm and drive both actuators to 0 V now. The base motion goes on
    /// (the operator's `Disarm` with no procedure running).
    pub fn make_safe(&mut self) -> Result<(), LoopError> {
        self.controller.disarm();
        self.io_mut().bench.make_safe().map_err(LoopError::MakeSafe)
    }

    /// Disarm, drive both actuators to 0 V and stop the base where it is:
    /// what every end of a procedure, of a run and of the control thread
    /// does. The base is stopped even when `make_safe` failed; the first
    /// error is returned.
    pub fn safe_stop(&mut self) -> Result<(), LoopError> {
        let safe = self.make_safe();
        let stopped = self.io_mut().bench.set_base_motion(None).map_err(LoopError::StopBase);
        safe.and(stopped)
    }

    /// The procedure's view of the loop, at the latest sample.
    pub fn context(&mut self) -> LoopContext<'_> {
        LoopContext {
            controller: &mut self.controller,
            bench: &mut self.io.as_mut().expect(IO_PRESENT).bench,
            ticks: self.ticks,
            period_s: self.period_s,
        }
    }

    fn io_mut(&mut self) -> &mut Io<B, C> {
        self.io.as_mut().expect(IO_PRESENT)
    }

    fn io(&self) -> &Io<B, C> {
        self.io.as_ref().expect(IO_PRESENT)
    }

    /// Latest sample instant as loop time, `ticks·T`, s (0 before the first
    /// tick); behind wall time by the missed slots (module doc).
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
        &self.io().bench
    }

    pub fn bench_mut(&mut self) -> &mut B {
        &mut self.io_mut().bench
    }

    pub fn clock(&self) -> &C {
        &self.io().clock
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

    /// The bench, the clock and the controller, as they are: the bench is
    /// not made safe (it may go on to another loop), and from here on its
    /// owner answers for it — a real bench backend makes itself safe on its
    /// own `Drop`.
    pub fn into_parts(mut self) -> (B, C, Controller) {
        let io = self.io.take().expect(IO_PRESENT);
        // The loop's Drop finds nothing to make safe now; the controller is
        // only configuration, so a copy goes out.
        (io.bench, io.clock, self.controller.clone())
    }
}

impl<B: Bench, C: Clock> ControlLoop<B, C> {
    /// The start of [`Self::run_procedure`]: `on_start` and the procedure's
    /// first `frames` frames, exactly as that run has them, every frame to
    /// `sink`; the loop is then left in the middle of the run (on an exact
    /// clock the clock and statistics not yet caught up, the bench as the
    /// procedure left it), for [`Self::resume_procedure`] on it or on a
    /// fork of it ([`ControlLoop::fork_restopped`]). Nothing else should
    /// tick it before that. An error, or the procedure finishing before its
    /// `frames`-th frame, ends the run as `run_procedure` would (made safe,
    /// caught up) and is returned; a finish as [`LoopError::Procedure`].
    pub fn start_procedure<P: Procedure + ?Sized, S: FnMut(&Frame) + ?Sized>(
        &mut self,
        procedure: &mut P,
        frames: u64,
        sink: &mut S,
    ) -> Result<(), LoopError> {
        let part = RunPart { start: true, started_at_tick: self.ticks, frames: Some(frames) };
        match self.run_part(procedure, part, sink)? {
            None => Ok(()),
            Some(_) => Err(LoopError::Procedure {
                name: procedure.name().to_string(),
                message: format!("finished within its first {frames} frames"),
            }),
        }
    }

    /// The rest of a run begun by [`Self::start_procedure`] (on this loop or
    /// on the loop this one was forked from) with the procedure in the state
    /// that run left it, when the loop had done `started_at_tick` ticks at
    /// its start: every further frame to `sink`, and the result, exactly as
    /// [`Self::run_procedure`] from the start would give them (the same
    /// time limit, the same safe stop and catch-up on every way out).
    pub fn resume_procedure<P: Procedure + ?Sized, S: FnMut(&Frame) + ?Sized>(
        &mut self,
        procedure: &mut P,
        started_at_tick: u64,
        sink: &mut S,
    ) -> Result<serde_json::Value, LoopError> {
        let part = RunPart { start: false, started_at_tick, frames: None };
        Ok(self.run_part(procedure, part, sink)?.unwrap_or_default())
    }

    /// [`Self::run_procedure`], [`Self::start_procedure`] or
    /// [`Self::resume_procedure`] as `part` says, in one function: a caller
    /// that runs one sink in all three ways (the headless runner) has the
    /// loop compiled once for it, with the sink inlined. `Ok(None)`: the
    /// procedure is still running after `part.frames` frames (the loop left
    /// in the middle of the run); otherwise the run has ended as
    /// `run_procedure` ends it.
    pub fn run_part<P: Procedure + ?Sized, S: FnMut(&Frame) + ?Sized>(
        &mut self,
        procedure: &mut P,
        part: RunPart,
        sink: &mut S,
    ) -> Result<Option<serde_json::Value>, LoopError> {
        let mut guard = SafeExit { lp: self, done: false };
        let name = procedure.name().to_string();
        let started_at = if part.start { guard.lp.ticks } else { part.started_at_tick };
        let limit = TimeLimit::of(procedure.time_limit_s(), guard.lp.period_s, started_at);
        let frames = part.frames.unwrap_or(u64::MAX);
        let result = if part.start {
            match procedure.on_start(&mut guard.lp.context()) {
                ProcedureStatus::Running => drive_frames(guard.lp, procedure, sink, name, limit, frames),
                ProcedureStatus::Done(value) => Ok(Some(value)),
                ProcedureStatus::Failed(message) => Err(LoopError::Procedure { name, message }),
            }
        } else {
            drive_frames(guard.lp, procedure, sink, name, limit, frames)
        };
        if let Ok(None) = result {
            // Still running: the run goes on, so the guard must not end it.
            guard.done = true;
            return Ok(None);
        }
        // As `run_procedure`: made safe first, the procedure's error first.
        let safe = guard.finish();
        let value = result?;
        safe?;
        Ok(value)
    }
}

/// Which part of a procedure's run [`ControlLoop::run_part`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunPart {
    /// Start the procedure (`on_start`) first; otherwise it was started
    /// when the loop (or the loop this one was forked from) had done
    /// `started_at_tick` ticks, and its time limit counts from there.
    pub start: bool,
    pub started_at_tick: u64,
    /// At most this many frames (`None`: to the procedure's end).
    pub frames: Option<u64>,
}

impl ControlLoop<SimBench, SimClock> {
    /// A copy of this loop as it is, in the middle of a run too (ticks,
    /// clock, statistics, the ticks whose bookkeeping is deferred, the next
    /// deadline), with gain `kp` and its bench's base motion brought to rest
    /// at `stop_s` of the motion's own time over `ramp_s` instead
    /// ([`SimBench::restopped`]): what a run that had set that gain and
    /// started that stopping motion from the beginning would hold now, as
    /// long as nothing so far depended on either (the controller disarmed,
    /// every grid instant before `stop_s`). Resumed with
    /// [`Self::resume_procedure`], it ends with the clock and `LoopStats`
    /// of that run. A bad gain or a motion that cannot be restopped is an error.
    pub fn fork_restopped(&self, kp: f64, stop_s: f64, ramp_s: f64) -> Result<Self, LoopError> {
        let io = self.io();
        let bench = io.bench.restopped(stop_s, ramp_s)?;
        let mut controller = self.controller.clone();
        controller.set_kp(kp)?;
        Ok(Self {
            io: Some(Io { bench, clock: io.clock }),
            controller,
            period: self.period,
            period_s: self.period_s,
            ticks: self.ticks,
            next_deadline: self.next_deadline,
            deferred: self.deferred,
            stats: self.stats.clone(),
            record_truth: self.record_truth,
        })
    }

    /// The headless loop of a profile: its simulated bench (chain held to the
    /// controller's limit) at its sample rate, its controller (disarmed), in
    /// simulated time.
    pub fn simulated(model: &ModalModel, profile: &Profile) -> Result<Self, LoopError> {
        let bench = SimBench::from_profile(model, profile)?;
        let controller = Controller::for_profile(model, profile)?;
        Self::new(bench, SimClock::new(), controller, profile.controller.sample_rate_hz)
    }
}

/// The frames of a run after `on_start`, at most `frames` of them:
/// `Some(result)` when the procedure finished, `None` when it was still
/// running after the last one.
fn drive_frames<B: Bench, C: Clock, P: Procedure + ?Sized, S: FnMut(&Frame) + ?Sized>(
    lp: &mut ControlLoop<B, C>,
    procedure: &mut P,
    sink: &mut S,
    name: String,
    limit: TimeLimit,
    frames: u64,
) -> Result<Option<serde_json::Value>, LoopError> {
    // Written in place by every tick.
    let mut frame = Frame::default();
    for _ in 0..frames {
        if limit.expired(lp.ticks) {
            return Err(LoopError::TimedOut { name, limit_s: limit.limit_s() });
        }
        // On an exact clock every tick after the first starts on its slot:
        // the clock and the statistics catch up when the run ends.
        if C::EXACT && lp.next_deadline.is_some() {
            lp.tick_on_slot_into(&mut frame)?;
        } else {
            frame = lp.tick()?;
        }
        sink(&frame);
        match procedure.on_frame(&frame, &mut lp.context()) {
            ProcedureStatus::Running => {}
            ProcedureStatus::Done(value) => return Ok(Some(value)),
            ProcedureStatus::Failed(message) => return Err(LoopError::Procedure { name, message }),
        }
    }
    Ok(None)
}
