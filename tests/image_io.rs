//! Image reading and writing: OpenEXR files written by the OpenEXR reference library
//! (`tests/fixtures/exr/`, see `make_exr_fixtures.py` there), the real HDRIs in
//! `../shared/data/hdri`, Radiance flat/RLE, LDR formats, EXR round trips, and bad input.

mod common;

use std::path::{Path, PathBuf};

use luxcheck::image::{read_image, write_exr, ExrSample, Image, ImageError};
use luxcheck::photometry::Colourspace;
use ndarray::Array3;

const H: usize = 12;
const W: usize = 24;

fn fixture(name: &str) -> PathBuf {
    common::root().join("tests/fixtures").join(name)
}

fn exr_fixture(name: &str) -> PathBuf {
    fixture("exr").join(name)
}

/// The fixtures' pixel formula: ((j·24 + k)·3 + c + 1) / divisor, rounded once to f32.
fn counter(divisor: f64) -> Array3<f32> {
    Array3::from_shape_fn((H, W, 3), |(j, k, c)| ((((j * W + k) * 3 + c + 1) as f64) / divisor) as f32)
}

fn assert_pixels_eq(path: &Path, got: &Array3<f32>, expected: &Array3<f32>) {
    assert_eq!(got.dim(), expected.dim(), "{}", path.display());
    for ((idx, g), e) in got.indexed_iter().zip(expected.iter()) {
        assert_eq!(g.to_bits(), e.to_bits(), "{} at {idx:?}: {g} vs {e}", path.display());
    }
}

#[test]
fn lossless_exr_compressions_decode_exactly() {
    // Float and half samples under every lossless compression OpenEXR writes: bit-exact.
    for compression in ["none", "rle", "zips", "zip", "piz"] {
        for (kind, divisor) in [("float", 7.0), ("half", 8.0)] {
            let path = exr_fixture(&format!("{kind}_{compression}.exr"));
            let image = read_image(&path).unwrap();
            assert_pixels_eq(&path, &image.pixels, &counter(divisor));
            assert_eq!(image.colourspace, Colourspace::Srgb);
            assert_eq!(image.attributes["luxcheck:source_format"], "OpenEXR");
        }
    }
}

#[test]
fn exr_channel_layouts() {
    // RGBA: alpha ignored.
    let img = read_image(&exr_fixture("half_rgba_piz.exr")).unwrap();
    assert_pixels_eq(Path::new("rgba"), &img.pixels, &counter(8.0));
    // Y only: R = G = B = Y.
    let img = read_image(&exr_fixture("y_half.exr")).unwrap();
    let expected = Array3::from_shape_fn((H, W, 3), |(j, k, _)| counter(8.0)[[j, k, 0]]);
    assert_pixels_eq(Path::new("y"), &img.pixels, &expected);
    assert!(img.attributes["luxcheck:source_channels"].contains("Y (as grey)"));
    // u32 samples are converted to their float values.
    let img = read_image(&exr_fixture("u32_zip.exr")).unwrap();
    assert_pixels_eq(Path::new("u32"), &img.pixels, &counter(1.0));
    // Tiled.
    let img = read_image(&exr_fixture("float_tiled.exr")).unwrap();
    assert_pixels_eq(Path::new("tiled"), &img.pixels, &counter(7.0));
    // `diffuse.R/G/B` beside a `Z` channel.
    let img = read_image(&exr_fixture("prefixed_layer.exr")).unwrap();
    assert_pixels_eq(Path::new("prefixed"), &img.pixels, &counter(7.0));
    assert!(img.attributes["luxcheck:source_channels"].contains("diffuse.R"));
    // Multi-part: the first part holds only Z; the RGB part (second) is read and named.
    let img = read_image(&exr_fixture("multipart.exr")).unwrap();
    assert_pixels_eq(Path::new("multipart"), &img.pixels, &counter(7.0));
    let which = &img.attributes["luxcheck:source_channels"];
    assert!(which.contains("layer 1") && which.contains("beauty"), "{which}");
}

#[test]
fn exr_colourspace_and_string_attributes() {
    let img = read_image(&exr_fixture("acescg_chromaticities.exr")).unwrap();
    assert_eq!(img.colourspace, Colourspace::AcesCg);
    let img = read_image(&exr_fixture("luxcheck_attributes.exr")).unwrap();
    assert_eq!(img.colourspace, Colourspace::Bt2020);
    assert_eq!(img.attributes["note"], "written by make_exr_fixtures.py");
}

