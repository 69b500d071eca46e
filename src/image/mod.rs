//! The [`Image`] type every stage passes along, and HDR image I/O:
//! OpenEXR (via `exr`, [`exr`](self::exr)), Radiance `.hdr` (via `image`, [`hdr`]),
//! TIFF/PNG/JPEG (via `image`, [`ldr`]).
//!
//! Pixels are linear RGB f32 in an `ndarray::Array3` of shape (height, width, 3),
//! row 0 at the top; single-channel (Y) files are expanded to R = G = B = Y, which keeps
//! luminance unchanged because every colourspace's weights sum to 1.
//!
//! Formats are recognised by their magic bytes, never by the file name ([`sniff`], which
//! also tells camera raws in TIFF containers apart). Every error names the file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ndarray::Array3;

use crate::photometry::Colourspace;

pub mod exr;
pub mod exr_write;
pub mod hdr;
pub mod ldr;
pub mod sniff;

pub use exr_write::ExrCompression;
pub use sniff::{sniff_bytes, sniff_file, FileFormat};

/// Attribute holding the colourspace name (colour-science spelling) in files luxcheck writes.
pub const COLOURSPACE_ATTRIBUTE: &str = "luxcheck:colourspace";
/// Attribute set by [`read_image`]: the container format that was decoded
/// (`OpenEXR`, `Radiance RGBE`, `TIFF`, `PNG`, `JPEG`).
pub const FORMAT_ATTRIBUTE: &str = "luxcheck:source_format";
/// Attribute set by [`read_image`] for EXR files: which layer and channels were read.
pub const CHANNELS_ATTRIBUTE: &str = "luxcheck:source_channels";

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
    /// An EXR compression the decoder cannot read (e.g. HTJ2K).
    #[error(
        "{path}: EXR compression {compression} is not supported; re-save the file with ZIP, PIZ, RLE or no compression"
    )]
    UnsupportedCompression { path: PathBuf, compression: String },
    /// The file is damaged or not what its name says.
    #[error("{path}: cannot decode: {message}")]
    Decode { path: PathBuf, message: String },
    /// A pixel is NaN or infinite.
    #[error(
        "{path}: {count} non-finite pixel value(s); first at row {row}, column {column}, channel {channel}: {value}"
    )]
    NonFinite {
        path: PathBuf,
        count: usize,
        row: usize,
        column: usize,
        channel: usize,
        value: f32,
    },
    /// Pixels cannot be stored as requested (e.g. beyond the range of half floats).
    #[error("{path}: cannot write: {message}")]
    Unrepresentable { path: PathBuf, message: String },
}

/// Sample type written to EXR files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrSample {
    /// 32-bit float (exact for luxcheck's f32 pixels).
    #[default]
    Float,
    /// 16-bit half float (OpenEXR `half`), rounded to nearest even.
    Half,
}

/// Container formats [`read_image`] recognises by their first bytes (the image part of
/// [`sniff`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// OpenEXR (`76 2f 31 01`).
    OpenExr,
    /// Radiance RGBE (`#?RADIANCE`, `#?RGBE`, or any `#?` program line).
    Radiance,
    /// TIFF (`II*\0` or `MM\0*`).
    Tiff,
    /// PNG (`\x89PNG`).
    Png,
    /// JPEG (`FF D8 FF`).
    Jpeg,
}

impl ImageFormat {
    /// The format of a file starting with `magic`, if it is one luxcheck reads.
    pub fn from_magic(magic: &[u8]) -> Option<Self> {
        Some(match magic {
            [0x76, 0x2f, 0x31, 0x01, ..] => Self::OpenExr,
            [b'#', b'?', ..] => Self::Radiance,
            [b'I', b'I', 0x2a, 0x00, ..] | [b'M', b'M', 0x00, 0x2a, ..] => Self::Tiff,
            [0x89, b'P', b'N', b'G', ..] => Self::Png,
            [0xff, 0xd8, 0xff, ..] => Self::Jpeg,
            _ => return None,
        })
    }

    /// Name recorded in [`FORMAT_ATTRIBUTE`].
    pub fn name(self) -> &'static str {
        match self {
            Self::OpenExr => "OpenEXR",
            Self::Radiance => "Radiance RGBE",
            Self::Tiff => "TIFF",
            Self::Png => "PNG",
            Self::Jpeg => "JPEG",
        }
    }
}

