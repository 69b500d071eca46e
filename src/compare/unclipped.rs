//! The scale clipping cannot hide, and the verdict rule that uses it.
//!
//! The clipped-luminance ratio `Σ min(pred, 1) / Σ min(raw, 1)` counts every pixel saturated in
//! both frames as agreement. If the prediction is F × the raw frame, each pixel's
//! `min(F r, 1) / min(r, 1)` lies between 1 and F, so the clipped ratio does too: saturation
//! pulls it towards 1, and a frame that is mostly saturated reads close to 1 whatever F is
//! (issue #16: a 14 % bias with 44 % of the pixels saturated read 1.073, tier B, pass).
//!
//! **The unclipped scale** (`scale_unclipped` with a 95 % CI) is pred/raw over the pixels
//! unsaturated in both frames only: a robust ratio, the median of the tiles' `Σ pred / Σ raw`
//! over those pixels, each tile weighted by its pixel count, with a percentile 95 % CI from a
//! seeded bootstrap over the tiles (Efron & Tibshirani 1993 §13; Künsch 1989 block bootstrap),
//! the same tiles and seed as the clipped ratio's CI ([`super::CompareOptions`]). It is one
//! estimator whatever else runs (issue #23 item 5): until then the explanation stage's M0 took
//! its place when it ran, so `--no-explain` moved a verdict input by up to 3.8 %
//! (vignetting-cos4 frame 0: M0 1.5683, tile median 1.5105). M0 is a model of the explanation,
//! fitted per channel with a Huber loss and reported there (`explain.m0_pred_over_raw`); the
//! verdict does not depend on whether the explanation ran.
//!
//! **The rule** ([`assess`]): the tier is the worse of the clipped ratio's tier and the
//! unclipped scale's tier ([`Tier::of_ratio`] of each). With fewer than
//! [`MIN_UNCLIPPED_PIXELS`] pixels unsaturated in both frames there is no unclipped scale: its
//! tier is [`Tier::Inconclusive`], so the row's tier is `inconclusive` (never a pass) unless
//! the clipped ratio already fails (which, by the bound above, proves the capture fails).
//!
//! **Which flag says why** (issue #24: a flag never contradicts its evidence). When the
//! unclipped tier is the worse one, the gap between the clipped ratio C and the unclipped scale
//! U is split in two with the ratio of sums C_A over the *comparable* pixels (valid, unsaturated
//! in both frames, above the noise floor in both; [`UnclippedEvidence::ratio_comparable`]):
//! C → C_A is what leaving out the saturated (and dark) pixels does, C_A → U is the difference
//! between a ratio of sums and a robust scale over the same pixels, i.e. structure in the ratio
//! map. `saturation_masks_error` ([`saturation_masks_error`]) is raised only when saturated
//! pixels are in the comparison and leaving them out moves the ratio into a worse tier (or,
//! without an unclipped scale, when saturated pixels are at least as many as the dark ones
//! among those not comparable); otherwise `scale_disagrees` ([`scale_disagrees`]) says that the
//! disagreement is structure (or darkness), with no exposure advice. Every evidence text counts
//! the frame's pixels apart: comparable, outside the view (image circle, panorama) or invalid,
//! saturated, below the noise floor.

use ndarray::ArrayView2;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::{CompareOptions, Flag, FlagKind, Metrics, Tier};

/// Fewest pixels unsaturated in both frames for an unclipped scale: one 16 × 16 tile's worth.
/// Below it the frame is all but saturated and the verdict is `inconclusive`.
pub const MIN_UNCLIPPED_PIXELS: usize = 256;

/// How the unclipped scale was estimated (written to `scale_unclipped_method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnclippedMethod {
    /// Pixel-weighted median of tile ratios, tile-bootstrap CI.
    TileMedian,
}

impl UnclippedMethod {
    /// Name as written in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::TileMedian => "tile_median",
        }
    }
}

/// pred/raw over the pixels unsaturated in both frames, with its 95 % CI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UnclippedScale {
    /// The estimate (1.14 = prediction 14 % brighter than the raw frame).
    pub estimate: f64,
    /// Lower bound of the 95 % CI.
    pub ci_low: f64,
    /// Upper bound of the 95 % CI.
    pub ci_high: f64,
    /// How it was estimated.
    pub method: UnclippedMethod,
}

