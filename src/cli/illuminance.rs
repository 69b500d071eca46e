//! `luxcheck illuminance` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck illuminance`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck illuminance`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck illuminance` is not implemented yet")
}
