//! Commissioning of the Raspberry Pi bench before the paper's gains
//! (`avc-tui commission`, docs/raspberry-pi.md "Commissioning").
//!
//! Four steps, in order, each at a LOW voltage limit ([`LOW_LIMIT_V`] by
//! default), each stopping the walk when it fails:
//!
//! 1. [`rest`]: rest noise and ADC liveness per sensor channel, drivers at
//!    the safe state: the codes at rest, and the deadband (`[chain]
//!    deadband_codes`) they call for.
//! 2. [`driver`]: the driver table: duty steps up to the low limit on each
//!    actuator, the output read with a meter (typed by the operator, or the
//!    twin's own output on the simulated bench); checked monotonic, 0 V
//!    reachable at the safe state and at EN low, and proposed as the
//!    `[chain.hardware.driver]` table.
//! 3. [`sign`]: a train of low-limit pulses on each actuator at the model's
//!    first mode, the sensors' response compared in sign and size with the
//!    model's prediction for the same commands (the actuator-to-sensor
//!    coupling of `model`, through the same chain). A wrong sign is a
//!    swapped channel, patch or OUT+/OUT−: positive feedback, refused.
//! 4. [`damping`]: the free decay after a low-limit resonant burst with the
//!    loop open (Kp 0) and then closed at a small gain under the low limit:
//!    the decay rate must go up, not down.
//!
//! The outcome is a [`record::Record`] (JSON) with the measured values,
//! each step's verdict, when, and a fingerprint of the profile parts it
//! vouches for. The terminal UI on the hardware bench refuses to start
//! with an actuator limit above [`LOW_LIMIT_V`] unless a passed hardware
//! record matches the profile ([`record::gate`]).
//!
//! Everything here runs on any [`Bench`]: the simulated twin (how the
//! operator rehearses and how the tests exercise it), the Pi bench on the
//! mocks, and the real Pi. Nothing here prints: the [`Operator`] (a
//! client) shows the lines and answers the questions.

pub mod damping;
pub mod driver;
pub mod record;
pub mod rest;
pub mod rig;
mod sha256;
pub mod sign;

use serde::{Deserialize, Serialize};

pub use record::{gate, GateOk, Record};
pub use rig::Rig;

use crate::bench::chain::{Conversion, RpiConversion, SignalChain};
use crate::bench::{Bench, BenchError};
use crate::control::Clock;
use crate::model::ModalModel;
use crate::profile::Profile;

/// The default low voltage limit of the commissioning, and the highest
/// actuator limit the terminal UI accepts on the hardware bench without a
/// commissioning record: 35 V, 10 % of the drivers' 350 V. Below the 60 V
/// DC of a SELV circuit (IEC 61140), so a meter lead that slips or a hand
/// on a patch during the measurements is not a hazard; a tenth of the
/// authority of the paper's gains, so a wrong sign found by the sign test
/// drives a bounded, slow oscillation instead of 350 V of positive
/// feedback; and still enough to identify the sign: a train of resonant
/// pulses at 35 V gives the paper's bench a few volts at the sensor, well
/// above the 0.6 V diode drop.
pub const LOW_LIMIT_V: f64 = 35.0;

/// The highest low limit the commissioning accepts, V (20 % of full scale).
pub const MAX_LOW_LIMIT_V: f64 = 70.0;

#[derive(Debug, thiserror::Error)]
pub enum CommissionError {
    #[error("{0}")]
    Setup(String),
    #[error("bench: {0} (the bench was made safe)")]
    Bench(#[from] BenchError),
    #[error("the operator stopped the commissioning at: {0} (the bench was made safe)")]
    Stopped(String),
    #[error("meter: {0}")]
    Meter(String),
}

/// What a meter reading is of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeterWhat {
    /// The output of `actuator` with the others at 0, at `duty` (nominally `nominal_v`).
    Duty { actuator: usize, step: usize, duty: f64, nominal_v: f64 },
    /// The output of `actuator` at `duty` with the drivers' EN held low.
    EnLow { actuator: usize, duty: f64 },
    /// The output of `actuator` with the Pi switched off (measured before the session).
    Unpowered { actuator: usize },
}

