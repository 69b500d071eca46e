//! `luxcheck compare BASELINE CURRENT`: the regression gate ([`crate::report::regression`],
//! whose module doc tables the tolerances). Exit codes: 0 no change, 1 a change, 2 bad input
//! (missing or malformed summary.json, a tolerance that is not a finite number ≥ 0).

use std::path::PathBuf;

use super::{Global, Outcome, EXIT_CHECK_FAILED, EXIT_OK};
use crate::report::regression::{self, Tolerances};
use crate::results::RunSummary;

/// Arguments of `luxcheck compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Baseline run folder (or its summary.json).
    pub baseline: PathBuf,
    /// Current run folder (or its summary.json).
    pub current: PathBuf,
    /// Relative tolerance of ratios, scales and illuminances (|cur/base − 1|).
    #[arg(long, default_value_t = 0.002)]
    pub tolerance: f64,
    /// Absolute tolerance of log2 statistics and saturated fractions.
    #[arg(long, default_value_t = 0.005)]
    pub abs_tolerance: f64,
    /// Output form: `text` (default), `markdown` (a table of the changes, for a CI job summary
    /// or a merge-request comment) or `json` (the same object `--json` prints).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// Output form of `compare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Text,
    Markdown,
    Json,
}

/// Runs `luxcheck compare`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let tol = Tolerances { relative: args.tolerance, absolute: args.abs_tolerance };
    tol.validate().map_err(anyhow::Error::msg)?;
    let base = RunSummary::read(&args.baseline)?;
    let cur = RunSummary::read(&args.current)?;
    let result = regression::compare_runs(&base, &cur, tol);
    let exit_code = if result.changes.is_empty() { EXIT_OK } else { EXIT_CHECK_FAILED };
    let json = serde_json::json!({
        "baseline": args.baseline.display().to_string(),
        "current": args.current.display().to_string(),
        "rows_matched": result.rows_matched,
        "tolerance": tol.relative,
        "abs_tolerance": tol.absolute,
        "parameters_differ": result.parameters_differ.iter().map(|d| d.to_string()).collect::<Vec<_>>(),
        "changes": result.changes,
        "passed": exit_code == EXIT_OK,
    });
    let human = match args.format {
        Format::Text => regression::text(&result, tol),
        Format::Markdown => regression::markdown(&result, tol),
        Format::Json => serde_json::to_string_pretty(&json)?,
    };
    Ok(Outcome { json, human, exit_code })
}
