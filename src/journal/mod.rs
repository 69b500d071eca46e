//! The run journal: `journal.jsonl` in a run folder, one JSON record per line, appended as soon
//! as a capture finishes (written, flushed and `fsync`'d before the next record), so a run that
//! is interrupted — by a signal, `kill -9` or a lost node — keeps every finished capture.
//!
//! Records (JSON Lines, <https://jsonlines.org>): one [`Header`] first (journal format version,
//! tool, parameters, inputs), then one [`CaptureRecord`] per capture (its rows and the
//! [`Fingerprint`] of its inputs, which `--resume` compares), and an [`End`] record when the run
//! stopped in an orderly way. A later record for the same capture replaces an earlier one.
//!
//! A crash can tear only the last line (appends are sequential and each is synced before the
//! next): a last line without its newline, or one that does not parse, is dropped on read and
//! reported in [`Journal::torn`]. A bad line before the last is corruption and an error that
//! names the file and line.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::results::ResultRow;

/// File name of the journal inside a run folder.
pub const JOURNAL_FILE: &str = "journal.jsonl";
/// Version of the journal format; a journal with another version is refused on read.
pub const JOURNAL_VERSION: u32 = 1;
/// The value of [`Header::format`] that marks a luxcheck journal.
pub const JOURNAL_FORMAT: &str = "luxcheck-journal";

/// Errors reading or writing a journal; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: line {line}: {message}")]
    Corrupt { path: PathBuf, line: usize, message: String },
    #[error("{path}: journal format version {found} (written by {tool}); this luxcheck {ours} reads version {expected}: re-run into a new folder, or use the luxcheck that wrote it", ours = env!("CARGO_PKG_VERSION"), expected = JOURNAL_VERSION)]
    Version { path: PathBuf, found: u32, tool: String },
}

/// The first record: what run this journal belongs to.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Header {
    /// Always [`JOURNAL_FORMAT`].
    pub format: String,
    /// Journal format version ([`JOURNAL_VERSION`]).
    pub version: u32,
    /// `luxcheck` and its version.
    pub tool: String,
    /// When the run that created the journal started (UTC, RFC 3339).
    pub started: String,
    /// What the run was asked to check.
    pub inputs: Vec<String>,
    /// Parameters that change results (as in `summary.json`); `--resume` requires equal ones.
    pub parameters: BTreeMap<String, serde_json::Value>,
}

/// What a capture's result depends on outside luxcheck: the manifest file's content hash and
/// each input file's size and modification time (not a content hash: raws are large, and a
/// changed file almost always changes size or mtime; touching a file makes it re-run).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct Fingerprint {
    /// FNV-1a 64 hash of the manifest file's bytes and of the capture's entry, hex.
    pub manifest: String,
    /// Input files (HDRI, bracket frames, raw frames) with their size, bytes, and modification
    /// time, ns since the Unix epoch; `None` when the file could not be read (then it re-runs).
    pub files: Vec<(String, Option<u64>, Option<i64>)>,
}

impl Fingerprint {
    /// Fingerprint of a capture from its manifest file and its input files.
    pub fn of(manifest: &Path, entry: &impl Serialize, files: &[PathBuf]) -> Self {
        let mut h = Fnv64::new();
        h.write(&std::fs::read(manifest).unwrap_or_default());
        h.write(serde_json::to_string(entry).unwrap_or_default().as_bytes());
        let files = files
            .iter()
            .map(|f| {
                let meta = std::fs::metadata(f).ok();
                let mtime = meta.as_ref().and_then(|m| m.modified().ok()).and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok()).map(|d| d.as_nanos() as i64);
                (f.display().to_string(), meta.map(|m| m.len()), mtime)
            })
            .collect();
        Self { manifest: format!("{:016x}", h.finish()), files }
    }

    /// Whether a capture with this fingerprint may reuse a record: equal and every file was read.
    pub fn reusable_for(&self, now: &Fingerprint) -> bool {
        self == now && self.files.iter().all(|(_, s, t)| s.is_some() && t.is_some())
    }
}

/// FNV-1a 64, re-exported from [`crate::numeric`] for the callers that hash with the journal's
/// fingerprints (`cli::batch::input_set_hash`).
pub use crate::numeric::Fnv64;

/// One finished capture (or one manifest entry that failed validation, with no fingerprint).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CaptureRecord {
    /// Capture id.
    pub capture: String,
    /// Manifest the capture came from (with the id, the record's key).
    pub manifest: String,
    /// Inputs when it was checked; `None` for rows that are always recomputed.
    pub fingerprint: Option<Fingerprint>,
    /// Its result rows.
    pub rows: Vec<ResultRow>,
}

impl CaptureRecord {
    /// The key a later record with the same value replaces.
    pub fn key(&self) -> (String, String) {
        (self.capture.clone(), self.manifest.clone())
    }
}

/// The last record of a run that stopped in an orderly way (finished or interrupted).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct End {
    /// Wall time of the run, s.
    #[serde(with = "crate::util::float_json::number")]
    pub seconds: f64,
    /// Set when the run stopped before checking every capture.
    pub incomplete: Option<crate::results::Incomplete>,
    /// Keys of the captures in this run's report (earlier records of captures no longer among
    /// its inputs stay in the journal but not in the report).
    #[serde(default)]
    pub keys: Vec<(String, String)>,
    /// Fingerprint of the run's whole input set (before sharding), for `merge-results`.
    #[serde(default)]
    pub input_set: Option<String>,
}

/// A line of the journal.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum Record {
    Header(Header),
    Capture(CaptureRecord),
    End(End),
}

