//! Radial lens distortion: lensfun's three models and its normalised image coordinates, so a
//! view can be rendered as a real lens bends it.
//!
//! # References
//! * lensfun 0.3.4, `include/lensfun/lensfun.h.in`, `enum lfDistortionModel`: the models map
//!   the *undistorted* radius r_u to the *distorted* radius r_d —
//!   poly3 `r_d = r_u (1 − k1 + k1 r_u²)`, poly5 `r_d = r_u (1 + k1 r_u² + k2 r_u⁴)`,
//!   ptlens `r_d = r_u (a r_u³ + b r_u² + c r_u + 1 − a − b − c)` (PanoTools, also Hugin's).
//! * lensfun 0.3.4, `libs/lensfun/modifier.cpp`, "About coordinate systems in Lensfun" and the
//!   `lfModifier` constructor: coordinate system (1), the one distortion is defined in, has its
//!   origin at the image centre and r = 1 at half the image's *shorter* side, where the sides are
//!   measured between the outermost pixel centres (width − 1, height − 1). A calibration made on
//!   another sensor (crop factor, aspect ratio) is used through
//!   `coordinate_correction = √(a_cal² + 1) / √(a_img² + 1) · crop_cal / crop_img`, which maps
//!   (1) of this image to (1) of the calibration sensor through the diagonal (crop factors are
//!   diagonal ratios). The lens's `<center x y>` offset is in units where the shorter side is 2.
//! * lensfun's manual, "How the corrections work": correcting an image looks each corrected
//!   (undistorted) pixel up at its distorted position, which is why the models go from r_u to
//!   r_d.
//!
//! Pixel coordinates here are luxcheck's (see [`crate::geometry`]): continuous, x right, y down,
//! pixel (i, j) centred at (i + ½, j + ½). lensfun's pixel (i, j) is centred at (i, j), so a
//! lensfun coordinate is luxcheck's minus ½ on both axes; the optical centre is at (w/2, h/2)
//! in both conventions' own terms.
//!
//! Tested against lensfun's C library through lensfunpy by `scripts/crosscheck_lensfun.py`
//! (distorted coordinates to 1e-3 px), and in `tests/lens_distortion.rs`.

/// A radial distortion model with its coefficients (lensfun's `lfDistortionModel`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadialModel {
    /// `r_d = r_u (1 − k1 + k1 r_u²)` (lensfun `poly3`, a subset of ptlens).
    Poly3 {
        /// Cubic coefficient.
        k1: f64,
    },
    /// `r_d = r_u (1 + k1 r_u² + k2 r_u⁴)` (lensfun `poly5`, Imatest's 5th-order model).
    Poly5 {
        /// r³ coefficient.
        k1: f64,
        /// r⁵ coefficient.
        k2: f64,
    },
    /// `r_d = r_u (a r_u³ + b r_u² + c r_u + 1 − a − b − c)` (lensfun `ptlens`, PanoTools).
    PtLens {
        /// r⁴ coefficient.
        a: f64,
        /// r³ coefficient.
        b: f64,
        /// r² coefficient.
        c: f64,
    },
}

