//! Geometry: projections, solid angles, and equirect → view reprojection.
//! References are analytic (closed-form solid angles, field-of-view formulas), never
//! luxcheck's own output.
mod common;

use std::f64::consts::PI;

use luxcheck::geometry::{
    direction_to_equirect, equirect_direction, render_view, render_view_supersampled, CameraModel, Projection, View,
};
use luxcheck::{Colourspace, Image};
use ndarray::Array3;

fn fisheye(projection: Projection, size: usize) -> CameraModel {
    // Image circle of a 180° fisheye: radius f·π/2 (equidistant) or 2f·sin45° (equisolid).
    // Sensor 24×24 mm, focal length chosen so the circle just fits (radius 12 mm).
    let f = match projection {
        Projection::Equidistant => 12.0 / (PI / 2.0),
        Projection::Equisolid => 12.0 / (2.0 * (PI / 4.0).sin()),
        Projection::Rectilinear => unreachable!(),
    };
    CameraModel {
        projection,
        focal_length_mm: f,
        sensor_width_mm: 24.0,
        sensor_height_mm: 24.0,
        width: size,
        height: size,
        view: View::new(10.0, 80.0, 5.0),
    }
}

fn full_frame_24mm() -> CameraModel {
    CameraModel {
        projection: Projection::Rectilinear,
        focal_length_mm: 24.0,
        sensor_width_mm: 36.0,
        sensor_height_mm: 24.0,
        width: 120,
        height: 80,
        view: View::default(),
    }
}

#[test]
fn fisheye_180_solid_angles_sum_to_a_hemisphere() {
    // Σ Ω over a 180° fisheye's image circle = 2π sr. The pixels cut by the circle are
    // estimated with 16×16 sub-samples: their area error is O(pixel/16) per cut pixel and
    // partly cancels round the circle; 5e-5 relative covers it at 200×200 pixels (measured ~5e-6;
    // a wrong density, e.g. equidistant with dA/f², is off by ~10 %).
    for projection in [Projection::Equisolid, Projection::Equidistant] {
        let cam = fisheye(projection, 200);
        let total: f64 = cam.solid_angles(16).sum();
        let rel = total / (2.0 * PI) - 1.0;
        eprintln!("{projection}: Σ Ω rel error {rel:e}");
        assert!(rel.abs() < 5e-5, "{projection}: Σ Ω = {total}, rel error {rel:e}");
    }
}

#[test]
fn rectilinear_solid_angle_matches_the_pyramid_formula() {
    // A rectangular pyramid with half-angles α, β subtends Ω = 4 asin(sin α sin β)
    // (independent of the per-pixel corner formula the library uses); exact up to rounding.
    let cam = full_frame_24mm();
    let total: f64 = cam.solid_angles(1).sum();
    let alpha = (18.0f64 / 24.0).atan();
    let beta = (12.0f64 / 24.0).atan();
    let expected = 4.0 * (alpha.sin() * beta.sin()).asin();
    assert!((total / expected - 1.0).abs() < 1e-12, "{total} vs {expected}");
    // Centre pixel: dΩ ≈ dA / f² (cos³θ ≈ 1 there), to second order in the pixel size.
    let centre = cam.pixel_solid_angle(60, 40, 1);
    let da = 0.3 * 0.3 / (24.0 * 24.0);
    assert!((centre / da - 1.0).abs() < 1e-3);
}

#[test]
fn rectilinear_field_of_view_from_focal_length_and_sensor() {
    // FOV = 2 atan(sensor / 2f): 36×24 mm at 24 mm → 73.7398° × 53.1301°.
    let cam = full_frame_24mm();
    let (h, v) = cam.field_of_view_deg();
    assert!((h - 2.0 * (18.0f64 / 24.0).atan().to_degrees()).abs() < 1e-12);
    assert!((v - 2.0 * (12.0f64 / 24.0).atan().to_degrees()).abs() < 1e-12);
    assert!((h - 73.73979529168804).abs() < 1e-9);
    // The left edge of the sensor looks 36.87° left of the optical axis.
    let d = cam.pixel_direction(0.0, 40.0).unwrap();
    let azimuth = d[0].atan2(-d[2]).to_degrees();
    assert!((azimuth + h / 2.0).abs() < 1e-10, "{azimuth}");
}

