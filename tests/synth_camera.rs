//! Simulated camera: ISO 12232 prediction per pixel, reproducibility, and recovery of each
//! injected fault. Predictions are written out from the formulas here, not taken from the
//! simulator.
mod common;

use std::f64::consts::PI;

use luxcheck::geometry::{render_view, CameraModel, Projection, View};
use luxcheck::photometry::CameraExposure;
use luxcheck::synth::camera::rggb_colour;
use luxcheck::synth::scenes::{Scene, SunDisc};
use luxcheck::synth::{simulate_frame, Faults, NdFilter, Sensor};

fn camera() -> CameraModel {
    CameraModel {
        projection: Projection::Rectilinear,
        focal_length_mm: 24.0,
        sensor_width_mm: 36.0,
        sensor_height_mm: 24.0,
        width: 120,
        height: 80,
        view: View::new(10.0, 25.0, 0.0),
    }
}

/// f/8, 1/125 s, ISO 100, F = 24 mm focused at 5 m.
fn exposure() -> CameraExposure {
    let mut e = CameraExposure::with_defaults(8.0, 1.0 / 125.0, 100.0);
    e.focal_length = 0.024;
    e.image_distance = 1.0 / (1.0 / 0.024 - 1.0 / 5.0);
    e
}

/// ISO 12232:2019 H_SBS written out: q = π T f_v cos⁴θ / 4, H = q L t F² / (A² i²) + H_f,
/// H_SBS = H S / 78.
fn iso_h_sbs(l: f64, t_lens: f64, flare: f64) -> f64 {
    let q = PI * t_lens * 0.98 * 10f64.to_radians().cos().powi(4) / 4.0;
    let (f, u) = (0.024, 5.0);
    let i = 1.0 / (1.0 / f - 1.0 / u);
    (q * l * (1.0 / 125.0) * f * f / (64.0 * i * i) + flare) * 100.0 / 78.0
}

fn uniform(l: f64) -> luxcheck::Image {
    Scene::Uniform { luminance: l }.render(64).unwrap()
}

#[test]
fn noise_free_uniform_frame_matches_iso_12232_per_pixel() {
    // 5000 cd/m²: H_SBS ≈ 0.49. The simulator's noise-free f64 H_SBS must match the formula to
    // 1e-6 relative (f32 storage of L is exact for 5000), and each DN must be the rounded
    // black + H_SBS (white − black): |DN − expected| ≤ 0.5 (+1e-6 for float ties).
    let sensor = Sensor::default();
    let frame = simulate_frame(&uniform(5000.0), &camera(), &exposure(), &sensor, &Faults::none(), 2, 7).unwrap();
    let expected = iso_h_sbs(5000.0, 0.9, 0.0);
    assert!(expected > 0.3 && expected < 0.7, "{expected}");
    let range = (sensor.white_level - sensor.black_level) as f64;
    for ((y, x), &h) in frame.normalised_exposure.indexed_iter() {
        assert!((h / expected - 1.0).abs() < 1e-6, "({x},{y}): {h} vs {expected}");
        let dn = frame.data[y * frame.width + x] as f64;
        let want = sensor.black_level as f64 + expected * range;
        assert!((dn - want).abs() <= 0.5 + 1e-6, "({x},{y}): DN {dn} vs {want}");
    }
}

#[test]
fn seeded_frames_are_bit_reproducible_and_seed_dependent() {
    let scene = uniform(3000.0);
    let run = |seed| simulate_frame(&scene, &camera(), &exposure(), &Sensor::default(), &Faults::default(), 1, seed).unwrap().data;
    let a = run(42);
    assert_eq!(a, run(42), "same seed, same bits");
    // Same result on one thread (one RNG stream per row, not per thread).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    assert_eq!(a, pool.install(|| run(42)));
    let b = run(43);
    assert_ne!(a, b);
    // Noise has the configured statistics: shot + read noise in DN, σ = √(e + r²)·range/FW.
    let sensor = Sensor::default();
    let e = iso_h_sbs(3000.0, 0.9, 0.0) * sensor.full_well_electrons;
    let range = (sensor.white_level - sensor.black_level) as f64;
    let sigma_dn = (e + 9.0).sqrt() * range / sensor.full_well_electrons;
    let mean = a.iter().map(|&v| v as f64).sum::<f64>() / a.len() as f64;
    let var = a.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / (a.len() - 1) as f64;
    // 9600 samples: the sample σ is within ~1.5 % (1σ) of the truth; 6 % covers 4σ plus the
    // quantisation variance (1/12 DN², negligible at σ ≈ 49 DN).
    assert!((var.sqrt() / sigma_dn - 1.0).abs() < 0.06, "σ {} vs {sigma_dn}", var.sqrt());
}

/// Clipped-luminance ratio Σ min(pred, 1) / Σ min(raw, 1) over all sites: pred from the ISO
/// formula applied to the view the harness would render, raw from the DNs.
fn clipped_ratio(scene: &luxcheck::Image, cam: &CameraModel, data: &[u16], sensor: &Sensor) -> f64 {
    let (view, valid) = render_view(scene, cam);
    let range = (sensor.white_level - sensor.black_level) as f64;
    let (mut p, mut r) = (0.0, 0.0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            if !valid[[y, x]] {
                continue;
            }
            let l = view.pixels[[y, x, rggb_colour(y, x)]] as f64;
            p += iso_h_sbs(l, 0.9, 0.0).min(1.0);
            r += ((data[y * cam.width + x] as f64 - sensor.black_level as f64) / range).min(1.0);
        }
    }
    p / r
}

