//! Analytic scenes: each illuminance method's E against the closed form (or an independent
//! quadrature written in this file), with the tolerance stated and justified per test.
mod common;

use std::f64::consts::PI;

use luxcheck::photometry::hemisphere::upper_hemisphere_illuminance;
use luxcheck::synth::scenes::{sun_disc_illuminance, CieSky, Scene, SunDisc};
use luxcheck::{Colourspace, IlluminanceMethod};

fn e(scene: &Scene, h: usize, method: IlluminanceMethod) -> f64 {
    let img = scene.render(h).unwrap();
    upper_hemisphere_illuminance(img.pixels.view(), Colourspace::Srgb.luminance_weights(), method).unwrap()
}

#[test]
fn uniform_sky_every_method_against_its_closed_form() {
    // Uniform L: exact = πL (f32-exact pixel values; only f64 summation rounding, 1e-12).
    // pixel_centre: midpoint rule Σ sin((2j+1)Δθ) = 1/sin Δθ ⇒ E = πL·Δθ/sin Δθ (even h), 1e-12.
    // lagarde2016: colour-hdri's own value for ones 16×32 is 2.934469165342605 (oracle), 1e-9.
    let l = 4000.0;
    let scene = Scene::Uniform { luminance: l };
    for h in [16usize, 64, 256, 1024] {
        let exact = e(&scene, h, IlluminanceMethod::Exact);
        assert!((exact / (PI * l) - 1.0).abs() < 1e-12, "h={h}: {exact}");
        let dt = PI / h as f64;
        let pc = e(&scene, h, IlluminanceMethod::PixelCentre);
        assert!((pc / (PI * l * dt / dt.sin()) - 1.0).abs() < 1e-12, "h={h}: {pc}");
    }
    let lag = e(&scene, 16, IlluminanceMethod::Lagarde2016);
    assert!((lag / (2.934469165342605 * l) - 1.0).abs() < 1e-9);
    let lag = e(&scene, 1024, IlluminanceMethod::Lagarde2016);
    assert!((lag / (3.138522225447401 * l) - 1.0).abs() < 1e-9);
}

#[test]
fn gradient_sky_exact_matches_pi_a_plus_two_thirds_pi_b() {
    // E = πa + 2πb/3. Pixels hold cos-weighted band means in f32, so exact integration is
    // exact up to f32 storage rounding of each row (≤ 6e-8 relative, averaging down): 2e-7.
    // Odd heights exercise the half horizon row.
    let (a, b) = (3000.0, 2000.0);
    let scene = Scene::Gradient { a, b };
    let truth = PI * a + 2.0 * PI * b / 3.0;
    for h in [7usize, 16, 33, 128, 1000] {
        let exact = e(&scene, h, IlluminanceMethod::Exact);
        assert!((exact / truth - 1.0).abs() < 2e-7, "h={h}: {exact} vs {truth}");
    }
    // lagarde2016 is biased low by about 1/h (design doc): between −3/h and 0 here.
    for h in [16usize, 128, 1024] {
        let rel = e(&scene, h, IlluminanceMethod::Lagarde2016) / truth - 1.0;
        assert!(rel < 0.0 && rel > -3.0 / h as f64, "h={h}: {rel}");
    }
}

#[test]
fn row_values_match_the_rendered_rows() {
    // The sweeps integrate huge panoramas from row values alone; they must be the rows the
    // renderer writes (to f32 rounding).
    for scene in [
        Scene::Gradient { a: 3.0, b: -1.0 },
        Scene::Cie(CieSky {
            sky_type: CieSky::OVERCAST,
            zenith_luminance: 5000.0,
            sun_zenith_deg: 30.0,
            sun_azimuth_deg: 0.0,
            ground_luminance: 900.0,
        }),
    ] {
        let rows = scene.row_values(33).unwrap();
        let img = scene.render(33).unwrap();
        for (j, v) in rows.iter().enumerate() {
            assert!((img.pixels[[j, 5, 1]] as f64 / v - 1.0).abs() < 1e-7);
        }
    }
}

