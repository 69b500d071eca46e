//! Fisheye captures after merging: vertical illuminance of an equidistant ("angular",
//! Radiance `-vta`) fisheye luminance image, and the processing steps of a fisheye
//! luminance-map pipeline (crop to the circle, area resampling, polynomial vignetting
//! correction), as in radiantlab's HDRICalibrationTool / Inanici 2006.

use ndarray::{s, Array3, ArrayView3};
use rayon::prelude::*;

/// Radiance's luminous efficacy for its RGB (lm/W) and luminance weights (Radiance `pvalue -o`,
/// evalglare): `L = 179 · (0.265 R + 0.670 G + 0.065 B)`.
pub const RADIANCE_EFFICACY: f64 = 179.0;
/// Radiance luminance weights of R, G, B.
pub const RADIANCE_WEIGHTS: [f64; 3] = [0.265, 0.670, 0.065];

/// Vertical illuminance at the lens of an equidistant fisheye luminance image:
/// `E_v = ∫ L cos θ dω` over the view, θ from the optical axis (evalglare `-V`).
///
/// The image circle is inscribed in the `width × height` image, centred, with radius
/// `R = min(width, height) / 2` at θ = `view_angle / 2` (equidistant: r ∝ θ). Pixel `(x, y)`
/// covers the image-plane square of side 1; its weight `∫ cos θ dω` over the part of the square
/// inside the view (θ ≤ view/2, cos θ > 0) is integrated with `supersample²` points, using
/// `dω = (sin θ / θ) · (θ_max / R)² dA` for the equidistant mapping.
/// `luminance(y, x)` gives the pixel's luminance in cd/m²; returns lux.
///
/// ```
/// // A uniform sky L = 1 seen by a 180° fisheye gives E_v = π (cosine-weighted hemisphere).
/// let e = luxcheck::merge::fisheye::equidistant_vertical_illuminance(400, 400, 180.0, 4, |_, _| 1.0);
/// assert!((e - std::f64::consts::PI).abs() < 2e-4);
/// ```
pub fn equidistant_vertical_illuminance<F>(width: usize, height: usize, view_angle_deg: f64, supersample: usize, luminance: F) -> f64
where
    F: Fn(usize, usize) -> f64 + Sync,
{
    let weights = equidistant_pixel_weights(width, height, view_angle_deg, supersample);
    (0..height)
        .into_par_iter()
        .map(|y| {
            (0..width)
                .map(|x| {
                    let w = weights[y * width + x];
                    if w > 0.0 {
                        w * luminance(y, x)
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
        })
        .sum()
}

/// `∫ cos θ dω` per pixel of an equidistant fisheye (row-major), see
/// [`equidistant_vertical_illuminance`]; the weights of a full 180° view sum to π.
pub fn equidistant_pixel_weights(width: usize, height: usize, view_angle_deg: f64, supersample: usize) -> Vec<f64> {
    let radius = width.min(height) as f64 / 2.0;
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    let theta_max = view_angle_deg.to_radians() / 2.0;
    let scale = theta_max / radius; // radians per pixel
    let s = supersample.max(1);
    let sub_area = 1.0 / (s * s) as f64;
    let mut weights = vec![0.0; width * height];
    weights.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, w) in row.iter_mut().enumerate() {
            let mut acc = 0.0;
            for j in 0..s {
                for i in 0..s {
                    let px = x as f64 + (i as f64 + 0.5) / s as f64 - cx;
                    let py = y as f64 + (j as f64 + 0.5) / s as f64 - cy;
                    let theta = (px * px + py * py).sqrt() * scale;
                    if theta > theta_max || theta >= std::f64::consts::FRAC_PI_2 {
                        continue;
                    }
                    let sinc = if theta < 1e-12 { 1.0 } else { theta.sin() / theta };
                    acc += theta.cos() * sinc * scale * scale * sub_area;
                }
            }
            *w = acc;
        }
    });
    weights
}

/// Direction (unit vector, z = optical axis) of image-plane point `(px, py)` (pixels from the
/// centre) of an equidistant fisheye with `scale` radians per pixel.
fn equidistant_direction(px: f64, py: f64, scale: f64) -> [f64; 3] {
    let r = (px * px + py * py).sqrt();
    let theta = r * scale;
    if r == 0.0 {
        return [0.0, 0.0, 1.0];
    }
    let s = theta.sin() / r;
    [px * s, py * s, theta.cos()]
}

