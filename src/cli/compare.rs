//! `luxcheck compare` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck compare`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck compare`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck compare` is not implemented yet")
}
