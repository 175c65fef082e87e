//! `avc-tui replay --profile P --adc FILE.csv --out LOG.csv [--json]`: run
//! recorded MCP3008 codes through the Raspberry Pi bench's own logic
//! (`avc_tui::bench::rpi::replay`) and write every tick's duties, EN line and
//! fault. The log is written atomically, and an existing LOG.csv is replaced
//! only if avc-tui wrote it; FILE.csv must be a regular file (not a FIFO or
//! a device). A fault found is a result, not an error: exit status 0.

use std::path::{Path, PathBuf};

use anyhow::Context;
use avc_tui::bench::rpi::replay::{self, ReplayError};
use avc_tui::profile::load_profile;
use avc_tui::report::{check_not_input, OutputFile, OwnMark, SIGNATURE};
use clap::Args;

use super::fit_cmd::output_error;
use super::{print_out, UsageError, PROFILE_HELP};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    #[arg(long, short, help = PROFILE_HELP)]
    pub profile: String,
    /// The recorded codes: a CSV with a header naming `time_s,code0,code1`
    /// and optionally `liveness` and `missed_slots` (docs/raspberry-pi.md,
    /// "Replay"). A regular file.
    #[arg(long, value_name = "FILE.csv")]
    pub adc: PathBuf,
    /// The log, `time_s,duty0,duty1,enable,fault` per tick: a new file, or
    /// an earlier log of avc-tui (replaced atomically).
    #[arg(long, value_name = "LOG.csv")]
    pub out: PathBuf,
    /// Print the summary (ticks, first fault, highest duty) as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The recording's text, refusing anything but a regular file before opening it
/// (a FIFO would block, a device never end).
/// The recording through the program's one input layer (a FIFO or a device
/// refused before opening, the size capped, a BOM dropped, a UTF-8 error
/// located).
fn read_recording(path: &Path) -> anyhow::Result<String> {
    avc_tui::profile::load::read_input_text(path)
        .map_err(|e| UsageError(format!("--adc {}: cannot read it: {e}", super::shown(path))).into())
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    let profile = load_profile(&args.profile)?;
    let out = OutputFile::check("--out", &args.out, OwnMark::Signature, false).map_err(output_error)?;
    check_not_input("--out", &args.out, &[("--adc", &args.adc)]).map_err(output_error)?;
    let text = read_recording(&args.adc)?;
    let bad = |e: ReplayError| -> anyhow::Error {
        match e {
            ReplayError::Bench(b) => UsageError(format!("profile {}: {b}", profile.name)).into(),
            other => UsageError(other.to_string()).into(),
        }
    };
    let rows = replay::parse_codes(&text, &args.adc).map_err(bad)?;
    replay::check_rate(&rows, profile.controller.sample_rate_hz, &args.adc).map_err(bad)?;
    let (ticks, summary) = replay::replay(&profile, &rows).map_err(bad)?;
    let log = format!(
        "{SIGNATURE} {}: replay of {} through profile {} (Kp {}, deadband {} codes)\n{}",
        env!("CARGO_PKG_VERSION"),
        args.adc.display(),
        profile.name,
        summary.kp,
        summary.deadband_codes,
        replay::log_csv(&ticks)
    );
    out.write(log).map_err(output_error).context("writing the replay log")?;
    if args.json {
        let value = serde_json::json!({
            "program": env!("CARGO_PKG_NAME"),
            "version": env!("CARGO_PKG_VERSION"),
            "profile": profile.name,
            "adc": args.adc.display().to_string(),
            "out": args.out.display().to_string(),
            "summary": summary,
        });
        print_out(&(avc_tui::report::json::to_string_pretty(&value)? + "\n"))
    } else {
        let fault = summary.first_fault.as_ref().map_or_else(
            || "no fault".to_string(),
            |f| format!("first fault at {} s (row {}): {} — {}", f.time_s, f.tick, f.kind, f.message),
        );
        let law = match summary.law {
            avc_tui::control::LawStatus::P => String::new(),
            avc_tui::control::LawStatus::Observer { authority, nis } => {
                format!(", observer law (authority {authority:.2}, innovation average {nis:.2})")
            }
            avc_tui::control::LawStatus::FellBack { since_s, nis } => format!(
                ", observer law fell back to P at {since_s:.3} s (innovation average {nis:.1}: the recording \
                 does not answer the observer's commands as its model expects)"
            ),
        };
        print_out(&format!(
            "{} ticks at Kp {}{law}, highest duty {:.3} ({:.1} V); {fault}\nwrote {}\n",
            summary.ticks,
            summary.kp,
            summary.max_duty,
            summary.max_actuator_v,
            args.out.display()
        ))
    }
}
