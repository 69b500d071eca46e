//! Upper-hemisphere illuminance of equirectangular panoramas and absolute luminance
//! calibration.
//!
//! `E_v = ∫_{upper hemisphere} L(θ, φ) cos θ dω`, θ from the zenith, with luminance from
//! linear RGB and the colourspace's luminance weights. Each method reduces the panorama
//! to one f64 sum per row (rows in parallel, pixels accumulated in f64) and weights the
//! rows; they differ only in the row weights:
//!
//! * [`IlluminanceMethod::Lagarde2016`] — colour-hdri 0.2.6
//!   `upper_hemisphere_illuminance_Lagarde2016`, biases included: row j of h has
//!   θ_j = π j / (h − 1) (row *edges*, poles included) and weight
//!   `2π² / (w h) · cos θ_j sin θ_j` where `cos θ_j > 0`. Biased low by about 1/h and
//!   zero for h ≤ 2. Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016).
//!   *An Artist-Friendly Workflow for Panoramic HDRI*, SIGGRAPH 2016 course notes.
//! * [`IlluminanceMethod::Exact`] — each row is a band θ ∈ [jπ/h, (j+1)π/h] of pixel
//!   *area*; its weight is the band's exact integral
//!   `∫∫ cos θ sin θ dθ dφ = (sin²θ₁ − sin²θ₀)/2 · 2π/w`, the band clipped at the horizon.
//!   A uniform L = 1 gives π to rounding at every size; an odd h's horizon row counts
//!   its upper half only.
//! * [`IlluminanceMethod::PixelCentre`] — midpoint rule on pixel centres,
//!   `cos θ_c sin θ_c · (π/h)(2π/w)`: the naive quadrature, kept for the stability sweeps.

use ndarray::{ArrayView3, ArrayViewMut3, Axis};
use rayon::prelude::*;
use std::f64::consts::PI;

use super::PhotometryError;

/// A pixel sample the integrators accept: `f32` (images) or `f64` (exact test inputs);
/// every sample is widened to f64 before it is accumulated.
pub trait Sample: Copy + Send + Sync + Into<f64> {}
impl Sample for f32 {}
impl Sample for f64 {}

/// A named upper-hemisphere illuminance integrator (a registry in the colour-science sense).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IlluminanceMethod {
    /// colour-hdri-compatible row-edge quadrature (biased low ~1/h).
    Lagarde2016,
    /// Exact integral of each row band (unbiased for piecewise-constant rows).
    #[default]
    Exact,
    /// Midpoint rule at pixel centres.
    #[serde(rename = "pixel_centre")]
    PixelCentre,
}

impl IlluminanceMethod {
    /// Every method, in registry order.
    pub const ALL: [IlluminanceMethod; 3] = [Self::Lagarde2016, Self::Exact, Self::PixelCentre];

    /// The name used on the command line, in manifests and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lagarde2016 => "lagarde2016",
            Self::Exact => "exact",
            Self::PixelCentre => "pixel_centre",
        }
    }

    /// Looks a method up by name (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name().eq_ignore_ascii_case(name))
    }

    /// Whether the method integrates over a full sphere of known extent and so needs a
    /// 2:1 panorama. `lagarde2016` is bit-compatible with colour-hdri, which accepts any shape.
    pub fn requires_equirectangular(self) -> bool {
        !matches!(self, Self::Lagarde2016)
    }

    /// The weight of every row of an h-row, w-column panorama.
    pub fn row_weights(self, height: usize, width: usize) -> Vec<f64> {
        match self {
            Self::Lagarde2016 => lagarde2016_row_weights(height, width),
            Self::Exact => exact_row_weights(height, width),
            Self::PixelCentre => pixel_centre_row_weights(height, width),
        }
    }
}

impl std::fmt::Display for IlluminanceMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for IlluminanceMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| {
            let known: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
            format!("unknown illuminance method `{s}`: expected one of {}", known.join(", "))
        })
    }
}

