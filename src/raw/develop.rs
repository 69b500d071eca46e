//! Developing a raw frame: decode (rawler), normalise each CFA site to 1.0 = white level,
//! crop to the active area, demosaic, white-balance and convert camera RGB to a linear
//! working space. The result is scene-linear RGB plus a saturation mask.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use ndarray::Array2;

use super::demosaic::{bilinear, superpixel, CfaFrame};
use super::linearise::{camera_to_working_matrix, matmul, Matrix3, IDENTITY};
use super::metadata::{active_area, bayer_sites, load, RawMetadata};
use super::white_level::{choose_level, cfa_histograms, planar_histograms, WhiteLevelChoice, WhiteLevelDetection, WhiteLevelUsed, MAX_WHITE_LEVEL};
use super::RawError;
use crate::image::Image;
use crate::photometry::Colourspace;

/// Demosaicing method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Demosaic {
    /// Half size, exact: R, mean of the two G, B per 2×2 quad.
    #[default]
    Superpixel,
    /// Full size, bilinear interpolation.
    Bilinear,
}

impl Demosaic {
    /// Every method, for help texts.
    pub const ALL: [Demosaic; 2] = [Self::Superpixel, Self::Bilinear];

    /// The method's name as the CLI and manifests spell it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Superpixel => "superpixel",
            Self::Bilinear => "bilinear",
        }
    }
}

impl fmt::Display for Demosaic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Demosaic {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|d| d.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("unknown demosaic method `{s}`: expected superpixel or bilinear"))
    }
}

/// How to develop a raw frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DevelopOptions {
    /// Demosaicing method.
    pub demosaic: Demosaic,
    /// Linear working space of the output.
    pub colourspace: Colourspace,
    /// Multiply camera channels by the file's white-balance multipliers (green = 1) first.
    pub apply_white_balance: bool,
    /// The white level (1.0 and the saturation mask): the file's, a given code, or `auto`.
    pub white_level: WhiteLevelChoice,
}

impl Default for DevelopOptions {
    fn default() -> Self {
        Self {
            demosaic: Demosaic::Superpixel,
            colourspace: Colourspace::Srgb,
            apply_white_balance: true,
            white_level: WhiteLevelChoice::File,
        }
    }
}

/// A developed raw frame.
#[derive(Debug, Clone)]
pub struct DevelopedFrame {
    /// Linear RGB in the requested colourspace, 1.0 = white level (green channel after
    /// white balance), with the exposure recorded in `attributes`.
    pub image: Image,
    /// True where any CFA site the output pixel is made from is at or above the white level.
    pub saturated: Array2<bool>,
    /// The frame's metadata.
    pub metadata: RawMetadata,
    /// The white level used, where it came from, and the clipping plateaus found below the
    /// file's level ([`super::white_level`]).
    pub white_level: WhiteLevelUsed,
    /// What was assumed while developing (and the metadata's warnings).
    pub warnings: Vec<String>,
}