/// A journal read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Journal {
    /// The header.
    pub header: Header,
    /// Capture records in file order (later ones replace earlier ones with the same key).
    pub captures: Vec<CaptureRecord>,
    /// The last `End` record, if the last run into this folder stopped in an orderly way.
    pub end: Option<End>,
    /// Bytes of a torn last record that were dropped (0 when the journal was intact).
    pub torn: usize,
}

impl Journal {
    /// Reads `path`; a torn last line is dropped (see the module doc), anything else malformed
    /// is an error naming the file and line, and another format version is refused.
    pub fn read(path: &Path) -> Result<Self, JournalError> {
        let bytes = std::fs::read(path).map_err(|source| JournalError::Io { path: path.to_path_buf(), source })?;
        let corrupt = |line: usize, message: String| JournalError::Corrupt { path: path.to_path_buf(), line, message };
        let mut lines: Vec<&[u8]> = bytes.split_inclusive(|b| *b == b'\n').collect();
        let mut torn = 0;
        let parse = |l: &[u8]| serde_json::from_slice::<Record>(l);
        if let Some(last) = lines.last() {
            if !last.ends_with(b"\n") || parse(last).is_err() {
                torn = last.len();
                lines.pop();
            }
        }
        let mut header = None;
        let mut captures = Vec::new();
        let mut end = None;
        for (i, line) in lines.iter().enumerate() {
            let n = i + 1;
            if i == 0 {
                // Check the version before the record's shape: a newer format may differ.
                let v: serde_json::Value = serde_json::from_slice(line).map_err(|e| corrupt(n, format!("not a JSON record: {e}")))?;
                if v.get("format").and_then(|f| f.as_str()) != Some(JOURNAL_FORMAT) {
                    return Err(corrupt(n, format!("expected a luxcheck journal header (\"format\": \"{JOURNAL_FORMAT}\")")));
                }
                let found = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0) as u32;
                if found != JOURNAL_VERSION {
                    let tool = v.get("tool").and_then(|t| t.as_str()).unwrap_or("an unknown tool").to_string();
                    return Err(JournalError::Version { path: path.to_path_buf(), found, tool });
                }
            }
            match parse(line).map_err(|e| corrupt(n, format!("malformed record: {e}")))? {
                Record::Header(h) if i == 0 => header = Some(h),
                Record::Header(_) => return Err(corrupt(n, "a second header record".into())),
                _ if i == 0 => return Err(corrupt(n, "expected the header record first".into())),
                Record::Capture(c) => {
                    end = None;
                    captures.push(c)
                }
                Record::End(e) => end = Some(e),
            }
        }
        let header = header.ok_or_else(|| corrupt(1, "empty journal: expected a header record".into()))?;
        Ok(Self { header, captures, end, torn })
    }

    /// The latest record of each capture, sorted by key.
    pub fn latest(&self) -> BTreeMap<(String, String), &CaptureRecord> {
        let mut m = BTreeMap::new();
        for c in &self.captures {
            m.insert(c.key(), c);
        }
        m
    }
}

/// The run summary of `journal`'s latest records of `keys` (all records when `None`), sorted
/// like a run's rows, with the given run-level fields.
pub fn summary_of(
    journal: &Journal,
    keys: Option<&[(String, String)]>,
    started: String,
    inputs: Vec<String>,
    parameters: BTreeMap<String, serde_json::Value>,
    seconds: f64,
    incomplete: Option<crate::results::Incomplete>,
) -> crate::results::RunSummary {
    let latest = journal.latest();
    let mut rows: Vec<ResultRow> = match keys {
        Some(keys) => keys.iter().filter_map(|k| latest.get(k)).flat_map(|r| r.rows.iter().cloned()).collect(),
        None => latest.values().flat_map(|r| r.rows.iter().cloned()).collect(),
    };
    rows.sort_by(|a, b| (&a.capture_id, a.frame, &a.method).cmp(&(&b.capture_id, b.frame, &b.method)));
    crate::results::RunSummary {
        tool: format!("luxcheck {}", env!("CARGO_PKG_VERSION")),
        started,
        seconds,
        inputs,
        parameters,
        counts: crate::results::Counts::of(&rows),
        rows,
        incomplete,
    }
}

/// An open journal being appended to.
pub struct Writer {
    path: PathBuf,
    file: File,
}

impl Writer {
    /// Creates a new journal at `path` (replacing none: it must not exist) with `header`.
    pub fn create(path: &Path, header: &Header) -> Result<Self, JournalError> {
        let file = OpenOptions::new().create_new(true).append(true).open(path).map_err(|source| JournalError::Io { path: path.to_path_buf(), source })?;
        let mut w = Self { path: path.to_path_buf(), file };
        w.append(&Record::Header(header.clone()))?;
        Ok(w)
    }

    /// Opens an existing journal to append to. A torn last record is cut off first so the
    /// next record starts on its own line.
    pub fn reopen(path: &Path, journal: &Journal) -> Result<Self, JournalError> {
        let io = |source| JournalError::Io { path: path.to_path_buf(), source };
        let file = OpenOptions::new().append(true).open(path).map_err(io)?;
        if journal.torn > 0 {
            let len = file.metadata().map_err(io)?.len();
            file.set_len(len - journal.torn as u64).map_err(io)?;
            file.sync_all().map_err(io)?;
        }
        Ok(Self { path: path.to_path_buf(), file })
    }

    /// Appends one record as one line, then flushes and `fsync`s it (`File::sync_data`).
    pub fn append(&mut self, record: &Record) -> Result<(), JournalError> {
        let io = |source| JournalError::Io { path: self.path.clone(), source };
        let mut line = serde_json::to_vec(record).map_err(|e| io(std::io::Error::other(e)))?;
        line.push(b'\n');
        self.file.write_all(&line).map_err(io)?;
        self.file.flush().map_err(io)?;
        self.file.sync_data().map_err(io)
    }
}

#[cfg(test)]
mod tests;
