//! Analytic skies in absolute luminance (cd/m²), rendered as equirectangular panoramas of any
//! size, each with its exact upper-hemisphere illuminance.
//!
//! Scenes and their illuminance `E = ∫_{θ<90°} L cos θ dω`:
//! * [`Scene::Uniform`] `L`: `E = π L` (closed form);
//! * [`Scene::Gradient`] `L(θ) = a + b cos θ` on the whole sphere: `E = π a + 2π b / 3`;
//! * [`Scene::Sun`]: a uniform sky `L_sky` plus a disc of angular radius α and luminance `L_s`
//!   *added* over it, centred at zenith angle θ_s: `E = π L_sky + π L_s sin²α cos θ_s` when the
//!   disc is fully above the horizon (the projected area of a spherical cap); a disc that
//!   straddles the horizon is integrated numerically (see [`sun_disc_illuminance`]);
//! * [`Scene::Cie`]: the ISO 15469:2004 / CIE S 011/E:2003 general sky (15 types; type 1 is the
//!   CIE standard overcast sky, type 12 the CIE standard clear sky) above a uniform ground,
//!   `E` by graded Gauss–Legendre quadrature with an error estimate.
//!
//! # Pixel values
//! Each pixel holds its exact **cos θ-weighted average** of L over its area when it lies above
//! the horizon (`∫_pixel L cos θ dω / ∫_pixel cos θ dω`), the part above the horizon for the
//! horizon row of an odd height, and the plain solid-angle average below. With these values
//! the `exact` row-band integrator reproduces the scene's E to f32 storage rounding (≈1e-7
//! relative), so any error of another method is the method's, not the rendering's.
//! (A physical pixel records the solid-angle average instead; for the gradient sky the two
//! differ by `b·Var_pixel(cos θ)`, i.e. E changes by about `−b (π/h)²/12 · 4π/3`.)
//! Uniform, gradient and azimuthally uniform CIE skies are evaluated per row (closed form or
//! 1-D quadrature per band); the CIE clear sky per pixel by a 4×4 Gauss–Legendre rule; the sun
//! disc per pixel by its coverage (exact along θ, ≥ 256 sub-columns per α along φ; pixels
//! wholly inside or outside the disc exact; measured error ≤ 1.3e-4), whose sum is then rescaled to the disc's exact illuminance (the
//! correction factor is recorded as `sun_sampling_correction`).

use std::f64::consts::PI;

use ndarray::{Array3, Axis};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::quadrature::{gauss_legendre, graded_breakpoints, integrate};
use super::SynthError;
use crate::geometry::equirect_direction;
use crate::photometry::hemisphere::exact_row_weights;
use crate::{Colourspace, Image};

/// The real sun's mean angular radius, degrees.
pub const SUN_RADIUS_DEG: f64 = 0.2666;

/// A sun disc: angular radius, luminance, position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunDisc {
    /// Angular radius α, degrees.
    pub radius_deg: f64,
    /// Disc luminance L_s, cd/m² (added over the sky).
    pub luminance: f64,
    /// Zenith angle of the disc's centre θ_s, degrees (90° = centre on the horizon).
    pub zenith_deg: f64,
    /// Azimuth of the disc's centre: the yaw (degrees) of a camera looking at it
    /// (0 = the panorama's centre column, > 0 to the right).
    pub azimuth_deg: f64,
}

/// An ISO 15469 / CIE S 011 standard general sky type (1…15) and its parameters a…e.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CieSky {
    /// Sky type, 1…15 (1 = CIE standard overcast, 12 = CIE standard clear sky).
    pub sky_type: u8,
    /// Zenith luminance L_z, cd/m².
    pub zenith_luminance: f64,
    /// Sun zenith angle Z_s, degrees (0…90).
    pub sun_zenith_deg: f64,
    /// Sun azimuth: yaw of a camera looking at it, degrees.
    pub sun_azimuth_deg: f64,
    /// Luminance of the ground below the horizon, cd/m² (does not contribute to E).
    pub ground_luminance: f64,
}

