//! Uncertainty budget of the clipped-luminance ratio: a seeded Monte Carlo over the stated
//! input uncertainties (JCGM 101:2008, *GUM Supplement 1*, propagation of distributions).
//!
//! Each input multiplies the prediction by a factor F (pred/raw = F when nothing else is
//! wrong); a frame's clipped ratio under F is `Σ min(F P_i, 1) / Σ min(P_i, 1)` (the raw frame
//! taken to equal the prediction up to F, so clipping is accounted for exactly), times the
//! statistical factor of the measurement. The inputs and their distributions:
//!
//! | input | when | distribution of F |
//! |---|---|---|
//! | `meter` | meter class stated | 1 + ε, ε ~ U(−b, b), b = DIN 5032-7 class bound (L 3 %, A 5 %, B 10 %, C 20 %) |
//! | `shutter` | EXIF time is a marked nominal value (1/125, 1/60, …) | t_EXIF / t, t ~ U between the nominal and the exact 2^(−n/3) s |
//! | `aperture` | EXIF f-number is a marked nominal value (5.6, 11, …) | (N / N_EXIF)², N ~ U between the nominal and √2^(n/3) |
//! | `lens_transmission` | T not given (ISO 12232 default 0.9) | 0.9 / T, T ~ U(0.85, 0.95) |
//! | `lens_vignetting` | f_v not given (default 0.98) | 0.98 / f_v, f_v ~ U(0.95, 1.0) |
//! | `lens_off_axis` | θ not given (default 10°) | cos⁴10° / cos⁴θ, θ ~ U(5°, 15°) |
//! | `white_level` | white level guessed | U(0.97, 1.03) |
//! | `hdri_clipping` | `clipped_hdri` raised; plateau carries share p of E_v | 1 + (m − 1) p, m ~ log-U(1, 10): the clipped source was up to 10× brighter |
//! | `statistical` | always | exp(N(0, s)), s from the frame's tile-bootstrap 95 % CI: ln(hi/lo) / 3.92 |
//!
//! The lens, white-level and clipping ranges are this module's assumptions (stated in the
//! docs); the meter, shutter and aperture ranges follow from the standard and the EXIF.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::compare::{Flag, FlagKind};
use crate::photometry::LensParameters;

/// Range of the true lens transmission when the ISO default is used.
pub const TRANSMISSION_RANGE: (f64, f64) = (0.85, 0.95);
/// Range of the true vignetting factor f_v when the default is used.
pub const VIGNETTING_RANGE: (f64, f64) = (0.95, 1.0);
/// Range of the true representative off-axis angle θ (degrees) when the default is used.
pub const OFF_AXIS_RANGE_DEG: (f64, f64) = (5.0, 15.0);
/// Relative error of a guessed white level.
pub const WHITE_LEVEL_BOUND: f64 = 0.03;
/// The clipped source of an HDRI plateau was at most this many times the plateau.
pub const CLIPPED_SOURCE_MAX: f64 = 10.0;

/// Marked shutter speeds (third stops, as cameras write them), seconds.
pub const NOMINAL_SHUTTER: [f64; 46] = [
    1.0 / 8000.0, 1.0 / 6400.0, 1.0 / 5000.0, 1.0 / 4000.0, 1.0 / 3200.0, 1.0 / 2500.0, 1.0 / 2000.0, 1.0 / 1600.0,
    1.0 / 1250.0, 1.0 / 1000.0, 1.0 / 800.0, 1.0 / 640.0, 1.0 / 500.0, 1.0 / 400.0, 1.0 / 320.0, 1.0 / 250.0,
    1.0 / 200.0, 1.0 / 160.0, 1.0 / 125.0, 1.0 / 100.0, 1.0 / 80.0, 1.0 / 60.0, 1.0 / 50.0, 1.0 / 40.0, 1.0 / 30.0,
    1.0 / 25.0, 1.0 / 20.0, 1.0 / 15.0, 1.0 / 13.0, 1.0 / 10.0, 1.0 / 8.0, 1.0 / 6.0, 1.0 / 5.0, 1.0 / 4.0, 0.3, 0.4,
    0.5, 0.6, 0.8, 1.0, 1.3, 1.6, 2.0, 2.5, 3.2, 4.0,
];
/// Marked f-numbers (third stops).
pub const NOMINAL_APERTURE: [f64; 31] = [
    1.0, 1.1, 1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.5, 2.8, 3.2, 3.5, 4.0, 4.5, 5.0, 5.6, 6.3, 7.1, 8.0, 9.0, 10.0, 11.0,
    13.0, 14.0, 16.0, 18.0, 20.0, 22.0, 25.0, 29.0, 32.0,
];

