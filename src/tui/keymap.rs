//! Keys to [`Action`]s, per [`Mode`]: one table instead of a chain of ifs.
//! The help overlay lists [`HELP`], which is the same table in words.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use super::app::{Mode, Screen};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    KpFineUp,
    KpFineDown,
    KpCoarseUp,
    KpCoarseDown,
    BeginKpEntry,
    ApplyKp,
    Arm,
    Disarm,
    StartExcitation,
    StopExcitation,
    NextProfileMotion,
    StartProfileMotion,
    FrequencyUp,
    FrequencyDown,
    AmplitudeUp,
    AmplitudeDown,
    ToggleFreeze,
    WindowLonger,
    WindowShorter,
    ToggleSweep,
    ToggleAutoscale,
    /// Switch the control law between P and the observer (disarmed only).
    ToggleLaw,
    ZoomIn,
    ZoomOut,
    ToggleHelp,
    StartSettling,
    /// Real bench: the excitation has stopped now (settling armed as trigger).
    StoppedNow,
    NextStopPhase,
    StartDecrease,
    /// The profile's stepped-sine sweep at the applied Kp (simulated bench).
    StartSweep,
    AbortMeasurement,
    /// After a measurement: the armed state and the excitation it stopped.
    Resume,
    ToggleRecording,
    NextScreen,
    ShowScreen(Screen),
    /// `q`: quits, asking first while armed.
    Quit,
    /// Ctrl-C: quits at once (disarming).
    ForceQuit,
    Cancel,
    Confirm,
    EntryChar(char),
    EntryBackspace,
    EntrySubmit,
}

/// Every key of the normal mode, as the help overlay shows them.
pub const HELP: &[(&str, &str)] = &[
    ("a", "arm the controller (the loop starts disarmed)"),
    ("d", "disarm: actuators to 0 V (aborts a measurement)"),
    ("+ / -", "select Kp: fine step up / down"),
    ("] / [  PgUp/PgDn", "select Kp: coarse step up / down"),
    ("k", "type a Kp (Enter selects, Esc cancels)"),
    ("g", "control law: P / observer (disarmed only)"),
    ("Enter", "apply the selected Kp (past the stability limit: y confirms)"),
    ("x / s", "start / stop the sine excitation (simulated bench)"),
    ("p / X", "select / start a motion of the profile's experiments"),
    ("f F / l L", "excitation frequency -/+ 1 %, level -/+ 10 %"),
    ("Space w W m", "scope: freeze; window shorter/longer (0.5..60 s); roll/sweep"),
    ("y  Up / Down", "Y axis autoscale / hold; manual zoom in / out"),
    ("S / o", "settling time at the applied Kp / next stop phase"),
    ("n", "real bench: the excitation stopped now (after S)"),
    ("P / e", "decrease (Kp 0 first) / stepped-sine sweep, at applied Kp"),
    ("c", "abort the measurement: bench safe, history unchanged"),
    ("r", "resume what a measurement stopped (armed, excitation)"),
    ("R", "record live data to a new CSV / stop recording"),
    ("Tab  1 2 3 4", "screens: live / measurement / FRF / settling vs Kp"),
    ("? / q", "help (Esc closes) / quit (asks while armed); Ctrl-C at once"),
];

/// The action of `key` in `mode`; `None` for keys that do nothing there.
pub fn action(mode: &Mode, help: bool, key: KeyEvent) -> Option<Action> {
    if key.kind == KeyEventKind::Release {
        return None;
    }
    let ctrl = key.modifiers.contains(KeyModifiers::CONTROL);
    if ctrl && matches!(key.code, KeyCode::Char('c') | KeyCode::Char('C')) {
        return Some(Action::ForceQuit);
    }
    match mode {
        Mode::KpEntry(_) => {
            return match key.code {
                KeyCode::Esc => Some(Action::Cancel),
                KeyCode::Enter => Some(Action::EntrySubmit),
                KeyCode::Backspace => Some(Action::EntryBackspace),
                KeyCode::Char(c) if !ctrl => Some(Action::EntryChar(c)),
                _ => None,
            }
        }
        Mode::ConfirmGain(_) | Mode::ConfirmQuit | Mode::ConfirmResume => {
            return match key.code {
                KeyCode::Char('y') | KeyCode::Char('Y') => Some(Action::Confirm),
                _ => Some(Action::Cancel),
            }
        }
        Mode::Normal => {}
    }
    if help && matches!(key.code, KeyCode::Esc) {
        return Some(Action::ToggleHelp);
    }
    Some(match key.code {
        KeyCode::Char('a') => Action::Arm,
        KeyCode::Char('d') => Action::Disarm,
        KeyCode::Char('+') | KeyCode::Char('=') => Action::KpFineUp,
        KeyCode::Char('-') | KeyCode::Char('_') => Action::KpFineDown,
        KeyCode::Char(']') | KeyCode::PageUp => Action::KpCoarseUp,
        KeyCode::Char('[') | KeyCode::PageDown => Action::KpCoarseDown,
        KeyCode::Char('k') => Action::BeginKpEntry,
        KeyCode::Enter => Action::ApplyKp,
        KeyCode::Char('x') => Action::StartExcitation,
        KeyCode::Char('s') => Action::StopExcitation,
        KeyCode::Char('p') => Action::NextProfileMotion,
        KeyCode::Char('X') => Action::StartProfileMotion,
        KeyCode::Char('F') => Action::FrequencyUp,
        KeyCode::Char('f') => Action::FrequencyDown,
        KeyCode::Char('L') => Action::AmplitudeUp,
        KeyCode::Char('l') => Action::AmplitudeDown,
        KeyCode::Char(' ') => Action::ToggleFreeze,
        KeyCode::Char('W') => Action::WindowLonger,
        KeyCode::Char('w') => Action::WindowShorter,
        KeyCode::Char('m') => Action::ToggleSweep,
        KeyCode::Char('y') => Action::ToggleAutoscale,
        KeyCode::Char('g') => Action::ToggleLaw,
        KeyCode::Up => Action::ZoomIn,
        KeyCode::Down => Action::ZoomOut,
        KeyCode::Char('?') => Action::ToggleHelp,
        KeyCode::Char('S') => Action::StartSettling,
        KeyCode::Char('n') => Action::StoppedNow,
        KeyCode::Char('o') => Action::NextStopPhase,
        KeyCode::Char('P') => Action::StartDecrease,
        KeyCode::Char('e') => Action::StartSweep,
        KeyCode::Char('c') => Action::AbortMeasurement,
        KeyCode::Char('r') => Action::Resume,
        KeyCode::Char('R') => Action::ToggleRecording,
        KeyCode::Tab => Action::NextScreen,
        KeyCode::Char('1') => Action::ShowScreen(Screen::Live),
        KeyCode::Char('2') => Action::ShowScreen(Screen::Measure),
        KeyCode::Char('3') => Action::ShowScreen(Screen::Frf),
        KeyCode::Char('4') => Action::ShowScreen(Screen::History),
        KeyCode::Char('q') => Action::Quit,
        KeyCode::Esc => Action::Cancel,
        _ => return None,
    })
}