/// Gradation (a, b) and indicatrix (c, d, e) parameters of the 15 ISO 15469:2004 sky types
/// (CIE S 011/E:2003, Table 1).
pub const CIE_SKY_PARAMETERS: [[f64; 5]; 15] = [
    [4.0, -0.70, 0.0, -1.0, 0.00],
    [4.0, -0.70, 2.0, -1.5, 0.15],
    [1.1, -0.80, 0.0, -1.0, 0.00],
    [1.1, -0.80, 2.0, -1.5, 0.15],
    [0.0, -1.00, 0.0, -1.0, 0.00],
    [0.0, -1.00, 2.0, -1.5, 0.15],
    [0.0, -1.00, 5.0, -2.5, 0.30],
    [0.0, -1.00, 10.0, -3.0, 0.45],
    [-1.0, -0.55, 2.0, -1.5, 0.15],
    [-1.0, -0.55, 5.0, -2.5, 0.30],
    [-1.0, -0.55, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 24.0, -2.8, 0.15],
];

impl CieSky {
    /// CIE standard overcast sky (type 1).
    pub const OVERCAST: u8 = 1;
    /// CIE standard clear sky, low luminance turbidity (type 12).
    pub const CLEAR: u8 = 12;

    fn parameters(&self) -> [f64; 5] {
        CIE_SKY_PARAMETERS[(self.sky_type.clamp(1, 15) - 1) as usize]
    }

    /// Whether the sky's luminance depends on the zenith angle only (c = e = 0).
    pub fn azimuthally_uniform(&self) -> bool {
        let [_, _, c, _, e] = self.parameters();
        c == 0.0 && e == 0.0
    }

    /// Gradation function φ(Z) = 1 + a exp(b / cos Z) (φ(90°) = 1).
    fn gradation(&self, z: f64) -> f64 {
        let [a, b, ..] = self.parameters();
        let c = z.cos();
        if c <= 0.0 {
            1.0
        } else {
            1.0 + a * (b / c).exp()
        }
    }

    /// Scattering indicatrix f(χ) = 1 + c (exp(d χ) − exp(d π/2)) + e cos²χ.
    fn indicatrix(&self, chi: f64) -> f64 {
        let [_, _, c, d, e] = self.parameters();
        1.0 + c * ((d * chi).exp() - (d * PI / 2.0).exp()) + e * chi.cos().powi(2)
    }

    /// Sky luminance at zenith angle `z` and azimuth `psi` relative to the sun (radians),
    /// `L = L_z f(χ) φ(Z) / (f(Z_s) φ(0))` (ISO 15469:2004 eq. 1–3); χ from the haversine
    /// formula (accurate near the sun).
    pub fn sky_luminance(&self, z: f64, psi: f64) -> f64 {
        let zs = self.sun_zenith_deg.to_radians();
        let h = ((z - zs) / 2.0).sin().powi(2) + z.sin() * zs.sin() * (psi / 2.0).sin().powi(2);
        let chi = 2.0 * h.clamp(0.0, 1.0).sqrt().asin();
        self.zenith_luminance * self.indicatrix(chi) * self.gradation(z) / (self.indicatrix(zs) * self.gradation(0.0))
    }

    fn validate(&self) -> Result<(), SynthError> {
        if !(1..=15).contains(&self.sky_type) {
            return Err(SynthError::invalid("cie.sky_type", self.sky_type as f64, "an ISO 15469 sky type 1…15"));
        }
        positive("cie.zenith_luminance", self.zenith_luminance)?;
        non_negative("cie.ground_luminance", self.ground_luminance)?;
        if !(0.0..=90.0).contains(&self.sun_zenith_deg) {
            return Err(SynthError::invalid("cie.sun_zenith_deg", self.sun_zenith_deg, "an angle in [0°, 90°]"));
        }
        finite("cie.sun_azimuth_deg", self.sun_azimuth_deg)
    }

    /// Upper-hemisphere illuminance by Gauss–Legendre quadrature: 1-D in Z for azimuthally
    /// uniform types; otherwise 2-D in (Z, ψ) with panels graded geometrically towards the
    /// sun, where L has a cusp (f depends on |χ|). Returns (E, error estimate): the difference
    /// between 24- and 32-point rules on the same panels.
    pub fn illuminance(&self) -> (f64, f64) {
        let e = |n: usize| self.illuminance_quadrature(n);
        let (coarse, fine) = (e(24), e(32));
        (fine, (fine - coarse).abs())
    }

