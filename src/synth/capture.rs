//! A complete synthetic capture folder: the HDRI, the metered lux, simulated raw frames, the
//! capture manifest the harness reads, and the truth it should recover.
//!
//! ```text
//! DIR/scene.exr          the HDRI (relative units: absolute cd/m² × hdri_scale; optionally clipped)
//! DIR/frames/frame_NN.dng simulated raw frames (RGGB, linear-sRGB camera, Exif exposure)
//! DIR/capture.toml       the manifest ([capture] + [[capture.frames]], the harness's schema)
//! DIR/truth.json         exact E, metered lux, every fault with its value, seed, expected ratios
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::camera::{auto_exposure_time, normalised_exposure, simulate_frame, Faults, NdFilter, Sensor};
use super::scenes::Scene;
use super::SynthError;
use crate::geometry::{render_view, CameraModel, Projection, View};
use crate::image::{read_image, write_exr, ExrSample};
use crate::photometry::exposure::image_distance;
use crate::photometry::hemisphere::{apply_scale, upper_hemisphere_illuminance};
use crate::photometry::{CameraExposure, IlluminanceMethod};
use crate::raw::dng::{write_dng, CfaPattern, DngFrame};
use crate::raw::exif::{ExifExposure, Rational};
use crate::util::atomic_write_bytes;
use crate::Image;

/// Where the scene comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneSource {
    /// An analytic sky rendered at `panorama_height`.
    Analytic(Scene),
    /// A real equirectangular panorama, calibrated (method `exact`) to `lux`.
    Hdri {
        /// The panorama file.
        path: PathBuf,
        /// Its true upper-hemisphere illuminance, lx.
        lux: f64,
    },
}

/// One simulated frame: camera geometry and settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameSpec {
    /// Lens, sensor, pixel grid and view.
    pub camera: CameraModel,
    /// f-number.
    pub f_number: f64,
    /// ISO speed.
    pub iso: f64,
    /// Exposure time as an exact rational (numerator, denominator) seconds; `None` = auto
    /// (99th-percentile luminance at 60 % of saturation, rounded to 1/N s).
    pub exposure_time: Option<(u32, u32)>,
    /// Focus distance, metres (sets the image distance).
    pub focus_distance_m: f64,
}

impl FrameSpec {
    /// A full-frame 24 mm rectilinear frame of `width × height` pixels at f/8, ISO 100, auto exposure.
    pub fn rectilinear(view: View, width: usize, height: usize) -> Self {
        Self {
            camera: CameraModel {
                projection: Projection::Rectilinear,
                focal_length_mm: 24.0,
                sensor_width_mm: 36.0,
                sensor_height_mm: 24.0,
                width,
                height,
                view,
            },
            f_number: 8.0,
            iso: 100.0,
            exposure_time: None,
            focus_distance_m: 5.0,
        }
    }

    /// An 8 mm equisolid 180° fisheye on a 24 × 24 mm sensor of `size × size` pixels.
    pub fn fisheye(view: View, size: usize) -> Self {
        let mut f = Self::rectilinear(view, size, size);
        f.camera.projection = Projection::Equisolid;
        f.camera.focal_length_mm = 8.0;
        f.camera.sensor_width_mm = 24.0;
        f.camera.sensor_height_mm = 24.0;
        f
    }
}

/// Everything `luxcheck synth` needs to write a capture folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthSpec {
    /// Capture id written to the manifest.
    pub id: String,
    /// The scene.
    pub source: SceneSource,
    /// Rows of the rendered panorama (analytic scenes).
    pub panorama_height: usize,
    /// The written HDRI is absolute luminance × this (a real HDRI is in relative units).
    pub hdri_scale: f64,
    /// Clip the written HDRI at this absolute luminance (cd/m²), simulating a clipped HDRI;
    /// the metered lux stays the truth.
    pub hdri_clip: Option<f64>,
    /// Relative meter error: metered lux = truth × (1 + meter_error).
    pub meter_error: f64,
    /// DIN 5032-7 meter class written to the manifest.
    pub meter_class: Option<String>,
    /// The frames.
    pub frames: Vec<FrameSpec>,
    /// Sensor electronics.
    pub sensor: Sensor,
    /// Injected faults (the same for every frame).
    pub faults: Faults,
    /// Supersampling factor of the simulated camera (n × n samples per pixel).
    pub supersample: usize,
    /// Noise seed; frame i uses seed + i.
    pub seed: u64,
    /// Write f_number/exposure_time/iso into the manifest too (they are always in the DNG Exif).
    pub exposure_in_manifest: bool,
    /// Write the HDRI as 16-bit half floats instead of 32-bit floats (values above 65504
    /// after `hdri_scale` are an error of the EXR writer).
    pub exr_half: bool,
}

