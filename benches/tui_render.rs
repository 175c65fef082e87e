//! Full-frame render of the TUI into ratatui's TestBackend, on a state with
//! 6 s of live `bench_shaker` data (armed, sine at the first mode), at
//! 120×40 and 200×60, braille and ASCII. Figures in benches/README.md.

use avc_tui::bench::Bench;
use avc_tui::control::{ControlLoop, LoopCpu, LoopStatsSnapshot, Telemetry};
use avc_tui::excitation::Sine;
use avc_tui::model::build::build_model;
use avc_tui::profile::load_profile;
use avc_tui::tui::{update, App, Config, Message, Predictor, Theme};
use criterion::{criterion_group, criterion_main, Criterion};
use ratatui::backend::TestBackend;
use ratatui::Terminal;

fn live_app(theme: Theme, size: (u16, u16)) -> App {
    let profile = load_profile("bench_shaker").expect("profile");
    let model = build_model(&profile).expect("model");
    let mut lp = ControlLoop::simulated(&model, &profile).expect("loop");
    let predictor = Predictor::new(&model, 1500.0, lp.bench().chain(), profile.controller.actuator_limit_v)
        .expect("predictor");
    let config = Config {
        profile: profile.name.clone(),
        backend: lp.bench().describe(),
        simulated: true,
        sample_rate_hz: 1500.0,
        actuator_limit_v: 350.0,
        kp_initial: 120.0,
        kp_max: 3040.0,
        excitation: (model.first().frequency_hz, 7.04e-5),
        motions: vec!["settling".into(), "decrease".into()],
        dead_man_s: 1.0,
        fps: 15.0,
        theme,
        measure: Default::default(),
        loop_cpu: LoopCpu::Any,
        observer: Err("not offered here".into()),
    };
    let mut app = App::new(config, predictor, size);
    update(&mut app, Message::Resize(size.0, size.1));
    update(&mut app, Message::Telemetry(Telemetry::Stats(LoopStatsSnapshot::default())));
    lp.controller_mut().arm();
    lp.bench_mut().set_base_motion(Some(Box::new(Sine::new(3.59, 7.04e-5).expect("sine")))).expect("motion");
    let mut frames = Vec::new();
    lp.run_for(6.0, &mut |f| frames.push(*f)).expect("run");
    for f in frames.into_iter().filter(|f| f.tick % 3 == 0) {
        update(&mut app, Message::Telemetry(Telemetry::Frame(f)));
    }
    app
}

fn render(c: &mut Criterion) {
    let braille = Theme { color: true, braille: true };
    let ascii = Theme { color: false, braille: false };
    for (name, theme, (w, h)) in [
        ("render_120x40", braille, (120, 40)),
        ("render_200x60", braille, (200, 60)),
        ("render_120x40_ascii", ascii, (120, 40)),
    ] {
        let app = live_app(theme, (w, h));
        let mut term = Terminal::new(TestBackend::new(w, h)).expect("terminal");
        c.bench_function(name, |b| {
            b.iter(|| {
                term.draw(|f| avc_tui::tui::render::render(f, &app)).expect("draw");
            })
        });
    }
}

/// The FRF screen as the gain changes: the model's closed-loop FRF at the
/// panel's resolution for the new Kp (`App::repredict`) plus the render.
fn frf_redraw(c: &mut Criterion) {
    let braille = Theme { color: true, braille: true };
    let mut app = live_app(braille, (120, 40));
    app.screen = avc_tui::tui::app::Screen::Frf;
    let mut term = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    let mut k = 0u32;
    c.bench_function("frf_new_kp_and_render_120x40", |b| {
        b.iter(|| {
            k = (k + 1) % 100;
            app.kp_selected = 10.0 * f64::from(k + 1);
            app.repredict();
            term.draw(|f| avc_tui::tui::render::render(f, &app)).expect("draw");
        })
    });
}

/// The same with a finished sweep's 40 measured points over the curves
/// (the half-power analysis of the result shown), and the settling-vs-Kp
/// plot screen with 16 results, the paper's points and a headless prediction.
fn overlays(c: &mut Criterion) {
    use avc_tui::experiment::sweep::SweepPoint;
    use avc_tui::tui::headless_result::{HeadlessSettling, PredictedPoint};
    use avc_tui::tui::measure::{HistoryEntry, SweepSetup, SweepView};
    let braille = Theme { color: true, braille: true };
    let mut app = live_app(braille, (120, 40));
    app.screen = avc_tui::tui::app::Screen::Frf;
    // Points on the model's Kp 520 curve, 2.5..5 Hz.
    let points: Vec<SweepPoint> = (0..40)
        .map(|i| {
            let f = 2.5 + 2.5 * f64::from(i) / 39.0;
            let r = app.predictor.response(520.0, f);
            SweepPoint {
                frequency_hz: f,
                tip_over_base: r.tip_over_base.norm(),
                tip_phase_deg: r.tip_over_base.arg().to_degrees(),
                sensor_volts_per_m: r.sensor_volts_per_m.norm(),
                sensor_phase_deg: r.sensor_volts_per_m.arg().to_degrees(),
                goodness: if i % 5 == 0 { 0.5 } else { 0.999 },
                refined: i > 21,
                reading_clipped: false,
            }
        })
        .collect();
    let setup = SweepSetup {
        experiment: 0,
        name: "frf".into(),
        start_hz: 2.5,
        stop_hz: 5.0,
        steps: 22,
        max_points: 40,
        dwell_s: 36.0,
    };
    let mut view = SweepView::new(1, 520.0, &setup, 0.0);
    view.points = points;
    app.sweep = Some(view);
    let mut term = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    let mut k = 0u32;
    c.bench_function("frf_new_kp_and_render_with_40_sweep_points_120x40", |b| {
        b.iter(|| {
            k = (k + 1) % 100;
            app.kp_selected = 10.0 * f64::from(k + 1);
            app.repredict();
            term.draw(|f| avc_tui::tui::render::render(f, &app)).expect("draw");
        })
    });
    app.screen = avc_tui::tui::app::Screen::History;
    app.config.measure =
        avc_tui::tui::measure::MeasureSetup::from_profile(&load_profile("bench_shaker").expect("profile"));
    for i in 0..16 {
        app.history.push(HistoryEntry {
            kind: "settling",
            kp: [0.0, 120.0, 520.0, 3040.0][i % 4],
            stop_phase_rad: None,
            value: Some(2.0 + 0.1 * i as f64),
            on: "|tip - base|".into(),
            time_s: i as f64,
            result: serde_json::Value::Null,
        });
    }
    let point =
        |kp: f64, s: f64| PredictedPoint { kp, mean_s: Some(s), min_s: None, max_s: None, unsettled: 0 };
    app.headless = Some(HeadlessSettling {
        dir: "out/bench_shaker".into(),
        experiment: "settling".into(),
        points: vec![point(0.0, 22.0), point(120.0, 3.0), point(520.0, 2.5), point(3040.0, 2.0)],
    });
    c.bench_function("settling_plot_screen_120x40", |b| {
        b.iter(|| {
            term.draw(|f| avc_tui::tui::render::render(f, &app)).expect("draw");
        })
    });
}

criterion_group!(benches, render, frf_redraw, overlays);
criterion_main!(benches);
