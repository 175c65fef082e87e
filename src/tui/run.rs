//! The terminal side: set the terminal up (raw mode, alternate screen,
//! hidden cursor) and put it back on every way out, and run the UI loop.
//!
//! One `select!` waits on four sources: key input (a thread blocking in
//! `crossterm::event::read`, into a channel), telemetry from the control
//! thread, a caught signal, and the frame tick. Telemetry is drained and
//! folded as it comes; the screen is redrawn on the tick, at most `fps`
//! times a second, and only when something changed. Each tick also sends a
//! `Heartbeat`: the control thread's dead-man rule disarms when they stop.
//!
//! Signals (SIGINT, SIGTERM, SIGHUP) are caught on their own thread
//! (`crate::signals::Catcher::quit_loop`, the catcher headless runs use
//! too), which sends `Quit` straight to the control thread's command
//! channel, not through this loop: after an SSH hang-up terminal
//! input can fail or spin, and the bench must be made safe regardless. A
//! panic in this loop is caught; the loop is told to quit and joined, then
//! the panic goes on. A panic hook restores the terminal before the
//! message is printed.

use std::io::{self, Stdout, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

use crossbeam_channel::{select, Receiver, Sender};
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::crossterm::event::{self, Event};
use ratatui::crossterm::{cursor, execute, terminal};
use ratatui::Terminal;

use super::app::App;
use super::measure::Request;
use super::record::Files;
use super::update::{update, Effect, Message};
use crate::bench::{BaseMotion, Bench};
use crate::control::Procedure;
use crate::control::{
    Clock, Command, LoopCpu, LoopError, LoopExit, LoopHandle, LoopStatsSnapshot, StopReason,
};
use crate::excitation::Sine;
use crate::signals::Caught;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("terminal: {0}")]
    Terminal(#[from] io::Error),
    #[error(transparent)]
    Loop(#[from] LoopError),
    #[error("the UI thread panicked: {0} (the loop was stopped and the actuators set to 0 V)")]
    UiPanicked(String),
}

/// How the run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Why the control thread stopped.
    pub reason: StopReason,
    /// The signal that ended the run, if one did.
    pub signal: Option<i32>,
    pub stats: LoopStatsSnapshot,
    /// Set when the bench could not be made safe at the stop.
    pub make_safe_error: Option<String>,
    /// Where the control thread ran, as it reported at its start.
    pub cpu: LoopCpu,
}

/// Put the terminal back: raw mode off, main screen, cursor shown. Safe to
/// call twice; errors are ignored (after a hang-up there is no terminal).
pub fn restore_terminal() {
    let _ = terminal::disable_raw_mode();
    let mut out = io::stdout();
    let _ = execute!(out, terminal::LeaveAlternateScreen, cursor::Show);
    let _ = out.flush();
}

struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore_terminal();
    }
}

fn setup_terminal() -> io::Result<(TerminalGuard, Terminal<CrosstermBackend<Stdout>>)> {
    terminal::enable_raw_mode()?;
    let guard = TerminalGuard;
    execute!(io::stdout(), terminal::EnterAlternateScreen, cursor::Hide)?;
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore_terminal();
        prev(info);
    }));
    let term = Terminal::new(CrosstermBackend::new(io::stdout()))?;
    Ok((guard, term))
}

/// Builds a fresh base motion of one of the profile's experiments.
pub type MotionFactory = Box<dyn Fn() -> Result<Box<dyn BaseMotion>, String> + Send>;
/// Builds the procedure of a measurement request
/// ([`super::measure::build_procedure`] on the profile).
pub type ProcedureFactory = Box<dyn Fn(Request) -> Result<Box<dyn Procedure>, String> + Send>;

/// What the run loop builds for the effects, and where its files go.
pub struct Factories {
    pub motions: Vec<MotionFactory>,
    pub procedure: Option<ProcedureFactory>,
    /// Recordings and the run log are created here.
    pub files_dir: PathBuf,
}

impl Default for Factories {
    fn default() -> Self {
        Self { motions: Vec::new(), procedure: None, files_dir: PathBuf::from(".") }
    }
}

