//! `luxcheck synth` end to end: the folder it writes, the manifest schema, the DNGs as rawler
//! reads them, the truth sidecar, reproducibility and bad input.
mod common;

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

use common::run_luxcheck;
use serde::Deserialize;

/// The harness's manifest schema (design doc), strict: unknown keys are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    capture: Capture,
}
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Capture {
    id: String,
    hdri: String,
    colourspace: String,
    lux: f64,
    meter_class: Option<String>,
    frames: Vec<Frame>,
}
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Frame {
    raw: String,
    f_number: Option<f64>,
    exposure_time: Option<f64>,
    iso: Option<f64>,
    nd_stops: Option<f64>,
    view: BTreeMap<String, f64>,
    lens: Lens,
}
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Lens {
    projection: String,
    focal_length_mm: f64,
    sensor_width_mm: f64,
    sensor_height_mm: f64,
    transmission: Option<f64>,
    vignetting: Option<f64>,
    off_axis_deg: Option<f64>,
    focus_distance_m: Option<f64>,
}

fn read_raw(path: &Path) -> (Vec<u16>, usize, usize, f64, f64, u16) {
    let src = rawler::rawsource::RawSource::new(path).unwrap();
    let decoder = rawler::get_decoder(&src).unwrap();
    let meta = decoder.raw_metadata(&src, &Default::default()).unwrap();
    let raw = decoder.raw_image(&src, &Default::default(), false).unwrap();
    let t = meta.exif.exposure_time.unwrap();
    let n = meta.exif.fnumber.unwrap();
    let data = match raw.data {
        rawler::RawImageData::Integer(v) => v,
        rawler::RawImageData::Float(_) => panic!("expected integer samples"),
    };
    (data, raw.width, raw.height, t.n as f64 / t.d as f64, n.n as f64 / n.d as f64, meta.exif.iso_speed_ratings.unwrap())
}

