//! The commissioning walk-through (`avc_tui::commission`) on the simulated
//! twin and on the Raspberry Pi bench over the mocks (the mock ADC answered
//! by the twin, the meter read off the mock PWM), each step's pass and each
//! refusal, and the record's gate for the terminal UI.

// Test helpers: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::SystemTime;

use avc_tui::bench::chain::SignalChain;
use avc_tui::bench::rpi::io::mock::{MockAdc, MockEnablePin, MockPwm};
use avc_tui::bench::rpi::{RpiBench, RpiConfig};
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::{
    ActuatorCommand, BaseMotion, Bench, BenchError, PlantTruth, SensorReading, TickContext,
};
use avc_tui::commission::record::{default_path, GateOk};
use avc_tui::commission::rig::code_of;
use avc_tui::commission::{
    self, damping, gate, limited_profile, rpi_conversion, BackendKind, CommissionError, Meter, MeterRequest,
    MeterWhat, Operator, Options, Readings, Record, Rig, Scripted, Steps,
};
use avc_tui::control::SimClock;
use avc_tui::model::build::build_model;
use avc_tui::model::ModalModel;
use avc_tui::profile::{load_profile, Profile};

fn profile() -> Profile {
    load_profile("profiles/bench_shaker.toml").unwrap()
}

fn twin(p: &Profile, model: &ModalModel) -> SimBench {
    let limited = limited_profile(p, commission::LOW_LIMIT_V);
    let chain = SignalChain::for_profile(&limited.chain, &limited.controller).unwrap();
    SimBench::with_chain(model, chain, p.controller.sample_rate_hz).unwrap()
}

fn rig<B: Bench>(p: &Profile, bench: B) -> Rig<B, SimClock> {
    let limited = limited_profile(p, commission::LOW_LIMIT_V);
    let conv = rpi_conversion(&limited).unwrap();
    Rig::new(bench, SimClock::new(), p.controller.sample_rate_hz, commission::LOW_LIMIT_V, conv).unwrap()
}

/// The twin with its two sensor channels swapped (a swapped MCP3008 input
/// or sensor cable): every reading reversed, the outputs as commanded.
struct SwappedSensors(SimBench);

impl Bench for SwappedSensors {
    fn begin_tick(&mut self, ctx: TickContext) -> Result<(), BenchError> {
        self.0.begin_tick(ctx)
    }
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        let r = self.0.read()?;
        Ok(SensorReading { volts: [r.volts[1], r.volts[0]] })
    }
    fn write(&mut self, command: ActuatorCommand) -> Result<(), BenchError> {
        self.0.write(command)
    }
    fn make_safe(&mut self) -> Result<(), BenchError> {
        self.0.make_safe()
    }
    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        self.0.set_base_motion(motion)
    }
    fn truth(&self) -> Option<PlantTruth> {
        self.0.truth()
    }
    fn describe(&self) -> String {
        "twin with swapped sensor channels".into()
    }
}

fn walk_twin(meter: Meter) -> (Steps, Vec<String>, SimBench) {
    let p = profile();
    let model = build_model(&p).unwrap();
    let mut r = rig(&p, twin(&p, &model));
    let mut op = Scripted::new(meter);
    let steps = commission::walk(&mut r, &model, p.controller.kp, &Options::default(), &mut op).unwrap();
    let lines = op.lines.clone();
    drop(op);
    // The rig is dropped after the walk; the bench is handed back for inspection.
    let bench = std::mem::replace(r.bench_mut(), twin(&p, &model));
    (steps, lines, bench)
}

