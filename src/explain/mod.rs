//! Explaining each disagreement: which fault explains the ratio map ([`models`]) and whether
//! the stated input uncertainties alone explain the ratio ([`budget`]).
//!
//! Both are pure maths on arrays; [`explain_models`] and [`budget::run_budget`] are what the
//! harness calls per frame, and [`Explanation`] is what the reports carry.

pub mod budget;
pub mod conventions;
pub mod models;

use ndarray::{Array2, ArrayView2, ArrayView3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::CameraModel;
pub use budget::{Budget, BudgetInputs, ClippedRatio, Contribution};
pub use models::{select_model, Candidate, Model, ModelError, NotIdentifiable, Selection, Term, TermEstimate, TileObservation};

/// Tile side (pixels of the developed frame) of the model fit's observations.
pub const MODEL_TILE: usize = 12;

/// What the explanation stage found for one frame (in `summary.json` and `results.csv`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Explanation {
    /// Model selected by BIC (`M0`, `M0+flare`, … `M4`).
    pub model: Option<String>,
    /// Model the AIC picks.
    pub model_aic: Option<String>,
    /// AIC and BIC of the selected model.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub aic: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub bic: Option<f64>,
    /// Tile × channel observations (the effective n).
    pub n_observations: usize,
    /// Common residual scale of ln(raw/pred) (Huber, from the largest model).
    #[serde(default, with = "crate::util::float_json::optional")]
    pub sigma: Option<f64>,
    /// Design effect of the residuals' spatial correlation (n_eff = n_observations / deff).
    #[serde(default, with = "crate::util::float_json::optional")]
    pub design_effect: Option<f64>,
    /// Share of the discrepancy the selected model explains.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub explained: Option<f64>,
    /// Selected model's term estimates with SE and explained share.
    pub terms: Vec<TermEstimate>,
    /// Every candidate's AIC and BIC.
    pub candidates: Vec<Candidate>,
    /// The scale-only model M0's pred/raw and its SE (whichever model was selected): the
    /// unclipped scale of the verdict rule ([`crate::compare::unclipped`]).
    #[serde(default, with = "crate::util::float_json::optional")]
    pub m0_pred_over_raw: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub m0_pred_over_raw_se: Option<f64>,
    /// Why the models could not be fitted.
    pub model_error: Option<String>,
    /// Candidate models excluded from selection because the frame cannot identify them
    /// (rank-deficient or ill-conditioned normal matrix, [`models::identifiability`]), each with
    /// the terms that could not be separated and why. Absent from JSON when every model is
    /// identifiable.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub not_identifiable: Vec<NotIdentifiableModel>,
    /// The uncertainty budget.
    pub budget: Option<Budget>,
    /// Render frames: the renderer convention difference the fitted scale sits on, if any
    /// ([`conventions::name_convention`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convention: Option<conventions::ConventionMatch>,
}

/// A candidate model the frame cannot identify (in [`Explanation::not_identifiable`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NotIdentifiableModel {
    /// The model's name (`M0+flare`, `M3`, …).
    pub model: String,
    /// The terms that could not be separated.
    pub terms: Vec<String>,
    /// Condition number of its scaled normal matrix; absent when it is rank-deficient.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub condition_number: Option<f64>,
    /// Which terms could not be separated, why, and the bound ([`models::MAX_CONDITION`]).
    pub reason: String,
}

impl Explanation {
    /// The selected model's estimate and SE of `parameter` (e.g. `flare`), if it has the term.
    pub fn estimate(&self, parameter: &str) -> Option<(f64, f64)> {
        self.terms.iter().find(|t| t.parameter == parameter).map(|t| (t.estimate, t.se))
    }

    /// M0's pred/raw and SE, when the models were fitted.
    pub fn m0_scale(&self) -> Option<(f64, f64)> {
        Some((self.m0_pred_over_raw?, self.m0_pred_over_raw_se?))
    }
}

/// Per-pixel geometry of the models: ln cos⁴θ (θ off the optical axis, from
/// [`CameraModel::off_axis_angle`]; NaN outside the field) and ρ² (squared distance from the
/// frame centre over the squared half diagonal), at pixel centres.
pub fn geometry_maps(camera: &CameraModel) -> (Array2<f64>, Array2<f64>) {
    let (h, w) = (camera.height, camera.width);
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let half_diag2 = cx * cx + cy * cy;
    let ln_cos4 = par_from_shape_fn((h, w), |(y, x)| camera.off_axis_angle(x as f64 + 0.5, y as f64 + 0.5).map_or(f64::NAN, |t| 4.0 * t.cos().ln()));
    let rho2 = par_from_shape_fn((h, w), |(y, x)| ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)) / half_diag2);
    (ln_cos4, rho2)
}

