//! `luxcheck run` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck run`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck run` is not implemented yet")
}
