//! A minimal DNG writer (Adobe DNG Specification 1.4, TIFF 6.0) for simulated sensors:
//! one uncompressed, little-endian, 16-bit CFA image in IFD 0 (single strip), black and
//! white levels, a 2×2 Bayer pattern, ColorMatrix1 (D65), AsShotNeutral and an Exif IFD
//! with the exposure settings — or, with [`DngFrame::linear_raw`], a LinearRaw image
//! (PhotometricInterpretation 34892, 3 samples per pixel, chunky R G B) with one black and
//! white level per sample.
//!
//! The writer is hand-written (≈200 lines) rather than built on the `tiff` crate, whose
//! image encoder derives PhotometricInterpretation from a colour type (it has no CFA =
//! 32803) and whose decoder refuses CFA files. Round trips are checked with rawler, a
//! minimal reader in `tests/raw_dng.rs`, and rawpy/LibRaw (`scripts/crosscheck_rawpy.py`).

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::exif::{ExifExposure, Rational};
use super::RawError;
use crate::photometry::Colourspace;

/// A 2×2 Bayer colour filter pattern, named by its sites in reading order
/// (row 0 left, row 0 right, row 1 left, row 1 right).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum CfaPattern {
    /// R G / G B
    Rggb,
    /// B G / G R
    Bggr,
    /// G R / B G
    Grbg,
    /// G B / R G
    Gbrg,
}

impl CfaPattern {
    /// Every pattern, for tests and cross-checks.
    pub const ALL: [CfaPattern; 4] = [Self::Rggb, Self::Bggr, Self::Grbg, Self::Gbrg];

    /// The pattern's name, e.g. `"RGGB"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rggb => "RGGB",
            Self::Bggr => "BGGR",
            Self::Grbg => "GRBG",
            Self::Gbrg => "GBRG",
        }
    }

    /// Parses a name such as `"rggb"` (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(name.trim()))
    }

    /// Colour index (0 = R, 1 = G, 2 = B) of each site in reading order, as DNG's
    /// CFAPattern tag (33422) stores it.
    pub fn sites(self) -> [u8; 4] {
        match self {
            Self::Rggb => [0, 1, 1, 2],
            Self::Bggr => [2, 1, 1, 0],
            Self::Grbg => [1, 0, 2, 1],
            Self::Gbrg => [1, 2, 0, 1],
        }
    }

    /// Colour index (0 = R, 1 = G, 2 = B) of the site at (`row`, `col`).
    pub fn colour_at(self, row: usize, col: usize) -> usize {
        self.sites()[(row % 2) * 2 + col % 2] as usize
    }

    /// The pattern whose sites are given in reading order, if it is one of the four Bayer layouts.
    pub fn from_sites(sites: [u8; 4]) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.sites() == sites)
    }
}

impl std::fmt::Display for CfaPattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Everything [`write_dng`] writes: the CFA samples and the metadata a raw developer needs.
#[derive(Debug, Clone, PartialEq)]
pub struct DngFrame {
    /// Image width in pixels (CFA sites).
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Bayer pattern of the top-left 2×2 block of the active area (DNG: CFAPattern is
    /// relative to ActiveArea).
    pub cfa: CfaPattern,
    /// Raw samples, row-major, `width × height` values (CFA), or `width × height × 3`
    /// interleaved R G B values when `linear_raw` is set.
    pub data: Vec<u16>,
    /// A LinearRaw DNG (DNG 1.4 PhotometricInterpretation 34892: already demosaiced camera
    /// RGB, 3 samples per pixel); `cfa` is then not written and `black_level[0..3]` are the
    /// R, G, B blacks.
    pub linear_raw: bool,
    /// Black level of each site of the 2×2 pattern (at the active area's origin) in reading
    /// order (BlackLevel 50714; written with BlackLevelRepeatDim 2×2 only when the four differ).
    pub black_level: [u16; 4],
    /// ActiveArea (50829) as DNG orders it: top, left, bottom, right (exclusive), in pixels;
    /// `None` = the whole image.
    pub active_area: Option<[u32; 4]>,
    /// White level (WhiteLevel 50717): the sample value at which the sensor saturates.
    pub white_level: u16,
    /// ColorMatrix1 (50721): XYZ → camera RGB for the D65 calibration illuminant (row-major).
    pub color_matrix1: [[f64; 3]; 3],
    /// AsShotNeutral (50728): camera RGB of a neutral surface under the scene illuminant.
    pub as_shot_neutral: [f64; 3],
    /// Exposure settings for the Exif IFD: f_number, exposure_time, iso (+ recommended
    /// exposure index), focal_length_mm, focal_length_35mm, focal-plane resolution and unit,
    /// capture_time. (`make`/`model` of this struct are ignored; use [`DngFrame::make`].)
    pub exposure: ExifExposure,
    /// Make (271).
    pub make: String,
    /// Model (272).
    pub model: String,
}

impl DngFrame {
    /// A frame of a camera whose "camera RGB" *is* linear sRGB/Rec. 709 (D65):
    /// ColorMatrix1 = the inverse of the sRGB normalised primary matrix (IEC 61966-2-1), so
    /// camera → XYZ → sRGB is the identity, and AsShotNeutral = (1, 1, 1). Developing such a
    /// frame returns the normalised sensor values `(v − black)/(white − black)` unchanged.
    pub fn linear_srgb_camera(
        width: u32,
        height: u32,
        cfa: CfaPattern,
        data: Vec<u16>,
        black_level: u16,
        white_level: u16,
    ) -> Self {
        Self {
            width,
            height,
            cfa,
            data,
            linear_raw: false,
            black_level: [black_level; 4],
            active_area: None,
            white_level,
            color_matrix1: crate::numeric::invert(Colourspace::Srgb.normalised_primary_matrix()),
            as_shot_neutral: [1.0, 1.0, 1.0],
            exposure: ExifExposure::default(),
            make: "luxcheck".to_string(),
            model: "linear sRGB camera".to_string(),
        }
    }

