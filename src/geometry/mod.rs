//! Projections between equirectangular panoramas and camera views (rectilinear and fisheye
//! lenses), per-pixel solid angles, and the reprojection of a panorama into a camera's frame.
//!
//! The simulated camera ([`crate::synth`]) and the comparison harness use this same code, so a
//! synthetic frame and its prediction are made by one geometry.
//!
//! # Conventions
//!
//! **World.** Right-handed, +Y up (zenith), −Z is "forward" (the direction a camera with
//! yaw = pitch = roll = 0 looks at), +X is to the right of that forward direction.
//!
//! **Equirectangular panorama** of h rows and w columns (normally w = 2h). Row 0 is the zenith,
//! row h−1 the nadir. Pixel (row j, column k) covers θ ∈ [jπ/h, (j+1)π/h] and
//! φ ∈ [k·2π/w, (k+1)·2π/w]; its centre is at θ = (j+½)π/h (zenith angle) and
//! φ = (k+½)·2π/w. The longitude λ = φ − π is 0 at the panorama's centre (the boundary
//! between columns w/2−1 and w/2), and λ grows to the right (increasing column), so
//!
//! ```text
//! direction(θ, λ) = (sin θ sin λ,  cos θ,  −sin θ cos λ)
//! ```
//!
//! i.e. the centre column looks along −Z, a quarter of the panorama to the right (λ = +90°)
//! looks along +X, and the seam (columns 0 and w−1 meet at λ = ±180°) looks along +Z.
//! This is the convention of most panorama viewers: yaw = 0 looks at the centre column.
//! Continuous panorama coordinates put pixel centres at integers: `col = φ w/(2π) − ½`,
//! `row = θ h/π − ½`.
//!
//! **Camera frame.** x right, y up, the optical axis along −z (OpenGL style). A [`View`]
//! rotates the camera frame into the world frame as `R = R_yaw · R_pitch · R_roll`:
//! * `yaw_deg` > 0 turns the camera to the right (towards +X, increasing panorama column);
//! * `pitch_deg` > 0 tilts it up (towards the zenith);
//! * `roll_deg` > 0 rotates the camera clockwise about its optical axis as seen from behind
//!   it (its up vector leans to the right), so the scene appears rotated anticlockwise.
//!
//! **Image (sensor) coordinates.** Continuous pixel coordinates (x, y), x ∈ [0, width) to the
//! right, y ∈ [0, height) downwards; pixel (column i, row j) has its centre at (i+½, j+½).
//! The optical axis meets the sensor at its centre (width/2, height/2). A pixel is
//! `sensor_width_mm / width` wide and `sensor_height_mm / height` tall.
//!
//! **Projections** map the off-axis angle θ to the image-plane radius r (mm), focal length f:
//! * [`Projection::Rectilinear`] `r = f tan θ` (pinhole; θ < 90°);
//! * [`Projection::Equidistant`] `r = f θ`;
//! * [`Projection::Equisolid`] `r = 2 f sin(θ/2)` (equal-area).
//!
//! Fisheyes are modelled with a 180° field of view: directions more than 90° off axis (outside
//! the image circle `r = f·π/2` resp. `2f·sin 45°`) have no pixel, and pixels outside the image
//! circle have no direction (`None`). Reference: Kannala, J. & Brandt, S. (2006), *A generic
//! camera model and calibration method for conventional, wide-angle, and fish-eye lenses*,
//! IEEE TPAMI 28(8), Table 1.
//!
//! **Solid angle of a pixel** `dΩ = sin θ / (r · dr/dθ) dA`: rectilinear `cos³θ dA / f²`
//! (integrated exactly over the pixel rectangle), equisolid `dA / f²` (uniform), equidistant
//! `sin θ / (f² θ) dA` (Gauss–Legendre over the pixel). Fisheye pixels cut by the image circle
//! count only their part inside it (estimated by sub-pixel sampling).

use std::f64::consts::PI;

