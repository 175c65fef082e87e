//! Which mode the sampled loop loses first on the shipped bench, against a
//! hand estimate (model notes §3: "with more modes and the sample delay, the
//! second mode can be destabilised at modest gain").

use avc_tui::model::build::build_model;
use avc_tui::model::sampled::{equivalent_continuous_pole, SampledLoop};
use avc_tui::profile::load_profile;

#[test]
fn the_second_mode_goes_unstable_through_the_delay_and_the_third_does_not() {
    let mut p = load_profile("bench_shaker").expect("shipped profile");
    p.model.modes = 3;
    let model = build_model(&p).expect("model");
    let t = 1.0 / p.controller.sample_rate_hz;
    let three = SampledLoop::new(&model, t).expect("loop");
    let limit = three.stability_limit(1e6).expect("search").expect("a finite limit with three modes");

    // Hand estimate for mode 2 alone. Above its corner the sensor reads
    // v ≈ −s₂(1 − jω_c/ω)P, and the ZOH plus the one-sample delay lag the
    // command by θ = 1.5ωT; the loop's added damping force is then
    // −Kp χ₂ s₂ (θ − ω_c/ω) Ṗ/ω, which cancels 2ζ₂ω₂Ṗ at
    // Kp = 2ζ₂ω₂² / (χ₂ s₂ (θ − ω_c/ω₂)).
    let m2 = model.modes[1];
    let w2 = m2.omega();
    let theta = 1.5 * w2 * t;
    let lead = model.sensor_corner_rad_s / w2;
    let estimate =
        2.0 * m2.damping_ratio * w2 * w2 / (m2.actuator_coupling * m2.sensor_sensitivity * (theta - lead));
    assert!((limit / estimate - 1.0).abs() < 0.2, "limit {limit} vs estimate {estimate}");

    // Just past the limit the pole outside the unit circle is mode 2's.
    let z = three.closed_loop_poles(limit * 1.001).expect("poles");
    let outside: Vec<_> = z.iter().filter(|p| p.norm() > 1.0 && p.im > 0.0).collect();
    assert_eq!(outside.len(), 1, "{z:?}");
    let pole = equivalent_continuous_pole(*outside[0], t).expect("pole");
    assert!(
        (pole.natural_frequency_hz / m2.frequency_hz - 1.0).abs() < 0.35,
        "{pole:?} vs mode 2 {}",
        m2.frequency_hz
    );

    // Without mode 2 (modes 1 and 3) the loop stays stable well past it:
    // the third mode's opposite-signed coupling turns the delay into damping.
    let mut one_three = model.clone();
    one_three.modes.remove(1);
    let lp = SampledLoop::new(&one_three, t).expect("loop");
    assert!(lp.spectral_radius(5.0 * limit).expect("radius") < 1.0);
}
