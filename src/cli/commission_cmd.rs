//! `avc-tui commission --profile P [--backend sim|rpi]`: the commissioning
//! walk-through of `avc_tui::commission` as a line-oriented dialogue on
//! stdin/stdout, and its record. Parsing and printing only; the steps,
//! their checks and the record are the library's.
//!
//! Exit status: 0 when every step passed, 1 when one failed (the record
//! says which; on the hardware it then unlocks nothing), 2 for bad
//! arguments, a bad profile or readings file, a record path holding a file
//! this program did not write, or `--backend rpi` off a Pi.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use avc_tui::bench::chain::SignalChain;
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::Bench;
use avc_tui::commission::record::{default_path, SIGNATURE};
use avc_tui::commission::{
    self, BackendKind, CommissionError, Meter, MeterRequest, MeterWhat, Operator, Options, Readings, Record,
    Rig, LOW_LIMIT_V,
};
use avc_tui::control::{Clock, SimClock, WallClock};
use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, resolve_profile_path};
use clap::{Args, ValueEnum};

use super::{Backend, UsageError, PROFILE_HELP};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DriverConfiguration {
    Amplifier,
    Flyback,
}

#[derive(Debug, Args)]
pub struct CommissionArgs {
    #[arg(long, short, help = PROFILE_HELP)]
    pub profile: String,
    /// The bench: the simulated twin (a rehearsal: its record never unlocks
    /// the hardware) or the Raspberry Pi hardware.
    #[arg(long, value_enum, default_value_t = Backend::Sim)]
    pub backend: Backend,
    /// The meter readings from FILE (TOML: unpowered_volts = [a, b],
    /// en_low_volts = [a, b], driver_volts = [[...], [...]], one reading per
    /// duty step from duty 0) instead of typing them. Without it the
    /// simulated bench reads its own output volts, the hardware asks.
    #[arg(long, value_name = "FILE")]
    pub readings: Option<PathBuf>,
    /// On the simulated bench, ask for the confirmations and the meter
    /// readings on the terminal as the hardware does (a rehearsal by hand).
    #[arg(long)]
    pub ask: bool,
    /// Answer every confirmation with yes (the meter readings are still
    /// asked for unless --readings gives them).
    #[arg(long)]
    pub yes: bool,
    /// The record to write (default: beside the profile,
    /// <profile stem>.commissioning.json). An existing file is replaced only
    /// if it is an earlier record; anything else is refused before the bench
    /// is touched.
    #[arg(long, value_name = "FILE")]
    pub commissioning: Option<PathBuf>,
    /// The low voltage limit of every step, V (at most 70, 20 % of the
    /// drivers' 350 V). Above 35 V the steps work outside a SELV circuit.
    #[arg(long, default_value_t = LOW_LIMIT_V, value_name = "V")]
    pub low_limit_v: f64,
    /// The small gain of the damping check (default: the smallest at which
    /// the model predicts three times the open-loop decay rate).
    #[arg(long, value_name = "KP")]
    pub check_kp: Option<f64>,
    /// The driver configuration the proposed [chain.hardware.driver] table names.
    #[arg(long, value_enum, default_value_t = DriverConfiguration::Flyback)]
    pub driver_configuration: DriverConfiguration,
    /// Print the record as JSON on stdout after the dialogue.
    #[arg(long)]
    pub json: bool,
    /// Hardware bench: drive the steps even if the thread gets no
    /// SCHED_FIFO or locked memory (refused without them otherwise, as the
    /// terminal UI's arming is).
    #[arg(long)]
    pub allow_no_rt: bool,
}

/// The person at the terminal; confirmations and meter readings on stdin,
/// unless scripted.
struct Terminal {
    /// Confirm without asking.
    yes: bool,
    /// Meter readings without asking.
    meter: Option<Meter>,
}

