//! SIGINT, SIGTERM and SIGHUP turned into a stop flag, so that a run can end
//! cleanly: the work polls the flag, removes what it wrote and the binary
//! exits with the conventional status `128 + signal` (130, 143, 129).
//!
//! ```ignore
//! let interrupts = signals::Interrupts::install()?;
//! match work(interrupts.stop_flag()) {
//!     Err(Cancelled) => return Err(interrupts.interrupted("the run was stopped").into()),
//!     ...
//! }
//! ```
//!
//! The catcher is the library's (`avc_tui::signals`, shared with the
//! terminal UI, whose signals go to the control thread instead). The first
//! signal sets the flag; a second one while the work is still
//! stopping ends the process at once with the same status (what a user
//! pressing Ctrl-C twice expects; anything a run left then is what SIGKILL
//! would leave, and the next run removes it). Keep the [`Interrupts`] alive
//! for as long as the work may be interrupted: dropping it unregisters the
//! handlers.

use std::io::Write;

pub use avc_tui::signals::Signal;
use avc_tui::signals::{Catcher, StopFlag};

/// The work stopped because of `signal`; `main` exits with its status.
#[derive(Debug, thiserror::Error)]
#[error("interrupted by {}: {what}", signal.name())]
pub struct Interrupted {
    pub signal: Signal,
    /// What was stopped and what was left, for the one-line message.
    pub what: String,
}

/// Signal handlers installed for the lifetime of this value
/// (`avc_tui::signals::Catcher` with a stop flag).
pub struct Interrupts {
    catcher: Catcher<StopFlag>,
}

impl Interrupts {
    /// Catch `avc_tui::signals::CAUGHT` from now on.
    pub fn install() -> std::io::Result<Self> {
        let catcher = Catcher::stop_flag(|signal| {
            // stderr may be gone (SIGHUP): nothing to do about it.
            let _ = writeln!(
                std::io::stderr(),
                "avc-tui: {} again: stopping at once; the next run into the same place removes what this one left",
                signal.name()
            );
            std::process::exit(i32::from(signal.exit_status()));
        })?;
        Ok(Self { catcher })
    }

    /// Set when the first signal arrives; hand it to the work to poll.
    pub fn stop_flag(&self) -> &std::sync::atomic::AtomicBool {
        self.catcher.flag()
    }

    /// The error for `main` after the work stopped because of the flag.
    /// (The flag is only set by a signal, so one was received; SIGINT is
    /// reported should that ever not hold.)
    pub fn interrupted(&self, what: impl Into<String>) -> Interrupted {
        Interrupted { signal: self.catcher.received().unwrap_or(Signal::SIGINT), what: what.into() }
    }
}