/// Develops the raw frame at `path` (see the module notes): per-site
/// `(v − black)/(white − black)` (DNG 1.4 §6 linearisation, 1.0 = white level), active-area
/// crop, [`Demosaic`], white balance from AsShotNeutral / the camera's multipliers, and the
/// camera → XYZ(D65) → working-space matrix of [`camera_to_working_matrix`].
///
/// For a camera whose camera RGB is the working space (ColorMatrix1 = inverse NPM,
/// AsShotNeutral = 1, e.g. [`super::DngFrame::linear_srgb_camera`]) the output is exactly
/// the normalised sensor values.
pub fn develop(path: &Path, opts: &DevelopOptions) -> Result<DevelopedFrame, RawError> {
    let (metadata, image) = load(path)?;
    let no_pixels = |reason: String| RawError::NoPixels {
        path: path.to_path_buf(),
        reason,
    };
    let Some(raw) = image else {
        let reason = metadata
            .warnings
            .iter()
            .find_map(|w| w.strip_prefix("pixels could not be decoded: "))
            .map(str::to_string)
            .unwrap_or_else(|| format!("{} is not a raw format", metadata.format));
        return Err(no_pixels(reason));
    };
    if raw.cpp != 1 && raw.cpp != 3 {
        return Err(no_pixels(format!(
            "{} samples per pixel: only CFA raws (1) and LinearRaw DNGs (3) can be developed",
            raw.cpp
        )));
    }
    let linear_raw = raw.cpp == 3;
    let field = |field: &str, message: &str| RawError::InvalidField {
        path: path.to_path_buf(),
        field: field.to_string(),
        message: message.to_string(),
    };
    let data: &[u16] = match &raw.data {
        rawler::RawImageData::Integer(v) => v,
        rawler::RawImageData::Float(_) => {
            return Err(no_pixels("floating-point raw data is not supported".into()));
        }
    };
    let [left, top, width, height] = active_area(&raw);
    if left + width > raw.width || top + height > raw.height || data.len() < raw.width * raw.height * raw.cpp {
        return Err(field("active_area", "active area lies outside the decoded image"));
    }
    // CFA raws: the 2×2 Bayer sites and their blacks; LinearRaw: one black per channel.
    let (sites, black) = if linear_raw {
        let b = super::linear_raw::channel_blacks(&raw.blacklevel)
            .ok_or_else(|| field("black_level", "no black level per channel"))?;
        (None, [b[0], b[1], b[2], b[1]])
    } else {
        let sites = bayer_sites(&raw).ok_or_else(|| RawError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: format!(
                "CFA pattern {} is not a 2×2 RGB Bayer pattern (X-Trans, CYGM and monochrome sensors are not supported)",
                metadata.cfa_pattern.as_deref().unwrap_or("(none)")
            ),
        })?;
        let black = metadata
            .black_level
            .ok_or_else(|| field("black_level", "no per-site black level"))?;
        (Some(sites), black)
    };
    // Honest saturation: look for a clipping plateau below the level in use (the file's, or
    // a given one when higher), then choose the level to develop with.
    let nominal = metadata.white_level;
    let reference = match opts.white_level {
        WhiteLevelChoice::Fixed(n) => nominal.map_or(n, |w| w.max(n)),
        _ => nominal.unwrap_or(MAX_WHITE_LEVEL),
    }
    .min(MAX_WHITE_LEVEL);
    let hists = match sites {
        Some(sites) => cfa_histograms(&CfaFrame { data, stride: raw.width, left, top, width, height, sites, black, white: reference as f64 }),
        None => planar_histograms(&super::linear_raw::LinearFrame { data, stride: raw.width, left, top, width, height, black: [black[0], black[1], black[2]], white: reference as f64 }),
    };
    let channel_black: [f64; 3] = std::array::from_fn(|c| match sites {
        Some(s) => (0..4).filter(|&i| s[i] as usize == c).map(|i| black[i]).fold(f64::NEG_INFINITY, f64::max).max(0.0),
        None => black[c],
    });
    let detection = WhiteLevelDetection::detect(&hists, channel_black, reference);
    let max_black = black.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let used = choose_level(opts.white_level, nominal, detection, max_black).map_err(|m| field("white_level", &m))?;
    let white = used.level as f64;
    if black.iter().any(|&b| b >= white) {
        return Err(field(
            "black_level",
            &format!("black level {black:?} is not below the white level {white}"),
        ));
    }
    let mut warnings = metadata.warnings.clone();
    warnings.extend(used.suspect_summary());

    let camera_to_working = match metadata.colour_matrix {
        Some(cm) => {
            if metadata.colour_matrix_illuminant.as_deref() != Some("D65") {
                warnings.push(format!(
                    "colour matrix is calibrated for {}, used as if for D65",
                    metadata
                        .colour_matrix_illuminant
                        .as_deref()
                        .unwrap_or("an unknown illuminant")
                ));
            }
            camera_to_working_matrix(&cm, opts.colourspace)
        }
        None => {
            warnings.push(format!(
                "no colour matrix: camera RGB is taken as {} unchanged",
                opts.colourspace
            ));
            IDENTITY
        }
    };
    let wb = if opts.apply_white_balance {
        metadata.wb_multipliers.unwrap_or_else(|| {
            warnings.push("no white-balance multipliers: none applied".into());
            [1.0; 3]
        })
    } else {
        [1.0; 3]
    };
    let total = matmul(&camera_to_working, &crate::numeric::diagonal(wb));
    let matrix = (total != IDENTITY).then_some(&total);

    let (pixels, saturated) = match sites {
        None => super::linear_raw::develop_linear(
            &super::linear_raw::LinearFrame {
                data,
                stride: raw.width,
                left,
                top,
                width,
                height,
                black: [black[0], black[1], black[2]],
                white,
            },
            matrix,
        ),
        Some(sites) => {
            let frame = CfaFrame {
                data,
                stride: raw.width,
                left,
                top,
                width,
                height,
                sites,
                black,
                white,
            };
            match opts.demosaic {
                Demosaic::Superpixel => superpixel(&frame, matrix),
                Demosaic::Bilinear => bilinear(&frame, matrix),
            }
        }
    };
    let mut image = Image::new(pixels, opts.colourspace);
    record_attributes(&mut image, &metadata, opts, &total);
    record_white_level(&mut image, &used);
    if linear_raw {
        let a = &mut image.attributes;
        a.insert("demosaic".into(), "none (LinearRaw: 3 samples per pixel, full size)".into());
        a.insert("black_level".into(), format!("{} {} {}", black[0], black[1], black[2]));
        a.insert("photometric_interpretation".into(), "LinearRaw (34892)".into());
    }
    if let Some(ev) = (metadata.format == "DNG").then(|| super::exif::read_baseline_exposure(path)).flatten() {
        // DNG 1.4 BaselineExposure: recorded, not applied (luxcheck keeps 1.0 = white level).
        image.attributes.insert("baseline_exposure_ev".into(), ev.to_string());
    }
    Ok(DevelopedFrame {
        image,
        saturated,
        metadata,
        white_level: used,
        warnings,
    })
}

