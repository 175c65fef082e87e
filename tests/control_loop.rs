//! The control loop: limits under arbitrary inputs, the sampled closed loop
//! against its discrete eigenvalues, long runs on simulated time, telemetry
//! that nobody reads, missed deadlines, and `make_safe` on every way out.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use avc_tui::bench::chain::SignalChain;
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::{ActuatorCommand, BaseMotion, Bench, BenchError, SensorReading};
use avc_tui::control::{
    Clock, Command, ControlLoop, Controller, Frame, FreeDecay, LoopContext, LoopError, Procedure,
    ProcedureStatus, SimClock, SpawnOptions, StopReason, Telemetry,
};
use avc_tui::excitation::Sine;
use avc_tui::model::state_space::{zoh, ContinuousPlant, INPUT_U};
use avc_tui::model::{CalibrationReport, ModalModel, Mode};
use avc_tui::profile::{Chain, DspaceChain, IdealChain, RpiChain};
use nalgebra::DMatrix;
use proptest::prelude::*;

const RATE: f64 = 1000.0;
const TAU: f64 = std::f64::consts::TAU;

/// One mode. `s` = 8000 V/(m√kg) is about 1 V per mm of tip (model notes §2).
fn model(sensitivity: f64) -> ModalModel {
    ModalModel {
        modes: vec![Mode {
            frequency_hz: 3.59,
            damping_ratio: 0.006,
            tip_shape: 8.0,
            participation: 0.12,
            actuator_coupling: 1e-3,
            sensor_coupling: 1e-6,
            sensor_sensitivity: sensitivity,
        }],
        sensor_corner_rad_s: 17.4,
        length_m: 0.272,
        calibration: CalibrationReport { uncalibrated_first_mode_hz: 3.1, stiffness_scale: 1.34 },
    }
}

fn rpi() -> Chain {
    Chain::Rpi(RpiChain::paper())
}

fn dspace() -> Chain {
    Chain::Dspace(DspaceChain {
        input_range_v: 10.0,
        adc_bits: 16,
        output_max_v: 10.0,
        driver_gain_v_per_v: 35.0,
        noise: None,
    })
}

fn ideal() -> Chain {
    Chain::Ideal(IdealChain { noise: None })
}

fn sim_loop(chain: &Chain, s: f64, kp: f64) -> ControlLoop<SimBench, SimClock> {
    let bench = SimBench::new(&model(s), chain, RATE).unwrap();
    ControlLoop::new(bench, SimClock::new(), Controller::new(kp, 350.0).unwrap(), RATE).unwrap()
}

proptest! {
    #[test]
    fn commanded_and_applied_volts_stay_within_limits(
        kp in prop_oneof![any::<f64>(), 0.0..1e4f64, Just(f64::NAN), Just(f64::INFINITY)],
        limit in 0.0..=350.0f64,
        v0 in any::<f64>(),
        v1 in prop_oneof![any::<f64>(), Just(f64::NAN), Just(f64::NEG_INFINITY), Just(f64::INFINITY)],
        raw in any::<f64>(),
        which in 0usize..3,
    ) {
        let mut c = Controller::new(1.0, limit).unwrap();
        c.arm();
        let accepted = c.set_kp(kp).is_ok();
        prop_assert_eq!(accepted, kp.is_finite() && kp >= 0.0);
        prop_assert_eq!(c.kp(), if accepted { kp } else { 1.0 });
        let cmd = c.command(&SensorReading { volts: [v0, v1] });
        for v in cmd.volts {
            prop_assert!((0.0..=limit).contains(&v), "commanded {} outside [0, {}]", v, limit);
        }
        let chain = [rpi(), dspace(), ideal()][which].clone();
        let sc = SignalChain::new(&chain).unwrap().with_output_limit(limit).unwrap();
        // Whatever reaches the chain, even an unclamped raw value, comes out in range.
        for v in sc.actuate(ActuatorCommand { volts: [raw, -raw] }) {
            prop_assert!((0.0..=limit).contains(&v), "chain gave {} outside [0, {}]", v, limit);
        }
        // NaN is not a command: every chain gives 0 V for it, not its full output.
        let nan = sc.actuate(ActuatorCommand { volts: [f64::NAN, f64::NAN] });
        prop_assert_eq!(nan, [0.0, 0.0], "{} chain gave {:?} for NaN", sc.kind_name(), nan);
        let mut bench = SimBench::with_chain(&model(8000.0), sc, RATE).unwrap();
        bench.read().unwrap();
        bench.write(cmd).unwrap();
        bench.read().unwrap();
        bench.read().unwrap();
        for v in bench.truth().unwrap().applied_v {
            prop_assert!((0.0..=limit).contains(&v), "applied {} outside [0, {}]", v, limit);
        }
    }
}

