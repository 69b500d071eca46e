//! Streaming illuminance (`luxcheck illuminance` of a scanline OpenEXR file, read block by
//! block, lower hemisphere skipped) against the in-memory integrator on the whole image.
//!
//! Both paths reduce each row with the same `row_luminance_sum` and weight the rows in the
//! same order, so they must agree bit for bit; the tolerance asserted is 1e-12 relative (the
//! issue's bound), and equality is checked too. Files are generated with the `exr` crate:
//! uncompressed (one scanline per block), ZIP (16), ZIPS (1), PIZ (32), RLE, f32 and f16
//! samples, odd and even heights, a lone Y channel and extra channels.

use std::path::Path;

use exr::prelude::*;
use luxcheck::image::{open_row_stream, read_image};
use luxcheck::photometry::hemisphere::upper_hemisphere_illuminance;
use luxcheck::photometry::{IlluminanceMethod, PhotometryError};

/// E_v of `path` streamed by `photometry::hemisphere::streamed_illuminance` from its
/// scanline rows (`None`: not streamable, or streaming fell back), with the layer's
/// (width, height, colourspace).
fn streamed_illuminance(path: &Path, method: IlluminanceMethod) -> std::result::Result<Option<Streamed>, PhotometryError> {
    let Some(rows) = open_row_stream(path).unwrap() else { return Ok(None) };
    let e = luxcheck::photometry::hemisphere::streamed_illuminance(&rows, rows.colourspace().luminance_weights(), method)?;
    Ok(e.map(|illuminance_lux| Streamed { width: rows.width(), height: rows.height(), colourspace: rows.colourspace(), illuminance_lux }))
}

#[derive(Debug)]
struct Streamed {
    width: usize,
    height: usize,
    colourspace: luxcheck::Colourspace,
    illuminance_lux: f64,
}

/// A deterministic, non-trivial sky: every pixel different, brighter towards the zenith.
fn value(x: usize, y: usize, c: usize, h: usize) -> f32 {
    let t = (x * 7919 + y * 104_729 + c * 31) % 1000;
    (1.0 + 3.0 * (h - y) as f32 / h as f32) * (0.5 + t as f32 / 997.0) * [1.0, 1.3, 0.7][c]
}

fn write_rgb(path: &Path, w: usize, h: usize, compression: Compression, half: bool) {
    let encoding = Encoding {
        compression,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    if half {
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let f = |c| f16::from_f32(value(p.x(), p.y(), c, h));
            (f(0), f(1), f(2))
        });
        Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, channels))
            .write()
            .to_file(path)
            .unwrap();
    } else {
        let channels =
            SpecificChannels::rgb(|p: Vec2<usize>| (value(p.x(), p.y(), 0, h), value(p.x(), p.y(), 1, h), value(p.x(), p.y(), 2, h)));
        Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, channels))
            .write()
            .to_file(path)
            .unwrap();
    }
}

/// Streamed and in-memory E_v of `path` by `method`; asserts streaming happened.
fn both(path: &Path, method: IlluminanceMethod) -> (f64, f64) {
    assert!(open_row_stream(path).unwrap().is_some(), "{} not streamable", path.display());
    let streamed = streamed_illuminance(path, method)
        .unwrap()
        .unwrap_or_else(|| panic!("{}: streaming fell back", path.display()));
    let image = read_image(path).unwrap();
    assert_eq!((streamed.width, streamed.height), (image.width(), image.height()));
    assert_eq!(streamed.colourspace, image.colourspace);
    let in_memory =
        upper_hemisphere_illuminance(image.pixels.view(), image.colourspace.luminance_weights(), method).unwrap();
    (streamed.illuminance_lux, in_memory)
}

#[test]
fn streamed_illuminance_equals_the_in_memory_integral() {
    let dir = tempfile::tempdir().unwrap();
    let compressions = [
        ("none", Compression::Uncompressed),
        ("zip", Compression::ZIP16),
        ("zips", Compression::ZIP1),
        ("piz", Compression::PIZ),
        ("rle", Compression::RLE),
    ];
    for h in [1usize, 2, 3, 7, 16, 17, 33, 64, 101] {
        for (name, compression) in compressions {
            for half in [false, true] {
                let path = dir.path().join(format!("sky_{h}_{name}_{half}.exr"));
                write_rgb(&path, 2 * h, h, compression, half);
                for method in IlluminanceMethod::ALL {
                    let (s, m) = both(&path, method);
                    let rel = if m == 0.0 { s.abs() } else { (s / m - 1.0).abs() };
                    assert!(rel <= 1e-12, "{}: {method} streamed {s} vs in memory {m}", path.display());
                    assert_eq!(s.to_bits(), m.to_bits(), "{}: {method}", path.display());
                }
            }
        }
    }
}

