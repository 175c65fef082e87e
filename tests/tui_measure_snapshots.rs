//! Snapshots of the measurement screens (insta, `TestBackend`), driven
//! through `update` on bench_shaker's simulated loop: each measurement state,
//! the history against the profile's reference points, the FRF panel at two
//! gains, and a recording running (its CSV has the headless header).

mod tui_harness;

use avc_tui::bench::Bench;
use avc_tui::headless::cases::CSV_COLUMNS;
use avc_tui::tui::app::Screen;
use avc_tui::tui::measure::MeasureState;
use ratatui::crossterm::event::KeyCode;
use tui_harness::{text, Harness, COLOR};

fn state(h: &Harness) -> Option<MeasureState> {
    h.app.measure.as_ref().map(|m| m.state.clone())
}

#[test]
fn settling_states_exciting_decaying_done_and_the_history() {
    let mut h = Harness::new(COLOR, (120, 40));
    h.key(KeyCode::Char('S'));
    assert_eq!(h.app.screen, Screen::Measure);
    h.run(10.0);
    assert_eq!(state(&h), Some(MeasureState::Exciting));
    let s = h.render(80, 24);
    insta::assert_snapshot!("settling_exciting_80x24", s.backend());
    assert!(text(s.backend().buffer()).contains("EXCITING"));
    h.run(33.0);
    assert_eq!(state(&h), Some(MeasureState::Decaying));
    let s = h.render(120, 40);
    insta::assert_snapshot!("settling_decaying_with_band_120x40", s.backend());
    let screen = text(s.backend().buffer());
    assert!(screen.contains("DECAYING") && screen.contains("band 0.35 mm"), "{screen}");
    h.run_until_done(60.0);
    let s = h.render(120, 40);
    insta::assert_snapshot!("settling_done_with_result_120x40", s.backend());
    let screen = text(s.backend().buffer());
    assert!(screen.contains("RESULT: settled in"), "{screen}");
    // The history: Kp 120 measured once, beside paper Fig 5's points (0, 120, 3040).
    let s = h.render(80, 24);
    insta::assert_snapshot!("history_with_reference_points_80x24", s.backend());
    let screen = text(s.backend().buffer());
    // The reference's label where the table has room for it (screen 4).
    h.key(KeyCode::Char('4'));
    let big = text(h.render(120, 40).backend().buffer());
    assert!(big.contains("paper Fig 5, RPi (s)"), "{big}");
    h.key(KeyCode::Char('2'));
    let row = screen.lines().find(|l| l.contains("120      1")).expect("the Kp 120 row");
    assert!(row.contains("2.3"), "reference beside the result: {row}");
    assert!(screen.lines().any(|l| l.contains("3040") && l.contains("2.3")), "reference-only row");
    // The run log has the result with its gain, profile, backend and loop CPU.
    h.files.log_results(&mut h.app);
    let log = std::fs::read_to_string(h.app.run_log.as_ref().expect("run log")).expect("read");
    let line: serde_json::Value = serde_json::from_str(log.lines().next().expect("a line")).expect("json");
    assert_eq!(line["kp"], 120.0);
    assert_eq!(line["profile"], "bench_shaker");
    assert_eq!(line["kind"], "settling");
    assert!(line["backend"].as_str().is_some_and(|b| !b.is_empty()));
    assert_eq!(line["loop_cpu"], "any", "where the loop ran (the harness does not pin it)");
    assert!(line["utc"].as_str().is_some_and(|t| t.ends_with('Z')));
    assert_eq!(line["value"], h.app.history[0].value.expect("settled"));
}

#[test]
fn aborted_state() {
    let mut h = Harness::new(COLOR, (80, 24));
    h.key(KeyCode::Char('S'));
    h.run(5.0);
    h.key(KeyCode::Char('c'));
    let s = h.render(80, 24);
    insta::assert_snapshot!("settling_aborted_80x24", s.backend());
    assert!(text(s.backend().buffer()).contains("ABORTED"));
}

#[test]
fn real_bench_waits_for_the_trigger_then_measures_on_the_sensor() {
    let mut h = Harness::new(COLOR, (80, 24));
    // Someone runs the shaker (here: the simulated one), then the UI is
    // told the bench is a real one: the excitation is external.
    h.key(KeyCode::Char('x'));
    h.app.config.simulated = false;
    h.run(20.0);
    assert!(h.key(KeyCode::Char('S')).is_empty(), "nothing sent: armed as a trigger only");
    assert_eq!(state(&h), Some(MeasureState::WaitingTrigger));
    h.run(1.0);
    let s = h.render(80, 24);
    insta::assert_snapshot!("settling_waiting_for_trigger_80x24", s.backend());
    assert!(text(s.backend().buffer()).contains("WAITING FOR TRIGGER"));
    // The operator stops the shaker, then says so.
    h.lp.bench_mut().set_base_motion(None).expect("stop");
    let effects = h.key(KeyCode::Char('n'));
    assert_eq!(effects.len(), 1, "{effects:?}");
    assert_eq!(state(&h), Some(MeasureState::Decaying));
    h.run_until_done(60.0);
    assert!(matches!(state(&h), Some(MeasureState::Done(_))), "{:?}", state(&h));
    let e = &h.app.history[0];
    assert!(e.on.contains("sensor reading, band"), "labelled in volts: {}", e.on);
    // The band in volts is the 0.35 mm band through the model's sensor
    // sensitivity at the first mode.
    let band_v = h.app.measure.as_ref().and_then(|m| m.band).expect("band");
    let k = h.app.config.measure.sensor_v_per_m.expect("sensitivity");
    assert!((band_v - 0.00035 * k).abs() < 1e-12);
}

