//! Loading a renderer's frame (`render = "…"` in a manifest) for comparison, in the same
//! saturation units as a developed raw frame, so the rest of the harness treats both alike.
//!
//! What a render pixel means is the manifest's `units` ([`RenderUnits`]):
//! * `saturation`: 1.0 = the sensor's saturation, what an ISO 12232:2019 §6.2 camera model
//!   writes (`H·S/78`). The realtime-engine convention `pixel = L / (1.2 · 2^EV100)` of
//!   Lagarde & de Rousiers 2014 §4.3 (Unreal 4, Unity HDRP, Filament) is this with q = 0.65.
//!   The camera is the manifest's `f_number`, `exposure_time`, `iso`, or `ev100` (with
//!   `exposure_compensation` EC): then N = 1, S = 100 and t = 2^−(EV100 − EC) s, so that
//!   `log2(N²/t) − log2(S/100) = EV100 − EC`. Values above 1.0 are clipped per channel, as the
//!   prediction is, and counted (flag `render_clipped`): a renderer does not clip.
//! * `luminance` (cd/m²) and `relative` (cd/m² = value × `scale`): a renderer without a camera.
//!   Both frames are exposed alike ([`to_sensor_units`]): with the manifest's camera if it
//!   gives one (`ev100`, or all of `f_number`, `exposure_time`, `iso`), else with a virtual
//!   camera (N² = 4 · L_max · 100/78, t = 1 s, S = 100) whose saturation lies above the render's
//!   brightest pixel, so nothing clips and the comparison checks calibration and geometry only.
//!
//! There is no CFA saturation mask: a render pixel is saturated when a channel reaches 1.0.
//! The frame's `colourspace` (default: the capture's) is converted to the capture's through
//! the two normalised primary matrices (SMPTE RP 177), which keeps luminance.
//! Tested in `tests/render_frame.rs` against frames written from the analytic ISO 12232 formula.

use std::path::Path;

use ndarray::{Array2, Array3, Axis};

use super::LoadedFrame;
use crate::image::{read_image, ImageFormat};
use crate::explain::conventions::{self, ConventionMatch};
use crate::explain::Explanation;
use crate::manifest::{FrameSpec, RenderUnits};
use crate::photometry::exposure::CameraExposure;
use crate::photometry::colourspace::invert_3x3;
use crate::photometry::Colourspace;

/// Headroom of the virtual camera of luminance-unit renders: saturation = this × the render's maximum.
pub const LUMINANCE_HEADROOM: f64 = 4.0;

/// What the harness needs to know about a render frame beyond its pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderInfo {
    /// The manifest's units.
    pub units: RenderUnits,
    /// Pixels with a channel above 1.0 that were clipped (saturation units only).
    pub clipped_pixels: usize,
    /// Pixels in the frame.
    pub pixels: usize,
    /// Where the camera settings came from (for the row's `sources`).
    pub camera_source: String,
}

