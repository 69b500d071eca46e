//! The inspect report of a frame (`luxcheck inspect FILE --json`, Python's `luxcheck.inspect`):
//! a frame's [`RawMetadata`] with the exposure settings and sensor layout as fixed top-level
//! keys (`null` where unknown), the exact rationals as stored, then the full metadata.

use std::path::Path;

use serde::Serialize;

use super::{read_metadata, RawError, RawMetadata};

/// What `luxcheck inspect` reports about a frame. Serialises to the JSON object
/// `luxcheck inspect --json` prints.
#[derive(Debug, Clone, PartialEq)]
pub struct InspectReport {
    /// Everything the file says about itself.
    pub metadata: RawMetadata,
}

impl Serialize for InspectReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        fields(&self.metadata).serialize(s)
    }
}

/// The inspect report of the frame at `path` (a camera raw, or a JPEG/PNG/TIFF): its
/// metadata as [`read_metadata`] reads it (Exif 2.32 tags, rawler's decoders).
pub fn inspect_report(path: &Path) -> Result<InspectReport, RawError> {
    Ok(InspectReport { metadata: read_metadata(path)? })
}

/// The report's JSON fields: the fixed keys first (null where unknown), then the details.
#[derive(Debug, Serialize)]
struct Fields<'a> {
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

fn fields(md: &RawMetadata) -> Fields<'_> {
    Fields {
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
