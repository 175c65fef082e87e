//! `avc-tui replay` through the binary, on every trace of issue 19: a frozen
//! channel, a channel that never returns to zero, stalls on every other
//! tick, all zeros (an open MISO), a dead liveness channel, a growing
//! oscillation (the twin with its actuator channels swapped), one LSB of
//! noise at rest with and without a deadband. Each is caught within its
//! stated bound (docs/raspberry-pi.md, "Faults"), with EN low and both
//! duties 0 from that tick on; nothing is caught on normal sessions of the
//! twin (a controlled decay, the shaker's steady forced response at the
//! paper's gains). Plus the input errors and the output rules.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use avc_tui::bench::chain::{RpiConversion, SplitMix64};
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::{
    ActuatorCommand, BaseMotion, Bench, BenchError, PlantTruth, SensorReading, TickContext,
};
use avc_tui::control::{ControlLoop, Controller, SimClock};
use avc_tui::excitation::sine::Sine;
use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, Chain};

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");
const RATE: f64 = 1500.0;
/// bench_shaker's first mode: T1 = 0.2786 s.
const F1: f64 = 3.59;
const PERIOD: f64 = 1.0 / RATE;
/// bench_shaker's base amplitude (fitted: ±8 V at resonance without control).
const BASE_M: f64 = 7.0223e-5;

fn t1() -> f64 {
    1.0 / F1
}

fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml")
}