#[test]
fn project_inverts_pixel_direction_for_every_projection_and_view() {
    // project ∘ pixel_direction = identity to 1e-9 pixels over a grid of pixels and views.
    let views = [
        View::new(0.0, 0.0, 0.0),
        View::new(37.0, -20.0, 12.0),
        View::new(-170.0, 85.0, -45.0),
        View::new(180.0, -89.0, 90.0),
    ];
    for projection in Projection::ALL {
        for view in views {
            let mut cam = match projection {
                Projection::Rectilinear => full_frame_24mm(),
                p => fisheye(p, 64),
            };
            cam.view = view;
            let mut checked = 0;
            for j in 0..=cam.height {
                for i in 0..=cam.width {
                    let (x, y) = (i as f64 * 0.999 + 0.0003, j as f64 * 0.999 + 0.0003);
                    let Some(d) = cam.pixel_direction(x, y) else { continue };
                    let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    assert!((norm - 1.0).abs() < 1e-12);
                    let (px, py) = cam.project(d).expect("a pixel's own direction projects");
                    assert!((px - x).abs() < 1e-9 && (py - y).abs() < 1e-9, "{projection} {view:?}: ({x},{y}) → ({px},{py})");
                    checked += 1;
                }
            }
            assert!(checked > 1000);
        }
    }
}

#[test]
fn fisheye_has_no_direction_outside_its_image_circle() {
    let cam = fisheye(Projection::Equidistant, 100);
    assert!(cam.pixel_direction(0.5, 0.5).is_none(), "a corner is outside the circle");
    assert!(cam.pixel_direction(50.0, 50.0).is_some());
    // The circle's rim is exactly 90° off axis.
    let theta = cam.off_axis_angle(50.0, 0.0).unwrap();
    assert!((theta - PI / 2.0).abs() < 1e-12);
    // A direction behind the camera has no pixel.
    let forward = cam.pixel_direction(50.0, 50.0).unwrap();
    assert!(cam.project(forward.map(|c| -c)).is_none());
    // Rectilinear: nothing at or beyond 90°.
    let rect = full_frame_24mm();
    assert!(rect.project([1.0, 0.0, 0.0]).is_none());
}

#[test]
fn equirect_direction_round_trips_and_centres_on_minus_z() {
    let (h, w) = (90usize, 180usize);
    for j in [0usize, 1, 44, 45, 89] {
        for k in [0usize, 1, 89, 90, 179] {
            let theta = (j as f64 + 0.5) * PI / h as f64;
            let phi = (k as f64 + 0.5) * 2.0 * PI / w as f64;
            let (t2, p2) = direction_to_equirect(equirect_direction(theta, phi));
            assert!((t2 - theta).abs() < 1e-12 && (p2 - phi).abs() < 1e-12);
        }
    }
    let d = equirect_direction(PI / 2.0, PI);
    assert!((d[2] + 1.0).abs() < 1e-15);
}

/// A panorama whose value at each pixel centre is a smooth function of direction.
fn smooth_panorama(h: usize, f: impl Fn([f64; 3]) -> f64) -> Image {
    let w = 2 * h;
    let mut px = Array3::<f32>::zeros((h, w, 3));
    for j in 0..h {
        for k in 0..w {
            let d = equirect_direction((j as f64 + 0.5) * PI / h as f64, (k as f64 + 0.5) * 2.0 * PI / w as f64);
            let v = f(d) as f32;
            for c in 0..3 {
                px[[j, k, c]] = v;
            }
        }
    }
    Image::new(px, Colourspace::Srgb)
}

