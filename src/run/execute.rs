//! Executing a run: check captures in parallel (rayon, one capture per thread), append each
//! finished capture to the journal at once, and stop on SIGINT/SIGTERM: the first signal
//! starts no new capture, the second abandons the captures in flight and writes the partial
//! report from the journal.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use super::fault::{self, EnvFault};
use super::memory::{self, Budget, Gate};
use super::finish::Finisher;
use super::plan::CaptureKey;
use super::signals::{self, Stop};
use crate::harness::{check_capture, FrameSink};
use crate::journal::{CaptureRecord, FaultRecord, Fingerprint, Record, Writer as JournalWriter};
use crate::manifest::Capture;
use crate::report::PlotSink;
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
    /// The plot sink, whose recorded failures are read after each capture.
    pub plots: Option<&'a PlotSink>,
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
    /// How much memory the captures in flight may use together.
    pub budget: Budget,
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
    // The first environment fault (disk full, read-only, …): no capture starts after it.
    let env_fault: Mutex<Option<EnvFault>> = Mutex::new(None);
    let faulted = || env_fault.lock().unwrap_or_else(|e| e.into_inner()).is_some();
    let set_fault = |f: EnvFault| {
        env_fault.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(f);
    };
    // One worker thread per pool thread takes the next capture; the memory gate holds it back
    // until its estimate fits beside the captures in flight ([`super::memory`]). Plain threads,
    // not rayon jobs: a rayon worker waiting at the gate could be the one a capture's inner
    // parallel loop is waiting on.
    let gate = Gate::new(&ex.budget);
    let next = AtomicUsize::new(0);
    let not_started = AtomicUsize::new(0);
    let check_one = |c: &Capture, fp: &Fingerprint| {
        if stop.requested() || faulted() {
            not_started.fetch_add(1, Ordering::SeqCst);
            return;
        }
        started_count.fetch_add(1, Ordering::SeqCst);
        let (id, manifest) = (c.spec.id.clone(), c.manifest.display().to_string());
        let estimate = memory::estimate(c, ex.parameters);
        let bytes = estimate.as_ref().map_or(0, |e| e.bytes);
        let (rows, fingerprint) = match &estimate {
            Some(e) if !gate.fits(e.bytes) => {
                // Not a result of its inputs alone: with a larger budget it runs, so its record
                // has no fingerprint and `--resume` tries it again.
                let why = format!("needs an estimated {} of memory ({}), more than the run's budget of {} ({}): run it with a larger --max-memory or on a machine with more memory", memory::show(e.bytes + memory::BASE_BYTES), e.what, memory::show(ex.budget.bytes), ex.budget.source);
                (vec![crate::results::ResultRow::failed(&id, &manifest, why)], None)
            }
            _ => {
                let _admitted = gate.enter(bytes);
                (check_capture(c, ex.parameters, ex.sink, ex.progress.as_ref()), Some(fp.clone()))
            }
        };
        let failures = ex.plots.map(|p| p.take_failures(&id)).unwrap_or_default();
        let plot_fault = failures.iter().find_map(|f| f.environment.clone());
        for f in failures.iter().filter(|f| f.environment.is_none()) {
            if !ex.quiet {
                eprintln!("luxcheck: warning: {id} frame {}: plot not written: {}", f.frame, f.message);
            }
        }
        // A capture whose plots hit an environment fault keeps its numbers, but its record
        // has no fingerprint, so `--resume` checks it again and writes the missing plots.
        let fingerprint = if plot_fault.is_some() { None } else { fingerprint };
        let record = readable_record(CaptureRecord { capture: id.clone(), manifest: manifest.clone(), fingerprint, rows });
        let mut w = writer.lock().unwrap_or_else(|e| e.into_inner());
        let mut appended = Ok(());
        if let Some(f) = &plot_fault {
            appended = w.append(&Record::Fault(FaultRecord { capture: id.clone(), manifest: manifest.clone(), errno: f.errno.into(), message: f.to_string() }));
            set_fault(f.clone());
        }
        match appended.and_then(|()| w.append(&record)) {
            Ok(()) => done.lock().unwrap_or_else(|e| e.into_inner()).push((id.clone(), manifest)),
            Err(e) => {
                let e = anyhow::Error::new(e);
                match fault::find(&e, "appending to the journal") {
                    Some(f) => set_fault(f),
                    None => journal_errors.lock().unwrap_or_else(|e| e.into_inner()).push(format!("{e:#}")),
                }
            }
        }
        drop(w);
        progress.inc(1);
        progress.set_message(id);
    };
    std::thread::scope(|scope| {
        for _ in 0..rayon::current_num_threads().clamp(1, todo.len().max(1)) {
            scope.spawn(|| {
                while let Some((c, fp)) = todo.get(next.fetch_add(1, Ordering::SeqCst)).map(|t| (&t.0, &t.1)) {
                    check_one(c, fp);
                }
            });
        }
    });
    progress.finish_and_clear();
    if let Some(e) = journal_errors.into_inner().unwrap_or_default().first() {
        anyhow::bail!("cannot append to the journal: {e}");
    }
    let not_started = not_started.into_inner();
    let began = todo.len() - not_started;

    let mut w = writer.lock().unwrap_or_else(|e| e.into_inner());
    stop.finishing.store(true, Ordering::SeqCst);
    let done = done.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let all: Vec<_> = ex.base_keys.iter().cloned().chain(done.iter().cloned()).collect();
    let env_fault = env_fault.into_inner().unwrap_or_else(|e| e.into_inner());
    let reason = match &env_fault {
        Some(f) => Some(format!("stopped by an environment fault: {f}")),
        None => (not_started > 0).then(|| format!("interrupted by {}", stop.signal_name())),
    };
    let incomplete = reason.map(|reason| Incomplete { reason, captures_total: total, captures_done: all.len(), captures_not_started: not_started, captures_abandoned: began.saturating_sub(done.len()) });
    let finished = ex.finisher.finish(&mut w, &all, ex.start.elapsed().as_secs_f64(), incomplete);
    match (env_fault, finished) {
        (None, Ok(summary)) => Ok(summary),
        (None, Err(e)) => match fault::find(&e, "writing the run's report") {
            Some(f) => Err(anyhow::Error::new(f).context("every checked capture is in the journal, but its end record or report could not be written")),
            None => Err(e),
        },
        (Some(f), Ok(s)) => Err(anyhow::Error::new(f).context(format!("the run stopped early: {} of {} captures are in the journal and in the partial report (marked incomplete)", s.counts.captures, total))),
        (Some(f), Err(e)) => Err(anyhow::Error::new(f).context(format!("the run stopped early, and its partial report could not be written either ({e:#})"))),
    }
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
