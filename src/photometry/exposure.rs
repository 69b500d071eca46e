//! ISO 12232:2019 digital-still-camera exposure model and the exposure-value
//! conventions built on it.
//!
//! References:
//! * ISO 12232:2019, *Photography — Digital still cameras — Determination of exposure
//!   index, ISO speed ratings, standard output sensitivity, and recommended exposure
//!   index*, §4 (focal plane exposure), §6.2 (saturation-based speed, `S_sat = 78 / H_sat`).
//! * ISO 2720:1974, reflected-light meter constant `K` (12.5) and incident-light
//!   constant `C` (250).
//! * Lagarde, S. & de Rousiers, C. (2014). *Moving Frostbite to Physically Based
//!   Rendering 3.0*, §4.3 (exposure scale `1 / (78 / (100 q) · 2^EV100)`).
//! * colour-hdri 0.2.6, `colour_hdri/exposure/dsc.py` and `common.py`: every function
//!   here agrees with its namesake to rounding (tests hold them to 1e-9 relative).

use super::{require_non_negative, require_positive, PhotometryError};

/// Reflected-light meter calibration constant K (ISO 2720), cd·s/m².
pub const METER_K_REFLECTED: f64 = 12.5;
/// Incident-light meter calibration constant C (ISO 2720), lx·s.
pub const METER_C_INCIDENT: f64 = 250.0;
/// Saturation-based speed constant: `S_sat = 78 / H_sat` (ISO 12232:2019 §6.2).
pub const SATURATION_SPEED_CONSTANT: f64 = 78.0;

/// Lens parameters of the ISO 12232 focal-plane exposure model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LensParameters {
    /// Lens transmission factor T (ISO 12232 default 9/10).
    pub transmission: f64,
    /// Vignetting factor f_v (ISO 12232 default 98/100).
    pub vignetting: f64,
    /// Angle of the image point off the optical axis θ, degrees (ISO 12232 default 10°).
    pub off_axis_deg: f64,
}

impl Default for LensParameters {
    fn default() -> Self {
        Self {
            transmission: 0.9,
            vignetting: 0.98,
            off_axis_deg: 10.0,
        }
    }
}

impl LensParameters {
    /// The lens factor q of these parameters; see [`lens_factor_q`].
    pub fn q(&self) -> f64 {
        lens_factor_q(self.transmission, self.vignetting, self.off_axis_deg)
    }

    /// Checks each factor's domain (T and f_v in (0, 1], |θ| < 90°).
    pub fn validate(&self) -> Result<(), PhotometryError> {
        for (name, value) in [("transmission", self.transmission), ("vignetting", self.vignetting)] {
            if !(value.is_finite() && value > 0.0 && value <= 1.0) {
                return Err(PhotometryError::InvalidParameter {
                    name,
                    value,
                    expected: "a factor in (0, 1]",
                });
            }
        }
        if !(self.off_axis_deg.is_finite() && self.off_axis_deg.abs() < 90.0) {
            return Err(PhotometryError::InvalidParameter {
                name: "off_axis_deg",
                value: self.off_axis_deg,
                expected: "an angle in (-90°, 90°)",
            });
        }
        Ok(())
    }
}

/// Lens factor `q = π T f_v cos⁴θ / 4` (ISO 12232:2019 §4, eq. 2; colour-hdri `q_factor`).
///
/// `off_axis_deg` is θ in degrees.
///
/// ```
/// let q = luxcheck::photometry::exposure::lens_factor_q(0.9, 0.98, 10.0);
/// assert!((q - 0.6515748344849076).abs() < 1e-15);
/// ```
pub fn lens_factor_q(transmission: f64, vignetting: f64, off_axis_deg: f64) -> f64 {
    std::f64::consts::PI / 4.0 * transmission * vignetting * off_axis_deg.to_radians().cos().powi(4)
}

/// Image distance of a thin lens focused at `focus_distance`: `i = 1 / (1/F − 1/u)` (metres).
///
/// Errors unless `focus_distance > focal_length > 0`.
///
/// ```
/// let i = luxcheck::photometry::exposure::image_distance(0.05, 5.0).unwrap();
/// assert!((i - 0.050505050505050504).abs() < 1e-17);
/// ```
pub fn image_distance(focal_length: f64, focus_distance: f64) -> Result<f64, PhotometryError> {
    require_positive("focal_length", focal_length)?;
    require_positive("focus_distance", focus_distance)?;
    if focus_distance <= focal_length {
        return Err(PhotometryError::InvalidParameter {
            name: "focus_distance",
            value: focus_distance,
            expected: "a distance greater than the focal length (the lens cannot focus closer)",
        });
    }
    Ok(1.0 / (1.0 / focal_length - 1.0 / focus_distance))
}

