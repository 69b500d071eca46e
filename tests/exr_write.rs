//! The EXR writer (src/image/exr_write.rs: NONE/ZIPS/ZIP blocks made by luxcheck, ZIP and ZIPS
//! deflated by libdeflate; RLE and PIZ by the exr crate; all written by the crate's block
//! writer): exact read-back at odd sizes for float and half samples in every compression, the
//! raw fallback for incompressible blocks, the header it declares, and I/O errors.
//! scripts/crosscheck_exr_write.py reads the same kinds of files with the OpenEXR library, the
//! independent reader; the read-back here is the exr crate's decoder.

use std::path::Path;

use luxcheck::image::{read_image, write_exr, write_exr_compressed, ExrCompression, ExrSample, Image, ImageError};
use luxcheck::photometry::Colourspace;
use ndarray::Array3;

const SIZES: [(usize, usize); 3] = [(1, 1), (17, 3), (601, 401)];

/// Deterministic pseudo-random u32s (xorshift32).
fn bits(seed: u32) -> impl FnMut() -> u32 {
    let mut x = seed.max(1);
    move || {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        x
    }
}

/// Finite f32s from random bit patterns (every exponent, sign, subnormals, ±0): the
/// hardest case for the byte predictor and for exactness. Non-finite patterns become 0.
fn random_f32(width: usize, height: usize, seed: u32) -> Array3<f32> {
    let mut next = bits(seed);
    Array3::from_shape_fn((height, width, 3), |_| {
        let v = f32::from_bits(next());
        if v.is_finite() {
            v
        } else {
            0.0
        }
    })
}

/// Smooth, compressible values (what a merge writes), so blocks take the zlib path.
fn smooth_f32(width: usize, height: usize) -> Array3<f32> {
    Array3::from_shape_fn((height, width, 3), |(y, x, c)| {
        (1.0 + x as f32 * 0.01 + y as f32 * 0.02) * (c as f32 + 1.0) / 3.0
    })
}

fn assert_bits_eq(path: &Path, got: &Array3<f32>, expected: &Array3<f32>) {
    assert_eq!(got.dim(), expected.dim(), "{}", path.display());
    for ((idx, g), e) in got.indexed_iter().zip(expected.iter()) {
        assert_eq!(g.to_bits(), e.to_bits(), "{} at {idx:?}: {g} vs {e}", path.display());
    }
}

/// Writes `pixels` in every compression and reads each file back bit-exactly.
fn round_trip(pixels: Array3<f32>, sample: ExrSample, name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let img = Image::new(pixels, Colourspace::AcesCg);
    for compression in ExrCompression::ALL {
        let path = dir.path().join(format!("{compression}_{name}"));
        write_exr_compressed(&path, &img, sample, compression).unwrap();
        let back = read_image(&path).unwrap();
        assert_bits_eq(&path, &back.pixels, &img.pixels);
        assert_eq!(back.colourspace, Colourspace::AcesCg);
    }
}

#[test]
fn float_round_trip_is_bit_identical_in_every_compression_at_odd_sizes_for_random_and_smooth_data() {
    for (i, &(w, h)) in SIZES.iter().enumerate() {
        round_trip(random_f32(w, h, 7 + i as u32), ExrSample::Float, &format!("random_{w}x{h}.exr"));
        round_trip(smooth_f32(w, h), ExrSample::Float, &format!("smooth_{w}x{h}.exr"));
    }
}

#[test]
fn half_round_trip_is_bit_identical_in_every_compression_for_half_representable_values_at_odd_sizes() {
    for (i, &(w, h)) in SIZES.iter().enumerate() {
        // Random finite half bit patterns (subnormals, ±0, up to ±65504), widened to f32.
        let mut next = bits(99 + i as u32);
        let random = Array3::from_shape_fn((h, w, 3), |_| {
            let v = half::f16::from_bits(next() as u16);
            if v.is_finite() {
                v.to_f32()
            } else {
                0.0
            }
        });
        round_trip(random, ExrSample::Half, &format!("random_half_{w}x{h}.exr"));
        let smooth = smooth_f32(w, h).mapv(|v| half::f16::from_f32(v).to_f32());
        round_trip(smooth, ExrSample::Half, &format!("smooth_half_{w}x{h}.exr"));
    }
}