use ndarray::{Array2, Array3, Axis};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::image::Image;

mod distortion;
mod render;
pub use distortion::{FrameDistortion, NormalisedFrame, RadialModel};
pub use render::{adaptive_supersampling, frame_pixel_pitch};

/// Errors in camera descriptions; each names the field and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A camera parameter outside its domain.
    #[error("camera {field} = {value} is invalid: expected {expected}")]
    InvalidCamera {
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The panorama to sample is empty.
    #[error("panorama is {width}×{height}: expected at least 1×1 pixels")]
    EmptyPanorama { width: usize, height: usize },
}

/// Orientation of a camera: yaw, pitch and roll in degrees (see the module's conventions).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct View {
    /// Rotation about the world +Y axis; > 0 turns right (towards increasing panorama column).
    pub yaw_deg: f64,
    /// Elevation of the optical axis; > 0 looks up.
    pub pitch_deg: f64,
    /// Rotation about the optical axis; > 0 is clockwise as seen from behind the camera.
    pub roll_deg: f64,
}

impl View {
    /// A view with the given yaw, pitch and roll (degrees).
    pub fn new(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Self {
        Self {
            yaw_deg,
            pitch_deg,
            roll_deg,
        }
    }

    /// The rotation matrix `R = R_y(−yaw) · R_x(pitch) · R_z(−roll)` taking camera-frame
    /// directions to world directions (row-major, `world = R · camera`).
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let (sy, cy) = (-self.yaw_deg.to_radians()).sin_cos();
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        let (sr, cr) = (-self.roll_deg.to_radians()).sin_cos();
        let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
        let rx = [[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]];
        let rz = [[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]];
        mat_mul(mat_mul(ry, rx), rz)
    }
}

fn mat_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

fn mat_t_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// How a lens maps the off-axis angle θ to the image-plane radius r.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// Pinhole perspective: `r = f tan θ`.
    #[default]
    Rectilinear,
    /// Equidistant ("f-theta") fisheye: `r = f θ`.
    Equidistant,
    /// Equisolid-angle (equal-area) fisheye: `r = 2 f sin(θ/2)`.
    Equisolid,
}

impl Projection {
    /// Every projection, in the order help texts list them.
    pub const ALL: [Projection; 3] = [Self::Rectilinear, Self::Equidistant, Self::Equisolid];

    /// Name as written in manifests and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rectilinear => "rectilinear",
            Self::Equidistant => "equidistant",
            Self::Equisolid => "equisolid",
        }
    }

    /// Largest off-axis angle (radians) that has a pixel: just under 90° for rectilinear
    /// (the horizon of the image plane), 90° for the 180° fisheyes.
    pub fn max_off_axis(self) -> f64 {
        PI / 2.0
    }

    /// Image-plane radius (same unit as `focal_length`) of off-axis angle `theta` (radians).
    /// Kannala & Brandt (2006), Table 1.
    pub fn radius(self, theta: f64, focal_length: f64) -> f64 {
        match self {
            Self::Rectilinear => focal_length * theta.tan(),
            Self::Equidistant => focal_length * theta,
            Self::Equisolid => 2.0 * focal_length * (theta / 2.0).sin(),
        }
    }

    /// Off-axis angle (radians) of image-plane radius `radius`, or `None` beyond the
    /// lens's field of view (outside a fisheye's image circle). Inverse of [`Self::radius`].
    pub fn off_axis(self, radius: f64, focal_length: f64) -> Option<f64> {
        let theta = match self {
            Self::Rectilinear => (radius / focal_length).atan(),
            Self::Equidistant => radius / focal_length,
            Self::Equisolid => {
                let s = radius / (2.0 * focal_length);
                if s > 1.0 {
                    return None;
                }
                2.0 * s.asin()
            }
        };
        (theta <= self.max_off_axis()).then_some(theta)
    }

    /// Solid angle per unit image-plane area, `dΩ/dA = sin θ / (r · dr/dθ)`, at off-axis
    /// angle `theta` (sr per unit²).
    pub fn solid_angle_density(self, theta: f64, focal_length: f64) -> f64 {
        let f2 = focal_length * focal_length;
        match self {
            Self::Rectilinear => theta.cos().powi(3) / f2,
            Self::Equidistant => {
                if theta < 1e-8 {
                    1.0 / f2
                } else {
                    theta.sin() / (theta * f2)
                }
            }
            Self::Equisolid => 1.0 / f2,
        }
    }
}

