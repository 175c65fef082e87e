//! The Raspberry Pi backend against mock SPI and PWM: the bytes sent for
//! each channel and the decoding of known answers, duties for known
//! voltages and the clamp at the limits, writes skipped when the duty does
//! not change, every fault path ending disarmed with both outputs at 0, and
//! `--backend rpi` off a Pi exiting 2 with the device named.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use avc_tui::bench::rpi::io::mock::{MockAdc, MockPwm};
use avc_tui::bench::rpi::{RpiBench, RpiConfig};
use avc_tui::bench::{ActuatorCommand, Bench, BenchError};
use avc_tui::control::{
    Clock, Command, ControlLoop, Controller, Frame, LoopContext, LoopError, Procedure, ProcedureStatus,
    SimClock, SpawnOptions, StopReason, Telemetry,
};
use avc_tui::profile::load::parse_profile;
use avc_tui::profile::{Chain, Profile, ProfileError};

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");

fn shaker_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml")).unwrap()
}

/// `bench_shaker` with extra `[chain.*]` tables appended. The shipped
/// profile has a `[chain.hardware]` table of its own: keys given under an
/// extra `[chain.hardware]` go into it (a key the profile has is replaced).
fn shaker_with(extra: &str) -> Result<Profile, ProfileError> {
    let mut text = shaker_text();
    let mut rest = extra.to_string();
    if let Some(body) = extra.strip_prefix("[chain.hardware]\n") {
        let (keys, after) = match body.find("\n[") {
            Some(i) => (&body[..i], &body[i + 1..]),
            None => (body, ""),
        };
        for key in keys.lines() {
            let name = key.split('=').next().unwrap_or("").trim();
            text = text
                .lines()
                .filter(|l| l.split('=').next().map(str::trim) != Some(name) || l.starts_with('#'))
                .collect::<Vec<_>>()
                .join("\n");
        }
        text = text.replacen("[chain.hardware]\n", &format!("[chain.hardware]\n{keys}\n"), 1);
        rest = after.to_string();
    }
    let text = format!("{text}\n{rest}\n");
    parse_profile(&text, &Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker_test.toml"))
}

fn shaker() -> Profile {
    shaker_with("").unwrap()
}

struct Rig {
    bench: RpiBench<MockAdc, MockPwm>,
    adc: MockAdc,
    pwm: [MockPwm; 2],
}

fn rig(profile: &Profile) -> Rig {
    let mut config = RpiConfig::from_profile(profile).unwrap();
    // Never the real-time setup in a test process.
    config.rt = None;
    let adc = MockAdc::new();
    let pwm = [MockPwm::new(0), MockPwm::new(1)];
    let bench = RpiBench::new(adc.clone(), pwm.clone(), None, config).unwrap();
    Rig { bench, adc, pwm }
}

fn outputs_zero(pwm: &[MockPwm; 2]) -> bool {
    pwm.iter().all(|p| {
        let s = p.state();
        s.pulse_width_ns == 0 && !s.enabled
    })
}

#[test]
fn bytes_sent_for_each_channel() {
    // Sensor channel 0 on MCP3008 input 3, channel 1 on input 6.
    let p = shaker_with("[chain.hardware]\nadc_channels = [3, 6]").unwrap();
    let mut r = rig(&p);
    r.bench.read().unwrap();
    let s = r.adc.state();
    assert_eq!(s.transfers, 1, "the three conversions in one transfer");
    // Start bit, then SGL = 1 and D2 D1 D0 = 011 / 110 (datasheet Fig 6-1), then the
    // liveness input 7 (111) of the shipped profile.
    assert_eq!(
        s.last_tx,
        Some([[0x01, 0b1011_0000, 0x00], [0x01, 0b1110_0000, 0x00], [0x01, 0b1111_0000, 0x00]])
    );
}

#[test]
fn known_answers_decode_to_hand_volts() {
    let mut r = rig(&shaker());
    // Default map: sensor channel 0 on input 0, channel 1 on input 1.
    r.adc.set_code(0, 245);
    r.adc.set_code(1, 1023);
    for floating_high in [false, true] {
        r.adc.state().floating_high = floating_high;
        let v = r.bench.read().unwrap().volts;
        // 245·5/1024 = 1.1962890625 V at the ADC, ÷0.5, +0.6 diode drop = 2.992578125 V.
        assert!((v[0] - 2.992578125).abs() < 1e-12, "{v:?}");
        // 1023·5/1024/0.5 + 0.6 = 10.590234375 V.
        assert!((v[1] - 10.590234375).abs() < 1e-12, "{v:?}");
    }
    r.adc.set_code(0, 0);
    assert_eq!(r.bench.read().unwrap().volts[0], 0.0, "code 0 reads 0 V (nothing passed the diode)");
    assert_eq!(r.bench.last_codes(), [0, 1023]);
}

#[test]
fn duty_for_known_voltages_and_the_clamp_at_the_limits() {
    // bench_shaker: 3.3 V × 106.07 = 350.031 V full scale, 1000 steps, 20 kHz carrier (50 000 ns).
    let mut r = rig(&shaker());
    assert_eq!(r.bench.pwm_period_ns(), 50_000);
    assert_eq!(r.pwm[0].state().period_ns, 50_000);
    let mut pulse = |volts: [f64; 2]| {
        r.bench.write(ActuatorCommand { volts }).unwrap();
        r.bench.read().unwrap();
        [r.pwm[0].state().pulse_width_ns, r.pwm[1].state().pulse_width_ns]
    };
    // 100 V / 0.350031 V per count = 285.69 → 286 → 286/1000 · 50 µs = 14 300 ns.
    // 35 V → 99.99 → 100 counts → 5000 ns.
    assert_eq!(pulse([100.0, 35.0]), [14_300, 5_000]);
    // 350 V is 999.91 counts, but 1000 counts would give 350.031 V, above the 350 V limit:
    // the highest level is 999 (349.68 V) → 49 950 ns, and beyond it the duty stays there.
    assert_eq!(pulse([350.0, 1e9]), [49_950, 49_950]);
    assert_eq!(pulse([f64::INFINITY, 349.9]), [49_950, 49_950]);
    // Negative, NaN and −∞ all give 0.
    assert_eq!(pulse([-5.0, f64::NAN]), [0, 0]);
    assert_eq!(pulse([f64::NEG_INFINITY, 0.0]), [0, 0]);
    // The controller's limit is a second clamp: at 100 V the highest level is 285 counts (99.76 V).
    let mut p = shaker();
    p.controller.actuator_limit_v = 100.0;
    let mut r = rig(&p);
    r.bench.write(ActuatorCommand { volts: [1e6, 100.0] }).unwrap();
    r.bench.read().unwrap();
    assert_eq!(r.pwm[0].state().pulse_width_ns, 14_250);
    assert_eq!(r.pwm[1].state().pulse_width_ns, 14_250);
}

#[test]
fn pulse_width_written_only_when_the_duty_count_changes() {
    let mut r = rig(&shaker());
    let before = r.pwm[0].state().pulse_writes;
    for k in 0..100 {
        // 100.0 V and 100.1 V are both 286 counts: one write for all of them.
        let v = if k % 2 == 0 { 100.0 } else { 100.1 };
        r.bench.write(ActuatorCommand { volts: [v, 0.0] }).unwrap();
        r.bench.read().unwrap();
    }
    assert_eq!(r.pwm[0].state().pulse_writes - before, 1);
    // Channel 1 stayed at 0 from the start: never written again.
    assert_eq!(r.pwm[1].state().pulse_writes, before);
    // A new level is written once.
    r.bench.write(ActuatorCommand { volts: [200.0, 0.0] }).unwrap();
    r.bench.read().unwrap();
    r.bench.read().unwrap();
    assert_eq!(r.pwm[0].state().pulse_writes - before, 2);
}

#[test]
fn make_safe_and_drop_zero_and_disable() {
    let mut r = rig(&shaker());
    r.bench.write(ActuatorCommand { volts: [200.0, 150.0] }).unwrap();
    r.bench.read().unwrap();
    assert!(r.pwm.iter().all(|p| p.state().enabled && p.state().pulse_width_ns > 0));
    r.bench.make_safe().unwrap();
    assert!(outputs_zero(&r.pwm));
    // A command latched before make_safe is gone.
    r.bench.write(ActuatorCommand { volts: [200.0, 150.0] }).unwrap();
    r.bench.make_safe().unwrap();
    r.bench.read().unwrap();
    assert!(outputs_zero(&r.pwm));
    // Drop zeroes what is on the outputs.
    r.bench.write(ActuatorCommand { volts: [200.0, 150.0] }).unwrap();
    r.bench.read().unwrap();
    let pwm = r.pwm.clone();
    drop(r);
    assert!(outputs_zero(&pwm));
}

#[test]
fn the_base_cannot_be_moved_by_the_hardware_bench() {
    let mut r = rig(&shaker());
    let sine = avc_tui::excitation::Sine::new(3.59, 1e-4).unwrap();
    let err = r.bench.set_base_motion(Some(Box::new(sine))).unwrap_err();
    assert!(err.to_string().contains("shaker"), "{err}");
    r.bench.set_base_motion(None).unwrap();
}

/// Arms at Kp 120 and runs until the loop stops it.
struct ArmAndHold;

impl Procedure for ArmAndHold {
    fn name(&self) -> &str {
        "arm_and_hold"
    }
    fn on_start(&mut self, ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        ctx.set_kp(120.0).unwrap();
        ctx.arm();
        ProcedureStatus::Running
    }
    fn on_frame(&mut self, _frame: &Frame, _ctx: &mut LoopContext<'_>) -> ProcedureStatus {
        ProcedureStatus::Running
    }
    fn time_limit_s(&self) -> Option<f64> {
        Some(30.0)
    }
}

/// A clock the mock bus can push forward (a stalled transfer).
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

/// A 3.59 Hz sensor signal through the rectifiers: face A's code on the
/// positive half-cycle, face B's on the negative (1.5 kHz samples).
fn live_code(k: u64, input: u8) -> u16 {
    let v = 350.0 * (std::f64::consts::TAU * 3.59 * k as f64 / 1500.0).sin();
    let face = if input == 0 { v } else { -v };
    face.max(0.0) as u16
}

/// Run the procedure on the loop until the fault; what the loop said, and
/// whether the outputs were driven before it.
fn run_to_fault<C: Clock>(r: Rig, clock: C) -> (LoopError, Rig) {
    let Rig { bench, adc, pwm } = r;
    let controller = Controller::new(0.0, 350.0).unwrap();
    let mut lp = ControlLoop::new(bench, clock, controller, 1500.0).unwrap();
    let mut driven = false;
    let err = lp
        .run_procedure(&mut ArmAndHold, &mut |f| driven |= f.actuator_v.iter().any(|&v| v > 0.0))
        .unwrap_err();
    assert!(driven, "the outputs were driven before the fault ({err})");
    assert!(!lp.controller().is_armed(), "disarmed after: {err}");
    assert!(outputs_zero(&pwm), "outputs at 0 after: {err}");
    let (bench, _, _) = lp.into_parts();
    (err, Rig { bench, adc, pwm })
}

fn message(e: &LoopError) -> String {
    e.to_string()
}

#[test]
fn a_stuck_adc_disarms_and_zeroes() {
    let r = rig(&shaker());
    // Live for a second, then frozen on [300, 0] (a non-zero code cannot hold still).
    r.adc.state().responder = Some(Box::new(|k, input| {
        if k < 1500 {
            live_code(k, input)
        } else if input == 0 {
            300
        } else {
            0
        }
    }));
    let (e, r) = run_to_fault(r, SimClock::new());
    let m = message(&e);
    assert!(m.contains("stuck ADC") && m.contains("channel 0 stayed at code 300"), "{m}");
    // T1/4 = 69.6 ms at 1.5 kHz: 105 repeats after the first frozen sample.
    assert_eq!(r.adc.state().transfers, 1500 + 106);
}

/// An open MISO: from the 1500th transfer every input reads 0, the liveness
/// input included. The first such armed sample is the fault.
#[test]
fn an_open_miso_trips_the_liveness_input_at_once() {
    let r = rig(&shaker());
    {
        let mut s = r.adc.state();
        // The responder answers every input, the divider on input 7 included.
        s.liveness = None;
        s.responder = Some(Box::new(|k, input| match (k < 1500, input) {
            (true, 7) => 512,
            (true, _) => live_code(k, input),
            (false, _) => 0,
        }));
    }
    let (e, r) = run_to_fault(r, SimClock::new());
    let m = message(&e);
    assert!(m.contains("ADC liveness") && m.contains("read code 0"), "{m}");
    assert_eq!(r.adc.state().transfers, 1501);
}

/// One LSB of converter noise at rest (channel 0 toggling 0/1) without a
/// deadband fires Kp·0.61 V pulses until the rest-noise test stops it.
#[test]
fn rest_noise_without_a_deadband_disarms_and_zeroes() {
    let r = rig(&shaker());
    r.adc.state().responder = Some(Box::new(|k, input| match input {
        0 => u16::from((k * 2_654_435_761) % 7 < 4),
        _ => 0,
    }));
    let (e, r) = run_to_fault(r, SimClock::new());
    assert!(message(&e).contains("rest noise"), "{e}");
    // A quarter of T1 (418 samples) at code 1, four samples in seven: about 183.
    let n = r.adc.state().transfers;
    assert!((150..=420).contains(&n), "{n} transfers");
}

#[test]
fn a_full_scale_channel_disarms_and_zeroes() {
    let r = rig(&shaker());
    // From 0.2 s channel 1 sits at full scale; channel 0 reads 0 but for a code 5 every tenth
    // sample (so the codes are not frozen, and never both non-zero for long).
    r.adc.state().responder = Some(Box::new(|k, input| match (k >= 300, input) {
        (false, _) => live_code(k, input),
        (true, 1) => 1023,
        (true, _) => 5 * u16::from(k % 10 == 0),
    }));
    let (e, _) = run_to_fault(r, SimClock::new());
    let m = message(&e);
    assert!(m.contains("full scale") && m.contains("channel 1"), "{m}");
}

#[test]
fn an_implausible_reading_disarms_and_zeroes() {
    let r = rig(&shaker());
    // Unbuffered divider: after 0.2 s each channel carries 40 % of the other's charge.
    r.adc.state().responder = Some(Box::new(|k, input| {
        let own = live_code(k, input);
        let other = live_code(k, 1 - input);
        if k < 300 {
            own
        } else {
            (0.6 * f64::from(own) + 0.4 * f64::from(other)).max(1.0) as u16
        }
    }));
    let (e, _) = run_to_fault(r, SimClock::new());
    let m = message(&e);
    assert!(m.contains("implausible") && m.contains("buffer op-amp"), "{m}");
}

/// A loop armed at Kp 120 on a live signal, after `ticks` ticks with the outputs driven.
fn armed_loop(
    r: Rig,
    ticks: u64,
) -> (ControlLoop<RpiBench<MockAdc, MockPwm>, SimClock>, MockAdc, [MockPwm; 2]) {
    let Rig { bench, adc, pwm } = r;
    adc.state().responder = Some(Box::new(live_code));
    let mut lp =
        ControlLoop::new(bench, SimClock::new(), Controller::new(120.0, 350.0).unwrap(), 1500.0).unwrap();
    lp.controller_mut().arm();
    let mut driven = false;
    for _ in 0..ticks {
        driven |= lp.tick().unwrap().actuator_v[0] > 0.0;
    }
    assert!(driven);
    (lp, adc, pwm)
}

#[test]
fn an_spi_error_disarms_and_zeroes() {
    let (mut lp, adc, pwm) = armed_loop(rig(&shaker()), 200);
    assert!(pwm[0].state().enabled);
    adc.state().fail = Some("ioctl SPI_IOC_MESSAGE: Input/output error".into());
    let err = lp.run_procedure(&mut ArmAndHold, &mut |_| {}).unwrap_err();
    let m = err.to_string();
    assert!(m.contains("spidev") && m.contains("Input/output error"), "{m}");
    assert!(!lp.controller().is_armed());
    assert!(outputs_zero(&pwm));
}

#[test]
fn a_bad_frame_disarms_and_zeroes() {
    let (mut lp, adc, pwm) = armed_loop(rig(&shaker()), 200);
    // DOUT floats high everywhere (converter unplugged): the null bit reads 1.
    adc.state().raw = Some([[0xFF; 3]; 3]);
    let err = lp.run_procedure(&mut ArmAndHold, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("null bit"), "{err}");
    assert!(!lp.controller().is_armed());
    assert!(outputs_zero(&pwm));
}

#[test]
fn a_pwm_error_disarms_and_zeroes_the_other_channel() {
    // Run until both actuators have been driven (a full cycle at 3.59 Hz is 418 ticks).
    let (mut lp, _adc, pwm) = armed_loop(rig(&shaker()), 600);
    assert!(pwm.iter().all(|p| p.state().pulse_writes > 1));
    pwm[0].state().fail = Some("write /sys/class/pwm/pwmchip0/pwm0/duty_cycle: Invalid argument".into());
    let err = lp.run_procedure(&mut ArmAndHold, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("duty_cycle"), "{err}");
    assert!(!lp.controller().is_armed());
    // The failing channel cannot be written; the other is at 0 and both are disabled.
    assert_eq!(pwm[1].state().pulse_width_ns, 0);
    assert!(pwm.iter().all(|p| !p.state().enabled));
}

#[test]
fn a_run_of_missed_deadlines_disarms_and_zeroes() {
    let r = rig(&shaker());
    let clock = SharedClock::default();
    let stall = clock.clone();
    let n = Arc::new(AtomicU64::new(0));
    r.adc.state().responder = Some(Box::new(live_code));
    // The 700th transfer stalls for 20 periods (13.3 ms at 1.5 kHz): more than the 10 allowed.
    r.adc.state().on_transfer = Some(Box::new(move || {
        if n.fetch_add(1, Ordering::SeqCst) == 700 {
            stall.0.fetch_add(20 * 666_667, Ordering::SeqCst);
        }
    }));
    let (e, r) = run_to_fault(r, clock);
    let m = message(&e);
    // The stall starts after the tick's own deadline, so 20 periods of it skip 19 slots.
    assert!(m.contains("missed deadlines") && m.contains("19 period slots"), "{m}");
    assert_eq!(r.adc.state().transfers, 701);
}

#[test]
fn a_fault_on_the_control_thread_stops_it_safe() {
    let r = rig(&shaker());
    r.adc.state().responder =
        Some(Box::new(|k, input| if k < 500 { live_code(k, input) } else { 1023 * u16::from(input == 0) }));
    let Rig { bench, pwm, .. } = r;
    let lp = ControlLoop::new(bench, SimClock::new(), Controller::new(0.0, 350.0).unwrap(), 1500.0).unwrap();
    let handle = lp.spawn(SpawnOptions::default()).unwrap();
    handle.send(Command::StartProcedure(Box::new(ArmAndHold))).unwrap();
    let reason = loop {
        match handle.telemetry().recv_timeout(Duration::from_secs(60)).unwrap() {
            Telemetry::Stopped { reason } => break reason,
            _ => continue,
        }
    };
    let exit = handle.join().unwrap();
    assert!(matches!(&reason, StopReason::BenchError(m) if m.contains("stuck ADC")), "{reason:?}");
    assert!(!exit.control_loop.controller().is_armed());
    assert!(outputs_zero(&pwm));
}

#[test]
fn hardware_keys_parse_and_are_range_checked() {
    let p = shaker_with(
        "[chain.hardware]\nspi_bus = 0\nspi_cs = 1\nadc_channels = [2, 3]\npwm_chip = 0\npwm_channels = [1, 0]\n\
         pwm_frequency_hz = 10000.0\nenable_gpio = 17\nrt_priority = 70\nrt_cpu = 3\n\
         [chain.faults]\nstuck_adc_s = 1.0\nadc_zero_s = 30.0\nimplausible_s = 0.1\nmissed_deadlines_max = 5",
    )
    .unwrap();
    let Chain::Rpi(c) = &p.chain else { panic!("rpi chain") };
    assert_eq!(c.hardware.adc_channels, [2, 3]);
    assert_eq!(c.hardware.enable_gpio, Some(17));
    assert_eq!(c.faults.adc_zero_s, Some(30.0));
    // The twin ignores them: the same profile builds the simulated bench.
    let model = avc_tui::model::build::build_model(&p).unwrap();
    avc_tui::bench::sim::SimBench::from_profile(&model, &p).unwrap();

    let bad = |extra: &str| shaker_with(extra).unwrap_err().to_string();
    // VREF may not exceed VDD.
    let m = bad("[chain.hardware]\nadc_vdd_v = 3.3");
    assert!(m.contains("chain.adc_vref_v"), "{m}");
    // The SPI clock limit follows VDD: 2 MHz passes at 5 V, not at 3.3 V (1.35 MHz there).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/x.toml");
    let fast = shaker_text().replace("spi_clock_hz = 1.35e6", "spi_clock_hz = 2.0e6");
    parse_profile(&fast, &path).unwrap();
    let low = fast.replace("adc_vref_v = 5.0", "adc_vref_v = 3.3");
    let m =
        parse_profile(&low.replacen("[chain.hardware]\n", "[chain.hardware]\nadc_vdd_v = 3.3\n", 1), &path)
            .unwrap_err()
            .to_string();
    assert!(m.contains("chain.spi_clock_hz") && m.contains("1350000"), "{m}");
    let m = bad("[chain.hardware]\nadc_channels = [4, 4]");
    assert!(m.contains("chain.hardware.adc_channels"), "{m}");
    let m = bad("[chain.hardware]\nadc_channels = [0, 8]");
    assert!(m.contains("chain.hardware.adc_channels[1]"), "{m}");
    // 1000 steps need at least 10 ns each: at most 100 kHz; and at least 1 kHz.
    shaker_with("[chain.hardware]\npwm_frequency_hz = 100000.0").unwrap();
    let m = bad("[chain.hardware]\npwm_frequency_hz = 100001.0");
    assert!(m.contains("chain.hardware.pwm_frequency_hz") && m.contains("[1000, 100000] Hz"), "{m}");
    let m = bad("[chain.hardware]\npwm_frequency_hz = 999.0");
    assert!(m.contains("chain.hardware.pwm_frequency_hz"), "{m}");
    let m = bad("[chain.faults]\nstuck_adc_s = 0.0");
    assert!(m.contains("chain.faults.stuck_adc_s"), "{m}");
    let m = bad("[chain.hardware]\nrt_priority = 120");
    assert!(m.contains("chain.hardware.rt_priority"), "{m}");
}

#[test]
fn backend_rpi_off_a_pi_exits_2_naming_the_device() {
    if Path::new("/dev/spidev0.0").exists() {
        eprintln!("this machine has /dev/spidev0.0: the off-Pi refusal cannot be checked here");
        return;
    }
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("out");
    // The terminal UI opens the hardware only past the commissioning gate:
    // at an actuator limit of 35 V no record is needed (tests/commission.rs).
    let low = out_dir.path().join("bench_shaker_35v.toml");
    let shipped =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml"));
    std::fs::write(&low, shipped.unwrap().replace("actuator_limit_v = 350.0", "actuator_limit_v = 35.0"))
        .unwrap();
    for args in [
        vec!["--headless", "--profile", "bench_shaker", "--backend", "rpi", "--out", out.to_str().unwrap()],
        vec!["--profile", low.to_str().unwrap(), "--backend", "rpi"],
    ] {
        let o = std::process::Command::new(BIN)
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env_remove("AVC_PROFILES")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("/dev/spidev0.0"), "{stderr}");
        assert!(stderr.contains("raspi-config") && stderr.contains("`spi` group"), "{stderr}");
        if !Path::new("/sys/class/pwm/pwmchip0").exists() {
            assert!(
                stderr.contains("/sys/class/pwm/pwmchip0") && stderr.contains("dtoverlay=pwm-2chan"),
                "{stderr}"
            );
        }
        assert!(!out.exists(), "nothing written");
    }
    // A profile with another chain is refused before any device is touched.
    let o = std::process::Command::new(BIN)
        .args(["--headless", "--profile", "bench_dspace", "--backend", "rpi"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("AVC_PROFILES")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("kind = \"dspace\""), "{stderr}");
}

#[test]
fn config_errors_name_the_field() {
    let mut p = shaker();
    p.chain = Chain::Ideal(avc_tui::profile::IdealChain { noise: None });
    let e: BenchError = RpiConfig::from_profile(&p).unwrap_err();
    assert!(e.to_string().contains("kind = \"ideal\""), "{e}");
}

/// `--backend rpi` needs EN, the heartbeat and the measured driver table:
/// a profile without them is refused before any device is touched, each
/// missing key named; the shipped bench_shaker has all three.
#[test]
fn the_hardware_bench_requires_en_the_heartbeat_and_the_driver_table() {
    avc_tui::bench::rpi::check_required(&shaker()).unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bare.toml");
    let text = shaker_text();
    let start = text.find("[chain.hardware]\n").unwrap();
    let end = text.find("unpowered_volts").unwrap();
    let end = end + text[end..].find('\n').unwrap();
    let bare = format!("{}{}", &text[..start], &text[end..]);
    let p = parse_profile(&bare, &path).unwrap();
    let m = avc_tui::bench::rpi::check_required(&p).unwrap_err().to_string();
    for key in ["chain.hardware.enable_gpio", "chain.hardware.heartbeat_gpio", "[chain.hardware.driver]"] {
        assert!(m.contains(key), "{key} in {m}");
    }
    // Through open: the same refusal, off a Pi too (no device is looked at first).
    let e = avc_tui::bench::rpi::open(&p).err().unwrap().to_string();
    assert!(e.contains("chain.hardware.heartbeat_gpio"), "{e}");
}
