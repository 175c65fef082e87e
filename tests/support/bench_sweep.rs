//! `profiles/bench_sweep.toml` up to its `[sensor_circuit]` (link, patches,
//! tip, model), with ζ1 set to a test's true value: the start of the
//! profiles the identification tests simulate recordings from.

/// The link part of bench_sweep with `damping_ratios = [zeta1, 0.01, 0.01]`,
/// whatever ζ1 the shipped calibration gives.
pub fn link_with_zeta1(zeta1: f64) -> String {
    let base = include_str!("../../profiles/bench_sweep.toml");
    let head = &base[..base.find("[sensor_circuit]").expect("bench_sweep has [sensor_circuit]")];
    let head: String = head
        .lines()
        .map(|l| {
            if l.starts_with("damping_ratios") {
                format!("damping_ratios = [{zeta1}, 0.01, 0.01]\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert!(head.contains(&format!("damping_ratios = [{zeta1}")), "bench_sweep's damping line changed");
    head
}
