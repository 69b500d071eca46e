//! The one table of result columns.
//!
//! Every column of `results.csv` is one [`Column`] here, in the CSV's order, with its unit and
//! how the regression gate (`luxcheck compare`) compares it. The CSV header and cells, the
//! gate's field list, the Python bindings' row dictionaries and the column reference in
//! `docs/reference/outputs.md` (tested against this table) all come from [`COLUMNS`], so a
//! column cannot be written in one place and forgotten in another.
//!
//! A [`ResultRow`] field that is not a column is listed in [`NOT_COLUMNS`] with the reason; a
//! test fails when a field is in neither.

use serde::Serialize;

use super::ResultRow;
use crate::explain::{Budget, Explanation};

/// How `luxcheck compare` decides that a column moved between two runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comparison {
    /// Part of the row's key (capture, frame, method): rows are matched by it.
    Key,
    /// Not compared: depends on where and how fast the run was made (paths, wall time).
    Ignored,
    /// A computed ratio, scale or illuminance: relative difference > `--tolerance`.
    Relative,
    /// A log2 statistic or a fraction: absolute difference > `--abs-tolerance`.
    Absolute,
    /// Read from the manifest or EXIF, never computed: relative difference > 1e-12.
    Exact,
    /// A term estimate of the explanation: relative > `--tolerance`, or absolute
    /// > `--abs-tolerance` × 0.01 when the baseline is 0 (a flare of 0).
    Estimate,
    /// A term's standard error: relative > 10 × `--tolerance` (an SE is itself uncertain by
    /// ≈ 1/√(2 n_eff), several % here).
    StandardError,
    /// Text (tier, verdict, flags, model, …) and counts: any difference.
    Text,
}

/// One cell of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number; `None` (and any non-finite value) is an empty cell.
    Float(Option<f64>),
    /// A count or index; `None` is an empty cell.
    Count(Option<usize>),
    /// Text; `None` is an empty cell.
    Text(Option<String>),
}

impl Cell {
    /// The value as a finite number (`None` for an empty or non-finite cell, and for text).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Cell::Float(v) => v.filter(|x| x.is_finite()),
            Cell::Count(v) => v.map(|n| n as f64),
            Cell::Text(_) => None,
        }
    }

    /// The value as text, as the CSV writes it ("" for an empty cell).
    pub fn to_text(&self) -> String {
        match self {
            Cell::Float(v) => v.filter(|x| x.is_finite()).map(|x| x.to_string()).unwrap_or_default(),
            Cell::Count(v) => v.map(|n| n.to_string()).unwrap_or_default(),
            Cell::Text(v) => v.clone().unwrap_or_default(),
        }
    }
}

impl Serialize for Cell {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Cell::Float(v) => v.filter(|x| x.is_finite()).serialize(s),
            Cell::Count(v) => v.serialize(s),
            Cell::Text(v) => v.serialize(s),
        }
    }
}

/// A column of `results.csv`.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// Header name.
    pub name: &'static str,
    /// Unit (`1` for a dimensionless number, `""` for text).
    pub unit: &'static str,
    /// How the regression gate compares it.
    pub comparison: Comparison,
    /// The cell of a row.
    pub value: fn(&ResultRow) -> Cell,
}

impl Column {
    /// The cell of `row` in this column.
    pub fn cell(&self, row: &ResultRow) -> Cell {
        (self.value)(row)
    }
}

fn text(v: &Option<String>) -> Cell {
    Cell::Text(v.clone())
}
fn explained<T>(row: &ResultRow, f: impl Fn(&Explanation) -> Option<T>) -> Option<T> {
    row.explain.as_ref().and_then(f)
}
fn budget(row: &ResultRow, f: impl Fn(&Budget) -> f64) -> Cell {
    Cell::Float(explained(row, |e| e.budget.as_ref().map(&f)))
}
fn estimate(row: &ResultRow, parameter: &str) -> Cell {
    Cell::Float(explained(row, |e| e.estimate(parameter).map(|v| v.0)))
}
fn standard_error(row: &ResultRow, parameter: &str) -> Cell {
    Cell::Float(explained(row, |e| e.estimate(parameter).map(|v| v.1)))
}

