//! Metrics of the disagreement between a predicted and a raw frame.

use ndarray::{ArrayView2, Zip};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::CompareError;
use crate::numeric::type8_quantiles;

/// Accuracy tier of a clipped-luminance ratio r, by |r − 1|: A ≤ 5 %, B ≤ 10 %, C ≤ 25 %,
/// else Fail. (Calibrated HDR luminance is typically good to 5–8 %; DIN 5032-7 meter classes
/// allow 3/5/10/20 %; EXIF apertures are rounded by up to ±5 %, shutter speeds by up to 6.7 %.)
///
/// Tiers are ordered from best to worst: A < B < C < Inconclusive < Fail.
/// `Inconclusive` is never a ratio's tier: it is the verdict's tier when no pixel is unsaturated
/// in both frames, so the error clipping may hide cannot be bounded ([`super::unclipped`]).
/// It sits below Fail because clipping only pulls the clipped ratio towards 1: a clipped ratio
/// that already fails proves the capture fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, Hash)]
pub enum Tier {
    A,
    B,
    C,
    #[serde(rename = "inconclusive")]
    Inconclusive,
    #[serde(rename = "fail")]
    Fail,
}

impl Tier {
    /// The tier of ratio `r`.
    pub fn of_ratio(r: f64) -> Tier {
        // Bounds are inclusive up to 1e-12 so that a ratio written as 1.05 (whose f64
        // difference from 1 is 0.05000000000000004) is tier A, as a reader expects.
        let d = (r - 1.0).abs() - 1e-12;
        if !d.is_finite() {
            Tier::Fail
        } else if d <= 0.05 {
            Tier::A
        } else if d <= 0.10 {
            Tier::B
        } else if d <= 0.25 {
            Tier::C
        } else {
            Tier::Fail
        }
    }

    /// Name as written in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Tier::A => "A",
            Tier::B => "B",
            Tier::C => "C",
            Tier::Inconclusive => "inconclusive",
            Tier::Fail => "fail",
        }
    }

    /// Parses `A`, `B`, `C` (case-insensitive): the tiers a run may require.
    pub fn from_name(s: &str) -> Option<Tier> {
        match s.to_ascii_uppercase().as_str() {
            "A" => Some(Tier::A),
            "B" => Some(Tier::B),
            "C" => Some(Tier::C),
            _ => None,
        }
    }
}

/// Settings of [`compare_frames`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Bootstrap resamples for the ratio CI.
    pub bootstrap_samples: usize,
    /// Side of the square tiles resampled by the block bootstrap, pixels (tiles keep the
    /// spatial correlation of neighbouring pixels that a per-pixel bootstrap would ignore).
    pub tile: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Pixels darker than this (in saturation units) in either frame are left out of the
    /// log2 statistics (their ratio is noise).
    pub noise_floor: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            bootstrap_samples: 1000,
            tile: 16,
            seed: 0x1c5_c4ec,
            noise_floor: 1e-4,
        }
    }
}

/// The disagreement between a predicted and a raw frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Σ min(pred, 1) / Σ min(raw, 1) over valid pixels (1.14 = prediction 14 % brighter).
    pub clipped_ratio: f64,
    /// Mean of log2(pred / raw) over unclipped pixels above the noise floor.
    pub log2_mean: f64,
    /// Median of log2(pred / raw).
    pub log2_median: f64,
    /// Median absolute deviation of log2(pred / raw) from its median (unscaled).
    pub log2_mad: f64,
    /// 5th percentile of log2(pred / raw) (R type 8).
    pub log2_p05: f64,
    /// 95th percentile of log2(pred / raw) (R type 8).
    pub log2_p95: f64,
    /// Lower bound of the tile-bootstrap 95 % CI of `clipped_ratio`.
    pub ci_low: f64,
    /// Upper bound of the tile-bootstrap 95 % CI of `clipped_ratio`.
    pub ci_high: f64,
    /// Fraction of valid pixels saturated (≥ 1) in the prediction.
    pub frac_sat_pred: f64,
    /// Fraction of valid pixels saturated in the raw frame (any CFA site at the white level).
    pub frac_sat_raw: f64,
    /// Pixels valid in both frames.
    pub n_valid: usize,
    /// Pixels in the log2 statistics.
    pub n_log2: usize,
}

impl Metrics {
    /// Accuracy tier of the clipped ratio.
    pub fn tier(&self) -> Tier {
        Tier::of_ratio(self.clipped_ratio)
    }
}

/// Compares `pred` with `raw` (both luminance in saturation units, each computed from RGB
/// clipped per channel at 1.0 as a sensor clips) over `valid`, with each frame's saturation
/// mask (any channel at saturation).
///
/// Reference: clipped-luminance comparison of Mansencal, *Physical Lighting Quantities: Tying
/// Both Ends* (colour-science blog, 2016); bootstrap CI: Efron & Tibshirani (1993), §6
/// (percentile interval), resampling square tiles (Künsch 1989 block bootstrap).
pub fn compare_frames(
    pred: ArrayView2<'_, f64>,
    raw: ArrayView2<'_, f64>,
    valid: ArrayView2<'_, bool>,
    pred_saturated: ArrayView2<'_, bool>,
    raw_saturated: ArrayView2<'_, bool>,
    options: &CompareOptions,
) -> Result<Metrics, CompareError> {
    compare_frames_timed(pred, raw, valid, pred_saturated, raw_saturated, options).map(|(m, _)| m)
}