/// Row weights of colour-hdri's `upper_hemisphere_illuminance_Lagarde2016`:
/// θ_j = `linspace(0, 1, h)[j] · π`, weight `cos θ_j sin θ_j · 2π² / (w h)` where cos θ_j > 0.
///
/// θ_j is computed as numpy's `linspace` does (j · (1/(h−1)), last element exactly 1) so
/// that even the `cos(π/2) ≈ 6e-17 > 0` row of h = 3 matches colour-hdri.
pub fn lagarde2016_row_weights(height: usize, width: usize) -> Vec<f64> {
    let scale = 2.0 * PI * PI / (width as f64 * height as f64);
    let step = if height > 1 { 1.0 / (height - 1) as f64 } else { 0.0 };
    (0..height)
        .map(|j| {
            let t = if height > 1 && j == height - 1 { 1.0 } else { j as f64 * step };
            let theta = t * PI;
            let (sin, cos) = theta.sin_cos();
            if cos > 0.0 {
                cos * sin * scale
            } else {
                0.0
            }
        })
        .collect()
}

/// Row weights of the exact band integral: row j covers θ ∈ [jπ/h, (j+1)π/h], clipped at
/// the horizon, weight `(sin²θ₁ − sin²θ₀)/2 · 2π/w = π/w · sin(θ₁+θ₀) sin(θ₁−θ₀)`.
///
/// Which rows lie above, across or below the horizon is decided in integers (2j vs h),
/// so no rounding of jπ/h can leak a row of the ground into the sum.
pub fn exact_row_weights(height: usize, width: usize) -> Vec<f64> {
    let band = PI / height as f64;
    (0..height)
        .map(|j| {
            if 2 * j >= height {
                return 0.0; // entirely at or below the horizon
            }
            let theta0 = j as f64 * band;
            let theta1 = if 2 * (j + 1) >= height { PI / 2.0 } else { (j + 1) as f64 * band };
            PI / width as f64 * (theta1 + theta0).sin() * (theta1 - theta0).sin()
        })
        .collect()
}

/// Row weights of the midpoint rule at pixel centres θ_c = (j + ½)π/h, rows with θ_c < π/2:
/// `cos θ_c sin θ_c · (π/h)(2π/w)`.
pub fn pixel_centre_row_weights(height: usize, width: usize) -> Vec<f64> {
    let band = PI / height as f64;
    let dphi = 2.0 * PI / width as f64;
    (0..height)
        .map(|j| {
            let theta = (j as f64 + 0.5) * band;
            if theta < PI / 2.0 {
                theta.cos() * theta.sin() * band * dphi
            } else {
                0.0
            }
        })
        .collect()
}

/// Sum of each channel over one row of interleaved RGB f32 pixels, accumulated in f64.
///
/// Sixteen independent accumulators per channel (48 in all) let the compiler vectorise the
/// loop and keep enough additions in flight to run at memory speed on 8192-pixel rows
/// (8 per channel measured 1.46× slower than a plain sum in cache, 16 per channel 1.02×).
fn row_channel_sums<T: Sample>(row: &[T]) -> [f64; 3] {
    const LANES: usize = 16;
    let mut acc = [0.0f64; 3 * LANES];
    let chunks = row.chunks_exact(3 * LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for (a, &v) in acc.iter_mut().zip(chunk) {
            *a += v.into();
        }
    }
    let mut sums = [0.0f64; 3];
    for (i, a) in acc.iter().enumerate() {
        sums[i % 3] += a;
    }
    for (i, &v) in tail.iter().enumerate() {
        sums[i % 3] += v.into();
    }
    sums
}

