//! LDR and linear frames for bracket merging: pixels of JPEG/PNG/TIFF files decoded with
//! the `image` crate and kept in their stored integer type (no float copy of the frame),
//! (exposure comes from [`crate::raw::exif::read_exif_exposure`]).
//! Linearisation (sRGB curve, gamma, hdrgen `.rsp`) is applied per value by
//! [`crate::merge::Response`] while merging.

use std::path::{Path, PathBuf};

/// Errors reading an LDR frame or its exposure; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum LdrError {
    /// The file could not be opened.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The pixels could not be decoded.
    #[error("{path}: cannot decode image: {message}")]
    Decode { path: PathBuf, message: String },
}

/// Pixel values as stored in the file, interleaved RGB, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub enum StoredPixels {
    /// 8-bit code values (value / 255 is the encoded signal).
    U8(Vec<u8>),
    /// 16-bit code values (value / 65535).
    U16(Vec<u16>),
    /// Float values as stored (linear frames: 1.0 = white level).
    F32(Vec<f32>),
}

impl StoredPixels {
    /// Number of samples (width × height × 3).
    pub fn len(&self) -> usize {
        match self {
            StoredPixels::U8(v) => v.len(),
            StoredPixels::U16(v) => v.len(),
            StoredPixels::F32(v) => v.len(),
        }
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The largest code value of the storage type (255, 65535), or `None` for floats.
    pub fn max_code(&self) -> Option<u32> {
        match self {
            StoredPixels::U8(_) => Some(255),
            StoredPixels::U16(_) => Some(65535),
            StoredPixels::F32(_) => None,
        }
    }

    /// Encoded value of sample `i` in [0, 1] for integer storage (code / max), as stored for floats.
    #[inline]
    pub fn value(&self, i: usize) -> f64 {
        match self {
            StoredPixels::U8(v) => v[i] as f64 / 255.0,
            StoredPixels::U16(v) => v[i] as f64 / 65535.0,
            StoredPixels::F32(v) => v[i] as f64,
        }
    }
}

/// A decoded frame: its size and stored pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredFrame {
    /// Path the frame was read from.
    pub path: PathBuf,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Interleaved RGB samples.
    pub pixels: StoredPixels,
    /// Per pixel (row-major): saturated at the sensor, e.g. any CFA site at or above the raw
    /// white level (from [`crate::raw::develop`]); `None` when the file carries no such mask.
    pub saturated: Option<Vec<bool>>,
}

/// Decodes a JPEG, PNG or TIFF frame (by content) into its stored integer type:
/// 8-bit files stay `u8`, 16-bit files `u16`, float TIFFs `f32`; grey is expanded to RGB
/// and alpha dropped. The JPEG decoder is the `image` crate's (zune-jpeg).
pub fn read_stored_frame(path: &Path) -> Result<StoredFrame, LdrError> {
    let reader = image::ImageReader::open(path)
        .map_err(|source| LdrError::Io { path: path.to_path_buf(), source })?
        .with_guessed_format()
        .map_err(|source| LdrError::Io { path: path.to_path_buf(), source })?;
    let mut reader = reader;
    reader.no_limits();
    let img = crate::image::contain_decoder_panics(|| reader.decode())
        .map_err(|panic| LdrError::Decode { path: path.to_path_buf(), message: format!("decoder crashed: {panic}") })?
        .map_err(|e| LdrError::Decode { path: path.to_path_buf(), message: e.to_string() })?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    use image::DynamicImage as D;
    let pixels = match img {
        D::ImageRgb8(b) => StoredPixels::U8(b.into_raw()),
        D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgba8(_) => StoredPixels::U8(img.to_rgb8().into_raw()),
        D::ImageRgb16(b) => StoredPixels::U16(b.into_raw()),
        D::ImageLuma16(_) | D::ImageLumaA16(_) | D::ImageRgba16(_) => StoredPixels::U16(img.to_rgb16().into_raw()),
        D::ImageRgb32F(b) => StoredPixels::F32(b.into_raw()),
        other => StoredPixels::F32(other.to_rgb32f().into_raw()),
    };
    Ok(StoredFrame { path: path.to_path_buf(), width, height, pixels, saturated: None })
}

impl StoredFrame {
    /// The `width × height` window whose top-left pixel is `(x0, y0)`, or `None` if it does not
    /// fit (e.g. to merge only a fisheye circle's bounding square).
    pub fn crop(&self, x0: usize, y0: usize, width: usize, height: usize) -> Option<StoredFrame> {
        if x0 + width > self.width || y0 + height > self.height {
            return None;
        }
        fn window<T: Copy>(v: &[T], stride: usize, x0: usize, y0: usize, w: usize, h: usize) -> Vec<T> {
            let mut out = Vec::with_capacity(w * h * 3);
            for y in y0..y0 + h {
                out.extend_from_slice(&v[3 * (y * stride + x0)..3 * (y * stride + x0 + w)]);
            }
            out
        }
        let pixels = match &self.pixels {
            StoredPixels::U8(v) => StoredPixels::U8(window(v, self.width, x0, y0, width, height)),
            StoredPixels::U16(v) => StoredPixels::U16(window(v, self.width, x0, y0, width, height)),
            StoredPixels::F32(v) => StoredPixels::F32(window(v, self.width, x0, y0, width, height)),
        };
        let saturated = self.saturated.as_ref().map(|m| {
            (y0..y0 + height).flat_map(|y| m[y * self.width + x0..y * self.width + x0 + width].iter().copied()).collect()
        });
        Some(StoredFrame { path: self.path.clone(), width, height, pixels, saturated })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_takes_the_window() {
        let f = StoredFrame {
            path: PathBuf::from("x"),
            width: 3,
            height: 2,
            pixels: StoredPixels::U8((0..18).collect()),
            saturated: Some(vec![false, false, false, false, true, false]),
        };
        let c = f.crop(1, 1, 2, 1).unwrap();
        assert_eq!(c.pixels, StoredPixels::U8(vec![12, 13, 14, 15, 16, 17]));
        assert_eq!(c.saturated, Some(vec![true, false]));
        assert!(f.crop(2, 0, 2, 1).is_none());
    }
}