impl SynthSpec {
    /// Defaults: 1024-row panorama, three frames (two 600×400 rectilinear views and a 400×400
    /// zenith fisheye), f/8 ISO 100 auto exposure, noise on, no faults, seed 1.
    pub fn new(id: impl Into<String>, source: SceneSource) -> Self {
        Self {
            id: id.into(),
            source,
            panorama_height: 1024,
            hdri_scale: 1e-3,
            hdri_clip: None,
            meter_error: 0.0,
            meter_class: None,
            frames: vec![
                FrameSpec::rectilinear(View::new(0.0, 30.0, 0.0), 600, 400),
                FrameSpec::rectilinear(View::new(120.0, 15.0, 0.0), 600, 400),
                FrameSpec::fisheye(View::new(0.0, 90.0, 0.0), 400),
            ],
            sensor: Sensor::default(),
            faults: Faults::default(),
            supersample: 4,
            seed: 1,
            exposure_in_manifest: false,
            exr_half: false,
        }
    }
}

/// What one written frame is, and what a correct harness should find.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Raw file, relative to the capture folder.
    pub raw: String,
    /// Camera geometry.
    pub camera: CameraModel,
    /// Settings written to the DNG Exif.
    pub f_number: f64,
    /// Exposure time, s.
    pub exposure_time: f64,
    /// Exposure time as written (numerator, denominator).
    pub exposure_time_rational: (u32, u32),
    /// ISO speed.
    pub iso: f64,
    /// Focus distance, m.
    pub focus_distance_m: f64,
    /// The exposure the simulated camera really made (true lens, flare).
    pub true_exposure: CameraExposure,
    /// The exposure the manifest implies (ISO default lens, no flare).
    pub nominal_exposure: CameraExposure,
    /// Σ min(pred, 1) / Σ min(raw, 1) over valid CFA sites, noise-free: prediction from the HDRI
    /// calibrated (method `exact`) to the metered lux with the nominal exposure and the stated
    /// ND density (2^−nd_stops; its flat-field error is a fault the prediction does not know).
    pub expected_clipped_ratio: f64,
    /// Fraction of valid sites at or above the clip level in the raw frame.
    pub saturated_fraction: f64,
}

/// The truth of a synthetic capture (`truth.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureTruth {
    /// Capture id.
    pub id: String,
    /// Scene description (analytic scene, or the source HDRI path).
    pub scene: serde_json::Value,
    /// Exact upper-hemisphere illuminance of the true scene, lx.
    pub exact_lux: f64,
    /// Its error bound / estimate, lx.
    pub exact_lux_error_bound: f64,
    /// How it was obtained.
    pub exact_lux_method: String,
    /// The manifest's lux.
    pub metered_lux: f64,
    /// Relative meter error injected.
    pub meter_error: f64,
    /// Meter class written.
    pub meter_class: Option<String>,
    /// The written HDRI file (relative).
    pub hdri: String,
    /// Written = absolute × this.
    pub hdri_scale: f64,
    /// Absolute clip plateau, if any.
    pub hdri_clip: Option<f64>,
    /// Fraction of HDRI pixels changed by clipping.
    pub hdri_clipped_fraction: f64,
    /// Scale a correct calibration (method `exact`) applies to the written HDRI.
    pub expected_calibration_scale: f64,
    /// Sensor electronics.
    pub sensor: Sensor,
    /// Faults injected in every frame.
    pub faults: Faults,
    /// Noise seed (frame i uses seed + i).
    pub seed: u64,
    /// Supersampling of the simulated camera.
    pub supersample: usize,
    /// Frames.
    pub frames: Vec<FrameTruth>,
}