#[test]
fn every_step_passes_on_the_twin() {
    let (steps, lines, mut bench) = walk_twin(Meter::Twin);
    assert!(steps.passed(), "{:?}\n{}", steps.failure(), lines.join("\n"));
    // 1: the twin has no noise: nothing but code 0 at rest, deadband 0 + 1.
    let rest = steps.rest.unwrap();
    assert_eq!((rest.channels[0].max_code, rest.channels[1].max_code), (0, 0));
    assert_eq!(rest.recommended_deadband_codes, 1);
    // 2: 3.3 V · 106.07 = 350.031 V per unit duty; the steps stop at count 99 of
    // 1000 (99 · 0.350031 = 34.653 V ≤ 35 V): 0, 25, 50, 74, 99 counts.
    let d = steps.driver.unwrap();
    assert_eq!(d.duty, [0.0, 0.025, 0.05, 0.074, 0.099]);
    let table = d.proposed.unwrap();
    for (duty, v) in table.duty.iter().zip(&table.volts) {
        assert!((v - duty * 350.031).abs() < 1e-3, "{v} V at duty {duty}");
    }
    assert_eq!((table.en_low_volts, table.unpowered_volts, table.inverted), (0.0, 0.0, false));
    // 3: the twin is the model: the same sign, the size within the residual
    // motion left under the diode drop (≤ 0.6 V against a peak of about 3 V).
    let s = steps.sign.unwrap();
    for pulse in &s.pulses {
        assert!(pulse.correlation > 0.95 && (0.75..=1.25).contains(&pulse.size_ratio), "{pulse:?}");
        assert!(pulse.measured_nonzero[0] > 0 && pulse.measured_nonzero[1] > 0);
    }
    // 4: open loop, the decay of the profile's ζ₁ = 0.005739 (the model's
    // input, found again from the peaks through the rectifiers within 3 %).
    let g = steps.damping.unwrap();
    let zeta = g.open.damping_ratio.unwrap();
    assert!((zeta / 0.005739 - 1.0).abs() < 0.03, "ζ open {zeta}");
    let up = g.closed.rate_per_s.unwrap() / g.open.rate_per_s.unwrap();
    assert!(up >= damping::RATE_GAIN_PASS, "×{up}");
    // And the walk leaves the twin at 0 V.
    bench.read().unwrap();
    assert_eq!(bench.truth().unwrap().applied_v, [0.0, 0.0]);
}

#[test]
fn a_swapped_sensor_channel_is_refused_at_the_sign_test() {
    let p = profile();
    let model = build_model(&p).unwrap();
    let mut r = rig(&p, SwappedSensors(twin(&p, &model)));
    let mut op = Scripted::new(Meter::Twin);
    let steps = commission::walk(&mut r, &model, p.controller.kp, &Options::default(), &mut op).unwrap();
    let s = steps.sign.as_ref().unwrap();
    assert!(!s.passed && s.wrong_sign, "{}", s.verdict);
    assert!(s.pulses[0].correlation < -0.9, "{:?}", s.pulses[0]);
    assert!(steps.damping.is_none(), "no closed loop after a wrong sign");
    let why = steps.failure().unwrap();
    assert!(why.contains("step 3 sign test") && why.contains("POSITIVE FEEDBACK"), "{why}");
}

#[test]
fn the_damping_check_refuses_a_loop_that_damps_less() {
    // The sign test skipped on purpose: the damping check alone on the
    // reversed loop must see the oscillation grow and stop it.
    let p = profile();
    let model = build_model(&p).unwrap();
    let mut r = rig(&p, SwappedSensors(twin(&p, &model)));
    let g = damping::run(&mut r, &model, &Options::default(), p.controller.kp, 1).unwrap();
    assert!(!g.passed && g.damping_down, "{}", g.verdict);
    assert!(g.verdict.contains("POSITIVE FEEDBACK"), "{}", g.verdict);
    // Every command of the closed loop stayed under the low limit, and it ended at 0 V.
    r.bench_mut().0.read().unwrap();
    assert_eq!(r.bench().truth().unwrap().applied_v, [0.0, 0.0]);
}

fn readings(volts: [Vec<f64>; 2]) -> Meter {
    Meter::Readings(Readings { unpowered_volts: [0.0; 2], en_low_volts: [0.0; 2], driver_volts: volts })
}

