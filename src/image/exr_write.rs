//! OpenEXR writing: one RGB layer of scanlines, float or half samples, in one of OpenEXR's
//! lossless compressions ([`ExrCompression`]), written atomically.
//!
//! NONE, ZIPS and ZIP blocks are made here in parallel: the ZIP predictor is OpenEXR's and the
//! deflate is libdeflate's, the library OpenEXR itself compresses with since 3.2 (see
//! [`zip_predictor`] and `docs/validation/perf.md` for the measurement that chose it over
//! zlib-rs). RLE and PIZ blocks are made by the `exr` crate's own compressors. Every block goes
//! through the crate's block writer, which writes the header, offset table and chunks.

use std::path::Path;
use std::str::FromStr;

use ::exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock};
use ::exr::error::Error as ExrError;
use ::exr::image::{Blocks, Encoding, IntoSample, Layer, SpecificChannels};
use ::exr::math::Vec2;
use ::exr::meta::attribute::{AttributeValue, Compression, IntegerBounds, LineOrder, SampleType};
use ::exr::meta::header::{Header, ImageAttributes, LayerAttributes};
use ::exr::meta::Headers;
use ::exr::prelude::f16;
use ::exr::prelude::traits::*;
use rayon::prelude::*;

use super::exr::{chromaticities_of, is_reserved_attribute, string_to_text, STANDARD_TEXT_ATTRIBUTES};
use super::{ExrSample, Image, ImageError, COLOURSPACE_ATTRIBUTE};

/// The lossless compressions of OpenEXR that luxcheck writes, named as OpenEXR names them
/// (`Imf::Compression`, <https://openexr.com/en/latest/TechnicalIntroduction.html#data-compression>).
///
/// The lossy ones (PXR24 on float samples, B44, B44A, DWAA, DWAB) are not offered: a written
/// file holds a measurement (a calibrated HDRI, a merged radiance map), and they would change its
/// values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrCompression {
    /// `NONE`: raw samples, one scanline per block.
    None,
    /// `RLE`: run-length encoding of the byte-split, delta-coded samples, one scanline per block.
    Rle,
    /// `ZIPS`: zlib deflate after OpenEXR's predictor, one scanline per block.
    Zips,
    /// `ZIP`: as ZIPS with 16 scanlines per block; OpenEXR's default.
    #[default]
    Zip,
    /// `PIZ`: Haar wavelet and Huffman coding, 32 scanlines per block.
    Piz,
}

impl ExrCompression {
    /// Every compression luxcheck writes, in the order OpenEXR numbers them.
    pub const ALL: [ExrCompression; 5] = [Self::None, Self::Rle, Self::Zips, Self::Zip, Self::Piz];

    /// The name on the command line: OpenEXR's, lower case (`none`, `rle`, `zips`, `zip`, `piz`).
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Rle => "rle",
            Self::Zips => "zips",
            Self::Zip => "zip",
            Self::Piz => "piz",
        }
    }

    fn to_exr(self) -> Compression {
        match self {
            Self::None => Compression::Uncompressed,
            Self::Rle => Compression::RLE,
            Self::Zips => Compression::ZIP1,
            Self::Zip => Compression::ZIP16,
            Self::Piz => Compression::PIZ,
        }
    }
}

impl std::fmt::Display for ExrCompression {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Serialised as [`ExrCompression::name`], the name `--compression` takes.
impl serde::Serialize for ExrCompression {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl FromStr for ExrCompression {
    type Err = String;

    /// Parses OpenEXR's names in any case; a lossy compression's name gets its own message.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        if let Some(c) = Self::ALL.into_iter().find(|c| c.name() == lower) {
            return Ok(c);
        }
        let names: Vec<&str> = Self::ALL.iter().map(|c| c.name()).collect();
        match lower.as_str() {
            "pxr24" | "b44" | "b44a" | "dwaa" | "dwab" => Err(format!(
                "{s} is lossy and would change the written values; luxcheck writes only the lossless compressions {}",
                names.join(", ")
            )),
            _ => Err(format!("unknown EXR compression {s:?}; expected one of {}", names.join(", "))),
        }
    }
}

