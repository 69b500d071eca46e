//! `luxcheck inspect` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck inspect`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck inspect` is not implemented yet")
}