#[test]
fn a_table_that_is_not_monotonic_is_refused() {
    let good = vec![0.0, 8.75, 17.5, 25.9, 34.65];
    let bad = vec![0.0, 8.75, 17.5, 15.0, 34.65];
    let (steps, _, _) = walk_twin(readings([good, bad]));
    let d = steps.driver.as_ref().unwrap();
    assert!(!d.passed && d.proposed.is_none(), "{}", d.verdict);
    assert!(
        d.verdict.contains("actuator 1: NOT MONOTONIC: 17.5 V at duty 0.05 then 15 V at duty 0.074"),
        "{}",
        d.verdict
    );
    assert!(steps.sign.is_none());
}

#[test]
fn no_zero_volts_at_the_safe_state_stops_the_table_at_once() {
    // An inverted driver: 350 V at duty 0. The first reading stops the step.
    let (steps, _, mut bench) = walk_twin(readings([vec![350.0; 5], vec![0.0; 5]]));
    let d = steps.driver.as_ref().unwrap();
    assert!(
        !d.passed && d.verdict.contains("STOPPED") && d.verdict.contains("reads 350 V at duty 0"),
        "{}",
        d.verdict
    );
    assert_eq!(d.volts[0].len(), 1, "no step after the first reading");
    bench.read().unwrap();
    assert_eq!(bench.truth().unwrap().applied_v, [0.0, 0.0]);
    // No 0 V anywhere though each step is within the limit (an offset of 5 V).
    let offset: Vec<f64> = [5.0, 13.75, 22.5, 30.9, 39.65].to_vec();
    let (steps, _, _) = walk_twin(readings([vec![0.0, 8.75, 17.5, 25.9, 34.65], offset]));
    let d = steps.driver.unwrap();
    assert!(!d.passed && d.verdict.contains("actuator 1 reads 5 V at duty 0"), "{}", d.verdict);
}

#[test]
fn a_readings_file_names_its_problems() {
    let e =
        Readings::parse("unpowered_volts = [0.0, 0.0]\n", Path::new("meter.toml")).unwrap_err().to_string();
    assert!(e.contains("meter.toml") && e.contains("en_low_volts"), "{e}");
    // Too few readings for the steps.
    let p = profile();
    let model = build_model(&p).unwrap();
    let mut r = rig(&p, twin(&p, &model));
    let mut op = Scripted::new(readings([vec![0.0, 8.75], vec![0.0, 8.75]]));
    let e = commission::walk(&mut r, &model, p.controller.kp, &Options::default(), &mut op).unwrap_err();
    assert!(
        matches!(e, CommissionError::Meter(_)) && e.to_string().contains("driver_volts[0] has 2 readings"),
        "{e}"
    );
}

// ── The Raspberry Pi bench on the mocks ───────────────────────────────────

/// Volts per unit duty of the mock drivers: the profile's 3.3 V · 106.07.
const FULL: f64 = 3.3 * 106.07;

fn duty_of(p: &MockPwm) -> f64 {
    let s = p.state();
    if s.enabled && s.period_ns > 0 {
        s.pulse_width_ns as f64 / s.period_ns as f64
    } else {
        0.0
    }
}

/// The Pi bench on the mocks, its ADC answered by the twin driven with the
/// mock PWM's duties (the twin latches what it is written, so the harness
/// has one period more delay than the hardware: 0.67 ms in a 279 ms period).
fn mock_pi(
    p: &Profile,
    model: &ModalModel,
) -> (RpiBench<MockAdc, MockPwm>, [MockPwm; 2], MockEnablePin, MockAdc) {
    let limited = limited_profile(p, commission::LOW_LIMIT_V);
    let mut config = RpiConfig::from_profile(&limited).unwrap();
    config.rt = None;
    let pwm = [MockPwm::new(0), MockPwm::new(1)];
    let adc = MockAdc::new();
    let mut plant = twin(p, model);
    let conv = rpi_conversion(&limited).unwrap();
    let handles = pwm.clone();
    let mut codes = [0u16; 2];
    adc.state().responder = Some(Box::new(move |_, input| {
        if input == 0 {
            plant
                .write(ActuatorCommand { volts: [duty_of(&handles[0]) * FULL, duty_of(&handles[1]) * FULL] })
                .unwrap();
            let r = plant.read().unwrap();
            codes = r.volts.map(|v| code_of(&conv, v));
        }
        codes[usize::from(input)]
    }));
    let en = MockEnablePin::new();
    let bench = RpiBench::new(adc.clone(), pwm.clone(), Some(Box::new(en.clone())), config).unwrap();
    (bench, pwm, en, adc)
}

