//! Bracket merging and camera-response recovery (stage `merge`).
//!
//! Input: frames of one exposure bracket — LDR files (JPEG/PNG/TIFF, linearised by a
//! [`Response`]) or linear frames (1.0 = white level) — with their exposures.
//! Output: one scene-referred HDR [`Image`] in colour-hdri's units: each frame's linear value
//! times its average luminance `12.5 N² / (t S)` (cd/m² for a meter-calibrated camera).
//!
//! Two modes:
//! - [`MergeMode::Compat`]: colour-hdri 0.2.6 `image_stack_to_HDRI`, value for value
//!   ([`compat`]).
//! - [`MergeMode::Robust`]: saturation from the white level (not `z ≥ 0.99`), inverse-variance
//!   weights from a shot + read + quantisation noise model, ghost rejection against a robust
//!   per-pixel estimate, and an explicit map of pixels clipped in every frame ([`robust`]).
//!
//! Frames stay in their stored integer type; both modes stream over rows in parallel and hold
//! no float copy of any frame. Response recovery (Debevec 1997) is in [`debevec1997`].

pub mod compat;
pub mod debevec1997;
pub mod files;
pub mod fisheye;
pub mod kind;
pub mod linalg;
pub mod response;
pub mod robust;
pub mod weighting;

use std::path::{Path, PathBuf};

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::image::Image;
use crate::photometry::Colourspace;
use crate::raw::ldr::{self, LdrError, StoredFrame, StoredPixels};

pub use files::{merge_to_files, MergeOutputs, MergeReport};
pub use kind::{FrameKind, RequestedResponse};
pub use response::{HdrgenResponse, Response, ResponseError, ResponseTable};
pub use weighting::Weighting;

/// Errors of bracket merging; each names the file or option at fault.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No frames were given.
    #[error("no frames to merge: give at least one image")]
    NoFrames,
    /// A frame could not be read.
    #[error(transparent)]
    Frame(#[from] LdrError),
    /// The frame's EXIF could not be read.
    #[error("{0}; give the exposure with --f-number, --exposure-time and --iso")]
    Exif(crate::raw::RawError),
    /// An exposure field is neither in the EXIF nor given.
    #[error("{path}: EXIF field {field} is missing; pass --{flag} to give it")]
    MissingExposure { path: PathBuf, field: &'static str, flag: &'static str },
    /// A raw frame could not be developed.
    #[error(transparent)]
    Raw(crate::raw::RawError),
    /// A linear (float) frame could not be read.
    #[error(transparent)]
    Image(#[from] crate::image::ImageError),
    /// The response could not be read.
    #[error(transparent)]
    Response(#[from] ResponseError),
    /// The camera response could not be recovered from the frames.
    #[error("camera response recovery: {0}")]
    ResponseRecovery(String),
    /// Frames differ in size.
    #[error("{path}: frame is {width}×{height}, but {first} is {first_width}×{first_height}; all frames of a bracket must have the same size")]
    SizeMismatch {
        path: PathBuf,
        width: usize,
        height: usize,
        first: PathBuf,
        first_width: usize,
        first_height: usize,
    },
    /// An exposure value is missing, non-positive or non-finite.
    #[error("{path}: {field} = {value} is not a positive finite number")]
    BadExposure { path: PathBuf, field: &'static str, value: f64 },
    /// An override list has the wrong length.
    #[error("--{flag} was given {given} values for {frames} frames; give one value for all frames or one per frame")]
    OverrideCount { flag: &'static str, given: usize, frames: usize },
    /// Linear (raw/float) and 8/16-bit frames in one bracket.
    #[error("{path}: a {kind} frame in a bracket whose first frame {first} is a {first_kind} frame; linear (raw, float) and 8/16-bit frames cannot be merged together (their values mean different things)")]
    MixedBracket { path: PathBuf, kind: &'static str, first: PathBuf, first_kind: &'static str },
    /// An LDR response was asked for on linear frames.
    #[error("{path}: response `{response}` given for a {kind} frame, whose values are already linear (1.0 = white level); raw and float frames are always merged with the linear response — drop --response (or bracket.response) or set it to `linear`")]
    LdrResponseOnLinearFrame { path: PathBuf, kind: &'static str, response: String },
    /// The Debevec weighting has no positive weight anywhere in a frame.
    #[error("{path}: every pixel is at the ends of the range, the Debevec 1997 weighting has no positive weight")]
    NoUsablePixels { path: PathBuf },
    /// A ghost or clipped-pixel map could not be encoded or written.
    #[error("{path}: {message}")]
    WriteMap { path: PathBuf, message: String },
}

/// How to combine the frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MergeMode {
    /// colour-hdri `image_stack_to_HDRI`, value for value.
    #[default]
    Compat,
    /// White-level saturation, noise-optimal weights, ghost rejection, clipped-pixel report.
    Robust,
}

impl MergeMode {
    /// Name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            MergeMode::Compat => "compat",
            MergeMode::Robust => "robust",
        }
    }
}

/// Exposure settings of one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FrameExposure {
    /// Aperture f-number N.
    pub f_number: f64,
    /// Exposure time t [s].
    pub exposure_time: f64,
    /// ISO speed S.
    pub iso: f64,
}

impl FrameExposure {
    /// colour-hdri `average_luminance(N, t, S)` = `N² / t / S · 12.5` (ISO 2720 reflected-light
    /// calibration constant K = 12.5): the scene luminance that exposes to a linear value of 1.
    pub fn average_luminance(&self) -> f64 {
        self.f_number * self.f_number / self.exposure_time / self.iso * 12.5
    }
}

/// Noise model of the robust mode, in units of the white level (1.0 = saturation):
/// `Var(y) = shot_gain · y + read_noise² + (Δy)²/12`, `Δy` the linear step of one code value.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NoiseModel {
    /// Shot-noise variance per unit signal: 1 / full-well capacity in electrons.
    pub shot_gain: f64,
    /// Read-noise standard deviation (fraction of the white level).
    pub read_noise: f64,
}

