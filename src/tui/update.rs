//! `update(&mut App, Message) -> Vec<Effect>`: the only place the UI state
//! changes. Keys and telemetry take the same path, so the tests drive the
//! UI exactly as the terminal does. Effects are what the run loop sends to
//! the control thread (as `control::Command`s).

use ratatui::crossterm::event::KeyEvent;

use super::app::{App, Mode, Resume, Screen, SweepMode, ACTUATOR_0, SENSOR_0, SENSOR_1, TRACES, WINDOWS_S};
use super::keymap::{action, Action};
use super::measure::{
    decrease_entry, settling_entry, HistoryEntry, MeasureState, Measurement, Request, SweepView,
};
use crate::control::Telemetry;
use crate::experiment::settling::SettlingResult;
use crate::experiment::sustained::SustainedResult;
use crate::experiment::sweep::SweepResult;
use crate::experiment::Signal;

#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Key(KeyEvent),
    Telemetry(Telemetry),
    /// The terminal's new size, columns × rows.
    Resize(u16, u16),
}

/// What the control thread must be told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Effect {
    /// Build the request's procedure (headless's constructor) and start it.
    StartMeasurement(Request),
    /// End the running measurement without its result.
    AbortMeasurement,
    /// Start recording the live data to a new CSV file.
    StartRecording,
    StopRecording,
    SetKp(f64),
    /// Switch the control thread's law: `true` the observer (a copy of
    /// `Config::observer`), `false` P.
    SetLaw(bool),
    Arm,
    Disarm,
    StartSine {
        frequency_hz: f64,
        amplitude_m: f64,
    },
    /// The base motion of the profile's experiment at this index in `Config::motions`.
    StartProfileMotion(usize),
    StopExcitation,
    /// Disarm, 0 V, stop: the loop ends and so does the UI.
    Quit,
}

const FREQUENCY_STEP: f64 = 1.01;
const AMPLITUDE_STEP: f64 = 1.1;
const MAX_FREQUENCY_HZ_OF_RATE: f64 = 0.1;
const ZOOM: f64 = 2.0;

pub fn update(app: &mut App, msg: Message) -> Vec<Effect> {
    match msg {
        Message::Key(key) => match action(&app.mode, app.help, key) {
            Some(a) => on_action(app, a),
            None => Vec::new(),
        },
        Message::Telemetry(t) => on_telemetry(app, t),
        Message::Resize(w, h) => {
            app.size = (w, h);
            let columns = super::render::scope_columns(app.size, app.config.theme, app.config.simulated);
            if columns != app.scope.fold.columns() {
                app.scope.refold(columns);
            }
            Vec::new()
        }
    }
}

fn on_telemetry(app: &mut App, t: Telemetry) -> Vec<Effect> {
    match t {
        Telemetry::Frame(f) => {
            app.frames_seen += 1;
            app.armed = f.armed;
            if f.kp != app.kp_applied {
                app.kp_applied = f.kp;
            }
            app.saturation.push(f.time_s, f.actuator_v, app.config.actuator_limit_v);
            if !app.scope.frozen {
                let tip_mm = f.truth.map_or(f64::NAN, |t| (t.tip_m - t.base_m) * 1e3);
                let mut v = [f64::NAN; TRACES];
                v[SENSOR_0] = f.sensor_v[0];
                v[SENSOR_1] = f.sensor_v[1];
                v[ACTUATOR_0] = f.actuator_v[0];
                v[super::app::ACTUATOR_1] = f.actuator_v[1];
                v[super::app::TIP_REL] = tip_mm;
                app.scope.fold.push(f.time_s, v);
            }
            let was_exciting = app.measure.as_ref().is_some_and(|m| m.state == MeasureState::Exciting);
            if let Some(m) = app.measure.as_mut() {
                m.push(&f);
            }
            if was_exciting {
                phase_changed(app);
            }
            app.latest = Some(f);
            app.drain_live();
            if let Some(hit) = app.measure.as_mut().and_then(|m| m.detected.take()) {
                let effects = stopped_now(app);
                app.info(format!(
                    "motion end DETECTED from the envelope (block peak {:.3} V, driven {:.3} V): control on at Kp {}",
                    hit.now,
                    hit.driven,
                    fmt_kp(app.kp_applied)
                ));
                return effects;
            }
        }
        Telemetry::Stats(s) => app.stats = Some(s),
        Telemetry::Rejected { command, reason } => app.error(format!("{command} refused: {reason}")),
        Telemetry::ProcedureDone(name, value) => return on_result(app, name, value),
        Telemetry::ProcedureFailed(name, why) => {
            if let Some(m) = app.measure.as_mut().filter(|m| m.state.running()) {
                m.state = MeasureState::Aborted(why.clone());
                m.then = None;
            }
            if let Some(v) = app.sweep.as_mut().filter(|v| v.running()) {
                v.aborted = Some(why.clone());
            }
            app.warn(format!("{name}: {why}; nothing added to the history{}", resume_hint(app)));
        }
        Telemetry::DeadMan { silent_s, timeout_s } => {
            app.armed = false;
            abort_shown(app, "the dead-man rule disarmed");
            app.warn(format!(
                "DISARMED by the dead-man rule: the UI was silent {silent_s:.1} s (limit {timeout_s:.1} s); press a to re-arm"
            ));
        }
        Telemetry::Stopped { reason } => {
            app.armed = false;
            app.stopped = Some(reason);
            app.quit = true;
        }
    }
    Vec::new()
}

