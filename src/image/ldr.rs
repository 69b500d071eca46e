//! 8/16-bit (and float) TIFF, PNG and JPEG reading through the `image` crate.
//! Integer values are scaled to [0, 1] (v / 255 or v / 65535) and *not* linearised:
//! the raw module owns camera response and transfer functions.

use std::io::BufReader;
use std::path::Path;

use image::{DynamicImage, ImageReader};
use ndarray::Array3;

use super::{contain_decoder_panics, Image, ImageError, ImageFormat};
use crate::photometry::Colourspace;

/// Reads a TIFF, PNG or JPEG file as RGB f32 (grey expanded to R = G = B, alpha dropped).
pub fn read_ldr(path: &Path, format: ImageFormat) -> Result<Image, ImageError> {
    let file = std::fs::File::open(path).map_err(|source| ImageError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let image_format = match format {
        ImageFormat::Tiff => image::ImageFormat::Tiff,
        ImageFormat::Png => image::ImageFormat::Png,
        ImageFormat::Jpeg => image::ImageFormat::Jpeg,
        other => unreachable!("read_ldr called for {other:?}"),
    };
    let decode_error = |message: String| ImageError::Decode {
        path: path.to_path_buf(),
        message: format!("invalid or truncated {} file: {message}", format.name()),
    };
    let decoded = contain_decoder_panics(|| {
        let mut reader = ImageReader::with_format(BufReader::new(file), image_format);
        reader.no_limits();
        reader.decode()
    })
    .map_err(decode_error)?
    .map_err(|e| match e {
        image::ImageError::Unsupported(u) => ImageError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: u.to_string(),
        },
        other => decode_error(other.to_string()),
    })?;
    let rgb = match decoded {
        DynamicImage::ImageRgb32F(buf) => buf,
        other => other.to_rgb32f(),
    };
    let (width, height) = (rgb.width() as usize, rgb.height() as usize);
    let pixels = Array3::from_shape_vec((height, width, 3), rgb.into_raw()).map_err(|e| decode_error(e.to_string()))?;
    Ok(Image::new(pixels, Colourspace::Srgb))
}