    /// A LinearRaw frame (3 samples per pixel, `data` = `width × height × 3` interleaved R G
    /// B) of the camera of [`DngFrame::linear_srgb_camera`]: developing it returns
    /// `(v − black_c)/(white − black_c)` per channel unchanged.
    pub fn linear_raw_srgb_camera(width: u32, height: u32, data: Vec<u16>, black_level: [u16; 3], white_level: u16) -> Self {
        let mut f = Self::linear_srgb_camera(width, height, CfaPattern::Rggb, data, 0, white_level);
        f.linear_raw = true;
        f.black_level = [black_level[0], black_level[1], black_level[2], black_level[1]];
        f.model = "linear sRGB camera (LinearRaw)".to_string();
        f
    }

    /// Samples per pixel: 3 for LinearRaw, 1 for CFA.
    pub fn samples_per_pixel(&self) -> u32 {
        if self.linear_raw {
            3
        } else {
            1
        }
    }

    fn validate(&self, path: &Path) -> Result<(), RawError> {
        let bad = |field: &str, message: String| RawError::InvalidField {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        };
        if self.width == 0 || self.height == 0 {
            return Err(bad(
                "width/height",
                format!("must be > 0, got {}×{}", self.width, self.height),
            ));
        }
        let expected = self.width as u64 * self.height as u64 * self.samples_per_pixel() as u64;
        if self.data.len() as u64 != expected {
            let what = if self.linear_raw { "width × height × 3" } else { "width × height" };
            return Err(bad(
                "data",
                format!("expected {what} = {expected} samples, got {}", self.data.len()),
            ));
        }
        if expected * 2 > u32::MAX as u64 - 65_536 {
            return Err(bad("data", format!("{expected} samples do not fit a 4 GiB TIFF")));
        }
        let used_blacks = if self.linear_raw { &self.black_level[..3] } else { &self.black_level[..] };
        if let Some(b) = used_blacks.iter().find(|&&b| b >= self.white_level) {
            return Err(bad(
                "black_level",
                format!("must be below the white level {}, got {b}", self.white_level),
            ));
        }
        if let Some([top, left, bottom, right]) = self.active_area {
            if top >= bottom || left >= right || bottom > self.height || right > self.width {
                return Err(bad(
                    "active_area",
                    format!(
                        "[top, left, bottom, right] = {:?} must be a non-empty rectangle inside {}×{}",
                        [top, left, bottom, right],
                        self.width,
                        self.height
                    ),
                ));
            }
        }
        if self.color_matrix1.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad("color_matrix1", "must be finite".into()));
        }
        if self.as_shot_neutral.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(bad(
                "as_shot_neutral",
                format!("must be finite and > 0, got {:?}", self.as_shot_neutral),
            ));
        }
        Ok(())
    }
}

/// A TIFF field value (TIFF 6.0 §2 field types).
#[derive(Debug, Clone)]
enum Field {
    Byte(Vec<u8>),
    Ascii(String),
    Short(Vec<u16>),
    Long(Vec<u32>),
    Rational(Vec<(u32, u32)>),
    SRational(Vec<(i32, i32)>),
}