/// Mark the running measurement aborted (its procedure is being ended by
/// the loop); a result that still arrives is not taken.
fn abort_shown(app: &mut App, why: &str) {
    if let Some(m) =
        app.measure.as_mut().filter(|m| m.state.running() || m.state == MeasureState::WaitingTrigger)
    {
        m.state = MeasureState::Aborted(why.to_string());
        m.then = None;
    }
    if let Some(v) = app.sweep.as_mut().filter(|v| v.running()) {
        v.aborted = Some(why.to_string());
    }
}

fn signal_text(signal: Signal, band: Option<f64>) -> String {
    match (signal, band) {
        (Signal::RelativeTip, Some(b)) => format!("|tip - base|, band {} mm", b * 1e3),
        (Signal::RelativeTip, None) => "|tip - base|".into(),
        (Signal::SensorVoltage, Some(b)) => format!("sensor reading, band {b} V"),
        (Signal::SensorVoltage, None) => "sensor reading".into(),
    }
}

/// A procedure's result: into the history while its measurement runs.
fn on_result(app: &mut App, name: String, value: serde_json::Value) -> Vec<Effect> {
    app.drain_live();
    let now = app.latest.map_or(0.0, |f| f.time_s);
    let Some(m) = app.measure.as_mut().filter(|m| m.state.running()) else {
        app.info(format!("{name} finished (not a measurement on screen: not in the history)"));
        return Vec::new();
    };
    let on = signal_text(m.signal, m.band);
    match m.request {
        Some(Request::Settling { .. } | Request::StoppedNow { .. }) => {
            let Ok(r) = serde_json::from_value::<SettlingResult>(value.clone()) else {
                m.state = MeasureState::Aborted(format!("{name}: unreadable result"));
                return Vec::new();
            };
            let text = match r.settling_time_s {
                Some(t) => format!("settled in {t:.3} s at Kp {}", fmt_kp(r.kp)),
                None => format!("did NOT settle within the record at Kp {}", fmt_kp(r.kp)),
            };
            m.state = MeasureState::Done(text.clone());
            app.history.push(settling_entry(&r, on, now, value));
            if matches!(m.request, Some(Request::Settling { .. })) {
                app.stop_phase += 1;
            }
            app.info(format!("{text}; S measures again (next stop phase){}", resume_hint(app)));
        }
        Some(Request::Sustained { .. }) => {
            let Ok(r) = serde_json::from_value::<SustainedResult>(value.clone()) else {
                m.state = MeasureState::Aborted(format!("{name}: unreadable result"));
                return Vec::new();
            };
            if r.kp == 0.0 {
                app.sustained_reference = Some(r.clone());
            }
            let Some(reference) = app.sustained_reference.clone() else {
                m.state = MeasureState::Aborted("no Kp 0 reference".into());
                return Vec::new();
            };
            let entry = decrease_entry(&r, &reference, on, now, value);
            let text = match entry.value {
                Some(d) => format!("decrease {d:.1} % at Kp {} (against Kp 0)", fmt_kp(r.kp)),
                None => format!("no decrease at Kp {}: zero reference", fmt_kp(r.kp)),
            };
            if let Some(next) = m.then.take() {
                // The Kp 0 reference is in; the gain itself follows.
                let setup = app.config.measure.clone();
                app.history.push(entry);
                app.measure = Some(Measurement::new(next, &setup, now, None));
                app.info(format!("Kp 0 reference measured; now Kp {}", fmt_kp(next.kp())));
                return vec![Effect::StartMeasurement(next)];
            }
            m.state = MeasureState::Done(text.clone());
            app.history.push(entry);
            app.info(format!("{text}{}", resume_hint(app)));
        }
        Some(Request::Sweep { id, .. }) => {
            let Ok(r) = serde_json::from_value::<SweepResult>(value.clone()) else {
                m.state = MeasureState::Aborted(format!("{name}: unreadable result"));
                return Vec::new();
            };
            let text = sweep_text(&r);
            m.state = MeasureState::Done(text.clone());
            app.history.push(HistoryEntry {
                kind: "sweep",
                kp: r.kp,
                stop_phase_rad: None,
                value: r.half_power.map(|h| h.damping_ratio),
                on: "|tip / base|, half-power damping ratio".into(),
                time_s: now,
                result: value,
            });
            if let Some(v) = app.sweep.as_mut().filter(|v| v.id == id) {
                v.points = r.points.clone();
                v.measuring_hz = None;
                v.result = Some(r);
            }
            app.info(format!("{text}{}", resume_hint(app)));
        }
        None => {}
    }
    Vec::new()
}

