//! Raw frames: rawler decode (panics contained), EXIF exposure, black/white levels, CFA,
//! demosaic, DNG writing; LDR frames (JPEG/PNG/TIFF) linearised by a curve or response.
//!
//! - [`exif`]: exposure metadata from EXIF with exact rationals (`read_exif_exposure`).
//! - [`decode`]: rawler calls with panics contained.
//! - [`metadata`]: exposure + sensor layout of a frame (`read_metadata`).
//! - [`inspect`]: the inspect report of a frame (`inspect_report`, `luxcheck inspect`).
//! - [`linearise`], [`demosaic`]: the pure maths of development.
//! - [`linear_raw`]: LinearRaw (3 samples per pixel) DNG development.
//! - [`develop`]: raw file → linear RGB [`crate::image::Image`] + saturation mask (`develop`).
//! - [`dng`]: DNG writer for simulated sensors (`write_dng`).
//! - [`makernote`]: exposure outside the Exif tags (Nikon maker note ISO, Canon CIFF records).
//! - [`white_level`]: clipping plateaus below the file's white level, `white_level = N | auto`.
//! - [`ldr`]: LDR frame linearisation (sRGB curve, gamma, hdrgen `.rsp`).

use std::path::{Path, PathBuf};

pub mod decode;
pub mod demosaic;
pub mod develop;
pub mod dng;
pub mod exif;
pub mod inspect;
pub mod ldr;
pub mod linear_raw;
pub mod linearise;
pub mod makernote;
pub mod metadata;
pub mod white_level;

pub use develop::{develop, Demosaic, DevelopOptions, DevelopedFrame};
pub use dng::{write_dng, CfaPattern, DngFrame};
pub use exif::{read_exif_exposure, ExifExposure, Rational};
pub use metadata::{read_metadata, RawMetadata};
pub use white_level::{WhiteLevelChoice, WhiteLevelUsed};

/// Errors reading, decoding or writing raw frames; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RawError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read the file")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The path is a directory, not a file.
    #[error("{path}: is a directory, expected a raw or image file")]
    IsDirectory { path: PathBuf },
    /// The file is empty.
    #[error("{path}: file is empty (0 bytes), expected a raw or image file")]
    Empty { path: PathBuf },
    /// No EXIF could be read from the file.
    #[error("{path}: no EXIF metadata: {reason}")]
    NoExif { path: PathBuf, reason: String },
    /// The file is not a raw format the decoder knows.
    #[error("{path}: unsupported raw format: {reason}")]
    UnsupportedFormat { path: PathBuf, reason: String },
    /// The decoder reported an error (damaged or truncated file).
    #[error("{path}: cannot decode raw data: {message}")]
    Decode { path: PathBuf, message: String },
    /// The decoder panicked (malformed file); the panic was contained.
    #[error("{path}: raw decoder crashed on this file (malformed or truncated?): {message}")]
    DecoderPanic { path: PathBuf, message: String },
    /// The file holds metadata but no usable pixel data.
    #[error("{path}: pixels could not be decoded: {reason}")]
    NoPixels { path: PathBuf, reason: String },
    /// A value in the file (or given to the writer) is unusable.
    #[error("{path}: field {field}: {message}")]
    InvalidField {
        path: PathBuf,
        field: String,
        message: String,
    },
    /// Writing an output file failed.
    #[error("{path}: cannot write the file")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Checks that `path` is a readable, non-empty file (not a directory); returns its length.
pub(crate) fn check_readable_file(path: &Path) -> Result<u64, RawError> {
    let meta = std::fs::metadata(path).map_err(|source| RawError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if meta.is_dir() {
        return Err(RawError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    if meta.len() == 0 {
        return Err(RawError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(meta.len())
}

/// Reads a whole file, with clear errors for a missing file, a directory or an empty file.
pub(crate) fn read_file_bytes(path: &Path) -> Result<Vec<u8>, RawError> {
    check_readable_file(path)?;
    std::fs::read(path).map_err(|source| RawError::Io {
        path: path.to_path_buf(),
        source,
    })
}
