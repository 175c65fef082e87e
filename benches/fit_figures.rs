//! `avc-tui fit --figures` on bench_shaker end to end (issue 20: under 5 s
//! on this machine, the same fitted values): the command of
//! docs/identification.md, `--free zeta1,base_amplitude_m,volts_per_tip_metre,corner_hz`,
//! its default cap of 100 Nelder–Mead iterations, on every core (a trial's
//! headless runs share the workers, as the command runs them).
//!
//! `cargo bench --bench fit_figures`

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

use avc_tui::identify::figures::{
    applicable, current_values, fit_figures, FigureSet, FiguresOptions, Unknown,
};
use avc_tui::profile::load_profile;

fn fit(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let set =
        FigureSet::from_file(&root.join("profiles/data/paper_figures.toml")).expect("the shipped figures");
    let profile = load_profile("bench_shaker").expect("shipped profile");
    let (figures, _) = applicable(&profile, &set);
    let free = ["zeta1", "base_amplitude_m", "volts_per_tip_metre", "corner_hz"]
        .map(|n| Unknown::from_name(n).expect("an unknown"))
        .to_vec();
    let options = FiguresOptions { free, start: current_values(&profile).expect("values"), max_iters: 100 };
    let dir = root.join("profiles");
    // The fit the README of benches quotes: 187 trials, the shipped values.
    let once = fit_figures(&profile, &dir, &figures, &options).expect("fits");
    assert_eq!(once.evaluations, 187, "{once:?}");
    let mut group = c.benchmark_group("fit --figures");
    group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(50));
    group.bench_function("bench_shaker, 4 unknowns, 100 iterations", |b| {
        b.iter(|| fit_figures(&profile, &dir, &figures, &options).expect("fits"))
    });
    group.finish();
}

criterion_group!(benches, fit);
criterion_main!(benches);
