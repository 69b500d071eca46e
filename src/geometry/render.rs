//! The fast path of [`super::render_view_supersampled`]: camera rays without per-sample
//! trigonometry, equirect lookups with two `atan2` and one `sqrt` per sample (no `hypot`), a
//! bilinear fetch from the contiguous pixel buffer, and the supersampling chosen from the ratio
//! of the frame pixel's angular footprint to the panorama's (see [`adaptive_supersampling`]).
//!
//! **Rays.** For a rectilinear lens the camera-frame ray of sensor position (u, v) (mm) is
//! `(u, v, −f)`, exactly the direction [`super::CameraModel::camera_direction`] returns (it
//! computes `(sin θ · u/r, sin θ · v/r, −cos θ)` with `θ = atan(r/f)`, the same unit vector)
//! without `atan`, `sin` and `cos`. Rotated into the world frame it is
//! `u·R₀ + v·R₁ − f·R₂` (Rᵢ the columns of the view's rotation), and the equirect angles
//! `θ = atan2(√(x² + z²), y)`, `φ = atan2(x, −z) + π` do not depend on its length, so it is
//! never normalised. Fisheye rays keep the trigonometric path (they need `θ(r)`), rotated
//! with one precomputed matrix.
//!
//! **Accuracy.** Every value is the same quantity as before, computed in f64 along a different
//! rounding path: directions agree to a few ulps (≤ 1e-15 rad), which moves a bilinear sample
//! by ≤ 1e-12 of a panorama pixel, far below the f32 rounding of the output (6e-8 relative).

use std::f64::consts::PI;

use super::{CameraModel, Projection};

/// Largest angular pitch (radians) of a frame pixel: the pixel pitch over the focal length,
/// times the largest radial stretch `dθ/dr · f` of the projection over its field (1 for
/// rectilinear, whose pixels shrink off axis as cos²θ; 1 for equidistant; √2 at the 180°
/// circle of equisolid, `dθ/dr = 1 / (f cos(θ/2))`).
pub fn frame_pixel_pitch(camera: &CameraModel) -> f64 {
    let (px, py) = camera.pixel_pitch_mm();
    let stretch = match camera.projection {
        Projection::Rectilinear | Projection::Equidistant => 1.0,
        Projection::Equisolid => std::f64::consts::SQRT_2,
    };
    px.max(py) / camera.focal_length_mm * stretch
}

/// Sub-samples per pixel side needed to integrate a panorama of `panorama_height` rows over a
/// frame pixel: `⌈2 · p_frame / p_pano⌉`, clamped to `1..=max`, where `p_frame` is the frame
/// pixel's largest angular pitch ([`frame_pixel_pitch`]) and `p_pano = π / h` the panorama's
/// row pitch (the finest detail it holds; columns near the poles are narrower in angle but
/// carry no finer detail than the rows).
///
/// The factor 2 keeps the sub-sample spacing at most half a panorama pixel: the bilinear
/// reconstruction is piecewise linear with kinks one panorama pixel apart, and the mean of a
/// linear piece over a footprint is its value at the footprint's centre, so once no more than
/// two kinks cross a sub-sample's cell the error is second order in the cell size. The harness
/// measured this rule against 8×8 supersampling (`cargo bench --bench render`, charted in
/// `docs/sweeps/render_speed_accuracy.png`).
///
/// ```
/// use luxcheck::geometry::{adaptive_supersampling, CameraModel, Projection, View};
/// // 3000 superpixels over 36 mm at 24 mm (0.0286°) against an 8192×4096 panorama (0.044°).
/// let cam = CameraModel { projection: Projection::Rectilinear, focal_length_mm: 24.0,
///     sensor_width_mm: 36.0, sensor_height_mm: 24.0, width: 3000, height: 2000, view: View::default() };
/// assert_eq!(adaptive_supersampling(&cam, 4096, 4), 2);
/// // The same lens with 300 pixels across (0.29°): 13 sub-samples wanted, capped at 4.
/// let small = CameraModel { width: 300, height: 200, ..cam };
/// assert_eq!(adaptive_supersampling(&small, 4096, 4), 4);
/// ```
pub fn adaptive_supersampling(camera: &CameraModel, panorama_height: usize, max: usize) -> usize {
    let max = max.max(1);
    if panorama_height == 0 {
        return 1;
    }
    let ratio = frame_pixel_pitch(camera) / (PI / panorama_height as f64);
    let n = (2.0 * ratio - 1e-9).ceil();
    if n.is_finite() {
        (n as usize).clamp(1, max)
    } else {
        max
    }
}

