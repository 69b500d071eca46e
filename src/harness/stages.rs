//! One frame's check as named stages with typed outputs:
//! [`frame_inputs`] (the frame, its settings, the rendered view) → [`predict`] (the ISO 12232
//! exposure of the view) → [`compare_frame`] (metrics and ratio map) → [`explain_frame`]
//! (models and uncertainty budget) → [`assess`] (flags, unclipped scale, tier, verdict) → a
//! [`FrameResult`]. [`check_frame`] runs them for each calibration method; the frame's images
//! go to the [`FrameSink`], never to a file from here.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use super::capture::Panorama;
use super::setup::{setup_frame, FrameSetup};
use super::sink::{FrameImages, FrameSink};
use super::timing::Stages;
use super::{load_frame, LoadedFrame, RenderInfo};
use crate::compare::flags::{self, thresholds as th};
use crate::compare::{self, Flag, Metrics, Tier, UnclippedEvidence};
use crate::explain::{Explanation, Selection};
use crate::geometry::{adaptive_supersampling, render_view_distorted};
use crate::image::Image;
use crate::manifest::{Capture, FrameSpec, MeterClass};
use crate::photometry::IlluminanceMethod;
use crate::results::parameters::RunParameters;
use crate::results::{ResultRow, VERDICT_ERROR, VERDICT_FAIL, VERDICT_INCONCLUSIVE, VERDICT_PASS};

/// Most samples per pixel side when rendering the predicted frame; fewer are taken when the
/// frame's pixels are small against the HDRI's ([`adaptive_supersampling`]).
pub const RENDER_SUPERSAMPLING: usize = 4;

/// Stage 1: the frame, the settings it is predicted with, and the panorama rendered into its
/// view.
pub(super) struct FrameInputs {
    pub loaded: LoadedFrame,
    pub setup: FrameSetup,
    pub render: Option<RenderInfo>,
    /// The calibrated-to-be panorama in the frame's view (HDRI units).
    pub view: Image,
    /// Pixels the view sees whose four neighbours it sees too.
    pub valid: Array2<bool>,
    /// Normalised exposure per unit of HDRI value (ND filter included) and the flare offset.
    pub gain: f64,
    pub offset: f64,
    /// Flags of the panorama and the frame's inputs.
    pub flags: Vec<Flag>,
    /// The explanation's geometry (ln cos⁴θ, ρ²), when the explanation runs.
    pub geometry: Option<(Array2<f64>, Array2<f64>)>,
}

/// Stage 2: the predicted frame of one calibration scale.
pub(super) struct Prediction {
    /// Luminance, saturation units, clipped per channel at 1.0.
    pub luminance: Array2<f64>,
    pub saturated: Array2<bool>,
    /// The clipped channels, for the explanation.
    pub rgb: Option<Array3<f64>>,
}

/// Stage 3: the comparison of prediction and frame.
pub(super) struct FrameComparison {
    pub metrics: Metrics,
    /// log2(pred/raw) per pixel (NaN where not comparable).
    pub ratio_map: Array2<f64>,
}

/// Stage 4: the explanation, and the residual map of its selected model.
pub(super) struct FrameExplanation {
    pub explanation: Explanation,
    pub residual_map: Option<Array2<f64>>,
}

/// Stage 5: the verdict inputs.
pub(super) struct Assessment {
    pub flags: Vec<Flag>,
    pub unclipped: UnclippedEvidence,
    pub tier: Tier,
}

/// One frame × method checked.
pub(super) struct FrameResult {
    pub row: ResultRow,
}