/// A meter reading asked for; `twin_v` is what the simulated bench's own
/// chain gives there (the twin's driver is ideal: 0 V at EN low and unpowered).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeterRequest {
    pub what: MeterWhat,
    pub twin_v: Option<f64>,
}

/// The person at the bench (or a script standing in): shown the progress,
/// asked to confirm before each step and to read the meter.
pub trait Operator {
    /// A line for the person.
    fn say(&mut self, line: &str);
    /// Go on (`true`) or stop (`false`).
    fn confirm(&mut self, prompt: &str) -> Result<bool, CommissionError>;
    /// The meter's reading, V.
    fn meter(&mut self, request: &MeterRequest) -> Result<f64, CommissionError>;
}

/// Meter readings given beforehand (`--readings FILE`, TOML).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Readings {
    /// Output volts of each actuator with the Pi switched off.
    pub unpowered_volts: [f64; 2],
    /// Output volts of each actuator at the highest duty step with EN held low.
    pub en_low_volts: [f64; 2],
    /// Per actuator, the output volts at each duty step, in order.
    pub driver_volts: [Vec<f64>; 2],
}

impl Readings {
    /// Parse a readings file; errors name the file and the field.
    pub fn parse(text: &str, path: &std::path::Path) -> Result<Self, CommissionError> {
        toml::from_str(text).map_err(|e| {
            CommissionError::Meter(format!(
                "{}: {} (expected unpowered_volts = [a, b], en_low_volts = [a, b], driver_volts = [[..], [..]] \
                 with one reading per duty step)",
                path.display(),
                e.to_string().trim_end()
            ))
        })
    }

    /// The reading for a request.
    pub fn answer(&self, what: &MeterWhat) -> Result<f64, CommissionError> {
        match *what {
            MeterWhat::Unpowered { actuator } => Ok(self.unpowered_volts[actuator]),
            MeterWhat::EnLow { actuator, .. } => Ok(self.en_low_volts[actuator]),
            MeterWhat::Duty { actuator, step, .. } => {
                self.driver_volts[actuator].get(step).copied().ok_or_else(|| {
                    CommissionError::Meter(format!(
                        "driver_volts[{actuator}] has {} readings; step {step} needs one more (one per duty step, \
                         from duty 0)",
                        self.driver_volts[actuator].len()
                    ))
                })
            }
        }
    }
}

/// Where the meter readings come from when nobody types them.
#[derive(Debug, Clone, PartialEq)]
pub enum Meter {
    /// The simulated bench's own output (its chain and ideal driver).
    Twin,
    /// A readings file.
    Readings(Readings),
}

impl Meter {
    pub fn answer(&self, request: &MeterRequest) -> Result<f64, CommissionError> {
        match self {
            // To the millivolt, as a meter shows it.
            Meter::Twin => request.twin_v.map(|v| (v * 1e3).round() / 1e3).ok_or_else(|| {
                CommissionError::Meter(
                    "the twin's meter needs the simulated bench (--backend sim); on the hardware type the \
                     readings or give --readings FILE"
                        .into(),
                )
            }),
            Meter::Readings(r) => r.answer(&request.what),
        }
    }
}

/// An operator that confirms everything, reads a [`Meter`] and keeps the lines.
#[derive(Debug, Clone)]
pub struct Scripted {
    pub meter: Meter,
    pub lines: Vec<String>,
}

impl Scripted {
    pub fn new(meter: Meter) -> Self {
        Self { meter, lines: Vec::new() }
    }
}

impl Operator for Scripted {
    fn say(&mut self, line: &str) {
        self.lines.push(line.to_string());
    }
    fn confirm(&mut self, _prompt: &str) -> Result<bool, CommissionError> {
        Ok(true)
    }
    fn meter(&mut self, request: &MeterRequest) -> Result<f64, CommissionError> {
        self.meter.answer(request)
    }
}

