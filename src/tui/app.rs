//! The one state of the terminal UI. Changed only by [`super::update`];
//! read by the pure render functions.

use std::collections::VecDeque;

use super::fold::ColumnFold;
use super::frf::FrfCurves;
use super::measure::{HistoryEntry, MeasureSetup, Measurement, SweepProgress, SweepView};
use super::predict::{Prediction, Predictor};
use crate::control::{Frame, LoopCpu, LoopStatsSnapshot, StopReason};

/// Traces of the scope, in fold order.
pub const SENSOR_0: usize = 0;
pub const SENSOR_1: usize = 1;
pub const ACTUATOR_0: usize = 2;
pub const ACTUATOR_1: usize = 3;
/// Relative tip displacement (tip − base), mm: simulated truth only.
pub const TIP_REL: usize = 4;
pub const TRACES: usize = 5;
pub const TRACE_NAMES: [&str; TRACES] = ["s0", "s1", "a0", "a1", "tip"];

/// Scope windows the `w`/`W` keys step through, s.
pub const WINDOWS_S: [f64; 9] = [0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 60.0];
const DEFAULT_WINDOW: usize = 3;

/// How the terminal is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Theme {
    /// Colours on (off with `NO_COLOR`): meaning is always in text as well.
    pub color: bool,
    /// Braille dots for the scope (off: ASCII characters only).
    pub braille: bool,
}

impl Theme {
    /// From the environment: `NO_COLOR` (any non-empty value) turns colours
    /// off; `--ascii`, or a `TERM` of `linux`/`vt100`/`dumb`, turns braille
    /// off (those consoles have no braille glyphs).
    pub fn from_env(ascii_flag: bool) -> Self {
        let no_color = std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty());
        let term = std::env::var("TERM").unwrap_or_default();
        let plain_term = matches!(term.as_str(), "linux" | "vt100" | "vt102" | "dumb");
        Self { color: !no_color, braille: !(ascii_flag || plain_term) }
    }
}

/// Everything fixed for a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    pub profile: String,
    /// The bench's own description (`Bench::describe`).
    pub backend: String,
    /// A simulated bench: excitation keys drive the simulated shaker and the
    /// true tip displacement is shown.
    pub simulated: bool,
    pub sample_rate_hz: f64,
    pub actuator_limit_v: f64,
    /// The gain the loop starts with (the profile's `controller.kp`).
    pub kp_initial: f64,
    /// Highest gain the Kp control offers: the largest in the profile.
    pub kp_max: f64,
    /// Default sine excitation: the profile's first mode and level (Hz, m).
    pub excitation: (f64, f64),
    /// The base motions of the profile's experiments, by name (`p` selects, `X` starts).
    pub motions: Vec<String>,
    pub dead_man_s: f64,
    pub fps: f64,
    pub theme: Theme,
    /// The profile's settling and sustained experiments, as the measurement keys run them.
    pub measure: MeasureSetup,
    /// Where the control thread runs, as it reported at its start.
    pub loop_cpu: LoopCpu,
    /// The observer law `g` switches to (a fresh copy each time), or why
    /// this run does not offer it (`--backend rpi` without a commissioning
    /// record that allows it, a model it cannot be built on).
    pub observer: Result<crate::control::Observer, String>,
}

impl Config {
    /// Fine and coarse Kp steps: 1-2-5 numbers near `kp_max/300` and `kp_max/30`.
    pub fn kp_steps(&self) -> (f64, f64) {
        (nice_step(self.kp_max / 300.0), nice_step(self.kp_max / 30.0))
    }
}

/// The 1-2-5 number at or below `x` (1 for anything not positive).
pub fn nice_step(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let k = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    k * p
}

/// What the keys do right now.
#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    Normal,
    /// Typing a gain: the text so far.
    KpEntry(String),
    /// Applying this gain, past the stability limit, waits for `y`.
    ConfirmGain(f64),
    /// Quitting while armed waits for `y`.
    ConfirmQuit,
    /// Resuming (re-arming) at a gain past the stability limit waits for `y`.
    ConfirmResume,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Error,
}

