//! A bracket merged from files into files, as `luxcheck merge` runs it: read the frames (in
//! parallel), resolve the response against their kinds (recovering it with Debevec 1997 when
//! asked), merge ([`super::merge_frames`]), write the OpenEXR result and the optional PNG
//! maps, and time each step.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::{FrameReport, MergeError, MergeOptions, RequestedResponse, Response};
use crate::image::{write_exr_compressed, ExrCompression, ExrSample};

/// Where the merge is written.
#[derive(Debug, Clone, Copy)]
pub struct MergeOutputs<'a> {
    /// The OpenEXR file (written atomically).
    pub exr: &'a Path,
    /// Its sample type.
    pub sample: ExrSample,
    /// Its compression.
    pub compression: ExrCompression,
    /// The per-pixel count of rejected frames as an 8-bit PNG.
    pub ghost_map: Option<&'a Path>,
    /// The pixels saturated in every frame as an 8-bit PNG (255 = clipped).
    pub clipped_map: Option<&'a Path>,
}

/// What a merge to files produced (`luxcheck merge --json`).
#[derive(Debug, Clone, Serialize)]
pub struct MergeReport {
    pub output: PathBuf,
    pub mode: &'static str,
    pub weighting: &'static str,
    /// The response used (`debevec1997 (recovered)` when recovered from the frames).
    pub response: String,
    pub width: usize,
    pub height: usize,
    /// Frames in merge order.
    pub frames: Vec<FrameReport>,
    pub clipped_in_all_frames: usize,
    pub clipped_luminance_fraction: f64,
    pub ghost_pixels: usize,
    /// White-level notes of the raw frames, then the merge's warnings.
    pub warnings: Vec<String>,
    /// Wall time: reading + decoding, merging, writing the EXR, total (from `start`).
    pub read_seconds: f64,
    pub merge_seconds: f64,
    pub write_seconds: f64,
    pub seconds: f64,
}

/// Merges the frames at `paths` with `opts` (its `response` is replaced by the one resolved
/// from `requested`: raw and float frames are always linear, 8/16-bit frames sRGB unless
/// told, never both kinds in one bracket) and writes `out`. `start` is when the caller
/// began (for the total time). Errors name the file.
pub fn merge_to_files(paths: &[PathBuf], mut opts: MergeOptions, requested: &RequestedResponse, out: &MergeOutputs<'_>, start: Instant) -> Result<MergeReport, MergeError> {
    let t_read = Instant::now();
    let (frames, white_level_notes) = super::read_frames_noting(paths, &opts)?;
    let read_seconds = t_read.elapsed().as_secs_f64();
    let recover = *requested == RequestedResponse::Recover;
    opts.response = match super::kind::resolve_response(&frames, requested)? {
        Some(r) => r,
        None => Response::Table(super::recover_response_debevec1997(&frames)?),
    };
    let t_merge = Instant::now();
    let mut result = super::merge_frames(&frames, &opts)?;
    result.warnings.splice(0..0, white_level_notes);
    let merge_seconds = t_merge.elapsed().as_secs_f64();
    drop(frames);
    let t_write = Instant::now();
    write_exr_compressed(out.exr, &result.image, out.sample, out.compression)?;
    let write_seconds = t_write.elapsed().as_secs_f64();
    let (w, h) = (result.image.width(), result.image.height());
    if let Some(p) = out.ghost_map {
        write_png_map(p, w, h, result.ghost_rejections.iter().copied().collect())?;
    }
    if let Some(p) = out.clipped_map {
        write_png_map(p, w, h, result.clipped_map.iter().map(|&c| if c { 255 } else { 0 }).collect())?;
    }
    Ok(MergeReport {
        output: out.exr.to_path_buf(),
        mode: opts.mode.name(),
        weighting: opts.weighting.name(),
        response: if recover { "debevec1997 (recovered)".into() } else { opts.response.describe() },
        width: w,
        height: h,
        frames: result.frames,
        clipped_in_all_frames: result.clipped_in_all_frames,
        clipped_luminance_fraction: result.clipped_luminance_fraction,
        ghost_pixels: result.ghost_pixels,
        warnings: result.warnings,
        read_seconds,
        merge_seconds,
        write_seconds,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Writes an 8-bit grey `width × height` map as a PNG, atomically.
fn write_png_map(path: &Path, width: usize, height: usize, data: Vec<u8>) -> Result<(), MergeError> {
    let failed = |message: String| MergeError::WriteMap { path: path.to_path_buf(), message };
    let img = image::GrayImage::from_raw(width as u32, height as u32, data).ok_or_else(|| failed("map size".into()))?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| failed(format!("cannot encode PNG: {e}")))?;
    crate::util::atomic_write_bytes(path, &bytes).map_err(|e| failed(format!("cannot write: {e}")))
}