#[test]
fn frf_panel_at_two_gains_differs() {
    let mut h = Harness::new(COLOR, (120, 40));
    h.key(KeyCode::Char('3'));
    let a = h.render(120, 40);
    insta::assert_snapshot!("frf_kp120_120x40", a.backend());
    h.keys("k1000");
    h.key(KeyCode::Enter);
    assert_eq!(h.app.frf.kp, 1000.0, "redrawn for the selected gain");
    let b = h.render(120, 40);
    insta::assert_snapshot!("frf_kp1000_120x40", b.backend());
    assert_ne!(text(a.backend().buffer()), text(b.backend().buffer()));
    // The resonance peak is lower with more damping from the loop.
    let peak = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(peak(&h.app.frf.at_kp.tip_db) < peak(&h.app.frf.open.tip_db));
    let small = h.render(80, 24);
    insta::assert_snapshot!("frf_kp1000_80x24", small.backend());
}

#[test]
fn recording_on_shows_the_file_and_writes_the_headless_header() {
    let mut h = Harness::new(COLOR, (120, 40));
    h.key(KeyCode::Char('x'));
    h.key(KeyCode::Char('R'));
    let path = h.app.recording.as_ref().expect("recording").path.clone();
    h.run(2.0);
    h.files.tick(&mut h.app, std::time::Instant::now() + std::time::Duration::from_secs(2));
    let r = h.app.recording.as_ref().expect("still recording");
    assert!(r.bytes > 0 && r.rows == 1000, "{r:?}");
    let s = h.render(120, 40);
    let screen = text(s.backend().buffer());
    assert!(screen.contains("REC avc-bench_shaker-"), "{screen}");
    // Snapshot with the time stamp in the name masked.
    let masked = screen
        .lines()
        .map(|l| match l.find("REC avc-bench_shaker-") {
            // "REC avc-bench_shaker-" and "YYYYMMDDTHHMMSSZ.csv": 21 + 20 bytes.
            Some(i) => format!("{}REC <file>{}", &l[..i], &l[i + 41..]),
            None if l.starts_with("info: recording to ") => "info: recording to <path> (R stops)".to_string(),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    insta::assert_snapshot!("recording_on_120x40", masked);
    h.key(KeyCode::Char('R'));
    assert!(h.app.recording.is_none());
    let csv = std::fs::read_to_string(&path).expect("csv");
    let header: Vec<String> = CSV_COLUMNS.iter().map(|c| c.header()).collect();
    assert_eq!(csv.lines().next(), Some(header.join(",").as_str()));
    assert_eq!(csv.lines().count(), 1001);
    // A second recording never reuses the name.
    h.key(KeyCode::Char('R'));
    let second = h.app.recording.as_ref().expect("recording").path.clone();
    assert_ne!(second, path);
    h.key(KeyCode::Char('R'));
    assert_eq!(std::fs::read_to_string(&path).expect("csv"), csv, "the first file is untouched");
}

#[test]
fn settling_plot_with_reference_points_and_the_headless_prediction() {
    use avc_tui::tui::headless_result::{HeadlessSettling, PredictedPoint};
    use ratatui::style::Color;
    let mut h = Harness::new(COLOR, (120, 40));
    // A headless prediction as `--prediction DIR` loads it (values made up
    // for the picture: Kp 0 22 s, Kp 120 3 s, Kp 3040 2 s).
    let point =
        |kp: f64, s: f64| PredictedPoint { kp, mean_s: Some(s), min_s: None, max_s: None, unsettled: 0 };
    h.app.headless = Some(HeadlessSettling {
        dir: "out/bench_shaker".into(),
        experiment: "settling".into(),
        points: vec![point(0.0, 22.0), point(120.0, 3.0), point(3040.0, 2.0)],
    });
    // Two stop phases at Kp 120: a mean and a spread.
    h.key(KeyCode::Char('S'));
    h.run_until_done(120.0);
    h.key(KeyCode::Char('S'));
    h.run_until_done(120.0);
    assert_eq!(h.app.history.len(), 2);
    h.key(KeyCode::Char('4'));
    assert_eq!(h.app.screen, Screen::History);
    let s = h.render(120, 40);
    insta::assert_snapshot!("settling_plot_with_reference_and_prediction_120x40", s.backend());
    let buf = s.backend().buffer();
    let screen = text(buf);
    assert!(
        screen.contains("Settling time vs Kp (s)") && screen.contains("headless: out/bench_shaker"),
        "{screen}"
    );
    // The log axis's ticks at the gains: Kp 0 in its slot, 120, the decade, 3040.
    let ticks = screen.lines().find(|l| l.contains("1000")).unwrap_or_default();
    let at = |t: &str| ticks.find(t).unwrap_or_else(|| panic!("tick {t}: {ticks}"));
    assert!(at(" 0 ") < at(" 120 ") && at(" 120 ") < at(" 1000 ") && at(" 1000 ") < at(" 3040"), "{ticks}");
    // Paper Fig 5's three points: light-red half blocks (0, 120 and 3040).
    let paper = buf.content().iter().filter(|c| c.symbol() == "▄" && c.fg == Color::LightRed).count();
    assert!(paper >= 3, "{paper} reference marks");
    // The mean at Kp 120: a green block; the headless line in light magenta.
    assert!(buf.content().iter().any(|c| c.symbol() == "█" && c.fg == Color::Green));
    let line = buf.content().iter().filter(|c| c.fg == Color::LightMagenta).count();
    assert!(line > 10, "{line} cells of the headless line");
    // The table beside it has the mean of the two.
    assert!(screen.contains("120      2"), "{screen}");
    let small = h.render(80, 24);
    insta::assert_snapshot!("settling_plot_with_reference_and_prediction_80x24", small.backend());
    let small_text = text(small.backend().buffer());
    assert!(small_text.contains("Settling time vs Kp"), "{small_text}");
}