impl Default for NoiseModel {
    /// A full-frame sensor at base ISO: full well ≈ 30 000 e⁻, read noise ≈ 5 e⁻.
    fn default() -> Self {
        Self { shot_gain: 1.0 / 30000.0, read_noise: 5.0 / 30000.0 }
    }
}

/// Options of [`merge_files`] / [`merge_frames`].
#[derive(Debug, Clone)]
pub struct MergeOptions {
    /// Merge mode.
    pub mode: MergeMode,
    /// Weighting function (compat mode; robust mode uses noise-optimal weights).
    pub weighting: Weighting,
    /// How stored values become linear values.
    pub response: Response,
    /// Per-frame or global overrides of the EXIF exposure (empty = use EXIF).
    pub f_number: Vec<f64>,
    /// Exposure time overrides [s].
    pub exposure_time: Vec<f64>,
    /// ISO overrides.
    pub iso: Vec<f64>,
    /// Noise model (robust mode).
    pub noise: NoiseModel,
    /// Ghost rejection threshold in standard deviations (robust mode).
    pub ghost_sigma: f64,
    /// Relative model error added to the noise in the ghost test (response and EXIF
    /// inaccuracy: shutter times are rounded by up to 6.7 %).
    pub ghost_relative_tolerance: f64,
    /// Linear value at or above which a float frame counts as saturated (1.0 = white level).
    pub white_level: f64,
    /// Colourspace of the frames' linear RGB.
    pub colourspace: Colourspace,
    /// White level of raw frames: the files', a raw code, or `auto` (the lowest clipping
    /// plateau detected in any frame of the bracket, used for every frame: one sensor).
    pub raw_white_level: crate::raw::WhiteLevelChoice,
}

impl Default for MergeOptions {
    fn default() -> Self {
        Self {
            mode: MergeMode::Compat,
            weighting: Weighting::Debevec1997,
            response: Response::Linear,
            f_number: vec![],
            exposure_time: vec![],
            iso: vec![],
            noise: NoiseModel::default(),
            ghost_sigma: 4.0,
            ghost_relative_tolerance: 0.1,
            white_level: 1.0,
            colourspace: Colourspace::default(),
            raw_white_level: crate::raw::WhiteLevelChoice::File,
        }
    }
}