impl Level {
    pub fn label(self) -> &'static str {
        match self {
            Level::Info => "info",
            Level::Warning => "WARNING",
            Level::Error => "ERROR",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Notice {
    pub level: Level,
    pub text: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepMode {
    /// Newest at the right, the trace moves left.
    Roll,
    /// A cursor sweeps left to right over the old trace.
    Sweep,
}

/// The scope's settings and memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Scope {
    pub fold: ColumnFold<TRACES>,
    pub window: usize,
    pub mode: SweepMode,
    pub frozen: bool,
    /// `None`: autoscale; `Some(ranges)`: the held Y range (low, high) of each chart.
    pub manual: Option<[(f64, f64); 3]>,
}

impl Scope {
    pub fn new(columns: usize) -> Self {
        Self {
            fold: ColumnFold::new(WINDOWS_S[DEFAULT_WINDOW], columns),
            window: DEFAULT_WINDOW,
            mode: SweepMode::Roll,
            frozen: false,
            manual: None,
        }
    }

    pub fn window_s(&self) -> f64 {
        WINDOWS_S[self.window]
    }

    /// Start a fresh fold (new window or new width).
    pub fn refold(&mut self, columns: usize) {
        self.fold = ColumnFold::new(self.window_s(), columns);
    }
}

/// Time spent at 0 V and at the limit by each actuator over the last second.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Saturation {
    /// (time, at 0 V, at limit) per actuator, newest last.
    frames: VecDeque<(f64, [bool; 2], [bool; 2])>,
    at_zero: [u32; 2],
    at_limit: [u32; 2],
    /// State at the latest frame.
    pub now_zero: [bool; 2],
    pub now_limit: [bool; 2],
}

/// Commands at or above `limit − SAT_TOLERANCE_V` count as at the limit.
pub const SAT_TOLERANCE_V: f64 = 1e-6;

impl Saturation {
    pub fn push(&mut self, t: f64, actuator_v: [f64; 2], limit_v: f64) {
        let zero = actuator_v.map(|v| v <= 0.0);
        let limit = actuator_v.map(|v| v >= limit_v - SAT_TOLERANCE_V && limit_v > 0.0);
        for i in 0..2 {
            self.at_zero[i] += u32::from(zero[i]);
            self.at_limit[i] += u32::from(limit[i]);
        }
        self.frames.push_back((t, zero, limit));
        while self.frames.front().is_some_and(|f| f.0 <= t - 1.0) {
            if let Some((_, z, l)) = self.frames.pop_front() {
                for i in 0..2 {
                    self.at_zero[i] -= u32::from(z[i]);
                    self.at_limit[i] -= u32::from(l[i]);
                }
            }
        }
        self.now_zero = zero;
        self.now_limit = limit;
    }

    /// Fractions of the frames of the last second at 0 V and at the limit.
    pub fn fractions(&self, i: usize) -> (f64, f64) {
        let n = self.frames.len().max(1) as f64;
        (f64::from(self.at_zero[i]) / n, f64::from(self.at_limit[i]) / n)
    }

    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// What the body of the screen shows (the header, notice and hint lines stay).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screen {
    /// Scope, readouts, gain, excitation and loop health.
    Live,
    /// The current measurement and the history of results (with the scope at 120×40).
    Measure,
    /// The model's closed-loop FRF at the selected gain.
    Frf,
    /// Settling time against Kp: the table and the plot.
    History,
}

/// What a measurement stopped (it starts disarmed or with its own
/// excitation, and ends disarmed with the base at rest): `r` restores it.
#[derive(Debug, Clone, PartialEq)]
pub struct Resume {
    /// The controller was armed.
    pub armed: bool,
    /// The sine the UI had started (Hz, m).
    pub sine: Option<(f64, f64)>,
    /// The profile motion that ran (index into `Config::motions`).
    pub motion: Option<usize>,
}

impl Resume {
    /// What was on before a measurement; `None` when nothing was.
    pub fn of(app: &App) -> Option<Self> {
        let r = Self { armed: app.armed, sine: app.excitation_on, motion: app.motion_on };
        (r.armed || r.sine.is_some() || r.motion.is_some()).then_some(r)
    }

