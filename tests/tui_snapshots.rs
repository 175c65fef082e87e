//! Snapshots of the TUI's main states (insta, ratatui `TestBackend`),
//! driven through the same `update` path keys and telemetry take, on a
//! simulated-time `bench_shaker` loop. Snapshots hold text only, so the
//! styles that carry meaning (armed, saturated, warning) are asserted on the
//! buffer's cells.

mod tui_harness;

use avc_tui::tui::app::Mode;
use avc_tui::tui::Effect;
use ratatui::crossterm::event::KeyCode;
use ratatui::style::{Color, Modifier};
use tui_harness::{find, text, Harness, COLOR, PLAIN};

fn armed_with_sine(theme: avc_tui::tui::Theme, size: (u16, u16)) -> Harness {
    let mut h = Harness::new(theme, size);
    h.key(KeyCode::Char('x'));
    h.key(KeyCode::Char('a'));
    h.run(6.0);
    h
}

#[test]
fn idle_disarmed_80x24() {
    let h = Harness::new(COLOR, (80, 24));
    let term = h.render(80, 24);
    insta::assert_snapshot!(term.backend());
    let buf = term.backend().buffer();
    let (x, y) = find(buf, "DISARMED").expect("DISARMED shown");
    assert_eq!(buf[(x, y)].bg, Color::Green);
    assert!(!text(buf).contains(" ARMED "));
}

#[test]
fn armed_with_live_data_120x40() {
    let h = armed_with_sine(COLOR, (120, 40));
    assert!(h.app.armed && h.app.frames_seen > 2000);
    let term = h.render(120, 40);
    insta::assert_snapshot!(term.backend());
    let buf = term.backend().buffer();
    let (x, y) = find(buf, "ARMED").expect("ARMED shown");
    assert_eq!((x, y), (1, 0), "the banner opens the top line");
    let cell = &buf[(x, y)];
    assert_eq!(cell.bg, Color::Red);
    assert!(cell.modifier.contains(Modifier::BOLD));
    // The whole top line carries the banner, to be seen from across the room.
    assert!((0..120).all(|x| buf[(x, 0)].bg == Color::Red));
    // The scope has moved: braille dots in the plot area.
    assert!(text(buf).chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)));
}

#[test]
fn armed_80x24_and_plain_ascii() {
    let h = armed_with_sine(COLOR, (80, 24));
    insta::assert_snapshot!("armed_80x24", h.render(80, 24).backend());
    let p = armed_with_sine(PLAIN, (80, 24));
    let term = p.render(80, 24);
    insta::assert_snapshot!("armed_80x24_no_color_ascii", term.backend());
    let buf = term.backend().buffer();
    // ASCII only, no colour: meaning by words and reverse video.
    assert!(text(buf).is_ascii(), "ASCII fallback");
    assert!(buf.content().iter().all(|c| c.fg == Color::Reset && c.bg == Color::Reset));
    let (x, y) = find(buf, "ARMED").expect("ARMED shown");
    assert!(buf[(x, y)].modifier.contains(Modifier::REVERSED));
}

#[test]
fn saturated_actuator() {
    let mut h = Harness::new(COLOR, (120, 40));
    // Kp 2000 with the sine ten times the profile level: far past 350 V.
    h.keys("k2000");
    h.key(KeyCode::Enter);
    assert_eq!(h.app.kp_selected, 2000.0);
    h.key(KeyCode::Enter);
    for _ in 0..25 {
        h.key(KeyCode::Char('L'));
    }
    h.key(KeyCode::Char('x'));
    h.key(KeyCode::Char('a'));
    h.run(8.0);
    // Stop on a frame at the limit so the SAT mark is on.
    let mut n = 0;
    while !h.app.saturation.now_limit.iter().any(|&s| s) && n < 3000 {
        h.run(1.0 / 1500.0 * 3.0);
        n += 1;
    }
    assert!(h.app.saturation.now_limit.iter().any(|&s| s), "an actuator at its limit");
    let (_, lim0) = h.app.saturation.fractions(0);
    assert!(lim0 > 0.05, "a0 at the limit {lim0} of the last second");
    let term = h.render(120, 40);
    let buf = term.backend().buffer();
    let (x, y) = find(buf, "SAT").expect("SAT mark shown");
    assert_eq!(buf[(x, y)].bg, Color::Red);
    assert!(buf[(x, y)].modifier.contains(Modifier::BOLD));
    insta::assert_snapshot!(term.backend());
}

#[test]
fn frozen_scope_holds_while_data_flows() {
    let mut h = armed_with_sine(COLOR, (120, 40));
    h.key(KeyCode::Char(' '));
    assert!(h.app.scope.frozen);
    let before = h.app.scope.fold.clone();
    let seen = h.app.frames_seen;
    h.run(2.0);
    assert!(h.app.frames_seen > seen + 900, "frames still arrive");
    assert_eq!(h.app.scope.fold, before, "the frozen scope does not move");
    let term = h.render(120, 40);
    insta::assert_snapshot!(term.backend());
    let buf = term.backend().buffer();
    let (x, y) = find(buf, "FROZEN").expect("FROZEN shown");
    assert_eq!(buf[(x, y)].bg, Color::Yellow);
    h.key(KeyCode::Char(' '));
    h.run(0.5);
    assert_ne!(h.app.scope.fold, before, "resumed");
}