    fn illuminance_quadrature(&self, n: usize) -> f64 {
        if self.azimuthally_uniform() {
            let f = |z: f64| self.sky_luminance(z, 0.0) * z.cos() * z.sin() * 2.0 * PI;
            // Graded towards the horizon, where exp(b / cos Z) varies fastest.
            let pts = graded_breakpoints(PI / 2.0, 0.0, 8, 0.3);
            return pts.windows(2).map(|p| integrate(f, p[1], p[0], n)).sum();
        }
        let zs = self.sun_zenith_deg.to_radians().min(PI / 2.0);
        let mut z_pts = graded_breakpoints(zs, 0.0, 14, 0.25);
        z_pts.reverse();
        if zs < PI / 2.0 {
            z_pts.extend(graded_breakpoints(zs, PI / 2.0, 14, 0.25).into_iter().skip(1));
        }
        let psi_pts = graded_breakpoints(0.0, PI, 14, 0.25);
        let (x, w) = gauss_legendre(n);
        let rule = |a: f64, b: f64| -> Vec<(f64, f64)> {
            let (h, m) = (0.5 * (b - a), 0.5 * (a + b));
            x.iter().zip(&w).map(|(xi, wi)| (m + h * xi, wi * h)).collect()
        };
        let psi_nodes: Vec<(f64, f64)> = psi_pts.windows(2).flat_map(|p| rule(p[0], p[1])).collect();
        let z_nodes: Vec<(f64, f64)> = z_pts.windows(2).filter(|p| p[1] > p[0]).flat_map(|p| rule(p[0], p[1])).collect();
        // Symmetric in ψ → integrate over [0, π] and double.
        2.0 * z_nodes
            .par_iter()
            .map(|&(z, wz)| {
                let row: f64 = psi_nodes.iter().map(|&(psi, wp)| wp * self.sky_luminance(z, psi)).sum();
                wz * row * z.cos() * z.sin()
            })
            .sum::<f64>()
    }
}

/// An analytic scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Scene {
    /// Uniform luminance everywhere.
    Uniform {
        /// L, cd/m².
        luminance: f64,
    },
    /// `L(θ) = a + b cos θ` on the whole sphere (needs a ≥ |b| so L ≥ 0).
    Gradient {
        /// a, cd/m².
        a: f64,
        /// b, cd/m².
        b: f64,
    },
    /// Uniform sky plus a sun disc added over it; the ground (θ > 90°) has the sky's luminance.
    Sun {
        /// Sky luminance, cd/m².
        sky_luminance: f64,
        /// The disc.
        sun: SunDisc,
    },
    /// ISO 15469 / CIE S 011 general sky over a uniform ground.
    Cie(CieSky),
}

/// A scene's exact upper-hemisphere illuminance and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExactIlluminance {
    /// E, lx.
    pub lux: f64,
    /// Bound (closed form: 0) or estimate (quadrature) of the absolute error of `lux`, lx.
    pub error_bound: f64,
    /// `"closed form"`, `"closed form + gauss-legendre (straddling sun)"` or `"gauss-legendre"`.
    pub method: &'static str,
}

fn finite(name: &'static str, v: f64) -> Result<(), SynthError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SynthError::invalid(name, v, "a finite number"))
    }
}
fn positive(name: &'static str, v: f64) -> Result<(), SynthError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SynthError::invalid(name, v, "a positive finite number"))
    }
}
fn non_negative(name: &'static str, v: f64) -> Result<(), SynthError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SynthError::invalid(name, v, "a finite number ≥ 0"))
    }
}

impl SunDisc {
    /// A disc of the real sun's size.
    pub fn new(luminance: f64, zenith_deg: f64, azimuth_deg: f64) -> Self {
        Self {
            radius_deg: SUN_RADIUS_DEG,
            luminance,
            zenith_deg,
            azimuth_deg,
        }
    }

    fn validate(&self) -> Result<(), SynthError> {
        if !(self.radius_deg.is_finite() && self.radius_deg > 0.0 && self.radius_deg <= 45.0) {
            return Err(SynthError::invalid("sun.radius_deg", self.radius_deg, "an angle in (0°, 45°]"));
        }
        non_negative("sun.luminance", self.luminance)?;
        if !(0.0..=180.0).contains(&self.zenith_deg) {
            return Err(SynthError::invalid("sun.zenith_deg", self.zenith_deg, "an angle in [0°, 180°]"));
        }
        finite("sun.azimuth_deg", self.azimuth_deg)
    }

    /// Unit direction of the disc's centre.
    pub fn direction(&self) -> [f64; 3] {
        equirect_direction(self.zenith_deg.to_radians(), self.azimuth_deg.to_radians() + PI)
    }

    /// Whether the whole disc is above the horizon.
    pub fn fully_above_horizon(&self) -> bool {
        self.zenith_deg + self.radius_deg <= 90.0
    }
}

