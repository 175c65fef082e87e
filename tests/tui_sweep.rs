//! The stepped-sine sweep from the TUI: driven through `update` (keys and
//! telemetry) on bench_sweep's simulated bench, simulated clock, no
//! terminal. Its points arrive while it runs (each one the procedure's own),
//! its result is exactly the headless sweep for the same profile and gain,
//! and aborting it leaves the bench safe and the history unchanged.

mod tui_harness;

use avc_tui::experiment::sweep::SweepResult;
use avc_tui::headless::cases::{run_one, Case, CaseKind, CaseOutcome};
use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, Excitation, Profile};
use avc_tui::tui::app::Screen;
use avc_tui::tui::measure::{MeasureState, Request};
use avc_tui::tui::Effect;
use ratatui::crossterm::event::KeyCode;
use tui_harness::{bench_is_safe, Harness, COLOR};

/// bench_sweep with a shorter grid (10 steps of 8 s around the first mode,
/// up to 20 points): the same procedure, minutes of loop time instead of 24.
/// At Kp 520 the first mode's time constant is well under the 6 s settle
/// (the settle ≥ 4 τ rule holds; the test compares procedures, not physics).
fn short_sweep() -> Profile {
    let mut p = load_profile("bench_sweep").expect("bench_sweep loads");
    let e = p.experiments.iter_mut().find(|e| e.name == "frf").expect("frf experiment");
    let Excitation::SteppedSine { start_hz, stop_hz, steps, dwell_s, settle_s, .. } = &mut e.excitation
    else {
        panic!("bench_sweep's frf is a stepped sine");
    };
    (*start_hz, *stop_hz, *steps, *dwell_s, *settle_s) = (2.5, 5.0, 10, 8.0, 6.0);
    e.max_points = Some(20);
    p
}

fn headless_sweep(h: &Harness, kp: f64) -> SweepResult {
    let model = build_model(&h.profile).expect("model");
    let experiment = h.profile.experiments.iter().position(|e| e.name == "frf").expect("frf");
    let case = Case {
        experiment,
        kp,
        kind: CaseKind::Sweep,
        reference_only: false,
        csv_rate_hz: None,
        end_when_settled: false,
    };
    match run_one(&h.profile, &model, &h.base_dir, &case).expect("headless case").outcome {
        CaseOutcome::Sweep(r) => r,
        other => panic!("not a sweep outcome: {other:?}"),
    }
}

/// Select and apply `kp` with the keys (k, digits, Enter, Enter).
fn apply_kp(h: &mut Harness, kp: &str) {
    h.key(KeyCode::Char('k'));
    h.keys(kp);
    h.key(KeyCode::Enter);
    let effects = h.key(KeyCode::Enter);
    assert!(matches!(effects.as_slice(), [Effect::SetKp(_)]), "{effects:?}");
}

#[test]
fn tui_sweep_equals_headless_and_its_points_arrive_as_measured() {
    let mut h = Harness::with_profile(short_sweep(), COLOR, (120, 40));
    apply_kp(&mut h, "520");
    assert_eq!(h.app.kp_applied, 520.0);
    let effects = h.key(KeyCode::Char('e'));
    assert!(
        matches!(effects.as_slice(), [Effect::StartMeasurement(Request::Sweep { kp, .. })] if *kp == 520.0),
        "{effects:?}"
    );
    assert_eq!(h.app.screen, Screen::Frf, "the sweep shows on the FRF screen");
    assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::Sweeping));
    // Step by step: after 8.5 s the first step (2.5 Hz) is in, and nothing else.
    h.run(8.5);
    let v = h.app.sweep.as_ref().expect("a sweep view");
    assert_eq!(v.points.len(), 1, "{:?}", v.points);
    assert!((v.points[0].frequency_hz - 2.5).abs() < 1e-12);
    assert!((v.measuring_hz.expect("stepping") - 2.5 - 2.5 / 9.0).abs() < 1e-9, "the second grid step");
    // Every snapshot seen while it runs is a subset of the final points.
    let mut seen: Vec<Vec<avc_tui::experiment::sweep::SweepPoint>> = Vec::new();
    let mut t = 0.0;
    while h.app.measuring() && t < 400.0 {
        h.run(4.0);
        t += 4.0;
        if let Some(v) = &h.app.sweep {
            if v.running() && seen.last().is_none_or(|s| s.len() != v.points.len()) {
                seen.push(v.points.clone());
            }
        }
    }
    assert!(!h.app.measuring(), "the sweep ended");
    assert!(seen.len() >= 10, "points arrived one step at a time: {} updates", seen.len());
    assert!(seen.windows(2).all(|w| w[1].len() == w[0].len() + 1), "one point per step");
    let tui: SweepResult = serde_json::from_value(h.app.history[0].result.clone()).expect("result");
    for s in &seen {
        assert!(s.iter().all(|p| tui.points.contains(p)), "a live point is the procedure's own");
    }
    let headless = headless_sweep(&h, 520.0);
    assert_eq!(tui, headless, "the TUI's sweep is the headless one");
    assert_eq!(h.app.history.len(), 1);
    assert_eq!(h.app.history[0].kind, "sweep");
    let v = h.app.sweep.as_ref().expect("view");
    assert_eq!(v.result.as_ref(), Some(&headless));
    assert_eq!(v.points, headless.points);
    // Refined beyond the grid, and the half-power analysis is shown.
    assert!(tui.points.len() > 10 && tui.refined_points > 0, "{} points", tui.points.len());
    let hp = v.half_power().expect("half-power");
    assert_eq!(h.app.history[0].value, Some(hp.damping_ratio));
    // Independent check of the physics: the first mode sits at 3.59 Hz at
    // Kp 0; the controller adds damping and moves it by a few per cent at most.
    let fnat = v.natural_hz().expect("f_n");
    assert!((fnat / 3.59 - 1.0).abs() < 0.1, "{fnat}");
    assert!(hp.damping_ratio > 0.0057, "more damping than the free decay's 0.0058: {}", hp.damping_ratio);
    assert!(!h.lp.controller().is_armed(), "disarmed at the end");
}