/// [`compare_frames`], also returning the wall seconds its bootstrap took (for the stage
/// timings of a run).
pub fn compare_frames_timed(
    pred: ArrayView2<'_, f64>,
    raw: ArrayView2<'_, f64>,
    valid: ArrayView2<'_, bool>,
    pred_saturated: ArrayView2<'_, bool>,
    raw_saturated: ArrayView2<'_, bool>,
    options: &CompareOptions,
) -> Result<(Metrics, f64), CompareError> {
    if pred.dim() != raw.dim() || valid.dim() != raw.dim() || raw_saturated.dim() != raw.dim() || pred_saturated.dim() != raw.dim() {
        return Err(CompareError::ShapeMismatch { pred: pred.dim(), raw: raw.dim() });
    }
    let (h, w) = raw.dim();
    let tile = options.tile.max(1);
    let (tiles_y, tiles_x) = (h.div_ceil(tile), w.div_ceil(tile));
    let mut tile_num = vec![0.0f64; tiles_y * tiles_x];
    let mut tile_den = vec![0.0f64; tiles_y * tiles_x];
    let (mut n_valid, mut sat_pred, mut sat_raw) = (0usize, 0usize, 0usize);
    let mut log2 = Vec::new();
    for ((y, x), &ok) in valid.indexed_iter() {
        if !ok {
            continue;
        }
        let (p, r) = (pred[(y, x)], raw[(y, x)]);
        if !(p.is_finite() && r.is_finite()) {
            continue;
        }
        n_valid += 1;
        let t = (y / tile) * tiles_x + x / tile;
        tile_num[t] += p.min(1.0);
        tile_den[t] += r.min(1.0);
        let p_sat = pred_saturated[(y, x)] || p >= 1.0;
        let r_sat = raw_saturated[(y, x)] || r >= 1.0;
        sat_pred += p_sat as usize;
        sat_raw += r_sat as usize;
        if !p_sat && !r_sat && p > options.noise_floor && r > options.noise_floor {
            log2.push((p / r).log2());
        }
    }
    if n_valid == 0 {
        return Err(CompareError::NoValidPixels);
    }
    let num: f64 = tile_num.iter().sum();
    let den: f64 = tile_den.iter().sum();
    if !(den > 0.0) {
        return Err(CompareError::BlackRaw);
    }
    let clipped_ratio = num / den;
    let bootstrap_start = std::time::Instant::now();
    let (ci_low, ci_high) = bootstrap_ratio_ci(&tile_num, &tile_den, options);
    let bootstrap_seconds = bootstrap_start.elapsed().as_secs_f64();
    let n_log2 = log2.len();
    let (log2_mean, log2_median, log2_mad, log2_p05, log2_p95) = if n_log2 == 0 {
        (f64::NAN, f64::NAN, f64::NAN, f64::NAN, f64::NAN)
    } else {
        let mean = log2.iter().sum::<f64>() / n_log2 as f64;
        let mut data = log2;
        let [median, p05, p95] = type8_quantiles(&mut data, [0.5, 0.05, 0.95]);
        let mut deviations: Vec<f64> = data.iter().map(|v| (v - median).abs()).collect();
        let [mad] = type8_quantiles(&mut deviations, [0.5]);
        (mean, median, mad, p05, p95)
    };
    Ok((Metrics {
        clipped_ratio,
        log2_mean,
        log2_median,
        log2_mad,
        log2_p05,
        log2_p95,
        ci_low,
        ci_high,
        frac_sat_pred: sat_pred as f64 / n_valid as f64,
        frac_sat_raw: sat_raw as f64 / n_valid as f64,
        n_valid,
        n_log2,
    }, bootstrap_seconds))
}

/// Percentile 95 % CI of Σnum/Σden when tiles are resampled with replacement.
fn bootstrap_ratio_ci(tile_num: &[f64], tile_den: &[f64], options: &CompareOptions) -> (f64, f64) {
    let used: Vec<(f64, f64)> = tile_num
        .iter()
        .zip(tile_den)
        .filter(|(_, &d)| d > 0.0)
        .map(|(&n, &d)| (n, d))
        .collect();
    if used.len() < 2 || options.bootstrap_samples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(options.seed);
    let mut ratios: Vec<f64> = (0..options.bootstrap_samples)
        .map(|_| {
            let (mut n, mut d) = (0.0, 0.0);
            for _ in 0..used.len() {
                let (tn, td) = used[rng.gen_range(0..used.len())];
                n += tn;
                d += td;
            }
            n / d
        })
        .collect();
    let [low, high] = type8_quantiles(&mut ratios, [0.025, 0.975]);
    (low, high)
}

