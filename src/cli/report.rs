//! `luxcheck report DIR`: rebuild a run folder's outputs from its journal, or from its
//! `summary.json` (a `merge-results` folder, or an old report to refresh), without re-running
//! anything ([`crate::run::rebuild_report`]).

use std::path::PathBuf;
use std::time::Instant;

use super::{run_outcome, Global, Outcome};
use crate::journal::JOURNAL_FILE;
use crate::results::SUMMARY_FILE;
use crate::run::ReportSource;

/// Where `luxcheck report` takes the results from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    /// The journal when the folder has one, else summary.json.
    Auto,
    /// `journal.jsonl` (the records of a run, possibly interrupted).
    Journal,
    /// `summary.json` (written by `run` or `merge-results`).
    Summary,
}

/// Arguments of `luxcheck report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The run folder.
    pub dir: PathBuf,
    /// Take the results from the journal, from summary.json, or (auto) the journal if present.
    #[arg(long, value_enum, default_value_t = Source::Auto)]
    pub from: Source,
}

/// Runs `luxcheck report`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let start = Instant::now();
    let from = match args.from {
        Source::Auto => ReportSource::Auto,
        Source::Journal => ReportSource::Journal,
        Source::Summary => ReportSource::Summary,
    };
    let (summary, source) = match crate::run::rebuild_report(&args.dir, from) {
        Ok(r) => r,
        Err(e) => return super::outcome::environment_fault(e, "writing the report", &args.dir, &format!("luxcheck report {}", args.dir.display())),
    };
    let mut outcome = run_outcome(&summary, &args.dir, start.elapsed().as_secs_f64())?;
    outcome.json["source"] = serde_json::json!(if source == ReportSource::Journal { JOURNAL_FILE } else { SUMMARY_FILE });
    if let Some(inc) = &summary.incomplete {
        outcome.json["incomplete"] = serde_json::to_value(inc)?;
        outcome.human.push_str(&format!("INCOMPLETE: {}\n", inc.reason));
    }
    Ok(outcome)
}
