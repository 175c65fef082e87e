//! The control core: the proportional controller of Eq 17 with its clamps
//! ([`controller`]), an injected clock ([`clock`]: simulated time for
//! headless runs, wall time for the real loop), the loop runner
//! ([`runner::ControlLoop`]: read → controller → write, one tick per period,
//! docs/model.md §3 for the one-sample delay), procedures the loop runs on
//! command ([`procedure`]), loop statistics with bounded memory ([`stats`]) and
//! the control thread with its command and telemetry channels ([`thread`],
//! [`messages`]).
//!
//! Two ways to run, the same tick code:
//!
//! ```text
//!  headless:  ControlLoop<SimBench, SimClock>::run_procedure(&mut proc, &mut sink)
//!             └─ unpaced, every Frame to the sink, returns the procedure's JSON
//!  UI:        ControlLoop::spawn(options) ─► LoopHandle
//!             Command ──(unbounded)──► control thread ──(bounded, try_send)──► Telemetry
//!             a full telemetry channel drops the frame and counts it; the loop never blocks
//! ```
//!
//! Safety. Every way out of a run disarms the controller, calls
//! `Bench::make_safe` (both actuators at 0 V) and stops the base motion
//! (`ControlLoop::safe_stop`): `run_procedure` returning `Ok` or `Err`
//! (procedure done, failed or timed out, bench error) and a panic inside it
//! (a drop guard); on the control thread every end of a procedure (done,
//! failed, timed out, aborted, or the operator's `Disarm`/`StopExcitation`
//! while it runs) and the thread stopping on `Quit`, on a bench error, when
//! its command or telemetry channel is disconnected, or on a panic (a drop
//! guard that owns the loop); and dropping a `ControlLoop` (e.g. after
//! `run_for`). `ControlLoop::make_safe` disarms and zeroes the actuators by
//! hand, leaving the base moving. Drop does not run on SIGINT/SIGHUP or with
//! `panic = "abort"`: the binary must catch those signals and quit the loop,
//! and a real bench backend must make itself safe on its own `Drop` as well
//! (`into_parts` hands the bench on untouched).
//!
//! Time. Loop time (`Frame::time_s`) counts ticks, `ticks·T`; with missed
//! deadlines on a wall clock it lags real time (see `runner`).
//!
//! Sign convention: the controller drives channel `i`'s actuator (the face
//! opposite sensor `i`) with `clamp(Kp·v̂ᵢ, 0, limit)`. Sensor 1 reads `−v`,
//! so the differential voltage is `u = Kp·v` inside the limits (Eq 17).

pub mod clock;
pub mod controller;
pub mod free_decay;
pub mod messages;
pub mod observer;
pub mod observer_loop;
pub mod procedure;
pub mod runner;
pub mod stats;
pub mod thread;

pub use clock::{spin_margin, Clock, Monotonic, SimClock, SpinMarginError, TimeSource, WallClock};
pub use controller::{ControlError, Controller};
pub use free_decay::{DecaySignal, FreeDecay, FreeDecayResult};
pub use messages::{
    Command, Frame, StopReason, Telemetry, ABORTED_BY_DISARM, ABORTED_BY_OPERATOR, ABORTED_BY_STOP_EXCITATION,
};
pub use observer::{LawStatus, Observer, ObserverError};
pub use observer_loop::ObserverLoop;
pub use procedure::{LoopContext, Procedure, ProcedureStatus};
pub use runner::{ControlLoop, LoopError, RunPart};
pub use stats::{LoopStats, LoopStatsSnapshot};
pub use thread::{
    CpuRequest, DeadMan, LoopCpu, LoopExit, LoopHandle, LoopJoin, PinRefused, SpawnOptions,
    ABORTED_BY_DEAD_MAN,
};