/// bench_shaker with `kp` and `deadband_codes` changed, written into `dir`.
fn profile_with(dir: &Path, kp: f64, deadband: u16) -> PathBuf {
    let text = std::fs::read_to_string(shipped()).unwrap();
    let text = text.replacen("kp = 120.0\n", &format!("kp = {kp:?}\n"), 1);
    let text =
        text.replacen("pwm_steps = 1000\n", &format!("pwm_steps = 1000\ndeadband_codes = {deadband}\n"), 1);
    let path = dir.join(format!("shaker_kp{kp}_db{deadband}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// One recorded row: codes, liveness (None: column left at the profile's), missed slots.
#[derive(Clone, Copy)]
struct Row {
    t: f64,
    codes: [u16; 2],
    liveness: Option<u16>,
    missed: u64,
}

fn rows_of(codes: impl Fn(u64) -> [u16; 2], n: u64) -> Vec<Row> {
    (0..n).map(|k| Row { t: k as f64 * PERIOD, codes: codes(k), liveness: None, missed: 0 }).collect()
}

fn write_rows(dir: &Path, name: &str, rows: &[Row]) -> PathBuf {
    use std::fmt::Write;
    let mut s = String::from("time_s,code0,code1,liveness,missed_slots\n");
    for r in rows {
        let _ =
            writeln!(s, "{},{},{},{},{}", r.t, r.codes[0], r.codes[1], r.liveness.unwrap_or(512), r.missed);
    }
    let path = dir.join(name);
    std::fs::write(&path, s).unwrap();
    path
}

struct LogRow {
    t: f64,
    duty: [f64; 2],
    enable: bool,
    fault: String,
}

struct Replayed {
    summary: serde_json::Value,
    log: Vec<LogRow>,
}

fn replay(profile: &Path, adc: &Path, out: &Path) -> Replayed {
    let o = Command::new(BIN)
        .args(["replay", "--json", "--profile"])
        .arg(profile)
        .arg("--adc")
        .arg(adc)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{:?}: {}", o.status, String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let text = std::fs::read_to_string(out).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("# written by avc-tui"));
    assert_eq!(lines.next(), Some("time_s,duty0,duty1,enable,fault"));
    let log = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            LogRow {
                t: f[0].parse().unwrap(),
                duty: [f[1].parse().unwrap(), f[2].parse().unwrap()],
                enable: f[3] == "1",
                fault: f[4].to_string(),
            }
        })
        .collect();
    Replayed { summary: v["summary"].clone(), log }
}

impl Replayed {
    /// Caught as `kind` at most `bound_s` after `event_s`; from that tick on EN
    /// low and both duties 0, and the controller had been driving before.
    fn assert_caught(&self, kind: &str, event_s: f64, bound_s: f64) -> f64 {
        let f = &self.summary["first_fault"];
        assert_eq!(f["kind"], kind, "{}", self.summary);
        let at = f["time_s"].as_f64().unwrap();
        assert!(
            at >= event_s - 1e-9 && at <= event_s + bound_s + 1e-9,
            "{kind} at {at} s, event at {event_s} s, bound {bound_s} s"
        );
        assert!(
            self.log.iter().take_while(|r| r.t < event_s).any(|r| r.duty.iter().any(|&d| d > 0.0))
                || event_s == 0.0
        );
        for r in &self.log {
            if r.t >= at - 1e-12 {
                assert!(
                    !r.enable && r.duty == [0.0, 0.0] && r.fault == kind,
                    "at {} s: {:?} {} {}",
                    r.t,
                    r.duty,
                    r.enable,
                    r.fault
                );
            } else {
                assert!(r.enable && r.fault.is_empty(), "before the fault, at {} s", r.t);
            }
        }
        at - event_s
    }

    fn assert_clean(&self, what: &str) {
        assert!(self.summary["first_fault"].is_null(), "{what}: {}", self.summary);
        assert!(self.log.iter().all(|r| r.enable && r.fault.is_empty()), "{what}");
    }
}

/// A live 3.59 Hz sensor signal of `amplitude` volts through the chain.
fn live(amplitude: f64) -> impl Fn(u64) -> [u16; 2] {
    let c = RpiConversion::new(&avc_tui::profile::RpiChain::paper()).unwrap();
    move |k| {
        let v = amplitude * (std::f64::consts::TAU * F1 * k as f64 * PERIOD).sin();
        [c.code_for(v), c.code_for(-v)]
    }
}

const LIVE_TICKS: u64 = 1500;

#[test]
fn a_frozen_channel_is_caught_within_t1_over_4() {
    let dir = tempfile::tempdir().unwrap();
    let l = live(3.0);
    // Channel 0 frozen at 300 from 1 s on while channel 1 flickers 0/1.
    let rows = rows_of(|k| if k < LIVE_TICKS { l(k) } else { [300, (k % 2) as u16] }, 3000);
    let r = replay(&shipped(), &write_rows(dir.path(), "frozen.csv", &rows), &dir.path().join("log.csv"));
    // 105 periods frozen (T1/4 = 69.6 ms): the 106th equal sample.
    let late = r.assert_caught("frozen", 1.0, t1() / 4.0 + PERIOD);
    assert!((late - 105.0 * PERIOD).abs() < 1e-9, "{late}");
}

#[test]
fn a_channel_that_never_returns_to_zero_is_caught_within_t1() {
    let dir = tempfile::tempdir().unwrap();
    let l = live(3.0);
    let rows = rows_of(|k| if k < LIVE_TICKS { l(k) } else { [0, 5 + (k % 3) as u16] }, 3000);
    let r = replay(&shipped(), &write_rows(dir.path(), "never.csv", &rows), &dir.path().join("log.csv"));
    r.assert_caught("never_zero", 1.0, t1() + PERIOD);
}

#[test]
fn stalls_on_every_other_tick_are_caught_within_15_ms() {
    let dir = tempfile::tempdir().unwrap();
    let l = live(3.0);
    // From 1 s on, 10 slots missed before every other row: never more than 10 in a row.
    let mut rows = Vec::new();
    let mut slot = 0u64;
    for k in 0..3000u64 {
        let missed = if k >= LIVE_TICKS && k % 2 == 0 { 10 } else { 0 };
        slot += missed;
        rows.push(Row { t: slot as f64 * PERIOD, codes: l(slot), liveness: None, missed });
        slot += 1;
    }
    let event = LIVE_TICKS as f64 * PERIOD;
    let r = replay(&shipped(), &write_rows(dir.path(), "stalls.csv", &rows), &dir.path().join("log.csv"));
    // The third stall: 10 + 1 + 10 + 1 + 10 slots after the live second, 20 of
    // them missed among 23 (15 of 150 allowed) = 30.7 ms of recorded time.
    r.assert_caught("miss_ratio", event, 0.035);
}

#[test]
fn all_zeros_and_a_dead_liveness_channel_are_caught_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let l = live(3.0);
    // An open MISO: every input reads 0, the liveness one included.
    let mut rows = rows_of(&l, 3000);
    for r in &mut rows[LIVE_TICKS as usize..] {
        r.codes = [0, 0];
        r.liveness = Some(0);
    }
    let r = replay(&shipped(), &write_rows(dir.path(), "zeros.csv", &rows), &dir.path().join("log.csv"));
    assert_eq!(r.assert_caught("liveness", 1.0, 0.0), 0.0);
    // Live sensors, the liveness divider drifting out of 512 ± 16.
    let mut rows = rows_of(&l, 3000);
    for r in &mut rows[LIVE_TICKS as usize..] {
        r.liveness = Some(480);
    }
    let r = replay(&shipped(), &write_rows(dir.path(), "dead.csv", &rows), &dir.path().join("log2.csv"));
    assert_eq!(r.assert_caught("liveness", 1.0, 0.0), 0.0);
}

