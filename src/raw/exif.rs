//! Exposure metadata from EXIF (CIPA DC-008 / JEITA CP-3451 "Exif 2.32") in TIFF-based
//! containers (TIFF, DNG, CR2, NEF, RW2, …) and JPEG/PNG, read with `kamadak-exif`.
//!
//! Rationals are kept exact ([`Rational`]): an exposure time stored as 1/250 gives
//! `value() == 1.0 / 250.0` (= 0.004), never a rounded decimal. Every missing tag is
//! `None`, and [`ExifExposure::warnings`] says which of the exposure-critical ones are missing;
//! nothing is defaulted.

use std::io::BufReader;
use std::path::Path;

use exif::{In, Tag, Value};
use serde::Serialize;

use super::RawError;

/// An exact rational number as stored in the file (EXIF RATIONAL or SRATIONAL).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct Rational {
    /// Numerator.
    pub num: i64,
    /// Denominator (never 0: a zero denominator is reported as a missing value).
    pub den: i64,
}

impl Rational {
    /// A rational `num/den`.
    pub fn new(num: i64, den: i64) -> Self {
        Self { num, den }
    }

    /// The value as f64, computed as one correctly rounded division `num as f64 / den as f64`
    /// (exact for the 32-bit EXIF fields): `Rational::new(1, 250).value() == 0.004`.
    ///
    /// ```
    /// use luxcheck::raw::exif::Rational;
    /// assert_eq!(Rational::new(1, 250).value(), 0.004);
    /// assert_eq!(Rational::new(28, 10).value(), 2.8);
    /// ```
    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// A rational approximating a positive `value` (used when writing EXIF from an f64):
    /// exact for values that are `n/d` with `d` a power of ten up to 10⁶ or reciprocals of
    /// integers (1/250), otherwise the nearest fraction with denominator 10⁶.
    pub fn approximate(value: f64) -> Self {
        if value > 0.0 && value < 1.0 {
            let inv = 1.0 / value;
            if (inv - inv.round()).abs() < 1e-9 * inv && inv.round() <= u32::MAX as f64 {
                return Self::new(1, inv.round() as i64);
            }
        }
        for den in [1i64, 10, 100, 1000, 10_000, 100_000, 1_000_000] {
            let num = value * den as f64;
            if (num - num.round()).abs() < 1e-9 * num.abs().max(1.0) && num.round().abs() <= u32::MAX as f64 {
                return Self::new(num.round() as i64, den);
            }
        }
        Self::new((value * 1e6).round() as i64, 1_000_000)
    }
}

impl std::str::FromStr for Rational {
    type Err = String;

    /// Parses `"1/250"`, `"28/10"`, `"2.8"` (→ 28/10), `"1/3.2"` (→ 10/32) or `"8"` with
    /// [`crate::numeric::parse_fraction`], keeping plain decimals exact (no float rounding);
    /// other numbers (`1e-3`) become [`Rational::approximate`] of their value.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let f = crate::numeric::parse_fraction(s).map_err(|e| e.to_string())?;
        Ok(match f.exact {
            Some((num, den)) => Self::new(num, den),
            None => Self::approximate(f.value()),
        })
    }
}

impl std::fmt::Display for Rational {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.num, self.den)
    }
}