/// Discrete closed loop with the one-sample delay, ideal chain, inside the limits:
/// `z = [x_k; y_{k−1}]`, `x_{k+1} = Φ x_k + Γ_u Kp y_{k−1}`, `y_k = v_k`. Returns
/// (ζ, f_d in Hz) of the slowest-decaying oscillatory pair, from `s = ln λ / T`.
fn sampled_loop_pole(m: &ModalModel, kp: f64) -> (f64, f64, f64) {
    let plant = ContinuousPlant::from_model(m);
    let d = zoh(&plant, 1.0 / RATE);
    let n = plant.state_dim();
    let mut a = DMatrix::<f64>::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n)).copy_from(&d.phi);
    for r in 0..n {
        a[(r, n)] = d.gamma[(r, INPUT_U)] * kp;
        a[(n, r)] = plant.c_sensor[r];
    }
    let eig = a.complex_eigenvalues();
    let wn = TAU * m.modes[0].frequency_hz;
    let mut slowest_real = f64::NEG_INFINITY;
    let mut pair: Option<num_complex::Complex64> = None;
    for l in eig.iter().filter(|l| l.norm() > 1e-12) {
        let s = l.ln() * RATE;
        // The mode's pair sits near ωₙ; everything else (sensor pole, delay
        // pole, possibly a negative real one at Nyquist) is "the rest".
        let near_mode = (0.5 * wn..2.0 * wn).contains(&s.im.abs());
        if near_mode && s.im > 0.0 {
            pair = Some(s);
        } else if !near_mode {
            slowest_real = slowest_real.max(s.re);
        }
    }
    let s = pair.expect("an oscillatory pair");
    (-s.re / s.norm(), s.im.abs() / TAU, slowest_real)
}

#[test]
fn armed_decay_matches_the_sampled_loop_eigenvalues() {
    for kp in [0.0, 5.0, 20.0] {
        let m = model(8000.0);
        let (zeta, fd, slowest_real) = sampled_loop_pole(&m, kp);
        let mut lp = sim_loop(&ideal(), 8000.0, kp);
        // 0.8 mm at the tip: v ≈ 0.8 V, Kp·v ≪ 350 V, so the loop stays linear.
        lp.bench_mut().set_modal_state(0, 1e-4, 0.0).unwrap();
        let mut proc = FreeDecay::new(12.0).armed_at(kp).skip_s(2.0);
        let mut max_cmd: f64 = 0.0;
        let result = lp.run_procedure(&mut proc, &mut |f| max_cmd = max_cmd.max(f.actuator_v[0])).unwrap();
        assert!(max_cmd < 350.0 && (kp == 0.0 || max_cmd > 0.0));
        // The real poles (sensor corner, delay) must die out faster than the pair.
        let sigma_pair = zeta * fd * TAU / (1.0 - zeta * zeta).sqrt();
        assert!(slowest_real < -3.0 * sigma_pair, "Kp {kp}: real pole {slowest_real} vs pair {sigma_pair}");
        let measured_zeta = result["damping_ratio"].as_f64().unwrap();
        let measured_fd = result["damped_frequency_hz"].as_f64().unwrap();
        assert!((measured_zeta / zeta - 1.0).abs() < 1e-5, "Kp {kp}: ζ {measured_zeta} vs {zeta}");
        assert!((measured_fd / fd - 1.0).abs() < 1e-5, "Kp {kp}: f_d {measured_fd} vs {fd}");
        if kp > 0.0 {
            assert!(measured_zeta > 0.006 * 1.5, "the loop adds damping: ζ {measured_zeta}");
        }
        assert!(!lp.controller().is_armed(), "disarmed after the run");
    }
}

