//! Pure photometric maths: no I/O, f64 throughout.
//!
//! * [`exposure`] — ISO 12232:2019 digital-still-camera exposure model, EV100,
//!   Lagarde & de Rousiers 2014 exposure scale, reflected/incident meter equations.
//! * [`colourspace`] — RGB colourspaces by name, normalised primary matrices and
//!   luminance weights (SMPTE RP 177-1993).
//! * [`hemisphere`] — upper-hemisphere illuminance of equirectangular panoramas
//!   (`lagarde2016`, `exact`) and absolute luminance calibration (Lagarde 2016).

pub mod colourspace;
pub mod exposure;
pub mod hemisphere;

pub use colourspace::Colourspace;
pub use exposure::{CameraExposure, LensParameters};
pub use hemisphere::IlluminanceMethod;

/// Errors from the photometric maths: each names the quantity and what was expected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PhotometryError {
    /// A scalar parameter outside its domain (e.g. a non-positive f-number).
    #[error("{name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The image is not a 2:1 equirectangular panorama but the method needs one.
    #[error(
        "method `{method}` needs an equirectangular panorama with width = 2 × height; got {width}×{height}"
    )]
    NotEquirectangular {
        method: &'static str,
        width: usize,
        height: usize,
    },
    /// The image does not have three channels.
    #[error("expected an RGB image with 3 channels, got {channels}")]
    NotRgb { channels: usize },
    /// The integrated illuminance is zero, negative or not finite, so it cannot be calibrated.
    #[error(
        "upper-hemisphere illuminance is {value} lx (method `{method}`): expected a positive finite value; \
         the image is black (or negative) above the horizon, or too small for the method"
    )]
    DegenerateIlluminance { method: &'static str, value: f64 },
    /// A pixel is NaN or infinite.
    #[error("pixel (row {row}, column {column}, channel {channel}) is {value}: expected a finite value")]
    NonFinitePixel {
        row: usize,
        column: usize,
        channel: usize,
        value: f32,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<f64, PhotometryError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PhotometryError::InvalidParameter {
            name,
            value,
            expected: "a positive finite number",
        })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn require_non_negative(name: &'static str, value: f64) -> Result<f64, PhotometryError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(PhotometryError::InvalidParameter {
            name,
            value,
            expected: "a finite number ≥ 0",
        })
    }
}
