//! Planning a run: discover the manifests, load and validate their captures, refuse duplicate
//! ids, fingerprint each capture's inputs, keep this shard's captures, and (with `--resume`)
//! decide which captures the folder's journal already holds.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::shard;
use crate::journal::{Fingerprint, Journal};
use crate::manifest::{self, Capture, ManifestError};
use crate::results::ResultRow;

/// A capture's key in the journal: its id and the manifest it came from.
pub type CaptureKey = (String, String);

/// What a run has to do.
#[derive(Debug)]
pub struct Plan {
    /// Valid captures of this shard, with the fingerprint of their inputs.
    pub captures: Vec<(Capture, Fingerprint)>,
    /// Error rows of manifest entries that did not validate (and of duplicate ids), in this
    /// shard; they are recomputed on every run.
    pub failed: Vec<ResultRow>,
    /// Fingerprint of the whole input set before sharding ([`shard::input_set_hash`]).
    pub input_set: String,
}

/// The bundled dataset: `datasets/` in the current folder, else beside the crate's source.
pub fn default_dataset() -> anyhow::Result<PathBuf> {
    for candidate in [PathBuf::from("datasets"), Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets")] {
        if candidate.is_dir() {
            return Ok(candidate);
        }
    }
    anyhow::bail!("no manifest given and no bundled dataset in ./datasets: pass a manifest or a folder of manifests")
}

/// Input files of a capture whose size and mtime go into its [`Fingerprint`].
fn input_files(c: &Capture) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = c.spec.hdri.iter().cloned().collect();
    if let Some(b) = &c.spec.bracket {
        files.extend(b.frames.iter().cloned());
    }
    files.extend(c.spec.frames.iter().map(|f| f.file().to_path_buf()));
    files
}

/// Plans a run of `inputs` (manifests or folders of them): one error row per entry that did
/// not validate or repeats an earlier id, a fingerprint per valid capture, and this shard's
/// share of both (`shard = (I, N)`).
pub fn plan(inputs: &[PathBuf], shard: Option<(usize, usize)>) -> anyhow::Result<Plan> {
    let mut entries: Vec<Result<Capture, ManifestError>> = Vec::new();
    for input in inputs {
        let files = manifest::discover(input).with_context(|| format!("{}: cannot read", input.display()))?;
        if files.is_empty() {
            anyhow::bail!("{}: no *.toml capture manifests found", input.display());
        }
        for f in files {
            entries.extend(manifest::load_manifest(&f));
        }
    }
    let mut failed = Vec::new();
    let mut captures = Vec::new();
    let mut seen: HashMap<String, PathBuf> = HashMap::new();
    for entry in entries {
        match entry {
            Ok(c) => {
                if let Some(first) = seen.get(&c.spec.id) {
                    failed.push(ResultRow::failed(&c.spec.id, &c.manifest.display().to_string(), format!("duplicate capture id `{}` (first in {}): ids must be unique in a run", c.spec.id, first.display())));
                    continue;
                }
                seen.insert(c.spec.id.clone(), c.manifest.clone());
                captures.push(c);
            }
            Err(e) => {
                let id = e.capture.clone().unwrap_or_else(|| e.manifest.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
                failed.push(ResultRow::failed(&id, &e.manifest.display().to_string(), e.to_string()));
            }
        }
    }
    let mut captures: Vec<(Capture, Fingerprint)> = captures
        .into_iter()
        .map(|c| {
            let fp = Fingerprint::of(&c.manifest, &c.spec, &input_files(&c));
            (c, fp)
        })
        .collect();
    let mut set: Vec<(String, String, String)> = captures.iter().map(|(c, f)| (c.spec.id.clone(), c.manifest.display().to_string(), f.manifest.clone())).collect();
    set.extend(failed.iter().map(|r| (r.capture_id.clone(), r.manifest.clone(), r.error.clone().unwrap_or_default())));
    let input_set = shard::input_set_hash(set);
    if let Some((i, n)) = shard {
        captures.retain(|(c, _)| manifest::in_shard(&c.spec.id, i, n));
        failed.retain(|r| manifest::in_shard(&r.capture_id, i, n));
    }
    Ok(Plan { captures, failed, input_set })
}

/// Which captures `--resume` reuses and which it checks.
#[derive(Debug, Default)]
pub struct ResumePlan<'a> {
    /// Captures whose journal record is still valid (same inputs): ids and keys.
    pub reused: Vec<(String, CaptureKey)>,
    /// Captures to check.
    pub todo: Vec<&'a (Capture, Fingerprint)>,
}

/// Splits `captures` into those whose latest record in `previous` was made from the same
/// inputs ([`Fingerprint::reusable_for`]) and those to check.
pub fn plan_resume<'a>(captures: &'a [(Capture, Fingerprint)], previous: Option<&Journal>) -> ResumePlan<'a> {
    let latest = previous.map(|j| j.latest()).unwrap_or_default();
    let mut out = ResumePlan::default();
    for entry in captures {
        let (c, fp) = entry;
        let key = (c.spec.id.clone(), c.manifest.display().to_string());
        match latest.get(&key).and_then(|r| r.fingerprint.as_ref()) {
            Some(old) if old.reusable_for(fp) => out.reused.push((c.spec.id.clone(), key)),
            _ => out.todo.push(entry),
        }
    }
    out
}