/// Fits and selects the explanatory models for one frame, and, when `residual_map` is asked
/// for (only the plots draw it), the log2 residual map `log2(model(pred) / raw)` of luminance
/// after the selected model (NaN where not usable): an exp per pixel and channel, so it is
/// skipped when nothing draws it.
///
/// `pred`, `raw`: (h, w, 3) channel maps in saturation units; `usable`: pixels with no
/// saturated channel and every channel above the noise floor; `weights`: luminance weights.
/// `geometry` is [`geometry_maps`] of the frame's camera (computed once per frame);
/// `previous` is this frame's selection under another calibration with ln(its scale / this
/// scale), to start the fits from ([`models::select_model_from`]).
pub fn explain_models(
    pred: ArrayView3<'_, f64>,
    raw: ArrayView3<'_, f64>,
    usable: ArrayView2<'_, bool>,
    geometry: &(Array2<f64>, Array2<f64>),
    weights: [f64; 3],
    previous: Option<(&Selection, f64)>,
    residual_map: bool,
) -> Result<(Selection, Option<Array2<f64>>), ModelError> {
    let (ln_cos4, rho2) = geometry;
    if ln_cos4.dim() != usable.dim() || rho2.dim() != usable.dim() {
        return Err(ModelError::Shape(format!("geometry {:?} vs frame {:?}", ln_cos4.dim(), usable.dim())));
    }
    let obs = models::tile_observations(pred, raw, usable, ln_cos4.view(), rho2.view(), MODEL_TILE)?;
    let selection = models::select_model_from(&obs, previous)?;
    if !residual_map {
        return Ok((selection, None));
    }
    let params = selection.selected().params;
    let residual = par_from_shape_fn(usable.dim(), |(y, x)| {
        if !usable[(y, x)] || !ln_cos4[(y, x)].is_finite() {
            return f64::NAN;
        }
        let (mut m, mut r) = (0.0, 0.0);
        for c in 0..3 {
            let p = pred[(y, x, c)];
            m += weights[c] * models::model_factor(&params, c, ln_cos4[(y, x)], rho2[(y, x)], 1.0 / p) * p;
            r += weights[c] * raw[(y, x, c)];
        }
        if m > 0.0 && r > 0.0 {
            (m / r).log2()
        } else {
            f64::NAN
        }
    });
    Ok((selection, Some(residual)))
}

/// `Array2::from_shape_fn` with rows filled in parallel (each element computed independently,
/// so the values are the serial ones).
fn par_from_shape_fn(dim: (usize, usize), f: impl Fn((usize, usize)) -> f64 + Sync) -> Array2<f64> {
    let (h, w) = dim;
    let mut out = Array2::<f64>::zeros((h, w));
    if let Some(data) = out.as_slice_mut() {
        data.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                *v = f((y, x));
            }
        });
    }
    out
}

/// The [`Explanation`] record of a selection (and budget).
pub fn explanation(selection: Result<&Selection, &ModelError>, budget: Option<Budget>) -> Explanation {
    // Every number that leaves the stage is finite: a value that cannot be computed is absent.
    let finite = |v: f64| v.is_finite().then_some(v);
    match selection {
        Ok(s) => {
            let fit = s.selected();
            let not_identifiable: Vec<NotIdentifiableModel> = s
                .not_identifiable()
                .map(|(f, n)| NotIdentifiableModel {
                    model: f.model.name(),
                    terms: n.terms.iter().map(|t| t.name().to_string()).collect(),
                    condition_number: n.condition.filter(|c| c.is_finite()),
                    reason: n.reason.clone(),
                })
                .collect();
            Explanation {
                model: Some(fit.model.name()),
                model_aic: Some(s.fits[s.aic_pick].model.name()),
                aic: finite(s.aic[s.bic_pick]),
                bic: finite(s.bic[s.bic_pick]),
                n_observations: s.n,
                sigma: finite(s.sigma),
                design_effect: finite(s.design_effect),
                explained: finite(s.explained()),
                terms: s.terms.iter().filter(|t| t.estimate.is_finite() && t.se.is_finite() && t.explained.is_finite()).cloned().collect(),
                // A candidate without finite criteria is not identifiable (its fit left the
                // model's domain) and listed there instead.
                candidates: s.candidates().into_iter().filter(|c| c.aic.is_finite() && c.bic.is_finite()).collect(),
                m0_pred_over_raw: s.m0_pred_over_raw().map(|m| m.0),
                m0_pred_over_raw_se: s.m0_pred_over_raw().map(|m| m.1),
                model_error: None,
                not_identifiable,
                budget,
                convention: None,
            }
        }
        Err(e) => Explanation { model_error: Some(e.to_string()), budget, ..Default::default() },
    }
}
