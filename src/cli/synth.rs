//! `luxcheck synth` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck synth`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck synth`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck synth` is not implemented yet")
}
