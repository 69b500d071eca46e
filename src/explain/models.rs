//! Nested explanatory models of a frame's disagreement, fitted to tile means of the raw and
//! predicted channels, and selected by AIC and BIC.
//!
//! Every model explains the raw frame's channel c at a pixel from the prediction P_c:
//!
//! ```text
//! raw_c = a · g_c · (cos⁴θ)^γ · (1 + k ρ²) · P_c + b
//! ```
//!
//! | term | parameter | fault it stands for | absent value |
//! |---|---|---|---|
//! | `scale` (M0) | a (reported as pred/raw = 1/a) | meter error, lens factor q, bias | a = 1 |
//! | `cos4` | γ, exponent of the per-pixel cos⁴θ off-axis falloff | natural vignetting | γ = 0 |
//! | `flare` | b, additive veiling glare H_f in saturation units | flare | b = 0 |
//! | `radial` | k, ND flat-field ×(1 + k ρ²), ρ = 1 at the corners | ND flat-field | k = 0 |
//! | `channel` | ln g_R, ln g_B (g_G = 1) | per-channel scale (white balance) | g = 1 |
//!
//! The nested chain is M0 = scale, M1 = M0 + cos4, M2 = M1 + flare, M3 = M2 + radial,
//! M4 = M3 + channel. Selection considers every model that contains `scale` (the 16 subsets
//! of the other terms, the chain among them), so that a capture with one fault can select the
//! model with exactly that term.
//!
//! **Data.** Comparable pixels (valid, no channel saturated in either frame, every channel above
//! the noise floor) are grouped into square tiles; each tile × channel gives one observation
//! `y = ln(Σ raw_c / Σ P_c)`. Neighbouring pixels are correlated (the scene's texture, the
//! demosaic, the view's supersampling), so the tile, not the pixel, is the unit of the
//! likelihood: the effective n is the number of tile × channel observations. A tile's falloff
//! and radius enter through the P-weighted mean, variance and covariance of ln cos⁴θ and ρ² over
//! its pixels (a second-order expansion of the tile mean), and the flare term as `b / mean(P_c)`
//! (exact for an additive term).
//!
//! **Loss.** Huber's M-estimator (c = 1.345, scale = 1.4826 · MAD of the residuals, refreshed
//! every iteration) minimised by iteratively reweighted Levenberg–Marquardt (Huber 1981,
//! *Robust Statistics*, §7.8). Standard errors: `s² (JᵀWJ)⁻¹` with `s² = Σ w r² / (Σ w − p)`.
//!
//! **Selection.** Robust AIC of Ronchetti (1985, *Statist. Probab. Lett.* 3, 21–23):
//! `AIC = 2 Σ ρ_H(r_i / σ̂) + 2p`, with σ̂ the residual scale of the largest model so that
//! every model is judged on the same scale; the BIC uses `p ln n` (Machado 1993). Residuals of
//! neighbouring tiles are still correlated, so the loss is divided by the design effect deff
//! ([`design_effect`], from the largest model's residual correlations) and n_eff = n / deff
//! replaces n; standard errors are inflated by √deff. A candidate whose extra terms change the
//! prediction by less than [`MIN_TERM_EFFECT`] (1 %) everywhere is not eligible: it is the
//! simpler model within what the comparison resolves. The model picked is the BIC's (large n:
//! the AIC tends to keep spurious terms); both are reported.
//!
//! **Identifiability** (issue #24). A model whose terms the frame cannot tell apart — a flat
//! prediction makes `flare` (b / mean P) a second scale; a constant ρ² over the usable pixels
//! does the same to `radial` — has a singular or ill-conditioned normal matrix JᵀWJ: its
//! estimates trade off along a direction the data do not constrain, and its standard errors are
//! not defined (NaN from a failed inversion) or meaningless. [`identifiability`] measures the
//! condition number of JᵀWJ with its columns scaled to unit diagonal (Belsley, Kuh & Welsch 1980,
//! *Regression Diagnostics*, ch. 3: the scaled, uncentred design) at the fit's optimum; a model
//! that is rank-deficient, exceeds [`MAX_CONDITION`], or has a standard error that cannot be
//! computed is **not identifiable**: it is excluded from selection (so the BIC falls back to the
//! best identifiable model), the common scale σ̂ and design effect come from the largest
//! identifiable model, and the explanation names the terms that could not be separated and why.

use ndarray::{ArrayView2, ArrayView3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Huber's tuning constant (95 % efficiency at the normal).
pub const HUBER_C: f64 = 1.345;

/// A term of the explanatory model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Term {
    /// Constant scale a (M0).
    Scale,
    /// cos⁴θ off-axis falloff, exponent γ.
    Cos4,
    /// Additive flare b (saturation units).
    Flare,
    /// Radial ND flat-field ×(1 + k ρ²).
    Radial,
    /// Per-channel scale g_R, g_B relative to green.
    Channel,
}

impl Term {
    /// All terms in the order of the nested chain M0 … M4.
    pub const ALL: [Term; 5] = [Term::Scale, Term::Cos4, Term::Flare, Term::Radial, Term::Channel];

    /// Name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Term::Scale => "scale",
            Term::Cos4 => "cos4",
            Term::Flare => "flare",
            Term::Radial => "radial",
            Term::Channel => "channel",
        }
    }

    /// Indices of this term's parameters in [`Fit::params`].
    fn params(self) -> &'static [usize] {
        match self {
            Term::Scale => &[P_LN_A],
            Term::Cos4 => &[P_GAMMA],
            Term::Flare => &[P_FLARE],
            Term::Radial => &[P_RADIAL],
            Term::Channel => &[P_LN_GR, P_LN_GB],
        }
    }
}

/// Parameter slots: ln a, γ, k (radial), b (flare), ln g_R, ln g_B.
pub const N_PARAMS: usize = 6;
const P_LN_A: usize = 0;
const P_GAMMA: usize = 1;
const P_RADIAL: usize = 2;
const P_FLARE: usize = 3;
const P_LN_GR: usize = 4;
const P_LN_GB: usize = 5;

/// A model: the set of its terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Model {
    /// Bit i set = `Term::ALL[i]` is in the model.
    pub mask: u8,
}

impl Model {
    /// The model with exactly `terms`.
    pub fn of(terms: &[Term]) -> Model {
        Model { mask: terms.iter().fold(0, |m, &t| m | 1 << t as u8) }
    }

    /// Whether `term` is in the model.
    pub fn has(self, term: Term) -> bool {
        self.mask & (1 << term as u8) != 0
    }

    /// Terms in chain order.
    pub fn terms(self) -> Vec<Term> {
        Term::ALL.iter().copied().filter(|&t| self.has(t)).collect()
    }

    /// Number of free parameters.
    pub fn n_params(self) -> usize {
        self.terms().iter().map(|t| t.params().len()).sum()
    }

    /// Name: `M0` plus the extra terms (`M0+flare`); M0 … M4 of the nested chain are named so.
    pub fn name(self) -> String {
        let chain = (0..=4).find(|&i| self.mask == (1u8 << (i + 1)) - 1);
        match chain {
            Some(i) => format!("M{i}"),
            None => {
                let mut s = if self.has(Term::Scale) { "M0".to_string() } else { "none".to_string() };
                for t in self.terms().into_iter().filter(|&t| t != Term::Scale) {
                    s.push('+');
                    s.push_str(t.name());
                }
                s
            }
        }
    }

    /// Every model with `scale`: the 16 subsets of the other four terms.
    pub fn candidates() -> Vec<Model> {
        (0u8..16).map(|extra| Model { mask: 1 | (extra << 1) }).collect()
    }

    /// The nested chain M0 … M4.
    pub fn chain() -> Vec<Model> {
        (0..5).map(|i| Model { mask: (1u8 << (i + 1)) - 1 }).collect()
    }

    fn free(self) -> Vec<usize> {
        self.terms().iter().flat_map(|t| t.params().iter().copied()).collect()
    }
}