/// Records the white level used (`white_level`, overriding the file's), the file's
/// (`white_level_nominal`), the choice's source and any clipping plateau found.
fn record_white_level(image: &mut Image, used: &WhiteLevelUsed) {
    let a = &mut image.attributes;
    a.insert("white_level".into(), used.level.to_string());
    if let Some(n) = used.nominal {
        a.insert("white_level_nominal".into(), n.to_string());
    }
    a.insert("white_level_source".into(), used.source.clone());
    if !used.detection.plateaus.is_empty() {
        let p: Vec<String> = used
            .detection
            .plateaus
            .iter()
            .map(|p| format!("{} {}-{} ({:.4} of the samples)", p.channel_name(), p.level, p.top, p.share()))
            .collect();
        a.insert("white_level_plateaus".into(), p.join("; "));
    }
}

/// Records the exposure and development settings as string attributes (for the EXR header).
fn record_attributes(image: &mut Image, md: &RawMetadata, opts: &DevelopOptions, matrix: &Matrix3) {
    let a = &mut image.attributes;
    let mut put = |k: &str, v: String| {
        a.insert(k.to_string(), v);
    };
    put("source_file", md.file.display().to_string());
    put("raw_format", md.format.clone());
    if let Some(v) = &md.make {
        put("make", v.clone());
    }
    if let Some(v) = &md.model {
        put("model", v.clone());
    }
    if let Some(v) = &md.lens {
        put("lens", v.clone());
    }
    if let Some(r) = md.f_number {
        put("f_number", r.value().to_string());
        put("f_number_rational", r.to_string());
    }
    if let Some(r) = md.exposure_time {
        put("exposure_time", r.value().to_string());
        put("exposure_time_rational", r.to_string());
    }
    if let Some(v) = md.iso {
        put("iso", v.to_string());
    }
    if let Some(r) = md.focal_length_mm {
        put("focal_length_mm", r.value().to_string());
    }
    if let Some(v) = md.focal_length_35mm {
        put("focal_length_35mm", v.to_string());
    }
    if let Some(v) = &md.capture_time {
        put("capture_time", v.clone());
    }
    if let Some(v) = md.orientation {
        put("orientation", v.to_string());
    }
    if let Some(b) = md.black_level {
        put("black_level", b.map(|v| v.to_string()).join(" "));
    }
    if let Some(w) = md.white_level {
        put("white_level", w.to_string());
        put("white_level_guessed", md.white_level_guessed.to_string());
    }
    if let Some(c) = &md.cfa_pattern {
        put("cfa_pattern", c.clone());
    }
    put("demosaic", opts.demosaic.name().to_string());
    put("white_balance_applied", opts.apply_white_balance.to_string());
    put(
        "camera_to_output_matrix",
        matrix
            .iter()
            .flatten()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(" "),
    );
    put(
        "normalisation",
        "(v - black)/(white - black): 1.0 = white level".to_string(),
    );
}
