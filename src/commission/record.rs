//! The commissioning record, and the gate the terminal UI passes on the
//! hardware bench.
//!
//! A record is JSON, written by `avc-tui commission` through
//! [`crate::report::atomic::write_own_file_signed`]: atomically, and over an
//! existing file only if that file is an earlier record (it starts with
//! [`SIGNATURE`], the record's first field). It holds each step's measured
//! values and verdict, when, on which bench, and a [`Fingerprint`] of the
//! profile parts it vouches for:
//!
//! - `chain`: the whole `[chain]` table with `[chain.hardware]` and
//!   `[chain.faults]` (the conversions, the wiring, the driver's gain, the
//!   detectors): what the four steps measured;
//! - `controller`: `[controller]` (the gain, the actuator limit, the rate):
//!   the loop the damping check closed a small version of;
//! - `model`: `[link]`, `[[patch]]`, `[model]`, `[sensor_circuit]` and
//!   `[calibration]`: the model the sign and the size of the responses were
//!   checked against.
//!
//! Each is the SHA-256 of the part's JSON serialisation (fields in the
//! profile format's order, numbers as the program reads them), so that a
//! comment or a reordering in the TOML changes nothing and any change of a
//! value does. The experiment plan, the robot, the name and description
//! are not vouched for: they do not change what the bench does when armed.
//!
//! Where records live: by default beside the profile,
//! `<profile directory>/<profile stem>.commissioning.json` ([`default_path`]);
//! `--commissioning FILE` chooses another (for the command and the UI alike).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::driver::DriverTable;
use super::sha256::sha256_hex;
use super::{BackendKind, Steps, LOW_LIMIT_V};
use crate::profile::Profile;
use crate::report::atomic::write_own_file_signed;
use crate::report::ReportError;

/// The value of the record's first field.
pub const WRITTEN_BY: &str = "avc-tui commission";
/// What every record starts with (pretty JSON, the first field).
pub const SIGNATURE: &str = "{\n  \"written_by\": \"avc-tui commission\"";
/// The record format's version.
pub const FORMAT: u32 = 1;

/// The SHA-256 of each vouched-for part of a profile.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fingerprint {
    pub chain: String,
    pub controller: String,
    pub model: String,
}

fn digest<T: Serialize>(value: &T) -> String {
    // Serialising the profile's own types cannot fail (no maps with non-string keys).
    sha256_hex(serde_json::to_string(value).unwrap_or_default().as_bytes())
}

impl Fingerprint {
    pub fn of(p: &Profile) -> Self {
        let model = (&p.link, &p.patches, &p.model, &p.sensor_circuit, &p.calibration);
        Self { chain: digest(&p.chain), controller: digest(&p.controller), model: digest(&model) }
    }

    /// The parts whose digests differ from `other`'s.
    pub fn changed(&self, other: &Fingerprint) -> Vec<&'static str> {
        let mut out = Vec::new();
        if self.chain != other.chain {
            out.push("[chain] (with [chain.hardware] and [chain.faults])");
        }
        if self.controller != other.controller {
            out.push("[controller]");
        }
        if self.model != other.model {
            out.push("the model ([link], [[patch]], [model], [sensor_circuit], [calibration])");
        }
        out
    }
}

/// What the steps measured that belongs in the profile.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Recommended {
    /// `[chain] deadband_codes`.
    pub deadband_codes: Option<u16>,
    /// `[chain.hardware.driver]`.
    pub driver: Option<DriverTable>,
}

/// A commissioning record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Always [`WRITTEN_BY`]: the first field, the file's signature.
    pub written_by: String,
    pub format: u32,
    pub program_version: String,
    pub profile: String,
    pub profile_path: String,
    /// The bench it was made on: only an `rpi` record unlocks the hardware.
    pub backend: BackendKind,
    pub bench: String,
    pub when_unix_s: u64,
    /// `YYYYMMDDTHHMMSSZ`.
    pub when_utc: String,
    pub low_limit_v: f64,
    /// Every step ran and passed.
    pub passed: bool,
    /// The first failed step, in words.
    pub failure: Option<String>,
    pub fingerprint: Fingerprint,
    pub recommended: Recommended,
    pub steps: Steps,
}

impl Record {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        profile: &Profile,
        profile_path: &Path,
        backend: BackendKind,
        bench: String,
        when: std::time::SystemTime,
        low_limit_v: f64,
        steps: Steps,
    ) -> Self {
        let when_unix_s = when.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        let recommended = Recommended {
            deadband_codes: steps.rest.as_ref().filter(|r| r.passed).map(|r| r.recommended_deadband_codes),
            driver: steps.driver.as_ref().and_then(|d| d.proposed.clone()),
        };
        Self {
            written_by: WRITTEN_BY.into(),
            format: FORMAT,
            program_version: env!("CARGO_PKG_VERSION").into(),
            profile: profile.name.clone(),
            profile_path: profile_path.display().to_string(),
            backend,
            bench,
            when_unix_s,
            when_utc: crate::tui::record::utc_stamp(when),
            low_limit_v,
            passed: steps.passed(),
            failure: steps.failure(),
            fingerprint: Fingerprint::of(profile),
            recommended,
            steps,
        }
    }

    /// The record as the file's text.
    pub fn to_json(&self) -> String {
        // Straight from the struct, so the fields keep their order and
        // `written_by` comes first (a `serde_json::Value` would sort them).
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }

    /// Write the record to `path` (atomically; an existing file only if it is
    /// an earlier record).
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        write_own_file_signed(path, self.to_json(), SIGNATURE)
    }
}

