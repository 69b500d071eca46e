//! The run journal: `journal.jsonl` in a run folder, one JSON record per line, appended as soon
//! as a capture finishes (written, flushed and `fsync`'d before the next record), so a run that
//! is interrupted — by a signal, `kill -9` or a lost node — keeps every finished capture.
//!
//! Records (JSON Lines, <https://jsonlines.org>): one [`Header`] first (journal format version,
//! tool, parameters, inputs), then one [`CaptureRecord`] per capture (its rows and the
//! [`Fingerprint`] of its inputs, which `--resume` compares), and an [`End`] record when the run
//! stopped in an orderly way. A later record for the same capture replaces an earlier one.
//!
//! Each line carries the CRC32C of its content (`..., "crc32c": "xxxxxxxx"}`: the checksum of
//! the line's JSON without that member, Castagnoli polynomial as in iSCSI, RFC 3720 §B.4, and in
//! the write-ahead logs of PostgreSQL, etcd and Kafka). A crash can tear only the last line
//! (appends are sequential and each is synced before the next): a last line without its
//! newline is dropped on read and reported in [`Journal::torn`]. Any other line that fails its
//! checksum or does not parse — wherever it is in the file — is skipped and reported in
//! [`Journal::skipped`] (naming the line and, when it can still be read, the capture), and an
//! earlier record of that capture is not trusted either: `--resume` checks it again. Only a
//! bad header (line 1) makes the journal unreadable.
//!
//! Version 1 journals (no checksums) are refused with a message saying so, not migrated: their
//! records cannot be told from corrupted ones.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::results::ResultRow;

/// File name of the journal inside a run folder.
pub const JOURNAL_FILE: &str = "journal.jsonl";
/// Version of the journal format; a journal with another version is refused on read.
pub const JOURNAL_VERSION: u32 = 2;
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
    #[error("{path}: journal format version {found} (written by {tool}){why}; this luxcheck {ours} reads version {expected}: re-run into a new folder, or use the luxcheck that wrote it (`luxcheck report --from summary` still reads its summary.json)", ours = env!("CARGO_PKG_VERSION"), expected = JOURNAL_VERSION, why = if *found == 1 { ", whose records carry no checksums and so cannot be told from corrupted ones" } else { "" })]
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

/// An environment fault (disk full, read-only, …) met while a capture's outputs were written:
/// the capture's record that follows keeps its numbers but has no fingerprint, so `--resume`
/// checks it again (and writes the plots that are missing).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FaultRecord {
    /// Capture id.
    pub capture: String,
    /// Manifest the capture came from.
    pub manifest: String,
    /// Symbolic errno (`ENOSPC`, `EROFS`, …).
    pub errno: String,
    /// What could not be written, with the operating system's message.
    pub message: String,
}

/// A line of the journal.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum Record {
    Header(Header),
    Capture(CaptureRecord),
    End(End),
    Fault(FaultRecord),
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
    /// Environment faults recorded while captures' outputs were written.
    pub faults: Vec<FaultRecord>,
    /// Lines skipped because they failed their checksum or did not parse (never the header).
    pub skipped: Vec<Skipped>,
}

/// A journal line that was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    /// 1-based line number.
    pub line: usize,
    /// The capture key the line names, when it can still be read.
    pub capture: Option<(String, String)>,
    /// Why: checksum mismatch, no checksum, not a record.
    pub reason: String,
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.capture {
            Some((id, m)) => write!(f, "line {} (capture `{id}` of {m}): {}", self.line, self.reason),
            None => write!(f, "line {}: {}", self.line, self.reason),
        }
    }
}

pub use crate::util::crc32c;

/// The member a line's checksum is appended as, before the closing brace.
const CRC_MEMBER: &str = ",\"crc32c\":\"";
/// Length of `,"crc32c":"xxxxxxxx"}`.
const CRC_SUFFIX_LEN: usize = CRC_MEMBER.len() + 8 + 2;

/// `json` (one JSON object) with its CRC32C appended as a last member `"crc32c"`.
pub fn with_checksum(json: &[u8]) -> Vec<u8> {
    let crc = crc32c(json);
    let mut line = json[..json.len().saturating_sub(1)].to_vec();
    line.extend_from_slice(format!("{CRC_MEMBER}{crc:08x}\"}}").as_bytes());
    line
}

/// The JSON a checksummed line was made from, or why it is not one (no checksum member,
/// checksum mismatch). `line` is without its newline.
pub fn verify_checksum(line: &[u8]) -> Result<Vec<u8>, String> {
    let n = line.len();
    let member = CRC_MEMBER.as_bytes();
    if n < CRC_SUFFIX_LEN + 1 || !line.ends_with(b"\"}") || &line[n - CRC_SUFFIX_LEN..n - CRC_SUFFIX_LEN + member.len()] != member {
        return Err("no \"crc32c\" checksum at the end of the record".into());
    }
    let hex = std::str::from_utf8(&line[n - 10..n - 2]).ok().and_then(|h| u32::from_str_radix(h, 16).ok()).ok_or("a \"crc32c\" checksum that is not 8 hex digits")?;
    let mut json = line[..n - CRC_SUFFIX_LEN].to_vec();
    json.push(b'}');
    let actual = crc32c(&json);
    if actual != hex {
        return Err(format!("checksum mismatch (crc32c {actual:08x}, recorded {hex:08x}): the record was changed after it was written"));
    }
    Ok(json)
}

