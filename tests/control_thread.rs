//! The control thread's procedure life cycle. Every way a procedure ends
//! while the loop goes on — done, failed, failed at its start, timed out,
//! aborted, the operator's `Disarm` or `StopExcitation` — disarms, stops the
//! base and drives the actuators to 0 V; the procedure cannot re-arm after
//! the operator disarmed; the time limit ends a procedure after the same
//! number of ticks as `run_procedure` does; and a client that stopped
//! reading exits at once (`LoopJoin::join_draining`). The thread pins
//! itself before its first tick and reports what it got, through the
//! injectable pin (`ControlLoop::spawn_pinned_by`): a refused preferred CPU
//! runs unpinned and says so, a refused required one does not start.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use avc_tui::bench::{ActuatorCommand, BaseMotion, Bench, BenchError, SensorReading};
use avc_tui::control::{
    Command, ControlLoop, Controller, CpuRequest, Frame, LoopContext, LoopCpu, LoopError, LoopHandle,
    PinRefused, Procedure, ProcedureStatus, SimClock, SpawnOptions, StopReason, Telemetry,
};
use avc_tui::excitation::Sine;

const RATE: f64 = 1000.0;
/// Kp·1 V with the mock's constant reading: what an armed loop commands.
const KP: f64 = 10.0;

/// What the mock bench is doing now, shared with the test.
#[derive(Debug, Default)]
struct Shared {
    motion_on: bool,
    make_safe_calls: u64,
    reads: u64,
}

/// Reads a constant 1 V on channel 0 (−1 V on channel 1).
struct Mock(Arc<Mutex<Shared>>);

impl Bench for Mock {
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        self.0.lock().unwrap().reads += 1;
        Ok(SensorReading { volts: [1.0, -1.0] })
    }
    fn write(&mut self, _command: ActuatorCommand) -> Result<(), BenchError> {
        Ok(())
    }
    fn make_safe(&mut self) -> Result<(), BenchError> {
        self.0.lock().unwrap().make_safe_calls += 1;
        Ok(())
    }
    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        self.0.lock().unwrap().motion_on = motion.is_some();
        Ok(())
    }
    fn describe(&self) -> String {
        "mock bench".into()
    }
}

#[derive(Clone, Copy, PartialEq)]
enum End {
    Done,
    Fail,
    FailAtStart,
    Never,
}

/// Arms and starts the shaker at its start and re-arms on every frame (as a
/// settling run does at its stop); ends after `frames` frames as `end` says.
struct Script {
    end: End,
    frames: u64,
    limit_s: Option<f64>,
    seen: Arc<AtomicU64>,
    start_tick: Arc<AtomicU64>,
}

fn script(end: End, frames: u64, limit_s: Option<f64>) -> Script {
    Script { end, frames, limit_s, seen: Arc::default(), start_tick: Arc::default() }
}

impl Procedure for Script {
    fn name(&self) -> &str {
        "script"
    }
    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        self.start_tick.store((ctx.time_s() * ctx.sample_rate_hz()).round() as u64, Ordering::SeqCst);
        ctx.arm();
        if let Err(e) = ctx.start_base_motion(Box::new(Sine::new(3.0, 1e-3).unwrap())) {
            return ProcedureStatus::Failed(e.to_string());
        }
        if self.end == End::FailAtStart {
            return ProcedureStatus::Failed("cannot start: armed and shaking, then gave up".into());
        }
        ProcedureStatus::Running
    }
    fn on_frame(&mut self, _frame: &Frame, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        ctx.arm();
        let seen = self.seen.fetch_add(1, Ordering::SeqCst) + 1;
        if seen < self.frames {
            return ProcedureStatus::Running;
        }
        match self.end {
            End::Done => ProcedureStatus::Done(serde_json::json!({ "frames": seen })),
            End::Fail => ProcedureStatus::Failed("gave up".into()),
            End::FailAtStart | End::Never => ProcedureStatus::Running,
        }
    }
    fn time_limit_s(&self) -> Option<f64> {
        self.limit_s
    }
}

fn new_loop(shared: &Arc<Mutex<Shared>>) -> ControlLoop<Mock, SimClock> {
    let controller = Controller::new(KP, 100.0).unwrap();
    ControlLoop::new(Mock(shared.clone()), SimClock::new(), controller, RATE).unwrap()
}

fn spawn() -> (LoopHandle<Mock, SimClock>, Arc<Mutex<Shared>>) {
    spawn_with_capacity(256)
}

