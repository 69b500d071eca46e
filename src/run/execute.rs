//! Executing a run: check captures in parallel (rayon, one capture per thread), append each
//! finished capture to the journal at once, and stop on SIGINT/SIGTERM: the first signal
//! starts no new capture, the second abandons the captures in flight and writes the partial
//! report from the journal.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;

use super::finish::Finisher;
use super::plan::CaptureKey;
use super::signals::{self, Stop};
use crate::harness::{check_capture, FrameSink};
use crate::journal::{CaptureRecord, Fingerprint, Record, Writer as JournalWriter};
use crate::manifest::Capture;
use crate::results::parameters::RunParameters;
use crate::results::{Incomplete, RunSummary};

/// Exit status of a run stopped by SIGINT or SIGTERM (128 + SIGINT, the shell's convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// What the parallel loop needs besides the captures.
pub struct Execution<'a> {
    /// Parameters of every check.
    pub parameters: &'a RunParameters,
    /// Where each frame's images go (plots), or nowhere.
    pub sink: &'a (dyn FrameSink + Sync),
    /// Progress bars on stderr, if shown.
    pub progress: Option<indicatif::MultiProgress>,
    /// Keys of the captures already in the report (error rows, reused records).
    pub base_keys: Vec<CaptureKey>,
    /// Builds the outputs (also the partial report a second signal asks for).
    pub finisher: Arc<Finisher>,
    /// Suppress messages on stderr.
    pub quiet: bool,
    /// When the run started.
    pub start: Instant,
}

/// Checks `todo` in parallel, appending each capture's record to `writer`, then writes the
/// run's outputs (marked incomplete when a signal stopped it). Installs the signal handling.
pub fn execute(todo: &[&(Capture, Fingerprint)], writer: JournalWriter, ex: Execution<'_>) -> anyhow::Result<RunSummary> {
    let writer = Arc::new(Mutex::new(writer));
    let done: Arc<Mutex<Vec<CaptureKey>>> = Arc::new(Mutex::new(Vec::new()));
    let started_count = Arc::new(AtomicUsize::new(0));
    let stop = Arc::new(Stop::default());
    let total = ex.base_keys.len() + todo.len();
    {
        let (writer, done, stop2, finisher, base_keys, started_count) = (writer.clone(), done.clone(), stop.clone(), ex.finisher.clone(), ex.base_keys.clone(), started_count.clone());
        let (todo_len, start) = (todo.len(), ex.start);
        signals::install_signals(stop.clone(), ex.quiet, move || {
            let mut w = writer.lock().unwrap_or_else(|e| e.into_inner());
            if stop2.finishing.load(Ordering::SeqCst) {
                return;
            }
            let done = done.lock().unwrap_or_else(|e| e.into_inner()).clone();
            let all: Vec<_> = base_keys.iter().cloned().chain(done.iter().cloned()).collect();
            let began = started_count.load(Ordering::SeqCst).min(todo_len);
            let incomplete = Incomplete {
                reason: format!("interrupted by {} (twice: in-flight captures abandoned)", stop2.signal_name()),
                captures_total: total,
                captures_done: all.len(),
                captures_not_started: todo_len - began,
                captures_abandoned: began.saturating_sub(done.len()),
            };
            match finisher.finish(&mut w, &all, start.elapsed().as_secs_f64(), Some(incomplete)) {
                Ok(s) => eprintln!("luxcheck: partial report of {} captures in {} (incomplete)", s.counts.captures, finisher.out_dir.display()),
                Err(e) => eprintln!("error: cannot write the partial report: {e:#}"),
            }
            let _ = std::fs::remove_file(finisher.out_dir.join(super::lock::LOCK_FILE));
            std::process::exit(EXIT_INTERRUPTED as i32);
        })?;
    }

    let progress = match &ex.progress {
        Some(multi) => {
            let bar = multi.add(indicatif::ProgressBar::new(todo.len() as u64));
            bar.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} captures {elapsed} {msg}").unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()));
            bar
        }
        None => indicatif::ProgressBar::hidden(),
    };
    let journal_errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let checked: Vec<bool> = todo
        .par_iter()
        .map(|(c, fp)| {
            if stop.requested() {
                return false;
            }
            started_count.fetch_add(1, Ordering::SeqCst);
            let rows = check_capture(c, ex.parameters, ex.sink, ex.progress.as_ref());
            let record = readable_record(CaptureRecord { capture: c.spec.id.clone(), manifest: c.manifest.display().to_string(), fingerprint: Some(fp.clone()), rows });
            let mut w = writer.lock().unwrap_or_else(|e| e.into_inner());
            match w.append(&record) {
                Ok(()) => done.lock().unwrap_or_else(|e| e.into_inner()).push((c.spec.id.clone(), c.manifest.display().to_string())),
                Err(e) => journal_errors.lock().unwrap_or_else(|e| e.into_inner()).push(e.to_string()),
            }
            drop(w);
            progress.inc(1);
            progress.set_message(c.spec.id.clone());
            true
        })
        .collect();
    progress.finish_and_clear();
    if let Some(e) = journal_errors.into_inner().unwrap_or_default().first() {
        anyhow::bail!("cannot append to the journal: {e}");
    }
    let not_started = checked.iter().filter(|ok| !**ok).count();

    let mut w = writer.lock().unwrap_or_else(|e| e.into_inner());
    stop.finishing.store(true, Ordering::SeqCst);
    let all: Vec<_> = ex.base_keys.iter().cloned().chain(done.lock().unwrap_or_else(|e| e.into_inner()).iter().cloned()).collect();
    let incomplete = (not_started > 0).then(|| Incomplete { reason: format!("interrupted by {}", stop.signal_name()), captures_total: total, captures_done: all.len(), captures_not_started: not_started, captures_abandoned: 0 });
    ex.finisher.finish(&mut w, &all, ex.start.elapsed().as_secs_f64(), incomplete)
}

/// The journal record of a checked capture, made sure to read back: a record whose JSON does
/// not parse into the same record (a value the format cannot represent — a bug, since every
/// float field is written by [`crate::util::float_json`]) becomes one error row naming what
/// failed, so one such capture never makes the run's journal unreadable.
fn readable_record(record: CaptureRecord) -> Record {
    let record = Record::Capture(record);
    let problem = match serde_json::to_vec(&record) {
        Ok(bytes) => match serde_json::from_slice::<Record>(&bytes) {
            Ok(_) => None,
            Err(e) => Some(format!("its result could not be read back from the journal ({e})")),
        },
        Err(e) => Some(format!("its result could not be written to the journal ({e})")),
    };
    match (problem, record) {
        (Some(why), Record::Capture(c)) => {
            let mut row = crate::results::ResultRow::failed(&c.capture, &c.manifest, format!("internal error (please report): {why}"));
            row.seconds = c.rows.first().map_or(0.0, |r| r.seconds);
            Record::Capture(CaptureRecord { rows: vec![row], ..c })
        }
        (_, record) => record,
    }
}