/// A sweep's result in words: the half-power f_n and ζ, and whether the band was resolved.
pub fn sweep_text(r: &SweepResult) -> String {
    let hp = match (r.half_power, r.natural_frequency_hz) {
        (Some(h), Some(f)) => format!("f_n {f:.3} Hz, damping {:.4} (half-power)", h.damping_ratio),
        _ => format!("no half-power damping: {}", r.half_power_problem.as_deref().unwrap_or("?")),
    };
    let res = match &r.resolution_problem {
        None => "peak resolved".to_string(),
        Some(why) => format!("NOT resolved: {why}"),
    };
    format!("sweep at Kp {}: {} points, {hp}; {res}", fmt_kp(r.kp), r.points.len())
}

fn on_action(app: &mut App, a: Action) -> Vec<Effect> {
    let (fine, coarse) = app.config.kp_steps();
    match a {
        Action::ForceQuit => {
            app.quit = true;
            return vec![Effect::Quit];
        }
        Action::Quit => {
            if app.armed {
                app.mode = Mode::ConfirmQuit;
                app.warn(
                    "ARMED: quitting disarms and drives the actuators to 0 V. Quit? y / any other key stays",
                );
                return Vec::new();
            }
            app.quit = true;
            return vec![Effect::Quit];
        }
        Action::Confirm => {
            let mode = std::mem::replace(&mut app.mode, Mode::Normal);
            return match mode {
                Mode::ConfirmQuit => {
                    app.quit = true;
                    vec![Effect::Quit]
                }
                Mode::ConfirmGain(kp) => {
                    app.kp_applied = kp;
                    app.warn(format!(
                        "Kp {} applied PAST the stability limit: watch the loop, d disarms",
                        fmt_kp(kp)
                    ));
                    vec![Effect::SetKp(kp)]
                }
                Mode::ConfirmResume => match app.resume.take() {
                    Some(r) => resume_now(app, r),
                    None => Vec::new(),
                },
                _ => Vec::new(),
            };
        }
        Action::Cancel => {
            let was = std::mem::replace(&mut app.mode, Mode::Normal);
            match was {
                Mode::ConfirmGain(kp) => app.info(format!("Kp {} not applied", fmt_kp(kp))),
                Mode::ConfirmQuit => app.info("still running"),
                Mode::ConfirmResume => app.info("not resumed: still disarmed (r asks again)"),
                Mode::KpEntry(_) => app.info("Kp entry cancelled"),
                Mode::Normal => app.help = false,
            }
        }
        Action::KpFineUp => select_kp(app, app.kp_selected + fine, fine),
        Action::KpFineDown => select_kp(app, app.kp_selected - fine, fine),
        Action::KpCoarseUp => select_kp(app, app.kp_selected + coarse, coarse),
        Action::KpCoarseDown => select_kp(app, app.kp_selected - coarse, coarse),
        Action::BeginKpEntry => app.mode = Mode::KpEntry(String::new()),
        Action::EntryChar(c) => {
            if let Mode::KpEntry(text) = &mut app.mode {
                if text.len() < 16 {
                    text.push(c);
                }
            }
        }
        Action::EntryBackspace => {
            if let Mode::KpEntry(text) = &mut app.mode {
                text.pop();
            }
        }
        Action::EntrySubmit => {
            let Mode::KpEntry(text) = std::mem::replace(&mut app.mode, Mode::Normal) else {
                return Vec::new();
            };
            let max = app.config.kp_max;
            match text.trim().parse::<f64>() {
                Ok(kp) if kp.is_finite() && (0.0..=max).contains(&kp) => {
                    app.kp_selected = kp;
                    app.repredict();
                    app.info(format!("Kp {} selected: Enter applies it", fmt_kp(kp)));
                }
                _ => app.error(format!(
                    "'{}' is not a gain in 0..{}: nothing changed",
                    text.trim(),
                    fmt_kp(max)
                )),
            }
        }
        Action::ApplyKp => {
            if busy(app) {
                return Vec::new();
            }
            let kp = app.kp_selected;
            if !app.prediction.stable {
                app.mode = Mode::ConfirmGain(kp);
                let limit = fmt_limit(app.prediction.stability_limit);
                app.warn(format!(
                    "Kp {} is PAST the stability limit {limit}: the model says the loop goes unstable. Apply? y / any other key cancels",
                    fmt_kp(kp)
                ));
                return Vec::new();
            }
            // The frames confirm it from the next one on.
            app.kp_applied = kp;
            app.info(format!("Kp {} applied", fmt_kp(kp)));
            return vec![Effect::SetKp(kp)];
        }
        Action::Arm => {
            app.info(format!("armed at Kp {}", fmt_kp(app.kp_applied)));
            return vec![Effect::Arm];
        }
        Action::Disarm => {
            abort_shown(app, "disarmed by the operator");
            app.info("disarmed: actuators at 0 V");
            return vec![Effect::Disarm];
        }
        Action::ToggleLaw => return toggle_law(app),
        Action::StartSettling => return start_settling(app),
        Action::StoppedNow => return stopped_now(app),
        Action::StartDecrease => return start_decrease(app),
        Action::StartSweep => return start_sweep(app),
        Action::Resume => return resume(app),
        Action::NextStopPhase => {
            let n = app.config.measure.settling.as_ref().map_or(1, |s| s.stop_phases.max(1));
            app.stop_phase = (app.stop_phase + 1) % n;
            match app.config.measure.phase_rad(app.stop_phase) {
                Some(p) => app.info(format!(
                    "next stop phase {}/{n}: {:.0} deg",
                    app.stop_phase % n + 1,
                    p.to_degrees()
                )),
                None => app.info("this settling experiment has no stop phase (a transient motion)"),
            }
        }
        Action::AbortMeasurement => {
            let Some(m) = app.measure.as_ref() else {
                app.info("no measurement to abort");
                return Vec::new();
            };
            let running = m.state.running();
            let waiting = m.state == MeasureState::WaitingTrigger;
            if !running && !waiting {
                app.info("no measurement running");
                return Vec::new();
            }
            abort_shown(app, "aborted by the operator");
            app.info(format!(
                "measurement aborted: disarmed, actuators at 0 V, nothing added to the history{}",
                resume_hint(app)
            ));
            return if running { vec![Effect::AbortMeasurement] } else { Vec::new() };
        }
        Action::ToggleRecording => {
            if app.recording.is_some() {
                return vec![Effect::StopRecording];
            }
            return vec![Effect::StartRecording];
        }
        Action::NextScreen => {
            app.screen = match app.screen {
                Screen::Live => Screen::Measure,
                Screen::Measure => Screen::Frf,
                Screen::Frf => Screen::History,
                Screen::History => Screen::Live,
            };
        }
        Action::ShowScreen(s) => app.screen = s,
        Action::StartExcitation => {
            if busy(app) {
                return Vec::new();
            }
            if !app.config.simulated {
                app.warn("on a real bench the excitation is external: start the shaker or the robot");
                return Vec::new();
            }
            let (frequency_hz, amplitude_m) = app.excitation;
            app.excitation_on = Some(app.excitation);
            app.motion_on = None;
            app.resume = None;
            app.repredict();
            app.info(format!("sine {frequency_hz:.3} Hz, {:.1} um started", amplitude_m * 1e6));
            return vec![Effect::StartSine { frequency_hz, amplitude_m }];
        }
        Action::StopExcitation => {
            if !app.config.simulated {
                app.warn("on a real bench the excitation is external: stop the shaker or the robot");
                return Vec::new();
            }
            abort_shown(app, "excitation stopped by the operator");
            app.excitation_on = None;
            app.motion_on = None;
            app.resume = None;
            app.repredict();
            app.info("excitation stopped");
            return vec![Effect::StopExcitation];
        }
        Action::NextProfileMotion => {
            let n = app.config.motions.len();
            if n == 0 {
                app.warn("the profile's experiments define no base motion");
                return Vec::new();
            }
            app.motion = (app.motion + 1) % n;
            app.info(format!("profile motion: {} (X starts it)", app.config.motions[app.motion]));
        }
        Action::StartProfileMotion => {
            if busy(app) {
                return Vec::new();
            }
            if !app.config.simulated {
                app.warn("on a real bench the excitation is external: start the shaker or the robot");
                return Vec::new();
            }
            let Some(name) = app.config.motions.get(app.motion).cloned() else {
                app.warn("the profile's experiments define no base motion");
                return Vec::new();
            };
            app.excitation_on = None;
            app.motion_on = Some(app.motion);
            app.resume = None;
            app.repredict();
            app.info(format!("{name} started"));
            return vec![Effect::StartProfileMotion(app.motion)];
        }
        Action::FrequencyUp | Action::FrequencyDown => {
            let max = MAX_FREQUENCY_HZ_OF_RATE * app.config.sample_rate_hz;
            let k = if a == Action::FrequencyUp { FREQUENCY_STEP } else { 1.0 / FREQUENCY_STEP };
            app.excitation.0 = (app.excitation.0 * k).clamp(0.01, max);
            return retune(app);
        }
        Action::AmplitudeUp | Action::AmplitudeDown => {
            let k = if a == Action::AmplitudeUp { AMPLITUDE_STEP } else { 1.0 / AMPLITUDE_STEP };
            let base = app.config.excitation.1;
            app.excitation.1 = (app.excitation.1 * k).clamp(base / 100.0, base * 10.0);
            return retune(app);
        }
        Action::ToggleFreeze => {
            app.scope.frozen = !app.scope.frozen;
            app.info(if app.scope.frozen { "scope FROZEN (Space resumes)" } else { "scope live" });
        }
        Action::WindowLonger | Action::WindowShorter => {
            let w = app.scope.window;
            app.scope.window = if a == Action::WindowLonger {
                (w + 1).min(WINDOWS_S.len() - 1)
            } else {
                w.saturating_sub(1)
            };
            if app.scope.window != w {
                let columns = app.scope.fold.columns();
                app.scope.refold(columns);
            }
        }
        Action::ToggleSweep => {
            app.scope.mode = match app.scope.mode {
                SweepMode::Roll => SweepMode::Sweep,
                SweepMode::Sweep => SweepMode::Roll,
            };
        }
        Action::ToggleAutoscale => {
            app.scope.manual = match app.scope.manual {
                Some(_) => None,
                None => Some(super::render::scope::auto_ranges(app)),
            };
        }
        Action::ZoomIn | Action::ZoomOut => {
            let ranges = app.scope.manual.unwrap_or_else(|| super::render::scope::auto_ranges(app));
            let k = if a == Action::ZoomIn { 1.0 / ZOOM } else { ZOOM };
            app.scope.manual = Some(ranges.map(|(lo, hi)| {
                let mid = 0.5 * (lo + hi);
                let half = 0.5 * (hi - lo) * k;
                (mid - half, mid + half)
            }));
        }
        Action::ToggleHelp => app.help = !app.help,
    }
    Vec::new()
}

