//! OpenEXR reading and writing through the `exr` crate.
//!
//! Reading: scanline or tiled files, mip/rip-mapped ones at their largest level, half,
//! float or u32 samples, every compression the crate decodes (none, RLE, ZIPS, ZIP, PIZ,
//! PXR24, B44, B44A, DWAA, DWAB). The first layer holding R, G and B channels (or a lone
//! Y channel, expanded to grey) is read; alpha and other channels are ignored. String
//! attributes are kept in [`Image::attributes`]. Writing is in [`super::exr_write`].

use std::collections::BTreeMap;
use std::path::Path;

use ::exr::error::Error as ExrError;
use ::exr::image::{AnyChannels, FlatSamples};
use ::exr::math::Vec2;
use ::exr::meta::attribute::Chromaticities;
use ::exr::meta::attribute::{AttributeValue, Compression, Text};
use ::exr::meta::header::LayerAttributes;
use ::exr::meta::MetaData;
use ::exr::prelude::f16;
use ::exr::prelude::traits::*;
use ndarray::Array3;

use super::{
    check_decoded_size, contain_decoder_panics, Image, ImageError, ImageFormat, CHANNELS_ATTRIBUTE,
    COLOURSPACE_ATTRIBUTE,
};
use crate::photometry::Colourspace;

/// OpenEXR's own name of a compression (as `exrheader` prints it).
pub fn compression_name(compression: Compression) -> &'static str {
    match compression {
        Compression::Uncompressed => "NONE",
        Compression::RLE => "RLE",
        Compression::ZIP1 => "ZIPS",
        Compression::ZIP16 => "ZIP",
        Compression::PIZ => "PIZ",
        Compression::PXR24 => "PXR24",
        Compression::B44 => "B44",
        Compression::B44A => "B44A",
        Compression::DWAA(_) => "DWAA",
        Compression::DWAB(_) => "DWAB",
        Compression::HTJ2K32 => "HTJ2K32",
        Compression::HTJ2K256 => "HTJ2K256",
    }
}

/// Whether the `exr` crate decodes this compression.
fn decodable(compression: Compression) -> bool {
    !matches!(compression, Compression::HTJ2K32 | Compression::HTJ2K256)
}

/// The channels luxcheck takes from a layer: indices of R, G, B, or of a lone Y.
#[derive(Debug, Clone, PartialEq)]
enum ChannelChoice {
    Rgb { prefix: String, indices: [usize; 3] },
    Luminance { prefix: String, index: usize },
}

/// Splits `"diffuse.R"` into (`"diffuse."`, `"R"`); names without a dot have prefix "".
fn split_channel_name(name: &str) -> (&str, &str) {
    match name.rfind('.') {
        Some(dot) => (&name[..=dot], &name[dot + 1..]),
        None => ("", name),
    }
}

/// Finds R, G, B (or Y) among `names`, preferring un-prefixed channels, then prefixes in
/// the order they appear.
fn choose_channels(names: &[String]) -> Option<ChannelChoice> {
    let mut prefixes: Vec<&str> = vec![""];
    for name in names {
        let (prefix, _) = split_channel_name(name);
        if !prefixes.contains(&prefix) {
            prefixes.push(prefix);
        }
    }
    let find = |prefix: &str, channel: &str| {
        names.iter().position(|n| {
            let (p, c) = split_channel_name(n);
            p == prefix && c.eq_ignore_ascii_case(channel)
        })
    };
    for prefix in &prefixes {
        if let (Some(r), Some(g), Some(b)) = (find(prefix, "R"), find(prefix, "G"), find(prefix, "B")) {
            return Some(ChannelChoice::Rgb {
                prefix: prefix.to_string(),
                indices: [r, g, b],
            });
        }
    }
    for prefix in &prefixes {
        if let Some(y) = find(prefix, "Y") {
            return Some(ChannelChoice::Luminance {
                prefix: prefix.to_string(),
                index: y,
            });
        }
    }
    None
}