/// What the unsaturated pixels say: the scale, when there are enough of them, and how the
/// frame's pixels divide between comparable, outside the view, saturated and dark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnclippedEvidence {
    /// The unclipped scale (None: fewer than [`MIN_UNCLIPPED_PIXELS`] pixels to estimate it).
    pub scale: Option<UnclippedScale>,
    /// Pixels unsaturated in both frames (and above the noise floor in both): the comparable
    /// pixels.
    pub n_unclipped: usize,
    /// Pixels of the frame.
    pub n_pixels: usize,
    /// Pixels valid in both frames (inside the view, finite in both): [`Metrics::n_valid`].
    pub n_valid: usize,
    /// Valid pixels saturated in either frame (any channel at saturation, or luminance ≥ 1).
    pub n_saturated: usize,
    /// Valid pixels unsaturated in both frames but at or below the noise floor in either.
    pub n_dark: usize,
    /// Σ pred / Σ raw over the comparable pixels: the clipped ratio with the saturated and dark
    /// pixels left out (None when there are none, or Σ raw = 0).
    pub ratio_comparable: Option<f64>,
}

impl UnclippedEvidence {
    /// Pixels outside the view (the fisheye's image circle, the panorama's coverage, the eroded
    /// edge) or not finite in either frame.
    pub fn n_outside(&self) -> usize {
        self.n_pixels - self.n_valid
    }

    /// The pixel counts in words, e.g. `29733 of 124548 pixels are comparable: 0 outside the
    /// view or invalid, 0 saturated in either frame, 94815 below the noise floor in either frame`.
    pub fn counts(&self) -> String {
        format!(
            "{} of {} pixels are comparable: {} outside the view or invalid, {} saturated in either frame, {} below the noise floor in either frame",
            self.n_unclipped,
            self.n_pixels,
            self.n_outside(),
            self.n_saturated,
            self.n_dark
        )
    }
}

/// The unclipped scale of one frame and the pixel counts (see the module doc); the arrays are
/// those of [`super::compare_frames`].
pub fn unclipped_scale(
    pred: ArrayView2<'_, f64>,
    raw: ArrayView2<'_, f64>,
    valid: ArrayView2<'_, bool>,
    pred_saturated: ArrayView2<'_, bool>,
    raw_saturated: ArrayView2<'_, bool>,
    options: &CompareOptions,
) -> UnclippedEvidence {
    let (h, w) = raw.dim();
    let tile = options.tile.max(1);
    let tiles_x = w.div_ceil(tile);
    let mut tiles = vec![(0.0f64, 0.0f64, 0usize); h.div_ceil(tile) * tiles_x];
    let (mut n_unclipped, mut n_valid, mut n_saturated, mut n_dark) = (0usize, 0usize, 0usize, 0usize);
    let (mut sum_pred, mut sum_raw) = (0.0f64, 0.0f64);
    for ((y, x), &ok) in valid.indexed_iter() {
        let (p, r) = (pred[(y, x)], raw[(y, x)]);
        // The pixels compare_frames counts as valid (n_valid, the saturated fractions' base).
        if !ok || !(p.is_finite() && r.is_finite()) {
            continue;
        }
        n_valid += 1;
        if pred_saturated[(y, x)] || raw_saturated[(y, x)] || p >= 1.0 || r >= 1.0 {
            n_saturated += 1;
        } else if p <= options.noise_floor || r <= options.noise_floor {
            n_dark += 1;
        } else {
            n_unclipped += 1;
            sum_pred += p;
            sum_raw += r;
            let t = &mut tiles[(y / tile) * tiles_x + x / tile];
            t.0 += p;
            t.1 += r;
            t.2 += 1;
        }
    }
    let ratio_comparable = (n_unclipped > 0 && sum_raw > 0.0).then(|| sum_pred / sum_raw);
    let mut evidence = UnclippedEvidence { scale: None, n_unclipped, n_pixels: h * w, n_valid, n_saturated, n_dark, ratio_comparable };
    if n_unclipped < MIN_UNCLIPPED_PIXELS {
        return evidence;
    }
    let used: Vec<(f64, f64)> = tiles.iter().filter(|t| t.2 > 0).map(|&(p, r, n)| ((p / r).ln(), n as f64)).collect();
    evidence.scale = tile_median_scale(&used, options);
    evidence
}