/// The operator at the mock bench: the meter shows each mock driver's
/// output, `transfer(duty)` volts.
struct MockMeter {
    pwm: [MockPwm; 2],
    en: MockEnablePin,
    transfer: fn(f64) -> f64,
}

impl Operator for MockMeter {
    fn say(&mut self, _line: &str) {}
    fn confirm(&mut self, _prompt: &str) -> Result<bool, CommissionError> {
        Ok(true)
    }
    fn meter(&mut self, request: &MeterRequest) -> Result<f64, CommissionError> {
        assert!(request.twin_v.is_none(), "the Pi bench has no twin to read");
        assert!(self.en.is_high(), "the drivers are enabled while the walk runs");
        Ok(match request.what {
            MeterWhat::Duty { actuator, .. } => (self.transfer)(duty_of(&self.pwm[actuator])),
            MeterWhat::EnLow { .. } | MeterWhat::Unpowered { .. } => 0.0,
        })
    }
}

fn walk_mock_pi(transfer: fn(f64) -> f64) -> (Steps, [MockPwm; 2], MockEnablePin) {
    walk_mock_pi_with(transfer, |_| {})
}

/// The walk on the mock Pi bench, `adjust` applied to its ADC first.
fn walk_mock_pi_with(
    transfer: fn(f64) -> f64,
    adjust: impl FnOnce(&MockAdc),
) -> (Steps, [MockPwm; 2], MockEnablePin) {
    let p = profile();
    let model = build_model(&p).unwrap();
    let (bench, pwm, en, adc) = mock_pi(&p, &model);
    adjust(&adc);
    let mut r = rig(&p, bench);
    let mut op = MockMeter { pwm: pwm.clone(), en: en.clone(), transfer };
    let steps = commission::walk(&mut r, &model, p.controller.kp, &Options::default(), &mut op).unwrap();
    (steps, pwm, en)
}

#[test]
fn every_step_passes_on_the_pi_bench_on_mocks() {
    let (steps, pwm, en) = walk_mock_pi(|d| d * FULL);
    assert!(steps.passed(), "{:?}", steps.failure());
    let s = steps.sign.unwrap();
    assert!(s.pulses.iter().all(|p| p.correlation > 0.95), "{:?}", s.pulses);
    // The walk ends with both channels at a 0 pulse width and disabled, and
    // the rig, dropped with the bench, has pulled EN low.
    for p in &pwm {
        let st = p.state();
        assert_eq!((st.pulse_width_ns, st.enabled), (0, false));
    }
    assert!(!en.is_high());
}

#[test]
fn an_inverted_driver_on_the_pi_bench_is_stopped_at_duty_zero() {
    // A flyback driver commanded through its feedback node: full output at duty 0.
    let (steps, pwm, _) = walk_mock_pi(|d| (1.0 - d) * FULL);
    let d = steps.driver.unwrap();
    assert!(!d.passed && d.verdict.contains("STOPPED"), "{}", d.verdict);
    assert!(pwm.iter().all(|p| p.state().pulse_width_ns == 0 && !p.state().enabled));
}

