//! Drives the TUI's `update` exactly as the terminal does (keys and
//! telemetry), with a simulated-time control loop of `bench_shaker` behind
//! it: the effects a key returns are applied to the loop, and the loop's
//! frames come back as telemetry. No terminal, no threads, no wall clock.
#![allow(dead_code)]

use avc_tui::bench::sim::SimBench;
use avc_tui::bench::Bench;
use avc_tui::control::{
    ControlLoop, Controller, LoopCpu, LoopStatsSnapshot, Procedure, ProcedureStatus, SimClock, Telemetry,
    ABORTED_BY_DISARM, ABORTED_BY_OPERATOR, ABORTED_BY_STOP_EXCITATION,
};
use avc_tui::excitation::Sine;
use avc_tui::model::build::build_model;
use avc_tui::profile::load_profile;
use avc_tui::profile::{resolve_profile_path, Profile};
use avc_tui::tui::measure::{build_procedure_live, MeasureSetup};
use avc_tui::tui::record::Files;
use avc_tui::tui::{update, App, Config, Effect, Message, Predictor, Theme};
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Terminal;
use std::path::PathBuf;

pub const COLOR: Theme = Theme { color: true, braille: true };
pub const PLAIN: Theme = Theme { color: false, braille: false };

/// Frames the UI gets: every third tick, as the binary sends at 1.5 kHz.
pub const FRAME_EVERY: u64 = 3;

pub struct Harness {
    pub app: App,
    pub lp: ControlLoop<SimBench, SimClock>,
    pub effects: Vec<Effect>,
    pub profile: Profile,
    pub base_dir: PathBuf,
    /// The measurement's procedure, run on the loop as the control thread does.
    pub procedure: Option<Box<dyn Procedure>>,
    /// Recordings and the run log (the run loop's own file handling).
    pub files: Files,
    /// Where `files` writes (a fresh temporary directory).
    pub files_dir: PathBuf,
    _tmp: tempfile::TempDir,
}

pub fn stats() -> LoopStatsSnapshot {
    LoopStatsSnapshot {
        ticks: 9000,
        nominal_rate_hz: 1500.0,
        achieved_rate_hz: 1499.9,
        jitter_p50_us: 2.1,
        jitter_p95_us: 6.0,
        jitter_p99_us: 11.5,
        jitter_max_us: 84.0,
        missed_deadlines: 0,
        dropped_frames: 0,
    }
}

impl Harness {
    pub fn new(theme: Theme, size: (u16, u16)) -> Self {
        let profile = load_profile("bench_shaker").expect("bench_shaker loads");
        Self::with_profile(profile, theme, size)
    }

    /// On any shipped profile (possibly changed in memory: its files resolve
    /// from the shipped profile's directory).
    pub fn with_profile(profile: Profile, theme: Theme, size: (u16, u16)) -> Self {
        let kp_max = profile.experiments.iter().flat_map(|e| e.kp.iter().copied()).fold(3040.0, f64::max);
        let motions = profile.experiments.iter().map(|e| e.name.clone()).collect();
        let model = build_model(&profile).expect("model builds");
        let lp = ControlLoop::simulated(&model, &profile).expect("loop builds");
        let observer = Controller::observer_for_profile(&model, &profile).map_err(|e| e.to_string());
        let mut predictor = Predictor::new(
            &model,
            profile.controller.sample_rate_hz,
            lp.bench().chain(),
            profile.controller.actuator_limit_v,
        )
        .expect("predictor");
        if let Ok(o) = &observer {
            predictor = predictor.with_observer(&model, o).expect("observer's predictions");
        }
        predictor.set_observer_law(profile.controller.law == avc_tui::profile::ControlLaw::Observer);
        let measure = MeasureSetup::from_profile(&profile)
            .with_sensor_sensitivity(&predictor, model.first().frequency_hz);
        let config = Config {
            profile: profile.name.clone(),
            backend: lp.bench().describe(),
            simulated: true,
            sample_rate_hz: profile.controller.sample_rate_hz,
            actuator_limit_v: profile.controller.actuator_limit_v,
            kp_initial: profile.controller.kp,
            kp_max,
            excitation: (model.first().frequency_hz, 7.04e-5),
            motions,
            dead_man_s: 1.0,
            fps: 15.0,
            theme,
            measure,
            loop_cpu: LoopCpu::Any,
            observer,
        };
        let mut app = App::new(config, predictor, size);
        update(&mut app, Message::Resize(size.0, size.1));
        update(&mut app, Message::Telemetry(Telemetry::Stats(stats())));
        let base_dir = resolve_profile_path(&profile.name)
            .expect("profile path")
            .parent()
            .expect("profile dir")
            .to_path_buf();
        let tmp = tempfile::tempdir().expect("temp dir");
        let files_dir = tmp.path().to_path_buf();
        let files = Files::new(files_dir.clone());
        Self { app, lp, effects: Vec::new(), profile, base_dir, procedure: None, files, files_dir, _tmp: tmp }
    }