/// One observation: a tile × channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TileObservation {
    /// ln(Σ raw_c / Σ P_c) over the tile's comparable pixels.
    pub y: f64,
    /// Channel (0 R, 1 G, 2 B).
    pub channel: usize,
    /// P-weighted mean of ln cos⁴θ.
    pub ln_cos4: f64,
    /// P-weighted mean of ρ².
    pub rho2: f64,
    /// P-weighted variance of ln cos⁴θ within the tile.
    pub var_ln_cos4: f64,
    /// P-weighted covariance of ln cos⁴θ and ρ² within the tile.
    pub cov_ln_cos4_rho2: f64,
    /// 1 / mean(P_c): the flare term's multiplier.
    pub inv_mean_pred: f64,
    /// Tile row and column (for the residuals' spatial correlation).
    pub tile: (usize, usize),
}

/// Errors of the model fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("only {have} usable tile observations (tiles of pixels unsaturated in both frames, every channel above the noise floor), need at least {need} to fit the explanatory models")]
    TooFewObservations { have: usize, need: usize },
    #[error("arrays differ in shape: {0}")]
    Shape(String),
    /// No candidate model is identifiable (not even the scale alone).
    #[error("no explanatory model is identifiable on this frame: {0}")]
    NotIdentifiable(String),
}

/// Minimum observations for the fit (the largest model has 6 parameters).
pub const MIN_OBSERVATIONS: usize = 24;

/// Builds tile × channel observations from per-pixel channel maps.
///
/// `pred`, `raw`: (h, w, 3), unclipped channel values in saturation units; `usable`: the
/// comparable pixels; `ln_cos4`: ln cos⁴θ per pixel (θ off the optical axis); `rho2`: squared
/// distance from the centre over the squared half diagonal. Tiles with fewer than half their
/// pixels usable are skipped.
pub fn tile_observations(
    pred: ArrayView3<'_, f64>,
    raw: ArrayView3<'_, f64>,
    usable: ArrayView2<'_, bool>,
    ln_cos4: ArrayView2<'_, f64>,
    rho2: ArrayView2<'_, f64>,
    tile: usize,
) -> Result<Vec<TileObservation>, ModelError> {
    let (h, w, c) = pred.dim();
    if raw.dim() != (h, w, c) || usable.dim() != (h, w) || ln_cos4.dim() != (h, w) || rho2.dim() != (h, w) || c != 3 {
        return Err(ModelError::Shape(format!("pred {:?}, raw {:?}, usable {:?}", pred.dim(), raw.dim(), usable.dim())));
    }
    let tile = tile.max(1);
    // Tile rows in parallel, concatenated in order: the same observations, in the same order,
    // as a serial scan.
    let band_rows: Vec<usize> = (0..h).step_by(tile).collect();
    let bands: Vec<Vec<TileObservation>> = band_rows.into_par_iter().map(|ty| {
        let mut out = Vec::new();
        for tx in (0..w).step_by(tile) {
            let mut n = 0usize;
            let mut sums = [[0.0f64; 7]; 3]; // Σraw, ΣP, ΣP l, ΣP ρ², ΣP l², ΣP l ρ²
            for y in ty..(ty + tile).min(h) {
                for x in tx..(tx + tile).min(w) {
                    if !usable[(y, x)] || !ln_cos4[(y, x)].is_finite() {
                        continue;
                    }
                    n += 1;
                    for (ch, s) in sums.iter_mut().enumerate() {
                        let p = pred[(y, x, ch)];
                        s[0] += raw[(y, x, ch)];
                        s[1] += p;
                        s[2] += p * ln_cos4[(y, x)];
                        s[3] += p * rho2[(y, x)];
                        s[4] += p * ln_cos4[(y, x)] * ln_cos4[(y, x)];
                        s[5] += p * ln_cos4[(y, x)] * rho2[(y, x)];
                    }
                }
            }
            let full = (tile.min(h - ty)) * (tile.min(w - tx));
            if n == 0 || 2 * n < full {
                continue;
            }
            for (ch, s) in sums.iter().enumerate() {
                if s[0] > 0.0 && s[1] > 0.0 {
                    let (l, r) = (s[2] / s[1], s[3] / s[1]);
                    out.push(TileObservation {
                        y: (s[0] / s[1]).ln(),
                        channel: ch,
                        ln_cos4: l,
                        rho2: r,
                        var_ln_cos4: (s[4] / s[1] - l * l).max(0.0),
                        cov_ln_cos4_rho2: s[5] / s[1] - l * r,
                        inv_mean_pred: n as f64 / s[1],
                        tile: (ty / tile, tx / tile),
                    });
                }
            }
        }
        out
    }).collect();
    Ok(bands.into_iter().flatten().collect())
}

/// The model's raw-to-prediction factor `raw_c / P_c` at a point (ln cos⁴θ, ρ², 1/P_c).
pub fn model_factor(params: &[f64; N_PARAMS], channel: usize, ln_cos4: f64, rho2: f64, inv_pred: f64) -> f64 {
    let g = match channel {
        0 => params[P_LN_GR],
        2 => params[P_LN_GB],
        _ => 0.0,
    };
    (params[P_LN_A] + g + params[P_GAMMA] * ln_cos4).exp() * (1.0 + params[P_RADIAL] * rho2) + params[P_FLARE] * inv_pred
}

/// The model's ln(raw/pred) and its gradient for one observation. The tile's mean of
/// `e^{γ l}(1 + k ρ²)` (P-weighted) is expanded to second order in the within-tile spread of
/// l = ln cos⁴θ: `e^{γ l̄} [(1 + k ρ̄²)(1 + γ² V/2) + k γ C]`, V = var l, C = cov(l, ρ²).
fn predict(params: &[f64; N_PARAMS], o: &TileObservation) -> (f64, [f64; N_PARAMS]) {
    let g = match o.channel {
        0 => params[P_LN_GR],
        2 => params[P_LN_GB],
        _ => 0.0,
    };
    let (gamma, k) = (params[P_GAMMA], params[P_RADIAL]);
    let (v, c) = (o.var_ln_cos4, o.cov_ln_cos4_rho2);
    let e = (params[P_LN_A] + g + gamma * o.ln_cos4).exp();
    let spread = 1.0 + 0.5 * gamma * gamma * v;
    let q = (1.0 + k * o.rho2) * spread + k * gamma * c;
    let mult = e * q;
    let z = mult + params[P_FLARE] * o.inv_mean_pred;
    let mut grad = [0.0; N_PARAMS];
    if !(z > 0.0) {
        return (f64::NAN, grad);
    }
    grad[P_LN_A] = mult / z;
    grad[P_GAMMA] = e * (o.ln_cos4 * q + (1.0 + k * o.rho2) * gamma * v + k * c) / z;
    grad[P_RADIAL] = e * (o.rho2 * spread + gamma * c) / z;
    grad[P_FLARE] = o.inv_mean_pred / z;
    match o.channel {
        0 => grad[P_LN_GR] = mult / z,
        2 => grad[P_LN_GB] = mult / z,
        _ => {}
    }
    (z.ln(), grad)
}

/// Huber's ρ.
pub fn huber_rho(u: f64) -> f64 {
    let a = u.abs();
    if a <= HUBER_C {
        0.5 * u * u
    } else {
        HUBER_C * a - 0.5 * HUBER_C * HUBER_C
    }
}

fn huber_weight(u: f64) -> f64 {
    let a = u.abs();
    if a <= HUBER_C {
        1.0
    } else {
        HUBER_C / a
    }
}

