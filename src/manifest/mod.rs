//! Capture manifests (TOML): what to check, and where the files are.
//!
//! A manifest holds one capture (`[capture]`) or several (`[[captures]]`). Each capture names
//! an HDRI (or a bracket to merge), the metered upper-hemisphere illuminance and the raw frames
//! taken of the same scene, with optional overrides of their EXIF exposure and their view and
//! lens. Paths are relative to the manifest's folder and may not leave it.
//!
//! Validation is per capture: a capture with a bad key, a missing file or an impossible value
//! becomes a [`ManifestError`] naming the manifest, the capture, the key and what was expected,
//! and the other captures of the run go on.

mod paths;
mod schema;

pub use paths::resolve_inside;
pub use schema::{BracketSpec, CaptureSpec, FrameSpec, LensSpec, MeterClass, RenderUnits, ViewSpec};

use std::path::{Path, PathBuf};

/// A capture whose manifest entry parsed and validated, with its paths resolved.
#[derive(Debug, Clone)]
pub struct Capture {
    /// The manifest file it came from.
    pub manifest: PathBuf,
    /// The capture's entry, paths resolved against the manifest's folder.
    pub spec: CaptureSpec,
}

/// What a manifest entry was wrong about.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("{manifest}: {where_}`{key}`: expected {expected}{found}", manifest = manifest.display(),
        where_ = capture.as_ref().map(|c| format!("capture `{c}`: ")).unwrap_or_default(),
        found = found.as_ref().map(|f| format!(", found {f}")).unwrap_or_default())]
pub struct ManifestError {
    /// The manifest file.
    pub manifest: PathBuf,
    /// The capture id (or its position when it has none), if the error is inside one.
    pub capture: Option<String>,
    /// The key path, e.g. `capture.frames[1].exposure_time`.
    pub key: String,
    /// What was expected.
    pub expected: String,
    /// What was found, if useful.
    pub found: Option<String>,
}

impl ManifestError {
    pub(crate) fn new(manifest: &Path, capture: Option<&str>, key: impl Into<String>, expected: impl Into<String>) -> Self {
        Self {
            manifest: manifest.to_path_buf(),
            capture: capture.map(str::to_string),
            key: key.into(),
            expected: expected.into(),
            found: None,
        }
    }

    pub(crate) fn found(mut self, found: impl Into<String>) -> Self {
        self.found = Some(found.into());
        self
    }
}

/// One entry of a manifest: a validated capture, or the error that stopped it.
pub type Entry = Result<Capture, ManifestError>;

/// Reads a manifest file; returns one entry per capture in it (a file that cannot be read
/// or parsed at all is one failed entry).
pub fn load_manifest(path: &Path) -> Vec<Entry> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => return vec![Err(ManifestError::new(path, None, "(file)", "a readable UTF-8 TOML file").found(e.to_string()))],
    };
    parse_manifest(path, &text)
}

/// Parses manifest text (see [`load_manifest`]); `path` locates relative files and names errors.
pub fn parse_manifest(path: &Path, text: &str) -> Vec<Entry> {
    let table: toml::Table = match text.parse() {
        Ok(t) => t,
        Err(e) => {
            let msg = e.to_string().replace('\n', " ").trim().to_string();
            return vec![Err(ManifestError::new(path, None, "(syntax)", "valid TOML").found(msg))];
        }
    };
    let folder = path.parent().unwrap_or(Path::new("."));
    let mut entries = Vec::new();
    for key in table.keys() {
        if key != "capture" && key != "captures" {
            entries.push(Err(ManifestError::new(path, None, key.clone(), "only a `[capture]` table or `[[captures]]` array at the top level")));
        }
    }
    let mut raw_captures: Vec<(String, toml::Value)> = Vec::new();
    if let Some(v) = table.get("capture") {
        raw_captures.push(("capture".into(), v.clone()));
    }
    match table.get("captures") {
        Some(toml::Value::Array(items)) => {
            for (i, v) in items.iter().enumerate() {
                raw_captures.push((format!("captures[{i}]"), v.clone()));
            }
        }
        Some(other) => entries.push(Err(ManifestError::new(path, None, "captures", "an array of tables `[[captures]]`").found(other.type_str()))),
        None => {}
    }
    if raw_captures.is_empty() && entries.is_empty() {
        entries.push(Err(ManifestError::new(path, None, "capture", "a `[capture]` table or `[[captures]]` entries")));
    }
    for (key, value) in raw_captures {
        entries.push(schema::capture_from_value(path, folder, &key, value));
    }
    entries
}

/// Finds manifests: a file is itself; a folder is walked (sorted, hidden folders and
/// `target/` skipped) for `*.toml` files.
pub fn discover(path: &Path) -> std::io::Result<Vec<PathBuf>> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let meta = std::fs::metadata(path)?;
    if !meta.is_dir() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("{} is neither a file nor a folder", path.display())));
    }
    let mut found = Vec::new();
    walk(path, &mut found)?;
    found.sort();
    Ok(found)
}

fn walk(dir: &Path, found: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let p = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let ft = entry.file_type()?;
        if ft.is_dir() {
            if name != "target" {
                walk(&p, found)?;
            }
        } else if p.extension().is_some_and(|e| e == "toml") {
            found.push(p);
        }
    }
    Ok(())
}

/// Deterministic shard membership: capture ids hash (FNV-1a, 64 bit) to `hash % count == index`.
/// Stable across runs and machines, and independent of which other captures exist.
pub fn in_shard(capture_id: &str, index: usize, count: usize) -> bool {
    (crate::numeric::Fnv64::hash(capture_id.as_bytes()) % count as u64) as usize == index
}

#[cfg(test)]
mod tests;