    /// Shorter: "armed, sine 3.590 Hz".
    pub fn brief(&self, app: &App) -> String {
        let mut parts = Vec::new();
        if self.armed {
            parts.push("armed".to_string());
        }
        if let Some((f, _)) = self.sine {
            parts.push(format!("sine {f:.3} Hz"));
        } else if let Some(name) = self.motion.and_then(|i| app.config.motions.get(i)) {
            parts.push(name.clone());
        }
        parts.join(", ")
    }

    /// In words: "armed at Kp 120, sine 3.590 Hz 70.2 um".
    pub fn describe(&self, app: &App) -> String {
        let mut parts = Vec::new();
        if self.armed {
            parts.push(format!("armed at Kp {}", super::update::fmt_kp(app.kp_applied)));
        }
        if let Some((f, a)) = self.sine {
            parts.push(format!("sine {f:.3} Hz {:.1} um", a * 1e6));
        } else if let Some(name) = self.motion.and_then(|i| app.config.motions.get(i)) {
            parts.push(name.clone());
        }
        parts.join(", ")
    }
}

/// A recording in progress, as the screen shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingStatus {
    pub path: String,
    pub bytes: u64,
    pub rows: u64,
}

/// The UI's state.
#[derive(Debug, Clone)]
pub struct App {
    pub config: Config,
    pub predictor: Predictor,
    /// The gain the loop runs with (from the latest frame).
    pub kp_applied: f64,
    /// The gain selected with the Kp keys, applied with Enter.
    pub kp_selected: f64,
    pub prediction: Prediction,
    pub armed: bool,
    /// The sine the UI started (Hz, m), until stopped.
    pub excitation_on: Option<(f64, f64)>,
    /// What the last measurement stopped, until `r` restores it.
    pub resume: Option<Resume>,
    /// The sine the next `x` starts (Hz, m).
    pub excitation: (f64, f64),
    pub scope: Scope,
    pub saturation: Saturation,
    pub latest: Option<Frame>,
    pub stats: Option<LoopStatsSnapshot>,
    pub notice: Option<Notice>,
    pub mode: Mode,
    pub help: bool,
    /// Terminal size, columns × rows.
    pub size: (u16, u16),
    pub quit: bool,
    pub stopped: Option<StopReason>,
    /// Frames folded in since the start.
    pub frames_seen: u64,
    /// The profile motion `X` starts (index into `Config::motions`).
    pub motion: usize,
    /// The profile motion running, if one is.
    pub motion_on: Option<usize>,
    pub screen: Screen,
    /// The measurement on screen (running, or its last state).
    pub measure: Option<Measurement>,
    /// Every measurement result since the start, oldest first.
    pub history: Vec<HistoryEntry>,
    /// The latest Kp 0 sustained result (the reference of a percentage decrease).
    pub sustained_reference: Option<crate::experiment::sustained::SustainedResult>,
    /// Index of the stop phase the next settling measurement uses.
    pub stop_phase: usize,
    pub recording: Option<RecordingStatus>,
    /// The run log's path once a result went in.
    pub run_log: Option<String>,
    /// The model's FRF at the selected gain and at Kp 0.
    pub frf: FrfCurves,
    /// The latest stepped-sine sweep (running, done or aborted), over the FRF.
    pub sweep: Option<SweepView>,
    /// The id the next sweep request gets.
    pub next_sweep_id: u64,
    /// The headless prediction of settling against Kp for this profile, if loaded.
    pub headless: Option<super::headless_result::HeadlessSettling>,
    /// Why none is shown (the default directory's problem), if one was looked for.
    pub headless_note: Option<String>,
    /// A sweep's live points, from its procedure on the control thread.
    live_tx: crossbeam_channel::Sender<SweepProgress>,
    live_rx: crossbeam_channel::Receiver<SweepProgress>,
}