fn spawn_with_capacity(telemetry_capacity: usize) -> (LoopHandle<Mock, SimClock>, Arc<Mutex<Shared>>) {
    let shared = Arc::new(Mutex::new(Shared::default()));
    let options = SpawnOptions { telemetry_capacity, frame_every: 1, ..SpawnOptions::default() };
    (new_loop(&shared).spawn(options).unwrap(), shared)
}

/// The next message; a thread that stopped, or nothing for 10 s, fails the test.
fn next(h: &LoopHandle<Mock, SimClock>) -> Telemetry {
    match h.telemetry().recv_timeout(Duration::from_secs(10)) {
        Ok(m) => m,
        Err(e) => panic!("no telemetry from the control thread within 10 s: {e}"),
    }
}

fn wait_armed(h: &LoopHandle<Mock, SimClock>) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        match next(h) {
            Telemetry::Frame(f) if f.armed => return,
            Telemetry::Stopped { reason } => panic!("the loop stopped: {reason}"),
            _ => {}
        }
    }
    panic!("no armed frame within 10 s");
}

/// Waits for the procedure's result: `Ok(value)` or `Err(why it failed)`.
fn wait_end(h: &LoopHandle<Mock, SimClock>) -> Result<serde_json::Value, String> {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        match next(h) {
            Telemetry::ProcedureDone(name, v) if name == "script" => return Ok(v),
            Telemetry::ProcedureFailed(name, why) if name == "script" => return Err(why),
            Telemetry::Stopped { reason } => panic!("the loop stopped before the procedure ended: {reason}"),
            _ => {}
        }
    }
    panic!("the procedure did not end within 10 s");
}

/// After the end the loop runs on, disarmed, commanding 0 V, base stopped,
/// and the bench was made safe; then it quits.
fn assert_safe_after_end(h: LoopHandle<Mock, SimClock>, shared: &Arc<Mutex<Shared>>) {
    // The frame of the tick in which the procedure ended was taken before the
    // end: it may still show the loop armed. Every later one must not.
    let mut frames = Vec::new();
    while frames.len() < 51 {
        if let Telemetry::Frame(f) = next(&h) {
            frames.push(f);
        }
    }
    for f in &frames[1..] {
        assert!(!f.armed, "tick {}: still armed after the procedure ended", f.tick);
        assert_eq!(f.actuator_v, [0.0, 0.0], "tick {}", f.tick);
    }
    {
        let s = shared.lock().unwrap();
        assert!(!s.motion_on, "the base still moves after the procedure ended");
        assert!(s.make_safe_calls >= 1, "make_safe was not called");
    }
    h.send(Command::Quit).unwrap();
    assert_eq!(h.join().unwrap().reason, StopReason::Quit);
}

#[test]
fn a_procedure_that_finishes_leaves_the_loop_safe() {
    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::Done, 20, None)))).unwrap();
    assert_eq!(wait_end(&h).unwrap()["frames"], 20);
    assert_safe_after_end(h, &shared);
}

#[test]
fn a_procedure_that_fails_leaves_the_loop_safe() {
    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::Fail, 20, None)))).unwrap();
    assert_eq!(wait_end(&h).unwrap_err(), "gave up");
    assert_safe_after_end(h, &shared);

    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::FailAtStart, 1, None)))).unwrap();
    assert!(wait_end(&h).unwrap_err().starts_with("cannot start"));
    assert_safe_after_end(h, &shared);
}

#[test]
fn a_procedure_that_times_out_leaves_the_loop_safe() {
    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::Never, 1, Some(0.05))))).unwrap();
    let why = wait_end(&h).unwrap_err();
    assert!(why.contains("did not finish within its limit of 0.05 s"), "{why}");
    assert_safe_after_end(h, &shared);
}

#[test]
fn an_aborted_procedure_leaves_the_loop_safe() {
    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::Never, 1, None)))).unwrap();
    wait_armed(&h);
    h.send(Command::AbortProcedure).unwrap();
    assert_eq!(wait_end(&h).unwrap_err(), "aborted by the operator");
    assert_safe_after_end(h, &shared);
}

#[test]
fn the_operators_disarm_aborts_the_procedure_so_it_cannot_re_arm() {
    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::Never, 1, None)))).unwrap();
    wait_armed(&h);
    h.send(Command::Disarm).unwrap();
    assert_eq!(wait_end(&h).unwrap_err(), "aborted: disarmed by the operator");
    // The script re-arms on every frame it sees: 50 disarmed frames show it sees none.
    assert_safe_after_end(h, &shared);
}