#[test]
fn stability_warning_awaits_confirmation() {
    let mut h = Harness::new(COLOR, (80, 24));
    h.keys("k3040");
    h.key(KeyCode::Enter);
    assert!(!h.app.prediction.stable, "3040 is past the limit of bench_shaker (about 3036)");
    assert!(h.key(KeyCode::Enter).is_empty(), "nothing applied before the confirmation");
    assert_eq!(h.app.mode, Mode::ConfirmGain(3040.0));
    let term = h.render(80, 24);
    insta::assert_snapshot!(term.backend());
    let buf = term.backend().buffer();
    let (x, y) = find(buf, "WARNING: PAST THE STABILITY LIMIT").expect("warning shown");
    assert_eq!(buf[(x, y)].bg, Color::Yellow);
    // Any other key cancels; y applies.
    assert!(h.key(KeyCode::Char('n')).is_empty());
    assert_eq!(h.app.mode, Mode::Normal);
    h.key(KeyCode::Enter);
    assert_eq!(h.key(KeyCode::Char('y')), vec![Effect::SetKp(3040.0)]);
    assert_eq!(h.lp.controller().kp(), 3040.0);
}

#[test]
fn help_overlay_lists_every_key() {
    let mut h = Harness::new(COLOR, (80, 24));
    h.key(KeyCode::Char('?'));
    let term = h.render(80, 24);
    insta::assert_snapshot!(term.backend());
    let screen = text(term.backend().buffer());
    for (key, _) in avc_tui::tui::keymap::HELP {
        assert!(screen.contains(key), "help lists {key}");
    }
    h.key(KeyCode::Esc);
    assert!(!h.app.help);
}

#[test]
fn too_small_says_so() {
    let h = Harness::new(COLOR, (60, 20));
    let term = h.render(60, 20);
    insta::assert_snapshot!(term.backend());
    assert!(text(term.backend().buffer()).contains("needs at least 80x24"));
}

#[test]
fn sweep_mode_draws_over_the_old_trace_with_a_gap() {
    let mut h = armed_with_sine(COLOR, (120, 40));
    h.key(KeyCode::Char('m'));
    // 2.5 s more: half a 5 s window past the last wrap.
    h.run(2.5);
    let term = h.render(120, 40);
    insta::assert_snapshot!(term.backend());
    let screen = text(term.backend().buffer());
    assert!(screen.contains("sweep 5.0 s") && screen.contains("0 s"));
}

#[test]
fn loop_health_shows_the_cpu_the_loop_got() {
    use avc_tui::control::{LoopCpu, Telemetry};
    use avc_tui::tui::{update, App, Message};
    // Not pinned (the harness's default): no CPU word.
    let h = Harness::new(COLOR, (120, 40));
    let buf = h.render(120, 40).backend().buffer().clone();
    assert!(find(&buf, "rate 1499.9 of 1500 Hz").is_some());
    assert!(find(&buf, "CPU").is_none(), "{}", text(&buf));
    // Pinned: its number, on the rate line, at 80x24 too.
    let with = |cpu: LoopCpu| {
        let mut config = h.app.config.clone();
        config.loop_cpu = cpu;
        let mut app = App::new(config, h.app.predictor.clone(), (80, 24));
        update(&mut app, Message::Resize(80, 24));
        update(&mut app, Message::Telemetry(Telemetry::Stats(tui_harness::stats())));
        app
    };
    let draw = |app: &App| {
        let mut term = ratatui::Terminal::new(ratatui::backend::TestBackend::new(80, 24)).expect("terminal");
        term.draw(|f| avc_tui::tui::render::render(f, app)).expect("draw");
        term.backend().buffer().clone()
    };
    let buf = draw(&with(LoopCpu::Pinned(1)));
    assert!(find(&buf, "rate 1499.9 of 1500 Hz  CPU 1").is_some(), "{}", text(&buf));
    // Refused: "unpinned" on the rate line as a warning, the kernel's reason in the notice.
    let app = with(LoopCpu::NotPinned { cpu: 1, reason: "EPERM: Operation not permitted".into() });
    let notice = app.notice.as_ref().expect("a notice");
    assert_eq!(notice.level, avc_tui::tui::app::Level::Warning);
    assert_eq!(notice.text, "loop CPU 1 refused (EPERM: Operation not permitted): runs unpinned");
    let buf = draw(&app);
    let screen = text(&buf);
    let (x, y) = find(&buf, "rate 1499.9 of 1500 Hz  unpinned").unwrap_or_else(|| panic!("{screen}"));
    assert_eq!(buf[(x + 24, y)].bg, Color::Yellow, "'unpinned' is a warning");
    assert!(find(&buf, "dead-man 1.0 s").is_some(), "the panel still fits: {screen}");
    assert!(
        find(&buf, "WARNING: loop CPU 1 refused (EPERM: Operation not permitted): runs unpinned").is_some()
    );
}
