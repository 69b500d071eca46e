//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The project's root folder.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data` beside the checkout (or `$LUXCHECK_SHARED/data`), if present.
///
/// Tests that need it call [`shared_data_or_skip`] and return early when it is absent,
/// printing why, so a checkout without the reference data still runs everything else.
pub fn shared_data() -> Option<PathBuf> {
    let base = std::env::var_os("LUXCHECK_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("..").join("shared"));
    let data = base.join("data");
    data.is_dir().then_some(data)
}

/// Like [`shared_data`], but prints a skip message naming the test when absent.
pub fn shared_data_or_skip(test: &str) -> Option<PathBuf> {
    let d = shared_data();
    if d.is_none() {
        eprintln!("SKIP {test}: ../shared/data is not beside the checkout (set LUXCHECK_SHARED)");
    }
    d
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