/// A buffer of `n` copies of `fill` for the pixels of `path` (`what`: e.g. "its 8192×4096 RGB
/// pixels"), allocated with `Vec::try_reserve_exact` so that a failed allocation is an error
/// naming the file and the size (that capture's error) instead of the process abort of an
/// infallible allocation (`handle_alloc_error`).
pub(crate) fn try_buffer<T: Clone>(path: &Path, n: usize, fill: T, what: &str) -> Result<Vec<T>, ImageError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| ImageError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::OutOfMemory,
            format!("out of memory: cannot allocate {} MiB for {what} (free memory, or give the run a larger memory limit)", (n as u128 * std::mem::size_of::<T>() as u128) >> 20),
        ),
    })?;
    v.resize(n, fill);
    Ok(v)
}

/// Reads an image by its content (magic bytes), not its name: OpenEXR, Radiance RGBE,
/// TIFF, PNG or JPEG. HDR formats are returned as stored (linear); 8/16-bit formats are
/// returned as stored values scaled to [0, 1] *without* linearisation (the raw module
/// linearises LDR frames). Non-finite pixels are an error naming the first one.
///
/// The colourspace is taken from the `luxcheck:colourspace` attribute, else from an EXR
/// `chromaticities` attribute that matches a known colourspace, else sRGB; callers
/// override it when the user says otherwise. [`FORMAT_ATTRIBUTE`] (and for EXR
/// [`CHANNELS_ATTRIBUTE`]) record what was decoded.
pub fn read_image(path: &Path) -> Result<Image, ImageError> {
    let io_error = |source| ImageError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut magic = [0u8; 16];
    let Some(len) = read_magic(path, &mut magic)? else {
        return Err(io_error(std::io::Error::other(
            "is a directory, expected an image file",
        )));
    };
    let decode_error = |message: String| ImageError::Decode {
        path: path.to_path_buf(),
        message,
    };
    if len == 0 {
        return Err(decode_error("the file is empty".into()));
    }
    let format = ImageFormat::from_magic(&magic[..len]).ok_or_else(|| {
        decode_error(format!(
            "not an OpenEXR, Radiance .hdr, TIFF, PNG or JPEG file (it starts with bytes {})",
            magic[..len.min(8)]
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect::<Vec<_>>()
                .join(" ")
        ))
    })?;
    let mut image = match format {
        ImageFormat::OpenExr => exr::read_exr(path)?,
        ImageFormat::Radiance => hdr::read_radiance(path)?,
        ImageFormat::Tiff | ImageFormat::Png | ImageFormat::Jpeg => ldr::read_ldr(path, format)?,
    };
    image.attributes.insert(FORMAT_ATTRIBUTE.into(), format.name().into());
    if let Some(cs) = image.attributes.get(COLOURSPACE_ATTRIBUTE) {
        image.colourspace = cs
            .parse()
            .map_err(|e| decode_error(format!("attribute `{COLOURSPACE_ATTRIBUTE}`: {e}")))?;
    }
    check_finite(path, &image.pixels)?;
    Ok(image)
}

/// Opens `path` for row streaming ([`exr::ExrRows`]) when it is an OpenEXR file (by its
/// magic bytes) whose chosen layer is stored as scanlines; `Ok(None)` for every other format
/// or layout, which [`read_image`] reads whole. Errors name the file.
pub fn open_row_stream(path: &Path) -> Result<Option<exr::ExrRows>, ImageError> {
    let mut magic = [0u8; 4];
    let Some(len) = read_magic(path, &mut magic)? else {
        return Ok(None);
    };
    if ImageFormat::from_magic(&magic[..len]) != Some(ImageFormat::OpenExr) {
        return Ok(None);
    }
    exr::ExrRows::open(path)
}

/// Writes `image` as an OpenEXR file (RGB, ZIP compression, OpenEXR's default), atomically;
/// see [`write_exr_compressed`].
pub fn write_exr(path: &Path, image: &Image, sample: ExrSample) -> Result<(), ImageError> {
    write_exr_compressed(path, image, sample, ExrCompression::Zip)
}

/// Writes `image` as an OpenEXR file (RGB scanlines, `compression`), atomically, with
/// `image.attributes` as string attributes, the colourspace recorded as
/// `luxcheck:colourspace` and as the standard `chromaticities` attribute.
///
/// [`ExrSample::Half`] fails (writing nothing) when a finite value lies beyond the
/// half-float range (|v| > 65504) rather than storing infinity. Non-finite pixels are
/// refused too.
pub fn write_exr_compressed(
    path: &Path,
    image: &Image,
    sample: ExrSample,
    compression: ExrCompression,
) -> Result<(), ImageError> {
    check_finite(path, &image.pixels)?;
    exr_write::write_exr(path, image, sample, compression)
}

