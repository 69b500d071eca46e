//! `luxcheck merge-results DIR… -o OUT`: join the outputs of sharded runs into one report.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use super::{Global, Outcome};
use crate::report::{self, Counts, RunSummary};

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
    let plots_out = args.output.join("plots");
    std::fs::create_dir_all(&plots_out).with_context(|| format!("cannot create {}", plots_out.display()))?;
    let mut merged = RunSummary::default();
    let mut seen = std::collections::BTreeMap::new();
    for dir in &args.runs {
        let s = RunSummary::read(dir)?;
        if merged.tool.is_empty() {
            merged.tool = s.tool.clone();
            merged.started = s.started.clone();
            merged.parameters = s.parameters.clone();
            merged.parameters.remove("shard");
        }
        merged.seconds += s.seconds;
        merged.inputs.extend(s.inputs.iter().cloned());
        for row in s.rows {
            if let Some(first) = seen.insert(row.key(), dir.clone()) {
                anyhow::bail!("row {:?} is in both {} and {}: shards must be disjoint", row.key(), first.display(), dir.display());
            }
            for plot in &row.plots {
                let (from, to) = (dir.join(plot), args.output.join(plot));
                if from != to && from.exists() {
                    std::fs::copy(&from, &to).with_context(|| format!("cannot copy {} to {}", from.display(), to.display()))?;
                }
            }
            merged.rows.push(row);
        }
    }
    merged.inputs.sort();
    merged.inputs.dedup();
    merged.rows.sort_by(|a, b| (&a.capture_id, a.frame, &a.method).cmp(&(&b.capture_id, b.frame, &b.method)));
    merged.counts = Counts::of(&merged.rows);
    report::write_run_outputs(&args.output, &merged)?;
    super::run::finish(&merged, &args.output, start.elapsed().as_secs_f64())
}
