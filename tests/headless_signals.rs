//! SIGINT, SIGTERM and SIGHUP stop a headless run cleanly (README "Exit
//! status"): the status is 130, 143 or 129, the earlier result in `--out` is
//! intact byte for byte, and nothing of the interrupted run is left.
//!
//! The moments are file-system events, polled with a bounded loop: the run's
//! temporary directory appearing (right after start: the handlers are
//! installed before it is made, the first case is just starting) and a time
//! series in it having grown past 64 kB (mid-run, cases running). The long
//! run is the shipped bench_shaker plan on one worker: over ten seconds of
//! CPU unoptimised (over a second optimised), against the microseconds a
//! signal takes to arrive and the 256 ticks a case runs before it looks.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "support/quick_profile.rs"]
mod quick_profile;
use quick_profile::{quick_profile, shipped};

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");
const MARKER: &str = ".avc-tui-result";

fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    for e in fs::read_dir(dir).expect("read dir") {
        let path = e.expect("entry").path();
        if path.is_dir() {
            for (k, v) in snapshot(&path) {
                m.insert(path.file_name().map(PathBuf::from).unwrap_or_default().join(k), v);
            }
        } else {
            m.insert(path.file_name().map(PathBuf::from).unwrap_or_default(), fs::read(&path).expect("read"));
        }
    }
    m
}

#[derive(Debug, Clone, Copy)]
enum Moment {
    /// The temporary directory has just appeared.
    Start,
    /// A time series in it has grown past 64 kB.
    MidRun,
}

/// Polls (bounded) until the moment has come; returns the run's temporary directory.
fn wait_for(moment: Moment, parent: &Path, child: &mut Child) -> PathBuf {
    let prefix = format!("out.tmp-{}-", child.id());
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let tmp = fs::read_dir(parent)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .find(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&prefix)));
        if let Some(tmp) = tmp {
            let reached = match moment {
                Moment::Start => true,
                Moment::MidRun => fs::read_dir(&tmp).is_ok_and(|entries| {
                    entries.flatten().any(|e| {
                        e.path().extension().is_some_and(|x| x == "csv")
                            && e.metadata().is_ok_and(|m| m.len() > 64 * 1024)
                    })
                }),
            };
            if reached {
                return tmp;
            }
        }
        if let Some(status) = child.try_wait().expect("try_wait") {
            panic!("avc-tui ended ({status}) before {moment:?}");
        }
        assert!(Instant::now() < deadline, "{moment:?} did not come");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn interrupt_at(moment: Moment, signal: &str, expected: i32) {
    let tmp = tempfile::tempdir().expect("temp dir");
    let runs = tmp.path().join("runs");
    fs::create_dir(&runs).expect("dir");
    let out = runs.join("out");
    let quick = quick_profile(tmp.path());
    let earlier = Command::new(BIN)
        .args(["--headless", "--profile"])
        .arg(&quick)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run avc-tui");
    assert!(earlier.status.success(), "{}", String::from_utf8_lossy(&earlier.stderr));
    let before = snapshot(&runs);
    assert!(before.contains_key(&PathBuf::from("out").join(MARKER)));

    let mut child = Command::new(BIN)
        .args(["--headless", "--jobs", "1", "--profile"])
        .arg(shipped("bench_shaker.toml"))
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn avc-tui");
    let run_tmp = wait_for(moment, &runs, &mut child);
    let kill = Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status();
    assert!(kill.expect("run kill").success());
    let o = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&o.stderr);

    use std::os::unix::process::ExitStatusExt;
    assert_eq!(o.status.signal(), None, "ended by the signal itself, not by its handler: {stderr}");
    assert_eq!(o.status.code(), Some(expected), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line on stderr: {stderr}");
    assert!(lines[0].contains(&format!("SIG{signal}")) && lines[0].contains("removed"), "{stderr}");
    assert!(o.stdout.is_empty(), "no summary for a stopped run");
    assert!(!run_tmp.exists(), "the interrupted run's directory is removed");
    assert!(snapshot(&runs) == before, "the earlier result intact, nothing else left");
}