#[test]
fn an_open_miso_passes_rest_but_fails_the_sign_test() {
    // All zeros on every input (MISO open, the MCP3008's answer pulled low):
    // at rest that is a quiet link; under the pulses no channel leaves 0.
    let (steps, pwm, _) = walk_mock_pi_with(|d| d * FULL, |adc| adc.state().responder = None);
    assert!(steps.rest.as_ref().unwrap().passed && steps.driver.as_ref().unwrap().passed);
    let s = steps.sign.unwrap();
    assert!(
        !s.passed
            && !s.wrong_sign
            && s.verdict.contains("never left code 0")
            && s.verdict.contains("open MISO"),
        "{}",
        s.verdict
    );
    assert!(
        s.pulses[0].measured_nonzero == [0, 0] && s.pulses[0].predicted_nonzero[0] > 0,
        "{:?}",
        s.pulses[0]
    );
    assert!(steps.damping.is_none());
    assert!(pwm.iter().all(|p| p.state().pulse_width_ns == 0 && !p.state().enabled));
}

#[test]
fn a_bench_error_in_the_middle_ends_the_walk_with_the_outputs_at_zero() {
    // Channel 0's PWM starts failing its writes after 8000 conversions (5.3 s
    // of bench time, in the driver table): the walk ends with the bench's
    // error, and the other channel is at a 0 pulse width and disabled.
    let p = profile();
    let model = build_model(&p).unwrap();
    let (bench, pwm, en, adc) = mock_pi(&p, &model);
    let broken = pwm[0].clone();
    let mut inner = adc.state().responder.take().unwrap();
    adc.state().responder = Some(Box::new(move |k, input| {
        if k == 8000 {
            broken.state().fail = Some("EIO".into());
        }
        inner(k, input)
    }));
    let mut r = rig(&p, bench);
    let mut op = MockMeter { pwm: pwm.clone(), en: en.clone(), transfer: |d| d * FULL };
    let e = commission::walk(&mut r, &model, p.controller.kp, &Options::default(), &mut op).unwrap_err();
    assert!(matches!(e, CommissionError::Bench(_)) && e.to_string().contains("EIO"), "{e}");
    let st = pwm[1].state();
    assert_eq!((st.pulse_width_ns, st.enabled), (0, false));
    drop(st);
    drop(r);
    assert!(!en.is_high(), "EN low once the bench is dropped");
}

// ── The record and the gate ───────────────────────────────────────────────

/// A profile copy in a fresh directory (so that records land there).
fn profile_copy(dir: &Path, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string("profiles/bench_shaker.toml").unwrap();
    let path = dir.join("bench_shaker.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn hardware_record(p: &Profile, path: &Path, steps: Steps) -> Record {
    Record::new(p, path, BackendKind::Rpi, "mock Pi bench".into(), SystemTime::now(), 35.0, steps)
}

/// The observer law acts on a model of the bench: on the hardware it needs
/// a passed commissioning of this very profile even at the low limit that
/// lets P through uncommissioned, and a record of the P profile does not
/// count for it (the law is part of `[controller]`).
#[test]
fn the_observer_law_needs_a_commissioning_record_whatever_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let observer = |t: String| {
        t.replace("sample_rate_hz = 1500.0", "sample_rate_hz = 1500.0\nlaw = \"observer\"")
            .replace("actuator_limit_v = 350.0", "actuator_limit_v = 35.0")
    };
    let path = profile_copy(dir.path(), observer);
    let p = load_profile(path.to_str().unwrap()).unwrap();
    assert_eq!(p.controller.law, avc_tui::profile::ControlLaw::Observer);
    let e = gate(&p, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("arming refused") && e.contains("law = \"observer\""), "{e}");
    assert!(e.contains("no commissioning record at"), "{e}");
    assert!(e.contains("use law = \"p\""), "{e}");
    // The same profile with P at 35 V: no record needed.
    let mut p_law = p.clone();
    p_law.controller.law = avc_tui::profile::ControlLaw::P;
    assert!(matches!(gate(&p_law, &path, None, "x").unwrap(), GateOk::LowLimit { .. }));
    // A passed record of the P profile: the observer's [controller] differs.
    let (steps, _, _) = walk_mock_pi(|d| d * FULL);
    hardware_record(&p_law, &path, steps.clone()).write(&default_path(&path)).unwrap();
    let e = gate(&p, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("does not match the profile: [controller] changed"), "{e}");
    // A passed record of the observer profile itself lets it through.
    hardware_record(&p, &path, steps).write(&default_path(&path)).unwrap();
    assert!(matches!(gate(&p, &path, None, "bench_shaker").unwrap(), GateOk::Commissioned { .. }));
}

