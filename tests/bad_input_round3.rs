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

/// Every entry of `dir`, recursively, with its contents: what a refusal must leave as it was.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.push((p.clone(), Vec::new()));
            out.extend(snapshot(&p));
        } else {
            out.push((p.clone(), std::fs::read(&p).unwrap()));
        }
    }
    out.sort();
    out
}

const FIGURES: &str = "profiles/data/paper_figures.toml";

#[test]
fn fit_outputs_are_checked_before_the_work_one_file_each_and_never_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let x = d.join("x.toml");
    let long_name = d.join(format!("{}.toml", "n".repeat(300)));
    let long_path = d.join(format!("{}x.toml", "deep/".repeat(1000)));
    let before = snapshot(d);
    for (out, svg, says) in [
        (s(&x), Some(s(&x)), "--out and --svg name the same file"),
        (s(&long_name), None, "more than the 255 a file system takes"),
        (s(&long_path), None, "more than the 4095 the system takes"),
        ("/proc/self/avc/x.toml", None, "no file can be created in `/proc/"),
        (FIGURES, None, "--out is the --figures file itself"),
    ] {
        let mut args = vec!["fit", "--figures", FIGURES, "--profile", "bench_shaker", "--out", out];
        if let Some(svg) = svg {
            args.extend(["--svg", svg]);
        }
        let o = avc_within(&args, Duration::from_secs(20));
        refused_with(&o, says);
        // Refused before the fit: nothing of it printed.
        assert!(o.stdout.is_empty(), "{args:?} ran: {}", String::from_utf8_lossy(&o.stdout));
        assert!(snapshot(d) == before, "{args:?} wrote something");
    }
    // The recordings fit: --svg onto a recording it reads.
    let rec = d.join("r_kp0.csv");
    std::fs::write(&rec, recording_text(20)).unwrap();
    let before = snapshot(d);
    let o = avc_within(
        &["fit", "--profile", "bench_sweep", "--recording", s(&rec), "--out", s(&x), "--svg", s(&rec)],
        Duration::from_secs(20),
    );
    refused_with(&o, "--svg is the --recording file itself");
    assert!(snapshot(d) == before);
}

#[test]
fn a_fit_onto_its_own_profile_keeps_the_earlier_one_as_previous() {
    let dir = tempfile::tempdir().unwrap();
    // bench_dspace, a fitted profile (avc-tui wrote it), copied with the data it names.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let mine = dir.path().join("mine.toml");
    let original = std::fs::read_to_string(shipped.join("bench_dspace.toml")).unwrap();
    assert!(original.starts_with("# written by avc-tui"));
    std::fs::write(&mine, &original).unwrap();
    let o = avc_within(
        &["fit", "--figures", FIGURES, "--profile", s(&mine), "--free", "none", "--out", s(&mine)],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let previous = dir.path().join("mine.toml.previous");
    assert_eq!(std::fs::read_to_string(&previous).unwrap(), original, "the input is kept");
    let written = std::fs::read_to_string(&mine).unwrap();
    assert!(written.contains("--free none"), "the new profile is in place");
    // Again: the previous is the last one, and still only one is kept.
    let o = avc_within(
        &["fit", "--figures", FIGURES, "--profile", s(&mine), "--free", "none", "--out", s(&mine)],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&previous).unwrap(), written);
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    // A user's file at FILE.previous is in the way: refused before the work.
    std::fs::write(&previous, "my notes\n").unwrap();
    let o = avc_within(
        &["fit", "--figures", FIGURES, "--profile", s(&mine), "--free", "none", "--out", s(&mine)],
        Duration::from_secs(20),
    );
    refused_with(&o, "mine.toml.previous");
    assert_eq!(std::fs::read_to_string(&previous).unwrap(), "my notes\n");
}

#[test]
fn kinematics_and_headless_outputs_get_the_same_checks() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = d.join("n".repeat(300));
    for args in [
        vec!["kinematics", "helix", "--duration", "3", "--out", s(&long)],
        vec!["--headless", "--profile", "bench_shaker", "--out", s(&long)],
    ] {
        let o = avc_within(&args, Duration::from_secs(20));
        refused_with(&o, "more than the 255 a file system takes");
    }
    let o = avc_within(
        &["kinematics", "helix", "--duration", "3", "--out", "/proc/self/avc/helix.csv"],
        Duration::from_secs(20),
    );
    refused_with(&o, "no file can be created");
    // A missing intermediate directory is made, as for `--out DIR`.
    let nested = d.join("a/b/helix.csv");
    let o =
        avc_within(&["kinematics", "helix", "--duration", "3", "--out", s(&nested)], Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(nested.is_file());
}