impl std::fmt::Display for Projection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Projection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown projection `{s}`: expected rectilinear, equidistant or equisolid"))
    }
}

/// A camera: lens projection, focal length, sensor size, pixel grid and orientation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Lens projection.
    pub projection: Projection,
    /// Focal length, mm.
    pub focal_length_mm: f64,
    /// Sensor width, mm.
    pub sensor_width_mm: f64,
    /// Sensor height, mm.
    pub sensor_height_mm: f64,
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Orientation of the camera in the world.
    pub view: View,
}

impl CameraModel {
    /// Checks every field's domain; the error names the field.
    pub fn validate(&self) -> Result<(), GeometryError> {
        for (field, value) in [
            ("focal_length_mm", self.focal_length_mm),
            ("sensor_width_mm", self.sensor_width_mm),
            ("sensor_height_mm", self.sensor_height_mm),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GeometryError::InvalidCamera {
                    field,
                    value,
                    expected: "a positive finite length in mm",
                });
            }
        }
        for (field, value) in [("width", self.width), ("height", self.height)] {
            if value == 0 {
                return Err(GeometryError::InvalidCamera {
                    field,
                    value: 0.0,
                    expected: "at least 1 pixel",
                });
            }
        }
        for (field, value) in [
            ("view.yaw_deg", self.view.yaw_deg),
            ("view.pitch_deg", self.view.pitch_deg),
            ("view.roll_deg", self.view.roll_deg),
        ] {
            if !value.is_finite() {
                return Err(GeometryError::InvalidCamera {
                    field,
                    value,
                    expected: "a finite angle in degrees",
                });
            }
        }
        Ok(())
    }

    /// Pixel pitch (mm) along x and y.
    pub fn pixel_pitch_mm(&self) -> (f64, f64) {
        (
            self.sensor_width_mm / self.width as f64,
            self.sensor_height_mm / self.height as f64,
        )
    }

    /// Image-plane position (mm, x right, y up, origin on the optical axis) of pixel
    /// coordinates (x, y).
    pub fn sensor_position_mm(&self, x: f64, y: f64) -> (f64, f64) {
        let (px, py) = self.pixel_pitch_mm();
        ((x - self.width as f64 / 2.0) * px, (self.height as f64 / 2.0 - y) * py)
    }

    /// Off-axis angle (radians) at pixel coordinates (x, y), or `None` outside the field of
    /// view (a fisheye's image circle).
    pub fn off_axis_angle(&self, x: f64, y: f64) -> Option<f64> {
        let (u, v) = self.sensor_position_mm(x, y);
        self.projection.off_axis(u.hypot(v), self.focal_length_mm)
    }

    /// Unit direction in the camera frame (x right, y up, optical axis −z) of pixel
    /// coordinates (x, y), or `None` outside the field of view.
    pub fn camera_direction(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        let (u, v) = self.sensor_position_mm(x, y);
        let r = u.hypot(v);
        let theta = self.projection.off_axis(r, self.focal_length_mm)?;
        if r == 0.0 {
            return Some([0.0, 0.0, -1.0]);
        }
        let s = theta.sin() / r;
        Some([u * s, v * s, -theta.cos()])
    }

    /// Unit world direction seen by pixel coordinates (x, y) (pixel centres at half
    /// integers), or `None` outside a fisheye's image circle / beyond 90° off axis.
    pub fn pixel_direction(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        let d = self.camera_direction(x, y)?;
        Some(mat_vec(&self.view.rotation(), d))
    }

    /// Pixel coordinates (x, y) where world direction `direction` (any length > 0) is imaged,
    /// or `None` when it is outside the field of view or falls off the sensor.
    /// Inverse of [`Self::pixel_direction`].
    pub fn project(&self, direction: [f64; 3]) -> Option<(f64, f64)> {
        let norm = (direction[0].powi(2) + direction[1].powi(2) + direction[2].powi(2)).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        let d = mat_t_vec(&self.view.rotation(), direction.map(|c| c / norm));
        let rho = d[0].hypot(d[1]);
        let theta = rho.atan2(-d[2]);
        if theta > self.projection.max_off_axis() || (self.projection == Projection::Rectilinear && theta >= PI / 2.0)
        {
            return None;
        }
        let r = self.projection.radius(theta, self.focal_length_mm);
        let (u, v) = if rho == 0.0 { (0.0, 0.0) } else { (r * d[0] / rho, r * d[1] / rho) };
        let (px, py) = self.pixel_pitch_mm();
        let x = u / px + self.width as f64 / 2.0;
        let y = self.height as f64 / 2.0 - v / py;
        let inside = (0.0..=self.width as f64).contains(&x) && (0.0..=self.height as f64).contains(&y);
        inside.then_some((x, y))
    }

    /// Horizontal and vertical field of view (degrees) of a rectilinear camera,
    /// `2 atan(sensor / 2f)`; for fisheyes, the angle the sensor's width/height spans
    /// through the projection (capped at 180°).
    pub fn field_of_view_deg(&self) -> (f64, f64) {
        let f = self.focal_length_mm;
        let span = |half: f64| {
            let theta = self.projection.off_axis(half, f).unwrap_or(PI / 2.0);
            2.0 * theta.to_degrees()
        };
        (span(self.sensor_width_mm / 2.0), span(self.sensor_height_mm / 2.0))
    }

    /// Solid angle (sr) seen by pixel (column `i`, row `j`).
    ///
    /// Rectilinear: exact, from the solid angle of a rectangle on the image plane,
    /// `Ω = Σ ± atan(u v / (f √(f² + u² + v²)))` over its corners. Fisheyes: the density
    /// `sin θ / (r dr/dθ)` (see [`Projection::solid_angle_density`]) integrated over
    /// `samples × samples` sub-pixel midpoints, counting only those inside the image circle
    /// (so pixels cut by the circle count their inside part; error O(1/samples²) for interior
    /// pixels' equidistant density, O(1/samples) for the cut pixels' area).
    pub fn pixel_solid_angle(&self, i: usize, j: usize, samples: usize) -> f64 {
        let f = self.focal_length_mm;
        let (px, py) = self.pixel_pitch_mm();
        if self.projection == Projection::Rectilinear {
            let (u0, v1) = self.sensor_position_mm(i as f64, j as f64);
            let (u1, v0) = self.sensor_position_mm(i as f64 + 1.0, j as f64 + 1.0);
            let g = |u: f64, v: f64| (u * v / (f * (f * f + u * u + v * v).sqrt())).atan();
            return g(u1, v1) - g(u0, v1) - g(u1, v0) + g(u0, v0);
        }
        let n = samples.max(1);
        let mut sum = 0.0;
        for a in 0..n {
            for b in 0..n {
                let x = i as f64 + (b as f64 + 0.5) / n as f64;
                let y = j as f64 + (a as f64 + 0.5) / n as f64;
                if let Some(theta) = self.off_axis_angle(x, y) {
                    sum += self.projection.solid_angle_density(theta, f);
                }
            }
        }
        sum * px * py / (n * n) as f64
    }

    /// Solid angle (sr) of every pixel, shape (height, width); see [`Self::pixel_solid_angle`].
    pub fn solid_angles(&self, samples: usize) -> Array2<f64> {
        let mut out = Array2::<f64>::zeros((self.height, self.width));
        out.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each(|(j, mut row)| {
            for (i, v) in row.iter_mut().enumerate() {
                *v = self.pixel_solid_angle(i, j, samples);
            }
        });
        out
    }
}

