//! Where a checked frame's images go. The harness computes; whoever wants pictures of the
//! result (the report's plots) implements [`FrameSink`] — as ripgrep's searcher hands its
//! matches to a `Sink` and never prints.

use ndarray::Array2;

use crate::explain::Explanation;
use crate::photometry::IlluminanceMethod;

/// The images of one frame checked with its first calibration method.
#[derive(Debug, Clone, Copy)]
pub struct FrameImages<'a> {
    /// The capture's id.
    pub capture_id: &'a str,
    /// The frame's index in the capture.
    pub frame: usize,
    /// The calibration method of these images.
    pub method: IlluminanceMethod,
    /// Predicted luminance, saturation units.
    pub predicted: &'a Array2<f64>,
    /// The frame's luminance, saturation units.
    pub raw: &'a Array2<f64>,
    /// Pixels compared.
    pub valid: &'a Array2<bool>,
    /// log2(pred/raw) per pixel (NaN where not comparable).
    pub ratio_map: &'a Array2<f64>,
    /// The explanation, when the stage ran.
    pub explanation: Option<&'a Explanation>,
    /// The log2 residual after the selected model.
    pub residual_map: Option<&'a Array2<f64>>,
}

/// Receives each checked frame's images.
pub trait FrameSink: Sync {
    /// Whether to hand over images at all (the harness skips the work when not).
    fn wants_images(&self) -> bool;
    /// Takes one frame's images; returns the files written (relative to the run folder), or
    /// an error that becomes the frame's error.
    fn frame(&self, images: &FrameImages<'_>) -> Result<Vec<String>, String>;
}

/// A sink that takes nothing (no plots).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoImages;

impl FrameSink for NoImages {
    fn wants_images(&self) -> bool {
        false
    }
    fn frame(&self, _: &FrameImages<'_>) -> Result<Vec<String>, String> {
        Ok(Vec::new())
    }
}
