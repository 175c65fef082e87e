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
fn fit_refuses_a_device_before_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted.toml");
    // `/dev/zero` was read until memory ran out.
    let o = fit_recording("/dev/zero@0", &out);
    refused_with(&o, "is a device");
    assert!(!out.exists());
}

#[test]
fn fit_refuses_a_recording_above_the_input_cap_by_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted.toml");
    // A sparse file above the 64 MB cap: refused by its size, not read (a
    // 250 MB recording was read whole, 528 MB peak).
    let big = dir.path().join("big_kp0.csv");
    std::fs::File::create(&big).unwrap().set_len((64 << 20) + 1).unwrap();
    let o = fit_recording(s(&big), &out);
    refused_with(&o, "more than the 64 MB");
    assert!(!out.exists());
}

#[test]
fn a_recording_with_a_bom_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted.toml");
    let bom = dir.path().join("bom_kp0.csv");
    std::fs::write(&bom, format!("\u{feff}{}", recording_text(40))).unwrap();
    let o = fit_recording(s(&bom), &out);
    // Read (the header is found); refused later only because 40 ms is not the sweep.
    assert!(!stderr(&o).is_empty(), "refused for its length");
    assert!(!stderr(&o).contains("missing column"), "{}", stderr(&o));
}

#[test]
fn invalid_utf8_in_a_recording_is_located_by_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted.toml");
    let mut bytes = recording_text(20).into_bytes();
    let third_line = bytes.iter().enumerate().filter(|(_, &b)| b == b'\n').nth(1).unwrap().0 + 1;
    bytes.insert(third_line + 2, 0xff);
    let bad = dir.path().join("bad_kp0.csv");
    std::fs::write(&bad, bytes).unwrap();
    let o = fit_recording(s(&bad), &out);
    refused_with(&o, "invalid UTF-8 at line 3, column 3");
}

#[test]
fn chirp_band_takes_the_readme_comma_form_and_has_a_range() {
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
}

#[test]
fn chirp_bins_without_a_chirp_is_refused() {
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
fn fit_with_a_full_stderr_is_no_panic() {
    // `fit … 2>/dev/full` exited 101 ("failed printing to stderr"). A bad
    // --start is a usage error printed to that full stderr.
    let o = sh("\"$AVC\" fit --figures profiles/data/paper_figures.toml --profile bench_shaker --start zeta1=x 2>/dev/full");
    assert_eq!(o.status.code(), Some(2), "never a panic's 101");
}

#[test]
fn a_closed_stdout_or_stderr_is_exit_1_not_lost_output() {
    // With stdout closed every command exited 0 and its output was lost.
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
}

#[test]
fn headless_with_a_full_stdout_after_the_commit_is_exit_1_and_says_the_result_is_there() {
    // The README's table said exit 1 leaves DIR as it was: here the result
    // is committed, so the message says where it is.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let profile = small_plan(dir.path(), "");
    let o = sh(&format!("\"$AVC\" --headless --profile '{}' --out '{}' >/dev/full", s(&profile), s(&out)));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("its result is complete in"), "{}", stderr(&o));
    assert!(out.join("summary.json").is_file(), "the committed result stays");
}

#[test]
fn headless_shows_its_out_path_escaped_on_its_last_line() {
    // An escape sequence in --out reached the terminal raw.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run\u{1b}[31mred");
    let profile = small_plan(dir.path(), "");
    let o = avc_within(&["--headless", "--profile", s(&profile), "--out", s(&out)], Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.contains('\u{1b}'), "no raw escape: {stdout:?}");
    assert!(stdout.contains("run\\u{1b}[31mred"), "shown escaped: {stdout}");
}