/// Illuminance of a disc of luminance 1, angular radius `alpha` and centre zenith angle
/// `theta_s` (radians) from its part above the horizon: `∫_{disc, cos θ>0} cos θ dω`.
///
/// Fully above: `π sin²α cos θ_s` (closed form). Otherwise, in disc-centred polar coordinates
/// (β from the centre, ψ round it) `cos θ = cos β cos θ_s − sin β sin θ_s cos ψ`; the ψ integral
/// of its positive part is analytic, `2[A(π − ψ₀) + B sin ψ₀]` with ψ₀ = acos(A/B), and the
/// β integral is done by Gauss–Legendre on panels graded towards the kink at β* = |90° − θ_s|.
/// Returns (value, error estimate = |24-point − 32-point|).
pub fn sun_disc_illuminance(alpha: f64, theta_s: f64) -> (f64, f64) {
    if theta_s + alpha <= PI / 2.0 {
        return (PI * alpha.sin().powi(2) * theta_s.cos(), 0.0);
    }
    if theta_s - alpha >= PI / 2.0 {
        return (0.0, 0.0);
    }
    let ring = |beta: f64| {
        let a = beta.cos() * theta_s.cos();
        let b = beta.sin() * theta_s.sin();
        let inner = if a >= b {
            2.0 * PI * a
        } else if a <= -b {
            0.0
        } else {
            let psi0 = (a / b).clamp(-1.0, 1.0).acos();
            2.0 * (a * (PI - psi0) + b * psi0.sin())
        };
        beta.sin() * inner
    };
    let kink = (PI / 2.0 - theta_s).abs().min(alpha);
    let quad = |n: usize| {
        let mut total = integrate(ring, 0.0, kink, n);
        let pts = graded_breakpoints(kink, alpha, 16, 0.3);
        total += pts.windows(2).map(|p| integrate(ring, p[0], p[1], n)).sum::<f64>();
        total
    };
    let (coarse, fine) = (quad(24), quad(32));
    (fine, (fine - coarse).abs())
}

impl Scene {
    /// Checks the scene's parameters; the error names the field.
    pub fn validate(&self) -> Result<(), SynthError> {
        match self {
            Self::Uniform { luminance } => positive("luminance", *luminance),
            Self::Gradient { a, b } => {
                finite("gradient.b", *b)?;
                positive("gradient.a", *a)?;
                if *a < b.abs() {
                    return Err(SynthError::invalid("gradient.a", *a, "a ≥ |b| so that L = a + b cos θ ≥ 0"));
                }
                Ok(())
            }
            Self::Sun { sky_luminance, sun } => {
                non_negative("sky_luminance", *sky_luminance)?;
                sun.validate()
            }
            Self::Cie(cie) => cie.validate(),
        }
    }

    /// Short name: `uniform`, `gradient`, `sun`, `cie-overcast`, `cie-clear`, `cie-type-N`.
    pub fn name(&self) -> String {
        match self {
            Self::Uniform { .. } => "uniform".into(),
            Self::Gradient { .. } => "gradient".into(),
            Self::Sun { .. } => "sun".into(),
            Self::Cie(c) if c.sky_type == CieSky::OVERCAST => "cie-overcast".into(),
            Self::Cie(c) if c.sky_type == CieSky::CLEAR => "cie-clear".into(),
            Self::Cie(c) => format!("cie-type-{}", c.sky_type),
        }
    }

    /// The scene's exact upper-hemisphere illuminance (see the module doc for each formula).
    ///
    /// ```
    /// use luxcheck::synth::scenes::Scene;
    /// let e = Scene::Gradient { a: 3.0, b: 1.5 }.exact_illuminance();
    /// assert!((e.lux - (3.0 * std::f64::consts::PI + std::f64::consts::PI)).abs() < 1e-12);
    /// ```
    pub fn exact_illuminance(&self) -> ExactIlluminance {
        match *self {
            Self::Uniform { luminance } => ExactIlluminance {
                lux: PI * luminance,
                error_bound: 0.0,
                method: "closed form",
            },
            Self::Gradient { a, b } => ExactIlluminance {
                lux: PI * a + 2.0 * PI * b / 3.0,
                error_bound: 0.0,
                method: "closed form",
            },
            Self::Sun { sky_luminance, sun } => {
                let (disc, err) = sun_disc_illuminance(sun.radius_deg.to_radians(), sun.zenith_deg.to_radians());
                ExactIlluminance {
                    lux: PI * sky_luminance + sun.luminance * disc,
                    error_bound: sun.luminance * err,
                    method: if sun.fully_above_horizon() || sun.zenith_deg - sun.radius_deg >= 90.0 {
                        "closed form"
                    } else {
                        "closed form + gauss-legendre (straddling sun)"
                    },
                }
            }
            Self::Cie(cie) => {
                let (lux, error_bound) = cie.illuminance();
                ExactIlluminance {
                    lux,
                    error_bound,
                    method: "gauss-legendre",
                }
            }
        }
    }