/// A frame ready to merge: stored pixels and exposure.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Decoded pixels in their stored type.
    pub stored: StoredFrame,
    /// Exposure settings.
    pub exposure: FrameExposure,
}

/// A frame as used by the merge, for reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FrameReport {
    /// The frame's file.
    pub path: PathBuf,
    /// Its exposure settings.
    #[serde(flatten)]
    pub exposure: FrameExposure,
    /// `12.5 N² / (t S)`: the factor its linear values were multiplied by.
    pub average_luminance: f64,
    /// What the frame holds: raw, float or 8/16-bit.
    pub kind: FrameKind,
    /// The response its values were decoded with.
    pub response: String,
}

/// Result of a merge.
#[derive(Debug, Clone)]
pub struct MergeResult {
    /// The merged HDR image (colour-hdri units, see the module doc).
    pub image: Image,
    /// Frames in merge order (darkest first: ascending `t S / N²`).
    pub frames: Vec<FrameReport>,
    /// Human-readable warnings (clipped pixels, ghosts, non-positive values).
    pub warnings: Vec<String>,
    /// Pixels saturated in every frame, even the shortest exposure.
    pub clipped_in_all_frames: usize,
    /// Per pixel: saturated in every frame.
    pub clipped_map: Array2<bool>,
    /// Share of the image's summed luminance carried by those pixels (a lower bound: their
    /// true values are higher than the clipped ones).
    pub clipped_luminance_fraction: f64,
    /// Per pixel: frames rejected as ghosts (robust mode; all zero in compat mode).
    pub ghost_rejections: Array2<u8>,
    /// Pixels where at least one frame was rejected.
    pub ghost_pixels: usize,
}

/// Reads the frames (in parallel), applies exposure overrides and merges them; see [`merge_frames`].
/// Integer images (JPEG/PNG/TIFF) are read by [`ldr::read_stored_frame`]; EXR and Radiance files
/// by [`crate::image::read_image`] as linear float frames.
pub fn merge_files(paths: &[PathBuf], opts: &MergeOptions) -> Result<MergeResult, MergeError> {
    if paths.is_empty() {
        return Err(MergeError::NoFrames);
    }
    let frames = read_frames(paths, opts)?;
    merge_frames(&frames, opts)
}

/// Reads frames in parallel (decoded pixels in their stored type, exposure from EXIF or the
/// overrides in `opts`), in the order given.
pub fn read_frames(paths: &[PathBuf], opts: &MergeOptions) -> Result<Vec<Frame>, MergeError> {
    read_frames_noting(paths, opts).map(|(frames, _)| frames)
}

/// [`read_frames`], with notes on the raw frames' white levels: clipping plateaus found below
/// a file's level (`white level suspect: …`) and the level `auto` chose. With
/// `raw_white_level = auto`, the lowest level detected in any frame develops every raw frame
/// (frames that do not clip, the short exposures, show no plateau of their own).
pub fn read_frames_noting(paths: &[PathBuf], opts: &MergeOptions) -> Result<(Vec<Frame>, Vec<String>), MergeError> {
    let read = |choice: crate::raw::WhiteLevelChoice| -> Result<Vec<(Frame, Option<crate::raw::WhiteLevelUsed>)>, MergeError> {
        paths.par_iter().enumerate().map(|(i, p)| read_frame(p, i, paths.len(), opts, choice)).collect()
    };
    let mut frames = read(opts.raw_white_level)?;
    if opts.raw_white_level == crate::raw::WhiteLevelChoice::Auto {
        let detected = frames.iter().filter_map(|(_, w)| w.as_ref()?.detection.level()).min();
        if let Some(level) = detected {
            for (i, (frame, used)) in frames.iter_mut().enumerate() {
                if used.as_ref().is_some_and(|u| u.level != level) {
                    *frame = read_frame(&paths[i], i, paths.len(), opts, crate::raw::WhiteLevelChoice::Fixed(level))?.0;
                    if let Some(u) = used.as_mut() {
                        u.level = level;
                        u.source = "auto (clipping plateau of another frame of the bracket)".into();
                    }
                }
            }
        }
    }
    let mut notes = Vec::new();
    for (frame, used) in &frames {
        let Some(used) = used else { continue };
        if let Some(summary) = used.suspect_summary() {
            notes.push(format!("{}: {summary}", frame.stored.path.display()));
        } else if opts.raw_white_level != crate::raw::WhiteLevelChoice::File {
            notes.push(format!("{}: white level {} ({})", frame.stored.path.display(), used.level, used.source));
        }
    }
    Ok((frames.into_iter().map(|(f, _)| f).collect(), notes))
}

