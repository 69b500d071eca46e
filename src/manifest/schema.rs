//! The manifest schema (serde, unknown keys rejected) and its validation.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{paths::resolve_inside, Capture, ManifestError};
use crate::photometry::Colourspace;

/// One capture: an HDRI (or bracket), the meter reading, and the raw frames to check it against.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureSpec {
    /// Unique id (default: the manifest's file stem, with `#i` for the i-th of several).
    #[serde(default)]
    pub id: String,
    /// The equirectangular HDRI, relative to the manifest's folder.
    #[serde(default)]
    pub hdri: Option<PathBuf>,
    /// A bracket to merge into the HDRI instead of `hdri`.
    #[serde(default)]
    pub bracket: Option<BracketSpec>,
    /// Linear primaries of the HDRI (colour-science names, case-insensitive; default sRGB).
    #[serde(default)]
    pub colourspace: Colourspace,
    /// Metered upper-hemisphere illuminance, lx.
    pub lux: f64,
    /// DIN 5032-7 class of the meter (precision bound), if known.
    #[serde(default)]
    pub meter_class: Option<MeterClass>,
    /// The raw frames taken of the scene.
    #[serde(default)]
    pub frames: Vec<FrameSpec>,
}

/// An exposure bracket merged into the HDRI before calibration.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BracketSpec {
    /// The bracket's frames (raw or LDR), relative to the manifest's folder.
    pub frames: Vec<PathBuf>,
    /// `compat` (colour-hdri semantics) or `robust` (default).
    #[serde(default = "default_merge_mode")]
    pub mode: String,
    /// Weighting function name (merge module registry), default per mode.
    #[serde(default)]
    pub weighting: Option<String>,
    /// Camera response for LDR frames: `srgb`, `gamma:2.2`, `linear`, `debevec1997` (recover
    /// it from the frames) or an `.rsp` file.
    #[serde(default)]
    pub response: Option<String>,
    /// f-number of each frame (one value for all, or one per frame), for frames without EXIF.
    #[serde(default)]
    pub f_number: Vec<f64>,
    /// Exposure time of each frame, s (one value for all, or one per frame).
    #[serde(default)]
    pub exposure_time: Vec<f64>,
    /// ISO speed of each frame (one value for all, or one per frame).
    #[serde(default)]
    pub iso: Vec<f64>,
    /// White level of the bracket's raw frames: a raw code `N` or `"auto"` (the clipping
    /// plateau detected in any frame, used for all of them); default the files'.
    #[serde(default)]
    pub white_level: Option<crate::raw::WhiteLevelChoice>,
}

fn default_merge_mode() -> String {
    "robust".into()
}

/// One frame of a capture: a camera raw (`raw`) or a renderer's float frame (`render`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// The raw file, relative to the manifest's folder (excludes `render`).
    #[serde(default)]
    pub raw: Option<PathBuf>,
    /// A renderer's float frame (EXR, Radiance .hdr, 32-bit float TIFF), relative to the
    /// manifest's folder (excludes `raw`; see [`RenderUnits`]).
    #[serde(default)]
    pub render: Option<PathBuf>,
    /// Render frames: what a pixel value means (required with `render`).
    #[serde(default)]
    pub units: Option<RenderUnits>,
    /// Render frames with `units = "relative"`: cd/m² per pixel unit.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Render frames: the camera's EV100 instead of `f_number`/`exposure_time`/`iso`.
    #[serde(default)]
    pub ev100: Option<f64>,
    /// Render frames with `ev100`: exposure compensation in stops (EV100 − EC is applied).
    #[serde(default)]
    pub exposure_compensation: Option<f64>,
    /// Render frames: linear primaries of the frame (default: the capture's colourspace).
    #[serde(default)]
    pub colourspace: Option<Colourspace>,
    /// Overrides the EXIF f-number.
    #[serde(default)]
    pub f_number: Option<f64>,
    /// Overrides the EXIF exposure time, seconds (a number or a fraction such as `"1/250"`).
    #[serde(default, deserialize_with = "number_or_fraction")]
    pub exposure_time: Option<f64>,
    /// Overrides the EXIF ISO speed.
    #[serde(default)]
    pub iso: Option<f64>,
    /// Raw frames: the white level to develop with, a raw code `N` or `"auto"` (the clipping
    /// plateau detected in the frame's histogram; the file's level when there is none).
    /// Default: the file's level.
    #[serde(default)]
    pub white_level: Option<crate::raw::WhiteLevelChoice>,
    /// Neutral-density filter strength in stops (default 0).
    #[serde(default)]
    pub nd_stops: f64,
    /// Where the camera looked.
    #[serde(default)]
    pub view: ViewSpec,
    /// Lens geometry and ISO 12232 lens factors (absent keys: EXIF, then ISO defaults).
    #[serde(default)]
    pub lens: LensSpec,
}