impl Field {
    fn type_and_count(&self) -> (u16, u32) {
        match self {
            Self::Byte(v) => (1, v.len() as u32),
            Self::Ascii(s) => (2, s.len() as u32 + 1),
            Self::Short(v) => (3, v.len() as u32),
            Self::Long(v) => (4, v.len() as u32),
            Self::Rational(v) => (5, v.len() as u32),
            Self::SRational(v) => (10, v.len() as u32),
        }
    }

    fn bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        match self {
            Self::Byte(v) => b.extend_from_slice(v),
            Self::Ascii(s) => {
                b.extend_from_slice(s.as_bytes());
                b.push(0);
            }
            Self::Short(v) => v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes())),
            Self::Long(v) => v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes())),
            Self::Rational(v) => v.iter().for_each(|(n, d)| {
                b.extend_from_slice(&n.to_le_bytes());
                b.extend_from_slice(&d.to_le_bytes());
            }),
            Self::SRational(v) => v.iter().for_each(|(n, d)| {
                b.extend_from_slice(&n.to_le_bytes());
                b.extend_from_slice(&d.to_le_bytes());
            }),
        }
        b
    }
}

/// Serialises one IFD (entries sorted by tag) placed at `offset`, with its out-of-line
/// values right after it; the next-IFD pointer is 0.
fn serialise_ifd(entries: &[(u16, Field)], offset: u32) -> Vec<u8> {
    let mut entries: Vec<&(u16, Field)> = entries.iter().collect();
    entries.sort_by_key(|(tag, _)| *tag);
    let table_len = 2 + 12 * entries.len() + 4;
    let mut table = Vec::with_capacity(table_len);
    let mut extra: Vec<u8> = Vec::new();
    table.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, field) in entries {
        let (ty, count) = field.type_and_count();
        let mut value = field.bytes();
        table.extend_from_slice(&tag.to_le_bytes());
        table.extend_from_slice(&ty.to_le_bytes());
        table.extend_from_slice(&count.to_le_bytes());
        if value.len() <= 4 {
            value.resize(4, 0);
            table.extend_from_slice(&value);
        } else {
            let at = offset + table_len as u32 + extra.len() as u32;
            table.extend_from_slice(&at.to_le_bytes());
            extra.extend_from_slice(&value);
            if extra.len() % 2 == 1 {
                extra.push(0); // values start on word boundaries (TIFF 6.0 §2)
            }
        }
    }
    table.extend_from_slice(&0u32.to_le_bytes());
    table.extend_from_slice(&extra);
    table
}

fn exif_rational(path: &Path, field: &str, r: Rational) -> Result<(u32, u32), RawError> {
    let num = u32::try_from(r.num);
    let den = u32::try_from(r.den);
    match (num, den) {
        (Ok(n), Ok(d)) if d > 0 => Ok((n, d)),
        _ => Err(RawError::InvalidField {
            path: path.to_path_buf(),
            field: field.to_string(),
            message: format!("must be a non-negative rational with 32-bit terms, got {r}"),
        }),
    }
}

/// The most precise `num/den` with `den` a power of ten (≤ 10⁹) and |num| ≤ `max_num`, if any.
fn decimal_rational(v: f64, max_num: f64) -> Option<(f64, f64)> {
    (0..=9).rev().map(|e| 10f64.powi(e)).find_map(|den| {
        let num = (v * den).round();
        (num.abs() <= max_num).then_some((num, den))
    })
}

/// The most precise `num/den` with `den` a power of ten (≤ 10⁹) whose numerator fits i32.
fn signed_rational(v: f64) -> (i32, i32) {
    match decimal_rational(v, i32::MAX as f64) {
        Some((num, den)) => (num as i32, den as i32),
        None => (if v < 0.0 { i32::MIN + 1 } else { i32::MAX }, 1),
    }
}

/// The most precise `num/den` with `den` a power of ten (≤ 10⁹) whose numerator fits u32.
fn unsigned_rational(v: f64) -> (u32, u32) {
    match decimal_rational(v, u32::MAX as f64) {
        Some((num, den)) => (num as u32, den as u32),
        None => (u32::MAX, 1),
    }
}

