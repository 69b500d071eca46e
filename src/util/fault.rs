//! Faults of the machine, not of a capture: an output that cannot be written because the disk is
//! full (ENOSPC), a quota is exhausted (EDQUOT), the file system is read-only (EROFS), the folder
//! is not writable (EACCES, EPERM) or the device failed (EIO). Such a fault stops a run (exit
//! [`EXIT_ENVIRONMENT`]) instead of becoming a capture's error row; errno values from
//! `errno(3)` via the `libc` crate.

use std::path::{Path, PathBuf};

/// Exit status of a run stopped by an environment fault: the report in the folder (if it could
/// be written) is marked incomplete; free the resource and `luxcheck run --resume -o DIR`.
pub const EXIT_ENVIRONMENT: u8 = 5;

/// An output that could not be written for a reason outside luxcheck and its inputs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {errno} ({message}) while {during}: {}", path.display(), advice(errno))]
pub struct EnvFault {
    /// The file or folder being written.
    pub path: PathBuf,
    /// Symbolic errno: `ENOSPC`, `EDQUOT`, `EROFS`, `EACCES`, `EPERM` or `EIO`.
    pub errno: &'static str,
    /// The operating system's message.
    pub message: String,
    /// What was being written ("appending to the journal", "writing a plot", …).
    pub during: String,
}

/// The symbolic name of an errno that is an environment fault when writing, else `None`.
pub fn environment_errno(err: &std::io::Error) -> Option<&'static str> {
    match err.raw_os_error()? {
        libc::ENOSPC => Some("ENOSPC"),
        libc::EDQUOT => Some("EDQUOT"),
        libc::EROFS => Some("EROFS"),
        libc::EACCES => Some("EACCES"),
        libc::EPERM => Some("EPERM"),
        libc::EIO => Some("EIO"),
        _ => None,
    }
}

fn advice(errno: &str) -> &'static str {
    match errno {
        "ENOSPC" | "EDQUOT" => "free space (or raise the quota), then run the command again (a run: `luxcheck run --resume -o DIR` with the same inputs and flags)",
        "EROFS" | "EACCES" | "EPERM" => "make the output folder writable, then run the command again (a run: `luxcheck run --resume -o DIR` with the same inputs and flags)",
        _ => "check the device (dmesg), then run the command again (a run: `luxcheck run --resume -o DIR` with the same inputs and flags)",
    }
}

impl EnvFault {
    /// The fault of writing `path`, when `err` is one (see [`environment_errno`]).
    pub fn of(path: &Path, err: &std::io::Error, during: &str) -> Option<Self> {
        environment_errno(err).map(|errno| Self { path: path.to_path_buf(), errno, message: strip_code(&err.to_string()), during: during.to_string() })
    }
}

/// "No space left on device (os error 28)" → "No space left on device".
fn strip_code(s: &str) -> String {
    match s.rfind(" (os error ") {
        Some(i) => s[..i].to_string(),
        None => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_errnos_are_environment_faults_and_not_found_is_not() {
        for (code, name) in [(libc::ENOSPC, "ENOSPC"), (libc::EDQUOT, "EDQUOT"), (libc::EROFS, "EROFS"), (libc::EACCES, "EACCES"), (libc::EIO, "EIO")] {
            assert_eq!(environment_errno(&std::io::Error::from_raw_os_error(code)), Some(name));
        }
        assert_eq!(environment_errno(&std::io::Error::from_raw_os_error(libc::ENOENT)), None);
        assert_eq!(environment_errno(&std::io::Error::other("x")), None);
    }

    #[test]
    fn fault_message_names_path_errno_and_resume() {
        let f = EnvFault::of(Path::new("/out/journal.jsonl"), &std::io::Error::from_raw_os_error(libc::ENOSPC), "appending to the journal").unwrap();
        let m = f.to_string();
        assert!(m.contains("/out/journal.jsonl") && m.contains("ENOSPC") && m.contains("No space left on device") && m.contains("--resume"), "{m}");
        assert!(!m.contains("os error"), "{m}");
    }
}
