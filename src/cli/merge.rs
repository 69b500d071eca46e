//! `luxcheck merge` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck merge`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck merge`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck merge` is not implemented yet")
}