/// Luminance sum `Σ_k Y(j, k) = Σ_c w_c Σ_k RGB_c(j, k)` of one row of interleaved RGB
/// samples (the per-row step of every integrator, luminance weights `weights` from
/// [`super::Colourspace::luminance_weights`]), accumulated in f64.
///
/// The in-memory integrators and the streaming one (`luxcheck illuminance` of a scanline
/// EXR) both call this, so the same row gives the same bits either way.
///
/// ```
/// use luxcheck::photometry::hemisphere::row_luminance_sum;
/// assert_eq!(row_luminance_sum(&[1.0f32, 2.0, 3.0, 1.0, 2.0, 3.0], [0.25, 0.5, 0.25]), 4.0);
/// ```
pub fn row_luminance_sum<T: Sample>(row: &[T], weights: [f64; 3]) -> f64 {
    let sums = row_channel_sums(row);
    weights[0] * sums[0] + weights[1] * sums[1] + weights[2] * sums[2]
}

/// Per-row luminance sums `Σ_k Y(j, k)` of the rows whose weight is non-zero (0 elsewhere).
///
/// Rows are summed in parallel and returned in order, so the result does not depend on
/// the number of threads.
pub fn row_luminance_sums<T: Sample>(rgb: ArrayView3<'_, T>, weights: [f64; 3], row_weights: &[f64]) -> Vec<f64> {
    rgb.axis_iter(Axis(0))
        .into_par_iter()
        .zip(row_weights.par_iter())
        .map(|(row, &rw)| {
            if rw == 0.0 {
                return 0.0;
            }
            match row.as_slice() {
                Some(s) => row_luminance_sum(s, weights),
                None => {
                    let mut s = [0.0f64; 3];
                    for px in row.axis_iter(Axis(0)) {
                        for c in 0..3 {
                            s[c] += px[c].into();
                        }
                    }
                    weights[0] * s[0] + weights[1] * s[1] + weights[2] * s[2]
                }
            }
        })
        .collect()
}

/// `E_v = Σ_j weight_j · S_j`: the row-weighted total of per-row luminance sums `S_j`
/// ([`row_luminance_sum`]) with a method's [`IlluminanceMethod::row_weights`], summed in
/// row order (Lagarde 2016 / exact band quadrature, see the module documentation).
///
/// ```
/// use luxcheck::photometry::hemisphere::illuminance_from_row_sums;
/// assert_eq!(illuminance_from_row_sums(&[2.0, 4.0], &[0.5, 0.25]), 2.0);
/// ```
pub fn illuminance_from_row_sums(row_sums: &[f64], row_weights: &[f64]) -> f64 {
    row_sums.iter().zip(row_weights).map(|(s, w)| s * w).sum()
}

/// Upper-hemisphere illuminance (lx when pixels are cd/m²) of an equirectangular panorama
/// `rgb` of shape (height, width, 3), by the named `method`.
///
/// Checks the shape (3 channels; 2:1 where the method needs it) and reports the first
/// NaN/infinite pixel among the rows it integrates. A black or too-small image gives 0,
/// which is a valid illuminance (calibration rejects it).
///
/// ```
/// use luxcheck::photometry::{hemisphere::upper_hemisphere_illuminance, IlluminanceMethod, Colourspace};
/// let ones = ndarray::Array3::<f32>::ones((16, 32, 3));
/// let w = Colourspace::Srgb.luminance_weights();
/// let e = upper_hemisphere_illuminance(ones.view(), w, IlluminanceMethod::Lagarde2016).unwrap();
/// assert!((e / 2.934469165342605 - 1.0).abs() < 1e-12);
/// let e = upper_hemisphere_illuminance(ones.view(), w, IlluminanceMethod::Exact).unwrap();
/// assert!((e / std::f64::consts::PI - 1.0).abs() < 1e-12);
/// ```
pub fn upper_hemisphere_illuminance<T: Sample>(
    rgb: ArrayView3<'_, T>,
    weights: [f64; 3],
    method: IlluminanceMethod,
) -> Result<f64, PhotometryError> {
    let (height, width, channels) = rgb.dim();
    if channels != 3 {
        return Err(PhotometryError::NotRgb { channels });
    }
    if method.requires_equirectangular() && width != 2 * height {
        return Err(PhotometryError::NotEquirectangular {
            method: method.name(),
            width,
            height,
        });
    }
    let row_weights = method.row_weights(height, width);
    let sums = row_luminance_sums(rgb, weights, &row_weights);
    let e = illuminance_from_row_sums(&sums, &row_weights);
    if !e.is_finite() {
        return Err(first_non_finite(rgb, &row_weights).unwrap_or(PhotometryError::DegenerateIlluminance {
            method: method.name(),
            value: e,
        }));
    }
    Ok(e)
}

