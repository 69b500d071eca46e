//! `luxcheck illuminance FILE`: upper-hemisphere illuminance of an equirectangular HDRI
//! (Lagarde 2016 / exact row bands; see [`crate::photometry::hemisphere`]).

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

use super::{Global, Outcome};
use crate::image::{open_row_stream, read_image, Image};
use crate::photometry::hemisphere::{streamed_illuminance, upper_hemisphere_illuminance};
use crate::photometry::{Colourspace, IlluminanceMethod};

/// Arguments of `luxcheck illuminance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Equirectangular HDRI (OpenEXR or Radiance .hdr; detected by content), linear RGB. A
    /// scanline OpenEXR file is streamed: only the blocks holding rows above the horizon are read.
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

/// The illuminance report of `file`, streamed when it is a scanline OpenEXR file
/// ([`streamed_illuminance`]: only the blocks of rows above the horizon are read), the whole
/// image read otherwise or when streaming met anything the in-memory path reports (a
/// non-finite pixel, a decode error), which then names the problem and the file.
pub fn illuminance_report(file: &Path, colourspace: Option<&str>, method: IlluminanceMethod) -> anyhow::Result<IlluminanceReport> {
    let override_cs = colourspace
        .map(|name| name.parse::<Colourspace>().with_context(|| format!("{}: --colourspace", file.display())))
        .transpose()?;
    if let Ok(Some(rows)) = open_row_stream(file) {
        let colourspace = override_cs.unwrap_or(rows.colourspace());
        let streamed = streamed_illuminance(&rows, colourspace.luminance_weights(), method).with_context(|| error_context(file, method))?;
        if let Some(illuminance_lux) = streamed {
            return Ok(IlluminanceReport { file: file.to_path_buf(), method, colourspace, width: rows.width(), height: rows.height(), illuminance_lux });
        }
    }
    let image = load_panorama(file, colourspace)?;
    let illuminance_lux = illuminance_of(file, &image, method)?;
    Ok(IlluminanceReport { file: file.to_path_buf(), method, colourspace: image.colourspace, width: image.width(), height: image.height(), illuminance_lux })
}

/// Runs `luxcheck illuminance` ([`illuminance_report`]).
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let report = illuminance_report(&args.file, args.colourspace.as_deref(), args.method)?;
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