impl RadialModel {
    /// The model's name as lensfun's XML writes it (`poly3`, `poly5`, `ptlens`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Poly3 { .. } => "poly3",
            Self::Poly5 { .. } => "poly5",
            Self::PtLens { .. } => "ptlens",
        }
    }

    /// The model's coefficients in lensfun's `Terms[]` order: (k1, 0, 0), (k1, k2, 0) or
    /// (a, b, c).
    pub fn terms(&self) -> [f64; 3] {
        match *self {
            Self::Poly3 { k1 } => [k1, 0.0, 0.0],
            Self::Poly5 { k1, k2 } => [k1, k2, 0.0],
            Self::PtLens { a, b, c } => [a, b, c],
        }
    }

    /// The same model with new coefficients in `terms()` order.
    pub fn with_terms(&self, t: [f64; 3]) -> Self {
        match self {
            Self::Poly3 { .. } => Self::Poly3 { k1: t[0] },
            Self::Poly5 { .. } => Self::Poly5 { k1: t[0], k2: t[1] },
            Self::PtLens { .. } => Self::PtLens { a: t[0], b: t[1], c: t[2] },
        }
    }

    /// `r_d / r_u` at undistorted radius `ru` (lensfun normalised units), the factor lensfun's
    /// `ModifyCoord_Dist_*` multiply both coordinates by.
    ///
    /// ```
    /// use luxcheck::geometry::RadialModel;
    /// // ptlens keeps r = 1 fixed: a + b + c + (1 − a − b − c) = 1.
    /// let m = RadialModel::PtLens { a: 0.01, b: -0.03, c: 0.002 };
    /// assert!((m.scale(1.0) - 1.0).abs() < 1e-15);
    /// assert!((RadialModel::Poly5 { k1: 0.1, k2: 0.01 }.scale(0.5) - 1.025625).abs() < 1e-15);
    /// ```
    pub fn scale(&self, ru: f64) -> f64 {
        let r2 = ru * ru;
        match *self {
            Self::Poly3 { k1 } => 1.0 - k1 + k1 * r2,
            Self::Poly5 { k1, k2 } => 1.0 + k1 * r2 + k2 * r2 * r2,
            Self::PtLens { a, b, c } => a * r2 * ru + b * r2 + c * ru + 1.0 - a - b - c,
        }
    }

    /// Distorted radius of undistorted radius `ru`: `ru · scale(ru)`.
    pub fn distort_radius(&self, ru: f64) -> f64 {
        ru * self.scale(ru)
    }

    /// `d r_d / d r_u` at `ru`.
    pub fn derivative(&self, ru: f64) -> f64 {
        let r2 = ru * ru;
        match *self {
            Self::Poly3 { k1 } => 1.0 - k1 + 3.0 * k1 * r2,
            Self::Poly5 { k1, k2 } => 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2,
            Self::PtLens { a, b, c } => 4.0 * a * r2 * ru + 3.0 * b * r2 + 2.0 * c * ru + 1.0 - a - b - c,
        }
    }

    /// Undistorted radius whose distorted radius is `rd`: the root of `r_u·scale(r_u) = rd`
    /// found by Newton's method from `r_u = rd` (as lensfun's `ModifyCoord_UnDist_*`, which stop
    /// at |residual| < 1e-5; this one iterates to 1e-14, up to 60 steps). `None` when it does not
    /// converge, the root is negative, or the model folds over there (`d r_d / d r_u ≤ 0`, no
    /// unique inverse).
    ///
    /// ```
    /// use luxcheck::geometry::RadialModel;
    /// let m = RadialModel::Poly3 { k1: -0.02 };
    /// let ru = m.undistort_radius(m.distort_radius(0.8)).unwrap();
    /// assert!((ru - 0.8).abs() < 1e-14);
    /// ```
    pub fn undistort_radius(&self, rd: f64) -> Option<f64> {
        if rd == 0.0 {
            return Some(0.0);
        }
        let mut ru = rd;
        for _ in 0..60 {
            let residual = self.distort_radius(ru) - rd;
            if residual.abs() <= 1e-14 * rd.abs().max(1.0) {
                return (ru >= 0.0 && self.derivative(ru) > 0.0).then_some(ru);
            }
            let slope = self.derivative(ru);
            if !(slope > 0.0) || !slope.is_finite() {
                return None;
            }
            ru -= residual / slope;
        }
        None
    }
}

/// lensfun's normalised coordinate system (1) on one image: pixel ↔ normalised conversion,
/// including the correction to the calibration sensor (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalisedFrame {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// `NormScale`: normalised units per pixel, `2 / min(w−1, h−1) · coordinate_correction`.
    pub norm_per_px: f64,
    /// `CenterX`, `CenterY`: the optical centre's lensfun pixel coordinates times `norm_per_px`.
    pub centre_norm: (f64, f64),
}