fn say_line(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// One line from stdin; `None` at its end.
fn read_line() -> Result<Option<String>, CommissionError> {
    let mut line = String::new();
    match std::io::stdin().lock().read_line(&mut line) {
        Ok(0) => Ok(None),
        Ok(_) => Ok(Some(line.trim().to_string())),
        Err(e) => Err(CommissionError::Meter(format!("standard input: {e}"))),
    }
}

fn meter_prompt(what: &MeterWhat) -> String {
    match *what {
        MeterWhat::Unpowered { actuator } => {
            format!("actuator {actuator}: output volts measured with the Pi switched off, V: ")
        }
        MeterWhat::Duty { actuator, duty, nominal_v, .. } => {
            format!("actuator {actuator} at duty {duty:.4} (nominally {nominal_v:.2} V): meter reading, V: ")
        }
        MeterWhat::EnLow { actuator, duty } => format!(
            "actuator {actuator} still at duty {duty:.4}: hold the drivers' EN low (press the emergency stop), \
             meter reading, V: "
        ),
    }
}

/// A prompt on stdout, flushed, without a panic on a closed or full stdout
/// (the answer is then the end of input: the step stops).
fn prompt_out(text: &str) -> Result<(), CommissionError> {
    super::print_out(text).map_err(|e| CommissionError::Stopped(format!("a prompt ({e})")))?;
    let _ = std::io::stdout().flush();
    Ok(())
}

impl Operator for Terminal {
    fn say(&mut self, line: &str) {
        say_line(line);
    }

    fn confirm(&mut self, prompt: &str) -> Result<bool, CommissionError> {
        if self.yes {
            say_line(prompt);
            return Ok(true);
        }
        prompt_out(&format!("{prompt}\n  Enter goes on, q stops: "))?;
        Ok(matches!(read_line()?, Some(answer) if !answer.eq_ignore_ascii_case("q")))
    }

    fn meter(&mut self, request: &MeterRequest) -> Result<f64, CommissionError> {
        let prompt = meter_prompt(&request.what);
        if let Some(m) = &self.meter {
            let v = m.answer(request)?;
            say_line(&format!("{prompt}{v}"));
            return Ok(v);
        }
        for _ in 0..5 {
            prompt_out(&prompt)?;
            let Some(answer) = read_line()? else {
                return Err(CommissionError::Stopped("a meter reading (end of input)".into()));
            };
            if answer.eq_ignore_ascii_case("q") {
                return Err(CommissionError::Stopped("a meter reading".into()));
            }
            match answer.parse::<f64>() {
                Ok(v) if v.is_finite() => return Ok(v),
                _ => say_line(&format!("  {answer:?} is not a number of volts; type e.g. 8.7, or q to stop")),
            }
        }
        Err(CommissionError::Stopped("a meter reading (five answers that were no number)".into()))
    }
}

/// Refuse, before the bench is touched, a record path holding anything but an earlier record.
fn check_record_path(path: &Path) -> anyhow::Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(_) => Ok(()),
        Ok(m) if m.is_file() => {
            let text = std::fs::read(path).unwrap_or_default();
            if text.starts_with(SIGNATURE.as_bytes()) {
                Ok(())
            } else {
                Err(UsageError(format!(
                    "--commissioning {}: the file exists and is not a commissioning record written by avc-tui; give \
                     the path of a new file, or move that file away",
                    path.display()
                ))
                .into())
            }
        }
        Ok(_) => Err(UsageError(format!(
            "--commissioning {}: not a regular file; give the path of a new file",
            path.display()
        ))
        .into()),
    }
}