#[test]
fn sun_disc_energy_is_exact_for_subpixel_and_large_suns() {
    // Fully above the horizon: E = π L_sky + π L_s sin²α cos θ_s. The renderer rescales its
    // coverage sum to this, so exact integration must hit it to f32 storage rounding (1e-6
    // relative: the sun pixels carry most of E, each rounded at 6e-8). The rescaling factor
    // itself shows how good the sub-pixel coverage was before it: within 3e-4 for every case
    // here (measured ≤ 1.3e-4; point-sampling misses by up to 100 % for sub-pixel suns).
    for (h, radius) in [(64usize, 0.2666), (256, 0.2666), (1024, 0.2666), (512, 3.0), (128, 0.05)] {
        for zenith in [0.0, 35.0, 80.0] {
            let sun = SunDisc {
                radius_deg: radius,
                luminance: 1.6e9,
                zenith_deg: zenith,
                azimuth_deg: 33.0,
            };
            let scene = Scene::Sun { sky_luminance: 5000.0, sun };
            let truth = PI * 5000.0 + PI * 1.6e9 * radius.to_radians().sin().powi(2) * zenith.to_radians().cos();
            let exact = scene.exact_illuminance();
            assert!((exact.lux / truth - 1.0).abs() < 1e-13);
            let img = scene.render(h).unwrap();
            let corr: f64 = img.attributes["luxcheck:sun_sampling_correction"].parse().unwrap();
            eprintln!("h={h} r={radius} z={zenith}: correction {corr}");
            assert!((corr - 1.0).abs() < 3e-4, "h={h} r={radius} z={zenith}: correction {corr}");
            let got = upper_hemisphere_illuminance(img.pixels.view(), Colourspace::Srgb.luminance_weights(), IlluminanceMethod::Exact).unwrap();
            assert!((got / truth - 1.0).abs() < 1e-6, "h={h} r={radius} z={zenith}: {got} vs {truth}");
        }
    }
}

#[test]
fn straddling_sun_matches_an_independent_brute_force_integral() {
    // A 3° disc centred 1° below the horizon: its visible part's ∫cos θ dω by the library's
    // polar-coordinate quadrature vs a 3000×3000 midpoint grid over the disc's (θ, φ) bounding
    // box written here. The grid's boundary error is ~ (cell/α)·(1/N) ≈ 1e-4 relative; 1e-3.
    let alpha = 3f64.to_radians();
    let ts = 91f64.to_radians();
    let (lib, err) = sun_disc_illuminance(alpha, ts);
    assert!(err < 1e-12 * lib.max(1e-30) + 1e-18, "quadrature error estimate {err}");
    let n = 3000;
    let (t0, t1) = (ts - alpha, PI / 2.0);
    let half_phi = (alpha.sin() / (ts - alpha).sin()).asin() * 1.01;
    let s = [0.0, ts.cos(), -ts.sin()]; // azimuth 0: λ = 0 → −Z
    let mut sum = 0.0;
    for a in 0..n {
        let t = t0 + (t1 - t0) * (a as f64 + 0.5) / n as f64;
        for b in 0..n {
            let lam = -half_phi + 2.0 * half_phi * (b as f64 + 0.5) / n as f64;
            let d = [t.sin() * lam.sin(), t.cos(), -t.sin() * lam.cos()];
            if d[0] * s[0] + d[1] * s[1] + d[2] * s[2] >= alpha.cos() {
                sum += t.cos() * t.sin();
            }
        }
    }
    let brute = sum * (t1 - t0) / n as f64 * 2.0 * half_phi / n as f64;
    assert!((lib / brute - 1.0).abs() < 1e-3, "{lib} vs {brute}");
    // Sanity: less than the full disc would give at the horizon, more than zero.
    assert!(lib > 0.0 && lib < PI * alpha.sin().powi(2) * (ts - alpha).cos());
}

#[test]
fn cie_uniform_type_is_pi_times_zenith_luminance() {
    // ISO 15469 type 5 (a = 0, c = 0, e = 0) is a uniform sky: E = π L_z exactly, through the
    // same gradation/indicatrix code and quadrature as every other type (1e-12).
    let sky = CieSky {
        sky_type: 5,
        zenith_luminance: 7000.0,
        sun_zenith_deg: 45.0,
        sun_azimuth_deg: 0.0,
        ground_luminance: 0.0,
    };
    let (lux, err) = sky.illuminance();
    assert!((lux / (PI * 7000.0) - 1.0).abs() < 1e-12 && err < 1e-8, "{lux} ± {err}");
}

