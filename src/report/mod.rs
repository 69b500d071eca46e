//! Reports: `results.csv` and `summary.json` for machines, plots, Markdown, JUnit and a
//! self-contained `report.html` for people, from the results of [`crate::results`] (whose one
//! column table drives the CSV and the regression gate). Every file is written atomically.
//!
//! Also here: the per-frame plots the harness hands over ([`PlotSink`]) and the run-against-run
//! regression gate ([`regression`], `luxcheck compare`).

pub mod chart;
pub mod csv_out;
pub mod format;
mod frame_plots;
pub mod html;
pub mod junit;
pub mod markdown;
pub mod plots;
pub mod regression;
pub mod verdicts;
mod staging;

pub use frame_plots::{PlotFailure, PlotSink};
pub use junit::JUNIT_FILE;
pub use markdown::MARKDOWN_FILE;

use crate::results::{ResultRow, RunSummary, REPORT_FILE, RESULTS_FILE, SUMMARY_FILE};
#[allow(unused_imports)]
use crate::results::{Counts, Incomplete, VERDICT_ERROR, VERDICT_FAIL, VERDICT_INCONCLUSIVE, VERDICT_PASS};

/// Errors writing reports; each names the file (the same error type as reading and writing
/// `summary.json`).
pub use crate::results::FileError as ReportError;

/// Where the run outputs go besides the run folder.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReportOptions {
    /// Also write the JUnit XML here (`--junit FILE`); `junit.xml` in the run folder is always
    /// written.
    pub junit: Option<std::path::PathBuf>,
}

/// Writes a whole run folder from `summary` with default [`ReportOptions`]; see
/// [`write_run_outputs_with`].
pub fn write_run_outputs(dir: &std::path::Path, summary: &RunSummary) -> Result<(), ReportError> {
    write_run_outputs_with(dir, summary, &ReportOptions::default())
}

/// Writes a whole run folder: `results.csv`, `summary.json`, `summary.md`, `junit.xml`, run-level
/// plots (ratio by capture, tiers), the SVG font and `report.html`. Per-row plots must already be
/// in `dir/plots/`. Everything is written to a staging folder inside `dir` first and renamed into
/// place only when all of it was written, so an error leaves the folder's files as they were.
pub fn write_run_outputs_with(dir: &std::path::Path, summary: &RunSummary, options: &ReportOptions) -> Result<(), ReportError> {
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(|e| ReportError::io(&plots_dir, e))?;
    let stage = staging::Staging::new(dir)?;
    let staged_plots = stage.path("plots");
    csv_out::write_results_csv(&stage.path(RESULTS_FILE), &summary.rows)?;
    summary.write(&stage.path(SUMMARY_FILE))?;
    crate::util::add_rows_checksum(&stage.path(SUMMARY_FILE)).map_err(|e| ReportError::io(&stage.path(SUMMARY_FILE), e))?;
    plots::write_font(&staged_plots)?;
    let points: Vec<plots::RatioPoint> = summary
        .rows
        .iter()
        .filter(|r| r.clipped_ratio.is_some())
        .map(|r| plots::RatioPoint {
            label: format!("{} f{} {}", r.capture_id, r.frame.unwrap_or(0), r.method.as_deref().unwrap_or("")),
            ratio: r.clipped_ratio.unwrap_or(f64::NAN),
            ci_low: r.ci_low.unwrap_or(f64::NAN),
            ci_high: r.ci_high.unwrap_or(f64::NAN),
            scale_unclipped: r.scale_unclipped.unwrap_or(f64::NAN),
            tier: r.tier.as_deref().and_then(crate::compare::Tier::from_name),
        })
        .collect();
    plots::render(&plots::RatioByCapture { points }, &staged_plots.join("run_ratio_by_capture"))?;
    let mut counts: Vec<(String, usize)> = ["A", "B", "C", "inconclusive", "fail"].iter().map(|t| (t.to_string(), summary.counts.tiers.get(*t).copied().unwrap_or(0))).collect();
    counts.push(("error".into(), summary.counts.error));
    plots::render(&plots::TierBars { counts }, &staged_plots.join("run_tiers"))?;
    let junit = junit::junit_xml(summary);
    stage.write(JUNIT_FILE, junit.as_bytes())?;
    stage.write(MARKDOWN_FILE, markdown::summary_markdown(summary).as_bytes())?;
    // Plots are looked up in the staging folder first (run-level ones), then in the run folder.
    let html = html::report_html(summary, &[stage.root(), dir]);
    stage.write(REPORT_FILE, html.as_bytes())?;
    let extra: Vec<(std::path::PathBuf, Vec<u8>)> = options.junit.iter().map(|p| (p.clone(), junit.clone().into_bytes())).collect();
    stage.commit(dir, &extra)
}
