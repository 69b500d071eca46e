//! QA flags: why a prediction and a raw frame may disagree, each with its evidence.
//!
//! Detectors are pure functions of arrays and numbers; the harness gathers their inputs.
//! [`FlagKind::ALL`] lists every kind (for glossaries and reports), and [`thresholds`] holds the
//! detectors' thresholds. The two flags of the verdict rule (`saturation_masks_error`,
//! `scale_disagrees`) are raised by [`super::unclipped::assess`], which uses this module; this
//! module uses nothing of `unclipped`, so the dependency is one-way.

use ndarray::{ArrayView2, Axis};
use serde::{Deserialize, Serialize};

/// Thresholds of the image-based QA flags (documented in the README), passed by the harness to
/// the detectors below.
pub mod thresholds {
    /// `sun_unresolved`: this many brightest pixels …
    pub const SUN_PIXELS: usize = 64;
    /// … carrying more than this share of E_v.
    pub const SUN_SHARE: f64 = 0.2;
    /// `clipped_hdri`: at least this many pixels at a channel's maximum …
    pub const PLATEAU_PIXELS: usize = 4;
    /// … which is more than this many times the median luminance.
    pub const PLATEAU_CONTRAST: f64 = 8.0;
    /// `nd_flat_field`: centre-to-corner change of pred/raw over this …
    pub const RADIAL_CHANGE: f64 = 0.03;
    /// … with the slope this many standard errors from 0.
    pub const RADIAL_T: f64 = 8.0;
    /// `misaligned`: search shifts up to this many (downsampled) pixels …
    pub const SHIFT_MAX: i64 = 3;
    /// … and flag when the best shift lowers the residual variance by this share.
    pub const SHIFT_GAIN: f64 = 0.25;
    /// Downsampled width of the alignment search.
    pub const SHIFT_WIDTH: usize = 160;
}

/// The kinds of QA flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlagKind {
    /// A source of few pixels carries a large share of the HDRI's illuminance.
    SunUnresolved,
    /// The HDRI's maximum is a plateau: the merge clipped the brightest source.
    ClippedHdri,
    /// The ratio map has a radial trend (ND flat-field or lens falloff).
    NdFlatField,
    /// The meter's class bound alone explains the disagreement.
    MeterPrecision,
    /// T, f_v or θ are ISO 12232 defaults, not measurements.
    LensDefaultsUsed,
    /// An exposure setting was not in the raw file's EXIF.
    ExifMissing,
    /// The raw white level was guessed, not read from the file.
    WhiteLevelGuessed,
    /// The raw histogram piles up at a level below the white level in use: the sensor clips
    /// earlier than the file says.
    WhiteLevelSuspect,
    /// The ratio map has structure: prediction and raw frame are not aligned.
    Misaligned,
    /// The stated input uncertainties (uncertainty budget) explain the disagreement.
    WithinUncertainty,
    /// A saturation-unit render had pixels above 1.0, clipped like the prediction.
    RenderClipped,
    /// Saturation hides an error: the scale over unsaturated pixels is in a worse tier than
    /// the clipped ratio, or there are no unsaturated pixels to tell.
    SaturationMasksError,
    /// The scale over the comparable pixels is in a worse tier than the clipped ratio (or
    /// cannot be measured) and saturation is not the reason: the ratio map is not one scale,
    /// or too few pixels are bright enough to compare.
    ScaleDisagrees,
}

impl FlagKind {
    /// Every kind, in declaration order (the order rows sort their flags in). A unit test
    /// (`all_lists_every_variant_once`) fails when a variant is added without being listed.
    pub const ALL: [FlagKind; 13] = [
        Self::SunUnresolved,
        Self::ClippedHdri,
        Self::NdFlatField,
        Self::MeterPrecision,
        Self::LensDefaultsUsed,
        Self::ExifMissing,
        Self::WhiteLevelGuessed,
        Self::WhiteLevelSuspect,
        Self::Misaligned,
        Self::WithinUncertainty,
        Self::RenderClipped,
        Self::SaturationMasksError,
        Self::ScaleDisagrees,
    ];