/// A panorama read row by row (e.g. a scanline OpenEXR file, [`crate::image::exr::ExrRows`]):
/// what [`streamed_illuminance`] integrates without holding the image. Implementors do the
/// I/O; this module stays pure.
pub trait RowSource {
    /// Why reading failed.
    type Error;
    /// Width, pixels.
    fn width(&self) -> usize;
    /// Height, rows.
    fn height(&self) -> usize;
    /// Calls `on_row(y, rgb)` once for every row `y` with `wanted[y]` true (`rgb`: `width × 3`
    /// interleaved samples), in any order; rows not wanted need not be read.
    fn for_each_row(&self, wanted: &[bool], on_row: impl FnMut(usize, &[f32])) -> Result<(), Self::Error>;
}

/// Upper-hemisphere illuminance of a panorama streamed from `rows`: only the rows of non-zero
/// weight are read, each reduced with [`row_luminance_sum`] and weighted with
/// [`illuminance_from_row_sums`], so the value is bit for bit that of
/// [`upper_hemisphere_illuminance`] on the whole image (Lagarde 2016 / exact band
/// quadrature) at a few rows of memory.
///
/// Errors when the method needs a 2:1 panorama and `rows` is not one. `Ok(None)` when
/// reading fails or an integrated row is not finite: the caller then reads the whole image,
/// whose reader and [`upper_hemisphere_illuminance`] name the problem. Rows of zero weight
/// (the lower hemisphere) are neither read nor checked.
pub fn streamed_illuminance(rows: &impl RowSource, weights: [f64; 3], method: IlluminanceMethod) -> Result<Option<f64>, PhotometryError> {
    let (width, height) = (rows.width(), rows.height());
    if method.requires_equirectangular() && width != 2 * height {
        return Err(PhotometryError::NotEquirectangular { method: method.name(), width, height });
    }
    let row_weights = method.row_weights(height, width);
    let wanted: Vec<bool> = row_weights.iter().map(|&w| w != 0.0).collect();
    let mut sums = vec![0.0f64; height];
    let mut all_finite = true;
    let streamed = rows.for_each_row(&wanted, |y, rgb| {
        let s = row_luminance_sum(rgb, weights);
        all_finite &= s.is_finite();
        sums[y] = s;
    });
    if streamed.is_err() || !all_finite {
        return Ok(None);
    }
    let e = illuminance_from_row_sums(&sums, &row_weights);
    Ok(e.is_finite().then_some(e))
}

/// The first NaN/infinite pixel in rows with non-zero weight, if any.
fn first_non_finite<T: Sample>(rgb: ArrayView3<'_, T>, row_weights: &[f64]) -> Option<PhotometryError> {
    rgb.indexed_iter()
        .find(|((r, _, _), v)| row_weights[*r] != 0.0 && !(**v).into().is_finite())
        .map(|((row, column, channel), &value)| PhotometryError::NonFinitePixel {
            row,
            column,
            channel,
            value: value.into() as f32,
        })
}

/// Result of an absolute luminance calibration (Lagarde 2016).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// Integrator used.
    pub method: IlluminanceMethod,
    /// Illuminance of the image before calibration (relative units × sr).
    pub illuminance_before: f64,
    /// Measured illuminance the image is calibrated to, lx.
    pub lux: f64,
    /// Factor applied to every pixel: `lux / illuminance_before`.
    pub scale: f64,
}