/// The image container of a file by its content ([`crate::image::sniff_file`]); `None`: not
/// an image but a camera raw (DNG, CR2, RW2, ORF, or any format the sniffer does not know).
fn image_format(path: &Path) -> Option<crate::image::ImageFormat> {
    let format = crate::image::sniff_file(path).ok().flatten()?;
    if format.is_raw() {
        return None;
    }
    format.image_format()
}

/// Whether the file is an HDR float format (OpenEXR, Radiance), by its magic bytes.
pub fn is_float_image(path: &Path) -> bool {
    matches!(
        image_format(path),
        Some(crate::image::ImageFormat::OpenExr | crate::image::ImageFormat::Radiance)
    )
}

fn pick(list: &[f64], i: usize) -> Option<f64> {
    match list.len() {
        0 => None,
        1 => Some(list[0]),
        _ => list.get(i).copied(),
    }
}

fn read_frame(path: &Path, index: usize, count: usize, opts: &MergeOptions, white_level: crate::raw::WhiteLevelChoice) -> Result<(Frame, Option<crate::raw::WhiteLevelUsed>), MergeError> {
    for (flag, list) in [("f-number", &opts.f_number), ("exposure-time", &opts.exposure_time), ("iso", &opts.iso)] {
        if list.len() > 1 && list.len() != count {
            return Err(MergeError::OverrideCount { flag, given: list.len(), frames: count });
        }
    }
    let mut raw_exposure = None;
    let mut white_used = None;
    let stored = match image_format(path) {
        Some(crate::image::ImageFormat::OpenExr | crate::image::ImageFormat::Radiance) => {
            let img = crate::image::read_image(path)?;
            let (h, w, _) = img.pixels.dim();
            let data: Vec<f32> = img.pixels.iter().copied().collect();
            StoredFrame { path: path.to_path_buf(), width: w, height: h, pixels: StoredPixels::F32(data), saturated: None }
        }
        Some(_) => ldr::read_stored_frame(path)?,
        // Not an image container: a raw frame, developed to linear RGB (1.0 = white level)
        // with the decoder's per-pixel saturation mask (any CFA site at the white level).
        None => {
            let dev = crate::raw::develop(path, &crate::raw::DevelopOptions { colourspace: opts.colourspace, white_level, ..Default::default() })
                .map_err(MergeError::Raw)?;
            white_used = Some(dev.white_level.clone());
            let (h, w, _) = dev.image.pixels.dim();
            let m = &dev.metadata;
            raw_exposure = Some((m.f_number.map(|r| r.value()), m.exposure_time.map(|r| r.value()), m.iso.map(|v| v as f64)));
            StoredFrame {
                path: path.to_path_buf(),
                width: w,
                height: h,
                pixels: StoredPixels::F32(dev.image.pixels.iter().copied().collect()),
                saturated: Some(dev.saturated.iter().copied().collect()),
            }
        }
    };
    let overrides = [pick(&opts.f_number, index), pick(&opts.exposure_time, index), pick(&opts.iso, index)];
    let (f_exif, t_exif, s_exif) = if overrides.iter().all(Option::is_some) {
        (None, None, None)
    } else if let Some(e) = raw_exposure {
        e
    } else {
        let e = crate::raw::exif::read_exif_exposure(path).map_err(MergeError::Exif)?;
        (e.f_number.map(|r| r.value()), e.exposure_time.map(|r| r.value()), e.iso.map(|v| v as f64))
    };
    let field = |over: Option<f64>, exif: Option<f64>, name: &'static str, flag: &'static str| -> Result<f64, MergeError> {
        let v = over.or(exif).ok_or_else(|| MergeError::MissingExposure { path: path.to_path_buf(), field: name, flag })?;
        if !(v.is_finite() && v > 0.0) {
            return Err(MergeError::BadExposure { path: path.to_path_buf(), field: name, value: v });
        }
        Ok(v)
    };
    let exposure = FrameExposure {
        f_number: field(overrides[0], f_exif, "FNumber", "f-number")?,
        exposure_time: field(overrides[1], t_exif, "ExposureTime", "exposure-time")?,
        iso: field(overrides[2], s_exif, "PhotographicSensitivity (ISO)", "iso")?,
    };
    Ok((Frame { stored, exposure }, white_used))
}