#[test]
fn a_free_decay_started_mid_excursion_fits_whole_excursions_only() {
    // On the control thread a decay starts at whatever phase the loop has
    // reached. Here 0.05 s after a release from the peak at rest: the phase is
    // 2π·3.59·0.05 = 64.6°, the tip at cos 64.6° = 0.43 of the amplitude and
    // falling. That first sample is the window's edge, not a peak: counted, it
    // would sit 0.43 A below a fitted decay of ζ = 0.006.
    let mut lp = sim_loop(&ideal(), 8000.0, 0.0);
    lp.bench_mut().set_modal_state(0, 1e-4, 0.0).unwrap();
    lp.run_for(0.05, &mut |_| {}).unwrap();
    let v = lp.run_procedure(&mut FreeDecay::new(5.0), &mut |_| {}).unwrap();
    let first_peak_s = v["peak_times_s"][0].as_f64().unwrap();
    // The first whole excursion peaks one period after the release, 0.2786 s,
    // i.e. 0.2286 s into the procedure.
    assert!((first_peak_s - (1.0 / 3.59 - 0.05)).abs() < 2e-3, "first peak at {first_peak_s} s");
    let zeta = v["damping_ratio"].as_f64().unwrap();
    assert!((zeta / 0.006 - 1.0).abs() < 1e-3, "ζ {zeta}");
}

#[test]
fn free_decay_peak_levels_ride_over_sensor_noise() {
    use avc_tui::control::DecaySignal;
    use avc_tui::profile::Noise;
    // 4 mm at the tip (φ = 8, P = 5e-4 m√kg) seen by the sensor, about 4 V,
    // with 5 mV rms of noise on an ideal chain; disarmed, so the decay is the
    // mode's own: ζ = 0.006, f_d = 3.59·√(1 − ζ²) = 3.58994 Hz.
    let run = |levels: Option<(f64, f64)>| {
        let noisy = Chain::Ideal(IdealChain { noise: Some(Noise { rms_v: 0.005, seed: 11 }) });
        let mut lp = sim_loop(&noisy, 8000.0, 0.0);
        lp.bench_mut().set_modal_state(0, 5e-4, 0.0).unwrap();
        // Skip the sensor corner's transient, e^{−17.4 t}: gone in 2 s.
        let mut p = FreeDecay::new(12.0).signal(DecaySignal::SensorVoltage).skip_s(2.0);
        if let Some((arm, rearm)) = levels {
            p = p.peak_levels(arm, rearm);
        }
        lp.run_procedure(&mut p, &mut |_| {}).unwrap()
    };
    // With ±50 mV of hysteresis: one peak per cycle over the 10 s after the
    // skip, 10·3.59 = 35.9 cycles, so 35 or 36 peaks.
    let v = run(Some((0.05, -0.05)));
    let peaks = v["peak_values"].as_array().unwrap().len();
    assert!((35..=36).contains(&peaks), "{peaks} peaks");
    let zeta = v["damping_ratio"].as_f64().unwrap();
    let fd = v["damped_frequency_hz"].as_f64().unwrap();
    assert!((zeta / 0.006 - 1.0).abs() < 0.03, "ζ {zeta}");
    assert!((fd / 3.589_94 - 1.0).abs() < 1e-3, "f_d {fd}");
    // Without hysteresis the same here: near zero the signal moves 4 V·2π·3.59 Hz
    // = 90 mV per sample, far more than the noise, so no excursion is split.
    let v = run(None);
    assert_eq!(v["peak_values"].as_array().unwrap().len(), peaks);
    // Levels the tracker cannot use fail the procedure at its start, named.
    let mut lp = sim_loop(&ideal(), 8000.0, 0.0);
    let err = lp.run_procedure(&mut FreeDecay::new(1.0).peak_levels(-1.0, 1.0), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("peak levels"), "{err}");
}

#[test]
fn frames_show_the_one_sample_delay() {
    let mut lp = sim_loop(&ideal(), 8000.0, 10.0);
    lp.controller_mut().arm();
    lp.bench_mut().set_modal_state(0, 1e-4, 0.0).unwrap();
    let frames: Vec<Frame> = (0..200).map(|_| lp.tick().unwrap()).collect();
    for k in 2..frames.len() {
        // The command of frame k−2 was applied over the period ending at frame k.
        assert_eq!(frames[k].truth.unwrap().applied_v, frames[k - 2].actuator_v, "frame {k}");
        assert!((frames[k].time_s - (k + 1) as f64 / RATE).abs() < 1e-12);
        assert_eq!(frames[k].truth.unwrap().time_s, frames[k].time_s);
    }
    // Ideal chain: channel 1 reads −v; Kp·v on channel 0 when v > 0.
    let f = frames.iter().find(|f| f.sensor_v[0] > 0.1).unwrap();
    assert_eq!(f.sensor_v[1], -f.sensor_v[0]);
    assert_eq!(f.actuator_v, [10.0 * f.sensor_v[0], 0.0]);
}