#[test]
fn sigint_right_after_start() {
    interrupt_at(Moment::Start, "INT", 130);
}

#[test]
fn sigint_mid_run() {
    interrupt_at(Moment::MidRun, "INT", 130);
}

#[test]
fn sigterm_right_after_start() {
    interrupt_at(Moment::Start, "TERM", 143);
}

#[test]
fn sigterm_mid_run() {
    interrupt_at(Moment::MidRun, "TERM", 143);
}

#[test]
fn sighup_mid_run() {
    interrupt_at(Moment::MidRun, "HUP", 129);
}

/// A shipped profile with its plan replaced by `plan`, written into `dir`
/// as `name` (a recording it names goes next to it).
fn with_plan(dir: &Path, shipped_name: &str, plan: &str, name: &str) -> PathBuf {
    let text = fs::read_to_string(shipped(shipped_name)).expect("shipped profile");
    let cut = text.find("\n[[experiment]]").expect("a plan in the shipped profile");
    let path = dir.join(name);
    fs::write(&path, format!("{}\n{plan}", &text[..cut])).expect("write profile");
    path
}

/// A run interrupted while it generates a motion: the rest of its stderr
/// still to read.
struct Interrupted {
    child: Child,
    stderr: std::io::BufReader<std::process::ChildStderr>,
    first_line: String,
}

/// Starts a headless run of `profile` into `out`, waits for the stderr line saying that a motion is being
/// generated (it contains `generating`), and sends SIGINT.
fn interrupt_generation(profile: &Path, out: &Path, generating: &str) -> Interrupted {
    use std::io::BufRead;
    let mut child = Command::new(BIN)
        .args(["--headless", "--jobs", "1", "--profile"])
        .arg(profile)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn avc-tui");
    let mut stderr = std::io::BufReader::new(child.stderr.take().expect("stderr"));
    // The event: the line printed right before the generation starts (a
    // blocking read, no polling).
    let mut first_line = String::new();
    stderr.read_line(&mut first_line).expect("read stderr");
    assert!(first_line.contains(generating) && first_line.contains("Ctrl-C"), "{first_line}");
    let kill = Command::new("kill").arg("-INT").arg(child.id().to_string()).status();
    assert!(kill.expect("run kill").success());
    Interrupted { child, stderr, first_line }
}

/// The status and the rest of stderr, once the run has ended.
fn finish(run: Interrupted) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    let Interrupted { mut child, mut stderr, .. } = run;
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).expect("read stderr");
    (child.wait().expect("wait"), rest)
}

/// A quick earlier result in `runs/out`, and the snapshot of `runs`.
fn earlier_result(tmp: &Path) -> (PathBuf, BTreeMap<PathBuf, Vec<u8>>) {
    let runs = tmp.join("runs");
    fs::create_dir(&runs).expect("dir");
    let out = runs.join("out");
    let earlier = Command::new(BIN)
        .args(["--headless", "--profile"])
        .arg(quick_profile(tmp))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run avc-tui");
    assert!(earlier.status.success(), "{}", String::from_utf8_lossy(&earlier.stderr));
    (out, snapshot(&runs))
}

fn assert_stopped_cleanly(
    status: std::process::ExitStatus,
    rest: &str,
    out: &Path,
    before: &BTreeMap<PathBuf, Vec<u8>>,
) {
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), None, "ended by the signal itself, not by its handler: {rest}");
    assert_eq!(status.code(), Some(130), "{rest}");
    let lines: Vec<&str> = rest.lines().collect();
    assert_eq!(lines.len(), 1, "one line after the generation's: {rest}");
    assert!(lines[0].contains("SIGINT") && lines[0].contains("as it was"), "{rest}");
    let runs = out.parent().expect("parent");
    assert!(snapshot(runs) == *before, "the earlier result intact, nothing else left");
}