/// Settings of a walk-through.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The low voltage limit, V (0 < limit ≤ [`MAX_LOW_LIMIT_V`]).
    pub low_limit_v: f64,
    /// Rest record of step 1, s.
    pub rest_s: f64,
    /// Duty steps above 0 of step 2.
    pub table_steps: usize,
    /// Time each duty step is held before the meter is read, s (the RC
    /// filter in front of the DRV2700 settles well within it).
    pub settle_s: f64,
    /// Pulses in the train of step 3 (one per first-mode period).
    pub sign_pulses: usize,
    /// Resonant cycles of the burst of step 4.
    pub burst_cycles: usize,
    /// Longest decay record of step 4, s.
    pub decay_s: f64,
    /// The small gain of step 4 (`None`: from the model, see [`damping::check_gain`]).
    pub check_kp: Option<f64>,
    /// What the proposed driver table names as its configuration.
    pub driver_configuration: String,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            low_limit_v: LOW_LIMIT_V,
            rest_s: 2.0,
            table_steps: 4,
            settle_s: 0.3,
            sign_pulses: 6,
            burst_cycles: 4,
            decay_s: 15.0,
            check_kp: None,
            driver_configuration: "flyback".into(),
        }
    }
}

impl Options {
    pub fn check(&self) -> Result<(), CommissionError> {
        let bad = |what: String| Err(CommissionError::Setup(what));
        if !(self.low_limit_v.is_finite() && self.low_limit_v > 0.0 && self.low_limit_v <= MAX_LOW_LIMIT_V) {
            return bad(format!(
                "low limit {} V: give a voltage in (0, {MAX_LOW_LIMIT_V}] (20 % of the drivers' 350 V at most)",
                self.low_limit_v
            ));
        }
        if self.table_steps == 0 || self.sign_pulses == 0 || self.burst_cycles == 0 {
            return bad(
                "the table needs at least one duty step, the sign test and the burst one pulse".into()
            );
        }
        for (what, v) in [("rest_s", self.rest_s), ("settle_s", self.settle_s), ("decay_s", self.decay_s)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{what} = {v}: must be > 0"));
            }
        }
        if let Some(k) = self.check_kp {
            if !(k.is_finite() && k > 0.0) {
                return bad(format!("check Kp {k}: must be > 0"));
            }
        }
        match self.driver_configuration.as_str() {
            "amplifier" | "flyback" => Ok(()),
            other => bad(format!("driver configuration {other:?}: \"amplifier\" or \"flyback\"")),
        }
    }
}

/// Which bench a record was made on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    Sim,
    Rpi,
}

impl BackendKind {
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Sim => "sim",
            BackendKind::Rpi => "rpi",
        }
    }
}

/// The profile the bench is opened from for commissioning: the original
/// with `controller.actuator_limit_v` lowered to `low_limit_v`, so that the
/// bench's own conversion (the second clamp) cannot exceed it either.
pub fn limited_profile(profile: &Profile, low_limit_v: f64) -> Profile {
    let mut p = profile.clone();
    p.controller.actuator_limit_v = p.controller.actuator_limit_v.min(low_limit_v);
    p
}

/// The Pi chain's conversion of a profile, or why it has none.
pub fn rpi_conversion(profile: &Profile) -> Result<RpiConversion, CommissionError> {
    let chain = SignalChain::for_profile(&profile.chain, &profile.controller)
        .map_err(|e| CommissionError::Setup(e.to_string()))?;
    match chain.conversion() {
        Conversion::Rpi(c) => Ok(*c),
        _ => Err(CommissionError::Setup(format!(
            "profile {}: [chain] kind = \"{}\": commissioning is for the Raspberry Pi chain (kind = \"rpi\")",
            profile.name,
            profile.chain.kind_name()
        ))),
    }
}

