//! Measuring from the TUI: a settling measurement driven through `update`
//! (keys and telemetry) on bench_shaker's simulated bench, simulated clock,
//! no terminal, gives exactly the headless result for the same gain and
//! stop phase; repeats build the mean; aborting leaves the bench safe and
//! the history unchanged.

mod tui_harness;

use avc_tui::bench::Bench;
use avc_tui::experiment::settling::SettlingResult;
use avc_tui::headless::cases::{run_one, Case, CaseKind, CaseOutcome};
use avc_tui::measure::SpreadStats;
use avc_tui::model::build::build_model;
use avc_tui::tui::measure::{MeasureState, Request};
use avc_tui::tui::Effect;
use ratatui::crossterm::event::KeyCode;
use tui_harness::{bench_is_safe, Harness, COLOR};

/// The settling result headless gives for bench_shaker at `kp`, stop phase `index` of 8.
fn headless_settling(h: &Harness, kp: f64, index: usize) -> SettlingResult {
    let model = build_model(&h.profile).expect("model");
    let experiment = h.profile.experiments.iter().position(|e| e.name == "settling").expect("settling");
    let phase = std::f64::consts::TAU * index as f64 / 8.0;
    let case = Case {
        experiment,
        kp,
        kind: CaseKind::Settling { phase_index: index, phase_rad: Some(phase) },
        reference_only: false,
        csv_rate_hz: None,
        end_when_settled: false,
    };
    match run_one(&h.profile, &model, &h.base_dir, &case).expect("headless case").outcome {
        CaseOutcome::Settling(r) => r,
        other => panic!("not a settling outcome: {other:?}"),
    }
}

#[test]
fn tui_settling_equals_headless_and_repeats_build_the_mean() {
    let mut h = Harness::new(COLOR, (120, 40));
    assert_eq!(h.app.kp_applied, 120.0);
    let effects = h.key(KeyCode::Char('S'));
    assert!(
        matches!(effects.as_slice(), [Effect::StartMeasurement(Request::Settling { kp, phase_index: 0, .. })] if *kp == 120.0),
        "{effects:?}"
    );
    // Exciting until the stop at 144 cycles of 3.59 Hz (40.11 s), then decaying.
    h.run(20.0);
    assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::Exciting));
    h.run(21.0);
    assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::Decaying));
    h.run_until_done(60.0);
    assert_eq!(h.app.history.len(), 1);
    let tui: SettlingResult = serde_json::from_value(h.app.history[0].result.clone()).expect("result");
    let headless = headless_settling(&h, 120.0, 0);
    assert_eq!(tui, headless, "the TUI's measurement is the headless one");
    let t0 = tui.settling_time_s.expect("settles at Kp 120");
    // Independent sanity: with control it settles far faster than the free
    // decay from 6.7 mm to 0.35 mm, ln(6.7/0.35)/(ζ ω) = 2.95/(0.005764·2π·3.59) = 22.7 s.
    assert!(t0 > 0.0 && t0 < 22.7 / 2.0, "{t0}");
    assert!(matches!(h.app.measure.as_ref().map(|m| &m.state), Some(MeasureState::Done(_))));
    assert!(!h.lp.controller().is_armed(), "disarmed at the end");

    // The next S takes the next stop phase (45°): also the headless number.
    let effects = h.key(KeyCode::Char('S'));
    assert!(matches!(
        effects.as_slice(),
        [Effect::StartMeasurement(Request::Settling { phase_index: 1, .. })]
    ));
    h.run_until_done(100.0);
    let tui1: SettlingResult = serde_json::from_value(h.app.history[1].result.clone()).expect("result");
    // Started at a later loop time: the same case up to the round-off of the time origin.
    let headless1 = headless_settling(&h, 120.0, 1);
    let (a, b) = (tui1.settling_time_s.expect("settles"), headless1.settling_time_s.expect("settles"));
    assert!((a - b).abs() <= 1.0 / 1500.0 + 1e-9, "{a} vs {b}");
    let rows = avc_tui::tui::measure::settling_by_gain(&h.app.history);
    assert_eq!(rows.len(), 1);
    let expect = SpreadStats::from_values(&[t0, a]).expect("stats");
    assert_eq!(rows[0].1, Some(expect));
    assert_eq!(rows[0].2, 0, "none unsettled");
}

#[test]
fn aborting_by_key_disarm_or_stop_leaves_the_bench_safe_and_the_history_unchanged() {
    for key in ['c', 'd', 's'] {
        let mut h = Harness::new(COLOR, (80, 24));
        h.key(KeyCode::Char('S'));
        h.run(42.0); // past the stop: armed and decaying
        assert!(h.lp.controller().is_armed(), "control on after the stop");
        assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::Decaying));
        h.key(KeyCode::Char(key));
        assert!(
            matches!(h.app.measure.as_ref().map(|m| &m.state), Some(MeasureState::Aborted(_))),
            "{key}: {:?}",
            h.app.measure
        );
        assert!(h.procedure.is_none(), "{key}: the procedure ended");
        assert!(h.app.history.is_empty(), "{key}: nothing in the history");
        bench_is_safe(&mut h);
        // A later result (none comes) or frames do not change that.
        h.run(1.0);
        assert!(h.app.history.is_empty());
    }
    // Quit while measuring: the loop is stopped safe, nothing recorded.
    let mut h = Harness::new(COLOR, (80, 24));
    h.key(KeyCode::Char('S'));
    h.run(42.0);
    h.key(KeyCode::Char('q'));
    assert!(h.key(KeyCode::Char('y')).contains(&Effect::Quit));
    assert!(h.app.quit && h.app.history.is_empty());
    bench_is_safe(&mut h);
}

