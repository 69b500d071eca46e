//! `luxcheck inspect FILE`: exposure metadata and sensor layout of a raw or LDR frame.

use std::path::PathBuf;

use serde::Serialize;

use super::{Global, Outcome};
use crate::raw::{read_metadata, RawMetadata};

/// Arguments of `luxcheck inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The frame: a camera raw (CR2, CR3, NEF, ARW, DNG, RAF, RW2, ORF, …) or a JPEG/PNG/TIFF.
    pub file: PathBuf,
}

/// The JSON report: the fixed keys first (null where unknown), then the details.
#[derive(Debug, Serialize)]
struct Report<'a> {
    file: String,
    format: &'a str,
    make: Option<&'a str>,
    model: Option<&'a str>,
    lens: Option<&'a str>,
    f_number: Option<f64>,
    exposure_time: Option<f64>,
    iso: Option<u32>,
    focal_length_mm: Option<f64>,
    width: Option<usize>,
    height: Option<usize>,
    black_level: Option<[f64; 4]>,
    white_level: Option<u32>,
    cfa_pattern: Option<&'a str>,
    warnings: &'a [String],
    /// Exact rationals as stored ("1/250").
    f_number_rational: Option<String>,
    exposure_time_rational: Option<String>,
    focal_length_rational: Option<String>,
    focal_length_35mm: Option<u32>,
    recommended_exposure_index: Option<u32>,
    sensitivity_type: Option<u16>,
    capture_time: Option<&'a str>,
    orientation: Option<u16>,
    white_level_guessed: bool,
    white_level_source: Option<&'a str>,
    pixels_decodable: bool,
    metadata: &'a RawMetadata,
}

fn report(md: &RawMetadata) -> Report<'_> {
    Report {
        file: md.file.display().to_string(),
        format: &md.format,
        make: md.make.as_deref(),
        model: md.model.as_deref(),
        lens: md.lens.as_deref(),
        f_number: md.f_number.map(|r| r.value()),
        exposure_time: md.exposure_time.map(|r| r.value()),
        iso: md.iso,
        focal_length_mm: md.focal_length_mm.map(|r| r.value()),
        width: md.width,
        height: md.height,
        black_level: md.black_level,
        white_level: md.white_level,
        cfa_pattern: md.cfa_pattern.as_deref(),
        warnings: &md.warnings,
        f_number_rational: md.f_number.map(|r| r.to_string()),
        exposure_time_rational: md.exposure_time.map(|r| r.to_string()),
        focal_length_rational: md.focal_length_mm.map(|r| r.to_string()),
        focal_length_35mm: md.focal_length_35mm,
        recommended_exposure_index: md.recommended_exposure_index,
        sensitivity_type: md.sensitivity_type,
        capture_time: md.capture_time.as_deref(),
        orientation: md.orientation,
        white_level_guessed: md.white_level_guessed,
        white_level_source: md.white_level_source.as_deref(),
        pixels_decodable: md.pixels_decodable,
        metadata: md,
    }
}

fn human(md: &RawMetadata) -> String {
    let or_dash = |v: Option<String>| v.unwrap_or_else(|| "—".to_string());
    let mut lines = vec![
        format!("file            {}", md.file.display()),
        format!("format          {}", md.format),
        format!(
            "camera          {} {}",
            or_dash(md.make.clone()),
            or_dash(md.model.clone())
        ),
        format!("lens            {}", or_dash(md.lens.clone())),
        format!(
            "f-number        {}",
            or_dash(md.f_number.map(|r| format!("f/{} ({r})", r.value())))
        ),
        format!(
            "exposure time   {}",
            or_dash(md.exposure_time.map(|r| format!("{} s ({r})", r.value())))
        ),
        format!("ISO             {}", or_dash(md.iso.map(|v| v.to_string()))),
        format!(
            "focal length    {}",
            or_dash(md.focal_length_mm.map(|r| format!("{} mm", r.value())))
        ),
        format!(
            "size            {}",
            or_dash(md.width.zip(md.height).map(|(w, h)| format!("{w} × {h}")))
        ),
        format!("CFA pattern     {}", or_dash(md.cfa_pattern.clone())),
        format!("black level     {}", or_dash(md.black_level.map(|b| format!("{b:?}")))),
        format!(
            "white level     {}",
            or_dash(
                md.white_level
                    .map(|w| format!("{w} ({})", md.white_level_source.as_deref().unwrap_or("unknown source")))
            )
        ),
        format!(
            "pixels          {}",
            if md.pixels_decodable {
                "decodable"
            } else {
                "not decodable"
            }
        ),
    ];
    for w in &md.warnings {
        lines.push(format!("warning: {w}"));
    }
    lines.join("\n")
}

/// Runs `luxcheck inspect`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let md = read_metadata(&args.file)?;
    Outcome::ok(&report(&md), human(&md))
}