#[test]
fn lagarde_streams_panoramas_that_are_not_two_to_one_and_exact_refuses_them() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wide.exr");
    write_rgb(&path, 50, 17, Compression::ZIP16, false);
    let (s, m) = both(&path, IlluminanceMethod::Lagarde2016);
    assert_eq!(s.to_bits(), m.to_bits());
    let err = streamed_illuminance(&path, IlluminanceMethod::Exact).unwrap_err();
    assert!(matches!(err, PhotometryError::NotEquirectangular { width: 50, height: 17, .. }), "{err}");
    // The CLI names the file and suggests the method that takes any shape.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_luxcheck")).arg("illuminance").arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("wide.exr") && text.contains("lagarde2016"), "{text}");
}

#[test]
fn a_lone_y_channel_and_extra_channels_stream_like_the_in_memory_read() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (34usize, 17usize);
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let plane = |c: usize| FlatSamples::F32((0..w * h).map(|i| value(i % w, i / w, c, h)).collect());
    // Y only (read as grey).
    let grey = dir.path().join("grey.exr");
    let y = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new("Y", plane(0))]));
    Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, y))
        .write()
        .to_file(&grey)
        .unwrap();
    // R, G, B with alpha and a depth channel interleaved in the file's sorted order.
    let extra = dir.path().join("extra.exr");
    let list = AnyChannels::sort(SmallVec::from_vec(vec![
        AnyChannel::new("A", plane(1)),
        AnyChannel::new("B", plane(2)),
        AnyChannel::new("G", plane(1)),
        AnyChannel::new("R", plane(0)),
        AnyChannel::new("Z", plane(2)),
    ]));
    Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, list))
        .write()
        .to_file(&extra)
        .unwrap();
    for path in [&grey, &extra] {
        for method in IlluminanceMethod::ALL {
            let (s, m) = both(path, method);
            assert_eq!(s.to_bits(), m.to_bits(), "{}: {method}", path.display());
        }
    }
}

#[test]
fn non_finite_pixels_in_the_upper_hemisphere_fall_back_to_the_whole_read_and_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (32usize, 16usize);
    let write = |path: &Path, bad_row: usize| {
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let r = if p.y() == bad_row && p.x() == 5 { f32::NAN } else { value(p.x(), p.y(), 0, h) };
            (r, value(p.x(), p.y(), 1, h), value(p.x(), p.y(), 2, h))
        });
        let encoding = Encoding {
            compression: Compression::ZIP16,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        };
        Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, channels))
            .write()
            .to_file(path)
            .unwrap();
    };
    let upper = dir.path().join("nan_upper.exr");
    write(&upper, 3);
    assert!(streamed_illuminance(&upper, IlluminanceMethod::Exact).unwrap().is_none());
    let err = read_image(&upper).unwrap_err().to_string();
    assert!(err.contains("nan_upper.exr") && err.contains("row 3"), "{err}");
    // A NaN in the ground is not in any integrated row (here in the same 16-row ZIP block as
    // the sky): streaming never integrates or checks it.
    let lower = dir.path().join("nan_lower.exr");
    write(&lower, 12);
    assert!(read_image(&lower).is_err());
    let e = streamed_illuminance(&lower, IlluminanceMethod::Exact).unwrap().unwrap();
    assert!(e.illuminance_lux.is_finite() && e.illuminance_lux > 0.0);
}

#[test]
fn the_cli_streams_and_names_the_file_in_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cli.exr");
    write_rgb(&path, 64, 32, Compression::Uncompressed, false);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_luxcheck"))
        .args(["--json", "illuminance"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (_, m) = both(&path, IlluminanceMethod::Exact);
    assert_eq!(json["illuminance_lux"].as_f64().unwrap(), m);
    // A truncated file: the error names it.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.exr");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_luxcheck"))
        .arg("illuminance")
        .arg(&cut)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cut.exr"), "{err}");
}

#[test]
fn tiled_files_are_not_streamed_and_the_cli_reads_them_whole() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64usize, 32usize);
    let path = dir.path().join("tiled.exr");
    let channels =
        SpecificChannels::rgb(|p: Vec2<usize>| (value(p.x(), p.y(), 0, h), value(p.x(), p.y(), 1, h), value(p.x(), p.y(), 2, h)));
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::Tiles(Vec2(16, 16)),
        line_order: LineOrder::Increasing,
    };
    Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, channels))
        .write()
        .to_file(&path)
        .unwrap();
    assert!(open_row_stream(&path).unwrap().is_none());
    assert!(streamed_illuminance(&path, IlluminanceMethod::Exact).unwrap().is_none());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_luxcheck"))
        .args(["--json", "illuminance"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let image = read_image(&path).unwrap();
    let e = upper_hemisphere_illuminance(image.pixels.view(), image.colourspace.luminance_weights(), IlluminanceMethod::Exact)
        .unwrap();
    assert_eq!(json["illuminance_lux"].as_f64().unwrap(), e);
}