/// Loads the render frame of `frame` (its `render` path already resolved by the manifest);
/// `capture_colourspace` is the HDRI's. Errors name the manifest, the frame key (`key`, e.g.
/// `capture.frames[1]`) and the manifest key that was wrong.
pub fn load_render(frame: &FrameSpec, capture_colourspace: Colourspace, manifest: &Path, key: &str) -> Result<(LoadedFrame, RenderInfo), String> {
    let path = frame.render.as_deref().ok_or_else(|| format!("{}: `{key}.render`: expected a render file", manifest.display()))?;
    let err = |k: &str, what: String| format!("{}: `{key}.{k}` ({}): {what}", manifest.display(), path.display());
    let units = frame.units.ok_or_else(|| err("units", "expected `saturation`, `luminance` or `relative`".into()))?;
    require_float_file(path).map_err(|e| err("render", e))?;
    let image = read_image(path).map_err(|e| err("render", format!("expected a float image with finite pixels: {e}")))?;
    let frame_cs = frame.colourspace.unwrap_or(capture_colourspace);
    let mut rgb = image.pixels.mapv(f64::from);
    if frame_cs != capture_colourspace {
        convert_colourspace(&mut rgb, frame_cs, capture_colourspace);
    }
    let (h, w, _) = rgb.dim();
    let mut info = RenderInfo { units, clipped_pixels: 0, pixels: h * w, camera_source: String::new() };
    let (f_number, exposure_time, iso);
    match units {
        RenderUnits::Saturation => {
            info.clipped_pixels = rgb.lanes(Axis(2)).into_iter().filter(|px| px.iter().any(|&v| v > 1.0)).count();
            rgb.mapv_inplace(|v| v.min(1.0));
            match frame.ev100 {
                Some(ev) => {
                    let ev_applied = ev - frame.exposure_compensation.unwrap_or(0.0);
                    (f_number, exposure_time, iso) = (Some(1.0), Some(2f64.powf(-ev_applied)), Some(100.0));
                    info.camera_source = format!("camera: ev100 {ev} − EC {} (N = 1, S = 100, t = 2^−(EV100 − EC) s)", frame.exposure_compensation.unwrap_or(0.0));
                }
                None => {
                    (f_number, exposure_time, iso) = (frame.f_number, frame.exposure_time, frame.iso);
                    info.camera_source = "camera: manifest".into();
                }
            }
        }
        RenderUnits::Luminance | RenderUnits::Relative => {
            let k = if units == RenderUnits::Relative { frame.scale.ok_or_else(|| err("scale", "expected a positive scale".into()))? } else { 1.0 };
            rgb.mapv_inplace(|v| v * k);
            // The virtual camera: S = 100, t = 1 s, and N² such that L_max · 100 / (78 N²) = 1/4
            // with q = 1 (the real gain, with the lens's q and F/i, is applied to both frames).
            // A camera in the manifest exposes both frames; without one, a virtual camera.
            if let Some(ev) = frame.ev100 {
                let ev_applied = ev - frame.exposure_compensation.unwrap_or(0.0);
                (f_number, exposure_time, iso) = (Some(1.0), Some(2f64.powf(-ev_applied)), Some(100.0));
                info.camera_source = format!("camera: ev100 {ev} − EC {} (N = 1, S = 100, t = 2^−(EV100 − EC) s)", frame.exposure_compensation.unwrap_or(0.0));
            } else if let (Some(n), Some(t), Some(s)) = (frame.f_number, frame.exposure_time, frame.iso) {
                (f_number, exposure_time, iso) = (Some(n), Some(t), Some(s));
                info.camera_source = "camera: manifest".into();
            } else {
                let l_max = luminance(&rgb, capture_colourspace).fold(0.0f64, |a, &b| a.max(b));
                if !(l_max > 0.0) {
                    return Err(err("render", "expected some positive luminance (the frame is black)".into()));
                }
                let n2 = l_max * LUMINANCE_HEADROOM * 100.0 / crate::photometry::exposure::SATURATION_SPEED_CONSTANT;
                (f_number, exposure_time, iso) = (Some(n2.sqrt()), Some(1.0), Some(100.0));
                info.camera_source = format!("camera: virtual (units = {}, saturation {LUMINANCE_HEADROOM}× the render's maximum)", units.name());
            }
        }
    }
    let lum = luminance(&rgb, capture_colourspace);
    let saturated = match units {
        RenderUnits::Saturation => rgb.map_axis(Axis(2), |px| px.iter().any(|&v| v >= 1.0)),
        _ => Array2::from_elem((h, w), false),
    };
    let loaded = LoadedFrame {
        luminance: lum,
        rgb,
        saturated,
        f_number,
        exposure_time,
        iso,
        focal_length_mm: None,
        sensor_mm: None,
        white_level_guessed: false,
        white_level: None,
        white_level_suspect: None,
        white_level_source: None,
        camera_make: None,
        camera_model: None,
        lens_model: None,
        warnings: Vec::new(),
    };
    Ok((loaded, info))
}