#[test]
fn a_second_measurement_waits_and_excitation_keys_are_refused_while_measuring() {
    let mut h = Harness::new(COLOR, (80, 24));
    h.key(KeyCode::Char('S'));
    h.run(1.0);
    assert!(h.key(KeyCode::Char('S')).is_empty());
    assert!(h.key(KeyCode::Char('P')).is_empty());
    assert!(h.key(KeyCode::Char('x')).is_empty());
    assert!(h.key(KeyCode::Enter).is_empty());
    assert!(h.app.notice.as_ref().is_some_and(|n| n.text.contains("c aborts")));
}

#[test]
fn percentage_decrease_from_the_tui_matches_headless() {
    let mut h = Harness::new(COLOR, (80, 24));
    let effects = h.key(KeyCode::Char('P'));
    assert!(
        matches!(effects.as_slice(), [Effect::StartMeasurement(Request::Sustained { kp, .. })] if *kp == 0.0),
        "the Kp 0 reference first: {effects:?}"
    );
    h.run_until_done(200.0);
    assert_eq!(h.app.history.len(), 2, "Kp 0 and Kp 120");
    let model = build_model(&h.profile).expect("model");
    let experiment = h.profile.experiments.iter().position(|e| e.name == "decrease").expect("decrease");
    let headless = |kp: f64| {
        let case = Case {
            experiment,
            kp,
            kind: CaseKind::Sustained,
            reference_only: false,
            csv_rate_hz: None,
            end_when_settled: false,
        };
        match run_one(&h.profile, &model, &h.base_dir, &case).expect("case").outcome {
            CaseOutcome::Sustained(r) => r,
            other => panic!("{other:?}"),
        }
    };
    let (r0, r120) = (headless(0.0), headless(120.0));
    let tui0: avc_tui::experiment::sustained::SustainedResult =
        serde_json::from_value(h.app.history[0].result.clone()).expect("result");
    assert_eq!(tui0, r0, "the Kp 0 reference is the headless one");
    let expect = avc_tui::measure::percent_decrease(r0.amplitude, r120.amplitude).expect("decrease");
    let got = h.app.history[1].value.expect("a decrease");
    // The Kp 120 run starts with the beam still ringing from the Kp 0 run
    // (headless starts it at rest); 40 s of excitation under control bury that.
    assert!((got - expect).abs() < 0.05, "{got} % vs headless {expect} %");
    assert!(expect > 50.0 && expect < 100.0, "{expect}");
    // A second P reuses the reference: one run only.
    let effects = h.key(KeyCode::Char('P'));
    assert!(
        matches!(effects.as_slice(), [Effect::StartMeasurement(Request::Sustained { kp, .. })] if *kp == 120.0)
    );
}

#[test]
fn real_bench_the_end_of_an_external_motion_is_detected_from_the_envelope() {
    // The harness's bench is simulated, but the UI is told it is real: the
    // keys cannot drive the base, so the "external shaker" is set on the
    // loop directly, as an operator's shaker would move the base.
    let mut h = Harness::new(COLOR, (80, 24));
    h.app.config.simulated = false;
    let sine = avc_tui::excitation::Sine::new(3.59, 7.04e-5).expect("sine");
    h.lp.bench_mut().set_base_motion(Some(Box::new(sine))).expect("shaker on");
    h.run(10.0);
    assert!(h.key(KeyCode::Char('S')).is_empty(), "armed as trigger: nothing sent yet");
    assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::WaitingTrigger));
    // The shaker keeps going: no detection in 20 s of steady forcing.
    h.run(20.0);
    assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::WaitingTrigger));
    assert!(!h.effects.iter().any(|e| matches!(e, Effect::StartMeasurement(_))));
    // The operator stops the shaker at t = 30 s; the free decay (ζ = 0.0058)
    // loses 7 % per two-period block: detected 3 to 5 blocks (1.7..2.8 s) later.
    h.lp.bench_mut().set_base_motion(None).expect("shaker off");
    let stop_s = h.lp.time_s();
    let mut waited = 0.0;
    while h.app.measure.as_ref().is_some_and(|m| m.state == MeasureState::WaitingTrigger) && waited < 5.0 {
        h.run(0.1);
        waited += 0.1;
    }
    let started: Vec<_> = h.effects.iter().filter(|e| matches!(e, Effect::StartMeasurement(_))).collect();
    assert!(
        matches!(started.as_slice(), [Effect::StartMeasurement(Request::StoppedNow { kp, .. })] if *kp == 120.0),
        "{started:?}"
    );
    let m = h.app.measure.as_ref().expect("measurement");
    assert_eq!(m.state, MeasureState::Decaying);
    let delay = m.started_s - stop_s;
    assert!(delay > 1.0 && delay < 2.9, "detected {delay} s after the stop");
    assert!(h.app.notice.as_ref().is_some_and(|n| n.text.contains("DETECTED")));
    // Control is on and the settling is timed on the sensor reading.
    assert!(h.lp.controller().is_armed());
    h.run_until_done(40.0);
    assert_eq!(h.app.history.len(), 1);
    assert!(h.app.history[0].on.contains("sensor reading"), "{}", h.app.history[0].on);
    assert!(h.app.history[0].value.is_some(), "settles under control");
}