#[test]
fn sixty_simulated_seconds_on_the_sim_clock() {
    let mut lp = sim_loop(&rpi(), 8000.0, 120.0);
    // 5 s of resonant shaking, uncontrolled, then a 60 s controlled decay.
    lp.bench_mut().set_base_motion(Some(Box::new(Sine::new(3.59, 1e-3).unwrap()))).unwrap();
    lp.run_for(5.0, &mut |_| {}).unwrap();
    let mut frames = 0u64;
    let mut last = None;
    let mut max_applied: f64 = 0.0;
    let mut proc = FreeDecay::new(60.0).armed_at(120.0);
    let result = lp
        .run_procedure(&mut proc, &mut |f| {
            frames += 1;
            last = Some(*f);
            max_applied = max_applied.max(f.truth.unwrap().applied_v[0]);
        })
        .unwrap();
    assert_eq!(frames, 60_000);
    let last = last.unwrap();
    assert!((last.time_s - 65.0).abs() < 1e-9);
    assert_eq!(result["samples"], 60_000);
    assert_eq!(result["armed"], true);
    // After 5 s at resonance the sensor is far beyond the ADC's 10.59 V: Kp·10.59 V
    // saturates the PWM at full scale, 3.3 V·106.06 = 349.998 V.
    assert!((max_applied - 349.998).abs() < 1e-9, "{max_applied}");
    let peaks = result["peak_values"].as_array().unwrap();
    let (first, final_peak) = (peaks[0].as_f64().unwrap(), peaks[peaks.len() - 1].as_f64().unwrap());
    assert!(final_peak < first / 10.0, "the controller took the vibration down: {first} → {final_peak}");
    let stats = lp.stats().snapshot();
    assert_eq!(stats.ticks, 65_000);
    assert!((stats.achieved_rate_hz - 1000.0).abs() < 1e-6);
    assert_eq!(stats.jitter_max_us, 0.0);
    assert_eq!(stats.missed_deadlines, 0);
    // The run ended safe.
    assert!(!lp.controller().is_armed());
    lp.bench_mut().read().unwrap();
    lp.bench_mut().read().unwrap();
    assert_eq!(lp.bench().truth().unwrap().applied_v, [0.0, 0.0]);
}

/// Waits jump to the deadline, but every 100th wait (from the 50th) wakes
/// 2.5 periods late.
struct StutterClock {
    now: Duration,
    waits: u64,
}

impl Clock for StutterClock {
    fn now(&self) -> Duration {
        self.now
    }
    fn wait_until(&mut self, deadline: Duration) {
        self.now = self.now.max(deadline);
        if self.waits % 100 == 50 {
            self.now += Duration::from_micros(2500);
        }
        self.waits += 1;
    }
}

#[test]
fn late_ticks_count_as_missed_deadlines() {
    let bench = SimBench::new(&model(8000.0), &ideal(), RATE).unwrap();
    let clock = StutterClock { now: Duration::ZERO, waits: 0 };
    let mut lp = ControlLoop::new(bench, clock, Controller::new(0.0, 350.0).unwrap(), RATE).unwrap();
    lp.run_for(1.0, &mut |_| {}).unwrap();
    let s = lp.stats().snapshot();
    // Ten late wake-ups: each leaves the loop 1.5 periods behind its next
    // deadline, so one slot is skipped each time. The late tick itself comes
    // 3.5 periods after the previous one: jitter 2.5 periods = 2500 µs.
    assert_eq!(s.missed_deadlines, 10);
    assert_eq!(s.jitter_max_us, 2500.0);
    assert_eq!(s.ticks, 1000);
}

// ---------------------------------------------------------------- mock bench

#[derive(Debug, Clone, Copy, PartialEq)]
enum Call {
    Read,
    Write,
    MakeSafe,
    /// `true`: a motion started; `false`: the base stopped.
    SetMotion(bool),
}

#[derive(Clone, Default)]
struct Log(Arc<Mutex<Vec<Call>>>);

impl Log {
    fn push(&self, c: Call) {
        self.0.lock().unwrap().push(c);
    }
    fn calls(&self) -> Vec<Call> {
        self.0.lock().unwrap().clone()
    }
    /// `make_safe` was called and nothing was written after it, and the last
    /// base-motion call stopped the base.
    fn ended_safe(&self) -> bool {
        let calls = self.calls();
        let safe = match calls.iter().rposition(|c| *c == Call::MakeSafe) {
            Some(i) => !calls[i..].contains(&Call::Write),
            None => false,
        };
        let last_motion = calls.iter().rev().find_map(|c| match c {
            Call::SetMotion(on) => Some(*on),
            _ => None,
        });
        safe && last_motion == Some(false)
    }
}