/// Puts a luminance- or relative-unit render (cd/m² after [`load_render`]) into the sensor units
/// of the prediction: `gain` is the prediction's `luminance_gain · 2^−nd`; each channel is
/// clipped at 1.0 as the prediction's is (with the virtual camera nothing reaches it) and a
/// pixel with a channel at 1.0 is saturated. Saturation-unit renders are left alone.
pub fn to_sensor_units(loaded: &mut LoadedFrame, info: &RenderInfo, gain: f64, weights: [f64; 3]) {
    if info.units == RenderUnits::Saturation {
        return;
    }
    loaded.rgb.mapv_inplace(|v| (v * gain).min(1.0));
    loaded.saturated = loaded.rgb.map_axis(Axis(2), |px| px.iter().any(|&v| v >= 1.0));
    loaded.luminance = loaded.rgb.map_axis(Axis(2), |px| weights[0] * px[0] + weights[1] * px[1] + weights[2] * px[2]);
}

/// The renderer convention the fitted scale of a saturation-unit render sits on
/// ([`crate::explain::conventions`]), for the lens of `exposure`.
pub fn name_convention(info: &RenderInfo, explanation: &Explanation, exposure: &CameraExposure) -> Option<ConventionMatch> {
    if info.units != RenderUnits::Saturation {
        return None;
    }
    let (estimate, se) = explanation.estimate("pred_over_raw")?;
    let f_over_i_sq = (exposure.focal_length / exposure.image_distance).powi(2);
    conventions::name_convention(estimate, se, exposure.q(), f_over_i_sq)
}

fn luminance(rgb: &Array3<f64>, cs: Colourspace) -> Array2<f64> {
    let w = cs.luminance_weights();
    rgb.map_axis(Axis(2), |px| w[0] * px[0] + w[1] * px[1] + w[2] * px[2])
}

/// RGB in `from` to RGB in `to` through XYZ: `NPM_to⁻¹ · NPM_from` (no chromatic adaptation,
/// so Y, the luminance, is kept exactly).
fn convert_colourspace(rgb: &mut Array3<f64>, from: Colourspace, to: Colourspace) {
    let a = from.normalised_primary_matrix();
    let b = invert_3x3(to.normalised_primary_matrix());
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| b[i][k] * a[k][j]).sum();
        }
    }
    for mut px in rgb.lanes_mut(Axis(2)) {
        let p = [px[0], px[1], px[2]];
        for c in 0..3 {
            px[c] = m[c][0] * p[0] + m[c][1] * p[1] + m[c][2] * p[2];
        }
    }
}

/// A render must be a float file: OpenEXR, Radiance .hdr or a 32-bit IEEE-float TIFF
/// (an 8/16-bit file is display-referred or quantised, not a renderer's linear output).
fn require_float_file(path: &Path) -> Result<(), String> {
    let format = crate::image::sniff_file(path).map_err(|e| format!("cannot open: {e}"))?;
    match format.and_then(|f| f.image_format()) {
        Some(ImageFormat::OpenExr) | Some(ImageFormat::Radiance) => Ok(()),
        Some(ImageFormat::Tiff) => {
            let file = std::fs::File::open(path).map_err(|e| format!("cannot open: {e}"))?;
            let mut dec = tiff::decoder::Decoder::new(std::io::BufReader::new(file)).map_err(|e| format!("expected a float TIFF: {e}"))?;
            // SampleFormat holds one value per sample (1 = unsigned integer, the default; 3 = IEEE float).
            let format = dec.find_tag_unsigned_vec::<u16>(tiff::tags::Tag::SampleFormat).ok().flatten().and_then(|v| v.first().copied()).unwrap_or(1);
            let bits = dec.find_tag_unsigned_vec::<u16>(tiff::tags::Tag::BitsPerSample).ok().flatten().unwrap_or_default();
            if format == 3 && bits.first() == Some(&32) {
                Ok(())
            } else {
                Err(format!("expected a 32-bit float TIFF (SampleFormat 3), found SampleFormat {format} with {bits:?} bits per sample"))
            }
        }
        Some(other) => Err(format!("expected a float image (OpenEXR, Radiance .hdr or 32-bit float TIFF), found {}", other.name())),
        None => Err("expected a float image (OpenEXR, Radiance .hdr or 32-bit float TIFF), found an unknown format".into()),
    }
}
