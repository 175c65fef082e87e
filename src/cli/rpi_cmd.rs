//! `--backend rpi`: open the Raspberry Pi bench a profile describes. Off a
//! Pi (or with SPI or the PWM overlay not enabled) this fails at once,
//! naming each device it could not open and what to enable: exit status 2.

use avc_tui::bench::rpi::{self, HardwareBench, OpenOptions};
use avc_tui::profile::Profile;

use super::UsageError;

/// The hardware bench, or a usage error naming the devices (or the keys
/// of `[chain.hardware]` it needs). `allow_no_rt`: `--allow-no-rt`.
pub fn open(profile: &Profile, allow_no_rt: bool) -> anyhow::Result<HardwareBench> {
    rpi::open_with(profile, OpenOptions { allow_no_rt })
        .map_err(|e| UsageError(format!("--backend rpi: {e}")).into())
}

/// `--headless --backend rpi`: open the bench, then refuse the experiments
/// that need a base motion driven by this program (on the hardware the
/// shaker and the robot have controllers of their own). Every experiment
/// kind of the plan format names such a motion today, so each one is listed
/// with what to do instead.
pub fn headless(profile: &Profile, allow_no_rt: bool) -> anyhow::Result<()> {
    let bench = open(profile, allow_no_rt)?;
    let needing: Vec<String> = profile
        .experiments
        .iter()
        .map(|e| format!("experiment {:?} ({:?}, excitation {})", e.name, e.kind, e.excitation.kind_name()))
        .collect();
    drop(bench);
    if needing.is_empty() {
        return Err(UsageError("the profile has no [[experiment]] to run".into()).into());
    }
    Err(UsageError(format!(
        "--headless --backend rpi: the Raspberry Pi bench opened, but these experiments need a simulated \
         excitation, which the hardware bench cannot apply (the shaker and the robot are driven by their own \
         controllers):\n  {}\nRun the plan on the twin (--backend sim), or run the experiments from the terminal \
         UI with --backend rpi and the excitation started on the shaker by hand. The bench was made safe.",
        needing.join("\n  ")
    ))
    .into())
}