    /// Name as written in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::SunUnresolved => "sun_unresolved",
            Self::ClippedHdri => "clipped_hdri",
            Self::NdFlatField => "nd_flat_field",
            Self::MeterPrecision => "meter_precision",
            Self::LensDefaultsUsed => "lens_defaults_used",
            Self::ExifMissing => "exif_missing",
            Self::WhiteLevelGuessed => "white_level_guessed",
            Self::WhiteLevelSuspect => "white_level_suspect",
            Self::Misaligned => "misaligned",
            Self::WithinUncertainty => "within_uncertainty",
            Self::RenderClipped => "render_clipped",
            Self::SaturationMasksError => "saturation_masks_error",
            Self::ScaleDisagrees => "scale_disagrees",
        }
    }

    /// What the flag means, for the report.
    pub fn explanation(self) -> &'static str {
        match self {
            Self::SunUnresolved => "A small, very bright source (usually the sun) carries much of the panorama's illuminance but covers few pixels: its energy depends on how the HDRI sampled and merged it, and reprojection into the frame redistributes it.",
            Self::ClippedHdri => "The panorama's brightest pixels share one value: the bracket did not capture the source unclipped, so calibration to the meter scales the rest of the scene up to make up the missing energy and the prediction comes out too bright.",
            Self::NdFlatField => "The prediction/raw ratio changes with distance from the frame centre: an ND filter's flat-field error, or lens falloff the constant-q model does not include. The evidence says how much of the ratio map the radial trend explains; when it explains less than half, the map has other structure and a misaligned view or a wrong lens is the likelier cause.",
            Self::MeterPrecision => "The disagreement is within the meter class's stated precision: the meter alone can explain it.",
            Self::LensDefaultsUsed => "Lens transmission T, vignetting f_v and off-axis angle θ are ISO 12232 defaults (0.9, 0.98, 10°), not measured for this lens; real lenses differ by several percent.",
            Self::ExifMissing => "An exposure setting was missing from the raw file's EXIF and came from the manifest instead.",
            Self::WhiteLevelGuessed => "The raw white level was not in the file and was guessed; saturation and normalisation depend on it.",
            Self::WhiteLevelSuspect => "Many raw samples of a CFA channel pile up at one level below the white level the file states, with nothing recorded above: the sensor clips there. With the file's level the clipped pixels are not masked as saturated and every value is scaled by the wrong range. `white_level = \"auto\"` in the frame's manifest entry (or `--white-level auto`) develops the frame with the detected level (1.0 and the saturation mask at it); `white_level = N` sets it.",
            Self::WithinUncertainty => "The ratio lies inside the 95 % interval of the uncertainty budget: the stated uncertainties of the meter, the EXIF rounding of shutter and aperture, default lens factors, the white level, HDRI clipping and the measurement's own noise explain the overall ratio without any fault in the scale. It says nothing about the ratio map's structure: `misaligned`, `nd_flat_field` or a model term beyond the scale still name a fault there.",
            Self::RenderClipped => "The render (saturation units) had pixels above 1.0: a renderer does not clip, so they were clipped at 1.0 as the predicted sensor clips before the comparison.",
            Self::Misaligned => "The prediction matches the raw frame better after a shift: the view (yaw/pitch/roll, lens) in the manifest does not match where the camera pointed.",
            Self::SaturationMasksError => "Part of the frame is saturated, and the clipped ratio counts every pixel saturated in both frames as agreement, so it reads closer to 1 than the truth. Leaving the saturated pixels out moves the ratio into a worse tier, the scale measured over the pixels unsaturated in both frames is in that worse tier (or there are too few such pixels, most of the rest being saturated), and the tier is that worse one. Shorten the exposure or put an ND filter in front of the lens so that the frame's bright parts stay below saturation.",
            Self::ScaleDisagrees => "The scale measured over the comparable pixels (unsaturated in both frames, above the noise floor) is in a worse tier than the clipped ratio of sums, or cannot be measured, and saturation is not the reason: the ratio of sums over those same pixels already differs from their robust scale, so the pixels do not agree on one scale (a misaligned view, a wrong lens or projection, or a falloff or flare term; see `misaligned` and the explanation's model), or too few pixels are above the noise floor. The tier is the worse one. A change of exposure to avoid saturation would not help.",
        }
    }
}

/// A raised flag and the numbers behind it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flag {
    /// Which flag.
    pub kind: FlagKind,
    /// The evidence, in numbers.
    pub evidence: String,
}

impl Flag {
    /// A flag of `kind` with its evidence.
    pub fn new(kind: FlagKind, evidence: String) -> Self {
        Self { kind, evidence }
    }
}

/// `render_clipped`: `clipped` of a saturation-unit render's `pixels` had a channel above 1.0.
pub fn render_clipped(clipped: usize, pixels: usize) -> Option<Flag> {
    (clipped > 0).then(|| {
        let share = 100.0 * clipped as f64 / pixels.max(1) as f64;
        Flag::new(FlagKind::RenderClipped, format!("{clipped} of {pixels} render pixels ({share:.3} %) above 1.0 clipped at saturation"))
    })
}

/// `sun_unresolved`: the `pixels` largest contributions to E_v (luminance × row weight) carry
/// more than `share` of it.
///
/// `luminance` is the panorama's luminance (h, w), `row_weights` the integrator's weights.
pub fn sun_unresolved(luminance: ArrayView2<'_, f32>, row_weights: &[f64], pixels: usize, share: f64) -> Option<Flag> {
    let mut contributions: Vec<f64> = luminance
        .axis_iter(Axis(0))
        .zip(row_weights)
        .filter(|(_, &w)| w > 0.0)
        .flat_map(|(row, &w)| row.iter().map(move |&l| (l as f64 * w).max(0.0)).collect::<Vec<_>>())
        .collect();
    let total: f64 = contributions.iter().sum();
    if !(total > 0.0) || contributions.len() <= pixels {
        return None;
    }
    let k = pixels.min(contributions.len());
    contributions.select_nth_unstable_by(k - 1, |a, b| b.total_cmp(a));
    let top: f64 = contributions[..k].iter().sum();
    let frac = top / total;
    (frac > share).then(|| {
        Flag::new(
            FlagKind::SunUnresolved,
            format!(
                "the {k} brightest pixels ({:.4} % of the upper hemisphere) carry {:.1} % of E_v (threshold {:.0} %)",
                100.0 * k as f64 / contributions.len() as f64,
                100.0 * frac,
                100.0 * share
            ),
        )
    })
}

