//! The control thread: [`ControlLoop::spawn`] moves the loop onto its own
//! thread, paced by its clock, with commands in on an unbounded channel (a
//! sender never waits) and telemetry out on a bounded one with `try_send`:
//! a full channel drops the frame or stats message and counts it, so a slow
//! terminal can never stall the loop. Procedure results, rejections and the
//! final `Stopped` are queued (up to [`OUTBOX_CAPACITY`]) and retried each
//! tick ahead of frames; at the stop they get [`FINAL_FLUSH`] to get through.
//!
//! Each iteration: apply the waiting commands in order, tick, hand the frame
//! to the running procedure, then send telemetry. Every way out — `Quit`,
//! `QuitAfterProcedure`, a bench error, a disconnected channel, a panic (a
//! drop guard that owns the loop) — disarms and calls `Bench::make_safe`.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TryRecvError, TrySendError};

use super::clock::Clock;
use super::messages::{Command, StopReason, Telemetry};
use super::procedure::{Procedure, ProcedureStatus};
use super::runner::{ControlLoop, LoopError};
use super::stats::LoopStatsSnapshot;
use crate::bench::Bench;

/// Important messages kept while the telemetry channel is full.
pub const OUTBOX_CAPACITY: usize = 64;
/// How long the stopping thread waits for a reader to take its last messages.
pub const FINAL_FLUSH: Duration = Duration::from_millis(100);

#[derive(Debug, Clone, PartialEq)]
pub struct SpawnOptions {
    /// Bound of the telemetry channel, messages.
    pub telemetry_capacity: usize,
    /// Send every n-th frame (1: all).
    pub frame_every: u64,
    /// Send the loop statistics this often, s of loop time.
    pub stats_every_s: f64,
    pub thread_name: String,
}

impl Default for SpawnOptions {
    fn default() -> Self {
        Self {
            telemetry_capacity: 1024,
            frame_every: 10,
            stats_every_s: 0.5,
            thread_name: "avc-control".into(),
        }
    }
}

/// What the control thread hands back when it stops.
pub struct LoopExit<B: Bench, C: Clock> {
    pub reason: StopReason,
    pub stats: LoopStatsSnapshot,
    /// Set when `Bench::make_safe` failed at the stop.
    pub make_safe_error: Option<String>,
    pub control_loop: ControlLoop<B, C>,
}

/// The running control thread and its two channel ends.
pub struct LoopHandle<B: Bench, C: Clock> {
    commands: Sender<Command>,
    telemetry: Receiver<Telemetry>,
    join: LoopJoin<B, C>,
}

/// Only the thread, for when the channel ends have been taken.
pub struct LoopJoin<B: Bench, C: Clock> {
    thread: std::thread::JoinHandle<LoopExit<B, C>>,
}

impl<B: Bench, C: Clock> LoopJoin<B, C> {
    /// Wait for the thread; a panic in it comes back as [`LoopError::Panicked`].
    pub fn join(self) -> Result<LoopExit<B, C>, LoopError> {
        self.thread.join().map_err(|payload| {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-string panic payload".into());
            LoopError::Panicked(msg)
        })
    }

    pub fn is_finished(&self) -> bool {
        self.thread.is_finished()
    }
}

impl<B: Bench, C: Clock> LoopHandle<B, C> {
    pub fn send(&self, command: Command) -> Result<(), LoopError> {
        self.commands.send(command).map_err(|_| LoopError::Stopped)
    }

    /// Another sender, e.g. for a signal handler that sends `Quit`.
    pub fn commands(&self) -> Sender<Command> {
        self.commands.clone()
    }

    pub fn telemetry(&self) -> &Receiver<Telemetry> {
        &self.telemetry
    }

    pub fn is_finished(&self) -> bool {
        self.join.is_finished()
    }

    /// Wait for the thread to stop (send `Quit` or `QuitAfterProcedure`
    /// first). The channel ends stay open while waiting.
    pub fn join(self) -> Result<LoopExit<B, C>, LoopError> {
        let Self { commands, telemetry, join } = self;
        let exit = join.join();
        drop((commands, telemetry));
        exit
    }

    /// The channel ends and the thread, separately. Dropping the sender (or
    /// the receiver) stops the loop.
    pub fn split(self) -> (Sender<Command>, Receiver<Telemetry>, LoopJoin<B, C>) {
        (self.commands, self.telemetry, self.join)
    }
}

