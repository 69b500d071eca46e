//! Results: what a run computed, before anyone formats it.
//!
//! [`ResultRow`] is one capture × frame × illuminance method (or one error row per capture that
//! could not be checked); [`RunSummary`] is a whole run (`summary.json`). [`columns`] is the one
//! table of result columns that the CSV, the regression gate and the docs share, and
//! [`parameters`] the run parameters with their one diff. The harness fills rows, the journal
//! stores them, the report formats them.

pub mod columns;
pub mod parameters;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::compare::Flag;
use crate::util::atomic_write_bytes;

/// The outcome of one capture × frame × method.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Capture id (unique in a run).
    pub capture_id: String,
    /// Manifest the capture came from.
    pub manifest: String,
    /// Index of the frame within the capture (None for a capture-level failure).
    pub frame: Option<usize>,
    /// Illuminance method used for calibration.
    pub method: Option<String>,
    /// HDRI file.
    pub hdri: Option<String>,
    /// Raw frame file.
    pub raw: Option<String>,
    /// Metered upper-hemisphere illuminance, lx.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub lux_measured: Option<f64>,
    /// HDRI's upper-hemisphere illuminance before calibration, `lagarde2016`.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub ev_lagarde2016: Option<f64>,
    /// HDRI's upper-hemisphere illuminance before calibration, `exact`.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub ev_exact: Option<f64>,
    /// Calibration scale applied to the HDRI (lux / E_v by `method`).
    #[serde(default, with = "crate::util::float_json::optional")]
    pub scale: Option<f64>,
    /// f-number used.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub f_number: Option<f64>,
    /// Exposure time used, s.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub exposure_time: Option<f64>,
    /// ISO speed used.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub iso: Option<f64>,
    /// ND filter, stops.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub nd_stops: Option<f64>,
    /// ISO 12232 lens factor q used.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub q: Option<f64>,
    /// Exposure convention of the prediction (`saturation_based_speed`).
    pub convention: Option<String>,
    /// Where each exposure setting and the sensor size came from.
    pub sources: Option<String>,
    /// The lens whose lensfun profile (vignetting, distortion) the prediction used
    /// ([`crate::lens`]); absent when none was found (`sources` says why).
    #[serde(default)]
    pub lens_profile_used: Option<String>,
    /// Σ min(pred, 1) / Σ min(raw, 1).
    #[serde(default, with = "crate::util::float_json::optional")]
    pub clipped_ratio: Option<f64>,
    /// `lower` or `upper` when `clipped_ratio` is only a bound on the true ratio (one frame
    /// saturated on every valid pixel, [`crate::compare::Metrics::clipped_ratio_bound`]); absent
    /// when it is a measurement.
    #[serde(default)]
    pub clipped_ratio_bound: Option<String>,
    /// log2(pred/raw) statistics.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub log2_mean: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub log2_median: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub log2_mad: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub log2_p05: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub log2_p95: Option<f64>,
    /// Tile-bootstrap 95 % CI of `clipped_ratio`.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub ci_low: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub ci_high: Option<f64>,
    /// Saturated fractions of the valid pixels.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub frac_sat_pred: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub frac_sat_raw: Option<f64>,
    /// pred/raw over the pixels unsaturated in both frames and its 95 % CI
    /// ([`crate::compare::unclipped`]); absent when too few pixels are unsaturated.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub scale_unclipped: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub scale_unclipped_ci_low: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub scale_unclipped_ci_high: Option<f64>,
    /// How `scale_unclipped` was estimated: `tile_median`, with or without the explanation stage.
    #[serde(default)]
    pub scale_unclipped_method: Option<String>,
    /// Accuracy tier (`A`, `B`, `C`, `inconclusive`, `fail`): the worse of the clipped ratio's
    /// and `scale_unclipped`'s.
    pub tier: Option<String>,
    /// `pass`, `fail` (tier worse than required), `inconclusive` (nothing unsaturated to
    /// check) or `error` (could not be checked).
    pub verdict: String,
    /// QA flags with their evidence.
    pub flags: Vec<Flag>,
    /// Wall time of this capture's work shared by its rows, s.
    #[serde(with = "crate::util::float_json::number")]
    pub seconds: f64,
    /// Wall seconds of each stage of this capture (shared by its rows): `read_hdri`, `ev`,
    /// `hdri_flags`, `develop_frame_<i>`, `render_view_<i>`, `expose`, `compare`, `bootstrap`,
    /// `flags`, `explain`, `plots`.
    #[serde(default, with = "crate::util::float_json::map")]
    pub timings: BTreeMap<String, f64>,
    /// Why the row could not be computed (verdict `error`).
    pub error: Option<String>,
    /// Plot files of this row, relative to the run folder.
    pub plots: Vec<String>,
    /// Explanatory model selection and uncertainty budget (absent with `--no-explain`).
    #[serde(default)]
    pub explain: Option<crate::explain::Explanation>,
}

impl ResultRow {
    /// Key that identifies the row across runs: capture, frame and method.
    pub fn key(&self) -> (String, Option<usize>, Option<String>) {
        (self.capture_id.clone(), self.frame, self.method.clone())
    }

    /// A failed row for a capture that could not be checked.
    pub fn failed(capture_id: &str, manifest: &str, error: String) -> Self {
        Self {
            capture_id: capture_id.to_string(),
            manifest: manifest.to_string(),
            verdict: VERDICT_ERROR.to_string(),
            error: Some(error),
            ..Default::default()
        }
    }