#[test]
fn zip_writer_declares_zip16_increasing_scanlines_with_bgr_channels_and_compresses_smooth_data() {
    let dir = tempfile::tempdir().unwrap();
    for (sample, sample_type, bytes) in
        [(ExrSample::Float, exr::meta::attribute::SampleType::F32, 4), (ExrSample::Half, exr::meta::attribute::SampleType::F16, 2)]
    {
        let (w, h) = (601, 401);
        let path = dir.path().join(format!("header_{bytes}.exr"));
        write_exr(&path, &Image::new(smooth_f32(w, h), Colourspace::Srgb), sample).unwrap();
        let meta = exr::meta::MetaData::read_from_file(&path, true).unwrap();
        assert_eq!(meta.headers.len(), 1);
        let header = &meta.headers[0];
        assert_eq!(header.compression, exr::meta::attribute::Compression::ZIP16);
        assert_eq!(header.blocks, exr::meta::BlockDescription::ScanLines);
        assert_eq!(header.line_order, exr::meta::attribute::LineOrder::Increasing);
        let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
        assert_eq!(names, ["B", "G", "R"]);
        assert!(header.channels.list.iter().all(|c| c.sample_type == sample_type));
        assert!(header.shared_attributes.chromaticities.is_some());
        // Smooth data compresses: the file is well under the raw sample bytes.
        let size = std::fs::metadata(&path).unwrap().len() as usize;
        assert!(size < w * h * 3 * bytes / 2, "{size} bytes for {w}×{h}×3×{bytes}");
    }
}

/// Each compression is declared as OpenEXR's constant of that name, and the compressed ones make
/// a 601×401 float image, smooth above and black below (as a panorama's ground under a night
/// sky), smaller than NONE does (NONE is exactly header, offset table, per-line block headers
/// and raw samples). The black half is what RLE shrinks: its byte-split, delta-coded f32 samples
/// are runs only where the samples repeat byte for byte.
#[test]
fn each_compression_is_declared_by_its_openexr_name_and_only_none_stores_the_image_raw() {
    use exr::meta::attribute::Compression;
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (601, 401);
    let mut pixels = smooth_f32(w, h);
    pixels.slice_mut(ndarray::s![h / 2.., .., ..]).fill(0.0);
    let img = Image::new(pixels, Colourspace::Srgb);
    let mut sizes = Vec::new();
    for (compression, declared) in [
        (ExrCompression::None, Compression::Uncompressed),
        (ExrCompression::Rle, Compression::RLE),
        (ExrCompression::Zips, Compression::ZIP1),
        (ExrCompression::Zip, Compression::ZIP16),
        (ExrCompression::Piz, Compression::PIZ),
    ] {
        let path = dir.path().join(format!("{compression}.exr"));
        write_exr_compressed(&path, &img, ExrSample::Float, compression).unwrap();
        let meta = exr::meta::MetaData::read_from_file(&path, true).unwrap();
        assert_eq!(meta.headers[0].compression, declared, "{compression}");
        sizes.push((compression, std::fs::metadata(&path).unwrap().len() as usize));
    }
    let raw = w * h * 3 * 4;
    let (_, none) = sizes[0];
    // NONE: one block per line, each with a 4-byte y and a 4-byte size, plus an 8-byte offset.
    assert!(none >= raw + h * 16 && none < raw + h * 16 + 2048, "NONE file {none} bytes for {raw} raw");
    for &(compression, size) in &sizes[1..] {
        assert!(size < none, "{compression}: {size} bytes, not below NONE's {none}");
    }
}

#[test]
fn zip_write_into_a_missing_folder_is_an_io_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/folder/out.exr");
    let img = Image::new(smooth_f32(17, 3), Colourspace::Srgb);
    match write_exr(&path, &img, ExrSample::Float).unwrap_err() {
        ImageError::Io { path: p, .. } => assert_eq!(p, path),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}