#[test]
fn synth_writes_a_capture_the_harness_schema_accepts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let (code, stdout, stderr) = run_luxcheck([
        "--json", "synth", "-o", out.to_str().unwrap(), "--scene", "uniform", "--luminance", "5000",
        "--height", "64", "--view", "0,20,0", "--view", "90,45,10", "--frame-size", "90,60",
        "--meter-class", "B", "--bias", "0.8771929824561404", "--seed", "9",
    ]);
    assert_eq!(code, 0, "{stderr}");
    for f in ["scene.exr", "capture.toml", "truth.json", "frames/frame_00.dng", "frames/frame_01.dng"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let manifest: Manifest = toml::from_str(&std::fs::read_to_string(out.join("capture.toml")).unwrap()).unwrap();
    let c = &manifest.capture;
    assert_eq!(c.id, "synthetic-uniform");
    assert_eq!(c.hdri, "scene.exr");
    assert_eq!(c.colourspace, "sRGB");
    assert_eq!(c.meter_class.as_deref(), Some("B"));
    // Metered lux = exact truth πL (no meter error injected): 1e-12.
    assert!((c.lux / (PI * 5000.0) - 1.0).abs() < 1e-12);
    assert_eq!(c.frames.len(), 2);
    assert_eq!(c.frames[1].view["yaw_deg"], 90.0);
    assert_eq!(c.frames[1].view["roll_deg"], 10.0);
    assert_eq!(c.frames[0].lens.projection, "rectilinear");
    assert_eq!((c.frames[0].lens.sensor_width_mm, c.frames[0].lens.sensor_height_mm), (36.0, 24.0));
    assert!(c.frames[0].f_number.is_none() && c.frames[0].exposure_time.is_none() && c.frames[0].iso.is_none());
    assert!(c.frames[0].lens.transmission.is_none() && c.frames[0].lens.vignetting.is_none() && c.frames[0].lens.off_axis_deg.is_none());
    assert_eq!(c.frames[0].nd_stops, Some(0.0));
    let (f, lens) = (&c.frames[0], &c.frames[0].lens);

    // stdout is the truth as JSON; truth.json says the same.
    let truth: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth, file);
    assert_eq!(truth["faults"]["bias"], 0.8771929824561404);
    assert_eq!(truth["seed"], 9);

    // The DNG as rawler reads it: Exif settings, and the mean DN equals the ISO 12232
    // prediction for the biased camera (noise averages out over 5400 sites: 0.2 %).
    let (data, w, h, t, n, iso) = read_raw(&out.join(&f.raw));
    assert_eq!((w, h), (90, 60));
    let frame_truth = &truth["frames"][0];
    // The Exif rational may be stored with another denominator: same time to 1e-12.
    assert!((t / frame_truth["exposure_time"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert_eq!((n, iso), (8.0, 100));
    let q = PI * 0.9 * 0.98 * 10f64.to_radians().cos().powi(4) / 4.0;
    let fl = lens.focal_length_mm / 1000.0;
    let i = 1.0 / (1.0 / fl - 1.0 / lens.focus_distance_m.unwrap());
    let h_sbs = q * 5000.0 * t * fl * fl / (n * n * i * i) * iso as f64 / 78.0 / 1.14;
    let (black, white) = (truth["sensor"]["black_level"].as_f64().unwrap(), truth["sensor"]["white_level"].as_f64().unwrap());
    let mean = data.iter().map(|&v| v as f64).sum::<f64>() / data.len() as f64;
    let measured = (mean - black) / (white - black);
    assert!((measured / h_sbs - 1.0).abs() < 2e-3, "{measured} vs {h_sbs}");
    // Auto exposure put the sky well inside the range, and the sidecar predicts the 14 % bias.
    assert!(h_sbs > 0.3 && h_sbs < 0.8, "{h_sbs}");
    let expected_ratio = frame_truth["expected_clipped_ratio"].as_f64().unwrap();
    assert!((expected_ratio / 1.14 - 1.0).abs() < 1e-5, "{expected_ratio}");
}

#[test]
fn synth_runs_are_reproducible_file_for_file() {
    let dir = tempfile::tempdir().unwrap();
    let args = |o: &Path| {
        vec![
            "--quiet".to_string(), "synth".into(), "-o".into(), o.to_str().unwrap().into(), "--scene".into(), "sun".into(),
            "--height".into(), "128".into(), "--view".into(), "-90,50,0".into(), "--frame-size".into(), "60,40".into(),
        ]
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    assert_eq!(run_luxcheck(args(&a)).0, 0);
    let (code, _, stderr) = run_luxcheck(args(&b));
    assert_eq!(code, 0);
    assert!(stderr.is_empty(), "--quiet prints nothing: {stderr}");
    for f in ["capture.toml", "truth.json", "frames/frame_00.dng"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    // The EXR writer's attribute order is not fixed (the `exr` crate keeps them in a hash
    // map), so compare what the file holds rather than its bytes.
    let (ia, ib) = (luxcheck::image::read_image(&a.join("scene.exr")).unwrap(), luxcheck::image::read_image(&b.join("scene.exr")).unwrap());
    assert!(ia.pixels == ib.pixels && ia.attributes == ib.attributes);
}

#[test]
fn synth_hdri_clip_and_meter_error_are_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let (code, stdout, stderr) = run_luxcheck([
        "--json", "synth", "-o", out.to_str().unwrap(), "--scene", "cie-clear", "--height", "64",
        "--view", "0,30,0", "--frame-size", "30,20", "--hdri-clip", "20000", "--meter-error", "0.05", "--no-noise",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let truth: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let exact = truth["exact_lux"].as_f64().unwrap();
    assert!((truth["metered_lux"].as_f64().unwrap() / (exact * 1.05) - 1.0).abs() < 1e-12);
    assert!(truth["hdri_clipped_fraction"].as_f64().unwrap() > 0.0);
    assert_eq!(truth["exact_lux_method"], "gauss-legendre");
    assert!(truth["faults"]["noise"] == false);
}

#[test]
fn synth_bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x");
    let (code, _, stderr) = run_luxcheck(["synth", "-o", o.to_str().unwrap(), "--view", "1,2"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--view") && stderr.contains("YAW,PITCH,ROLL"), "{stderr}");
    let (code, _, stderr) = run_luxcheck(["synth", "-o", o.to_str().unwrap(), "--scene", "gradient", "--gradient-a", "1", "--gradient-b", "5", "--height", "16"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("gradient.a"), "{stderr}");
    let (code, _, stderr) = run_luxcheck(["synth", "-o", o.to_str().unwrap(), "--hdri", "/nonexistent.exr", "--lux", "1000"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("nonexistent.exr"), "{stderr}");
}

#[test]
fn synth_from_a_real_panorama_calibrates_it_to_the_given_lux() {
    // --hdri: a gradient panorama in arbitrary units, declared to give 20000 lx. The truth's
    // exact E is the given lux, and the written HDRI calibrated by `exact` must need the scale
    // truth.expected_calibration_scale = lux / E(written) — checked here from the file itself.
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("pano.exr");
    let img = luxcheck::synth::scenes::Scene::Gradient { a: 3.0, b: 1.0 }.render(64).unwrap();
    luxcheck::image::write_exr(&src, &img, luxcheck::image::ExrSample::Float).unwrap();
    let out = dir.path().join("h");
    let (code, stdout, stderr) = run_luxcheck([
        "--json", "--quiet", "synth", "-o", out.to_str().unwrap(), "--hdri", src.to_str().unwrap(), "--lux", "20000",
        "--view", "0,40,0", "--frame-size", "30,20",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let truth: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(truth["exact_lux"], 20000.0);
    let written = luxcheck::image::read_image(&out.join("scene.exr")).unwrap();
    let e = luxcheck::photometry::hemisphere::upper_hemisphere_illuminance(
        written.pixels.view(),
        luxcheck::Colourspace::Srgb.luminance_weights(),
        luxcheck::IlluminanceMethod::Exact,
    )
    .unwrap();
    // f32 storage of the rescaled pixels: 1e-6.
    assert!((20000.0 / e / truth["expected_calibration_scale"].as_f64().unwrap() - 1.0).abs() < 1e-6);
    // hdri_scale 1e-3: the written file is in relative units, E(written) = 20 "lx".
    assert!((e / 20.0 - 1.0).abs() < 1e-6, "{e}");
}

#[test]
fn synth_half_exr_holds_the_rounded_values_and_overflow_is_an_error() {
    // Half floats: the written HDRI is what the harness reads, so the expected calibration
    // scale is computed from the rounded values (E(written) = 3.14159… × 5000 × 1e-3 to half
    // rounding, 1e-3). A real sun (1.6e9 × 1e-3 > 65504) cannot be stored: an error naming the file.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("h");
    let (code, stdout, stderr) = run_luxcheck([
        "--json", "--quiet", "synth", "-o", out.to_str().unwrap(), "--scene", "uniform", "--luminance", "5000",
        "--height", "32", "--view", "0,40,0", "--frame-size", "30,20", "--exr-half",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let truth: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let scale = truth["expected_calibration_scale"].as_f64().unwrap();
    assert!((scale / 1000.0 - 1.0).abs() < 1e-3, "{scale}");
    let out2 = dir.path().join("s");
    let (code, _, stderr) = run_luxcheck(["--quiet", "synth", "-o", out2.to_str().unwrap(), "--scene", "sun", "--height", "1024", "--view", "0,0,0", "--frame-size", "8,8", "--exr-half"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("scene.exr") && stderr.contains("65504"), "{stderr}");
}

#[test]
fn expected_ratio_accounts_for_the_stated_nd_but_not_its_flat_field() {
    // A 3-stop ND stated in the manifest is part of the prediction (ratio 1 up to f32 rounding
    // of the calibrated view, 1e-6); a +20 % corner flat-field error is not, so the ratio is
    // 1 / mean(1 + 0.2 r²) — with r² averaging ≈ 0.33 over the frame, ≈ 0.94: between 0.9 and 0.99.
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, flat: &str| {
        let out = dir.path().join(name);
        let (code, stdout, stderr) = run_luxcheck([
            "--json", "--quiet", "synth", "-o", out.to_str().unwrap(), "--scene", "uniform", "--height", "32",
            "--view", "0,40,0", "--frame-size", "60,40", "--no-noise", "--nd-stops", "3", "--nd-flat-field", flat,
        ]);
        assert_eq!(code, 0, "{stderr}");
        let manifest = std::fs::read_to_string(out.join("capture.toml")).unwrap();
        assert!(manifest.contains("nd_stops = 3.0"), "{manifest}");
        let truth: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        truth["frames"][0]["expected_clipped_ratio"].as_f64().unwrap()
    };
    let flat = run("a", "0");
    assert!((flat - 1.0).abs() < 1e-6, "{flat}");
    let cornered = run("b", "0.2");
    assert!(cornered > 0.9 && cornered < 0.99, "{cornered}");
}