impl FrameSpec {
    /// The frame's file: the raw, or the render.
    pub fn file(&self) -> &Path {
        self.raw.as_deref().or(self.render.as_deref()).unwrap_or(Path::new(""))
    }

    /// The manifest key of the frame's file (`raw` or `render`).
    pub fn file_key(&self) -> &'static str {
        if self.render.is_some() && self.raw.is_none() {
            "render"
        } else {
            "raw"
        }
    }
}

/// What a render frame's pixel values mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderUnits {
    /// 1.0 = the sensor's saturation (an ISO 12232 camera; the engine convention
    /// `L / (1.2 · 2^EV100)` of Lagarde & de Rousiers 2014 is this with q = 0.65).
    Saturation,
    /// Absolute luminance, cd/m² (a renderer without a camera).
    Luminance,
    /// Relative luminance: cd/m² = value × `scale`.
    Relative,
}

impl RenderUnits {
    /// Name as written in manifests.
    pub fn name(self) -> &'static str {
        match self {
            Self::Saturation => "saturation",
            Self::Luminance => "luminance",
            Self::Relative => "relative",
        }
    }
}

/// Camera orientation relative to the panorama, degrees.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ViewSpec {
    /// Rotation about the vertical axis (0 = the panorama's centre column).
    #[serde(default)]
    pub yaw_deg: f64,
    /// Elevation of the optical axis above the horizon.
    #[serde(default)]
    pub pitch_deg: f64,
    /// Rotation about the optical axis.
    #[serde(default)]
    pub roll_deg: f64,
}

/// Lens description; every key is optional.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LensSpec {
    /// The lens model as EXIF lens-model tags write it (e.g. `"Nikon AF-S DX Nikkor 18-55mm
    /// f/3.5-5.6G VR"`), to look up its lensfun profile (default: the frame's EXIF lens model).
    #[serde(default)]
    pub model: Option<String>,
    /// `rectilinear` (default), `equidistant` or `equisolid`.
    #[serde(default)]
    pub projection: Option<String>,
    /// Focal length, mm (default: EXIF).
    #[serde(default)]
    pub focal_length_mm: Option<f64>,
    /// Sensor width, mm (default: EXIF focal-plane resolution or 35 mm-equivalent focal length).
    #[serde(default)]
    pub sensor_width_mm: Option<f64>,
    /// Sensor height, mm.
    #[serde(default)]
    pub sensor_height_mm: Option<f64>,
    /// Lens transmission T (default ISO 12232: 0.9).
    #[serde(default)]
    pub transmission: Option<f64>,
    /// Vignetting factor f_v (default 0.98).
    #[serde(default)]
    pub vignetting: Option<f64>,
    /// Off-axis angle θ, degrees (default 10).
    #[serde(default)]
    pub off_axis_deg: Option<f64>,
    /// Focus distance, metres (default 5 m); excludes `image_distance_m`.
    #[serde(default)]
    pub focus_distance_m: Option<f64>,
    /// Image distance, metres; excludes `focus_distance_m`.
    #[serde(default)]
    pub image_distance_m: Option<f64>,
}

