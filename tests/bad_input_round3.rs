//! Bad input, third round (issue 21): `fit`, recordings, figures files,
//! output paths and flags, each finding tried through the binary with an
//! input written here, against the README's exit-status table (2: bad input
//! found before anything ran, nothing written; 1: anything else).

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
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

/// The reference bench with one short sustained experiment (two cases of
/// 2 s at 1000 Hz) and `extra` appended: a headless run of a second or two.
fn small_plan(dir: &Path, extra: &str) -> PathBuf {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference_bench.toml"),
    )
    .unwrap();
    let plan = "\n[[experiment]]\nname = \"d\"\nkind = \"sustained\"\nkp = [0.0, 120.0]\n\
                excitation = { kind = \"sine\", frequency_hz = 3.59, amplitude_m = 0.002 }\n\
                excite_s = 1.0\nrecord_s = 1.0\n";
    let path = dir.join("small.toml");
    std::fs::write(&path, format!("{shipped}{plan}{extra}")).unwrap();
    path
}

fn sh(script: &str) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(script)
        .env("AVC", env!("CARGO_BIN_EXE_avc-tui"))
        .env_remove("AVC_PROFILES")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

#[test]
fn a_full_stderr_is_no_panic_and_a_closed_or_full_stdout_is_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    // `fit --no-fit` warns on stderr about nothing here, so write its error
    // there: a bad --start is a usage error printed to a full stderr.
    let o = sh("\"$AVC\" fit --figures profiles/data/paper_figures.toml --profile bench_shaker --start zeta1=x 2>/dev/full");
    assert_eq!(o.status.code(), Some(2), "never a panic's 101");
    // A closed stdout: nothing runs, exit 1, stderr says why.
    let o = sh("\"$AVC\" model --profile bench_shaker >&-");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("stdout closed"), "{}", stderr(&o));
    // A closed stderr: exit 1 too (a file opened later would take its place).
    let o = sh("\"$AVC\" model --profile bench_shaker 2>&-");
    assert_eq!(o.status.code(), Some(1));
    // A full stdout is an error: exit 1, said on stderr.
    let o = sh("\"$AVC\" model --profile bench_shaker >/dev/full");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot write to stdout"), "{}", stderr(&o));
    // A reader that stops (`| head`) is fine: exit 0.
    let o = sh("\"$AVC\" model --profile bench_shaker | head -c 10 >/dev/null; exit 0");
    assert!(o.status.success());
    // Headless with a full stdout once the result is committed: exit 1, the
    // result in DIR (the README's table says so), and the message says it is there.
    let out = dir.path().join("run");
    let profile = small_plan(dir.path(), "");
    let o = sh(&format!("\"$AVC\" --headless --profile '{}' --out '{}' >/dev/full", s(&profile), s(&out)));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("its result is complete in"), "{}", stderr(&o));
    assert!(out.join("summary.json").is_file(), "the committed result stays");
}

#[test]
fn paths_are_shown_cut_and_escaped() {
    let long = format!("{}.toml", "p".repeat(5000));
    let o = avc(&["model", "--profile", &long]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("(5005 characters)"), "{}", stderr(&o));
    assert!(stderr(&o).len() < 2000, "not echoed whole: {} bytes", stderr(&o).len());
}

/// `eprintln!` panics on a full stderr (`fit … 2>/dev/full` exited 101 at its
/// first warning): the commands write stderr through `errln!`, which cannot.
#[test]
fn no_command_writes_stderr_with_a_macro_that_panics() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/cli");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for bad in ["eprintln!(", "eprint!(", "println!(", "print!("] {
            let uses = text.lines().filter(|l| !l.trim_start().starts_with("//") && l.contains(bad));
            let uses: Vec<&str> = uses.filter(|l| !l.contains("errln!") && !l.contains("outln!")).collect();
            assert!(uses.is_empty(), "{}: {bad} {uses:?}", path.display());
        }
    }
}