macro_rules! column {
    ($name:literal, $unit:literal, $cmp:ident, $f:expr) => {
        Column { name: $name, unit: $unit, comparison: Comparison::$cmp, value: $f }
    };
}

/// Every column of `results.csv`, in order.
pub const COLUMNS: &[Column] = &[
    column!("capture_id", "", Key, |r| Cell::Text(Some(r.capture_id.clone()))),
    column!("frame", "", Key, |r| Cell::Count(r.frame)),
    column!("method", "", Key, |r| text(&r.method)),
    column!("hdri", "", Ignored, |r| text(&r.hdri)),
    column!("raw", "", Ignored, |r| text(&r.raw)),
    column!("lux_measured", "lx", Exact, |r| Cell::Float(r.lux_measured)),
    column!("ev_lagarde2016", "lx", Relative, |r| Cell::Float(r.ev_lagarde2016)),
    column!("ev_exact", "lx", Relative, |r| Cell::Float(r.ev_exact)),
    column!("scale", "1", Relative, |r| Cell::Float(r.scale)),
    column!("f_number", "1", Exact, |r| Cell::Float(r.f_number)),
    column!("exposure_time", "s", Exact, |r| Cell::Float(r.exposure_time)),
    column!("iso", "1", Exact, |r| Cell::Float(r.iso)),
    column!("nd_stops", "stops", Exact, |r| Cell::Float(r.nd_stops)),
    column!("q", "1", Relative, |r| Cell::Float(r.q)),
    column!("convention", "", Text, |r| text(&r.convention)),
    column!("clipped_ratio", "1", Relative, |r| Cell::Float(r.clipped_ratio)),
    column!("clipped_ratio_bound", "", Text, |r| text(&r.clipped_ratio_bound)),
    column!("log2_mean", "stops", Absolute, |r| Cell::Float(r.log2_mean)),
    column!("log2_median", "stops", Absolute, |r| Cell::Float(r.log2_median)),
    column!("log2_mad", "stops", Absolute, |r| Cell::Float(r.log2_mad)),
    column!("log2_p05", "stops", Absolute, |r| Cell::Float(r.log2_p05)),
    column!("log2_p95", "stops", Absolute, |r| Cell::Float(r.log2_p95)),
    column!("ci_low", "1", Relative, |r| Cell::Float(r.ci_low)),
    column!("ci_high", "1", Relative, |r| Cell::Float(r.ci_high)),
    column!("frac_sat_pred", "1", Absolute, |r| Cell::Float(r.frac_sat_pred)),
    column!("frac_sat_raw", "1", Absolute, |r| Cell::Float(r.frac_sat_raw)),
    column!("scale_unclipped", "1", Relative, |r| Cell::Float(r.scale_unclipped)),
    column!("scale_unclipped_ci_low", "1", Relative, |r| Cell::Float(r.scale_unclipped_ci_low)),
    column!("scale_unclipped_ci_high", "1", Relative, |r| Cell::Float(r.scale_unclipped_ci_high)),
    column!("scale_unclipped_method", "", Text, |r| text(&r.scale_unclipped_method)),
    column!("tier", "", Text, |r| text(&r.tier)),
    column!("verdict", "", Text, |r| Cell::Text(Some(r.verdict.clone()))),
    column!("flags", "", Text, |r| Cell::Text(Some(r.flag_names()))),
    column!("seconds", "s", Ignored, |r| Cell::Float(Some(r.seconds))),
    column!("sources", "", Text, |r| text(&r.sources)),
    column!("lens_profile_used", "", Text, |r| text(&r.lens_profile_used)),
    column!("manifest", "", Ignored, |r| Cell::Text(Some(r.manifest.clone()))),
    column!("error", "", Text, |r| text(&r.error)),
    column!("model", "", Text, |r| Cell::Text(explained(r, |e| e.model.clone()))),
    column!("model_aic", "", Text, |r| Cell::Text(explained(r, |e| e.model_aic.clone()))),
    column!("model_aic_value", "1", Relative, |r| Cell::Float(explained(r, |e| e.aic))),
    column!("model_bic_value", "1", Relative, |r| Cell::Float(explained(r, |e| e.bic))),
    column!("model_n_obs", "", Text, |r| Cell::Count(explained(r, |e| e.model.is_some().then_some(e.n_observations)))),
    column!("model_design_effect", "1", Relative, |r| Cell::Float(explained(r, |e| e.design_effect))),
    column!("model_explained", "1", Absolute, |r| Cell::Float(explained(r, |e| e.explained))),
    column!("est_pred_over_raw", "1", Estimate, |r| estimate(r, "pred_over_raw")),
    column!("se_pred_over_raw", "1", StandardError, |r| standard_error(r, "pred_over_raw")),
    column!("est_cos4_exponent", "1", Estimate, |r| estimate(r, "cos4_exponent")),
    column!("se_cos4_exponent", "1", StandardError, |r| standard_error(r, "cos4_exponent")),
    column!("est_flare", "1", Estimate, |r| estimate(r, "flare")),
    column!("se_flare", "1", StandardError, |r| standard_error(r, "flare")),
    column!("est_radial_k", "1", Estimate, |r| estimate(r, "radial_k")),
    column!("se_radial_k", "1", StandardError, |r| standard_error(r, "radial_k")),
    column!("est_gain_r", "1", Estimate, |r| estimate(r, "gain_r")),
    column!("se_gain_r", "1", StandardError, |r| standard_error(r, "gain_r")),
    column!("est_gain_b", "1", Estimate, |r| estimate(r, "gain_b")),
    column!("se_gain_b", "1", StandardError, |r| standard_error(r, "gain_b")),
    column!("budget_low", "1", Relative, |r| budget(r, |b| b.low)),
    column!("budget_median", "1", Relative, |r| budget(r, |b| b.median)),
    column!("budget_high", "1", Relative, |r| budget(r, |b| b.high)),
    column!("budget_top_input", "", Text, |r| Cell::Text(explained(r, |e| e.budget.as_ref().and_then(|b| b.contributions.first()).map(|c| c.input.clone())))),
    column!("model_error", "", Text, |r| Cell::Text(explained(r, |e| e.model_error.clone()))),
];