/// Refuses to decode an image whose header promises far more pixel data than a file of
/// `file_len` bytes can hold (`decoded`: the bytes decoding would allocate) (a damaged or hostile header would otherwise make the decoder
/// allocate terabytes). `max_ratio` is the format's largest plausible compression ratio;
/// 256 MiB are always allowed.
pub(crate) fn check_decoded_size(
    path: &Path,
    format: ImageFormat,
    (width, height): (usize, usize),
    decoded: u128,
    file_len: u64,
    max_ratio: u64,
) -> Result<(), ImageError> {
    let allowed = ((file_len as u128) * (max_ratio as u128)).max(256 << 20);
    if decoded > allowed {
        return Err(ImageError::Decode {
            path: path.to_path_buf(),
            message: format!(
                "the {} header announces {width}×{height} pixels, which a {file_len}-byte file cannot hold \
                 (damaged header or truncated file)",
                format.name()
            ),
        });
    }
    Ok(())
}

/// Fills `magic` with the first bytes of `path` (fewer for a shorter file) and returns how
/// many were read; `Ok(None)` when `path` is a directory. Errors name the file.
fn read_magic(path: &Path, magic: &mut [u8]) -> Result<Option<usize>, ImageError> {
    let io_error = |source| ImageError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io_error)?;
    if file.metadata().map_err(io_error)?.is_dir() {
        return Ok(None);
    }
    sniff::read_up_to(&mut file, magic).map(Some).map_err(io_error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoder_panics_become_errors() {
        let r: Result<(), String> = contain_decoder_panics(|| panic!("Can't refill bitpump"));
        assert_eq!(r.unwrap_err(), "Can't refill bitpump");
        let r: Result<(), String> = contain_decoder_panics(|| panic!("index {} out of range", 7));
        assert_eq!(r.unwrap_err(), "index 7 out of range");
        assert_eq!(contain_decoder_panics(|| 42), Ok(42));
    }

    #[test]
    fn magic_bytes() {
        assert_eq!(
            ImageFormat::from_magic(&[0x76, 0x2f, 0x31, 0x01, 2, 0]),
            Some(ImageFormat::OpenExr)
        );
        assert_eq!(ImageFormat::from_magic(b"#?RGBE\n"), Some(ImageFormat::Radiance));
        assert_eq!(ImageFormat::from_magic(b"II*\0"), Some(ImageFormat::Tiff));
        assert_eq!(ImageFormat::from_magic(b"MM\0*"), Some(ImageFormat::Tiff));
        assert_eq!(ImageFormat::from_magic(b"\x89PNG\r\n"), Some(ImageFormat::Png));
        assert_eq!(
            ImageFormat::from_magic(&[0xff, 0xd8, 0xff, 0xe0]),
            Some(ImageFormat::Jpeg)
        );
        assert_eq!(ImageFormat::from_magic(b"GIF89a"), None);
        assert_eq!(ImageFormat::from_magic(b""), None);
    }
}

/// Fails with [`ImageError::NonFinite`] (count and first position in row-major order)
/// when any value is NaN or infinite.
pub fn check_finite(path: &Path, pixels: &Array3<f32>) -> Result<(), ImageError> {
    use rayon::prelude::*;
    let values = match pixels.as_slice() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(pixels.iter().copied().collect::<Vec<_>>()),
    };
    let count = values.par_iter().filter(|v| !v.is_finite()).count();
    if count == 0 {
        return Ok(());
    }
    let index = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
    let (_, width, channels) = pixels.dim();
    Err(ImageError::NonFinite {
        path: path.to_path_buf(),
        count,
        row: index / (width * channels),
        column: (index / channels) % width,
        channel: index % channels,
        value: values[index],
    })
}

/// Runs a decoder that may panic on malformed input (as raw and image decoders do), turning
/// a panic into `Err(message)`. While any such call runs, panic messages are not printed
/// (a process-wide hook, installed once, stays quiet while a call is in progress on any
/// thread), so users see one clear error instead of a backtrace.
pub fn contain_decoder_panics<T>(decode: impl FnOnce() -> T) -> Result<T, String> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Once;
    static QUIET: AtomicUsize = AtomicUsize::new(0);
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if QUIET.load(Ordering::SeqCst) == 0 {
                previous(info);
            }
        }));
    });
    QUIET.fetch_add(1, Ordering::SeqCst);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode));
    QUIET.fetch_sub(1, Ordering::SeqCst);
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "the decoder panicked".into())
    })
}
