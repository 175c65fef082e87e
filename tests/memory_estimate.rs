//! The headless cost estimate's peak memory bounds the real peak (issue 21:
//! a plan with a 2 M-row joints recording printed "peak memory ≤ 210.2 MB"
//! and peaked at 516 MB). Measured on the binary: the largest resident set
//! of the children of this test process (`getrusage(RUSAGE_CHILDREN)`), so
//! this file holds this one test and runs one child at a time.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

#[test]
fn the_memory_estimate_bounds_the_peak_of_a_run_with_a_large_joints_recording() {
    let dir = tempfile::tempdir().unwrap();
    // kuka_helix's plan on a recording of 600 000 rows (17 MB, a quarter of
    // the input cap, a hundred times the shipped helix): the robot at its
    // mount pose, one row a millisecond (10 minutes of motion).
    let rows = 600_000;
    let mut csv = String::with_capacity(rows * 32);
    csv.push_str("time_s,a1_deg,a2_deg,a3_deg,a4_deg,a5_deg,a6_deg,a7_deg\n");
    for k in 0..rows {
        csv.push_str(&format!("{},90,45,0,-90,0,-45,-90\n", k as f64 / 1000.0));
    }
    std::fs::write(dir.path().join("big.csv"), &csv).unwrap();
    let shipped =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/kuka_helix.toml"))
            .unwrap();
    let text = shipped.replacen("path = \"data/helix_joints.csv\"", "path = \"big.csv\"", 1).replacen(
        "record_s = 22.0",
        "record_s = 1.0",
        1,
    );
    assert!(text.contains("big.csv") && text.contains("record_s = 1.0"), "the plan is edited");
    let profile = dir.path().join("big.toml");
    std::fs::write(&profile, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .args(["--headless", "--json", "--jobs", "2", "--allow-memory-mb", "4096", "--profile"])
        .arg(&profile)
        .arg("--out")
        .arg(dir.path().join("out"))
        .env_remove("AVC_PROFILES")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let estimated = summary["cost"]["peak_memory_bytes"].as_u64().unwrap();
    let usage = nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_CHILDREN).unwrap();
    let measured = usage.max_rss() as u64 * 1024; // kB on Linux
    assert!(measured <= estimated, "peak {measured} B, estimated at most {estimated} B");
    // And the estimate is an estimate, not a refusal of everything: within
    // a factor of three of what the run took.
    assert!(estimated <= 3 * measured, "estimated {estimated} B for a peak of {measured} B");
}
