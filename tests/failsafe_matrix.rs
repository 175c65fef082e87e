//! The fail-safe matrix (issue 14), one test per row and backend: the
//! simulated bench (`_sim`) and the Raspberry Pi bench on mock SPI and PWM
//! (`_rpi`). Every bench is wrapped in [`Rec`], which records each actuator
//! command and each `make_safe` with the loop clock's time, and which fires
//! the row's event from inside the loop at a known tick (so the event has an
//! exact clock time: no sleeps, no guessing). For each row:
//!
//! - the actuators were driven before the event;
//! - a `make_safe` comes within one control period of the event (or of the
//!   dead-man timeout), and the last command is 0 V on both faces (on the Pi
//!   bench both PWM channels are also at a 0 pulse width and disabled);
//! - the loop is disarmed, and only an explicit arm drives again;
//! - the loop ends with the documented `StopReason` (or stays, for the
//!   dead-man rule and a consumer that stops reading).
//!
//! The hardware rows of issue 19 (`hw_*`, the Pi bench on mocks with an EN
//! line, a heartbeat line, a watchdog and one event log the mocks share, so
//! the order of what the devices did is on record): EN low on a fault
//! before the outputs are touched, and held until the next arm; a zeroing
//! that fails (EIO) with EN already low and the error saying so; the
//! heartbeat stopped on a fault, on a normal exit and on a panic; arming
//! refused without `SCHED_FIFO` and locked memory unless allowed.
//!
//! The rows through the binary in a pseudo-terminal (Ctrl-C, SIGTERM, SIGHUP,
//! the terminal closing) are at the end, on `common::Tui` (`tests/tui_pty.rs`
//! has the same signals with the screen checked in more detail). A panic in
//! the UI thread is `tests/tui_exit.rs`
//! (`a_panic_in_the_ui_thread_leaves_the_bench_safe`: the real UI loop on a
//! backend that panics while drawing); the binary has no way to trigger one.

// Test helpers: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use avc_tui::bench::rpi::io::mock::{MockAdc, MockEvent, MockEvents, MockPin, MockPwm, MockWatchdog};
use avc_tui::bench::rpi::rt::{RtReport, RtStep};
use avc_tui::bench::rpi::{RpiBench, RpiConfig};
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::{
    ActuatorCommand, BaseMotion, Bench, BenchError, PlantTruth, SensorReading, TickContext,
};
use avc_tui::control::{
    Clock, Command, ControlLoop, Controller, Frame, LoopContext, LoopError, LoopExit, Procedure,
    ProcedureStatus, SpawnOptions, StopReason, Telemetry,
};
use avc_tui::excitation::sine::Sine;
use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, Profile};
use crossbeam_channel::{Receiver, Sender};

const RATE: f64 = 1500.0;
const PERIOD: Duration = Duration::from_nanos(666_667);
/// The tick at which most rows fire their event (0.4 s of loop time).
const AT: u64 = 600;
/// Generous real-time bound on any wait (shared, slow machine).
const WAIT: Duration = Duration::from_secs(60);

/// A clock the test, the mocks and the recorder share (ns).
#[derive(Clone, Default)]
struct SharedClock(Arc<AtomicU64>);