/// Codes 0/1 at random on both channels (p = 1/2): one LSB of noise at rest.
fn rest_noise(n: u64) -> Vec<Row> {
    let mut rng = SplitMix64::new(19);
    let codes: Vec<[u16; 2]> = (0..n)
        .map(|_| {
            let r = rng.next_u64();
            [(r & 1) as u16, ((r >> 1) & 1) as u16]
        })
        .collect();
    rows_of(|k| codes[k as usize], n)
}

#[test]
fn one_lsb_of_noise_at_rest_is_caught_without_a_deadband_and_drives_nothing_with_one() {
    let dir = tempfile::tempdir().unwrap();
    let adc = write_rows(dir.path(), "noise.csv", &rest_noise(6000));
    // Deadband 0: every code 1 fires Kp·0.6098 V = 73.2 V (duty 0.209) until the
    // rest-noise test fires: a quarter of T1 in code 1, ≈ 0.14 s in.
    let r = replay(&profile_with(dir.path(), 120.0, 0), &adc, &dir.path().join("log0.csv"));
    assert!((r.summary["max_duty"].as_f64().unwrap() - 0.209).abs() < 1e-12, "{}", r.summary);
    let late = r.assert_caught("rest_noise", 0.0, t1());
    assert!(late > 0.05, "{late}");
    // Deadband 1 and 2: codes 0 and 1 read 0 V; 4 s of noise, nothing driven, nothing fires.
    for deadband in [1, 2] {
        let r = replay(
            &profile_with(dir.path(), 120.0, deadband),
            &adc,
            &dir.path().join(format!("log{deadband}.csv")),
        );
        r.assert_clean("deadband");
        assert_eq!(r.summary["max_duty"].as_f64(), Some(0.0));
        assert!(r.log.iter().all(|t| t.duty == [0.0, 0.0]));
    }
}

/// The twin, with its actuator channels swapped when `.1` (positive feedback).
struct Swapped(SimBench, bool);

impl Bench for Swapped {
    fn begin_tick(&mut self, ctx: TickContext) -> Result<(), BenchError> {
        self.0.begin_tick(ctx)
    }
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        self.0.read()
    }
    fn write(&mut self, c: ActuatorCommand) -> Result<(), BenchError> {
        let volts = if self.1 { [c.volts[1], c.volts[0]] } else { c.volts };
        self.0.write(ActuatorCommand { volts })
    }
    fn make_safe(&mut self) -> Result<(), BenchError> {
        self.0.make_safe()
    }
    fn set_base_motion(&mut self, m: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        self.0.set_base_motion(m)
    }
    fn truth(&self) -> Option<PlantTruth> {
        self.0.truth()
    }
    fn describe(&self) -> String {
        "swapped".into()
    }
}

