//! Checking one capture: load its panorama once (HDRI or bracket, both illuminances, the
//! panorama's flags), then check each frame ([`super::stages`]).

use std::time::Instant;

use ndarray::{Array2, ArrayView2, Axis};
use rayon::prelude::*;

use super::sink::FrameSink;
use super::stages::check_frame;
use super::timing::Stages;
use crate::compare::flags::{self, thresholds as th};
use crate::compare::{self, Flag};
use crate::image::{read_image, Image};
use crate::manifest::Capture;
use crate::photometry::exposure::ExposureConvention;
use crate::photometry::hemisphere::upper_hemisphere_illuminance;
use crate::photometry::IlluminanceMethod;
use crate::results::parameters::RunParameters;
use crate::results::{ResultRow, VERDICT_PASS};

/// The HDRI of a capture with what every frame needs from it.
pub(super) struct Panorama {
    pub image: Image,
    pub ev_lagarde2016: Result<f64, String>,
    pub ev_exact: Result<f64, String>,
    pub flags: Vec<Flag>,
    /// Share of E_v carried by the clipped plateau, when `clipped_hdri` was raised.
    pub plateau_share: Option<f64>,
}

impl Panorama {
    pub fn illuminance(&self, method: IlluminanceMethod) -> Result<f64, String> {
        match method {
            IlluminanceMethod::Lagarde2016 => self.ev_lagarde2016.clone(),
            IlluminanceMethod::Exact => self.ev_exact.clone(),
            other => {
                let w = self.image.colourspace.luminance_weights();
                upper_hemisphere_illuminance(self.image.pixels.view(), w, other).map_err(|e| e.to_string())
            }
        }
    }
}

/// Checks one capture with `params`; returns one row per frame × method, or failed rows with
/// their errors. Each frame's images go to `sink`; `progress` draws the capture's bar. Never
/// panics: a panic inside (a bug, or a decoder) becomes a failed row.
pub fn check_capture(capture: &Capture, params: &RunParameters, sink: &dyn FrameSink, progress: Option<&indicatif::MultiProgress>) -> Vec<ResultRow> {
    let start = Instant::now();
    let manifest = capture.manifest.display().to_string();
    let mut stages = Stages::new(progress, &capture.spec.id, progress_steps(capture, params, sink));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check_capture_inner(capture, params, sink, &mut stages)));
    let mut rows = match result {
        Ok(Ok(rows)) => rows,
        Ok(Err(e)) => vec![ResultRow::failed(&capture.spec.id, &manifest, e)],
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            vec![ResultRow::failed(&capture.spec.id, &manifest, format!("internal error while checking this capture (please report): {msg}"))]
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let timings = stages.finish();
    for r in &mut rows {
        r.seconds = seconds;
        r.timings = timings.clone();
    }
    rows
}

/// The number of [`Stages::time`] calls a capture makes (the length of its progress bar).
fn progress_steps(capture: &Capture, params: &RunParameters, sink: &dyn FrameSink) -> u64 {
    let per_method = 4 + u64::from(params.explain);
    let per_frame = 2 + params.methods.len() as u64 * per_method + u64::from(sink.wants_images() && !params.methods.is_empty());
    3 + capture.spec.frames.len() as u64 * per_frame
}

fn load_panorama(capture: &Capture, stages: &mut Stages) -> Result<Panorama, String> {
    let spec = &capture.spec;
    let mut bracket_flag = None;
    let mut image = match (&spec.hdri, &spec.bracket) {
        (Some(path), _) => stages.time("read_hdri", || read_image(path)).map_err(|e| e.to_string())?,
        (None, Some(bracket)) => {
            let (image, flag, _warnings) = stages.time("read_hdri", || super::merge_bracket(bracket)).map_err(|e| format!("bracket: {e}"))?;
            bracket_flag = flag;
            image
        }
        (None, None) => return Err("capture has neither `hdri` nor `bracket`".into()),
    };
    image.colourspace = spec.colourspace;
    let w = image.colourspace.luminance_weights();
    let ev = |m| upper_hemisphere_illuminance(image.pixels.view(), w, m).map_err(|e| format!("{}: {e}", spec.hdri.as_ref().map(|p| p.display().to_string()).unwrap_or_default()));
    let (ev_lagarde2016, ev_exact) = stages.time("ev", || (ev(IlluminanceMethod::Lagarde2016), ev(IlluminanceMethod::Exact)));
    let (flags, plateau_share) = stages.time("hdri_flags", || {
        let luminance = luminance_f32(&image);
        let (h, wd) = luminance.dim();
        let mut flags = Vec::new();
        flags.extend(flags::sun_unresolved(luminance.view(), &IlluminanceMethod::Exact.row_weights(h, wd), th::SUN_PIXELS, th::SUN_SHARE));
        flags.extend(flags::clipped_hdri(image.pixels.view(), luminance.view(), th::PLATEAU_PIXELS, th::PLATEAU_CONTRAST));
        if !flags.iter().any(|f| f.kind == compare::FlagKind::ClippedHdri) {
            flags.extend(bracket_flag);
        }
        let plateau_share = flags.iter().any(|f| f.kind == compare::FlagKind::ClippedHdri).then(|| plateau_share(&image, luminance.view()));
        (flags, plateau_share)
    });
    Ok(Panorama { image, ev_lagarde2016, ev_exact, flags, plateau_share })
}

