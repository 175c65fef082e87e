//! What the binary says, through the binary: messages that state the real
//! reason, unstable loops marked as such, one list syntax (comma separated)
//! for every multi-value flag, plurals, no `-0.0` in JSON, and the
//! `--profile` lookup order its help gives.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Command, Output};

fn avc(args: &[&str]) -> Output {
    avc_in(None, &[], args)
}

/// Run the binary with `cwd` (default: the test's) and extra environment.
fn avc_in(cwd: Option<&Path>, env: &[(&str, &Path)], args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_avc-tui"));
    c.args(args).env_remove("AVC_PROFILES");
    if let Some(dir) = cwd {
        c.current_dir(dir);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn a_helix_beyond_the_reach_says_so_instead_of_did_not_converge() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("helix.csv");
    let o = avc(&["kinematics", "helix", "--radius", "0.3", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(!err.contains("did not converge"), "{err}");
    // At t = 4.28 s the wrist point is 0.8021 m from the shoulder: past the
    // 2 × 0.4 m of the two links (the library test checks the geometry).
    assert!(err.contains("out of the arm's reach at t = 4.2800 s"), "{err}");
    assert!(err.contains("0.8021 m from the shoulder") && err.contains("0.4000–0.8000 m"), "{err}");
    assert!(!out.exists(), "nothing is written for a refused helix");
    // The default helix stays within reach and is written.
    let o = avc(&["kinematics", "helix", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("1001 rows over 20 s"), "{}", stdout(&o));
}

/// `kp → sampled spectral radius` from the report's own pole table.
fn radius_at(v: &serde_json::Value, kp: f64) -> f64 {
    v["stability"]["poles"].as_array().unwrap().iter().find(|p| p["kp"].as_f64() == Some(kp)).unwrap()
        ["spectral_radius"]
        .as_f64()
        .unwrap()
}

#[test]
fn unstable_sampled_loops_are_marked_on_their_rows() {
    // Three modes: the sampled loop is unstable from Kp ≈ 8 (the second mode,
    // tests/stability.rs), so at 120 every row is unstable and at 0 none.
    let common = ["model", "--profile", "bench_shaker", "--modes", "3", "--kp", "0,120", "--points", "4"];
    let v = json(&avc(&[&common[..], &["--json"]].concat()));
    assert!(radius_at(&v, 0.0) < 1.0 && radius_at(&v, 120.0) > 1.0);
    let rows = v["frf"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for r in rows {
        let kp = r["kp"].as_f64().unwrap();
        assert_eq!(r["sampled_stable"].as_bool(), Some(kp == 0.0), "{r}");
    }
    let text = stdout(&avc(&common));
    let table: Vec<&str> = text.lines().filter(|l| l.trim_start().starts_with("120 ")).collect();
    assert_eq!(table.len(), 4, "{text}");
    assert!(table.iter().all(|l| l.contains("unstable")), "{text}");
    let open: Vec<&str> = text.lines().filter(|l| l.trim_start().starts_with("0 ")).collect();
    assert_eq!(open.len(), 4, "{text}");
    assert!(open.iter().all(|l| !l.contains("unstable")), "{text}");
    assert!(text.contains("\"sampled_stable\": false"), "the note under the table: {text}");
    assert!(text.contains("spectral radius 1.05") && text.contains("(unstable)"), "{text}");

    // One mode at Kp 1e5 (the largest gain a profile or --kp may give): far
    // past the 3036 limit.
    let v = json(&avc(&["model", "--profile", "bench_shaker", "--kp", "1e5", "--points", "2", "--json"]));
    assert!(radius_at(&v, 1e5) > 1.0);
    assert!(v["frf"].as_array().unwrap().iter().all(|r| r["sampled_stable"] == false));
    // The default gains are all below the limit: nothing marked.
    let v = json(&avc(&["model", "--profile", "bench_shaker", "--json"]));
    assert!(v["frf"].as_array().unwrap().iter().all(|r| r["sampled_stable"] == true));
    let text = stdout(&avc(&["model", "--profile", "bench_shaker"]));
    assert!(!text.contains("(unstable)") && !text.contains("unstable:"), "{text}");
    assert!(text.lines().filter(|l| l.starts_with("   ")).all(|l| !l.contains("unstable")), "{text}");
}

#[test]
fn a_negative_gain_gets_the_range_message_not_a_parser_error() {
    for kp in ["-5", "0,-5"] {
        let o = avc(&["model", "--profile", "bench_shaker", "--kp", kp]);
        assert_eq!(o.status.code(), Some(2));
        let err = stderr(&o);
        assert!(err.contains("--kp -5: gains must be in [0, 100000]"), "{kp}: {err}");
        assert!(!err.contains("unexpected argument"), "{err}");
        assert!(o.stdout.is_empty());
    }
    // The same for other numbers that may be typed negative.
    let o = avc(&["kinematics", "helix", "--radius", "-0.3", "--out", "unused.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("helix radius: must be a positive number of metres, got -0.3"),
        "{}",
        stderr(&o)
    );
    let o = avc(&["kinematics", "circle", "--frequency", "-3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("-3 Hz is outside the robot's 1.5–6.75 Hz range"), "{}", stderr(&o));
}

#[test]
fn every_list_flag_is_comma_separated() {
    // --kp, circle --frequency and fk --deg take one comma-separated value.
    let v = json(&avc(&["model", "--profile", "bench_shaker", "--kp", "0,120", "--points", "2", "--json"]));
    assert_eq!(v["frf"].as_array().unwrap().len(), 4);
    let v = json(&avc(&["kinematics", "circle", "--frequency", "3.59,4", "--json"]));
    let f: Vec<f64> = v.as_array().unwrap().iter().map(|r| r["frequency_hz"].as_f64().unwrap()).collect();
    assert_eq!(f, [3.59, 4.0]);
    // The first angle negative: still one value, not a flag.
    let v = json(&avc(&["kinematics", "fk", "--deg", "-90,0,0,0,0,0,0", "--json"]));
    // Joint 1 at −90° turns the upright arm about z: the flange stays on the axis.
    let p: Vec<f64> = serde_json::from_value(v["position"].clone()).unwrap();
    assert!(p[0].abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 1.266).abs() < 1e-12, "{p:?}");
    // Six angles: the count is named.
    let o = avc(&["kinematics", "fk", "--deg", "0,0,0,0,0,0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--deg takes the 7 joint angles") && stderr(&o).contains("got 6"));
    // Space-separated lists are refused, not half read.
    for args in [
        &["kinematics", "circle", "--frequency", "3.59", "4"][..],
        &["kinematics", "fk", "--deg", "0", "0", "0", "0", "0", "0", "0"][..],
    ] {
        let o = avc(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    // The help shows the defaults in the same syntax.
    let help = stdout(&avc(&["model", "--help"]));
    assert!(help.contains("[default: 0,260,520,1040]"), "{help}");
    let help = stdout(&avc(&["kinematics", "circle", "--help"]));
    assert!(help.contains("[default: 1.5,3.59,6.75]"), "{help}");
}

/// `bench_shaker` with its plan cut to one short sustained case, as `NAME.toml` in `dir`.
fn tiny_profile(dir: &Path, name: &str, first_mode_hz: &str, kp: &str) -> std::path::PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml");
    let text = std::fs::read_to_string(shipped).unwrap();
    let head = &text[..text.find("[[experiment]]").unwrap()];
    assert_eq!(head.matches("first_mode_hz = 3.59").count(), 1);
    let head = head.replace("first_mode_hz = 3.59", &format!("first_mode_hz = {first_mode_hz}"));
    let plan = "[[experiment]]\nname = \"decrease\"\nkind = \"sustained\"\nkp = [KP]\n\
                excitation = { kind = \"sine\", frequency_hz = 3.59, amplitude_m = 7.04e-5 }\n\
                measure = \"relative_tip\"\nexcite_s = 1.0\nrecord_s = 1.0\n";
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, head + &plan.replace("KP", kp)).unwrap();
    path
}

#[test]
fn one_mode_one_case_one_thread_in_the_singular() {
    let dir = tempfile::tempdir().unwrap();
    let profile = tiny_profile(dir.path(), "tiny", "3.59", "0.0");
    let out = dir.path().join("out");
    let o = avc(&[
        "--headless",
        "--profile",
        profile.to_str().unwrap(),
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains(", 1 mode\n"), "{text}");
    assert!(text.contains("\n1 case, ") && text.contains(" on 1 thread;"), "{text}");
    assert!(!text.contains("1 modes") && !text.contains("1 threads") && !text.contains("1 cases"), "{text}");
    // Two cases on two threads: the plural.
    let profile = tiny_profile(&dir.path().join("two"), "tiny", "3.59", "0.0, 60.0");
    let out2 = dir.path().join("out2");
    let o = avc(&[
        "--headless",
        "--profile",
        profile.to_str().unwrap(),
        "--jobs",
        "2",
        "--out",
        out2.to_str().unwrap(),
    ]);
    let text = stdout(&o);
    assert!(text.contains("\n2 cases, ") && text.contains(" on 2 threads;"), "{text}");
}

#[test]
fn json_never_prints_negative_zero() {
    // At zero joints the orientation's roll and pitch come out as −0.0 from
    // atan2 of signed zeros.
    let o = avc(&["kinematics", "fk", "--deg", "0,0,0,0,0,0,0", "--json"]);
    let text = stdout(&o);
    assert!(o.status.success());
    assert!(!text.contains("-0.0"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["rpy_deg"][0], 0.0);
    let text = stdout(&avc(&["model", "--profile", "bench_shaker", "--kp", "0,1e5", "--json"]));
    assert!(!text.contains("-0.0,") && !text.contains("-0.0\n"), "{text}");
}

#[test]
fn the_profile_help_gives_the_lookup_order_and_the_lookup_follows_it() {
    for args in [&["model", "--help"][..], &["--help"][..]] {
        let help = stdout(&avc(args));
        let (env, cwd, krate) = (
            help.find("$AVC_PROFILES"),
            help.find("./profiles"),
            help.find("the profiles built into avc-tui"),
        );
        assert!(env.is_some() && cwd.is_some() && krate.is_some(), "{help}");
        assert!(env < cwd && cwd < krate, "{help}");
    }
    // Three copies of `tiny` that differ in their calibrated first mode: one
    // in $AVC_PROFILES, one in ./profiles; the binary has none built in, so
    // use the shipped bench_shaker for the last step.
    let root = tempfile::tempdir().unwrap();
    let env_dir = root.path().join("env");
    let cwd = root.path().join("work");
    tiny_profile(&env_dir, "tiny", "4.0", "0.0");
    tiny_profile(&cwd.join("profiles"), "tiny", "5.0", "0.0");
    let first_mode = |o: Output| json(&o)["natural_frequency_hz"].as_f64().unwrap();
    let both = avc_in(Some(&cwd), &[("AVC_PROFILES", &env_dir)], &["model", "--profile", "tiny", "--json"]);
    assert!((first_mode(both) - 4.0).abs() < 1e-9, "$AVC_PROFILES first");
    let local = avc_in(Some(&cwd), &[], &["model", "--profile", "tiny", "--json"]);
    assert!((first_mode(local) - 5.0).abs() < 1e-9, "then ./profiles");
    let shipped = avc_in(Some(&cwd), &[], &["model", "--profile", "bench_shaker", "--json"]);
    assert!((first_mode(shipped) - 3.59).abs() < 1e-9, "then the built-in profiles");
}