pub fn run(args: &CommissionArgs) -> anyhow::Result<()> {
    let profile = load_profile(&args.profile)?;
    let profile_path = resolve_profile_path(&args.profile)?;
    let record_path = match &args.commissioning {
        Some(p) => p.clone(),
        None if avc_tui::profile::builtin::is_builtin(&profile_path) => {
            return Err(UsageError(format!(
                "--commissioning: profile {} is the copy built into the binary, which has no directory to \
                 keep its record beside: give --commissioning FILE (a hardware bench needs a profile file of \
                 its own anyway: its GPIOs and its measured driver table)",
                args.profile
            ))
            .into())
        }
        None => default_path(&profile_path),
    };
    check_record_path(&record_path)?;
    let options = Options {
        low_limit_v: args.low_limit_v,
        check_kp: args.check_kp,
        driver_configuration: match args.driver_configuration {
            DriverConfiguration::Amplifier => "amplifier".into(),
            DriverConfiguration::Flyback => "flyback".into(),
        },
        ..Options::default()
    };
    options.check().map_err(|e| UsageError(format!("commission: {e}")))?;
    let limited = commission::limited_profile(&profile, options.low_limit_v);
    let conversion = commission::rpi_conversion(&limited).map_err(|e| UsageError(e.to_string()))?;
    let readings = match &args.readings {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| UsageError(format!("--readings {}: cannot read it: {e}", path.display())))?;
            Some(Readings::parse(&text, path).map_err(|e| UsageError(e.to_string()))?)
        }
        None => None,
    };
    let simulated = args.backend == Backend::Sim;
    let meter = match (readings, simulated && !args.ask) {
        (Some(r), _) => Some(Meter::Readings(r)),
        (None, true) => Some(Meter::Twin),
        (None, false) => None,
    };
    let mut op = Terminal { yes: args.yes || (simulated && !args.ask), meter };
    let model = build_model(&profile)?;
    let rate = profile.controller.sample_rate_hz;
    let kp_max = profile.controller.kp;
    let (steps, bench) = if simulated {
        let chain = SignalChain::for_profile(&limited.chain, &limited.controller)?;
        let bench = SimBench::with_chain(&model, chain, rate)?;
        walk(bench, SimClock::new(), rate, &options, conversion, &model, kp_max, &mut op)?
    } else {
        let bench = super::rpi_cmd::open(&limited, args.allow_no_rt)?;
        walk(bench, WallClock::new(), rate, &options, conversion, &model, kp_max, &mut op)?
    };
    let kind = if simulated { BackendKind::Sim } else { BackendKind::Rpi };
    let record =
        Record::new(&profile, &profile_path, kind, bench, SystemTime::now(), options.low_limit_v, steps);
    record.write(&record_path).map_err(|e| UsageError(format!("--commissioning: {e}")))?;
    if args.json {
        outln!("{}", record.to_json().trim_end());
    }
    if let Some(d) = record.recommended.deadband_codes {
        say_line(&format!("Recommended for the profile: [chain] deadband_codes = {d}"));
    }
    say_line(&format!("Commissioning record written: {}", record_path.display()));
    match (&record.failure, kind) {
        (None, BackendKind::Rpi) => {
            say_line(&format!(
                "PASS: the terminal UI may now arm the hardware bench above {LOW_LIMIT_V} V with this profile, as long \
                 as [chain], [controller] and the model stay as they are"
            ));
            Ok(())
        }
        (None, BackendKind::Sim) => {
            say_line(
                "PASS (rehearsal on the simulated twin: this record does not unlock the hardware; run it again with \
                 --backend rpi on the Pi)",
            );
            Ok(())
        }
        (Some(why), _) => {
            anyhow::bail!("commissioning FAILED at {why}; the record says so and unlocks nothing")
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn walk<B: Bench, C: Clock>(
    bench: B,
    clock: C,
    rate: f64,
    options: &Options,
    conversion: avc_tui::bench::chain::RpiConversion,
    model: &avc_tui::model::ModalModel,
    kp_max: f64,
    op: &mut Terminal,
) -> anyhow::Result<(commission::Steps, String)> {
    let describe = bench.describe();
    let mut rig = Rig::new(bench, clock, rate, options.low_limit_v, conversion)?;
    let steps = commission::walk(&mut rig, model, kp_max, options, op)?;
    Ok((steps, describe))
}