/// The settings of one exposure and the geometry of the lens that made it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraExposure {
    /// Relative aperture (f-number) A.
    pub f_number: f64,
    /// Exposure time t, seconds.
    pub exposure_time: f64,
    /// Arithmetic ISO speed S.
    pub iso: f64,
    /// Focal length F, metres.
    pub focal_length: f64,
    /// Image distance i, metres (see [`image_distance`]).
    pub image_distance: f64,
    /// Flare (veiling-glare) focal-plane exposure H_f, lx·s.
    pub flare: f64,
    /// Lens transmission, vignetting and off-axis angle.
    pub lens: LensParameters,
}

impl CameraExposure {
    /// An exposure with the ISO 12232 defaults: 50 mm lens focused at 5 m, no flare,
    /// T = 0.9, f_v = 0.98, θ = 10°.
    pub fn with_defaults(f_number: f64, exposure_time: f64, iso: f64) -> Self {
        let focal_length = 0.05;
        Self {
            f_number,
            exposure_time,
            iso,
            focal_length,
            image_distance: 1.0 / (1.0 / focal_length - 1.0 / 5.0),
            flare: 0.0,
            lens: LensParameters::default(),
        }
    }

    /// Checks every field's domain; the error names the field.
    pub fn validate(&self) -> Result<(), PhotometryError> {
        require_positive("f_number", self.f_number)?;
        require_positive("exposure_time", self.exposure_time)?;
        require_positive("iso", self.iso)?;
        require_positive("focal_length", self.focal_length)?;
        require_positive("image_distance", self.image_distance)?;
        require_non_negative("flare", self.flare)?;
        self.lens.validate()
    }

    /// Lens factor q of this exposure's lens.
    pub fn q(&self) -> f64 {
        self.lens.q()
    }

    /// Focal plane exposure H for scene luminance `luminance` (cd/m²); see [`focal_plane_exposure`].
    pub fn focal_plane_exposure(&self, luminance: f64) -> f64 {
        focal_plane_exposure(
            luminance,
            self.f_number,
            self.exposure_time,
            self.focal_length,
            self.image_distance,
            self.flare,
            self.lens,
        )
    }

    /// Sensor value normalised to saturation (1.0 = clipping); see
    /// [`saturation_based_speed_focal_plane_exposure`].
    pub fn normalised_exposure(&self, luminance: f64) -> f64 {
        self.focal_plane_exposure(luminance) * self.iso / SATURATION_SPEED_CONSTANT
    }

    /// Factor `k` such that `normalised_exposure(L) = k · L + flare · S / 78`.
    ///
    /// Lets image-sized arrays be exposed with one multiply-add per pixel.
    pub fn luminance_gain(&self) -> f64 {
        self.q() * self.exposure_time * self.focal_length.powi(2)
            / (self.f_number.powi(2) * self.image_distance.powi(2))
            * self.iso
            / SATURATION_SPEED_CONSTANT
    }

    /// Normalised flare offset `H_f · S / 78`.
    pub fn flare_offset(&self) -> f64 {
        self.flare * self.iso / SATURATION_SPEED_CONSTANT
    }

    /// Luminance that just saturates the sensor; see [`saturation_luminance`].
    pub fn saturation_luminance(&self) -> f64 {
        saturation_luminance(
            self.f_number,
            self.exposure_time,
            self.iso,
            self.focal_length,
            self.image_distance,
            self.flare,
            self.lens,
        )
    }

    /// EV100 of these settings; see [`exposure_value_100`].
    pub fn ev100(&self) -> f64 {
        exposure_value_100(self.f_number, self.exposure_time, self.iso)
    }
}

/// The camera a renderer's EV100 describes: N = 1, t = 2^−EV100 s, S = 100, so that
/// [`exposure_value_100`] gives back `ev100` (as render frames without settings are exposed).
/// Returns (f-number, exposure time, ISO).
///
/// ```
/// use luxcheck::photometry::exposure::{ev100_camera_settings, exposure_value_100};
/// let (n, t, s) = ev100_camera_settings(11.5);
/// assert!((exposure_value_100(n, t, s) - 11.5).abs() < 1e-12);
/// ```
pub fn ev100_camera_settings(ev100: f64) -> (f64, f64, f64) {
    (1.0, 2f64.powf(-ev100), 100.0)
}

