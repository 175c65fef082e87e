//! The control thread: [`ControlLoop::spawn`] moves the loop onto its own
//! thread, paced by its clock, with commands in on an unbounded channel (a
//! sender never waits) and telemetry out on a bounded one with `try_send`:
//! a full channel drops the frame or stats message and counts it, so a slow
//! terminal can never stall the loop. Procedure results, rejections and the
//! final `Stopped` are queued (up to [`OUTBOX_CAPACITY`]) and retried each
//! tick ahead of frames; at the stop they get [`FINAL_FLUSH`] to get through.
//!
//! When the outbox is full the least important message goes: first
//! rejections and statistics, then the oldest procedure result; the final
//! `Stopped` is never the one dropped.
//!
//! Each iteration: apply the waiting commands in order, tick, hand the frame
//! to the running procedure, then send telemetry.
//!
//! Start-up. The thread first pins itself to a CPU if asked
//! ([`SpawnOptions::cpu`]) and reports what it got ([`LoopCpu`], on
//! [`LoopHandle::cpu`] and [`LoopExit::cpu`]); only then does `spawn` hand it
//! the loop, or, when a required CPU was refused, make the bench safe and
//! return [`PinRefused`] without a tick.
//!
//! Safety. Every end of a procedure while the loop goes on — `Done`,
//! `Failed`, a failed `on_start`, its time limit ([`super::procedure`]'s
//! `TimeLimit`, the same rule as `run_procedure`), `AbortProcedure`, and the
//! operator's `Disarm` or `StopExcitation`, which abort a running procedure
//! so that it cannot re-arm — is reported (`ProcedureDone`/`ProcedureFailed`)
//! and then disarms, drives both actuators to 0 V and stops the base
//! ([`ControlLoop::safe_stop`]). Every way out of the thread — `Quit`,
//! `QuitAfterProcedure`, a bench error, a disconnected channel (a procedure
//! still running is reported as aborted), a panic (a drop guard that owns
//! the loop) — does the same.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TryRecvError, TrySendError};

use super::clock::Clock;
use super::messages::{
    Command, StopReason, Telemetry, ABORTED_BY_DISARM, ABORTED_BY_OPERATOR, ABORTED_BY_STOP_EXCITATION,
};
use super::procedure::{Procedure, ProcedureStatus, TimeLimit};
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
    /// Dead-man time: while armed, no `Heartbeat` (nor `Arm`) for this long
    /// of clock time disarms the loop ([`Telemetry::DeadMan`]). `None`: off.
    pub dead_man: Option<Duration>,
    /// Where the control thread runs: pinned to a CPU before its first
    /// tick, or not; what it got is [`LoopHandle::cpu`].
    pub cpu: CpuRequest,
}

/// Where the control thread is asked to run ([`SpawnOptions::cpu`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum CpuRequest {
    /// Wherever the scheduler puts it.
    #[default]
    Any,
    /// Pinned to this CPU if the kernel allows it; otherwise the loop runs
    /// unpinned and says so ([`LoopCpu::NotPinned`]): for a pin that only
    /// trims jitter (the simulated bench's default).
    Prefer(usize),
    /// Pinned to this CPU, or the loop is not started
    /// ([`PinRefused`]): for a CPU the operator chose.
    Require(usize),
}

/// Where the control thread runs, as it found before its first tick.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LoopCpu {
    /// Not asked to pin: any CPU the process may use.
    Any,
    /// Pinned to this CPU (`sched_setaffinity` succeeded).
    Pinned(usize),
    /// Asked for `cpu` and refused by the kernel: it runs unpinned.
    NotPinned { cpu: usize, reason: String },
}

impl LoopCpu {
    /// The CPU the loop has to itself, if it is pinned.
    pub fn pinned(&self) -> Option<usize> {
        match self {
            Self::Pinned(c) => Some(*c),
            Self::Any | Self::NotPinned { .. } => None,
        }
    }
}

/// `any`, the CPU's number, or `not pinned: CPU 1 refused: EPERM: …`.
impl std::fmt::Display for LoopCpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Any => f.write_str("any"),
            Self::Pinned(c) => write!(f, "{c}"),
            Self::NotPinned { cpu, reason } => write!(f, "not pinned: CPU {cpu} refused: {reason}"),
        }
    }
}