/// Checks frame `index` of `capture` with every method of `params`: one row per method.
pub(super) fn check_frame(capture: &Capture, pano: &Panorama, index: usize, frame: &FrameSpec, base: &ResultRow, params: &RunParameters, sink: &dyn FrameSink, stages: &mut Stages) -> Result<Vec<ResultRow>, String> {
    let inputs = frame_inputs(capture, pano, index, frame, params, stages)?;
    let mut rows = Vec::new();
    let mut plot_files: Vec<String> = Vec::new();
    // The first method's selection and calibration scale: the next method's fits start there.
    let mut previous: Option<(Selection, f64)> = None;
    for (mi, &method) in params.methods.iter().enumerate() {
        let mut row = settings_row(base, method, &inputs.setup);
        let scale = match pano.illuminance(method) {
            Ok(e) if e > 0.0 => capture.spec.lux / e,
            Ok(e) => {
                rows.push(error_row(row, format!("HDRI upper-hemisphere illuminance is {e} by `{}`: cannot calibrate", method.name())));
                continue;
            }
            Err(e) => {
                rows.push(error_row(row, e));
                continue;
            }
        };
        row.scale = Some(scale);
        let weights = pano.image.colourspace.luminance_weights();
        let pred = stages.time("expose", || predict(&inputs, scale, weights, params.explain));
        let comparison = compare_frame(&inputs, &pred, frame, params, stages)?;
        let mut flags = stages.time("flags", || frame_flags(&inputs, &pred, &comparison, frame, params));
        let explained = inputs.geometry.as_ref().and_then(|g| {
            let seed = mix_seed(params.compare.seed, &capture.spec.id, index, mi);
            let warm = previous.as_ref().map(|(sel, prev_scale)| (sel, (prev_scale / scale).ln()));
            // Only the first method's frame is drawn, and only when plots are written.
            let draw = sink.wants_images() && mi == 0;
            let (explained, selection) = stages.time("explain", || explain_frame(&inputs, &pred, &comparison, g, warm, capture, pano, params, seed, draw));
            previous = selection.map(|s| (s, scale)).or(previous.take());
            Some(explained)
        });
        let assessment = assess(&inputs, &pred, &comparison, explained.as_ref().map(|e| &e.explanation), capture.spec.meter_class, &mut flags, params);
        let result = frame_result(row, &comparison.metrics, assessment, explained.as_ref().map(|e| e.explanation.clone()), params.require_tier);
        if sink.wants_images() && mi == 0 {
            let images = FrameImages { capture_id: &capture.spec.id, frame: index, method, predicted: &pred.luminance, raw: &inputs.loaded.luminance, valid: &inputs.valid, ratio_map: &comparison.ratio_map, explanation: result.row.explain.as_ref(), residual_map: explained.as_ref().and_then(|e| e.residual_map.as_ref()) };
            plot_files = stages.time("plots", || sink.frame(&images))?;
        }
        let mut row = result.row;
        row.plots = plot_files.clone();
        rows.push(row);
    }
    Ok(rows)
}

/// Stage 1 ([`FrameInputs`]): develops (or loads) the frame, picks its settings, renders the
/// panorama into its view and collects the input flags.
fn frame_inputs(capture: &Capture, pano: &Panorama, index: usize, frame: &FrameSpec, params: &RunParameters, stages: &mut Stages) -> Result<FrameInputs, String> {
    let key = format!("capture.frames[{index}]");
    let (mut loaded, render) = stages.time(&format!("develop_frame_{index}"), || match &frame.render {
        Some(_) => super::render_frame::load_render(frame, pano.image.colourspace, &capture.manifest, &key).map(|(l, i)| (l, Some(i))),
        None => load_frame(frame.file(), frame.white_level.unwrap_or_default()).map(|l| (l, None)),
    })?;
    let mut setup = setup_frame(frame, &loaded, &key)?;
    // A camera pixel integrates the scene over its footprint: average up to 4×4 samples per
    // pixel rather than point-sampling, which aliases small bright sources (+2.2 % on a clean
    // simulated frame of a real HDRI with point sampling, docs/validation/render.md), but no
    // more than the HDRI's resolution needs: sub-samples half an HDRI pixel apart.
    // One render per frame: the methods differ only by the calibration scale.
    let samples = adaptive_supersampling(&setup.camera, pano.image.pixels.dim().0, RENDER_SUPERSAMPLING);
    let (view, valid) = stages.time(&format!("render_view_{index}"), || {
        let profile = setup.profile.as_ref();
        let (mut view, valid) = render_view_distorted(&pano.image, &setup.camera, profile.and_then(|p| p.distortion.as_ref()), samples);
        // A profiled lens darkens the frame off axis before the sensor clips it.
        if let Some(factor) = profile.and_then(|p| p.vignetting.as_ref()) {
            for ((y, x, _), v) in view.pixels.indexed_iter_mut() {
                *v = (f64::from(*v) * factor[(y, x)]) as f32;
            }
        }
        (view, erode(&valid))
    });
    let gain = setup.exposure.luminance_gain() * 2f64.powf(-frame.nd_stops);
    let offset = setup.exposure.flare_offset();
    if let Some(info) = &render {
        super::render_frame::to_sensor_units(&mut loaded, info, gain, pano.image.colourspace.luminance_weights());
        setup.sources.push(info.camera_source.clone());
    }
    let mut flags: Vec<Flag> = pano.flags.clone();
    // A factor given in the manifest or replaced by a lens profile is not a default.
    let [t, fv, theta] = setup.lens_defaults;
    let lens = &setup.exposure.lens;
    let given = |default: bool, value: f64| (!default).then_some(value);
    flags.extend(flags::lens_defaults_used(given(t, lens.transmission), given(fv, lens.vignetting), given(theta, lens.off_axis_deg)));
    flags.extend(flags::exif_missing(&setup.exif_missing));
    flags.extend(flags::white_level_guessed(loaded.white_level_guessed, loaded.white_level));
    flags.extend(loaded.white_level_suspect.clone());
    if let Some(s) = &loaded.white_level_source {
        setup.sources.push(s.clone());
    }
    flags.extend(render.as_ref().and_then(|i| flags::render_clipped(i.clipped_pixels, i.pixels)));
    let geometry = params.explain.then(|| crate::explain::geometry_maps(&setup.camera));
    Ok(FrameInputs { loaded, setup, render, view, valid, gain, offset, flags, geometry })
}