fn to_command(e: Effect, factories: &Factories, app: &mut App) -> Option<Command> {
    let motions = &factories.motions;
    Some(match e {
        Effect::StartMeasurement(r) => match factories.procedure.as_ref().map(|make| make(r)) {
            Some(Ok(p)) => Command::StartProcedure(p),
            Some(Err(e)) => {
                app.measure = None;
                app.error(format!("cannot build the measurement: {e}"));
                return None;
            }
            None => {
                app.measure = None;
                app.error("measurements are not available here");
                return None;
            }
        },
        Effect::AbortMeasurement => Command::AbortProcedure,
        Effect::StartRecording | Effect::StopRecording => return None,
        Effect::SetKp(kp) => Command::SetKp(kp),
        Effect::SetLaw(observer) => match (&app.config.observer, observer) {
            (Ok(o), true) => Command::SetLaw(Some(Box::new(o.clone()))),
            (_, false) => Command::SetLaw(None),
            // update() never asks for a law the run does not offer.
            (Err(_), true) => return None,
        },
        Effect::Arm => Command::Arm,
        Effect::Disarm => Command::Disarm,
        Effect::StopExcitation => Command::StopExcitation,
        Effect::Quit => Command::Quit,
        Effect::StartSine { frequency_hz, amplitude_m } => match Sine::new(frequency_hz, amplitude_m) {
            Ok(s) => Command::StartExcitation(Box::new(s)),
            // The UI keeps both in range.
            Err(e) => {
                app.error(format!("sine refused: {e}"));
                return None;
            }
        },
        Effect::StartProfileMotion(i) => match motions.get(i).map(|make| make()) {
            Some(Ok(m)) => Command::StartExcitation(m),
            Some(Err(e)) => {
                app.motion_on = None;
                app.error(format!("cannot build the motion: {e}"));
                return None;
            }
            None => return None,
        },
    })
}

/// Terminal input into a channel; the thread ends when input fails (the
/// terminal is gone) or nobody listens.
fn spawn_input_thread() -> io::Result<Receiver<Event>> {
    let (tx, rx) = crossbeam_channel::bounded(256);
    std::thread::Builder::new().name("avc-input".into()).spawn(move || loop {
        match event::read() {
            Ok(ev) => {
                if tx.send(ev).is_err() {
                    return;
                }
            }
            Err(_) => return,
        }
    })?;
    Ok(rx)
}

/// Run the UI on a spawned control loop until a way out; the loop is
/// stopped, safe and joined when this returns, whatever happened.
pub fn run<B: Bench + 'static, C: Clock + 'static>(
    app: App,
    handle: LoopHandle<B, C>,
    factories: Factories,
) -> Result<RunOutcome, RunError> {
    // SIGINT, SIGTERM, SIGHUP: `Quit` to the control thread, then the UI is told.
    let catcher = crate::signals::Catcher::quit_loop(handle.commands())?;
    let signals = catcher.caught();
    let outcome = (|| {
        let (_guard, term) = setup_terminal()?;
        // ratatui's `Terminal` shows the cursor when dropped and `eprintln!`s
        // if it cannot, which panics (exit 101) once the terminal, and stderr
        // with it, is gone. The guard restores the terminal and ignores such
        // errors, so the `Terminal` itself is never dropped.
        let mut term = std::mem::ManuallyDrop::new(term);
        let keys = spawn_input_thread()?;
        drive(app, handle, &mut term, keys, signals, factories)
    })();
    drop(catcher);
    outcome
}

/// Why a panic payload panicked.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic payload".into())
}

