//! A lens's profile at one shot's settings: distortion interpolated in focal length, vignetting
//! in focal length, f-number and focus distance, and the sensor size a crop factor implies.
//! Pure maths; the references are in the doc of each function.

use ndarray::Array2;

use super::{Camera, Lens};
use crate::geometry::{FrameDistortion, NormalisedFrame, RadialModel};

/// Sensor width and height (mm) of a camera of crop factor `crop_factor` taking
/// `width_px × height_px` images: the 36 × 24 mm diagonal divided by the crop factor (lensfun
/// manual, "Declaring cameras": the crop factor is the ratio of the 36×24 mm diagonal to the
/// sensor's), split in the image's aspect ratio (square pixels).
///
/// ```
/// use luxcheck::lens::sensor_size_from_crop;
/// let (w, h) = sensor_size_from_crop(1.0, 3000, 2000);
/// assert!((w - 36.0).abs() < 1e-12 && (h - 24.0).abs() < 1e-12);
/// // Nikon D1 (lensfun crop 1.525), 2000 × 1312 pixels: 23.72 × 15.56 mm.
/// let (w, h) = sensor_size_from_crop(1.525, 2000, 1312);
/// assert!((w - 23.722696).abs() < 1e-6 && (h - 15.562089).abs() < 1e-6);
/// ```
pub fn sensor_size_from_crop(crop_factor: f64, width_px: usize, height_px: usize) -> (f64, f64) {
    let diagonal = 36.0f64.hypot(24.0) / crop_factor;
    let (w, h) = (width_px as f64, height_px as f64);
    let d = w.hypot(h);
    (diagonal * w / d, diagonal * h / d)
}

/// A sensor size and where it came from, for a result row's `sources`.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSize {
    /// Width, mm.
    pub width_mm: f64,
    /// Height, mm.
    pub height_mm: f64,
    /// The crop factor used.
    pub crop_factor: f64,
    /// `sensor: lensfun (Nikon D1, crop 1.525)`.
    pub source: String,
}

impl Camera {
    /// The sensor size of this camera for `width_px × height_px` images
    /// ([`sensor_size_from_crop`]) with its `sources` text.
    ///
    /// ```
    /// use luxcheck::lens::Camera;
    /// let d1 = Camera { maker: "Nikon Corporation".into(), maker_translations: vec![], model: "Nikon D1".into(),
    ///     model_translations: vec![], variant: None, mount: "Nikon F AF".into(), crop_factor: 1.525 };
    /// assert_eq!(d1.sensor_size(2000, 1312).source, "sensor: lensfun (Nikon D1, crop 1.525)");
    /// ```
    pub fn sensor_size(&self, width_px: usize, height_px: usize) -> SensorSize {
        let (width_mm, height_mm) = sensor_size_from_crop(self.crop_factor, width_px, height_px);
        let name = match &self.variant {
            Some(v) if !v.is_empty() => format!("{} ({v})", self.model),
            _ => self.model.clone(),
        };
        SensorSize { width_mm, height_mm, crop_factor: self.crop_factor, source: format!("sensor: lensfun ({name}, crop {})", self.crop_factor) }
    }
}

/// lensfun's `_lf_interpolate`: the cubic Hermite spline through y2 (t = 0) and y3 (t = 1) with
/// tangents `(y3 − y1)/2` and `(y4 − y2)/2` (Catmull–Rom in the index, not in focal length),
/// one-sided `y3 − y2` where a neighbour is missing.
fn hermite(y1: Option<f64>, y2: f64, y3: f64, y4: Option<f64>, t: f64) -> f64 {
    let tg2 = y1.map_or(y3 - y2, |y1| (y3 - y1) * 0.5);
    let tg3 = y4.map_or(y3 - y2, |y4| (y4 - y2) * 0.5);
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y2 + (t3 - 2.0 * t2 + t) * tg2 + (-2.0 * t3 + 3.0 * t2) * y3 + (t3 - t2) * tg3
}

/// The geometry of the sensor a lens was calibrated on.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CalibrationSensor {
    crop_factor: f64,
    aspect_ratio: f64,
    centre: (f64, f64),
}

impl CalibrationSensor {
    fn of(lens: &Lens) -> Self {
        Self { crop_factor: lens.crop_factor, aspect_ratio: lens.aspect_ratio, centre: lens.centre }
    }

    fn frame(&self, width: usize, height: usize, camera_crop: f64) -> NormalisedFrame {
        NormalisedFrame::lensfun(width, height, camera_crop, self.crop_factor, self.aspect_ratio, self.centre)
    }
}