/// Writes one RGB layer as scanlines with `compression`, atomically; see [`super::write_exr`].
pub fn write_exr(path: &Path, image: &Image, sample: ExrSample, compression: ExrCompression) -> Result<(), ImageError> {
    let (height, width, channels) = image.pixels.dim();
    if channels != 3 || width == 0 || height == 0 {
        return Err(ImageError::Unrepresentable {
            path: path.to_path_buf(),
            message: format!("expected a non-empty RGB image, got {width}×{height}×{channels}"),
        });
    }
    if sample == ExrSample::Half {
        check_half_range(path, image)?;
    }
    let pixels = image.pixels.as_standard_layout();
    let flat = pixels.as_slice().expect("standard layout is contiguous");
    let (image_attributes, layer_attributes) = attributes_of(image, width, height);
    let encoding = Encoding {
        compression: compression.to_exr(),
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let pixels = RgbPixels { flat, width, height };

    let result = crate::util::atomic_write(path, |w| {
        let written = match (compression, sample) {
            (ExrCompression::Rle | ExrCompression::Piz, ExrSample::Float) => {
                crate_write(w, image_attributes, layer_attributes, encoding, pixels, |v| v)
            }
            (ExrCompression::Rle | ExrCompression::Piz, ExrSample::Half) => {
                crate_write(w, image_attributes, layer_attributes, encoding, pixels, f16::from_f32)
            }
            (ExrCompression::None | ExrCompression::Zips | ExrCompression::Zip, _) => {
                let headers = match sample {
                    ExrSample::Float => headers_of(image_attributes, layer_attributes, encoding, pixels, |v| v),
                    ExrSample::Half => headers_of(image_attributes, layer_attributes, encoding, pixels, f16::from_f32),
                };
                let blocks = ScanlineBlocks::of(&headers[0], pixels, compression);
                ::exr::block::write(w, headers, true, |_meta, writer| {
                    use ::exr::block::writer::ChunksWriter as _;
                    for batch in blocks.batches() {
                        let first = batch.start;
                        for (offset, chunk) in blocks.chunks(batch).into_iter().enumerate() {
                            writer.write_chunk(first + offset, chunk)?;
                        }
                    }
                    Ok(())
                })
            }
        };
        written.map_err(|e| match e {
            ExrError::Io(io) => io,
            other => std::io::Error::other(other.to_string()),
        })
    });
    result.map_err(|source| ImageError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Row-major interleaved R, G, B f32 samples of a `width` × `height` image.
#[derive(Clone, Copy)]
struct RgbPixels<'a> {
    flat: &'a [f32],
    width: usize,
    height: usize,
}

impl RgbPixels<'_> {
    fn rgb(&self, x: usize, y: usize) -> [f32; 3] {
        let i = (y * self.width + x) * 3;
        [self.flat[i], self.flat[i + 1], self.flat[i + 2]]
    }
}

/// Refuses (writing nothing) finite values beyond the half-float range, rather than storing
/// infinity.
fn check_half_range(path: &Path, image: &Image) -> Result<(), ImageError> {
    let max_half = f16::MAX.to_f32();
    let (count, largest) = image
        .pixels
        .iter()
        .filter(|v| v.abs() > max_half)
        .fold((0usize, 0f32), |(n, m), v| (n + 1, m.max(v.abs())));
    if count == 0 {
        return Ok(());
    }
    Err(ImageError::Unrepresentable {
        path: path.to_path_buf(),
        message: format!(
            "{count} value(s) exceed the half-float range ±{max_half} (largest {largest}); write float samples instead"
        ),
    })
}

/// The file's attributes: `image.attributes` as text (standard names in their typed fields),
/// the colourspace as `luxcheck:colourspace` and as `chromaticities`.
fn attributes_of(image: &Image, width: usize, height: usize) -> (ImageAttributes, LayerAttributes) {
    let mut layer_attributes = LayerAttributes::default();
    for (key, value) in &image.attributes {
        if let Some((_, field)) = STANDARD_TEXT_ATTRIBUTES.iter().find(|(name, _)| name == key) {
            *field(&mut layer_attributes) = Some(string_to_text(value));
        } else if !is_reserved_attribute(key) {
            layer_attributes
                .other
                .insert(string_to_text(key), AttributeValue::Text(string_to_text(value)));
        }
        // Other reserved names (`channels`, `compression`, …) describe the file being written
        // and are set by the writer itself.
    }
    layer_attributes.other.insert(
        string_to_text(COLOURSPACE_ATTRIBUTE),
        AttributeValue::Text(string_to_text(image.colourspace.name())),
    );
    let mut image_attributes = ImageAttributes::new(IntegerBounds::from_dimensions((width, height)));
    image_attributes.chromaticities = Some(chromaticities_of(image.colourspace));
    (image_attributes, layer_attributes)
}

/// The layer as the `exr` crate sees it: channels R, G, B of `T` read from `pixels`.
macro_rules! rgb_layer {
    ($layer_attributes:expr, $encoding:expr, $pixels:expr, $convert:expr) => {{
        let pixels = $pixels;
        let convert = $convert;
        let channels = SpecificChannels::rgb(move |p: Vec2<usize>| {
            let [r, g, b] = pixels.rgb(p.x(), p.y());
            (convert(r), convert(g), convert(b))
        });
        Layer::new((pixels.width, pixels.height), $layer_attributes, $encoding, channels)
    }};
}

/// The headers the crate's writer would write for this layer.
fn headers_of<T: IntoSample + Copy>(
    image_attributes: ImageAttributes,
    layer_attributes: LayerAttributes,
    encoding: Encoding,
    pixels: RgbPixels<'_>,
    convert: fn(f32) -> T,
) -> Headers {
    let layer = rgb_layer!(layer_attributes, encoding, pixels, convert);
    ::exr::image::Image::new(image_attributes, layer).write().infer_meta_data()
}

/// Writes the layer with the crate's own (parallel) compressors: RLE and PIZ.
fn crate_write<T: IntoSample + Copy, W: std::io::Write + std::io::Seek>(
    w: W,
    image_attributes: ImageAttributes,
    layer_attributes: LayerAttributes,
    encoding: Encoding,
    pixels: RgbPixels<'_>,
    convert: fn(f32) -> T,
) -> Result<(), ExrError> {
    let layer = rgb_layer!(layer_attributes, encoding, pixels, convert);
    ::exr::image::Image::new(image_attributes, layer).write().to_buffered(w)
}

/// zlib level of the ZIP and ZIPS blocks, in libdeflate's scale. OpenEXR's default
/// `zipCompressionLevel` is 4 (since 3.1.3), and OpenEXR ≥ 3.2 hands it to libdeflate as is.
pub const ZIP_LEVEL: i32 = 4;

/// Raw bytes made in parallel between two writes: ~32 MB, so that memory stays bounded (the
/// whole image's chunks are never held at once) and each batch still splits across every core.
const BATCH_BYTES: usize = 32 << 20;

/// The scanline blocks of a NONE, ZIPS or ZIP file described by its header, made in parallel
/// batches of [`BATCH_BYTES`] of raw samples.
///
/// Layout, per the OpenEXR file layout ("Scan Line Blocks" in
/// <https://openexr.com/en/latest/OpenEXRFileLayout.html>): a block holds lines
/// `y0 .. y0 + n` (n = 1 for NONE and ZIPS, 16 for ZIP; fewer in the last block); each line
/// holds, for every channel in the header's order (alphabetical: B, G, R), `width`
/// little-endian samples (f32 as is, f16 by round-to-nearest from f32). NONE stores these
/// bytes; ZIP and ZIPS store [`zip_predictor`]'s output deflated as a zlib stream, or the raw
/// bytes when that is not smaller, as OpenEXR and the `exr` crate do.
struct ScanlineBlocks<'a> {
    pixels: RgbPixels<'a>,
    /// Which interleaved component (0 R, 1 G, 2 B) and sample type each header channel is.
    channels: Vec<(usize, SampleType)>,
    bytes_per_pixel: usize,
    y_offset: i32,
    lines_per_block: usize,
    deflate: bool,
}