impl<B: Bench + 'static, C: Clock + 'static> ControlLoop<B, C> {
    /// Move the loop onto a control thread.
    pub fn spawn(self, options: SpawnOptions) -> Result<LoopHandle<B, C>, LoopError> {
        let (cmd_tx, cmd_rx) = crossbeam_channel::unbounded();
        let (tel_tx, tel_rx) = crossbeam_channel::bounded(options.telemetry_capacity.max(1));
        let thread = std::thread::Builder::new()
            .name(options.thread_name.clone())
            .spawn(move || thread_main(self, cmd_rx, tel_tx, options))
            .map_err(LoopError::Spawn)?;
        Ok(LoopHandle { commands: cmd_tx, telemetry: tel_rx, join: LoopJoin { thread } })
    }
}

/// Owns the loop on the control thread; makes it safe if dropped while it
/// still holds it (a panic).
struct OwnedSafeExit<B: Bench, C: Clock> {
    lp: Option<ControlLoop<B, C>>,
    telemetry: Sender<Telemetry>,
}

impl<B: Bench, C: Clock> Drop for OwnedSafeExit<B, C> {
    fn drop(&mut self) {
        if let Some(lp) = &mut self.lp {
            lp.controller.disarm();
            let _ = lp.bench.make_safe();
            let _ =
                self.telemetry.send_timeout(Telemetry::Stopped { reason: StopReason::Panicked }, FINAL_FLUSH);
        }
    }
}

struct Outbox {
    queue: VecDeque<Telemetry>,
}

impl Outbox {
    fn push(&mut self, msg: Telemetry) {
        if self.queue.len() >= OUTBOX_CAPACITY {
            // Oldest out: a reader that far behind wants the latest news.
            self.queue.pop_front();
        }
        self.queue.push_back(msg);
    }

    /// Send what fits; `Err` when the receiver is gone.
    fn flush(&mut self, tx: &Sender<Telemetry>) -> Result<(), ()> {
        while let Some(msg) = self.queue.pop_front() {
            match tx.try_send(msg) {
                Ok(()) => {}
                Err(TrySendError::Full(msg)) => {
                    self.queue.push_front(msg);
                    return Ok(());
                }
                Err(TrySendError::Disconnected(_)) => return Err(()),
            }
        }
        Ok(())
    }
}

fn thread_main<B: Bench, C: Clock>(
    lp: ControlLoop<B, C>,
    commands: Receiver<Command>,
    telemetry: Sender<Telemetry>,
    options: SpawnOptions,
) -> LoopExit<B, C> {
    let mut guard = OwnedSafeExit { lp: Some(lp), telemetry: telemetry.clone() };
    let mut outbox = Outbox { queue: VecDeque::new() };
    let reason = match guard.lp.as_mut() {
        Some(lp) => serve(lp, &commands, &telemetry, &options, &mut outbox),
        None => StopReason::Quit,
    };
    let mut lp = guard.lp.take().expect("the guard holds the loop until here");
    let make_safe_error = lp.make_safe().err().map(|e| e.to_string());
    let stats = lp.stats.snapshot();
    outbox.push(Telemetry::Stats(stats));
    outbox.push(Telemetry::Stopped { reason: reason.clone() });
    let deadline = Instant::now() + FINAL_FLUSH;
    for msg in outbox.queue.drain(..) {
        if telemetry.send_deadline(msg, deadline).is_err() {
            break;
        }
    }
    LoopExit { reason, stats, make_safe_error, control_loop: lp }
}

struct Running {
    procedure: Box<dyn Procedure>,
    start_tick: u64,
    limit_ticks: Option<u64>,
}

