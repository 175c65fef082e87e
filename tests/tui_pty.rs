//! End to end: the real binary in a pseudo-terminal (portable-pty), its
//! screen read back through a vt100 parser ([`common::Tui`], shared with the
//! fail-safe matrix). Every wait is on screen content or on the process,
//! with a bounded deadline; no fixed sleeps.

mod common;

use std::ffi::OsStr;
use std::path::Path;
use std::time::{Duration, Instant};

use common::{log_lines, readout, Tui, DEADLINE};

/// Kp typed and applied, armed, the sine started: the traces move.
fn arm_and_excite(t: &mut Tui) {
    common::wait_first_statistics(t);
    assert_eq!(readout(&t.screen(), "tipmm", 1), Some(0.0), "at rest before the excitation");
    common::excite_and_arm_at_500(t);
}

/// The one recording in `files`, read as the headless CSV: its header
/// checked, every row as numbers (an empty field is NaN), time increasing.
fn read_recording(files: &[std::path::PathBuf]) -> Vec<Vec<f64>> {
    let csv: Vec<_> = files.iter().filter(|p| p.extension().is_some_and(|x| x == "csv")).collect();
    assert_eq!(csv.len(), 1, "{files:?}");
    let text = std::fs::read_to_string(csv[0]).expect("csv");
    let header: Vec<String> = avc_tui::headless::cases::CSV_COLUMNS.iter().map(|c| c.header()).collect();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(header.join(",").as_str()), "the headless header");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',').map(|f| if f.is_empty() { f64::NAN } else { f.parse().expect("a number") }).collect()
        })
        .collect();
    assert!(rows.iter().all(|r| r.len() == header.len()));
    assert!(rows.windows(2).all(|w| w[1][0] > w[0][0]), "time increases");
    rows
}

#[test]
fn operate_the_shaker_bench_and_quit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let mut t = Tui::start(&log);
    arm_and_excite(&mut t);
    // The tip moves (simulated truth) and the actuators are driven.
    let first = t.wait_for("the tip to move", |s| readout(s, "tipmm", 1).is_some_and(|p| p > 0.05));
    let now0 = readout(&first, "tipmm", 0);
    t.wait_for("the readout to change", |s| readout(s, "tipmm", 0) != now0);
    t.wait_for("an actuator to be driven", |s| readout(s, "a1 V", 1).is_some_and(|p| p > 1.0));
    // Braille dots in the scope: the traces are drawn.
    let s = t.screen();
    assert!(s.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)), "traces drawn:\n{s}");
    // q asks while armed; y quits.
    t.send("q");
    t.wait_text("Quit?");
    t.send("y");
    let status = t.wait_exit(DEADLINE);
    t.drain();
    assert!(status.success(), "exit status {status:?}");
    assert!(t.restored(), "alternate screen left and cursor shown");
    let lines = log_lines(&log);
    assert!(lines.iter().any(|l| l.starts_with("driving: first non-zero command")), "{lines:?}");
    assert!(lines.iter().any(|l| l == "base stopped"), "{lines:?}");
    assert!(lines.iter().any(|l| l.starts_with("make_safe: actuators at 0 V")), "{lines:?}");
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}

#[test]
fn start_a_settling_measurement_record_and_abort() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let mut t = Tui::start_args(&[
        OsStr::new("--profile"),
        OsStr::new("bench_shaker"),
        OsStr::new("--actuator-log"),
        log.as_os_str(),
        OsStr::new("--record-dir"),
        dir.path().as_os_str(),
    ]);
    t.wait_for("the first loop statistics", |s| s.contains("DISARMED") && s.contains("rate 1"));
    // S: the measurement screen, exciting (a whole settling run takes 80 s
    // of real time: its result through the update path is tests/tui_measure.rs).
    t.send("S");
    t.wait_for("the measurement to excite", |s| s.contains("EXCITING") && s.contains("settling Kp 120"));
    t.send("R");
    t.wait_text("REC avc-bench_shaker-");
    t.wait_for("a flushed recording (at least once a second)", |s| {
        s.lines().any(|l| l.contains("REC avc-bench_shaker-") && !l.contains(".csv 0 B"))
    });
    t.send("R");
    t.wait_text("recording stopped");
    t.send("c");
    t.wait_text("ABORTED");
    t.send("q");
    let status = t.wait_exit(DEADLINE);
    t.drain();
    assert!(status.success(), "exit status {status:?}");
    assert!(t.restored());
    let files: Vec<_> =
        std::fs::read_dir(dir.path()).expect("dir").filter_map(|e| e.ok().map(|e| e.path())).collect();
    let rows = read_recording(&files);
    assert!(rows.len() > 100, "{} rows", rows.len());
    // Aborted: no result, so no run log.
    assert!(!std::fs::read_dir(dir.path())
        .expect("dir")
        .any(|e| e.is_ok_and(|e| e.path().extension().is_some_and(|x| x == "jsonl"))));
}