impl<'a> ScanlineBlocks<'a> {
    fn of(header: &Header, pixels: RgbPixels<'a>, compression: ExrCompression) -> Self {
        let channels = header
            .channels
            .list
            .iter()
            .map(|channel| {
                let component = match channel.name.to_string().as_str() {
                    "R" => 0,
                    "G" => 1,
                    "B" => 2,
                    other => unreachable!("write_exr declares only R, G, B channels, not {other}"),
                };
                (component, channel.sample_type)
            })
            .collect();
        ScanlineBlocks {
            pixels,
            channels,
            bytes_per_pixel: header.channels.bytes_per_pixel,
            y_offset: header.own_attributes.layer_position.y(),
            lines_per_block: compression.to_exr().scan_lines_per_block(),
            deflate: compression != ExrCompression::None,
        }
    }

    /// The block indices, in order, in batches of about [`BATCH_BYTES`] raw bytes.
    fn batches(&self) -> impl Iterator<Item = std::ops::Range<usize>> {
        let block_count = self.pixels.height.div_ceil(self.lines_per_block);
        let block_bytes = (self.lines_per_block * self.pixels.width * self.bytes_per_pixel).max(1);
        let per_batch = (BATCH_BYTES / block_bytes).max(1);
        (0..block_count).step_by(per_batch).map(move |b| b..(b + per_batch).min(block_count))
    }

    /// The chunks of `blocks`, made in parallel (one libdeflate compressor per rayon job).
    fn chunks(&self, blocks: std::ops::Range<usize>) -> Vec<Chunk> {
        blocks
            .into_par_iter()
            .map_init(
                || self.deflate.then(|| libdeflater::Compressor::new(zip_level())),
                |compressor, block| self.chunk(block, compressor.as_mut()),
            )
            .collect()
    }

