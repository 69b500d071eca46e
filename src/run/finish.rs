//! Finishing a run: the journal's records become the run summary, and the summary becomes the
//! run folder's outputs. `luxcheck report` rebuilds the same outputs from the journal (or from
//! `summary.json`) without re-running anything.

use std::path::{Path, PathBuf};

use crate::journal::{self, End, Journal, Record, Writer as JournalWriter, JOURNAL_FILE};
use crate::report::{self, ReportOptions};
use crate::results::parameters::{ParameterMap, INPUT_SET_KEY};
use crate::results::{Incomplete, RunSummary, SUMMARY_FILE, VERDICT_ERROR, VERDICT_FAIL, VERDICT_INCONCLUSIVE};

use super::plan::CaptureKey;

/// How a run (or a rebuilt report) came out, worst first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// A capture could not be checked (bad input).
    Error,
    /// A row's tier is worse than required.
    Failed,
    /// Nothing failed, but a row had no pixel unsaturated in both frames.
    Inconclusive,
    /// Every row passed.
    Passed,
}

/// The status of a summary's rows, worst first: error, failed, inconclusive, passed. (Whether
/// the run was interrupted is `summary.incomplete`.)
pub fn status(summary: &RunSummary) -> Status {
    let any = |v: &str| summary.rows.iter().any(|r| r.verdict == v);
    if any(VERDICT_ERROR) {
        Status::Error
    } else if any(VERDICT_FAIL) {
        Status::Failed
    } else if any(VERDICT_INCONCLUSIVE) {
        Status::Inconclusive
    } else {
        Status::Passed
    }
}

/// Builds a run's outputs from its journal.
#[derive(Debug, Clone)]
pub struct Finisher {
    /// The run folder.
    pub out_dir: PathBuf,
    /// When the run started (RFC 3339).
    pub started: String,
    /// What the run was asked to check.
    pub inputs: Vec<String>,
    /// The run's parameters (without `input_set`).
    pub parameters: ParameterMap,
    /// Fingerprint of the whole input set.
    pub input_set: String,
    /// `--junit FILE`.
    pub junit: Option<PathBuf>,
}

impl Finisher {
    /// Appends the `End` record, reads the journal back and writes the report of the records
    /// `keys` (this run's captures: reused and checked), so the report is exactly what
    /// `luxcheck report` rebuilds from the journal.
    pub fn finish(&self, w: &mut JournalWriter, keys: &[CaptureKey], seconds: f64, incomplete: Option<Incomplete>) -> anyhow::Result<RunSummary> {
        let mut parameters = self.parameters.clone();
        parameters.insert(INPUT_SET_KEY.into(), serde_json::json!(self.input_set));
        // The end record failing for an environment fault (disk full) still leaves a journal
        // that reads back (without an end: "did not end in an orderly way"); try the report.
        let ended = w.append(&Record::End(End { seconds, incomplete: incomplete.clone(), keys: keys.to_vec(), input_set: Some(self.input_set.clone()) }));
        if let Err(e) = ended {
            let e = anyhow::Error::new(e);
            if super::fault::find(&e, "").is_none() {
                return Err(e);
            }
            let journal = Journal::read(&self.out_dir.join(JOURNAL_FILE))?;
            let summary = journal::summary_of(&journal, Some(keys), self.started.clone(), self.inputs.clone(), parameters, seconds, incomplete);
            let _ = report::write_run_outputs_with(&self.out_dir, &summary, &ReportOptions { junit: self.junit.clone() });
            return Err(e.context("cannot append the end record to the journal"));
        }
        let journal = Journal::read(&self.out_dir.join(JOURNAL_FILE))?;
        let summary = journal::summary_of(&journal, Some(keys), self.started.clone(), self.inputs.clone(), parameters, seconds, incomplete);
        report::write_run_outputs_with(&self.out_dir, &summary, &ReportOptions { junit: self.junit.clone() })?;
        Ok(summary)
    }
}

/// The run summary recorded in `dir/journal.jsonl`: the latest record of each capture of the
/// last run (all records when the run never wrote its end record), marked incomplete when the
/// run was interrupted or did not end in an orderly way (`kill -9`, lost node, still running).
pub fn summary_from_journal(dir: &Path) -> anyhow::Result<RunSummary> {
    let path = dir.join(JOURNAL_FILE);
    let j = Journal::read(&path)?;
    let mut parameters = j.header.parameters.clone();
    let (keys, seconds, incomplete) = match &j.end {
        Some(end) => {
            if let Some(set) = &end.input_set {
                parameters.insert(INPUT_SET_KEY.into(), serde_json::json!(set));
            }
            (Some(end.keys.as_slice()), end.seconds, end.incomplete.clone())
        }
        None => {
            let n = j.latest().len();
            let inc = Incomplete { reason: format!("{}: the run did not end in an orderly way (killed, or still running): the report holds the captures journaled so far", path.display()), captures_total: n, captures_done: n, ..Default::default() };
            (None, j.captures.iter().flat_map(|c| c.rows.first()).map(|r| r.seconds).sum(), Some(inc))
        }
    };
    let incomplete = with_damage(&j, &path, incomplete);
    Ok(journal::summary_of(&j, keys, j.header.started.clone(), j.header.inputs.clone(), parameters, seconds, incomplete))
}

