//! `update`: keys → effects (the commands the control thread gets),
//! telemetry → state, and the scope's min/max fold keeping every peak.

mod tui_harness;

use avc_tui::control::{Frame, StopReason, Telemetry};
use avc_tui::tui::app::{Mode, ACTUATOR_0, SENSOR_0};
use avc_tui::tui::{update, Effect, Message};
use ratatui::crossterm::event::{KeyCode, KeyModifiers};
use tui_harness::{Harness, COLOR};

fn frame(tick: u64, sensor0: f64) -> Frame {
    Frame {
        tick,
        time_s: (tick + 1) as f64 / 1500.0,
        sensor_v: [sensor0, 0.0],
        actuator_v: [0.0, 0.0],
        truth: None,
        kp: 120.0,
        armed: false,
        law: Default::default(),
    }
}

#[test]
fn keys_give_commands() {
    let mut h = Harness::new(COLOR, (80, 24));
    assert_eq!(h.key(KeyCode::Char('a')), vec![Effect::Arm]);
    assert_eq!(h.key(KeyCode::Char('d')), vec![Effect::Disarm]);
    assert_eq!(
        h.key(KeyCode::Char('x')),
        vec![Effect::StartSine { frequency_hz: h.app.config.excitation.0, amplitude_m: 7.04e-5 }]
    );
    assert_eq!(h.key(KeyCode::Char('s')), vec![Effect::StopExcitation]);
    // The profile's experiment motions: X starts the selected one, p selects the next.
    assert_eq!(h.key(KeyCode::Char('X')), vec![Effect::StartProfileMotion(0)]);
    assert_eq!(h.app.motion_on, Some(0));
    assert!(h.key(KeyCode::Char('p')).is_empty());
    assert_eq!(h.key(KeyCode::Char('X')), vec![Effect::StartProfileMotion(1)]);
    assert!(h.key(KeyCode::Char('p')).is_empty());
    assert_eq!(h.app.motion, 0, "wraps around the 2 motions");
    assert_eq!(h.key(KeyCode::Char('s')), vec![Effect::StopExcitation]);
    assert_eq!(h.app.motion_on, None);
    // Selecting a gain sends nothing; Enter applies it. Steps of bench_shaker:
    // fine 10, coarse 100 (range 0..3040).
    // A step lands on a multiple of itself: 120 + 10 = 130; 130 + 100 = 230 → 200.
    assert!(h.key(KeyCode::Char('+')).is_empty());
    assert_eq!(h.app.kp_selected, 130.0);
    assert!(h.key(KeyCode::Char(']')).is_empty());
    assert_eq!(h.app.kp_selected, 200.0);
    assert!(h.key(KeyCode::Char('-')).is_empty());
    assert_eq!(h.key(KeyCode::Enter), vec![Effect::SetKp(190.0)]);
    assert_eq!(h.lp.controller().kp(), 190.0);
    // Ctrl-C quits at once, even armed.
    h.key(KeyCode::Char('a'));
    h.run(0.01);
    assert!(h.app.armed);
    assert_eq!(h.key_mod(KeyCode::Char('c'), KeyModifiers::CONTROL), vec![Effect::Quit]);
    assert!(h.app.quit);
}

#[test]
fn q_asks_first_while_armed() {
    let mut h = Harness::new(COLOR, (80, 24));
    // Disarmed: q quits at once.
    let mut idle = Harness::new(COLOR, (80, 24));
    assert_eq!(idle.key(KeyCode::Char('q')), vec![Effect::Quit]);
    h.key(KeyCode::Char('a'));
    h.run(0.01);
    assert!(h.key(KeyCode::Char('q')).is_empty());
    assert_eq!(h.app.mode, Mode::ConfirmQuit);
    assert!(h.key(KeyCode::Char('n')).is_empty(), "any other key stays");
    assert!(!h.app.quit);
    h.key(KeyCode::Char('q'));
    assert_eq!(h.key(KeyCode::Char('y')), vec![Effect::Quit]);
    assert!(h.app.quit);
}

#[test]
fn a_bad_typed_gain_is_refused_and_changes_nothing() {
    let mut h = Harness::new(COLOR, (80, 24));
    for bad in ["abc", "-5", "1e9", "NaN", ""] {
        h.key(KeyCode::Char('k'));
        h.keys(bad);
        assert!(h.key(KeyCode::Enter).is_empty());
        assert_eq!(h.app.kp_selected, 120.0, "{bad:?} refused");
        let n = h.app.notice.as_ref().expect("a message");
        assert!(n.text.contains("is not a gain in 0..3040"), "{}", n.text);
    }
    h.key(KeyCode::Char('k'));
    h.keys("250.5");
    h.key(KeyCode::Backspace);
    h.key(KeyCode::Enter);
    assert_eq!(h.app.kp_selected, 250.0);
    assert_eq!(h.lp.controller().kp(), 120.0, "selected, not applied");
}

#[test]
fn telemetry_updates_the_state() {
    let mut h = Harness::new(COLOR, (80, 24));
    let mut f = frame(0, 0.5);
    f.armed = true;
    f.kp = 300.0;
    f.actuator_v = [350.0, 0.0];
    update(&mut h.app, Message::Telemetry(Telemetry::Frame(f)));
    assert!(h.app.armed);
    assert_eq!(h.app.kp_applied, 300.0);
    assert_eq!(h.app.saturation.now_limit, [true, false]);
    assert_eq!(h.app.scope.fold.stats(ACTUATOR_0).map(|s| s.current), Some(350.0));
    update(&mut h.app, Message::Telemetry(Telemetry::DeadMan { silent_s: 1.2, timeout_s: 1.0 }));
    assert!(!h.app.armed);
    assert!(h.app.notice.as_ref().is_some_and(|n| n.text.contains("dead-man")));
    update(
        &mut h.app,
        Message::Telemetry(Telemetry::Rejected { command: "SetKp(-1)".into(), reason: "negative".into() }),
    );
    assert!(h.app.notice.as_ref().is_some_and(|n| n.text.contains("SetKp(-1) refused")));
    update(&mut h.app, Message::Telemetry(Telemetry::Stopped { reason: StopReason::Panicked }));
    assert!(h.app.quit);
    assert_eq!(h.app.stopped, Some(StopReason::Panicked));
}

#[test]
fn min_max_decimation_keeps_a_one_frame_peak() {
    // 10 s of frames at 1500 Hz into an 80-column screen (5 s window, 74
    // dot columns): ~100 frames per column. One frame at 9.25 V among 0.7 V.
    let mut h = Harness::new(COLOR, (80, 24));
    let columns = h.app.scope.fold.columns();
    assert!(columns < 200, "{columns}");
    let spike = 12_345;
    for tick in 0..15_000u64 {
        let v = if tick == spike { 9.25 } else { 0.7 };
        update(&mut h.app, Message::Telemetry(Telemetry::Frame(frame(tick, v))));
    }
    let s = h.app.scope.fold.stats(SENSOR_0).expect("stats");
    assert_eq!(s.peak_abs, 9.25);
    let t_spike = (spike + 1) as f64 / 1500.0;
    let col = h.app.scope.fold.iter().find(|c| c.max[SENSOR_0] == 9.25).expect("the spike's column");
    let dt = h.app.scope.fold.column_s();
    assert!((col.index as f64 * dt..(col.index + 1) as f64 * dt).contains(&t_spike));
    // And it reaches the screen: the sensor chart autoscale covers it.
    let ranges = avc_tui::tui::render::scope::auto_ranges(&h.app);
    assert!(ranges[0].1 >= 9.25, "{ranges:?}");
}