    fn chunk(&self, block: usize, compressor: Option<&mut libdeflater::Compressor>) -> Chunk {
        let (width, height) = (self.pixels.width, self.pixels.height);
        let y0 = block * self.lines_per_block;
        let lines = self.lines_per_block.min(height - y0);
        let mut raw = Vec::with_capacity(lines * width * self.bytes_per_pixel);
        for y in y0..y0 + lines {
            let row = &self.pixels.flat[y * width * 3..(y + 1) * width * 3];
            for &(component, sample_type) in &self.channels {
                let samples = row.iter().skip(component).step_by(3);
                match sample_type {
                    SampleType::F32 => samples.for_each(|v| raw.extend_from_slice(&v.to_le_bytes())),
                    SampleType::F16 => samples.for_each(|v| raw.extend_from_slice(&f16::from_f32(*v).to_le_bytes())),
                    SampleType::U32 => unreachable!("write_exr declares only half or float channels"),
                }
            }
        }
        let compressed_pixels_le = match compressor {
            Some(compressor) => {
                let compressed = zlib_deflate(compressor, &zip_predictor(&raw));
                if compressed.len() < raw.len() {
                    compressed
                } else {
                    raw
                }
            }
            None => raw,
        };
        Chunk {
            layer_index: 0,
            compressed_block: CompressedBlock::ScanLine(CompressedScanLineBlock {
                y_coordinate: y0 as i32 + self.y_offset,
                compressed_pixels_le,
            }),
        }
    }
}

fn zip_level() -> libdeflater::CompressionLvl {
    libdeflater::CompressionLvl::new(ZIP_LEVEL).expect("ZIP_LEVEL is within libdeflate's 0..=12")
}

/// OpenEXR's ZIP/RLE predictor on one block's little-endian bytes (`ImfZip.cpp`,
/// `internal_zip.c`): the bytes are reordered (even-indexed bytes, then odd-indexed bytes) and
/// delta-coded (`out[i] = in[i] - in[i-1] + 128`, wrapping, the first byte kept). The result is
/// what OpenEXR deflates.
pub fn zip_predictor(raw: &[u8]) -> Vec<u8> {
    let n = raw.len();
    let half = n.div_ceil(2);
    let mut predicted = vec![0u8; n];
    {
        let (first, second) = predicted.split_at_mut(half);
        for (i, pair) in raw.chunks(2).enumerate() {
            first[i] = pair[0];
            if let Some(&b) = pair.get(1) {
                second[i] = b;
            }
        }
    }
    let mut previous = predicted.first().copied().unwrap_or(0);
    for byte in predicted.iter_mut().skip(1) {
        let current = *byte;
        *byte = current.wrapping_sub(previous).wrapping_add(128);
        previous = current;
    }
    predicted
}

/// A zlib stream (RFC 1950) of `bytes` by libdeflate.
fn zlib_deflate(compressor: &mut libdeflater::Compressor, bytes: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; compressor.zlib_compress_bound(bytes.len())];
    let len = compressor
        .zlib_compress(bytes, &mut out)
        .expect("the output holds zlib_compress_bound bytes");
    out.truncate(len);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compression_names_parse_in_any_case_and_lossy_ones_are_refused_by_name() {
        for c in ExrCompression::ALL {
            assert_eq!(c.name().parse::<ExrCompression>(), Ok(c));
            assert_eq!(c.name().to_ascii_uppercase().parse::<ExrCompression>(), Ok(c));
        }
        let lossy = "B44".parse::<ExrCompression>().unwrap_err();
        assert!(lossy.contains("lossy") && lossy.contains("none, rle, zips, zip, piz"), "{lossy}");
        let unknown = "lzw".parse::<ExrCompression>().unwrap_err();
        assert!(unknown.contains("unknown EXR compression \"lzw\""), "{unknown}");
    }

    /// The predictor against a hand-worked block: bytes [1, 2, 3, 4, 5] split into evens
    /// [1, 3, 5] and odds [2, 4], then delta-coded: 1, 3-1+128, 5-3+128, 2-5+128, 4-2+128.
    #[test]
    fn zip_predictor_splits_even_and_odd_bytes_then_delta_codes_them() {
        assert_eq!(zip_predictor(&[1, 2, 3, 4, 5]), vec![1, 130, 130, 125, 130]);
        assert_eq!(zip_predictor(&[]), Vec::<u8>::new());
    }

    /// libdeflate's zlib stream must inflate (by an independent inflater, flate2) to the input.
    #[test]
    fn libdeflate_zlib_stream_inflates_back_with_flate2() {
        use std::io::Read as _;
        let bytes: Vec<u8> = (0..10_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let mut compressor = libdeflater::Compressor::new(zip_level());
        let stream = zlib_deflate(&mut compressor, &bytes);
        let mut back = Vec::new();
        flate2::read::ZlibDecoder::new(stream.as_slice()).read_to_end(&mut back).unwrap();
        assert_eq!(back, bytes);
    }
}