    /// Point luminance in direction (θ from the zenith, φ panorama azimuth), cd/m².
    pub fn luminance(&self, theta: f64, phi: f64) -> f64 {
        match *self {
            Self::Uniform { luminance } => luminance,
            Self::Gradient { a, b } => a + b * theta.cos(),
            Self::Sun { sky_luminance, sun } => {
                let d = equirect_direction(theta, phi);
                let s = sun.direction();
                let dot = d[0] * s[0] + d[1] * s[1] + d[2] * s[2];
                if dot >= sun.radius_deg.to_radians().cos() {
                    sky_luminance + sun.luminance
                } else {
                    sky_luminance
                }
            }
            Self::Cie(cie) => {
                if theta >= PI / 2.0 {
                    cie.ground_luminance
                } else {
                    let psi = phi - (cie.sun_azimuth_deg.to_radians() + PI);
                    cie.sky_luminance(theta, psi)
                }
            }
        }
    }

    /// Per-row pixel values of an h-row panorama, when every row is constant (uniform,
    /// gradient, azimuthally uniform CIE skies); `None` otherwise. Values follow the module's
    /// pixel rule (cos-weighted band means above the horizon), in f64, so the sweeps can
    /// integrate huge panoramas from their rows alone.
    pub fn row_values(&self, height: usize) -> Option<Vec<f64>> {
        let band = PI / height as f64;
        let rows = (0..height).map(|j| {
            let (t0, t1) = (j as f64 * band, (j + 1) as f64 * band);
            match *self {
                Self::Uniform { luminance } => luminance,
                Self::Gradient { a, b } => {
                    let (c0, c1) = (t0.cos(), t1.cos());
                    let mean_cos = if 2 * j + 1 < height {
                        // ∫cos²θ sinθ / ∫cosθ sinθ over the band.
                        (2.0 / 3.0) * (c0.powi(3) - c1.powi(3)) / (c0 * c0 - c1 * c1)
                    } else if 2 * j + 1 == height {
                        // Odd h, horizon row: upper half [t0, π/2], cos-weighted.
                        (2.0 / 3.0) * c0
                    } else {
                        // Below: solid-angle mean of cos θ.
                        (c0 + c1) / 2.0
                    };
                    a + b * mean_cos
                }
                Self::Cie(cie) if cie.azimuthally_uniform() => {
                    let f = |z: f64| cie.sky_luminance(z, 0.0);
                    if 2 * j >= height {
                        cie.ground_luminance
                    } else {
                        let top = t1.min(PI / 2.0);
                        let num = integrate(|z| f(z) * z.cos() * z.sin(), t0, top, 32);
                        let den = integrate(|z| z.cos() * z.sin(), t0, top, 32);
                        num / den
                    }
                }
                _ => f64::NAN,
            }
        });
        match self {
            Self::Uniform { .. } | Self::Gradient { .. } => Some(rows.collect()),
            Self::Cie(c) if c.azimuthally_uniform() => Some(rows.collect()),
            _ => None,
        }
    }

    /// Σ_k L(j, k) of every row of the h-row, 2h-column panorama [`Self::render_with`] would
    /// write, in f64 and without storing the image (per-row values, the sun's coverage list, or
    /// per-pixel averages of the CIE clear sky summed row by row).
    pub fn row_sums(&self, height: usize, rendering: SunRendering) -> Result<Vec<f64>, SynthError> {
        self.validate()?;
        if height < 2 {
            return Err(SynthError::invalid("height", height as f64, "at least 2 rows"));
        }
        let width = 2 * height;
        if let Some(rows) = self.row_values(height) {
            return Ok(rows.into_iter().map(|v| v * width as f64).collect());
        }
        Ok(match self {
            Self::Sun { sky_luminance, sun } => {
                let mut sums = vec![sky_luminance * width as f64; height];
                for (j, _, c) in sun_coverage(sun, height, width, rendering).0 {
                    sums[j] += sun.luminance * c;
                }
                sums
            }
            Self::Cie(cie) => {
                let scene = *self;
                (0..height)
                    .into_par_iter()
                    .map(|j| {
                        if 2 * j >= height {
                            return cie.ground_luminance * width as f64;
                        }
                        (0..width)
                            .map(|k| pixel_average(j, k, height, width, 4, true, &|t, p| scene.luminance(t.min(PI / 2.0 - 1e-12), p)))
                            .sum()
                    })
                    .collect()
            }
            _ => unreachable!("row-constant scenes are handled above"),
        })
    }

