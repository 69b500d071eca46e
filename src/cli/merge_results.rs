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
    match crate::run::merge::merge_runs(&args.runs, &args.output) {
        Ok(merged) => run_outcome(&merged, &args.output, start.elapsed().as_secs_f64()),
        Err(e) => super::outcome::environment_fault(e, "writing the merged report", &args.output, &retry(args)),
    }
}

/// The command line that writes the merged report again.
fn retry(args: &Args) -> String {
    let runs: Vec<String> = args.runs.iter().map(|p| p.display().to_string()).collect();
    format!("luxcheck merge-results {} -o {}", runs.join(" "), args.output.display())
}