struct MockBench {
    log: Log,
    reads: u64,
    fail_read_at: Option<u64>,
}

impl MockBench {
    fn new(log: &Log) -> Self {
        Self { log: log.clone(), reads: 0, fail_read_at: None }
    }
}

impl Bench for MockBench {
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        self.log.push(Call::Read);
        self.reads += 1;
        if Some(self.reads) == self.fail_read_at {
            return Err(BenchError::Device { device: "mock ADC".into(), message: "SPI read failed".into() });
        }
        Ok(SensorReading { volts: [1.0, -1.0] })
    }
    fn write(&mut self, _command: ActuatorCommand) -> Result<(), BenchError> {
        self.log.push(Call::Write);
        Ok(())
    }
    fn make_safe(&mut self) -> Result<(), BenchError> {
        self.log.push(Call::MakeSafe);
        Ok(())
    }
    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        self.log.push(Call::SetMotion(motion.is_some()));
        Ok(())
    }
    fn describe(&self) -> String {
        "mock bench".into()
    }
}

/// Arms at the start, then after `n` frames: done, failed or a panic.
struct Scripted {
    n: u64,
    seen: u64,
    end: End,
}

#[derive(Clone, Copy)]
enum End {
    Done,
    Fail,
    Panic,
    Never,
}

impl Procedure for Scripted {
    fn name(&self) -> &str {
        "scripted"
    }
    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        ctx.arm();
        match ctx.start_base_motion(Box::new(Sine::new(3.0, 1e-3).unwrap())) {
            Ok(()) => ProcedureStatus::Running,
            Err(e) => ProcedureStatus::Failed(e.to_string()),
        }
    }
    fn on_frame(&mut self, frame: &Frame, _ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        assert!(frame.armed);
        self.seen += 1;
        if self.seen < self.n {
            return ProcedureStatus::Running;
        }
        match self.end {
            End::Done => ProcedureStatus::Done(serde_json::json!({ "frames": self.seen })),
            End::Fail => ProcedureStatus::Failed("gave up".into()),
            End::Panic => panic!("boom in the procedure"),
            End::Never => ProcedureStatus::Running,
        }
    }
    fn time_limit_s(&self) -> Option<f64> {
        Some(1.0)
    }
}

fn scripted(n: u64, end: End) -> Scripted {
    Scripted { n, seen: 0, end }
}

fn mock_loop(log: &Log, fail_read_at: Option<u64>) -> ControlLoop<MockBench, SimClock> {
    let mut bench = MockBench::new(log);
    bench.fail_read_at = fail_read_at;
    ControlLoop::new(bench, SimClock::new(), Controller::new(10.0, 100.0).unwrap(), RATE).unwrap()
}

#[test]
fn run_procedure_makes_safe_on_every_way_out() {
    // Done.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    let v = lp.run_procedure(&mut scripted(5, End::Done), &mut |_| {}).unwrap();
    assert_eq!(v["frames"], 5);
    assert!(log.ended_safe() && !lp.controller().is_armed());
    assert_eq!(log.calls().iter().filter(|c| **c == Call::Read).count(), 5);

    // The procedure fails.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    let err = lp.run_procedure(&mut scripted(3, End::Fail), &mut |_| {}).unwrap_err();
    assert!(matches!(err, LoopError::Procedure { .. }), "{err}");
    assert!(log.ended_safe() && !lp.controller().is_armed());

    // It never finishes: the time limit (1 s = 1000 ticks) ends it.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    let err = lp.run_procedure(&mut scripted(1, End::Never), &mut |_| {}).unwrap_err();
    assert!(matches!(err, LoopError::TimedOut { .. }), "{err}");
    assert_eq!(lp.ticks(), 1000);
    assert!(log.ended_safe());

    // The bench fails.
    let log = Log::default();
    let mut lp = mock_loop(&log, Some(4));
    let err = lp.run_procedure(&mut scripted(10, End::Done), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("mock ADC"), "{err}");
    assert!(log.ended_safe() && !lp.controller().is_armed());

    // The procedure panics.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    let caught =
        catch_unwind(AssertUnwindSafe(|| lp.run_procedure(&mut scripted(3, End::Panic), &mut |_| {})));
    assert!(caught.is_err());
    assert!(log.ended_safe() && !lp.controller().is_armed());

    // The sink panics.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    let caught = catch_unwind(AssertUnwindSafe(|| {
        lp.run_procedure(&mut scripted(10, End::Done), &mut |f| assert!(f.tick < 2, "sink gives up"))
    }));
    assert!(caught.is_err());
    assert!(log.ended_safe());
}