impl LensSpec {
    /// The lens projections the geometry stage knows.
    pub const PROJECTIONS: [&'static str; 3] = ["rectilinear", "equidistant", "equisolid"];

    /// True when none of T, f_v, θ was given, so the ISO 12232 defaults stand in for measurements.
    pub fn uses_default_lens_factors(&self) -> bool {
        self.transmission.is_none() || self.vignetting.is_none() || self.off_axis_deg.is_none()
    }
}

/// DIN 5032-7 illuminance-meter class and its total-error bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
pub enum MeterClass {
    /// Class L (laboratory): 3 %.
    L,
    /// Class A: 5 %.
    A,
    /// Class B: 10 %.
    B,
    /// Class C: 20 %.
    C,
}

impl MeterClass {
    /// Relative precision bound of the class (DIN 5032-7 total error limit).
    pub fn bound(self) -> f64 {
        match self {
            Self::L => 0.03,
            Self::A => 0.05,
            Self::B => 0.10,
            Self::C => 0.20,
        }
    }
}

/// The first render-only key set on a frame, if any.
fn render_only_key(frame: &FrameSpec) -> Option<&'static str> {
    [
        ("units", frame.units.is_some()),
        ("scale", frame.scale.is_some()),
        ("ev100", frame.ev100.is_some()),
        ("exposure_compensation", frame.exposure_compensation.is_some()),
        ("colourspace", frame.colourspace.is_some()),
    ]
    .into_iter()
    .find_map(|(k, set)| set.then_some(k))
}

/// Checks a render frame's keys: `units`, then the camera its units need. Errors are
/// (key, expected, found).
fn validate_render(frame: &FrameSpec, fk: &str) -> Result<(), (&'static str, String, Option<String>)> {
    let units = frame.units.ok_or(("units", "`units = \"saturation\"`, `\"luminance\"` or `\"relative\"` for a render frame".to_string(), None))?;
    match (units, frame.scale) {
        (RenderUnits::Relative, None) => return Err(("scale", "`scale = k` (cd/m² per pixel unit) with `units = \"relative\"`".into(), None)),
        (RenderUnits::Relative, Some(k)) if !(k.is_finite() && k > 0.0) => return Err(("scale", "a positive finite number".into(), Some(k.to_string()))),
        (RenderUnits::Saturation | RenderUnits::Luminance, Some(_)) => return Err(("scale", format!("no `scale` with `units = \"{}\"` (only `relative` takes one)", units.name()), None)),
        _ => {}
    }
    let settings = [("f_number", frame.f_number), ("exposure_time", frame.exposure_time), ("iso", frame.iso)];
    let given: Vec<&'static str> = settings.iter().filter(|(_, v)| v.is_some()).map(|(k, _)| *k).collect();
    if let Some(ev) = frame.ev100 {
        if !ev.is_finite() {
            return Err(("ev100", "a finite EV100".into(), Some(ev.to_string())));
        }
        if let Some(k) = given.first() {
            return Err((k, "either `ev100` or `f_number`/`exposure_time`/`iso`, not both".into(), None));
        }
    } else if frame.exposure_compensation.is_some() {
        return Err(("exposure_compensation", "`ev100` with it (exposure compensation applies to EV100)".into(), None));
    }
    if let Some(ec) = frame.exposure_compensation {
        if !ec.is_finite() {
            return Err(("exposure_compensation", "a finite number of stops".into(), Some(ec.to_string())));
        }
    }
    // Saturation units need a camera; the others take a whole one or none (a virtual camera).
    if frame.ev100.is_none() && (units == RenderUnits::Saturation || !given.is_empty()) {
        if let Some((k, _)) = settings.iter().find(|(_, v)| v.is_none()) {
            return Err((k, format!("the render's camera: `ev100`, or all of `f_number`, `exposure_time`, `iso` ({fk} has {})", if given.is_empty() { "none".to_string() } else { given.join(", ") }), None));
        }
    }
    let lens = &frame.lens;
    for (k, v) in [("lens.focal_length_mm", lens.focal_length_mm), ("lens.sensor_width_mm", lens.sensor_width_mm)] {
        if v.is_none() {
            return Err((k, "the render camera's lens geometry (a render has no EXIF)".into(), None));
        }
    }
    Ok(())
}

fn number_or_fraction<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Raw {
        Number(f64),
        Integer(i64),
        Text(String),
    }
    Ok(match Option::<Raw>::deserialize(d)? {
        None => None,
        Some(Raw::Number(v)) => Some(v),
        Some(Raw::Integer(v)) => Some(v as f64),
        Some(Raw::Text(s)) => Some(crate::numeric::parse_fraction(&s).map_err(serde::de::Error::custom)?.value()),
    })
}

