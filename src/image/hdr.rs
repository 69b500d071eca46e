//! Radiance RGBE (`.hdr`, `.pic`) reading through the `image` crate (RLE and flat
//! scanlines). Each pixel decodes as `m · 2^(e − 136)` (no half-step offset), which is
//! exact in f32 and matches what colour-science/imageio read.

use std::io::BufReader;
use std::path::Path;

use image::codecs::hdr::HdrDecoder;
use image::ImageDecoder;
use ndarray::Array3;

use super::{check_decoded_size, contain_decoder_panics, Image, ImageError, ImageFormat};
use crate::photometry::Colourspace;

/// Reads a Radiance RGBE file as linear RGB (values as stored; a header `EXPOSURE=` is
/// recorded in the attributes, not applied).
pub fn read_radiance(path: &Path) -> Result<Image, ImageError> {
    let file = std::fs::File::open(path).map_err(|source| ImageError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let decode_error = |message: String| ImageError::Decode {
        path: path.to_path_buf(),
        message: format!("invalid or truncated Radiance .hdr file: {message}"),
    };
    let file_len = file.metadata().map(|m| m.len()).unwrap_or(0);
    let decoded = contain_decoder_panics(|| -> Result<_, ImageError> {
        let image_error = |e: image::ImageError| decode_error(e.to_string());
        let decoder = HdrDecoder::new(BufReader::new(file)).map_err(image_error)?;
        let meta = decoder.metadata();
        let (width, height) = decoder.dimensions();
        // RGBE run-length encoding packs at most 127 equal bytes into 2, so a 4-byte RGBE
        // pixel (12 bytes decoded) compresses at most ~190:1.
        let decoded = width as u128 * height as u128 * 12;
        check_decoded_size(
            path,
            ImageFormat::Radiance,
            (width as usize, height as usize),
            decoded,
            file_len,
            256,
        )?;
        let mut bytes = super::try_buffer(path, decoder.total_bytes() as usize, 0u8, &format!("its {width}×{height} RGB pixels"))?;
        decoder.read_image(&mut bytes).map_err(image_error)?;
        Ok((meta, width as usize, height as usize, bytes))
    })
    .map_err(decode_error)??;
    let (meta, width, height, bytes) = decoded;
    if width == 0 || height == 0 {
        return Err(decode_error(format!("the image is empty ({width}×{height})")));
    }
    let mut values = super::try_buffer(path, bytes.len() / 4, 0f32, &format!("its {width}×{height} RGB pixels"))?;
    values.iter_mut().zip(bytes.chunks_exact(4)).for_each(|(v, b)| *v = f32::from_ne_bytes([b[0], b[1], b[2], b[3]]));
    drop(bytes);
    let pixels = Array3::from_shape_vec((height, width, 3), values).map_err(|e| decode_error(e.to_string()))?;
    let mut image = Image::new(pixels, Colourspace::Srgb);
    if meta.exposure.is_some_and(|e| e != 1.0) {
        image
            .attributes
            .insert("radiance:EXPOSURE".into(), format!("{}", meta.exposure.unwrap_or(1.0)));
    }
    for (key, value) in meta.custom_attributes.into_iter().filter(|(k, _)| k != "FORMAT") {
        image.attributes.insert(format!("radiance:{key}"), value);
    }
    Ok(image)
}
