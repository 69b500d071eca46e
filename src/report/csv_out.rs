//! `results.csv`: one line per row, the columns of [`crate::results::columns::COLUMNS`] (flags as
//! `;`-separated names; their evidence is in `summary.json`).

use std::path::Path;

use super::{ReportError, ResultRow};
use crate::results::columns;
use crate::util::atomic_write;

/// Writes `rows` to `path` as CSV, atomically: the header, then each row's cells. Non-finite
/// numbers are written empty.
pub fn write_results_csv(path: &Path, rows: &[ResultRow]) -> Result<(), ReportError> {
    atomic_write(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(columns::header()).map_err(std::io::Error::other)?;
        for r in rows {
            out.serialize(columns::cells(r)).map_err(std::io::Error::other)?;
        }
        out.flush()
    })
    .map_err(|e| ReportError::io(path, e))
}
