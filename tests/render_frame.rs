//! Render frames (`render = …` in a manifest): a renderer's float frame compared with the
//! ISO 12232 prediction. References are analytic: a uniform sky of luminance L has E_v = π L
//! exactly (the `exact` integrator is exact on it), so the calibrated sky is L = lux / π, and
//! the render frames are written from the published formulas — the engine convention
//! `L / (1.2 · 2^EV100)` (Lagarde & de Rousiers 2014 §4.3) and ISO 12232:2019 `H·S/78` —
//! evaluated here by hand, not by luxcheck.

mod common;

use std::path::Path;

use luxcheck::harness::{check_capture, NoImages};
use luxcheck::results::parameters::RunParameters;
use luxcheck::image::{write_exr, ExrSample};
use luxcheck::manifest::{load_manifest, parse_manifest};
use luxcheck::photometry::IlluminanceMethod;
use luxcheck::{Colourspace, Image};
use ndarray::Array3;

/// Calibrated sky luminance, cd/m², and the manifest's lux for it (E_v = π L).
const SKY: f64 = 1000.0;
const W: usize = 60;
const H: usize = 40;
/// ISO 12232 default lens factor q = π/4 · 0.9 · 0.98 · cos⁴10° (design notes).
const Q: f64 = 0.6515748344849076;

fn write(path: &Path, pixels: Array3<f32>) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    write_exr(path, &Image::new(pixels, Colourspace::Srgb), ExrSample::Float).unwrap();
}

/// A folder with a uniform 64×128 panorama (relative value 1.0).
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("scene.exr"), Array3::from_elem((64, 128, 3), 1.0));
    dir
}

/// A grey render whose pixel (y, x) is `value · (1 + 0.02 sin(0.7 x + 1.3 y))` (a texture, so the
/// explanatory models have residuals to fit), and the interior sum the ratio is taken over
/// (luxcheck leaves out the 1-pixel border of the view).
fn textured(value: f64) -> (Array3<f32>, f64) {
    let f = |y: usize, x: usize| value * (1.0 + 0.02 * (0.7 * x as f64 + 1.3 * y as f64).sin());
    let px = Array3::from_shape_fn((H, W, 3), |(y, x, _)| f(y, x) as f32);
    let interior: f64 = (1..H - 1).flat_map(|y| (1..W - 1).map(move |x| (y, x))).map(|(y, x)| px[(y, x, 0)] as f64).sum();
    (px, interior)
}