/// Weighted median ([`crate::numeric::weighted_median`]); NaN when there is none.
fn weighted_median(pairs: &mut [(f64, f64)]) -> f64 {
    crate::numeric::weighted_median(pairs).unwrap_or(f64::NAN)
}

/// The robust ratio over tiles of (ln(Σpred/Σraw), pixel count), with a percentile tile
/// bootstrap CI; None with fewer than two tiles.
fn tile_median_scale(tiles: &[(f64, f64)], options: &CompareOptions) -> Option<UnclippedScale> {
    if tiles.len() < 2 {
        return None;
    }
    let estimate = weighted_median(&mut tiles.to_vec()).exp();
    let (mut ci_low, mut ci_high) = (f64::NAN, f64::NAN);
    if options.bootstrap_samples > 0 {
        // The resamples are drawn in order from one seeded stream (the draws are the cheap
        // part), a batch at a time, and their medians computed in parallel: the same values
        // as one resample after another.
        use rayon::prelude::*;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(options.seed);
        let batch = rayon::current_num_threads().max(1) * 4;
        let mut samples = vec![vec![(0.0, 0.0); tiles.len()]; batch.min(options.bootstrap_samples)];
        let mut medians: Vec<f64> = Vec::with_capacity(options.bootstrap_samples);
        while medians.len() < options.bootstrap_samples {
            let count = batch.min(options.bootstrap_samples - medians.len());
            for sample in &mut samples[..count] {
                for s in sample.iter_mut() {
                    *s = tiles[rng.gen_range(0..tiles.len())];
                }
            }
            medians.par_extend(samples[..count].par_iter_mut().map(|sample| weighted_median(sample)));
        }
        medians.sort_by(|a, b| a.total_cmp(b));
        let q = |p: f64| medians[((p * (medians.len() - 1) as f64).round() as usize).min(medians.len() - 1)].exp();
        (ci_low, ci_high) = (q(0.025), q(0.975));
    }
    Some(UnclippedScale { estimate, ci_low, ci_high, method: UnclippedMethod::TileMedian })
}

/// The tier of a row and the flag that explains it, by the rule of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// The row's tier: the worse of the two below.
    pub tier: Tier,
    /// Tier of the clipped-luminance ratio.
    pub clipped_tier: Tier,
    /// Tier of the unclipped scale (`Inconclusive` when there is none).
    pub unclipped_tier: Tier,
    /// `saturation_masks_error`, when the unclipped tier is the worse one.
    pub flag: Option<Flag>,
}

/// Combines the clipped ratio of `metrics` with the unclipped evidence (see the module doc).
pub fn assess(metrics: &Metrics, unclipped: &UnclippedEvidence) -> Assessment {
    let clipped_tier = Tier::of_ratio(metrics.clipped_ratio);
    let unclipped_tier = unclipped.scale.map_or(Tier::Inconclusive, |s| Tier::of_ratio(s.estimate));
    let flag = if unclipped_tier <= clipped_tier {
        None
    } else if saturation_explains(clipped_tier, unclipped) {
        Some(saturation_masks_error(metrics.clipped_ratio, unclipped, metrics.frac_sat_pred, metrics.frac_sat_raw))
    } else {
        Some(scale_disagrees(metrics.clipped_ratio, unclipped))
    };
    Assessment { tier: clipped_tier.max(unclipped_tier), clipped_tier, unclipped_tier, flag }
}

/// Whether saturation is (part of) why the unclipped tier is worse than the clipped one: there
/// are saturated pixels, and leaving them out moves the ratio of sums into a worse tier; or,
/// without an unclipped scale, saturated pixels are at least as many as the dark ones among the
/// valid pixels that are not comparable.
fn saturation_explains(clipped_tier: Tier, u: &UnclippedEvidence) -> bool {
    if u.n_saturated == 0 {
        return false;
    }
    match (u.scale, u.ratio_comparable) {
        (Some(_), Some(c_a)) => Tier::of_ratio(c_a) > clipped_tier,
        (Some(_), None) => false,
        (None, _) => u.n_saturated >= u.n_dark,
    }
}