fn exif_entries(path: &Path, e: &ExifExposure) -> Result<Vec<(u16, Field)>, RawError> {
    let mut x: Vec<(u16, Field)> = vec![(36864, Field::Byte(b"0232".to_vec()))]; // ExifVersion
    if let Some(r) = e.exposure_time {
        x.push((33434, Field::Rational(vec![exif_rational(path, "exposure_time", r)?])));
    }
    if let Some(r) = e.f_number {
        x.push((33437, Field::Rational(vec![exif_rational(path, "f_number", r)?])));
    }
    if let Some(iso) = e.iso {
        // PhotographicSensitivity is a SHORT; above 65535 Exif 2.3 stores 65535 and the
        // real value in RecommendedExposureIndex (SensitivityType 2).
        x.push((34855, Field::Short(vec![iso.min(65535) as u16])));
        let rei = e.recommended_exposure_index.or((iso > 65535).then_some(iso));
        if let Some(rei) = rei {
            x.push((34864, Field::Short(vec![2])));
            x.push((34866, Field::Long(vec![rei])));
        }
    } else if let Some(rei) = e.recommended_exposure_index {
        x.push((34864, Field::Short(vec![2])));
        x.push((34866, Field::Long(vec![rei])));
    }
    if let Some(t) = &e.capture_time {
        let t: String = t.chars().take(19).collect();
        x.push((36867, Field::Ascii(t)));
    }
    if let Some(r) = e.focal_length_mm {
        x.push((37386, Field::Rational(vec![exif_rational(path, "focal_length_mm", r)?])));
    }
    if let Some(r) = e.focal_plane_x_resolution {
        x.push((
            41486,
            Field::Rational(vec![exif_rational(path, "focal_plane_x_resolution", r)?]),
        ));
    }
    if let Some(r) = e.focal_plane_y_resolution {
        x.push((
            41487,
            Field::Rational(vec![exif_rational(path, "focal_plane_y_resolution", r)?]),
        ));
    }
    if let Some(u) = e.focal_plane_resolution_unit {
        x.push((41488, Field::Short(vec![u])));
    }
    if let Some(f) = e.focal_length_35mm {
        x.push((41989, Field::Short(vec![f.min(65535) as u16])));
    }
    Ok(x)
}

