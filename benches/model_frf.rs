//! Building the model from a profile and evaluating a 500-point FRF at four
//! gains (issue: target under 5 ms). `cargo bench --bench model_frf`.

use criterion::{criterion_group, criterion_main, Criterion};

use avc_tui::model::build::build_model;
use avc_tui::model::frf::{linear_grid, ContinuousLoop};
use avc_tui::model::sampled::SampledLoop;
use avc_tui::profile::load_profile;

fn model_and_frf(c: &mut Criterion) {
    let profile = load_profile("bench_shaker").expect("shipped profile");
    let freqs = linear_grid(1.5, 6.75, 500).expect("grid");
    let kps = [0.0, 260.0, 520.0, 1040.0];
    let period = 1.0 / profile.controller.sample_rate_hz;
    c.bench_function("build_model bench_shaker", |b| b.iter(|| build_model(&profile).expect("model")));
    c.bench_function("build + continuous FRF 500 pts x 4 gains", |b| {
        b.iter(|| {
            let model = build_model(&profile).expect("model");
            ContinuousLoop::new(&model).sweep(&kps, &freqs)
        })
    });
    c.bench_function("build + sampled FRF 500 pts x 4 gains", |b| {
        b.iter(|| {
            let model = build_model(&profile).expect("model");
            SampledLoop::new(&model, period).expect("loop").sweep(&kps, &freqs)
        })
    });
    let mut three = profile.clone();
    three.model.modes = 3;
    c.bench_function("build + sampled FRF 500 pts x 4 gains, 3 modes", |b| {
        b.iter(|| {
            let model = build_model(&three).expect("model");
            SampledLoop::new(&model, period).expect("loop").sweep(&kps, &freqs)
        })
    });
}

criterion_group!(benches, model_and_frf);
criterion_main!(benches);