/// Each step's outcome so far.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Steps {
    pub rest: Option<rest::RestResult>,
    pub driver: Option<driver::DriverResult>,
    pub sign: Option<sign::SignResult>,
    pub damping: Option<damping::DampingResult>,
}

impl Steps {
    /// All four steps ran and passed.
    pub fn passed(&self) -> bool {
        self.rest.as_ref().is_some_and(|s| s.passed)
            && self.driver.as_ref().is_some_and(|s| s.passed)
            && self.sign.as_ref().is_some_and(|s| s.passed)
            && self.damping.as_ref().is_some_and(|s| s.passed)
    }

    /// The first failed step's verdict.
    pub fn failure(&self) -> Option<String> {
        let verdicts = [
            self.rest.as_ref().map(|s| (s.passed, "1 rest noise", &s.verdict)),
            self.driver.as_ref().map(|s| (s.passed, "2 driver table", &s.verdict)),
            self.sign.as_ref().map(|s| (s.passed, "3 sign test", &s.verdict)),
            self.damping.as_ref().map(|s| (s.passed, "4 damping check", &s.verdict)),
        ];
        for v in verdicts {
            match v {
                Some((false, name, why)) => return Some(format!("step {name}: {why}")),
                None => return Some("not every step ran".into()),
                _ => {}
            }
        }
        None
    }
}

/// Walk the four steps on `rig`, stopping at the first that fails. An
/// error (the bench, the meter, the operator stopping) ends the walk with
/// the bench safe; the steps done so far are lost only then.
pub fn walk<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    model: &ModalModel,
    kp_max: f64,
    options: &Options,
    op: &mut dyn Operator,
) -> Result<Steps, CommissionError> {
    options.check()?;
    let mut steps = Steps::default();
    let result = (|| {
        let limit = rig.limit_v();
        op.say(&format!(
            "Commissioning at a low limit of {limit} V on {} ({} Hz loop).",
            rig.bench().describe(),
            1.0 / rig.period_s()
        ));
        ask(rig, op, "Step 1/4, rest noise: the link at rest, nothing touching it, the drivers at 0 V.")?;
        let r = rest::run(rig, options.rest_s)?;
        op.say(&r.verdict);
        let ok = r.passed;
        steps.rest = Some(r);
        if !ok {
            return Ok(());
        }
        ask(
            rig,
            op,
            &format!(
                "Step 2/4, driver table: a meter on each driver's output (patch connected); duty steps up to {limit} V."
            ),
        )?;
        let d = driver::run(rig, options, op)?;
        op.say(&d.verdict);
        let ok = d.passed;
        steps.driver = Some(d);
        if !ok {
            return Ok(());
        }
        ask(
            rig,
            op,
            &format!(
                "Step 3/4, sign test: pulses of {limit} V on each actuator in turn; hands off the link."
            ),
        )?;
        let quiet = steps.rest.as_ref().map_or(0, |r| r.recommended_deadband_codes);
        let s = sign::run(rig, model, options, quiet)?;
        op.say(&s.verdict);
        let ok = s.passed;
        steps.sign = Some(s);
        if !ok {
            return Ok(());
        }
        ask(
            rig,
            op,
            &format!(
                "Step 4/4, damping check: a {limit} V burst, then the free decay open and at a small gain."
            ),
        )?;
        let g = damping::run(rig, model, options, kp_max, quiet)?;
        op.say(&g.verdict);
        steps.damping = Some(g);
        Ok(())
    })();
    rig.safe()?;
    result.map(|()| steps)
}

fn ask<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    op: &mut dyn Operator,
    prompt: &str,
) -> Result<(), CommissionError> {
    rig.safe()?;
    rig.pause();
    if op.confirm(prompt)? {
        Ok(())
    } else {
        Err(CommissionError::Stopped(prompt.to_string()))
    }
}

/// The twin's output volts of `actuator` over the last period, if the bench knows it.
pub(crate) fn twin_volts<B: Bench>(bench: &B, actuator: usize) -> Option<f64> {
    bench.truth().map(|t| t.applied_v[actuator])
}