#[test]
fn lossy_exr_compressions_match_openexr_decoder() {
    // Each lossy file is compared with what the OpenEXR C++ library decodes from it. The
    // `exr` crate reproduces that decode bit for bit on these files (DWAA/DWAB included,
    // though they run a float DCT), so the tolerance is zero.
    for (name, tol) in [("b44_half", 0.0), ("pxr24_float", 0.0), ("dwaa_half", 0.0), ("dwab_float", 0.0)] {
        let got = read_image(&exr_fixture(&format!("{name}.exr"))).unwrap();
        let expected = read_image(&exr_fixture(&format!("{name}.decoded.exr"))).unwrap();
        let mut worst = 0f64;
        for (g, e) in got.pixels.iter().zip(expected.pixels.iter()) {
            worst = worst.max(((*g as f64) - (*e as f64)).abs() / (*e as f64).abs().max(1e-3));
        }
        eprintln!("{name}: worst relative difference from OpenEXR {worst:e}");
        assert!(worst <= tol, "{name}: worst relative difference from OpenEXR's decode {worst:e} > {tol:e}");
    }
}

#[test]
fn exr_compression_the_crate_cannot_decode_is_named() {
    let path = exr_fixture("htj2k_half.exr");
    let err = read_image(&path).unwrap_err();
    match &err {
        ImageError::UnsupportedCompression { compression, .. } => assert_eq!(compression, "HTJ2K32"),
        other => panic!("expected UnsupportedCompression, got {other:?}"),
    }
    let text = err.to_string();
    assert!(text.contains("htj2k_half.exr") && text.contains("HTJ2K32"), "{text}");
}