/// The numbers of one exposure as `luxcheck expose` reports them (SI units): lens factor,
/// focal plane and normalised exposure of a luminance (ISO 12232:2019 §4, §6.2),
/// saturation luminance, EV100, the Lagarde 2014 scale and the ISO 2720 meter averages.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExposureSummary {
    /// Lens factor q = π T f_v cos⁴θ / 4.
    pub q: f64,
    /// Image distance i, metres.
    pub image_distance_m: f64,
    /// H = q L t F² / (A² i²) + H_f (when a luminance was given).
    pub focal_plane_exposure_lx_s: Option<f64>,
    /// H · S / 78 (1.0 = saturation) (when a luminance was given).
    pub normalised_exposure: Option<f64>,
    /// Luminance at which the normalised exposure reaches 1.
    pub saturation_luminance_cd_m2: f64,
    /// EV100 of the settings.
    pub ev100: f64,
    /// 1 / (78 / (100 q) · 2^EV100).
    pub lagarde2014_scale: f64,
    /// N² K / (t S), K = 12.5.
    pub average_luminance_cd_m2: f64,
    /// N² C / (t S), C = 250.
    pub average_illuminance_lx: f64,
    /// Which luminance maps to 1.0: ISO 12232 saturation-based speed with this lens's q.
    pub convention: &'static str,
    /// The inputs, echoed.
    pub input: ExposureInput,
}

/// The inputs of an [`ExposureSummary`], echoed (SI units).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExposureInput {
    pub luminance_cd_m2: Option<f64>,
    /// The renderer EV100 the settings came from, if they did ([`ev100_camera_settings`]).
    pub ev100: Option<f64>,
    pub exposure_compensation: f64,
    pub f_number: f64,
    pub exposure_time_s: f64,
    pub iso: f64,
    pub focal_length_m: f64,
    /// The focus distance the image distance came from (`None`: the image distance was given).
    pub focus_distance_m: Option<f64>,
    pub flare_lx_s: f64,
    pub transmission: f64,
    pub vignetting: f64,
    pub off_axis_deg: f64,
}

impl CameraExposure {
    /// The [`ExposureSummary`] of these settings, of `luminance` (cd/m²) when given; `ev100`
    /// (with its exposure compensation) and `focus_distance_m` are echoed as the camera's
    /// description.
    pub fn summary(&self, luminance: Option<f64>, ev100: Option<f64>, exposure_compensation: f64, focus_distance_m: Option<f64>) -> ExposureSummary {
        let ev = self.ev100();
        ExposureSummary {
            q: self.q(),
            image_distance_m: self.image_distance,
            focal_plane_exposure_lx_s: luminance.map(|l| self.focal_plane_exposure(l)),
            normalised_exposure: luminance.map(|l| self.normalised_exposure(l)),
            saturation_luminance_cd_m2: self.saturation_luminance(),
            ev100: ev,
            lagarde2014_scale: lagarde2014_exposure_scale(ev, self.lens),
            average_luminance_cd_m2: average_luminance(self.f_number, self.exposure_time, self.iso, METER_K_REFLECTED),
            average_illuminance_lx: average_illuminance(self.f_number, self.exposure_time, self.iso, METER_C_INCIDENT),
            convention: ExposureConvention::SaturationBasedSpeed.name(),
            input: ExposureInput {
                luminance_cd_m2: luminance,
                ev100,
                exposure_compensation,
                f_number: self.f_number,
                exposure_time_s: self.exposure_time,
                iso: self.iso,
                focal_length_m: self.focal_length,
                focus_distance_m,
                flare_lx_s: self.flare,
                transmission: self.lens.transmission,
                vignetting: self.lens.vignetting,
                off_axis_deg: self.lens.off_axis_deg,
            },
        }
    }
}

