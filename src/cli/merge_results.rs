//! `luxcheck merge-results` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck merge-results`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck merge-results`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck merge-results` is not implemented yet")
}