#[test]
fn dropping_a_loop_makes_it_safe() {
    // Armed and ticking by hand, then dropped: nothing else would make it safe.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    lp.controller_mut().arm();
    lp.bench_mut().set_base_motion(Some(Box::new(Sine::new(3.0, 1e-3).unwrap()))).unwrap();
    lp.run_for(0.01, &mut |f| assert!(f.armed)).unwrap();
    assert!(!log.ended_safe());
    drop(lp);
    assert!(log.ended_safe(), "{:?}", log.calls());

    // Only armed, never ticked.
    let log = Log::default();
    let mut lp = mock_loop(&log, None);
    lp.controller_mut().arm();
    drop(lp);
    assert!(log.ended_safe(), "{:?}", log.calls());

    // into_parts hands the bench on: the loop does not touch it any more.
    let log = Log::default();
    let (bench, _clock, controller) = mock_loop(&log, None).into_parts();
    assert!(log.calls().is_empty());
    assert!(!controller.is_armed());
    drop(bench);
}

fn spawn_mock(
    log: &Log,
    fail_read_at: Option<u64>,
    options: SpawnOptions,
) -> avc_tui::control::LoopHandle<MockBench, SimClock> {
    mock_loop(log, fail_read_at).spawn(options).unwrap()
}

fn small() -> SpawnOptions {
    SpawnOptions { telemetry_capacity: 8, frame_every: 1, ..SpawnOptions::default() }
}

#[test]
fn control_thread_makes_safe_on_quit() {
    let log = Log::default();
    let h = spawn_mock(&log, None, small());
    h.send(Command::Arm).unwrap();
    // Wait until a frame shows the loop armed, then quit. A thread that died
    // disconnects the channel: fail then instead of waiting for ever.
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    loop {
        match h.telemetry().recv_deadline(deadline) {
            Ok(Telemetry::Frame(f)) if f.armed => break,
            Ok(_) => {}
            Err(e) => panic!("no armed frame from the control thread within 10 s: {e}"),
        }
    }
    h.send(Command::Quit).unwrap();
    let exit = h.join().unwrap();
    assert_eq!(exit.reason, StopReason::Quit);
    assert!(log.ended_safe());
    assert!(!exit.control_loop.controller().is_armed());
}

#[test]
fn control_thread_makes_safe_on_bench_error() {
    let log = Log::default();
    let h = spawn_mock(&log, Some(50), small());
    let mut stopped = None;
    while let Ok(msg) = h.telemetry().recv_timeout(Duration::from_secs(10)) {
        if let Telemetry::Stopped { reason } = msg {
            stopped = Some(reason);
            break;
        }
    }
    let exit = h.join().unwrap();
    assert!(
        matches!(exit.reason, StopReason::BenchError(ref e) if e.contains("SPI read failed")),
        "{:?}",
        exit.reason
    );
    assert_eq!(stopped, Some(exit.reason.clone()));
    assert!(log.ended_safe());
}

#[test]
fn control_thread_makes_safe_when_channels_disconnect() {
    let log = Log::default();
    let (commands, telemetry, join) = spawn_mock(&log, None, small()).split();
    drop(commands);
    let exit = join.join().unwrap();
    assert_eq!(exit.reason, StopReason::CommandsDisconnected);
    assert!(log.ended_safe());
    drop(telemetry);

    let log = Log::default();
    let (commands, telemetry, join) = spawn_mock(&log, None, small()).split();
    drop(telemetry);
    let exit = join.join().unwrap();
    assert_eq!(exit.reason, StopReason::TelemetryDisconnected);
    assert!(log.ended_safe());
    drop(commands);
}

#[test]
fn control_thread_makes_safe_on_a_panicking_procedure() {
    let log = Log::default();
    let h = spawn_mock(&log, None, small());
    h.send(Command::StartProcedure(Box::new(scripted(20, End::Panic)))).unwrap();
    let mut last = None;
    while let Ok(msg) = h.telemetry().recv_timeout(Duration::from_secs(10)) {
        if let Telemetry::Stopped { reason } = msg {
            last = Some(reason);
            break;
        }
    }
    assert_eq!(last, Some(StopReason::Panicked));
    let err = h.join().err().unwrap();
    assert!(matches!(err, LoopError::Panicked(ref m) if m.contains("boom")), "{err}");
    assert!(log.ended_safe());
}

