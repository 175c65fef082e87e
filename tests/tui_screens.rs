//! Every screen at 80×24 and 120×40, in colour, with `NO_COLOR` and with
//! `--ascii` (and both): snapshots of the main states, and on every state
//! the promises of the modes:
//!
//! - nothing cut: the renderer's own record of text that did not fit its
//!   area is empty ([`render::text::cuts`]), no word runs into the right edge
//!   of the screen's text panels, and the phrases the issue found cut appear
//!   whole;
//! - `--ascii`: only ASCII in the buffer;
//! - `NO_COLOR`: no colour in any cell, and none in the bytes a terminal
//!   gets (crossterm's output of the screen has no colour escape);
//! - curves told apart without colour: in every plot, series of different
//!   kinds have different marks or lines, and each shows in its cells.
//!
//! Driven through `update` on bench_shaker's simulated loop.

mod tui_harness;

use avc_tui::tui::app::Screen;
use avc_tui::tui::headless_result::{HeadlessSettling, PredictedPoint};
use avc_tui::tui::measure::MeasureState;
use avc_tui::tui::render::plot::{self, Mark};
use avc_tui::tui::render::{hint, text as rtext};
use avc_tui::tui::Theme;
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::KeyCode;
use ratatui::style::Color;
use tui_harness::{find, text, Harness};

const COLOR: Theme = Theme { color: true, braille: true };
const NO_COLOR: Theme = Theme { color: false, braille: true };
const ASCII: Theme = Theme { color: true, braille: false };
const PLAIN: Theme = Theme { color: false, braille: false };
const THEMES: [(&str, Theme); 4] =
    [("color", COLOR), ("no_color", NO_COLOR), ("ascii", ASCII), ("no_color_ascii", PLAIN)];
const SIZES: [(u16, u16); 2] = [(80, 24), (120, 40)];

fn armed_with_sine(theme: Theme, size: (u16, u16)) -> Harness {
    let mut h = Harness::new(theme, size);
    h.key(KeyCode::Char('x'));
    h.key(KeyCode::Char('a'));
    h.run(6.0);
    h
}

/// A settling result at Kp 120 taken while armed with the sine on, and the
/// headless prediction beside it (values of a headless run of bench_shaker).
fn after_settling(theme: Theme, size: (u16, u16)) -> Harness {
    let mut h = armed_with_sine(theme, size);
    h.key(KeyCode::Char('S'));
    h.run_until_done(120.0);
    assert!(matches!(h.app.measure.as_ref().map(|m| &m.state), Some(MeasureState::Done(_))));
    let point = |kp: f64, s: f64| PredictedPoint {
        kp,
        mean_s: Some(s),
        min_s: Some(s),
        max_s: Some(s),
        unsettled: 0,
    };
    h.app.headless = Some(HeadlessSettling {
        dir: "out/bench_shaker".into(),
        experiment: "settling".into(),
        points: vec![point(0.0, 22.71), point(120.0, 2.21), point(520.0, 1.1), point(3040.0, 2.4)],
    });
    h
}

/// Every state checked, by name, at this theme and size.
fn states(theme: Theme, size: (u16, u16)) -> Vec<(&'static str, Harness)> {
    let mut out = Vec::new();
    out.push(("idle", Harness::new(theme, size)));
    out.push(("live_armed", armed_with_sine(theme, size)));
    let mut h = armed_with_sine(theme, size);
    h.key(KeyCode::Char('S'));
    h.run(10.0);
    out.push(("settling_exciting", h));
    let mut h = armed_with_sine(theme, size);
    h.key(KeyCode::Char('S'));
    h.run(43.0);
    assert_eq!(h.app.measure.as_ref().map(|m| m.state.clone()), Some(MeasureState::Decaying));
    out.push(("settling_decaying", h));
    let done = after_settling(theme, size);
    let mut frf = after_settling(theme, size);
    frf.key(KeyCode::Char('3'));
    let mut history = after_settling(theme, size);
    history.key(KeyCode::Char('4'));
    let mut help = Harness::new(theme, size);
    help.key(KeyCode::Char('?'));
    let mut confirm = Harness::new(theme, size);
    confirm.keys("k3040");
    confirm.key(KeyCode::Enter);
    confirm.key(KeyCode::Enter);
    out.extend([
        ("settling_done", done),
        ("frf", frf),
        ("history", history),
        ("help", help),
        ("confirm_gain", confirm),
    ]);
    out
}