#[test]
fn injected_bias_is_recovered_by_a_clipped_luminance_comparison() {
    // Sky + real-size sun in view (clipped in both), noisy frame, bias 1/1.14: the ratio must
    // come out 1.14 within 0.5 %. The clipped sun pixels pull the ratio towards 1 by their
    // (tiny) share; noise averages out over 9600 sites.
    let sun = SunDisc::new(1.6e9, 65.0, 10.0);
    let scene = Scene::Sun { sky_luminance: 5000.0, sun }.render(512).unwrap();
    let cam = camera();
    let faults = Faults {
        bias: 1.0 / 1.14,
        ..Faults::default()
    };
    let sensor = Sensor::default();
    let frame = simulate_frame(&scene, &cam, &exposure(), &sensor, &faults, 4, 3).unwrap();
    let ratio = clipped_ratio(&scene, &cam, &frame.data, &sensor);
    assert!((ratio / 1.14 - 1.0).abs() < 0.005, "ratio {ratio}");
    // And without the bias the same comparison finds nothing.
    let frame = simulate_frame(&scene, &cam, &exposure(), &sensor, &Faults::default(), 4, 3).unwrap();
    let ratio = clipped_ratio(&scene, &cam, &frame.data, &sensor);
    assert!((ratio - 1.0).abs() < 0.005, "ratio {ratio}");
}

#[test]
fn each_fault_changes_the_frame_as_its_model_says() {
    let scene = uniform(5000.0);
    let cam = camera();
    let sensor = Sensor::default();
    let base = iso_h_sbs(5000.0, 0.9, 0.0);
    let h = |faults: Faults| simulate_frame(&scene, &cam, &exposure(), &sensor, &faults, 1, 1).unwrap();

    // Lens transmission 0.8 instead of 0.9: everything × 8/9 (1e-6).
    let f = h(Faults { transmission: Some(0.8), ..Faults::none() });
    assert!((f.normalised_exposure[[40, 60]] / iso_h_sbs(5000.0, 0.8, 0.0) - 1.0).abs() < 1e-6);

    // Flare H_f = 0.001 lx·s adds H_f·S/78 everywhere (1e-6).
    let f = h(Faults { flare_lux_seconds: 0.001, ..Faults::none() });
    assert!((f.normalised_exposure[[5, 5]] / iso_h_sbs(5000.0, 0.9, 0.001) - 1.0).abs() < 1e-6);

    // cos⁴ vignetting: at the corner pixel centre, θ = atan(r/f) from the sensor geometry.
    let f = h(Faults { cos4_vignetting: true, ..Faults::none() });
    let (u, v): (f64, f64) = ((0.5 - 60.0) * 0.3, (40.0 - 0.5) * 0.3);
    let theta = (u.hypot(v) / 24.0f64).atan();
    assert!((f.normalised_exposure[[0, 0]] / (base * theta.cos().powi(4)) - 1.0).abs() < 1e-6);

    // ND 3 stops with flat-field c = 0.1: centre × 1/8, corner × (1 + 0.1 r²), r → 1.
    let f = h(Faults { nd: Some(NdFilter { stops: 3.0, flat_field_c: 0.1 }), ..Faults::none() });
    let r2 = (59.5f64.powi(2) + 39.5f64.powi(2)) / (60.0f64.powi(2) + 40.0f64.powi(2));
    assert!((f.normalised_exposure[[0, 0]] / (base / 8.0 * (1.0 + 0.1 * r2)) - 1.0).abs() < 1e-6);

    // Early clipping at 30 % of saturation: no DN above black + 0.3 (white − black).
    let f = h(Faults { early_clip: Some(0.3), ..Faults::none() });
    let cap = sensor.black_level as f64 + 0.3 * (sensor.white_level - sensor.black_level) as f64;
    assert!(f.data.iter().all(|&d| d as f64 <= cap.round()));
    assert!(f.data.iter().any(|&d| d as f64 >= cap.round() - 1.0));

    // Overexposure clips at the white level.
    let f = simulate_frame(&uniform(50_000.0), &cam, &exposure(), &sensor, &Faults::default(), 1, 1).unwrap();
    assert!(f.data.iter().all(|&d| d == sensor.white_level));
}

#[test]
fn fisheye_pixels_outside_the_image_circle_are_black() {
    let mut cam = camera();
    cam.projection = Projection::Equisolid;
    cam.focal_length_mm = 8.0;
    cam.sensor_width_mm = 24.0;
    cam.sensor_height_mm = 24.0;
    cam.width = 60;
    cam.height = 60;
    let sensor = Sensor::default();
    let f = simulate_frame(&uniform(5000.0), &cam, &exposure(), &sensor, &Faults::none(), 2, 1).unwrap();
    assert!(!f.valid[[0, 0]] && f.valid[[30, 30]]);
    assert_eq!(f.data[0], sensor.black_level);
    assert!(f.data[30 * 60 + 30] > sensor.black_level + 1000);
}

#[test]
fn bad_parameters_are_named_errors() {
    let scene = uniform(1.0);
    let bad = Faults { bias: 0.0, ..Faults::none() };
    let err = simulate_frame(&scene, &camera(), &exposure(), &Sensor::default(), &bad, 1, 1).unwrap_err().to_string();
    assert!(err.contains("faults.bias"), "{err}");
    let mut cam = camera();
    cam.focal_length_mm = -1.0;
    let err = simulate_frame(&scene, &cam, &exposure(), &Sensor::default(), &Faults::none(), 1, 1).unwrap_err().to_string();
    assert!(err.contains("focal_length_mm"), "{err}");
    let sensor = Sensor { white_level: 100, black_level: 200, ..Sensor::default() };
    let err = simulate_frame(&scene, &camera(), &exposure(), &sensor, &Faults::none(), 1, 1).unwrap_err().to_string();
    assert!(err.contains("white_level"), "{err}");
}