/// Unit world direction of zenith angle `theta` and panorama azimuth `phi` (radians,
/// φ = π at the panorama's centre): `(sin θ sin(φ−π), cos θ, −sin θ cos(φ−π))`.
pub fn equirect_direction(theta: f64, phi: f64) -> [f64; 3] {
    let (st, ct) = theta.sin_cos();
    let lambda = phi - PI;
    let (sl, cl) = lambda.sin_cos();
    [st * sl, ct, -st * cl]
}

/// Zenith angle θ ∈ [0, π] and azimuth φ ∈ [0, 2π] of a world direction (any length > 0).
pub fn direction_to_equirect(direction: [f64; 3]) -> (f64, f64) {
    let [x, y, z] = direction;
    let horizontal = x.hypot(z);
    let theta = horizontal.atan2(y);
    let phi = x.atan2(-z) + PI;
    (theta, phi)
}

/// Reprojects an equirectangular panorama into `camera`'s image by bilinear sampling at each
/// pixel centre (see [`render_view_supersampled`] with n = 1).
///
/// Returns the view (same colourspace, attributes describing the camera) and its valid mask
/// (false outside a fisheye's image circle; those pixels are 0).
pub fn render_view(equirect: &Image, camera: &CameraModel) -> (Image, Array2<bool>) {
    render_view_supersampled(equirect, camera, 1)
}

