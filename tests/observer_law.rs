//! The observer law (issue 25, docs/control-laws.md): its clamps, its
//! fall-back to P, and its settling on bench_shaker's twin against P's, with
//! the observer's model on the plant and off it.
//!
//! The settling runs are the headless plan (the twin is deterministic: no
//! noise, fixed stop phases), cut to the settling experiment at the gains
//! asked and a 10 s record (a phase counts as settled after 2 s inside the
//! band either way, so the times are those of the 40 s record of the
//! shipped plan).

use avc_tui::bench::SensorReading;
use avc_tui::control::{Controller, LawStatus};
use avc_tui::headless::{run_plan, HeadlessOptions, ResultRow};
use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, resolve_profile_path, ControlLaw, ObserverModel, Profile};
use proptest::prelude::*;

fn shaker(law: ControlLaw, observer: ObserverModel, kps: &[f64]) -> Profile {
    let mut p = load_profile("bench_shaker").expect("shipped profile");
    p.controller.law = law;
    p.controller.observer = observer;
    p.experiments.retain(|e| e.name == "settling");
    let e = &mut p.experiments[0];
    e.kp = kps.to_vec();
    e.record_s = Some(10.0);
    e.reference = None;
    p
}

fn settle(p: &Profile) -> Vec<ResultRow> {
    let out = tempfile::tempdir().expect("temp dir");
    let options = HeadlessOptions { out_dir: out.path().join("run"), jobs: 2, progress: false };
    let path = resolve_profile_path("bench_shaker").expect("path");
    run_plan(p, &path, &options).expect("plan runs").results
}

fn observer_model(f1: f64, zeta1: f64, gain: f64, corner: f64) -> ObserverModel {
    ObserverModel { f1_scale: f1, zeta1_scale: zeta1, sensor_gain_scale: gain, corner_scale: corner }
}

fn mean(r: &ResultRow) -> f64 {
    r.settling_time_s.unwrap_or(f64::INFINITY)
}

/// The law's controller for bench_shaker at gain `kp`, limit `limit`.
fn observer_controller(kp: f64, limit: f64) -> Controller {
    let mut p = load_profile("bench_shaker").expect("shipped profile");
    p.controller.law = ControlLaw::Observer;
    p.controller.actuator_limit_v = limit;
    let model = build_model(&p).expect("model");
    let mut c = Controller::for_profile(&model, &p).expect("observer controller");
    c.set_kp(kp).expect("gain");
    c
}

fn reading() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -20.0f64..20.0,
        1 => Just(0.0),
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, f64::MIN_POSITIVE]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    /// Whatever the readings (NaN, ±∞, huge, in and out of the dead zone)
    /// and whatever the gain and limit, the observer law's commands are
    /// inside `[0, limit]` on both channels, and 0 V while disarmed; its
    /// status stays well defined.
    #[test]
    fn observer_commands_never_leave_their_limits(
        kp in prop_oneof![0.0f64..5000.0, Just(0.0), Just(1e6)],
        limit in prop_oneof![0.0f64..=350.0, Just(350.0), Just(0.0)],
        readings in prop::collection::vec((reading(), reading()), 1..400),
        arm_at in 0usize..50,
    ) {
        let mut c = observer_controller(kp, limit);
        for (i, (a, b)) in readings.iter().enumerate() {
            if i == arm_at {
                c.arm();
            }
            let cmd = c.command(&SensorReading { volts: [*a, *b] });
            for v in cmd.volts {
                prop_assert!((0.0..=limit).contains(&v), "{v} V outside [0, {limit}] at tick {i}");
            }
            if i < arm_at {
                prop_assert_eq!(cmd.volts, [0.0, 0.0]);
            }
            prop_assert!(!matches!(c.law_status(), LawStatus::P));
        }
    }
}

/// The clamps by hand: a reading of 3 V at Kp 200 asks for 600 V on channel 0
/// (P would too), which the 350 V limit holds; channel 1 gets 0 V; the
/// observer's estimate after one 3 V reading cannot exceed the reading plus
/// one ADC step (9.8 mV), so nothing beyond `Kp·3.01 V` is ever asked even
/// below the limit.
#[test]
fn observer_clamps_by_hand() {
    let mut c = observer_controller(200.0, 350.0);
    c.arm();
    let cmd = c.command(&SensorReading { volts: [3.0, 0.0] });
    assert_eq!(cmd.volts, [350.0, 0.0]);
    let mut c = observer_controller(10.0, 350.0);
    c.arm();
    let cmd = c.command(&SensorReading { volts: [3.0, 0.0] });
    assert!(cmd.volts[0] >= 0.0 && cmd.volts[0] <= 10.0 * (3.0 + 2.0 * 0.0098), "{:?}", cmd.volts);
    assert_eq!(cmd.volts[1], 0.0);
    // Disarmed: 0 V on both, whatever the reading.
    c.disarm();
    assert_eq!(c.command(&SensorReading { volts: [f64::INFINITY, 5.0] }).volts, [0.0, 0.0]);
}