    /// Telemetry through `update`; its effects are applied to the loop.
    pub fn telemetry(&mut self, t: Telemetry) {
        if let Telemetry::Frame(f) = &t {
            self.files.on_frame(f, &mut self.app);
        }
        let effects = update(&mut self.app, Message::Telemetry(t));
        for e in &effects {
            self.apply(*e);
        }
        self.effects.extend(effects.iter().copied());
    }

    /// End the running procedure as the control thread does: safe stop, then the message.
    fn end_procedure(&mut self, outcome: Result<serde_json::Value, String>) {
        let Some(p) = self.procedure.take() else { return };
        let name = p.name().to_string();
        self.lp.safe_stop().expect("safe stop");
        self.telemetry(match outcome {
            Ok(v) => Telemetry::ProcedureDone(name, v),
            Err(why) => Telemetry::ProcedureFailed(name, why),
        });
    }

    fn procedure_status(&mut self, status: ProcedureStatus) {
        match status {
            ProcedureStatus::Running => {}
            ProcedureStatus::Done(v) => self.end_procedure(Ok(v)),
            ProcedureStatus::Failed(why) => self.end_procedure(Err(why)),
        }
    }

    /// A key through `update`; its effects are applied to the loop.
    pub fn key(&mut self, code: KeyCode) -> Vec<Effect> {
        self.key_mod(code, KeyModifiers::NONE)
    }

    pub fn key_mod(&mut self, code: KeyCode, modifiers: KeyModifiers) -> Vec<Effect> {
        let effects = update(&mut self.app, Message::Key(KeyEvent::new(code, modifiers)));
        for e in &effects {
            self.apply(*e);
        }
        self.effects.extend(effects.iter().copied());
        effects
    }

    pub fn keys(&mut self, text: &str) {
        for c in text.chars() {
            self.key(KeyCode::Char(c));
        }
    }

    fn apply(&mut self, e: Effect) {
        self.files.on_effect(e, &mut self.app);
        match e {
            Effect::StartMeasurement(r) => {
                assert!(self.procedure.is_none(), "one procedure at a time");
                let live = self.app.live_sender();
                let mut p =
                    build_procedure_live(&self.profile, &self.base_dir, r, &live).expect("procedure builds");
                let status = p.on_start(&mut self.lp.context());
                self.procedure = Some(p);
                self.procedure_status(status);
            }
            Effect::AbortMeasurement => self.end_procedure(Err(ABORTED_BY_OPERATOR.into())),
            Effect::StartRecording | Effect::StopRecording => {}
            Effect::Disarm if self.procedure.is_some() => self.end_procedure(Err(ABORTED_BY_DISARM.into())),
            Effect::StopExcitation if self.procedure.is_some() => {
                self.end_procedure(Err(ABORTED_BY_STOP_EXCITATION.into()))
            }
            Effect::Quit => {
                self.procedure = None;
                self.lp.safe_stop().expect("safe stop");
            }
            Effect::SetKp(kp) => self.lp.controller_mut().set_kp(kp).expect("valid gain"),
            Effect::SetLaw(on) => {
                let o = on.then(|| Box::new(self.app.config.observer.clone().expect("offered")));
                self.lp.controller_mut().set_observer(o).expect("disarmed")
            }
            Effect::Arm => self.lp.controller_mut().arm(),
            Effect::Disarm => self.lp.make_safe().expect("safe"),
            Effect::StartSine { frequency_hz, amplitude_m } => {
                let s = Sine::new(frequency_hz, amplitude_m).expect("sine");
                self.lp.bench_mut().set_base_motion(Some(Box::new(s))).expect("motion");
            }
            Effect::StopExcitation => self.lp.bench_mut().set_base_motion(None).expect("stop"),
            Effect::StartProfileMotion(_) => {
                // bench_shaker's experiments both use the first-mode sine.
                let s = Sine::new(3.59, 7.04e-5).expect("sine");
                self.lp.bench_mut().set_base_motion(Some(Box::new(s))).expect("motion");
            }
        }
    }