/// The bytes crossterm sends for this buffer (all cells, as a first draw).
fn terminal_bytes(buf: &Buffer) -> Vec<u8> {
    let mut bytes = Vec::<u8>::new();
    let mut backend = CrosstermBackend::new(&mut bytes);
    let area = buf.area;
    let cells: Vec<(u16, u16, &ratatui::buffer::Cell)> = (0..area.height)
        .flat_map(|y| (0..area.width).map(move |x| (x, y)))
        .map(|(x, y)| (x, y, &buf[(x, y)]))
        .collect();
    backend.draw(cells.into_iter()).expect("draw to bytes");
    Backend::flush(&mut backend).expect("flush");
    bytes
}

/// SGR colour parameters (38/48 and 30-37, 40-47, 90-97, 100-107) in `bytes`.
fn colour_escapes(bytes: &[u8]) -> Vec<String> {
    let s = String::from_utf8_lossy(bytes);
    let mut out = Vec::new();
    for part in s.split("\x1b[").skip(1) {
        let Some(end) = part.find(|c: char| c.is_ascii_alphabetic()) else { continue };
        if &part[end..=end] != "m" {
            continue;
        }
        for p in part[..end].split(';') {
            if let Ok(n) = p.parse::<u32>() {
                if matches!(n, 30..=38 | 40..=48 | 90..=97 | 100..=107) {
                    out.push(format!("\\e[{}m", &part[..end]));
                }
            }
        }
    }
    out
}

fn is_braille(s: &str) -> bool {
    s.chars().all(|c| ('\u{2800}'..='\u{28ff}').contains(&c)) && !s.is_empty()
}

/// A word running into the last column of the screen's right panels, the
/// notice or the hint: a cut word (no text is meant to touch that edge).
fn words_at_the_edge(buf: &Buffer) -> Vec<String> {
    let (w, hgt) = (buf.area.width, buf.area.height);
    let mut out = Vec::new();
    let rows_of_right = 1..hgt;
    for y in rows_of_right {
        let a = buf[(w - 2, y)].symbol().chars().next().unwrap_or(' ');
        let b = buf[(w - 1, y)].symbol().chars().next().unwrap_or(' ');
        if a.is_alphanumeric() && b.is_alphanumeric() {
            let row: String = (0..w).map(|x| buf[(x, y)].symbol().to_string()).collect();
            out.push(format!("row {y}: {row}"));
        }
    }
    out
}

fn check(state: &str, theme_name: &str, theme: Theme, size: (u16, u16), h: &Harness) {
    let term = h.render(size.0, size.1);
    let cuts = rtext::cuts();
    let plots = plot::drawn();
    let buf = term.backend().buffer().clone();
    let screen = text(&buf);
    let at = format!("{state} {theme_name} {}x{}", size.0, size.1);
    assert!(cuts.is_empty(), "{at}: text cut: {cuts:#?}\n{screen}");
    let edge = words_at_the_edge(&buf);
    assert!(edge.is_empty(), "{at}: words at the right edge: {edge:#?}\n{screen}");
    let hint_now = hint::hint_text(&h.app, size.0);
    assert!(h.app.help || find(&buf, &hint_now).is_some(), "{at}: the key hint whole: {hint_now}\n{screen}");
    if !theme.braille {
        let bad: String = screen.chars().filter(|c| !c.is_ascii()).collect();
        assert!(bad.is_empty(), "{at}: not ASCII: {bad:?}\n{screen}");
    }
    if !theme.color {
        let coloured: Vec<_> = buf
            .content()
            .iter()
            .filter(|c| c.fg != Color::Reset || c.bg != Color::Reset)
            .map(|c| c.symbol().to_string())
            .collect();
        assert!(coloured.is_empty(), "{at}: coloured cells {coloured:?}");
        let esc = colour_escapes(&terminal_bytes(&buf));
        assert!(esc.is_empty(), "{at}: colour escapes sent: {esc:?}");
    }
    for series in &plots {
        let shown: Vec<_> = series.iter().filter(|s| !s.cells.is_empty()).collect();
        for s in &shown {
            for &(x, y) in &s.cells {
                let sym = buf[(x, y)].symbol();
                match s.mark {
                    Mark::Braille => assert!(is_braille(sym), "{at}: {} shows braille, not {sym:?}", s.name),
                    Mark::Char(c) => assert_eq!(sym, c, "{at}: {} shows its mark", s.name),
                }
            }
        }
        for (i, a) in shown.iter().enumerate() {
            for b in &shown[i + 1..] {
                if a.name != b.name {
                    assert!(
                        (a.mark, a.draw) != (b.mark, b.draw),
                        "{at}: {} and {} look the same ({:?} {:?})",
                        a.name,
                        b.name,
                        a.mark,
                        a.draw
                    );
                }
            }
        }
    }
    // The plots with several curves show each of them.
    if state == "frf" {
        let names: Vec<&str> =
            plots.iter().flatten().filter(|s| !s.cells.is_empty()).map(|s| s.name).collect();
        assert!(names.contains(&"Kp 0") && names.contains(&"selected Kp"), "{at}: {names:?}");
    }
    if state == "history" {
        let names: Vec<&str> =
            plots.iter().flatten().filter(|s| !s.cells.is_empty()).map(|s| s.name).collect();
        // (One run at Kp 120: its mean is drawn over it.)
        for n in ["mean", "paper", "headless"] {
            assert!(names.contains(&n), "{at}: {n} drawn: {names:?}");
        }
    }
}

