//! Analytic checks of the upper-hemisphere integrators: skies whose illuminance is known in
//! closed form (`E_v = ∫ L cos θ dω` over the upper hemisphere, θ from the zenith).

use std::f64::consts::PI;

use luxcheck::photometry::hemisphere::{
    apply_scale, calibration_scale, exact_row_weights, upper_hemisphere_illuminance,
};
use luxcheck::photometry::{Colourspace, IlluminanceMethod, PhotometryError};
use ndarray::Array3;

const HEIGHTS: [usize; 20] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 15, 16, 17, 31, 64, 99, 100, 101, 255, 512, 1001];

fn rel(got: f64, expected: f64) -> f64 {
    (got / expected - 1.0).abs()
}

#[test]
fn uniform_sky_gives_pi_l_at_every_size() {
    // A uniform sky of luminance L gives E = π L exactly; the exact method's row bands tile
    // the hemisphere, so only rounding remains: 1e-12 relative (sums of ≤ 2·10⁶ equal f32
    // values are exact in f64; the weights' own rounding is ~1e-15).
    for h in HEIGHTS {
        for l in [1.0f32, 0.37, 1234.5] {
            for cs in [Colourspace::Srgb, Colourspace::AcesCg, Colourspace::Bt2020] {
                let sky = Array3::<f32>::from_elem((h, 2 * h, 3), l);
                let e = upper_hemisphere_illuminance(sky.view(), cs.luminance_weights(), IlluminanceMethod::Exact).unwrap();
                let expected = PI * l as f64;
                assert!(rel(e, expected) < 1e-12, "{h}×{} L={l} {cs}: {e} vs {expected}", 2 * h);
            }
        }
    }
}

/// Mean of cos θ over the part of the band [θ₀, θ₁] above the horizon, weighted by the
/// integrator's measure cos θ sin θ dθ: `(cos³θ₀ − cos³θ₁)/3 ÷ (sin²θ₁ − sin²θ₀)/2`.
/// A sky whose rows hold these means has exactly the illuminance of L = cos θ.
fn band_mean_cos(j: usize, h: usize) -> f64 {
    let theta0 = j as f64 * PI / h as f64;
    let theta1 = ((j + 1) as f64 * PI / h as f64).min(PI / 2.0);
    let numerator = (theta0.cos().powi(3) - theta1.cos().powi(3)) / 3.0;
    let denominator = (theta1.sin().powi(2) - theta0.sin().powi(2)) / 2.0;
    numerator / denominator
}

fn cos_sky(h: usize, ground: f64) -> Array3<f64> {
    Array3::from_shape_fn((h, 2 * h, 3), |(j, _, _)| if 2 * j < h { band_mean_cos(j, h) } else { ground })
}

#[test]
fn cosine_sky_gives_two_thirds_pi() {
    // L = cos θ: E = 2π ∫₀^{π/2} cos²θ sin θ dθ = 2π/3. Rows hold the band means of cos θ
    // (f64 pixels, so no f32 rounding), which makes the exact method exact: 1e-12 relative.
    for h in HEIGHTS {
        let e = upper_hemisphere_illuminance(cos_sky(h, 0.0).view(), Colourspace::Srgb.luminance_weights(), IlluminanceMethod::Exact)
            .unwrap();
        assert!(rel(e, 2.0 * PI / 3.0) < 1e-12, "h = {h}: {e}");
    }
}

#[test]
fn cosine_sky_in_f32_pixels_is_within_f32_rounding() {
    // The same sky stored as f32 (as images are): each pixel carries ≤ 2⁻²⁴ relative
    // rounding, so E is within 6e-8 of 2π/3.
    for h in [3usize, 16, 101, 512] {
        let sky = cos_sky(h, 0.0).mapv(|v| v as f32);
        let e = upper_hemisphere_illuminance(sky.view(), Colourspace::Srgb.luminance_weights(), IlluminanceMethod::Exact).unwrap();
        assert!(rel(e, 2.0 * PI / 3.0) < 6e-8, "h = {h}: {e}");
    }
}

#[test]
fn ground_is_ignored() {
    // Rows entirely below the horizon carry no weight: a bright ground changes nothing, bit for bit.
    for h in [2usize, 3, 16, 17] {
        let dark = upper_hemisphere_illuminance(cos_sky(h, 0.0).view(), [0.2, 0.7, 0.1], IlluminanceMethod::Exact).unwrap();
        let bright = upper_hemisphere_illuminance(cos_sky(h, 1.0e9).view(), [0.2, 0.7, 0.1], IlluminanceMethod::Exact).unwrap();
        assert_eq!(dark, bright, "h = {h}");
    }
}

#[test]
fn point_sampled_cosine_sky_converges_quadratically() {
    // L = cos θ sampled at pixel centres (not band means): the midpoint error of a smooth
    // integrand falls as 1/h², so quadrupling h must cut the error ~16× (allow 10×–22×),
    // and at h = 1024 it is below 1e-6 relative.
    let error = |h: usize| {
        let sky = Array3::from_shape_fn((h, 2 * h, 3), |(j, _, _)| ((j as f64 + 0.5) * PI / h as f64).cos().max(0.0));
        let e = upper_hemisphere_illuminance(sky.view(), [1.0 / 3.0; 3], IlluminanceMethod::Exact).unwrap();
        rel(e, 2.0 * PI / 3.0)
    };
    let (e64, e256, e1024) = (error(64), error(256), error(1024));
    for (coarse, fine) in [(e64, e256), (e256, e1024)] {
        let ratio = coarse / fine;
        assert!((10.0..22.0).contains(&ratio), "error ratio {ratio} ({coarse:e} → {fine:e})");
    }
    assert!(e1024 < 1e-6, "{e1024:e}");
}

