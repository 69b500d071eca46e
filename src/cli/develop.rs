//! `luxcheck develop RAW -o OUT.exr`: a raw frame as a linear EXR (1.0 = white level),
//! its exposure recorded as EXR attributes, and optionally its saturation mask as a PNG.

use std::path::PathBuf;

use anyhow::Context;
use serde::Serialize;

use super::{Global, Outcome};
use crate::image::write_exr_compressed;
use crate::photometry::Colourspace;
use crate::raw::{develop, DevelopOptions, WhiteLevelChoice};

/// Arguments of `luxcheck develop`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The raw frame (CR2, CR3, NEF, ARW, DNG, RAF, RW2, ORF, …).
    pub raw: PathBuf,
    /// Output OpenEXR file (32-bit float, ZIP unless told), written atomically.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Demosaicing: `superpixel` (half size, exact) or `bilinear` (full size); LinearRaw DNGs
    /// are not demosaiced.
    #[arg(long, default_value = "superpixel")]
    pub demosaic: crate::raw::Demosaic,
    /// Linear working space of the output (sRGB, ACEScg, ITU-R BT.2020, …).
    #[arg(long, default_value = "sRGB")]
    pub colourspace: Colourspace,
    /// Do not apply the file's white balance (keep camera-native channel gains).
    #[arg(long)]
    pub no_white_balance: bool,
    /// Also write the saturation mask (255 where any CFA site is at the white level) as a PNG.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    #[command(flatten)]
    pub exr: super::exr_output::ExrOutput,
    /// White level (1.0 and the saturation mask): a raw code N (0 < N ≤ 65535), or `auto` for
    /// the clipping plateau detected in the histogram (the file's level when none is found).
    /// Default: the file's level.
    #[arg(long, value_name = "N|auto")]
    pub white_level: Option<WhiteLevelChoice>,
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    file: String,
    output: String,
    mask: Option<String>,
    format: String,
    width: usize,
    height: usize,
    /// What was done: the method, or `none (LinearRaw …)` (as the EXR's `demosaic` attribute).
    demosaic: String,
    colourspace: Colourspace,
    white_balance_applied: bool,
    f_number: Option<f64>,
    exposure_time: Option<f64>,
    iso: Option<u32>,
    focal_length_mm: Option<f64>,
    black_level: Option<[f64; 4]>,
    /// The white level developed with (1.0, saturation mask).
    white_level: Option<u32>,
    /// The file's white level.
    white_level_nominal: Option<u32>,
    /// `file`, `manifest/CLI` or `auto (…)`.
    white_level_source: String,
    white_level_guessed: bool,
    /// Clipping plateaus below the file's level (per channel), and the flag's evidence.
    white_level_plateaus: &'a [crate::raw::white_level::Plateau],
    white_level_suspect: Option<String>,
    cfa_pattern: Option<String>,
    saturated_fraction: f64,
    maximum: f64,
    warnings: Vec<String>,
}

/// Runs `luxcheck develop`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let opts = DevelopOptions {
        demosaic: args.demosaic,
        colourspace: args.colourspace,
        apply_white_balance: !args.no_white_balance,
        white_level: args.white_level.unwrap_or_default(),
    };
    let frame = develop(&args.raw, &opts)?;
    write_exr_compressed(&args.output, &frame.image, args.exr.sample(), args.exr.compression)?;
    if let Some(mask_path) = &args.mask {
        let (h, w) = frame.saturated.dim();
        let bytes: Vec<u8> = frame.saturated.iter().map(|&s| if s { 255 } else { 0 }).collect();
        let img = image::GrayImage::from_raw(w as u32, h as u32, bytes)
            .context("internal error: mask size does not match its data")?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .with_context(|| format!("{}: cannot encode the mask PNG", mask_path.display()))?;
        crate::util::atomic_write_bytes(mask_path, &png)
            .with_context(|| format!("{}: cannot write the mask", mask_path.display()))?;
    }
    let md = &frame.metadata;
    let saturated = frame.saturated.iter().filter(|&&s| s).count();
    let maximum = frame
        .image
        .pixels
        .iter()
        .fold(f64::NEG_INFINITY, |m, &v| m.max(v as f64));
    let report = Report {
        file: args.raw.display().to_string(),
        output: args.output.display().to_string(),
        mask: args.mask.as_ref().map(|p| p.display().to_string()),
        format: md.format.clone(),
        width: frame.image.width(),
        height: frame.image.height(),
        demosaic: frame.image.attributes.get("demosaic").cloned().unwrap_or_else(|| opts.demosaic.name().to_string()),
        colourspace: opts.colourspace,
        white_balance_applied: opts.apply_white_balance,
        f_number: md.f_number.map(|r| r.value()),
        exposure_time: md.exposure_time.map(|r| r.value()),
        iso: md.iso,
        focal_length_mm: md.focal_length_mm.map(|r| r.value()),
        black_level: md.black_level,
        white_level: Some(frame.white_level.level),
        white_level_nominal: md.white_level,
        white_level_source: frame.white_level.source.clone(),
        white_level_guessed: md.white_level_guessed,
        white_level_plateaus: &frame.white_level.detection.plateaus,
        white_level_suspect: crate::compare::flags::white_level_flag(&frame.white_level).map(|f| f.evidence),
        cfa_pattern: md.cfa_pattern.clone(),
        saturated_fraction: saturated as f64 / frame.saturated.len().max(1) as f64,
        maximum,
        warnings: frame.warnings.clone(),
    };
    let mut human = format!(
        "{} → {} ({} × {}, {}, {}), {:.4} % saturated",
        report.file,
        report.output,
        report.width,
        report.height,
        report.demosaic,
        report.colourspace,
        100.0 * report.saturated_fraction
    );
    for w in &report.warnings {
        human.push_str(&format!("\nwarning: {w}"));
    }
    Outcome::ok(&report, human)
}