/// The exact third-stop shutter time 2^(−n/3) s nearest `t`, when `t` is a marked nominal value
/// that differs from it.
pub fn exact_shutter(t: f64) -> Option<f64> {
    let exact = 2f64.powf(-(-3.0 * t.log2()).round() / 3.0);
    (NOMINAL_SHUTTER.iter().any(|&n| (t / n - 1.0).abs() < 1e-4) && (exact / t - 1.0).abs() > 1e-9).then_some(exact)
}

/// The exact third-stop f-number √2^(n/3) nearest `n`, when `n` is a marked nominal value that
/// differs from it.
pub fn exact_aperture(n: f64) -> Option<f64> {
    let exact = 2f64.powf((6.0 * n.log2()).round() / 6.0);
    (NOMINAL_APERTURE.iter().any(|&v| (n / v - 1.0).abs() < 1e-4) && (exact / n - 1.0).abs() > 1e-9).then_some(exact)
}

/// What is known about a frame's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetInputs {
    /// DIN 5032-7 class bound of the meter, if the class was stated.
    pub meter_bound: Option<f64>,
    /// EXIF (or manifest) exposure time, s.
    pub exposure_time: f64,
    /// f-number.
    pub f_number: f64,
    /// Which lens factors are ISO defaults: transmission, vignetting, off-axis angle.
    pub lens_defaults: [bool; 3],
    /// The raw white level was guessed.
    pub white_level_guessed: bool,
    /// Share of E_v carried by a clipped HDRI plateau (when `clipped_hdri` was raised).
    pub hdri_plateau_share: Option<f64>,
    /// Frame's tile-bootstrap 95 % CI of the ratio (for the statistical term).
    pub bootstrap_ci: Option<(f64, f64)>,
}

/// A distribution of one input's factor F.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum FactorDistribution {
    /// F = f(u), u ~ U(lo, hi), for the input kinds below.
    Uniform { lo: f64, hi: f64 },
    /// F = 0.9 / T.
    InverseUniform { numerator: f64, lo: f64, hi: f64 },
    /// F = (N / N0)², N ~ U(lo, hi).
    SquaredRatio { reference: f64, lo: f64, hi: f64 },
    /// F = cos⁴θ0 / cos⁴θ, θ ~ U(lo, hi) degrees.
    OffAxis { reference_deg: f64, lo_deg: f64, hi_deg: f64 },
    /// F = 1 + (m − 1) p, ln m ~ U(0, ln max).
    ClippedSource { share: f64, max: f64 },
    /// F = exp(s z), z ~ N(0, 1).
    LogNormal { sigma: f64 },
}

impl FactorDistribution {
    /// Draws one factor.
    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        let u = |rng: &mut dyn rand::RngCore, lo: f64, hi: f64| if hi > lo { lo + (hi - lo) * rng.gen::<f64>() } else { lo };
        match *self {
            Self::Uniform { lo, hi } => u(rng, lo, hi),
            Self::InverseUniform { numerator, lo, hi } => numerator / u(rng, lo, hi),
            Self::SquaredRatio { reference, lo, hi } => (u(rng, lo, hi) / reference).powi(2),
            Self::OffAxis { reference_deg, lo_deg, hi_deg } => reference_deg.to_radians().cos().powi(4) / u(rng, lo_deg, hi_deg).to_radians().cos().powi(4),
            Self::ClippedSource { share, max } => 1.0 + (u(rng, 0.0, max.ln()).exp() - 1.0) * share,
            Self::LogNormal { sigma } => {
                let z: f64 = StandardNormal.sample(rng);
                (sigma * z).exp()
            }
        }
    }
}