/// `<profile directory>/<profile stem>.commissioning.json`.
pub fn default_path(profile_path: &Path) -> PathBuf {
    let stem =
        profile_path.file_stem().map_or_else(|| "profile".into(), |s| s.to_string_lossy().into_owned());
    profile_path.with_file_name(format!("{stem}.commissioning.json"))
}

/// What the gate needs of a record (the rest may grow in later formats).
#[derive(Debug, Deserialize)]
struct Head {
    written_by: String,
    backend: BackendKind,
    passed: bool,
    failure: Option<String>,
    when_utc: String,
    fingerprint: Fingerprint,
}

/// Why the gate let the UI start.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GateOk {
    /// The actuator limit is at or below [`LOW_LIMIT_V`]: no record needed.
    LowLimit { record: PathBuf },
    /// A passed hardware record matches the profile.
    Commissioned { record: PathBuf, when_utc: String },
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct GateRefusal(pub String);

/// May the terminal UI drive the hardware bench with this profile? Above
/// [`LOW_LIMIT_V`] only with a passed `rpi` record at `record` (or the
/// default path) whose fingerprint matches the profile. `command_profile`
/// is how the refusal names the profile in the command to run.
pub fn gate(
    profile: &Profile,
    profile_path: &Path,
    record: Option<&Path>,
    command_profile: &str,
) -> Result<GateOk, GateRefusal> {
    let path = record.map_or_else(|| default_path(profile_path), Path::to_path_buf);
    let limit = profile.controller.actuator_limit_v;
    // The observer law acts on a model of the bench, not only on its
    // readings: it needs a passed commissioning of this very profile at any limit.
    let observer = profile.controller.law == crate::profile::ControlLaw::Observer;
    if limit <= LOW_LIMIT_V && !observer {
        return Ok(GateOk::LowLimit { record: path });
    }
    let needs = if observer {
        "[controller] law = \"observer\" drives the hardware from a model of the bench, which needs a passed \
         commissioning of this profile whatever the actuator limit"
            .to_string()
    } else {
        format!(
            "[controller] actuator_limit_v = {limit} V is above the {LOW_LIMIT_V} V the hardware bench allows \
             without commissioning"
        )
    };
    let otherwise = if observer {
        "use law = \"p\" (with actuator_limit_v at most {LOW_LIMIT_V} V) to look at the bench uncommissioned"
            .replace("{LOW_LIMIT_V}", &LOW_LIMIT_V.to_string())
    } else {
        format!("lower actuator_limit_v to {LOW_LIMIT_V} V or less to look at the bench uncommissioned")
    };
    if record.is_none() && crate::profile::builtin::is_builtin(profile_path) {
        return Err(GateRefusal(format!(
            "--backend rpi: arming refused: {needs}, and profile {command_profile} is the copy built \
             into the binary, which has no directory to keep a record beside. A hardware bench needs a profile \
             of its own (its GPIOs, its measured driver table): copy it to a file, commission that with \
             `avc-tui commission --profile FILE --backend rpi`, or give --commissioning RECORD"
        )));
    }
    let flag = record.map_or(String::new(), |r| format!(" --commissioning {}", r.display()));
    let refuse = |why: String| {
        GateRefusal(format!(
            "--backend rpi: arming refused: {needs}, and {why}. Commission the bench first: \
             `avc-tui commission --profile {command_profile} --backend rpi{flag}` (it writes {}); or \
             {otherwise}",
            path.display()
        ))
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(refuse(format!("there is no commissioning record at {}", path.display())))
        }
        Err(e) => {
            return Err(refuse(format!("the commissioning record {} cannot be read ({e})", path.display())))
        }
    };
    let head: Head = match serde_json::from_str(&text) {
        Ok(h) if text.starts_with(SIGNATURE) => h,
        _ => {
            return Err(refuse(format!(
                "{} is not a commissioning record written by avc-tui commission",
                path.display()
            )))
        }
    };
    debug_assert_eq!(head.written_by, WRITTEN_BY);
    if head.backend != BackendKind::Rpi {
        return Err(refuse(format!(
            "the record {} is a rehearsal on the simulated twin (backend \"{}\"), not a commissioning of the hardware",
            path.display(),
            head.backend.name()
        )));
    }
    if !head.passed {
        return Err(refuse(format!(
            "the record {} is of a commissioning that did not pass ({})",
            path.display(),
            head.failure.as_deref().unwrap_or("a step failed")
        )));
    }
    let changed = Fingerprint::of(profile).changed(&head.fingerprint);
    if !changed.is_empty() {
        return Err(refuse(format!(
            "the record {} (of {}) does not match the profile: {} changed since",
            path.display(),
            head.when_utc,
            changed.join(", ")
        )));
    }
    Ok(GateOk::Commissioned { record: path, when_utc: head.when_utc })
}