/// Armed and driving, then `how` (a signal name for `kill`, or Ctrl-C as a
/// key in raw mode): the process ends within a second, the terminal is
/// restored and the actuator log shows the bench driven, then made safe.
fn quit_while_armed(how: &str) {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let mut t = Tui::start(&log);
    arm_and_excite(&mut t);
    t.wait_for("an actuator to be driven", |s| readout(s, "a1 V", 1).is_some_and(|p| p > 1.0));
    let pid = t.child.process_id().expect("pid");
    let sent = Instant::now();
    if how == "ctrl-c" {
        t.send("\x03");
    } else {
        let kill = std::process::Command::new("kill")
            .args([format!("-{how}"), pid.to_string()])
            .status()
            .expect("kill");
        assert!(kill.success());
    }
    let _status = t.wait_exit(Duration::from_secs(1));
    assert!(sent.elapsed() < Duration::from_secs(1), "{how}: exited after {:?}", sent.elapsed());
    t.drain();
    assert!(t.restored(), "{how}: terminal restored");
    let lines = log_lines(&log);
    let driving = lines.iter().position(|l| l.starts_with("driving:")).expect("it was driving");
    let safe = lines.iter().rposition(|l| l.starts_with("make_safe: actuators at 0 V")).expect("made safe");
    assert!(safe > driving, "{how}: {lines:?}");
    assert_eq!(
        lines.last().map(String::as_str),
        Some("end: last actuator command [0, 0] V"),
        "{how}: {lines:?}"
    );
}

#[test]
fn sighup_while_armed_makes_the_bench_safe_within_a_second() {
    quit_while_armed("HUP");
}

#[test]
fn sigterm_while_armed_makes_the_bench_safe_within_a_second() {
    quit_while_armed("TERM");
}

#[test]
fn ctrl_c_while_armed_quits_at_once_and_safe() {
    quit_while_armed("ctrl-c");
}

#[test]
fn refusals_exit_2_with_a_message() {
    let bin = env!("CARGO_BIN_EXE_avc-tui");
    let run = |args: &[&str]| {
        std::process::Command::new(bin)
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdin(std::process::Stdio::null())
            .output()
            .expect("run")
    };
    // Not a terminal (stdout is a pipe here).
    let out = run(&["--profile", "bench_shaker"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("use --headless"));
    // Off a Pi the hardware is refused before the terminal is looked at,
    // naming the device it could not open.
    if !std::path::Path::new("/dev/spidev0.0").exists() {
        // At 35 V: past the commissioning gate without a record (tests/commission.rs).
        let dir = tempfile::tempdir().expect("temporary directory");
        let low = dir.path().join("bench_shaker_35v.toml");
        let shipped = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml"),
        );
        let text = shipped
            .expect("bench_shaker.toml")
            .replace("actuator_limit_v = 350.0", "actuator_limit_v = 35.0");
        std::fs::write(&low, text).expect("write profile");
        let out = run(&["--profile", low.to_str().expect("utf-8 path"), "--backend", "rpi"]);
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains("/dev/spidev0.0"));
    }
}

/// bench_shaker with a short settling experiment (4 s of excitation, 6 s of
/// record: about 10 s of real time instead of 80), written to `dir`.
fn short_settling_profile(dir: &Path) -> std::path::PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml");
    let text = std::fs::read_to_string(shipped).expect("bench_shaker.toml");
    let long = "excite_s = 40.0\nrecord_s = 40.0\n";
    assert_eq!(text.matches(long).count(), 1, "the settling experiment's times");
    let path = dir.join("bench_shaker.toml");
    std::fs::write(&path, text.replace(long, "excite_s = 4.0\nrecord_s = 6.0\n")).expect("write profile");
    path
}

