//! Replay of recorded ADC codes through the Raspberry Pi bench's own logic
//! (`avc-tui replay`): the real [`RpiBench`] (conversion, detectors, safe
//! state, EN line) in the real [`ControlLoop`] with the profile's controller,
//! armed at the profile's gain from the first tick; only the devices are the
//! mocks of [`super::io::mock`]. The mock converter answers each tick with
//! the recording's codes, and a clock of its own makes the loop see the
//! recording's missed slots.
//!
//! Input, a CSV with a header naming its columns (any order):
//! `time_s,code0,code1` and optionally `liveness` (the liveness input's code;
//! absent: the profile's `code`, a healthy divider) and `missed_slots` (slots
//! missed just before the row; absent: 0). Lines starting with `#` are
//! comments. Output per tick: `time_s,duty0,duty1,enable,fault`, where a duty
//! is what the PWM pin carries (pulse width over period while the channel is
//! enabled, 0 while it is disabled), `enable` the EN line (1 high), and
//! `fault` the kind of the fault in force (empty before the first).
//!
//! After a fault the loop does what the control thread does: it stops, makes
//! the bench safe and lets go of it (the bench's `Drop` pulls EN low); the
//! remaining rows are logged with the devices as they were left.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::Serialize;

use super::bench::{RpiBench, RpiConfig};
use super::io::mock::{MockAdc, MockEnablePin, MockPwm};
use crate::bench::BenchError;
use crate::control::{Clock, ControlLoop, Controller, LawStatus};
use crate::profile::{Chain, Profile};

/// Most missed slots accepted on one row: a stall of 10⁹ periods is days.
pub const MISSED_SLOTS_MAX: u64 = 1_000_000_000;

/// What is wrong with a replay input.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    #[error("{}:{line}: column {column} ({name}): {message}", path.display())]
    Value { path: PathBuf, line: usize, column: usize, name: String, message: String },
    #[error(transparent)]
    Bench(#[from] BenchError),
}

/// One recorded sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CodeRow {
    pub time_s: f64,
    pub codes: [u16; 2],
    pub liveness: Option<u16>,
    pub missed_slots: u64,
}

/// One replayed tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReplayTick {
    pub time_s: f64,
    pub duty: [f64; 2],
    pub enable: bool,
    pub fault: Option<&'static str>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstFault {
    pub kind: &'static str,
    pub time_s: f64,
    /// Row of the recording (0 for the first data row).
    pub tick: u64,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplaySummary {
    pub ticks: u64,
    pub first_fault: Option<FirstFault>,
    /// Highest duty on either channel over the replay.
    pub max_duty: f64,
    /// The actuator volts of that duty, V.
    pub max_actuator_v: f64,
    pub kp: f64,
    pub deadband_codes: u16,
    /// The law at the end of the replay (P, the observer, or the observer
    /// fallen back to P: a recording does not answer the observer's commands,
    /// so its innovations may well say so).
    pub law: LawStatus,
}

const COLUMNS: [&str; 5] = ["time_s", "code0", "code1", "liveness", "missed_slots"];

