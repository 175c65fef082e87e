//! `avc-tui kinematics`: forward kinematics of the KUKA iiwa 7 R800.

use clap::Args;

#[derive(Debug, Args)]
pub struct KinematicsArgs {}

pub fn run(_args: &KinematicsArgs) -> anyhow::Result<()> {
    anyhow::bail!("kinematics is not wired yet")
}
