//! A copy of the binary alone runs the shipped profiles: they and their data
//! files are built in (`src/profile/builtin.rs`), looked up after
//! `$AVC_PROFILES` and `./profiles`, and nothing the program prints or writes
//! names the directory it was built in.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Command, Output, Stdio};

const MANIFEST_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// Held while a copy of the binary is written and while a child is
/// started: a child forked while another test's copy is still open for
/// writing inherits that descriptor until its own exec, and an exec of the
/// copy in that window fails with ETXTBSY ("Text file busy"; seen once in
/// five runs on a loaded machine). `spawn` returns once the child has
/// exec'd, so no inherited descriptor outlives the lock.
static FORK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The binary copied into `dir/bin`, run from `cwd` with HOME in `dir` and
/// no `$AVC_PROFILES`: no clone of the crate is on any path it looks at.
fn run_copy(dir: &Path, cwd: &Path, args: &[&str]) -> Output {
    let bin = dir.join("bin/avc-tui");
    let child = {
        let _fork = FORK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if !bin.exists() {
            std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
            std::fs::copy(env!("CARGO_BIN_EXE_avc-tui"), &bin).unwrap();
        }
        Command::new(&bin)
            .args(args)
            .current_dir(cwd)
            .env_remove("AVC_PROFILES")
            .env_remove("XDG_STATE_HOME")
            .env("HOME", dir.join("home"))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    child.wait_with_output().unwrap()
}

/// The binary holds no lookup of the crate's own `profiles/` directory.
#[test]
fn the_binary_does_not_hold_the_crate_s_profiles_directory() {
    let bytes = std::fs::read(env!("CARGO_BIN_EXE_avc-tui")).unwrap();
    let needle = format!("{MANIFEST_DIR}/profiles");
    assert!(!bytes.windows(needle.len()).any(|w| w == needle.as_bytes()), "the binary contains {needle}");
}

#[test]
fn a_copied_binary_runs_a_shipped_profile_from_an_empty_directory() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path().join("empty");
    std::fs::create_dir_all(&cwd).unwrap();
    let o = run_copy(dir.path(), &cwd, &["--headless", "--profile", "bench_shaker", "--jobs", "2"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stderr}");
    let out = cwd.join("out/bench_shaker");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["profile_file"], "built-in:bench_shaker");
    let header = std::fs::read_to_string(out.join("profile.toml")).unwrap();
    let first = header.lines().next().unwrap();
    assert!(
        first.starts_with("# bench_shaker resolved by avc-tui ")
            && first.ends_with(" from built-in:bench_shaker"),
        "{first}"
    );
    // Nothing printed or written names the build directory.
    for (what, text) in [("stdout", stdout.to_string()), ("stderr", stderr.to_string())] {
        assert!(!text.contains(MANIFEST_DIR), "{what} names {MANIFEST_DIR}:\n{text}");
    }
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
        assert!(!text.contains(MANIFEST_DIR), "{} names {MANIFEST_DIR}", p.display());
    }
    let help = run_copy(dir.path(), &cwd, &["--help"]);
    assert!(help.status.success());
    assert!(!String::from_utf8_lossy(&help.stdout).contains(MANIFEST_DIR), "--help names {MANIFEST_DIR}");
}

#[test]
fn a_profile_on_disk_comes_before_the_built_in_one_and_reads_its_data_beside_itself() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path().join("work");
    std::fs::create_dir_all(cwd.join("profiles")).unwrap();
    // kuka_helix copied without its data/: the file on disk is the one used,
    // and its data file is looked for beside it, not taken from the binary.
    std::fs::copy(
        Path::new(MANIFEST_DIR).join("profiles/kuka_helix.toml"),
        cwd.join("profiles/kuka_helix.toml"),
    )
    .unwrap();
    let o = run_copy(dir.path(), &cwd, &["--headless", "--profile", "kuka_helix"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("profiles/kuka_helix.toml") && stderr.contains("profiles/data/helix_joints.csv"),
        "{stderr}"
    );
    assert!(!cwd.join("out").exists());
    // The same name found nowhere on disk is the built-in profile, whose
    // data file comes from the binary (the model loads it without a run).
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let o = run_copy(dir.path(), &elsewhere, &["model", "--profile", "kuka_helix"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // An unknown name lists the built-in profiles among the available ones.
    let o = run_copy(dir.path(), &elsewhere, &["model", "--profile", "no_such"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("looked for no_such.toml in profiles and among the profiles built into avc-tui")
            && stderr.contains("available profiles: bench_dspace, bench_shaker, bench_sweep, kuka_circle, kuka_helix, kuka_impulse"),
        "{stderr}"
    );
}
