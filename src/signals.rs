//! The one signal catcher of the binary's two long-running modes: SIGINT,
//! SIGTERM and SIGHUP caught on a thread of their own
//! (`signal_hook::iterator::Signals`, so nothing runs in signal context but
//! signal-hook's self-pipe write), and turned into
//!
//! - a stop flag the work polls ([`Catcher::stop_flag`]: the headless
//!   runner), later signals handed to a callback (the binary ends the
//!   process at once on a second one); or
//! - `Command::Quit` sent straight to the control thread
//!   ([`Catcher::quit_loop`]: the terminal UI), not through the UI loop:
//!   after an SSH hang-up terminal input can fail or spin, and the bench
//!   must be made safe regardless. The UI hears of it afterwards on
//!   [`Catcher::caught`]. Later signals are ignored: the control thread is
//!   already stopping, and ending the process before it has driven the
//!   actuators to 0 V would leave them driven.
//!
//! Either way the first signal is kept ([`Catcher::received`]) for the exit
//! status, `128 + N` ([`Signal::exit_status`]). Keep the [`Catcher`] alive
//! for as long as the work may be interrupted: dropping it unregisters the
//! handlers and joins its thread.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender};
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::iterator::{Handle, Signals};

use crate::control::Command;

/// The signals a [`Catcher`] catches.
pub const CAUGHT: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];

/// A caught signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal(i32);

impl Signal {
    pub const SIGINT: Self = Self(SIGINT);
    pub const SIGTERM: Self = Self(SIGTERM);
    pub const SIGHUP: Self = Self(SIGHUP);

    /// From its number.
    pub fn from_raw(n: i32) -> Self {
        Self(n)
    }

    /// Its number.
    pub fn raw(self) -> i32 {
        self.0
    }

    /// `SIGINT`, `SIGTERM`, `SIGHUP` (or `signal N`).
    pub fn name(self) -> String {
        match self.0 {
            SIGINT => "SIGINT".into(),
            SIGTERM => "SIGTERM".into(),
            SIGHUP => "SIGHUP".into(),
            n => format!("signal {n}"),
        }
    }

    /// The shell's convention for a process ended by this signal: 128 + N
    /// (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP).
    pub fn exit_status(self) -> u8 {
        u8::try_from(128 + self.0).unwrap_or(u8::MAX)
    }
}

/// What the first signal does.
enum First {
    Flag,
    Quit(Sender<Command>),
}

/// Signal handlers installed for the lifetime of this value.
pub struct Catcher {
    stop: Arc<AtomicBool>,
    first: Arc<AtomicI32>,
    caught: Receiver<i32>,
    handle: Handle,
    thread: Option<JoinHandle<()>>,
}

impl Catcher {
    /// The first signal sets [`Catcher::flag`]; each later one calls `again`.
    pub fn stop_flag(again: impl Fn(Signal) + Send + 'static) -> std::io::Result<Self> {
        Self::install(First::Flag, Box::new(again))
    }

    /// The first signal sends `Command::Quit` on `commands` (the control
    /// thread's channel), then appears on [`Catcher::caught`]; later ones are
    /// ignored.
    pub fn quit_loop(commands: Sender<Command>) -> std::io::Result<Self> {
        Self::install(First::Quit(commands), Box::new(|_| {}))
    }

    fn install(first: First, again: Box<dyn Fn(Signal) + Send>) -> std::io::Result<Self> {
        let mut signals = Signals::new(CAUGHT)?;
        let handle = signals.handle();
        let stop = Arc::new(AtomicBool::new(false));
        let first_seen = Arc::new(AtomicI32::new(0));
        let (tx, caught) = crossbeam_channel::bounded(1);
        let (stop_in, seen_in) = (Arc::clone(&stop), Arc::clone(&first_seen));
        let thread = std::thread::Builder::new().name("avc-signals".into()).spawn(move || {
            for n in signals.forever() {
                if seen_in.compare_exchange(0, n, Ordering::SeqCst, Ordering::SeqCst).is_ok() {
                    // The bench first, then whoever is told.
                    if let First::Quit(commands) = &first {
                        let _ = commands.send(Command::Quit);
                    }
                    stop_in.store(true, Ordering::SeqCst);
                    let _ = tx.try_send(n);
                } else {
                    again(Signal(n));
                }
            }
        })?;
        Ok(Self { stop, first: first_seen, caught, handle, thread: Some(thread) })
    }

    /// Set when the first signal arrives; hand it to the work to poll.
    pub fn flag(&self) -> &AtomicBool {
        &self.stop
    }

    /// The first signal's number, once, after its action is done (for a
    /// `select!`).
    pub fn caught(&self) -> Receiver<i32> {
        self.caught.clone()
    }

    /// The first signal caught, if any.
    pub fn received(&self) -> Option<Signal> {
        match self.first.load(Ordering::SeqCst) {
            0 => None,
            n => Some(Signal(n)),
        }
    }
}

impl Drop for Catcher {
    fn drop(&mut self) {
        self.handle.close();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_statuses_follow_the_shell_convention() {
        assert_eq!(Signal::SIGINT.exit_status(), 130);
        assert_eq!(Signal::SIGTERM.exit_status(), 143);
        assert_eq!(Signal::SIGHUP.exit_status(), 129);
        assert_eq!(Signal::SIGTERM.name(), "SIGTERM");
        assert_eq!(Signal::from_raw(1), Signal::SIGHUP);
    }
}
