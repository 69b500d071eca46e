//! `luxcheck sweep` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck sweep`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck sweep` is not implemented yet")
}
