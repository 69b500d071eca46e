//! luxcheck: checks whether HDR captures are photometrically honest.
//!
//! Data flows one way, one module per stage, and no module imports a later one:
//! [`manifest`] → load ([`image`], [`raw`], [`merge`]) → calibrate and expose
//! ([`photometry`]) → view ([`geometry`]) → [`compare`] → [`explain`] → [`results`] →
//! [`report`].
//!
//! [`harness`] runs those stages for one capture (inputs → prediction → comparison →
//! explanation → assessment → a result row per frame and method); [`run`] is the batch (plan,
//! execute in parallel with a [`journal`], finish into the report); [`cli`] is the command-line
//! front end the binary calls, and parses arguments and formats outcomes only.
//! [`synth`] makes ground-truth captures and the speed-vs-accuracy sweeps (`synth::sweep`);
//! [`util`] holds atomic file output.

pub mod cli;
pub mod compare;
pub mod explain;
pub mod geometry;
pub mod harness;
pub mod image;
pub mod journal;
pub mod lens;
pub mod manifest;
pub mod merge;
pub mod numeric;
pub mod photometry;
pub mod raw;
pub mod report;
pub mod results;
pub mod run;
pub mod synth;
pub mod util;

pub use image::Image;
pub use photometry::{CameraExposure, Colourspace, IlluminanceMethod, LensParameters};