/// The phrases the issue found cut, whole where their screen shows them.
fn issue_phrases(state: &str, size: (u16, u16), h: &Harness) {
    let buf = h.render(size.0, size.1).backend().buffer().clone();
    let screen = text(&buf);
    let at = format!("{state} {}x{}", size.0, size.1);
    let has = |p: &str| find(&buf, p).is_some();
    match state {
        "settling_exciting" | "settling_decaying" => {
            assert!(has("stop phase 1/8 (0 deg)"), "{at}\n{screen}");
            assert!(has("band 0.35 mm"), "{at}\n{screen}");
        }
        "frf" => assert!(has("(one-sample delay)"), "{at}\n{screen}"),
        "history" => {
            assert!(has("120") && has("3040"), "{at}: the Kp axis at its gains\n{screen}");
            assert!(!has("4500") && !has("3900"), "{at}: no tick past the gains\n{screen}");
            assert!(has(" headless"), "{at}: the legend whole\n{screen}");
        }
        "confirm_gain" => assert!(has("any other key cancels"), "{at}\n{screen}"),
        "help" => {
            // The keys' box leaves the header, the armed state, in sight.
            let header = screen.lines().next().unwrap_or_default();
            assert!(header.contains("DISARMED"), "{at}: the header under the help\n{screen}");
            assert!(has("Every way out disarms to 0 V."), "{at}\n{screen}");
        }
        "idle" => {
            assert!(has("1500 Hz)"), "{at}: a value with its unit\n{screen}");
            let a0 = screen.lines().find(|l| l.starts_with("a0 V")).expect("a0 row");
            assert!(a0.contains("off") && !a0.contains("ok"), "{at}: disarmed is off: {a0}");
        }
        "settling_done" if size.1 >= 40 => {
            assert!(has("Percentage decrease vs Kp"), "{at}: the decrease table stays\n{screen}")
        }
        _ => {}
    }
}

#[test]
fn every_screen_keeps_the_promises_of_its_mode() {
    let mut failed = Vec::new();
    for (name, theme) in THEMES {
        for size in SIZES {
            for (state, h) in states(theme, size) {
                // Every state checked, then every failure named.
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    check(state, name, theme, size, &h);
                    if theme == COLOR {
                        issue_phrases(state, size, &h);
                    }
                }));
                if r.is_err() {
                    failed.push(format!("{state} {name} {}x{}", size.0, size.1));
                }
            }
        }
    }
    assert!(failed.is_empty(), "{} failed: {failed:#?}", failed.len());
}