#[test]
fn integrators_are_linear_and_invariant_under_azimuth_rotation() {
    // E is linear in L and does not depend on where north is (column shift). Sums are
    // re-ordered by the shift, so 1e-13 relative.
    let (h, w) = (37usize, 74usize);
    let a = Array3::from_shape_fn((h, w, 3), |(j, k, c)| ((j * 31 + k * 17 + c * 7) % 23) as f64 / 7.0);
    let b = Array3::from_shape_fn((h, w, 3), |(j, k, c)| 1.0 + ((j + 2 * k + 3 * c) % 5) as f64);
    let wts = Colourspace::DisplayP3.luminance_weights();
    for method in IlluminanceMethod::ALL {
        let e = |x: &Array3<f64>| upper_hemisphere_illuminance(x.view(), wts, method).unwrap();
        let combo = &a * 2.5 + &b * 0.75;
        assert!(rel(e(&combo), 2.5 * e(&a) + 0.75 * e(&b)) < 1e-13, "{method} linearity");
        for shift in [1usize, 13, 73] {
            let rotated = Array3::from_shape_fn((h, w, 3), |(j, k, c)| a[[j, (k + shift) % w, c]]);
            assert!(rel(e(&rotated), e(&a)) < 1e-13, "{method} shift {shift}");
        }
    }
}

#[test]
fn lagarde2016_bias_shrinks_as_one_over_height() {
    // colour-hdri's row-edge quadrature of a uniform sky is biased low by ≈ 1/h (design
    // notes: −6.59 % at h = 16, −0.098 % at h = 1024): h · bias stays near 1 (0.8–1.2).
    for h in [16usize, 64, 256, 1024] {
        let sky = Array3::<f32>::ones((h, 2 * h, 3));
        let e = upper_hemisphere_illuminance(sky.view(), [1.0 / 3.0; 3], IlluminanceMethod::Lagarde2016).unwrap();
        let bias = 1.0 - e / PI;
        assert!(bias > 0.0 && (0.8..1.2).contains(&(bias * h as f64)), "h = {h}: bias {bias}");
    }
}

#[test]
fn exact_refuses_non_equirectangular_shapes() {
    let img = Array3::<f32>::ones((10, 30, 3));
    let err = upper_hemisphere_illuminance(img.view(), [1.0 / 3.0; 3], IlluminanceMethod::Exact).unwrap_err();
    assert_eq!(
        err,
        PhotometryError::NotEquirectangular {
            method: "exact",
            width: 30,
            height: 10
        }
    );
    // colour-hdri accepts any shape, and so does its compatible method.
    assert!(upper_hemisphere_illuminance(img.view(), [1.0 / 3.0; 3], IlluminanceMethod::Lagarde2016).is_ok());
}

#[test]
fn calibrated_image_has_the_measured_illuminance() {
    // After scaling, E_v(image) = lux up to the f32 rounding of the scaled pixels (≤ 2⁻²⁴ each).
    let h = 33;
    let mut img = cos_sky(h, 0.25).mapv(|v| (v * 0.01) as f32);
    let wts = Colourspace::Srgb.luminance_weights();
    for method in IlluminanceMethod::ALL {
        let mut copy = img.clone();
        let cal = calibration_scale(copy.view(), wts, method, 120_000.0).unwrap();
        assert!(rel(cal.scale, 120_000.0 / cal.illuminance_before) < 1e-15);
        apply_scale(copy.view_mut(), cal.scale);
        let after = upper_hemisphere_illuminance(copy.view(), wts, method).unwrap();
        assert!(rel(after, 120_000.0) < 1.2e-7, "{method}: {after}");
    }
    // Degenerate inputs are errors, not NaN.
    img.fill(0.0);
    assert!(matches!(
        calibration_scale(img.view(), wts, IlluminanceMethod::Exact, 1000.0),
        Err(PhotometryError::DegenerateIlluminance { .. })
    ));
    for lux in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            calibration_scale(Array3::<f32>::ones((4, 8, 3)).view(), wts, IlluminanceMethod::Exact, lux),
            Err(PhotometryError::InvalidParameter { name: "lux", .. })
        ));
    }
}

#[test]
fn exact_weights_are_the_band_integrals() {
    // Independent check of the weights: numerically integrate cos θ sin θ over each band
    // (Simpson, 2000 intervals, error < 1e-13) times 2π/w.
    let simpson = |a: f64, b: f64| {
        let n = 2000;
        let f = |t: f64| t.cos() * t.sin();
        let dx = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * dx) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * dx / 3.0
    };
    for h in [3usize, 8, 9] {
        let w = 2 * h;
        let weights = exact_row_weights(h, w);
        for (j, &wt) in weights.iter().enumerate() {
            let t0 = j as f64 * PI / h as f64;
            let t1 = ((j + 1) as f64 * PI / h as f64).min(PI / 2.0);
            let expected = if t0 >= PI / 2.0 { 0.0 } else { simpson(t0, t1) * 2.0 * PI / w as f64 };
            assert!((wt - expected).abs() < 1e-12, "h = {h}, row {j}: {wt} vs {expected}");
        }
    }
}
