//! `luxcheck fisheye-illuminance` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck fisheye-illuminance`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck fisheye-illuminance`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck fisheye-illuminance` is not implemented yet")
}