/// Standard OpenEXR text attributes the `exr` crate keeps in typed fields (they cannot be
/// written as custom attributes), by their names in the file.
pub(super) type TextField = fn(&mut LayerAttributes) -> &mut Option<Text>;
pub(super) const STANDARD_TEXT_ATTRIBUTES: [(&str, TextField); 7] = [
    ("owner", |a| &mut a.owner),
    ("comments", |a| &mut a.comments),
    ("capDate", |a| &mut a.capture_date),
    ("software", |a| &mut a.software_name),
    ("renderingTransform", |a| &mut a.rendering_transform_name),
    ("lookModTransform", |a| &mut a.look_modification_transform_name),
    ("wrapmodes", |a| &mut a.wrap_mode_name),
];

pub(super) fn is_reserved_attribute(name: &str) -> bool {
    ::exr::meta::header::standard_names::ALL.contains(&name.as_bytes())
}

fn text_to_string(text: &Text) -> String {
    String::from_utf8_lossy(text.as_slice()).into_owned()
}

/// Text attribute from a string; EXR strings are bytes, so UTF-8 is stored as is.
pub(super) fn string_to_text(s: &str) -> Text {
    Text::from_slice_unchecked(s.as_bytes())
}

fn map_exr_error(path: &Path, compression: Option<Compression>, error: ExrError) -> ImageError {
    match error {
        ExrError::NotSupported(message) => match compression {
            Some(c) if !decodable(c) || message.contains("compression") => ImageError::UnsupportedCompression {
                path: path.to_path_buf(),
                compression: compression_name(c).to_string(),
            },
            _ => ImageError::UnsupportedFormat {
                path: path.to_path_buf(),
                reason: format!("OpenEXR feature not supported: {message}"),
            },
        },
        ExrError::Invalid(message) => ImageError::Decode {
            path: path.to_path_buf(),
            message: format!("invalid or truncated OpenEXR file: {message}"),
        },
        ExrError::Io(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => ImageError::Decode {
            path: path.to_path_buf(),
            message: "truncated OpenEXR file (unexpected end of file)".into(),
        },
        ExrError::Io(source) => ImageError::Io {
            path: path.to_path_buf(),
            source,
        },
        ExrError::Aborted => ImageError::Decode {
            path: path.to_path_buf(),
            message: "reading was aborted".into(),
        },
    }
}

fn panic_error(path: &Path, message: String) -> ImageError {
    ImageError::Decode {
        path: path.to_path_buf(),
        message: format!("malformed OpenEXR file (the decoder failed: {message})"),
    }
}

/// The known colourspace whose primaries and whitepoint match an EXR `chromaticities`
/// attribute (to 1e-4, the attribute is f32), preferring sRGB over BT.709.
fn colourspace_of_chromaticities(ch: &Chromaticities) -> Option<Colourspace> {
    let stored = [ch.red, ch.green, ch.blue, ch.white].map(|v| [v.x() as f64, v.y() as f64]);
    Colourspace::ALL.into_iter().find(|cs| {
        let p = cs.primaries();
        let expected = [p[0], p[1], p[2], cs.whitepoint()];
        stored
            .iter()
            .zip(&expected)
            .all(|(a, b)| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4)
    })
}

pub(super) fn chromaticities_of(cs: Colourspace) -> Chromaticities {
    let p = cs.primaries();
    let w = cs.whitepoint();
    let v = |xy: [f64; 2]| Vec2(xy[0] as f32, xy[1] as f32);
    Chromaticities {
        red: v(p[0]),
        green: v(p[1]),
        blue: v(p[2]),
        white: v(w),
    }
}

/// A channel's samples as f32, borrowed when they already are (no copy of large planes).
fn samples_as_f32<'a>(path: &Path, samples: &'a FlatSamples) -> Result<std::borrow::Cow<'a, [f32]>, ImageError> {
    let converted = |n: usize| super::try_buffer(path, n, 0f32, "a channel converted to f32");
    Ok(match samples {
        FlatSamples::F16(v) => {
            let mut out = converted(v.len())?;
            out.iter_mut().zip(v).for_each(|(o, s)| *o = s.to_f32());
            out.into()
        }
        FlatSamples::F32(v) => v.as_slice().into(),
        FlatSamples::U32(v) => {
            let mut out = converted(v.len())?;
            out.iter_mut().zip(v).for_each(|(o, &s)| *o = s as f32);
            out.into()
        }
    })
}

