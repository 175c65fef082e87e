//! Fuzzing kept in the tests (issue 8): arbitrary bytes, and structured
//! mutations of the shipped profiles and recordings, fed to the loader, the
//! validator and the cost estimate, in process and through the binary.
//!
//! Properties:
//! - nothing panics, whatever the input;
//! - a profile the loader accepts has a finite plan: every duration, count
//!   and rate is bounded, so its estimate is a finite number of seconds and
//!   ticks (no saturation), and its model builds with finite modes;
//! - a recording that parses holds finite, increasing times; it is only
//!   turned into a motion when the estimate is within the caps, and then
//!   within the memory estimated;
//! - the binary refuses (exit 2, never 1 or a panic's 101, nothing created,
//!   no raw control character on stderr) every profile the loader refuses,
//!   in both modes, and with `--headless` every accepted plan over the caps.
//!
//! Case counts are modest so `cargo test` stays fast: `PROPTEST_CASES=N`
//! (default 256) for arbitrary bytes, half of it for mutated profiles (each
//! accepted one costs a finite-element solve), a quarter for recordings
//! (each accepted one becomes a robot motion), an eighth through the binary.

use std::path::{Path, PathBuf};

use avc_tui::excitation::CsvMotion;
use avc_tui::headless::cost::{estimate, CostCaps, Recording};
use avc_tui::model::build::build_model;
use avc_tui::profile::load::parse_profile;
use avc_tui::robot::joints_csv::parse_joints_csv;
use proptest::prelude::*;
use proptest::sample::Index;
use toml::Value;

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(256)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped profiles' text, with their paths (recordings resolve beside them).
fn shipped() -> Vec<(PathBuf, String)> {
    let mut out: Vec<(PathBuf, String)> = std::fs::read_dir(root().join("profiles"))
        .expect("profiles/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("readable");
            (p, text)
        })
        .collect();
    out.sort();
    out
}

/// One step to a leaf of a TOML document.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn leaves(v: &Value, path: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                path.push(Step::Key(k.clone()));
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            out.push(path.clone()); // the array itself can be mutated too
            for (i, x) in a.iter().enumerate() {
                path.push(Step::Index(i));
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn at<'a>(v: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Step::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Step::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// What a mutation does to the chosen leaf.
#[derive(Debug, Clone)]
enum Mutation {
    Float(f64),
    Int(i64),
    Text(String),
    Remove,
    /// An array: repeat its first element this many times.
    Grow(usize),
}

fn extreme_float() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(5e-324),
        Just(1e-300),
        Just(1e300),
        Just(f64::MAX),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e6),
        Just(1e9),
        -1e4..1e4f64,
        any::<f64>(),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => extreme_float().prop_map(Mutation::Float),
        2 => prop_oneof![
            Just(0i64),
            Just(-1),
            Just(1),
            Just(i64::MAX),
            Just(i64::MIN),
            Just(2_147_483_647),
            Just(1_000_000),
            any::<i64>()
        ]
        .prop_map(Mutation::Int),
        2 => prop_oneof![
            Just(String::new()),
            Just("\u{1b}[31mred\u{7}".to_string()),
            Just("x".repeat(250)),
            Just("settling_time".to_string()),
            Just("../../etc/passwd".to_string()),
            Just("data/helix_joints.csv".to_string()),
            "[ -~\u{1b}\u{0}\n\r\u{feff}é]{0,40}",
        ]
        .prop_map(Mutation::Text),
        1 => Just(Mutation::Remove),
        1 => (2usize..200).prop_map(Mutation::Grow),
    ]
}