fn scale_text(s: &UnclippedScale) -> String {
    format!("scale_unclipped {:.4} (95 % CI {:.4}–{:.4}, {})", s.estimate, s.ci_low, s.ci_high, s.method.name())
}

/// `saturation_masks_error`: saturated pixels are in the comparison and clipping hides an error
/// (see the module doc for when [`assess`] raises it). The evidence gives the clipped ratio, the
/// unclipped scale, the ratio of sums without the saturated pixels, the pixel counts, the
/// saturated fractions and what to change in the capture.
pub fn saturation_masks_error(clipped_ratio: f64, u: &UnclippedEvidence, frac_sat_pred: f64, frac_sat_raw: f64) -> Flag {
    let clipped_tier = Tier::of_ratio(clipped_ratio);
    let saturated = format!("{:.1} % of the predicted and {:.1} % of the raw pixels are saturated", 100.0 * frac_sat_pred, 100.0 * frac_sat_raw);
    let advice = "shorten the exposure or add an ND filter so that the bright parts of the frame stay below saturation";
    let evidence = match (u.scale, u.ratio_comparable) {
        (Some(s), Some(c_a)) => {
            let unclipped_tier = Tier::of_ratio(s.estimate);
            let structure = if unclipped_tier > Tier::of_ratio(c_a) {
                format!("; beyond that, the comparable pixels' ratio of sums (tier {}) and their robust scale (tier {}) disagree: structure in the ratio map too (see `misaligned` and the explanation's model terms)", Tier::of_ratio(c_a).name(), unclipped_tier.name())
            } else {
                String::new()
            };
            format!(
                "clipped ratio {clipped_ratio:.4} (tier {}) but {} is tier {}: leaving out the {} saturated pixels moves the ratio of sums to {c_a:.4} (tier {}); {}; {saturated}, and clipping counts them as agreement{structure}; {advice}",
                clipped_tier.name(),
                scale_text(&s),
                unclipped_tier.name(),
                u.n_saturated,
                Tier::of_ratio(c_a).name(),
                u.counts()
            )
        }
        _ => format!(
            "clipped ratio {clipped_ratio:.4} (tier {}) but no unclipped scale: {} (at least {MIN_UNCLIPPED_PIXELS} comparable needed), {saturated}; the tier is inconclusive; {advice}",
            clipped_tier.name(),
            u.counts()
        ),
    };
    Flag::new(FlagKind::SaturationMasksError, evidence)
}