fn file_error(path: &Path, e: impl std::fmt::Display) -> SynthError {
    SynthError::File {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The nominal exposure the manifest implies for a frame: its settings, focal length from the
/// lens, image distance from the focus distance, ISO 12232 default lens factors, no flare.
pub fn nominal_exposure(frame: &FrameSpec, exposure_time: f64) -> Result<CameraExposure, SynthError> {
    let focal = frame.camera.focal_length_mm / 1000.0;
    let mut e = CameraExposure::with_defaults(frame.f_number, exposure_time, frame.iso);
    e.focal_length = focal;
    e.image_distance = image_distance(focal, frame.focus_distance_m)?;
    e.validate()?;
    Ok(e)
}

/// The absolute-luminance scene panorama of a spec and its exact illuminance.
pub fn scene_panorama(spec: &SynthSpec) -> Result<(Image, f64, f64, String, serde_json::Value), SynthError> {
    match &spec.source {
        SceneSource::Analytic(scene) => {
            let image = scene.render(spec.panorama_height)?;
            let exact = scene.exact_illuminance();
            Ok((image, exact.lux, exact.error_bound, exact.method.to_string(), serde_json::to_value(scene).unwrap_or_default()))
        }
        SceneSource::Hdri { path, lux } => {
            if !(lux.is_finite() && *lux > 0.0) {
                return Err(SynthError::invalid("lux", *lux, "a positive illuminance in lx"));
            }
            let mut image = read_image(path)?;
            let e = upper_hemisphere_illuminance(image.pixels.view(), image.colourspace.luminance_weights(), IlluminanceMethod::Exact)
                .map_err(|err| file_error(path, err))?;
            if e.is_nan() || e <= 0.0 {
                return Err(file_error(path, "the panorama is black above the horizon; it cannot be calibrated"));
            }
            apply_scale(image.pixels.view_mut(), lux / e);
            Ok((image, *lux, 0.0, "calibrated (exact method) to the given lux".into(), serde_json::json!({"kind": "hdri", "path": path})))
        }
    }
}

fn fmt_f64(v: f64) -> String {
    format!("{v:?}")
}

fn toml_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

/// Writes a complete capture folder for `spec` into `dir` (created if missing) and returns
/// its truth. `progress` receives one line per step.
pub fn write_capture(spec: &SynthSpec, dir: &Path, progress: &dyn Fn(&str)) -> Result<CaptureTruth, SynthError> {
    spec.faults.validate()?;
    if spec.frames.is_empty() {
        return Err(SynthError::invalid("frames", 0.0, "at least one frame"));
    }
    if !(spec.hdri_scale.is_finite() && spec.hdri_scale > 0.0) {
        return Err(SynthError::invalid("hdri_scale", spec.hdri_scale, "a positive factor"));
    }
    if !(spec.meter_error.is_finite() && spec.meter_error > -1.0) {
        return Err(SynthError::invalid("meter_error", spec.meter_error, "a relative error > −1"));
    }
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(|e| file_error(&frames_dir, e))?;

    progress("rendering scene");
    let (absolute, exact_lux, exact_err, exact_method, scene_json) = scene_panorama(spec)?;
    let metered_lux = exact_lux * (1.0 + spec.meter_error);

    // The HDRI as written: relative units, optionally clipped at a plateau.
    let mut written = absolute.clone();
    let mut clipped = 0usize;
    let plateau = spec.hdri_clip.map(|c| (c * spec.hdri_scale) as f32);
    written.pixels.mapv_inplace(|v| {
        let s = (v as f64 * spec.hdri_scale) as f32;
        match plateau {
            Some(p) if s > p => {
                clipped += 1;
                p
            }
            _ => s,
        }
    });
    let clipped_fraction = clipped as f64 / written.pixels.len().max(1) as f64;
    written.attributes.insert("luxcheck:hdri_scale".into(), fmt_f64(spec.hdri_scale));
    let hdri_path = dir.join("scene.exr");
    progress("writing scene.exr");
    let sample = if spec.exr_half { ExrSample::Half } else { ExrSample::Float };
    if spec.exr_half {
        let max = written.pixels.iter().fold(0.0f32, |m, &v| m.max(v));
        if max > 65504.0 {
            return Err(file_error(
                &hdri_path,
                format!("largest value {max} exceeds the half-float range (65504): lower --hdri-scale (now {}) or write 32-bit floats", spec.hdri_scale),
            ));
        }
        // Store what the file will hold, so the expected calibration is that of the written HDRI.
        written.pixels.mapv_inplace(|v| half::f16::from_f32(v).to_f32());
    }
    write_exr(&hdri_path, &written, sample)?;

    // What a correct harness predicts from: the written HDRI calibrated to the metered lux.
    let e_written = upper_hemisphere_illuminance(written.pixels.view(), written.colourspace.luminance_weights(), IlluminanceMethod::Exact)
        .map_err(|err| file_error(&hdri_path, err))?;
    let calibration_scale = metered_lux / e_written;
    let mut calibrated = written.clone();
    apply_scale(calibrated.pixels.view_mut(), calibration_scale);

    let mut frames = Vec::new();
    for (index, frame) in spec.frames.iter().enumerate() {
        progress(&format!("frame {}/{}", index + 1, spec.frames.len()));
        let camera = frame.camera;
        camera.validate()?;
        let (num, den) = match frame.exposure_time {
            Some(t) => t,
            None => {
                let (view, valid) = render_view(&absolute, &camera);
                let probe = nominal_exposure(frame, 1.0)?;
                auto_exposure_time(&view, &valid, &probe, 0.6)
            }
        };
        if num == 0 || den == 0 {
            return Err(SynthError::invalid(format!("frames[{index}].exposure_time"), 0.0, "a positive rational n/d"));
        }
        let t = num as f64 / den as f64;
        let nominal = nominal_exposure(frame, t)?;
        let seed = spec.seed.wrapping_add(index as u64);
        let sim = simulate_frame(&absolute, &camera, &nominal, &spec.sensor, &spec.faults, spec.supersample, seed)?;

        // Expected clipped-luminance ratio from noise-free site values.
        let (pred_view, _) = render_view(&calibrated, &camera);
        // The harness knows the stated ND density (the manifest's nd_stops), not its flat-field error.
        let stated = Faults {
            nd: spec.faults.nd.map(|nd| NdFilter {
                stops: nd.stops,
                flat_field_c: 0.0,
            }),
            ..Faults::none()
        };
        let pred = normalised_exposure(&pred_view, &camera, &nominal, &stated);
        let clip = spec.faults.early_clip.unwrap_or(1.0);
        let (mut sp, mut sr, mut sat, mut n) = (0.0, 0.0, 0usize, 0usize);
        for ((y, x), &ok) in sim.valid.indexed_iter() {
            if !ok {
                continue;
            }
            let raw = sim.normalised_exposure[[y, x]];
            sp += pred[[y, x]].min(1.0);
            sr += raw.min(clip);
            sat += usize::from(raw >= clip);
            n += 1;
        }

        let raw_name = format!("frames/frame_{index:02}.dng");
        let raw_path = dir.join(&raw_name);
        let mut dng = DngFrame::linear_srgb_camera(
            camera.width as u32,
            camera.height as u32,
            CfaPattern::Rggb,
            sim.data,
            spec.sensor.black_level,
            spec.sensor.white_level,
        );
        let res_per_cm = |pixels: usize, mm: f64| Rational::new((pixels as f64 * 10.0 / mm * 1000.0).round() as i64, 1000);
        let diag = camera.sensor_width_mm.hypot(camera.sensor_height_mm);
        dng.exposure = ExifExposure {
            f_number: Some(Rational::new((frame.f_number * 1000.0).round() as i64, 1000)),
            exposure_time: Some(Rational::new(num as i64, den as i64)),
            iso: Some(frame.iso.round() as u32),
            focal_length_mm: Some(Rational::new((camera.focal_length_mm * 1000.0).round() as i64, 1000)),
            focal_length_35mm: Some((camera.focal_length_mm * 43.266_615 / diag).round() as u32),
            focal_plane_x_resolution: Some(res_per_cm(camera.width, camera.sensor_width_mm)),
            focal_plane_y_resolution: Some(res_per_cm(camera.height, camera.sensor_height_mm)),
            focal_plane_resolution_unit: Some(3),
            ..ExifExposure::default()
        };
        dng.model = "luxcheck synthetic linear sRGB camera".into();
        write_dng(&raw_path, &dng).map_err(|e| SynthError::Raw(e.to_string()))?;

        frames.push(FrameTruth {
            raw: raw_name,
            camera,
            f_number: frame.f_number,
            exposure_time: t,
            exposure_time_rational: (num, den),
            iso: frame.iso,
            focus_distance_m: frame.focus_distance_m,
            true_exposure: sim.exposure,
            nominal_exposure: nominal,
            expected_clipped_ratio: if sr > 0.0 { sp / sr } else { f64::NAN },
            saturated_fraction: sat as f64 / n.max(1) as f64,
        });
    }

    let truth = CaptureTruth {
        id: spec.id.clone(),
        scene: scene_json,
        exact_lux,
        exact_lux_error_bound: exact_err,
        exact_lux_method: exact_method,
        metered_lux,
        meter_error: spec.meter_error,
        meter_class: spec.meter_class.clone(),
        hdri: "scene.exr".into(),
        hdri_scale: spec.hdri_scale,
        hdri_clip: spec.hdri_clip,
        hdri_clipped_fraction: clipped_fraction,
        expected_calibration_scale: calibration_scale,
        sensor: spec.sensor,
        faults: spec.faults,
        seed: spec.seed,
        supersample: spec.supersample,
        frames,
    };
    let manifest = manifest_toml(spec, &truth);
    let path = dir.join("capture.toml");
    atomic_write_bytes(&path, manifest.as_bytes()).map_err(|e| file_error(&path, e))?;
    let path = dir.join("truth.json");
    let json = serde_json::to_string_pretty(&truth).map_err(|e| file_error(&path, e))?;
    atomic_write_bytes(&path, json.as_bytes()).map_err(|e| file_error(&path, e))?;
    Ok(truth)
}

/// The capture manifest in the harness's schema (see the design doc).
pub fn manifest_toml(spec: &SynthSpec, truth: &CaptureTruth) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Synthetic capture written by `luxcheck synth`; the truth is in truth.json.");
    let _ = writeln!(s, "[capture]");
    let _ = writeln!(s, "id = {}", toml_string(&truth.id));
    let _ = writeln!(s, "hdri = \"scene.exr\"");
    let _ = writeln!(s, "colourspace = \"sRGB\"");
    let _ = writeln!(s, "lux = {}", fmt_f64(truth.metered_lux));
    if let Some(c) = &truth.meter_class {
        let _ = writeln!(s, "meter_class = {}", toml_string(c));
    }
    for f in &truth.frames {
        let c = &f.camera;
        let _ = writeln!(s, "\n[[capture.frames]]");
        let _ = writeln!(s, "raw = {}", toml_string(&f.raw));
        if spec.exposure_in_manifest {
            let _ = writeln!(s, "f_number = {}", fmt_f64(f.f_number));
            let _ = writeln!(s, "exposure_time = {}", fmt_f64(f.exposure_time));
            let _ = writeln!(s, "iso = {}", fmt_f64(f.iso));
        }
        let nd = spec.faults.nd.map_or(0.0, |nd| nd.stops);
        let _ = writeln!(s, "nd_stops = {}", fmt_f64(nd));
        let _ = writeln!(
            s,
            "view = {{ yaw_deg = {}, pitch_deg = {}, roll_deg = {} }}",
            fmt_f64(c.view.yaw_deg),
            fmt_f64(c.view.pitch_deg),
            fmt_f64(c.view.roll_deg)
        );
        let _ = writeln!(
            s,
            "lens = {{ projection = \"{}\", focal_length_mm = {}, sensor_width_mm = {}, sensor_height_mm = {}, focus_distance_m = {} }}",
            c.projection.name(),
            fmt_f64(c.focal_length_mm),
            fmt_f64(c.sensor_width_mm),
            fmt_f64(c.sensor_height_mm),
            fmt_f64(f.focus_distance_m)
        );
    }
    s
}
