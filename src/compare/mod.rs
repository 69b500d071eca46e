//! Comparing a predicted frame with the real raw frame, in the same view and the same units
//! (ISO 12232 saturation-based-speed exposure: 1.0 = sensor saturation).
//!
//! * [`metrics`] — clipped-luminance ratio, per-pixel log2 error statistics (quantiles are
//!   R type 8, the median-unbiased estimator, as `statrs` computes them), a seeded tile-block
//!   bootstrap 95 % CI of the ratio, saturated fractions, and the accuracy [`Tier`].
//! * [`flags`] — QA flags, each with the evidence that raised it.
//! * [`unclipped`] — the scale over pixels unsaturated in both frames, and the verdict rule:
//!   the tier is the worse of the clipped ratio's and the unclipped scale's (`inconclusive`
//!   when nothing is unsaturated), so saturation cannot hide an error.

pub mod flags;
pub mod metrics;
pub mod unclipped;

pub use flags::{Flag, FlagKind};
pub use metrics::{compare_frames, CompareOptions, Metrics, RatioBound, Tier};
pub use unclipped::{assess, unclipped_scale, Assessment, UnclippedEvidence, UnclippedScale};

/// Why two frames could not be compared.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum CompareError {
    /// The predicted and raw frames differ in size.
    #[error("predicted frame is {pred:?} but the raw frame is {raw:?} (height, width)")]
    ShapeMismatch { pred: (usize, usize), raw: (usize, usize) },
    /// No pixel is valid in both frames.
    #[error("no pixel is valid in both frames: the view does not see the panorama")]
    NoValidPixels,
    /// The raw frame is black where it is compared.
    #[error("the raw frame is black over the compared pixels (Σ raw = 0)")]
    BlackRaw,
}