#[test]
fn unread_telemetry_is_dropped_and_counted_and_the_loop_finishes() {
    let mut lp = sim_loop(&rpi(), 8000.0, 120.0);
    lp.bench_mut().set_modal_state(0, 1e-3, 0.0).unwrap();
    let options = SpawnOptions { telemetry_capacity: 4, frame_every: 1, ..SpawnOptions::default() };
    let h = lp.spawn(options).unwrap();
    h.send(Command::StartProcedure(Box::new(FreeDecay::new(10.0).armed_at(120.0)))).unwrap();
    h.send(Command::QuitAfterProcedure).unwrap();
    // Nobody reads until the thread has stopped.
    let (_commands, telemetry, join) = h.split();
    let exit = join.join().unwrap();
    assert_eq!(exit.reason, StopReason::ProcedureFinished);
    assert!(exit.stats.ticks >= 10_000);
    // 4 slots for ≥ 10 000 frames and 20 stats messages: almost all dropped.
    assert!(exit.stats.dropped_frames >= exit.stats.ticks - 4, "{:?}", exit.stats);
    assert!(telemetry.len() <= 4);
    assert!(!exit.control_loop.controller().is_armed());
}

#[test]
fn telemetry_carries_results_and_ends_with_stopped() {
    let mut lp = sim_loop(&ideal(), 8000.0, 0.0);
    lp.bench_mut().set_modal_state(0, 1e-4, 0.0).unwrap();
    let options = SpawnOptions { telemetry_capacity: 64, frame_every: 100, ..SpawnOptions::default() };
    let h = lp.spawn(options).unwrap();
    h.send(Command::SetKp(-3.0)).unwrap();
    h.send(Command::StartProcedure(Box::new(FreeDecay::new(5.0)))).unwrap();
    h.send(Command::StartProcedure(Box::new(FreeDecay::new(5.0)))).unwrap();
    h.send(Command::QuitAfterProcedure).unwrap();
    let mut got = Vec::new();
    while let Ok(msg) = h.telemetry().recv_timeout(Duration::from_secs(20)) {
        let stop = matches!(msg, Telemetry::Stopped { .. });
        got.push(msg);
        if stop {
            break;
        }
    }
    let exit = h.join().unwrap();
    let rejected: Vec<_> = got.iter().filter(|m| matches!(m, Telemetry::Rejected { .. })).collect();
    assert_eq!(rejected.len(), 2, "negative gain and a second procedure: {rejected:?}");
    let done = got.iter().find_map(|m| match m {
        Telemetry::ProcedureDone(name, v) => Some((name.clone(), v.clone())),
        _ => None,
    });
    let (name, v) = done.expect("the result arrives");
    assert_eq!(name, "free_decay");
    // The uncontrolled mode: ζ = 0.006 from the peaks.
    assert!((v["damping_ratio"].as_f64().unwrap() / 0.006 - 1.0).abs() < 0.01, "{v}");
    assert!(got.iter().any(|m| matches!(m, Telemetry::Frame(f) if f.tick % 100 == 0)));
    assert!(got.iter().any(|m| matches!(m, Telemetry::Stats(_))));
    assert_eq!(exit.reason, StopReason::ProcedureFinished);
    assert!(matches!(got.last(), Some(Telemetry::Stopped { reason: StopReason::ProcedureFinished })));
}

/// A simulated clock that does not declare itself exact: the loop waits for
/// and records every tick's slot one by one.
struct OneByOne(SimClock);

impl Clock for OneByOne {
    fn now(&self) -> Duration {
        self.0.now()
    }
    fn wait_until(&mut self, deadline: Duration) {
        self.0.wait_until(deadline);
    }
}