    /// Renders the scene as an equirectangular panorama of `height` rows and 2·`height`
    /// columns (linear sRGB, R = G = B = L in cd/m²), following the module's pixel rule.
    ///
    /// The image's attributes carry the scene (JSON) and its exact illuminance:
    /// `luxcheck:scene`, `luxcheck:exact_lux`, `luxcheck:exact_lux_error_bound`,
    /// `luxcheck:exact_lux_method`, and for sun scenes `luxcheck:sun_sampling_correction`.
    pub fn render(&self, height: usize) -> Result<Image, SynthError> {
        self.render_with(height, SunRendering::Coverage)
    }

    /// [`Self::render`] with a choice of sun rendering (the sweeps compare point sampling).
    pub fn render_with(&self, height: usize, rendering: SunRendering) -> Result<Image, SynthError> {
        self.validate()?;
        if height < 2 {
            return Err(SynthError::invalid("height", height as f64, "at least 2 rows"));
        }
        let width = 2 * height;
        let mut values = ndarray::Array2::<f64>::zeros((height, width));
        let mut correction = None;
        match self {
            _ if self.row_values(height).is_some() => {
                let rows = self.row_values(height).unwrap_or_default();
                for (mut row, v) in values.axis_iter_mut(Axis(0)).zip(rows) {
                    row.fill(v);
                }
            }
            Self::Cie(cie) => render_cie_clear(cie, &mut values),
            Self::Sun { sky_luminance, sun } => {
                values.fill(*sky_luminance);
                correction = Some(add_sun_disc(sun, &mut values, rendering));
            }
            _ => unreachable!("row-constant scenes are handled above"),
        }
        let mut pixels = Array3::<f32>::zeros((height, width, 3));
        for ((j, k), v) in values.indexed_iter() {
            for c in 0..3 {
                pixels[[j, k, c]] = *v as f32;
            }
        }
        let mut image = Image::new(pixels, Colourspace::Srgb);
        let exact = self.exact_illuminance();
        let attrs = &mut image.attributes;
        attrs.insert("luxcheck:scene".into(), serde_json::to_string(self).unwrap_or_default());
        attrs.insert("luxcheck:exact_lux".into(), format!("{:.17e}", exact.lux));
        attrs.insert("luxcheck:exact_lux_error_bound".into(), format!("{:.3e}", exact.error_bound));
        attrs.insert("luxcheck:exact_lux_method".into(), exact.method.into());
        attrs.insert("luxcheck:pixel_rule".into(), "cos-weighted area mean above the horizon".into());
        if let Some(c) = correction {
            attrs.insert("luxcheck:sun_sampling_correction".into(), format!("{c:.12}"));
        }
        Ok(image)
    }
}

/// The zenith-angle band [θ₀, θ₁] of row `j` of `h` that the pixel rules integrate, and whether
/// it lies above the horizon: a row straddling the horizon keeps its upper part (θ₁ = π/2),
/// a row below it starts at π/2 at the earliest.
fn pixel_theta_band(j: usize, h: usize) -> (f64, f64, bool) {
    let band = PI / h as f64;
    let (mut t0, mut t1) = (j as f64 * band, (j + 1) as f64 * band);
    let above = 2 * j < h;
    if above && 2 * (j + 1) > h {
        t1 = PI / 2.0;
    }
    if !above {
        t0 = t0.max(PI / 2.0);
    }
    (t0, t1, above)
}

/// Weighted sub-pixel average of `f(θ, φ)` over pixel (j, k) of an (h, w) panorama with an
/// `n × n` rule: cos θ-weighted above the horizon (upper part only for a horizon row), solid
/// angle below. `gauss` picks Gauss–Legendre nodes (smooth f) or midpoints (indicator f).
fn pixel_average(j: usize, k: usize, h: usize, w: usize, n: usize, gauss: bool, f: &dyn Fn(f64, f64) -> f64) -> f64 {
    let (t0, t1, above) = pixel_theta_band(j, h);
    let (p0, p1) = (k as f64 * 2.0 * PI / w as f64, (k + 1) as f64 * 2.0 * PI / w as f64);
    let nodes: Vec<(f64, f64)> = if gauss {
        let (x, wt) = gauss_legendre(n);
        x.iter().zip(&wt).map(|(a, b)| (0.5 * (a + 1.0), 0.5 * b)).collect()
    } else {
        (0..n).map(|i| ((i as f64 + 0.5) / n as f64, 1.0 / n as f64)).collect()
    };
    let (mut num, mut den) = (0.0, 0.0);
    for &(u, wu) in &nodes {
        let theta = t0 + (t1 - t0) * u;
        let weight = wu * theta.sin() * if above { theta.cos() } else { 1.0 };
        let mut row = 0.0;
        for &(v, wv) in &nodes {
            row += wv * f(theta, p0 + (p1 - p0) * v);
        }
        num += weight * row;
        den += weight;
    }
    if den > 0.0 {
        num / den
    } else {
        f((t0 + t1) / 2.0, (p0 + p1) / 2.0)
    }
}

