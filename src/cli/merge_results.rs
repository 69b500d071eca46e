//! `luxcheck merge-results DIR… -o OUT`: join the outputs of sharded runs into one report
//! ([`crate::run::merge`]). Every folder is checked before anything is written; a bad set of
//! shards is an error (exit 2) that leaves the output folder untouched.

use std::path::PathBuf;
use std::time::Instant;

use super::{run_outcome, Global, Outcome};

/// Arguments of `luxcheck merge-results`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run folders to join (each with a summary.json and plots/).
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Output folder of the joined report.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `luxcheck merge-results`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let start = Instant::now();
    let merged = crate::run::merge::merge_runs(&args.runs, &args.output)?;
    run_outcome(&merged, &args.output, start.elapsed().as_secs_f64())
}