/// The twin's codes: `excite_s` of the shaker at f1 disarmed (or armed from the
/// start with `armed_forced`), then, for a decay, the base stopped and the loop
/// armed; `record_s` of codes from the arming on.
fn twin_codes(kp: f64, swapped: bool, excite_s: f64, armed_forced: bool, record_s: f64) -> Vec<Row> {
    let p = load_profile("bench_shaker").unwrap();
    let Chain::Rpi(chain) = &p.chain else { panic!("rpi chain") };
    let conv = RpiConversion::new(chain).unwrap();
    let model = build_model(&p).unwrap();
    let sim = SimBench::from_profile(&model, &p).unwrap();
    let mut lp =
        ControlLoop::new(Swapped(sim, swapped), SimClock::new(), Controller::new(kp, 350.0).unwrap(), RATE)
            .unwrap();
    lp.bench_mut().set_base_motion(Some(Box::new(Sine::new(F1, BASE_M).unwrap()))).unwrap();
    let mut rows = Vec::new();
    let mut record = |f: &avc_tui::control::Frame, t0: f64| {
        let v = f.truth.unwrap().sensor_v;
        rows.push(Row {
            t: f.time_s - t0,
            codes: [conv.code_for(v), conv.code_for(-v)],
            liveness: None,
            missed: 0,
        });
    };
    if armed_forced {
        lp.controller_mut().arm();
        lp.run_for(record_s, &mut |f| record(f, 0.0)).unwrap();
    } else {
        lp.run_for(excite_s, &mut |_| {}).unwrap();
        lp.bench_mut().set_base_motion(None).unwrap();
        lp.controller_mut().arm();
        let t0 = lp.time_s() + PERIOD;
        lp.run_for(record_s, &mut |f| record(f, t0)).unwrap();
    }
    rows
}

#[test]
fn a_swapped_sign_on_the_twin_is_caught_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    // A small oscillation (2 s of the shaker: about 2 V), then armed with the
    // actuators swapped. At Kp 20 the lobes grow by a quarter every half period
    // (codes 140, 179, 221, 271, 329, 398, …): the growth trip, six lobes after
    // arming (the sixth ends 0.88 s in).
    let rows = twin_codes(20.0, true, 2.0, false, 4.0);
    let adc = write_rows(dir.path(), "swapped20.csv", &rows);
    let r = replay(&profile_with(dir.path(), 20.0, 0), &adc, &dir.path().join("log20.csv"));
    let late = r.assert_caught("growth", 0.0, 1.0);
    assert!(late > 2.5 * t1(), "six lobes: {late}");
    // At Kp 120 a lobe grows fourfold every half period (125, 525, 1021 codes):
    // the converter clips before six lobes, and the full-scale test (T1/4 at
    // 1023) catches it, 0.61 s after arming.
    let rows = twin_codes(120.0, true, 2.0, false, 4.0);
    let adc = write_rows(dir.path(), "swapped120.csv", &rows);
    let r = replay(&shipped(), &adc, &dir.path().join("log120.csv"));
    r.assert_caught("full_scale", 0.0, 1.0);
}

#[test]
fn normal_sessions_of_the_twin_are_not_caught() {
    let dir = tempfile::tempdir().unwrap();
    // A controlled decay from the ±8 V of resonance at Kp 120.
    let rows = twin_codes(120.0, false, 25.0, false, 8.0);
    assert!(rows.iter().any(|r| r.codes[0] > 600), "the decay starts near 8 V");
    let r = replay(&shipped(), &write_rows(dir.path(), "decay.csv", &rows), &dir.path().join("decay.log"));
    r.assert_clean("controlled decay at Kp 120");
    assert!(r.summary["max_duty"].as_f64().unwrap() > 0.9);
    // The shaker's forced response, armed from rest at the paper's gains (Fig 7).
    for kp in [120.0, 1040.0, 3040.0] {
        let rows = twin_codes(kp, false, 0.0, true, 15.0);
        let adc = write_rows(dir.path(), &format!("forced{kp}.csv"), &rows);
        let r = replay(&profile_with(dir.path(), kp, 0), &adc, &dir.path().join(format!("forced{kp}.log")));
        r.assert_clean(&format!("forced response at Kp {kp}"));
        assert!(r.summary["max_duty"].as_f64().unwrap() > 0.0, "Kp {kp} drove");
    }
}