/// What the header inspection chose: the layer, its channels and its compression.
struct LayerChoice {
    meta: MetaData,
    layer_index: usize,
    choice: ChannelChoice,
    compression: Compression,
}

/// Reads the headers of `path` and chooses the layer luxcheck reads (the first with R, G, B
/// or a lone Y); refuses compressions the crate cannot decode, deep data, and headers that
/// announce more pixels than the file can hold.
fn choose_layer(path: &Path) -> Result<LayerChoice, ImageError> {
    // Inspect the headers first: choose the layer and refuse compressions the crate cannot decode.
    let meta = contain_decoder_panics(|| MetaData::read_from_file(path, false))
        .map_err(|m| panic_error(path, m))?
        .map_err(|e| map_exr_error(path, None, e))?;
    let mut chosen = None;
    for (layer_index, header) in meta.headers.iter().enumerate() {
        let names: Vec<String> = header.channels.list.iter().map(|c| text_to_string(&c.name)).collect();
        if let Some(choice) = choose_channels(&names) {
            chosen = Some((layer_index, choice, header.compression));
            break;
        }
    }
    let Some((layer_index, choice, compression)) = chosen else {
        let names: Vec<String> = meta
            .headers
            .iter()
            .flat_map(|h| h.channels.list.iter().map(|c| text_to_string(&c.name)))
            .collect();
        return Err(ImageError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: format!(
                "no layer has R, G and B channels or a Y channel (channels: {})",
                names.join(", ")
            ),
        });
    };
    if !decodable(compression) {
        return Err(ImageError::UnsupportedCompression {
            path: path.to_path_buf(),
            compression: compression_name(compression).to_string(),
        });
    }
    // A ZIP stream expands at most ~1032:1; allow 4096:1 over the whole file, all layers
    // (the f32 copies made of half samples included).
    let file_len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let decoded: u128 = meta
        .headers
        .iter()
        .map(|header| {
            let bytes_per_pixel: usize = header
                .channels
                .list
                .iter()
                .map(|c| c.sample_type.bytes_per_sample())
                .sum();
            header.layer_size.area() as u128 * bytes_per_pixel as u128 * 2
        })
        .sum();
    let size = meta.headers[layer_index].layer_size;
    check_decoded_size(
        path,
        ImageFormat::OpenExr,
        (size.x(), size.y()),
        decoded,
        file_len,
        4096,
    )?;
    if meta.headers[layer_index].deep {
        return Err(ImageError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: "deep-data OpenEXR files are not supported".into(),
        });
    }
    Ok(LayerChoice {
        meta,
        layer_index,
        choice,
        compression,
    })
}