/// Stage 2 ([`Prediction`]): the view exposed with the frame's settings at calibration `scale`.
fn predict(inputs: &FrameInputs, scale: f64, weights: [f64; 3], channels: bool) -> Prediction {
    let (luminance, saturated, rgb) = expose_view(&inputs.view, inputs.gain * scale, inputs.offset, weights, channels);
    Prediction { luminance, saturated, rgb }
}

/// Stage 3 ([`FrameComparison`]): clipped ratio, log2 statistics, bootstrap CI and the ratio map.
fn compare_frame(inputs: &FrameInputs, pred: &Prediction, frame: &FrameSpec, params: &RunParameters, stages: &mut Stages) -> Result<FrameComparison, String> {
    let raw = &inputs.loaded;
    let (metrics, bootstrap_seconds) = stages
        .time("compare", || compare::metrics::compare_frames_timed(pred.luminance.view(), raw.luminance.view(), inputs.valid.view(), pred.saturated.view(), raw.saturated.view(), &params.compare))
        .map_err(|e| format!("{}: {e}", frame.file().display()))?;
    stages.add("compare", -bootstrap_seconds);
    stages.add("bootstrap", bootstrap_seconds);
    let ratio_map = stages.time("flags", || compare::metrics::log2_ratio_map(pred.luminance.view(), raw.luminance.view(), inputs.valid.view(), pred.saturated.view(), raw.saturated.view(), params.compare.noise_floor));
    Ok(FrameComparison { metrics, ratio_map })
}

/// The image-based flags of one comparison: ND flat-field and misalignment (meter precision
/// waits for the unclipped scale, in [`assess`]).
fn frame_flags(inputs: &FrameInputs, pred: &Prediction, comparison: &FrameComparison, frame: &FrameSpec, params: &RunParameters) -> Vec<Flag> {
    let raw = &inputs.loaded;
    let mut fl = inputs.flags.clone();
    fl.extend(flags::nd_flat_field(comparison.ratio_map.view(), frame.nd_stops, th::RADIAL_CHANGE, th::RADIAL_T));
    let both_saturated = &pred.saturated | &raw.saturated;
    fl.extend(flags::misaligned_frames(pred.luminance.view(), raw.luminance.view(), inputs.valid.view(), both_saturated.view(), params.compare.noise_floor, th::SHIFT_WIDTH, th::SHIFT_MAX, th::SHIFT_GAIN));
    fl
}

/// Stage 4 ([`FrameExplanation`]): fits and selects the explanatory models (warm-started from
/// the previous method's selection) and runs the uncertainty budget with `seed`.
#[allow(clippy::too_many_arguments)]
fn explain_frame(inputs: &FrameInputs, pred: &Prediction, comparison: &FrameComparison, geometry: &(Array2<f64>, Array2<f64>), warm: Option<(&Selection, f64)>, capture: &Capture, pano: &Panorama, params: &RunParameters, seed: u64, residual_map: bool) -> (FrameExplanation, Option<Selection>) {
    let raw = &inputs.loaded;
    let pred_rgb = pred.rgb.as_ref().expect("the prediction keeps its channels when the explanation runs");
    let weights = pano.image.colourspace.luminance_weights();
    let usable = comparable_channels(pred_rgb, &raw.rgb, &inputs.valid, &pred.saturated, &raw.saturated, params.compare.noise_floor);
    let fitted = crate::explain::explain_models(pred_rgb.view(), raw.rgb.view(), usable.view(), geometry, weights, warm, residual_map);
    let metrics = &comparison.metrics;
    let budget_inputs = crate::explain::BudgetInputs {
        meter_bound: capture.spec.meter_class.map(|c| c.bound()),
        exposure_time: inputs.setup.exposure.exposure_time,
        f_number: inputs.setup.exposure.f_number,
        lens_defaults: inputs.setup.lens_defaults,
        white_level_guessed: raw.white_level_guessed,
        hdri_plateau_share: pano.plateau_share,
        bootstrap_ci: Some((metrics.ci_low, metrics.ci_high)),
    };
    let ratio = crate::explain::ClippedRatio::new(pred.luminance.iter().zip(inputs.valid.iter()).filter(|(_, &v)| v).map(|(&p, _)| p));
    let budget = crate::explain::budget::run_budget(&crate::explain::budget::budget_inputs(&budget_inputs), &ratio, params.mc_samples, seed);
    let (mut explanation, residual_map, selection) = match fitted {
        Ok((selection, residual)) => (crate::explain::explanation(Ok(&selection), Some(budget)), residual, Some(selection)),
        Err(e) => (crate::explain::explanation(Err(&e), Some(budget)), None, None),
    };
    if let Some(info) = &inputs.render {
        explanation.convention = super::render_frame::name_convention(info, &explanation, &inputs.setup.exposure);
    }
    (FrameExplanation { explanation, residual_map }, selection)
}