/// `clipped_hdri`: at least `min_pixels` pixels share a channel's maximum (within 1e-6
/// relative) and that maximum is over `min_contrast` × the median luminance (a uniform sky is a
/// plateau too, but not a clipped source).
pub fn clipped_hdri(rgb: ndarray::ArrayView3<'_, f32>, luminance: ArrayView2<'_, f32>, min_pixels: usize, min_contrast: f64) -> Option<Flag> {
    let mut lum: Vec<f32> = luminance.iter().copied().collect();
    if lum.is_empty() {
        return None;
    }
    let mid = lum.len() / 2;
    let median = *lum.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1 as f64;
    let mut best: Option<(usize, usize, f32)> = None;
    for c in 0..3 {
        let channel = rgb.index_axis(Axis(2), c);
        let max = channel.iter().copied().fold(f32::MIN, f32::max);
        if !(max > 0.0) || (max as f64) <= min_contrast * median.max(f64::MIN_POSITIVE) {
            continue;
        }
        let at_max = channel.iter().filter(|&&v| v as f64 >= max as f64 * (1.0 - 1e-6)).count();
        if at_max >= min_pixels && best.is_none_or(|(n, _, _)| at_max > n) {
            best = Some((at_max, c, max));
        }
    }
    best.map(|(n, c, max)| {
        Flag::new(
            FlagKind::ClippedHdri,
            format!(
                "{n} pixels share the maximum {max:.6e} of channel {} ({:.0}× the median luminance): a clipped plateau",
                ["R", "G", "B"][c],
                max as f64 / median.max(f64::MIN_POSITIVE)
            ),
        )
    })
}

/// Least-squares fit `log2 ratio = a + b ρ²` over the finite pixels of a log2-ratio map, ρ the
/// distance from the frame centre over the half-diagonal. Returns (a, b, standard error of b).
pub fn radial_trend(log2_ratio: ArrayView2<'_, f64>) -> Option<(f64, f64, f64)> {
    radial_fit(log2_ratio).map(|f| (f.a, f.b, f.se_b))
}

/// [`radial_trend`] with the share of the map's variance the trend explains (R²).
struct RadialFit {
    a: f64,
    b: f64,
    se_b: f64,
    r2: f64,
}

fn radial_fit(log2_ratio: ArrayView2<'_, f64>) -> Option<RadialFit> {
    let (h, w) = log2_ratio.dim();
    let (cy, cx) = ((h as f64 - 1.0) / 2.0, (w as f64 - 1.0) / 2.0);
    let half_diag2 = cx * cx + cy * cy;
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut points = Vec::new();
    for ((y, x), &v) in log2_ratio.indexed_iter() {
        if v.is_finite() {
            let r2 = ((y as f64 - cy).powi(2) + (x as f64 - cx).powi(2)) / half_diag2.max(1.0);
            n += 1.0;
            sx += r2;
            sy += v;
            sxx += r2 * r2;
            sxy += r2 * v;
            points.push((r2, v));
        }
    }
    let denom = n * sxx - sx * sx;
    if n < 10.0 || denom.abs() < 1e-12 * n * n {
        return None;
    }
    let b = (n * sxy - sx * sy) / denom;
    let a = (sy - b * sx) / n;
    let rss: f64 = points.iter().map(|(x, y)| (y - a - b * x).powi(2)).sum();
    let mean = sy / n;
    let tss: f64 = points.iter().map(|(_, y)| (y - mean).powi(2)).sum();
    let sigma2 = rss / (n - 2.0);
    let se_b = (sigma2 * n / denom).sqrt();
    let r2 = if tss > 0.0 { (1.0 - rss / tss).clamp(0.0, 1.0) } else { 1.0 };
    Some(RadialFit { a, b, se_b, r2 })
}

/// Below this share of the ratio map's variance explained by the radial trend, `nd_flat_field`'s
/// evidence says the map is mostly not radial: a flat-field error or lens falloff is a smooth
/// radial field and explains most of the map (the default dataset's `nd-flat-field` and
/// `vignetting-cos4` captures), a misaligned view leaves most of it unexplained.
pub const RADIAL_R2_STRUCTURE: f64 = 0.5;

