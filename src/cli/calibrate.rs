//! `luxcheck calibrate` (not implemented yet: see its issue).

use super::{Global, Outcome};

/// Arguments of `luxcheck calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `luxcheck calibrate`.
pub fn run(_args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::bail!("`luxcheck calibrate` is not implemented yet")
}
