//! Bad input, third round (issue 21): `fit`, recordings, figures files,
//! output paths and flags, each finding tried through the binary with an
//! input written here, against the README's exit-status table (2: bad input
//! found before anything ran, nothing written; 1: anything else).

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_avc-tui"));
    c.env_remove("AVC_PROFILES").current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn avc(args: &[&str]) -> Output {
    bin().args(args).stdin(Stdio::null()).output().unwrap()
}

/// Runs the binary, killing it after `limit` (a hang is a failed test, not a stuck suite).
fn avc_within(args: &[&str], limit: Duration) -> Output {
    let mut child =
        bin().args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let started = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if started.elapsed() > limit {
            child.kill().unwrap();
            let out = child.wait_with_output().unwrap();
            panic!(
                "avc-tui {args:?} still running after {limit:?}; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 2 with `needle` in the message.
fn refused_with(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(o));
    assert!(stderr(o).contains(needle), "expected {needle:?} in: {}", stderr(o));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn mkfifo(p: &Path) -> bool {
    Command::new("mkfifo").arg(p).status().is_ok_and(|s| s.success())
}

/// A small recording in the program's format (`rows` rows at 1 kHz of a 4 Hz sine).
fn recording_text(rows: usize) -> String {
    let mut t = String::from("time_s,base_m,tip_m,sensor0_read_V,sensor1_read_V\n");
    for k in 0..rows {
        let x = k as f64 / 1000.0;
        let b = 1e-4 * (std::f64::consts::TAU * 4.0 * x).sin();
        t.push_str(&format!("{x},{b},{},0,0\n", 3.0 * b));
    }
    t
}

fn fit_recording(rec: &str, out: &Path) -> Output {
    avc_within(
        &["fit", "--profile", "bench_sweep", "--recording", rec, "--out", s(out)],
        Duration::from_secs(60),
    )
}

#[test]
fn fit_refuses_a_fifo_for_every_file_it_reads_before_opening_it() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("rec_kp0.csv");
    if !mkfifo(&fifo) {
        return; // no mkfifo here: nothing to test
    }
    let out = dir.path().join("fitted.toml");
    let fifo_kp = format!("{}@0", s(&fifo));
    let plain = dir.path().join("plain.csv");
    std::fs::write(&plain, recording_text(20)).unwrap();
    let plain_kp = format!("{}@0", s(&plain));
    for args in [
        vec!["--recording", fifo_kp.as_str()],
        vec!["--chirp", fifo_kp.as_str(), "--chirp-band", "2,6"],
        vec!["--recording", plain_kp.as_str(), "--decay", s(&fifo)],
        vec!["--recording", plain_kp.as_str(), "--summary", s(&fifo)],
    ] {
        let mut all = vec!["fit", "--profile", "bench_sweep", "--out", s(&out)];
        all.extend(args.iter().copied());
        let o = avc_within(&all, Duration::from_secs(20));
        refused_with(&o, "is a FIFO (named pipe)");
        assert!(!out.exists(), "{args:?}: nothing written");
    }
}

#[test]
fn fit_refuses_a_device_and_a_file_above_the_input_cap() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted.toml");
    let o = fit_recording("/dev/zero@0", &out);
    refused_with(&o, "is a device");
    // A sparse file above the 64 MB cap: refused by its size, not read.
    let big = dir.path().join("big_kp0.csv");
    std::fs::File::create(&big).unwrap().set_len((64 << 20) + 1).unwrap();
    let o = fit_recording(s(&big), &out);
    refused_with(&o, "more than the 64 MB");
    assert!(!out.exists());
}

#[test]
fn a_recording_with_a_bom_is_read_and_invalid_utf8_is_located() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted.toml");
    let bom = dir.path().join("bom_kp0.csv");
    std::fs::write(&bom, format!("\u{feff}{}", recording_text(40))).unwrap();
    let o = fit_recording(s(&bom), &out);
    // Read (the header is found); refused later only because 40 ms is not the sweep.
    assert!(!stderr(&o).contains("missing column"), "{}", stderr(&o));
    let mut bytes = recording_text(20).into_bytes();
    let third_line = bytes.iter().enumerate().filter(|(_, &b)| b == b'\n').nth(1).unwrap().0 + 1;
    bytes.insert(third_line + 2, 0xff);
    let bad = dir.path().join("bad_kp0.csv");
    std::fs::write(&bad, bytes).unwrap();
    let o = fit_recording(s(&bad), &out);
    refused_with(&o, "invalid UTF-8 at line 3, column 3");
}

#[test]
fn chirp_band_takes_the_readme_form_and_chirp_bins_a_range_without_a_chirp() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("chirp.csv");
    if !mkfifo(&fifo) {
        return;
    }
    let out = dir.path().join("fitted.toml");
    let chirp = format!("{}@0", s(&fifo));
    let fit = |extra: &[&str]| {
        let mut all = vec!["fit", "--profile", "bench_sweep", "--out", s(&out), "--chirp", chirp.as_str()];
        all.extend_from_slice(extra);
        avc_within(&all, Duration::from_secs(20))
    };
    // The README's comma form and the spaced form are both the band: the
    // refusal is the FIFO's, found after the band was taken.
    refused_with(&fit(&["--chirp-band", "3.2,4.4"]), "is a FIFO");
    refused_with(&fit(&["--chirp-band", "3.2", "4.4"]), "is a FIFO");
    refused_with(&fit(&["--chirp-band", "3.2"]), "give two frequencies");
    refused_with(&fit(&["--chirp-band", "4.4,3.2"]), "must be 0 < FROM < TO <");
    // bench_sweep's loop runs at 1500 Hz: nothing above 750 Hz is in a recording.
    refused_with(&fit(&["--chirp-band", "2,900"]), "< 750 Hz");
    let o = avc(&[
        "fit",
        "--profile",
        "bench_sweep",
        "--recording",
        "a@0",
        "--out",
        "x.toml",
        "--chirp-bins",
        "0",
    ]);
    refused_with(&o, "--chirp-bins");
}
