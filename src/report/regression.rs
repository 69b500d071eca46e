//! The regression gate: one run's results against another's (`luxcheck compare BASELINE
//! CURRENT`). Not to be confused with [`crate::compare`], which compares a predicted frame
//! with a real one.
//!
//! Rows are matched by capture, frame and method; a row in one run only is a change. Every
//! column of [`crate::results::columns::COLUMNS`] is compared by its
//! [`Comparison`](crate::results::columns::Comparison) (the command-line defaults in brackets):
//!
//! | comparison | a change when |
//! |---|---|
//! | `Relative` (ratios, scales, illuminances, CI ends, criteria, budget interval) | relative difference > `--tolerance` (0.002); absolute > `--tolerance` when the baseline is 0 |
//! | `Absolute` (log2 statistics, saturated fractions, explained share) | absolute difference > `--abs-tolerance` (0.005) |
//! | `Exact` (`lux_measured`, `f_number`, `exposure_time`, `iso`, `nd_stops`) | relative difference > 1e-12: read, never computed, so any change is a change of input |
//! | `Estimate` (`est_*`) | relative difference > `--tolerance`; absolute > `--abs-tolerance` × 0.01 when the baseline is 0 |
//! | `StandardError` (`se_*`) | relative difference > 10 × `--tolerance` |
//! | `Text` (tier, verdict, flags, model, sources, error, counts) | any difference |
//!
//! A number present in one run only is a change. Not compared (`Ignored`): wall times and the
//! paths of inputs, which depend on where and how fast the run was made.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::results::columns::{Comparison, COLUMNS};
use crate::results::{ResultRow, RunSummary};
use crate::results::parameters::{self, Difference, INPUT_SET_KEY, PLOTS_KEY};

/// Relative tolerance of the fields that are read, not computed (exposure settings, lux).
const EXACT_TOL: f64 = 1e-12;

/// The gate's tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance of ratios, scales and illuminances (|cur/base − 1|).
    pub relative: f64,
    /// Absolute tolerance of log2 statistics and saturated fractions.
    pub absolute: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self { relative: 0.002, absolute: 0.005 }
    }
}

impl Tolerances {
    /// Both tolerances must be finite numbers ≥ 0; the error names the option.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("--tolerance", self.relative), ("--abs-tolerance", self.absolute)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} {v}: expected a finite number ≥ 0"));
            }
        }
        Ok(())
    }
}

/// One metric that moved, or a row that appeared or disappeared.
#[derive(Debug, Serialize, PartialEq)]
pub struct Change {
    /// `capture / frame / method`.
    pub row: String,
    /// The column (or `row` for appear/disappear).
    pub metric: String,
    pub baseline: String,
    pub current: String,
    /// Why it counts as a change.
    pub why: String,
}

/// The outcome of comparing two runs.
#[derive(Debug, Serialize, PartialEq)]
pub struct Regression {
    /// Rows present in both runs.
    pub rows_matched: usize,
    /// Run parameters that differ (the `plots` switch and the `input_set` fingerprint left
    /// out: neither changes a result, and every fresh checkout differs in `input_set`).
    pub parameters_differ: Vec<Difference>,
    /// What moved past tolerance.
    pub changes: Vec<Change>,
}

fn key_label(r: &ResultRow) -> String {
    format!("{} / frame {} / {}", r.capture_id, r.frame.map(|f| f.to_string()).unwrap_or_else(|| "-".into()), r.method.as_deref().unwrap_or("-"))
}

fn show(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.6}")).unwrap_or_else(|| "null".into())
}

/// Whether two numbers differ: `relative = Some(tol)` compares |c/b − 1| > tol, falling back to
/// |c − b| > `abs` when the baseline is 0; `None` compares |c − b| > `abs`.
fn moved(b: Option<f64>, c: Option<f64>, relative: Option<f64>, abs: f64) -> Option<String> {
    match (b, c) {
        (None, None) => None,
        (Some(_), None) | (None, Some(_)) => Some("present in one run only".to_string()),
        (Some(x), Some(y)) => match relative {
            Some(tol) if x != 0.0 => {
                let d = (y / x - 1.0).abs();
                (d > tol).then(|| format!("relative change {d:.2e} > {tol:.1e}"))
            }
            _ => {
                let d = (y - x).abs();
                (d > abs).then(|| format!("absolute change {d:.2e} > {abs:.1e}"))
            }
        },
    }
}

