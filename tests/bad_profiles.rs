//! Every file in `tests/bad_profiles/` is `profiles/bench_shaker.toml` with
//! one fault (plus, for experiment and robot checks, a small plan or robot
//! table), headed by `# expect: <substring>` lines. Each is run through the
//! built binary as `model --profile FILE` and as
//! `--headless --profile FILE --out TMP/out`: both must exit with status 2,
//! name the file and every expected substring on stderr, and create nothing.
//!
//! Other header lines: `# only: headless` for a fault only a headless run
//! meets (a recording's contents, the plan's cost, an empty plan: `model`
//! does not read them); `# reject: <substring>` for what stderr must not
//! hold (the text of a file the profile points at); `# reject-escape: 1b`
//! for a control character (hex) that must not reach the terminal raw.
//! Recordings the corpus points at are in `tests/bad_profiles/data/`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("bad_profiles")
}

fn corpus() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("tests/bad_profiles exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// The `# KEY:` lines of the comment block that opens the file.
fn header(text: &str, key: &str) -> Vec<String> {
    let prefix = format!("# {key}:");
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| l.strip_prefix(prefix.as_str()))
        .map(|e| e.trim_start().to_string())
        .collect()
}

fn expectations(text: &str) -> Vec<String> {
    header(text, "expect")
}

/// What a run's stderr must not contain: `# reject:` substrings and
/// `# reject-escape:` control characters.
fn rejections(text: &str) -> Vec<Vec<u8>> {
    let mut out: Vec<Vec<u8>> = header(text, "reject").into_iter().map(String::into_bytes).collect();
    for hex in header(text, "reject-escape") {
        out.push(vec![u8::from_str_radix(&hex, 16).expect("# reject-escape: takes a hex byte")]);
    }
    out
}

fn run(args: &[&str], env: Option<(&str, &Path)>) -> Output {
    let mut cmd = Command::new(BIN);
    cmd.args(args).env_remove("AVC_PROFILES");
    if let Some((k, v)) = env {
        cmd.env(k, v);
    }
    cmd.output().expect("the avc-tui binary runs")
}

/// What is wrong with one run, or `None`.
fn check(file: &Path, mode: &str, out: &Output, expects: &[String], rejects: &[Vec<u8>]) -> Option<String> {
    let name = file.file_name().expect("file name").to_string_lossy();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut wrong = Vec::new();
    for r in rejects {
        if out.stderr.windows(r.len()).any(|w| w == r.as_slice()) {
            wrong.push(format!("stderr holds {:?}, which it must not", String::from_utf8_lossy(r)));
        }
    }
    if out.status.code() != Some(2) {
        wrong.push(format!("exit status {:?}, expected 2", out.status.code()));
    }
    if !stderr.contains(name.as_ref()) {
        wrong.push("stderr does not name the file".to_string());
    }
    for e in expects {
        if !stderr.contains(e.as_str()) {
            wrong.push(format!("stderr lacks {e:?}"));
        }
    }
    (!wrong.is_empty()).then(|| format!("{name} ({mode}): {}\n  stderr was:\n{stderr}", wrong.join("; ")))
}

#[test]
fn every_bad_profile_is_refused_with_its_message_and_leaves_nothing() {
    let files = corpus();
    assert!(files.len() >= 16, "the corpus has only {} files", files.len());
    let mut failures = Vec::new();
    for file in &files {
        // Lossy: one corpus file is invalid UTF-8 on purpose (below its header).
        let text = String::from_utf8_lossy(&std::fs::read(file).expect("corpus file readable")).into_owned();
        let expects = expectations(&text);
        let rejects = rejections(&text);
        if expects.is_empty() {
            failures.push(format!("{}: no `# expect:` lines at the top", file.display()));
            continue;
        }
        let path = file.to_str().expect("utf-8 path");
        let only_headless = header(&text, "only").iter().any(|m| m == "headless");
        if !only_headless {
            let out = run(&["model", "--profile", path], None);
            failures.extend(check(file, "model", &out, &expects, &rejects));
        }

        let tmp = tempfile::tempdir().expect("temp dir");
        let out_dir = tmp.path().join("out");
        let out_arg = out_dir.to_str().expect("utf-8 temp path");
        let out = run(&["--headless", "--profile", path, "--out", out_arg], None);
        failures.extend(check(file, "headless", &out, &expects, &rejects));
        if out_dir.exists() {
            failures.push(format!("{} (headless): created {}", file.display(), out_dir.display()));
        }
    }
    assert!(failures.is_empty(), "{} failures:\n\n{}", failures.len(), failures.join("\n\n"));
}

