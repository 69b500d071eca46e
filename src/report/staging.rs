//! A staging folder for a run folder's outputs: every file is written inside
//! `<run>/.luxcheck-staging-*/` first and renamed into place by [`Staging::commit`] only after
//! all of them were written. Dropping an uncommitted stage deletes it, so an error while writing
//! (a plot that cannot be drawn, a full disk) leaves the run folder's existing files untouched.

use std::path::{Path, PathBuf};

use super::ReportError;
use crate::util::atomic_write_bytes;

pub(crate) struct Staging {
    dir: tempfile::TempDir,
}

impl Staging {
    /// A new, empty stage inside `run_dir` (same file system, so renames are atomic), with a
    /// `plots/` folder.
    /// A stage left by a process killed while writing (`kill -9`, no destructors) is removed
    /// first: callers hold the run folder's lock, so no other writer is using it.
    pub(crate) fn new(run_dir: &Path) -> Result<Self, ReportError> {
        if let Ok(entries) = std::fs::read_dir(run_dir) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(".luxcheck-staging-") && e.path().is_dir() {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let dir = tempfile::Builder::new().prefix(".luxcheck-staging-").tempdir_in(run_dir).map_err(|e| ReportError::io(run_dir, e))?;
        let plots = dir.path().join("plots");
        std::fs::create_dir(&plots).map_err(|e| ReportError::io(&plots, e))?;
        Ok(Self { dir })
    }

    /// The stage's folder.
    pub(crate) fn root(&self) -> &Path {
        self.dir.path()
    }

    /// Where `rel` (a path relative to the run folder) is staged.
    pub(crate) fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    /// Stages `bytes` as `rel`.
    pub(crate) fn write(&self, rel: &str, bytes: &[u8]) -> Result<(), ReportError> {
        let p = self.path(rel);
        atomic_write_bytes(&p, bytes).map_err(|e| ReportError::io(&p, e))
    }

    /// Moves every staged file to the same relative path in `run_dir`, and writes each of
    /// `extra` (absolute or relative paths outside the stage). The extra files are first written
    /// as temporary files beside their targets, so an unwritable target fails before anything in
    /// `run_dir` is replaced.
    pub(crate) fn commit(self, run_dir: &Path, extra: &[(PathBuf, Vec<u8>)]) -> Result<(), ReportError> {
        let mut prepared = Vec::new();
        for (target, bytes) in extra {
            if target.is_dir() {
                return Err(ReportError::format(target, "is a folder: expected a file path"));
            }
            let parent = match target.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            };
            std::fs::create_dir_all(&parent).map_err(|e| ReportError::io(&parent, e))?;
            let mut tmp = tempfile::Builder::new().prefix(".luxcheck-").suffix(".tmp").tempfile_in(&parent).map_err(|e| ReportError::io(target, e))?;
            std::io::Write::write_all(&mut tmp, bytes).map_err(|e| ReportError::io(target, e))?;
            tmp.as_file().sync_all().map_err(|e| ReportError::io(target, e))?;
            prepared.push((tmp, target.clone()));
        }
        let mut files = Vec::new();
        collect_files(self.dir.path(), &mut files).map_err(|e| ReportError::io(self.dir.path(), e))?;
        for staged in files {
            let rel = staged.strip_prefix(self.dir.path()).unwrap_or(&staged);
            let target = run_dir.join(rel);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(|e| ReportError::io(parent, e))?;
            }
            std::fs::rename(&staged, &target).map_err(|e| ReportError::io(&target, e))?;
        }
        for (tmp, target) in prepared {
            tmp.persist(&target).map_err(|e| ReportError::io(&target, e.error))?;
        }
        Ok(())
    }
}

fn collect_files(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        if entry.file_type()?.is_dir() {
            collect_files(&entry.path(), out)?;
        } else {
            out.push(entry.path());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::report::{write_run_outputs, write_run_outputs_with, ReportOptions, JUNIT_FILE, MARKDOWN_FILE};
    use crate::results::{ResultRow, RunSummary, REPORT_FILE, RESULTS_FILE, SUMMARY_FILE, VERDICT_PASS};

    fn summary(ratio: f64) -> RunSummary {
        let rows = vec![ResultRow { capture_id: "c".into(), frame: Some(0), method: Some("exact".into()), clipped_ratio: Some(ratio), tier: Some("A".into()), verdict: VERDICT_PASS.into(), ..Default::default() }];
        RunSummary { counts: crate::results::Counts::of(&rows), rows, ..Default::default() }
    }

    fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
        let mut files = Vec::new();
        super::collect_files(dir, &mut files).unwrap();
        files.sort();
        files.into_iter().map(|p| (p.strip_prefix(dir).unwrap().display().to_string(), std::fs::read(&p).unwrap())).collect()
    }

    #[test]
    fn run_folder_gets_every_output_and_a_failed_rewrite_changes_no_file() {
        let dir = tempfile::tempdir().unwrap();
        write_run_outputs(dir.path(), &summary(1.01)).unwrap();
        for f in [RESULTS_FILE, SUMMARY_FILE, REPORT_FILE, JUNIT_FILE, MARKDOWN_FILE, "plots/run_ratio_by_capture.png", "plots/run_tiers.svg", "plots/DejaVuSans.ttf"] {
            assert!(dir.path().join(f).is_file(), "{f} missing");
        }
        let before = snapshot(dir.path());
        // A --junit target that is a folder fails; the run folder must stay as it was, with no
        // staging folder left behind.
        let bad = ReportOptions { junit: Some(dir.path().join("plots")) };
        let err = write_run_outputs_with(dir.path(), &summary(1.2), &bad).unwrap_err();
        assert!(err.to_string().contains("plots"), "{err}");
        assert_eq!(snapshot(dir.path()), before);
        // A good --junit target gets the same document as the folder's junit.xml.
        let elsewhere = dir.path().join("ci/out.xml");
        write_run_outputs_with(dir.path(), &summary(1.2), &ReportOptions { junit: Some(elsewhere.clone()) }).unwrap();
        assert_eq!(std::fs::read(&elsewhere).unwrap(), std::fs::read(dir.path().join(JUNIT_FILE)).unwrap());
        assert!(std::fs::read_to_string(dir.path().join(MARKDOWN_FILE)).unwrap().contains("1.2000"));
    }
}
