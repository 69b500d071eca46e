//! A simulated raw camera: images an absolute-luminance panorama through the ISO 12232:2019
//! model onto a Bayer CFA sensor, with optional, recorded faults.
//!
//! Per CFA site (column x, row y) with colour c:
//! 1. `L` = channel c of the view ([`crate::geometry::render_view_supersampled`], the same
//!    geometry the harness uses). "Camera RGB" is linear sRGB, so a neutral sky of luminance L
//!    gives R = G = B = L.
//! 2. Signal factor `s = bias · v(x,y) · nd(x,y)`: global bias, cos⁴ off-axis falloff
//!    `v = cos⁴θ(x,y)` (relative to the optical axis; the constant ISO cos⁴10° stays in q) and
//!    an ND filter `nd = 2^(−stops) · (1 + c r²)`, r = distance from the image centre divided
//!    by the half diagonal.
//! 3. `H_SBS = gain · s · L + offset` with `gain = CameraExposure::luminance_gain()` of the
//!    *true* lens (its transmission may differ from the ISO default the manifest implies) and
//!    `offset = CameraExposure::flare_offset()` (ISO 12232:2019 §4, §6.2).
//! 4. Electrons `e = H_SBS · full_well`; with noise, `e + N(0, √(e + σ_read²))` (Gaussian
//!    approximation of Poisson shot noise plus read noise).
//! 5. `DN = black + e / full_well · (white − black)`, clipped to [0, clip level], rounded to u16.
//!    The clip level is the white level, or lower when an early-clipping fault is injected.
//!
//! Noise is drawn from `rand_chacha::ChaCha8Rng` seeded with the frame's seed, one stream per
//! sensor row, so frames are bit-reproducible whatever the thread count.

use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SynthError;
use crate::geometry::{render_view_supersampled, CameraModel};
use crate::photometry::CameraExposure;
use crate::Image;

/// Colour (0 = R, 1 = G, 2 = B) of the sites of the simulated sensor's 2×2 RGGB pattern,
/// in reading order.
pub const RGGB: [usize; 4] = [0, 1, 1, 2];

/// Colour index of the site at (row, column) of an RGGB sensor.
pub fn rggb_colour(row: usize, col: usize) -> usize {
    RGGB[(row % 2) * 2 + col % 2]
}

/// The simulated sensor's electronics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// Black level, DN.
    pub black_level: u16,
    /// White level (saturation), DN, as written to the DNG.
    pub white_level: u16,
    /// Full-well capacity, electrons at saturation.
    pub full_well_electrons: f64,
    /// Read noise, electrons (standard deviation).
    pub read_noise_electrons: f64,
}

impl Default for Sensor {
    fn default() -> Self {
        Self {
            black_level: 512,
            white_level: 15_000,
            full_well_electrons: 30_000.0,
            read_noise_electrons: 3.0,
        }
    }
}

/// An ND filter whose attenuation is not flat across the field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NdFilter {
    /// Nominal density, stops (the manifest states this).
    pub stops: f64,
    /// Radial flat-field error c: transmission × (1 + c r²), r = 1 at the image corners.
    pub flat_field_c: f64,
}

/// Faults the simulated camera can inject; every one is recorded in `truth.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Faults {
    /// Per-pixel cos⁴θ off-axis falloff.
    pub cos4_vignetting: bool,
    /// Flare (veiling glare) focal-plane exposure H_f, lx·s.
    pub flare_lux_seconds: f64,
    /// ND filter (with its flat-field error).
    pub nd: Option<NdFilter>,
    /// True lens transmission T when it differs from the ISO default 0.9 the manifest implies.
    pub transmission: Option<f64>,
    /// Global multiplicative bias on the signal (e.g. 1/1.14 makes the camera 14 % darker
    /// than the calibrated HDRI predicts).
    pub bias: f64,
    /// Sensor clips at this fraction of saturation (H_SBS) while the DNG still states the
    /// nominal white level.
    pub early_clip: Option<f64>,
    /// Shot + read noise.
    pub noise: bool,
}