#[test]
fn the_operators_stop_excitation_aborts_the_procedure() {
    let (h, shared) = spawn();
    h.send(Command::StartProcedure(Box::new(script(End::Never, 1, None)))).unwrap();
    wait_armed(&h);
    h.send(Command::StopExcitation).unwrap();
    assert_eq!(wait_end(&h).unwrap_err(), "aborted: base motion stopped by the operator");
    assert_safe_after_end(h, &shared);
}

#[test]
fn the_time_limit_is_the_same_tick_count_in_both_runners() {
    // 0.5 s at 1000 Hz: the procedure sees 500 frames, then it is given up,
    // without a 501st tick.
    let shared = Arc::new(Mutex::new(Shared::default()));
    let mut lp = new_loop(&shared);
    let mut p = script(End::Never, 1, Some(0.5));
    let seen = p.seen.clone();
    let err = lp.run_procedure(&mut p, &mut |_| {}).unwrap_err();
    assert!(matches!(err, LoopError::TimedOut { .. }), "{err}");
    assert_eq!(lp.ticks(), 500);
    assert_eq!(seen.load(Ordering::SeqCst), 500);

    // Nobody reads until the thread has stopped. The loop ticks freely until
    // the command reaches it: 17 930 ticks were seen on a busy machine, so
    // with a frame every tick the 4096 slots filled with frames, the result
    // queued behind them and was lost when the final flush ran out (1 run in
    // 8 at load 13). Frames and statistics are not what this test reads: ask
    // for none (one frame at tick 0, the final statistics), so the channel
    // holds four messages however long the loop runs before the start.
    let shared = Arc::new(Mutex::new(Shared::default()));
    let options = SpawnOptions {
        telemetry_capacity: 64,
        frame_every: u64::MAX,
        stats_every_s: 1e12,
        ..SpawnOptions::default()
    };
    let h = new_loop(&shared).spawn(options).unwrap();
    let p = script(End::Never, 1, Some(0.5));
    let (seen, start) = (p.seen.clone(), p.start_tick.clone());
    h.send(Command::StartProcedure(Box::new(p))).unwrap();
    h.send(Command::QuitAfterProcedure).unwrap();
    let (_commands, telemetry, join) = h.split();
    let exit = join.join().unwrap();
    assert_eq!(exit.reason, StopReason::ProcedureFinished);
    // The loop stops right after the procedure has ended, before another tick.
    assert_eq!(exit.control_loop.ticks() - start.load(Ordering::SeqCst), 500);
    assert_eq!(seen.load(Ordering::SeqCst), 500);
    let failed = telemetry.try_iter().find_map(|m| match m {
        Telemetry::ProcedureFailed(_, why) => Some(why),
        _ => None,
    });
    assert_eq!(failed.as_deref(), Some("did not finish within its limit of 0.5 s"));
}

#[test]
fn a_client_that_stopped_reading_exits_without_waiting_on_the_final_flush() {
    // One message of room and nobody reading: the final flush (the last
    // statistics, then `Stopped`) cannot all get through on its own.
    let (h, shared) = spawn_with_capacity(1);
    let (commands, telemetry, join) = h.split();
    commands.send(Command::Quit).unwrap();
    let exit = join.join_draining(telemetry).unwrap();
    assert_eq!(exit.reason, StopReason::Quit);
    assert_eq!(exit.undelivered, 0, "the drain took every final message");
    assert!(shared.lock().unwrap().make_safe_calls >= 1, "made safe");

    // Joined without reading, as the UI's exit did: the flush waited
    // FINAL_FLUSH and gave up on what did not fit (the reason is still quit).
    let (h, _) = spawn_with_capacity(1);
    let (commands, telemetry, join) = h.split();
    commands.send(Command::Quit).unwrap();
    let exit = join.join().unwrap();
    drop(telemetry);
    assert_eq!(exit.reason, StopReason::Quit);
    assert!((1..=2).contains(&exit.undelivered), "{} undelivered", exit.undelivered);
}

/// What a recording pin was asked: the CPUs, and the name of the thread asking.
type PinCalls = crossbeam_channel::Receiver<(Vec<usize>, String)>;

/// A pin that records the CPUs it was given and on which thread, then
/// answers `result`.
fn recording_pin(
    result: nix::Result<()>,
) -> (impl FnOnce(&[usize]) -> nix::Result<()> + Send + 'static, PinCalls) {
    let (tx, rx) = crossbeam_channel::unbounded();
    let pin = move |cpus: &[usize]| {
        let thread = std::thread::current().name().unwrap_or("").to_string();
        tx.send((cpus.to_vec(), thread)).unwrap();
        result
    };
    (pin, rx)
}