/// 1.4826 · median |r| (residuals of a fit are centred by the scale term); floored so a
/// noise-free fit does not divide by zero.
pub fn mad_scale(r: &[f64]) -> f64 {
    let mut a: Vec<f64> = r.iter().map(|v| v.abs()).filter(|v| v.is_finite()).collect();
    if a.is_empty() {
        return 1e-12;
    }
    let n = a.len();
    let (_, &mut upper, _) = a.select_nth_unstable_by(n / 2, |x, y| x.total_cmp(y));
    let m = if n % 2 == 1 {
        upper
    } else {
        let lower = a[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    };
    (1.4826 * m).max(1e-12)
}

/// Design effect of correlated residuals: the factor by which they carry less information
/// than as many independent observations. From the lag-one correlations of the residuals
/// between horizontally (ρx) and vertically (ρy) adjacent tiles of the same channel and between
/// the channels of one tile (ρc), each clamped to [0, 0.95]:
/// `deff = (1+ρx)/(1−ρx) · (1+ρy)/(1−ρy) · (1+2ρc)` (separable AR(1) field, Bayley & Hammersley
/// 1946 effective n; equicorrelated channels), capped so that n/deff ≥ 2 p.
pub fn design_effect(obs: &[TileObservation], residuals: &[f64], n_params: usize) -> f64 {
    let rows = obs.iter().map(|o| o.tile.0 + 1).max().unwrap_or(0);
    let cols = obs.iter().map(|o| o.tile.1 + 1).max().unwrap_or(0);
    let mut grid = vec![f64::NAN; rows * cols * 3];
    let at = |y: usize, x: usize, c: usize| (y * cols + x) * 3 + c;
    let (mut ss, mut n) = (0.0, 0usize);
    for (o, &r) in obs.iter().zip(residuals) {
        if r.is_finite() {
            grid[at(o.tile.0, o.tile.1, o.channel)] = r;
            ss += r * r;
            n += 1;
        }
    }
    let var = ss / n.max(1) as f64;
    if !(var > 0.0) {
        return 1.0;
    }
    // Mean lag product over the pairs present, over the variance, clamped to [0, 0.95].
    let lag = |dy: usize, dx: usize, dc: usize| -> f64 {
        let (mut s, mut k) = (0.0, 0usize);
        for y in 0..rows.saturating_sub(dy) {
            for x in 0..cols.saturating_sub(dx) {
                for c in 0..3 {
                    let (a, b) = (grid[at(y, x, c)], grid[at(y + dy, x + dx, (c + dc) % 3)]);
                    if a.is_finite() && b.is_finite() {
                        s += a * b;
                        k += 1;
                    }
                }
            }
        }
        if k == 0 {
            0.0
        } else {
            (s / k as f64 / var).clamp(0.0, 0.95)
        }
    };
    let (rx, ry, rc) = (lag(0, 1, 0), lag(1, 0, 0), lag(0, 0, 1));
    let deff = (1.0 + rx) / (1.0 - rx) * (1.0 + ry) / (1.0 - ry) * (1.0 + 2.0 * rc);
    let cap = (obs.len() as f64 / (2.0 * n_params.max(1) as f64)).max(1.0);
    deff.clamp(1.0, cap)
}

/// The largest relative change of the prediction a term of `fit` makes over the frame's
/// observations (for the relevance rule of [`select_model`]).
pub fn term_effect(fit: &Fit, obs: &[TileObservation], term: Term) -> f64 {
    let p = &fit.params;
    let max = |f: &dyn Fn(&TileObservation) -> f64| obs.iter().map(|o| f(o).abs()).filter(|v| v.is_finite()).fold(0.0, f64::max);
    match term {
        Term::Scale => p[P_LN_A].abs(),
        Term::Cos4 => max(&|o| p[P_GAMMA] * o.ln_cos4),
        Term::Flare => max(&|o| (1.0 + p[P_FLARE] * o.inv_mean_pred * (-p[P_LN_A]).exp()).ln()),
        Term::Radial => max(&|o| (1.0 + p[P_RADIAL] * o.rho2).ln()),
        Term::Channel => p[P_LN_GR].abs().max(p[P_LN_GB].abs()),
    }
}

/// A term must change the prediction by at least this much (relative) somewhere in the frame
/// to count: smaller terms are below what the comparison resolves in practice (the demosaic's
/// site offsets and the view's resampling make per-mille structure) and the simpler model is
/// kept.
pub const MIN_TERM_EFFECT: f64 = 0.01;

/// One fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The model.
    pub model: Model,
    /// Parameters (absent terms at their absent value).
    pub params: [f64; N_PARAMS],
    /// Standard errors (None for absent terms, and for every term when the normal matrix
    /// cannot be inverted or the residual scale is not finite).
    pub se: [Option<f64>; N_PARAMS],
    /// Condition number of the scaled normal matrix at the optimum ([`identifiability`]); None
    /// when it is rank-deficient (or the model has no free parameter).
    pub condition: Option<f64>,
    /// Why the model is not identifiable on this frame (None: it is).
    pub not_identifiable: Option<NotIdentifiable>,
    /// Residuals y − ŷ per observation.
    pub residuals: Vec<f64>,
    /// The fit's own Huber scale.
    pub scale: f64,
    /// Design effect of its residuals ([`design_effect`]); the SEs include √deff.
    pub design_effect: f64,
    /// Whether the iteration converged.
    pub converged: bool,
    /// Levenberg–Marquardt iterations used.
    pub iterations: usize,
}

impl Fit {
    /// Robust loss `2 Σ ρ_H(r / σ)` on a common scale σ.
    pub fn loss(&self, sigma: f64) -> f64 {
        2.0 * self.residuals.iter().map(|&r| huber_rho(r / sigma)).sum::<f64>()
    }
}

/// Fits `model` to `obs` by iteratively reweighted Levenberg–Marquardt on the Huber loss.
pub fn fit_model(obs: &[TileObservation], model: Model) -> Fit {
    fit_model_from(obs, model, None)
}

/// [`fit_model`] started from `start` (absent terms are reset to their absent values), e.g. the
/// same model's fit to the frame under another calibration.
pub fn fit_model_from(obs: &[TileObservation], model: Model, start: Option<[f64; N_PARAMS]>) -> Fit {
    let free = model.free();
    let mut params = [0.0; N_PARAMS];
    match start {
        Some(p) => {
            for &i in &free {
                params[i] = p[i];
            }
        }
        None if model.has(Term::Scale) => {
            let ys: Vec<f64> = obs.iter().map(|o| o.y).collect();
            params[P_LN_A] = median(&ys);
        }
        None => {}
    }
    // Residuals and the model's gradients in one pass (each `predict` costs an exp and a ln).
    let evaluate = |p: &[f64; N_PARAMS]| -> (Vec<f64>, Vec<[f64; N_PARAMS]>) {
        obs.iter()
            .map(|o| {
                let (yhat, g) = predict(p, o);
                (o.y - yhat, g)
            })
            .unzip()
    };
    let objective = |r: &[f64], s: f64| -> f64 { r.iter().map(|&v| if v.is_finite() { huber_rho(v / s) } else { f64::INFINITY }).sum() };
    let (mut r, mut grads) = evaluate(&params);
    let mut lambda = 1e-3;
    let mut converged = free.is_empty();
    let mut iterations = 0;
    for _ in 0..200 {
        if free.is_empty() {
            break;
        }
        iterations += 1;
        let s = mad_scale(&r);
        let current = objective(&r, s);
        let (jtj, jtr) = normal_equations(&grads, &r, s, &free);
        let mut improved = false;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for i in 0..free.len() {
                a[i][i] += lambda * jtj[i][i].max(1e-12);
            }
            let Some(step) = solve(&a, &jtr) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = params;
            for (i, &p) in free.iter().enumerate() {
                trial[p] += step[i];
            }
            let (rt, gt) = evaluate(&trial);
            let candidate = objective(&rt, s);
            if candidate <= current {
                let change = step.iter().map(|v| v.abs()).fold(0.0, f64::max);
                params = trial;
                r = rt;
                grads = gt;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                // Converged when the step is negligible or the loss stopped falling.
                if change < 1e-9 || current - candidate <= 1e-12 * current {
                    converged = true;
                }
                break;
            }
            lambda *= 4.0;
        }
        if !improved || converged {
            converged = true;
            break;
        }
    }
    let scale = mad_scale(&r);
    let deff = design_effect(obs, &r, free.len());
    let mut se = [None; N_PARAMS];
    let (mut condition, mut not_identifiable) = (None, None);
    if !free.is_empty() {
        let (jtj, _) = normal_equations(&grads, &r, scale, &free);
        // Residuals are finite here unless a step left the model's domain (z ≤ 0), which the
        // objective refuses; the weighted sum skips non-finite ones as the normal matrix does.
        let (mut sw, mut swr2) = (0.0, 0.0);
        for &v in r.iter().filter(|v| v.is_finite()) {
            let w = huber_weight(v / scale);
            sw += w;
            swr2 += w * v * v;
        }
        let s2 = swr2 / (sw - free.len() as f64).max(1.0);
        let (cond, problem) = identifiability(&jtj, &free, obs);
        condition = cond;
        not_identifiable = problem;
        let outside = r.iter().filter(|v| !v.is_finite()).count();
        if not_identifiable.is_none() && outside > 0 {
            not_identifiable = Some(NotIdentifiable::singular(model, &format!("the fit predicts no positive signal on {outside} of {} tile observations (its loss is not finite)", r.len())));
        }
        if not_identifiable.is_none() {
            match invert(&jtj) {
                Some(inv) => {
                    for (i, &p) in free.iter().enumerate() {
                        let v = (s2 * inv[i][i]).max(0.0).sqrt() * deff.sqrt();
                        se[p] = v.is_finite().then_some(v);
                    }
                }
                None => not_identifiable = Some(NotIdentifiable::singular(model, "the normal matrix could not be inverted")),
            }
            if not_identifiable.is_none() {
                if let Some(&p) = free.iter().find(|&&p| se[p].is_none()) {
                    not_identifiable = Some(NotIdentifiable::singular(model, &format!("the standard error of {} is not finite (residual scale {s2:e})", PARAM_NAMES[p])));
                }
            }
        }
    }
    Fit { model, params, se, condition, not_identifiable, residuals: r, scale, design_effect: deff, converged, iterations }
}

