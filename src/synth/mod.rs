//! Synthetic ground truth: analytic skies with exactly known illuminance, a simulated raw
//! camera with injectable faults, complete capture folders, and stability sweeps.
//!
//! * [`scenes`] — uniform, gradient, sun-disc and CIE (ISO 15469) skies as equirectangular
//!   panoramas in cd/m², each with its exact upper-hemisphere illuminance.
//! * [`camera`] — ISO 12232:2019 exposure onto an RGGB sensor (shot/read noise, clipping,
//!   vignetting, flare, ND flat-field, lens transmission, global bias), seeded and reproducible.
//! * [`capture`] — `luxcheck synth`: writes `scene.exr`, `frames/*.dng`, `capture.toml`,
//!   `truth.json` ([`capture::write_capture`]).
//! * [`sweep`] — `luxcheck sweep`: error of each illuminance method against the exact value
//!   vs panorama size, sun size/elevation, noise and clipping; speed vs accuracy.
//! * [`quadrature`] — Gauss–Legendre rules used for the exact values.

pub mod camera;
pub mod capture;
pub mod quadrature;
pub mod scenes;
pub mod sweep;


pub use camera::{simulate_frame, Faults, NdFilter, Sensor, SimulatedFrame};
pub use capture::{write_capture, CaptureTruth, FrameSpec, SceneSource, SynthSpec};

pub use scenes::{CieSky, ExactIlluminance, Scene, SunDisc};

/// Errors from the synthetic-data stage; each names the parameter or file.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A parameter outside its domain.
    #[error("{name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        name: String,
        value: f64,
        expected: &'static str,
    },
    /// An invalid camera description.
    #[error(transparent)]
    Geometry(#[from] crate::geometry::GeometryError),
    /// An invalid exposure.
    #[error(transparent)]
    Photometry(#[from] crate::photometry::PhotometryError),
    /// Reading or writing an image failed.
    #[error(transparent)]
    Image(#[from] crate::image::ImageError),
    /// Writing a raw frame failed.
    #[error("{0}")]
    Raw(String),
    /// Any other file error, naming the file.
    #[error("{path}: {message}")]
    File { path: std::path::PathBuf, message: String },
}

impl SynthError {
    /// An [`SynthError::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, value: f64, expected: &'static str) -> Self {
        Self::InvalidParameter {
            name: name.into(),
            value,
            expected,
        }
    }
}