impl Default for Faults {
    fn default() -> Self {
        Self {
            cos4_vignetting: false,
            flare_lux_seconds: 0.0,
            nd: None,
            transmission: None,
            bias: 1.0,
            early_clip: None,
            noise: true,
        }
    }
}

impl Faults {
    /// No fault and no noise: the ideal ISO 12232 camera.
    pub fn none() -> Self {
        Self {
            noise: false,
            ..Self::default()
        }
    }

    /// Checks every fault's domain; the error names the field.
    pub fn validate(&self) -> Result<(), SynthError> {
        let check = |name: &'static str, v: f64, ok: bool, expected: &'static str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(SynthError::invalid(name, v, expected))
            }
        };
        check("faults.flare_lux_seconds", self.flare_lux_seconds, self.flare_lux_seconds >= 0.0, "≥ 0 lx·s")?;
        check("faults.bias", self.bias, self.bias > 0.0, "a positive factor")?;
        if let Some(t) = self.transmission {
            check("faults.transmission", t, t > 0.0 && t <= 1.0, "a factor in (0, 1]")?;
        }
        if let Some(c) = self.early_clip {
            check("faults.early_clip", c, c > 0.0 && c <= 1.0, "a fraction of saturation in (0, 1]")?;
        }
        if let Some(nd) = self.nd {
            check("faults.nd.stops", nd.stops, nd.stops >= 0.0, "≥ 0 stops")?;
            check("faults.nd.flat_field_c", nd.flat_field_c, nd.flat_field_c > -1.0, "> −1 (transmission stays positive)")?;
        }
        Ok(())
    }
}

/// A simulated raw frame: RGGB CFA samples plus what a DNG needs.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedFrame {
    /// Width, pixels (CFA sites).
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Raw samples, row-major, RGGB.
    pub data: Vec<u16>,
    /// The sensor electronics used.
    pub sensor: Sensor,
    /// The exposure the frame was taken with (nominal settings, true lens).
    pub exposure: CameraExposure,
    /// Noise-free `H_SBS` of every site before clipping and quantisation (for diagnostics).
    pub normalised_exposure: Array2<f64>,
    /// Whether each pixel sees the scene (false outside a fisheye's image circle).
    pub valid: Array2<bool>,
}

/// Per-pixel signal factor `bias · cos⁴θ · nd(r)` of the faults (1 without faults).
pub fn signal_factor(camera: &CameraModel, faults: &Faults, x: f64, y: f64) -> f64 {
    let mut s = faults.bias;
    if faults.cos4_vignetting {
        s *= camera.off_axis_angle(x, y).map_or(0.0, |t| t.cos().powi(4));
    }
    if let Some(nd) = faults.nd {
        let (w, h) = (camera.width as f64, camera.height as f64);
        let r2 = ((x - w / 2.0).powi(2) + (y - h / 2.0).powi(2)) / ((w / 2.0).powi(2) + (h / 2.0).powi(2));
        s *= 2f64.powf(-nd.stops) * (1.0 + nd.flat_field_c * r2);
    }
    s
}

/// Noise-free normalised exposure `H_SBS` of every CFA site (steps 1–3 of the module doc),
/// from a view already rendered for `camera`.
pub fn normalised_exposure(view: &Image, camera: &CameraModel, exposure: &CameraExposure, faults: &Faults) -> Array2<f64> {
    let gain = exposure.luminance_gain();
    let offset = exposure.flare_offset();
    let mut out = Array2::<f64>::zeros((camera.height, camera.width));
    out.axis_iter_mut(ndarray::Axis(0)).into_par_iter().enumerate().for_each(|(y, mut row)| {
        for (x, v) in row.iter_mut().enumerate() {
            let l = view.pixels[[y, x, rggb_colour(y, x)]] as f64;
            let s = signal_factor(camera, faults, x as f64 + 0.5, y as f64 + 0.5);
            *v = gain * s * l + offset;
        }
    });
    out
}

