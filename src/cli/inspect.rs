//! `luxcheck inspect FILE`: exposure metadata and sensor layout of a raw or LDR frame
//! ([`crate::raw::inspect`]).

use std::path::PathBuf;

use super::{Global, Outcome};
use crate::raw::inspect::inspect_report;
use crate::raw::RawMetadata;

/// Arguments of `luxcheck inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The frame: a camera raw (CR2, CR3, NEF, ARW, DNG, RAF, RW2, ORF, …) or a JPEG/PNG/TIFF.
    pub file: PathBuf,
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
    let report = inspect_report(&args.file)?;
    Outcome::ok(&report, human(&report.metadata))
}