/// `scale_disagrees`: the unclipped tier is worse than the clipped one and saturation is not the
/// reason (see the module doc): the comparable pixels' ratio of sums already differs from their
/// robust scale (structure in the ratio map), or there is no unclipped scale because too few
/// pixels are above the noise floor or in the view. No exposure advice.
pub fn scale_disagrees(clipped_ratio: f64, u: &UnclippedEvidence) -> Flag {
    let clipped_tier = Tier::of_ratio(clipped_ratio);
    let evidence = match u.scale {
        Some(s) => {
            let sums = match u.ratio_comparable {
                Some(c_a) => format!("over the same comparable pixels the ratio of sums is {c_a:.4} (tier {})", Tier::of_ratio(c_a).name()),
                None => "the comparable pixels have no ratio of sums".to_string(),
            };
            format!(
                "clipped ratio {clipped_ratio:.4} (tier {}) but {} is tier {}, and not because of saturation: {sums}, so the comparable pixels do not agree on one scale; the disagreement is structure in the ratio map (see `misaligned` and the explanation's model terms), not exposure; {}",
                clipped_tier.name(),
                scale_text(&s),
                Tier::of_ratio(s.estimate).name(),
                u.counts()
            )
        }
        None => {
            let why = if u.n_dark > u.n_saturated {
                "most valid pixels that are not comparable are below the noise floor: the frame is too dark where it is compared, or the view does not match it"
            } else {
                "the view covers too few valid pixels"
            };
            format!(
                "clipped ratio {clipped_ratio:.4} (tier {}) but no unclipped scale: {} (at least {MIN_UNCLIPPED_PIXELS} comparable needed); {why}, not saturation; the tier is inconclusive",
                clipped_tier.name(),
                u.counts()
            )
        }
    };
    Flag::new(FlagKind::ScaleDisagrees, evidence)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn metrics_of(pred: &Array2<f64>, raw: &Array2<f64>) -> (Metrics, Array2<bool>, Array2<bool>, Array2<bool>) {
        let valid = Array2::from_elem(raw.dim(), true);
        let ps = pred.mapv(|v| v >= 1.0);
        let rs = raw.mapv(|v| v >= 1.0);
        let m = super::super::compare_frames(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default()).unwrap();
        (m, valid, ps, rs)
    }

    /// A frame whose top `sat_rows` rows are bright (saturating both frames) over a gradient,
    /// with pred = 1.14 × raw wherever nothing clips.
    fn half_saturated(sat_rows: usize) -> (Array2<f64>, Array2<f64>) {
        let raw = Array2::from_shape_fn((64, 96), |(y, x)| if y < sat_rows { 1.0 } else { 0.2 + 0.004 * x as f64 });
        let pred = Array2::from_shape_fn((64, 96), |(y, x)| if y < sat_rows { 1.0 } else { 1.14 * raw[(y, x)] });
        (pred, raw)
    }

    #[test]
    fn clipping_pulls_the_ratio_to_one_but_the_unclipped_scale_keeps_the_bias() {
        // 40 of 64 rows saturated in both frames: clipped ratio = (2560 + 1.14 S) / (2560 + S)
        // with S the unsaturated raw sum, well inside tier B, while every unsaturated tile's
        // ratio is exactly 1.14, so the tile median and its bootstrap CI are 1.14 (to rounding).
        let (pred, raw) = half_saturated(40);
        let (m, valid, ps, rs) = metrics_of(&pred, &raw);
        let s: f64 = raw.iter().filter(|&&v| v < 1.0).sum();
        let n_sat = (40 * 96) as f64;
        assert!((m.clipped_ratio - (n_sat + 1.14 * s) / (n_sat + s)).abs() < 1e-12);
        assert_eq!(Tier::of_ratio(m.clipped_ratio), Tier::A);
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert_eq!(u.n_unclipped, 24 * 96);
        let scale = u.scale.unwrap();
        assert_eq!(scale.method, UnclippedMethod::TileMedian);
        for v in [scale.estimate, scale.ci_low, scale.ci_high] {
            assert!((v - 1.14).abs() < 1e-12, "{scale:?}");
        }
        let a = assess(&m, &u);
        assert_eq!((a.clipped_tier, a.unclipped_tier, a.tier), (Tier::A, Tier::C, Tier::C));
        let flag = a.flag.expect("saturation_masks_error");
        assert_eq!(flag.kind, FlagKind::SaturationMasksError);
        assert!(flag.evidence.contains("1.1400") && flag.evidence.contains("62.5 %"), "{}", flag.evidence);
    }

    #[test]
    fn nothing_unclipped_is_inconclusive_unless_the_clipped_ratio_already_fails() {
        // Both frames saturated everywhere: the clipped ratio is exactly 1 (tier A) and says
        // nothing; the row is inconclusive, with the flag.
        let all = Array2::from_elem((32, 32), 1.0);
        let (m, valid, ps, rs) = metrics_of(&all, &all);
        assert_eq!(m.clipped_ratio, 1.0);
        let u = unclipped_scale(all.view(), all.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert_eq!((u.scale, u.n_unclipped), (None, 0));
        let a = assess(&m, &u);
        assert_eq!(a.tier, Tier::Inconclusive);
        assert!(a.flag.is_some_and(|f| f.evidence.contains("no unclipped scale")));
        // The prediction saturated everywhere but the raw frame at 0.5: the clipped ratio is 2,
        // a lower bound of the true ratio, so the row fails and no flag is needed.
        let half = Array2::from_elem((32, 32), 0.5);
        let (m, valid, ps, rs) = metrics_of(&all, &half);
        let u = unclipped_scale(all.view(), half.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        let a = assess(&m, &u);
        assert_eq!((a.tier, a.flag), (Tier::Fail, None));
        // A few unclipped pixels (fewer than MIN_UNCLIPPED_PIXELS) are not enough either.
        let mut few = all.clone();
        for x in 0..10 {
            few[(0, x)] = 0.5;
        }
        let (m, valid, ps, rs) = metrics_of(&few, &few);
        let u = unclipped_scale(few.view(), few.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert_eq!((u.scale, u.n_unclipped), (None, 10));
        assert_eq!(assess(&m, &u).tier, Tier::Inconclusive);
    }

    #[test]
    fn without_saturation_the_rule_changes_nothing() {
        // Nothing clips: both numbers are the same 1.03 and the tier is the clipped ratio's.
        let raw = Array2::from_shape_fn((48, 48), |(y, x)| 0.1 + 0.005 * (x + y) as f64);
        let pred = raw.mapv(|v| 1.03 * v);
        let (m, valid, ps, rs) = metrics_of(&pred, &raw);
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert!((u.scale.unwrap().estimate - 1.03).abs() < 1e-12);
        let a = assess(&m, &u);
        assert_eq!((a.tier, a.flag), (Tier::A, None));
    }

    #[test]
    fn the_tile_median_ignores_a_minority_of_outlier_tiles() {
        // 9 of 36 tiles carry a 2× error (a misregistered bright object, say): the weighted
        // median stays at the majority's 1.10, where a ratio of sums would not.
        let raw = Array2::from_elem((96, 96), 0.3);
        let pred = Array2::from_shape_fn((96, 96), |(y, x)| if y < 48 && x < 48 { 0.6 } else { 0.33 });
        let (_, valid, ps, rs) = metrics_of(&pred, &raw);
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert!((u.scale.unwrap().estimate - 1.1).abs() < 1e-12, "{u:?}");
    }

    #[test]
    fn zero_saturated_pixels_never_raise_saturation_masks_error() {
        // No pixel saturates (all below 0.5): pred = 1.2 × raw on 60 % of the 16-px tiles and
        // 0.7 × raw on the rest, so the ratio of sums is 0.6·1.2 + 0.4·0.7 = 1.00 (tier A) while
        // the pixel-weighted tile median is 1.2 (tier C). The rule makes the row tier C, and the
        // flag that says why is scale_disagrees, with no exposure advice.
        let raw = Array2::from_elem((80, 80), 0.3);
        let pred = Array2::from_shape_fn((80, 80), |(y, x)| if (y / 16) * 5 + x / 16 < 15 { 0.36 } else { 0.21 });
        let (m, valid, ps, rs) = metrics_of(&pred, &raw);
        assert_eq!((m.frac_sat_pred, m.frac_sat_raw), (0.0, 0.0));
        assert!((m.clipped_ratio - 1.0).abs() < 1e-12, "{}", m.clipped_ratio);
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert!((u.scale.unwrap().estimate - 1.2).abs() < 1e-12, "{u:?}");
        assert_eq!((u.n_saturated, u.n_dark, u.n_unclipped, u.n_pixels), (0, 0, 6400, 6400));
        let a = assess(&m, &u);
        assert_eq!((a.clipped_tier, a.unclipped_tier, a.tier), (Tier::A, Tier::C, Tier::C));
        let f = a.flag.unwrap();
        assert_eq!(f.kind, FlagKind::ScaleDisagrees);
        assert!(f.evidence.contains("not because of saturation") && f.evidence.contains("0 saturated in either frame"), "{}", f.evidence);
        assert!(!f.evidence.contains("ND filter") && !f.evidence.contains("exposure or"), "no exposure advice: {}", f.evidence);
    }

    #[test]
    fn saturation_that_does_not_move_the_tier_is_not_blamed() {
        // The frame above with 16 rows saturated in both frames on top: saturated pixels are in
        // the comparison, but leaving them out leaves the ratio of sums at 1.00 (tier A): the
        // gap to the robust 1.2 is structure, so scale_disagrees, not saturation_masks_error.
        let raw = Array2::from_shape_fn((96, 80), |(y, _)| if y < 16 { 1.0 } else { 0.3 });
        let pred = Array2::from_shape_fn((96, 80), |(y, x)| if y < 16 { 1.0 } else if ((y - 16) / 16) * 5 + x / 16 < 15 { 0.36 } else { 0.21 });
        let (m, valid, ps, rs) = metrics_of(&pred, &raw);
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert_eq!(u.n_saturated, 16 * 80);
        assert!((u.ratio_comparable.unwrap() - 1.0).abs() < 1e-12);
        let a = assess(&m, &u);
        assert_eq!(a.tier, Tier::C);
        assert_eq!(a.flag.unwrap().kind, FlagKind::ScaleDisagrees);
    }

    #[test]
    fn evidence_counts_outside_saturated_and_dark_pixels_apart() {
        // A 100×100 frame whose valid pixels are a disc of radius 40 (an image circle); inside
        // it a 20-row band through the centre is saturated in both frames and rows 20–29 are
        // dark (below the noise floor); the rest is a 14 % bias, so the clipped ratio reads
        // ≈ 1.05 while the comparable pixels say 1.14. Every count is checked against a direct
        // count of the masks.
        let (h, w) = (100usize, 100usize);
        let inside = |y: usize, x: usize| (y as f64 + 0.5 - 50.0).powi(2) + (x as f64 + 0.5 - 50.0).powi(2) <= 1600.0;
        let valid = Array2::from_shape_fn((h, w), |(y, x)| inside(y, x));
        let raw = Array2::from_shape_fn((h, w), |(y, _)| match y {
            40..=59 => 1.0,
            20..=29 => 1e-6,
            _ => 0.3,
        });
        let pred = Array2::from_shape_fn((h, w), |(y, x)| if (40..=59).contains(&y) { 1.0 } else { 1.14 * raw[(y, x)] });
        let (ps, rs) = (pred.mapv(|v| v >= 1.0), raw.mapv(|v| v >= 1.0));
        let opts = CompareOptions::default();
        assert!(1.14e-6 < opts.noise_floor, "the dark rows must be below the floor");
        let m = super::super::compare_frames(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &opts).unwrap();
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &opts);
        let count = |f: &dyn Fn(usize, usize) -> bool| (0..h).flat_map(|y| (0..w).map(move |x| (y, x))).filter(|&(y, x)| inside(y, x) && f(y, x)).count();
        let (sat, dark) = (count(&|y, _| (40..=59).contains(&y)), count(&|y, _| (20..=29).contains(&y)));
        let n_valid = count(&|_, _| true);
        assert_eq!((u.n_pixels, u.n_valid, u.n_saturated, u.n_dark, u.n_unclipped), (h * w, n_valid, sat, dark, n_valid - sat - dark));
        assert_eq!(u.n_valid, m.n_valid);
        assert_eq!(u.counts(), format!("{} of 10000 pixels are comparable: {} outside the view or invalid, {sat} saturated in either frame, {dark} below the noise floor in either frame", n_valid - sat - dark, h * w - n_valid));
        let f = assess(&m, &u).flag.unwrap();
        assert_eq!(f.kind, FlagKind::SaturationMasksError);
        assert!(f.evidence.contains(&u.counts()), "{}", f.evidence);
    }

    #[test]
    fn a_dark_frame_without_an_unclipped_scale_is_not_called_saturated() {
        // Everything below the noise floor but one saturated pixel in both: no unclipped scale
        // (inconclusive), and what is missing is light, not headroom.
        let mut raw = Array2::from_elem((32, 32), 1e-7);
        raw[(0, 0)] = 1.0;
        let pred = raw.clone();
        let (m, valid, ps, rs) = metrics_of(&pred, &raw);
        let u = unclipped_scale(pred.view(), raw.view(), valid.view(), ps.view(), rs.view(), &CompareOptions::default());
        assert_eq!((u.scale, u.n_saturated, u.n_dark), (None, 1, 1023));
        let a = assess(&m, &u);
        assert_eq!(a.tier, Tier::Inconclusive);
        let f = a.flag.unwrap();
        assert_eq!(f.kind, FlagKind::ScaleDisagrees);
        assert!(f.evidence.contains("below the noise floor") && !f.evidence.contains("ND filter"), "{}", f.evidence);
    }
}