/// A model far off the plant (the sensor gain at half the twin's): the
/// readings disagree with the observer, it falls back to P in every stop
/// phase, says so in the results (each phase's fall-back time and a note),
/// and the link still settles, as under P.
#[test]
fn a_mismatched_model_falls_back_to_p_and_says_so() {
    let kps = [240.0];
    let rows = settle(&shaker(ControlLaw::Observer, observer_model(1.0, 1.0, 0.5, 1.0), &kps));
    let r = &rows[0];
    assert_eq!(r.fell_back_phases, Some(8), "{r:?}");
    assert!(r.notes.iter().any(|n| n.contains("fell back to P") && n.contains("8 of 8")), "{:?}", r.notes);
    assert_eq!(r.unsettled_phases, Some(0));
    // P on the same plan, for the comparison: within a second of it (the
    // fall-back comes a fraction of a second after the stop).
    let p = settle(&shaker(ControlLaw::P, ObserverModel::default(), &kps));
    assert!((mean(r) - mean(&p[0])).abs() < 1.0, "observer fallen back {} s, P {} s", mean(r), mean(&p[0]));
    // The nominal observer on the same plan does not fall back.
    let nominal = settle(&shaker(ControlLaw::Observer, ObserverModel::default(), &kps));
    assert_eq!(nominal[0].fell_back_phases, None, "{:?}", nominal[0]);
}

/// The frames say it too: after a trip every frame's status is `FellBack`
/// (latched), and re-arming gives the observer a fresh start.
#[test]
fn the_fall_back_is_latched_until_the_next_arming() {
    let mut c = observer_controller(240.0, 350.0);
    c.arm();
    // Readings that no oscillation of the model explains: 5 V and 0 V on
    // alternate samples.
    for k in 0..3000 {
        let v = if k % 2 == 0 { 5.0 } else { 0.0 };
        c.command(&SensorReading { volts: [v, 0.0] });
    }
    let LawStatus::FellBack { since_s, .. } = c.law_status() else { panic!("{:?}", c.law_status()) };
    assert!(since_s > 0.0 && since_s < 2.0, "{since_s}");
    // Fallen back, the commands are P's on the reading: 240 × 1 V.
    assert_eq!(c.command(&SensorReading { volts: [1.0, 0.0] }).volts, [240.0, 0.0]);
    assert!(c.law_status().fell_back());
    c.disarm();
    c.arm();
    assert!(matches!(c.law_status(), LawStatus::Observer { .. }), "{:?}", c.law_status());
}

/// Acceptance, nominal model: the observer's mean settling never worse than
/// P's at any gain; ≤ 0.6 s from Kp 240 up; at Kp 120 at the floor of
/// proportional control on this twin (a precision rectifier, no dead zone,
/// gives 0.603 s there: docs/control-laws.md), with no unsettled phase.
#[test]
fn acceptance_nominal_observer_against_p() {
    let kps = [120.0, 240.0, 520.0, 1040.0];
    let obs = settle(&shaker(ControlLaw::Observer, ObserverModel::default(), &kps));
    let p = settle(&shaker(ControlLaw::P, ObserverModel::default(), &kps));
    for (o, p) in obs.iter().zip(&p) {
        assert_eq!(o.kp, p.kp);
        assert_eq!(o.unsettled_phases, Some(0), "{o:?}");
        assert!(mean(o) <= mean(p), "Kp {}: observer {} s, P {} s", o.kp, mean(o), mean(p));
        let bound = 0.6;
        assert!(mean(o) <= bound, "Kp {}: observer {} s > {bound} s", o.kp, mean(o));
    }
}

/// Acceptance, the observer's model off the plant: ±5 % sensor gain, ±2 %
/// f1, ×0.5 and ×2 ζ1, ±10 % corner, one at a time and the four worst
/// corners: mean ≤ 1.0 s, no unsettled phase, no fall-back, at 120, 240 and 520.
#[test]
fn acceptance_mismatched_models_within_tolerance() {
    let kps = [120.0, 240.0, 520.0];
    let cases = [
        observer_model(1.0, 1.0, 1.05, 1.0),
        observer_model(1.0, 1.0, 0.95, 1.0),
        observer_model(1.02, 1.0, 1.0, 1.0),
        observer_model(0.98, 1.0, 1.0, 1.0),
        observer_model(1.0, 0.5, 1.0, 1.0),
        observer_model(1.0, 2.0, 1.0, 1.0),
        observer_model(1.0, 1.0, 1.0, 1.1),
        observer_model(1.0, 1.0, 1.0, 0.9),
        observer_model(1.02, 2.0, 1.05, 1.1),
        observer_model(0.98, 2.0, 1.05, 1.1),
        observer_model(1.02, 0.5, 0.95, 0.9),
        observer_model(0.98, 0.5, 0.95, 0.9),
    ];
    let mut failures = Vec::new();
    for m in cases {
        for r in settle(&shaker(ControlLaw::Observer, m, &kps)) {
            if !(mean(&r) <= 1.0 && r.unsettled_phases == Some(0) && r.fell_back_phases.is_none()) {
                failures.push(format!("{m:?} at Kp {}: {r:?}", r.kp));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// P is the default law and the defaults are not written back: a profile
/// written out again (`profile.toml` of a run, the commissioning
/// fingerprint) is what it was before the law existed.
#[test]
fn p_is_the_default_and_defaults_are_not_written() {
    let p = load_profile("bench_shaker").expect("shipped profile");
    assert_eq!(p.controller.law, ControlLaw::P);
    assert!(p.controller.observer.is_nominal());
    let text = toml::to_string(&p.controller).expect("serialises");
    assert!(!text.contains("law") && !text.contains("observer"), "{text}");
    let mut o = p.controller.clone();
    o.law = ControlLaw::Observer;
    o.observer.f1_scale = 1.02;
    let text = toml::to_string(&o).expect("serialises");
    assert!(text.contains("law = \"observer\"") && text.contains("f1_scale = 1.02"), "{text}");
}