/// `incomplete`, extended when the journal's damage costs the report a capture: a capture of
/// the last run's end record with no readable record, or a skipped line after that end record
/// (or with no end record at all). Skipped lines whose captures were checked again later do
/// not count.
fn with_damage(j: &Journal, path: &Path, incomplete: Option<Incomplete>) -> Option<Incomplete> {
    let latest = j.latest();
    let missing: Vec<&(String, String)> = j.end.as_ref().map(|e| e.keys.iter().filter(|k| !latest.contains_key(*k)).collect()).unwrap_or_default();
    let unresolved: Vec<&journal::Skipped> = j
        .skipped
        .iter()
        .filter(|s| match (&s.capture, &j.end) {
            (Some(k), Some(e)) => !latest.contains_key(k) && e.keys.contains(k),
            (Some(k), None) => !latest.contains_key(k),
            (None, Some(_)) => !missing.is_empty(),
            (None, None) => true,
        })
        .collect();
    if missing.is_empty() && unresolved.is_empty() {
        return incomplete;
    }
    let lines: Vec<String> = unresolved.iter().map(|s| s.to_string()).collect();
    let ids: Vec<&str> = missing.iter().map(|(id, _)| id.as_str()).collect();
    let mut why = format!("{}: {} damaged record(s) skipped", path.display(), unresolved.len());
    if !lines.is_empty() {
        why.push_str(&format!(" ({})", lines.join("; ")));
    }
    if !ids.is_empty() {
        why.push_str(&format!("; no readable record of {}", ids.join(", ")));
    }
    why.push_str(&format!("; `luxcheck run --resume -o {}` checks them again", path.parent().unwrap_or(path).display()));
    let mut inc = incomplete.unwrap_or_else(|| {
        let total = j.end.as_ref().map_or(latest.len(), |e| e.keys.len());
        Incomplete { reason: String::new(), captures_total: total, captures_done: total - missing.len(), ..Default::default() }
    });
    inc.reason = if inc.reason.is_empty() { why } else { format!("{}; {why}", inc.reason) };
    Some(inc)
}

/// Reads `dir/summary.json` and checks it was written by luxcheck no newer than this one
/// (a newer one may hold fields this version would drop).
pub fn summary_from_file(dir: &Path) -> anyhow::Result<RunSummary> {
    let path = dir.join(SUMMARY_FILE);
    let s = RunSummary::read(&path)?;
    crate::util::check_rows_checksum(&path).map_err(anyhow::Error::msg)?;
    let version = s.tool.strip_prefix("luxcheck ").ok_or_else(|| anyhow::anyhow!("{}: `tool` is `{}`: expected `luxcheck <version>`", path.display(), s.tool))?;
    let parse = |v: &str| -> Option<Vec<u64>> { v.split('.').map(|p| p.parse().ok()).collect() };
    let (theirs, ours) = (parse(version), parse(env!("CARGO_PKG_VERSION")));
    match (theirs, ours) {
        (Some(t), Some(o)) if t <= o => Ok(s),
        (Some(_), _) => {
            anyhow::bail!("{}: written by luxcheck {version}, newer than this luxcheck {}: expected a summary.json from luxcheck ≤ {}; use that version's `luxcheck report`", path.display(), env!("CARGO_PKG_VERSION"), env!("CARGO_PKG_VERSION"))
        }
        (None, _) => anyhow::bail!("{}: `tool` version `{version}`: expected a version number like 0.1.0", path.display()),
    }
}

/// Where `luxcheck report` takes the results from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportSource {
    /// The journal when the folder has one, else summary.json.
    Auto,
    /// `journal.jsonl` (the records of a run, possibly interrupted).
    Journal,
    /// `summary.json` (written by `run` or `merge-results`).
    Summary,
}

/// Rebuilds a run folder's outputs from its journal or `summary.json` (`luxcheck report`).
/// Everything is read and checked before anything is written, so a bad folder is left exactly
/// as it was. Returns the summary and the source used.
pub fn rebuild_report(dir: &Path, from: ReportSource) -> anyhow::Result<(RunSummary, ReportSource)> {
    anyhow::ensure!(dir.is_dir(), "{}: not a run folder (no such folder)", dir.display());
    let has_journal = dir.join(JOURNAL_FILE).exists();
    let source = match from {
        ReportSource::Auto if has_journal => ReportSource::Journal,
        ReportSource::Auto => ReportSource::Summary,
        s => s,
    };
    if source == ReportSource::Summary && !dir.join(SUMMARY_FILE).exists() {
        anyhow::bail!("{}: no such file: expected the summary.json of a `luxcheck run` or `merge-results` folder{}", dir.join(SUMMARY_FILE).display(), if has_journal { "" } else { " (and there is no journal.jsonl either)" });
    }
    // A run still writing the folder holds its lock: refuse rather than race it.
    let _lock = super::lock::Lock::acquire(dir, true)?;
    let summary = match source {
        ReportSource::Journal => summary_from_journal(dir)?,
        _ => summary_from_file(dir)?,
    };
    report::write_run_outputs(dir, &summary)?;
    Ok((summary, source))
}
