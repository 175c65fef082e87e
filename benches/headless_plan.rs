//! The whole shipped `bench_shaker` plan (Figs 5 and 7: 120 settling runs and
//! 8 sustained runs, 10 016 s simulated), headless, with its files written.
//! Target: under 3 s wall on this machine. `cargo bench --bench headless_plan`.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

use avc_tui::headless::{run_plan, HeadlessOptions};
use avc_tui::profile::{load_profile, resolve_profile_path};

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
    group.finish();
}

criterion_group!(benches, whole_plan);
criterion_main!(benches);
