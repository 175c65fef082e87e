//! What flows through the loop and its channels: the per-tick [`Frame`], the
//! [`Command`]s into the control thread and the [`Telemetry`] out of it.

use serde::Serialize;

use super::observer::LawStatus;
use super::procedure::Procedure;
use super::stats::LoopStatsSnapshot;
use crate::bench::{BaseMotion, PlantTruth};

/// One control tick as the controller saw it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Frame {
    /// Ticks since the loop was created (0 for the first).
    pub tick: u64,
    /// Loop time of this tick's sample, s: `(tick + 1)·T`, a tick count,
    /// not a clock reading (the first tick's sample is at one period; a
    /// simulated bench's read advances its plant by exactly one period). On a
    /// wall clock that missed deadlines it lags real time by the missed slots
    /// (`LoopStats` `missed_deadlines`): a real backend that needs true sample
    /// instants takes them from the slot index, `t0 + (tick + missed)·T`
    /// (`control::runner` module doc).
    pub time_s: f64,
    /// The sensor readings the controller used (after the chain).
    pub sensor_v: [f64; 2],
    /// The commanded actuator volts (before the bench's own clamp); they
    /// apply from the next sample instant on.
    pub actuator_v: [f64; 2],
    /// The plant's true state at this sample (simulated benches only).
    pub truth: Option<PlantTruth>,
    pub kp: f64,
    pub armed: bool,
    /// What the control law did at this tick (P, the observer, or the
    /// observer fallen back to P).
    pub law: LawStatus,
}

/// Why a procedure ended without its result on an `AbortProcedure`.
pub const ABORTED_BY_OPERATOR: &str = "aborted by the operator";
/// Why a procedure ended on the operator's `Disarm`.
pub const ABORTED_BY_DISARM: &str = "aborted: disarmed by the operator";
/// Why a procedure ended on the operator's `StopExcitation`.
pub const ABORTED_BY_STOP_EXCITATION: &str = "aborted: base motion stopped by the operator";

/// Commands into the control thread. Applied between ticks, in order.
///
/// Whenever a procedure ends (done, failed, timed out, aborted by one of
/// these commands) the thread disarms, drives the actuators to 0 V and stops
/// the base.
pub enum Command {
    /// Change the gain (rejected, with a [`Telemetry::Rejected`], if negative or not finite).
    SetKp(f64),
    Arm,
    /// Disarm and drive the actuators to 0 V. While a procedure runs it is
    /// aborted first ([`ABORTED_BY_DISARM`]: it would otherwise re-arm), and
    /// the base is stopped too.
    Disarm,
    /// Start (or replace) the base motion from the current sample instant.
    StartExcitation(Box<dyn BaseMotion>),
    /// Stop the base where it is. While a procedure runs it is aborted
    /// ([`ABORTED_BY_STOP_EXCITATION`]), which also disarms.
    StopExcitation,
    /// Run a procedure (rejected while another one runs).
    StartProcedure(Box<dyn Procedure>),
    /// End the running procedure without its result: reported as
    /// [`Telemetry::ProcedureFailed`] with [`ABORTED_BY_OPERATOR`]. Nothing
    /// happens when none runs.
    AbortProcedure,
    /// Let the running procedure finish (now, if none runs), then stop.
    QuitAfterProcedure,
    Quit,
    /// Change the control law while disarmed ([`super::Controller::set_observer`]):
    /// `Some` the observer law, `None` P. Rejected while armed.
    SetLaw(Option<Box<super::Observer>>),
    /// The client is alive. With a dead-man time set (`SpawnOptions::dead_man`)
    /// the thread disarms by itself when it has had neither a heartbeat nor an
    /// `Arm` for that long while armed, and reports [`Telemetry::DeadMan`].
    Heartbeat,
}

impl std::fmt::Debug for Command {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Command::SetKp(kp) => write!(f, "SetKp({kp})"),
            Command::Arm => f.write_str("Arm"),
            Command::Disarm => f.write_str("Disarm"),
            Command::StartExcitation(_) => f.write_str("StartExcitation(..)"),
            Command::StopExcitation => f.write_str("StopExcitation"),
            Command::StartProcedure(p) => write!(f, "StartProcedure({})", p.name()),
            Command::AbortProcedure => f.write_str("AbortProcedure"),
            Command::QuitAfterProcedure => f.write_str("QuitAfterProcedure"),
            Command::Quit => f.write_str("Quit"),
            Command::Heartbeat => f.write_str("Heartbeat"),
            Command::SetLaw(o) => f.write_str(if o.is_some() { "SetLaw(observer)" } else { "SetLaw(p)" }),
        }
    }
}

/// Why the control thread stopped.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum StopReason {
    /// A `Quit` command.
    Quit,
    /// `QuitAfterProcedure` and the procedure had finished.
    ProcedureFinished,
    /// A bench read or write failed.
    BenchError(String),
    /// Every command sender was dropped: nobody can stop the loop any more.
    CommandsDisconnected,
    /// The telemetry receiver was dropped: nobody listens any more.
    TelemetryDisconnected,
    /// The control thread panicked (the message comes with `LoopHandle::join`).
    Panicked,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Quit => f.write_str("quit"),
            StopReason::ProcedureFinished => f.write_str("procedure finished"),
            StopReason::BenchError(e) => write!(f, "bench error: {e}"),
            StopReason::CommandsDisconnected => f.write_str("command channel disconnected"),
            StopReason::TelemetryDisconnected => f.write_str("telemetry channel disconnected"),
            StopReason::Panicked => f.write_str("control thread panicked"),
        }
    }
}

/// Out of the control thread. Frames and stats are dropped (and counted)
/// when the channel is full; the other messages are queued and retried.
#[derive(Debug, Clone, PartialEq)]
pub enum Telemetry {
    /// A decimated frame.
    Frame(Frame),
    /// A procedure finished: its name and result.
    ProcedureDone(String, serde_json::Value),
    /// A procedure failed, timed out or was aborted: its name and why.
    ProcedureFailed(String, String),
    Stats(LoopStatsSnapshot),
    /// A command that was not applied, and why.
    Rejected {
        command: String,
        reason: String,
    },
    /// The dead-man rule fired: armed with no heartbeat for `silent_s`
    /// (the limit is `timeout_s`), so the loop disarmed and drove the
    /// actuators to 0 V (aborting a running procedure). Queued like a
    /// procedure result, so a client that was stalled reads it when it comes back.
    DeadMan {
        silent_s: f64,
        timeout_s: f64,
    },
    /// The last message: the loop has stopped and the bench is safe.
    Stopped {
        reason: StopReason,
    },
}