impl Calibration {
    /// The provenance a calibrated image records (as EXR string attributes): units, method,
    /// lux, scale, the illuminance before, the source file's name, luxcheck's version and the
    /// formula.
    pub fn attributes(&self, source_file: &str) -> Vec<(String, String)> {
        [
            ("luxcheck:units", "cd/m^2 (absolute luminance)".to_string()),
            ("luxcheck:method", self.method.name().to_string()),
            ("luxcheck:lux", format!("{}", self.lux)),
            ("luxcheck:scale", format!("{}", self.scale)),
            ("luxcheck:illuminance_before", format!("{}", self.illuminance_before)),
            ("luxcheck:source_file", source_file.to_string()),
            ("luxcheck:version", env!("CARGO_PKG_VERSION").to_string()),
            ("luxcheck:calibration", "Lagarde 2016: RGB_abs = RGB * lux / E_v(RGB)".to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }
}

/// Scale factor that makes the panorama's upper-hemisphere illuminance equal `lux`:
/// `RGB_abs = RGB · E_measured / E_v(RGB)` (Lagarde 2016; colour-hdri
/// `absolute_luminance_calibration_Lagarde2016`).
///
/// Errors when `lux` is not positive and finite, or the image's illuminance is ≤ 0.
///
/// ```
/// use luxcheck::photometry::{hemisphere::calibration_scale, IlluminanceMethod, Colourspace};
/// let ones = ndarray::Array3::<f32>::ones((4, 8, 3));
/// let c = calibration_scale(ones.view(), Colourspace::Srgb.luminance_weights(),
///                           IlluminanceMethod::Lagarde2016, 500.0).unwrap();
/// assert!((c.scale / 233.99125060206092 - 1.0).abs() < 1e-12);
/// ```
pub fn calibration_scale<T: Sample>(
    rgb: ArrayView3<'_, T>,
    weights: [f64; 3],
    method: IlluminanceMethod,
    lux: f64,
) -> Result<Calibration, PhotometryError> {
    super::require_positive("lux", lux)?;
    let illuminance_before = upper_hemisphere_illuminance(rgb, weights, method)?;
    if illuminance_before <= 0.0 {
        // (Non-finite values were already rejected by the integrator.)
        return Err(PhotometryError::DegenerateIlluminance {
            method: method.name(),
            value: illuminance_before,
        });
    }
    Ok(Calibration {
        method,
        illuminance_before,
        lux,
        scale: lux / illuminance_before,
    })
}

/// Multiplies every pixel by `scale` in place, in parallel over rows.
///
/// Products are formed in f64 and rounded once to f32.
pub fn apply_scale(mut rgb: ArrayViewMut3<'_, f32>, scale: f64) {
    rgb.axis_iter_mut(Axis(0)).into_par_iter().for_each(|mut row| {
        row.mapv_inplace(|v| (v as f64 * scale) as f32);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_weights_telescope_to_one_half_sphere() {
        // Σ_j weight_j · w = π for any h: the row bands tile the upper hemisphere exactly.
        for h in [1usize, 2, 3, 4, 5, 15, 16, 17, 1000, 1001] {
            let w = 2 * h;
            let total: f64 = exact_row_weights(h, w).iter().sum::<f64>() * w as f64;
            assert!((total / PI - 1.0).abs() < 1e-13, "h = {h}: {total}");
        }
    }

    #[test]
    fn odd_height_horizon_row_counts_its_upper_half() {
        let h = 3;
        let w = exact_row_weights(h, 6);
        // Row 1 spans θ ∈ [π/3, 2π/3]; only [π/3, π/2] is above the horizon.
        let expected = PI / 6.0 * (1.0 - (PI / 3.0).sin().powi(2));
        assert!((w[1] - expected).abs() < 1e-15);
        assert_eq!(w[2], 0.0);
    }

    #[test]
    fn lagarde_is_zero_for_tiny_images() {
        for h in [1usize, 2] {
            assert!(lagarde2016_row_weights(h, 2 * h).iter().all(|&w| w == 0.0));
        }
    }
}