/// Parse a recording (the text of `path`).
pub fn parse_codes(text: &str, path: &Path) -> Result<Vec<CodeRow>, ReplayError> {
    let file_error = |message: String| ReplayError::File { path: path.to_path_buf(), message };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim_start().starts_with('#'));
    let Some((header_index, header)) = lines.find(|(_, l)| !l.trim().is_empty()) else {
        return Err(file_error(format!(
            "no header line; the first line must name the columns: {}",
            COLUMNS.join(",")
        )));
    };
    // Position of each known column in the header.
    let mut index: [Option<usize>; 5] = [None; 5];
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    for (i, name) in names.iter().enumerate() {
        match COLUMNS.iter().position(|c| c == name) {
            Some(k) if index[k].is_some() => {
                return Err(file_error(format!("line {}: column {name} appears twice", header_index + 1)))
            }
            Some(k) => index[k] = Some(i),
            None => {
                return Err(ReplayError::Value {
                    path: path.to_path_buf(),
                    line: header_index + 1,
                    column: i + 1,
                    name: (*name).to_string(),
                    message:
                        "not a column of a code recording: time_s, code0 and code1 are required, liveness \
                          and missed_slots optional"
                            .into(),
                })
            }
        }
    }
    for required in 0..3 {
        if index[required].is_none() {
            return Err(file_error(format!(
                "line {}: no {} column; a recording has time_s, code0 and code1 (and optionally liveness, \
                 missed_slots)",
                header_index + 1,
                COLUMNS[required]
            )));
        }
    }
    let mut rows: Vec<CodeRow> = Vec::new();
    for (n, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(file_error(format!(
                "line {}: {} fields, the header names {}",
                n + 1,
                fields.len(),
                names.len()
            )));
        }
        let value_error = |k: usize, message: String| ReplayError::Value {
            path: path.to_path_buf(),
            line: n + 1,
            column: index[k].map_or(0, |i| i + 1),
            name: COLUMNS[k].to_string(),
            message: format!("{:?}: {message}", index[k].map_or("", |i| fields[i])),
        };
        let field = |k: usize| index[k].map(|i| fields[i]);
        let code = |k: usize| -> Result<Option<u16>, ReplayError> {
            field(k)
                .map(|f| match f.parse::<u16>() {
                    Ok(c) if c <= 1023 => Ok(c),
                    _ => Err(value_error(k, "an MCP3008 code, an integer from 0 to 1023".into())),
                })
                .transpose()
        };
        let time_s = match field(0).map(str::parse::<f64>) {
            Some(Ok(t)) if t.is_finite() => t,
            _ => return Err(value_error(0, "a finite time in seconds".into())),
        };
        if let Some(prev) = rows.last() {
            if time_s <= prev.time_s {
                return Err(value_error(
                    0,
                    format!("times must increase (the row before is at {} s)", prev.time_s),
                ));
            }
        }
        let missed_slots = match field(4).map(str::parse::<u64>) {
            None => 0,
            Some(Ok(m)) if m <= MISSED_SLOTS_MAX => m,
            Some(_) => {
                return Err(value_error(
                    4,
                    format!("an integer from 0 to {MISSED_SLOTS_MAX}: slots missed before this row"),
                ))
            }
        };
        if rows.is_empty() && missed_slots != 0 {
            return Err(value_error(4, "0 on the first row: no slot comes before it".into()));
        }
        rows.push(CodeRow {
            time_s,
            codes: [code(1)?.unwrap_or(0), code(2)?.unwrap_or(0)],
            liveness: code(3)?,
            missed_slots,
        });
    }
    if rows.is_empty() {
        return Err(file_error("no data rows after the header".into()));
    }
    Ok(rows)
}

/// The recording's mean period against the profile's loop: the detectors
/// count samples and slots at the profile's rate, so a recording made at
/// another rate would shift every bound.
pub fn check_rate(rows: &[CodeRow], sample_rate_hz: f64, path: &Path) -> Result<(), ReplayError> {
    if rows.len() < 2 {
        return Ok(());
    }
    let slots: u64 = rows.iter().skip(1).map(|r| r.missed_slots + 1).sum();
    let span = rows[rows.len() - 1].time_s - rows[0].time_s;
    let period = span / slots as f64;
    let expected = 1.0 / sample_rate_hz;
    if (period / expected - 1.0).abs() > 0.1 {
        return Err(ReplayError::File {
            path: path.to_path_buf(),
            message: format!(
                "the rows are {:.6} s apart on average (missed slots counted), the profile's loop runs at {} Hz \
                 ({:.6} s): record at controller.sample_rate_hz, or replay with a profile of the recording's rate \
                 (within 10 %)",
                period, sample_rate_hz, expected
            ),
        });
    }
    Ok(())
}

