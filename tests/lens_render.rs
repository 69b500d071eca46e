//! The view render through a real lens's distortion (geometry::render_view_distorted).
//!
//! Reference: the camera model's own ray at the undistorted position (CameraModel::
//! pixel_direction at FrameDistortion::undistort), read back from a panorama whose pixels
//! store their own column and row, so the rendered value says which direction a pixel saw.

use luxcheck::geometry::{
    direction_to_equirect, render_view_distorted, render_view_supersampled, CameraModel, FrameDistortion, NormalisedFrame,
    Projection, RadialModel, View,
};
use luxcheck::{Colourspace, Image};
use ndarray::Array3;

/// A 512×1024 panorama whose R and G are the continuous column and row of each pixel centre,
/// so a bilinear sample returns the sample position itself (away from the seam and poles).
fn coordinate_panorama() -> Image {
    let (h, w) = (512, 1024);
    let px = Array3::from_shape_fn((h, w, 3), |(j, k, c)| match c {
        0 => k as f32,
        1 => j as f32,
        _ => 1.0,
    });
    Image::new(px, Colourspace::Srgb)
}

fn camera() -> CameraModel {
    CameraModel {
        projection: Projection::Rectilinear,
        focal_length_mm: 24.0,
        sensor_width_mm: 36.0,
        sensor_height_mm: 24.0,
        width: 48,
        height: 32,
        view: View::new(10.0, 5.0, 0.0),
    }
}

#[test]
fn without_distortion_the_render_is_bit_identical_to_the_ideal_one() {
    let pano = coordinate_panorama();
    for n in [1, 3] {
        let (a, va) = render_view_supersampled(&pano, &camera(), n);
        let (b, vb) = render_view_distorted(&pano, &camera(), None, n);
        assert_eq!(a.pixels, b.pixels, "n = {n}");
        assert_eq!(va, vb);
    }
}

#[test]
fn with_distortion_each_pixel_sees_the_ideal_ray_at_its_undistorted_position() {
    let pano = coordinate_panorama();
    let cam = camera();
    // A strong barrel ptlens profile calibrated on this sensor (crop 1, aspect 1.5).
    let d = FrameDistortion {
        model: RadialModel::PtLens { a: 0.0, b: -0.03, c: 0.0 },
        frame: NormalisedFrame::lensfun(cam.width, cam.height, 1.0, 1.0, 1.5, (0.0, 0.0)),
    };
    let (view, valid) = render_view_distorted(&pano, &cam, Some(&d), 1);
    let (ideal, _) = render_view_supersampled(&pano, &cam, 1);
    let (h, w) = (512.0, 1024.0);
    let mut moved = 0.0f64;
    for j in 0..cam.height {
        for i in 0..cam.width {
            assert!(valid[[j, i]]);
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let (xu, yu) = d.undistort(x, y).unwrap();
            let dir = cam.pixel_direction(xu, yu).unwrap();
            let (theta, phi) = direction_to_equirect(dir);
            let (col, row) = (phi * w / (2.0 * std::f64::consts::PI) - 0.5, theta * h / std::f64::consts::PI - 0.5);
            let got = (view.pixels[[j, i, 0]] as f64, view.pixels[[j, i, 1]] as f64);
            // Tolerance 1e-3 of a panorama pixel: the f32 output holds ~1000 to 6e-5, and the
            // bilinear sample of a linear ramp is exact.
            assert!((got.0 - col).abs() < 1e-3 && (got.1 - row).abs() < 1e-3, "pixel ({i}, {j}): {got:?} vs ({col}, {row})");
            moved = moved.max((view.pixels[[j, i, 0]] - ideal.pixels[[j, i, 0]]).abs() as f64);
        }
    }
    // The profile does bend the corners (by more than a panorama pixel here).
    assert!(moved > 1.0, "largest column shift {moved}");
    assert_eq!(view.attributes.get("luxcheck:distortion_model").map(String::as_str), Some("ptlens"));
}