/// Largest condition number of the scaled normal matrix (unit diagonal) for which a model is
/// identifiable: 10⁶, i.e. a condition index (Belsley, Kuh & Welsch 1980) of 10³ of the scaled
/// design. At κ = 10⁶ some combination of the model's terms, each scaled to the same size,
/// changes the prediction of every tile by at most 10⁻³ of what each term does alone: the
/// same order as the model's own tile approximation (the second-order expansion of the tile
/// mean, the P-weighted centroid), so the data cannot tell that combination from zero and the
/// estimates along it are set by the approximation, not the frame. Belsley et al. call
/// condition indices of 30–100 strong dependencies; the bound is looser because those terms
/// are still estimated with finite (if inflated) standard errors that the √deff-inflated SEs
/// report honestly, whereas beyond 10³ the two terms are one. The models of the bundled dataset
/// (every candidate, all frames) stay below it (measured κ in docs/validation/geometry_faults.md).
pub const MAX_CONDITION: f64 = 1e6;

/// Below this ratio of the smallest to the largest eigenvalue (relative to f64 rounding of the
/// normal matrix's entries) the scaled normal matrix is numerically singular: rank-deficient.
const RANK_TOLERANCE: f64 = 1e-13;

/// A term counts as involved in a near-dependence when its share of the weak direction (the
/// squared component of the unit eigenvector) is at least this.
const INVOLVED_SHARE: f64 = 0.05;

/// Names of the parameter slots, for messages.
const PARAM_NAMES: [&str; N_PARAMS] = ["scale", "cos4", "radial", "flare", "channel (gain_r)", "channel (gain_b)"];

/// Why a model is not identifiable on a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct NotIdentifiable {
    /// Terms that could not be separated (from the weak directions of the normal matrix).
    pub terms: Vec<Term>,
    /// Condition number of the scaled normal matrix (None: rank-deficient).
    pub condition: Option<f64>,
    /// The explanation in words: which terms, why, and the bound.
    pub reason: String,
}

impl NotIdentifiable {
    fn singular(model: Model, why: &str) -> Self {
        NotIdentifiable { terms: model.terms(), condition: None, reason: why.to_string() }
    }
}

/// Condition number of the scaled normal matrix `jtj` (over the `free` parameter slots) and,
/// when the model is not identifiable (rank-deficient, or κ > [`MAX_CONDITION`]), which terms
/// could not be separated and why. `jtj` is scaled to unit diagonal (D^{-1/2} JᵀWJ D^{-1/2},
/// Belsley et al. 1980 §3.3) so that the terms' units do not matter; its eigenvalues come from
/// cyclic Jacobi rotations ([`symmetric_eigen`]); the weak directions are the eigenvectors
/// with λ < λ_max / [`MAX_CONDITION`], and the terms with a share of at least
/// [`INVOLVED_SHARE`] in one of them are named, each with the spread of its covariate over the
/// tile observations (`obs`), which is why it could not be separated.
pub fn identifiability(jtj: &[Vec<f64>], free: &[usize], obs: &[TileObservation]) -> (Option<f64>, Option<NotIdentifiable>) {
    let k = free.len();
    let max_diag = (0..k).map(|i| jtj[i][i]).fold(0.0f64, f64::max);
    if !(max_diag > 0.0) || !max_diag.is_finite() {
        let terms = slots_to_terms(free);
        return (None, Some(NotIdentifiable { reason: format!("{} have no effect on any usable tile observation", term_list(&terms)), terms, condition: None }));
    }
    // A term whose column is zero (no effect anywhere) is rank-deficient on its own. The test
    // is absolute: the diagonals carry each term's own units (a flare column can be 10⁶ × the
    // scale's), so a small diagonal beside a large one says nothing; the scaled eigenvalues
    // below judge near-dependence without units.
    let dead: Vec<usize> = (0..k).filter(|&i| !(jtj[i][i] > 0.0 && jtj[i][i].is_finite())).collect();
    if !dead.is_empty() {
        let terms = slots_to_terms(&dead.iter().map(|&i| free[i]).collect::<Vec<_>>());
        let why: Vec<String> = terms.iter().map(|&t| covariate_spread(t, obs)).collect();
        return (None, Some(NotIdentifiable { reason: format!("{} {} no effect on the usable tile observations ({})", term_list(&terms), if terms.len() == 1 { "has" } else { "have" }, why.join("; ")), terms, condition: None }));
    }
    let d: Vec<f64> = (0..k).map(|i| jtj[i][i].sqrt()).collect();
    let scaled: Vec<Vec<f64>> = (0..k).map(|i| (0..k).map(|j| jtj[i][j] / (d[i] * d[j])).collect()).collect();
    let (values, vectors) = symmetric_eigen(&scaled);
    let lmax = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lmin = values.iter().copied().fold(f64::INFINITY, f64::min);
    let singular = !(lmin > RANK_TOLERANCE * lmax);
    let condition = (!singular).then(|| lmax / lmin);
    if condition.is_some_and(|c| c <= MAX_CONDITION) {
        return (condition, None);
    }
    // Weak directions and the terms in them.
    let mut share = vec![0.0f64; k];
    for (j, &l) in values.iter().enumerate() {
        if !(l * MAX_CONDITION >= lmax) {
            for i in 0..k {
                share[i] = share[i].max(vectors[i][j] * vectors[i][j]);
            }
        }
    }
    let involved: Vec<usize> = (0..k).filter(|&i| share[i] >= INVOLVED_SHARE).map(|i| free[i]).collect();
    let terms = slots_to_terms(&involved);
    let how = match condition {
        Some(c) => format!("condition number {c:.2e} of the scaled normal matrix exceeds the bound {MAX_CONDITION:.0e}"),
        None => "the scaled normal matrix is singular (rank-deficient)".to_string(),
    };
    let why: Vec<String> = terms.iter().filter(|&&t| t != Term::Scale).map(|&t| covariate_spread(t, obs)).collect();
    let reason = format!(
        "{} indistinguishable on this frame: over the {} usable tile observations their effects are proportional ({how}){}",
        term_list(&terms),
        obs.len(),
        if why.is_empty() { String::new() } else { format!("; {}", why.join("; ")) }
    );
    (condition, Some(NotIdentifiable { terms, condition, reason }))
}

/// The terms of parameter slots, in chain order, each once.
fn slots_to_terms(slots: &[usize]) -> Vec<Term> {
    Term::ALL.iter().copied().filter(|t| t.params().iter().any(|p| slots.contains(p))).collect()
}