/// Reads the largest level of the first RGB(A)/Y layer of an OpenEXR file.
pub fn read_exr(path: &Path) -> Result<Image, ImageError> {
    let LayerChoice {
        meta,
        layer_index,
        choice,
        compression,
    } = choose_layer(path)?;

    let exr_image = contain_decoder_panics(|| {
        read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .pedantic()
            .from_file(path)
    })
    .map_err(|m| panic_error(path, m))?
    .map_err(|e| map_exr_error(path, Some(compression), e))?;

    let layer = exr_image
        .layer_data
        .get(layer_index)
        .ok_or_else(|| ImageError::Decode {
            path: path.to_path_buf(),
            message: format!("layer {layer_index} announced in the header is missing"),
        })?;
    let (width, height) = (layer.size.x(), layer.size.y());
    let channels: &AnyChannels<FlatSamples> = &layer.channel_data;
    let (indices, prefix) = match &choice {
        ChannelChoice::Rgb { prefix, indices } => (indices.to_vec(), prefix.clone()),
        ChannelChoice::Luminance { prefix, index } => (vec![*index], prefix.clone()),
    };
    // Channel order in the decoded layer is the header's (sorted) order, so indices carry over;
    // check by name anyway.
    let header_names: Vec<String> = meta.headers[layer_index]
        .channels
        .list
        .iter()
        .map(|c| text_to_string(&c.name))
        .collect();
    let mut planes = Vec::with_capacity(3);
    for &i in &indices {
        let wanted = &header_names[i];
        let channel = channels
            .list
            .iter()
            .find(|c| text_to_string(&c.name) == *wanted)
            .ok_or_else(|| ImageError::Decode {
                path: path.to_path_buf(),
                message: format!("channel `{wanted}` announced in the header is missing"),
            })?;
        if channel.sampling != Vec2(1, 1) {
            return Err(ImageError::UnsupportedFormat {
                path: path.to_path_buf(),
                reason: format!(
                    "channel `{wanted}` is subsampled ({}×{}); only full-resolution channels are read",
                    channel.sampling.x(),
                    channel.sampling.y()
                ),
            });
        }
        let plane = samples_as_f32(path, &channel.sample_data)?;
        if plane.len() != width * height {
            return Err(ImageError::Decode {
                path: path.to_path_buf(),
                message: format!(
                    "channel `{wanted}` holds {} samples, expected {width}×{height}",
                    plane.len()
                ),
            });
        }
        planes.push(plane);
    }
    // Interleave rows in parallel (a copy: the values are the planes' own).
    let mut interleaved = super::try_buffer(path, width * height * 3, 0f32, &format!("its {width}×{height} RGB pixels"))?;
    {
        use rayon::prelude::*;
        let planes = &planes;
        interleaved.par_chunks_mut((width * 3).max(1)).enumerate().for_each(|(y, row)| {
            for (x, px) in row.chunks_exact_mut(3).enumerate() {
                let p = y * width + x;
                if planes.len() == 3 {
                    px.copy_from_slice(&[planes[0][p], planes[1][p], planes[2][p]]);
                } else {
                    px.fill(planes[0][p]);
                }
            }
        });
    }
    let pixels = Array3::from_shape_vec((height, width, 3), interleaved).map_err(|e| ImageError::Decode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;

    let mut attributes = BTreeMap::new();
    let shared = &exr_image.attributes;
    let own = &layer.attributes;
    for (name, value) in shared.other.iter().chain(own.other.iter()) {
        if let AttributeValue::Text(text) = value {
            attributes.insert(text_to_string(name), text_to_string(text));
        }
    }
    let mut standard = own.clone();
    for (name, field) in STANDARD_TEXT_ATTRIBUTES {
        if let Some(text) = field(&mut standard) {
            attributes.insert(name.to_string(), text_to_string(text));
        }
    }
    let layer_label = own.layer_name.as_ref().map(text_to_string).unwrap_or_default();
    let channel_label = match &choice {
        ChannelChoice::Rgb { .. } => format!("{prefix}R,{prefix}G,{prefix}B"),
        ChannelChoice::Luminance { .. } => format!("{prefix}Y (as grey)"),
    };
    attributes.insert(
        CHANNELS_ATTRIBUTE.to_string(),
        if layer_label.is_empty() {
            format!("layer {layer_index}: {channel_label}")
        } else {
            format!("layer {layer_index} `{layer_label}`: {channel_label}")
        },
    );
    let colourspace = shared
        .chromaticities
        .as_ref()
        .and_then(colourspace_of_chromaticities)
        .unwrap_or_default();
    // `read_image` applies `luxcheck:colourspace` when present.
    Ok(Image {
        pixels,
        colourspace,
        attributes,
    })
}

/// A scanline OpenEXR layer opened for streaming: its shape and colourspace are known from
/// the headers, and [`ExrRows::for_each_row`] decodes only the scanline blocks that hold the
/// rows a caller asks for, one block at a time (blocks decompressed in parallel), so memory
/// stays at a few blocks whatever the image size.
///
/// The rows are exactly what [`read_exr`] would put into [`Image::pixels`] (same layer,
/// channels, f16/u32 → f32 conversion, a lone Y expanded to grey), interleaved RGB f32.
#[derive(Debug)]
pub struct ExrRows {
    path: std::path::PathBuf,
    layer_index: usize,
    /// Header indices of R, G, B (or Y three times).
    channels: [usize; 3],
    width: usize,
    height: usize,
    colourspace: Colourspace,
}

/// Streams a scanline EXR's rows into the illuminance integrator
/// ([`crate::photometry::hemisphere::streamed_illuminance`]).
impl crate::photometry::hemisphere::RowSource for ExrRows {
    type Error = ImageError;
    fn width(&self) -> usize {
        self.width
    }
    fn height(&self) -> usize {
        self.height
    }
    fn for_each_row(&self, wanted: &[bool], on_row: impl FnMut(usize, &[f32])) -> Result<(), ImageError> {
        ExrRows::for_each_row(self, wanted, on_row)
    }
}

impl ExrRows {
    /// Opens `path` for streaming when its chosen layer is stored as scanline blocks with
    /// full-resolution channels; `Ok(None)` for tiled, mip-mapped or subsampled layouts
    /// (read those with [`read_exr`]). Header errors are those of [`read_exr`], naming the file.
    ///
    /// The colourspace is resolved as [`super::read_image`] does: the `luxcheck:colourspace`
    /// attribute (layer before shared), else the `chromaticities` attribute, else sRGB.
    pub fn open(path: &Path) -> Result<Option<Self>, ImageError> {
        let LayerChoice {
            meta,
            layer_index,
            choice,
            ..
        } = choose_layer(path)?;
        let header = &meta.headers[layer_index];
        if !matches!(header.blocks, ::exr::meta::BlockDescription::ScanLines) {
            return Ok(None);
        }
        let channels = match choice {
            ChannelChoice::Rgb { indices, .. } => indices,
            ChannelChoice::Luminance { index, .. } => [index; 3],
        };
        if channels.iter().any(|&i| header.channels.list[i].sampling != Vec2(1, 1)) {
            return Ok(None);
        }
        let named = |attributes: &::exr::meta::attribute::AttributeValue| match attributes {
            AttributeValue::Text(text) => Some(text_to_string(text)),
            _ => None,
        };
        let key = string_to_text(COLOURSPACE_ATTRIBUTE);
        let stated = header
            .own_attributes
            .other
            .get(&key)
            .or_else(|| header.shared_attributes.other.get(&key))
            .and_then(named);
        let colourspace = match stated {
            Some(name) => name.parse().map_err(|e| ImageError::Decode {
                path: path.to_path_buf(),
                message: format!("attribute `{COLOURSPACE_ATTRIBUTE}`: {e}"),
            })?,
            None => header
                .shared_attributes
                .chromaticities
                .as_ref()
                .and_then(colourspace_of_chromaticities)
                .unwrap_or_default(),
        };
        Ok(Some(Self {
            path: path.to_path_buf(),
            layer_index,
            channels,
            width: header.layer_size.x(),
            height: header.layer_size.y(),
            colourspace,
        }))
    }

    /// Width of the layer, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the layer, rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Colourspace of the layer's RGB (see [`ExrRows::open`]).
    pub fn colourspace(&self) -> Colourspace {
        self.colourspace
    }

    /// Calls `on_row(y, rgb)` once for every row `y` with `wanted[y]` true, `rgb` its
    /// `width × 3` interleaved f32 samples. Only the scanline blocks that hold a wanted row
    /// are read from the file; rows arrive in no particular order (blocks are decompressed
    /// in parallel). `wanted` must have one entry per row. Errors name the file.
    pub fn for_each_row(&self, wanted: &[bool], mut on_row: impl FnMut(usize, &[f32])) -> Result<(), ImageError> {
        let path = self.path.as_path();
        if wanted.len() != self.height {
            return Err(ImageError::Decode {
                path: path.to_path_buf(),
                message: format!("{} rows asked for, the layer has {}", wanted.len(), self.height),
            });
        }
        let io_error = |source| ImageError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io_error)?;
        let (layer, width, channels) = (self.layer_index, self.width, self.channels);
        let mut plane = vec![0f32; width];
        let mut rows: Vec<f32> = Vec::new();
        let mut compression = None;
        let result = contain_decoder_panics(|| -> Result<(), ExrError> {
            use ::exr::block::reader::ChunksReader;
            let reader = ::exr::block::read(std::io::BufReader::new(file), true)?;
            compression = Some(reader.headers()[layer].compression);
            let chunks = reader.filter_chunks(true, |_, _, block| {
                let (y0, n) = (block.pixel_position.y(), block.pixel_size.y());
                block.layer == layer
                    && block.level == Vec2(0, 0)
                    && wanted.get(y0..(y0 + n).min(wanted.len())).is_some_and(|w| w.contains(&true))
            })?;
            chunks.decompress_parallel(true, |meta, block| {
                let header = &meta.headers[layer];
                let (y0, n) = (block.index.pixel_position.y(), block.index.pixel_size.y());
                if block.index.pixel_size.x() != width || y0 + n > wanted.len() {
                    return Err(ExrError::Invalid("scanline block outside the data window".into()));
                }
                rows.clear();
                rows.resize(n * width * 3, 0.0);
                for line in block.lines(&header.channels) {
                    let channel = line.location.channel;
                    if !channels.contains(&channel) {
                        continue;
                    }
                    let dy = line.location.position.y() - y0;
                    match header.channels.list[channel].sample_type {
                        ::exr::meta::attribute::SampleType::F32 => line.read_samples_into_slice(&mut plane)?,
                        ::exr::meta::attribute::SampleType::F16 => {
                            for (p, v) in plane.iter_mut().zip(line.read_samples::<f16>()) {
                                *p = v?.to_f32();
                            }
                        }
                        ::exr::meta::attribute::SampleType::U32 => {
                            for (p, v) in plane.iter_mut().zip(line.read_samples::<u32>()) {
                                *p = v? as f32;
                            }
                        }
                    }
                    let row = &mut rows[dy * width * 3..(dy + 1) * width * 3];
                    for (c, _) in channels.iter().enumerate().filter(|(_, &i)| i == channel) {
                        for (px, &v) in row.chunks_exact_mut(3).zip(&plane) {
                            px[c] = v;
                        }
                    }
                }
                for dy in 0..n {
                    if wanted[y0 + dy] {
                        on_row(y0 + dy, &rows[dy * width * 3..(dy + 1) * width * 3]);
                    }
                }
                Ok(())
            })
        })
        .map_err(|m| panic_error(path, m))?;
        result.map_err(|e| map_exr_error(path, compression, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn prefers_unprefixed_rgb_then_first_prefixed_group_then_y() {
        assert_eq!(
            choose_channels(&names(&["A", "B", "G", "R"])),
            Some(ChannelChoice::Rgb {
                prefix: String::new(),
                indices: [3, 2, 1]
            })
        );
        assert_eq!(
            choose_channels(&names(&["diffuse.B", "diffuse.G", "diffuse.R", "Z"])),
            Some(ChannelChoice::Rgb {
                prefix: "diffuse.".into(),
                indices: [2, 1, 0]
            })
        );
        assert_eq!(
            choose_channels(&names(&["BY", "RY", "Y"])),
            Some(ChannelChoice::Luminance {
                prefix: String::new(),
                index: 2
            })
        );
        assert_eq!(choose_channels(&names(&["Z", "A"])), None);
    }

    #[test]
    fn chromaticities_round_trip_to_the_same_colourspace() {
        for cs in Colourspace::ALL {
            let found = colourspace_of_chromaticities(&chromaticities_of(cs)).unwrap();
            // sRGB and BT.709 share primaries and whitepoint: either name is the same space.
            assert_eq!(found.primaries(), cs.primaries());
            assert_eq!(found.whitepoint(), cs.whitepoint());
        }
    }
}