/// Exposure settings and camera identity read from a file's EXIF.
///
/// ISO speed fields follow Exif 2.32 §4.6.5 (tags 0x8827, 0x8830–0x8835). Nested (flattened)
/// in [`super::RawMetadata`]; the fields that struct does not fill (standard output
/// sensitivity, the maker-note ISO and its source, warnings) are left out of JSON when empty.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ExifExposure {
    /// Make (0x010F), trimmed.
    pub make: Option<String>,
    /// Model (0x0110), trimmed.
    pub model: Option<String>,
    /// LensModel (0xA434), prefixed by LensMake (0xA433) when that is not already in it.
    pub lens: Option<String>,
    /// FNumber (0x829D), the f-number N.
    pub f_number: Option<Rational>,
    /// ExposureTime (0x829A) in seconds.
    pub exposure_time: Option<Rational>,
    /// PhotographicSensitivity / ISOSpeedRatings (0x8827), first value.
    pub iso: Option<u32>,
    /// SensitivityType (0x8830): which of the following the ISO value is.
    pub sensitivity_type: Option<u16>,
    /// StandardOutputSensitivity (0x8831).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub standard_output_sensitivity: Option<u32>,
    /// RecommendedExposureIndex (0x8832).
    pub recommended_exposure_index: Option<u32>,
    /// ISOSpeed (0x8833).
    pub iso_speed: Option<u32>,
    /// ISOSpeedLatitudeyyy (0x8834).
    pub iso_speed_latitude_yyy: Option<u32>,
    /// ISOSpeedLatitudezzz (0x8835).
    pub iso_speed_latitude_zzz: Option<u32>,
    /// FocalLength (0x920A) in millimetres.
    pub focal_length_mm: Option<Rational>,
    /// FocalLengthIn35mmFilm (0xA405) in millimetres.
    pub focal_length_35mm: Option<u32>,
    /// FocalPlaneXResolution (0xA20E), pixels per [`Self::focal_plane_resolution_unit`].
    pub focal_plane_x_resolution: Option<Rational>,
    /// FocalPlaneYResolution (0xA20F).
    pub focal_plane_y_resolution: Option<Rational>,
    /// FocalPlaneResolutionUnit (0xA210): 2 = inch, 3 = centimetre, 4 = mm, 5 = µm.
    pub focal_plane_resolution_unit: Option<u16>,
    /// DateTimeOriginal (0x9003) as stored ("YYYY:MM:DD HH:MM:SS"), plus OffsetTimeOriginal if present.
    pub capture_time: Option<String>,
    /// Orientation (0x0112), 1–8.
    pub orientation: Option<u16>,
    /// ISO from the Nikon maker note (tag 0x0002), for cameras that leave the Exif tag out
    /// (the Nikon D1); used as `iso` when 0x8827 is absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub maker_note_iso: Option<u32>,
    /// Where `iso` came from when not the Exif tag 0x8827 (e.g. "Nikon maker note 0x0002").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iso_source: Option<String>,
    /// Missing exposure-critical tags and values that could not be used, in words.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

impl ExifExposure {
    /// Focal-plane pixel pitch in millimetres per pixel (x, y), from the focal-plane
    /// resolution and its unit (Exif 2.32 tags 0xA20E–0xA210), if all are present and valid.
    pub fn focal_plane_pixel_pitch_mm(&self) -> Option<(f64, f64)> {
        let mm_per_unit = match self.focal_plane_resolution_unit? {
            2 => 25.4,
            3 => 10.0,
            4 => 1.0,
            5 => 0.001,
            _ => return None,
        };
        let x = self.focal_plane_x_resolution?.value();
        let y = self.focal_plane_y_resolution?.value();
        (x > 0.0 && y > 0.0).then(|| (mm_per_unit / x, mm_per_unit / y))
    }
}

/// Reads exposure metadata from the EXIF of a TIFF-based file (TIFF, DNG, CR2, NEF, RW2,
/// ORF, PEF, …) or a JPEG/PNG, using `kamadak-exif` (Exif 2.32 tag numbers).
///
/// Missing tags are `None` with a warning for f-number, exposure time, ISO and focal
/// length. Errors name the file: it is missing, a directory, empty, or holds no EXIF.
pub fn read_exif_exposure(path: &Path) -> Result<ExifExposure, RawError> {
    let bytes = super::read_file_bytes(path)?;
    exif_exposure_from_bytes(path, &bytes)
}

/// [`read_exif_exposure`] on bytes already read from `path` (the path is only used in errors).
pub fn exif_exposure_from_bytes(path: &Path, bytes: &[u8]) -> Result<ExifExposure, RawError> {
    let mut out = match parse_exif(path, bytes) {
        // Some raw containers (RW2) keep part of their Exif IFD only in an embedded JPEG preview.
        Ok(exif) => match exposure_from_exif(&exif) {
            e if e.f_number.is_none()
                || e.exposure_time.is_none()
                || e.iso.is_none()
                || e.focal_length_mm.is_none()
                || e.focal_length_35mm.is_none() =>
            {
                match scan_embedded_tiff(bytes) {
                    Some(embedded) => merge(e, embedded),
                    None => e,
                }
            }
            e => e,
        },
        Err(e) => scan_embedded_tiff(bytes).ok_or(e)?,
    };
    if out.iso.is_none() && out.maker_note_iso.is_some() {
        out.iso = out.maker_note_iso;
        out.iso_source = Some("Nikon maker note 0x0002".into());
    }
    out.warnings.extend(missing_exposure_warnings(
        out.f_number.is_some(),
        out.exposure_time.is_some(),
        out.iso.is_some() || out.recommended_exposure_index.is_some() || out.iso_speed.is_some(),
        out.focal_length_mm.is_some(),
        "EXIF",
    ));
    Ok(out)
}