/// Focal plane exposure `H = q L t F² / (A² i²) + H_f` in lx·s (ISO 12232:2019 §4, eq. 1;
/// colour-hdri `focal_plane_exposure`).
///
/// * `luminance` L, cd/m²; `f_number` A; `exposure_time` t, s;
/// * `focal_length` F and `image_distance` i, metres; `flare` H_f, lx·s.
///
/// ```
/// use luxcheck::photometry::exposure::{focal_plane_exposure, LensParameters};
/// let h = focal_plane_exposure(4000.0, 8.0, 1.0 / 250.0, 0.05, 0.05, 0.0015, LensParameters::default());
/// assert!((h - 0.1643937086212269).abs() < 1e-15);
/// ```
pub fn focal_plane_exposure(
    luminance: f64,
    f_number: f64,
    exposure_time: f64,
    focal_length: f64,
    image_distance: f64,
    flare: f64,
    lens: LensParameters,
) -> f64 {
    lens.q() * (luminance * exposure_time * focal_length.powi(2))
        / (f_number.powi(2) * image_distance.powi(2))
        + flare
}

/// Focal plane exposure normalised by saturation-based speed: `H_SBS = H · S / 78`,
/// 1.0 at saturation; flare is added to H before scaling (ISO 12232:2019 §6.2;
/// colour-hdri `saturation_based_speed_focal_plane_exposure`).
///
/// ```
/// use luxcheck::photometry::exposure::{saturation_based_speed_focal_plane_exposure, LensParameters};
/// let i = 1.0 / (1.0 / 0.05 - 1.0 / 5.0);
/// let h = saturation_based_speed_focal_plane_exposure(
///     4000.0, 8.0, 1.0 / 250.0, 400.0, 0.05, i, 0.0, LensParameters::default());
/// assert!((h - 0.8187288401008438).abs() < 1e-15);
/// ```
#[allow(clippy::too_many_arguments)]
pub fn saturation_based_speed_focal_plane_exposure(
    luminance: f64,
    f_number: f64,
    exposure_time: f64,
    iso: f64,
    focal_length: f64,
    image_distance: f64,
    flare: f64,
    lens: LensParameters,
) -> f64 {
    focal_plane_exposure(luminance, f_number, exposure_time, focal_length, image_distance, flare, lens)
        * iso
        / SATURATION_SPEED_CONSTANT
}

/// Luminance (cd/m²) whose saturation-based-speed exposure is exactly 1 (the sensor clips):
/// `L_sat = (78 / S − H_f) A² i² / (q t F²)` (ISO 12232:2019 §6.2 solved for L).
///
/// ```
/// use luxcheck::photometry::exposure::{saturation_luminance, LensParameters};
/// let i = 1.0 / (1.0 / 0.05 - 1.0 / 5.0);
/// let l = saturation_luminance(8.0, 1.0 / 125.0, 100.0, 0.05, i, 0.0, LensParameters::default());
/// assert!((l / 9771.244895947028 - 1.0).abs() < 1e-12);
/// ```
pub fn saturation_luminance(
    f_number: f64,
    exposure_time: f64,
    iso: f64,
    focal_length: f64,
    image_distance: f64,
    flare: f64,
    lens: LensParameters,
) -> f64 {
    (SATURATION_SPEED_CONSTANT / iso - flare) * f_number.powi(2) * image_distance.powi(2)
        / (lens.q() * exposure_time * focal_length.powi(2))
}

/// Arithmetic mean focal plane exposure `H_a = 0.65 L_a t / A²` (ISO 12232:2019 §4,
/// simplified with the standard q = 0.65; colour-hdri `arithmetic_mean_focal_plane_exposure`).
pub fn arithmetic_mean_focal_plane_exposure(luminance: f64, f_number: f64, exposure_time: f64) -> f64 {
    0.65 * luminance * exposure_time / f_number.powi(2)
}

/// Exposure index `EI = 10 / H_a` (ISO 12232:2019 §4; colour-hdri `exposure_index_values`).
pub fn exposure_index(arithmetic_mean_exposure: f64) -> f64 {
    10.0 / arithmetic_mean_exposure
}

/// Exposure value at ISO 100: `EV100 = log2(N² / t) − log2(S / 100)`
/// (colour-hdri `exposure_value_100`).
///
/// ```
/// let ev = luxcheck::photometry::exposure::exposure_value_100(8.0, 1.0 / 250.0, 400.0);
/// assert!((ev - 11.965784284662087).abs() < 1e-14);
/// ```
pub fn exposure_value_100(f_number: f64, exposure_time: f64, iso: f64) -> f64 {
    (f_number.powi(2) / exposure_time).log2() - (iso / 100.0).log2()
}