/// The settling time of "RESULT: settled in T s at Kp 120" on the screen.
fn shown_settling(screen: &str) -> Option<f64> {
    let line = screen.lines().find(|l| l.contains("RESULT: settled in "))?;
    let rest = line.split("RESULT: settled in ").nth(1)?;
    let (value, tail) = rest.split_once(' ')?;
    tail.starts_with("s at Kp 120").then(|| value.parse().ok()).flatten()
}

#[test]
fn settle_to_a_result_on_screen_while_recording_into_the_record_dir() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let profile = short_settling_profile(dir.path());
    // Created by the program: it does not exist yet.
    let rec = dir.path().join("records/today");
    let mut t = Tui::start_args(&[
        OsStr::new("--profile"),
        profile.as_os_str(),
        OsStr::new("--actuator-log"),
        log.as_os_str(),
        OsStr::new("--record-dir"),
        rec.as_os_str(),
    ]);
    t.wait_for("the first loop statistics", |s| s.contains("DISARMED") && s.contains("rate 1"));
    t.send("R");
    t.wait_for("a flushed recording (at least once a second)", |s| {
        s.lines().any(|l| l.contains("REC avc-bench_shaker-") && !l.contains(".csv 0 B"))
    });
    t.send("S");
    t.wait_for("the measurement to excite", |s| s.contains("EXCITING") && s.contains("settling Kp 120"));
    // The whole measurement: excite, stop, control on, the result on screen.
    // (A screen redrawn part way shows the old line's tail: wait for the whole result.)
    let s = t.wait_for("the settling result", |s| shown_settling(s).is_some());
    let shown = shown_settling(&s).expect("result");
    t.send("R");
    // The header's REC mark goes (state, not the notice "recording stopped":
    // a notice set in the same frame, such as the measurement's own when its
    // end is folded after the key, replaces it before it is drawn).
    t.wait_for("the recording stopped (the header's REC mark gone)", |s| !s.contains(" REC "));
    // Disarmed at the end of the measurement: q quits without asking.
    t.send("q");
    let status = t.wait_exit(DEADLINE);
    t.drain();
    assert!(status.success(), "exit status {status:?}");
    assert!(t.restored());
    let files: Vec<_> = std::fs::read_dir(&rec)
        .expect("record dir created")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    let rows = read_recording(&files);
    // Recorded through the whole measurement (500 frames/s for over 10 s).
    assert!(rows.len() > 2500, "{} rows", rows.len());
    // The run log holds the result shown, with its gain and profile.
    let logs: Vec<_> = files.iter().filter(|p| p.extension().is_some_and(|x| x == "jsonl")).collect();
    assert_eq!(logs.len(), 1, "{files:?}");
    let entries: Vec<serde_json::Value> = std::fs::read_to_string(logs[0])
        .expect("run log")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(entries.len(), 1, "{entries:?}");
    assert_eq!(entries[0]["kind"], "settling");
    assert_eq!(entries[0]["kp"], 120.0);
    assert_eq!(entries[0]["profile"], "bench_shaker");
    let logged = entries[0]["value"].as_f64().expect("a settling time");
    assert!((logged - shown).abs() < 0.0005 + 1e-9, "logged {logged} vs shown {shown}");
    assert!(logged > 0.0 && logged < 6.0, "{logged}");
}

#[test]
fn a_bad_record_dir_or_prediction_exits_2_naming_it_before_the_ui_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a directory").expect("write");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).expect("mkdir");
    for (flag, value, says) in [
        ("--record-dir", &file, "--record-dir"),
        ("--record-dir", &file.join("below"), "cannot create it"),
        ("--prediction", &empty, "not a headless result directory"),
    ] {
        let mut t = Tui::start_args(&[
            OsStr::new("--profile"),
            OsStr::new("bench_shaker"),
            OsStr::new(flag),
            value.as_os_str(),
        ]);
        let status = t.wait_exit(DEADLINE);
        t.drain();
        assert_eq!(status.exit_code(), 2, "{flag} {}: {status:?}", value.display());
        let out = String::from_utf8_lossy(&t.raw).to_string();
        assert!(out.contains(flag) && out.contains(says), "{flag}: {out}");
        assert!(!out.contains("\x1b[?1049h"), "{flag}: refused before the terminal UI started");
    }
    assert_eq!(std::fs::read_to_string(&file).expect("file"), "not a directory", "left as it was");
}