fn busy(app: &mut App) -> bool {
    if app.measuring() {
        app.warn("a measurement is running: c aborts it");
        return true;
    }
    false
}

fn start_settling(app: &mut App) -> Vec<Effect> {
    if busy(app) {
        return Vec::new();
    }
    let Some(s) = app.config.measure.settling.clone() else {
        app.warn("the profile has no settling experiment");
        return Vec::new();
    };
    let kp = app.kp_applied;
    if !app.config.simulated {
        let band_v = match s.signal {
            Signal::SensorVoltage => Some(s.band),
            Signal::RelativeTip => app.config.measure.sensor_v_per_m.map(|k| s.band * k),
        };
        let Some(band_v) = band_v else {
            app.warn("no band in volts for this profile's settling criterion");
            return Vec::new();
        };
        let now = app.latest.map_or(0.0, |f| f.time_s);
        app.resume = Resume::of(app);
        app.measure = Some(Measurement::waiting(band_v, now, app.config.excitation.0));
        app.screen = Screen::Measure;
        app.warn(format!(
            "settling at Kp {} ARMED AS TRIGGER: stop the shaker (or let the robot's motion end): the envelope's end is detected, or press n the moment it has stopped; c cancels",
            fmt_kp(kp)
        ));
        return Vec::new();
    }
    let phase_index = app.stop_phase % s.stop_phases.max(1);
    let request = Request::Settling {
        experiment: s.experiment,
        kp,
        phase_index,
        phase_rad: app.config.measure.phase_rad(phase_index),
    };
    let now = app.latest.map_or(0.0, |f| f.time_s);
    let m = Measurement::new(request, &app.config.measure, now, None);
    let stop_in = m.switch_s - now;
    app.measure = Some(m);
    app.resume = Resume::of(app);
    app.excitation_on = None;
    app.motion_on = None;
    app.screen = Screen::Measure;
    app.info(match s.sine {
        Some((f, _)) => format!(
            "settling Kp {}: sine {f:.2} Hz for {stop_in:.1} s, then stop at phase {}/{} and decay",
            fmt_kp(kp),
            phase_index + 1,
            s.stop_phases
        ),
        None => format!("settling at Kp {}: the profile's motion, then the decay", fmt_kp(kp)),
    });
    vec![Effect::StartMeasurement(request)]
}