/// Writes `frame` as a DNG file at `path`, atomically (temporary file + rename).
///
/// Layout (Adobe DNG Specification 1.4.0.0; TIFF 6.0): little-endian header, IFD 0 holding
/// the raw CFA image (NewSubfileType 0, PhotometricInterpretation 32803, CFARepeatPatternDim
/// 2×2, CFAPattern, BlackLevel, WhiteLevel, ColorMatrix1 with CalibrationIlluminant1 = D65,
/// AsShotNeutral, DNGVersion 1.4, optional ActiveArea), an Exif IFD (34665), then one
/// uncompressed 16-bit strip. A LinearRaw frame has PhotometricInterpretation 34892,
/// SamplesPerPixel 3 (chunky), BitsPerSample and WhiteLevel per sample, BlackLevel per sample
/// (repeat 1×1) and no CFA tags (DNG 1.4 §4, "LinearRaw").
pub fn write_dng(path: &Path, frame: &DngFrame) -> Result<(), RawError> {
    frame.validate(path)?;
    let (w, h) = (frame.width, frame.height);
    let spp = frame.samples_per_pixel();
    let strip_bytes = w * h * 2 * spp;
    let exif = exif_entries(path, &frame.exposure)?;
    let black_entries: Vec<(u16, Field)> = if frame.linear_raw {
        // BlackLevelRepeatDim 1×1 (the default): one value per sample (DNG 1.4 BlackLevel).
        vec![(50714, Field::Short(frame.black_level[..3].to_vec()))]
    } else if frame.black_level.iter().all(|&b| b == frame.black_level[0]) {
        vec![(50714, Field::Short(vec![frame.black_level[0]]))]
    } else {
        vec![
            (50713, Field::Short(vec![2, 2])),
            (50714, Field::Short(frame.black_level.to_vec())),
        ]
    };
    let ifd0 = |strip_offset: u32, exif_offset: u32| -> Vec<(u16, Field)> {
        let mut e = vec![
            (254, Field::Long(vec![0])),
            (256, Field::Long(vec![w])),
            (257, Field::Long(vec![h])),
            (258, Field::Short(vec![16; spp as usize])),
            (259, Field::Short(vec![1])),
            (262, Field::Short(vec![if frame.linear_raw { 34892 } else { 32803 }])),
            (271, Field::Ascii(frame.make.clone())),
            (272, Field::Ascii(frame.model.clone())),
            (273, Field::Long(vec![strip_offset])),
            (274, Field::Short(vec![1])),
            (277, Field::Short(vec![spp as u16])),
            (278, Field::Long(vec![h])),
            (279, Field::Long(vec![strip_bytes])),
            (284, Field::Short(vec![1])),
            (305, Field::Ascii(format!("luxcheck {}", env!("CARGO_PKG_VERSION")))),
            (34665, Field::Long(vec![exif_offset])),
            (50706, Field::Byte(vec![1, 4, 0, 0])),
            (50707, Field::Byte(vec![1, 1, 0, 0])),
            (50708, Field::Ascii(format!("{} {}", frame.make, frame.model))),
            (50717, Field::Short(vec![frame.white_level; spp as usize])),
            (
                50721,
                Field::SRational(
                    frame
                        .color_matrix1
                        .iter()
                        .flatten()
                        .map(|&v| signed_rational(v))
                        .collect(),
                ),
            ),
            (
                50728,
                Field::Rational(frame.as_shot_neutral.iter().map(|&v| unsigned_rational(v)).collect()),
            ),
            (50778, Field::Short(vec![21])), // CalibrationIlluminant1 = D65
        ];
        if !frame.linear_raw {
            e.push((33421, Field::Short(vec![2, 2])));
            e.push((33422, Field::Byte(frame.cfa.sites().to_vec())));
            e.push((50710, Field::Byte(vec![0, 1, 2]))); // CFAPlaneColor
        }
        e.extend(black_entries.iter().cloned());
        if let Some(area) = frame.active_area {
            e.push((50829, Field::Long(area.to_vec())));
        }
        e
    };
    // Sizes do not depend on the offsets, so lay out once with placeholders, then for real.
    let ifd0_len = serialise_ifd(&ifd0(0, 0), 8).len() as u32;
    let exif_offset = 8 + ifd0_len;
    let exif_bytes = serialise_ifd(&exif, exif_offset);
    let strip_offset = exif_offset + exif_bytes.len() as u32;
    let ifd0_bytes = serialise_ifd(&ifd0(strip_offset, exif_offset), 8);
    debug_assert_eq!(ifd0_bytes.len() as u32, ifd0_len);

    crate::util::atomic_write(path, |out| {
        out.write_all(b"II")?;
        out.write_all(&42u16.to_le_bytes())?;
        out.write_all(&8u32.to_le_bytes())?;
        out.write_all(&ifd0_bytes)?;
        out.write_all(&exif_bytes)?;
        let mut buf = Vec::with_capacity(1 << 16);
        for chunk in frame.data.chunks(1 << 15) {
            buf.clear();
            chunk.iter().for_each(|v| buf.extend_from_slice(&v.to_le_bytes()));
            out.write_all(&buf)?;
        }
        Ok(())
    })
    .map_err(|source| RawError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cfa_names_and_sites_round_trip() {
        for p in CfaPattern::ALL {
            assert_eq!(CfaPattern::from_name(&p.name().to_lowercase()), Some(p));
            assert_eq!(CfaPattern::from_sites(p.sites()), Some(p));
            // Two greens, one red, one blue in every Bayer pattern.
            let mut counts = [0; 3];
            p.sites().iter().for_each(|&s| counts[s as usize] += 1);
            assert_eq!(counts, [1, 2, 1]);
        }
        assert_eq!(CfaPattern::Grbg.colour_at(0, 1), 0);
        assert_eq!(CfaPattern::Grbg.colour_at(3, 2), 2);
    }

    #[test]
    fn rationals_for_matrices_are_close() {
        for v in [
            3.240_969_941_904_523,
            -1.537_383_177_570_094,
            0.055_630_079_696_994,
            -0.5,
        ] {
            let (n, d) = signed_rational(v);
            // Half a unit of the chosen denominator, and that denominator as fine as fits i32.
            assert!((n as f64 / d as f64 - v).abs() <= 0.5 / d as f64 + 1e-17, "{v}");
            assert!(
                d as f64 * v.abs() * 10.0 > i32::MAX as f64 || d == 1_000_000_000,
                "{v}: {d}"
            );
        }
        let (n, d) = unsigned_rational(0.4567);
        assert_eq!((n, d), (456_700_000, 1_000_000_000));
    }

    #[test]
    fn invalid_frames_are_rejected_with_the_field_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.dng");
        let mut f = DngFrame::linear_srgb_camera(4, 2, CfaPattern::Rggb, vec![0; 7], 0, 1000);
        let e = write_dng(&path, &f).unwrap_err().to_string();
        assert!(e.contains("data") && e.contains("8"), "{e}");
        f.data = vec![0; 8];
        f.black_level = [1000; 4];
        let e = write_dng(&path, &f).unwrap_err().to_string();
        assert!(e.contains("black_level"), "{e}");
        assert!(!path.exists());
    }
}