/// Recovers the camera response of an 8-bit bracket as colour-hdri's
/// `camera_response_functions_Debevec1997` does by default (Grossberg 2003 samples, 1000 of
/// them; Debevec 1997 g_solve with λ = 30, n = 256, Debevec weights; degree-7 extrapolation;
/// normalised), frames taken darkest first like `ImageStack.from_files`.
pub fn recover_response_debevec1997(frames: &[Frame]) -> Result<ResponseTable, MergeError> {
    let mut sorted: Vec<&Frame> = frames.iter().collect();
    sorted.sort_by(|a, b| (1.0 / a.exposure.average_luminance()).total_cmp(&(1.0 / b.exposure.average_luminance())));
    let mut codes: Vec<&[u8]> = Vec::new();
    for f in &sorted {
        match &f.stored.pixels {
            StoredPixels::U8(v) => codes.push(v),
            _ => return Err(MergeError::ResponseRecovery(format!("{}: Debevec 1997 recovery needs 8-bit frames", f.stored.path.display()))),
        }
    }
    let sources: Vec<_> = codes
        .iter()
        .map(|v| move || v.chunks_exact(3).map(|p| [p[0] as f64 / 255.0, p[1] as f64 / 255.0, p[2] as f64 / 255.0]))
        .collect();
    let samples = debevec1997::samples_grossberg2003(&sources, 1000, 256);
    let b: Vec<f64> = sorted.iter().map(|f| (1.0 / f.exposure.average_luminance()).ln()).collect();
    debevec1997::camera_response_functions_debevec1997(&samples, &b, 30.0, Weighting::Debevec1997, 256)
        .map_err(|e| MergeError::ResponseRecovery(e.to_string()))
}