fn stopped_now(app: &mut App) -> Vec<Effect> {
    let Some(m) = app.measure.as_ref().filter(|m| m.state == MeasureState::WaitingTrigger) else {
        app.info("n is the \"stopped now\" key of a settling measurement armed as trigger (S first)");
        return Vec::new();
    };
    let band_v = m.band.unwrap_or(f64::NAN);
    let record_s = app.config.measure.settling.as_ref().map_or(30.0, |s| s.record_s);
    let kp = app.kp_applied;
    let request = Request::StoppedNow { kp, band_v, record_s, limit_v: app.config.actuator_limit_v };
    let now = app.latest.map_or(0.0, |f| f.time_s);
    app.measure = Some(Measurement::new(request, &app.config.measure, now, None));
    app.info(format!(
        "stopped now: control on at Kp {}, timing the sensor reading into +/-{band_v:.3} V",
        fmt_kp(kp)
    ));
    vec![Effect::StartMeasurement(request)]
}

fn start_decrease(app: &mut App) -> Vec<Effect> {
    if busy(app) {
        return Vec::new();
    }
    let Some(s) = app.config.measure.sustained.clone() else {
        app.warn("the profile has no sustained experiment");
        return Vec::new();
    };
    if !app.config.simulated {
        app.warn("the percentage decrease drives the base: simulated bench only (run the shaker yourself and compare sensor amplitudes)");
        return Vec::new();
    }
    let kp = app.kp_applied;
    let at = Request::Sustained { experiment: s.experiment, kp };
    let now = app.latest.map_or(0.0, |f| f.time_s);
    let (first, then) = if kp != 0.0 && app.sustained_reference.is_none() {
        (Request::Sustained { experiment: s.experiment, kp: 0.0 }, Some(at))
    } else {
        (at, None)
    };
    app.measure = Some(Measurement::new(first, &app.config.measure, now, then));
    app.resume = Resume::of(app);
    app.excitation_on = None;
    app.motion_on = None;
    app.screen = Screen::Measure;
    app.info(match then {
        Some(_) => format!("percentage decrease at Kp {}: the Kp 0 reference first", fmt_kp(kp)),
        None => format!("percentage decrease at Kp {}", fmt_kp(kp)),
    });
    vec![Effect::StartMeasurement(first)]
}

