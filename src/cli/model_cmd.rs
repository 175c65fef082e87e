//! `avc-tui model`: the modal summary and FRF table of a profile.

use clap::Args;

use avc_tui::profile::load_profile;

#[derive(Debug, Args)]
pub struct ModelArgs {
    /// Profile name (looked up in profiles/) or path to a .toml file.
    #[arg(long, short)]
    pub profile: String,
    /// Print JSON for scripts.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &ModelArgs) -> anyhow::Result<()> {
    let _profile = load_profile(&args.profile)?;
    anyhow::bail!("the model report is not wired yet")
}