#[test]
fn an_exact_clock_caught_up_at_the_end_of_a_run_agrees_with_one_waited_tick_by_tick() {
    // Every way out of a run (done, failed, timed out after 1 s, a bench
    // error at the 23rd read), twice on the same loop with ticks by hand in
    // between, from a clock that does not start at zero, at a rate whose
    // period is not a whole number of ns (666 666.67).
    let ends =
        [(50, End::Done, None), (7, End::Fail, None), (1, End::Never, None), (40, End::Done, Some(23))];
    for (n, end, fail_read_at) in ends {
        let mut clock = SimClock::new();
        clock.advance(Duration::from_micros(3250));
        let bench = |log: &Log| {
            let mut b = MockBench::new(log);
            b.fail_read_at = fail_read_at;
            b
        };
        let (la, lb) = (Log::default(), Log::default());
        let controller = || Controller::new(10.0, 100.0).unwrap();
        let mut exact = ControlLoop::new(bench(&la), clock, controller(), 1500.0).unwrap();
        let mut one = ControlLoop::new(bench(&lb), OneByOne(clock), controller(), 1500.0).unwrap();
        for round in 0..2 {
            let a = exact.run_procedure(&mut scripted(n, end), &mut |_| {}).map_err(|e| e.to_string());
            let b = one.run_procedure(&mut scripted(n, end), &mut |_| {}).map_err(|e| e.to_string());
            assert_eq!(a, b, "round {round}");
            let what = format!("{n} frames, round {round}");
            assert_eq!(exact.ticks(), one.ticks(), "{what}");
            assert_eq!(exact.clock().now(), one.clock().now(), "{what}");
            assert_eq!(exact.stats().snapshot(), one.stats().snapshot(), "{what}");
            // By hand after the run: the next deadlines agree too.
            for _ in 0..3 {
                assert_eq!(exact.tick().map_err(|e| e.to_string()), one.tick().map_err(|e| e.to_string()));
            }
            assert_eq!(exact.clock().now(), one.clock().now(), "{what}, by hand");
            assert_eq!(exact.stats().snapshot(), one.stats().snapshot(), "{what}, by hand");
        }
        // Independently of the reference: every tick on its slot, the clock
        // at the last tick's slot, (ticks − 1) periods after the first (a
        // tick whose read failed, the 23rd read of all, started on its slot too: the statistics
        // count it, the loop does not).
        let s = exact.stats().snapshot();
        assert_eq!((s.jitter_max_us, s.missed_deadlines), (0.0, 0));
        let ticks = s.ticks;
        assert_eq!(ticks, exact.ticks() + u64::from(fail_read_at.is_some()));
        let expect = Duration::from_micros(3250) + Duration::from_nanos(666_667 * (ticks - 1));
        let period_ns = Duration::from_secs_f64(1.0 / 1500.0).as_nanos() as u64;
        assert_eq!(
            exact.clock().now(),
            Duration::from_micros(3250) + Duration::from_nanos(period_ns * (ticks - 1))
        );
        assert!(exact.clock().now().abs_diff(expect) < Duration::from_micros(1), "{:?}", exact.clock().now());
    }
}

/// The control law changes on the thread only while disarmed: `SetLaw`
/// while armed is rejected (the outputs would jump from one law's command
/// to the other's) and the law stays P; disarmed, it is taken.
#[test]
fn the_law_changes_only_while_disarmed() {
    let lp = sim_loop(&ideal(), 8000.0, 100.0);
    let chain = SignalChain::new(&ideal()).unwrap();
    let observer =
        avc_tui::control::Observer::new(&model(8000.0), &Default::default(), &chain, 0.0, RATE).unwrap();
    let h = lp
        .spawn(SpawnOptions { telemetry_capacity: 64, frame_every: 100, ..SpawnOptions::default() })
        .unwrap();
    h.send(Command::Arm).unwrap();
    h.send(Command::SetLaw(Some(Box::new(observer.clone())))).unwrap();
    h.send(Command::Disarm).unwrap();
    h.send(Command::SetLaw(Some(Box::new(observer)))).unwrap();
    h.send(Command::Quit).unwrap();
    let mut rejected = Vec::new();
    while let Ok(msg) = h.telemetry().recv_timeout(Duration::from_secs(20)) {
        match msg {
            Telemetry::Rejected { command, reason } => rejected.push((command, reason)),
            Telemetry::Stopped { .. } => break,
            _ => {}
        }
    }
    let exit = h.join().unwrap();
    assert_eq!(rejected.len(), 1, "{rejected:?}");
    assert_eq!(rejected[0].0, "SetLaw(observer)");
    assert!(rejected[0].1.contains("disarm first"), "{rejected:?}");
    assert!(
        matches!(exit.control_loop.controller().law_status(), avc_tui::control::LawStatus::Observer { .. }),
        "{:?}",
        exit.control_loop.controller().law_status()
    );
}