/// DNG BaselineExposure (tag 50730, SRATIONAL, EV) from IFD0 of a DNG, read from its first
/// 1 MiB (IFD0 sits at the start); `None` if absent or the file is not TIFF-based.
pub fn read_baseline_exposure(path: &Path) -> Option<f64> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path).ok()?.take(TIFF_PREFIX_BYTES as u64).read_to_end(&mut bytes).ok()?;
    if crate::image::sniff_bytes(&bytes).and_then(|f| f.image_format()) != Some(crate::image::ImageFormat::Tiff) {
        return None;
    }
    let mut reader = exif::Reader::new();
    reader.continue_on_error(true);
    let exif = reader.read_raw(bytes).or_else(|e| e.distill_partial_result(|_| {})).ok()?;
    let f = exif.get_field(Tag(exif::Context::Tiff, 50730), In::PRIMARY)?;
    match &f.value {
        Value::SRational(v) => v.first().filter(|r| r.denom != 0).map(|r| r.num as f64 / r.denom as f64),
        Value::Rational(v) => v.first().filter(|r| r.denom != 0).map(|r| r.num as f64 / r.denom as f64),
        _ => None,
    }
}

/// Bytes of a large TIFF-based file parsed first (see [`parse_exif`]).
const TIFF_PREFIX_BYTES: usize = 1 << 20;

/// How far into a file [`scan_embedded_tiff`] looks, and how many blocks it reads.
const EMBEDDED_SCAN_BYTES: usize = 4 << 20;
const EMBEDDED_SCAN_BLOCKS: usize = 8;
/// Bytes of an embedded TIFF block handed to the parser (its IFDs sit near its start).
const EMBEDDED_BLOCK_BYTES: usize = 1 << 20;

/// EXIF of containers that are not TIFF-based themselves but embed TIFF/EXIF blocks
/// (Minolta MRW "TTW" block, the JPEG preview of Fujifilm RAF, Canon CR3 "CMT" boxes,
/// Sigma DP-series X3F): every little- or big-endian TIFF header in the first 4 MiB that
/// parses is read, and the first value found for each field wins.
fn scan_embedded_tiff(bytes: &[u8]) -> Option<ExifExposure> {
    let end = bytes.len().min(EMBEDDED_SCAN_BYTES);
    let mut merged: Option<ExifExposure> = None;
    let mut blocks = 0;
    let mut reader = exif::Reader::new();
    reader.continue_on_error(true);
    for pos in 1..end.saturating_sub(8) {
        let head = &bytes[pos..pos + 4];
        if head != b"II*\0" && head != b"MM\0*" {
            continue;
        }
        let Ok(exif) = reader
            .read_raw(bytes[pos..bytes.len().min(pos + EMBEDDED_BLOCK_BYTES)].to_vec())
            .or_else(|e| e.distill_partial_result(|_| {}))
        else {
            continue;
        };
        if exif.fields().next().is_none() {
            continue;
        }
        let found = exposure_from_exif(&exif);
        merged = Some(match merged {
            None => found,
            Some(m) => merge(m, found),
        });
        blocks += 1;
        if blocks == EMBEDDED_SCAN_BLOCKS {
            break;
        }
    }
    merged
}

/// `first` with its missing fields taken from `second`.
fn merge(first: ExifExposure, second: ExifExposure) -> ExifExposure {
    macro_rules! pick {
        ($($f:ident),*) => { ExifExposure { $( $f: first.$f.or(second.$f), )* warnings: first.warnings } };
    }
    pick!(
        f_number,
        exposure_time,
        iso,
        sensitivity_type,
        standard_output_sensitivity,
        recommended_exposure_index,
        iso_speed,
        iso_speed_latitude_yyy,
        iso_speed_latitude_zzz,
        focal_length_mm,
        focal_length_35mm,
        focal_plane_x_resolution,
        focal_plane_y_resolution,
        focal_plane_resolution_unit,
        make,
        model,
        lens,
        capture_time,
        orientation,
        maker_note_iso,
        iso_source
    )
}

