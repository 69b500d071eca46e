//! luxcheck: checks whether HDR captures are photometrically honest.
//!
//! Data flows one way, one module per stage:
//! [`manifest`] → load ([`image`], [`raw`], [`merge`]) → calibrate and expose
//! ([`photometry`]) → view ([`geometry`]) → [`compare`] → [`report`].
//! [`synth`] makes ground-truth captures and the speed-vs-accuracy sweeps (`synth::sweep`);
//! [`cli`] is the command-line front end the binary calls.

pub mod cli;
pub mod compare;
pub mod explain;
pub mod geometry;
pub mod harness;
pub mod image;
pub mod journal;
pub mod manifest;
pub mod merge;
pub mod numeric;
pub mod photometry;
pub mod raw;
pub mod report;
pub mod synth;
pub mod util;

pub use image::Image;
pub use photometry::{CameraExposure, Colourspace, IlluminanceMethod, LensParameters};