#[test]
fn a_full_disk_is_exit_1_and_the_os_error_is_said_once() {
    use avc_tui::report::ReportError;
    let io = |errno: i32| ReportError::Io {
        action: "write the result marker",
        path: PathBuf::from("out/x"),
        error: std::io::Error::from_raw_os_error(errno),
    };
    // ENOSPC while writing is a failure during the run (README: exit 1), a
    // permission or a read-only file system is an unusable --out (exit 2).
    assert!(!io(28).is_unusable_output());
    assert!(!io(5).is_unusable_output(), "EIO");
    assert!(io(13).is_unusable_output() && io(30).is_unusable_output() && io(36).is_unusable_output());
    // The chain printed whole (`{:#}`, as main does) names the OS error once.
    let shown = format!("{:#}", anyhow::Error::from(io(28)));
    assert_eq!(shown.matches("No space left on device").count(), 1, "{shown}");
}

fn settling_figure(id: &str, value: &str, kp: &str, band: &str) -> String {
    format!(
        "[[figure]]\nid = \"{id}\"\nquantity = \"settling_time\"\nvalue = {value}\nunit = \"s\"\n\
         bench = \"shaker\"\nkp = {kp}\nband_m = {band}\nsource = \"test\"\n\n"
    )
}

fn figures_error(text: &str) -> String {
    use avc_tui::identify::figures::FigureSet;
    FigureSet::parse(text, Path::new("f.toml")).expect_err("refused").to_string()
}

#[test]
fn figures_values_have_ranges_with_reasons_and_point_at_their_line() {
    let ok = settling_figure("a", "22.7", "0.0", "0.00035");
    let check = |bad: String, needle: &str| {
        let e = figures_error(&format!("{ok}{bad}"));
        assert!(e.contains(needle), "expected {needle:?} in {e}");
        assert!(e.len() < 400, "short: {e}");
    };
    // band_m = 1e308: the file, the line and the field (it was exit 1
    // naming a made-up experiment with 300 digits).
    check(
        settling_figure("b", "2.3", "760.0", "1e308"),
        "f.toml:18: figure \"b\".band_m: 1e308 is out of range",
    );
    check(settling_figure("b", "1e308", "760.0", "0.00035"), "figure \"b\".value: 1e308 is out of range");
    check(settling_figure("b", "5e-324", "760.0", "0.00035"), "figure \"b\".value: 5e-324 is out of range");
    check(settling_figure("b", "2.3", "1e9", "0.00035"), "figure \"b\".kp: 1e9 is out of range");
    let freq = "[[figure]]\nid = \"f\"\nquantity = \"natural_frequency\"\nvalue = 3.59e6\nunit = \"Hz\"\n\
                bench = \"shaker\"\nkp = 0.0\nsource = \"t\"\n";
    check(freq.to_string(), "figure \"f\".value: 3590000 is out of range (0.1 to 1000 Hz");
    // A 1 MB id is cut in the message.
    let e = figures_error(&settling_figure(&"x".repeat(1 << 20), "2.3", "0.0", "0.00035"));
    assert!(e.contains("(1048576 characters)") && e.len() < 400, "{}", &e[..e.len().min(400)]);
}

#[test]
fn a_figures_file_of_many_figures_is_read_in_one_pass() {
    use avc_tui::identify::figures::FigureSet;
    // 20 000 figures (2.6 MB): each figure's line was counted from the start
    // of the file (quadratic: minutes here). The lines must still be right.
    let text: String =
        (0..20_000).map(|i| settling_figure(&format!("f{i}"), "2.3", "0.0", "0.00035")).collect();
    let set = FigureSet::parse(&text, Path::new("f.toml")).unwrap();
    assert_eq!(set.figures.len(), 20_000);
    assert_eq!(set.figures[0].line, 1);
    assert_eq!(set.figures[19_999].line, 19_999 * 10 + 1);
}

#[test]
fn recording_values_have_ranges() {
    use avc_tui::identify::Recording;
    let good = recording_text(20);
    assert!(Recording::parse(&good, Path::new("r.csv")).is_ok());
    let with_row = |row: &str| {
        let mut t = good.clone();
        t.push_str(row);
        Recording::parse(&t, Path::new("r.csv")).expect_err("refused").to_string()
    };
    // A base motion of 70 m, or one sample of 1e308 m: line 22 (header, 20 rows, then this).
    let e = with_row("0.5,70,0,0,0\n");
    assert!(e.contains("r.csv:22: `base_m` = 70 is out of range"), "{e}");
    let e = with_row("0.5,0,1e308,0,0\n");
    assert!(e.contains("r.csv:22: `tip_m` = 1e308 is out of range"), "{e}");
    let e = with_row("1e9,0,0,0,0\n");
    assert!(e.contains("`time_s` = 1e9 is out of range"), "{e}");
}