/// Merges frames already in memory: sorts them darkest first (ascending `1 / average_luminance`,
/// colour-hdri's `ImageStack` order, stable), checks sizes, and runs the chosen mode.
pub fn merge_frames(frames: &[Frame], opts: &MergeOptions) -> Result<MergeResult, MergeError> {
    if frames.is_empty() {
        return Err(MergeError::NoFrames);
    }
    for f in frames {
        for (name, v) in [("f-number", f.exposure.f_number), ("exposure time", f.exposure.exposure_time), ("ISO", f.exposure.iso)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MergeError::BadExposure { path: f.stored.path.clone(), field: name, value: v });
            }
        }
    }
    // Linear frames are never decoded by an LDR curve, and never mixed with encoded ones.
    if kind::check_kinds(frames)? && opts.response != Response::Linear {
        let f = &frames[0];
        return Err(MergeError::LdrResponseOnLinearFrame {
            path: f.stored.path.clone(),
            kind: FrameKind::of(&f.stored).name(),
            response: opts.response.describe(),
        });
    }
    let mut frames: Vec<&Frame> = frames.iter().collect();
    frames.sort_by(|a, b| {
        let ka = 1.0 / a.exposure.average_luminance();
        let kb = 1.0 / b.exposure.average_luminance();
        ka.total_cmp(&kb)
    });
    let (w, h) = (frames[0].stored.width, frames[0].stored.height);
    for f in &frames[1..] {
        if f.stored.width != w || f.stored.height != h {
            return Err(MergeError::SizeMismatch {
                path: f.stored.path.clone(),
                width: f.stored.width,
                height: f.stored.height,
                first: frames[0].stored.path.clone(),
                first_width: w,
                first_height: h,
            });
        }
    }
    let reports: Vec<FrameReport> = frames
        .iter()
        .map(|f| {
            let kind = FrameKind::of(&f.stored);
            FrameReport {
                path: f.stored.path.clone(),
                exposure: f.exposure,
                average_luminance: f.exposure.average_luminance(),
                kind,
                response: kind::frame_response(kind, &opts.response),
            }
        })
        .collect();
    let mut out = match opts.mode {
        MergeMode::Compat => compat::merge(&frames, opts)?,
        MergeMode::Robust => robust::merge(&frames, opts)?,
    };
    let mut warnings = std::mem::take(&mut out.warnings);
    let clipped_in_all_frames = out.clipped_map.iter().filter(|&&c| c).count();
    let weights = opts.colourspace.luminance_weights();
    let (clipped_sum, total_sum) = luminance_sums(&out.pixels, &out.clipped_map, weights);
    let clipped_luminance_fraction = if total_sum > 0.0 { clipped_sum / total_sum } else { 0.0 };
    if clipped_in_all_frames > 0 {
        warnings.push(format!(
            "{clipped_in_all_frames} pixel(s) ({:.4} % of the image) are saturated in every frame, even the shortest exposure; \
             their values are lower bounds and already carry {:.2} % of the image's summed luminance, so the true energy \
             (and any illuminance computed from this HDRI) may be substantially higher — add shorter exposures or an ND filter",
            100.0 * clipped_in_all_frames as f64 / (w * h) as f64,
            100.0 * clipped_luminance_fraction
        ));
    }
    let ghost_pixels = out.ghost_rejections.iter().filter(|&&c| c > 0).count();
    if ghost_pixels > 0 {
        warnings.push(format!(
            "{ghost_pixels} pixel(s) ({:.3} %) had at least one frame rejected as disagreeing (ghost or response error)",
            100.0 * ghost_pixels as f64 / (w * h) as f64
        ));
    }
    let mut image = Image::new(out.pixels, opts.colourspace);
    image.attributes.insert("luxcheck:merge_mode".into(), opts.mode.name().into());
    image.attributes.insert("luxcheck:units".into(), "colour-hdri: linear value x 12.5 N^2/(t S)".into());
    Ok(MergeResult {
        image,
        frames: reports,
        warnings,
        clipped_in_all_frames,
        clipped_map: out.clipped_map,
        clipped_luminance_fraction,
        ghost_rejections: out.ghost_rejections,
        ghost_pixels,
    })
}

fn luminance_sums(pixels: &Array3<f32>, clipped: &Array2<bool>, w: [f64; 3]) -> (f64, f64) {
    let (h, _, _) = pixels.dim();
    (0..h)
        .into_par_iter()
        .map(|y| {
            let row = pixels.index_axis(ndarray::Axis(0), y);
            let mut c = 0.0;
            let mut t = 0.0;
            for (x, px) in row.outer_iter().enumerate() {
                let l = w[0] * px[0] as f64 + w[1] * px[1] as f64 + w[2] * px[2] as f64;
                t += l;
                if clipped[[y, x]] {
                    c += l;
                }
            }
            (c, t)
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// What a mode produces before the shared report is assembled.
pub(crate) struct ModeOutput {
    pub pixels: Array3<f32>,
    pub clipped_map: Array2<bool>,
    pub ghost_rejections: Array2<u8>,
    pub warnings: Vec<String>,
}

/// Saturation test on a stored value: integer codes at their maximum, floats at or above the
/// white level (less a relative 1e-6 for rounding of the development).
pub(crate) fn saturation_threshold(pixels: &StoredPixels, white_level: f64) -> f64 {
    match pixels.max_code() {
        Some(_) => 1.0,
        None => white_level * (1.0 - 1e-6),
    }
}

/// Per frame and channel lookup table of stored integer codes, or `None` for floats.
pub(crate) fn code_count(pixels: &StoredPixels) -> Option<usize> {
    pixels.max_code().map(|m| m as usize + 1)
}
