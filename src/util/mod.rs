//! Small helpers shared by every stage: atomic file output; checked numbers from text
//! ([`parse`]); JSON floats that survive NaN and infinity ([`float_json`]).

pub mod fault;
pub mod float_json;

use std::io::{self, Write};
use std::path::Path;

pub mod parse;

/// Writes a file atomically: `write` fills a temporary file in the destination's folder,
/// which is flushed, synced and renamed over `path` only if `write` succeeds. Readers never
/// see a half-written file, and a failed write leaves any previous file untouched.
pub fn atomic_write<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut io::BufWriter<&mut std::fs::File>) -> io::Result<()>,
{
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".luxcheck-")
        .suffix(".tmp")
        .tempfile_in(dir)?;
    {
        let mut w = io::BufWriter::new(tmp.as_file_mut());
        write(&mut w)?;
        w.flush()?;
    }
    tmp.as_file().sync_all()?;
    // Temporary files are created private (0600); outputs should be as readable as any file
    // the user writes: keep an existing destination's permissions, else 0644.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map(|m| m.permissions().mode() & 0o7777).unwrap_or(0o644);
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(mode))?;
    }
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// CRC-32C (Castagnoli, reflected, init and xorout 0xFFFFFFFF), the iSCSI checksum of RFC 3720
/// §B.4, via the `crc` crate's `CRC_32_ISCSI`.
pub fn crc32c(bytes: &[u8]) -> u32 {
    const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI);
    CRC.checksum(bytes)
}

/// The member of `summary.json` holding the CRC32C of its `rows` (as compact JSON).
pub const ROWS_CHECKSUM_KEY: &str = "rows_crc32c";

fn rows_crc(value: &serde_json::Value) -> String {
    format!("{:08x}", crc32c(&serde_json::to_vec(value.get("rows").unwrap_or(&serde_json::Value::Null)).unwrap_or_default()))
}

/// Adds [`ROWS_CHECKSUM_KEY`] to the `summary.json` at `path` (rewritten atomically): the
/// CRC32C of its rows as compact JSON, re-serialised from the parsed file so it is checked
/// against exactly what is on disk.
pub fn add_rows_checksum(path: &Path) -> io::Result<()> {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path)?).map_err(io::Error::other)?;
    insert_rows_checksum(&mut v);
    atomic_write_bytes(path, serde_json::to_string_pretty(&v).map_err(io::Error::other)?.as_bytes())
}

/// Sets [`ROWS_CHECKSUM_KEY`] of a `summary.json` object to the CRC32C of its `rows` as compact
/// JSON: the member [`add_rows_checksum`] writes, for callers that hold the object (the Python
/// `Results.summary`, which is to equal the file).
pub fn insert_rows_checksum(summary: &mut serde_json::Value) {
    let crc = rows_crc(summary);
    if let Some(o) = summary.as_object_mut() {
        o.insert(ROWS_CHECKSUM_KEY.into(), serde_json::Value::String(crc));
    }
}

/// Checks the rows checksum of the `summary.json` at `path`: an error naming the file when it
/// does not match; a summary without one (written before checksums) passes.
pub fn check_rows_checksum(path: &Path) -> Result<(), String> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?).map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
    match v.get(ROWS_CHECKSUM_KEY).and_then(|c| c.as_str()) {
        Some(recorded) if recorded != rows_crc(&v) => Err(format!("{}: `{ROWS_CHECKSUM_KEY}` is {recorded} but its rows have {}: the rows were changed after luxcheck wrote them; re-run or rebuild it (`luxcheck report --from journal`)", path.display(), rows_crc(&v))),
        _ => Ok(()),
    }
}

/// Writes `bytes` to `path` atomically (see [`atomic_write`]).
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    atomic_write(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_keeps_previous_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        atomic_write_bytes(&path, b"first").unwrap();
        let err = atomic_write(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        // No temporary files are left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn summary_rows_checksum_passes_as_written_and_fails_when_a_row_value_changes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        std::fs::write(&path, r#"{"tool":"luxcheck 0.1.0","rows":[{"capture_id":"a","clipped_ratio":1.25}]}"#).unwrap();
        add_rows_checksum(&path).unwrap();
        check_rows_checksum(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap().replace("1.25", "1.26");
        std::fs::write(&path, text).unwrap();
        let err = check_rows_checksum(&path).unwrap_err();
        assert!(err.contains("summary.json") && err.contains(ROWS_CHECKSUM_KEY), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn outputs_are_not_left_private() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        atomic_write_bytes(&path, b"x").unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        atomic_write_bytes(&path, b"y").unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
    }
}
