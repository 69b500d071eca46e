//! `luxcheck expose` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck expose`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck expose`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck expose` is not implemented yet")
}
