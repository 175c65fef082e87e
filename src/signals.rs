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
//! The mode is a type ([`Catcher<StopFlag>`], [`Catcher<QuitLoop>`]): each
//! carries only what it uses, the flag or the UI's channel.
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

/// The first signal a catcher caught, shared with whoever holds a clone.
/// It is recorded before the signal's action (the flag, the `Quit`) is
/// done, so whoever has seen the action can read it.
#[derive(Debug, Clone, Default)]
pub struct FirstSignal(Arc<AtomicI32>);

impl FirstSignal {
    /// The first signal recorded, if any.
    pub fn get(&self) -> Option<Signal> {
        match self.0.load(Ordering::SeqCst) {
            0 => None,
            n => Some(Signal(n)),
        }
    }

    /// Keep `signal` unless one was kept before; whether it was the first.
    pub fn record(&self, signal: Signal) -> bool {
        self.0.compare_exchange(0, signal.0, Ordering::SeqCst, Ordering::SeqCst).is_ok()
    }
}

/// What the terminal UI gets from its catcher: a channel that wakes its
/// `select!`, sent to after the `Quit` went to the control thread, and the
/// first signal itself, recorded before that `Quit`. Read [`Caught::first`]
/// after joining the control thread: a signal that stopped the loop is then
/// never missed, however the UI's loop ended.
#[derive(Debug, Clone)]
pub struct Caught {
    wake: Receiver<i32>,
    first: FirstSignal,
    hangup_grace: std::time::Duration,
}

/// How long the UI waits, after its terminal failed and no signal was yet
/// caught, for the SIGHUP of a hang-up: the kernel makes the terminal fail
/// before it sends the signal, and the catcher's thread may run later still.
pub const HANGUP_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

impl Caught {
    /// From its parts (a test, or a UI driven without a catcher).
    pub fn new(wake: Receiver<i32>, first: FirstSignal) -> Self {
        Self { wake, first, hangup_grace: HANGUP_GRACE }
    }

    /// The same, waiting up to `grace` in [`Caught::first_after_terminal_lost`]
    /// (a test that must not depend on its threads' scheduling waits long).
    pub fn with_hangup_grace(self, grace: std::time::Duration) -> Self {
        Self { hangup_grace: grace, ..self }
    }

    /// The first signal, after the terminal failed: waits up to the hang-up
    /// grace for one to be caught, returning as soon as one is.
    pub fn first_after_terminal_lost(&self) -> Option<Signal> {
        if self.first().is_none() {
            let _ = self.wake.recv_timeout(self.hangup_grace);
        }
        self.first()
    }

    /// Never wakes, no signal.
    pub fn none() -> Self {
        Self::new(crossbeam_channel::never(), FirstSignal::default())
    }

    /// The first signal's number, once, after its action is done.
    pub fn wake(&self) -> &Receiver<i32> {
        &self.wake
    }

    /// The first signal caught, if any.
    pub fn first(&self) -> Option<Signal> {
        self.first.get()
    }
}

/// What a caught signal does: each mode carries only what it uses.
enum Action {
    /// Headless: the first signal sets `stop`; each later one goes to `again`.
    Flag { stop: Arc<AtomicBool>, again: Box<dyn Fn(Signal) + Send> },
    /// The terminal UI: the first signal sends `Command::Quit` on `commands`,
    /// then its number on `ui`; later ones are ignored.
    Quit { commands: Sender<Command>, ui: Sender<i32> },
}

/// The catcher's thread's side: the first signal seen, and what to do.
struct Handler {
    first: FirstSignal,
    action: Action,
}

impl Handler {
    /// One caught signal, as the catcher's thread handles it.
    fn on_signal(&self, n: i32) {
        // Recorded first: whoever sees the action can read it.
        let first = self.first.record(Signal(n));
        match (&self.action, first) {
            (Action::Flag { stop, .. }, true) => stop.store(true, Ordering::SeqCst),
            (Action::Flag { again, .. }, false) => again(Signal(n)),
            // The bench first, then the UI.
            (Action::Quit { commands, ui }, true) => {
                let _ = commands.send(Command::Quit);
                let _ = ui.try_send(n);
            }
            (Action::Quit { .. }, false) => {}
        }
    }
}

/// The headless runner's kind of [`Catcher`]: a stop flag.
pub struct StopFlag(Arc<AtomicBool>);

/// The terminal UI's kind of [`Catcher`]: `Quit` went to the control
/// thread; the UI hears of it on a channel.
pub struct QuitLoop(Caught);

/// Signal handlers installed for the lifetime of this value; `M` is what
/// the first signal leaves for the caller ([`StopFlag`] or [`QuitLoop`]).
pub struct Catcher<M> {
    mode: M,
    first: FirstSignal,
    handle: Handle,
    thread: Option<JoinHandle<()>>,
}

impl Catcher<StopFlag> {
    /// The first signal sets [`Catcher::flag`]; each later one calls `again`.
    pub fn stop_flag(again: impl Fn(Signal) + Send + 'static) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let action = Action::Flag { stop: Arc::clone(&stop), again: Box::new(again) };
        install(StopFlag(stop), FirstSignal::default(), action)
    }

