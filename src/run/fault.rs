//! Finding the environment fault ([`EnvFault`]) behind an error of writing a run's outputs.

pub use crate::util::fault::{EnvFault, EXIT_ENVIRONMENT};

/// The first environment fault in `err`'s chain of causes: an I/O error of writing the journal
/// or a report file (both name their path), or an [`EnvFault`] itself.
pub fn find(err: &anyhow::Error, during: &str) -> Option<EnvFault> {
    err.chain().find_map(|e| {
        if let Some(f) = e.downcast_ref::<EnvFault>() {
            return Some(f.clone());
        }
        if let Some(crate::journal::JournalError::Io { path, source }) = e.downcast_ref::<crate::journal::JournalError>() {
            return EnvFault::of(path, source, during);
        }
        if let Some(crate::report::ReportError::Io { path, source }) = e.downcast_ref::<crate::report::ReportError>() {
            return EnvFault::of(path, source, during);
        }
        None
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_is_found_through_a_journal_error_in_an_anyhow_chain_and_enoent_is_not_one() {
        let j = crate::journal::JournalError::Io { path: "/o/j".into(), source: std::io::Error::from_raw_os_error(libc::EROFS) };
        let e = anyhow::Error::new(j).context("cannot append");
        assert_eq!(find(&e, "x").unwrap().errno, "EROFS");
        let r = crate::report::ReportError::Io { path: "/o/p".into(), source: std::io::Error::from_raw_os_error(libc::ENOENT) };
        assert!(find(&anyhow::Error::new(r), "x").is_none());
    }
}
