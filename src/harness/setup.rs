//! The settings a frame is predicted with: exposure (f-number, shutter, ISO), lens and sensor,
//! projection and view — each from the manifest when it gives it, else from the frame's EXIF —
//! and where each came from (the row's `sources`).

use ndarray::Array2;

use super::LoadedFrame;
use crate::geometry::{CameraModel, FrameDistortion, Projection, View};
use crate::lens::{shared_database, Camera, Database};
use crate::manifest::FrameSpec;
use crate::photometry::exposure::{image_distance, CameraExposure, LensParameters};

/// The settings a frame is predicted with, and where each came from.
pub(super) struct FrameSetup {
    pub exposure: CameraExposure,
    pub camera: CameraModel,
    pub sources: Vec<String>,
    pub exif_missing: Vec<&'static str>,
    /// The lensfun profile the prediction is made with, if one was found.
    pub profile: Option<LensProfile>,
    /// The lens factors that are ISO 12232 defaults (T, f_v, θ), for `lens_defaults_used` and
    /// the budget: a manifest value or a profile replaces a default.
    pub lens_defaults: [bool; 3],
}

/// A real lens's lensfun profile at the frame's settings ([`crate::lens`]).
pub(super) struct LensProfile {
    /// The lens's name in the database.
    pub name: String,
    /// Vignetting factor per frame pixel (multiplies the predicted frame), when profiled.
    pub vignetting: Option<Array2<f64>>,
    /// Distortion of the frame's rays, when profiled (rectilinear frames only).
    pub distortion: Option<FrameDistortion>,
}

/// The camera body in the lensfun database, by the frame's EXIF make and model.
fn lensfun_camera<'a>(db: Result<&'a Database, &crate::lens::LensError>, loaded: &LoadedFrame) -> Option<&'a Camera> {
    db.ok()?.find_camera(loaded.camera_make.as_deref()?, loaded.camera_model.as_deref()?)
}

/// Why the lensfun database gave no sensor size, for the error message.
fn lensfun_miss(db: Result<&Database, &crate::lens::LensError>, loaded: &LoadedFrame) -> String {
    match (db, &loaded.camera_make, &loaded.camera_model) {
        (Err(e), _, _) => format!("the camera could not be looked up: {e}"),
        (Ok(_), Some(make), Some(model)) => format!("`{make} {model}` is not in the lensfun database"),
        (Ok(_), _, _) => "the file names no camera make and model to look up in the lensfun database".into(),
    }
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
        (None, _, None) => match lensfun_camera(shared_database(), loaded) {
            Some(camera) => {
                let (lh, lw) = loaded.luminance.dim();
                let size = camera.sensor_size(lw, lh);
                sources.push(size.source);
                (size.width_mm, size.height_mm)
            }
            None => return Err(format!("sensor size is not derivable from EXIF and {}: give `{key}.lens.sensor_width_mm` and `sensor_height_mm`", lensfun_miss(shared_database(), loaded))),
        },
    };
    let projection = match lens.projection.as_deref().unwrap_or("rectilinear") {
        "equidistant" => Projection::Equidistant,
        "equisolid" => Projection::Equisolid,
        _ => Projection::Rectilinear,
    };
    let (lh, lw) = loaded.luminance.dim();
    let crop = 36f64.hypot(24.0) / sensor_w.hypot(sensor_h);
    let profile = lens_profile(frame, loaded, projection, focal_length_mm, f_number, crop, (lw, lh), &mut sources);
    let vignetting_profiled = profile.as_ref().is_some_and(|p| p.vignetting.is_some());
    // A measured vignetting profile is the whole falloff relative to the centre (lensfun's
    // `pa` model), so it replaces ISO 12232's f_v and cos⁴θ: on axis, f_v = 1 and θ = 0.
    let defaults = LensParameters::default();
    let (fv_default, theta_default) = if vignetting_profiled { (1.0, 0.0) } else { (defaults.vignetting, defaults.off_axis_deg) };
    let lens_params = LensParameters {
        transmission: lens.transmission.unwrap_or(defaults.transmission),
        vignetting: lens.vignetting.unwrap_or(fv_default),
        off_axis_deg: lens.off_axis_deg.unwrap_or(theta_default),
    };
    let lens_defaults = [lens.transmission.is_none(), lens.vignetting.is_none() && !vignetting_profiled, lens.off_axis_deg.is_none() && !vignetting_profiled];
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
    Ok(FrameSetup { exposure, camera, sources, exif_missing, profile, lens_defaults })
}

/// The frame's lens profile: the lens named by the manifest's `lens.model`, else by the EXIF
/// lens model, looked up in the lensfun database ([`Database::find_lens`], with the camera body
/// when known), its vignetting at the frame's focal length, f-number and focus distance (5 m
/// when not given, ISO 12232's default) and its distortion at the focal length (rectilinear
/// frames: lensfun's models are for rectilinear coordinates), both scaled to the frame's crop
/// factor `crop`. What was found, or why nothing was, goes into `sources`.
#[allow(clippy::too_many_arguments)]
fn lens_profile(frame: &FrameSpec, loaded: &LoadedFrame, projection: Projection, focal_mm: f64, f_number: f64, crop: f64, (w, h): (usize, usize), sources: &mut Vec<String>) -> Option<LensProfile> {
    let model = frame.lens.model.as_deref().or(loaded.lens_model.as_deref())?;
    let db = match shared_database() {
        Ok(db) => db,
        Err(e) => {
            sources.push(format!("lens profile: none ({e})"));
            return None;
        }
    };
    let Some(lens) = db.find_lens(model, lensfun_camera(Ok(db), loaded)) else {
        sources.push(format!("lens profile: none (`{model}` is not in the lensfun database at {})", db.folder.display()));
        return None;
    };
    let distance = frame.lens.focus_distance_m.unwrap_or(5.0);
    let vignetting = lens.vignetting_at(focal_mm, f_number, distance).map(|v| v.factor_map(w, h, crop));
    let distortion = (projection == Projection::Rectilinear).then(|| lens.distortion_at(focal_mm)).flatten().map(|d| d.on_frame(w, h, crop));
    let name = lens.display_name();
    let what: Vec<&str> = [vignetting.is_some().then_some("vignetting"), distortion.is_some().then_some("distortion")].into_iter().flatten().collect();
    if what.is_empty() {
        sources.push(format!("lens profile: none (`{name}` has no calibration at {focal_mm} mm)"));
        return None;
    }
    sources.push(format!("lens profile: lensfun ({name}: {})", what.join(", ")));
    Some(LensProfile { name, vignetting, distortion })
}