#[test]
fn fit_flags_have_ranges_found_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.toml");
    let fit = |extra: &[&str]| {
        let mut args = vec!["fit", "--figures", FIGURES, "--profile", "bench_shaker", "--out", s(&out)];
        args.extend_from_slice(extra);
        avc_within(&args, Duration::from_secs(30))
    };
    // ζ₁ = 10²³ and ζ₁ = 5 (written `zeta1= 5`) are no damping ratio: exit 2
    // from the profile's own range, before any simulation.
    for start in ["zeta1=1e23", "zeta1= 5"] {
        let o = fit(&["--free", "zeta1", "--start", start]);
        refused_with(&o, "link.damping_ratios[0]");
        assert!(o.stdout.is_empty());
    }
    refused_with(&fit(&["--free", "none,zeta1"]), "`none` fits nothing and stands alone");
    // A recording's gain of 1e308 is refused as a gain, not as "no case left".
    let rec = dir.path().join("r.csv");
    std::fs::write(&rec, recording_text(20)).unwrap();
    let spec = format!("{}@1e308", s(&rec));
    let o = avc_within(
        &["fit", "--profile", "bench_sweep", "--recording", &spec, "--out", s(&out)],
        Duration::from_secs(30),
    );
    refused_with(&o, "Kp `1e308` must be");
    assert!(!out.exists());
}

#[test]
fn model_and_kinematics_flags_have_ranges() {
    refused_with(&avc(&["model", "--profile", "bench_shaker", "--from-hz", "-5"]), "not negative");
    refused_with(&avc(&["model", "--profile", "bench_shaker", "--lambda-re", "1e23"]), "from 0.1 to 10");
    // A 10 m circle at the reference frequency: bad input (exit 2) before
    // any table, not REFUSED rows then exit 1.
    let o = avc(&["kinematics", "circle", "--radius-at-ref", "10"]);
    refused_with(&o, "--radius-at-ref");
    assert!(o.stdout.is_empty(), "{}", String::from_utf8_lossy(&o.stdout));
}

/// The reference bench with `edit` applied to its text (`(from, to)` replaced once).
fn edited_profile(dir: &Path, edits: &[(&str, &str)], extra: &str) -> PathBuf {
    let path = small_plan(dir, extra);
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from} is in the fixture");
        text = text.replacen(from, to, 1);
    }
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn profiles_are_checked_for_geometry_nyquist_and_a_settle_s_the_run_needs() {
    let dir = tempfile::tempdir().unwrap();
    let model = |p: &Path| avc(&["model", "--profile", s(p)]);
    // A link 0.5 m wide and 0.272 m long is a plate, not the beam the model bends.
    let p = edited_profile(dir.path(), &[("width_m = 0.0397", "width_m = 0.5")], "");
    refused_with(&model(&p), "link.width_m = 0.5: must be at most half of link.length_m = 0.272 m");
    let p = edited_profile(dir.path(), &[("thickness_m = 0.0004", "thickness_m = 0.04")], "");
    refused_with(&model(&p), "link.thickness_m = 0.04: must be at most link.width_m");
    // A sine at 600 Hz on a 1000 Hz loop is above the Nyquist frequency.
    let p = edited_profile(dir.path(), &[("frequency_hz = 3.59", "frequency_hz = 600.0")], "");
    refused_with(&model(&p), "experiment[0].excitation.frequency_hz = 600: must be < 500 Hz");
    // settle_s = 0 on an adaptive sweep stopped the run at its first inserted
    // step (exit 1): refused when the profile is read.
    let sweep = "\n[[experiment]]\nname = \"s\"\nkind = \"sweep\"\nkp = [0.0]\n\
                 excitation = { kind = \"stepped_sine\", start_hz = 3.0, stop_hz = 4.0, steps = 5, dwell_s = 2.0, \
                 settle_s = 0.0, amplitude_m = 3.0e-5 }\n";
    let p = edited_profile(dir.path(), &[], sweep);
    refused_with(
        &model(&p),
        "experiment[1].excitation.settle_s = 0: must be > 0 while the sweep may insert steps",
    );
    // Without insertions (max_points = steps) it is a valid sweep.
    let p = edited_profile(dir.path(), &[], &sweep.replace("kp = [0.0]\n", "kp = [0.0]\nmax_points = 5\n"));
    assert_eq!(model(&p).status.code(), Some(0), "{}", stderr(&model(&p)));
}