impl Clock for SharedClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.0.load(Ordering::SeqCst))
    }
    fn wait_until(&mut self, deadline: Duration) {
        self.0.fetch_max(deadline.as_nanos() as u64, Ordering::SeqCst);
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Ev {
    Write([f64; 2]),
    MakeSafe,
}

/// What the recorder does at tick [`AT`] (in `begin_tick`).
enum Action {
    Nothing,
    /// The UI sends this command (the sender arrives on the channel).
    Send(Receiver<Sender<Command>>, Option<Command>),
    /// The last command sender is dropped.
    DropSender(Receiver<Sender<Command>>),
    /// Tell the test the tick was reached, then drop the telemetry receiver it hands over.
    DropReceiver(Sender<()>, Receiver<Receiver<Telemetry>>),
    Panic,
    FailRead,
    FailWrite,
}

type Log = Arc<Mutex<Vec<(Duration, Ev)>>>;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The recording (and event-firing) bench wrapper.
struct Rec {
    inner: Box<dyn Bench>,
    clock: SharedClock,
    log: Log,
    event_t: Arc<Mutex<Option<Duration>>>,
    ticks: u64,
    action: Action,
    fail_read: bool,
    fail_write: bool,
}

impl Rec {
    fn fire(&mut self) {
        *lock(&self.event_t) = Some(self.clock.now());
        match std::mem::replace(&mut self.action, Action::Nothing) {
            Action::Nothing => {}
            Action::Send(rx, cmd) => {
                let tx = rx.recv_timeout(WAIT).unwrap();
                tx.send(cmd.unwrap()).unwrap();
            }
            Action::DropSender(rx) => drop(rx.recv_timeout(WAIT).unwrap()),
            Action::DropReceiver(reached, rx) => {
                reached.send(()).unwrap();
                drop(rx.recv_timeout(WAIT).unwrap());
            }
            Action::Panic => panic!("boom in the control thread's bench"),
            Action::FailRead => self.fail_read = true,
            Action::FailWrite => self.fail_write = true,
        }
    }
}

fn injected(what: &str) -> BenchError {
    BenchError::Device { device: "recorder".into(), message: format!("injected {what} error") }
}

impl Bench for Rec {
    fn begin_tick(&mut self, ctx: TickContext) -> Result<(), BenchError> {
        if self.ticks == AT {
            self.fire();
        }
        self.ticks += 1;
        self.inner.begin_tick(ctx)
    }
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        if std::mem::take(&mut self.fail_read) {
            return Err(injected("read"));
        }
        self.inner.read()
    }
    fn write(&mut self, command: ActuatorCommand) -> Result<(), BenchError> {
        lock(&self.log).push((self.clock.now(), Ev::Write(command.volts)));
        if std::mem::take(&mut self.fail_write) {
            return Err(injected("write"));
        }
        self.inner.write(command)
    }
    fn make_safe(&mut self) -> Result<(), BenchError> {
        let r = self.inner.make_safe();
        if r.is_ok() {
            lock(&self.log).push((self.clock.now(), Ev::MakeSafe));
        }
        r
    }
    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        self.inner.set_base_motion(motion)
    }
    fn truth(&self) -> Option<PlantTruth> {
        self.inner.truth()
    }
    fn describe(&self) -> String {
        self.inner.describe()
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Backend {
    Sim,
    Rpi,
}

fn profile() -> Profile {
    load_profile("bench_shaker").unwrap()
}

/// A 3.59 Hz sensor signal through the rectifiers (1.5 kHz samples).
fn live_code(k: u64, input: u8) -> u16 {
    let v = 350.0 * (std::f64::consts::TAU * 3.59 * k as f64 / RATE).sin();
    let face = if input == 0 { v } else { -v };
    face.max(0.0) as u16
}

struct Rig {
    lp: ControlLoop<Rec, SharedClock>,
    log: Log,
    event_t: Arc<Mutex<Option<Duration>>>,
    clock: SharedClock,
    adc: Option<MockAdc>,
    pwm: Option<[MockPwm; 2]>,
}

fn rig(backend: Backend, action: Action) -> Rig {
    let p = profile();
    assert_eq!(p.controller.sample_rate_hz, RATE);
    let clock = SharedClock::default();
    let (inner, adc, pwm, kp): (Box<dyn Bench>, _, _, _) = match backend {
        Backend::Sim => {
            let model = build_model(&p).unwrap();
            (Box::new(SimBench::from_profile(&model, &p).unwrap()), None, None, 500.0)
        }
        Backend::Rpi => {
            let mut config = RpiConfig::from_profile(&p).unwrap();
            config.rt = None;
            let adc = MockAdc::new();
            adc.state().responder = Some(Box::new(live_code));
            let pwm = [MockPwm::new(0), MockPwm::new(1)];
            let bench = RpiBench::new(adc.clone(), pwm.clone(), None, config).unwrap();
            (Box::new(bench), Some(adc), Some(pwm), 120.0)
        }
    };
    let log = Log::default();
    let event_t = Arc::new(Mutex::new(None));
    let rec = Rec {
        inner,
        clock: clock.clone(),
        log: Arc::clone(&log),
        event_t: Arc::clone(&event_t),
        ticks: 0,
        action,
        fail_read: false,
        fail_write: false,
    };
    let mut lp = ControlLoop::new(rec, clock.clone(), Controller::new(kp, 350.0).unwrap(), RATE).unwrap();
    // Driving from the first tick (commands sent after the spawn would race the unpaced loop).
    if backend == Backend::Sim {
        lp.bench_mut().set_base_motion(Some(Box::new(Sine::new(3.59, 2e-3).unwrap()))).unwrap();
    }
    lp.controller_mut().arm();
    Rig { lp, log, event_t, clock, adc, pwm }
}

fn opts_frame_every() -> u64 {
    options(None).frame_every
}

fn options(dead_man: Option<Duration>) -> SpawnOptions {
    SpawnOptions { telemetry_capacity: 64, frame_every: 15, dead_man, ..SpawnOptions::default() }
}

/// The checks every row shares, on what the recorder saw. `event` is the
/// clock time the loop must answer (the event, or when the dead-man time ran out).
struct Record {
    log: Vec<(Duration, Ev)>,
    pwm: Option<[MockPwm; 2]>,
}

impl Record {
    fn take(log: &Log, pwm: &Option<[MockPwm; 2]>) -> Self {
        Self { log: lock(log).clone(), pwm: pwm.clone() }
    }

    fn assert_fail_safe(&self, row: &str, event: Duration) {
        self.assert_fail_safe_within(row, event, PERIOD);
    }

    fn assert_fail_safe_within(&self, row: &str, event: Duration, within: Duration) {
        let driven_before = self
            .log
            .iter()
            .any(|(t, e)| *t <= event && matches!(e, Ev::Write(v) if v.iter().any(|x| *x > 0.0)));
        assert!(driven_before, "{row}: the actuators were driven before the event");
        let safe = self.log.iter().find(|(t, e)| *e == Ev::MakeSafe && *t >= event).map(|(t, _)| *t);
        let safe = safe.unwrap_or_else(|| panic!("{row}: no make_safe after the event at {event:?}"));
        assert!(
            safe <= event + within,
            "{row}: made safe at {safe:?}, event at {event:?}: later than {within:?}"
        );
        // From then on, nothing but 0 V.
        for (t, e) in &self.log {
            if *t > event + within {
                assert!(
                    !matches!(e, Ev::Write(v) if *v != [0.0, 0.0]),
                    "{row}: {e:?} at {t:?}, after the event at {event:?}"
                );
            }
        }
        let last = self.log.iter().fold([f64::NAN; 2], |_, (_, e)| match e {
            Ev::Write(v) => *v,
            Ev::MakeSafe => [0.0, 0.0],
        });
        assert_eq!(last, [0.0, 0.0], "{row}: the last command");
        if let Some(pwm) = &self.pwm {
            for p in pwm {
                let s = p.state();
                assert!(s.pulse_width_ns == 0 && !s.enabled, "{row}: PWM left at {s:?}");
            }
        }
    }
}

/// A stopped loop is disarmed, stays at 0 V without a command, and drives
/// again only once armed explicitly.
fn assert_rearm_is_explicit<C: Clock>(row: &str, exit: LoopExit<Rec, C>) {
    let mut lp = exit.control_loop;
    assert!(!lp.controller().is_armed(), "{row}: disarmed at the stop");
    for _ in 0..300 {
        let f = lp.tick().unwrap();
        assert!(!f.armed && f.actuator_v == [0.0, 0.0], "{row}: {f:?}");
    }
    lp.controller_mut().arm();
    let driven = (0..1500).any(|_| lp.tick().unwrap().actuator_v.iter().any(|v| *v > 0.0));
    assert!(driven, "{row}: an explicit arm drives again");
}

fn until_stopped(rx: &Receiver<Telemetry>) -> StopReason {
    loop {
        if let Telemetry::Stopped { reason } = rx.recv_timeout(WAIT).unwrap() {
            return reason;
        }
    }
}

/// A row where the event ends the loop: spawn, drive, the recorder fires at
/// tick [`AT`]; the telemetry read to `Stopped`; the thread joined.
fn stopping_row(
    backend: Backend,
    action: impl FnOnce(&mut Option<Sender<Sender<Command>>>) -> Action,
) -> (StopReason, Result<LoopExit<Rec, SharedClock>, LoopError>, Record, Duration) {
    let mut hand_over = None;
    let action = action(&mut hand_over);
    let r = rig(backend, action);
    let (log, event_t, pwm) = (Arc::clone(&r.log), Arc::clone(&r.event_t), r.pwm.clone());
    let (tx, rx, join) = r.lp.spawn(options(None)).unwrap().split();
    if let Some(slot) = hand_over {
        slot.send(tx.clone()).unwrap();
    }
    let reason = until_stopped(&rx);
    // Our own sender stays until the loop has stopped, so the stop is the row's.
    drop(tx);
    let exit = join.join();
    let event = lock(&event_t).expect("the event fired");
    (reason, exit, Record::take(&log, &pwm), event)
}

fn row_normal_quit(backend: Backend) {
    let row = "normal quit";
    let (reason, exit, rec, event) = stopping_row(backend, |slot| {
        let (s, r) = crossbeam_channel::bounded(1);
        *slot = Some(s);
        Action::Send(r, Some(Command::Quit))
    });
    assert_eq!(reason, StopReason::Quit);
    rec.assert_fail_safe(row, event);
    assert_rearm_is_explicit(row, exit.unwrap());
}

fn row_panic_in_the_control_thread(backend: Backend) {
    let row = "panic in the control thread";
    let (reason, exit, rec, event) = stopping_row(backend, |_| Action::Panic);
    assert_eq!(reason, StopReason::Panicked);
    assert!(matches!(&exit, Err(LoopError::Panicked(m)) if m.contains("boom")), "{:?}", exit.err());
    // The loop went down with the thread: the record and the outputs are the proof.
    rec.assert_fail_safe(row, event);
}

fn row_command_channel_disconnects(backend: Backend) {
    let row = "command channel disconnects";
    let (s, hand) = crossbeam_channel::bounded(1);
    let r = rig(backend, Action::DropSender(hand));
    let (log, pwm) = (Arc::clone(&r.log), r.pwm.clone());
    let event_t = Arc::clone(&r.event_t);
    let (tx, rx, join) = r.lp.spawn(options(None)).unwrap().split();
    // The only sender goes to the recorder, which drops it at tick AT.
    s.send(tx).unwrap();
    assert_eq!(until_stopped(&rx), StopReason::CommandsDisconnected);
    let exit = join.join().unwrap();
    Record::take(&log, &pwm).assert_fail_safe(row, lock(&event_t).unwrap());
    assert_rearm_is_explicit(row, exit);
}

fn row_bench_error(backend: Backend, action: Action, what: &str) {
    let row = format!("bench {what} error");
    let r = rig(backend, action);
    let (log, pwm, event_t) = (Arc::clone(&r.log), r.pwm.clone(), Arc::clone(&r.event_t));
    let h = r.lp.spawn(options(None)).unwrap();
    let reason = until_stopped(h.telemetry());
    assert!(
        matches!(&reason, StopReason::BenchError(m) if m.contains(&format!("injected {what}"))),
        "{reason:?}"
    );
    let exit = h.join().unwrap();
    Record::take(&log, &pwm).assert_fail_safe(&row, lock(&event_t).unwrap());
    assert_rearm_is_explicit(&row, exit);
}

macro_rules! both_backends {
    ($($row:ident => $body:expr;)*) => {
        mod sim {
            use super::*;
            $( #[test] fn $row() { let f: fn(Backend) = $body; f(Backend::Sim) } )*
        }
        mod rpi {
            use super::*;
            $( #[test] fn $row() { let f: fn(Backend) = $body; f(Backend::Rpi) } )*
        }
    };
}

both_backends! {
    normal_quit => row_normal_quit;
    a_panic_in_the_control_thread => row_panic_in_the_control_thread;
    the_command_channel_disconnecting => row_command_channel_disconnects;
    a_bench_read_error => |b| row_bench_error(b, Action::FailRead, "read");
    a_bench_write_error => |b| row_bench_error(b, Action::FailWrite, "write");
    the_ui_stalling_dead_man => row_the_ui_stalling;
    a_telemetry_consumer_that_stops_reading => row_a_consumer_that_stops_reading;
    a_panic_in_a_procedure => row_a_panic_in_a_procedure;
}

/// The UI stops sending heartbeats: the dead-man time (0.2 s of clock time
/// after the `Arm` at t = 0) runs out, the loop disarms and drives 0 V within
/// a period, stays up, stays disarmed for a second of silence, and drives
/// again only on an explicit `Arm`.
fn row_the_ui_stalling(backend: Backend) {
    let row = "the UI stalling (dead-man)";
    let timeout = Duration::from_millis(200);
    let r = rig(backend, Action::Nothing);
    let (log, pwm, clock) = (Arc::clone(&r.log), r.pwm.clone(), r.clock.clone());
    let h = r.lp.spawn(options(Some(timeout))).unwrap();
    loop {
        if let Telemetry::DeadMan { timeout_s, .. } = h.telemetry().recv_timeout(WAIT).unwrap() {
            assert_eq!(timeout_s, 0.2);
            break;
        }
    }
    // Stays: a second of frames, all disarmed at 0 V.
    let t0 = clock.now().as_secs_f64();
    loop {
        match h.telemetry().recv_timeout(WAIT).unwrap() {
            Telemetry::Frame(f) if f.time_s > t0 + 1.0 => break,
            Telemetry::Frame(f) => assert!(!f.armed && f.actuator_v == [0.0, 0.0], "{row}: {f:?}"),
            Telemetry::Stopped { reason } => panic!("{row}: the loop stopped ({reason})"),
            _ => {}
        }
    }
    // The Arm sent at t = 0 is the last sign of life.
    Record::take(&log, &pwm).assert_fail_safe(row, timeout);
    h.send(Command::Arm).unwrap();
    loop {
        if let Telemetry::Frame(f) = h.telemetry().recv_timeout(WAIT).unwrap() {
            if f.armed {
                break;
            }
        }
    }
    h.send(Command::Quit).unwrap();
    assert!(!h.join().unwrap().control_loop.controller().is_armed());
}

/// Nobody reads the telemetry (a capacity of 4): the loop goes on
/// controlling regardless (it reaches tick [`AT`], still driving: the
/// design keeps control when the display lags), and when the reader is
/// finally dropped it stops safe. Known limit: a dropped receiver is seen at
/// the next frame sent, so within `frame_every` periods (15 here), not one.
fn row_a_consumer_that_stops_reading(backend: Backend) {
    let row = "a telemetry consumer that stops reading";
    let (reached_tx, reached) = crossbeam_channel::bounded(1);
    let (hand, hand_rx) = crossbeam_channel::bounded(1);
    let r = rig(backend, Action::DropReceiver(reached_tx, hand_rx));
    let (log, pwm, event_t) = (Arc::clone(&r.log), r.pwm.clone(), Arc::clone(&r.event_t));
    let opts = SpawnOptions { telemetry_capacity: 4, ..options(None) };
    let (tx, rx, join) = r.lp.spawn(opts).unwrap().split();
    reached.recv_timeout(WAIT).unwrap();
    assert_eq!(rx.len(), 4, "the channel is full: nobody has read");
    hand.send(rx).unwrap();
    let exit = join.join().unwrap();
    assert_eq!(exit.reason, StopReason::TelemetryDisconnected);
    assert!(
        exit.stats.dropped_frames >= AT / opts_frame_every() - 4,
        "frames dropped, counted: {}",
        exit.stats.dropped_frames
    );
    let within = PERIOD * opts_frame_every() as u32;
    Record::take(&log, &pwm).assert_fail_safe_within(row, lock(&event_t).unwrap(), within);
    drop(tx);
    assert_rearm_is_explicit(row, exit);
}

/// Arms, then panics on its first frame from tick [`AT`] on, noting the clock.
struct PanicsAt {
    clock: SharedClock,
    event_t: Arc<Mutex<Option<Duration>>>,
}

impl Procedure for PanicsAt {
    fn name(&self) -> &str {
        "panics"
    }
    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        ctx.arm();
        ProcedureStatus::Running
    }
    fn on_frame(&mut self, frame: &Frame, _ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        if frame.tick >= AT {
            *lock(&self.event_t) = Some(self.clock.now());
            panic!("boom in the procedure");
        }
        ProcedureStatus::Running
    }
}

fn row_a_panic_in_a_procedure(backend: Backend) {
    let row = "a panic in a procedure";
    let r = rig(backend, Action::Nothing);
    let (log, pwm, r_clock) = (Arc::clone(&r.log), r.pwm.clone(), r.clock.clone());
    // The recorder's own tick-AT mark is not this row's event: the panic is.
    let event_t = Arc::new(Mutex::new(None));
    let h = r.lp.spawn(options(None)).unwrap();
    let procedure = PanicsAt { clock: r_clock, event_t: Arc::clone(&event_t) };
    h.send(Command::StartProcedure(Box::new(procedure))).unwrap();
    assert_eq!(until_stopped(h.telemetry()), StopReason::Panicked);
    assert!(matches!(h.join(), Err(LoopError::Panicked(m)) if m.contains("boom in the procedure")));
    // The recorder marks tick AT's begin; the procedure panics on that tick's frame.
    Record::take(&log, &pwm).assert_fail_safe(row, lock(&event_t).unwrap());
}

/// Spawn a driving Pi-bench loop and read it to its stop.
fn rpi_to_fault(r: Rig) -> (StopReason, LoopExit<Rec, SharedClock>, Record) {
    let (log, pwm) = (Arc::clone(&r.log), r.pwm.clone());
    let h = r.lp.spawn(options(None)).unwrap();
    let reason = until_stopped(h.telemetry());
    let exit = h.join().unwrap();
    (reason, exit, Record::take(&log, &pwm))
}

/// Live for a second, then frozen on [300, 0]: the stuck-ADC rule (one
/// channel frozen above zero for T1/4 = 69.6 ms = 105 periods while armed)
/// fires 105 periods later, and the loop stops safe within a period.
#[test]
fn rpi_a_stuck_adc() {
    let row = "a stuck ADC";
    let r = rig(Backend::Rpi, Action::Nothing);
    r.adc.as_ref().unwrap().state().responder = Some(Box::new(|k, input| {
        if k < 1500 {
            live_code(k, input)
        } else if input == 0 {
            300
        } else {
            0
        }
    }));
    let (reason, exit, rec) = rpi_to_fault(r);
    assert!(matches!(&reason, StopReason::BenchError(m) if m.contains("stuck ADC")), "{reason:?}");
    rec.assert_fail_safe(row, Duration::from_secs_f64(1.0) + 105 * PERIOD);
    assert_rearm_is_explicit(row, exit);
}

/// The 700th conversion stalls 20 periods (more than the 10 missed slots
/// allowed): the loop stops safe at the next tick, as soon as it knows it is late.
#[test]
fn rpi_a_run_of_missed_deadlines() {
    let row = "a run of missed deadlines";
    let r = rig(Backend::Rpi, Action::Nothing);
    let (stall, late_at) = (r.clock.clone(), Arc::new(AtomicU64::new(0)));
    let (n, late) = (AtomicU64::new(0), Arc::clone(&late_at));
    r.adc.as_ref().unwrap().state().on_transfer = Some(Box::new(move || {
        if n.fetch_add(1, Ordering::SeqCst) == 700 {
            let t = stall.0.fetch_add(20 * 666_667, Ordering::SeqCst) + 20 * 666_667;
            late.store(t, Ordering::SeqCst);
        }
    }));
    let (reason, exit, rec) = rpi_to_fault(r);
    assert!(matches!(&reason, StopReason::BenchError(m) if m.contains("missed deadlines")), "{reason:?}");
    rec.assert_fail_safe(row, Duration::from_nanos(late_at.load(Ordering::SeqCst)));
    assert_rearm_is_explicit(row, exit);
}

/// Armed and driving in the real binary, then `how` (a signal for `kill`, or
/// Ctrl-C as a key in raw mode): it exits within a second with `status`
/// (README "Exit status": 128 + N after a caught signal, as headless; 0 for
/// Ctrl-C typed, a normal quit), the terminal is restored and the actuator
/// log ends at 0 V.
fn pty_row(row: &str, how: &str, status: u32) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("actuators.log");
    let mut t = common::Tui::start(&log);
    common::arm_excite_and_drive(&mut t);
    let sent = std::time::Instant::now();
    if how == "ctrl-c" {
        t.send("\x03");
    } else {
        let pid = t.child.process_id().unwrap();
        let kill = std::process::Command::new("kill").args([format!("-{how}"), pid.to_string()]).status();
        assert!(kill.unwrap().success());
    }
    let exit = t.wait_exit(Duration::from_secs(1));
    assert!(sent.elapsed() < Duration::from_secs(1), "{row}: exited after {:?}", sent.elapsed());
    assert_eq!(exit.exit_code(), status, "{row}: {exit:?}");
    t.drain();
    assert!(t.restored(), "{row}: terminal restored");
    common::assert_log_ends_safe(row, &log);
}

#[test]
fn pty_ctrl_c() {
    pty_row("Ctrl-C", "ctrl-c", 0);
}

#[test]
fn pty_sigterm() {
    pty_row("SIGTERM", "TERM", 143);
}

#[test]
fn pty_sighup() {
    pty_row("SIGHUP", "HUP", 129);
}

#[test]
fn pty_sigint() {
    pty_row("SIGINT", "INT", 130);
}

/// Armed and driving, then the terminal closes; the exit status.
fn close_the_terminal_while_driving(row: &str) -> portable_pty::ExitStatus {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("actuators.log");
    let mut t = common::Tui::start(&log);
    common::arm_excite_and_drive(&mut t);
    t.close_terminal();
    let status = t.wait_exit(Duration::from_secs(1));
    common::assert_log_ends_safe(row, &log);
    status
}

/// The terminal closes under the process (the SSH client killed): the kernel
/// hangs the line up; the program exits within a second of losing its
/// output, with the actuator log at 0 V. No terminal is left to restore.
#[test]
fn pty_the_terminal_closing() {
    close_the_terminal_while_driving("the terminal closing");
}

/// With the terminal gone, ratatui 0.29's `Terminal::drop` fails to show the
/// cursor and reports it with `eprintln!`, which panics on the dead stderr:
/// the exit status was 101. `tui::run` now restores the terminal itself and
/// never drops the `Terminal`. The hang-up is the reason whether the UI saw
/// it or the failed terminal first: 129, as for SIGHUP.
#[test]
fn pty_the_terminal_closing_exits_with_a_documented_status() {
    let status = close_the_terminal_while_driving("the terminal closing (status)");
    assert_eq!(status.exit_code(), 129, "{status:?}");
}

// ── Refusal to arm without a commissioning record (issue 19) ──────────────

/// The terminal UI on the Raspberry Pi bench with the profile at `profile`: exit status and stderr.
fn tui_rpi(profile: &std::path::Path) -> (Option<i32>, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .args(["--profile", profile.to_str().unwrap(), "--backend", "rpi"])
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Row "refusal to arm without a commissioning record": the terminal UI on
/// `--backend rpi` with an actuator limit above 35 V does not start (exit 2)
/// without a passed hardware record that matches the profile, before the
/// hardware is even looked for (nothing raises EN on an uncommissioned
/// driver, which may give a high output at duty 0); the message names the
/// record expected and the command that makes it. With the record it goes
/// on to open the hardware (off a Pi: the devices named); edited afterwards,
/// the profile is refused again. The twin's walk stands in for the
/// hardware's here (the gate reads the record's bench, verdicts and
/// fingerprint; tests/commission.rs walks the Pi bench on the mocks).
#[test]
fn rpi_refusal_to_arm_without_a_commissioning_record() {
    use avc_tui::commission::record::default_path;
    use avc_tui::commission::{self, BackendKind, Meter, Options, Record, Rig, Scripted};
    let row = "refusal to arm without a commissioning record";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench_shaker.toml");
    let shipped =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/profiles/bench_shaker.toml")).unwrap();
    std::fs::write(&path, &shipped).unwrap();
    let record = default_path(&path);

    let (code, err) = tui_rpi(&path);
    assert_eq!(code, Some(2), "{row}: {err}");
    assert!(err.contains("arming refused") && err.contains(&record.display().to_string()), "{row}: {err}");
    assert!(
        err.contains(&format!("`avc-tui commission --profile {} --backend rpi`", path.display())),
        "{row}: {err}"
    );
    assert!(!err.contains("/dev/spidev"), "{row}: the hardware was looked for: {err}");

    let p = load_profile(path.to_str().unwrap()).unwrap();
    let model = build_model(&p).unwrap();
    let limited = commission::limited_profile(&p, commission::LOW_LIMIT_V);
    let chain = avc_tui::bench::chain::SignalChain::for_profile(&limited.chain, &limited.controller).unwrap();
    let twin = SimBench::with_chain(&model, chain, RATE).unwrap();
    let conv = commission::rpi_conversion(&limited).unwrap();
    let mut rig =
        Rig::new(twin, avc_tui::control::SimClock::new(), RATE, commission::LOW_LIMIT_V, conv).unwrap();
    let mut op = Scripted::new(Meter::Twin);
    let steps = commission::walk(&mut rig, &model, p.controller.kp, &Options::default(), &mut op).unwrap();
    assert!(steps.passed(), "{row}: {:?}", steps.failure());
    let rec =
        Record::new(&p, &path, BackendKind::Rpi, "twin".into(), std::time::SystemTime::now(), 35.0, steps);
    rec.write(&record).unwrap();
    let (code, err) = tui_rpi(&path);
    assert_eq!(code, Some(2), "{row}: {err}");
    assert!(!err.contains("arming refused"), "{row}: a matching record was refused: {err}");
    if !std::path::Path::new("/dev/spidev0.0").exists() {
        assert!(err.contains("/dev/spidev0.0"), "{row}: past the gate, the hardware is opened: {err}");
    }

    std::fs::write(&path, shipped.replace("kp = 120.0", "kp = 600.0")).unwrap();
    let (code, err) = tui_rpi(&path);
    assert_eq!(code, Some(2), "{row}: {err}");
    assert!(err.contains("does not match the profile: [controller] changed"), "{row}: {err}");
}

/// The mock hardware of the `hw_*` rows.
struct Hw {
    events: MockEvents,
    en: MockPin,
    heartbeat: MockPin,
    watchdog: MockWatchdog,
}

/// The Pi rig with EN, heartbeat and watchdog on one event log; `require_rt`
/// as `--backend rpi` has it without `--allow-no-rt`.
fn hw_rig(require_rt: bool) -> (Rig, Hw) {
    hw_rig_with(require_rt, None)
}

/// [`hw_rig`], with a real-time report already in place (what the loop's
/// thread would have achieved) instead of none.
fn hw_rig_with(require_rt: bool, report: Option<RtReport>) -> (Rig, Hw) {
    let mut r = rig(Backend::Rpi, Action::Nothing);
    let events = MockEvents::new();
    let hw = Hw {
        en: MockPin::new().logging_to(&events),
        heartbeat: MockPin::heartbeat().logging_to(&events),
        watchdog: MockWatchdog::new().logging_to(&events),
        events: events.clone(),
    };
    let mut config = RpiConfig::from_profile(&profile()).unwrap();
    config.rt = None;
    config.require_rt = require_rt;
    let adc = r.adc.clone().unwrap();
    let pwm = [MockPwm::with_events(0, &events), MockPwm::with_events(1, &events)];
    let bench = RpiBench::new(adc, pwm.clone(), Some(Box::new(hw.en.clone())), config)
        .unwrap()
        .with_heartbeat(Box::new(hw.heartbeat.clone()))
        .unwrap()
        .with_watchdog(Box::new(hw.watchdog.clone()));
    if let Some(report) = report {
        bench.rt_handle().set(report).unwrap();
    }
    r.lp.bench_mut().inner = Box::new(bench);
    r.pwm = Some(pwm);
    (r, hw)
}

/// Index of the first event matching `f` at or after `from`.
fn find(events: &[MockEvent], from: usize, f: impl Fn(&MockEvent) -> bool) -> Option<usize> {
    events.iter().skip(from).position(f).map(|i| i + from)
}

fn is_en_low(e: &MockEvent) -> bool {
    *e == MockEvent::Pin { line: "EN", high: false }
}

fn is_beat(e: &MockEvent) -> bool {
    matches!(e, MockEvent::Pin { line: "heartbeat", .. })
}

/// The first driven pulse (a non-zero width) in the log.
fn first_drive(events: &[MockEvent]) -> Option<usize> {
    find(events, 0, |e| matches!(e, MockEvent::Pulse { ns, .. } if *ns > 0))
}

/// A stuck ADC while armed and driving: EN goes low first — before any PWM
/// event of the safe path — and the heartbeat stops there; disarmed, EN
/// stays low tick after tick; only an explicit arm raises it again.
#[test]
fn hw_en_low_first_on_a_fault_and_held_until_the_next_arm() {
    let row = "EN low on a fault";
    let (r, hw) = hw_rig(false);
    r.adc.as_ref().unwrap().state().responder = Some(Box::new(|k, input| {
        if k < 1500 {
            live_code(k, input)
        } else if input == 0 {
            300
        } else {
            0
        }
    }));
    let (reason, exit, rec) = rpi_to_fault(r);
    assert!(matches!(&reason, StopReason::BenchError(m) if m.contains("stuck ADC")), "{reason:?}");
    // Channel 0 frozen at 300 from 1 s: the frozen-channel detector fires
    // T1/4 = 105 periods later (as in rpi_a_stuck_adc).
    rec.assert_fail_safe(row, Duration::from_secs_f64(1.0) + 105 * PERIOD);
    let ev = hw.events.all();
    let driven = first_drive(&ev).expect("driven before the fault");
    let en_low = find(&ev, driven, is_en_low).expect("EN pulled low at the fault");
    // EN low comes first; right after it, the safe duty (pulse 0, disabled) on both channels.
    assert_eq!(
        ev[en_low + 1..en_low + 5],
        [
            MockEvent::Pulse { channel: 0, ns: 0 },
            MockEvent::PwmEnabled { channel: 0, on: false },
            MockEvent::Pulse { channel: 1, ns: 0 },
            MockEvent::PwmEnabled { channel: 1, on: false },
        ],
        "{row}: EN low, then the safe duty"
    );
    // The heartbeat stopped with the fault: no edge after EN went low.
    assert_eq!(find(&ev, en_low, is_beat), None, "{row}: the heartbeat went on after the fault");
    assert!(ev[..en_low].iter().filter(|e| is_beat(e)).count() > 1000, "{row}: it toggled every tick before");
    // The hardware was safe, so the watchdog was closed with the magic 'V'.
    assert!(hw.watchdog.state().closed_clean);
    // Disarmed ticks keep EN low; an arm raises it, reopens the watchdog and the heartbeat resumes.
    let mut lp = exit.control_loop;
    let toggles = hw.heartbeat.toggles();
    for _ in 0..300 {
        lp.tick().unwrap();
        assert!(!hw.en.is_high(), "{row}: EN rose while disarmed");
    }
    assert_eq!(
        hw.heartbeat.toggles(),
        toggles,
        "{row}: the heartbeat stays stopped while the fault is latched"
    );
    r_arm_drives(&mut lp);
    assert!(
        hw.en.is_high() && hw.heartbeat.toggles() > toggles && hw.watchdog.state().open,
        "{row}: re-armed"
    );
}

fn r_arm_drives<C: Clock>(lp: &mut ControlLoop<Rec, C>) {
    lp.controller_mut().arm();
    let driven = (0..1500).any(|_| lp.tick().unwrap().actuator_v.iter().any(|v| *v > 0.0));
    assert!(driven, "an explicit arm drives again");
}

/// The PWM fails with EIO at the 700th tick while driving (and keeps
/// failing): the fault pulls EN low first, the safe-duty write then fails
/// too, and the error says that EN is already low. EN stays low; the PWM is
/// left at its last (non-zero) width, which is exactly why EN must be low.
#[test]
fn hw_a_zeroing_write_that_fails_with_en_already_low() {
    let row = "zeroing failure with EN";
    let (r, hw) = hw_rig(false);
    let pwm = r.pwm.clone().unwrap();
    r.adc.as_ref().unwrap().state().responder = Some(Box::new(move |k, input| {
        if k == 700 {
            for p in &pwm {
                p.state().fail = Some("Input/output error (os error 5)".into());
                p.state().fail_disable = Some("Input/output error (os error 5)".into());
            }
        }
        live_code(k, input)
    }));
    let pwm = r.pwm.clone().unwrap();
    let h = r.lp.spawn(options(None)).unwrap();
    let reason = until_stopped(h.telemetry());
    let StopReason::BenchError(m) = &reason else { panic!("{row}: {reason:?}") };
    assert!(m.contains("os error 5"), "{m}");
    assert!(m.contains("was pulled low first") && m.contains("EN stays low"), "{row}: {m}");
    let exit = h.join().unwrap();
    assert!(!hw.en.is_high(), "{row}: EN low");
    let left = pwm.iter().map(|p| p.state().pulse_width_ns).max().unwrap();
    let ev = hw.events.all();
    let en_low = find(&ev, first_drive(&ev).unwrap(), is_en_low).unwrap();
    // Nothing reached the PWM after EN went low (every write failed), and the heartbeat stopped.
    assert_eq!(find(&ev, en_low, |e| matches!(e, MockEvent::Pulse { .. })), None, "{row}");
    assert_eq!(find(&ev, en_low, is_beat), None, "{row}: the heartbeat stopped");
    assert!(left > 0, "{row}: the mock kept the last width, {left} ns: EN is what holds the drivers off");
    // Unsafe: the watchdog is not closed with the magic 'V' (it will reset the Pi).
    assert!(!hw.watchdog.state().closed_clean, "{row}");
    drop(exit);
    assert!(!hw.watchdog.state().closed_clean && !hw.en.is_high(), "{row}: still no magic close at drop");
}

/// A normal quit: the heartbeat toggled every tick while the loop ran and
/// stops with it; dropping the bench leaves it low, EN low, the PWM safe
/// and the watchdog closed with 'V'.
#[test]
fn hw_the_heartbeat_stops_at_a_normal_exit() {
    let row = "heartbeat stopped on exit";
    let (mut r, hw) = hw_rig(false);
    let (hand, hand_rx) = crossbeam_channel::bounded(1);
    r.lp.bench_mut().action = Action::Send(hand_rx, Some(Command::Quit));
    let (tx, rx, join) = r.lp.spawn(options(None)).unwrap().split();
    hand.send(tx.clone()).unwrap();
    assert_eq!(until_stopped(&rx), StopReason::Quit);
    drop(tx);
    let exit = join.join().unwrap();
    let at_exit = hw.heartbeat.toggles();
    assert!(at_exit >= AT, "{row}: one toggle per tick, {at_exit} for more than {AT} ticks");
    assert!(hw.en.is_high() && !hw.watchdog.state().closed_clean, "{row}: a quit is no fault");
    drop(exit);
    // The drop only takes the line low (one more edge at most), then nothing moves it.
    assert!(hw.heartbeat.toggles() <= at_exit + 1, "{row}");
    assert!(!hw.heartbeat.is_high() && !hw.en.is_high(), "{row}: heartbeat and EN low after the drop");
    assert!(hw.watchdog.state().closed_clean, "{row}: magic close on the clean exit");
    let ev = hw.events.all();
    let en_low = ev.iter().rposition(is_en_low).unwrap();
    assert!(!ev[en_low..].contains(&MockEvent::Pin { line: "heartbeat", high: true }), "{row}");
}

/// A panic in the control thread: the unwinding drops the bench, which
/// stops the heartbeat, pulls EN low and writes the safe duty.
#[test]
fn hw_the_heartbeat_stops_on_a_panic() {
    let row = "heartbeat stopped on a panic";
    let (mut r, hw) = hw_rig(false);
    r.lp.bench_mut().action = Action::Panic;
    let pwm = r.pwm.clone().unwrap();
    let h = r.lp.spawn(options(None)).unwrap();
    assert_eq!(until_stopped(h.telemetry()), StopReason::Panicked);
    assert!(matches!(h.join(), Err(LoopError::Panicked(_))));
    let after = hw.heartbeat.toggles();
    assert!(after >= AT, "{row}: it ran until the panic");
    assert!(!hw.heartbeat.is_high() && !hw.en.is_high(), "{row}");
    assert!(pwm.iter().all(|p| p.state().pulse_width_ns == 0 && !p.state().enabled), "{row}");
    // The thread is gone: nothing toggles it any more.
    assert_eq!(hw.heartbeat.toggles(), after);
}

/// Arming on the hardware bench needs SCHED_FIFO and locked memory: without
/// them the first armed tick is refused (nothing driven, EN low, the message
/// naming --allow-no-rt); allowed, or with both in effect, it arms.
#[test]
fn hw_arming_is_refused_without_real_time() {
    let row = "refusal to arm without RT";
    let (r, hw) = hw_rig(true);
    let h = r.lp.spawn(options(None)).unwrap();
    let reason = until_stopped(h.telemetry());
    let StopReason::BenchError(m) = &reason else { panic!("{row}: {reason:?}") };
    assert!(m.contains("arming refused") && m.contains("SCHED_FIFO") && m.contains("locked memory"), "{m}");
    assert!(m.contains("--allow-no-rt"), "{m}");
    drop(h.join().unwrap());
    let ev = hw.events.all();
    assert_eq!(first_drive(&ev), None, "{row}: nothing was driven: {ev:?}");
    assert!(!hw.en.is_high(), "{row}");

    // --allow-no-rt: the same arm drives.
    let (mut r, hw) = hw_rig(false);
    r.lp.run_for(0.5, &mut |_| {}).unwrap();
    assert!(first_drive(&hw.events.all()).is_some() && hw.en.is_high(), "{row}: allowed");

    // Both real-time steps in effect: it arms with the requirement on.
    let took = |step: &str| RtStep { step: step.into(), took_effect: true, detail: String::new() };
    let report = RtReport { steps: vec![took("SCHED_FIFO priority 80"), took("mlockall")] };
    let (mut r, hw) = hw_rig_with(true, Some(report));
    r.lp.run_for(0.5, &mut |_| {}).unwrap();
    assert!(first_drive(&hw.events.all()).is_some(), "{row}: SCHED_FIFO and mlockall in effect");
}