impl App {
    pub fn new(config: Config, predictor: Predictor, size: (u16, u16)) -> Self {
        let kp = config.kp_initial;
        let excitation = config.excitation;
        let prediction = predictor.predict(kp, Some(excitation));
        let columns = super::render::scope_columns(size, config.theme, config.simulated);
        let frf = FrfCurves::new(&predictor, kp);
        let (live_tx, live_rx) = crossbeam_channel::bounded(64);
        let notice = match &config.loop_cpu {
            LoopCpu::NotPinned { cpu, reason } => Some(Notice {
                level: Level::Warning,
                text: format!("loop CPU {cpu} refused ({reason}): runs unpinned"),
            }),
            LoopCpu::Any | LoopCpu::Pinned(_) => None,
        };
        let mut scope = Scope::new(columns);
        if !(config.theme.braille && config.theme.color) {
            // ASCII marks (one a cell): a window short enough that a period
            // of the first mode spans 8 cells or more, so the trace shows a
            // waveform rather than its envelope (`W` lengthens it).
            let cells = columns / if config.theme.braille { 2 } else { 1 };
            let fit_s = cells as f64 / config.excitation.0.max(1e-3) / 8.0;
            scope.window = WINDOWS_S.iter().rposition(|&w| w <= fit_s).unwrap_or(0).min(DEFAULT_WINDOW);
            scope.refold(columns);
        }
        Self {
            config,
            predictor,
            kp_applied: kp,
            kp_selected: kp,
            prediction,
            armed: false,
            excitation_on: None,
            resume: None,
            excitation,
            scope,
            saturation: Saturation::default(),
            latest: None,
            stats: None,
            notice,
            mode: Mode::Normal,
            help: false,
            size,
            quit: false,
            stopped: None,
            frames_seen: 0,
            motion: 0,
            motion_on: None,
            screen: Screen::Live,
            measure: None,
            history: Vec::new(),
            sustained_reference: None,
            stop_phase: 0,
            recording: None,
            run_log: None,
            frf,
            sweep: None,
            next_sweep_id: 1,
            headless: None,
            headless_note: None,
            live_tx,
            live_rx,
        }
    }

    /// Where a sweep's procedure sends its points
    /// ([`super::measure::build_procedure_live`]).
    pub fn live_sender(&self) -> crossbeam_channel::Sender<SweepProgress> {
        self.live_tx.clone()
    }

    /// Take the sweep points that came in: the running sweep's update its view.
    pub fn drain_live(&mut self) {
        while let Ok(p) = self.live_rx.try_recv() {
            if let Some(v) = self.sweep.as_mut().filter(|v| v.id == p.id && v.running()) {
                v.points = p.points;
                v.measuring_hz = p.measuring_hz;
            }
        }
    }

    pub fn info(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice { level: Level::Info, text: text.into() });
    }

    pub fn warn(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice { level: Level::Warning, text: text.into() });
    }

    pub fn error(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice { level: Level::Error, text: text.into() });
    }

    /// Recompute the prediction for the selected gain.
    pub fn repredict(&mut self) {
        let exc = self.excitation_on.or(Some(self.excitation));
        self.prediction = self.predictor.predict(self.kp_selected, exc);
        if self.frf.kp != self.kp_selected {
            self.frf.retarget(&self.predictor, self.kp_selected);
        }
    }

    /// A measurement is running (its procedure is in the loop).
    pub fn measuring(&self) -> bool {
        self.measure.as_ref().is_some_and(|m| m.state.running())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(3040.0 / 300.0), 10.0);
        assert_eq!(nice_step(3040.0 / 30.0), 100.0);
        assert_eq!(nice_step(0.37), 0.2);
        assert_eq!(nice_step(7.0), 5.0);
        assert_eq!(nice_step(0.0), 1.0);
    }

    #[test]
    fn saturation_fractions_over_the_last_second() {
        let mut s = Saturation::default();
        // 128 frames/s (exact binary times) for 2 s: channel 0 at the limit
        // during the second second's first half, channel 1 always at 0 V.
        for k in 0..256 {
            let t = f64::from(k) / 128.0;
            let a0 = if (128..192).contains(&k) { 350.0 } else { 10.0 };
            s.push(t, [a0, 0.0], 350.0);
        }
        // The last second holds frames 128..=255 (t > 255/128 − 1).
        let (z0, l0) = s.fractions(0);
        let (z1, l1) = s.fractions(1);
        assert!((l0 - 0.5).abs() < 1e-9 && z0 == 0.0, "{l0} {z0}");
        assert!((z1 - 1.0).abs() < 1e-9 && l1 == 0.0);
        assert_eq!(s.now_limit, [false, false]);
        assert_eq!(s.now_zero, [false, true]);
    }
}
