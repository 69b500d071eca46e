//! The settings a frame is predicted with: exposure (f-number, shutter, ISO), lens and sensor,
//! projection and view — each from the manifest when it gives it, else from the frame's EXIF —
//! and where each came from (the row's `sources`).

use super::LoadedFrame;
use crate::geometry::{CameraModel, Projection, View};
use crate::manifest::FrameSpec;
use crate::photometry::exposure::{image_distance, CameraExposure, LensParameters};

/// The settings a frame is predicted with, and where each came from.
pub(super) struct FrameSetup {
    pub exposure: CameraExposure,
    pub camera: CameraModel,
    pub sources: Vec<String>,
    pub exif_missing: Vec<&'static str>,
}

/// Picks frame `key`'s settings; a setting in neither the manifest nor the EXIF is an error
/// naming the manifest key to give.
pub(super) fn setup_frame(frame: &FrameSpec, loaded: &LoadedFrame, key: &str) -> Result<FrameSetup, String> {
    let mut sources = Vec::new();
    let mut exif_missing = Vec::new();
    let mut pick = |name: &'static str, manifest: Option<f64>, exif: Option<f64>| -> Result<f64, String> {
        match (manifest, exif) {
            (Some(v), e) => {
                if e.is_none() {
                    exif_missing.push(name);
                }
                sources.push(format!("{name}: manifest"));
                Ok(v)
            }
            (None, Some(v)) => Ok(v),
            (None, None) => Err(format!("{name} is not in the raw file's EXIF: give it in the manifest as `{key}.{name}`")),
        }
    };
    let f_number = pick("f_number", frame.f_number, loaded.f_number)?;
    let exposure_time = pick("exposure_time", frame.exposure_time, loaded.exposure_time)?;
    let iso = pick("iso", frame.iso, loaded.iso)?;
    let lens = &frame.lens;
    let focal_length_mm = match (lens.focal_length_mm, loaded.focal_length_mm) {
        (Some(f), _) => {
            sources.push("focal length: manifest".into());
            f
        }
        (None, Some(f)) => f,
        (None, None) => return Err(format!("focal length is not in the raw file's EXIF: give `{key}.lens.focal_length_mm`")),
    };
    let (sensor_w, sensor_h) = match (lens.sensor_width_mm, lens.sensor_height_mm, &loaded.sensor_mm) {
        (Some(w), Some(h), _) => {
            sources.push("sensor: manifest".into());
            (w, h)
        }
        (Some(w), None, _) => {
            let (lh, lw) = loaded.luminance.dim();
            sources.push("sensor: manifest width, height from aspect".into());
            (w, w * lh as f64 / lw as f64)
        }
        (None, _, Some((w, h, how))) => {
            sources.push(format!("sensor: {how}"));
            (*w, *h)
        }
        (None, _, None) => return Err(format!("sensor size is not derivable from EXIF: give `{key}.lens.sensor_width_mm` and `sensor_height_mm`")),
    };
    let projection = match lens.projection.as_deref().unwrap_or("rectilinear") {
        "equidistant" => Projection::Equidistant,
        "equisolid" => Projection::Equisolid,
        _ => Projection::Rectilinear,
    };
    let defaults = LensParameters::default();
    let lens_params = LensParameters {
        transmission: lens.transmission.unwrap_or(defaults.transmission),
        vignetting: lens.vignetting.unwrap_or(defaults.vignetting),
        off_axis_deg: lens.off_axis_deg.unwrap_or(defaults.off_axis_deg),
    };
    let focal_length = focal_length_mm / 1000.0;
    let image_dist = match lens.image_distance_m {
        Some(i) => i,
        None => image_distance(focal_length, lens.focus_distance_m.unwrap_or(5.0)).map_err(|e| format!("{key}.lens: {e}"))?,
    };
    let exposure = CameraExposure { f_number, exposure_time, iso, focal_length, image_distance: image_dist, flare: 0.0, lens: lens_params };
    exposure.validate().map_err(|e| format!("{key}: {e}"))?;
    let (h, w) = loaded.luminance.dim();
    let camera = CameraModel {
        projection,
        focal_length_mm,
        sensor_width_mm: sensor_w,
        sensor_height_mm: sensor_h,
        width: w,
        height: h,
        view: View::new(frame.view.yaw_deg, frame.view.pitch_deg, frame.view.roll_deg),
    };
    camera.validate().map_err(|e| format!("{key}: {e}"))?;
    Ok(FrameSetup { exposure, camera, sources, exif_missing })
}

