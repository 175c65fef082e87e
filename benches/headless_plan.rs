//! Headless plans end to end, with their files written to a temporary directory.
//!
//! - The whole shipped `bench_shaker` plan (Figs 5 and 7: 120 settling runs
//!   and 8 sustained runs, 10 016 s simulated) on every core. Target: under
//!   0.3 s wall on this machine (issue 13).
//! - A sustained-resonance plan of 13 gains × 50 s at 1500 Hz (975 000 control
//!   ticks, a CSV per gain at 100 Hz) on one thread: criterion's throughput is
//!   case-ticks per second. Target: ≥ 12 M/s, within 1.5× of the loop alone
//!   (`benches/control_tick.rs`).
//! - The shipped `kuka_circle` plan (Figs 13 and 16: 8 sustained gains on a
//!   3.59 Hz circle, the adaptive circle sweep at 3 gains, 4.3 M control
//!   ticks) and the shipped `bench_shaker` plan, each on one thread: the
//!   throughput is control ticks per second. Target (issue 20): the robot's at
//!   ≥ 25 % of the shaker's in the same run.
//!
//! `cargo bench --bench headless_plan -- --warm-up-time 1 --measurement-time 5`

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use avc_tui::headless::{run_plan, HeadlessOptions};
use avc_tui::profile::{load_profile, resolve_profile_path, ExperimentKind, Profile};

/// Gains of the sustained plan: bench_shaker's settling gains up to 1040.
const SUSTAINED_GAINS: [f64; 13] =
    [0.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 160.0, 200.0, 240.0, 360.0, 520.0, 1040.0];

/// bench_shaker's `decrease` experiment (3.59 Hz sine, 40 s + 10 s) at 13 gains, alone.
fn sustained_plan() -> Profile {
    let mut profile = load_profile("bench_shaker").expect("shipped profile");
    let mut e = profile
        .experiments
        .iter()
        .find(|e| e.kind == ExperimentKind::Sustained)
        .cloned()
        .expect("bench_shaker has a sustained experiment");
    assert_eq!(e.excite_s.unwrap_or(0.0) + e.record_s.unwrap_or(0.0), 50.0, "50 s per case");
    e.kp = SUSTAINED_GAINS.to_vec();
    profile.experiments = vec![e];
    assert_eq!(profile.controller.sample_rate_hz, 1500.0);
    profile
}

fn whole_plan(c: &mut Criterion) {
    let profile = load_profile("bench_shaker").expect("shipped profile");
    let path = resolve_profile_path("bench_shaker").expect("path");
    let out = tempfile::tempdir().expect("temp dir");
    let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let options = HeadlessOptions { out_dir: out.path().join("run"), jobs, progress: false };
    let mut group = c.benchmark_group("headless");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("bench_shaker whole plan", |b| {
        b.iter(|| run_plan(&profile, &path, &options).expect("plan"))
    });

    let sustained = sustained_plan();
    let one = HeadlessOptions { out_dir: out.path().join("sustained"), jobs: 1, progress: false };
    let ticks = (SUSTAINED_GAINS.len() as f64 * 50.0 * 1500.0) as u64;
    let summary = run_plan(&sustained, &path, &one).expect("plan");
    assert_eq!(summary.run.control_ticks, ticks, "13 cases × 75 000 ticks");
    group.throughput(Throughput::Elements(ticks));
    group.bench_function("sustained 13 gains x 50 s, one thread", |b| {
        b.iter(|| run_plan(&sustained, &path, &one).expect("plan"))
    });

    // The robot plan beside the shaker plan, one thread each, throughput in
    // control ticks (the plan's own count, as its summary gives it).
    for name in ["kuka_circle", "bench_shaker"] {
        let profile = load_profile(name).expect("shipped profile");
        let path = resolve_profile_path(name).expect("path");
        let one = HeadlessOptions { out_dir: out.path().join(format!("{name}-1")), jobs: 1, progress: false };
        let ticks = run_plan(&profile, &path, &one).expect("plan").run.control_ticks;
        group.throughput(Throughput::Elements(ticks));
        group.bench_function(format!("{name} whole plan, one thread"), |b| {
            b.iter(|| run_plan(&profile, &path, &one).expect("plan"))
        });
    }
    group.finish();
}

criterion_group!(benches, whole_plan);
criterion_main!(benches);