fn serve<B: Bench, C: Clock>(
    lp: &mut ControlLoop<B, C>,
    commands: &Receiver<Command>,
    telemetry: &Sender<Telemetry>,
    options: &SpawnOptions,
    outbox: &mut Outbox,
) -> StopReason {
    let mut running: Option<Running> = None;
    let mut quit_after_procedure = false;
    let frame_every = options.frame_every.max(1);
    let stats_every = ((options.stats_every_s / lp.period_s()).round() as u64).max(1);
    loop {
        loop {
            let command = match commands.try_recv() {
                Ok(c) => c,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return StopReason::CommandsDisconnected,
            };
            match command {
                Command::Quit => return StopReason::Quit,
                Command::QuitAfterProcedure => quit_after_procedure = true,
                Command::SetKp(kp) => {
                    if let Err(e) = lp.controller_mut().set_kp(kp) {
                        outbox.push(Telemetry::Rejected {
                            command: format!("SetKp({kp})"),
                            reason: e.to_string(),
                        });
                    }
                }
                Command::Arm => lp.controller_mut().arm(),
                Command::Disarm => {
                    if let Err(e) = lp.make_safe() {
                        return StopReason::BenchError(e.to_string());
                    }
                }
                Command::StartExcitation(m) => {
                    if let Err(e) = lp.bench_mut().set_base_motion(Some(m)) {
                        outbox.push(Telemetry::Rejected {
                            command: "StartExcitation".into(),
                            reason: e.to_string(),
                        });
                    }
                }
                Command::StopExcitation => {
                    if let Err(e) = lp.bench_mut().set_base_motion(None) {
                        return StopReason::BenchError(e.to_string());
                    }
                }
                Command::StartProcedure(mut procedure) => {
                    if let Some(r) = &running {
                        outbox.push(Telemetry::Rejected {
                            command: format!("StartProcedure({})", procedure.name()),
                            reason: format!(
                                "procedure {} is still running: abort it first",
                                r.procedure.name()
                            ),
                        });
                        continue;
                    }
                    let status = procedure.on_start(&mut lp.context());
                    let limit_ticks =
                        procedure.time_limit_s().map(|s| (s / lp.period_s()).ceil().max(0.0) as u64);
                    let r = Running { procedure, start_tick: lp.ticks(), limit_ticks };
                    running = finish_or_keep(r, status, outbox);
                }
                Command::AbortProcedure => running = None,
            }
        }
        if quit_after_procedure && running.is_none() {
            return StopReason::ProcedureFinished;
        }

        let frame = match lp.tick() {
            Ok(f) => f,
            Err(e) => return StopReason::BenchError(e.to_string()),
        };

        if let Some(mut r) = running.take() {
            let status = match r.limit_ticks {
                Some(limit) if lp.ticks() - r.start_tick > limit => ProcedureStatus::Failed(format!(
                    "did not finish within its limit of {} s",
                    r.procedure.time_limit_s().unwrap_or_default()
                )),
                _ => r.procedure.on_frame(&frame, &mut lp.context()),
            };
            running = finish_or_keep(r, status, outbox);
        }

        if outbox.flush(telemetry).is_err() {
            return StopReason::TelemetryDisconnected;
        }
        if frame.tick % frame_every == 0 && !send_droppable(lp, telemetry, outbox, Telemetry::Frame(frame)) {
            return StopReason::TelemetryDisconnected;
        }
        if (frame.tick + 1) % stats_every == 0 {
            let stats = Telemetry::Stats(lp.stats().snapshot());
            if !send_droppable(lp, telemetry, outbox, stats) {
                return StopReason::TelemetryDisconnected;
            }
        }
    }
}

/// Report a finished procedure, or keep it running.
fn finish_or_keep(r: Running, status: ProcedureStatus, outbox: &mut Outbox) -> Option<Running> {
    match status {
        ProcedureStatus::Running => Some(r),
        ProcedureStatus::Done(value) => {
            outbox.push(Telemetry::ProcedureDone(r.procedure.name().to_string(), value));
            None
        }
        ProcedureStatus::Failed(message) => {
            outbox.push(Telemetry::ProcedureFailed(r.procedure.name().to_string(), message));
            None
        }
    }
}

/// `try_send` a frame or stats message; counted as dropped when the channel
/// is full or important messages wait. `false` when the receiver is gone.
fn send_droppable<B: Bench, C: Clock>(
    lp: &mut ControlLoop<B, C>,
    tx: &Sender<Telemetry>,
    outbox: &Outbox,
    msg: Telemetry,
) -> bool {
    if !outbox.queue.is_empty() {
        lp.stats_mut().record_dropped_frame();
        return true;
    }
    match tx.try_send(msg) {
        Ok(()) => true,
        Err(TrySendError::Full(_)) => {
            lp.stats_mut().record_dropped_frame();
            true
        }
        Err(TrySendError::Disconnected(_)) => false,
    }
}
