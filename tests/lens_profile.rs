//! Lens profiles (src/lens/profile.rs, src/geometry/distortion.rs) against analytic values:
//! lensfun's interpolation rules and coordinate conventions, stated in its manual and sources,
//! evaluated by hand on small made-up profiles. (lensfun's own C library is the reference of
//! scripts/crosscheck_lensfun.py on the real database.)

use std::path::Path;

use luxcheck::geometry::{NormalisedFrame, RadialModel};
use luxcheck::lens::{Database, Lens};

fn lens(calibration: &str, extra: &str) -> Lens {
    let xml = format!(
        r#"<lensdatabase version="1"><lens><maker>T</maker><model>T 10-40mm f/2.8</model><mount>M</mount>
        <cropfactor>1.5</cropfactor>{extra}<calibration>{calibration}</calibration></lens></lensdatabase>"#
    );
    Database::from_xml(Path::new("t.xml"), &xml).unwrap().lenses()[0].clone()
}

#[test]
fn distortion_at_a_calibrated_focal_length_is_that_calibration() {
    let l = lens(r#"<distortion model="ptlens" focal="10" a="0.01" b="-0.02" c="0.003"/><distortion model="ptlens" focal="20" a="0.02" b="0" c="0"/>"#, "");
    let d = l.distortion_at(10.0).unwrap();
    assert_eq!(d.model, RadialModel::PtLens { a: 0.01, b: -0.02, c: 0.003 });
}

#[test]
fn distortion_between_two_calibrations_interpolates_focal_times_term_linearly() {
    // With no neighbour on either side lensfun's Hermite tangents are both y3 − y2, and the
    // spline is the straight line: k(f) = [(1−t)·k₁f₁ + t·k₂f₂] / f, t = (f − f₁)/(f₂ − f₁).
    let l = lens(r#"<distortion model="poly3" focal="10" k1="-0.03"/><distortion model="poly3" focal="30" k1="0.01"/>"#, "");
    let f = 15.0;
    let t = (f - 30.0) / (10.0 - 30.0);
    let want = ((1.0 - t) * 0.01 * 30.0 + t * -0.03 * 10.0) / f;
    let RadialModel::Poly3 { k1 } = l.distortion_at(f).unwrap().model else { panic!() };
    // Tolerance: 1e-15, rounding of a handful of operations.
    assert!((k1 - want).abs() < 1e-15, "{k1} vs {want}");
}

#[test]
fn distortion_with_neighbours_follows_catmull_rom_in_the_index() {
    // Four calibrations: at f = 25 between 20 (t = 1 side) and 30 (t = 0 side), tangents from
    // 10 and 40: tg2 = (y3 − y1)/2 with y1 = k·f at 40, y2 at 30, y3 at 20, y4 at 10.
    let cal = [(10.0, 0.05), (20.0, 0.02), (30.0, -0.01), (40.0, 0.03)];
    let xml: String = cal.iter().map(|(f, k)| format!(r#"<distortion model="poly3" focal="{f}" k1="{k}"/>"#)).collect();
    let l = lens(&xml, "");
    let f = 25.0;
    let y = |i: usize| cal[i].0 * cal[i].1;
    let (y1, y2, y3, y4) = (y(3), y(2), y(1), y(0));
    let t = (f - 30.0) / (20.0 - 30.0);
    let (tg2, tg3) = ((y3 - y1) / 2.0, (y4 - y2) / 2.0);
    let h = (2.0 * t * t * t - 3.0 * t * t + 1.0) * y2 + (t * t * t - 2.0 * t * t + t) * tg2 + (-2.0 * t * t * t + 3.0 * t * t) * y3 + (t * t * t - t * t) * tg3;
    let RadialModel::Poly3 { k1 } = l.distortion_at(f).unwrap().model else { panic!() };
    assert!((k1 - h / f).abs() < 1e-15, "{k1} vs {}", h / f);
    // Outside the calibrated range the nearest calibration is used unchanged.
    assert_eq!(l.distortion_at(60.0).unwrap().model, RadialModel::Poly3 { k1: 0.03 });
    assert_eq!(l.distortion_at(5.0).unwrap().model, RadialModel::Poly3 { k1: 0.05 });
}

#[test]
fn vignetting_interpolates_by_inverse_distance_to_the_power_3_5() {
    // Two calibrations at f/2.8 and f/5.6 (same focal, distance): at f/4 the distances in the
    // (f, 4/N, 0.1/d) space are |4/4 − 4/2.8| and |4/4 − 4/5.6|.
    let l = lens(
        r#"<vignetting model="pa" focal="10" aperture="2.8" distance="10" k1="-0.5" k2="0.1" k3="-0.02"/>
           <vignetting model="pa" focal="10" aperture="5.6" distance="10" k1="-0.1" k2="0.01" k3="0"/>"#,
        "",
    );
    let v = l.vignetting_at(10.0, 4.0, 10.0).unwrap();
    let (d1, d2) = ((1.0f64 - 4.0 / 2.8).abs(), (1.0f64 - 4.0 / 5.6).abs());
    let (w1, w2) = (d1.powf(-3.5), d2.powf(-3.5));
    let want = [(-0.5 * w1 + -0.1 * w2) / (w1 + w2), (0.1 * w1 + 0.01 * w2) / (w1 + w2), (-0.02 * w1) / (w1 + w2)];
    for i in 0..3 {
        assert!((v.k[i] - want[i]).abs() < 1e-15, "k{} = {} vs {}", i + 1, v.k[i], want[i]);
    }
    // Within 1e-4 of a calibration: that calibration exactly.
    assert_eq!(l.vignetting_at(10.0, 2.8, 10.0).unwrap().k, [-0.5, 0.1, -0.02]);
    // Farther than 1 from every calibration (f/0.9: 4/0.9 − 4/2.8 = 3.0): no profile.
    assert!(l.vignetting_at(10.0, 0.9, 10.0).is_none());
}

#[test]
fn vignetting_focal_axis_is_scaled_by_the_lens_focal_range() {
    // A 10–40 mm zoom: f = 25 is 0.5 of the range from a calibration at 10 and 0.5 from 40, so
    // both weigh the same and the result is their mean.
    let l = lens(
        r#"<vignetting model="pa" focal="10" aperture="4" distance="10" k1="-0.4" k2="0" k3="0"/>
           <vignetting model="pa" focal="40" aperture="4" distance="10" k1="-0.2" k2="0" k3="0"/>"#,
        r#"<focal min="10" max="40"/>"#,
    );
    let v = l.vignetting_at(25.0, 4.0, 10.0).unwrap();
    assert!((v.k[0] + 0.3).abs() < 1e-15, "{}", v.k[0]);
}

#[test]
fn vignetting_radius_is_one_at_the_corner_of_the_calibration_sensor() {
    let l = lens(r#"<vignetting model="pa" focal="10" aperture="4" distance="10" k1="-0.3" k2="0.05" k3="-0.01"/>"#, "");
    let v = l.vignetting_at(10.0, 4.0, 10.0).unwrap();
    let (w, h) = (301, 201); // aspect (w−1)/(h−1) = 1.5, the calibration's default
    // The corner pixel centre (0.5, 0.5): r = 1, factor 1 + k1 + k2 + k3; the centre: 1.
    // Tolerance 1e-14: a few roundings.
    assert!((v.factor(0.5, 0.5, w, h, 1.5) - (1.0 - 0.3 + 0.05 - 0.01)).abs() < 1e-14);
    assert!((v.factor(150.5, 100.5, w, h, 1.5) - 1.0).abs() < 1e-15);
    // On a camera of twice the crop factor the same pixel is half as far from the axis in the
    // calibration's units: r = 0.5.
    let r2: f64 = 0.25;
    let want = 1.0 - 0.3 * r2 + 0.05 * r2 * r2 - 0.01 * r2 * r2 * r2;
    assert!((v.factor(0.5, 0.5, w, h, 3.0) - want).abs() < 1e-14);
    // factor_map samples the pixel centres.
    let map = v.factor_map(w, h, 1.5);
    assert_eq!(map.dim(), (h, w));
    assert_eq!(map[[0, 0]], v.factor(0.5, 0.5, w, h, 1.5));
}

#[test]
fn distortion_radius_is_one_at_half_the_shorter_side_and_ptlens_keeps_it_fixed() {
    let f = NormalisedFrame::lensfun(301, 201, 1.5, 1.5, 1.5, (0.0, 0.0));
    // Top-centre pixel centre: (0, −1); left-centre: (−1.5, 0).
    let (x, y) = f.to_normalised(150.5, 0.5);
    assert!(x.abs() < 1e-15 && (y + 1.0).abs() < 1e-15);
    let (x, y) = f.to_normalised(0.5, 100.5);
    assert!((x + 1.5).abs() < 1e-15 && y.abs() < 1e-15);
    let l = lens(r#"<distortion model="ptlens" focal="10" a="0.02" b="-0.05" c="0.01"/>"#, "");
    let d = l.distortion_at(10.0).unwrap();
    let (xd, yd) = d.distort(150.5, 0.5, 301, 201, 1.5);
    assert!((xd - 150.5).abs() < 1e-12 && (yd - 0.5).abs() < 1e-12, "({xd}, {yd})");
    // Halfway to the top: r_u = 0.5, r_d = 0.5·(a/8 + b/4 + c/2 + 1 − a − b − c).
    let (a, b, c) = (0.02, -0.05, 0.01);
    let rd = 0.5 * (a * 0.125 + b * 0.25 + c * 0.5 + 1.0 - a - b - c);
    let (_, yd) = d.distort(150.5, 50.5, 301, 201, 1.5);
    assert!((yd - (100.5 - rd * 100.0)).abs() < 1e-12, "{yd}");
}

#[test]
fn undistort_inverts_distort_for_every_model() {
    for cal in [
        r#"<distortion model="poly3" focal="10" k1="-0.04"/>"#,
        // k2 small enough that r(1 + k1 r² + k2 r⁴) stays monotonic well past the corner
        // (r ≈ 1.8 here): with k2 = -0.01 it peaks at r ≈ 2.5 and Newton can reach the second
        // preimage.
        r#"<distortion model="poly5" focal="10" k1="0.05" k2="-0.002"/>"#,
        r#"<distortion model="ptlens" focal="10" a="0.01" b="-0.04" c="0.002"/>"#,
    ] {
        let d = lens(cal, "").distortion_at(10.0).unwrap().on_frame(640, 427, 1.0);
        for &(x, y) in &[(0.5, 0.5), (320.0, 213.5), (100.25, 400.75), (639.5, 10.0)] {
            let (xd, yd) = d.distort(x, y);
            let (xu, yu) = d.undistort(xd, yd).unwrap();
            // Newton to 1e-14 normalised: ≪ 1e-9 px.
            assert!((xu - x).abs() < 1e-9 && (yu - y).abs() < 1e-9, "{cal}: ({x}, {y}) -> ({xd}, {yd}) -> ({xu}, {yu})");
        }
    }
}

#[test]
fn lens_centre_offset_moves_the_optical_axis() {
    // <center x="0.1"/>: the axis is 0.1 · (shorter side)/2 pixels right of the image centre.
    let l = lens(r#"<distortion model="poly3" focal="10" k1="-0.05"/>"#, r#"<center x="0.1" y="0"/>"#);
    let d = l.distortion_at(10.0).unwrap();
    let axis_x = 150.5 + 0.1 * 100.0;
    let (xd, yd) = d.distort(axis_x, 100.5, 301, 201, 1.5);
    assert!((xd - axis_x).abs() < 1e-12 && (yd - 100.5).abs() < 1e-12, "({xd}, {yd})");
}