fn start_sweep(app: &mut App) -> Vec<Effect> {
    if busy(app) {
        return Vec::new();
    }
    let Some(s) = app.config.measure.sweep.clone() else {
        app.warn("the profile has no sweep experiment (a stepped_sine or robot_circle_sweep)");
        return Vec::new();
    };
    if !app.config.simulated {
        app.warn("the stepped-sine sweep needs the simulated bench (it drives the base and reads the laser tip); on a real bench the shaker is external: the FRF screen shows the model");
        return Vec::new();
    }
    let kp = app.kp_applied;
    let id = app.next_sweep_id;
    app.next_sweep_id += 1;
    let request = Request::Sweep { experiment: s.experiment, kp, id };
    let now = app.latest.map_or(0.0, |f| f.time_s);
    app.measure = Some(Measurement::new(request, &app.config.measure, now, None));
    app.sweep = Some(SweepView::new(id, kp, &s, now));
    app.resume = Resume::of(app);
    app.excitation_on = None;
    app.motion_on = None;
    app.screen = Screen::Frf;
    app.info(format!(
        "sweep at Kp {}: {} steps {:.2}..{:.2} Hz, {:.0} s each: {} in real time ({} if refined to {} points); c aborts",
        fmt_kp(kp),
        s.steps,
        s.start_hz,
        s.stop_hz,
        s.dwell_s,
        fmt_duration(s.steps as f64 * s.dwell_s),
        fmt_duration(s.max_points as f64 * s.dwell_s),
        s.max_points
    ));
    vec![Effect::StartMeasurement(request)]
}