/// evalglare's per-pixel weights `ω · cos θ` (Wienold & Christoffersen 2006; `pictool.c`
/// `pict_get_sangle`): ω is the area of the *spherical quadrilateral with great-circle edges*
/// through the directions of the pixel's four corners (spherical excess), θ the angle of the
/// pixel centre's direction; pixels whose centre looks backwards (cos θ < 0) are skipped. The
/// great-circle edges differ from the true pixel outline of an equidistant image, which is
/// what makes evalglare's `-V` differ from [`equidistant_pixel_weights`].
pub fn evalglare_pixel_weights(width: usize, height: usize, view_angle_deg: f64) -> Vec<f64> {
    let radius = width.min(height) as f64 / 2.0;
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    let scale = view_angle_deg.to_radians() / 2.0 / radius;
    let cross = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let norm = |a: [f64; 3]| {
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let mut weights = vec![0.0; width * height];
    weights.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, w) in row.iter_mut().enumerate() {
            let centre = equidistant_direction(x as f64 + 0.5 - cx, y as f64 + 0.5 - cy, scale);
            if centre[2] < 0.0 {
                continue;
            }
            let (x0, x1, y0, y1) = (x as f64 - cx, x as f64 + 1.0 - cx, y as f64 - cy, y as f64 + 1.0 - cy);
            let c = [(x0, y0), (x0, y1), (x1, y1), (x1, y0)].map(|(a, b)| equidistant_direction(a, b, scale));
            let n: Vec<[f64; 3]> = (0..4).map(|i| norm(cross(c[i], c[(i + 1) % 4]))).collect();
            let excess: f64 = (0..4).map(|i| std::f64::consts::PI - dot(n[i], n[(i + 1) % 4]).clamp(-1.0, 1.0).acos()).sum::<f64>()
                - 2.0 * std::f64::consts::PI;
            if excess > 0.0 {
                *w = excess * centre[2];
            }
        }
    });
    weights
}

/// Adds back the half code step Radiance's own readers add when decoding RGBE
/// (`colr_color`: `(m + 0.5) · 2^(e − 136)`) to a pixel decoded without it (`m · 2^(e − 136)`,
/// as the `image` crate and imageio do). The shared exponent is recovered from the largest
/// channel (its mantissa is ≥ 128); black pixels stay black. Without this, integrals over RGBE
/// files come out about 0.3 % lower than evalglare's.
pub fn radiance_half_step(rgb: [f32; 3]) -> [f32; 3] {
    let max = rgb[0].max(rgb[1]).max(rgb[2]);
    if !(max > 0.0) || !max.is_finite() {
        return rgb;
    }
    // max = m · 2^(e−136) with 128 ≤ m ≤ 255  ⇒  2^(e−136) = 2^(floor(log2 max) − 7).
    let step = 2f64.powi((max as f64).log2().floor() as i32 - 7);
    rgb.map(|v| (v as f64 + 0.5 * step) as f32)
}

/// Crops a square of side `diameter` whose lower-left corner is `(x_left, y_down)` pixels from
/// the image's bottom-left corner (HDRICalibrationTool's crop convention). `None` when the
/// square does not fit.
pub fn crop_bottom_left(image: ArrayView3<'_, f32>, x_left: usize, y_down: usize, diameter: usize) -> Option<Array3<f32>> {
    let (h, w, _) = image.dim();
    if x_left + diameter > w || y_down + diameter > h {
        return None;
    }
    let top = h - y_down - diameter;
    Some(image.slice(s![top..top + diameter, x_left..x_left + diameter, ..]).to_owned())
}

/// Area-average resampling to `out_w × out_h`: each output pixel is the mean of the input
/// over its footprint, partial input pixels weighted by their covered fraction (a box
/// filter; conserves the image mean exactly).
pub fn resize_area(image: ArrayView3<'_, f32>, out_w: usize, out_h: usize) -> Array3<f32> {
    let (h, w, _) = image.dim();
    resize_area_window(image, [0.0, 0.0, w as f64, h as f64], out_w, out_h)
}