impl Journal {
    /// Reads `path`; a torn last line is dropped (see the module doc), anything else malformed
    /// is an error naming the file and line, and another format version is refused.
    pub fn read(path: &Path) -> Result<Self, JournalError> {
        let bytes = std::fs::read(path).map_err(|source| JournalError::Io { path: path.to_path_buf(), source })?;
        let corrupt = |line: usize, message: String| JournalError::Corrupt { path: path.to_path_buf(), line, message };
        let mut lines: Vec<&[u8]> = bytes.split_inclusive(|b| *b == b'\n').collect();
        let mut torn = 0;
        if let Some(last) = lines.last() {
            if !last.ends_with(b"\n") {
                torn = last.len();
                lines.pop();
            }
        }
        let first = lines.first().ok_or_else(|| corrupt(1, "empty journal: expected a header record".into()))?;
        // Check the version before the checksum and the record's shape: another format may differ.
        let v: serde_json::Value = serde_json::from_slice(first).map_err(|e| corrupt(1, format!("not a JSON record: {e}")))?;
        if v.get("format").and_then(|f| f.as_str()) != Some(JOURNAL_FORMAT) {
            return Err(corrupt(1, format!("expected a luxcheck journal header (\"format\": \"{JOURNAL_FORMAT}\")")));
        }
        let found = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0) as u32;
        if found != JOURNAL_VERSION {
            let tool = v.get("tool").and_then(|t| t.as_str()).unwrap_or("an unknown tool").to_string();
            return Err(JournalError::Version { path: path.to_path_buf(), found, tool });
        }
        let header = match verify_checksum(trim_newline(first)).map(|json| serde_json::from_slice::<Record>(&json)) {
            Ok(Ok(Record::Header(h))) => h,
            Ok(Ok(_)) => return Err(corrupt(1, "expected the header record first".into())),
            Ok(Err(e)) => return Err(corrupt(1, format!("malformed header record: {e}"))),
            Err(why) => return Err(corrupt(1, format!("the header record fails its check ({why}): its run's parameters cannot be trusted; re-run into a new folder"))),
        };
        let mut captures: Vec<CaptureRecord> = Vec::new();
        let mut end = None;
        let mut faults = Vec::new();
        let mut skipped = Vec::new();
        for (i, line) in lines.iter().enumerate().skip(1) {
            let n = i + 1;
            let record = verify_checksum(trim_newline(line)).and_then(|json| serde_json::from_slice::<Record>(&json).map_err(|e| format!("not a journal record: {e}")));
            match record {
                Ok(Record::Capture(c)) => {
                    end = None;
                    captures.push(c)
                }
                Ok(Record::End(e)) => end = Some(e),
                Ok(Record::Fault(f)) => faults.push(f),
                Ok(Record::Header(_)) => skipped.push(Skipped { line: n, capture: None, reason: "a second header record".into() }),
                Err(reason) => {
                    let capture = key_of_damaged(line);
                    if let Some(k) = &capture {
                        // A later record replaced the earlier ones of this capture; with the
                        // later one unreadable, none of them is its result.
                        captures.retain(|c| &c.key() != k);
                    }
                    end = None;
                    skipped.push(Skipped { line: n, capture, reason });
                }
            }
        }
        Ok(Self { header, captures, end, torn, faults, skipped })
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

fn trim_newline(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\n").unwrap_or(line)
}

/// The capture key a damaged line still names (`capture` and `manifest` strings of a line
/// that parses as JSON), if any.
fn key_of_damaged(line: &[u8]) -> Option<(String, String)> {
    let v: serde_json::Value = serde_json::from_slice(line).ok()?;
    if v.get("record")?.as_str()? != "capture" {
        return None;
    }
    Some((v.get("capture")?.as_str()?.to_string(), v.get("manifest")?.as_str()?.to_string()))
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
    crate::results::RunSummary { tool: format!("luxcheck {}", env!("CARGO_PKG_VERSION")), started, seconds, inputs, parameters, counts: crate::results::Counts::of(&rows), rows, incomplete }
}

/// A journal being appended to. The file is opened for each record and closed after its
/// `fsync`, so between records the run holds no file open for writing on the output's file
/// system (an administrator can remount it read-only mid-run; the next append then fails with
/// `EROFS`, an environment fault).
pub struct Writer {
    path: PathBuf,
}

impl Writer {
    /// Creates a new journal at `path` (replacing none: it must not exist) with `header`.
    pub fn create(path: &Path, header: &Header) -> Result<Self, JournalError> {
        OpenOptions::new().create_new(true).append(true).open(path).map_err(|source| JournalError::Io { path: path.to_path_buf(), source })?;
        let mut w = Self { path: path.to_path_buf() };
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
        Ok(Self { path: path.to_path_buf() })
    }

    /// Appends one record as one line (one `write` of the whole line), then flushes and
    /// `fsync`s it (`File::sync_data`).
    pub fn append(&mut self, record: &Record) -> Result<(), JournalError> {
        let io = |source| JournalError::Io { path: self.path.clone(), source };
        let json = serde_json::to_vec(record).map_err(|e| io(std::io::Error::other(e)))?;
        let mut line = with_checksum(&json);
        line.push(b'\n');
        let mut file: File = OpenOptions::new().append(true).open(&self.path).map_err(io)?;
        let before = file.metadata().map_err(io)?.len();
        let written = file.write_all(&line).and_then(|()| file.flush()).and_then(|()| file.sync_data());
        if written.is_err() {
            // A partial line (disk full mid-write) is cut off, best effort, so that the next
            // record (e.g. the end record, once space is freed) starts on its own line.
            let _ = file.set_len(before);
        }
        written.map_err(io)
    }
}

#[cfg(test)]
mod tests;