#[test]
fn corpus_covers_every_required_class() {
    let names: Vec<String> =
        corpus().iter().map(|p| p.file_stem().expect("stem").to_string_lossy().into_owned()).collect();
    let required = [
        "syntax_unclosed_table",
        "unknown_key",
        "wrong_type",
        "missing_key",
        "negative_dimension",
        "patch_outside_link",
        "overlapping_patches",
        "active_longer_than_overall",
        "negative_kp",
        "negative_damping",
        "actuator_limit_above_350",
        "sample_rate_mcp3008",
        "spi_clock_too_fast",
        "modes_out_of_range",
        "bad_experiment_kp",
        "unknown_chain_kind",
        "many_problems",
        // Issue 8: unbounded plans, the exit-code contract, physically absurd
        // values, messages safe to print.
        "stop_phases_million",
        "sweep_steps_huge",
        "robot_circle_excite_huge",
        "joints_rows_1e9_apart",
        "record_s_max",
        "excite_s_huge",
        "sweep_dwell_huge",
        "ten_thousand_gains",
        "shaker_rows_1e9_apart",
        "plan_over_tick_cap",
        "kp_huge",
        "kp_tiny",
        "experiment_name_250",
        "calibration_settling_tiny",
        "calibration_band_subnormal",
        "settling_band_subnormal",
        "e31_subnormal",
        "tip_mass_huge",
        "patch_million_m_thick",
        "amplitude_max_float",
        "no_experiments",
        "joints_spline_overshoot",
        "shaker_rows_closer_than_period",
        "name_collides_with_time_plot",
        "calibration_overdamped",
        "sensitivity_huge",
        "youngs_modulus_tiny",
        "calibration_far_from_model",
        "sample_rate_millihertz",
        "first_mode_microhertz",
        "shaker_displacement_huge",
        "ansi_in_kind",
        "invalid_utf8",
        "csv_path_to_secret",
        "shaker_csv_with_bom",
        // Issue 25: the control law, its observer model and the rectifier.
        "unknown_control_law",
        "observer_scale_out_of_range",
        "unknown_observer_key",
        "unknown_rectifier",
    ];
    let missing: Vec<&str> = required.iter().copied().filter(|r| !names.iter().any(|n| n == r)).collect();
    assert!(missing.is_empty(), "tests/bad_profiles lacks {missing:?}");
}

#[test]
fn unknown_name_lists_directories_and_available_profiles() {
    let extra = tempfile::tempdir().expect("temp dir");
    std::fs::write(extra.path().join("extra_bench.toml"), "").expect("write");
    let out = run(&["model", "--profile", "no_such_profile"], Some(("AVC_PROFILES", extra.path())));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for needle in [
        "profile \"no_such_profile\" not found: looked for no_such_profile.toml in ".to_string(),
        format!("{}, profiles and among the profiles built into avc-tui;", extra.path().display()),
        "available profiles: ".to_string(),
        "bench_shaker, ".to_string(),
        "extra_bench".to_string(),
    ] {
        assert!(stderr.contains(&needle), "stderr lacks {needle:?}:\n{stderr}");
    }
}

#[test]
fn names_are_found_through_avc_profiles_first() {
    // A bad profile reachable only through $AVC_PROFILES: the refusal names
    // the file found there, which shows the name was resolved in that directory.
    let extra = tempfile::tempdir().expect("temp dir");
    let bad = std::fs::read_to_string(corpus_dir().join("negative_kp.toml")).expect("corpus file");
    let target = extra.path().join("only_here.toml");
    std::fs::write(&target, bad).expect("write");
    let out = run(&["model", "--profile", "only_here"], Some(("AVC_PROFILES", extra.path())));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(&format!("{}:59:6: controller.kp = -120", target.display())), "{stderr}");
}

/// Exit status and stderr of a run that must be refused as bad input.
fn refused(args: &[&str]) -> String {
    let out = run(args, None);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    stderr
}

#[test]
fn command_line_counts_rates_and_durations_are_bounded() {
    // Issue 8: each of these allocated (or ran) without limit.
    let stderr = refused(&["model", "--profile", "bench_shaker", "--points", "100000000"]);
    assert!(stderr.contains("--points 100000000: at most 10000 frequencies"), "{stderr}");
    let tmp = tempfile::tempdir().expect("temp dir");
    let csv = tmp.path().join("helix.csv");
    let csv = csv.to_str().expect("utf-8 temp path");
    let stderr = refused(&["kinematics", "helix", "--out", csv, "--rate", "1e9"]);
    assert!(stderr.contains("--rate 1e9: must be in (0, 1000] Hz"), "{stderr}");
    let stderr = refused(&["kinematics", "helix", "--out", csv, "--duration", "1e9"]);
    assert!(stderr.contains("--duration 1e9: must be in (0, 3600] s"), "{stderr}");
    assert!(!Path::new(csv).exists(), "a refused helix wrote its file");
}