impl NormalisedFrame {
    /// The frame of a `width × height` image taken on a camera of crop factor `camera_crop`,
    /// for a calibration made on a sensor of crop factor `calibration_crop` and aspect ratio
    /// `calibration_aspect` (long side / short side), with the lens centre offset `centre`
    /// (lensfun `<center x y>`, shorter side = 2). lensfun 0.3.4 `lfModifier::lfModifier`.
    ///
    /// ```
    /// use luxcheck::geometry::NormalisedFrame;
    /// // Same sensor as the calibration: r = 1 at half the shorter side (between pixel centres).
    /// let f = NormalisedFrame::lensfun(301, 201, 1.5, 1.5, 1.5, (0.0, 0.0));
    /// let (x, y) = f.to_normalised(150.5, 0.5);
    /// assert!(x.abs() < 1e-12 && (y + 1.0).abs() < 1e-12);
    /// ```
    pub fn lensfun(
        width: usize,
        height: usize,
        camera_crop: f64,
        calibration_crop: f64,
        calibration_aspect: f64,
        centre: (f64, f64),
    ) -> Self {
        // "- 1": lensfun measures the image between its outermost pixel centres.
        let w = if width >= 2 { (width - 1) as f64 } else { 1.0 };
        let h = if height >= 2 { (height - 1) as f64 } else { 1.0 };
        let size = w.min(h);
        let image_aspect = w.max(h) / size;
        let aspect_correction = (calibration_aspect * calibration_aspect + 1.0).sqrt();
        let coordinate_correction =
            1.0 / (image_aspect * image_aspect + 1.0).sqrt() * calibration_crop / camera_crop * aspect_correction;
        Self {
            width,
            height,
            norm_per_px: 2.0 / size * coordinate_correction,
            centre_norm: ((w / size + centre.0) * coordinate_correction, (h / size + centre.1) * coordinate_correction),
        }
    }

    /// Normalised coordinates of luxcheck pixel coordinates (x, y).
    pub fn to_normalised(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - 0.5) * self.norm_per_px - self.centre_norm.0, (y - 0.5) * self.norm_per_px - self.centre_norm.1)
    }

    /// luxcheck pixel coordinates of normalised coordinates (xn, yn).
    pub fn to_pixels(&self, xn: f64, yn: f64) -> (f64, f64) {
        ((xn + self.centre_norm.0) / self.norm_per_px + 0.5, (yn + self.centre_norm.1) / self.norm_per_px + 0.5)
    }
}

/// A radial distortion model placed on one image: maps pixel coordinates between the ideal
/// (undistorted) projection and the real lens's (distorted) image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameDistortion {
    /// The distortion model, in the calibration's normalised units.
    pub model: RadialModel,
    /// The image's normalised coordinate system.
    pub frame: NormalisedFrame,
}

impl FrameDistortion {
    /// Where the lens images the point an ideal lens would put at pixel (x, y): lensfun's
    /// forward model, `(x_n, y_n) · r_d/r_u` in normalised coordinates.
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let (xn, yn) = self.frame.to_normalised(x, y);
        let s = self.model.scale(xn.hypot(yn));
        self.frame.to_pixels(xn * s, yn * s)
    }

    /// The ideal (undistorted) pixel position of distorted pixel (x, y), the inverse of
    /// [`Self::distort`] (see [`RadialModel::undistort_radius`]); `None` where the model has no
    /// unique inverse.
    pub fn undistort(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let (xn, yn) = self.frame.to_normalised(x, y);
        let rd = xn.hypot(yn);
        if rd == 0.0 {
            return Some((x, y));
        }
        let ru = self.model.undistort_radius(rd)?;
        let s = ru / rd;
        Some(self.frame.to_pixels(xn * s, yn * s))
    }
}