/// The exposure the camera really made: `nominal` with the faults' flare and true lens
/// transmission.
pub fn true_exposure(nominal: &CameraExposure, faults: &Faults) -> CameraExposure {
    let mut e = *nominal;
    e.flare += faults.flare_lux_seconds;
    if let Some(t) = faults.transmission {
        e.lens.transmission = t;
    }
    e
}

/// Takes a raw frame of `scene` (absolute luminance panorama) with `camera`, the `nominal`
/// exposure (what the manifest states) and `faults`, supersampling each pixel `supersample²`
/// times, with noise seeded by `seed` (see the module doc for every step).
pub fn simulate_frame(
    scene: &Image,
    camera: &CameraModel,
    nominal: &CameraExposure,
    sensor: &Sensor,
    faults: &Faults,
    supersample: usize,
    seed: u64,
) -> Result<SimulatedFrame, SynthError> {
    camera.validate().map_err(SynthError::Geometry)?;
    nominal.validate().map_err(SynthError::Photometry)?;
    faults.validate()?;
    if sensor.white_level <= sensor.black_level {
        return Err(SynthError::invalid(
            "sensor.white_level",
            sensor.white_level as f64,
            "a white level above the black level",
        ));
    }
    if !(sensor.full_well_electrons.is_finite() && sensor.full_well_electrons > 0.0) {
        return Err(SynthError::invalid("sensor.full_well_electrons", sensor.full_well_electrons, "> 0 electrons"));
    }
    let exposure = true_exposure(nominal, faults);
    let (view, valid) = render_view_supersampled(scene, camera, supersample);
    let h_sbs = normalised_exposure(&view, camera, &exposure, faults);
    let black = sensor.black_level as f64;
    let range = sensor.white_level as f64 - black;
    let clip = black + faults.early_clip.unwrap_or(1.0) * range;
    let full_well = sensor.full_well_electrons;
    let read = sensor.read_noise_electrons.max(0.0);
    let mut data = vec![0u16; camera.width * camera.height];
    data.par_chunks_mut(camera.width).enumerate().for_each(|(y, row)| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(y as u64);
        for (x, dn) in row.iter_mut().enumerate() {
            let mut electrons = h_sbs[[y, x]].max(0.0) * full_well;
            if faults.noise {
                let z: f64 = StandardNormal.sample(&mut rng);
                electrons += z * (electrons + read * read).sqrt();
            }
            let v = black + electrons / full_well * range;
            *dn = v.clamp(0.0, clip).round() as u16;
        }
    });
    Ok(SimulatedFrame {
        width: camera.width,
        height: camera.height,
        data,
        sensor: *sensor,
        exposure,
        normalised_exposure: h_sbs,
        valid,
    })
}

/// Exposure time (seconds, an exact `1/N` or `N/1` for the EXIF rational) that puts the
/// 99th-percentile view luminance at `target` (e.g. 0.6) of saturation at `f_number`, `iso`:
/// the simulated camera's auto-exposure. Returns (numerator, denominator).
pub fn auto_exposure_time(view: &Image, valid: &Array2<bool>, exposure: &CameraExposure, target: f64) -> (u32, u32) {
    let mut lum: Vec<f64> = view
        .pixels
        .outer_iter()
        .zip(valid.outer_iter())
        .flat_map(|(row, ok)| {
            row.outer_iter()
                .zip(ok.iter())
                .filter(|(_, &ok)| ok)
                .map(|(p, _)| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
                .collect::<Vec<_>>()
        })
        .collect();
    if lum.is_empty() {
        return (1, 100);
    }
    lum.sort_by(|a, b| a.total_cmp(b));
    let p99 = lum[((lum.len() - 1) as f64 * 0.99) as usize].max(1e-12);
    let mut unit = *exposure;
    unit.exposure_time = 1.0;
    let t = target / (unit.luminance_gain() * p99);
    if t >= 1.0 {
        ((t.round() as u32).clamp(1, 3600), 1)
    } else {
        (1, ((1.0 / t).round() as u32).clamp(1, 100_000))
    }
}