/// [`ResultRow`] fields (as `summary.json` names them) that are not CSV columns, and why.
pub const NOT_COLUMNS: &[(&str, &str)] = &[
    ("timings", "per-stage wall seconds: in summary.json only (a map, not one value)"),
    ("plots", "plot file paths: in summary.json and the HTML report"),
    ("explain", "the explanation object: its model, criteria, term estimates and budget are the model_*, est_*, se_* and budget_* columns; the full object is in summary.json"),
];

/// Fields of the explanation object that are not columns, and why.
pub const EXPLANATION_NOT_COLUMNS: &[(&str, &str)] = &[
    ("sigma", "residual scale of the models: a fit diagnostic, in summary.json"),
    ("terms", "expanded into the est_* and se_* columns of the six model parameters"),
    ("candidates", "every candidate model's AIC/BIC: in summary.json and the HTML report"),
    ("m0_pred_over_raw", "the explanation's scale-only model M0, a second estimator of what scale_unclipped (the tile median the verdict uses) measures: in summary.json"),
    ("m0_pred_over_raw_se", "M0's SE: in summary.json"),
    ("budget", "expanded into the budget_* columns; contributions in summary.json"),
    ("convention", "renderer convention match: in summary.json and the HTML report"),
    ("aic", "the model_aic_value column"),
    ("bic", "the model_bic_value column"),
    ("n_observations", "the model_n_obs column"),
    ("design_effect", "the model_design_effect column"),
    ("explained", "the model_explained column"),
    ("model", "the model column"),
    ("model_aic", "the model_aic column"),
    ("model_error", "the model_error column"),
];

/// The CSV header: every column's name, in order.
pub fn header() -> Vec<&'static str> {
    COLUMNS.iter().map(|c| c.name).collect()
}

/// The column called `name`.
pub fn column(name: &str) -> Option<&'static Column> {
    COLUMNS.iter().find(|c| c.name == name)
}

/// A row's cells, in column order.
pub fn cells(row: &ResultRow) -> Vec<Cell> {
    COLUMNS.iter().map(|c| c.cell(row)).collect()
}
