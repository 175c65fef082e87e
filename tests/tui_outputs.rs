//! The terminal UI's files go through the output layer (issue 21): the
//! record directory (`--record-dir`, or the state directory) and
//! `--actuator-log` are checked before the hardware is touched or the
//! terminal looked at (exit 2 naming the flag), the log is never an input
//! nor the record directory, never over any file, and neither is made until
//! every other check has passed: a refused start leaves nothing.

mod common;

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

use common::{Tui, DEADLINE};

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");

/// `avc-tui --profile PROFILE ARGS` without a terminal: exit 2, and the
/// message (stderr) holds every one of `says`.
fn refused(profile: &Path, args: &[&OsStr], says: &[&str]) {
    let o = Command::new(BIN)
        .arg("--profile")
        .arg(profile)
        .args(args)
        .env("XDG_STATE_HOME", Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-state"))
        .output()
        .expect("run avc-tui");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "{args:?}: expected {s:?} in {err}");
    }
    assert!(!err.contains("not a terminal"), "{args:?}: refused before the terminal is looked at: {err}");
}

fn shipped(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles").join(name)
}

#[test]
fn record_dir_and_actuator_log_are_checked_before_the_terminal() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let file = d.join("a-file");
    std::fs::write(&file, "the user's").expect("write");
    let profile = d.join("shaker.toml");
    std::fs::copy(shipped("bench_shaker.toml"), &profile).expect("copy");
    let long = d.join("n".repeat(300));
    let same = d.join("new/same");
    let p = |x: &Path| x.as_os_str().to_owned();
    let cases: Vec<(Vec<std::ffi::OsString>, Vec<&str>)> = vec![
        (vec!["--record-dir".into(), p(&file)], vec!["--record-dir", "not a directory"]),
        (vec!["--record-dir".into(), p(&file.join("below"))], vec!["--record-dir", "cannot create it"]),
        (
            vec!["--record-dir".into(), "/proc/avc-tui-x".into()],
            vec!["--record-dir", "no file can be created"],
        ),
        (vec!["--actuator-log".into(), p(&file)], vec!["--actuator-log", "only ever created new"]),
        (vec!["--actuator-log".into(), p(&profile)], vec!["--actuator-log is the --profile file itself"]),
        (vec!["--actuator-log".into(), p(&long)], vec!["--actuator-log", "300 bytes long"]),
        (
            vec!["--actuator-log".into(), "/proc/avc-tui-x/log".into()],
            vec!["--actuator-log", "no file can be created"],
        ),
        (
            vec!["--actuator-log".into(), p(&same), "--record-dir".into(), p(&same)],
            vec!["--record-dir and --actuator-log name the same path"],
        ),
    ];
    for (args, says) in &cases {
        let args: Vec<&OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        refused(&profile, &args, says);
    }
    assert_eq!(std::fs::read_to_string(&file).expect("file"), "the user's", "left as it was");
    assert!(!d.join("new").exists(), "nothing made for a refused start");
}

#[test]
fn an_actuator_log_that_is_a_recording_of_the_profile_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let profile = dir.path().join("helix.toml");
    let text = std::fs::read_to_string(shipped("kuka_helix.toml")).expect("profile");
    std::fs::write(&profile, text.replace("data/helix_joints.csv", "rec.csv")).expect("write");
    let rec = dir.path().join("rec.csv");
    std::fs::copy(shipped("data/helix_joints.csv"), &rec).expect("copy");
    let before = std::fs::read(&rec).expect("read");
    refused(
        &profile,
        &[OsStr::new("--actuator-log"), rec.as_os_str()],
        &["--actuator-log is the recording file itself"],
    );
    assert_eq!(std::fs::read(&rec).expect("read"), before, "the recording left as it was");
}

/// A start refused after the output checks (here a bad `--prediction`, in
/// a terminal) makes neither the record directory nor the log.
#[test]
fn a_start_refused_after_the_checks_leaves_no_record_dir_and_no_log() {
    let dir = tempfile::tempdir().expect("tempdir");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).expect("mkdir");
    let made = dir.path().join("new");
    let (rec, log) = (made.join("rec"), made.join("logs/actuators.log"));
    let mut t = Tui::start_args(&[
        OsStr::new("--profile"),
        OsStr::new("bench_shaker"),
        OsStr::new("--record-dir"),
        rec.as_os_str(),
        OsStr::new("--actuator-log"),
        log.as_os_str(),
        OsStr::new("--prediction"),
        empty.as_os_str(),
    ]);
    let status = t.wait_exit(DEADLINE);
    t.drain();
    let out = String::from_utf8_lossy(&t.raw).to_string();
    assert_eq!(status.exit_code(), 2, "{out}");
    assert!(out.contains("--prediction"), "{out}");
    assert!(!made.exists(), "nothing made: {:?}", std::fs::read_dir(dir.path()).map(|r| r.count()));
}

/// Once the UI runs, the record directory and the log's missing parents
/// are made (as for `--out`), and the log is the run's.
#[test]
fn the_record_dir_and_the_log_are_made_with_their_parents_when_the_ui_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, log) = (dir.path().join("a/b/rec"), dir.path().join("c/d/actuators.log"));
    let mut t = Tui::start_args(&[
        OsStr::new("--profile"),
        OsStr::new("bench_shaker"),
        OsStr::new("--record-dir"),
        rec.as_os_str(),
        OsStr::new("--actuator-log"),
        log.as_os_str(),
    ]);
    common::wait_first_statistics(&mut t);
    t.send("q");
    let status = t.wait_exit(DEADLINE);
    t.drain();
    assert!(status.success(), "{status:?}: {}", String::from_utf8_lossy(&t.raw));
    assert!(rec.is_dir(), "the record directory made");
    let lines = common::log_lines(&log);
    assert!(lines.first().is_some_and(|l| l.starts_with("start: ")), "{lines:?}");
    assert_eq!(lines.last().map(String::as_str), Some("end: last actuator command [0, 0] V"), "{lines:?}");
}