/// Simulated time that jumps ahead by the missed slots a replay asks for.
struct ReplayClock {
    now: Duration,
    jump: Arc<Mutex<Duration>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Clock for ReplayClock {
    fn now(&self) -> Duration {
        self.now + *lock(&self.jump)
    }

    fn wait_until(&mut self, deadline: Duration) {
        let jump = std::mem::take(&mut *lock(&self.jump));
        self.now = (self.now + jump).max(deadline);
    }
}

/// The devices as they are: duty per channel and the EN line.
fn devices(pwm: &[MockPwm; 2], en: &MockEnablePin) -> ([f64; 2], bool) {
    let duty = |p: &MockPwm| {
        let s = p.state();
        if s.enabled && s.period_ns > 0 {
            s.pulse_width_ns as f64 / s.period_ns as f64
        } else {
            0.0
        }
    };
    ([duty(&pwm[0]), duty(&pwm[1])], en.is_high())
}

/// Run `rows` through the profile's Raspberry Pi bench, armed at its gain.
pub fn replay(profile: &Profile, rows: &[CodeRow]) -> Result<(Vec<ReplayTick>, ReplaySummary), ReplayError> {
    let mut config = RpiConfig::from_profile(profile)?;
    // No real-time setup for a replay: it runs on recorded time.
    config.rt = None;
    let rate = config.sample_rate_hz;
    let conversion = config.conversion;
    let (inputs, live_input, live_code) =
        (config.adc_channels, config.liveness.adc_channel, config.liveness.code);
    let adc = MockAdc::new();
    {
        let answers: Vec<[u16; 3]> =
            rows.iter().map(|r| [r.codes[0], r.codes[1], r.liveness.unwrap_or(live_code)]).collect();
        let mut s = adc.state();
        // The recording answers for the liveness input too.
        s.liveness = None;
        s.responder = Some(Box::new(move |index, input| {
            let Some(a) = usize::try_from(index).ok().and_then(|i| answers.get(i)) else { return 0 };
            if input == inputs[0] {
                a[0]
            } else if input == inputs[1] {
                a[1]
            } else if input == live_input {
                a[2]
            } else {
                0
            }
        }));
    }
    let pwm = [MockPwm::new(0), MockPwm::new(1)];
    let en = MockEnablePin::new();
    let bench = RpiBench::new(adc, pwm.clone(), Some(Box::new(en.clone())), config)?;
    // The profile's law, the observer built on the profile's model.
    let model = crate::model::build::build_model(profile)
        .map_err(|e| BenchError::Device { device: "model".into(), message: e.to_string() })?;
    let controller = Controller::for_profile(&model, profile)
        .map_err(|e| BenchError::Device { device: "controller".into(), message: e.to_string() })?;
    let kp = controller.kp();
    let jump = Arc::new(Mutex::new(Duration::ZERO));
    let clock = ReplayClock { now: Duration::ZERO, jump: Arc::clone(&jump) };
    let mut lp = Some(
        ControlLoop::new(bench, clock, controller, rate)
            .map_err(|e| BenchError::Device { device: "control loop".into(), message: e.to_string() })?,
    );
    if let Some(lp) = lp.as_mut() {
        lp.set_record_truth(false);
        lp.controller_mut().arm();
    }
    // The loop's own period, so that the jump is whole slots to the nanosecond.
    let period = Duration::from_secs_f64(1.0 / rate);
    let mut ticks = Vec::with_capacity(rows.len());
    let mut first_fault: Option<FirstFault> = None;
    let mut law = LawStatus::P;
    for (k, row) in rows.iter().enumerate() {
        let mut fault_now = None;
        if let Some(l) = lp.as_mut() {
            if row.missed_slots > 0 {
                // From the last slot's start to this one's, plus the slots missed.
                let slots = u32::try_from(row.missed_slots + 1).unwrap_or(u32::MAX);
                *lock(&jump) = period.saturating_mul(slots);
            } else {
                *lock(&jump) = Duration::ZERO;
            }
            law = l.controller().law_status();
            if let Err(e) = l.tick() {
                let kind = l.bench().last_fault().map_or("device", |f| f.kind());
                fault_now =
                    Some(FirstFault { kind, time_s: row.time_s, tick: k as u64, message: e.to_string() });
            }
        }
        if let Some(f) = fault_now {
            // What the control thread does on a bench error: stop, safe, let go.
            if let Some(mut l) = lp.take() {
                let _ = l.safe_stop();
            }
            first_fault.get_or_insert(f);
        }
        let (duty, enable) = devices(&pwm, &en);
        ticks.push(ReplayTick {
            time_s: row.time_s,
            duty,
            enable,
            fault: first_fault.as_ref().map(|f| f.kind),
        });
    }
    let law = lp.as_ref().map_or(law, |l| l.controller().law_status());
    drop(lp);
    let max_duty = ticks.iter().flat_map(|t| t.duty).fold(0.0, f64::max);
    let deadband_codes = match &profile.chain {
        Chain::Rpi(r) => r.deadband_codes,
        _ => 0,
    };
    let summary = ReplaySummary {
        ticks: ticks.len() as u64,
        first_fault,
        max_duty,
        max_actuator_v: conversion.volts_for_duty(max_duty),
        kp,
        deadband_codes,
        law,
    };
    Ok((ticks, summary))
}

/// The log: `time_s,duty0,duty1,enable,fault`, one line per tick, after the header.
pub fn log_csv(ticks: &[ReplayTick]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(ticks.len() * 40 + 40);
    s.push_str("time_s,duty0,duty1,enable,fault\n");
    for t in ticks {
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            t.time_s,
            t.duty[0],
            t.duty[1],
            u8::from(t.enable),
            t.fault.unwrap_or("")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> PathBuf {
        PathBuf::from("rec.csv")
    }

    #[test]
    fn recordings_parse_with_their_optional_columns() {
        let rows =
            parse_codes("# a comment\nmissed_slots,time_s,code0,code1\n0,0.1,3,0\n2,0.3,0,700\n", &path())
                .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1], CodeRow { time_s: 0.3, codes: [0, 700], liveness: None, missed_slots: 2 });
    }