/// Reprojects an equirectangular panorama into `camera`'s image, averaging `n × n` stratified
/// bilinear samples per pixel (sub-pixel midpoints), so a source smaller than a pixel is
/// integrated over the pixel rather than point-sampled. Rows are rendered in parallel
/// (rayon), all maths in f64.
///
/// A pixel is valid when its centre has a direction (inside a fisheye's image circle); its
/// value is the mean of its sub-samples that have one (the centre sample if none does).
/// Invalid pixels are 0. An empty panorama gives an all-zero, all-invalid view.
pub fn render_view_supersampled(equirect: &Image, camera: &CameraModel, n: usize) -> (Image, Array2<bool>) {
    render_view_distorted(equirect, camera, None, n)
}

/// [`render_view_supersampled`] through a real lens: with `distortion`, the ray of frame pixel
/// (x, y) is the ideal projection's ray at the undistorted position
/// [`FrameDistortion::undistort`]`(x, y)`, so straight lines of the scene bend as the lens bends
/// them (lensfun's models map undistorted to distorted coordinates; the ideal projection uses
/// the nominal focal length, as lensfun's `GetRealFocalLength` does when a profile has no
/// `<real-focal-length>`, see [`FrameDistortion`]). A sample whose undistorted position does not
/// exist (the model folds over) has no direction, like a point outside a fisheye's circle.
/// `None` renders exactly as [`render_view_supersampled`].
pub fn render_view_distorted(
    equirect: &Image,
    camera: &CameraModel,
    distortion: Option<&FrameDistortion>,
    n: usize,
) -> (Image, Array2<bool>) {
    let n = n.max(1);
    let (ph, pw, _) = equirect.pixels.dim();
    let mut pixels = Array3::<f32>::zeros((camera.height, camera.width, 3));
    let mut valid = Array2::<bool>::from_elem((camera.height, camera.width), false);
    if ph > 0 && pw > 0 {
        let contiguous = equirect.pixels.as_standard_layout();
        let pano = render::Equirect::new(contiguous.as_slice().expect("standard layout is contiguous"), ph, pw);
        let rays = render::Rays::new(camera);
        let ray = |x: f64, y: f64| match distortion {
            None => rays.world(x, y),
            Some(d) => d.undistort(x, y).and_then(|(xu, yu)| rays.world(xu, yu)),
        };
        // Sub-pixel midpoints, the same for every pixel.
        let offsets: Vec<f64> = (0..n).map(|b| (b as f64 + 0.5) / n as f64).collect();
        let width = camera.width;
        pixels
            .as_slice_mut()
            .expect("new arrays are contiguous")
            .par_chunks_mut(width * 3)
            .zip(valid.as_slice_mut().expect("new arrays are contiguous").par_chunks_mut(width))
            .enumerate()
            .for_each(|(j, (row, row_valid))| {
                for i in 0..width {
                    let Some(centre) = ray(i as f64 + 0.5, j as f64 + 0.5) else {
                        continue;
                    };
                    let mut acc = [0.0f64; 3];
                    let mut count = 0usize;
                    if n == 1 {
                        acc = pano.sample(centre);
                        count = 1;
                    } else {
                        for &oy in &offsets {
                            for &ox in &offsets {
                                if let Some(d) = ray(i as f64 + ox, j as f64 + oy) {
                                    let s = pano.sample(d);
                                    for c in 0..3 {
                                        acc[c] += s[c];
                                    }
                                    count += 1;
                                }
                            }
                        }
                        if count == 0 {
                            acc = pano.sample(centre);
                            count = 1;
                        }
                    }
                    for c in 0..3 {
                        row[i * 3 + c] = (acc[c] / count as f64) as f32;
                    }
                    row_valid[i] = true;
                }
            });
    }
    let mut image = Image::new(pixels, equirect.colourspace);
    let attrs = &mut image.attributes;
    attrs.insert("luxcheck:projection".into(), camera.projection.name().into());
    attrs.insert("luxcheck:focal_length_mm".into(), camera.focal_length_mm.to_string());
    attrs.insert("luxcheck:sensor_width_mm".into(), camera.sensor_width_mm.to_string());
    attrs.insert("luxcheck:sensor_height_mm".into(), camera.sensor_height_mm.to_string());
    attrs.insert("luxcheck:yaw_deg".into(), camera.view.yaw_deg.to_string());
    attrs.insert("luxcheck:pitch_deg".into(), camera.view.pitch_deg.to_string());
    attrs.insert("luxcheck:roll_deg".into(), camera.view.roll_deg.to_string());
    attrs.insert("luxcheck:supersampling".into(), n.to_string());
    if let Some(d) = distortion {
        attrs.insert("luxcheck:distortion_model".into(), d.model.name().into());
    }
    (image, valid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_zero_looks_at_centre_column_and_positive_yaw_turns_right() {
        let cam = |yaw: f64| CameraModel {
            projection: Projection::Rectilinear,
            focal_length_mm: 24.0,
            sensor_width_mm: 36.0,
            sensor_height_mm: 24.0,
            width: 36,
            height: 24,
            view: View::new(yaw, 0.0, 0.0),
        };
        let d = cam(0.0).pixel_direction(18.0, 12.0).unwrap();
        let (theta, phi) = direction_to_equirect(d);
        assert!((theta - PI / 2.0).abs() < 1e-12 && (phi - PI).abs() < 1e-12);
        let d = cam(90.0).pixel_direction(18.0, 12.0).unwrap();
        assert!((d[0] - 1.0).abs() < 1e-12, "yaw 90 looks along +X: {d:?}");
    }

    #[test]
    fn positive_pitch_looks_up_and_positive_roll_leans_up_right() {
        let mut cam = CameraModel {
            projection: Projection::Rectilinear,
            focal_length_mm: 24.0,
            sensor_width_mm: 36.0,
            sensor_height_mm: 24.0,
            width: 36,
            height: 24,
            view: View::new(0.0, 30.0, 0.0),
        };
        let d = cam.pixel_direction(18.0, 12.0).unwrap();
        assert!((d[1] - 0.5).abs() < 1e-12);
        cam.view = View::new(0.0, 0.0, 90.0);
        // Top-centre pixel (image up) now points to world +X (right).
        let d = cam.pixel_direction(18.0, 0.0).unwrap();
        assert!(d[0] > 0.4 && d[1].abs() < 1e-12, "{d:?}");
    }
}