/// Camera rays of one camera, world frame, any length (see the module doc).
pub(super) struct Rays<'a> {
    camera: &'a CameraModel,
    rotation: [[f64; 3]; 3],
    pitch: (f64, f64),
    half: (f64, f64),
}

impl<'a> Rays<'a> {
    pub(super) fn new(camera: &'a CameraModel) -> Self {
        Self {
            camera,
            rotation: camera.view.rotation(),
            pitch: camera.pixel_pitch_mm(),
            half: (camera.width as f64 / 2.0, camera.height as f64 / 2.0),
        }
    }

    /// World-frame ray through pixel coordinates (x, y), or `None` outside the field of view.
    #[inline]
    pub(super) fn world(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        let r = &self.rotation;
        if self.camera.projection == Projection::Rectilinear {
            let u = (x - self.half.0) * self.pitch.0;
            let v = (self.half.1 - y) * self.pitch.1;
            let f = self.camera.focal_length_mm;
            return Some([
                u * r[0][0] + v * r[0][1] - f * r[0][2],
                u * r[1][0] + v * r[1][1] - f * r[1][2],
                u * r[2][0] + v * r[2][1] - f * r[2][2],
            ]);
        }
        let d = self.camera.camera_direction(x, y)?;
        Some(crate::numeric::matvec(r, d))
    }
}

/// A panorama as a contiguous (h, w, 3) f32 buffer, sampled bilinearly.
pub(super) struct Equirect<'a> {
    data: &'a [f32],
    h: usize,
    w: usize,
    rows_per_rad: f64,
    cols_per_rad: f64,
}

impl<'a> Equirect<'a> {
    pub(super) fn new(data: &'a [f32], h: usize, w: usize) -> Self {
        Self { data, h, w, rows_per_rad: h as f64 / PI, cols_per_rad: w as f64 / (2.0 * PI) }
    }

    /// Bilinear sample in world direction `d` (any length > 0), in f64, at zenith angle
    /// θ = atan2(√(x² + z²), y) and azimuth φ = atan2(x, −z) + π (as
    /// [`super::direction_to_equirect`]). Columns wrap (φ is periodic, so the seam between
    /// columns w−1 and 0 interpolates across); rows clamp at the first and last row centres (θ
    /// within half a row of a pole takes that row's values, interpolated along φ), so every
    /// finite direction gives a finite value.
    #[inline]
    pub(super) fn sample(&self, d: [f64; 3]) -> [f64; 3] {
        let [x, y, z] = d;
        let theta = (x * x + z * z).sqrt().atan2(y);
        let phi = x.atan2(-z) + PI;
        let (h, w) = (self.h, self.w);
        let row = (theta * self.rows_per_rad - 0.5).clamp(0.0, (h - 1) as f64);
        let col = phi * self.cols_per_rad - 0.5;
        let j0f = row.floor();
        let fr = row - j0f;
        let j0 = j0f as usize;
        let j1 = (j0 + 1).min(h - 1);
        let k0f = col.floor();
        let fc = col - k0f;
        let k0 = (k0f as i64).rem_euclid(w as i64) as usize;
        let k1 = if k0 + 1 == w { 0 } else { k0 + 1 };
        let (r0, r1) = (j0 * w * 3, j1 * w * 3);
        let (a, b, c, e) = (&self.data[r0 + k0 * 3..r0 + k0 * 3 + 3], &self.data[r0 + k1 * 3..r0 + k1 * 3 + 3], &self.data[r1 + k0 * 3..r1 + k0 * 3 + 3], &self.data[r1 + k1 * 3..r1 + k1 * 3 + 3]);
        let mut out = [0.0; 3];
        for ch in 0..3 {
            let (p00, p01, p10, p11) = (a[ch] as f64, b[ch] as f64, c[ch] as f64, e[ch] as f64);
            let top = p00 + (p01 - p00) * fc;
            let bottom = p10 + (p11 - p10) * fc;
            out[ch] = top + (bottom - top) * fr;
        }
        out
    }
}
