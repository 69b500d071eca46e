//! Loading a raw frame for comparison: the only place the harness touches the raw module.

use std::path::Path;

use ndarray::{Array2, Array3, Axis};

use crate::photometry::Colourspace;

/// A raw frame developed to luminance in saturation units (1.0 = white level), with what the
/// file said about its exposure.
#[derive(Debug, Clone)]
pub struct LoadedFrame {
    /// Luminance (sRGB weights of the developed linear RGB), 1.0 = white level.
    pub luminance: Array2<f64>,
    /// The developed linear sRGB channels (h, w, 3), 1.0 = white level.
    pub rgb: Array3<f64>,
    /// Pixels where any CFA site reached the white level.
    pub saturated: Array2<bool>,
    /// EXIF f-number.
    pub f_number: Option<f64>,
    /// EXIF exposure time, s (exact rational).
    pub exposure_time: Option<f64>,
    /// EXIF ISO speed.
    pub iso: Option<f64>,
    /// EXIF focal length, mm.
    pub focal_length_mm: Option<f64>,
    /// Sensor size (mm) derived from EXIF, and how.
    pub sensor_mm: Option<(f64, f64, String)>,
    /// Whether the white level was guessed, and its value (the one developed with).
    pub white_level_guessed: bool,
    pub white_level: Option<f64>,
    /// `white_level_suspect`: clipping plateaus below the file's white level.
    pub white_level_suspect: Option<crate::compare::Flag>,
    /// Where the white level came from, for the row's `sources` (None: the file's, unremarkable).
    pub white_level_source: Option<String>,
    /// EXIF camera make and model, and lens model (for the lensfun look-up, [`crate::lens`]).
    pub camera_make: Option<String>,
    pub camera_model: Option<String>,
    pub lens_model: Option<String>,
    /// Decoder warnings.
    pub warnings: Vec<String>,
}

/// Develops `path` (superpixel demosaic, sRGB working space, white balance from the file,
/// the white level `white_level` chooses) and reduces it to luminance.
pub fn load_frame(path: &Path, white_level: crate::raw::WhiteLevelChoice) -> Result<LoadedFrame, String> {
    let opts = crate::raw::DevelopOptions {
        demosaic: crate::raw::Demosaic::Superpixel,
        colourspace: Colourspace::Srgb,
        apply_white_balance: true,
        white_level,
    };
    let dev = crate::raw::develop(path, &opts).map_err(|e| e.to_string())?;
    let w = Colourspace::Srgb.luminance_weights();
    let luminance = dev
        .image
        .pixels
        .map_axis(Axis(2), |px| w[0] * px[0] as f64 + w[1] * px[1] as f64 + w[2] * px[2] as f64);
    let m = &dev.metadata;
    let (h, wd) = luminance.dim();
    let sensor_mm = sensor_size(m, wd, h);
    let mut warnings = dev.warnings.clone();
    warnings.extend(m.warnings.iter().cloned());
    let rgb = dev.image.pixels.mapv(f64::from);
    let wl = &dev.white_level;
    let white_level_suspect = crate::compare::flags::white_level_flag(wl);
    let white_level_source = (white_level != crate::raw::WhiteLevelChoice::File).then(|| format!("white_level {} ({})", wl.level, wl.source));
    Ok(LoadedFrame {
        luminance,
        rgb,
        saturated: dev.saturated,
        f_number: m.f_number.map(|r| r.value()),
        exposure_time: m.exposure_time.map(|r| r.value()),
        iso: m.iso.map(f64::from),
        focal_length_mm: m.focal_length_mm.map(|r| r.value()),
        sensor_mm,
        white_level_guessed: m.white_level_guessed,
        white_level: Some(dev.white_level.level as f64),
        white_level_suspect,
        white_level_source,
        camera_make: m.make.clone(),
        camera_model: m.model.clone(),
        lens_model: m.lens.clone(),
        warnings,
    })
}

/// Sensor size from EXIF focal-plane resolution (pixels per unit at full resolution), else
/// from the 35 mm-equivalent focal length (crop factor against the 43.27 mm diagonal).
fn sensor_size(m: &crate::raw::RawMetadata, developed_w: usize, developed_h: usize) -> Option<(f64, f64, String)> {
    let aspect = developed_h as f64 / developed_w as f64;
    let unit_mm = match m.focal_plane_resolution_unit {
        Some(2) => Some(25.4),
        Some(3) => Some(10.0),
        Some(4) => Some(1.0),
        Some(5) => Some(0.001),
        _ => None,
    };
    if let (Some(xres), Some(yres), Some(unit_mm)) = (m.focal_plane_x_resolution, m.focal_plane_y_resolution, unit_mm) {
        let (xres, yres) = (xres.value(), yres.value());
        if xres > 0.0 && yres > 0.0 {
            if let (Some(w), Some(h)) = (m.width, m.height) {
                return Some((w as f64 / xres * unit_mm, h as f64 / yres * unit_mm, "EXIF focal-plane resolution".into()));
            }
        }
    }
    if let (Some(f35), Some(f)) = (m.focal_length_35mm, m.focal_length_mm) {
        let (f35, f) = (f64::from(f35), f.value());
        if f35 > 0.0 && f > 0.0 {
            let diag = 43.266615305567875 * f / f35;
            let w = diag / (1.0 + aspect * aspect).sqrt();
            return Some((w, w * aspect, "EXIF 35 mm-equivalent focal length".into()));
        }
    }
    None
}
