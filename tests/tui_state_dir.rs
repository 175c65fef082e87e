//! Without `--record-dir` the TUI's files go to the per-user state directory
//! (`$XDG_STATE_HOME/avc-tui`, set by `tests/common` to a directory under
//! the target directory), not the current directory, and the exit line says
//! where they are.

mod common;

use std::ffi::OsStr;
use std::path::Path;

use common::{Tui, DEADLINE};

#[test]
fn a_recording_without_record_dir_goes_to_the_state_directory() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("actuators.log");
    let state = Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-state/avc-tui");
    let mut t = Tui::start_args(&[
        OsStr::new("--profile"),
        OsStr::new("bench_shaker"),
        OsStr::new("--actuator-log"),
        log.as_os_str(),
    ]);
    common::wait_first_statistics(&mut t);
    t.send("R");
    let s = t.wait_for("a flushed recording", |s| {
        s.lines().any(|l| l.contains("REC avc-bench_shaker-") && !l.contains(".csv 0 B"))
    });
    let name = s
        .split_whitespace()
        .find(|w| w.starts_with("avc-bench_shaker-") && w.ends_with(".csv"))
        .expect("the recording's name on screen")
        .to_string();
    t.send("R");
    t.wait_text("recording stopped");
    t.send("q");
    let status = t.wait_exit(DEADLINE);
    t.drain();
    assert!(status.success(), "exit status {status:?}");
    let recorded = state.join(&name);
    assert!(recorded.is_file(), "{} was not written", recorded.display());
    assert!(
        !Path::new(env!("CARGO_MANIFEST_DIR")).join(&name).exists(),
        "written into the current directory"
    );
    let raw = String::from_utf8_lossy(&t.raw).to_string();
    let line = format!("avc-tui: run log and recordings (if any) in {}", state.display());
    assert!(raw.contains(&line), "the exit lines lack {line:?}:\n{raw}");
    std::fs::remove_file(&recorded).expect("remove the test's recording");
}