/// A [`CpuRequest::Require`] the kernel refused: the loop was not started
/// (it never ticked; the bench was made safe and dropped). It comes as
/// `LoopError::Spawn`; [`PinRefused::of`] finds it there.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not pinned to CPU {cpu}: {reason}")]
pub struct PinRefused {
    pub cpu: usize,
    /// The kernel's answer (`EINVAL: Invalid argument`).
    pub reason: String,
}

impl PinRefused {
    /// The refusal inside a `spawn` error, if that is what it was.
    pub fn of(e: &LoopError) -> Option<&PinRefused> {
        match e {
            LoopError::Spawn(io) => io.get_ref().and_then(|inner| inner.downcast_ref::<PinRefused>()),
            _ => None,
        }
    }
}

impl Default for SpawnOptions {
    fn default() -> Self {
        Self {
            telemetry_capacity: 1024,
            frame_every: 10,
            stats_every_s: 0.5,
            thread_name: "avc-control".into(),
            dead_man: None,
            cpu: CpuRequest::Any,
        }
    }
}

/// What the control thread hands back when it stops.
pub struct LoopExit<B: Bench, C: Clock> {
    pub reason: StopReason,
    pub stats: LoopStatsSnapshot,
    /// Set when `Bench::make_safe` failed at the stop.
    pub make_safe_error: Option<String>,
    /// Messages of the final flush (the last statistics, `Stopped`, a
    /// result) that no reader took within [`FINAL_FLUSH`]: 0 when the
    /// client read to the end ([`LoopJoin::join_draining`]).
    pub undelivered: usize,
    /// Where the thread ran (as [`LoopHandle::cpu`]).
    pub cpu: LoopCpu,
    pub control_loop: ControlLoop<B, C>,
}

/// The running control thread and its two channel ends.
pub struct LoopHandle<B: Bench, C: Clock> {
    commands: Sender<Command>,
    telemetry: Receiver<Telemetry>,
    join: LoopJoin<B, C>,
    cpu: LoopCpu,
}

/// Only the thread, for when the channel ends have been taken.
pub struct LoopJoin<B: Bench, C: Clock> {
    /// `None` only when the loop was never handed over (a refused start,
    /// inside `spawn`): a `LoopJoin` given out always has one.
    thread: std::thread::JoinHandle<Option<LoopExit<B, C>>>,
}

impl<B: Bench, C: Clock> LoopJoin<B, C> {
    /// Wait for the thread; a panic in it comes back as [`LoopError::Panicked`].
    pub fn join(self) -> Result<LoopExit<B, C>, LoopError> {
        match self.thread.join() {
            Ok(Some(exit)) => Ok(exit),
            Ok(None) => Err(LoopError::Stopped),
            Err(payload) => {
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "non-string panic payload".into());
                Err(LoopError::Panicked(msg))
            }
        }
    }

    /// Wait for the thread while taking (and dropping) the telemetry it
    /// still sends, so that its final flush never waits [`FINAL_FLUSH`] for
    /// a reader: the exit of a client that has stopped reading. The thread
    /// makes the bench safe before that flush, and the receiver stays open
    /// to the end, so the stop reads as its cause (`quit`), not as
    /// "telemetry disconnected". Send `Quit` first.
    pub fn join_draining(self, telemetry: Receiver<Telemetry>) -> Result<LoopExit<B, C>, LoopError> {
        // Ends when the thread has dropped its senders: it has stopped.
        for _ in telemetry.iter() {}
        self.join()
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

    /// Where the control thread runs: what it reported before its first
    /// tick, not what was asked.
    pub fn cpu(&self) -> &LoopCpu {
        &self.cpu
    }

    /// Wait for the thread to stop (send `Quit` or `QuitAfterProcedure`
    /// first). The channel ends stay open while waiting.
    pub fn join(self) -> Result<LoopExit<B, C>, LoopError> {
        let Self { commands, telemetry, join, .. } = self;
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
        self.spawn_pinned_by(options, pin_current_thread)
    }

    /// [`Self::spawn`], the control thread pinning itself with `pin` (the
    /// real one is [`pin_current_thread`]; a test's may fail). The thread
    /// starts, pins itself as `options.cpu` asks and reports what it got;
    /// only then is the loop handed to it, so a refused
    /// [`CpuRequest::Require`] returns [`PinRefused`] (as `LoopError::Spawn`)
    /// with the loop never ticked and the bench made safe.
    pub fn spawn_pinned_by(
        self,
        options: SpawnOptions,
        pin: impl FnOnce(&[usize]) -> nix::Result<()> + Send + 'static,
    ) -> Result<LoopHandle<B, C>, LoopError> {
        let (cmd_tx, cmd_rx) = crossbeam_channel::unbounded();
        let (tel_tx, tel_rx) = crossbeam_channel::bounded(options.telemetry_capacity.max(1));
        let (cpu_tx, cpu_rx) = crossbeam_channel::bounded(1);
        let (loop_tx, loop_rx) = crossbeam_channel::bounded::<ControlLoop<B, C>>(1);
        let request = options.cpu;
        let thread = std::thread::Builder::new()
            .name(options.thread_name.clone())
            .spawn(move || {
                let cpu = match request {
                    CpuRequest::Any => LoopCpu::Any,
                    CpuRequest::Prefer(c) | CpuRequest::Require(c) => match pin(&[c]) {
                        Ok(()) => LoopCpu::Pinned(c),
                        Err(e) => LoopCpu::NotPinned { cpu: c, reason: e.to_string() },
                    },
                };
                let _ = cpu_tx.send(cpu.clone());
                // No loop: the start was refused.
                let lp = loop_rx.recv().ok()?;
                Some(thread_main(lp, cmd_rx, tel_tx, options, cpu))
            })
            .map_err(LoopError::Spawn)?;
        let join = LoopJoin { thread };
        // The thread sends before anything else it does; nothing: it panicked in `pin`.
        let Ok(cpu) = cpu_rx.recv() else {
            drop(loop_tx);
            let mut lp = self;
            let _ = lp.safe_stop();
            return Err(join.join().err().unwrap_or(LoopError::Panicked("while pinning".into())));
        };
        if let (CpuRequest::Require(_), LoopCpu::NotPinned { cpu, reason }) = (request, &cpu) {
            let refused = PinRefused { cpu: *cpu, reason: reason.clone() };
            drop(loop_tx);
            let _ = join.thread.join();
            let mut lp = self;
            let _ = lp.safe_stop();
            return Err(LoopError::Spawn(std::io::Error::other(refused)));
        }
        // The thread waits on this channel: it cannot be gone.
        let _ = loop_tx.send(self);
        Ok(LoopHandle { commands: cmd_tx, telemetry: tel_rx, join, cpu })
    }
}