/// Stage 5 ([`Assessment`]): the scale over pixels unsaturated in both frames, and the tier by
/// the rule of [`compare::unclipped`] (the worse of the two; inconclusive when nothing is
/// unsaturated), with the flags that rule, the meter class and the budget raise (each asks both
/// the clipped ratio and the unclipped scale).
fn assess(inputs: &FrameInputs, pred: &Prediction, comparison: &FrameComparison, explanation: Option<&Explanation>, meter_class: Option<MeterClass>, flags: &mut Vec<Flag>, params: &RunParameters) -> Assessment {
    let raw = &inputs.loaded;
    let metrics = &comparison.metrics;
    let unclipped = compare::unclipped_scale(pred.luminance.view(), raw.luminance.view(), inputs.valid.view(), pred.saturated.view(), raw.saturated.view(), &params.compare);
    let assessment = compare::assess(metrics, &unclipped);
    flags.extend(assessment.flag.clone());
    flags.extend(compare::flags::meter_precision_of(metrics.clipped_ratio, unclipped.scale.map(|s| s.estimate), meter_class));
    if let Some(budget) = explanation.and_then(|e| e.budget.as_ref()) {
        flags.extend(crate::explain::budget::within_uncertainty(metrics.clipped_ratio, unclipped.scale.map(|s| s.estimate), budget));
    }
    flags.sort_by_key(|f| f.kind);
    flags.dedup_by_key(|f| f.kind);
    Assessment { flags: std::mem::take(flags), unclipped, tier: assessment.tier }
}

/// The row of one frame × method: its settings, metrics, tier and verdict.
fn frame_result(mut row: ResultRow, metrics: &Metrics, assessment: Assessment, explanation: Option<Explanation>, require_tier: Tier) -> FrameResult {
    row.explain = explanation;
    row.set_unclipped(&assessment.unclipped);
    row.clipped_ratio = Some(metrics.clipped_ratio);
    row.clipped_ratio_bound = metrics.clipped_ratio_bound().map(|b| b.name().to_string());
    row.log2_mean = Some(metrics.log2_mean);
    row.log2_median = Some(metrics.log2_median);
    row.log2_mad = Some(metrics.log2_mad);
    row.log2_p05 = Some(metrics.log2_p05);
    row.log2_p95 = Some(metrics.log2_p95);
    row.ci_low = Some(metrics.ci_low);
    row.ci_high = Some(metrics.ci_high);
    row.frac_sat_pred = Some(metrics.frac_sat_pred);
    row.frac_sat_raw = Some(metrics.frac_sat_raw);
    row.tier = Some(assessment.tier.name().to_string());
    row.verdict = match assessment.tier {
        Tier::Inconclusive => VERDICT_INCONCLUSIVE,
        t if t <= require_tier => VERDICT_PASS,
        _ => VERDICT_FAIL,
    }
    .to_string();
    row.flags = assessment.flags;
    FrameResult { row }
}

/// A frame × method row with the settings used and where they came from.
fn settings_row(base: &ResultRow, method: IlluminanceMethod, setup: &FrameSetup) -> ResultRow {
    let mut row = base.clone();
    row.method = Some(method.name().to_string());
    row.f_number = Some(setup.exposure.f_number);
    row.exposure_time = Some(setup.exposure.exposure_time);
    row.iso = Some(setup.exposure.iso);
    row.q = Some(setup.exposure.q());
    row.sources = (!setup.sources.is_empty()).then(|| setup.sources.join("; "));
    row.lens_profile_used = setup.profile.as_ref().map(|p| p.name.clone());
    row
}

