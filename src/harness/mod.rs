//! The harness: one capture at a time, calibrate the HDRI to the meter reading, image it
//! through the ISO 12232 model with each frame's settings and view, compare with the frame,
//! explain the disagreement and assess it.
//!
//! [`check_capture`] loads the panorama once ([`capture`]); each frame then goes through named
//! stages with typed outputs ([`stages`]): inputs (the frame developed or loaded
//! ([`load_frame`], [`load_render`]), its settings ([`setup`]), the view rendered) → prediction
//! → comparison → explanation → assessment (flags, unclipped scale, tier) → a result row. The
//! harness computes and never writes a file: each frame's images go to a [`FrameSink`] (the
//! report's plots implement it), as ripgrep's searcher hands matches to a `Sink`.
//!
//! Captures are independent (the run checks them in parallel), and a capture that fails (bad
//! file, missing EXIF, a decoder panic) becomes failed rows with its error.

mod bracket;
mod capture;
mod frame;
mod render_frame;
mod setup;
mod sink;
mod stages;
mod timing;

pub use bracket::merge_bracket;
pub use capture::check_capture;
pub use frame::{load_frame, LoadedFrame};
pub use render_frame::{load_render, RenderInfo};
pub use sink::{FrameImages, FrameSink, NoImages};
pub use stages::RENDER_SUPERSAMPLING;

/// Thresholds of the image-based QA flags (documented in docs/reference/flags.md).
pub mod thresholds {
    /// `sun_unresolved`: this many brightest pixels …
    pub const SUN_PIXELS: usize = 64;
    /// … carrying more than this share of E_v.
    pub const SUN_SHARE: f64 = 0.2;
    /// `clipped_hdri`: at least this many pixels at a channel's maximum …
    pub const PLATEAU_PIXELS: usize = 4;
    /// … which is more than this many times the median luminance.
    pub const PLATEAU_CONTRAST: f64 = 8.0;
    /// `nd_flat_field`: centre-to-corner change of pred/raw over this …
    pub const RADIAL_CHANGE: f64 = 0.03;
    /// … with the slope this many standard errors from 0.
    pub const RADIAL_T: f64 = 8.0;
    /// `misaligned`: search shifts up to this many (downsampled) pixels …
    pub const SHIFT_MAX: i64 = 3;
    /// … and flag when the best shift lowers the residual variance by this share.
    pub const SHIFT_GAIN: f64 = 0.25;
    /// Downsampled width of the alignment search.
    pub const SHIFT_WIDTH: usize = 160;
}
