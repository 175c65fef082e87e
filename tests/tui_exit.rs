//! The UI's ways out of `tui::run::drive` (the loop the binary runs, here on
//! a test backend), on a control thread running `bench_shaker` unpaced:
//!
//! - a panic in the UI thread (a backend that panics while drawing): the
//!   control thread is told to quit and joined, so the bench ends disarmed
//!   at 0 V with the base stopped; the error names the panic;
//! - a signal whose `Quit` stopped the loop before the UI was told of it
//!   (the catcher's handler caught between its two steps): the outcome
//!   still names the signal, for the 128 + N exit status;
//! - a full telemetry channel at the exit: the exit drains it instead of
//!   waiting on the loop's final flush (`LoopJoin::join_draining`; that
//!   nothing is left undelivered is `tests/control_thread.rs`).

use std::io;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use avc_tui::bench::sim::SimBench;
use avc_tui::bench::Bench;
use avc_tui::control::{
    Command, ControlLoop, Controller, LoopCpu, LoopHandle, SimClock, SpawnOptions, StopReason,
};
use avc_tui::model::build::build_model;
use avc_tui::profile::load_profile;
use avc_tui::signals::{Caught, FirstSignal, Signal};
use avc_tui::tui::actuator_log::LoggedBench;
use avc_tui::tui::run::{drive, RunError};
use avc_tui::tui::{App, Config, Predictor, Theme};
use ratatui::backend::{Backend, ClearType, TestBackend, WindowSize};
use ratatui::buffer::Cell;
use ratatui::crossterm::event::{Event, KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::{Position, Size};
use ratatui::Terminal;

/// A TestBackend that panics on the `panic_at`-th draw once the screen
/// has shown ARMED.
struct PanickingBackend {
    inner: TestBackend,
    draws: Arc<AtomicUsize>,
    armed_seen: bool,
}

impl Backend for PanickingBackend {
    fn draw<'a, I>(&mut self, content: I) -> io::Result<()>
    where
        I: Iterator<Item = (u16, u16, &'a Cell)>,
    {
        self.inner.draw(content)?;
        let top: String = (0..20).map(|x| self.inner.buffer()[(x, 0)].symbol().to_string()).collect();
        self.armed_seen |= top.contains(" ARMED ");
        if self.armed_seen && self.draws.fetch_add(1, Ordering::SeqCst) >= 3 {
            panic!("boom in the UI thread");
        }
        Ok(())
    }
    fn hide_cursor(&mut self) -> io::Result<()> {
        self.inner.hide_cursor()
    }
    fn show_cursor(&mut self) -> io::Result<()> {
        self.inner.show_cursor()
    }
    fn get_cursor_position(&mut self) -> io::Result<Position> {
        self.inner.get_cursor_position()
    }
    fn set_cursor_position<P: Into<Position>>(&mut self, position: P) -> io::Result<()> {
        self.inner.set_cursor_position(position)
    }
    fn clear(&mut self) -> io::Result<()> {
        self.inner.clear()
    }
    fn clear_region(&mut self, clear_type: ClearType) -> io::Result<()> {
        self.inner.clear_region(clear_type)
    }
    fn size(&self) -> io::Result<Size> {
        self.inner.size()
    }
    fn window_size(&mut self) -> io::Result<WindowSize> {
        self.inner.window_size()
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

fn key(c: char) -> Event {
    Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
}

/// `bench_shaker` on a logged simulated bench, its loop spawned on simulated
/// time (unpaced while the UI draws at 60 fps), and the UI's app.
fn spawned(
    log: &std::path::Path,
    options: SpawnOptions,
) -> (LoopHandle<LoggedBench<SimBench>, SimClock>, App) {
    let profile = load_profile("bench_shaker").expect("profile");
    let model = build_model(&profile).expect("model");
    let sim = SimBench::from_profile(&model, &profile).expect("bench");
    let predictor = Predictor::new(&model, 1500.0, sim.chain(), 350.0).expect("predictor");
    let bench = LoggedBench::create(sim, log).expect("log");
    let config = Config {
        profile: profile.name.clone(),
        backend: bench.describe(),
        simulated: true,
        sample_rate_hz: 1500.0,
        actuator_limit_v: 350.0,
        kp_initial: 120.0,
        kp_max: 3040.0,
        excitation: (model.first().frequency_hz, 7.04e-5),
        motions: Vec::new(),
        dead_man_s: 1.0,
        fps: 60.0,
        theme: Theme { color: true, braille: true },
        measure: Default::default(),
        loop_cpu: LoopCpu::Any,
        observer: Err("not offered here".into()),
    };
    let controller = Controller::from_profile(&profile.controller).expect("controller");
    let lp = ControlLoop::new(bench, SimClock::new(), controller, 1500.0).expect("loop");
    let handle = lp.spawn(options).expect("spawn");
    (handle, App::new(config, predictor, (120, 40)))
}

fn log_lines(log: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(log).expect("log").lines().map(String::from).collect()
}

#[test]
fn a_panic_in_the_ui_thread_leaves_the_bench_safe() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let (handle, app) = spawned(&log, SpawnOptions::default());
    let draws = Arc::new(AtomicUsize::new(0));
    let backend =
        PanickingBackend { inner: TestBackend::new(120, 40), draws: draws.clone(), armed_seen: false };
    let mut term = Terminal::new(backend).expect("terminal");
    // Ten times the level, the sine, arm: the actuators are driven.
    let (key_tx, keys) = crossbeam_channel::unbounded();
    for c in "LLLLLLLLLLxa".chars() {
        key_tx.send(key(c)).expect("key");
    }
    let err =
        drive(app, handle, &mut term, keys, Caught::none(), Default::default()).expect_err("the UI panicked");
    assert!(matches!(&err, RunError::UiPanicked(m) if m.contains("boom in the UI thread")), "{err}");
    assert!(draws.load(Ordering::SeqCst) >= 4);
    let lines = log_lines(&log);
    let driving = lines.iter().position(|l| l.starts_with("driving:")).expect("it was driving");
    let safe = lines.iter().rposition(|l| l.starts_with("make_safe: actuators at 0 V")).expect("made safe");
    assert!(safe > driving, "{lines:?}");
    assert!(lines.iter().skip(driving).any(|l| l == "base stopped"), "{lines:?}");
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}

#[test]
fn a_signal_that_stopped_the_loop_before_the_ui_heard_of_it_still_sets_the_exit_status() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let (handle, app) = spawned(&log, SpawnOptions::default());
    // The catcher's handler up to its `Quit` (the signal recorded, the loop
    // told), not yet to its word to the UI: the UI sees its telemetry end
    // before any signal on its channel.
    let first = FirstSignal::default();
    assert!(first.record(Signal::SIGTERM));
    handle.send(Command::Quit).expect("quit");
    let (_wake_tx, wake) = crossbeam_channel::bounded(1);
    let (_key_tx, keys) = crossbeam_channel::unbounded();
    let mut term = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    let outcome = drive(app, handle, &mut term, keys, Caught::new(wake, first), Default::default())
        .expect("a clean stop");
    assert_eq!(outcome.reason, StopReason::Quit);
    assert_eq!(outcome.signal, Some(15), "SIGTERM: exit 143");
    assert_eq!(outcome.make_safe_error, None);
    let lines = log_lines(&log);
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}

#[test]
fn the_exit_completes_with_the_telemetry_channel_full() {
    // One message of room, a frame every tick: the channel is full whenever
    // the UI is not reading, as after its loop has ended; the final flush
    // (statistics, `Stopped`) cannot fit without a reader.
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let options = SpawnOptions { telemetry_capacity: 1, frame_every: 1, ..SpawnOptions::default() };
    let (handle, app) = spawned(&log, options);
    let (key_tx, keys) = crossbeam_channel::unbounded();
    // The sine, then quit (disarmed: at once).
    for c in "xq".chars() {
        key_tx.send(key(c)).expect("key");
    }
    let mut term = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    let outcome =
        drive(app, handle, &mut term, keys, Caught::none(), Default::default()).expect("a clean stop");
    assert_eq!(outcome.reason, StopReason::Quit);
    assert_eq!(outcome.signal, None);
    let lines = log_lines(&log);
    assert!(lines.iter().any(|l| l == "base stopped"), "{lines:?}");
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}

/// The terminal closing fails its input before the kernel's SIGHUP is
/// caught (the order the kernel keeps in a hang-up, and the catcher's thread
/// may run later still): the UI waits for the signal, and the outcome names
/// it (exit 129), not a terminal error (exit 1). Here the input closes, then
/// the signal is recorded, in that order, on another thread; the grace is
/// long so that the test waits on the event, not on the scheduler.
#[test]
fn a_hang_up_caught_after_the_terminal_failed_still_sets_the_exit_status() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let (handle, app) = spawned(&log, SpawnOptions::default());
    let (key_tx, keys) = crossbeam_channel::unbounded();
    // The sine, arm: driving when the terminal goes.
    for c in "xa".chars() {
        key_tx.send(key(c)).expect("key");
    }
    let first = FirstSignal::default();
    let (wake_tx, wake) = crossbeam_channel::bounded(1);
    let caught = Caught::new(wake, first.clone()).with_hangup_grace(std::time::Duration::from_secs(120));
    // Only the UI stops the loop here: it sees its input fail, whenever the
    // signal comes.
    let hangup = std::thread::spawn(move || {
        drop(key_tx);
        assert!(first.record(Signal::SIGHUP));
        wake_tx.send(1).expect("wake");
    });
    let mut term = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    let outcome = drive(app, handle, &mut term, keys, caught, Default::default()).expect("a clean stop");
    hangup.join().expect("the hang-up thread");
    assert_eq!(outcome.signal, Some(1), "SIGHUP: exit 129");
    assert_eq!(outcome.make_safe_error, None);
    let lines = log_lines(&log);
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}

/// The terminal failing with no signal after it: the UI ends on the
/// terminal error (exit 1) once the grace is over, the bench safe.
#[test]
fn a_terminal_that_fails_without_a_hang_up_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let (handle, app) = spawned(&log, SpawnOptions::default());
    let (key_tx, keys) = crossbeam_channel::unbounded();
    key_tx.send(key('x')).expect("key");
    drop(key_tx);
    let (_wake_tx, wake) = crossbeam_channel::bounded(1);
    let caught = Caught::new(wake, FirstSignal::default()).with_hangup_grace(std::time::Duration::ZERO);
    let mut term = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    let err =
        drive(app, handle, &mut term, keys, caught, Default::default()).expect_err("the terminal failed");
    assert!(matches!(&err, RunError::Terminal(e) if e.to_string().contains("input closed")), "{err}");
    let lines = log_lines(&log);
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}
