//! `luxcheck calibrate FILE --lux E`: scale an HDRI to absolute luminance (cd/m²) so that
//! its upper-hemisphere illuminance equals a meter reading (Lagarde 2016), and write it as
//! an OpenEXR file, atomically.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

use super::illuminance::{error_context, load_panorama, parse_method};
use super::{Global, Outcome};
use super::exr_output::ExrOutput;
use crate::image::{write_exr_compressed, ExrCompression, ExrSample, Image, CHANNELS_ATTRIBUTE, FORMAT_ATTRIBUTE};
use crate::photometry::hemisphere::{apply_scale, calibration_scale, upper_hemisphere_illuminance};
use crate::photometry::{Colourspace, IlluminanceMethod};

/// Arguments of `luxcheck calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Equirectangular HDRI to calibrate (OpenEXR or Radiance .hdr), linear RGB.
    pub file: PathBuf,
    /// Measured upper-hemisphere illuminance, lx (a lux meter facing the zenith).
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
    pub lux: f64,
    /// Output OpenEXR file. Default: `<stem>.calibrated.exr` beside the input.
    #[arg(short, long, value_name = "OUT.exr")]
    pub output: Option<PathBuf>,
    /// Integrator used for the image's illuminance (see `luxcheck illuminance --help`).
    #[arg(long, default_value = "exact", value_parser = parse_method)]
    pub method: IlluminanceMethod,
    /// Colourspace of the linear RGB values (default: the file's attribute, else sRGB).
    #[arg(long, value_name = "NAME")]
    pub colourspace: Option<String>,
    #[command(flatten)]
    pub exr: ExrOutput,
}

/// What `luxcheck calibrate --json` prints.
#[derive(Debug, Serialize)]
pub struct CalibrateReport {
    pub file: PathBuf,
    pub output: PathBuf,
    pub method: IlluminanceMethod,
    pub colourspace: Colourspace,
    /// Illuminance of the input, in its own units × sr.
    pub illuminance_before_lux: f64,
    /// The measured illuminance the output is calibrated to, lx.
    pub lux: f64,
    /// Factor applied to every pixel: `lux / illuminance_before_lux`.
    pub scale: f64,
    /// Illuminance of the pixels as written (after rounding to the output's sample type), lx.
    pub illuminance_after_lux: f64,
    /// `"float"` or `"half"`.
    pub sample: &'static str,
    /// The output's compression (`zip`, `none`, …).
    pub compression: ExrCompression,
}

/// `<stem>.calibrated.exr` beside `input`.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    input.with_file_name(format!("{stem}.calibrated.exr"))
}

/// Runs `luxcheck calibrate`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let file = &args.file;
    if !(args.lux.is_finite() && args.lux > 0.0) {
        anyhow::bail!("{}: --lux {} is invalid: expected a positive, finite illuminance in lx", file.display(), args.lux);
    }
    let output = args.output.clone().unwrap_or_else(|| default_output(file));
    if same_file(file, &output) {
        anyhow::bail!("{}: the output would overwrite the input; choose another path with -o", output.display());
    }
    let mut image = load_panorama(file, args.colourspace.as_deref())?;
    let weights = image.colourspace.luminance_weights();
    let calibration = calibration_scale(image.pixels.view(), weights, args.method, args.lux)
        .with_context(|| error_context(file, args.method))?;
    apply_scale(image.pixels.view_mut(), calibration.scale);

    let sample = args.exr.sample();
    let mut written = Image {
        pixels: image.pixels,
        colourspace: image.colourspace,
        attributes: image.attributes,
    };
    for key in [FORMAT_ATTRIBUTE, CHANNELS_ATTRIBUTE] {
        written.attributes.remove(key);
    }
    written.attributes.extend(calibration.attributes(&file.display().to_string()));

    write_exr_compressed(&output, &written, sample, args.exr.compression)?;
    // Illuminance of exactly what was stored (half rounding included).
    let stored = match sample {
        ExrSample::Float => None,
        ExrSample::Half => Some(written.pixels.mapv(|v| half::f16::from_f32(v).to_f32())),
    };
    let after_view = stored.as_ref().map(|a| a.view()).unwrap_or(written.pixels.view());
    let illuminance_after_lux = upper_hemisphere_illuminance(after_view, weights, args.method)
        .with_context(|| format!("{}: calibrated image", output.display()))?;
    let report = CalibrateReport {
        file: file.clone(),
        output,
        method: calibration.method,
        colourspace: written.colourspace,
        illuminance_before_lux: calibration.illuminance_before,
        lux: calibration.lux,
        scale: calibration.scale,
        illuminance_after_lux,
        sample: match sample {
            ExrSample::Float => "float",
            ExrSample::Half => "half",
        },
        compression: args.exr.compression,
    };
    let human = format!(
        "{} → {}\n  illuminance before {} (method {}, {}), measured {} lx, scale {}\n  illuminance of the written {} pixels ({} compression): {} lx",
        report.file.display(),
        report.output.display(),
        report.illuminance_before_lux,
        report.method,
        report.colourspace,
        report.lux,
        report.scale,
        report.sample,
        report.compression,
        report.illuminance_after_lux
    );
    Outcome::ok(&report, human)
}

/// Whether two paths name the same existing file (or are textually equal).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}
