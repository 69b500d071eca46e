//! The output folder's lock: one run (or `report`) writes a run folder at a time.
//!
//! The lock is a file created exclusively (`O_CREAT | O_EXCL`, POSIX.1-2017 `open`) that holds
//! `pid host`; a lock whose process no longer runs on this host is stale and replaced.

use std::path::{Path, PathBuf};

/// File name of the lock file a run holds in its output folder.
pub const LOCK_FILE: &str = ".luxcheck.lock";

/// A held lock on an output folder; removed on drop.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| std::env::var("HOSTNAME").unwrap_or_default())
}

/// Whether process `pid` exists on this host (`kill(pid, 0)`, POSIX.1-2017).
fn pid_alive(pid: i32) -> bool {
    if pid <= 0 {
        return false;
    }
    // SAFETY: signal 0 performs only the existence and permission check.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

impl Lock {
    /// Takes the lock of `dir` (`dir/.luxcheck.lock`, created exclusively, holding
    /// `pid host`). A lock left by a process that no longer runs on this host is stale and
    /// replaced (with a note on stderr); a live one, or one from another host, is an error.
    pub fn acquire(dir: &Path, quiet: bool) -> anyhow::Result<Self> {
        let path = dir.join(LOCK_FILE);
        let me = format!("{} {}\n", std::process::id(), hostname());
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    use std::io::Write;
                    if let Err(e) = f.write_all(me.as_bytes()).and_then(|_| f.sync_all()) {
                        let _ = std::fs::remove_file(&path);
                        return Err(output_error(&path, e, "cannot write lock file"));
                    }
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut it = text.split_whitespace();
                    let pid: i32 = it.next().and_then(|p| p.parse().ok()).unwrap_or(0);
                    let host = it.next().unwrap_or("").to_string();
                    if host == hostname() && !pid_alive(pid) {
                        if !quiet {
                            eprintln!("luxcheck: removing stale lock {} (pid {pid} no longer runs)", path.display());
                        }
                        let _ = std::fs::remove_file(&path);
                        continue;
                    }
                    anyhow::bail!(
                        "{}: another luxcheck run (pid {pid} on {}) is writing this folder; wait for it to end or choose another output folder (delete the lock file only if that run is gone)",
                        path.display(),
                        if host.is_empty() { "an unknown host" } else { &host }
                    );
                }
                Err(e) => return Err(output_error(&path, e, "cannot create lock file")),
            }
        }
        anyhow::bail!("{}: lock file keeps reappearing: another run is starting in this folder", path.display())
    }

    /// The lock file (removed by hand before `std::process::exit`, which runs no destructors).
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lock_is_exclusive_and_a_stale_lock_of_a_dead_pid_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let lock = Lock::acquire(dir.path(), true).unwrap();
        let err = Lock::acquire(dir.path(), true).unwrap_err().to_string();
        assert!(err.contains("another luxcheck run") && err.contains(&std::process::id().to_string()), "{err}");
        drop(lock);
        assert!(!dir.path().join(LOCK_FILE).exists(), "dropping the lock removes the file");
        // A pid that cannot exist (above Linux's pid_max limit of 2^22).
        std::fs::write(dir.path().join(LOCK_FILE), format!("{} {}\n", (1 << 22) + 7, hostname())).unwrap();
        let _again = Lock::acquire(dir.path(), true).unwrap();
    }
}

/// An error writing the lock file: an [`EnvFault`](super::fault::EnvFault) when the machine is
/// the cause (read-only folder, full disk), else the error with `what`.
fn output_error(path: &Path, e: std::io::Error, what: &str) -> anyhow::Error {
    match super::fault::EnvFault::of(path, &e, "taking the output folder's lock") {
        Some(f) => f.into(),
        None => anyhow::anyhow!("{}: {what}: {e}", path.display()),
    }
}