/// Compares every column of two matched rows; returns what moved past tolerance.
pub fn compare_rows(base: &ResultRow, cur: &ResultRow, tol: Tolerances) -> Vec<Change> {
    let label = key_label(base);
    let mut changes = Vec::new();
    for column in COLUMNS {
        let (b, c) = (column.cell(base), column.cell(cur));
        let numeric = |relative: Option<f64>, abs: f64| moved(b.as_f64(), c.as_f64(), relative, abs).map(|why| (show(b.as_f64()), show(c.as_f64()), why));
        let change = match column.comparison {
            Comparison::Key | Comparison::Ignored => None,
            Comparison::Relative => numeric(Some(tol.relative), tol.relative),
            Comparison::Absolute => numeric(None, tol.absolute),
            Comparison::Exact => numeric(Some(EXACT_TOL), EXACT_TOL),
            Comparison::Estimate => numeric(Some(tol.relative), tol.absolute * 0.01),
            Comparison::StandardError => numeric(Some(10.0 * tol.relative), tol.absolute * 0.01),
            Comparison::Text => {
                let (b, c) = (b.to_text(), c.to_text());
                (b != c).then(|| (b, c, "changed".to_string()))
            }
        };
        if let Some((baseline, current, why)) = change {
            changes.push(Change { row: label.clone(), metric: column.name.into(), baseline, current, why });
        }
    }
    changes
}

/// Compares two runs row by row (matched by capture, frame and method).
pub fn compare_runs(base: &RunSummary, cur: &RunSummary, tol: Tolerances) -> Regression {
    fn index(s: &RunSummary) -> BTreeMap<(String, Option<usize>, Option<String>), &ResultRow> {
        s.rows.iter().map(|r| (r.key(), r)).collect()
    }
    let (b, c) = (index(base), index(cur));
    let mut changes = Vec::new();
    let mut rows_matched = 0;
    for (k, br) in &b {
        match c.get(k) {
            Some(cr) => {
                rows_matched += 1;
                changes.extend(compare_rows(br, cr, tol));
            }
            None => changes.push(Change { row: key_label(br), metric: "row".into(), baseline: "present".into(), current: "missing".into(), why: "disappeared".into() }),
        }
    }
    for (k, cr) in &c {
        if !b.contains_key(k) {
            changes.push(Change { row: key_label(cr), metric: "row".into(), baseline: "missing".into(), current: "present".into(), why: "appeared".into() });
        }
    }
    let parameters_differ = parameters::diff(&base.parameters, &cur.parameters, &[PLOTS_KEY, INPUT_SET_KEY]);
    Regression { rows_matched, parameters_differ, changes }
}

/// The changes as a Markdown table (GitHub/GitLab flavoured), or a one-line all-clear.
pub fn markdown(r: &Regression, tol: Tolerances) -> String {
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let (rel, abs, matched) = (tol.relative, tol.absolute, r.rows_matched);
    let mut out = String::new();
    if r.changes.is_empty() {
        out.push_str(&format!("**luxcheck compare: no change** — {matched} rows match within tolerance (relative {rel:.1e}, absolute {abs:.1e}).\n"));
    } else {
        out.push_str(&format!("**luxcheck compare: {} change(s) past tolerance** (relative {rel:.1e}, absolute {abs:.1e}; {matched} rows matched)\n\n", r.changes.len()));
        out.push_str("| row | metric | baseline | current | why |\n|---|---|---|---|---|\n");
        for ch in &r.changes {
            out.push_str(&format!("| {} | `{}` | {} | {} | {} |\n", cell(&ch.row), cell(&ch.metric), cell(&ch.baseline), cell(&ch.current), cell(&ch.why)));
        }
    }
    if !r.parameters_differ.is_empty() {
        out.push_str(&format!("\nNote: the runs were made with different parameters: {}.\n", parameters::describe(&r.parameters_differ)));
    }
    out
}

/// The changes as text for a terminal.
pub fn text(r: &Regression, tol: Tolerances) -> String {
    let mut human = String::new();
    if !r.parameters_differ.is_empty() {
        human.push_str(&format!("note: the runs were made with different parameters ({}); values that depend on them may move for that reason\n", parameters::describe(&r.parameters_differ)));
    }
    if r.changes.is_empty() {
        human.push_str(&format!("no change: {} rows match within tolerance (relative {:.1e}, absolute {:.1e})\n", r.rows_matched, tol.relative, tol.absolute));
    } else {
        human.push_str(&format!("{} change(s) past tolerance:\n", r.changes.len()));
        for ch in &r.changes {
            human.push_str(&format!("  {} · {}: {} → {} ({})\n", ch.row, ch.metric, ch.baseline, ch.current, ch.why));
        }
    }
    human
}

#[cfg(test)]
mod tests;