#[test]
fn aborting_a_sweep_by_key_disarm_stop_or_quit_leaves_the_bench_safe_and_the_history_unchanged() {
    for key in ['c', 'd', 's', 'q'] {
        let mut h = Harness::with_profile(short_sweep(), COLOR, (80, 24));
        apply_kp(&mut h, "520");
        h.key(KeyCode::Char('e'));
        h.run(20.0);
        assert!(h.lp.controller().is_armed(), "control on during the sweep");
        assert_eq!(h.app.sweep.as_ref().map(|v| v.points.len()), Some(2));
        if key == 'q' {
            h.key(KeyCode::Char('q'));
            assert!(h.key(KeyCode::Char('y')).contains(&Effect::Quit));
            assert!(h.app.quit);
        } else {
            h.key(KeyCode::Char(key));
            assert!(
                matches!(h.app.measure.as_ref().map(|m| &m.state), Some(MeasureState::Aborted(_))),
                "{key}: {:?}",
                h.app.measure
            );
            let v = h.app.sweep.as_ref().expect("view");
            assert!(v.aborted.is_some() && !v.running(), "{key}: the view says aborted");
            assert!(h.procedure.is_none(), "{key}: the procedure ended");
        }
        assert!(h.app.history.is_empty(), "{key}: nothing in the history");
        bench_is_safe(&mut h);
        h.run(1.0);
        assert!(h.app.history.is_empty());
        assert_eq!(h.app.sweep.as_ref().map(|v| v.points.len()), Some(2), "{key}: no late points");
    }
}

#[test]
fn the_sweep_key_explains_itself_where_it_cannot_run() {
    // bench_shaker has no sweep experiment.
    let mut h = Harness::new(COLOR, (80, 24));
    assert!(h.key(KeyCode::Char('e')).is_empty());
    assert!(h.app.notice.as_ref().is_some_and(|n| n.text.contains("no sweep experiment")));
    // A real bench: the shaker is external.
    let mut h = Harness::with_profile(short_sweep(), COLOR, (80, 24));
    h.app.config.simulated = false;
    assert!(h.key(KeyCode::Char('e')).is_empty());
    assert!(h.app.notice.as_ref().is_some_and(|n| n.text.contains("needs the simulated bench")));
    assert!(h.app.measure.is_none() && h.app.sweep.is_none());
}

#[test]
fn snapshots_sweep_in_progress_with_points_then_done_with_half_power_damping() {
    use ratatui::style::{Color, Modifier};
    use tui_harness::{find, text};
    let mut h = Harness::with_profile(short_sweep(), COLOR, (120, 40));
    apply_kp(&mut h, "520");
    h.key(KeyCode::Char('e'));
    h.run(44.5); // five grid steps in
    let s = h.render(120, 40);
    insta::assert_snapshot!("sweep_in_progress_120x40", s.backend());
    let buf = s.backend().buffer();
    let screen = text(buf);
    assert!(screen.contains("measured Kp 520: 5 of 10..20 pts, now 3.889 Hz"), "the sixth step: {screen}");
    // The measured points are dots over the curves. On this Pi chain the
    // sensor reading is half-wave and clipped (Kp 520 is near the relay
    // gain 574): its sine fit explains little of the variance, so every
    // point so far is a POOR fit: yellow half blocks (a good fit is a green dot).
    let poor = buf.content().iter().filter(|c| c.symbol() == "▄" && c.fg == Color::Yellow).count();
    assert!(poor >= 5 * 2, "{poor} poor-fit marks");
    assert!(screen.contains("5 POOR"), "{screen}");
    let (x, y) = find(buf, "worst fit").expect("fit line");
    assert_eq!((buf[(x, y)].fg, buf[(x, y)].bg), (Color::Black, Color::Yellow));
    let (x, y) = find(buf, "measured Kp 520").expect("progress line");
    assert_eq!(buf[(x, y)].fg, Color::Green);
    assert!(buf[(x, y)].modifier.contains(Modifier::BOLD));
    let small = h.render(80, 24);
    insta::assert_snapshot!("sweep_in_progress_80x24", small.backend());
    assert!(text(small.backend().buffer()).contains("measured Kp 520"));

    h.run_until_done(400.0);
    let s = h.render(120, 40);
    insta::assert_snapshot!("sweep_done_with_half_power_120x40", s.backend());
    let buf = s.backend().buffer();
    let screen = text(buf);
    let r = h.app.sweep.as_ref().and_then(|v| v.result.clone()).expect("result");
    let hp = r.half_power.expect("half-power");
    let line = format!(
        "half-power f_n {:.3} Hz damping {:.4}",
        r.natural_frequency_hz.expect("f_n"),
        hp.damping_ratio
    );
    assert!(screen.contains(&line), "{line} in\n{screen}");
    let (x, y) = find(buf, "half-power f_n").expect("half-power line");
    // Resolved: the good style; not resolved: the warning style (black on yellow).
    let expect = if r.resolved { Color::Green } else { Color::Black };
    assert_eq!(buf[(x, y)].fg, expect, "resolved {}: {screen}", r.resolved);
    let marks = buf.content().iter().filter(|c| c.symbol() == "▄" && c.fg == Color::Yellow).count()
        + buf.content().iter().filter(|c| c.symbol() == "•" && c.fg == Color::Green).count();
    assert!(marks >= 2 * r.points.len().min(10), "{marks} marks");
}