/// Deserialises and validates one capture table found at `key` of the manifest `path`.
pub(super) fn capture_from_value(path: &Path, folder: &Path, key: &str, value: toml::Value) -> Result<Capture, ManifestError> {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let fallback_id = if key == "capture" { stem } else { format!("{stem}#{}", key.trim_start_matches("captures[").trim_end_matches(']')) };
    let id_hint = value.get("id").and_then(|v| v.as_str()).map(str::to_string).unwrap_or_else(|| fallback_id.clone());
    let mut spec: CaptureSpec = serde_path_to_error::deserialize(value).map_err(|e| {
        let inner = e.inner().to_string();
        let field = e.path().to_string();
        let key_path = if field == "." || field.is_empty() { key.to_string() } else { format!("{key}.{field}") };
        ManifestError::new(path, Some(&id_hint), key_path, "a valid capture entry").found(inner)
    })?;
    if spec.id.trim().is_empty() {
        spec.id = fallback_id;
    }
    validate(path, folder, key, &mut spec)?;
    Ok(Capture { manifest: path.to_path_buf(), spec })
}

fn validate(path: &Path, folder: &Path, key: &str, spec: &mut CaptureSpec) -> Result<(), ManifestError> {
    let id = spec.id.clone();
    let err = |k: String, expected: &str| ManifestError::new(path, Some(&id), k, expected);
    let positive = |k: String, v: f64| -> Result<(), ManifestError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(err(k, "a positive finite number").found(v.to_string()))
        }
    };
    positive(format!("{key}.lux"), spec.lux)?;
    match (&spec.hdri, &spec.bracket) {
        (Some(_), Some(_)) => return Err(err(format!("{key}.bracket"), "either `hdri` or `bracket`, not both")),
        (None, None) => return Err(err(format!("{key}.hdri"), "the HDRI file (or a `bracket` to merge)")),
        (Some(h), None) => spec.hdri = Some(resolve_inside(folder, h).map_err(|e| err(format!("{key}.hdri"), &e))?),
        (None, Some(b)) => {
            if b.frames.len() < 2 {
                return Err(err(format!("{key}.bracket.frames"), "at least two frames"));
            }
            if !matches!(b.mode.as_str(), "compat" | "robust") {
                return Err(err(format!("{key}.bracket.mode"), "`compat` or `robust`").found(b.mode.clone()));
            }
            let mut resolved = Vec::new();
            for (i, f) in b.frames.iter().enumerate() {
                resolved.push(resolve_inside(folder, f).map_err(|e| err(format!("{key}.bracket.frames[{i}]"), &e))?);
            }
            let bracket = spec.bracket.as_mut().expect("checked above");
            bracket.frames = resolved;
            for (name, values) in [("f_number", &bracket.f_number), ("exposure_time", &bracket.exposure_time), ("iso", &bracket.iso)] {
                if !(values.is_empty() || values.len() == 1 || values.len() == bracket.frames.len()) {
                    return Err(err(format!("{key}.bracket.{name}"), &format!("one value, or one per frame ({})", bracket.frames.len())).found(format!("{} values", values.len())));
                }
                if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                    return Err(err(format!("{key}.bracket.{name}"), "positive finite numbers").found(v.to_string()));
                }
            }
            if let Some(r) = &bracket.response {
                let keyword = matches!(r.to_ascii_lowercase().as_str(), "linear" | "srgb" | "debevec1997") || r.to_ascii_lowercase().starts_with("gamma:");
                if !keyword {
                    let path = resolve_inside(folder, Path::new(r)).map_err(|e| err(format!("{key}.bracket.response"), &format!("`linear`, `srgb`, `gamma:G`, `debevec1997` or an .rsp file: {e}")))?;
                    bracket.response = Some(path.display().to_string());
                }
            }
        }
    }
    if spec.frames.is_empty() {
        return Err(err(format!("{key}.frames"), "at least one `[[capture.frames]]` raw frame"));
    }
    for (i, frame) in spec.frames.iter_mut().enumerate() {
        let fk = format!("{key}.frames[{i}]");
        match (&frame.raw, &frame.render) {
            (Some(_), Some(_)) => return Err(err(format!("{fk}.render"), "either `raw` or `render`, not both")),
            (None, None) => return Err(err(format!("{fk}.raw"), "a raw file (`raw`) or a renderer's frame (`render`)")),
            (Some(raw), None) => {
                frame.raw = Some(resolve_inside(folder, raw).map_err(|e| err(format!("{fk}.raw"), &e))?);
                if let Some(k) = render_only_key(frame) {
                    return Err(err(format!("{fk}.{k}"), "no render key on a raw frame (it belongs to `render` frames)"));
                }
            }
            (None, Some(render)) => {
                frame.render = Some(resolve_inside(folder, render).map_err(|e| err(format!("{fk}.render"), &e))?);
                if frame.white_level.is_some() {
                    return Err(err(format!("{fk}.white_level"), "no `white_level` on a render frame (it belongs to `raw` frames)"));
                }
                validate_render(frame, &fk).map_err(|(k, expected, found)| {
                    let e = err(format!("{fk}.{k}"), &expected);
                    match found {
                        Some(f) => e.found(f),
                        None => e,
                    }
                })?;
            }
        }
        for (name, v) in [("f_number", frame.f_number), ("exposure_time", frame.exposure_time), ("iso", frame.iso)] {
            if let Some(v) = v {
                positive(format!("{fk}.{name}"), v)?;
            }
        }
        if !(frame.nd_stops.is_finite() && frame.nd_stops >= 0.0) {
            return Err(err(format!("{fk}.nd_stops"), "a finite number of stops ≥ 0").found(frame.nd_stops.to_string()));
        }
        for (name, v) in [("yaw_deg", frame.view.yaw_deg), ("pitch_deg", frame.view.pitch_deg), ("roll_deg", frame.view.roll_deg)] {
            if !v.is_finite() {
                return Err(err(format!("{fk}.view.{name}"), "a finite angle in degrees").found(v.to_string()));
            }
        }
        if frame.view.pitch_deg.abs() > 90.0 {
            return Err(err(format!("{fk}.view.pitch_deg"), "an elevation in [-90°, 90°]").found(frame.view.pitch_deg.to_string()));
        }
        let lens = &frame.lens;
        if lens.model.as_deref().is_some_and(|m| m.trim().is_empty()) {
            return Err(err(format!("{fk}.lens.model"), "a lens model name (as EXIF writes it), not an empty string"));
        }
        if let Some(p) = &lens.projection {
            if !LensSpec::PROJECTIONS.contains(&p.as_str()) {
                return Err(err(format!("{fk}.lens.projection"), "`rectilinear`, `equidistant` or `equisolid`").found(p.clone()));
            }
        }
        for (name, v) in [
            ("focal_length_mm", lens.focal_length_mm),
            ("sensor_width_mm", lens.sensor_width_mm),
            ("sensor_height_mm", lens.sensor_height_mm),
            ("focus_distance_m", lens.focus_distance_m),
            ("image_distance_m", lens.image_distance_m),
        ] {
            if let Some(v) = v {
                positive(format!("{fk}.lens.{name}"), v)?;
            }
        }
        for (name, v) in [("transmission", lens.transmission), ("vignetting", lens.vignetting)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                    return Err(err(format!("{fk}.lens.{name}"), "a factor in (0, 1]").found(v.to_string()));
                }
            }
        }
        if let Some(v) = lens.off_axis_deg {
            if !(v.is_finite() && v.abs() < 90.0) {
                return Err(err(format!("{fk}.lens.off_axis_deg"), "an angle in (-90°, 90°)").found(v.to_string()));
            }
        }
        if lens.focus_distance_m.is_some() && lens.image_distance_m.is_some() {
            return Err(err(format!("{fk}.lens"), "`focus_distance_m` or `image_distance_m`, not both (they conflict)"));
        }
        if let (Some(u), Some(f)) = (lens.focus_distance_m, lens.focal_length_mm) {
            if u <= f / 1000.0 {
                return Err(err(format!("{fk}.lens.focus_distance_m"), "a distance greater than the focal length").found(u.to_string()));
            }
        }
    }
    Ok(())
}