/// `nd_flat_field`: the ratio changes by more than `min_change` (relative) from centre to
/// corner and the slope is at least `min_t` standard errors from zero. The evidence gives the
/// share of the ratio map's variance the trend explains; below [`RADIAL_R2_STRUCTURE`] it says
/// that the rest of the map is not radial (misalignment or a wrong lens being likelier).
pub fn nd_flat_field(log2_ratio: ArrayView2<'_, f64>, nd_stops: f64, min_change: f64, min_t: f64) -> Option<Flag> {
    let RadialFit { b, se_b: se, r2, .. } = radial_fit(log2_ratio)?;
    let change = 2f64.powf(b) - 1.0;
    let t = if se > 0.0 { b.abs() / se } else { f64::INFINITY };
    (change.abs() > min_change && t >= min_t).then(|| {
        let cause = if r2 < RADIAL_R2_STRUCTURE {
            "most of the ratio map is not radial: a misaligned view or a wrong lens is likelier than a flat-field or falloff error (see `misaligned`)".to_string()
        } else if nd_stops > 0.0 {
            format!("the frame was taken through {nd_stops} stops of ND: flat-field error suspected")
        } else {
            "no ND filter recorded: lens falloff or a flat-field error".to_string()
        };
        let t_text = if t.is_finite() { format!("{t:.0}") } else { "∞ (exact fit)".to_string() };
        Flag::new(
            FlagKind::NdFlatField,
            format!(
                "pred/raw changes by {:+.1} % from centre to corner (slope {b:.4} ± {se:.4} log2 per ρ², t = {t_text}; the trend explains {:.0} % of the ratio map's variance); {cause}",
                100.0 * change,
                100.0 * r2
            ),
        )
    })
}

/// `meter_precision`: |ratio − 1| is within the meter class bound.
///
/// This looks at the clipped ratio only; [`meter_precision_of`] also asks the unclipped scale,
/// which saturation cannot pull towards 1.
pub fn meter_precision(clipped_ratio: f64, class: Option<crate::manifest::MeterClass>) -> Option<Flag> {
    meter_precision_of(clipped_ratio, None, class)
}

/// `meter_precision` when both the clipped ratio and, if there is one, the scale over the pixels
/// unsaturated in both frames (`scale_unclipped`, [`super::unclipped`]) are within the meter
/// class bound: a clipped ratio squeezed towards 1 by saturation must not claim that the meter
/// explains a disagreement the unclipped scale shows is larger (as `within_uncertainty` asks
/// both numbers, [`crate::explain::budget::within_uncertainty`]).
pub fn meter_precision_of(clipped_ratio: f64, scale_unclipped: Option<f64>, class: Option<crate::manifest::MeterClass>) -> Option<Flag> {
    let class = class?;
    let bound = class.bound() + 1e-12;
    let d = (clipped_ratio - 1.0).abs();
    let du = scale_unclipped.map(|s| (s - 1.0).abs());
    (d <= bound && du.is_none_or(|du| du <= bound)).then(|| {
        let unclipped = du.map_or(String::new(), |du| format!(" (scale_unclipped: {:.1} %)", 100.0 * du));
        Flag::new(
            FlagKind::MeterPrecision,
            format!("the {:.1} % disagreement{unclipped} is within the class {class:?} meter's ±{:.0} %", 100.0 * d, 100.0 * class.bound()),
        )
    })
}

/// `misaligned`: the residual between the *structure* of prediction and raw frame (log
/// luminance minus its local mean over a (2·`HIGH_PASS_RADIUS`+1)² window) is smallest at a
/// non-zero shift of up to `max_shift` pixels, and that shift lowers it by more than `min_gain`.
///
/// Comparing high-passed maps matters: on a smooth sky a shifted prediction also mimics a
/// smooth gain change (an additive flare, a gradient), which is not misalignment.
/// Both maps are log2 luminance (NaN where not comparable), typically downsampled first.
pub fn misaligned(log_pred: ArrayView2<'_, f64>, log_raw: ArrayView2<'_, f64>, max_shift: i64, min_gain: f64, pixel_scale: f64) -> Option<Flag> {
    let (log_pred, log_raw) = (high_pass(log_pred, HIGH_PASS_RADIUS), high_pass(log_raw, HIGH_PASS_RADIUS));
    let (h, w) = log_raw.dim();
    let residual = |dy: i64, dx: i64| -> Option<f64> {
        let mut diffs = Vec::new();
        for y in 0..h as i64 {
            let ys = y + dy;
            if ys < 0 || ys >= h as i64 {
                continue;
            }
            for x in 0..w as i64 {
                let xs = x + dx;
                if xs < 0 || xs >= w as i64 {
                    continue;
                }
                let (p, r) = (log_pred[(ys as usize, xs as usize)], log_raw[(y as usize, x as usize)]);
                if p.is_finite() && r.is_finite() {
                    diffs.push(p - r);
                }
            }
        }
        if diffs.len() < 16 {
            return None;
        }
        let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        Some(diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / diffs.len() as f64)
    };
    let at_zero = residual(0, 0)?;
    // Below this residual variance (a 1 % rms structure difference, in log2) there is nothing
    // to align, and a relative gain would compare rounding.
    if at_zero < MIN_STRUCTURE_VARIANCE {
        return None;
    }
    let mut best = (0i64, 0i64, at_zero);
    for dy in -max_shift..=max_shift {
        for dx in -max_shift..=max_shift {
            if let Some(r) = residual(dy, dx) {
                if r < best.2 {
                    best = (dy, dx, r);
                }
            }
        }
    }
    let gain = if at_zero > 0.0 { 1.0 - best.2 / at_zero } else { 0.0 };
    ((best.0, best.1) != (0, 0) && gain > min_gain).then(|| {
        // A best shift at the edge of the search is a bound, not a measurement: the offset may
        // be larger (a yaw error of tens of degrees moves the scene by far more than the search).
        let at_limit = best.0.abs() == max_shift || best.1.abs() == max_shift;
        let limit = if at_limit {
            format!(", the edge of the ±{:.0} px search: the true offset is at least this large", max_shift as f64 * pixel_scale)
        } else {
            String::new()
        };
        Flag::new(
            FlagKind::Misaligned,
            format!(
                "residual variance of log2 luminance falls {:.0} % when the prediction is shifted by ({:+.0}, {:+.0}) px (x, y) at full frame resolution{limit}",
                100.0 * gain,
                best.1 as f64 * pixel_scale,
                best.0 as f64 * pixel_scale
            ),
        )
    })
}