/// "; r resumes: armed at Kp 120, sine ..." while there is something to resume.
fn resume_hint(app: &App) -> String {
    match &app.resume {
        Some(r) => format!("; r resumes ({})", r.describe(app)),
        None => String::new(),
    }
}

/// `r`: the armed state and the excitation the last measurement stopped,
/// through the same keys' paths (the arm key's, the sine key's). Re-arming
/// at a gain past the stability limit asks first, as applying it does.
fn resume(app: &mut App) -> Vec<Effect> {
    if busy(app) {
        return Vec::new();
    }
    if app.measure.as_ref().is_some_and(|m| m.state == MeasureState::WaitingTrigger) {
        app.warn("a settling measurement waits for its trigger: c cancels it, then r resumes");
        return Vec::new();
    }
    let Some(r) = app.resume.clone() else {
        app.info("nothing to resume (r restores what a measurement stopped: armed, the excitation)");
        return Vec::new();
    };
    let limit = app.prediction.stability_limit;
    if r.armed && limit.is_some_and(|l| app.kp_applied >= l) {
        app.mode = Mode::ConfirmResume;
        app.warn(format!(
            "Kp {} is PAST the stability limit {}: re-arm at it? y / any other key cancels",
            fmt_kp(app.kp_applied),
            fmt_limit(limit)
        ));
        return Vec::new();
    }
    app.resume = None;
    resume_now(app, r)
}

fn resume_now(app: &mut App, r: Resume) -> Vec<Effect> {
    let what = r.describe(app);
    let mut effects = Vec::new();
    if r.armed {
        effects = on_action(app, Action::Arm);
        if !effects.contains(&Effect::Arm) {
            // Refused: the arm path said why; nothing else starts.
            return effects;
        }
    }
    if let Some(sine) = r.sine {
        app.excitation = sine;
        effects.extend(on_action(app, Action::StartExcitation));
    } else if let Some(m) = r.motion {
        app.motion = m;
        effects.extend(on_action(app, Action::StartProfileMotion));
    }
    app.info(format!("resumed: {what}"));
    effects
}

