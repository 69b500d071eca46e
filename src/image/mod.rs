//! The [`Image`] type every stage passes along, and HDR image I/O:
//! OpenEXR (via `exr`), Radiance `.hdr` (via `image`), TIFF/PNG/JPEG (via `image`).
//!
//! Pixels are linear RGB f32 in an `ndarray::Array3` of shape (height, width, 3),
//! row 0 at the top; single-channel (Y) files are expanded to R = G = B = Y, which keeps
//! luminance unchanged because every colourspace's weights sum to 1.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ndarray::Array3;

use crate::photometry::Colourspace;

/// A linear RGB image that knows its colourspace and carries string metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Pixels, shape (height, width, 3), linear, row 0 at the top.
    pub pixels: Array3<f32>,
    /// Colourspace of the linear RGB values.
    pub colourspace: Colourspace,
    /// Metadata read from the file or to be written with it (EXR string attributes).
    pub attributes: BTreeMap<String, String>,
}

impl Image {
    /// Wraps pixels of shape (height, width, 3) with a colourspace and no attributes.
    pub fn new(pixels: Array3<f32>, colourspace: Colourspace) -> Self {
        assert_eq!(pixels.dim().2, 3, "Image pixels must have 3 channels");
        Self {
            pixels,
            colourspace,
            attributes: BTreeMap::new(),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.pixels.dim().1
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.pixels.dim().0
    }
}

/// Errors reading or writing images; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file's format is not one luxcheck reads.
    #[error("{path}: unsupported image format: {reason}")]
    UnsupportedFormat { path: PathBuf, reason: String },
    /// An EXR compression the decoder cannot read (e.g. DWAA/DWAB).
    #[error("{path}: EXR compression {compression} is not supported; re-save the file with ZIP, PIZ, RLE or no compression")]
    UnsupportedCompression { path: PathBuf, compression: String },
    /// The file is damaged or not what its name says.
    #[error("{path}: cannot decode: {message}")]
    Decode { path: PathBuf, message: String },
    /// A pixel is NaN or infinite.
    #[error("{path}: {count} non-finite pixel value(s); first at row {row}, column {column}, channel {channel}: {value}")]
    NonFinite {
        path: PathBuf,
        count: usize,
        row: usize,
        column: usize,
        channel: usize,
        value: f32,
    },
}

/// Sample type written to EXR files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrSample {
    /// 32-bit float (exact for luxcheck's f32 pixels).
    #[default]
    Float,
    /// 16-bit half float (OpenEXR `half`), rounded to nearest.
    Half,
}

/// Reads an image by its content (magic bytes), not its name: OpenEXR, Radiance RGBE,
/// TIFF, PNG or JPEG. HDR formats are returned as stored (linear); 8/16-bit formats are
/// returned as stored values scaled to [0, 1] *without* linearisation (the raw module
/// linearises LDR frames). Non-finite pixels are an error naming the first one.
pub fn read_image(path: &Path) -> Result<Image, ImageError> {
    Err(ImageError::UnsupportedFormat {
        path: path.to_path_buf(),
        reason: "image reading is not implemented yet".into(),
    })
}

/// Writes `image` as an OpenEXR file (ZIP compression), atomically, with
/// `image.attributes` as string attributes and the colourspace recorded as `luxcheck:colourspace`.
pub fn write_exr(path: &Path, image: &Image, sample: ExrSample) -> Result<(), ImageError> {
    let _ = (image, sample);
    Err(ImageError::UnsupportedFormat {
        path: path.to_path_buf(),
        reason: "EXR writing is not implemented yet".into(),
    })
}