/// Restrict the calling thread to `cpus` (threads it spawns later inherit
/// the set).
pub fn pin_current_thread(cpus: &[usize]) -> nix::Result<()> {
    let mut set = nix::sched::CpuSet::new();
    for &c in cpus {
        set.set(c)?;
    }
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &set)
}

/// The CPUs this process may run on, in order.
pub fn allowed_cpus() -> Vec<usize> {
    match nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)) {
        Ok(set) => (0..nix::sched::CpuSet::count()).filter(|&c| set.is_set(c).unwrap_or(false)).collect(),
        Err(_) => Vec::new(),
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
        if let Some(mut lp) = self.lp.take() {
            // Safe first: `Stopped` promises it.
            let _ = lp.safe_stop();
            drop(lp);
            let _ =
                self.telemetry.send_timeout(Telemetry::Stopped { reason: StopReason::Panicked }, FINAL_FLUSH);
        }
    }
}

/// Messages that must not be dropped like frames, waiting for room in the channel.
#[derive(Default)]
struct Outbox {
    queue: VecDeque<Telemetry>,
}

/// What a full outbox keeps longest: the final `Stopped`, then procedure
/// results, then the rest (rejections, statistics).
fn importance(msg: &Telemetry) -> u8 {
    match msg {
        Telemetry::Stopped { .. } => 2,
        Telemetry::ProcedureDone(..) | Telemetry::ProcedureFailed(..) | Telemetry::DeadMan { .. } => 1,
        Telemetry::Frame(_) | Telemetry::Stats(_) | Telemetry::Rejected { .. } => 0,
    }
}