/// `g`: P ↔ the observer law, only while disarmed and between
/// measurements (the control thread checks again and rejects otherwise).
/// The predictions, the stability limit and the FRF panel's model curves
/// follow the law chosen.
fn toggle_law(app: &mut App) -> Vec<Effect> {
    if app.armed || app.measuring() {
        app.error("the control law changes only while disarmed and between measurements: press d first");
        return Vec::new();
    }
    let to_observer = !app.predictor.observer_law();
    if to_observer {
        if let Err(why) = &app.config.observer {
            app.error(format!("no observer law in this run: {why}"));
            return Vec::new();
        }
    }
    app.predictor.set_observer_law(to_observer);
    app.frf.rebuild(&app.predictor, app.kp_selected);
    app.repredict();
    let limit = app
        .predictor
        .stability_limit()
        .map_or("stable up to the search bound".to_string(), |k| format!("unstable from Kp {}", fmt_kp(k)));
    app.info(if to_observer {
        format!("law: observer (a Kalman estimate of the sensor voltage, inside the dead zone too); {limit}")
    } else {
        format!("law: P on the reading (the paper's); {limit}")
    });
    vec![Effect::SetLaw(to_observer)]
}

/// The measurement left its exciting phase: say what it does now.
fn phase_changed(app: &mut App) {
    let Some(m) = app.measure.as_ref() else { return };
    let at = m.switch_s - m.started_s;
    let end = m.end_s - m.started_s;
    let kp = m.request.map_or(app.kp_applied, |r| r.kp());
    let text = match (&m.state, m.request) {
        (MeasureState::Decaying, _) => {
            format!(
                "settling Kp {}: control on since the stop at t = {at:.1} s, decaying until t = {end:.1} s",
                fmt_kp(kp)
            )
        }
        (MeasureState::Recording, _) => {
            format!("steady amplitude at Kp {}: measuring window t = {at:.1}..{end:.1} s", fmt_kp(kp))
        }
        _ => return,
    };
    app.info(text);
}

/// A duration as m:ss (h:mm:ss from an hour).
pub fn fmt_duration(s: f64) -> String {
    let t = s.max(0.0).round() as u64;
    if t >= 3600 {
        format!("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
    } else {
        format!("{}:{:02}", t / 60, t % 60)
    }
}

/// A changed frequency or level restarts a running sine with it.
fn retune(app: &mut App) -> Vec<Effect> {
    let (frequency_hz, amplitude_m) = app.excitation;
    app.repredict();
    if app.excitation_on.is_some() {
        app.excitation_on = Some(app.excitation);
        app.info(format!("sine now {frequency_hz:.3} Hz, {:.1} um", amplitude_m * 1e6));
        return vec![Effect::StartSine { frequency_hz, amplitude_m }];
    }
    app.info(format!("next sine: {frequency_hz:.3} Hz, {:.1} um (x starts it)", amplitude_m * 1e6));
    Vec::new()
}

fn select_kp(app: &mut App, kp: f64, step: f64) {
    // Snap to the step so repeated presses land on round numbers.
    let kp = ((kp / step).round() * step).clamp(0.0, app.config.kp_max);
    app.kp_selected = kp;
    app.repredict();
}

/// A gain as people write it: no trailing zeros.
pub fn fmt_kp(kp: f64) -> String {
    if kp.fract() == 0.0 && kp.abs() < 1e9 {
        format!("{kp:.0}")
    } else {
        let s = format!("{kp:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A stability limit as shown: 4 significant figures, whole from 1000 up.
pub fn fmt_limit(limit: Option<f64>) -> String {
    match limit {
        None => "none found".into(),
        Some(k) if k >= 1000.0 => fmt_kp(k.round()),
        Some(k) => {
            let p = 10f64.powf(k.abs().max(1e-12).log10().floor() - 3.0);
            fmt_kp((k / p).round() * p)
        }
    }
}