/// Independent brute-force midpoint integral of a CIE sky over (Z, ψ) on an n_z × n_psi grid.
fn cie_brute_force(sky: &CieSky, n_z: usize, n_psi: usize) -> f64 {
    let dz = PI / 2.0 / n_z as f64;
    let dpsi = 2.0 * PI / n_psi as f64;
    let mut e = 0.0;
    for i in 0..n_z {
        let z = (i as f64 + 0.5) * dz;
        let mut row = 0.0;
        for k in 0..n_psi {
            row += sky.sky_luminance(z, (k as f64 + 0.5) * dpsi - PI);
        }
        e += row * z.cos() * z.sin();
    }
    e * dz * dpsi
}

#[test]
fn cie_overcast_and_clear_quadrature_against_brute_force() {
    // Graded Gauss–Legendre vs a plain midpoint grid written here. Midpoint error is O(Δ²)
    // for the smooth overcast sky (Δ = π/4000 ⇒ ~1e-7) and dominated by the cusp at the sun for
    // the clear sky (O(Δ²·log) ⇒ ~1e-6 at 1000×2000): tolerances 1e-6 and 2e-5 relative. The
    // library's own error estimate must be far below those.
    let overcast = CieSky {
        sky_type: CieSky::OVERCAST,
        zenith_luminance: 6000.0,
        sun_zenith_deg: 40.0,
        sun_azimuth_deg: 0.0,
        ground_luminance: 1000.0,
    };
    let (lux, err) = overcast.illuminance();
    let brute = cie_brute_force(&overcast, 4000, 4);
    assert!((lux / brute - 1.0).abs() < 1e-6 && err / lux < 1e-10, "{lux} ± {err} vs {brute}");
    for zenith in [0.0, 40.0, 75.0] {
        let clear = CieSky {
            sky_type: CieSky::CLEAR,
            sun_zenith_deg: zenith,
            ..overcast
        };
        let (lux, err) = clear.illuminance();
        let brute = cie_brute_force(&clear, 1000, 2000);
        assert!((lux / brute - 1.0).abs() < 2e-5 && err / lux < 1e-8, "Z_s={zenith}: {lux} ± {err} vs {brute}");
    }
}

#[test]
fn cie_clear_panorama_integrates_to_its_quadrature_value() {
    // Per-pixel 4×4 Gauss–Legendre cos-weighted averages: exact integration of the panorama
    // reproduces the quadrature E up to the per-pixel rule's error at the sun's cusp (a few
    // pixels) and f32 storage: 1e-4 relative at h = 256.
    let clear = Scene::Cie(CieSky {
        sky_type: CieSky::CLEAR,
        zenith_luminance: 6000.0,
        sun_zenith_deg: 50.0,
        sun_azimuth_deg: 20.0,
        ground_luminance: 1000.0,
    });
    let truth = clear.exact_illuminance().lux;
    let got = e(&clear, 256, IlluminanceMethod::Exact);
    assert!((got / truth - 1.0).abs() < 1e-4, "{got} vs {truth}");
}

#[test]
fn invalid_scene_parameters_are_named_errors() {
    let err = Scene::Gradient { a: 1.0, b: 2.0 }.render(16).unwrap_err().to_string();
    assert!(err.contains("gradient.a"), "{err}");
    let err = Scene::Uniform { luminance: f64::NAN }.render(16).unwrap_err().to_string();
    assert!(err.contains("luminance"), "{err}");
    let sun = SunDisc::new(1e9, 30.0, 0.0);
    let err = Scene::Sun { sky_luminance: 1.0, sun: SunDisc { radius_deg: -1.0, ..sun } }.render(16).unwrap_err().to_string();
    assert!(err.contains("sun.radius_deg"), "{err}");
}

#[test]
fn scenes_round_trip_through_json() {
    // truth.json and the EXR attribute carry the scene as JSON; it must parse back.
    let scenes = [
        Scene::Uniform { luminance: 1.0 },
        Scene::Gradient { a: 2.0, b: 1.0 },
        Scene::Sun { sky_luminance: 3.0, sun: SunDisc::new(1e9, 30.0, -20.0) },
        Scene::Cie(CieSky { sky_type: 12, zenith_luminance: 5.0, sun_zenith_deg: 30.0, sun_azimuth_deg: 0.0, ground_luminance: 1.0 }),
    ];
    for s in scenes {
        let json = serde_json::to_string(&s).unwrap();
        let back: Scene = serde_json::from_str(&json).unwrap_or_else(|e| panic!("{json}: {e}"));
        assert_eq!(back, s);
    }
}