/// `flare and radial` / `flare, radial and scale`.
fn term_list(terms: &[Term]) -> String {
    let names: Vec<&str> = terms.iter().map(|t| t.name()).collect();
    match names.as_slice() {
        [] => "no term".to_string(),
        [one] => one.to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// How a term's covariate varies over the tile observations (why it acts like another term).
fn covariate_spread(term: Term, obs: &[TileObservation]) -> String {
    let range = |f: &dyn Fn(&TileObservation) -> f64| {
        obs.iter().map(f).filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    match term {
        Term::Scale => "the scale multiplies every observation alike".to_string(),
        Term::Cos4 => {
            let (lo, hi) = range(&|o| o.ln_cos4);
            format!("ln cos⁴θ spans only {lo:.4}…{hi:.4} over them, so the cos4 falloff acts like a scale or a radial term")
        }
        Term::Flare => {
            let (lo, hi) = range(&|o| o.inv_mean_pred);
            format!("1/mean(P) spans only {lo:.4e}…{hi:.4e} (×{:.4}) over them: the prediction is nearly uniform, so an additive flare acts like a scale", hi / lo)
        }
        Term::Radial => {
            let (lo, hi) = range(&|o| o.rho2);
            format!("ρ² spans only {lo:.4}…{hi:.4} over them, so the radial flat-field acts like a scale")
        }
        Term::Channel => {
            let present: Vec<&str> = ["R", "G", "B"].into_iter().enumerate().filter(|(c, _)| obs.iter().any(|o| o.channel == *c)).map(|(_, n)| n).collect();
            format!("channels observed: {}", if present.is_empty() { "none".to_string() } else { present.join(", ") })
        }
    }
}

/// Eigenvalues and eigenvectors (columns) of a small symmetric matrix by cyclic Jacobi
/// rotations (Golub & Van Loan 2013, *Matrix Computations* 4th ed., §8.5.2), to rounding.
pub fn symmetric_eigen(a: &[Vec<f64>]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut v: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
    let norm: f64 = m.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..100 {
        let off: f64 = (0..n).flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j))).map(|(i, j)| m[i][j] * m[i][j]).sum::<f64>().sqrt();
        if !(off > 1e-15 * norm) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if m[p][q] == 0.0 {
                    continue;
                }
                // Rotation that zeroes m[p][q] (Golub & Van Loan Algorithm 8.5.1).
                let tau = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (mkp, mkq) = (m[k][p], m[k][q]);
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let (mpk, mqk) = (m[p][k], m[q][k]);
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    ((0..n).map(|i| m[i][i]).collect(), v)
}

fn normal_equations(grads: &[[f64; N_PARAMS]], r: &[f64], s: f64, free: &[usize]) -> (Vec<Vec<f64>>, Vec<f64>) {
    let k = free.len();
    let mut jtj = vec![vec![0.0; k]; k];
    let mut jtr = vec![0.0; k];
    let mut g = [0.0; N_PARAMS];
    for (gi, &ri) in grads.iter().zip(r) {
        if !ri.is_finite() {
            continue;
        }
        let w = huber_weight(ri / s);
        for (i, &p) in free.iter().enumerate() {
            g[i] = gi[p];
        }
        for i in 0..k {
            jtr[i] += w * g[i] * ri;
            for j in 0..=i {
                jtj[i][j] += w * g[i] * g[j];
            }
        }
    }
    for i in 0..k {
        for j in 0..i {
            jtj[j][i] = jtj[i][j];
        }
    }
    (jtj, jtr)
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting; None when singular.
fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut m: Vec<Vec<f64>> = a.iter().zip(b).map(|(row, &bi)| row.iter().copied().chain(std::iter::once(bi)).collect()).collect();
    let norm = a.iter().flatten().fold(0.0f64, |acc, v| acc.max(v.abs()));
    for col in 0..n {
        let piv = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if !(m[piv][col].abs() > 1e-14 * norm.max(1e-300)) {
            return None;
        }
        m.swap(col, piv);
        for row in 0..n {
            if row != col {
                let f = m[row][col] / m[col][col];
                for c in col..=n {
                    m[row][c] -= f * m[col][c];
                }
            }
        }
    }
    Some((0..n).map(|i| m[i][n] / m[i][i]).collect())
}

fn invert(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let mut cols = Vec::with_capacity(n);
    for j in 0..n {
        let e: Vec<f64> = (0..n).map(|i| if i == j { 1.0 } else { 0.0 }).collect();
        cols.push(solve(a, &e)?);
    }
    Some((0..n).map(|i| (0..n).map(|j| cols[j][i]).collect()).collect())
}

fn median(v: &[f64]) -> f64 {
    let mut a: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if a.is_empty() {
        return 0.0;
    }
    a.sort_by(|x, y| x.total_cmp(y));
    let n = a.len();
    if n % 2 == 1 {
        a[n / 2]
    } else {
        0.5 * (a[n / 2 - 1] + a[n / 2])
    }
}

/// A term's estimate in the selected model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TermEstimate {
    /// Term name.
    pub term: String,
    /// Parameter name (`pred_over_raw`, `cos4_exponent`, `flare`, `radial_k`, `gain_r`, `gain_b`).
    pub parameter: String,
    /// Estimate.
    #[serde(with = "crate::util::float_json::number")]
    pub estimate: f64,
    /// Standard error.
    #[serde(with = "crate::util::float_json::number")]
    pub se: f64,
    /// Unique share: the part of the discrepancy (2 Σ ρ_H of ln(raw/pred) against perfect
    /// agreement) that dropping this term from the selected model (and refitting) gives back.
    /// Correlated terms share the rest, so the shares need not add up to the model's total.
    #[serde(with = "crate::util::float_json::number")]
    pub explained: f64,
}

/// AIC and BIC of one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub model: String,
    pub n_params: usize,
    #[serde(with = "crate::util::float_json::number")]
    pub aic: f64,
    #[serde(with = "crate::util::float_json::number")]
    pub bic: f64,
}

/// The outcome of model selection for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Every candidate's fit.
    pub fits: Vec<Fit>,
    /// Index of the BIC's pick (the selected model).
    pub bic_pick: usize,
    /// Index of the AIC's pick.
    pub aic_pick: usize,
    /// AIC and BIC per candidate (same order as `fits`).
    pub aic: Vec<f64>,
    pub bic: Vec<f64>,
    /// Common residual scale σ̂ (from the largest model).
    pub sigma: f64,
    /// Number of observations.
    pub n: usize,
    /// Design effect of the largest model's residuals; n / deff is the effective n.
    pub design_effect: f64,
    /// The selected model's term estimates.
    pub terms: Vec<TermEstimate>,
    /// Discrepancy before any model: 2 Σ ρ_H(y/σ̂).
    pub discrepancy: f64,
}