/// Parses EXIF from a container. TIFF variants with a non-standard magic number
/// (Panasonic RW2 "IIU\0", Olympus ORF "IIRO"/"IIRS"/"MMOR") are read as TIFF.
fn parse_exif(path: &Path, bytes: &[u8]) -> Result<exif::Exif, RawError> {
    let no_exif = |reason: String| RawError::NoExif {
        path: path.to_path_buf(),
        reason,
    };
    let mut reader = exif::Reader::new();
    reader.continue_on_error(true);
    let partial = |r: Result<exif::Exif, exif::Error>| r.or_else(|e| e.distill_partial_result(|_| {}));
    let format = crate::image::sniff_bytes(bytes);
    let tiff_variant = bytes.len() >= 8 && format.is_some_and(|f| f.is_tiff_variant());
    if tiff_variant {
        let mut bytes = bytes.to_vec();
        if bytes[0] == b'I' {
            bytes[2] = 0x2A;
            bytes[3] = 0;
        } else {
            bytes[2] = 0;
            bytes[3] = 0x2A;
        }
        return partial(reader.read_raw(bytes)).map_err(|e| no_exif(e.to_string()));
    }
    if bytes.len() > TIFF_PREFIX_BYTES && format.and_then(|f| f.image_format()) == Some(crate::image::ImageFormat::Tiff) {
        // A large TIFF-based raw keeps its IFDs near the start: parse a prefix strictly (no
        // copy of the pixel data); any IFD beyond it makes that fail, and the whole is read.
        if let Ok(exif) = exif::Reader::new().read_raw(bytes[..TIFF_PREFIX_BYTES].to_vec()) {
            return Ok(exif);
        }
    }
    let mut cursor = BufReader::new(std::io::Cursor::new(bytes));
    let result = partial(reader.read_from_container(&mut cursor));
    result.map_err(|e| {
        no_exif(match e {
            exif::Error::InvalidFormat("Unknown image format") => {
                "not a TIFF-, JPEG-, PNG-, HEIF- or WebP-based file".to_string()
            }
            other => other.to_string(),
        })
    })
}

fn exposure_from_exif(exif: &exif::Exif) -> ExifExposure {
    let mut warnings = Vec::new();
    let field = |tag: Tag| {
        exif.get_field(tag, In::PRIMARY)
            .or_else(|| exif.fields().find(|f| f.tag == tag))
    };
    let mut rational = |tag: Tag, name: &str| -> Option<Rational> {
        let f = field(tag)?;
        let r = match &f.value {
            Value::Rational(v) => v.first().map(|r| Rational::new(r.num as i64, r.denom as i64)),
            Value::SRational(v) => v.first().map(|r| Rational::new(r.num as i64, r.denom as i64)),
            _ => None,
        };
        match r {
            Some(r) if r.den != 0 => Some(r),
            Some(r) => {
                warnings.push(format!("{name} has a zero denominator ({r}); treated as missing"));
                None
            }
            None => {
                warnings.push(format!("{name} is not a rational; treated as missing"));
                None
            }
        }
    };
    let f_number = rational(Tag::FNumber, "FNumber");
    let exposure_time = rational(Tag::ExposureTime, "ExposureTime");
    let focal_length_mm = rational(Tag::FocalLength, "FocalLength");
    let focal_plane_x_resolution = rational(Tag::FocalPlaneXResolution, "FocalPlaneXResolution");
    let focal_plane_y_resolution = rational(Tag::FocalPlaneYResolution, "FocalPlaneYResolution");
    let uint = |tag: Tag| field(tag).and_then(|f| f.value.get_uint(0));
    let ascii = |tag: Tag| -> Option<String> {
        match &field(tag)?.value {
            Value::Ascii(v) => {
                let s = String::from_utf8_lossy(v.first()?)
                    .trim()
                    .trim_end_matches('\0')
                    .trim()
                    .to_string();
                (!s.is_empty()).then_some(s)
            }
            _ => None,
        }
    };
    let lens = match (ascii(Tag::LensMake), ascii(Tag::LensModel)) {
        (Some(make), Some(model)) if !model.to_lowercase().contains(&make.to_lowercase()) => {
            Some(format!("{make} {model}"))
        }
        (_, Some(model)) => Some(model),
        (Some(make), None) => Some(make),
        (None, None) => None,
    };
    let capture_time = ascii(Tag::DateTimeOriginal).map(|t| match ascii(Tag::OffsetTimeOriginal) {
        Some(offset) => format!("{t}{offset}"),
        None => t,
    });
    let maker_note_iso = match (ascii(Tag::Make), field(Tag::MakerNote).map(|f| &f.value)) {
        (Some(make), Some(Value::Undefined(note, _))) if make.to_ascii_uppercase().starts_with("NIKON") => {
            super::makernote::nikon_maker_note_iso(note, exif.little_endian())
        }
        _ => None,
    };
    ExifExposure {
        f_number,
        exposure_time,
        iso: uint(Tag::PhotographicSensitivity),
        sensitivity_type: uint(Tag::SensitivityType).map(|v| v as u16),
        standard_output_sensitivity: uint(Tag::StandardOutputSensitivity),
        recommended_exposure_index: uint(Tag::RecommendedExposureIndex),
        iso_speed: uint(Tag::ISOSpeed),
        iso_speed_latitude_yyy: uint(Tag::ISOSpeedLatitudeyyy),
        iso_speed_latitude_zzz: uint(Tag::ISOSpeedLatitudezzz),
        focal_length_mm,
        focal_length_35mm: uint(Tag::FocalLengthIn35mmFilm),
        focal_plane_x_resolution,
        focal_plane_y_resolution,
        focal_plane_resolution_unit: uint(Tag::FocalPlaneResolutionUnit).map(|v| v as u16),
        make: ascii(Tag::Make),
        model: ascii(Tag::Model),
        lens,
        capture_time,
        orientation: uint(Tag::Orientation).map(|v| v as u16),
        maker_note_iso,
        iso_source: None,
        warnings,
    }
}

