//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The project's root folder.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data` beside the checkout (or `$LUXCHECK_SHARED/data`), if present.
///
/// Tests that need it call [`shared_data_or_skip`]; they never read this directly to decide
/// whether to run, so a missing folder can never make a test silently pass.
pub fn shared_data() -> Option<PathBuf> {
    let data = shared_data_path();
    data.is_dir().then_some(data)
}

/// Where the reference data is expected, whether or not it exists.
pub fn shared_data_path() -> PathBuf {
    let base = std::env::var_os("LUXCHECK_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("..").join("shared"));
    base.join("data")
}

/// True when running under CI (`CI=true`, as GitHub Actions, GitLab and `.ci/run` set it).
pub fn in_ci() -> bool {
    std::env::var("CI").map(|v| v.eq_ignore_ascii_case("true") || v == "1").unwrap_or(false)
}

/// File that collects one line per skipped test; `scripts/test.sh` counts it at the end.
/// `$LUXCHECK_SKIP_LOG`, else `target/skipped-tests.log`.
pub fn skip_log() -> PathBuf {
    std::env::var_os("LUXCHECK_SKIP_LOG")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target").join("skipped-tests.log"))
}

/// Records that `test` did not run because `what` is missing.
///
/// Under `CI=true` this panics, so CI fails and names what is missing (the standard: missing
/// reference data is a failure in CI, not a skip). Outside CI it writes `SKIP test: reason`
/// straight to the process's stdout (not through `println!`, which libtest captures and hides
/// for passing tests) and appends the same line to [`skip_log`].
pub fn skip(test: &str, what: &std::path::Path) {
    let line = format!(
        "SKIP {test}: {} is missing (reference data; set LUXCHECK_SHARED to the folder holding data/)",
        what.display()
    );
    if in_ci() {
        panic!("CI=true and {} is missing: {test} needs it. {line}", what.display());
    }
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
    let log = skip_log();
    if let Some(dir) = log.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(&log) {
        let _ = writeln!(f, "{line}");
    }
}

/// `../shared/data` when present; otherwise [`skip`] (a failure under CI) and `None`.
pub fn shared_data_or_skip(test: &str) -> Option<PathBuf> {
    let d = shared_data();
    if d.is_none() {
        skip(test, &shared_data_path());
    }
    d
}

/// `path` (inside the reference data) when it exists; otherwise [`skip`] and `None`.
pub fn shared_file_or_skip(test: &str, path: &std::path::Path) -> Option<PathBuf> {
    if path.exists() {
        Some(path.to_path_buf())
    } else {
        skip(test, path);
        None
    }
}

/// Path of the luxcheck binary built for these tests.
pub fn luxcheck_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_luxcheck"))
}

/// Runs the binary with `args`; returns (exit code, stdout, stderr).
pub fn run_luxcheck<I, S>(args: I) -> (i32, String, String)
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = std::process::Command::new(luxcheck_bin())
        .args(args)
        .output()
        .expect("failed to start the luxcheck binary");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Reads a capture's `truth_crosscheck.json` (written by `scripts/crosscheck_harness.py`) and
/// verifies the SHA-256 it recorded of every file it was computed from (the HDRI and each
/// frame's raw or render), so a truth is never compared with files it was not made from.
/// Panics naming the file whose bytes changed, or a file the truth names without a checksum.
pub fn verified_crosscheck_truth(capture_dir: &std::path::Path) -> serde_json::Value {
    use sha2::{Digest, Sha256};
    let path = capture_dir.join("truth_crosscheck.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!("{}: {e}. Every capture of datasets/default needs the independent truth: run `scripts/crosscheck_harness.py --write-truth --no-selftest datasets/default`", path.display())
    });
    let truth: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let check = |file: &serde_json::Value, sum: &serde_json::Value| {
        let (file, sum) = (file.as_str().unwrap_or_else(|| panic!("{}: a file name is missing", path.display())), sum.as_str().unwrap_or_else(|| panic!("{}: {file} has no sha256", path.display())));
        let bytes = std::fs::read(capture_dir.join(file)).unwrap_or_else(|e| panic!("{}: {file}: {e}", path.display()));
        let got: String = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(got, sum, "{}: {file} is not the file the truth was computed from (SHA-256 differs); re-run the cross-check with --write-truth", path.display());
    };
    let captures = truth["captures"].as_array().unwrap_or_else(|| panic!("{}: no captures", path.display()));
    for c in captures {
        check(&c["hdri"], &c["hdri_sha256"]);
        for f in c["frames"].as_array().unwrap_or_else(|| panic!("{}: no frames", path.display())) {
            let file = if f["raw"].is_string() { &f["raw"] } else { &f["render"] };
            check(file, &f["sha256"]);
        }
    }
    truth
}
