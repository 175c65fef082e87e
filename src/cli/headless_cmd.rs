//! `avc-tui --headless`: run a profile's experiment plan.

use avc_tui::profile::load_profile;

use super::{RunArgs, UsageError};

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let Some(name) = &args.profile else {
        return Err(UsageError("--headless needs --profile NAME".into()).into());
    };
    let _profile = load_profile(name)?;
    anyhow::bail!("the headless runner is not wired yet")
}