/// One input of the budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetInput {
    /// Name (`meter`, `shutter`, …).
    pub name: String,
    /// What is uncertain, in words.
    pub description: String,
    /// Its factor's distribution.
    pub distribution: FactorDistribution,
}

/// The inputs that apply to a frame (see the module doc's table).
pub fn budget_inputs(inputs: &BudgetInputs) -> Vec<BudgetInput> {
    let mut out = Vec::new();
    let mut push = |name: &str, description: String, distribution| out.push(BudgetInput { name: name.into(), description, distribution });
    if let Some(b) = inputs.meter_bound {
        push("meter", format!("DIN 5032-7 class bound ±{:.0} %", 100.0 * b), FactorDistribution::Uniform { lo: 1.0 - b, hi: 1.0 + b });
    }
    if let Some(exact) = exact_shutter(inputs.exposure_time) {
        let t = inputs.exposure_time;
        // F = t_EXIF / t_true with t_true between the marked and the exact value.
        let (a, b) = (t / t.max(exact), t / t.min(exact));
        push("shutter", format!("EXIF {t:.6} s is a marked value; exact third stop {exact:.6} s"), FactorDistribution::Uniform { lo: a, hi: b });
    }
    if let Some(exact) = exact_aperture(inputs.f_number) {
        let n = inputs.f_number;
        push("aperture", format!("EXIF f/{n} is a marked value; exact third stop f/{exact:.4}"), FactorDistribution::SquaredRatio { reference: n, lo: n.min(exact), hi: n.max(exact) });
    }
    let d = LensParameters::default();
    if inputs.lens_defaults[0] {
        push("lens_transmission", format!("T = {} (ISO 12232 default); true T in {:?}", d.transmission, TRANSMISSION_RANGE), FactorDistribution::InverseUniform { numerator: d.transmission, lo: TRANSMISSION_RANGE.0, hi: TRANSMISSION_RANGE.1 });
    }
    if inputs.lens_defaults[1] {
        push("lens_vignetting", format!("f_v = {} (ISO 12232 default); true f_v in {:?}", d.vignetting, VIGNETTING_RANGE), FactorDistribution::InverseUniform { numerator: d.vignetting, lo: VIGNETTING_RANGE.0, hi: VIGNETTING_RANGE.1 });
    }
    if inputs.lens_defaults[2] {
        push("lens_off_axis", format!("θ = {}° (ISO 12232 default); true θ in {:?}°", d.off_axis_deg, OFF_AXIS_RANGE_DEG), FactorDistribution::OffAxis { reference_deg: d.off_axis_deg, lo_deg: OFF_AXIS_RANGE_DEG.0, hi_deg: OFF_AXIS_RANGE_DEG.1 });
    }
    if inputs.white_level_guessed {
        push("white_level", format!("guessed white level, ±{:.0} %", 100.0 * WHITE_LEVEL_BOUND), FactorDistribution::Uniform { lo: 1.0 - WHITE_LEVEL_BOUND, hi: 1.0 + WHITE_LEVEL_BOUND });
    }
    if let Some(p) = inputs.hdri_plateau_share.filter(|p| *p > 0.0) {
        push("hdri_clipping", format!("clipped plateau carries {:.1} % of E_v; source up to {CLIPPED_SOURCE_MAX}× brighter", 100.0 * p), FactorDistribution::ClippedSource { share: p, max: CLIPPED_SOURCE_MAX });
    }
    if let Some((lo, hi)) = inputs.bootstrap_ci.filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && *lo > 0.0 && hi > lo) {
        push("statistical", format!("tile bootstrap 95 % CI {lo:.4}–{hi:.4}"), FactorDistribution::LogNormal { sigma: (hi / lo).ln() / (2.0 * 1.959963984540054) });
    }
    out
}

