//! `luxcheck develop` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck develop`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck develop`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck develop` is not implemented yet")
}