fn manifest(dir: &Path, frames: &str) -> std::path::PathBuf {
    let text = format!("[capture]\nid = \"r\"\nhdri = \"scene.exr\"\nlux = {}\n{frames}", SKY * std::f64::consts::PI);
    let p = dir.join("capture.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const LENS: &str = "lens = { focal_length_mm = 24, sensor_width_mm = 36, sensor_height_mm = 24, image_distance_m = 0.024 }";

fn run(path: &Path) -> Vec<luxcheck::results::ResultRow> {
    let entries = load_manifest(path);
    let capture = entries.into_iter().next().unwrap().unwrap();
    let params = RunParameters { methods: vec![IlluminanceMethod::Exact], plots: false, mc_samples: 50, ..Default::default() };
    check_capture(&capture, &params, &NoImages, None)
}

#[test]
fn engine_render_reads_q_over_0_65_and_a_render_without_1_2_is_caught_and_named() {
    let dir = folder();
    let ev100 = 10.7;
    let engine = SKY / (1.2 * 2f64.powf(ev100));
    let (good, good_sum) = textured(engine);
    let (bad, bad_sum) = textured(SKY / 2f64.powf(ev100));
    write(&dir.path().join("frames/good.exr"), good);
    write(&dir.path().join("frames/bad.exr"), bad);
    let frame = |f: &str| format!("[[capture.frames]]\nrender = \"frames/{f}\"\nunits = \"saturation\"\nev100 = {ev100}\n{LENS}\n");
    let rows = run(&manifest(dir.path(), &(frame("good.exr") + &frame("bad.exr"))));
    assert_eq!(rows.len(), 2, "{rows:?}");
    // Prediction: every pixel q · L · 100 / (78 · 2^EV100) (ISO 12232 with S = 100, t = 1 s,
    // N² = 2^EV100, F/i = 1); the ratio is its interior sum over the render's.
    let pred = Q * SKY * 100.0 / (78.0 * 2f64.powf(ev100));
    let n = ((H - 2) * (W - 2)) as f64;
    for (row, sum, name) in [(&rows[0], good_sum, "q_0.65"), (&rows[1], bad_sum, "q_0.65+missing_saturation_factor")] {
        assert!(row.error.is_none(), "{:?}", row.error);
        let expected = pred * n / sum;
        // 1e-6: the render is stored as f32 (6e-8) and the sky sum is f64.
        let got = row.clipped_ratio.unwrap();
        assert!((got / expected - 1.0).abs() < 1e-6, "{name}: {got} vs {expected}");
        let convention = row.explain.as_ref().and_then(|e| e.convention.as_ref()).map(|c| c.name.clone());
        assert_eq!(convention.as_deref(), Some(name), "{:?}", row.explain);
    }
    // The factor between the two: exactly 1/1.2 (same texture, no clipping), to f32 rounding.
    let factor = rows[1].clipped_ratio.unwrap() / rows[0].clipped_ratio.unwrap();
    assert!((factor * 1.2 - 1.0).abs() < 1e-6, "{factor}");
    assert_eq!(rows[0].tier.as_deref(), Some("A"));
    assert_eq!(rows[1].tier.as_deref(), Some("C"), "0.835 is 16.5 % off: worse than tier B");
    assert_eq!(rows[1].verdict, "fail");
    let description = &rows[1].explain.as_ref().unwrap().convention.as_ref().unwrap().description;
    assert!(description.contains("1.2"), "{description}");
}

#[test]
fn camera_settings_and_luminance_units_read_one() {
    let dir = folder();
    // ISO 12232: H·S/78 = q L t F² / (N² i²) · S / 78 with F = i (focused at infinity).
    let (n, t, s) = (8.0, 1.0 / 500.0, 100.0);
    let value = Q * SKY * t / (n * n) * s / 78.0;
    let (camera, camera_sum) = textured(value);
    let (lum, lum_sum) = textured(SKY);
    let (rel, rel_sum) = textured(SKY / 250.0);
    write(&dir.path().join("frames/camera.exr"), camera);
    write(&dir.path().join("frames/lum.exr"), lum);
    write(&dir.path().join("frames/rel.exr"), rel);
    let frames = format!(
        "[[capture.frames]]\nrender = \"frames/camera.exr\"\nunits = \"saturation\"\nf_number = {n}\nexposure_time = \"1/500\"\niso = {s}\n{LENS}\n\
         [[capture.frames]]\nrender = \"frames/lum.exr\"\nunits = \"luminance\"\n{LENS}\n\
         [[capture.frames]]\nrender = \"frames/rel.exr\"\nunits = \"relative\"\nscale = 250\n{LENS}\n"
    );
    let rows = run(&manifest(dir.path(), &frames));
    let interior = ((H - 2) * (W - 2)) as f64;
    for (row, expected) in rows.iter().zip([value * interior / camera_sum, SKY * interior / lum_sum, SKY * interior / (rel_sum * 250.0)]) {
        assert!(row.error.is_none(), "{:?}", row.error);
        let got = row.clipped_ratio.unwrap();
        // 1e-6: f32 storage of the render.
        assert!((got / expected - 1.0).abs() < 1e-6, "{:?}: {got} vs {expected}", row.raw);
        assert_eq!(row.frac_sat_raw, Some(0.0));
    }
}

#[test]
fn saturation_render_values_above_one_are_clipped_and_counted() {
    let dir = folder();
    let ev100 = 10.7;
    let (mut px, _) = textured(SKY / (1.2 * 2f64.powf(ev100)));
    // 7 × 5 pixels of a hot spot the renderer did not clip.
    for y in 10..15 {
        for x in 20..27 {
            for c in 0..3 {
                px[(y, x, c)] = 3.0;
            }
        }
    }
    write(&dir.path().join("frames/hot.exr"), px);
    let rows = run(&manifest(dir.path(), &format!("[[capture.frames]]\nrender = \"frames/hot.exr\"\nunits = \"saturation\"\nev100 = {ev100}\n{LENS}\n")));
    let flag = rows[0].flags.iter().find(|f| f.kind.name() == "render_clipped").unwrap_or_else(|| panic!("{:?}", rows[0]));
    assert!(flag.evidence.starts_with(&format!("35 of {}", W * H)), "{}", flag.evidence);
    // Clipped like the prediction: those pixels count as 1.0, i.e. saturated in the render.
    let sat = rows[0].frac_sat_raw.unwrap();
    assert!((sat - 35.0 / ((W - 2) * (H - 2)) as f64).abs() < 1e-12, "{sat}");
}

fn only_error(dir: &Path, frame: &str) -> luxcheck::manifest::ManifestError {
    let text = format!("[capture]\nid = \"r\"\nhdri = \"scene.exr\"\nlux = 1000\n[[capture.frames]]\n{frame}\n{LENS}\n");
    let mut entries = parse_manifest(&dir.join("m.toml"), &text);
    assert_eq!(entries.len(), 1);
    entries.remove(0).expect_err(frame)
}

#[test]
fn render_manifest_errors_name_the_manifest_frame_and_key() {
    let dir = folder();
    write(&dir.path().join("f.exr"), Array3::from_elem((H, W, 3), 0.5));
    std::fs::write(dir.path().join("f.dng"), b"x").unwrap();
    for (frame, key, expected) in [
        ("render = \"f.exr\"\nunits = \"saturation\"\nev100 = 10\nshutter = 1", "capture", "shutter"),
        ("raw = \"f.dng\"\nrender = \"f.exr\"\nunits = \"saturation\"\nev100 = 10", "capture.frames[0].render", "not both"),
        ("render = \"f.exr\"\nev100 = 10", "capture.frames[0].units", "saturation"),
        ("render = \"f.exr\"\nunits = \"kelvin\"\nev100 = 10", "capture", "kelvin"),
        ("render = \"f.exr\"\nunits = \"saturation\"\nf_number = 8\niso = 100", "capture.frames[0].exposure_time", "ev100"),
        ("render = \"f.exr\"\nunits = \"saturation\"", "capture.frames[0].f_number", "ev100"),
        ("render = \"f.exr\"\nunits = \"saturation\"\nev100 = 10\nf_number = 8", "capture.frames[0].f_number", "not both"),
        ("render = \"f.exr\"\nunits = \"relative\"", "capture.frames[0].scale", "relative"),
        ("render = \"f.exr\"\nunits = \"luminance\"\nscale = 2", "capture.frames[0].scale", "only `relative`"),
        ("render = \"f.exr\"\nunits = \"saturation\"\nf_number = 8\nexposure_time = 0.01\niso = 100\nexposure_compensation = 1", "capture.frames[0].exposure_compensation", "ev100"),
        ("raw = \"f.dng\"\nunits = \"saturation\"", "capture.frames[0].units", "render"),
        ("render = \"missing.exr\"\nunits = \"luminance\"", "capture.frames[0].render", "existing file"),
    ] {
        let e = only_error(dir.path(), frame);
        let msg = e.to_string();
        assert!(e.key.starts_with(key), "{frame}: key {} in {msg}", e.key);
        assert!(msg.contains(expected), "{frame}: {msg}");
        assert!(msg.contains("m.toml") && msg.contains("capture `r`"), "{msg}");
    }
}

#[test]
fn non_float_and_nan_render_files_fail_their_row_naming_manifest_frame_and_key() {
    let dir = folder();
    image::RgbImage::from_pixel(W as u32, H as u32, image::Rgb([100, 100, 100])).save(dir.path().join("ldr.png")).unwrap();
    image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_pixel(W as u32, H as u32, image::Rgb([9000, 9000, 9000])).save(dir.path().join("int16.tif")).unwrap();
    let mut nan = image::Rgb32FImage::from_pixel(W as u32, H as u32, image::Rgb([0.5, 0.5, 0.5]));
    nan.put_pixel(3, 2, image::Rgb([f32::NAN, 0.5, 0.5]));
    image::DynamicImage::ImageRgb32F(nan).save_with_format(dir.path().join("nan.tif"), image::ImageFormat::Tiff).unwrap();
    let frames: String = ["ldr.png", "int16.tif", "nan.tif"].iter().map(|f| format!("[[capture.frames]]\nrender = \"{f}\"\nunits = \"luminance\"\n{LENS}\n")).collect();
    let path = manifest(dir.path(), &frames);
    let rows = run(&path);
    assert_eq!(rows.len(), 3, "one bad frame does not stop the others: {rows:?}");
    for (i, (row, what)) in rows.iter().zip(["found PNG", "SampleFormat 1", "non-finite"]).enumerate() {
        assert_eq!(row.verdict, "error");
        let e = row.error.as_deref().unwrap();
        assert!(e.contains(&path.display().to_string()) && e.contains(&format!("capture.frames[{i}].render")), "{e}");
        assert!(e.to_lowercase().contains(&what.to_lowercase()), "{what}: {e}");
    }
}