    /// Run the loop for `seconds` of simulated time, frames to the UI.
    pub fn run(&mut self, seconds: f64) {
        let n = (seconds / self.lp.period_s()).round() as u64;
        for _ in 0..n {
            let f = self.lp.tick().expect("tick");
            if let Some(p) = self.procedure.as_mut() {
                let status = p.on_frame(&f, &mut self.lp.context());
                if f.tick.is_multiple_of(FRAME_EVERY) {
                    self.telemetry(Telemetry::Frame(f));
                }
                self.procedure_status(status);
            } else if f.tick.is_multiple_of(FRAME_EVERY) {
                self.telemetry(Telemetry::Frame(f));
            }
        }
    }

    /// Run until no measurement runs (at most `max_s` of loop time).
    pub fn run_until_done(&mut self, max_s: f64) {
        let mut t = 0.0;
        while self.app.measuring() && t < max_s {
            self.run(1.0);
            t += 1.0;
        }
        assert!(!self.app.measuring(), "the measurement ended within {max_s} s");
    }

    pub fn render(&self, w: u16, h: u16) -> Terminal<TestBackend> {
        let mut term = Terminal::new(TestBackend::new(w, h)).expect("test terminal");
        term.draw(|f| avc_tui::tui::render::render(f, &self.app)).expect("draw");
        term
    }
}

/// Where `text` starts in the buffer (column, row), first match from the top.
pub fn find(buf: &Buffer, text: &str) -> Option<(u16, u16)> {
    let area = buf.area;
    for y in 0..area.height {
        let row: String =
            (0..area.width).map(|x| buf[(x, y)].symbol().to_string()).collect::<Vec<_>>().concat();
        // Symbols are one char each for the text searched here.
        let chars: Vec<char> = row.chars().collect();
        let needle: Vec<char> = text.chars().collect();
        if let Some(x) = chars.windows(needle.len()).position(|w| w == needle.as_slice()) {
            return Some((x as u16, y));
        }
    }
    None
}

/// The screen as text, rows joined by newlines.
pub fn text(buf: &Buffer) -> String {
    let area = buf.area;
    (0..area.height)
        .map(|y| (0..area.width).map(|x| buf[(x, y)].symbol().to_string()).collect::<String>())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Disarmed, and half a second more of the loop keeps both actuators at
/// 0 V with the base standing still.
pub fn bench_is_safe(h: &mut Harness) {
    assert!(!h.lp.controller().is_armed());
    let mut frames = Vec::new();
    h.lp.run_for(0.5, &mut |f| frames.push(*f)).expect("runs");
    assert!(frames.iter().all(|f| f.actuator_v == [0.0, 0.0]), "actuators at 0 V");
    let base: Vec<f64> = frames.iter().filter_map(|f| f.truth.map(|t| t.base_m)).collect();
    assert!(base.windows(2).all(|w| w[0] == w[1]), "the base stands still");
}