/// `misaligned` on a predicted and a raw luminance frame: both are reduced to log2 luminance
/// maps at most `width` px wide (box means over f × f blocks, f = ⌈frame width / `width`⌉, of
/// pixels valid, unsaturated and above `floor` in both; NaN for a block with any other pixel)
/// and passed to [`misaligned`] with `max_shift` and `min_gain`, shifts reported at full
/// resolution.
#[allow(clippy::too_many_arguments)]
pub fn misaligned_frames(
    pred: ArrayView2<'_, f64>,
    raw: ArrayView2<'_, f64>,
    valid: ArrayView2<'_, bool>,
    sat: ArrayView2<'_, bool>,
    floor: f64,
    width: usize,
    max_shift: i64,
    min_gain: f64,
) -> Option<Flag> {
    let (h, w) = raw.dim();
    let f = w.div_ceil(width.max(1)).max(1);
    let (dh, dw) = (h / f, w / f);
    if dh < 8 || dw < 8 {
        return None;
    }
    let down = |img: ArrayView2<'_, f64>| {
        ndarray::Array2::from_shape_fn((dh, dw), |(y, x)| {
            let (mut s, mut n) = (0.0, 0usize);
            for yy in y * f..(y + 1) * f {
                for xx in x * f..(x + 1) * f {
                    let (p, r) = (pred[(yy, xx)], raw[(yy, xx)]);
                    if valid[(yy, xx)] && !sat[(yy, xx)] && p < 1.0 && p > floor && r > floor {
                        s += img[(yy, xx)];
                        n += 1;
                    }
                }
            }
            if n == f * f {
                (s / n as f64).log2()
            } else {
                f64::NAN
            }
        })
    };
    let (lp, lr) = (down(pred), down(raw));
    misaligned(lp.view(), lr.view(), max_shift, min_gain, f as f64)
}

/// Smallest residual structure variance (log2², i.e. (0.0144 log2 = 1 %)²) worth aligning.
pub const MIN_STRUCTURE_VARIANCE: f64 = 0.0144 * 0.0144;

/// Half-width of the local-mean window of [`misaligned`]'s high-pass filter, pixels.
pub const HIGH_PASS_RADIUS: usize = 3;

/// `map` minus the mean of its (2r+1)² window; NaN where the window leaves the map or holds a
/// NaN (a truncated window would turn a smooth slope into a one-sided bias that looks like
/// structure).
pub fn high_pass(map: ArrayView2<'_, f64>, r: usize) -> ndarray::Array2<f64> {
    let (h, w) = map.dim();
    ndarray::Array2::from_shape_fn((h, w), |(y, x)| {
        if y < r || x < r || y + r >= h || x + r >= w {
            return f64::NAN;
        }
        let mut sum = 0.0;
        for yy in y - r..=y + r {
            for xx in x - r..=x + r {
                sum += map[(yy, xx)];
            }
        }
        let mean = sum / ((2 * r + 1) * (2 * r + 1)) as f64;
        map[(y, x)] - mean
    })
}

