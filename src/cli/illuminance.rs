//! `luxcheck illuminance FILE`: upper-hemisphere illuminance of an equirectangular HDRI
//! (Lagarde 2016 / exact row bands; see [`crate::photometry::hemisphere`]).

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

use super::{Global, Outcome};
use crate::image::{read_image, Image};
use crate::photometry::hemisphere::upper_hemisphere_illuminance;
use crate::photometry::{Colourspace, IlluminanceMethod};

/// Arguments of `luxcheck illuminance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Equirectangular HDRI (OpenEXR or Radiance .hdr; detected by content), linear RGB.
    pub file: PathBuf,
    /// Integrator: `exact` (row bands integrated exactly; needs width = 2 × height),
    /// `lagarde2016` (bit-compatible with colour-hdri, biased low by ~1/height) or
    /// `pixel_centre` (midpoint rule).
    #[arg(long, default_value = "exact", value_parser = parse_method)]
    pub method: IlluminanceMethod,
    /// Colourspace of the linear RGB values, as colour-science spells it (`sRGB`, `ACEScg`,
    /// `ITU-R BT.2020`, …; case-insensitive). Default: the file's `luxcheck:colourspace`
    /// or `chromaticities` attribute, else sRGB.
    #[arg(long, value_name = "NAME")]
    pub colourspace: Option<String>,
}

/// What `luxcheck illuminance --json` prints.
#[derive(Debug, Serialize)]
pub struct IlluminanceReport {
    pub file: PathBuf,
    pub method: IlluminanceMethod,
    pub colourspace: Colourspace,
    pub width: usize,
    pub height: usize,
    /// Upper-hemisphere illuminance, lx when the pixels are cd/m² (else relative units × sr).
    pub illuminance_lux: f64,
}

/// clap value parser for `--method`.
pub fn parse_method(s: &str) -> Result<IlluminanceMethod, String> {
    s.parse()
}

/// Reads `file` and applies a `--colourspace` override; errors name the file.
pub(crate) fn load_panorama(file: &Path, colourspace: Option<&str>) -> anyhow::Result<Image> {
    let override_cs = colourspace
        .map(|name| {
            name.parse::<Colourspace>()
                .with_context(|| format!("{}: --colourspace", file.display()))
        })
        .transpose()?;
    let mut image = read_image(file)?;
    if let Some(cs) = override_cs {
        image.colourspace = cs;
    }
    Ok(image)
}

/// E_v of a loaded panorama; errors name the file and what the method needs.
pub(crate) fn illuminance_of(file: &Path, image: &Image, method: IlluminanceMethod) -> anyhow::Result<f64> {
    upper_hemisphere_illuminance(image.pixels.view(), image.colourspace.luminance_weights(), method)
        .with_context(|| error_context(file, method))
}

/// The file, plus a hint for methods that need a 2:1 panorama.
pub(crate) fn error_context(file: &Path, method: IlluminanceMethod) -> String {
    let hint = if method.requires_equirectangular() {
        " (use --method lagarde2016 for colour-hdri's behaviour on other shapes)"
    } else {
        ""
    };
    format!("{}{hint}", file.display())
}

/// Runs `luxcheck illuminance`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let image = load_panorama(&args.file, args.colourspace.as_deref())?;
    let illuminance_lux = illuminance_of(&args.file, &image, args.method)?;
    let report = IlluminanceReport {
        file: args.file.clone(),
        method: args.method,
        colourspace: image.colourspace,
        width: image.width(),
        height: image.height(),
        illuminance_lux,
    };
    let human = format!(
        "{}: upper-hemisphere illuminance {} lx\n  method {}, colourspace {}, {}×{} pixels",
        report.file.display(),
        report.illuminance_lux,
        report.method,
        report.colourspace,
        report.width,
        report.height
    );
    Outcome::ok(&report, human)
}