fn render_cie_clear(cie: &CieSky, values: &mut ndarray::Array2<f64>) {
    let (h, w) = values.dim();
    let scene = Scene::Cie(*cie);
    values.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each(|(j, mut row)| {
        for (k, v) in row.iter_mut().enumerate() {
            *v = if 2 * j >= h {
                cie.ground_luminance
            } else {
                pixel_average(j, k, h, w, 4, true, &|t, p| scene.luminance(t.min(PI / 2.0 - 1e-12), p))
            };
        }
    });
}

/// Fraction of pixel (j, k) covered by the disc of centre `s` and cos(radius) `cos_alpha`,
/// weighted as the module's pixel rule says (cos θ above the horizon, solid angle below).
///
/// Midpoint rule over `n` sub-columns in φ; along each sub-column's meridian the disc is the
/// θ-interval where `A sin θ + B cos θ = R cos(θ − θ₀) ≥ cos α`, i.e. |θ − θ₀| ≤ acos(cos α / R),
/// and the weight of its overlap with the pixel is integrated in closed form
/// (`∫ sin θ cos θ = Δ(sin²θ)/2`, `∫ sin θ = −Δ cos θ`). Disc edges along θ (e.g. a sun at a
/// pole) are therefore exact; only the φ direction is sampled.
fn sun_pixel_coverage(j: usize, k: usize, h: usize, w: usize, n: usize, s: [f64; 3], cos_alpha: f64) -> f64 {
    let (t0, t1, above) = pixel_theta_band(j, h);
    let weight = |a: f64, b: f64| {
        if above {
            (b.sin().powi(2) - a.sin().powi(2)) / 2.0
        } else {
            a.cos() - b.cos()
        }
    };
    let total = weight(t0, t1);
    if total.is_nan() || total <= 0.0 {
        return 0.0;
    }
    let dphi = 2.0 * PI / w as f64;
    let mut covered = 0.0;
    for m in 0..n {
        let lambda = (k as f64 + (m as f64 + 0.5) / n as f64) * dphi - PI;
        let (sl, cl) = lambda.sin_cos();
        let a = sl * s[0] - cl * s[2];
        let b = s[1];
        let r = a.hypot(b);
        if r < cos_alpha {
            continue;
        }
        let delta = (cos_alpha / r).clamp(-1.0, 1.0).acos();
        let theta0 = a.atan2(b);
        for centre in [theta0 - 2.0 * PI, theta0, theta0 + 2.0 * PI] {
            let (lo, hi) = ((centre - delta).max(t0), (centre + delta).min(t1));
            if hi > lo {
                covered += weight(lo, hi);
            }
        }
    }
    (covered / (n as f64 * total)).clamp(0.0, 1.0)
}

/// How the sun disc is turned into pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SunRendering {
    /// Each pixel's exact (cos-weighted) coverage, rescaled to the disc's exact illuminance.
    #[default]
    Coverage,
    /// Naive point sampling: a pixel is all sun if its centre is inside the disc, else sky.
    PointSampled,
}