/// Flags that come straight from the inputs rather than the images.
///
/// `lens_defaults_used`: the lens parameters not given, with the ISO 12232 default used for each
/// (only those: a measured T is not reported as defaulted).
pub fn lens_defaults_used(transmission: Option<f64>, vignetting: Option<f64>, off_axis_deg: Option<f64>) -> Option<Flag> {
    let d = crate::photometry::exposure::LensParameters::default();
    let missing: Vec<(&str, String)> = [
        ("T", transmission, format!("T = {}", d.transmission)),
        ("f_v", vignetting, format!("f_v = {}", d.vignetting)),
        ("θ", off_axis_deg, format!("θ = {}°", d.off_axis_deg)),
    ]
    .into_iter()
    .filter(|(_, v, _)| v.is_none())
    .map(|(n, _, default)| (n, default))
    .collect();
    (!missing.is_empty()).then(|| {
        let names: Vec<&str> = missing.iter().map(|m| m.0).collect();
        let defaults: Vec<&str> = missing.iter().map(|m| m.1.as_str()).collect();
        Flag::new(FlagKind::LensDefaultsUsed, format!("{} not measured: ISO 12232 defaults used ({})", names.join(", "), defaults.join(", ")))
    })
}

/// `exif_missing`: the named settings came from the manifest because the file lacked them.
pub fn exif_missing(settings: &[&str]) -> Option<Flag> {
    (!settings.is_empty()).then(|| Flag::new(FlagKind::ExifMissing, format!("{} not in the raw file's EXIF; taken from the manifest", settings.join(", "))))
}

/// One channel's clipping plateau, as [`white_level_suspect`] reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateauEvidence<'a> {
    /// Channel name (R, G, B).
    pub channel: &'a str,
    /// Lowest and highest raw code of the pile-up.
    pub level: u32,
    pub top: u32,
    /// Share of the channel's samples at or above `level`.
    pub share: f64,
}