/// `text` with one leaf mutated, or the text unchanged when the mutation
/// does not apply.
fn mutate(text: &str, pick: &Index, m: &Mutation) -> String {
    let Ok(mut doc) = text.parse::<toml::Table>().map(Value::Table) else { return text.to_string() };
    let mut all = Vec::new();
    leaves(&doc, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return text.to_string();
    }
    let path = all[pick.index(all.len())].clone();
    match m {
        Mutation::Remove => {
            if let (Some((last, parent)), true) = (path.split_last(), !path.is_empty()) {
                match (at(&mut doc, parent), last) {
                    (Some(Value::Table(t)), Step::Key(k)) => {
                        t.remove(k);
                    }
                    (Some(Value::Array(a)), Step::Index(i)) if *i < a.len() => {
                        a.remove(*i);
                    }
                    _ => {}
                }
            }
        }
        other => {
            if let Some(v) = at(&mut doc, &path) {
                match other {
                    Mutation::Float(x) => *v = Value::Float(*x),
                    Mutation::Int(n) => *v = Value::Integer(*n),
                    Mutation::Text(s) => *v = Value::String(s.clone()),
                    Mutation::Grow(n) => {
                        if let Value::Array(a) = v {
                            if let Some(first) = a.first().cloned() {
                                a.extend(std::iter::repeat_n(first, *n));
                            }
                        }
                    }
                    Mutation::Remove => {}
                }
            }
        }
    }
    toml::to_string(&doc).unwrap_or_else(|_| text.to_string())
}

/// The recordings the plan names, as the estimate needs them (`None` where
/// a file does not parse: the loader or the headless preflight refuses it).
fn recordings(p: &avc_tui::profile::Profile, base: &Path) -> Vec<Option<Recording>> {
    avc_tui::headless::cost::read_recordings(p, base).unwrap_or_default()
}