/// Luminance of every panorama pixel (the image's weights, computed in f64, stored as f32),
/// rows in parallel.
fn luminance_f32(image: &Image) -> Array2<f32> {
    let w = image.colourspace.luminance_weights();
    let (h, wd, _) = image.pixels.dim();
    let mut luminance = Array2::<f32>::zeros((h, wd));
    luminance.axis_iter_mut(Axis(0)).into_par_iter().zip(image.pixels.axis_iter(Axis(0))).for_each(|(mut out, row)| {
        for (o, px) in out.iter_mut().zip(row.outer_iter()) {
            *o = (w[0] * px[0] as f64 + w[1] * px[1] as f64 + w[2] * px[2] as f64) as f32;
        }
    });
    luminance
}

/// Share of the upper-hemisphere illuminance (exact row weights) carried by the pixels at a
/// channel's maximum: the clipped plateau, for the uncertainty budget's `hdri_clipping` input.
fn plateau_share(image: &Image, luminance: ArrayView2<'_, f32>) -> f64 {
    let (h, w) = luminance.dim();
    let weights = IlluminanceMethod::Exact.row_weights(h, w);
    let mut max = [f32::NEG_INFINITY; 3];
    for px in image.pixels.rows() {
        for c in 0..3 {
            max[c] = max[c].max(px[c]);
        }
    }
    let (mut plateau, mut total) = (0.0, 0.0);
    for ((y, x), &l) in luminance.indexed_iter() {
        let e = weights[y] * (l as f64).max(0.0);
        total += e;
        if (0..3).any(|c| image.pixels[(y, x, c)] >= max[c]) {
            plateau += e;
        }
    }
    if total > 0.0 {
        plateau / total
    } else {
        0.0
    }
}

fn check_capture_inner(capture: &Capture, params: &RunParameters, sink: &dyn FrameSink, stages: &mut Stages) -> Result<Vec<ResultRow>, String> {
    let spec = &capture.spec;
    let pano = load_panorama(capture, stages)?;
    let manifest = capture.manifest.display().to_string();
    let base = ResultRow {
        capture_id: spec.id.clone(),
        manifest: manifest.clone(),
        hdri: spec.hdri.as_ref().map(|p| p.display().to_string()).or_else(|| {
            spec.bracket.as_ref().map(|b| format!("bracket of {} frames ({} merge): {}", b.frames.len(), b.mode, b.frames[0].display()))
        }),
        lux_measured: Some(spec.lux),
        ev_lagarde2016: pano.ev_lagarde2016.as_ref().ok().copied(),
        ev_exact: pano.ev_exact.as_ref().ok().copied(),
        convention: Some(ExposureConvention::SaturationBasedSpeed.name().to_string()),
        verdict: VERDICT_PASS.into(),
        ..Default::default()
    };
    let mut rows = Vec::new();
    for (index, frame) in spec.frames.iter().enumerate() {
        let mut frame_base = base.clone();
        frame_base.frame = Some(index);
        frame_base.raw = Some(frame.file().display().to_string());
        frame_base.nd_stops = Some(frame.nd_stops);
        match check_frame(capture, &pano, index, frame, &frame_base, params, sink, stages) {
            Ok(r) => rows.extend(r),
            Err(e) => {
                let mut failed = ResultRow::failed(&spec.id, &manifest, e);
                failed.frame = Some(index);
                failed.raw = frame_base.raw.clone();
                failed.hdri = frame_base.hdri.clone();
                failed.lux_measured = Some(spec.lux);
                rows.push(failed);
            }
        }
    }
    Ok(rows)
}

