//! Every value of the colour-hdri oracle (`tests/fixtures/colour_hdri_reference.json`,
//! computed with colour-science 0.4.7 / colour-hdri 0.2.6 — see `tests/fixtures/README.md`)
//! reproduced by luxcheck's photometry to 1e-9 relative.
//!
//! Tolerance: 1e-9 relative is the project's compat-mode contract. Both sides are f64 maths
//! on the same inputs, so agreement is expected to ~1e-15; 1e-9 leaves room for a different
//! summation order over up to 2²² pixels (≈ n·ε ≈ 1e-9 worst case) and nothing more.

mod common;

use luxcheck::photometry::exposure::{self, CameraExposure, LensParameters};
use luxcheck::photometry::hemisphere::{calibration_scale, row_luminance_sums, upper_hemisphere_illuminance};
use luxcheck::photometry::PhotometryError;
use luxcheck::photometry::{Colourspace, IlluminanceMethod};
use ndarray::Array3;
use serde_json::Value;

const REL_TOL: f64 = 1e-9;

fn oracle() -> Value {
    let path = common::root().join("tests/fixtures/colour_hdri_reference.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// Relative error, with exact zero matching only zero.
fn assert_rel(what: &str, got: f64, expected: f64, tol: f64) {
    if expected == 0.0 {
        assert_eq!(got, 0.0, "{what}: got {got}, expected exactly 0");
        return;
    }
    let rel = (got / expected - 1.0).abs();
    assert!(
        rel <= tol,
        "{what}: got {got:e}, expected {expected:e}, relative error {rel:e} > {tol:e}"
    );
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("oracle field `{key}` missing in {v}"))
}

#[test]
fn luminance_weights_match_colour_science() {
    let oracle = oracle();
    let table = oracle["luminance_weights"].as_object().unwrap();
    assert!(table.len() >= 6);
    for (name, expected) in table {
        let cs: Colourspace = name.parse().unwrap();
        let got = cs.luminance_weights();
        for c in 0..3 {
            let e = expected[c].as_f64().unwrap();
            // Weights are O(0.1): compare absolutely at 1e-12 (ACES2065-1's blue weight is negative).
            assert!((got[c] - e).abs() < 1e-12, "{name}[{c}]: {} vs {e}", got[c]);
        }
    }
}

#[test]
fn exposure_model_matches_colour_hdri() {
    let oracle = oracle();
    let cases = oracle["exposure"].as_array().unwrap();
    assert!(cases.len() >= 7);
    for (n, case) in cases.iter().enumerate() {
        let input = &case["input"];
        let focal_length = num(input, "focal_length_m");
        let image_distance = num(input, "image_distance_m");
        if let Some(u) = input.get("focus_distance_m").and_then(Value::as_f64) {
            let i = exposure::image_distance(focal_length, u).unwrap();
            assert_rel(&format!("case {n} image distance"), i, image_distance, REL_TOL);
        }
        let cam = CameraExposure {
            f_number: num(input, "f_number"),
            exposure_time: num(input, "exposure_time"),
            iso: num(input, "iso"),
            focal_length,
            image_distance,
            flare: num(input, "H_f"),
            lens: LensParameters {
                transmission: num(input, "transmission"),
                vignetting: num(input, "vignetting"),
                off_axis_deg: num(input, "off_axis_deg"),
            },
        };
        cam.validate().unwrap();
        let l = num(input, "luminance");
        let check = |what: &str, got: f64| assert_rel(&format!("case {n} {what}"), got, num(case, what), REL_TOL);
        check("q", cam.q());
        check("focal_plane_exposure", cam.focal_plane_exposure(l));
        check("normalised_exposure", cam.normalised_exposure(l));
        check("ev100", cam.ev100());
        check("saturation_luminance", cam.saturation_luminance());
        check(
            "lagarde2014_scale",
            exposure::lagarde2014_exposure_scale(cam.ev100(), cam.lens),
        );
        check(
            "average_luminance",
            exposure::average_luminance(cam.f_number, cam.exposure_time, cam.iso, exposure::METER_K_REFLECTED),
        );
        check(
            "average_illuminance",
            exposure::average_illuminance(cam.f_number, cam.exposure_time, cam.iso, exposure::METER_C_INCIDENT),
        );
        // colour-hdri's EV conversions (exposure_value_to_luminance = K 2^EV / S, and the
        // illuminance and inverse forms) at S = 100 turn EV100 into the same averages; the
        // mutation campaign (docs/validation/mutants.md) found them untested.
        check("average_luminance", exposure::exposure_value_to_luminance(cam.ev100(), 100.0, exposure::METER_K_REFLECTED));
        check("average_illuminance", exposure::exposure_value_to_illuminance(cam.ev100(), 100.0, exposure::METER_C_INCIDENT));
        check("ev100", exposure::luminance_to_exposure_value(num(case, "average_luminance"), 100.0, exposure::METER_K_REFLECTED));
        check("ev100", exposure::illuminance_to_exposure_value(num(case, "average_illuminance"), 100.0, exposure::METER_C_INCIDENT));
        // The gain/offset form used for whole images agrees with the direct formula.
        let direct = cam.normalised_exposure(l);
        assert_rel(
            &format!("case {n} gain form"),
            cam.luminance_gain() * l + cam.flare_offset(),
            direct,
            1e-12,
        );
    }
}

/// The oracle's "pattern": P(j, k, c) = 1 + 0.5 sin(2πk/w) + 0.25 cos(πj/h) + 0.1c, in f64
/// as numpy made it (rounding it to f32 moves E_v by ~2e-9 relative, more than the tolerance).
fn pattern(height: usize, width: usize) -> Array3<f64> {
    use std::f64::consts::PI;
    Array3::from_shape_fn((height, width, 3), |(j, k, c)| {
        1.0 + 0.5 * (2.0 * PI * k as f64 / width as f64).sin()
            + 0.25 * (PI * j as f64 / height as f64).cos()
            + 0.1 * c as f64
    })
}

#[test]
fn synthetic_hemisphere_illuminance_matches_colour_hdri() {
    let oracle = oracle();
    let cases = oracle["hemisphere_synthetic"].as_array().unwrap();
    assert!(cases.len() >= 16);
    let mut checked = 0;
    for case in cases {
        let (h, w) = (num(case, "height") as usize, num(case, "width") as usize);
        let img = match case["image"].as_str().unwrap() {
            "ones" => Array3::<f64>::ones((h, w, 3)),
            "pattern" => pattern(h, w),
            other => panic!("unknown oracle image {other}"),
        };
        for (key, method, cs) in [
            ("lagarde2016", IlluminanceMethod::Lagarde2016, Colourspace::Srgb),
            ("exact", IlluminanceMethod::Exact, Colourspace::Srgb),
            (
                "lagarde2016_acescg",
                IlluminanceMethod::Lagarde2016,
                Colourspace::AcesCg,
            ),
            ("exact_acescg", IlluminanceMethod::Exact, Colourspace::AcesCg),
        ] {
            let Some(expected) = case.get(key).and_then(Value::as_f64) else {
                continue;
            };
            let weights = cs.luminance_weights();
            let got = if method.requires_equirectangular() && w != 2 * h {
                // The oracle also integrates the seed's 2048×1024 (h > w) array as if it spanned
                // the sphere; luxcheck refuses that shape for `exact` (it is not a 2:1
                // panorama), so check the refusal and the row-band maths underneath it.
                let err = upper_hemisphere_illuminance(img.view(), weights, method).unwrap_err();
                assert!(matches!(err, PhotometryError::NotEquirectangular { .. }), "{err}");
                let rows = method.row_weights(h, w);
                let sums = row_luminance_sums(img.view(), weights, &rows);
                sums.iter().zip(&rows).map(|(s, r)| s * r).sum()
            } else {
                upper_hemisphere_illuminance(img.view(), weights, method).unwrap()
            };
            assert_rel(&format!("{} {h}×{w} {key}", case["image"]), got, expected, REL_TOL);
            checked += 1;
        }
    }
    assert!(checked >= 40, "only {checked} oracle values checked");
}

#[test]
fn calibration_of_ones_matches_colour_hdri() {
    let oracle = oracle();
    let ones = Array3::<f32>::ones((4, 8, 3));
    let c = calibration_scale(
        ones.view(),
        Colourspace::Srgb.luminance_weights(),
        IlluminanceMethod::Lagarde2016,
        500.0,
    )
    .unwrap();
    assert_rel(
        "calibration ones 4×8 at 500 lx",
        c.scale,
        num(&oracle, "calibration_ones_4x8_500lx"),
        REL_TOL,
    );
}

#[test]
fn real_hdri_illuminance_matches_colour_hdri() {
    let Some(data) = common::shared_data_or_skip("real_hdri_illuminance_matches_colour_hdri") else {
        return;
    };
    let oracle = oracle();
    let cases = oracle["hemisphere_real"].as_array().unwrap();
    let weights = Colourspace::Srgb.luminance_weights();
    let mut failures = Vec::new();
    for case in cases {
        let file = data.join(case["file"].as_str().unwrap());
        let image = luxcheck::image::read_image(&file).unwrap();
        assert_eq!(
            (image.height(), image.width()),
            (num(case, "height") as usize, num(case, "width") as usize)
        );
        let px = image.pixels.view();
        let lag = upper_hemisphere_illuminance(px, weights, IlluminanceMethod::Lagarde2016).unwrap();
        let exact = upper_hemisphere_illuminance(px, weights, IlluminanceMethod::Exact).unwrap();
        let scale = 10000.0 / lag;
        let max_y = image
            .pixels
            .outer_iter()
            .flat_map(|row| {
                row.outer_iter()
                    .map(|p| (weights[0] * p[0] as f64 + weights[1] * p[1] as f64 + weights[2] * p[2] as f64) * scale)
                    .collect::<Vec<_>>()
            })
            .fold(f64::MIN, f64::max);
        for (what, got, expected) in [
            ("lagarde2016", lag, num(case, "lagarde2016")),
            ("exact", exact, num(case, "exact")),
            (
                "calibrated max luminance at 10000 lx",
                max_y,
                num(case, "calibrated_max_luminance_at_10000lx"),
            ),
        ] {
            let rel = (got / expected - 1.0).abs();
            eprintln!(
                "{:<45} {what:<38} {got:.15e} {expected:.15e} {rel:.2e}",
                case["file"].as_str().unwrap()
            );
            if rel > REL_TOL {
                failures.push(format!("{} {what}: {got} vs {expected} ({rel:e})", file.display()));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