impl Outbox {
    fn push(&mut self, msg: Telemetry) {
        if self.queue.len() >= OUTBOX_CAPACITY {
            let least = self.queue.iter().map(importance).min().unwrap_or(u8::MAX);
            if importance(&msg) < least {
                // Everything queued matters more than this one.
                return;
            }
            // The oldest of the least important: a reader that far behind
            // wants the latest news of that kind.
            if let Some(i) = self.queue.iter().position(|m| importance(m) == least) {
                self.queue.remove(i);
            }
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
    cpu: LoopCpu,
) -> LoopExit<B, C> {
    let mut guard = OwnedSafeExit { lp: Some(lp), telemetry: telemetry.clone() };
    let mut outbox = Outbox::default();
    let mut running = None;
    let reason = match guard.lp.as_mut() {
        Some(lp) => {
            let frame_every = options.frame_every.max(1);
            let stats_every = ((options.stats_every_s / lp.period_s()).round() as u64).max(1);
            let dead_man = options.dead_man.map(|timeout| DeadMan::new(timeout, lp.clock().now()));
            Server {
                lp,
                commands: &commands,
                telemetry: &telemetry,
                outbox: &mut outbox,
                running: &mut running,
                quit_after_procedure: false,
                frame_every,
                stats_every,
                dead_man,
            }
            .run()
        }
        None => StopReason::Quit,
    };
    let mut lp = guard.lp.take().expect("the guard holds the loop until here");
    if let Some(r) = running.take() {
        let why = format!("aborted: the control loop stopped ({reason})");
        outbox.push(Telemetry::ProcedureFailed(r.procedure.name().to_string(), why));
    }
    let make_safe_error = lp.safe_stop().err().map(|e| e.to_string());
    let stats = lp.stats.snapshot();
    outbox.push(Telemetry::Stats(stats));
    outbox.push(Telemetry::Stopped { reason: reason.clone() });
    let deadline = Instant::now() + FINAL_FLUSH;
    let mut undelivered = 0;
    for msg in outbox.queue.drain(..) {
        if undelivered > 0 || telemetry.send_deadline(msg, deadline).is_err() {
            undelivered += 1;
        }
    }
    LoopExit { reason, stats, make_safe_error, undelivered, cpu, control_loop: lp }
}

struct Running {
    procedure: Box<dyn Procedure>,
    limit: TimeLimit,
}

/// `Err(reason)`: the thread stops for that reason.
type Flow = Result<(), StopReason>;

fn bench_error(e: impl std::fmt::Display) -> StopReason {
    StopReason::BenchError(e.to_string())
}

/// The serving loop's state on the control thread.
struct Server<'a, B: Bench, C: Clock> {
    lp: &'a mut ControlLoop<B, C>,
    commands: &'a Receiver<Command>,
    telemetry: &'a Sender<Telemetry>,
    outbox: &'a mut Outbox,
    running: &'a mut Option<Running>,
    quit_after_procedure: bool,
    frame_every: u64,
    stats_every: u64,
    dead_man: Option<DeadMan>,
}

/// Why a procedure ended on the dead-man rule.
pub const ABORTED_BY_DEAD_MAN: &str = "aborted: no heartbeat from the client (dead-man rule)";

/// The dead-man rule: while armed, the client must show it is alive at
/// least every `timeout` of clock time (a `Heartbeat`, or the `Arm` itself).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadMan {
    timeout: Duration,
    last_sign_of_life: Duration,
}

impl DeadMan {
    pub fn new(timeout: Duration, now: Duration) -> Self {
        Self { timeout, last_sign_of_life: now }
    }

    /// A heartbeat or an `Arm` at `now`.
    pub fn alive(&mut self, now: Duration) {
        self.last_sign_of_life = self.last_sign_of_life.max(now);
    }

    /// `Some(silence)` when the loop, armed at `now`, has heard nothing for
    /// longer than the timeout: it must disarm. The silence restarts from
    /// `now`, so the rule fires once per silence.
    pub fn check(&mut self, now: Duration, armed: bool) -> Option<Duration> {
        let silent = now.saturating_sub(self.last_sign_of_life);
        if armed && silent > self.timeout {
            self.last_sign_of_life = now;
            Some(silent)
        } else {
            None
        }
    }

    pub fn timeout(&self) -> Duration {
        self.timeout
    }
}