/// Area-average resampling of the window `[x0, y0, width, height]` (fractional pixels, top-left
/// origin, inside the image) to `out_w × out_h`, as [`resize_area`].
pub fn resize_area_window(image: ArrayView3<'_, f32>, window: [f64; 4], out_w: usize, out_h: usize) -> Array3<f32> {
    let (h, w, c) = image.dim();
    let [x0, y0, ww, wh] = window;
    let fx = ww / out_w as f64;
    let fy = wh / out_h as f64;
    let spans = |n_out: usize, origin: f64, f: f64, n_in: usize| -> Vec<Vec<(usize, f64)>> {
        (0..n_out)
            .map(|o| {
                let (a, b) = (origin + o as f64 * f, origin + (o + 1) as f64 * f);
                let mut v = Vec::new();
                let mut i = a.floor().max(0.0) as usize;
                while (i as f64) < b && i < n_in {
                    let cover = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                    if cover > 0.0 {
                        v.push((i, cover / f));
                    }
                    i += 1;
                }
                v
            })
            .collect()
    };
    let xs = spans(out_w, x0, fx, w);
    let ys = spans(out_h, y0, fy, h);
    let mut out = vec![0f32; out_h * out_w * c];
    out.par_chunks_mut(out_w * c).enumerate().for_each(|(oy, row)| {
        let mut acc = vec![0f64; out_w * c];
        for &(iy, wy) in &ys[oy] {
            for (ox, span) in xs.iter().enumerate() {
                for &(ix, wx) in span {
                    for ch in 0..c {
                        acc[ox * c + ch] += wy * wx * image[[iy, ix, ch]] as f64;
                    }
                }
            }
        }
        for (o, a) in row.iter_mut().zip(acc) {
            *o = a as f32;
        }
    });
    Array3::from_shape_vec((out_h, out_w, c), out).expect("shape")
}

/// Reprojects a centred, inscribed equisolid fisheye (`r = 2f sin(θ/2)`, what most fisheye
/// lenses approximate) covering `source_view_deg` to an equidistant one (`r = f θ`, Radiance
/// `-vta`) of `out_size × out_size` covering `out_view_deg`, by bilinear interpolation — the
/// "projection adjustment" of HDRICalibrationTool (Radiance `fisheye_corr.cal`).
/// Pixels outside the output circle are 0.
pub fn equisolid_to_equidistant(image: ArrayView3<'_, f32>, source_view_deg: f64, out_size: usize, out_view_deg: f64) -> Array3<f32> {
    let (h, w, c) = image.dim();
    let src_radius = w.min(h) as f64 / 2.0;
    let (scx, scy) = (w as f64 / 2.0, h as f64 / 2.0);
    let src_half = source_view_deg.to_radians() / 2.0;
    let out_radius = out_size as f64 / 2.0;
    let out_half = out_view_deg.to_radians() / 2.0;
    let mut out = vec![0f32; out_size * out_size * c];
    out.par_chunks_mut(out_size * c).enumerate().for_each(|(y, row)| {
        for x in 0..out_size {
            let (dx, dy) = (x as f64 + 0.5 - out_radius, y as f64 + 0.5 - out_radius);
            let rho = (dx * dx + dy * dy).sqrt();
            if rho > out_radius {
                continue;
            }
            let theta = rho / out_radius * out_half;
            let r_src = src_radius * (theta / 2.0).sin() / (src_half / 2.0).sin();
            let k = if rho > 0.0 { r_src / rho } else { 0.0 };
            // Continuous source coordinates (pixel centres at +0.5).
            let (sx, sy) = (scx + dx * k - 0.5, scy + dy * k - 0.5);
            let (x0, y0) = (sx.floor(), sy.floor());
            let (tx, ty) = (sx - x0, sy - y0);
            for ch in 0..c {
                let at = |xx: f64, yy: f64| -> f64 {
                    let (xi, yi) = (xx.clamp(0.0, (w - 1) as f64) as usize, yy.clamp(0.0, (h - 1) as f64) as usize);
                    image[[yi, xi, ch]] as f64
                };
                let v = (1.0 - ty) * ((1.0 - tx) * at(x0, y0) + tx * at(x0 + 1.0, y0))
                    + ty * ((1.0 - tx) * at(x0, y0 + 1.0) + tx * at(x0 + 1.0, y0 + 1.0));
                row[x * c + ch] = v as f32;
            }
        }
    });
    Array3::from_shape_vec((out_size, out_size, c), out).expect("shape")
}