#[test]
fn non_finite_exr_pixels_are_reported_with_count_and_first_position() {
    let path = exr_fixture("non_finite_float.exr");
    match read_image(&path).unwrap_err() {
        ImageError::NonFinite {
            path: p,
            count,
            row,
            column,
            channel,
            value,
        } => {
            assert_eq!(p, path);
            assert_eq!(count, 3);
            assert_eq!((row, column, channel), (2, 3, 1));
            assert!(value.is_nan());
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn real_hdris_decode() {
    let Some(data) = common::shared_data_or_skip("real_hdris_decode") else { return };
    let files = [
        ("hdri/polyhaven-1k/blouberg_sunrise_2_1k.hdr", 512, 1024),
        ("hdri/polyhaven-1k/moonless_golf_1k.hdr", 512, 1024),
        ("hdri/polyhaven-1k/pedestrian_overpass_1k.hdr", 512, 1024),
        ("hdri/polyhaven-1k/quarry_01_1k.hdr", 512, 1024),
        ("hdri/polyhaven-1k/royal_esplanade_1k.hdr", 512, 1024),
        ("hdri/polyhaven-1k/venice_sunset_1k.hdr", 512, 1024),
        ("hdri/spot1Lux.hdr", 512, 1024),
        ("hdri/openexr-ilm/KernerEnvLatLong.exr", 512, 1024), // tiled, mip-mapped: level 0
        ("hdri/openexr-ilm/OrientationLatLong.exr", 512, 1024),
        ("hdri/openexr-ilm/StageEnvLatLong.exr", 500, 1000),
    ];
    for (file, h, w) in files {
        let img = read_image(&data.join(file)).unwrap();
        assert_eq!((img.height(), img.width()), (h, w), "{file}");
        assert!(img.pixels.iter().all(|v| v.is_finite() && *v >= 0.0), "{file}");
        assert!(img.pixels.iter().any(|v| *v > 0.0), "{file} is black");
    }
    let kerner = read_image(&data.join("hdri/openexr-ilm/KernerEnvLatLong.exr")).unwrap();
    assert!(kerner.attributes["owner"].contains("Industrial Light & Magic"));
    // Exact agreement of the decoded values with colour-science is shown by
    // tests/oracle.rs::real_hdri_illuminance_matches_colour_hdri.
}

#[test]
fn flat_radiance_one_pixel() {
    // RGBE (128, 64, 32, 129) = (128, 64, 32) · 2^(129 − 136).
    let img = read_image(&fixture("flat_1x1.hdr")).unwrap();
    assert_eq!(img.pixels.dim(), (1, 1, 3));
    assert_eq!(img.pixels.as_slice().unwrap(), &[1.0, 0.5, 0.25]);
    assert_eq!(img.attributes["luxcheck:source_format"], "Radiance RGBE");
}

#[test]
fn format_is_detected_by_content_not_name() {
    let dir = tempfile::tempdir().unwrap();
    let disguised = dir.path().join("really_an_exr.hdr");
    std::fs::copy(exr_fixture("float_zip.exr"), &disguised).unwrap();
    let img = read_image(&disguised).unwrap();
    assert_pixels_eq(&disguised, &img.pixels, &counter(7.0));
}

#[test]
fn ldr_formats_are_scaled_not_linearised() {
    let dir = tempfile::tempdir().unwrap();
    let rgb8 = image::RgbImage::from_fn(4, 2, |x, y| image::Rgb([(x * 60) as u8, (y * 255) as u8, 128]));
    let rgb16 = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(4, 2, |x, y| image::Rgb([(x * 20000) as u16, (y * 65535) as u16, 1]));
    for (name, format) in [("a.png", image::ImageFormat::Png), ("a.tif", image::ImageFormat::Tiff)] {
        let p = dir.path().join(name);
        rgb8.save_with_format(&p, format).unwrap();
        let img = read_image(&p).unwrap();
        assert_eq!(img.pixels.dim(), (2, 4, 3));
        assert_eq!(img.pixels[[1, 3, 0]], 180.0 / 255.0);
        assert_eq!(img.pixels[[1, 3, 1]], 1.0);
        assert_eq!(img.pixels[[0, 0, 2]], 128.0 / 255.0);
        let p16 = dir.path().join(format!("16_{name}"));
        rgb16.save_with_format(&p16, format).unwrap();
        let img = read_image(&p16).unwrap();
        assert_eq!(img.pixels[[0, 3, 0]], 60000.0 / 65535.0);
        assert_eq!(img.pixels[[0, 0, 2]], 1.0 / 65535.0);
    }
    // JPEG is lossy: check size and a flat grey within JPEG's rounding (±2/255).
    let grey = image::RgbImage::from_pixel(16, 8, image::Rgb([100, 100, 100]));
    let p = dir.path().join("a.jpg");
    grey.save_with_format(&p, image::ImageFormat::Jpeg).unwrap();
    let img = read_image(&p).unwrap();
    assert_eq!(img.pixels.dim(), (8, 16, 3));
    assert!(img.pixels.iter().all(|v| (v - 100.0 / 255.0).abs() <= 2.0 / 255.0));
}

fn sample_image() -> Image {
    // Values spanning f32's range: negatives, subnormal-adjacent, large (calibrated suns).
    let pixels = Array3::from_shape_fn((5, 10, 3), |(j, k, c)| {
        let x = ((j * 10 + k) * 3 + c) as f32;
        match (j + c) % 4 {
            0 => x / 3.0,
            1 => -x * 1.0e-7,
            2 => x * 1.0e8,
            _ => 1.0 / (x + 1.0),
        }
    });
    let mut img = Image::new(pixels, Colourspace::AcesCg);
    img.attributes.insert("luxcheck:method".into(), "exact".into());
    img.attributes.insert("note".into(), "naïve UTF-8 ✓".into());
    // Standard OpenEXR text attributes (typed fields in the exr crate) and a reserved name
    // that describes the file itself (dropped: the writer sets it).
    img.attributes.insert("owner".into(), "luxcheck tests".into());
    img.attributes.insert("comments".into(), "round trip".into());
    img.attributes.insert("compression".into(), "bogus".into());
    img
}

#[test]
fn float_exr_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.exr");
    let img = sample_image();
    write_exr(&path, &img, ExrSample::Float).unwrap();
    let back = read_image(&path).unwrap();
    assert_pixels_eq(&path, &back.pixels, &img.pixels);
    assert_eq!(back.colourspace, Colourspace::AcesCg);
    assert_eq!(back.attributes["luxcheck:colourspace"], "ACEScg");
    assert_eq!(back.attributes["luxcheck:method"], "exact");
    assert_eq!(back.attributes["note"], "naïve UTF-8 ✓");
    assert_eq!(back.attributes["owner"], "luxcheck tests");
    assert_eq!(back.attributes["comments"], "round trip");
    assert!(!back.attributes.contains_key("compression"));
    // Nothing but the output is left in the folder (the temporary file was renamed).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn half_exr_round_trip_rounds_to_nearest_half() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.exr");
    let pixels = Array3::from_shape_fn((4, 8, 3), |(j, k, c)| ((j * 8 + k) * 3 + c) as f32 * 0.123_456_7 - 3.0);
    let img = Image::new(pixels, Colourspace::Srgb);
    write_exr(&path, &img, ExrSample::Half).unwrap();
    let back = read_image(&path).unwrap();
    for (g, e) in back.pixels.iter().zip(img.pixels.iter()) {
        assert_eq!(*g, half::f16::from_f32(*e).to_f32());
        // Half has an 11-bit significand: relative rounding error ≤ 2⁻¹¹.
        assert!(((g - e) / e).abs() <= 1.0 / 2048.0 + 1e-9);
    }
}

#[test]
fn half_exr_refuses_values_beyond_its_range_and_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.exr");
    let ok = Image::new(Array3::ones((2, 4, 3)), Colourspace::Srgb);
    write_exr(&path, &ok, ExrSample::Half).unwrap();
    let before = std::fs::read(&path).unwrap();
    let mut big = ok.clone();
    big.pixels[[1, 2, 0]] = 1.0e6;
    let err = write_exr(&path, &big, ExrSample::Half).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("half.exr") && text.contains("half-float range"), "{text}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn writing_non_finite_pixels_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.exr");
    let mut img = Image::new(Array3::ones((2, 4, 3)), Colourspace::Srgb);
    img.pixels[[0, 1, 2]] = f32::NAN;
    assert!(matches!(write_exr(&path, &img, ExrSample::Float), Err(ImageError::NonFinite { .. })));
    assert!(!path.exists());
}