impl<B: Bench, C: Clock> Server<'_, B, C> {
    fn run(&mut self) -> StopReason {
        loop {
            if let Err(reason) = self.iteration() {
                return reason;
            }
        }
    }

    fn iteration(&mut self) -> Flow {
        loop {
            match self.commands.try_recv() {
                Ok(command) => self.apply(command)?,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return Err(StopReason::CommandsDisconnected),
            }
        }
        if self.quit_after_procedure && self.running.is_none() {
            return Err(StopReason::ProcedureFinished);
        }
        self.check_dead_man()?;

        let frame = self.lp.tick().map_err(bench_error)?;

        if let Some(mut r) = self.running.take() {
            let status = r.procedure.on_frame(&frame, &mut self.lp.context());
            self.keep_or_end(r, status)?;
        }

        if self.outbox.flush(self.telemetry).is_err() {
            return Err(StopReason::TelemetryDisconnected);
        }
        if frame.tick % self.frame_every == 0 {
            self.send_droppable(Telemetry::Frame(frame))?;
        }
        if (frame.tick + 1) % self.stats_every == 0 {
            self.send_droppable(Telemetry::Stats(self.lp.stats().snapshot()))?;
        }
        Ok(())
    }

    fn apply(&mut self, command: Command) -> Flow {
        match command {
            Command::Quit => return Err(StopReason::Quit),
            Command::QuitAfterProcedure => self.quit_after_procedure = true,
            Command::SetKp(kp) => {
                if let Err(e) = self.lp.controller_mut().set_kp(kp) {
                    self.outbox
                        .push(Telemetry::Rejected { command: format!("SetKp({kp})"), reason: e.to_string() });
                }
            }
            Command::SetLaw(observer) => {
                let name = if observer.is_some() { "SetLaw(observer)" } else { "SetLaw(p)" };
                let refused = if self.running.is_some() {
                    Some(
                        "a procedure is running: the control law changes only between measurements"
                            .to_string(),
                    )
                } else {
                    self.lp.controller_mut().set_observer(observer).err().map(|e| e.to_string())
                };
                if let Some(reason) = refused {
                    self.outbox.push(Telemetry::Rejected { command: name.into(), reason });
                }
            }
            Command::Arm => {
                self.heartbeat();
                self.lp.controller_mut().arm();
            }
            Command::Heartbeat => self.heartbeat(),
            Command::Disarm => match self.running.take() {
                // The procedure would re-arm (a settling run does at its stop).
                Some(r) => self.end(r, Err(ABORTED_BY_DISARM.into()))?,
                None => self.lp.make_safe().map_err(bench_error)?,
            },
            Command::StartExcitation(m) => {
                if let Err(e) = self.lp.bench_mut().set_base_motion(Some(m)) {
                    self.outbox.push(Telemetry::Rejected {
                        command: "StartExcitation".into(),
                        reason: e.to_string(),
                    });
                }
            }
            Command::StopExcitation => match self.running.take() {
                Some(r) => self.end(r, Err(ABORTED_BY_STOP_EXCITATION.into()))?,
                None => self.lp.bench_mut().set_base_motion(None).map_err(bench_error)?,
            },
            Command::StartProcedure(mut procedure) => {
                if let Some(r) = self.running.as_ref() {
                    let reason = format!("procedure {} is still running: abort it first", r.procedure.name());
                    let command = format!("StartProcedure({})", procedure.name());
                    self.outbox.push(Telemetry::Rejected { command, reason });
                    return Ok(());
                }
                let limit = TimeLimit::new(procedure.as_ref(), self.lp.period_s(), self.lp.ticks());
                let status = procedure.on_start(&mut self.lp.context());
                self.keep_or_end(Running { procedure, limit }, status)?;
            }
            Command::AbortProcedure => {
                if let Some(r) = self.running.take() {
                    self.end(r, Err(ABORTED_BY_OPERATOR.into()))?;
                }
            }
        }
        Ok(())
    }

    fn heartbeat(&mut self) {
        let now = self.lp.clock().now();
        if let Some(d) = self.dead_man.as_mut() {
            d.alive(now);
        }
    }

    /// Disarm (and abort a running procedure) when the client has been
    /// silent past the dead-man time while armed.
    fn check_dead_man(&mut self) -> Flow {
        if self.dead_man.is_none() {
            return Ok(());
        }
        let now = self.lp.clock().now();
        let armed = self.lp.controller().is_armed();
        let Some(d) = self.dead_man.as_mut() else { return Ok(()) };
        let Some(silent) = d.check(now, armed) else { return Ok(()) };
        let timeout_s = d.timeout().as_secs_f64();
        match self.running.take() {
            Some(r) => self.end(r, Err(ABORTED_BY_DEAD_MAN.into()))?,
            None => self.lp.make_safe().map_err(bench_error)?,
        }
        self.outbox.push(Telemetry::DeadMan { silent_s: silent.as_secs_f64(), timeout_s });
        Ok(())
    }

    /// Keep a procedure that is still running within its time limit, or end it.
    fn keep_or_end(&mut self, r: Running, status: ProcedureStatus) -> Flow {
        match status {
            ProcedureStatus::Running if r.limit.expired(self.lp.ticks()) => {
                let why = r.limit.message();
                self.end(r, Err(why))
            }
            ProcedureStatus::Running => {
                *self.running = Some(r);
                Ok(())
            }
            ProcedureStatus::Done(value) => self.end(r, Ok(value)),
            ProcedureStatus::Failed(why) => self.end(r, Err(why)),
        }
    }

    /// Report a procedure's end, then disarm, 0 V and stop the base. A bench
    /// that cannot be made safe stops the thread.
    fn end(&mut self, r: Running, outcome: Result<serde_json::Value, String>) -> Flow {
        let name = r.procedure.name().to_string();
        drop(r);
        self.outbox.push(match outcome {
            Ok(value) => Telemetry::ProcedureDone(name, value),
            Err(why) => Telemetry::ProcedureFailed(name, why),
        });
        self.lp.safe_stop().map_err(bench_error)
    }

    /// `try_send` a frame or stats message; counted as dropped when the
    /// channel is full or important messages wait.
    fn send_droppable(&mut self, msg: Telemetry) -> Flow {
        if !self.outbox.queue.is_empty() {
            self.lp.stats_mut().record_dropped_frame();
            return Ok(());
        }
        match self.telemetry.try_send(msg) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.lp.stats_mut().record_dropped_frame();
                Ok(())
            }
            Err(TrySendError::Disconnected(_)) => Err(StopReason::TelemetryDisconnected),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_man_fires_once_per_silence_and_only_while_armed() {
        let ms = Duration::from_millis;
        let mut d = DeadMan::new(ms(1000), ms(0));
        // Disarmed: silence does not matter.
        assert_eq!(d.check(ms(5000), false), None);
        d.alive(ms(5000));
        // Armed, heartbeats 400 ms apart: never more than 1 s silent.
        for t in (5400..=8200).step_by(400) {
            assert_eq!(d.check(ms(t), true), None, "at {t} ms");
            d.alive(ms(t));
        }
        // At exactly the timeout it still holds; 1 ms past it fires.
        assert_eq!(d.check(ms(9200), true), None);
        assert_eq!(d.check(ms(9201), true), Some(ms(1001)));
        // Fired once: the silence restarts from there.
        assert_eq!(d.check(ms(9300), true), None);
        assert_eq!(d.check(ms(10_202), true), Some(ms(1001)));
        // A late heartbeat never moves the sign of life back.
        d.alive(ms(100));
        assert_eq!(d.check(ms(10_900), true), None);
    }

    fn rejected(k: usize) -> Telemetry {
        Telemetry::Rejected { command: format!("SetKp(-{k})"), reason: "negative gain".into() }
    }

    #[test]
    fn a_full_outbox_drops_rejections_before_results() {
        let mut outbox = Outbox { queue: VecDeque::new() };
        outbox.push(Telemetry::ProcedureDone("sweep".into(), serde_json::json!({ "f": 3.59 })));
        for k in 0..2 * OUTBOX_CAPACITY {
            outbox.push(rejected(k));
        }
        assert_eq!(outbox.queue.len(), OUTBOX_CAPACITY);
        assert!(matches!(outbox.queue.front(), Some(Telemetry::ProcedureDone(name, _)) if name == "sweep"));
        // The newest rejections stay: the last pushed was k = 127.
        let last = format!("SetKp(-{})", 2 * OUTBOX_CAPACITY - 1);
        assert!(matches!(outbox.queue.back(), Some(Telemetry::Rejected { command, .. }) if *command == last));
    }

    #[test]
    fn a_full_outbox_of_results_keeps_the_newest_and_the_final_stopped() {
        let mut outbox = Outbox { queue: VecDeque::new() };
        // 70 results into 64 places: results 6..=69 stay.
        for k in 0..70 {
            outbox.push(Telemetry::ProcedureFailed(format!("p{k}"), "gave up".into()));
        }
        assert!(matches!(outbox.queue.front(), Some(Telemetry::ProcedureFailed(n, _)) if n == "p6"));
        // A rejection has nowhere to go: it is the one dropped.
        outbox.push(rejected(0));
        assert!(!outbox.queue.iter().any(|m| matches!(m, Telemetry::Rejected { .. })));
        // The final Stopped pushes out the oldest result.
        outbox.push(Telemetry::Stopped { reason: StopReason::Quit });
        assert_eq!(outbox.queue.len(), OUTBOX_CAPACITY);
        assert!(matches!(outbox.queue.front(), Some(Telemetry::ProcedureFailed(n, _)) if n == "p7"));
        assert!(matches!(outbox.queue.back(), Some(Telemetry::Stopped { .. })));
    }
}