/// HDRICalibrationTool's projection adjustment, Radiance `fisheye_corr.cal` (G. Ward, rev 1.5)
/// with its default `rad(r) = mapsolid(r) = 2/π · asin(√2 r)`: the input square image is taken
/// as an equisolid fisheye whose inscribed circle (r = 0.5 of the width) is 180°; output pixel
/// at normalised radius r samples the input at the first-order inverse `2r − rad(r)` (the
/// `.cal` file's `xoff = (x − xc)(1 − rad(r)/r)`), bilinearly here; outside r = 0.5 is 0.
pub fn fisheye_corr_equisolid(image: ArrayView3<'_, f32>) -> Array3<f32> {
    let (h, w, c) = image.dim();
    let (xc, yc) = (w as f64 / 2.0, h as f64 / 2.0);
    let mut out = vec![0f32; h * w * c];
    out.par_chunks_mut(w * c).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let (dx, dy) = (x as f64 + 0.5 - xc, y as f64 + 0.5 - yc);
            let r = ((dx / w as f64).powi(2) + (dy / h as f64).powi(2)).sqrt();
            if r > 0.5 {
                continue;
            }
            let mapped = 2.0 / std::f64::consts::PI * (std::f64::consts::SQRT_2 * r).min(1.0).asin();
            let rmult = mapped / (r + 1e-7);
            let (sx, sy) = (xc + dx * (2.0 - rmult) - 0.5, yc + dy * (2.0 - rmult) - 0.5);
            let (x0, y0) = (sx.floor(), sy.floor());
            let (tx, ty) = (sx - x0, sy - y0);
            for ch in 0..c {
                let at = |xx: f64, yy: f64| image[[yy.clamp(0.0, (h - 1) as f64) as usize, xx.clamp(0.0, (w - 1) as f64) as usize, ch]] as f64;
                let v = (1.0 - ty) * ((1.0 - tx) * at(x0, y0) + tx * at(x0 + 1.0, y0))
                    + ty * ((1.0 - tx) * at(x0, y0 + 1.0) + tx * at(x0 + 1.0, y0 + 1.0));
                row[x * c + ch] = v as f32;
            }
        }
    });
    Array3::from_shape_vec((h, w, c), out).expect("shape")
}

/// Polynomial vignetting correction factor `1 / (a4 r⁴ + a2 r² + 1)` at relative radius `r`
/// (distance from the circle centre over its radius), HDRICalibrationTool's even polynomial.
pub fn vignetting_correction(r: f64, a4: f64, a2: f64) -> f64 {
    1.0 / (a4 * r.powi(4) + a2 * r * r + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ cos θ dω over a cone of half-angle α is π sin²α (analytic); a 180° view gives π.
    #[test]
    fn weights_match_the_analytic_cone_integral() {
        for (view, tol) in [(180.0f64, 2e-4), (120.0, 2e-4), (186.0, 2e-4)] {
            let w = equidistant_pixel_weights(500, 500, view, 6);
            let total: f64 = w.iter().sum();
            let alpha = (view / 2.0).to_radians().min(std::f64::consts::FRAC_PI_2);
            let exact = std::f64::consts::PI * alpha.sin().powi(2);
            assert!((total - exact).abs() / exact < tol, "view {view}: {total} vs {exact}");
        }
    }

    /// fisheye_corr.cal samples output radius r at source radius 2r − (2/π)·asin(√2 r)
    /// (analytic; 0.2699 at r = 0.25); bilinear sampling of a ramp returns it to < 0.51 px.
    #[test]
    fn fisheye_corr_samples_the_first_order_inverse() {
        let img = Array3::from_shape_fn((1000, 1000, 1), |(_, x, _)| x as f32 + 0.5);
        let out = fisheye_corr_equisolid(img.view());
        // Output pixel 750 (centre 750.5, r = 0.2505): source x ≈ 500 + 1000·(2·0.2505 − rad(0.2505)).
        let r = 0.2505f64;
        let src = 500.0 + 1000.0 * (2.0 * r - 2.0 / std::f64::consts::PI * (2f64.sqrt() * r).asin());
        assert!((out[[500, 750, 0]] as f64 - src).abs() < 0.51, "{} vs {src}", out[[500, 750, 0]]);
        assert_eq!(out[[0, 0, 0]], 0.0);
    }

    #[test]
    fn half_step_matches_radiance_colr_color() {
        // RGBE (200, 100, 0, 130): plain m·2^(e−136) = (3.125, 1.5625, 0); Radiance adds 0.5·2^-6.
        let plain = [200.0 / 64.0, 100.0 / 64.0, 0.0];
        let want = [200.5 / 64.0, 100.5 / 64.0, 0.5 / 64.0];
        assert_eq!(radiance_half_step(plain), want);
        assert_eq!(radiance_half_step([0.0; 3]), [0.0; 3]);
    }

    #[test]
    fn area_resize_conserves_mean_and_crop_uses_bottom_left_origin() {
        let img = Array3::from_shape_fn((9, 7, 3), |(y, x, c)| (y * 7 + x + c) as f32);
        let r = resize_area(img.view(), 3, 4);
        let mean_in = img.iter().map(|&v| v as f64).sum::<f64>() / img.len() as f64;
        let mean_out = r.iter().map(|&v| v as f64).sum::<f64>() / r.len() as f64;
        assert!((mean_in - mean_out).abs() < 1e-5);
        let c = crop_bottom_left(img.view(), 1, 2, 3).unwrap();
        // Bottom-left origin: y_down = 2 from the bottom of 9 rows -> rows 4..7 from the top.
        assert_eq!(c[[0, 0, 0]], img[[4, 1, 0]]);
        assert!(crop_bottom_left(img.view(), 5, 0, 3).is_none());
    }
}
