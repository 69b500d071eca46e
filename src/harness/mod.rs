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
