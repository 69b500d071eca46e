//! The batch as a library: `luxcheck run` without the command line.
//!
//! A run goes through three stages, one module each:
//! * [`plan`] — discover the manifests, validate their captures, refuse duplicate ids,
//!   fingerprint the inputs, keep this [`shard`]'s captures, and (with `resume`) find the
//!   captures the folder's journal already holds;
//! * [`execute`] — check the rest in parallel ([`crate::harness`]), journal each finished
//!   capture at once ([`crate::journal`]), stop on [`signals`];
//! * [`finish`] — journal → [`RunSummary`] → the folder's outputs ([`crate::report`]).
//!
//! The output folder is held by a [`lock`] for the whole run. [`merge`] joins the summaries of
//! sharded runs. Nothing here prints results: the caller (the CLI, the Python bindings) formats
//! the [`RunOutcome`].

pub mod execute;
pub mod fault;
pub mod finish;
pub mod lock;
pub mod memory;
pub mod merge;
pub mod plan;
pub mod shard;
pub mod signals;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use crate::journal::{CaptureRecord, Header, Journal, Record, Writer as JournalWriter, JOURNAL_FILE, JOURNAL_FORMAT, JOURNAL_VERSION};
pub use crate::results::parameters::RunParameters;
use crate::results::parameters::{self as params};
use crate::results::{ResultRow, RunSummary};
pub use execute::EXIT_INTERRUPTED;
pub use finish::{rebuild_report, status, ReportSource, Status};
pub use plan::default_dataset;

/// What to run.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// Capture manifests (`*.toml`) or folders to search for them.
    pub inputs: Vec<PathBuf>,
    /// The run folder (created if missing).
    pub output: PathBuf,
    /// What every capture is checked with.
    pub parameters: RunParameters,
    /// Check only shard `(I, N)` of the captures.
    pub shard: Option<(usize, usize)>,
    /// Continue the run whose journal is in `output`, reusing its still-valid records.
    pub resume: bool,
    /// Also write the JUnit XML here.
    pub junit: Option<PathBuf>,
    /// No progress bars or messages on stderr.
    pub quiet: bool,
    /// Memory the captures in flight may use together, bytes (`--max-memory`); `None`: the
    /// process's cgroup or address-space limit, else 80 % of physical memory
    /// ([`memory::budget`]). Only how many captures run at once depends on it, never a
    /// result, so it is not one of the run's parameters (`--resume` may change it).
    pub max_memory: Option<u64>,
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The run summary, exactly as written to `summary.json`.
    pub summary: RunSummary,
    /// Ids of the captures reused from the journal (`resume`).
    pub reused: Vec<String>,
    /// The run folder.
    pub out_dir: PathBuf,
    /// Wall time, s.
    pub seconds: f64,
}

/// Runs a batch: every finished capture is appended to the folder's journal and the outputs
/// are built from the journal at the end (or, when interrupted, marked incomplete).
pub fn run(request: &RunRequest) -> anyhow::Result<RunOutcome> {
    let start = Instant::now();
    let started = chrono::Utc::now();
    let out_dir = request.output.clone();
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        return Err(match fault::EnvFault::of(&out_dir, &e, "creating the output folder") {
            Some(f) => f.into(),
            None => anyhow::Error::new(e).context(format!("cannot create output folder {}", out_dir.display())),
        });
    }
    let lock = lock::Lock::acquire(&out_dir, request.quiet)?;
    let journal_path = out_dir.join(JOURNAL_FILE);
    if journal_path.exists() && !request.resume {
        let what = Journal::read(&journal_path).map(|j| format!(" (started {}, {} capture records)", j.header.started, j.captures.len())).unwrap_or_default();
        anyhow::bail!("{}: this folder holds the journal of another run{what}: pass --resume to continue it, or choose another output folder", journal_path.display());
    }
    let plan = plan::plan(&request.inputs, request.shard)?;
    let parameters = request.parameters.to_map(request.shard);
    let header = Header {
        format: JOURNAL_FORMAT.into(),
        version: JOURNAL_VERSION,
        tool: format!("luxcheck {}", env!("CARGO_PKG_VERSION")),
        started: started.to_rfc3339(),
        inputs: request.inputs.iter().map(|p| p.display().to_string()).collect(),
        parameters: parameters.clone(),
    };
    let (mut writer, previous) = open_journal(&journal_path, &header, request.quiet)?;

    // Rows of entries that did not validate are recomputed every time; journal them first.
    let mut keys: Vec<plan::CaptureKey> = Vec::new();
    let mut by_key: std::collections::BTreeMap<plan::CaptureKey, Vec<ResultRow>> = Default::default();
    for r in plan.failed {
        by_key.entry((r.capture_id.clone(), r.manifest.clone())).or_default().push(r);
    }
    for ((capture, manifest), rows) in by_key {
        keys.push((capture.clone(), manifest.clone()));
        writer.append(&Record::Capture(CaptureRecord { capture, manifest, fingerprint: None, rows }))?;
    }
    let resume = plan::plan_resume(&plan.captures, previous.as_ref());
    keys.extend(resume.reused.iter().map(|(_, k)| k.clone()));
    if !resume.reused.is_empty() && !request.quiet {
        eprintln!("luxcheck: --resume: reusing {} captures from {}; checking {}", resume.reused.len(), journal_path.display(), resume.todo.len());
    }

    let progress = (!request.quiet && std::io::stderr().is_terminal()).then(indicatif::MultiProgress::new);
    let sink = crate::report::PlotSink::new(out_dir.clone(), request.parameters.plots);
    let finisher = std::sync::Arc::new(finish::Finisher { out_dir: out_dir.clone(), started: started.to_rfc3339(), inputs: header.inputs.clone(), parameters, input_set: plan.input_set.clone(), junit: request.junit.clone() });
    let execution = execute::Execution { parameters: &request.parameters, sink: &sink, plots: Some(&sink), progress, base_keys: keys, finisher, quiet: request.quiet, start, budget: memory::budget(request.max_memory) };
    let summary = execute::execute(&resume.todo, writer, execution)?;
    drop(lock);
    Ok(RunOutcome { summary, reused: resume.reused.into_iter().map(|(id, _)| id).collect(), out_dir, seconds: start.elapsed().as_secs_f64() })
}

/// A new journal at `path`, or (resuming) the folder's, whose parameters must equal `header`'s.
fn open_journal(path: &std::path::Path, header: &Header, quiet: bool) -> anyhow::Result<(JournalWriter, Option<Journal>)> {
    if !path.exists() {
        return Ok((JournalWriter::create(path, header)?, None));
    }
    let j = Journal::read(path)?;
    let differ = params::diff(&j.header.parameters, &header.parameters, &[]);
    if !differ.is_empty() {
        anyhow::bail!("{}: cannot resume: the journal's run had other parameters (journal → now: {}); use the same flags or another output folder", path.display(), params::describe(&differ));
    }
    if j.torn > 0 && !quiet {
        eprintln!("luxcheck: {}: dropped a torn last record ({} bytes) left by an interrupted write", path.display(), j.torn);
    }
    for s in j.skipped.iter().filter(|_| !quiet) {
        eprintln!("luxcheck: warning: {}: skipped {s}; its capture is checked again", path.display());
    }
    Ok((JournalWriter::reopen(path, &j)?, Some(j)))
}