    #[test]
    fn bad_values_name_the_line_the_column_and_what_is_allowed() {
        let e = parse_codes("time_s,code0,code1\n0.0,1,2\n0.1,1024,0\n", &path()).unwrap_err().to_string();
        assert_eq!(e, "rec.csv:3: column 2 (code0): \"1024\": an MCP3008 code, an integer from 0 to 1023");
        let e = parse_codes("time_s,code0,code1,liveness\n0.0,1,2,x\n", &path()).unwrap_err().to_string();
        assert!(e.starts_with("rec.csv:2: column 4 (liveness)"), "{e}");
        let e = parse_codes("time_s,code0,code1\n0.1,1,2\n0.1,1,2\n", &path()).unwrap_err().to_string();
        assert!(e.contains("rec.csv:3: column 1 (time_s)") && e.contains("increase"), "{e}");
        let e = parse_codes("time_s,code0,volts\n", &path()).unwrap_err().to_string();
        assert!(e.starts_with("rec.csv:1: column 3 (volts): not a column"), "{e}");
        let e = parse_codes("time_s,code0\n0,1\n", &path()).unwrap_err().to_string();
        assert!(e.contains("no code1 column"), "{e}");
        let e = parse_codes("time_s,code0,code1\n0,1\n", &path()).unwrap_err().to_string();
        assert!(e.contains("line 2: 2 fields"), "{e}");
        let e = parse_codes("time_s,code0,code1,missed_slots\n0,1,1,3\n", &path()).unwrap_err().to_string();
        assert!(e.contains("column 4 (missed_slots)") && e.contains("first row"), "{e}");
        let e = parse_codes("time_s,code0,code1\n", &path()).unwrap_err().to_string();
        assert!(e.contains("no data rows"), "{e}");
    }

    #[test]
    fn the_recording_must_run_at_the_profiles_rate() {
        let rows: Vec<CodeRow> = (0..100)
            .map(|k| CodeRow { time_s: k as f64 / 1000.0, codes: [0, 0], liveness: None, missed_slots: 0 })
            .collect();
        assert!(check_rate(&rows, 1000.0, &path()).is_ok());
        let e = check_rate(&rows, 1500.0, &path()).unwrap_err().to_string();
        assert!(e.contains("1500 Hz"), "{e}");
    }
}