/// The pixels (row, column, coverage ∈ (0, 1]) the disc touches in an (h, w) panorama, and the
/// factor applied to the coverage of rows above the horizon so that their sum equals the
/// disc's exact illuminance (1 for point sampling, which is not corrected).
pub fn sun_coverage(sun: &SunDisc, h: usize, w: usize, rendering: SunRendering) -> (Vec<(usize, usize, f64)>, f64) {
    let alpha = sun.radius_deg.to_radians();
    let ts = sun.zenith_deg.to_radians();
    let s = sun.direction();
    let cos_alpha = alpha.cos();
    let band = PI / h as f64;
    let dphi = 2.0 * PI / w as f64;
    let j_lo = (((ts - alpha) / band).floor().max(0.0) as usize).saturating_sub(1);
    let j_hi = (((ts + alpha) / band).ceil() as usize + 1).min(h);
    let pole = ts - alpha <= band || ts + alpha >= PI - band;
    let phi_s = sun.azimuth_deg.to_radians() + PI;
    // Sub-sample spacing ≤ α/256 along φ·sin θ; θ is integrated exactly per sub-sample.
    let n_for = |sin_max: f64| ((256.0 * dphi * sin_max / alpha).ceil() as usize).clamp(4, 4096);
    let mut coverage: Vec<(usize, usize, f64)> = Vec::new();
    for j in j_lo..j_hi {
        let (t0, t1) = (j as f64 * band, (j + 1) as f64 * band);
        let min_sin = t0.sin().min(t1.sin());
        let columns: Vec<usize> = if pole || alpha.sin() >= min_sin {
            (0..w).collect()
        } else {
            let half = (alpha.sin() / min_sin).asin() + 2.0 * dphi;
            let c0 = ((phi_s - half) / dphi).floor() as i64;
            let c1 = ((phi_s + half) / dphi).ceil() as i64;
            let mut cols: Vec<usize> = (c0..=c1).map(|c| c.rem_euclid(w as i64) as usize).collect();
            cols.sort_unstable();
            cols.dedup();
            cols
        };
        let pix: Vec<(usize, usize, f64)> = columns
            .par_iter()
            .filter_map(|&k| {
                let tc = (t0 + t1) / 2.0;
                let pc = (k as f64 + 0.5) * dphi;
                let d = equirect_direction(tc, pc);
                let delta = (d[0] * s[0] + d[1] * s[1] + d[2] * s[2]).clamp(-1.0, 1.0).acos();
                let radius = (band / 2.0).hypot(t0.sin().max(t1.sin()).max(if t0 < PI / 2.0 && t1 > PI / 2.0 { 1.0 } else { 0.0 }) * dphi / 2.0);
                let c = if rendering == SunRendering::PointSampled {
                    if delta <= alpha {
                        1.0
                    } else {
                        0.0
                    }
                } else if delta - radius > alpha {
                    0.0
                } else if delta + radius < alpha {
                    1.0
                } else {
                    sun_pixel_coverage(j, k, h, w, n_for(t0.sin().max(t1.sin())), s, cos_alpha)
                };
                (c > 0.0).then_some((j, k, c))
            })
            .collect();
        coverage.extend(pix);
    }
    if rendering == SunRendering::PointSampled {
        return (coverage, 1.0);
    }
    let row_w = exact_row_weights(h, w);
    let rendered: f64 = coverage.iter().map(|&(j, _, c)| row_w[j] * c).sum::<f64>();
    let (target, _) = sun_disc_illuminance(alpha, ts);
    let correction = if rendered > 0.0 && target > 0.0 { target / rendered } else { 1.0 };
    for (j, _, c) in coverage.iter_mut() {
        if 2 * *j < h {
            *c *= correction;
        }
    }
    (coverage, correction)
}

/// Adds the disc's coverage-weighted luminance to `values`; returns the coverage correction.
fn add_sun_disc(sun: &SunDisc, values: &mut ndarray::Array2<f64>, rendering: SunRendering) -> f64 {
    let (h, w) = values.dim();
    let (coverage, correction) = sun_coverage(sun, h, w, rendering);
    for (j, k, c) in coverage {
        values[[j, k]] += sun.luminance * c;
    }
    correction
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straddling_disc_integral_is_continuous_with_the_closed_form() {
        // Just above the horizon the numerical branch and the closed form must agree.
        let alpha = 2f64.to_radians();
        let closed = PI * alpha.sin().powi(2) * (88.0f64).to_radians().cos();
        let ring = |ts: f64| sun_disc_illuminance(alpha, ts).0;
        // Force the numerical branch by asking for θ_s + α a hair above 90°.
        let num = ring(88.0f64.to_radians() + 1e-9);
        assert!((num / closed - 1.0).abs() < 1e-6, "{num} vs {closed}");
        // Centre on the horizon: by symmetry of cos θ about the horizon... the visible half's
        // integral is ∫ over the half-disc of cos θ, analytic for small α ≈ (2/3) α³.
        let half = sun_disc_illuminance(alpha, PI / 2.0).0;
        // Small-angle approximation error is O(α²) ≈ 1e-3 at α = 2°, so 3e-3.
        assert!((half / (2.0 / 3.0 * alpha.powi(3)) - 1.0).abs() < 3e-3, "{half}");
    }
}