fn error_row(mut row: ResultRow, error: String) -> ResultRow {
    row.verdict = VERDICT_ERROR.into();
    row.error = Some(error);
    row
}

/// The predicted frame: each channel's normalised exposure `k·RGB + offset` (ISO 12232:2019
/// §6.2, [`crate::photometry::CameraExposure::luminance_gain`]) clipped at 1.0 as the sensor
/// clips it, reduced to luminance with the panorama's weights; and where any channel
/// saturated. With `channels`, also returns the clipped channels (h, w, 3) for the
/// explanatory models. Rows in parallel.
fn expose_view(view: &Image, k: f64, offset: f64, weights: [f64; 3], channels: bool) -> (Array2<f64>, Array2<bool>, Option<Array3<f64>>) {
    let (h, w, _) = view.pixels.dim();
    let mut lum = Array2::zeros((h, w));
    let mut sat = Array2::from_elem((h, w), false);
    let mut rgb = channels.then(|| Array3::zeros((h, w, 3)));
    let expose_row = |y: usize, lum_row: &mut [f64], sat_row: &mut [bool], mut rgb_row: Option<&mut [f64]>| {
        for x in 0..w {
            let mut any = false;
            let mut acc = 0.0;
            for c in 0..3 {
                let v = k * view.pixels[(y, x, c)] as f64 + offset;
                any |= v >= 1.0;
                if let Some(out) = rgb_row.as_deref_mut() {
                    out[x * 3 + c] = v.min(1.0);
                }
                acc += weights[c] * v.min(1.0);
            }
            lum_row[x] = acc;
            sat_row[x] = any;
        }
    };
    let lum_rows = lum.as_slice_mut().expect("new arrays are contiguous").par_chunks_mut(w.max(1));
    let sat_rows = sat.as_slice_mut().expect("new arrays are contiguous").par_chunks_mut(w.max(1));
    match rgb.as_mut() {
        Some(rgb) => {
            let rgb_rows = rgb.as_slice_mut().expect("new arrays are contiguous").par_chunks_mut((3 * w).max(1));
            lum_rows.zip(sat_rows).zip(rgb_rows).enumerate().for_each(|(y, ((l, s), c))| expose_row(y, l, s, Some(c)));
        }
        None => lum_rows.zip(sat_rows).enumerate().for_each(|(y, (l, s))| expose_row(y, l, s, None)),
    }
    (lum, sat, rgb)
}

/// Pixels the explanatory models may use: valid, no channel saturated in either frame, and
/// every channel of both above the noise floor.
fn comparable_channels(pred: &Array3<f64>, raw: &Array3<f64>, valid: &Array2<bool>, pred_sat: &Array2<bool>, raw_sat: &Array2<bool>, floor: f64) -> Array2<bool> {
    let (h, w) = valid.dim();
    let mut out = Array2::from_elem((h, w), false);
    let usable = |(y, x): (usize, usize)| {
        valid[(y, x)]
            && !pred_sat[(y, x)]
            && !raw_sat[(y, x)]
            && (0..3).all(|c| {
                let (p, r) = (pred[(y, x, c)], raw[(y, x, c)]);
                p.is_finite() && r.is_finite() && p > floor && r > floor && p < 1.0 && r < 1.0
            })
    };
    if let Some(data) = out.as_slice_mut() {
        data.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                *v = usable((y, x));
            }
        });
    }
    out
}

/// The budget's seed for one row: the run seed mixed with the capture id (FNV-1a), the frame
/// and the method, so rows are independent and reproducible whatever the thread count.
fn mix_seed(seed: u64, id: &str, frame: usize, method: usize) -> u64 {
    let mut h = crate::numeric::Fnv64::from_state(crate::numeric::Fnv64::new().finish() ^ seed);
    h.write(id.as_bytes());
    h.write(&frame.to_le_bytes());
    h.write(&method.to_le_bytes());
    h.finish()
}

/// Keeps pixels whose four neighbours are valid too: a pixel on the edge of the view (a
/// fisheye's image circle, the panorama's border) is only partly covered in the real frame,
/// so its value is not the scene's.
fn erode(valid: &Array2<bool>) -> Array2<bool> {
    let (h, w) = valid.dim();
    Array2::from_shape_fn((h, w), |(y, x)| {
        valid[(y, x)] && y > 0 && x > 0 && y + 1 < h && x + 1 < w && valid[(y - 1, x)] && valid[(y + 1, x)] && valid[(y, x - 1)] && valid[(y, x + 1)]
    })
}