/// The UI loop on any ratatui backend, with key events from a channel (the
/// terminal's, or a test's) and caught signals from a [`Caught`] (the
/// catcher's, or a test's). A panic inside it is
/// caught; on every way out the control loop is told to quit and joined,
/// so the bench is safe when this returns.
pub fn drive<Bk: Backend, B: Bench + 'static, C: Clock + 'static>(
    mut app: App,
    handle: LoopHandle<B, C>,
    term: &mut Terminal<Bk>,
    keys: Receiver<Event>,
    signals: Caught,
    factories: Factories,
) -> Result<RunOutcome, RunError> {
    let (commands, telemetry, join) = handle.split();
    let ui = catch_unwind(AssertUnwindSafe(|| -> Result<Option<i32>, RunError> {
        let size = term.size()?;
        update(&mut app, Message::Resize(size.width, size.height));
        let fps = if app.config.fps.is_finite() && app.config.fps > 0.0 { app.config.fps } else { 15.0 };
        let tick = crossbeam_channel::tick(Duration::from_secs_f64(1.0 / fps));
        let mut files = Files::new(factories.files_dir.clone());
        let r = ui_loop(
            &mut app,
            term,
            &commands,
            &telemetry,
            &keys,
            signals.wake(),
            &tick,
            &factories,
            &mut files,
        );
        files.finish(&mut app);
        r
    }))
    .unwrap_or_else(|payload| Err(RunError::UiPanicked(panic_message(payload.as_ref()))));
    // Every way out: quit the loop (it disarms, 0 V, stops the base, then
    // flushes its last messages) and join it, draining the telemetry
    // meanwhile: the UI has stopped reading, and a full channel would hold
    // the exit up to FINAL_FLUSH. The receiver lives until the thread ends,
    // so that the stop reads "quit", not "telemetry disconnected".
    let _ = commands.send(Command::Quit);
    let exit: LoopExit<B, C> = join.join_draining(telemetry)?;
    // The terminal closing both hangs the line up (SIGHUP) and fails its
    // input and output: whichever the UI saw first, a caught signal is the
    // reason (and the exit status). Read after the join: the catcher records
    // the signal before its `Quit`, so a loop it stopped is never taken for
    // one that stopped on its own, even before the UI's channel heard.
    // The kernel fails the terminal before it sends the SIGHUP, and the
    // catcher's thread may run later still: after a terminal failure the UI
    // waits (up to `HANGUP_GRACE`) for the signal that explains it.
    let ui = match ui {
        Ok(None) => signals.first().map_or(ui, |sig| Ok(Some(sig.raw()))),
        Err(RunError::Terminal(_)) => {
            signals.first_after_terminal_lost().map_or(ui, |sig| Ok(Some(sig.raw())))
        }
        other => other,
    };
    let signal = ui?;
    Ok(RunOutcome {
        reason: exit.reason,
        signal,
        stats: exit.stats,
        make_safe_error: exit.make_safe_error,
        cpu: exit.cpu,
    })
}

/// Most telemetry messages folded before the loop looks at its other inputs.
const DRAIN_MAX: usize = 20_000;

#[allow(clippy::too_many_arguments)]
fn ui_loop<Bk: Backend>(
    app: &mut App,
    term: &mut Terminal<Bk>,
    commands: &Sender<Command>,
    telemetry: &Receiver<crate::control::Telemetry>,
    keys: &Receiver<Event>,
    signals: &Receiver<i32>,
    tick: &Receiver<std::time::Instant>,
    factories: &Factories,
    files: &mut Files,
) -> Result<Option<i32>, RunError> {
    let send = |app: &mut App, files: &mut Files, effects: Vec<Effect>| {
        for e in effects {
            files.on_effect(e, app);
            if let Some(c) = to_command(e, factories, app) {
                let _ = commands.send(c);
            }
        }
    };
    let fold = |app: &mut App, files: &mut Files, t: crate::control::Telemetry| {
        if let crate::control::Telemetry::Frame(f) = &t {
            files.on_frame(f, app);
        }
        let effects = update(app, Message::Telemetry(t));
        send(app, files, effects);
    };
    let mut dirty = true;
    term.draw(|f| super::render::render(f, app))?;
    loop {
        select! {
            recv(signals) -> sig => return Ok(sig.ok()),
            recv(telemetry) -> msg => match msg {
                Ok(t) => {
                    fold(app, files, t);
                    for t in telemetry.try_iter().take(DRAIN_MAX) {
                        fold(app, files, t);
                    }
                    dirty = true;
                }
                Err(_) => {
                    app.quit = true;
                }
            },
            recv(keys) -> ev => match ev {
                Ok(Event::Key(k)) => {
                    let effects = update(app, Message::Key(k));
                    send(app, files, effects);
                    dirty = true;
                }
                Ok(Event::Resize(w, h)) => {
                    update(app, Message::Resize(w, h));
                    dirty = true;
                }
                Ok(_) => {}
                // The terminal is gone: stop as after a hang-up (whose
                // signal `drive` waits for).
                Err(_) => {
                    return Err(RunError::Terminal(io::Error::new(
                        io::ErrorKind::BrokenPipe,
                        "terminal input closed (the terminal is gone)",
                    )));
                }
            },
            recv(tick) -> _ => {
                let _ = commands.send(Command::Heartbeat);
                files.tick(app, std::time::Instant::now());
                if dirty || app.recording.is_some() {
                    term.draw(|f| super::render::render(f, app))?;
                    dirty = false;
                }
            }
        }
        if app.quit {
            // Show the last state (e.g. the stop reason) once.
            let _ = term.draw(|f| super::render::render(f, app));
            return Ok(None);
        }
    }
}