impl Selection {
    /// Share of the discrepancy the selected model explains: 1 − loss / discrepancy.
    pub fn explained(&self) -> f64 {
        if self.discrepancy > 0.0 {
            (1.0 - self.selected().loss(self.sigma) / self.discrepancy).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

impl Selection {
    /// pred/raw (= 1/a) of the scale-only model M0 and its SE (delta method), whichever model
    /// was selected: the frame's overall scale over unsaturated pixels, which the verdict
    /// compares with the clipped ratio ([`crate::compare::unclipped`]).
    pub fn m0_pred_over_raw(&self) -> Option<(f64, f64)> {
        let fit = self.fits.iter().find(|f| f.model == Model::of(&[Term::Scale]))?;
        let v = (-fit.params[P_LN_A]).exp();
        let se = v * fit.se[P_LN_A]?;
        (v.is_finite() && se.is_finite()).then_some((v, se))
    }

    /// The candidates that are not identifiable on this frame, with why (see the module doc).
    pub fn not_identifiable(&self) -> impl Iterator<Item = (&Fit, &NotIdentifiable)> {
        self.fits.iter().filter_map(|f| f.not_identifiable.as_ref().map(|n| (f, n)))
    }

    /// The selected (BIC) fit.
    pub fn selected(&self) -> &Fit {
        &self.fits[self.bic_pick]
    }

    /// Candidates with their criteria.
    pub fn candidates(&self) -> Vec<Candidate> {
        self.fits
            .iter()
            .enumerate()
            .map(|(i, f)| Candidate { model: f.model.name(), n_params: f.model.n_params(), aic: self.aic[i], bic: self.bic[i] })
            .collect()
    }
}

/// Fits every candidate model to `obs` and selects by AIC and BIC (see the module doc).
pub fn select_model(obs: &[TileObservation]) -> Result<Selection, ModelError> {
    select_model_from(obs, None)
}

/// [`select_model`], each candidate started from `previous`'s fit of the same model with ln a
/// moved by `ln_shift`: the same frame under another calibration differs only by a constant
/// factor of the prediction (ln a → ln a − ln c), so the fits start at their optimum and
/// converge in an iteration or two. The result is the same optimum as a cold start.
pub fn select_model_from(obs: &[TileObservation], previous: Option<(&Selection, f64)>) -> Result<Selection, ModelError> {
    if obs.len() < MIN_OBSERVATIONS {
        return Err(ModelError::TooFewObservations { have: obs.len(), need: MIN_OBSERVATIONS });
    }
    let candidates = Model::candidates();
    // The candidates' fits are independent of each other: fitted in parallel, collected in
    // candidate order (each fit is the same serial computation, so the values do not depend
    // on the number of threads).
    let fits: Vec<Fit> = candidates
        .par_iter()
        .enumerate()
        .map(|(i, &m)| {
            let start = previous.and_then(|(p, shift)| p.fits.get(i).filter(|f| f.model == m).map(|f| {
                let mut q = f.params;
                q[P_LN_A] += shift;
                q
            }));
            fit_model_from(obs, m, start)
        })
        .collect();
    // The common scale and design effect come from the largest identifiable model: a
    // rank-deficient fit's residuals are those of a smaller model, an ill-conditioned one's are
    // set partly by its arbitrary direction. M0 (one parameter, never collinear with itself)
    // is identifiable on any frame with finite residuals; if not even it is, nothing is.
    let identifiable: Vec<bool> = fits.iter().map(|f| f.not_identifiable.is_none()).collect();
    let Some(full) = fits.iter().filter(|f| f.not_identifiable.is_none()).max_by_key(|f| f.model.n_params()) else {
        let why: Vec<String> = fits.iter().filter_map(|f| f.not_identifiable.as_ref().map(|n| format!("{}: {}", f.model.name(), n.reason))).take(1).collect();
        return Err(ModelError::NotIdentifiable(why.join("; ")));
    };
    let sigma = full.scale.max(1e-12);
    let deff = full.design_effect;
    let n = obs.len();
    let n_eff = n as f64 / deff;
    // Correlated residuals: the log-likelihood of n observations carries the information of
    // n/deff independent ones.
    let aic: Vec<f64> = fits.iter().map(|f| f.loss(sigma) / deff + 2.0 * f.model.n_params() as f64).collect();
    let bic: Vec<f64> = fits.iter().map(|f| f.loss(sigma) / deff + n_eff.ln() * f.model.n_params() as f64).collect();
    let relevant: Vec<bool> = fits.par_iter().map(|f| f.model.terms().iter().filter(|&&t| t != Term::Scale).all(|&t| term_effect(f, obs, t) >= MIN_TERM_EFFECT)).collect();
    let eligible: Vec<bool> = (0..fits.len()).map(|i| relevant[i] && identifiable[i] && aic[i].is_finite() && bic[i].is_finite()).collect();
    let argmin = |v: &[f64]| (0..v.len()).filter(|&i| eligible[i]).min_by(|&i, &j| v[i].total_cmp(&v[j]).then(i.cmp(&j)));
    let (Some(aic_pick), Some(bic_pick)) = (argmin(&aic), argmin(&bic)) else {
        return Err(ModelError::NotIdentifiable("no candidate has a finite AIC and BIC".into()));
    };
    let discrepancy = 2.0 * obs.iter().map(|o| huber_rho(o.y / sigma)).sum::<f64>();
    let selected = &fits[bic_pick];
    let selected_loss = selected.loss(sigma);
    let mut terms = Vec::new();
    // The selected model is identifiable, so each of its free parameters has a finite SE.
    let se = |i: usize| selected.se[i].ok_or_else(|| ModelError::NotIdentifiable(format!("{}: no standard error for {}", selected.model.name(), PARAM_NAMES[i])));
    for t in selected.model.terms() {
        let reduced = Model { mask: selected.model.mask & !(1 << t as u8) };
        // Models with `scale` are among the candidates already; only "without scale" is new.
        let reduced_loss = match fits.iter().find(|f| f.model == reduced) {
            Some(f) => f.loss(sigma),
            None => fit_model_from(obs, reduced, Some(selected.params)).loss(sigma),
        };
        let explained = if discrepancy > 0.0 && reduced_loss.is_finite() { ((reduced_loss - selected_loss) / discrepancy).max(0.0) } else { 0.0 };
        let p = &selected.params;
        match t {
            Term::Scale => {
                // pred/raw = 1/a; SE by the delta method.
                let v = (-p[P_LN_A]).exp();
                terms.push(TermEstimate { term: t.name().into(), parameter: "pred_over_raw".into(), estimate: v, se: v * se(P_LN_A)?, explained });
            }
            Term::Cos4 => terms.push(TermEstimate { term: t.name().into(), parameter: "cos4_exponent".into(), estimate: p[P_GAMMA], se: se(P_GAMMA)?, explained }),
            Term::Flare => terms.push(TermEstimate { term: t.name().into(), parameter: "flare".into(), estimate: p[P_FLARE], se: se(P_FLARE)?, explained }),
            Term::Radial => terms.push(TermEstimate { term: t.name().into(), parameter: "radial_k".into(), estimate: p[P_RADIAL], se: se(P_RADIAL)?, explained }),
            Term::Channel => {
                for (name, i) in [("gain_r", P_LN_GR), ("gain_b", P_LN_GB)] {
                    let v = p[i].exp();
                    terms.push(TermEstimate { term: t.name().into(), parameter: name.into(), estimate: v, se: v * se(i)?, explained });
                }
            }
        }
    }
    Ok(Selection { fits, bic_pick, aic_pick, aic, bic, sigma, n, design_effect: deff, terms, discrepancy })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, Array3};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// A 180×120 frame of a smooth scene (gradient × ripple) with per-pixel geometry of a
    /// 24 mm lens on a 36×24 mm sensor, and a raw frame made by the model with `truth` plus
    /// 0.5 % Gaussian noise per pixel and channel.
    fn frame(truth: [f64; N_PARAMS], seed: u64) -> Vec<TileObservation> {
        let (h, w) = (120usize, 180usize);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 0.005).unwrap();
        let px_mm = 36.0 / w as f64;
        let ln_cos4 = Array2::from_shape_fn((h, w), |(y, x)| {
            let (u, v) = ((x as f64 + 0.5 - w as f64 / 2.0) * px_mm, (y as f64 + 0.5 - h as f64 / 2.0) * px_mm);
            let t = (u.hypot(v) / 24.0).atan();
            4.0 * t.cos().ln()
        });
        let rho2 = Array2::from_shape_fn((h, w), |(y, x)| {
            ((x as f64 + 0.5 - w as f64 / 2.0).powi(2) + (y as f64 + 0.5 - h as f64 / 2.0).powi(2)) / ((w as f64 / 2.0).powi(2) + (h as f64 / 2.0).powi(2))
        });
        let pred = Array3::from_shape_fn((h, w, 3), |(y, x, c)| {
            let base = 0.15 + 0.5 * (1.0 - y as f64 / h as f64) + 0.1 * ((x as f64) / 9.0).sin();
            base * [0.9, 1.0, 1.1][c]
        });
        let raw = Array3::from_shape_fn((h, w, 3), |(y, x, c)| {
            let p = pred[(y, x, c)];
            let m = model_factor(&truth, c, ln_cos4[(y, x)], rho2[(y, x)], 1.0 / p);
            m * p * (1.0 + noise.sample(&mut rng))
        });
        let usable = Array2::from_elem((h, w), true);
        tile_observations(pred.view(), raw.view(), usable.view(), ln_cos4.view(), rho2.view(), 8).unwrap()
    }

    fn check(truth: [f64; N_PARAMS], expected: Model, seed: u64) -> Selection {
        let sel = select_model(&frame(truth, seed)).unwrap();
        let fit = sel.selected();
        assert_eq!(fit.model.name(), expected.name(), "BIC picked {} for truth {truth:?}; candidates {:?}", fit.model.name(), sel.candidates());
        for &p in &expected.free() {
            let z = (fit.params[p] - truth[p]) / fit.se[p].unwrap();
            // Recovery within 3 SE (the tile-centroid approximation adds a small bias on top
            // of the noise; the integration tests hold the dataset's cases to 2 SE).
            assert!(z.abs() < 3.0, "param {p}: {} ± {:?} vs truth {}", fit.params[p], fit.se[p], truth[p]);
        }
        sel
    }

    #[test]
    fn clean_frame_selects_m0_and_recovers_the_scale() {
        let mut t = [0.0; N_PARAMS];
        t[P_LN_A] = (1.0f64 / 1.14).ln();
        let sel = check(t, Model::of(&[Term::Scale]), 1);
        let s = &sel.terms[0];
        assert_eq!(s.parameter, "pred_over_raw");
        assert!((s.estimate - 1.14).abs() < 3.0 * s.se, "{s:?}");
        assert!(s.explained > 0.99, "a pure scale explains all: {s:?}");
    }

    #[test]
    fn each_single_fault_selects_exactly_its_term() {
        let cases: [(usize, f64, Term); 4] = [(P_GAMMA, 1.0, Term::Cos4), (P_FLARE, 0.02, Term::Flare), (P_RADIAL, 0.15, Term::Radial), (P_LN_GR, 0.05, Term::Channel)];
        for (i, (p, v, term)) in cases.into_iter().enumerate() {
            let mut t = [0.0; N_PARAMS];
            t[p] = v;
            if term == Term::Channel {
                t[P_LN_GB] = -0.04;
            }
            check(t, Model::of(&[Term::Scale, term]), 10 + i as u64);
        }
    }

    #[test]
    fn fits_converge_in_few_iterations() {
        let mut t = [0.0; N_PARAMS];
        t[P_FLARE] = 0.02;
        let sel = select_model(&frame(t, 5)).unwrap();
        let its: Vec<usize> = sel.fits.iter().map(|f| f.iterations).collect();
        eprintln!("iterations {its:?}");
        assert!(sel.fits.iter().all(|f| f.converged), "{its:?}");
    }

    #[test]
    fn a_warm_start_reaches_the_cold_optimum() {
        let mut t = [0.0; N_PARAMS];
        t[P_RADIAL] = 0.15;
        let obs = frame(t, 6);
        let cold = select_model(&obs).unwrap();
        // The same frame with the prediction 3 % brighter: y → y − ln 1.03.
        let shifted: Vec<TileObservation> = obs.iter().map(|o| TileObservation { y: o.y - 1.03f64.ln(), inv_mean_pred: o.inv_mean_pred / 1.03, ..*o }).collect();
        let warm = select_model_from(&shifted, Some((&cold, -1.03f64.ln()))).unwrap();
        let fresh = select_model(&shifted).unwrap();
        assert_eq!(warm.selected().model, fresh.selected().model);
        for (a, b) in warm.fits.iter().zip(&fresh.fits) {
            for p in 0..N_PARAMS {
                // Both stop within the convergence tolerance of the same optimum.
                assert!((a.params[p] - b.params[p]).abs() < 1e-6 * (1.0 + b.params[p].abs()), "{:?} vs {:?}", a.params, b.params);
            }
        }
        let its: usize = warm.fits.iter().map(|f| f.iterations).sum();
        let its_cold: usize = fresh.fits.iter().map(|f| f.iterations).sum();
        assert!(its * 2 < its_cold, "warm {its} vs cold {its_cold} iterations");
    }

    #[test]
    fn names_follow_the_nested_chain() {
        assert_eq!(Model::of(&[Term::Scale]).name(), "M0");
        assert_eq!(Model::of(&[Term::Scale, Term::Cos4, Term::Flare]).name(), "M2");
        assert_eq!(Model::of(&[Term::Scale, Term::Flare]).name(), "M0+flare");
        assert_eq!(Model::chain().last().unwrap().n_params(), 6);
        assert_eq!(Model::candidates().len(), 16);
    }

    #[test]
    fn robust_loss_ignores_a_few_outlier_tiles() {
        let mut t = [0.0; N_PARAMS];
        t[P_LN_A] = 0.1;
        let mut obs = frame(t, 3);
        for o in obs.iter_mut().step_by(37) {
            o.y += 1.0; // a few tiles with a foreign object
        }
        let sel = select_model(&obs).unwrap();
        let fit = sel.selected();
        assert!((fit.params[P_LN_A] - 0.1).abs() < 0.003, "{}", fit.params[P_LN_A]);
    }

    #[test]
    fn too_few_observations_is_an_error() {
        let o = TileObservation { y: 0.0, channel: 1, ln_cos4: 0.0, rho2: 0.0, var_ln_cos4: 0.0, cov_ln_cos4_rho2: 0.0, inv_mean_pred: 1.0, tile: (0, 0) };
        assert!(matches!(select_model(&vec![o; 5]), Err(ModelError::TooFewObservations { .. })));
    }

    /// A 180×120 frame like [`frame`] but with a prediction that is the same grey 0.4 in
    /// every channel and pixel (a uniform sky), raw = model(truth) × (1 + 0.5 % noise), and
    /// only the pixels where `usable` holds.
    fn flat_frame(truth: [f64; N_PARAMS], usable: impl Fn(usize, usize) -> bool, seed: u64) -> Vec<TileObservation> {
        let (h, w) = (120usize, 180usize);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 0.005).unwrap();
        let px_mm = 36.0 / w as f64;
        let ln_cos4 = Array2::from_shape_fn((h, w), |(y, x)| {
            let (u, v) = ((x as f64 + 0.5 - w as f64 / 2.0) * px_mm, (y as f64 + 0.5 - h as f64 / 2.0) * px_mm);
            4.0 * (u.hypot(v) / 24.0).atan().cos().ln()
        });
        let rho2 = Array2::from_shape_fn((h, w), |(y, x)| ((x as f64 + 0.5 - w as f64 / 2.0).powi(2) + (y as f64 + 0.5 - h as f64 / 2.0).powi(2)) / ((w as f64 / 2.0).powi(2) + (h as f64 / 2.0).powi(2)));
        let pred = Array3::from_elem((h, w, 3), 0.4);
        let raw = Array3::from_shape_fn((h, w, 3), |(y, x, c)| model_factor(&truth, c, ln_cos4[(y, x)], rho2[(y, x)], 1.0 / 0.4) * 0.4 * (1.0 + noise.sample(&mut rng)));
        let mask = Array2::from_shape_fn((h, w), |(y, x)| usable(y, x));
        tile_observations(pred.view(), raw.view(), mask.view(), ln_cos4.view(), rho2.view(), 8).unwrap()
    }