/// Warnings for the exposure-critical values that are missing (`source` names where we looked).
pub(crate) fn missing_exposure_warnings(
    f_number: bool,
    exposure_time: bool,
    iso: bool,
    focal_length: bool,
    source: &str,
) -> Vec<String> {
    let mut w = Vec::new();
    for (present, name) in [
        (f_number, "f_number"),
        (exposure_time, "exposure_time"),
        (iso, "iso"),
        (focal_length, "focal_length_mm"),
    ] {
        if !present {
            w.push(format!("{name} missing from {source}; give it in the manifest"));
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rational_value_is_one_division() {
        assert_eq!(Rational::new(1, 250).value(), 0.004);
        assert_eq!(Rational::new(1, 5556).value(), 1.0 / 5556.0);
        assert_eq!(Rational::new(-1, 3).value(), -1.0 / 3.0);
    }

    #[test]
    fn approximate_keeps_simple_fractions_exact() {
        assert_eq!(Rational::approximate(0.004), Rational::new(1, 250));
        assert_eq!(Rational::approximate(2.8), Rational::new(28, 10));
        assert_eq!(Rational::approximate(8.0), Rational::new(8, 1));
        assert_eq!(Rational::approximate(1.0 / 3.0), Rational::new(1, 3));
        assert_eq!(Rational::approximate(0.3).value(), 0.3);
    }

    #[test]
    fn parse_keeps_what_was_written() {
        assert_eq!("1/250".parse::<Rational>(), Ok(Rational::new(1, 250)));
        assert_eq!("2.8".parse::<Rational>(), Ok(Rational::new(28, 10)));
        assert_eq!("8".parse::<Rational>(), Ok(Rational::new(8, 1)));
        assert_eq!("-0.5".parse::<Rational>(), Ok(Rational::new(-5, 10)));
        assert!("1/0".parse::<Rational>().is_err());
        assert!("f/8".parse::<Rational>().is_err());
    }

    #[test]
    fn focal_plane_pitch_from_unit() {
        let e = ExifExposure {
            focal_plane_x_resolution: Some(Rational::new(254, 1)),
            focal_plane_y_resolution: Some(Rational::new(127, 1)),
            focal_plane_resolution_unit: Some(2),
            ..Default::default()
        };
        let (x, y) = e.focal_plane_pixel_pitch_mm().unwrap();
        assert!((x - 0.1).abs() < 1e-15 && (y - 0.2).abs() < 1e-15);
    }
}