#[test]
fn a_5000_character_profile_path_is_cut_in_the_message() {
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

/// `fit … --out OUT [--svg SVG]`: refused with `says` before the fit
/// (nothing printed, nothing written in `d`).
fn fit_out_refused(d: &Path, out: &str, svg: Option<&str>, says: &str) {
    let before = snapshot(d);
    let mut args = vec!["fit", "--figures", FIGURES, "--profile", "bench_shaker", "--out", out];
    if let Some(svg) = svg {
        args.extend(["--svg", svg]);
    }
    let o = avc_within(&args, Duration::from_secs(20));
    refused_with(&o, says);
    assert!(o.stdout.is_empty(), "{args:?} ran: {}", String::from_utf8_lossy(&o.stdout));
    assert!(snapshot(d) == before, "{args:?} wrote something");
}

#[test]
fn fit_out_and_svg_naming_one_file_are_refused_before_the_work() {
    // `--out X.toml --svg X.toml` exited 0 with the SVG in X.toml.
    let dir = tempfile::tempdir().unwrap();
    let x = dir.path().join("x.toml");
    fit_out_refused(dir.path(), s(&x), Some(s(&x)), "--out and --svg name the same file");
}

#[test]
fn fit_out_that_cannot_be_used_is_exit_2_before_the_work() {
    // A 5000-character path, a 300-character component, an unwritable
    // directory: exit 1 after the fit, where headless gave 2.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long_name = d.join(format!("{}.toml", "n".repeat(300)));
    let long_path = d.join(format!("{}x.toml", "deep/".repeat(1000)));
    fit_out_refused(d, s(&long_name), None, "more than the 255 a file system takes");
    fit_out_refused(d, s(&long_path), None, "more than the 4095 the system takes");
    fit_out_refused(d, "/proc/self/avc/x.toml", None, "no file can be created in `/proc/");
}

#[test]
fn fit_outputs_that_are_inputs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fit_out_refused(d, FIGURES, None, "--out is the --figures file itself");
    // The recordings fit: --svg onto a recording it reads.
    let (x, rec) = (d.join("x.toml"), d.join("r_kp0.csv"));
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
fn kinematics_out_that_cannot_be_used_is_exit_2_as_for_headless() {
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
}

#[test]
fn kinematics_out_in_a_missing_directory_makes_it() {
    // A missing intermediate directory was exit 1; it is made, as for `--out DIR`.
    let dir = tempfile::tempdir().unwrap();
    let nested = dir.path().join("a/b/helix.csv");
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

/// A figures file of one good figure and `bad`: refused with `needle`, in a short message.
fn figure_refused(bad: String, needle: &str) {
    let ok = settling_figure("a", "22.7", "0.0", "0.00035");
    let e = figures_error(&format!("{ok}{bad}"));
    assert!(e.contains(needle), "expected {needle:?} in {e}");
    assert!(e.len() < 400, "short: {e}");
}

#[test]
fn a_figure_band_of_1e308_is_refused_at_its_line_and_field() {
    // It was exit 1 naming a made-up experiment with 300 digits.
    figure_refused(
        settling_figure("b", "2.3", "760.0", "1e308"),
        "f.toml:18: figure \"b\".band_m: 1e308 is out of range",
    );
}

#[test]
fn a_figure_settling_time_of_1e308_or_5e_324_is_refused() {
    figure_refused(
        settling_figure("b", "1e308", "760.0", "0.00035"),
        "figure \"b\".value: 1e308 is out of range",
    );
    figure_refused(
        settling_figure("b", "5e-324", "760.0", "0.00035"),
        "figure \"b\".value: 5e-324 is out of range",
    );
}

#[test]
fn a_figure_gain_of_1e9_is_refused() {
    figure_refused(settling_figure("b", "2.3", "1e9", "0.00035"), "figure \"b\".kp: 1e9 is out of range");
}

#[test]
fn a_figure_natural_frequency_of_3_59e6_hz_is_refused() {
    let freq = "[[figure]]\nid = \"f\"\nquantity = \"natural_frequency\"\nvalue = 3.59e6\nunit = \"Hz\"\n\
                bench = \"shaker\"\nkp = 0.0\nsource = \"t\"\n";
    figure_refused(freq.to_string(), "figure \"f\".value: 3590000 is out of range (0.1 to 1000 Hz");
}

#[test]
fn a_1_mb_figure_id_is_cut_in_the_message() {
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

/// `fit --figures … --profile bench_shaker --out DIR/x.toml EXTRA`.
fn fit_figures(dir: &Path, extra: &[&str]) -> Output {
    let out = dir.join("x.toml");
    let mut args = vec!["fit", "--figures", FIGURES, "--profile", "bench_shaker", "--out", s(&out)];
    args.extend_from_slice(extra);
    avc_within(&args, Duration::from_secs(30))
}

#[test]
fn fit_start_zeta1_of_1e23_or_5_is_exit_2_before_the_work() {
    // ζ₁ = 10²³ and ζ₁ = 5 (written `zeta1= 5`) are no damping ratio: exit 2
    // from the profile's own range, before any simulation (it was exit 1).
    let dir = tempfile::tempdir().unwrap();
    for start in ["zeta1=1e23", "zeta1= 5"] {
        let o = fit_figures(dir.path(), &["--free", "zeta1", "--start", start]);
        refused_with(&o, "link.damping_ratios[0]");
        assert!(o.stdout.is_empty());
    }
}

#[test]
fn fit_free_none_with_a_parameter_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    refused_with(&fit_figures(dir.path(), &["--free", "none,zeta1"]), "`none` fits nothing and stands alone");
}

#[test]
fn fit_recording_at_a_gain_of_1e308_is_refused_as_a_gain() {
    // It was exit 1 "no case left".
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.toml");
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
fn model_from_hz_of_minus_5_is_refused() {
    // It printed rows at −5 Hz.
    refused_with(&avc(&["model", "--profile", "bench_shaker", "--from-hz", "-5"]), "not negative");
}

#[test]
fn model_lambda_re_of_1e23_is_refused() {
    refused_with(&avc(&["model", "--profile", "bench_shaker", "--lambda-re", "1e23"]), "from 0.1 to 10");
}

#[test]
fn kinematics_circle_of_10_m_is_exit_2_before_any_table() {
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

fn model_of(p: &Path) -> Output {
    avc(&["model", "--profile", s(p)])
}

#[test]
fn a_link_wider_than_half_its_length_or_thicker_than_wide_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // A link 0.5 m wide and 0.272 m long is a plate, not the beam the model bends.
    let p = edited_profile(dir.path(), &[("width_m = 0.0397", "width_m = 0.5")], "");
    refused_with(&model_of(&p), "link.width_m = 0.5: must be at most half of link.length_m = 0.272 m");
    let p = edited_profile(dir.path(), &[("thickness_m = 0.0004", "thickness_m = 0.04")], "");
    refused_with(&model_of(&p), "link.thickness_m = 0.04: must be at most link.width_m");
}

#[test]
fn a_sine_above_the_loops_nyquist_frequency_is_refused() {
    // A 900 Hz sine ran on a 1500 Hz loop; here 600 Hz on the fixture's 1000 Hz loop.
    let dir = tempfile::tempdir().unwrap();
    let p = edited_profile(dir.path(), &[("frequency_hz = 3.59", "frequency_hz = 600.0")], "");
    refused_with(&model_of(&p), "experiment[0].excitation.frequency_hz = 600: must be < 500 Hz");
}

#[test]
fn a_sweep_settle_s_of_0_is_refused_when_the_profile_is_read() {
    // settle_s = 0 on an adaptive sweep stopped the run at its first inserted
    // step (exit 1): refused when the profile is read.
    let dir = tempfile::tempdir().unwrap();
    let sweep = "\n[[experiment]]\nname = \"s\"\nkind = \"sweep\"\nkp = [0.0]\n\
                 excitation = { kind = \"stepped_sine\", start_hz = 3.0, stop_hz = 4.0, steps = 5, dwell_s = 2.0, \
                 settle_s = 0.0, amplitude_m = 3.0e-5 }\n";
    let p = edited_profile(dir.path(), &[], sweep);
    refused_with(
        &model_of(&p),
        "experiment[1].excitation.settle_s = 0: must be > 0 while the sweep may insert steps",
    );
    // Without insertions (max_points = steps) it is a valid sweep.
    let p = edited_profile(dir.path(), &[], &sweep.replace("kp = [0.0]\n", "kp = [0.0]\nmax_points = 5\n"));
    assert_eq!(model_of(&p).status.code(), Some(0), "{}", stderr(&model_of(&p)));
}

/// kuka_helix with its recording replaced by two rows `span_s` apart (or
/// from `-span_s` to 0), in `dir`.
fn far_apart_recording(dir: &Path, first_s: &str, last_s: &str) -> PathBuf {
    let shipped =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/kuka_helix.toml"))
            .unwrap();
    let profile = dir.join("far.toml");
    std::fs::write(&profile, shipped.replace("data/helix_joints.csv", "far.csv")).unwrap();
    let row = "90,45,0,-90,0,-45,-90";
    std::fs::write(
        dir.join("far.csv"),
        format!("time_s,a1_deg,a2_deg,a3_deg,a4_deg,a5_deg,a6_deg,a7_deg\n{first_s},{row}\n{last_s},{row}\n"),
    )
    .unwrap();
    profile
}

#[test]
fn joint_recording_rows_far_apart_are_refused_by_the_cost_check_before_any_motion() {
    // Two rows 1e5 s, 1e9 s or 1e308 s apart (or from −1e6 s to 0) spun in
    // the motion's generation before the cost check could refuse them, and
    // the first SIGINT did nothing (that SIGINT: tests/headless_signals.rs).
    // Now the span is bounded from the file's own numbers first: exit 2 at
    // once, nothing written, and the motion never started.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (first, last) in [("0", "1e5"), ("0", "1e9"), ("0", "1e308"), ("-1e6", "0")] {
        let p = far_apart_recording(dir.path(), first, last);
        let o = avc_within(&["--headless", "--profile", s(&p), "--out", s(&out)], Duration::from_secs(60));
        refused_with(&o, "robot motion samples: estimated");
        assert!(!stderr(&o).contains("checking the spline"), "no generation started: {}", stderr(&o));
        assert!(!out.exists());
    }
}

#[test]
fn fit_out_in_a_missing_directory_makes_it() {
    // `fit --figures … --out target/fitted/x.toml` ran the whole fit, then
    // failed because the directory was missing: its parents are made, as
    // for `--out DIR`.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fitted/deeper/x.toml");
    let o = avc_within(
        &["fit", "--figures", FIGURES, "--profile", "bench_dspace", "--free", "none", "--out", s(&out)],
        Duration::from_secs(300),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("# written by avc-tui"));
}