#[test]
fn snapshots_of_every_screen_in_every_mode() {
    for (name, theme) in THEMES.into_iter().take(3) {
        for size in SIZES {
            let live = armed_with_sine(theme, size);
            let mut measure = after_settling(theme, size);
            measure.key(KeyCode::Char('2'));
            assert_eq!(measure.app.screen, Screen::Measure);
            let mut frf = after_settling(theme, size);
            frf.key(KeyCode::Char('3'));
            let mut history = after_settling(theme, size);
            history.key(KeyCode::Char('4'));
            let mut help = Harness::new(theme, size);
            help.key(KeyCode::Char('?'));
            for (screen, h) in [
                ("1_live", live),
                ("2_measure", measure),
                ("3_frf", frf),
                ("4_history", history),
                ("help", help),
            ] {
                let term = h.render(size.0, size.1);
                insta::assert_snapshot!(format!("{screen}_{name}_{}x{}", size.0, size.1), term.backend());
            }
        }
    }
}

#[test]
fn resume_restores_the_armed_state_and_the_sine_a_settling_run_stopped() {
    use avc_tui::tui::app::Mode;
    use avc_tui::tui::Effect;
    let mut h = armed_with_sine(COLOR, (80, 24));
    let sine = h.app.excitation_on.expect("sine on");
    h.key(KeyCode::Char('S'));
    h.run(43.0);
    // The phase text follows the phase: no "exciting" once decaying.
    let notice = h.app.notice.as_ref().expect("notice").text.clone();
    assert!(notice.contains("control on since the stop") && !notice.contains("sine"), "{notice}");
    h.run_until_done(120.0);
    assert!(!h.app.armed && h.app.excitation_on.is_none(), "a measurement ends disarmed, base at rest");
    let notice = h.app.notice.as_ref().expect("notice").text.clone();
    assert!(notice.contains("r resumes (armed at Kp 120, sine 3.590 Hz"), "{notice}");
    let screen = text(h.render(80, 24).backend().buffer());
    assert!(screen.contains("r resumes: armed, sine 3.590 Hz"), "{screen}");
    let effects = h.key(KeyCode::Char('r'));
    assert_eq!(
        effects,
        vec![Effect::Arm, Effect::StartSine { frequency_hz: sine.0, amplitude_m: sine.1 }],
        "through the arm and sine keys' paths"
    );
    h.run(1.0);
    assert!(h.app.armed && h.lp.controller().is_armed());
    assert_eq!(h.app.excitation_on, Some(sine));
    assert!(h.app.resume.is_none());
    assert!(h.key(KeyCode::Char('r')).is_empty(), "nothing more to resume");

    // Past the stability limit, resuming asks first, as applying the gain does.
    let mut h = armed_with_sine(COLOR, (80, 24));
    h.keys("k3040");
    h.key(KeyCode::Enter);
    h.key(KeyCode::Enter);
    assert_eq!(h.key(KeyCode::Char('y')), vec![Effect::SetKp(3040.0)]);
    h.key(KeyCode::Char('S'));
    h.run_until_done(120.0);
    assert!(h.key(KeyCode::Char('r')).is_empty(), "nothing sent before the confirmation");
    assert_eq!(h.app.mode, Mode::ConfirmResume);
    assert!(h.key(KeyCode::Char('n')).is_empty(), "any other key cancels");
    assert!(!h.app.armed && h.app.resume.is_some());
    h.key(KeyCode::Char('r'));
    let effects = h.key(KeyCode::Char('y'));
    assert!(effects.contains(&Effect::Arm), "{effects:?}");
}

#[test]
fn a_sweep_says_its_total_time_and_how_far_it_is() {
    let mut h = Harness::with_profile(
        avc_tui::profile::load_profile("bench_sweep").expect("bench_sweep"),
        COLOR,
        (120, 40),
    );
    h.key(KeyCode::Char('e'));
    // bench_sweep: 22 steps of 36 s (13:12), up to 40 points (24:00).
    let notice = h.app.notice.as_ref().expect("notice").text.clone();
    assert!(notice.contains("13:12 in real time (24:00 if refined to 40 points)"), "{notice}");
    h.run(72.0);
    let screen = text(h.render(120, 40).backend().buffer());
    assert!(screen.contains("time 1:12 of 13:12..24:00, 36 s a step"), "{screen}");
}