/// Lagarde & de Rousiers (2014) photometric exposure scale
/// `1 / (78 / (100 q) · 2^EV100)` with q from the lens parameters
/// (colour-hdri `photometric_exposure_scale_factor_Lagarde2014`; the paper rounds q to 0.65).
///
/// Multiplying absolute luminance by this maps the saturation luminance of an ISO 100
/// exposure at `ev100` to 1.0.
///
/// ```
/// use luxcheck::photometry::exposure::{lagarde2014_exposure_scale, LensParameters};
/// let s = lagarde2014_exposure_scale(11.965784284662087, LensParameters::default());
/// assert!((s - 0.00020883808797593194).abs() < 1e-18);
/// ```
pub fn lagarde2014_exposure_scale(ev100: f64, lens: LensParameters) -> f64 {
    1.0 / (SATURATION_SPEED_CONSTANT / (100.0 * lens.q()) * 2f64.powf(ev100))
}

/// Average scene luminance a reflected-light meter sets exposure for:
/// `L = N² K / (t S)`, K = 12.5 (ISO 2720; colour-hdri `average_luminance`).
///
/// ```
/// let l = luxcheck::photometry::exposure::average_luminance(8.0, 1.0 / 250.0, 400.0, 12.5);
/// assert!((l - 500.0).abs() < 1e-12);
/// ```
pub fn average_luminance(f_number: f64, exposure_time: f64, iso: f64, k: f64) -> f64 {
    f_number.powi(2) * k / (exposure_time * iso)
}

/// Average illuminance an incident-light meter sets exposure for:
/// `E = N² C / (t S)`, C = 250 (ISO 2720; colour-hdri `average_illuminance`).
pub fn average_illuminance(f_number: f64, exposure_time: f64, iso: f64, c: f64) -> f64 {
    f_number.powi(2) * c / (exposure_time * iso)
}

/// Exposure value of a luminance: `EV = log2(L S / K)` (colour-hdri `luminance_to_exposure_value`).
pub fn luminance_to_exposure_value(luminance: f64, iso: f64, k: f64) -> f64 {
    (luminance * iso / k).log2()
}

/// Exposure value of an illuminance: `EV = log2(E S / C)` (colour-hdri `illuminance_to_exposure_value`).
///
/// ```
/// let ev = luxcheck::photometry::exposure::illuminance_to_exposure_value(120000.0, 100.0, 250.0);
/// assert!((ev - 15.550746785383243).abs() < 1e-13);
/// ```
pub fn illuminance_to_exposure_value(illuminance: f64, iso: f64, c: f64) -> f64 {
    (illuminance * iso / c).log2()
}

/// Luminance of an exposure value: `L = K 2^EV / S` (inverse of [`luminance_to_exposure_value`]).
pub fn exposure_value_to_luminance(ev: f64, iso: f64, k: f64) -> f64 {
    k * 2f64.powf(ev) / iso
}

/// Illuminance of an exposure value: `E = C 2^EV / S` (inverse of [`illuminance_to_exposure_value`]).
pub fn exposure_value_to_illuminance(ev: f64, iso: f64, c: f64) -> f64 {
    c * 2f64.powf(ev) / iso
}

/// How a renderer maps EV100 to the luminance that becomes 1.0; every output records which.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExposureConvention {
    /// ISO 12232 saturation-based speed with the lens's own q: `L_max = 78 / (100 q) · 2^EV100`
    /// (luxcheck's default; Filament/UE4/Unity use q = 0.65, giving 1.2 · 2^EV100).
    SaturationBasedSpeed,
    /// Unreal Engine 5: `L_max = 1.0 · 2^EV100`.
    Unreal5,
    /// Average luminance `12.5 / 100 · 2^EV100 = 2^(EV100 − 3)` (meter calibration point).
    AverageLuminance,
}

impl ExposureConvention {
    /// The convention's name as written in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::SaturationBasedSpeed => "saturation_based_speed",
            Self::Unreal5 => "unreal5",
            Self::AverageLuminance => "average_luminance",
        }
    }

    /// Luminance mapped to 1.0 at `ev100` under this convention, cd/m².
    pub fn luminance_at_unity(self, ev100: f64, lens: LensParameters) -> f64 {
        match self {
            Self::SaturationBasedSpeed => 1.0 / lagarde2014_exposure_scale(ev100, lens),
            Self::Unreal5 => 2f64.powf(ev100),
            Self::AverageLuminance => METER_K_REFLECTED / 100.0 * 2f64.powf(ev100),
        }
    }
}