/// The clipped ratio `Σ min(F P_i, 1) / Σ min(P_i, 1)` as a function of F, in O(log n) per
/// evaluation (sorted values and prefix sums).
#[derive(Debug, Clone)]
pub struct ClippedRatio {
    sorted: Vec<f64>,
    prefix: Vec<f64>,
    base: f64,
}

impl ClippedRatio {
    /// From the prediction's values over the compared pixels (saturation units).
    pub fn new(pred: impl IntoIterator<Item = f64>) -> Self {
        let mut sorted: Vec<f64> = pred.into_iter().filter(|v| v.is_finite() && *v >= 0.0).collect();
        // Parallel sort: a total order has one sorted sequence, so the bits are the serial ones.
        rayon::slice::ParallelSliceMut::par_sort_unstable_by(&mut sorted[..], |a, b| a.total_cmp(b));
        let mut prefix = Vec::with_capacity(sorted.len() + 1);
        prefix.push(0.0);
        for v in &sorted {
            prefix.push(prefix.last().copied().unwrap_or(0.0) + v);
        }
        let mut s = Self { sorted, prefix, base: 1.0 };
        s.base = s.clipped_sum(1.0);
        s
    }

    fn clipped_sum(&self, k: f64) -> f64 {
        // Pixels with k P < 1 contribute k P, the rest 1.
        let i = self.sorted.partition_point(|&v| k * v < 1.0);
        k * self.prefix[i] + (self.sorted.len() - i) as f64
    }

    /// The ratio when the prediction is F times the truth: Σ min(P, 1) / Σ min(P/F, 1).
    pub fn ratio(&self, factor: f64) -> f64 {
        if self.sorted.is_empty() || !(factor > 0.0) {
            return factor;
        }
        let den = self.clipped_sum(1.0 / factor);
        if den > 0.0 {
            self.base / den
        } else {
            factor
        }
    }
}

/// One input's contribution: the 95 % range of the ratio with only that input varying.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contribution {
    pub input: String,
    pub description: String,
    #[serde(with = "crate::util::float_json::number")]
    pub low: f64,
    #[serde(with = "crate::util::float_json::number")]
    pub high: f64,
}

/// The budget of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// 2.5 % quantile of the ratio explained by the inputs.
    #[serde(with = "crate::util::float_json::number")]
    pub low: f64,
    /// Median.
    #[serde(with = "crate::util::float_json::number")]
    pub median: f64,
    /// 97.5 % quantile.
    #[serde(with = "crate::util::float_json::number")]
    pub high: f64,
    /// 2.5 % and 97.5 % quantiles of the factor F itself, i.e. of pred/raw over unsaturated
    /// pixels, which clipping does not pull towards 1: the interval the unclipped scale
    /// (`scale_unclipped`) is judged against. Equal to `low`/`high` when nothing clips.
    #[serde(default, with = "crate::util::float_json::optional")]
    pub unclipped_low: Option<f64>,
    #[serde(default, with = "crate::util::float_json::optional")]
    pub unclipped_high: Option<f64>,
    /// Monte Carlo samples.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// Per-input contributions, widest first.
    pub contributions: Vec<Contribution>,
}

fn interval(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (crate::numeric::type7_quantile(&v, 0.025), crate::numeric::type7_quantile(&v, 0.5), crate::numeric::type7_quantile(&v, 0.975))
}