    /// Records the unclipped scale of `evidence` (all four columns empty when there is none).
    pub fn set_unclipped(&mut self, evidence: &crate::compare::UnclippedEvidence) {
        let s = evidence.scale.as_ref();
        self.scale_unclipped = s.map(|s| s.estimate);
        self.scale_unclipped_ci_low = s.map(|s| s.ci_low);
        self.scale_unclipped_ci_high = s.map(|s| s.ci_high);
        self.scale_unclipped_method = s.map(|s| s.method.name().to_string());
    }

    /// The flags' names joined by `;` (the CSV form).
    pub fn flag_names(&self) -> String {
        self.flags.iter().map(|f| f.kind.name()).collect::<Vec<_>>().join(";")
    }
}

/// Verdict of a row whose tier meets the requirement.
pub const VERDICT_PASS: &str = "pass";
/// Verdict of a row whose tier is worse than required.
pub const VERDICT_FAIL: &str = "fail";
/// Verdict of a row that could not be computed.
pub const VERDICT_ERROR: &str = "error";
/// Verdict of a row with no pixel unsaturated in both frames (tier `inconclusive`): never a pass.
pub const VERDICT_INCONCLUSIVE: &str = "inconclusive";

/// Errors reading or writing a run folder's files (`summary.json`, the report); each names the
/// file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: std::path::PathBuf, message: String },
}

impl FileError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_path_buf(), source }
    }
    /// `path` is not what it should be.
    pub fn format(path: &Path, message: impl ToString) -> Self {
        Self::Format { path: path.to_path_buf(), message: message.to_string() }
    }
}

/// File names inside a run folder.
pub const SUMMARY_FILE: &str = "summary.json";
pub const RESULTS_FILE: &str = "results.csv";
pub const REPORT_FILE: &str = "report.html";

/// A whole run.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct RunSummary {
    /// `luxcheck` and its version.
    pub tool: String,
    /// When the run started (UTC, RFC 3339).
    pub started: String,
    /// Wall time of the whole run, s.
    #[serde(with = "crate::util::float_json::number")]
    pub seconds: f64,
    /// What the run was asked to check.
    pub inputs: Vec<String>,
    /// Parameters that change results (methods, tier requirement, bootstrap, seed, shard, …).
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// Row counts by verdict, and tier counts.
    pub counts: Counts,
    /// Every row, failures included.
    pub rows: Vec<ResultRow>,
    /// Set when the run stopped before checking every capture (absent for a complete run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incomplete: Option<Incomplete>,
}

/// Why and how far a run stopped early (`luxcheck run` interrupted by SIGINT/SIGTERM).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Incomplete {
    /// What stopped it, e.g. `interrupted by SIGINT`.
    pub reason: String,
    /// Captures the run had to check.
    pub captures_total: usize,
    /// Captures checked (their rows are in the report).
    pub captures_done: usize,
    /// Captures that were never started.
    pub captures_not_started: usize,
    /// Captures abandoned while being checked (a second signal).
    pub captures_abandoned: usize,
}

/// Counts of rows by verdict and tier.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Counts {
    pub rows: usize,
    pub captures: usize,
    pub pass: usize,
    pub fail: usize,
    pub error: usize,
    /// Rows with verdict `inconclusive`.
    #[serde(default)]
    pub inconclusive: usize,
    pub tiers: BTreeMap<String, usize>,
}

impl Counts {
    /// Counts `rows`.
    pub fn of(rows: &[ResultRow]) -> Self {
        let mut c = Counts { rows: rows.len(), ..Default::default() };
        let mut ids: Vec<&str> = rows.iter().map(|r| r.capture_id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        c.captures = ids.len();
        for r in rows {
            match r.verdict.as_str() {
                VERDICT_PASS => c.pass += 1,
                VERDICT_FAIL => c.fail += 1,
                VERDICT_ERROR => c.error += 1,
                VERDICT_INCONCLUSIVE => c.inconclusive += 1,
                _ => {}
            }
            if let Some(t) = &r.tier {
                *c.tiers.entry(t.clone()).or_default() += 1;
            }
        }
        c
    }
}

impl RunSummary {
    /// Writes the summary as pretty JSON, atomically. Non-finite numbers become `null`.
    pub fn write(&self, path: &Path) -> Result<(), FileError> {
        let mut value = serde_json::to_value(self).map_err(|e| FileError::format(path, e))?;
        scrub_non_finite(&mut value);
        let text = serde_json::to_string_pretty(&value).map_err(|e| FileError::format(path, e))?;
        atomic_write_bytes(path, text.as_bytes()).map_err(|e| FileError::io(path, e))
    }

    /// Reads a `summary.json` (or the one inside a run folder).
    pub fn read(path: &Path) -> Result<Self, FileError> {
        let file = if path.is_dir() { path.join(SUMMARY_FILE) } else { path.to_path_buf() };
        let text = std::fs::read_to_string(&file).map_err(|e| FileError::io(&file, e))?;
        serde_json::from_str(&text).map_err(|e| FileError::format(&file, format!("not a luxcheck summary.json: {e}")))
    }
}

/// serde_json writes NaN as null already for f64 fields wrapped in Value; this makes it explicit
/// for nested values built elsewhere.
fn scrub_non_finite(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Array(a) => a.iter_mut().for_each(scrub_non_finite),
        serde_json::Value::Object(o) => o.values_mut().for_each(scrub_non_finite),
        serde_json::Value::Number(n) if n.as_f64().is_some_and(|f| !f.is_finite()) => *v = serde_json::Value::Null,
        _ => {}
    }
}

#[cfg(test)]
mod tests;