#[test]
fn the_gate_needs_a_passed_hardware_record_of_this_very_profile() {
    let dir = tempfile::tempdir().unwrap();
    let path = profile_copy(dir.path(), |t| t);
    let p = load_profile(path.to_str().unwrap()).unwrap();
    let record_path = default_path(&path);
    assert_eq!(record_path, dir.path().join("bench_shaker.commissioning.json"));
    // No record: refused, naming the record expected and the command to make it.
    let e = gate(&p, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("arming refused") && e.contains("actuator_limit_v = 350 V"), "{e}");
    assert!(e.contains(&format!("no commissioning record at {}", record_path.display())), "{e}");
    assert!(e.contains("`avc-tui commission --profile bench_shaker --backend rpi`"), "{e}");
    // At 35 V or less no record is needed.
    let mut low = p.clone();
    low.controller.actuator_limit_v = 35.0;
    assert!(matches!(gate(&low, &path, None, "x").unwrap(), GateOk::LowLimit { .. }));

    // A passed record of the Pi bench on the mocks.
    let (steps, _, _) = walk_mock_pi(|d| d * FULL);
    let record = hardware_record(&p, &path, steps.clone());
    record.write(&record_path).unwrap();
    match gate(&p, &path, None, "bench_shaker").unwrap() {
        GateOk::Commissioned { record, .. } => assert_eq!(record, record_path),
        other => panic!("{other:?}"),
    }
    // The profile edited afterwards: the gain, then the driver gain.
    let kp =
        load_profile(profile_copy(dir.path(), |t| t.replace("kp = 120.0", "kp = 130.0")).to_str().unwrap())
            .unwrap();
    let e = gate(&kp, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("does not match the profile: [controller] changed"), "{e}");
    let gain = load_profile(
        profile_copy(dir.path(), |t| {
            t.replace("driver_gain_v_per_v = 106.07", "driver_gain_v_per_v = 110.0")
        })
        .to_str()
        .unwrap(),
    )
    .unwrap();
    let e = gate(&gain, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("[chain] (with [chain.hardware] and [chain.faults]) changed"), "{e}");
    // A comment or the plan changed: still the same bench.
    let plan = load_profile(
        profile_copy(dir.path(), |t| {
            format!("# a note\n{}", t.replace("kp = [0.0, 60.0", "kp = [0.0, 61.0"))
        })
        .to_str()
        .unwrap(),
    )
    .unwrap();
    assert!(gate(&plan, &path, None, "bench_shaker").is_ok());

    // A rehearsal on the twin does not unlock the hardware, nor does a failed record.
    let sim = Record { backend: BackendKind::Sim, ..record.clone() };
    sim.write(&record_path).unwrap();
    let e = gate(&p, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("rehearsal on the simulated twin"), "{e}");
    let failed = hardware_record(&p, &path, Steps { damping: None, ..steps });
    failed.write(&record_path).unwrap();
    let e = gate(&p, &path, None, "bench_shaker").unwrap_err().0;
    assert!(e.contains("did not pass (not every step ran)"), "{e}");

    // --commissioning FILE: the gate reads that file and names it in the command.
    let elsewhere = dir.path().join("elsewhere.json");
    let e = gate(&p, &path, Some(&elsewhere), "bench_shaker").unwrap_err().0;
    assert!(e.contains(&format!("--commissioning {}", elsewhere.display())), "{e}");
}

