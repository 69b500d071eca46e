//! Joining the outputs of sharded runs into one report (`luxcheck merge-results`).
//!
//! Every folder is read and checked before anything is written: a missing or malformed
//! `summary.json`, an incomplete (interrupted) shard, shards of different input sets or
//! parameters, an incomplete set of shards (the missing ones are named) and a row in two
//! shards are errors that leave the output folder untouched.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::shard::{parse_shard, ShardArg};
use crate::report;
use crate::results::parameters::{self, SHARD_KEY};
use crate::results::{Counts, RunSummary, SUMMARY_FILE};

/// The shard `I/N` of a summary's parameters, if it was a sharded run.
fn shard_of(s: &RunSummary, file: &Path) -> anyhow::Result<Option<(usize, usize)>> {
    let Some(v) = s.parameters.get(SHARD_KEY) else { return Ok(None) };
    match parse_shard(v.as_str().unwrap_or_default()) {
        Ok(ShardArg::Fixed(i, n)) => Ok(Some((i, n))),
        _ => anyhow::bail!("{}: parameters.shard is {v}: expected \"I/N\"", file.display()),
    }
}

/// Joins the summaries of `runs` (each a folder or a summary.json), checking they are the
/// complete, disjoint shards of one input set.
pub fn merge_summaries(runs: &[PathBuf]) -> anyhow::Result<RunSummary> {
    let mut read: Vec<(PathBuf, RunSummary)> = Vec::new();
    for dir in runs {
        let file = if dir.is_dir() { dir.join(SUMMARY_FILE) } else { dir.clone() };
        let s = RunSummary::read(&file).map_err(|e| anyhow::anyhow!("{e}: expected the summary.json of a finished `luxcheck run` (did this shard fail or not run?)"))?;
        crate::util::check_rows_checksum(&file).map_err(anyhow::Error::msg)?;
        if let Some(inc) = &s.incomplete {
            anyhow::bail!("{}: this run is incomplete ({}; {} of {} captures): complete it with `luxcheck run --resume` before merging", file.display(), inc.reason, inc.captures_done, inc.captures_total);
        }
        read.push((file, s));
    }
    anyhow::ensure!(!read.is_empty(), "no run folders to merge");
    // Same parameters (but the shard) and the same input set.
    let (first_file, first) = &read[0];
    for (file, s) in &read[1..] {
        if let Some(d) = parameters::diff(&first.parameters, &s.parameters, &[SHARD_KEY]).first() {
            let what = if d.key == parameters::INPUT_SET_KEY { "different input sets" } else { "different parameters" };
            let show = |v: &Option<serde_json::Value>| v.as_ref().map(|v| v.to_string()).unwrap_or("unset".into());
            anyhow::bail!("{} and {} come from {what}: {} is {} vs {}; shards must be runs of the same inputs with the same flags", first_file.display(), file.display(), d.key, show(&d.first), show(&d.second));
        }
    }
    // A sharded set must be complete: every index 0..N exactly once.
    let shards: Vec<Option<(usize, usize)>> = read.iter().map(|(f, s)| shard_of(s, f)).collect::<anyhow::Result<_>>()?;
    if shards.iter().any(|s| s.is_some()) {
        let mut have: BTreeMap<usize, &PathBuf> = BTreeMap::new();
        let n = shards.iter().flatten().map(|s| s.1).next().unwrap_or(0);
        for ((file, _), s) in read.iter().zip(&shards) {
            let Some((i, count)) = s else { anyhow::bail!("{}: not a shard (no parameters.shard), but other folders are shards of {n}", file.display()) };
            anyhow::ensure!(*count == n, "{}: shard {i}/{count}, but {} is a shard of {n}", file.display(), read[0].0.display());
            if let Some(other) = have.insert(*i, file) {
                anyhow::bail!("shard {i}/{n} given twice: {} and {}", other.display(), file.display());
            }
        }
        let missing: Vec<String> = (0..n).filter(|i| !have.contains_key(i)).map(|i| format!("{i}/{n}")).collect();
        if !missing.is_empty() {
            anyhow::bail!("incomplete set of shards: missing shard {} of {n} (given: {}); pass every shard's folder", missing.join(", "), have.keys().map(|i| format!("{i}/{n}")).collect::<Vec<_>>().join(", "));
        }
    }
    let mut merged = RunSummary::default();
    let mut seen = BTreeMap::new();
    for (file, s) in read {
        if merged.tool.is_empty() {
            merged.tool = s.tool.clone();
            merged.started = s.started.clone();
            merged.parameters = s.parameters.clone();
            merged.parameters.remove(SHARD_KEY);
        }
        merged.seconds += s.seconds;
        merged.inputs.extend(s.inputs.iter().cloned());
        for row in s.rows {
            if let Some(first) = seen.insert(row.key(), file.clone()) {
                anyhow::bail!("row {:?} is in both {} and {}: shards must be disjoint", row.key(), first.display(), file.display());
            }
            merged.rows.push(row);
        }
    }
    merged.inputs.sort();
    merged.inputs.dedup();
    merged.rows.sort_by(|a, b| (&a.capture_id, a.frame, &a.method).cmp(&(&b.capture_id, b.frame, &b.method)));
    merged.counts = Counts::of(&merged.rows);
    Ok(merged)
}

/// Joins the shards `runs` into `output`: checks them ([`merge_summaries`]), copies their plots
/// and writes the joined report.
pub fn merge_runs(runs: &[PathBuf], output: &Path) -> anyhow::Result<RunSummary> {
    let merged = merge_summaries(runs)?;
    let plots_out = output.join("plots");
    std::fs::create_dir_all(&plots_out).map_err(|e| written(&plots_out, e, "creating the merged plots folder", format!("cannot create {}", plots_out.display())))?;
    for dir in runs {
        let dir = if dir.is_dir() { dir.clone() } else { dir.parent().map(|p| p.to_path_buf()).unwrap_or_default() };
        for plot in merged.rows.iter().flat_map(|r| r.plots.iter()) {
            let (from, to) = (dir.join(plot), output.join(plot));
            if from != to && from.exists() {
                std::fs::copy(&from, &to).map_err(|e| written(&to, e, "copying a shard's plot", format!("cannot copy {} to {}", from.display(), to.display())))?;
            }
        }
    }
    report::write_run_outputs(output, &merged)?;
    Ok(merged)
}

/// The error of writing `path`: its environment fault ([`super::fault::EnvFault`], exit 5) when
/// it is one, else `err` with `context`.
fn written(path: &Path, err: std::io::Error, during: &str, context: String) -> anyhow::Error {
    match super::fault::EnvFault::of(path, &err, during) {
        Some(f) => anyhow::Error::new(f).context(context),
        None => anyhow::Error::new(err).context(context),
    }
}
