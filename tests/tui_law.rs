//! The control law from the terminal UI (issue 25): `g` switches P and the
//! observer law while disarmed, the loop runs the law chosen, the header says
//! which, and the predictions (stability limit, FRF panel) follow it. Armed,
//! measuring, or where the run offers no observer, `g` changes nothing and
//! says why.
//!
//! Driven through `update` on bench_shaker's simulated loop.

mod tui_harness;

use avc_tui::control::LawStatus;
use avc_tui::tui::Theme;
use ratatui::crossterm::event::KeyCode;
use tui_harness::{text, Harness};

const THEME: Theme = Theme { color: true, braille: true };

fn notice(h: &Harness) -> String {
    h.app.notice.as_ref().map(|n| n.text.clone()).unwrap_or_default()
}

/// `g` disarmed: the loop's controller runs the observer, every frame says
/// so, the header shows it, and the FRF panel's curve at the selected gain
/// is the observer loop's (it differs from P's; Kp 0 is the open loop
/// either way). `g` again: back to P, the header as it was.
#[test]
fn g_switches_the_law_while_disarmed() {
    let mut h = Harness::new(THEME, (120, 40));
    let p_curve = h.app.frf.at_kp.clone();
    let p_open = h.app.frf.open.clone();
    let p_header = text(h.render(120, 40).backend().buffer()).lines().next().unwrap().to_string();
    assert!(!p_header.contains("observer"), "{p_header}");

    h.key(KeyCode::Char('g'));
    assert!(notice(&h).starts_with("law: observer"), "{}", notice(&h));
    assert!(h.app.predictor.observer_law());
    assert!(matches!(h.lp.controller().law_status(), LawStatus::Observer { .. }));
    // A fresh estimate from rest: two periods of the first mode (0.56 s)
    // before it has authority, P on the reading meanwhile, and the header says so.
    h.run(0.2);
    let header = text(h.render(120, 40).backend().buffer()).lines().next().unwrap().to_string();
    assert!(header.contains(" observer, authority 0 % "), "{header}");
    h.run(0.8);
    assert!(
        matches!(h.app.latest.as_ref().map(|f| f.law), Some(LawStatus::Observer { authority, .. }) if authority == 1.0)
    );
    let header = text(h.render(120, 40).backend().buffer()).lines().next().unwrap().to_string();
    assert!(header.contains(" observer "), "{header}");
    assert_ne!(h.app.frf.at_kp, p_curve, "the FRF panel still shows P's loop");
    // Kp 0 is the open loop whatever the law (the observer loop's is a direct
    // solve of its larger recursion: the same to round-off, not to the bit).
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    assert!(
        close(&h.app.frf.open.tip_db, &p_open.tip_db) && close(&h.app.frf.open.sensor_db, &p_open.sensor_db)
    );

    h.key(KeyCode::Char('g'));
    assert!(notice(&h).starts_with("law: P"), "{}", notice(&h));
    assert_eq!(h.lp.controller().law_status(), LawStatus::P);
    h.run(0.5);
    let header = text(h.render(120, 40).backend().buffer()).lines().next().unwrap().to_string();
    assert_eq!(header, p_header);
    assert_eq!(h.app.frf.at_kp, p_curve);
}

/// Armed, `g` is refused by the UI and the loop keeps its law; the control
/// thread's own check (`Controller::set_observer`) refuses it as well.
#[test]
fn g_is_refused_while_armed() {
    let mut h = Harness::new(THEME, (120, 40));
    h.key(KeyCode::Char('a'));
    h.run(0.2);
    assert!(h.app.armed);
    let effects = h.key(KeyCode::Char('g'));
    assert!(effects.is_empty(), "{effects:?}");
    assert!(notice(&h).contains("only while disarmed"), "{}", notice(&h));
    assert!(!h.app.predictor.observer_law());
    assert_eq!(h.lp.controller().law_status(), LawStatus::P);
    let observer = h.app.config.observer.clone().expect("offered");
    let refused = h.lp.controller_mut().set_observer(Some(Box::new(observer)));
    assert!(refused.is_err(), "the controller took a new law while armed");
    assert_eq!(h.lp.controller().law_status(), LawStatus::P);
}

/// A run that does not offer the observer (on the hardware bench, a gate
/// that would refuse it) says why and stays on P.
#[test]
fn g_says_why_when_the_run_offers_no_observer() {
    let mut h = Harness::new(THEME, (120, 40));
    h.app.config.observer = Err("--backend rpi: arming refused: no commissioning record".into());
    let effects = h.key(KeyCode::Char('g'));
    assert!(effects.is_empty(), "{effects:?}");
    assert!(notice(&h).contains("no observer law in this run: --backend rpi"), "{}", notice(&h));
    assert!(!h.app.predictor.observer_law());
}

/// A profile whose law is the observer starts with it: predictions and the
/// header say so before and after the first frame.
#[test]
fn a_profile_with_the_observer_law_starts_with_it() {
    let mut p = avc_tui::profile::load_profile("bench_shaker").expect("profile");
    p.controller.law = avc_tui::profile::ControlLaw::Observer;
    let mut h = Harness::with_profile(p, THEME, (120, 40));
    assert!(h.app.predictor.observer_law());
    let header = text(h.render(120, 40).backend().buffer()).lines().next().unwrap().to_string();
    assert!(header.contains(" observer "), "{header}");
    h.run(1.0);
    assert!(
        matches!(h.app.latest.as_ref().map(|f| f.law), Some(LawStatus::Observer { authority, .. }) if authority == 1.0)
    );
}