/// Issue 21: "the first SIGINT does nothing for 17 s" while a long robot
/// motion is generated before any check is done. A recording of 400 s
/// (400 000 samples at 1 kHz, about half a minute of generation
/// unoptimised, a second optimised) whose spline leaves joint 2's range
/// only in its last seconds: SIGINT, sent once the headless preflight says
/// it is checking the spline, ends the run with 130 and the earlier result
/// intact; had the generation ignored the flag it would have gone on to the
/// end and refused the recording (exit 2, "outside its range").
#[test]
fn sigint_while_a_recording_is_checked_stops_the_generation_before_its_verdict() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (out, before) = earlier_result(tmp.path());
    let seconds = 400;
    let mut csv = String::from("time_s,a1_deg,a2_deg,a3_deg,a4_deg,a5_deg,a6_deg,a7_deg\n");
    // Joint 2 at the mount's 45°, then up to 120° (75°/s, inside its 98°/s)
    // for two rows and back: every row inside Table 1, the spline not.
    for k in 0..=seconds {
        let a2 = if k == seconds - 2 || k == seconds - 1 { 120.0 } else { 45.0 };
        csv.push_str(&format!("{k},90,{a2},0,-90,0,-45,-90\n"));
    }
    fs::write(tmp.path().join("long.csv"), csv).expect("write recording");
    let plan = r#"[[experiment]]
name = "long_recording"
kind = "response"
kp = [0.0]
excitation = { kind = "joint_csv", path = "long.csv" }
measure = "relative_tip"
excite_s = 0.5
record_s = 1.0
"#;
    let profile = with_plan(tmp.path(), "kuka_helix.toml", plan, "long.toml");
    let run = interrupt_generation(&profile, &out, "checking the spline");
    assert!(run.first_line.contains("long_recording"), "{}", run.first_line);
    // The verdict at the end tells a late stop apart: no clock needed.
    let (status, rest) = finish(run);
    assert!(!rest.contains("outside its range"), "the generation ran to its end: {rest}");
    assert_stopped_cleanly(status, &rest, &out, &before);
    assert!(rest.contains("before writing anything"), "{rest}");
}

/// The same for a motion generated by the run itself (a case's robot circle
/// sweep, built by the first case that needs it, after the output's temporary
/// directory is made): 58 circles of 600 s (the longest dwell allowed),
/// 34.8 M samples, under the 36 M-sample cap, about half a minute of
/// generation unoptimised. SIGINT once the run says it is generating: the
/// run ends with 130, its temporary directory removed and the earlier result
/// intact, and never says the motion was generated (the line a completed
/// generation prints: had the flag been ignored, the run would have
/// finished the motion, said so, and stopped only at its case's first look).
#[test]
fn sigint_while_a_circle_sweep_is_generated_stops_the_generation() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (out, before) = earlier_result(tmp.path());
    let plan = r#"[[experiment]]
name = "long_sweep"
kind = "sweep"
kp = [0.0]
excitation = { kind = "robot_circle_sweep", start_hz = 1.5, stop_hz = 6.75, steps = 58, dwell_s = 600.0, settle_s = 32.0, radius_m_at_ref = 0.0015, ref_frequency_hz = 3.59 }
"#;
    let profile = with_plan(tmp.path(), "kuka_circle.toml", plan, "long.toml");
    let run = interrupt_generation(&profile, &out, "generating its robot_circle_sweep robot motion");
    assert!(run.first_line.contains("long_sweep"), "{}", run.first_line);
    // A completed generation says so: no clock needed.
    let (status, rest) = finish(run);
    assert!(!rest.contains("robot motion generated"), "the generation ran to its end: {rest}");
    assert_stopped_cleanly(status, &rest, &out, &before);
    assert!(rest.contains("removed what it had written"), "{rest}");
}
