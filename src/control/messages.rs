//! What flows through the loop and its channels: the per-tick [`Frame`], the
//! [`Command`]s into the control thread and the [`Telemetry`] out of it.

use serde::Serialize;

use super::procedure::Procedure;
use super::stats::LoopStatsSnapshot;
use crate::bench::{BaseMotion, PlantTruth};

/// One control tick as the controller saw it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Frame {
    /// Ticks since the loop was created (0 for the first).
    pub tick: u64,
    /// Sample instant of this tick, s since the loop was created: the first
    /// tick's sample is at one period (a bench read advances one period).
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
}

/// Commands into the control thread. Applied between ticks, in order.
pub enum Command {
    /// Change the gain (rejected, with a [`Telemetry::Rejected`], if negative or not finite).
    SetKp(f64),
    Arm,
    Disarm,
    /// Start (or replace) the base motion from the current sample instant.
    StartExcitation(Box<dyn BaseMotion>),
    /// Stop the base where it is.
    StopExcitation,
    /// Run a procedure (rejected while another one runs).
    StartProcedure(Box<dyn Procedure>),
    /// Drop the running procedure without a result.
    AbortProcedure,
    /// Let the running procedure finish (now, if none runs), then stop.
    QuitAfterProcedure,
    Quit,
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
    /// A procedure failed or timed out: its name and why.
    ProcedureFailed(String, String),
    Stats(LoopStatsSnapshot),
    /// A command that was not applied, and why.
    Rejected {
        command: String,
        reason: String,
    },
    /// The last message: the loop has stopped and the bench is safe.
    Stopped {
        reason: StopReason,
    },
}
