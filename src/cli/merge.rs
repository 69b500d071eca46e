//! `luxcheck merge FRAMES… -o OUT.exr`: merge an exposure bracket into an HDR EXR.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use super::{Global, Outcome};
use crate::merge::{self, MergeMode, MergeOptions, MergeOutputs, RequestedResponse, Response, Weighting};

/// Arguments of `luxcheck merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The bracket's frames (camera raws and DNGs, developed to 1.0 = white level; JPEG/PNG/TIFF
    /// with a response; or linear EXR frames from `luxcheck develop`); any order — they are sorted darkest first by exposure.
    #[arg(required = true)]
    pub frames: Vec<PathBuf>,
    /// Output OpenEXR file (written atomically).
    #[arg(short, long)]
    pub output: PathBuf,
    /// `compat` = colour-hdri `image_stack_to_HDRI` value for value; `robust` = white-level
    /// saturation, noise-optimal weights, ghost rejection, clipped-pixel report.
    #[arg(long, default_value = "compat", value_parser = ["compat", "robust"])]
    pub mode: String,
    /// Weighting function of the compat mode: debevec1997, hat, normal, double-sigmoid.
    #[arg(long, default_value = "debevec1997")]
    pub weighting: String,
    /// Response: `srgb`, `gamma:G`, `linear`, an hdrgen `.rsp` file, or `debevec1997` to recover
    /// it from the 8-bit frames themselves (colour-hdri's camera_response_functions_Debevec1997).
    /// Default: `srgb` for 8/16-bit frames, `linear` for raw and float (EXR/Radiance) frames.
    /// Raw and float frames are always linear: any other response on them is an error, and so
    /// is a bracket mixing them with 8/16-bit frames. The JSON reports each frame's response.
    #[arg(long)]
    pub response: Option<String>,
    /// Exposure time(s) in seconds overriding EXIF: one for all frames or one per frame
    /// (in the order given), comma-separated; each a decimal (`0.004`) or a fraction (`1/250`).
    #[arg(long, value_delimiter = ',', value_parser = crate::util::parse::parse_exposure_time)]
    pub exposure_time: Vec<f64>,
    /// F-number(s) overriding EXIF (one, or one per frame).
    #[arg(long, value_delimiter = ',', value_parser = crate::util::parse::parse_positive, allow_negative_numbers = true)]
    pub f_number: Vec<f64>,
    /// ISO value(s) overriding EXIF (one, or one per frame).
    #[arg(long, value_delimiter = ',', value_parser = crate::util::parse::parse_positive, allow_negative_numbers = true)]
    pub iso: Vec<f64>,
    /// Robust mode: reject a frame at a pixel beyond this many standard deviations.
    #[arg(long, default_value_t = 4.0)]
    pub ghost_sigma: f64,
    /// Robust mode: relative model error added to the noise in the ghost test.
    #[arg(long, default_value_t = 0.1)]
    pub ghost_tolerance: f64,
    /// Write the per-pixel count of rejected frames as an 8-bit PNG.
    #[arg(long)]
    pub ghost_map: Option<PathBuf>,
    /// Write the map of pixels saturated in every frame as an 8-bit PNG (255 = clipped).
    #[arg(long)]
    pub clipped_map: Option<PathBuf>,
    #[command(flatten)]
    pub exr: super::exr_output::ExrOutput,
    /// White level of the raw frames: a raw code N (0 < N ≤ 65535), or `auto` for the lowest
    /// clipping plateau detected in any frame (used for every frame; the files' levels when
    /// none is found). Default: each file's level.
    #[arg(long, value_name = "N|auto")]
    pub white_level: Option<crate::raw::WhiteLevelChoice>,
}

/// Runs `luxcheck merge` ([`merge::merge_to_files`]).
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let start = Instant::now();
    let weighting = Weighting::from_name(&args.weighting)
        .with_context(|| format!("--weighting `{}`: expected one of {}", args.weighting, Weighting::known_names()))?;
    // Parsed before reading so a bad spec fails fast; resolved against the frames' kinds.
    let requested = RequestedResponse::parse(args.response.as_deref())?;
    let mode = if args.mode == "robust" { MergeMode::Robust } else { MergeMode::Compat };
    for (flag, v) in [("ghost-sigma", args.ghost_sigma), ("ghost-tolerance", args.ghost_tolerance)] {
        anyhow::ensure!(v.is_finite() && v >= 0.0, "--{flag} {v}: expected a non-negative number");
    }
    let opts = MergeOptions {
        mode,
        weighting,
        response: Response::Linear,
        f_number: args.f_number.clone(),
        exposure_time: args.exposure_time.clone(),
        iso: args.iso.clone(),
        ghost_sigma: args.ghost_sigma,
        ghost_relative_tolerance: args.ghost_tolerance,
        raw_white_level: args.white_level.unwrap_or_default(),
        ..MergeOptions::default()
    };
    let outputs = MergeOutputs { exr: &args.output, sample: args.exr.sample(), compression: args.exr.compression, ghost_map: args.ghost_map.as_deref(), clipped_map: args.clipped_map.as_deref() };
    let report = merge::merge_to_files(&args.frames, opts, &requested, &outputs, start)?;
    let mut human = format!(
        "merged {} frame(s) ({}×{}, mode {}, weighting {}, response {}) -> {}\n",
        report.frames.len(),
        report.width,
        report.height,
        report.mode,
        report.weighting,
        report.response,
        args.output.display()
    );
    for f in &report.frames {
        let e = &f.exposure;
        human.push_str(&format!("  {}: f/{} {} s ISO {} ({} frame, response {})\n", f.path.display(), e.f_number, e.exposure_time, e.iso, f.kind.name(), f.response));
    }
    for warning in &report.warnings {
        human.push_str(&format!("warning: {warning}\n"));
    }
    Outcome::ok(&report, human)
}