/// The in-process properties of one profile text (module docs).
fn check_profile(text: &str, path: &Path) -> Result<(), TestCaseError> {
    let Ok(p) = parse_profile(text, path) else { return Ok(()) };
    let base = path.parent().unwrap_or(Path::new("."));
    let cost = estimate(&p, &recordings(&p, base), 2);
    prop_assert!(cost.simulated_s.is_finite(), "accepted plan with non-finite length: {cost:?}");
    prop_assert!(cost.control_ticks < u64::MAX / 2, "accepted plan with saturated ticks: {cost:?}");
    prop_assert!(cost.peak_memory_bytes < u64::MAX / 2 && cost.output_bytes < u64::MAX / 2, "{cost:?}");
    // The loader has built the model once already (its derived checks);
    // building it here again costs a debug-build FE solve per case, so only
    // every eighth accepted profile is rebuilt and inspected.
    if cost.control_ticks.is_multiple_of(8) {
        let model = build_model(&p);
        prop_assert!(model.is_ok(), "accepted profile whose model fails: {:?}", model.err());
        if let Ok(m) = model {
            for mode in &m.modes {
                prop_assert!(
                    mode.frequency_hz.is_finite() && mode.damping_ratio > 0.0 && mode.damping_ratio < 1.0
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_loaders(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let text = String::from_utf8_lossy(&bytes);
        let path = root().join("profiles/fuzz.toml");
        check_profile(&text, &path)?;
        if let Ok(m) = CsvMotion::parse(&text, Path::new("fuzz.csv")) {
            prop_assert!(m.len() >= 2 && m.span_s() > 0.0 && m.span_s().is_finite());
        }
        if let Ok(s) = parse_joints_csv(&text, Path::new("fuzz.csv")) {
            prop_assert!(s.times_s.windows(2).all(|w| w[1] > w[0]) && s.times_s.iter().all(|t| t.is_finite()));
        }
    }

}

proptest! {
    // Every accepted profile costs a debug-build FE solve in the loader: half the cases.
    #![proptest_config(ProptestConfig { cases: (cases() / 2).max(1), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_shipped_profiles_are_accepted_only_with_a_finite_plan(
        which in any::<Index>(),
        pick in any::<Index>(),
        m in mutation(),
        second in proptest::option::of((any::<Index>(), mutation())),
    ) {
        let profiles = shipped();
        let (path, text) = &profiles[which.index(profiles.len())];
        let mut text = mutate(text, &pick, &m);
        if let Some((pick2, m2)) = &second {
            text = mutate(&text, pick2, m2);
        }
        check_profile(&text, path)?;
    }

}

/// `kuka_helix` with its recording renamed `rec.csv`, parsed once.
fn kuka_helix() -> &'static avc_tui::profile::Profile {
    static P: std::sync::OnceLock<avc_tui::profile::Profile> = std::sync::OnceLock::new();
    P.get_or_init(|| {
        let text = std::fs::read_to_string(root().join("profiles/kuka_helix.toml")).expect("kuka_helix");
        let text = text.replace("data/helix_joints.csv", "../profiles/data/helix_joints.csv");
        parse_profile(&text, &root().join("tests/kuka_helix.toml")).expect("kuka_helix loads")
    })
}

proptest! {
    // Each accepted recording is turned into a robot motion (20 000 samples
    // of forward kinematics in a debug build): a quarter of the cases.
    #![proptest_config(ProptestConfig { cases: (cases() / 4).max(1), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_recordings_are_refused_or_bounded(
        row in any::<Index>(),
        column in 0usize..8,
        value in extreme_float(),
        swap in any::<bool>(),
        bom in any::<bool>(),
    ) {
        let text = std::fs::read_to_string(root().join("profiles/data/helix_joints.csv")).expect("recording");
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let r = 1 + row.index(lines.len() - 1);
        let mut fields: Vec<String> = lines[r].split(',').map(str::to_string).collect();
        fields[column] = format!("{value:e}");
        lines[r] = fields.join(",");
        if swap && r + 1 < lines.len() {
            lines.swap(r, r + 1);
        }
        let mut text = lines.join("\n");
        if bom {
            text.insert(0, '\u{feff}');
        }
        let Ok(s) = parse_joints_csv(&text, Path::new("rec.csv")) else { return Ok(()) };
        let span = s.times_s[s.times_s.len() - 1] - s.times_s[0];
        prop_assert!(span.is_finite() && span > 0.0);
        // As the headless run does: the estimate first, the motion only within the caps.
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::write(dir.path().join("rec.csv"), &text).expect("write");
        let mut p = kuka_helix().clone();
        for e in &mut p.experiments {
            if let avc_tui::profile::Excitation::JointCsv { path } = &mut e.excitation {
                *path = "rec.csv".into();
            }
        }
        let Ok(recs) = avc_tui::headless::cost::read_recordings(&p, dir.path()) else { return Ok(()) };
        let cost = estimate(&p, &recs, 2);
        if cost.check(&CostCaps::default()).is_ok() {
            let robot = p.robot.as_ref().expect("kuka_helix has a robot");
            // Either refused (a spline outside Table 1) or built: never a panic.
            let _ = avc_tui::robot::base::joint_csv_motion(robot, &dir.path().join("rec.csv"));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: (cases() / 8).max(1), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn the_binary_refuses_what_the_loader_and_the_caps_refuse(
        which in any::<Index>(),
        pick in any::<Index>(),
        m in mutation(),
    ) {
        let profiles = shipped();
        let (path, text) = &profiles[which.index(profiles.len())];
        let text = mutate(text, &pick, &m);
        // In a temporary directory with a copy of the recordings, so that
        // the shipped profiles' relative paths resolve (nothing is written
        // into profiles/, which other tests list).
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::create_dir(dir.path().join("data")).expect("data dir");
        for entry in std::fs::read_dir(path.parent().expect("profiles/").join("data")).expect("profiles/data") {
            let from = entry.expect("entry").path();
            std::fs::copy(&from, dir.path().join("data").join(from.file_name().expect("name"))).expect("copy");
        }
        let file = dir.path().join("fuzzed.toml");
        std::fs::write(&file, &text).expect("write");
        let accepted = parse_profile(&text, &file).ok();
        // Over the caps: refused by the headless preflight, before running.
        let over_caps = accepted.as_ref().is_some_and(|p| {
            let recs = avc_tui::headless::cost::read_recordings(p, dir.path()).unwrap_or_default();
            estimate(p, &recs, 2).check(&CostCaps::default()).is_err()
        });
        // An accepted profile within the caps would have `model` print its
        // full report and `--headless` run its plan: seconds each in a debug
        // build, so those are left to tests/model_cli.rs and the acceptance
        // tests. Every refusal is checked here, in both modes.
        let mut modes: Vec<Vec<String>> = Vec::new();
        let path_arg = file.to_str().expect("utf-8").to_string();
        if accepted.is_none() {
            modes.push(vec!["model".into(), "--profile".into(), path_arg.clone()]);
        }
        let out_dir = dir.path().join("out");
        if accepted.is_none() || over_caps {
            let out_arg = out_dir.to_str().expect("utf-8").to_string();
            modes.push(vec!["--headless".into(), "--profile".into(), path_arg, "--out".into(), out_arg]);
        }
        for args in modes {
            let out = std::process::Command::new(BIN)
                .args(&args)
                .env_remove("AVC_PROFILES")
                .output()
                .expect("the binary runs");
            let stderr = String::from_utf8_lossy(&out.stderr);
            prop_assert_eq!(out.status.code(), Some(2), "{:?}: {}", args, stderr);
            prop_assert!(
                !out.stderr.iter().any(|&b| b < 0x20 && b != b'\n' && b != b'\t'),
                "raw control character on stderr: {:?}",
                stderr
            );
            prop_assert!(!out_dir.exists(), "a refused run created its output directory");
        }
    }
}

/// Every numeric leaf of every shipped profile set, one at a time, to each
/// extreme a random mutation reaches only rarely (the smallest subnormal, a
/// tiny and a huge normal number): an accepted profile still has a finite,
/// bounded plan. A regression test for a subnormal that once made a plan
/// of infinite length pass validation.
#[test]
fn every_leaf_at_an_extreme_is_refused_or_bounded() {
    for (path, text) in shipped() {
        let doc = text.parse::<toml::Table>().map(Value::Table).expect("shipped profile parses");
        let mut all = Vec::new();
        leaves(&doc, &mut Vec::new(), &mut all);
        for leaf in &all {
            let mut probe = doc.clone();
            if !matches!(at(&mut probe, leaf), Some(Value::Float(_) | Value::Integer(_))) {
                continue;
            }
            for x in [5e-324, 1e-300, 1e300] {
                let mut d = doc.clone();
                *at(&mut d, leaf).expect("leaf") = Value::Float(x);
                let mutated = toml::to_string(&d).expect("serialises");
                if let Err(e) = check_profile(&mutated, &path) {
                    panic!("{} with {leaf:?} = {x:e}: {e}", path.display());
                }
            }
        }
    }
}

/// A recording in the program's format: 40 rows at 1 kHz of a 4 Hz sine.
fn small_recording() -> Vec<String> {
    let mut lines = vec!["time_s,base_m,tip_m,sensor0_read_V,sensor1_read_V".to_string()];
    for k in 0..40 {
        let t = k as f64 / 1000.0;
        let b = 1e-4 * (std::f64::consts::TAU * 4.0 * t).sin();
        lines.push(format!("{t},{b},{},0.1,-0.1", 3.0 * b));
    }
    lines
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    /// `fit`'s recordings: a cell at an extreme, rows swapped, a BOM, a
    /// column renamed. Refused, or finite, increasing and within each
    /// column's range.
    #[test]
    fn mutated_fit_recordings_are_refused_or_bounded(
        row in any::<Index>(),
        column in 0usize..5,
        value in extreme_float(),
        swap in any::<bool>(),
        bom in any::<bool>(),
        rename in proptest::option::of("[a-z_]{0,12}"),
    ) {
        let mut lines = small_recording();
        let r = 1 + row.index(lines.len() - 1);
        let mut fields: Vec<String> = lines[r].split(',').map(str::to_string).collect();
        fields[column] = format!("{value:e}");
        lines[r] = fields.join(",");
        if swap && r + 1 < lines.len() {
            lines.swap(r, r + 1);
        }
        if let Some(name) = rename {
            let mut header: Vec<String> = lines[0].split(',').map(str::to_string).collect();
            header[column] = name;
            lines[0] = header.join(",");
        }
        let mut text = lines.join("\n");
        if bom {
            text.insert(0, '\u{feff}');
        }
        let Ok(rec) = avc_tui::identify::Recording::parse(&text, Path::new("r.csv")) else { return Ok(()) };
        prop_assert!(rec.time_s.windows(2).all(|w| w[1] > w[0]));
        prop_assert!(rec.time_s.iter().all(|t| t.is_finite() && t.abs() <= 1e6));
        for v in rec.base_m.iter().chain(&rec.tip_m).chain(&rec.relative_tip_m) {
            prop_assert!(v.is_finite() && v.abs() <= 4.0, "{v}");
        }
        for v in rec.sensor0_read_v.iter().chain(&rec.sensor1_read_v) {
            prop_assert!(v.is_finite() && v.abs() <= 1e3, "{v}");
        }
    }

    /// The figures file: one leaf of the shipped file mutated. Refused with
    /// a line, or every figure within its ranges.
    #[test]
    fn mutated_figures_files_are_refused_or_bounded(pick in any::<Index>(), m in mutation()) {
        use avc_tui::identify::figures::FigureSet;
        let text = std::fs::read_to_string(root().join("profiles/data/paper_figures.toml")).expect("figures");
        let text = mutate(&text, &pick, &m);
        match FigureSet::parse(&text, Path::new("f.toml")) {
            Ok(set) => {
                for f in &set.figures {
                    prop_assert!(f.value.is_finite() && f.value > 0.0 && f.value <= 3600.0, "{f:?}");
                    prop_assert!((0.0..=1e5).contains(&f.kp), "{f:?}");
                    prop_assert!(f.band_m.is_none_or(|b| b > 0.0 && b <= 1.0), "{f:?}");
                    prop_assert!(f.id.chars().count() <= 64 && f.line >= 1, "{f:?}");
                }
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("f.toml:"), "{e}");
                prop_assert!(e.len() < 2000, "a short message: {} bytes", e.len());
            }
        }
    }
}

/// A value for a flag: a number at an extreme, a list, text, or nothing.
fn flag_value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => extreme_float().prop_map(|v| format!("{v}")),
        1 => (extreme_float(), extreme_float()).prop_map(|(a, b)| format!("{a},{b}")),
        1 => prop_oneof![
            Just(String::new()),
            Just("none,zeta1".to_string()),
            Just("zeta1= 5".to_string()),
            Just("zeta1=1e23".to_string()),
            Just("\u{1b}[31m".to_string()),
            Just("x".repeat(5000)),
            "[ -~]{0,12}",
        ],
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: (cases() / 4).max(1), failure_persistence: None, ..ProptestConfig::default() })]

    /// Every subcommand's value flags, one at a time, at an extreme value,
    /// through the binary: never a panic's 101, never a raw control
    /// character on stderr, and the exit status the README's table gives.
    /// Each command is set up so that, whatever the flag, it ends quickly:
    /// `fit` reads a recording too short for its sweep (exit 2 if the flag
    /// passes), `--headless` a profile without experiments (exit 2).
    #[test]
    fn every_subcommand_flag_at_an_extreme_is_refused_or_runs(which in any::<Index>(), value in flag_value()) {
        let dir = tempfile::tempdir().expect("temp dir");
        let rec = dir.path().join("r_kp0.csv");
        std::fs::write(&rec, small_recording().join("\n")).expect("recording");
        let empty = dir.path().join("empty.toml");
        let fixture = std::fs::read_to_string(root().join("tests/fixtures/reference_bench.toml")).expect("fixture");
        std::fs::write(&empty, fixture).expect("profile");
        let out = dir.path().join("x.toml");
        // A robot figure only: nothing applies to bench_shaker, so a `fit
        // --figures` whose flags pass stops there (exit 2) instead of fitting.
        let figs = dir.path().join("figures.toml");
        std::fs::write(
            &figs,
            "[[figure]]\nid = \"r\"\nquantity = \"natural_frequency\"\nvalue = 3.59\nunit = \"Hz\"\n\
             bench = \"robot\"\nkp = 0.0\nsource = \"t\"\n",
        )
        .expect("figures");
        let (rec, empty, out) = (rec.to_str().expect("utf-8"), empty.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
        let figs = figs.to_str().expect("utf-8");
        let fit = ["fit", "--profile", "bench_sweep", "--recording", rec, "--out", out];
        let figures = ["fit", "--figures", figs, "--profile", "bench_shaker", "--out", out];
        let headless = ["--headless", "--profile", empty, "--out", out];
        // (command, flag, the statuses it may end with)
        let table: Vec<(Vec<&str>, &str, &[i32])> = vec![
            (vec!["model", "--profile", "bench_shaker", "--points", "3"], "--kp", &[0, 2]),
            (vec!["model", "--profile", "bench_shaker", "--points", "3"], "--from-hz", &[0, 2]),
            (vec!["model", "--profile", "bench_shaker", "--points", "3"], "--to-hz", &[0, 2]),
            (vec!["model", "--profile", "bench_shaker"], "--points", &[0, 2]),
            (vec!["model", "--profile", "bench_shaker", "--points", "3"], "--modes", &[0, 2]),
            (vec!["model", "--profile", "bench_shaker", "--points", "3"], "--lambda-re", &[0, 2]),
            (vec!["model", "--profile", "bench_shaker", "--points", "3"], "--lambda-img", &[0, 2]),
            (vec!["kinematics", "fk"], "--deg", &[0, 2]),
            (vec!["kinematics", "circle"], "--frequency", &[0, 1, 2]),
            (vec!["kinematics", "circle"], "--radius-at-ref", &[0, 1, 2]),
            (vec!["kinematics", "circle"], "--ref-frequency", &[0, 1, 2]),
            (vec!["kinematics", "helix", "--out", "/proc/self/x/h.csv"], "--duration", &[2]),
            (vec!["kinematics", "helix", "--out", "/proc/self/x/h.csv"], "--rate", &[2]),
            (vec!["kinematics", "helix", "--out", "/proc/self/x/h.csv"], "--radius", &[2]),
            (fit.to_vec(), "--chirp-bins", &[2]),
            (fit.to_vec(), "--chirp-band", &[2]),
            (fit.to_vec(), "--experiment", &[2]),
            (fit.to_vec(), "--summary", &[2]),
            (figures.to_vec(), "--start", &[2]),
            (figures.to_vec(), "--free", &[0, 2]),
            (figures.to_vec(), "--max-iters", &[2]),
            (figures.to_vec(), "--take", &[2]),
            (headless.to_vec(), "--jobs", &[2]),
            (headless.to_vec(), "--allow-ticks", &[2]),
            (headless.to_vec(), "--allow-memory-mb", &[2]),
        ];
        let (base, flag, allowed) = &table[which.index(table.len())];
        let mut args: Vec<String> = base.iter().map(|s| s.to_string()).collect();
        // `--take` needs `--values-from`.
        if *flag == "--take" {
            args.extend(["--values-from".into(), "bench_shaker".into()]);
        }
        args.push(format!("{flag}={value}"));
        let o = std::process::Command::new(BIN)
            .args(&args)
            .current_dir(root())
            .env_remove("AVC_PROFILES")
            .stdin(std::process::Stdio::null())
            .output()
            .expect("the binary runs");
        let stderr = String::from_utf8_lossy(&o.stderr);
        let code = o.status.code().unwrap_or(-1);
        prop_assert!(allowed.contains(&code), "{:?}: exit {} {}", args, code, stderr);
        prop_assert!(
            !o.stderr.iter().any(|&b| b < 0x20 && b != b'\n' && b != b'\t'),
            "raw control character on stderr: {:?}",
            stderr
        );
        prop_assert!(stderr.len() < 20_000, "{:?}: {} bytes of stderr", args, stderr.len());
    }
}