/// Per-pixel log2(pred / raw) where both are unclipped and above the noise floor, NaN elsewhere
/// (the ratio heat map).
pub fn log2_ratio_map(
    pred: ArrayView2<'_, f64>,
    raw: ArrayView2<'_, f64>,
    valid: ArrayView2<'_, bool>,
    pred_saturated: ArrayView2<'_, bool>,
    raw_saturated: ArrayView2<'_, bool>,
    noise_floor: f64,
) -> ndarray::Array2<f64> {
    let mut out = ndarray::Array2::from_elem(raw.dim(), f64::NAN);
    Zip::from(&mut out)
        .and(pred)
        .and(raw)
        .and(valid)
        .and(pred_saturated)
        .and(raw_saturated)
        .for_each(|o, &p, &r, &v, &ps, &s| {
            if v && !s && !ps && p < 1.0 && r < 1.0 && p > noise_floor && r > noise_floor {
                *o = (p / r).log2();
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn tiers_follow_the_bounds() {
        assert_eq!(Tier::of_ratio(1.0), Tier::A);
        assert_eq!(Tier::of_ratio(1.05), Tier::A);
        assert_eq!(Tier::of_ratio(0.93), Tier::B);
        assert_eq!(Tier::of_ratio(1.14), Tier::C);
        assert_eq!(Tier::of_ratio(1.26), Tier::Fail);
        assert_eq!(Tier::of_ratio(f64::NAN), Tier::Fail);
    }

    #[test]
    fn uniform_bias_is_recovered_exactly() {
        // pred = 1.14 × raw everywhere, nothing clipped: ratio 1.14, log2 stats all log2(1.14),
        // MAD 0, and every bootstrap resample gives 1.14 too.
        let raw = Array2::from_shape_fn((40, 60), |(y, x)| 0.1 + 0.005 * (x + y) as f64);
        let pred = raw.mapv(|v| v * 1.14);
        let valid = Array2::from_elem(raw.dim(), true);
        let sat = Array2::from_elem(raw.dim(), false);
        let m = compare_frames(pred.view(), raw.view(), valid.view(), sat.view(), sat.view(), &CompareOptions::default()).unwrap();
        assert!((m.clipped_ratio - 1.14).abs() < 1e-12);
        assert!((m.log2_median - 1.14f64.log2()).abs() < 1e-12);
        assert!(m.log2_mad.abs() < 1e-12);
        assert!((m.ci_low - 1.14).abs() < 1e-12 && (m.ci_high - 1.14).abs() < 1e-12);
        assert_eq!(m.n_log2, 2400);
    }

    #[test]
    fn clipping_caps_both_sides_and_counts_saturation() {
        // Half the prediction is over-exposed at 2.0, the raw there is clipped at 1.0:
        // the clipped sums agree on that half.
        let raw = Array2::from_shape_fn((10, 10), |(_, x)| if x < 5 { 1.0 } else { 0.5 });
        let pred = Array2::from_shape_fn((10, 10), |(_, x)| if x < 5 { 2.0 } else { 0.55 });
        let valid = Array2::from_elem(raw.dim(), true);
        let sat = Array2::from_shape_fn((10, 10), |(_, x)| x < 5);
        let m = compare_frames(pred.view(), raw.view(), valid.view(), sat.view(), sat.view(), &CompareOptions::default()).unwrap();
        let expected = (50.0 * 1.0 + 50.0 * 0.55) / (50.0 * 1.0 + 50.0 * 0.5);
        assert!((m.clipped_ratio - expected).abs() < 1e-12);
        assert_eq!(m.frac_sat_pred, 0.5);
        assert_eq!(m.frac_sat_raw, 0.5);
        assert_eq!(m.n_log2, 50);
    }

    #[test]
    fn bootstrap_ci_brackets_a_noisy_ratio() {
        // Multiplicative noise of ±10 % around a 1.2 bias: the 95 % CI contains 1.2 and is narrow.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let raw = Array2::from_elem((128, 128), 0.3);
        let pred = raw.mapv(|v| v * 1.2 * (1.0 + 0.1 * (rng.gen::<f64>() * 2.0 - 1.0)));
        let valid = Array2::from_elem(raw.dim(), true);
        let sat = Array2::from_elem(raw.dim(), false);
        let m = compare_frames(pred.view(), raw.view(), valid.view(), sat.view(), sat.view(), &CompareOptions::default()).unwrap();
        assert!(m.ci_low < 1.2 && 1.2 < m.ci_high, "{m:?}");
        assert!(m.ci_high - m.ci_low < 0.01, "{m:?}");
    }

    #[test]
    fn empty_and_black_frames_are_errors() {
        let z = Array2::<f64>::zeros((4, 4));
        let none = Array2::from_elem((4, 4), false);
        let all = Array2::from_elem((4, 4), true);
        let o = CompareOptions::default();
        assert_eq!(compare_frames(z.view(), z.view(), none.view(), none.view(), none.view(), &o), Err(CompareError::NoValidPixels));
        assert_eq!(compare_frames(z.view(), z.view(), all.view(), none.view(), none.view(), &o), Err(CompareError::BlackRaw));
    }
}