    fn excluded<'a>(sel: &'a Selection, model: Model) -> &'a NotIdentifiable {
        sel.fits.iter().find(|f| f.model == model).and_then(|f| f.not_identifiable.as_ref()).unwrap_or_else(|| panic!("{} should not be identifiable", model.name()))
    }

    #[test]
    fn a_flat_prediction_makes_flare_a_second_scale_so_models_with_flare_are_not_identifiable() {
        // A uniform grey prediction: the flare term b / mean(P) is the same for every tile, so
        // it is the scale again. The truth is a 10 % bias with a real flare of 0.02 — which on
        // this frame is indistinguishable from a further bias of 0.02 / 0.4 = 5 %.
        let mut t = [0.0; N_PARAMS];
        t[P_LN_A] = 0.1;
        t[P_FLARE] = 0.02;
        let sel = select_model(&flat_frame(t, |_, _| true, 21)).unwrap();
        for m in Model::candidates().into_iter().filter(|m| m.has(Term::Flare)) {
            let n = excluded(&sel, m);
            assert!(n.terms.contains(&Term::Flare) && n.terms.contains(&Term::Scale), "{}: {n:?}", m.name());
            assert!(n.reason.contains("indistinguishable") && n.reason.contains("nearly uniform"), "{}", n.reason);
        }
        let fit = sel.selected();
        assert!(!fit.model.has(Term::Flare), "selected {}", fit.model.name());
        assert!(fit.not_identifiable.is_none());
        // The scale absorbs the flare: a·(1 + b/(a·0.4)) = 1.1052·(1 + 0.0452) → ln ≈ 0.1442,
        // within 3 SE (noise 0.5 % per pixel over 810 observations).
        let ln_a_total = (t[P_LN_A].exp() + 0.02 / 0.4).ln();
        assert!((fit.params[P_LN_A] - ln_a_total).abs() < 3.0 * fit.se[P_LN_A].unwrap(), "{} vs {ln_a_total}", fit.params[P_LN_A]);
        // Every identifiable fit has a finite SE for each of its parameters, and the selected
        // model's terms carry them.
        for f in sel.fits.iter().filter(|f| f.not_identifiable.is_none()) {
            assert!(f.model.free().iter().all(|&p| f.se[p].is_some_and(f64::is_finite)), "{}: {:?}", f.model.name(), f.se);
        }
        assert!(sel.terms.iter().all(|t| t.se.is_finite() && t.se > 0.0), "{:?}", sel.terms);
        let ex = crate::explain::explanation(Ok(&sel), None);
        assert!(ex.not_identifiable.iter().any(|n| n.model == "M0+flare" && n.reason.contains("flare")), "{:?}", ex.not_identifiable);
        assert!(!serde_json::to_string(&ex.terms).unwrap().contains("null"));
    }

    #[test]
    fn a_constant_radius_makes_radial_a_second_scale() {
        // The textured frame with ρ² = 0.5 at every usable pixel (the frame's radial coordinate
        // constant over what is compared): (1 + k ρ²) is one number for the whole frame, the
        // scale again. Truth: a pure 5 % bias. Models with `radial` are not identifiable, the
        // others are, and the BIC picks M0 among them.
        let (h, w) = (120usize, 180usize);
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let noise = Normal::new(0.0, 0.005).unwrap();
        let ln_cos4 = Array2::from_shape_fn((h, w), |(y, x)| {
            let (u, v) = ((x as f64 + 0.5 - w as f64 / 2.0) * 0.2, (y as f64 + 0.5 - h as f64 / 2.0) * 0.2);
            4.0 * (u.hypot(v) / 24.0).atan().cos().ln()
        });
        let rho2 = Array2::from_elem((h, w), 0.5);
        let pred = Array3::from_shape_fn((h, w, 3), |(y, x, c)| (0.15 + 0.5 * (1.0 - y as f64 / h as f64) + 0.1 * (x as f64 / 9.0).sin()) * [0.9, 1.0, 1.1][c]);
        let raw = pred.mapv(|p| 1.05 * p * (1.0 + noise.sample(&mut rng)));
        let usable = Array2::from_elem((h, w), true);
        let obs = tile_observations(pred.view(), raw.view(), usable.view(), ln_cos4.view(), rho2.view(), 8).unwrap();
        let sel = select_model(&obs).unwrap();
        for m in Model::candidates() {
            let f = sel.fits.iter().find(|f| f.model == m).unwrap();
            assert_eq!(f.not_identifiable.is_some(), m.has(Term::Radial), "{}: {:?}", m.name(), f.not_identifiable);
        }
        let n = excluded(&sel, Model::of(&[Term::Scale, Term::Radial]));
        assert_eq!(n.terms, vec![Term::Scale, Term::Radial]);
        assert!(n.reason.contains("ρ² spans only 0.5000…0.5000"), "{}", n.reason);
        assert_eq!(sel.selected().model.name(), "M0");
        // ln 1.05 within 3 SE (0.5 % noise per pixel).
        assert!((sel.selected().params[P_LN_A] - 1.05f64.ln()).abs() < 3.0 * sel.selected().se[P_LN_A].unwrap());
    }

    #[test]
    fn the_textured_frames_models_are_all_identifiable() {
        // The smooth textured scene of the tests above identifies every candidate: the bound
        // does not exclude models a real frame can tell apart.
        let mut t = [0.0; N_PARAMS];
        t[P_RADIAL] = 0.15;
        let sel = select_model(&frame(t, 4)).unwrap();
        for f in &sel.fits {
            assert!(f.not_identifiable.is_none(), "{}: {:?}", f.model.name(), f.not_identifiable);
            eprintln!("{} κ = {:?}", f.model.name(), f.condition);
        }
    }

    #[test]
    fn jacobi_eigenvalues_match_the_analytic_ones() {
        // [[2, 1], [1, 2]]: eigenvalues 1 and 3, eigenvectors (1, ∓1)/√2.
        let (v, e) = symmetric_eigen(&[vec![2.0, 1.0], vec![1.0, 2.0]]);
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        assert!((sorted[0] - 1.0).abs() < 1e-14 && (sorted[1] - 3.0).abs() < 1e-14, "{v:?}");
        let i = if v[0] < v[1] { 0 } else { 1 };
        assert!((e[0][i].abs() - 0.5f64.sqrt()).abs() < 1e-14 && (e[0][i] + e[1][i]).abs() < 1e-14);
        // The 3×3 second-difference matrix tridiag(−1, 2, −1): 2 − 2 cos(kπ/4), k = 1, 2, 3.
        let a = vec![vec![2.0, -1.0, 0.0], vec![-1.0, 2.0, -1.0], vec![0.0, -1.0, 2.0]];
        let (mut v, _) = symmetric_eigen(&a);
        v.sort_by(f64::total_cmp);
        for (k, got) in v.iter().enumerate() {
            let want = 2.0 - 2.0 * ((k + 1) as f64 * std::f64::consts::PI / 4.0).cos();
            assert!((got - want).abs() < 1e-13, "{v:?}");
        }
    }

    #[test]
    fn collinear_columns_are_rank_deficient_and_named() {
        // Normal matrix of two identical columns (scale and flare on a flat frame), exactly.
        let jtj = vec![vec![4.0, 4.0], vec![4.0, 4.0]];
        let o = TileObservation { y: 0.0, channel: 1, ln_cos4: 0.0, rho2: 0.0, var_ln_cos4: 0.0, cov_ln_cos4_rho2: 0.0, inv_mean_pred: 2.5, tile: (0, 0) };
        let (cond, n) = identifiability(&jtj, &[P_LN_A, P_FLARE], &[o; 30]);
        let n = n.unwrap();
        assert_eq!((cond, n.condition), (None, None));
        assert_eq!(n.terms, vec![Term::Scale, Term::Flare]);
        assert!(n.reason.starts_with("scale and flare indistinguishable on this frame") && n.reason.contains("rank-deficient"), "{}", n.reason);
        // Correlation 1 − 1e-8 between the scaled columns: κ = (1 + r)/(1 − r) ≈ 2e8 > 1e6.
        let r = 1.0 - 1e-8;
        let (cond, n) = identifiability(&[vec![1.0, r], vec![r, 1.0]], &[P_LN_A, P_RADIAL], &[o; 30]);
        assert!((cond.unwrap() / ((1.0 + r) / (1.0 - r)) - 1.0).abs() < 1e-6, "{cond:?}");
        assert!(n.unwrap().reason.contains("exceeds the bound 1e6"));
        // Correlation 0.99: κ = 199, identifiable.
        let (cond, n) = identifiability(&[vec![1.0, 0.99], vec![0.99, 1.0]], &[P_LN_A, P_RADIAL], &[o; 30]);
        assert!(n.is_none() && (cond.unwrap() - 199.0).abs() < 1e-9, "{cond:?}");
    }
}