fn expect_decode_error(path: &Path, needle: &str) {
    let err = read_image(path).expect_err("bad input must not decode");
    let text = err.to_string();
    assert!(
        matches!(err, ImageError::Decode { .. }),
        "{}: expected Decode, got {err:?}",
        path.display()
    );
    assert!(text.contains(&path.display().to_string()), "message does not name the file: {text}");
    assert!(text.to_lowercase().contains(needle), "message lacks `{needle}`: {text}");
}

#[test]
fn damaged_files_give_decode_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let exr = std::fs::read(exr_fixture("float_zip.exr")).unwrap();
    let hdr_bytes = std::fs::read(fixture("flat_1x1.hdr")).unwrap();

    let empty = dir.path().join("empty.exr");
    std::fs::write(&empty, b"").unwrap();
    expect_decode_error(&empty, "empty");

    let garbage = dir.path().join("garbage.exr");
    std::fs::write(&garbage, b"this is not an image at all").unwrap();
    expect_decode_error(&garbage, "not an openexr");

    for cut in [4, 40, exr.len() / 2, exr.len() - 10] {
        let truncated = dir.path().join(format!("truncated_{cut}.exr"));
        std::fs::write(&truncated, &exr[..cut]).unwrap();
        expect_decode_error(&truncated, "openexr");
    }
    let mut scrambled = exr.clone();
    for b in scrambled.iter_mut().skip(400) {
        *b = b.wrapping_mul(31).wrapping_add(7);
    }
    let scrambled_path = dir.path().join("scrambled.exr");
    std::fs::write(&scrambled_path, &scrambled).unwrap();
    expect_decode_error(&scrambled_path, "openexr");

    // A header announcing 200001×200001 pixels in a 4 kB file must not make the reader
    // try to allocate them.
    let mut huge = std::fs::read(exr_fixture("float_none.exr")).unwrap();
    let at = huge.windows(17).position(|w| w == b"dataWindow\0box2i\0").unwrap() + 17 + 4;
    huge[at + 8..at + 16].copy_from_slice(&[&200_000i32.to_le_bytes()[..], &200_000i32.to_le_bytes()[..]].concat());
    let huge_path = dir.path().join("huge_header.exr");
    std::fs::write(&huge_path, &huge).unwrap();
    expect_decode_error(&huge_path, "header");

    let truncated_hdr = dir.path().join("truncated.hdr");
    std::fs::write(&truncated_hdr, &hdr_bytes[..hdr_bytes.len() - 2]).unwrap();
    expect_decode_error(&truncated_hdr, "radiance");
    let header_only = dir.path().join("header_only.hdr");
    std::fs::write(&header_only, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n").unwrap();
    expect_decode_error(&header_only, "radiance");
    let hdr_garbage = dir.path().join("garbage.hdr");
    std::fs::write(&hdr_garbage, b"#?RADIANCE\n\x01\x02\x03garbage\n\n-Y 9999999 +X 9999999\n").unwrap();
    expect_decode_error(&hdr_garbage, "radiance");

    let png = dir.path().join("truncated.png");
    let mut bytes = Vec::new();
    image::RgbImage::new(8, 8)
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .unwrap();
    std::fs::write(&png, &bytes[..bytes.len() / 2]).unwrap();
    expect_decode_error(&png, "png");
}

#[test]
fn missing_file_and_directory_are_io_errors_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.exr");
    let err = read_image(&missing).unwrap_err();
    assert!(matches!(err, ImageError::Io { .. }));
    assert!(err.to_string().contains("missing.exr"));
    let err = read_image(dir.path()).unwrap_err();
    assert!(matches!(err, ImageError::Io { .. }));
    assert!(err.to_string().contains("directory"), "{err}");
}