/// `white_level_suspect`: clipping plateaus were found below `nominal` (the level the search
/// was made under, normally the file's; see [`crate::raw::white_level::detect_plateau`]).
/// Evidence: each channel's observed level, its ratio to `nominal` and its share of samples,
/// and the level the frame was developed with (`used`, `used_source`).
pub fn white_level_suspect(plateaus: &[PlateauEvidence<'_>], nominal: u32, used: u32, used_source: &str) -> Option<Flag> {
    if plateaus.is_empty() {
        return None;
    }
    let observed = plateaus.iter().map(|p| p.level).min().unwrap_or(nominal);
    let channels: Vec<String> = plateaus
        .iter()
        .map(|p| {
            let span = if p.top == p.level { p.level.to_string() } else { format!("{}–{}", p.level, p.top) };
            format!("{} at {span} ({:.2} % of its samples)", p.channel, 100.0 * p.share)
        })
        .collect();
    Some(Flag::new(
        FlagKind::WhiteLevelSuspect,
        format!(
            "observed clipping level {observed} = {:.4} × the nominal white level {nominal}: {}, nothing recorded above; developed with white level {used} ({used_source})",
            observed as f64 / nominal.max(1) as f64,
            channels.join(", ")
        ),
    ))
}

/// [`white_level_suspect`] of a developed frame's white-level choice (the plateaus
/// [`crate::raw::white_level::detect_plateau`] found below the file's level).
pub fn white_level_flag(wl: &crate::raw::WhiteLevelUsed) -> Option<Flag> {
    let evidence: Vec<PlateauEvidence<'_>> = wl
        .detection
        .plateaus
        .iter()
        .map(|p| PlateauEvidence { channel: p.channel_name(), level: p.level, top: p.top, share: p.share() })
        .collect();
    white_level_suspect(&evidence, wl.detection.nominal, wl.level, &wl.source)
}

/// `white_level_guessed`, with the level used.
pub fn white_level_guessed(guessed: bool, white_level: Option<f64>) -> Option<Flag> {
    guessed.then(|| {
        Flag::new(
            FlagKind::WhiteLevelGuessed,
            match white_level {
                Some(w) => format!("white level {w} is a guess, not read from the file"),
                None => "white level is a guess, not read from the file".to_string(),
            },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, Array3};

    #[test]
    fn white_level_suspect_reports_observed_and_nominal_levels_and_share() {
        assert!(white_level_suspect(&[], 16383, 16383, "file").is_none());
        let p = [PlateauEvidence { channel: "G", level: 15236, top: 15236, share: 0.25 }, PlateauEvidence { channel: "R", level: 15230, top: 15240, share: 0.1 }];
        let f = white_level_suspect(&p, 16383, 16383, "file").unwrap();
        assert_eq!(f.kind, FlagKind::WhiteLevelSuspect);
        assert!(f.evidence.starts_with("observed clipping level 15230 = 0.9296 × the nominal white level 16383"), "{}", f.evidence);
        assert!(f.evidence.contains("G at 15236 (25.00 %") && f.evidence.contains("R at 15230–15240 (10.00 %"), "{}", f.evidence);
    }

    #[test]
    fn sun_flag_needs_a_concentrated_source() {
        let h = 64;
        let mut lum = Array2::<f32>::ones((h, 2 * h));
        let weights = crate::photometry::IlluminanceMethod::Exact.row_weights(h, 2 * h);
        assert!(sun_unresolved(lum.view(), &weights, 16, 0.2).is_none());
        lum[(10, 20)] = 1e6; // one pixel with 1e6 × the sky
        let f = sun_unresolved(lum.view(), &weights, 16, 0.2).unwrap();
        assert_eq!(f.kind, FlagKind::SunUnresolved);
    }

    #[test]
    fn plateau_flag_ignores_uniform_skies() {
        let mut rgb = Array3::<f32>::ones((8, 16, 3));
        let lum = Array2::<f32>::ones((8, 16));
        assert!(clipped_hdri(rgb.view(), lum.view(), 4, 4.0).is_none());
        for x in 0..6 {
            rgb[(1, x, 1)] = 500.0;
        }
        let f = clipped_hdri(rgb.view(), lum.view(), 4, 4.0).unwrap();
        assert!(f.evidence.starts_with("6 pixels"), "{}", f.evidence);
    }

    #[test]
    fn radial_trend_recovers_a_known_slope() {
        // log2 ratio = 0.1 + 0.3 ρ² exactly: the fit returns it with ~zero standard error.
        let (h, w) = (41usize, 61usize);
        let (cy, cx) = (20.0, 30.0);
        let d2 = cx * cx + cy * cy;
        let map = Array2::from_shape_fn((h, w), |(y, x)| 0.1 + 0.3 * ((y as f64 - cy).powi(2) + (x as f64 - cx).powi(2)) / d2);
        let (a, b, se) = radial_trend(map.view()).unwrap();
        assert!((a - 0.1).abs() < 1e-12 && (b - 0.3).abs() < 1e-12 && se < 1e-9);
        assert!(nd_flat_field(map.view(), 3.0, 0.02, 5.0).is_some());
        let flat = Array2::from_elem((h, w), 0.2);
        assert!(nd_flat_field(flat.view(), 3.0, 0.02, 5.0).is_none());
    }

    #[test]
    fn misalignment_finds_the_shift() {
        let (h, w) = (40usize, 50usize);
        // Texture finer than the high-pass window (periods 7–12 px), as edges in a real scene are.
        let scene = |y: f64, x: f64| (0.9 * x).sin() + (0.7 * y).cos() + (0.5 * (x + y)).sin();
        let raw = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64, x as f64));
        let pred = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64 - 2.0, x as f64 + 1.0));
        let f = misaligned(pred.view(), raw.view(), 3, 0.2, 1.0).unwrap();
        assert!(f.evidence.contains("(-1, +2)"), "{}", f.evidence);
        assert!(misaligned(raw.view(), raw.view(), 3, 0.2, 1.0).is_none());
    }

    #[test]
    fn misaligned_frames_finds_a_shift_at_full_resolution() {
        // A 320×200 frame (downsampled 2× to 160 px) whose prediction is the raw scene shifted
        // by (x −2, y +4) px: the search finds (−1, +2) downsampled pixels and reports (−2, +4).
        let (h, w) = (200usize, 320usize);
        let scene = |y: f64, x: f64| 0.3 + 0.1 * ((0.45 * x).sin() + (0.35 * y).cos() + (0.25 * (x + y)).sin());
        let raw = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64, x as f64));
        let pred = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64 - 4.0, x as f64 + 2.0));
        let valid = Array2::from_elem((h, w), true);
        let sat = Array2::from_elem((h, w), false);
        let f = misaligned_frames(pred.view(), raw.view(), valid.view(), sat.view(), 1e-4, 160, 3, 0.25).unwrap();
        assert!(f.evidence.contains("(-2, +4)"), "{}", f.evidence);
        assert!(misaligned_frames(raw.view(), raw.view(), valid.view(), sat.view(), 1e-4, 160, 3, 0.25).is_none());
    }

    #[test]
    fn a_smooth_gain_field_is_not_misalignment() {
        // A smooth vertical gradient whose prediction differs by a level that follows the
        // gradient (what an additive flare does): shifting it would fit the log residual, but
        // there is no structure to align, so no flag.
        let (h, w) = (60usize, 90usize);
        let raw = Array2::from_shape_fn((h, w), |(y, _)| (1.0 + 0.02 * y as f64).log2());
        let pred = Array2::from_shape_fn((h, w), |(y, _)| (1.0 + 0.02 * y as f64 + 0.3).log2());
        assert!(misaligned(pred.view(), raw.view(), 3, 0.2, 1.0).is_none());
    }

    /// Maps each kind to its place in `ALL` by a match with no wildcard: adding a variant
    /// without listing it fails to compile here, and listing it in the wrong place or twice
    /// fails the assertions.
    fn index(kind: FlagKind) -> usize {
        match kind {
            FlagKind::SunUnresolved => 0,
            FlagKind::ClippedHdri => 1,
            FlagKind::NdFlatField => 2,
            FlagKind::MeterPrecision => 3,
            FlagKind::LensDefaultsUsed => 4,
            FlagKind::ExifMissing => 5,
            FlagKind::WhiteLevelGuessed => 6,
            FlagKind::WhiteLevelSuspect => 7,
            FlagKind::Misaligned => 8,
            FlagKind::WithinUncertainty => 9,
            FlagKind::RenderClipped => 10,
            FlagKind::SaturationMasksError => 11,
            FlagKind::ScaleDisagrees => 12,
        }
    }

    #[test]
    fn all_lists_every_variant_once_in_declaration_order() {
        for (i, &k) in FlagKind::ALL.iter().enumerate() {
            assert_eq!(index(k), i, "{k:?} is at {i} in ALL");
        }
        // Declaration order is the derived Ord (rows sort their flags by it).
        assert!(FlagKind::ALL.windows(2).all(|w| w[0] < w[1]));
        // Names are unique and round-trip through serde.
        let names: std::collections::BTreeSet<&str> = FlagKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(names.len(), FlagKind::ALL.len());
        for k in FlagKind::ALL {
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{}\"", k.name()));
            assert!(!k.explanation().is_empty());
        }
    }

    #[test]
    fn lens_defaults_evidence_lists_only_the_defaults_used() {
        let f = lens_defaults_used(None, None, None).unwrap();
        assert_eq!(f.evidence, "T, f_v, θ not measured: ISO 12232 defaults used (T = 0.9, f_v = 0.98, θ = 10°)");
        let f = lens_defaults_used(Some(0.85), None, Some(0.0)).unwrap();
        assert_eq!(f.evidence, "f_v not measured: ISO 12232 defaults used (f_v = 0.98)");
        assert!(lens_defaults_used(Some(0.85), Some(1.0), Some(0.0)).is_none());
    }

    #[test]
    fn meter_precision_of_asks_the_unclipped_scale_too() {
        let b = Some(crate::manifest::MeterClass::B); // ±10 %
        assert!(meter_precision_of(1.066, None, b).is_some());
        // Saturation squeezed the clipped ratio to 1.066 while the unclipped scale is 1.14: the
        // meter's ±10 % does not explain a 14 % disagreement.
        assert!(meter_precision_of(1.066, Some(1.14), b).is_none());
        let f = meter_precision_of(1.03, Some(1.04), b).unwrap();
        assert!(f.evidence.contains("3.0 % disagreement (scale_unclipped: 4.0 %)"), "{}", f.evidence);
        assert_eq!(meter_precision(1.03, b).unwrap().evidence, "the 3.0 % disagreement is within the class B meter's ±10 %");
    }

    #[test]
    fn a_shift_at_the_edge_of_the_search_is_reported_as_a_bound() {
        // The prediction is the scene moved by 5 px; the search reaches 3. The texture's periods
        // (14–20 px) exceed twice the distance from the true shift to the far edge of the search,
        // so the residual falls monotonically towards the true shift: the best x shift is at the
        // search's edge (−3; a numpy replica of the search gives (−3, −1), gain 80 %), and the
        // evidence says the offset is at least that.
        let (h, w) = (48usize, 64usize);
        let scene = |y: f64, x: f64| (x / 2.3).sin() + (x / 3.1 + y / 5.0).sin() + (y / 2.9).cos();
        let raw = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64, x as f64));
        let far = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64, x as f64 + 5.0));
        let f = misaligned(far.view(), raw.view(), 3, 0.05, 1.0).unwrap();
        assert!(f.evidence.contains("shifted by (-3, "), "{}", f.evidence);
        assert!(f.evidence.contains("edge of the ±3 px search"), "{}", f.evidence);
        let near = Array2::from_shape_fn((h, w), |(y, x)| scene(y as f64, x as f64 + 1.0));
        let f = misaligned(near.view(), raw.view(), 3, 0.2, 1.0).unwrap();
        assert!(!f.evidence.contains("edge"), "{}", f.evidence);
    }

    #[test]
    fn nd_flat_field_evidence_says_when_the_map_is_mostly_not_radial() {
        let (h, w) = (41usize, 61usize);
        let (cy, cx) = (20.0, 30.0);
        let d2 = cx * cx + cy * cy;
        let rho2 = |y: usize, x: usize| ((y as f64 - cy).powi(2) + (x as f64 - cx).powi(2)) / d2;
        // A pure radial trend explains all of the map (R² = 1).
        let radial = Array2::from_shape_fn((h, w), |(y, x)| 0.3 * rho2(y, x));
        let f = nd_flat_field(radial.view(), 0.0, 0.02, 5.0).unwrap();
        assert!(f.evidence.contains("explains 100 %") && f.evidence.contains("no ND filter recorded"), "{}", f.evidence);
        // The same trend under a stripe pattern 4× its variance: still a significant slope, but
        // the evidence points at structure, not the ND.
        let striped = Array2::from_shape_fn((h, w), |(y, x)| 0.3 * rho2(y, x) + if (x / 3) % 2 == 0 { 0.2 } else { -0.2 });
        let f = nd_flat_field(striped.view(), 3.0, 0.02, 5.0).unwrap();
        assert!(f.evidence.contains("most of the ratio map is not radial") && !f.evidence.contains("stops of ND"), "{}", f.evidence);
    }
}