    /// Set when the first signal arrives; hand it to the work to poll.
    pub fn flag(&self) -> &AtomicBool {
        &self.mode.0
    }
}

impl Catcher<QuitLoop> {
    /// The first signal sends `Command::Quit` on `commands` (the control
    /// thread's channel), then appears on [`Catcher::caught`]; later ones are
    /// ignored.
    pub fn quit_loop(commands: Sender<Command>) -> std::io::Result<Self> {
        let (ui, wake) = crossbeam_channel::bounded(1);
        let first = FirstSignal::default();
        let caught = Caught::new(wake, first.clone());
        install(QuitLoop(caught), first, Action::Quit { commands, ui })
    }

    /// The UI's end: woken once the first signal's `Quit` is sent, and the
    /// signal itself.
    pub fn caught(&self) -> Caught {
        self.mode.0.clone()
    }
}

fn install<M>(mode: M, first: FirstSignal, action: Action) -> std::io::Result<Catcher<M>> {
    let mut signals = Signals::new(CAUGHT)?;
    let handle = signals.handle();
    let handler = Handler { first: first.clone(), action };
    let thread = std::thread::Builder::new().name("avc-signals".into()).spawn(move || {
        for n in signals.forever() {
            handler.on_signal(n);
        }
    })?;
    Ok(Catcher { mode, first, handle, thread: Some(thread) })
}

impl<M> Catcher<M> {
    /// The first signal caught, if any.
    pub fn received(&self) -> Option<Signal> {
        self.first.get()
    }
}

impl<M> Drop for Catcher<M> {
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

    fn handler(action: Action) -> Handler {
        Handler { first: FirstSignal::default(), action }
    }

    fn first(h: &Handler) -> i32 {
        h.first.get().map_or(0, Signal::raw)
    }

    #[test]
    fn the_flag_mode_sets_its_flag_once_and_hands_on_later_signals() {
        let stop = Arc::new(AtomicBool::new(false));
        let (again_tx, again) = crossbeam_channel::unbounded();
        let h = handler(Action::Flag {
            stop: Arc::clone(&stop),
            again: Box::new(move |s| {
                let _ = again_tx.send(s);
            }),
        });
        h.on_signal(SIGTERM);
        assert!(stop.load(Ordering::SeqCst));
        assert_eq!(first(&h), SIGTERM);
        assert!(again.try_recv().is_err(), "the first signal is not an 'again'");
        h.on_signal(SIGHUP);
        h.on_signal(SIGTERM);
        assert_eq!(again.try_iter().collect::<Vec<_>>(), [Signal::SIGHUP, Signal::SIGTERM]);
        assert_eq!(first(&h), SIGTERM, "the first one is kept");
    }

    #[test]
    fn the_quit_mode_quits_the_loop_then_tells_the_ui_once() {
        let (commands, control) = crossbeam_channel::unbounded();
        let (ui, caught) = crossbeam_channel::bounded(1);
        let h = handler(Action::Quit { commands, ui });
        h.on_signal(SIGHUP);
        assert!(matches!(control.try_recv(), Ok(Command::Quit)));
        assert_eq!(caught.try_recv(), Ok(SIGHUP));
        assert_eq!(first(&h), SIGHUP);
        // Later signals: no second Quit, nothing more for the UI.
        h.on_signal(SIGTERM);
        h.on_signal(SIGINT);
        assert!(control.try_recv().is_err(), "a second Quit");
        assert!(caught.try_recv().is_err());
        assert_eq!(first(&h), SIGHUP);
    }

    #[test]
    fn the_signal_is_recorded_before_the_quit_goes_out() {
        // A rendezvous channel: the handler's send completes only when the
        // "control thread" takes the Quit, and what the handler did before
        // it is visible then. The UI's end read at that moment (before it
        // was woken) already names the signal.
        let (commands, control) = crossbeam_channel::bounded(0);
        let (ui, wake) = crossbeam_channel::bounded(1);
        let h = Handler { first: FirstSignal::default(), action: Action::Quit { commands, ui } };
        let caught = Caught::new(wake, h.first.clone());
        let thread = std::thread::spawn(move || h.on_signal(SIGTERM));
        assert!(matches!(control.recv(), Ok(Command::Quit)));
        assert_eq!(caught.first(), Some(Signal::SIGTERM));
        thread.join().unwrap();
        assert_eq!(caught.wake().try_recv(), Ok(SIGTERM));
    }

    #[test]
    fn only_the_first_signal_is_kept() {
        let f = FirstSignal::default();
        assert_eq!(f.get(), None);
        assert!(f.record(Signal::SIGINT));
        assert!(!f.clone().record(Signal::SIGTERM));
        assert_eq!(f.get(), Some(Signal::SIGINT));
        assert_eq!(Caught::none().first(), None);
        assert!(Caught::none().wake().try_recv().is_err());
    }
}