#[test]
fn a_record_never_replaces_a_file_it_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let path = profile_copy(dir.path(), |t| t);
    let p = load_profile(path.to_str().unwrap()).unwrap();
    let mine = dir.path().join("notes.json");
    std::fs::write(&mine, "{\"mine\": true}\n").unwrap();
    let record = hardware_record(&p, &path, Steps::default());
    let e = record.write(&mine).unwrap_err().to_string();
    assert!(e.contains("not written by avc-tui"), "{e}");
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "{\"mine\": true}\n");
    // And the gate does not take it for a record.
    let mut high = p.clone();
    high.controller.actuator_limit_v = 100.0;
    let e = gate(&high, &path, Some(&mine), "bench_shaker").unwrap_err().0;
    assert!(e.contains("is not a commissioning record"), "{e}");
    // An earlier record is replaced.
    let out = dir.path().join("r.json");
    record.write(&out).unwrap();
    record.write(&out).unwrap();
    let back: Record = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(back, record);
}

// ── Through the binary ────────────────────────────────────────────────────

fn commission_cmd(args: &[&str], dir: &Path) -> (Option<i32>, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .arg("commission")
        .args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_command_rehearses_on_the_twin_and_refuses_what_it_must() {
    let dir = tempfile::tempdir().unwrap();
    let path = profile_copy(dir.path(), |t| t);
    let profile = path.to_str().unwrap();
    let record = default_path(&path);
    // The rehearsal: every step on the twin, its own output as the meter.
    let (code, out, err) = commission_cmd(&["--profile", profile], dir.path());
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(out.contains("damping check PASS") && out.contains("[chain.hardware.driver]"), "{out}");
    assert!(out.contains(&format!("Commissioning record written: {}", record.display())), "{out}");
    assert!(out.contains("does not unlock the hardware"), "{out}");
    let r: Record = serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    assert!(r.passed && r.backend == BackendKind::Sim, "{r:?}");

    // Readings typed beforehand, one of them falling: exit 1, the record says so.
    let meter = dir.path().join("meter.toml");
    std::fs::write(
        &meter,
        "unpowered_volts = [0.0, 0.0]\nen_low_volts = [0.0, 0.0]\n\
         driver_volts = [[0.0, 8.7, 17.5, 16.0, 34.6], [0.0, 8.7, 17.5, 25.9, 34.6]]\n",
    )
    .unwrap();
    let (code, out, err) =
        commission_cmd(&["--profile", profile, "--readings", meter.to_str().unwrap()], dir.path());
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert!(
        err.contains("commissioning FAILED at step 2 driver table") && err.contains("NOT MONOTONIC"),
        "{err}"
    );
    let r: Record = serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    assert!(!r.passed && r.steps.sign.is_none());

    // A readings file with a missing field: exit 2 naming the file.
    std::fs::write(&meter, "unpowered_volts = [0.0, 0.0]\n").unwrap();
    let (code, _, err) =
        commission_cmd(&["--profile", profile, "--readings", meter.to_str().unwrap()], dir.path());
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("meter.toml") && err.contains("en_low_volts"), "{err}");

    // A record path holding someone else's file: exit 2 before the bench is touched, the file kept.
    let theirs = dir.path().join("theirs.json");
    std::fs::write(&theirs, "{}\n").unwrap();
    let (code, out, err) =
        commission_cmd(&["--profile", profile, "--commissioning", theirs.to_str().unwrap()], dir.path());
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("not a commissioning record written by avc-tui") && !out.contains("Step 1"),
        "{out}\n{err}"
    );
    assert_eq!(std::fs::read_to_string(&theirs).unwrap(), "{}\n");

    // The hardware off a Pi: the backend's own message, nothing written.
    if !Path::new("/dev/spidev0.0").exists() {
        let elsewhere = dir.path().join("rpi.json");
        let (code, _, err) = commission_cmd(
            &["--profile", profile, "--backend", "rpi", "--commissioning", elsewhere.to_str().unwrap()],
            dir.path(),
        );
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("--backend rpi") && err.contains("/dev/spidev0.0"), "{err}");
        assert!(!elsewhere.exists());
    }
}