fn options_asking(cpu: CpuRequest) -> SpawnOptions {
    SpawnOptions { frame_every: 1, cpu, ..SpawnOptions::default() }
}

#[test]
fn a_refused_preferred_cpu_runs_the_loop_unpinned_and_says_so() {
    let shared = Arc::new(Mutex::new(Shared::default()));
    let (pin, asked) = recording_pin(Err(nix::errno::Errno::EPERM));
    let h = new_loop(&shared).spawn_pinned_by(options_asking(CpuRequest::Prefer(1)), pin).unwrap();
    // Asked on the control thread itself, for CPU 1 alone.
    assert_eq!(asked.try_recv().unwrap(), (vec![1], "avc-control".to_string()));
    let refused = LoopCpu::NotPinned { cpu: 1, reason: "EPERM: Operation not permitted".into() };
    assert_eq!(h.cpu(), &refused);
    assert_eq!(h.cpu().to_string(), "not pinned: CPU 1 refused: EPERM: Operation not permitted");
    assert_eq!(h.cpu().pinned(), None);
    // The loop runs: armed, it commands.
    h.send(Command::Arm).unwrap();
    wait_armed(&h);
    h.send(Command::Quit).unwrap();
    let exit = h.join().unwrap();
    assert_eq!(exit.reason, StopReason::Quit);
    assert_eq!(exit.cpu, refused, "the exit reports it too");
}

#[test]
fn a_refused_required_cpu_does_not_start_the_loop() {
    let shared = Arc::new(Mutex::new(Shared::default()));
    let (pin, asked) = recording_pin(Err(nix::errno::Errno::EINVAL));
    let e = match new_loop(&shared).spawn_pinned_by(options_asking(CpuRequest::Require(3)), pin) {
        Ok(_) => panic!("a refused required CPU started the loop"),
        Err(e) => e,
    };
    assert_eq!(asked.try_recv().unwrap().0, vec![3]);
    assert_eq!(PinRefused::of(&e), Some(&PinRefused { cpu: 3, reason: "EINVAL: Invalid argument".into() }));
    assert_eq!(
        e.to_string(),
        "cannot start the control thread: not pinned to CPU 3: EINVAL: Invalid argument"
    );
    let s = shared.lock().unwrap();
    assert_eq!(s.reads, 0, "the loop never ticked");
    assert!(s.make_safe_calls >= 1, "the bench was made safe");
    assert!(PinRefused::of(&LoopError::Stopped).is_none());
}

#[test]
fn a_granted_cpu_is_reported_pinned_and_no_request_pins_nothing() {
    for request in [CpuRequest::Prefer(2), CpuRequest::Require(2)] {
        let shared = Arc::new(Mutex::new(Shared::default()));
        let (pin, asked) = recording_pin(Ok(()));
        let h = new_loop(&shared).spawn_pinned_by(options_asking(request), pin).unwrap();
        assert_eq!(asked.try_recv().unwrap(), (vec![2], "avc-control".to_string()));
        assert_eq!(h.cpu(), &LoopCpu::Pinned(2));
        assert_eq!((h.cpu().pinned(), h.cpu().to_string()), (Some(2), "2".to_string()));
        h.send(Command::Quit).unwrap();
        assert_eq!(h.join().unwrap().cpu, LoopCpu::Pinned(2));
    }
    let shared = Arc::new(Mutex::new(Shared::default()));
    let (pin, asked) = recording_pin(Ok(()));
    let h = new_loop(&shared).spawn_pinned_by(options_asking(CpuRequest::Any), pin).unwrap();
    assert_eq!(h.cpu(), &LoopCpu::Any);
    assert_eq!(h.cpu().to_string(), "any");
    h.send(Command::Quit).unwrap();
    assert_eq!(h.join().unwrap().cpu, LoopCpu::Any);
    assert!(asked.try_recv().is_err(), "no pin asked for");
}

#[test]
fn the_real_pin_to_an_allowed_cpu_is_granted() {
    let cpu = *avc_tui::control::thread::allowed_cpus().last().expect("some CPU");
    let shared = Arc::new(Mutex::new(Shared::default()));
    let h = new_loop(&shared).spawn(options_asking(CpuRequest::Require(cpu))).unwrap();
    assert_eq!(h.cpu(), &LoopCpu::Pinned(cpu));
    h.send(Command::Quit).unwrap();
    assert_eq!(h.join().unwrap().reason, StopReason::Quit);
}