/// Runs the Monte Carlo: `samples` draws of every input (seeded ChaCha8), the ratio of each
/// draw through `ratio`, the central 95 % interval, and one-at-a-time contributions from the
/// same draws.
pub fn run_budget(inputs: &[BudgetInput], ratio: &ClippedRatio, samples: usize, seed: u64) -> Budget {
    let samples = samples.max(2);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut total = Vec::with_capacity(samples);
    let mut factors = Vec::with_capacity(samples);
    let mut single: Vec<Vec<f64>> = vec![Vec::with_capacity(samples); inputs.len()];
    for _ in 0..samples {
        let mut f = 1.0;
        for (j, input) in inputs.iter().enumerate() {
            let fj = input.distribution.sample(&mut rng);
            single[j].push(ratio.ratio(fj));
            f *= fj;
        }
        total.push(ratio.ratio(f));
        factors.push(f);
    }
    let (low, median, high) = interval(total);
    let (unclipped_low, _, unclipped_high) = interval(factors);
    let mut contributions: Vec<Contribution> = inputs
        .iter()
        .zip(single)
        .map(|(input, v)| {
            let (lo, _, hi) = interval(v);
            Contribution { input: input.name.clone(), description: input.description.clone(), low: lo, high: hi }
        })
        .collect();
    contributions.sort_by(|a, b| (b.high - b.low).total_cmp(&(a.high - a.low)));
    Budget { low, median, high, unclipped_low: Some(unclipped_low), unclipped_high: Some(unclipped_high), samples, seed, contributions }
}