#[test]
fn an_allow_flag_raises_only_the_cap_it_names() {
    // plan_over_tick_cap is over the tick cap (7.7e10) and the output cap:
    // allowing the ticks leaves the output refusal, and nothing runs.
    let file = corpus_dir().join("plan_over_tick_cap.toml");
    let tmp = tempfile::tempdir().expect("temp dir");
    let out_dir = tmp.path().join("out");
    let (file, out) = (file.to_str().expect("utf-8"), out_dir.to_str().expect("utf-8"));
    let stderr = refused(&["--headless", "--profile", file, "--out", out, "--allow-ticks", "100000000000"]);
    assert!(!stderr.contains("control ticks: estimated"), "{stderr}");
    assert!(stderr.contains("output: estimated"), "{stderr}");
    assert!(stderr.contains("--allow-output-mb N"), "{stderr}");
    assert!(!out_dir.exists());
}

#[test]
fn the_cost_is_printed_with_the_summary_and_in_summary_json() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = tmp.path().join("small.toml");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference_bench.toml"),
    )
    .expect("fixture");
    // One sustained experiment: Kp 0 and 120, 1 + 1 s at 1000 Hz: the
    // estimate counts ⌈2 s · 1000 Hz⌉ + 1 = 2001 ticks per case.
    let plan = "\n[[experiment]]\nname = \"d\"\nkind = \"sustained\"\nkp = [0.0, 120.0]\n\
                excitation = { kind = \"sine\", frequency_hz = 3.59, amplitude_m = 0.002 }\n\
                excite_s = 1.0\nrecord_s = 1.0\n";
    std::fs::write(&profile, format!("{shipped}{plan}")).expect("write profile");
    let out_dir = tmp.path().join("out");
    let args = [
        "--headless",
        "--profile",
        profile.to_str().expect("utf-8"),
        "--out",
        out_dir.to_str().expect("utf-8"),
    ];
    let out = run(&args, None);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("cost estimated before the run: 4.00e3 control ticks"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).expect("summary.json"))
            .expect("summary.json parses");
    assert_eq!(summary["cost"]["control_ticks"], 4002);
    // An upper estimate, within a tick per case of the run's own count.
    let ran = summary["run"]["control_ticks"].as_u64().expect("control_ticks");
    assert!((4000..=4002).contains(&ran), "ran {ran} ticks");
    let written: u64 = std::fs::read_dir(&out_dir)
        .expect("out dir")
        .map(|e| e.expect("entry").metadata().expect("metadata").len())
        .sum();
    let estimated = summary["cost"]["output_bytes"].as_u64().expect("output_bytes");
    assert!(written <= estimated, "wrote {written} bytes, estimated at most {estimated}");
}

#[cfg(unix)]
#[test]
fn a_fifo_as_profile_or_recording_is_refused_not_read_forever() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let fifo = tmp.path().join("profile.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success());
    if !matches!(made, Ok(true)) {
        return; // no mkfifo here: nothing to test
    }
    let stderr = refused(&["model", "--profile", fifo.to_str().expect("utf-8")]);
    assert!(
        stderr.contains("is a FIFO (named pipe); a profile or recording must be a regular file"),
        "{stderr}"
    );

    // A recording that is a FIFO: the profile names it; refused by the loader.
    let rec = tmp.path().join("base.csv");
    assert!(Command::new("mkfifo").arg(&rec).status().expect("mkfifo runs").success());
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference_bench.toml"),
    )
    .expect("fixture");
    let plan = "\n[[experiment]]\nname = \"r\"\nkind = \"response\"\nkp = [0.0]\n\
                excitation = { kind = \"csv\", path = \"base.csv\" }\n";
    let profile = tmp.path().join("with_fifo.toml");
    std::fs::write(&profile, format!("{shipped}{plan}")).expect("write profile");
    let out_dir = tmp.path().join("out");
    let stderr = refused(&[
        "--headless",
        "--profile",
        profile.to_str().expect("utf-8"),
        "--out",
        out_dir.to_str().expect("utf-8"),
    ]);
    assert!(
        stderr.contains("experiment[0].excitation.path = \"base.csv\": must be a regular file"),
        "{stderr}"
    );
    assert!(stderr.contains("is a FIFO"), "{stderr}");
    assert!(!out_dir.exists());
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_stderr_keeps_the_documented_status() {
    // Writing the refusal to /dev/full fails with ENOSPC: the program must
    // still exit 2, not panic with 101.
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else { return };
    let bad = corpus_dir().join("negative_kp.toml");
    let status = Command::new(BIN)
        .args(["model", "--profile", bad.to_str().expect("utf-8")])
        .stderr(full)
        .status()
        .expect("runs");
    assert_eq!(status.code(), Some(2));
}