/// A lens's distortion model at one focal length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distortion {
    /// The focal length it applies to, mm.
    pub focal_mm: f64,
    /// The model, in the calibration sensor's normalised units.
    pub model: RadialModel,
    calibration: CalibrationSensor,
}

impl Distortion {
    /// The model placed on a `width × height` image of a camera of crop factor `camera_crop`
    /// (lensfun's coordinate system (1), see [`NormalisedFrame::lensfun`]).
    pub fn on_frame(&self, width: usize, height: usize, camera_crop: f64) -> FrameDistortion {
        FrameDistortion { model: self.model, frame: self.calibration.frame(width, height, camera_crop) }
    }

    /// Where the lens images the point an ideal lens puts at pixel (x, y) (luxcheck pixel
    /// coordinates, centres at half integers) on a `width × height` image of crop factor
    /// `camera_crop`; see [`FrameDistortion::distort`].
    pub fn distort(&self, x: f64, y: f64, width: usize, height: usize, camera_crop: f64) -> (f64, f64) {
        self.on_frame(width, height, camera_crop).distort(x, y)
    }

    /// The ideal position of distorted pixel (x, y), the inverse of [`Self::distort`].
    pub fn undistort(&self, x: f64, y: f64, width: usize, height: usize, camera_crop: f64) -> Option<(f64, f64)> {
        self.on_frame(width, height, camera_crop).undistort(x, y)
    }
}

/// A lens's vignetting (the pa model) at one focal length, f-number and focus distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vignetting {
    /// k1, k2, k3 of `1 + k1 r² + k2 r⁴ + k3 r⁶`.
    pub k: [f64; 3],
    calibration: CalibrationSensor,
}

impl Vignetting {
    /// The pa model's factor at pixel (x, y) (luxcheck pixel coordinates) of a `width × height`
    /// image of crop factor `camera_crop`: `max(0, 1 + k1 r² + k2 r⁴ + k3 r⁶)`, the ratio of the
    /// vignetted to the unvignetted signal (lensfun `LF_VIGNETTING_MODEL_PA`, Pablo d'Angelo's
    /// model; lensfun's `ModifyColor_Vignetting_PA` multiplies by it to add vignetting and
    /// divides to remove it). r is lensfun's vignetting radius, 1 at the corner of the
    /// calibration sensor: the distortion-normalised radius ([`NormalisedFrame::lensfun`],
    /// which carries the crop-factor and aspect-ratio correction) divided by
    /// `√(a_cal² + 1)` (lensfun 0.3.4 `mod-color.cpp`, `AddColorCallbackVignetting`: "for
    /// vignetting it uses 1.0 = half diagonal length").
    pub fn factor(&self, x: f64, y: f64, width: usize, height: usize, camera_crop: f64) -> f64 {
        let frame = self.calibration.frame(width, height, camera_crop);
        self.factor_in(&frame, x, y)
    }

    fn factor_in(&self, frame: &NormalisedFrame, x: f64, y: f64) -> f64 {
        let (xn, yn) = frame.to_normalised(x, y);
        let a = self.calibration.aspect_ratio;
        let r2 = (xn * xn + yn * yn) / (a * a + 1.0);
        let [k1, k2, k3] = self.k;
        // lensfun clamps a multiplied pixel at 0 (0.3.4 `mod-color.cpp`, `apply_multiplier`'s
        // `clampd`): a polynomial extrapolated past the calibration sensor's corner that goes
        // negative gives no light, not negative light.
        (1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2).max(0.0)
    }

    /// [`Self::factor`] at every pixel centre, shape (height, width).
    pub fn factor_map(&self, width: usize, height: usize, camera_crop: f64) -> Array2<f64> {
        let frame = self.calibration.frame(width, height, camera_crop);
        Array2::from_shape_fn((height, width), |(j, i)| self.factor_in(&frame, i as f64 + 0.5, j as f64 + 0.5))
    }
}