/// `within_uncertainty`: the clipped ratio lies inside the budget's 95 % interval of the
/// clipped ratio **and** the unclipped scale inside its interval of the factor itself
/// ([`Budget::unclipped_low`]); both, because saturation pulls the clipped ratio towards 1 and
/// into the interval whatever the error (issue #16). Without an unclipped scale (no pixel
/// unsaturated in both frames) the disagreement is not known, so the flag is not raised.
pub fn within_uncertainty(clipped_ratio: f64, scale_unclipped: Option<f64>, budget: &Budget) -> Option<Flag> {
    let inside = |v: f64, lo: f64, hi: f64| v >= lo && v <= hi;
    let (ulo, uhi) = (budget.unclipped_low.unwrap_or(budget.low), budget.unclipped_high.unwrap_or(budget.high));
    let scale = scale_unclipped.filter(|&s| inside(s, ulo, uhi))?;
    inside(clipped_ratio, budget.low, budget.high).then(|| {
        let top = budget.contributions.iter().take(2).map(|c| format!("{} {:.3}–{:.3}", c.input, c.low, c.high)).collect::<Vec<_>>().join(", ");
        Flag {
            kind: FlagKind::WithinUncertainty,
            evidence: format!(
                "ratio {clipped_ratio:.4} is inside the budget's 95 % interval {:.4}–{:.4} and scale_unclipped {scale:.4} inside {ulo:.4}–{uhi:.4} ({} Monte Carlo samples; largest: {top})",
                budget.low, budget.high, budget.samples
            ),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn third_stop_values() {
        // 1/125 is marked for 2^(−7) = 1/128; 1/97 is not a marked value; f/5.6 is 2^(5/2).
        assert!((exact_shutter(1.0 / 125.0).unwrap() - 1.0 / 128.0).abs() < 1e-15);
        assert!(exact_shutter(1.0 / 97.0).is_none());
        assert!((exact_aperture(5.6).unwrap() - 2f64.powf(2.5)).abs() < 1e-12);
        assert!(exact_aperture(8.0).is_none(), "f/8 is exact");
    }

    #[test]
    fn clipped_ratio_is_the_factor_without_clipping_and_exact_with_it() {
        let r = ClippedRatio::new([0.1, 0.2, 0.3]);
        assert!((r.ratio(1.1) - 1.1).abs() < 1e-12);
        // Brute force: pred {0.5, 0.9, 1.0(clipped)}, F = 1.2 → truth pred/F.
        let p = [0.5, 0.9, 1.3];
        let r = ClippedRatio::new(p);
        let f: f64 = 1.2;
        let want = p.iter().map(|v: &f64| v.min(1.0)).sum::<f64>() / p.iter().map(|v| (v / f).min(1.0)).sum::<f64>();
        assert!((r.ratio(f) - want).abs() < 1e-12);
    }

    #[test]
    fn uniform_meter_alone_gives_its_bound() {
        // F ~ U(0.9, 1.1): the 95 % interval is 0.905–1.095 (analytic quantiles of a uniform).
        let inputs = budget_inputs(&BudgetInputs { meter_bound: Some(0.1), exposure_time: 1.0 / 97.0, f_number: 8.0, lens_defaults: [false; 3], white_level_guessed: false, hdri_plateau_share: None, bootstrap_ci: None });
        assert_eq!(inputs.len(), 1);
        let b = run_budget(&inputs, &ClippedRatio::new([0.2, 0.4]), 20_000, 7);
        // MC quantile error at n = 20 000 is ≈ 0.0015 (uniform density 5 per unit).
        assert!((b.low - 0.905).abs() < 0.003 && (b.high - 1.095).abs() < 0.003, "{b:?}");
        assert!(within_uncertainty(1.05, Some(1.05), &b).is_some() && within_uncertainty(1.14, Some(1.14), &b).is_none());
        // Without clipping the factor's interval is the ratio's (to rounding: the ratio is
        // computed as Σ P / Σ (P / F)).
        assert!((b.unclipped_low.unwrap() - b.low).abs() < 1e-12 && (b.unclipped_high.unwrap() - b.high).abs() < 1e-12);
    }

    #[test]
    fn within_uncertainty_needs_both_numbers_inside() {
        // Meter U(0.9, 1.1) on a frame whose prediction saturates at 60 % of its pixels
        // (values 2.0) and is 0.5 elsewhere: the clipped ratio under F is
        // (0.6 + 0.4·0.5) / (0.6·min(2/F, 1) + 0.4·0.5/F), which stays between 1 and F and is
        // squeezed towards 1 (0.9745–1.0222 at F = 0.905–1.095); the factor's own interval is
        // the uniform's 0.905–1.095.
        let inputs = budget_inputs(&BudgetInputs { meter_bound: Some(0.1), exposure_time: 1.0 / 97.0, f_number: 8.0, lens_defaults: [false; 3], white_level_guessed: false, hdri_plateau_share: None, bootstrap_ci: None });
        let pred: Vec<f64> = (0..100).map(|i| if i < 60 { 2.0 } else { 0.5 }).collect();
        let b = run_budget(&inputs, &ClippedRatio::new(pred), 20_000, 11);
        // MC quantile error at n = 20 000 is ≈ 0.0015 (see above).
        assert!((b.unclipped_low.unwrap() - 0.905).abs() < 0.003 && (b.unclipped_high.unwrap() - 1.095).abs() < 0.003, "{b:?}");
        assert!(b.high < b.unclipped_high.unwrap() - 0.02, "clipping squeezes the ratio's interval: {b:?}");
        // Both inside: raised. The clipped ratio inside but the unclipped scale outside (a 14 %
        // bias behind saturation): not raised. No unclipped scale at all: not raised.
        assert!(within_uncertainty(1.01, Some(1.05), &b).is_some());
        assert!(within_uncertainty(1.01, Some(1.14), &b).is_none());
        assert!(within_uncertainty(1.01, None, &b).is_none());
        // The unclipped scale inside but the clipped ratio outside: not raised either.
        assert!(within_uncertainty(1.2, Some(1.05), &b).is_none());
    }

    #[test]
    fn same_seed_same_budget() {
        let inputs = budget_inputs(&BudgetInputs { meter_bound: Some(0.05), exposure_time: 1.0 / 125.0, f_number: 5.6, lens_defaults: [true; 3], white_level_guessed: true, hdri_plateau_share: Some(0.1), bootstrap_ci: Some((0.99, 1.01)) });
        assert_eq!(inputs.len(), 9);
        let r = ClippedRatio::new([0.3, 0.6]);
        assert_eq!(run_budget(&inputs, &r, 500, 3), run_budget(&inputs, &r, 500, 3));
    }
}