#[test]
fn render_view_reproduces_a_smooth_sky_across_the_seam_and_poles() {
    // L(d) = 2 + d_x + 0.5 d_z is smooth on the sphere (continuous across the φ seam at +Z and
    // at the poles). Bilinear sampling of a 256-row panorama must reproduce it within the
    // interpolation error, O((π/h)²) ≈ 1.5e-4, plus row clamping within half a row of a pole
    // (|ΔL| ≤ sin(π/2h) · 1.2 ≈ 7e-3); 1e-2 absolute covers both, and a seam or pole bug
    // (wrong wrap, flipped azimuth) gives errors of order 1.
    let f = |d: [f64; 3]| 2.0 + d[0] + 0.5 * d[2];
    let pano = smooth_panorama(256, f);
    for view in [View::new(180.0, 0.0, 0.0), View::new(0.0, 90.0, 0.0), View::new(45.0, -90.0, 30.0)] {
        for projection in Projection::ALL {
            let mut cam = match projection {
                Projection::Rectilinear => full_frame_24mm(),
                p => fisheye(p, 64),
            };
            cam.view = view;
            let (img, valid) = render_view(&pano, &cam);
            let mut n = 0;
            for ((j, i), &ok) in valid.indexed_iter() {
                let v = img.pixels[[j, i, 1]] as f64;
                assert!(v.is_finite());
                if !ok {
                    assert_eq!(v, 0.0);
                    continue;
                }
                let d = cam.pixel_direction(i as f64 + 0.5, j as f64 + 0.5).unwrap();
                assert!((v - f(d)).abs() < 1e-2, "{projection} {view:?} px ({i},{j}): {v} vs {}", f(d));
                n += 1;
            }
            assert!(n > 2000);
        }
    }
}

#[test]
fn render_view_hits_pixel_centres_exactly() {
    // A camera ray through an equirect pixel centre returns that pixel's value (bilinear
    // weights 1, 0) to f32 rounding — checks the half-pixel offsets of both grids.
    let h = 32;
    let w = 64;
    let mut px = Array3::<f32>::zeros((h, w, 3));
    for j in 0..h {
        for k in 0..w {
            px[[j, k, 0]] = (j * w + k) as f32;
        }
    }
    let pano = Image::new(px, Colourspace::Srgb);
    // 1-pixel camera looking exactly at the centre of pixel (row 10, column 40).
    let theta = 10.5 * PI / h as f64;
    let phi = 40.5 * 2.0 * PI / w as f64;
    let cam = CameraModel {
        projection: Projection::Rectilinear,
        focal_length_mm: 50.0,
        sensor_width_mm: 1.0,
        sensor_height_mm: 1.0,
        width: 1,
        height: 1,
        view: View::new((phi - PI).to_degrees(), (PI / 2.0 - theta).to_degrees(), 0.0),
    };
    let (img, valid) = render_view(&pano, &cam);
    assert!(valid[[0, 0]]);
    assert!((img.pixels[[0, 0, 0]] - (10 * w + 40) as f32).abs() < 1e-3);
}

#[test]
fn supersampling_integrates_a_subpixel_source() {
    // A single bright panorama pixel seen by a camera whose pixels are 4× larger (in angle)
    // than the panorama's: point sampling at centres sees the source in 0 or 1 pixel with the
    // wrong energy; 8×8 supersampling spreads it so that Σ(value·Ω) stays within 10 % of the
    // source's own L·Ω (bilinear reconstruction blurs it over ~4 panorama pixels, all inside
    // the view; residual error is the cos/solid-angle variation across them and sampling).
    let h = 720; // 0.25° pixels
    let w = 2 * h;
    let mut px = Array3::<f32>::zeros((h, w, 3));
    let (j, k) = (350usize, 730usize);
    for c in 0..3 {
        px[[j, k, c]] = 1000.0;
    }
    let pano = Image::new(px, Colourspace::Srgb);
    let theta = (j as f64 + 0.5) * PI / h as f64;
    let omega_src = (2.0 * PI / w as f64) * ((j as f64 * PI / h as f64).cos() - ((j + 1) as f64 * PI / h as f64).cos());
    let cam = CameraModel {
        projection: Projection::Rectilinear,
        focal_length_mm: 24.0,
        sensor_width_mm: 36.0,
        sensor_height_mm: 24.0,
        width: 72, // ≈ 1.0° per pixel at the centre
        height: 48,
        view: View::new(0.0, (PI / 2.0 - theta).to_degrees(), 0.0),
    };
    let omega = cam.solid_angles(1);
    let (img, _) = render_view_supersampled(&pano, &cam, 8);
    let energy: f64 = img.pixels.outer_iter().enumerate().map(|(jj, row)| {
        row.outer_iter().enumerate().map(|(ii, p)| p[0] as f64 * omega[[jj, ii]]).sum::<f64>()
    }).sum();
    let expected = 1000.0 * omega_src;
    eprintln!("sub-pixel source energy ratio {}", energy / expected);
    assert!((energy / expected - 1.0).abs() < 0.1, "{energy} vs {expected}");
}