impl Lens {
    /// The distortion model at focal length `focal_mm`, interpolated as lensfun 0.3.4's
    /// `lfLens::InterpolateDistortion`: only calibrations of the first model in the file count
    /// (`model="none"` entries are skipped); a calibration at exactly `focal_mm` is used as
    /// is; otherwise the two nearest calibrations below and above bracket it and their
    /// coefficients, each multiplied by its calibration's focal length, are interpolated with
    /// [`hermite`]'s spline (the next calibration on each side gives the tangents) at
    /// `t = (f − f_above)/(f_below − f_above)`, then divided by `focal_mm`. Outside the
    /// calibrated range the nearest calibration is used unchanged. `None` when the lens has no
    /// distortion calibration.
    pub fn distortion_at(&self, focal_mm: f64) -> Option<Distortion> {
        let mut first_model: Option<RadialModel> = None;
        // Nearest and second-nearest above (focal < f_cal) and below (focal > f_cal).
        let (mut above, mut above2): (Option<(f64, RadialModel)>, Option<(f64, RadialModel)>) = (None, None);
        let (mut below, mut below2): (Option<(f64, RadialModel)>, Option<(f64, RadialModel)>) = (None, None);
        for cal in &self.distortion {
            let Some(m) = cal.model else { continue };
            match first_model {
                None => first_model = Some(m),
                Some(f) if std::mem::discriminant(&f) != std::mem::discriminant(&m) => continue,
                _ => {}
            }
            let df = focal_mm - cal.focal_mm;
            if df == 0.0 {
                return Some(Distortion { focal_mm, model: m, calibration: CalibrationSensor::of(self) });
            }
            let entry = Some((cal.focal_mm, m));
            if df < 0.0 {
                let d = |e: &Option<(f64, RadialModel)>| e.map_or(f64::NEG_INFINITY, |(f, _)| focal_mm - f);
                if df > d(&above) {
                    above2 = above;
                    above = entry;
                } else if df > d(&above2) {
                    above2 = entry;
                }
            } else {
                let d = |e: &Option<(f64, RadialModel)>| e.map_or(f64::INFINITY, |(f, _)| focal_mm - f);
                if df < d(&below) {
                    below2 = below;
                    below = entry;
                } else if df < d(&below2) {
                    below2 = entry;
                }
            }
        }
        let calibration = CalibrationSensor::of(self);
        let (y2, y3) = match (above, below) {
            (Some(a), Some(b)) => (a, b),
            (Some((_, m)), None) | (None, Some((_, m))) => return Some(Distortion { focal_mm, model: m, calibration }),
            (None, None) => return None,
        };
        let t = (focal_mm - y2.0) / (y3.0 - y2.0);
        let (t2, t3) = (y2.1.terms(), y3.1.terms());
        let mut terms = [0.0; 3];
        for (i, term) in terms.iter_mut().enumerate() {
            let scaled = |e: (f64, RadialModel)| e.1.terms()[i] * e.0;
            *term = hermite(above2.map(scaled), t2[i] * y2.0, t3[i] * y3.0, below2.map(scaled), t) / focal_mm;
        }
        Some(Distortion { focal_mm, model: y2.1.with_terms(terms), calibration })
    }

    /// The vignetting model at focal length `focal_mm`, f-number `f_number` and focus distance
    /// `distance_m`, interpolated as lensfun 0.3.4's `lfLens::InterpolateVignetting`: inverse
    /// distance weighting with power 3.5 over the calibrations of the first model in the file,
    /// in the space `((f − f_min)/(f_max − f_min), 4/N, 0.1/d)` (focal lengths not scaled for a
    /// prime, f_max = f_min); a calibration closer than 1e-4 is used as is, and no calibration
    /// within distance 1 means no profile (`None`), as does a lens without vignetting data or
    /// whose first vignetting entry is `model="none"`.
    pub fn vignetting_at(&self, focal_mm: f64, f_number: f64, distance_m: f64) -> Option<Vignetting> {
        let first = self.vignetting.first()?;
        let first_pa = first.pa.is_some();
        let calibration = CalibrationSensor::of(self);
        let span = self.max_focal_mm - self.min_focal_mm;
        let scale_f = |f: f64| if span != 0.0 { (f - self.min_focal_mm) / span } else { f - self.min_focal_mm };
        let (f1, a1, d1) = (scale_f(focal_mm), 4.0 / f_number, 0.1 / distance_m);
        let mut total = 0.0;
        let mut sum = [0.0f64; 3];
        let mut smallest = f64::INFINITY;
        for cal in &self.vignetting {
            if cal.pa.is_some() != first_pa {
                continue;
            }
            let (f2, a2, d2) = (scale_f(cal.focal_mm), 4.0 / cal.f_number, 0.1 / cal.distance_m);
            let dist = ((f2 - f1).powi(2) + (a2 - a1).powi(2) + (d2 - d1).powi(2)).sqrt();
            if dist < 0.0001 {
                return cal.pa.map(|k| Vignetting { k, calibration });
            }
            smallest = smallest.min(dist);
            let w = (1.0 / dist.powf(3.5)).abs();
            let k = cal.pa.unwrap_or([0.0; 3]);
            for i in 0..3 {
                sum[i] += w * k[i];
            }
            total += w;
        }
        if !first_pa || smallest > 1.0 || !(total > 0.0) {
            return None;
        }
        Some(Vignetting { k: sum.map(|s| s / total), calibration })
    }
}