fn run(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).output().unwrap()
}

#[test]
fn bad_input_and_outputs_that_are_not_ours_are_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).display().to_string();
    let shaker = shipped().display().to_string();
    std::fs::write(d("bad.csv"), "time_s,code0,code1\n0.0,1,2\n0.000667,2000,0\n").unwrap();
    let o = run(&["replay", "--profile", &shaker, "--adc", &d("bad.csv"), "--out", &d("log.csv")]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.csv:3: column 2 (code0)") && e.contains("0 to 1023"), "{e}");
    assert!(!Path::new(&d("log.csv")).exists(), "nothing written");
    // A user's file at --out is left alone.
    std::fs::write(d("good.csv"), "time_s,code0,code1\n0.0,0,0\n0.000666667,0,0\n").unwrap();
    std::fs::write(d("mine.csv"), "my notes\n").unwrap();
    let o = run(&["replay", "--profile", &shaker, "--adc", &d("good.csv"), "--out", &d("mine.csv")]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(d("mine.csv")).unwrap(), "my notes\n");
    // The recording itself as --out.
    let o = run(&["replay", "--profile", &shaker, "--adc", &d("good.csv"), "--out", &d("good.csv")]);
    assert_eq!(o.status.code(), Some(2));
    // An earlier log of ours is replaced.
    let o = run(&["replay", "--profile", &shaker, "--adc", &d("good.csv"), "--out", &d("log.csv")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["replay", "--profile", &shaker, "--adc", &d("good.csv"), "--out", &d("log.csv")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A FIFO or a device is refused before it is opened (opening a FIFO would block).
    let o = run(&["replay", "--profile", &shaker, "--adc", "/dev/zero", "--out", &d("log.csv")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("must be a regular file"));
    let fifo = d("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let o = run(&["replay", "--profile", &shaker, "--adc", &fifo, "--out", &d("log.csv")]);
    assert_eq!(o.status.code(), Some(2));
    // A recording at another rate than the profile's loop.
    std::fs::write(d("slow.csv"), "time_s,code0,code1\n0.0,0,0\n0.001,0,0\n0.002,0,0\n").unwrap();
    let o = run(&["replay", "--profile", &shaker, "--adc", &d("slow.csv"), "--out", &d("log.csv")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("1500 Hz"));
    // A profile without the liveness input: the field is named.
    let text = std::fs::read_to_string(shipped()).unwrap();
    let cut = text.find("[chain.hardware.liveness]").unwrap();
    let end = cut + text[cut..].find("tolerance_codes = 16\n").unwrap() + "tolerance_codes = 16\n".len();
    std::fs::write(d("nolive.toml"), format!("{}{}", &text[..cut], &text[end..])).unwrap();
    let o =
        run(&["replay", "--profile", &d("nolive.toml"), "--adc", &d("good.csv"), "--out", &d("log3.csv")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("chain.hardware.liveness"));
}

/// `profiles/data/shaker_decay_codes.csv`, the recording the README replays:
/// the twin's controlled decay at Kp 120 from the ±8 V of resonance, 1.5 s of
/// codes. Regenerate with `AVC_REGENERATE=1 cargo test --test replay shipped`.
#[test]
fn the_shipped_recording_is_the_twins_decay_and_replays_clean() {
    use std::fmt::Write;
    let rows = twin_codes(120.0, false, 25.0, false, 1.5);
    let mut text = String::from(
        "# bench_shaker's twin: 25 s of the shaker at 3.59 Hz, base stopped, armed at Kp 120; 1.5 s of codes \
         (tests/replay.rs)\ntime_s,code0,code1\n",
    );
    for r in &rows {
        let _ = writeln!(text, "{:.6},{},{}", r.t, r.codes[0], r.codes[1]);
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/data/shaker_decay_codes.csv");
    if std::env::var_os("AVC_REGENERATE").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text, "regenerate the shipped recording");
    let dir = tempfile::tempdir().unwrap();
    let r = replay(&shipped(), &path, &dir.path().join("log.csv"));
    r.assert_clean("the shipped recording");
    assert_eq!(r.summary["ticks"], 2250);
}
