//! `luxcheck._luxcheck`: the native half of the Python package `luxcheck`.
//!
//! Every function here converts its arguments, calls **one** public function of the
//! `luxcheck` library with the GIL released (`Python::detach`) and turns the library's error
//! into a Python exception; none holds maths of its own. The docstrings (`///`) become the
//! functions' `__doc__`; `luxcheck/_luxcheck.pyi` carries the same text for type checkers
//! (python/tests/test_api.py holds the two equal).
//!
//! Conventions:
//! * Arrays: any (height, width, 3) `float32` or `float64` ndarray, read in place through
//!   numpy's buffer (no copy, whatever the strides); anything else is a `ValueError` naming
//!   the argument and what was expected.
//! * Errors: a missing file is `FileNotFoundError`; bad input (a value, a shape, a pixel, a
//!   file's content) is `ValueError`; anything else, including a Rust panic (caught, never
//!   an abort), is `luxcheck.LuxcheckError`. Messages are the CLI's (`error: …` without the
//!   prefix): the library error and its causes joined by `: `.

use std::error::Error as StdError;
use std::path::PathBuf;

use ndarray::{Array3, ArrayView3};
use numpy::{IntoPyArray, PyArray3, PyArrayMethods, PyReadonlyArray3, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyImportError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use pyo3::IntoPyObjectExt;

use luxcheck::image::{self as image_io, contain_decoder_panics, ExrCompression, ExrSample, Image, ImageError};
use luxcheck::photometry::exposure::{self, LensParameters};
use luxcheck::photometry::hemisphere::{self, Sample};
use luxcheck::photometry::{Colourspace, IlluminanceMethod, PhotometryError};
use luxcheck::raw::{self, Demosaic, DevelopOptions, RawError, WhiteLevelChoice};
use luxcheck::compare::{CompareOptions, Tier};
use luxcheck::report::regression::{compare_runs, Tolerances};
use luxcheck::results::columns::{Cell, COLUMNS};
use luxcheck::results::parameters::DEFAULT_MC_SAMPLES;
use luxcheck::results::{FileError, RunSummary, VERDICT_ERROR};
use luxcheck::run::{RunParameters, RunRequest, Status};

pyo3::create_exception!(
    luxcheck,
    LuxcheckError,
    PyException,
    "An error of luxcheck that is neither a missing file (FileNotFoundError) nor bad input \
     (ValueError): an I/O failure while writing, a decoder crash, or an internal error (a bug; \
     a Rust panic is caught and raised as this, never an abort)."
);

// ---------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------

/// Which Python exception an error becomes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    NotFound,
    BadInput,
    Other,
}

/// An error raised once the GIL is held again (created inside `detach`, where no Python
/// object may be touched).
struct Failure {
    kind: Kind,
    message: String,
}

impl Failure {
    fn bad_input(message: impl Into<String>) -> Self {
        Self { kind: Kind::BadInput, message: message.into() }
    }

    /// A library error: its message and causes exactly as the CLI prints them (`{:#}` of
    /// anyhow), classified by the first cause that says what went wrong.
    fn from_anyhow(error: anyhow::Error) -> Self {
        Self::from_anyhow_or(error, Kind::Other)
    }

    /// As [`Failure::from_anyhow`], with `unclassified` for an error none of whose causes is
    /// a typed library error (a bare message).
    fn from_anyhow_or(error: anyhow::Error, unclassified: Kind) -> Self {
        let kind = error.chain().find_map(classify).unwrap_or(unclassified);
        Self { kind, message: format!("{error:#}") }
    }

    fn from_error(error: impl StdError + Send + Sync + 'static) -> Self {
        Self::from_anyhow(anyhow::Error::new(error))
    }

    fn panic(message: String) -> Self {
        Self {
            kind: Kind::Other,
            message: format!("internal error (a bug in luxcheck, please report it): {message}"),
        }
    }

    fn into_pyerr(self) -> PyErr {
        match self.kind {
            Kind::NotFound => PyFileNotFoundError::new_err(self.message),
            Kind::BadInput => PyValueError::new_err(self.message),
            Kind::Other => LuxcheckError::new_err(self.message),
        }
    }
}

/// The Python exception one error (not its causes) calls for, if it decides.
fn classify(e: &(dyn StdError + 'static)) -> Option<Kind> {
    if let Some(io) = e.downcast_ref::<std::io::Error>() {
        return Some(if io.kind() == std::io::ErrorKind::NotFound { Kind::NotFound } else { Kind::Other });
    }
    if let Some(err) = e.downcast_ref::<ImageError>() {
        return match err {
            ImageError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => Some(Kind::NotFound),
            // "is a directory, expected an image file" (built with io::Error::other): bad input.
            ImageError::Io { source, .. } if source.kind() == std::io::ErrorKind::Other => Some(Kind::BadInput),
            ImageError::Io { .. } => Some(Kind::Other),
            ImageError::Unrepresentable { .. }
            | ImageError::UnsupportedFormat { .. }
            | ImageError::UnsupportedCompression { .. }
            | ImageError::Decode { .. }
            | ImageError::NonFinite { .. } => Some(Kind::BadInput),
        };
    }
    if let Some(err) = e.downcast_ref::<RawError>() {
        return match err {
            RawError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => Some(Kind::NotFound),
            RawError::Io { .. } | RawError::Write { .. } | RawError::DecoderPanic { .. } => Some(Kind::Other),
            RawError::IsDirectory { .. }
            | RawError::Empty { .. }
            | RawError::NoExif { .. }
            | RawError::UnsupportedFormat { .. }
            | RawError::Decode { .. }
            | RawError::NoPixels { .. }
            | RawError::InvalidField { .. } => Some(Kind::BadInput),
        };
    }
    if e.downcast_ref::<PhotometryError>().is_some() {
        return Some(Kind::BadInput);
    }
    if let Some(FileError::Format { .. }) = e.downcast_ref::<FileError>() {
        return Some(Kind::BadInput);
    }
    None
}

/// Runs `compute` with the GIL released and any panic contained, then raises its error.
fn detached<T: Send>(py: Python<'_>, compute: impl FnOnce() -> Result<T, Failure> + Send) -> PyResult<T> {
    py.detach(|| contain_decoder_panics(compute).unwrap_or_else(|message| Err(Failure::panic(message))))
        .map_err(Failure::into_pyerr)
}

/// `argument: message` as a ValueError.
fn bad_argument(name: &str, message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{name}: {message}"))
}

// ---------------------------------------------------------------------------------------
// Arguments
// ---------------------------------------------------------------------------------------

/// A (height, width, 3) float array borrowed from numpy, read in place.
enum Pixels<'py> {
    F32(PyReadonlyArray3<'py, f32>),
    F64(PyReadonlyArray3<'py, f64>),
}

const ARRAY_EXPECTED: &str = "expected a numpy.ndarray of shape (height, width, 3) and dtype float32 or float64";

impl<'py> Pixels<'py> {
    /// Borrows `obj` as pixels; the error names `name` and says what was expected.
    fn borrow(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Self> {
        let readonly_error = |e: numpy::BorrowError| bad_argument(name, format!("cannot read the array: {e}"));
        let pixels = if let Ok(a) = obj.cast::<PyArray3<f32>>() {
            Pixels::F32(a.try_readonly().map_err(readonly_error)?)
        } else if let Ok(a) = obj.cast::<PyArray3<f64>>() {
            Pixels::F64(a.try_readonly().map_err(readonly_error)?)
        } else if let Ok(a) = obj.cast::<PyUntypedArray>() {
            return Err(bad_argument(
                name,
                format!("{ARRAY_EXPECTED}; got shape {:?} and dtype {}", a.shape(), a.dtype()),
            ));
        } else {
            let type_name = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
            return Err(bad_argument(name, format!("{ARRAY_EXPECTED}; got a {type_name}")));
        };
        let channels = pixels.dim().2;
        if channels != 3 {
            let (h, w, c) = pixels.dim();
            return Err(bad_argument(
                name,
                format!("{ARRAY_EXPECTED}; got shape ({h}, {w}, {c}): {c} channels instead of 3"),
            ));
        }
        Ok(pixels)
    }

    fn dim(&self) -> (usize, usize, usize) {
        match self {
            Pixels::F32(a) => a.as_array().dim(),
            Pixels::F64(a) => a.as_array().dim(),
        }
    }
}

/// An illuminance method by name (`exact`, `lagarde2016`, `pixel_centre`).
fn method_arg(name: &str) -> PyResult<IlluminanceMethod> {
    name.parse().map_err(|e: String| bad_argument("method", e))
}

/// A colourspace: its name (colour-science spelling, case-insensitive) or any object with a
/// `name` attribute naming one (a `colour.RGB_Colourspace`); `None` is sRGB.
fn colourspace_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Colourspace> {
    let Some(obj) = obj else {
        return Ok(Colourspace::Srgb);
    };
    let name: String = if let Ok(s) = obj.cast::<PyString>() {
        s.to_string()
    } else if let Ok(n) = obj.getattr("name").and_then(|n| n.extract::<String>()) {
        n
    } else {
        return Err(bad_argument(
            "colourspace",
            format!("expected a colourspace name or a colour.RGB_Colourspace, one of {}", Colourspace::known_names()),
        ));
    };
    name.parse().map_err(|e| bad_argument("colourspace", e))
}

/// The JSON of a serialisable library value as Python objects (`json.loads`), so that a dict
/// has exactly the keys and values of the CLI's `--json` output.
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| LuxcheckError::new_err(format!("cannot serialise: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

// ---------------------------------------------------------------------------------------
// luxcheck.photometry: hemisphere
// ---------------------------------------------------------------------------------------

fn illuminance_of<T: Sample>(
    pixels: ArrayView3<'_, T>,
    colourspace: Colourspace,
    method: IlluminanceMethod,
) -> Result<f64, Failure> {
    hemisphere::upper_hemisphere_illuminance(pixels, colourspace.luminance_weights(), method)
        .map_err(|e| Failure::bad_input(format!("image: {e}")))
}

/// Upper-hemisphere illuminance E_v of an equirectangular panorama (lx when the pixels are
/// cd/m²): E_v = ∫ L(θ, φ) cos θ dω over the upper hemisphere, θ from the zenith, L from linear
/// RGB with the colourspace's luminance weights (SMPTE RP 177-1993).
///
/// Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
/// Panoramic HDRI. SIGGRAPH 2016 course notes. method="lagarde2016" is colour-hdri 0.2.6's
/// upper_hemisphere_illuminance_Lagarde2016 to rounding (row edges, biased low ~1/height);
/// "exact" integrates each row band exactly (needs width = 2 × height); "pixel_centre" is the
/// midpoint rule (needs width = 2 × height). Library: luxcheck::photometry::hemisphere.
#[pyfunction]
#[pyo3(signature = (image, method = "exact", colourspace = None), text_signature = "(image, method='exact', colourspace='sRGB')")]
fn upper_hemisphere_illuminance(
    py: Python<'_>,
    image: &Bound<'_, PyAny>,
    method: &str,
    colourspace: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    let pixels = Pixels::borrow(image, "image")?;
    let method = method_arg(method)?;
    let colourspace = colourspace_arg(colourspace)?;
    match &pixels {
        Pixels::F32(a) => {
            let view = a.as_array();
            detached(py, move || illuminance_of(view, colourspace, method))
        }
        Pixels::F64(a) => {
            let view = a.as_array();
            detached(py, move || illuminance_of(view, colourspace, method))
        }
    }
}

/// colour-hdri's upper_hemisphere_illuminance_Lagarde2016(RGB, colourspace): the same as
/// upper_hemisphere_illuminance(RGB, "lagarde2016", colourspace), under colour-hdri's name and
/// argument order.
///
/// Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
/// Panoramic HDRI. SIGGRAPH 2016 course notes.
#[pyfunction]
#[pyo3(name = "upper_hemisphere_illuminance_Lagarde2016", signature = (RGB, colourspace = None), text_signature = "(RGB, colourspace='sRGB')")]
#[allow(non_snake_case)]
fn upper_hemisphere_illuminance_lagarde2016(
    py: Python<'_>,
    RGB: &Bound<'_, PyAny>,
    colourspace: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    upper_hemisphere_illuminance(py, RGB, "lagarde2016", colourspace)
}

/// `pixels · scale`: the library's `apply_scale` (f32 products formed in f64 and rounded
/// once) for float32, the same product in f64 for float64.
trait CalibratedSample: Sample + Sized {
    fn scaled(pixels: ArrayView3<'_, Self>, scale: f64) -> Array3<Self>;
}

impl CalibratedSample for f32 {
    fn scaled(pixels: ArrayView3<'_, f32>, scale: f64) -> Array3<f32> {
        let mut out = pixels.to_owned();
        hemisphere::apply_scale(out.view_mut(), scale);
        out
    }
}

impl CalibratedSample for f64 {
    fn scaled(pixels: ArrayView3<'_, f64>, scale: f64) -> Array3<f64> {
        // The library's apply_scale is for f32 images; an f64 array keeps its precision.
        let mut out = pixels.to_owned();
        out.par_mapv_inplace(|v| v * scale);
        out
    }
}

fn calibrate<T: CalibratedSample>(
    pixels: ArrayView3<'_, T>,
    colourspace: Colourspace,
    method: IlluminanceMethod,
    lux: f64,
) -> Result<Array3<T>, Failure> {
    let calibration = hemisphere::calibration_scale(pixels, colourspace.luminance_weights(), method, lux)
        .map_err(|e| match e {
            PhotometryError::InvalidParameter { .. } => Failure::bad_input(format!("measured_illuminance: {e}")),
            e => Failure::bad_input(format!("image: {e}")),
        })?;
    Ok(T::scaled(pixels, calibration.scale))
}

/// Absolute luminance calibration (Lagarde 2016): RGB_abs = RGB · E_measured / E_v(RGB), so that
/// the returned panorama's upper-hemisphere illuminance equals measured_illuminance (lx).
///
/// Returns a new array of the input's dtype: float32 products are formed in f64 and rounded
/// once to f32 (relative error ≤ 2⁻²⁴ per pixel), float64 ones stay f64. A black image (E_v ≤ 0)
/// or a non-positive measured_illuminance is a ValueError, not inf/NaN.
///
/// Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
/// Panoramic HDRI. SIGGRAPH 2016 course notes; colour-hdri 0.2.6
/// absolute_luminance_calibration_Lagarde2016 (method="lagarde2016").
#[pyfunction]
#[pyo3(signature = (image, measured_illuminance, method = "exact", colourspace = None), text_signature = "(image, measured_illuminance, method='exact', colourspace='sRGB')")]
fn absolute_luminance_calibration<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    measured_illuminance: f64,
    method: &str,
    colourspace: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let pixels = Pixels::borrow(image, "image")?;
    let method = method_arg(method)?;
    let colourspace = colourspace_arg(colourspace)?;
    Ok(match &pixels {
        Pixels::F32(a) => {
            let view = a.as_array();
            detached(py, move || calibrate(view, colourspace, method, measured_illuminance))?
                .into_pyarray(py)
                .into_any()
        }
        Pixels::F64(a) => {
            let view = a.as_array();
            detached(py, move || calibrate(view, colourspace, method, measured_illuminance))?
                .into_pyarray(py)
                .into_any()
        }
    })
}

/// colour-hdri's absolute_luminance_calibration_Lagarde2016(RGB, measured_illuminance,
/// colourspace): absolute_luminance_calibration with method="lagarde2016", under colour-hdri's
/// name and argument order.
///
/// Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
/// Panoramic HDRI. SIGGRAPH 2016 course notes.
#[pyfunction]
#[pyo3(name = "absolute_luminance_calibration_Lagarde2016", signature = (RGB, measured_illuminance, colourspace = None), text_signature = "(RGB, measured_illuminance, colourspace='sRGB')")]
#[allow(non_snake_case)]
fn absolute_luminance_calibration_lagarde2016<'py>(
    py: Python<'py>,
    RGB: &Bound<'py, PyAny>,
    measured_illuminance: f64,
    colourspace: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    absolute_luminance_calibration(py, RGB, measured_illuminance, "lagarde2016", colourspace)
}

/// Luminance weights (Y of R, G, B) of a linear RGB colourspace: the middle row of its
/// normalised primary matrix.
///
/// Reference: SMPTE RP 177-1993, Derivation of Basic Television Color Equations; primaries and
/// whitepoints as colour-science 0.4.7 spells them.
#[pyfunction]
#[pyo3(signature = (colourspace = None), text_signature = "(colourspace='sRGB')")]
fn luminance_weights(colourspace: Option<&Bound<'_, PyAny>>) -> PyResult<[f64; 3]> {
    Ok(colourspace_arg(colourspace)?.luminance_weights())
}

// ---------------------------------------------------------------------------------------
// luxcheck.photometry: exposure (colour-hdri's names, argument order and defaults)
// ---------------------------------------------------------------------------------------

/// i = 1 / (1/F − 1/u) of colour-hdri's default: a 50 mm lens focused at 5 m.
const DEFAULT_IMAGE_DISTANCE: f64 = 1.0 / (-1.0 / 5.0 + 1.0 / (50.0 / 1000.0));

fn lens(transmission: f64, vignetting: f64, off_axis_deg: f64) -> LensParameters {
    LensParameters { transmission, vignetting, off_axis_deg }
}

/// Lens factor q = π T f_v cos⁴θ / 4 (θ in degrees): transmission and vignetting attenuation.
///
/// Reference: ISO 12232:2019 §4, eq. 2; colour-hdri q_factor.
#[pyfunction]
#[pyo3(signature = (T = 0.9, f_v = 0.98, theta = 10.0))]
#[allow(non_snake_case)]
fn q_factor(T: f64, f_v: f64, theta: f64) -> f64 {
    exposure::lens_factor_q(T, f_v, theta)
}

/// Focal plane exposure H = q L t F² / (A² i²) + H_f in lx·s, for scene luminance L (cd/m²),
/// f-number A, exposure time t (s), focal length F and image distance i (m), flare H_f (lx·s).
///
/// Reference: ISO 12232:2019 §4, eq. 1; colour-hdri focal_plane_exposure.
#[pyfunction]
#[pyo3(signature = (L, A, t, F, i, H_f, T = 0.9, f_v = 0.98, theta = 10.0))]
#[allow(non_snake_case, clippy::too_many_arguments)]
fn focal_plane_exposure(L: f64, A: f64, t: f64, F: f64, i: f64, H_f: f64, T: f64, f_v: f64, theta: f64) -> f64 {
    exposure::focal_plane_exposure(L, A, t, F, i, H_f, lens(T, f_v, theta))
}

/// Arithmetic mean focal plane exposure H_a = q L_a t / A² (lx·s) of a camera focused at
/// infinity, without flare, q = q_factor() = 0.6515748… (ISO 12232 rounds it to 0.65).
///
/// Reference: ISO 12232:2019 §4; colour-hdri arithmetic_mean_focal_plane_exposure.
#[pyfunction]
#[allow(non_snake_case)]
fn arithmetic_mean_focal_plane_exposure(L_a: f64, A: f64, t: f64) -> f64 {
    exposure::arithmetic_mean_focal_plane_exposure(L_a, A, t)
}

/// Saturation-based-speed focal plane exposure H_SBS = H · S / 78 (1.0 = saturation), flare
/// added to H before scaling. Defaults: a 50 mm lens focused at 5 m, no flare.
///
/// Reference: ISO 12232:2019 §6.2 (S_sat = 78 / H_sat); colour-hdri
/// saturation_based_speed_focal_plane_exposure.
#[pyfunction]
#[pyo3(signature = (L, A, t, S, F = 0.05, i = DEFAULT_IMAGE_DISTANCE, H_f = 0.0, T = 0.9, f_v = 0.98, theta = 10.0), text_signature = "(L, A, t, S, F=0.05, i=0.050505050505050504, H_f=0, T=0.9, f_v=0.98, theta=10)")]
#[allow(non_snake_case, clippy::too_many_arguments)]
fn saturation_based_speed_focal_plane_exposure(
    L: f64,
    A: f64,
    t: f64,
    S: f64,
    F: f64,
    i: f64,
    H_f: f64,
    T: f64,
    f_v: f64,
    theta: f64,
) -> f64 {
    exposure::saturation_based_speed_focal_plane_exposure(L, A, t, S, F, i, H_f, lens(T, f_v, theta))
}

/// Luminance (cd/m²) whose saturation-based-speed exposure is exactly 1 (the sensor clips):
/// L_sat = (78 / S − H_f) A² i² / (q t F²).
///
/// Reference: ISO 12232:2019 §6.2 solved for L (no colour-hdri counterpart).
#[pyfunction]
#[pyo3(signature = (A, t, S, F = 0.05, i = DEFAULT_IMAGE_DISTANCE, H_f = 0.0, T = 0.9, f_v = 0.98, theta = 10.0), text_signature = "(A, t, S, F=0.05, i=0.050505050505050504, H_f=0, T=0.9, f_v=0.98, theta=10)")]
#[allow(non_snake_case, clippy::too_many_arguments)]
fn saturation_luminance(A: f64, t: f64, S: f64, F: f64, i: f64, H_f: f64, T: f64, f_v: f64, theta: f64) -> f64 {
    exposure::saturation_luminance(A, t, S, F, i, H_f, lens(T, f_v, theta))
}

/// Exposure index EI = 10 / H_a of an arithmetic mean focal plane exposure H_a (lx·s).
///
/// Reference: ISO 12232:2019 §4; colour-hdri exposure_index_values.
#[pyfunction]
#[allow(non_snake_case)]
fn exposure_index_values(H_a: f64) -> f64 {
    exposure::exposure_index(H_a)
}

/// Exposure value at ISO 100: EV100 = log2(N² / t) − log2(S / 100).
///
/// Reference: Lagarde, S. & de Rousiers, C. (2014). Moving Frostbite to Physically Based
/// Rendering 3.0, §4.3; colour-hdri exposure_value_100.
#[pyfunction]
#[allow(non_snake_case)]
fn exposure_value_100(N: f64, t: f64, S: f64) -> f64 {
    exposure::exposure_value_100(N, t, S)
}

/// Photometric exposure scale 1 / (78 / (100 q) · 2^EV100), q from T, f_v, θ: multiplying
/// absolute luminance by it maps an ISO 100 exposure's saturation luminance to 1.0.
///
/// Reference: Lagarde, S. & de Rousiers, C. (2014). Moving Frostbite to Physically Based
/// Rendering 3.0, §4.3; colour-hdri photometric_exposure_scale_factor_Lagarde2014.
#[pyfunction]
#[pyo3(name = "photometric_exposure_scale_factor_Lagarde2014", signature = (EV100, T = 0.9, f_v = 0.98, theta = 10.0))]
#[allow(non_snake_case)]
fn photometric_exposure_scale_factor_lagarde2014(EV100: f64, T: f64, f_v: f64, theta: f64) -> f64 {
    exposure::lagarde2014_exposure_scale(EV100, lens(T, f_v, theta))
}

/// Average scene luminance a reflected-light meter exposes for: L = N² k / (t S), cd/m².
///
/// Reference: ISO 2720:1974 (k = 12.5); colour-hdri average_luminance.
#[pyfunction]
#[pyo3(signature = (N, t, S, k = 12.5))]
#[allow(non_snake_case)]
fn average_luminance(N: f64, t: f64, S: f64, k: f64) -> f64 {
    exposure::average_luminance(N, t, S, k)
}

/// Average illuminance an incident-light meter exposes for: E = N² c / (t S), lx.
///
/// Reference: ISO 2720:1974 (c = 250); colour-hdri average_illuminance.
#[pyfunction]
#[pyo3(signature = (N, t, S, c = 250.0))]
#[allow(non_snake_case)]
fn average_illuminance(N: f64, t: f64, S: f64, c: f64) -> f64 {
    exposure::average_illuminance(N, t, S, c)
}

/// Exposure value of a luminance: EV = log2(L S / k).
///
/// Reference: ISO 2720:1974 (k = 12.5); colour-hdri luminance_to_exposure_value.
#[pyfunction]
#[pyo3(signature = (L, S, k = 12.5))]
#[allow(non_snake_case)]
fn luminance_to_exposure_value(L: f64, S: f64, k: f64) -> f64 {
    exposure::luminance_to_exposure_value(L, S, k)
}

/// Exposure value of an illuminance: EV = log2(E S / c).
///
/// Reference: ISO 2720:1974 (c = 250); colour-hdri illuminance_to_exposure_value.
#[pyfunction]
#[pyo3(signature = (E, S, c = 250.0))]
#[allow(non_snake_case)]
fn illuminance_to_exposure_value(E: f64, S: f64, c: f64) -> f64 {
    exposure::illuminance_to_exposure_value(E, S, c)
}

/// Luminance of an exposure value: L = k 2^EV / S (inverse of luminance_to_exposure_value).
///
/// Reference: ISO 2720:1974 (k = 12.5).
#[pyfunction]
#[pyo3(signature = (EV, S, k = 12.5))]
#[allow(non_snake_case)]
fn exposure_value_to_luminance(EV: f64, S: f64, k: f64) -> f64 {
    exposure::exposure_value_to_luminance(EV, S, k)
}

/// Illuminance of an exposure value: E = c 2^EV / S (inverse of illuminance_to_exposure_value).
///
/// Reference: ISO 2720:1974 (c = 250).
#[pyfunction]
#[pyo3(signature = (EV, S, c = 250.0))]
#[allow(non_snake_case)]
fn exposure_value_to_illuminance(EV: f64, S: f64, c: f64) -> f64 {
    exposure::exposure_value_to_illuminance(EV, S, c)
}

/// Image distance of a thin lens of focal length F focused at distance u (metres):
/// i = 1 / (1/F − 1/u). A ValueError unless u > F > 0.
///
/// Reference: the thin-lens equation (ISO 12232:2019 §4 uses i in eq. 1).
#[pyfunction]
#[allow(non_snake_case)]
fn image_distance(F: f64, u: f64) -> PyResult<f64> {
    exposure::image_distance(F, u).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Every renderer convention's exposure multiplier at EV100 (pixel = L × multiplier), for a
/// lens of factor q and (F/i)² = f_over_i_sq, as `luxcheck expose` lists them: a list of dicts
/// with keys name, formula, multiplier. Defaults (None): q = q_factor() and the (F/i)² of a
/// 50 mm lens focused at 5 m.
///
/// Reference: ISO 12232:2019 §6.2 (saturation-based speed); Lagarde & de Rousiers (2014) §4.3;
/// ISO 2720:1974 (average luminance).
#[pyfunction]
#[pyo3(signature = (EV100, q = None, f_over_i_sq = None), text_signature = "(EV100, q=None, f_over_i_sq=None)")]
#[allow(non_snake_case)]
fn exposure_multipliers<'py>(
    py: Python<'py>,
    EV100: f64,
    q: Option<f64>,
    f_over_i_sq: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let q = q.unwrap_or_else(|| LensParameters::default().q());
    let f_over_i_sq = f_over_i_sq.unwrap_or((0.05 / DEFAULT_IMAGE_DISTANCE).powi(2));
    to_python(py, &luxcheck::explain::conventions::exposure_multipliers(EV100, q, f_over_i_sq))
}

// ---------------------------------------------------------------------------------------
// luxcheck.image: HDR image I/O
// ---------------------------------------------------------------------------------------

fn read(path: PathBuf) -> Result<Image, Failure> {
    image_io::read_image(&path).map_err(Failure::from_error)
}

/// Reads an HDR image by its content (OpenEXR, Radiance .hdr; TIFF/PNG/JPEG as stored values
/// in [0, 1]) as a float32 array of shape (height, width, 3), row 0 at the top. A
/// single-channel file is expanded to R = G = B. Non-finite pixels are a ValueError naming the
/// first one; a missing file is FileNotFoundError.
///
/// Library: luxcheck::image::read_image (OpenEXR via the exr crate, Radiance RGBE via image).
#[pyfunction]
fn read_hdri<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let image = detached(py, move || read(path))?;
    Ok(image.pixels.into_pyarray(py))
}

/// Reads an image as read_hdri does and returns (pixels, info): info has the colourspace
/// (from the file's luxcheck:colourspace or chromaticities attribute, else sRGB) and the
/// file's string attributes.
///
/// Library: luxcheck::image::read_image.
#[pyfunction]
fn read_image<'py>(py: Python<'py>, path: PathBuf) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyDict>)> {
    let image = detached(py, move || read(path))?;
    let info = PyDict::new(py);
    info.set_item("colourspace", image.colourspace.name())?;
    info.set_item("attributes", image.attributes)?;
    Ok((image.pixels.into_pyarray(py), info))
}

/// Writes image (any (height, width, 3) float32/float64 array; float64 is rounded to float32)
/// as an OpenEXR file: RGB scanlines, `compression` (OpenEXR's name: "none", "rle", "zips",
/// "zip" (the default), "piz"; lossy ones are a ValueError), written atomically, the colourspace
/// recorded as the luxcheck:colourspace and chromaticities attributes, `attributes` (str → str)
/// as string attributes. half=True stores 16-bit half floats and fails (writing nothing) when a
/// value exceeds ±65504. Non-finite pixels are a ValueError.
///
/// Library: luxcheck::image::write_exr_compressed (exr crate; libdeflate for ZIP/ZIPS).
#[pyfunction]
#[pyo3(signature = (path, image, colourspace = None, half = false, attributes = None, compression = "zip"), text_signature = "(path, image, colourspace='sRGB', half=False, attributes=None, compression='zip')")]
fn write_exr(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    colourspace: Option<&Bound<'_, PyAny>>,
    half: bool,
    attributes: Option<std::collections::BTreeMap<String, String>>,
    compression: &str,
) -> PyResult<()> {
    let compression: ExrCompression =
        compression.parse().map_err(|m: String| PyValueError::new_err(format!("compression: {m}")))?;
    let pixels = Pixels::borrow(image, "image")?;
    let colourspace = colourspace_arg(colourspace)?;
    let sample = if half { ExrSample::Half } else { ExrSample::Float };
    let owned: Array3<f32> = match &pixels {
        Pixels::F32(a) => a.as_array().to_owned(),
        Pixels::F64(a) => a.as_array().mapv(|v| v as f32),
    };
    detached(py, move || {
        let mut img = Image::new(owned, colourspace);
        img.attributes = attributes.unwrap_or_default();
        image_io::write_exr_compressed(&path, &img, sample, compression).map_err(Failure::from_error)
    })
}

// ---------------------------------------------------------------------------------------
// luxcheck.raw
// ---------------------------------------------------------------------------------------

/// Exposure metadata and sensor layout of a raw frame (CR2, CR3, NEF, ARW, DNG, RAF, RW2, ORF, …)
/// or a JPEG/PNG/TIFF: the dict `luxcheck inspect --json FILE` prints (f_number,
/// exposure_time, iso, focal_length_mm, width, height, black_level, white_level, cfa_pattern,
/// warnings, the exact rationals, and the full `metadata`).
///
/// Reference: Exif 2.32 (tags 0x829A, 0x829D, 0x8827, 0x8830–0x8835, 0x920A); rawler's decoders.
/// Library: luxcheck::raw::inspect::inspect_report.
#[pyfunction]
fn inspect<'py>(py: Python<'py>, raw_path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let report = detached(py, move || raw::inspect::inspect_report(&raw_path).map_err(Failure::from_error))?;
    to_python(py, &report)
}

/// Develops a raw frame to linear RGB: per-site (v − black)/(white − black) (1.0 = white
/// level), active-area crop, demosaic ("superpixel": half size, exact; "bilinear": full size),
/// the file's white balance unless white_balance=False, camera RGB → XYZ → the colourspace.
///
/// Returns (pixels, info): pixels float32 (height, width, 3); info has "saturated" (a bool
/// array (height, width): any CFA site at or above the white level), "metadata" (the frame's
/// metadata as inspect's "metadata"), "white_level" (the level used, its source and the clipping
/// plateaus found), "attributes" (the EXR attributes `luxcheck develop` writes), "colourspace"
/// and "warnings". white_level: None (the file's), a raw code, or "auto".
///
/// Reference: Adobe DNG Specification 1.4 §6 (linearisation); luxcheck::raw::develop.
#[pyfunction]
#[pyo3(signature = (raw_path, demosaic = "superpixel", colourspace = None, white_balance = true, white_level = None), text_signature = "(raw_path, demosaic='superpixel', colourspace='sRGB', white_balance=True, white_level=None)")]
fn develop<'py>(
    py: Python<'py>,
    raw_path: PathBuf,
    demosaic: &str,
    colourspace: Option<&Bound<'py, PyAny>>,
    white_balance: bool,
    white_level: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyDict>)> {
    let demosaic: Demosaic = demosaic.parse().map_err(|e: String| bad_argument("demosaic", e))?;
    let colourspace = colourspace_arg(colourspace)?;
    let white_level = match white_level {
        None => WhiteLevelChoice::File,
        Some(v) => {
            let text = match v.extract::<u64>() {
                Ok(n) => n.to_string(),
                Err(_) => v.str()?.to_string(),
            };
            WhiteLevelChoice::parse(&text).map_err(|e| bad_argument("white_level", e))?
        }
    };
    let opts = DevelopOptions { demosaic, colourspace, apply_white_balance: white_balance, white_level };
    let frame = detached(py, move || raw::develop(&raw_path, &opts).map_err(Failure::from_error))?;
    let info = PyDict::new(py);
    info.set_item("saturated", frame.saturated.into_pyarray(py))?;
    info.set_item("metadata", to_python(py, &frame.metadata)?)?;
    info.set_item("white_level", to_python(py, &frame.white_level)?)?;
    info.set_item("attributes", to_python(py, &frame.image.attributes)?)?;
    info.set_item("colourspace", frame.image.colourspace.name())?;
    info.set_item("warnings", frame.warnings)?;
    Ok((frame.image.pixels.into_pyarray(py), info))
}

// ---------------------------------------------------------------------------------------
// luxcheck.harness: checking capture manifests (luxcheck::run) and the regression gate
// ---------------------------------------------------------------------------------------

/// Default seed of `luxcheck run` (`--seed`), written out for the text signature.
const DEFAULT_SEED: u64 = 0x1c5_c4ec;

/// The manifests to check: one path, a list of paths, or None for the bundled dataset.
fn paths_arg(paths: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<PathBuf>> {
    let Some(obj) = paths else {
        return luxcheck::run::default_dataset().map(|p| vec![p]).map_err(|e| Failure::from_anyhow(e).into_pyerr());
    };
    if let Ok(p) = obj.extract::<PathBuf>() {
        return Ok(vec![p]);
    }
    let list: Vec<PathBuf> = obj
        .extract()
        .map_err(|_| bad_argument("paths", "expected a manifest or folder (str or os.PathLike), a list of them, or None for the bundled dataset"))?;
    if list.is_empty() {
        return Err(bad_argument("paths", "an empty list: expected at least one manifest or folder"));
    }
    Ok(list)
}

/// Calibration methods: a name, comma-separated names or a list of names; None is the CLI's
/// default (exact, lagarde2016).
fn methods_arg(methods: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<IlluminanceMethod>> {
    let Some(obj) = methods else {
        return Ok(RunParameters::default().methods);
    };
    let names: Vec<String> = match obj.extract::<String>() {
        Ok(s) => s.split(',').map(|x| x.trim().to_string()).collect(),
        Err(_) => obj.extract().map_err(|_| bad_argument("methods", "expected a method name or a list of names (exact, lagarde2016, pixel_centre)"))?,
    };
    if names.is_empty() {
        return Err(bad_argument("methods", "an empty list: expected at least one of exact, lagarde2016, pixel_centre"));
    }
    names.iter().map(|n| n.parse().map_err(|e: String| bad_argument("methods", e))).collect()
}

/// The process's SIGINT and SIGTERM dispositions, put back when dropped.
///
/// `luxcheck::run::run` installs signal-hook handlers for both signals (the CLI's "first signal
/// finishes the captures in flight") and never removes them. In a Python process that would
/// outlive the call: SIGTERM would no longer end the interpreter. The handler stays in force
/// during the first `check()` (Ctrl-C then stops scheduling captures, and Python's own SIGINT
/// handler, which signal-hook chains to, raises KeyboardInterrupt after the call); afterwards
/// Python's dispositions are back.
struct SignalDispositions(Vec<(libc::c_int, libc::sigaction)>);

impl SignalDispositions {
    fn save() -> Self {
        let saved = [libc::SIGINT, libc::SIGTERM]
            .into_iter()
            .filter_map(|sig| {
                // SAFETY: sigaction with a null new action only reads the current one into `old`.
                let mut old: libc::sigaction = unsafe { std::mem::zeroed() };
                (unsafe { libc::sigaction(sig, std::ptr::null(), &mut old) } == 0).then_some((sig, old))
            })
            .collect();
        Self(saved)
    }
}

impl Drop for SignalDispositions {
    fn drop(&mut self) {
        for (sig, old) in &self.0 {
            // SAFETY: restores a disposition read by `save` (a valid sigaction).
            unsafe { libc::sigaction(*sig, old, std::ptr::null_mut()) };
        }
    }
}

/// A cell of results.csv as a Python value: float (finite), int, str, or None (empty cell).
fn cell_to_python<'py>(py: Python<'py>, cell: Cell) -> PyResult<Bound<'py, PyAny>> {
    match cell {
        Cell::Float(v) => v.filter(|x| x.is_finite()).into_bound_py_any(py),
        Cell::Count(v) => v.into_bound_py_any(py),
        Cell::Text(v) => v.into_bound_py_any(py),
    }
}

/// The results of checking capture manifests (what `luxcheck run` writes to a report folder):
/// `rows` (one dict per capture × frame × method, keyed by results.csv's columns, values typed:
/// float, int, str, or None for an empty cell), `summary` (the summary.json object),
/// `to_pandas()`, `write_report(dir)`, `status` and `output`.
#[pyclass(module = "luxcheck", frozen)]
struct Results {
    summary: RunSummary,
    output: Option<PathBuf>,
}

#[pymethods]
impl Results {
    /// One dict per result row, keyed by results.csv's columns in order (`columns`); each
    /// value is the cell the CSV writes, typed: float, int, str, or None for an empty cell.
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.summary
            .rows
            .iter()
            .map(|row| {
                let d = PyDict::new(py);
                for column in COLUMNS {
                    d.set_item(column.name, cell_to_python(py, column.cell(row))?)?;
                }
                Ok(d)
            })
            .collect()
    }

    /// results.csv's column names, in order (luxcheck::results::columns::COLUMNS).
    #[getter]
    fn columns(&self) -> Vec<&'static str> {
        luxcheck::results::columns::header()
    }

    /// The run summary: the object summary.json holds (tool, started, seconds, inputs,
    /// parameters, counts, rows with their flags' evidence, explanations and timings, and the
    /// rows' checksum `rows_crc32c`).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut value = serde_json::to_value(&self.summary).map_err(|e| LuxcheckError::new_err(format!("cannot serialise: {e}")))?;
        luxcheck::util::insert_rows_checksum(&mut value);
        to_python(py, &value)
    }

    /// How the run came out, worst first: "error" (a capture could not be checked), "failed"
    /// (a row's tier is worse than required), "inconclusive", or "passed".
    #[getter]
    fn status(&self) -> &'static str {
        match luxcheck::run::status(&self.summary) {
            Status::Error => "error",
            Status::Failed => "failed",
            Status::Inconclusive => "inconclusive",
            Status::Passed => "passed",
        }
    }

    /// The run folder given as check(output=…), or None (the run went to a temporary folder,
    /// removed afterwards).
    #[getter]
    fn output(&self) -> Option<PathBuf> {
        self.output.clone()
    }

    /// The rows as a pandas.DataFrame with results.csv's columns (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py
            .import("pandas")
            .map_err(|e| PyImportError::new_err(format!("Results.to_pandas needs pandas (pip install pandas): {e}")))?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("columns", self.columns())?;
        pandas.call_method("DataFrame", (self.rows(py)?,), Some(&kwargs))
    }

    /// Writes the report folder `luxcheck run` writes (results.csv, summary.json, summary.md,
    /// junit.xml, run-level plots, report.html) into dir, created if missing; the files are
    /// staged and renamed into place, so an error leaves dir as it was.
    fn write_report(&self, py: Python<'_>, dir: PathBuf) -> PyResult<()> {
        let summary = &self.summary;
        detached(py, move || {
            std::fs::create_dir_all(&dir)
                .map_err(|e| Failure::from_anyhow(anyhow::Error::new(e).context(format!("cannot create output folder {}", dir.display()))))?;
            luxcheck::report::write_run_outputs(&dir, summary).map_err(Failure::from_error)
        })
    }

    fn __len__(&self) -> usize {
        self.summary.rows.len()
    }

    fn __repr__(&self) -> String {
        format!("<luxcheck.Results: {} rows, {} captures, {}>", self.summary.counts.rows, self.summary.counts.captures, self.status())
    }
}

/// Checks capture manifests as `luxcheck run` does (calibrate each HDRI to its lux reading,
/// image it through the ISO 12232 camera model with each raw frame's settings, compare with the
/// frame, explain the disagreement) and returns the Results.
///
/// paths: a manifest (*.toml), a folder of them, a list of those, or None for the bundled
/// dataset (datasets/ in the current folder or the source checkout). methods: a name or a list
/// (default exact and lagarde2016). require_tier: the worst tier that passes (A ≤ 5 %, B ≤ 10 %,
/// C ≤ 25 %). seed, bootstrap, mc_samples, explain: as `luxcheck run`'s --seed, --bootstrap,
/// --mc-samples, --no-explain. output: the run folder (journal, report); None runs in a
/// temporary folder removed afterwards. plots: per-frame plots (needs output). errors="raise":
/// a capture that could not be checked (a broken manifest, a missing or unreadable file) is a
/// ValueError listing every such capture, with the Results as its `results` attribute;
/// errors="rows" returns them as rows with verdict "error", as the CLI reports them. A path
/// that does not exist is FileNotFoundError; a folder without manifests, or an output folder
/// holding another run's journal, is ValueError.
///
/// Reference: Lagarde et al. (2016) calibration; ISO 12232:2019 §6.2 exposure. Library:
/// luxcheck::run::run.
#[pyfunction]
#[pyo3(signature = (paths = None, require_tier = "B", methods = None, explain = true, seed = DEFAULT_SEED, bootstrap = 1000, mc_samples = DEFAULT_MC_SAMPLES, output = None, plots = false, errors = "raise"), text_signature = "(paths=None, require_tier='B', methods=None, explain=True, seed=29738220, bootstrap=1000, mc_samples=1000, output=None, plots=False, errors='raise')")]
#[allow(clippy::too_many_arguments)]
fn check(
    py: Python<'_>,
    paths: Option<&Bound<'_, PyAny>>,
    require_tier: &str,
    methods: Option<&Bound<'_, PyAny>>,
    explain: bool,
    seed: u64,
    bootstrap: usize,
    mc_samples: usize,
    output: Option<PathBuf>,
    plots: bool,
    errors: &str,
) -> PyResult<Results> {
    let require_tier = Tier::from_name(require_tier)
        .ok_or_else(|| bad_argument("require_tier", format!("`{require_tier}` is not a tier: expected A, B or C")))?;
    let raise = match errors {
        "raise" => true,
        "rows" => false,
        other => return Err(bad_argument("errors", format!("`{other}`: expected \"raise\" or \"rows\""))),
    };
    if plots && output.is_none() {
        return Err(bad_argument("plots", "per-frame plots need output= (a folder to keep them in)"));
    }
    let inputs = paths_arg(paths)?;
    let parameters = RunParameters {
        methods: methods_arg(methods)?,
        require_tier,
        compare: CompareOptions { bootstrap_samples: bootstrap, seed, ..Default::default() },
        explain,
        mc_samples,
        plots,
        lensfun_db: None,
    };
    let out = output.clone();
    let summary = detached(py, move || {
        let temp = match &out {
            Some(_) => None,
            None => Some(tempfile::Builder::new().prefix("luxcheck-check-").tempdir().map_err(Failure::from_error)?),
        };
        let folder = out.or_else(|| temp.as_ref().map(|t| t.path().to_path_buf())).unwrap_or_default();
        let request = RunRequest { inputs, output: folder, parameters, shard: None, resume: false, junit: None, quiet: true, max_memory: None };
        let _signals = SignalDispositions::save();
        // luxcheck::run's own errors are messages about what it was given (no manifests in a
        // folder, an output folder holding another run's journal): bad input, ValueError.
        luxcheck::run::run(&request).map(|outcome| outcome.summary).map_err(|e| Failure::from_anyhow_or(e, Kind::BadInput))
    })?;
    let failed: Vec<String> = summary
        .rows
        .iter()
        .filter(|r| r.verdict == VERDICT_ERROR)
        .map(|r| format!("{} ({}): {}", r.capture_id, r.manifest, r.error.as_deref().unwrap_or("error")))
        .collect();
    let results = Results { summary, output };
    if raise && !failed.is_empty() {
        let err = PyValueError::new_err(format!("{} of {} rows could not be checked:\n  {}", failed.len(), results.summary.rows.len(), failed.join("\n  ")));
        err.value(py).setattr("results", Py::new(py, results)?)?;
        return Err(err);
    }
    Ok(results)
}

/// A run to compare, taken while the GIL is held: a Results' summary (cloned) or the path of
/// a run folder or summary.json (read later, with the GIL released).
enum RunArg {
    Summary(RunSummary),
    Path(PathBuf),
}

impl RunArg {
    fn from_python(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Self> {
        if let Ok(r) = obj.cast::<Results>() {
            return Ok(RunArg::Summary(r.get().summary.clone()));
        }
        obj.extract()
            .map(RunArg::Path)
            .map_err(|_| bad_argument(name, "expected a luxcheck.Results, a run folder or a summary.json path"))
    }

    fn load(self) -> Result<RunSummary, Failure> {
        match self {
            RunArg::Summary(s) => Ok(s),
            RunArg::Path(p) => RunSummary::read(&p).map_err(Failure::from_error),
        }
    }
}

/// The regression gate of `luxcheck compare BASELINE CURRENT`: the result rows of two runs
/// matched by capture, frame and method, every results.csv column compared by its rule
/// (relative ≤ tolerance for ratios, scales and illuminances; absolute ≤ abs_tolerance for log2
/// statistics and fractions; exact for inputs; any difference for text). Returns the changes, a
/// list of dicts with keys row, metric, baseline, current, why (empty: no change). baseline and
/// current: a Results, a run folder or a summary.json.
///
/// Library: luxcheck::report::regression::compare_runs.
#[pyfunction]
#[pyo3(signature = (baseline, current, tolerance = 0.002, abs_tolerance = 0.005))]
fn compare<'py>(
    py: Python<'py>,
    baseline: &Bound<'py, PyAny>,
    current: &Bound<'py, PyAny>,
    tolerance: f64,
    abs_tolerance: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let tol = Tolerances { relative: tolerance, absolute: abs_tolerance };
    tol.validate().map_err(|e| PyValueError::new_err(e.replace("--abs-tolerance", "abs_tolerance").replace("--tolerance", "tolerance")))?;
    let (base, cur) = (RunArg::from_python(baseline, "baseline")?, RunArg::from_python(current, "current")?);
    // Reading, comparing and freeing both summaries all happen with the GIL released.
    let changes = detached(py, move || Ok(compare_runs(&base.load()?, &cur.load()?, tol).changes))?;
    to_python(py, &changes)
}

/// Panics inside the machinery every binding calls through, so that the tests can show a
/// Rust panic is raised as LuxcheckError (and the interpreter goes on). Not public API.
#[pyfunction]
fn _test_panic(py: Python<'_>, message: String) -> PyResult<()> {
    detached(py, move || -> Result<(), Failure> { panic!("{message}") })
}

// ---------------------------------------------------------------------------------------
// The module
// ---------------------------------------------------------------------------------------

/// The native module of luxcheck; import `luxcheck` (and its submodules) instead.
#[pymodule]
fn _luxcheck(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("LuxcheckError", m.py().get_type::<LuxcheckError>())?;
    m.add("METHODS", IlluminanceMethod::ALL.map(|x| x.name()).to_vec())?;
    m.add("COLOURSPACES", Colourspace::ALL.map(|c| c.name()).to_vec())?;
    m.add_function(wrap_pyfunction!(upper_hemisphere_illuminance, m)?)?;
    m.add_function(wrap_pyfunction!(upper_hemisphere_illuminance_lagarde2016, m)?)?;
    m.add_function(wrap_pyfunction!(absolute_luminance_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(absolute_luminance_calibration_lagarde2016, m)?)?;
    m.add_function(wrap_pyfunction!(luminance_weights, m)?)?;
    m.add_function(wrap_pyfunction!(q_factor, m)?)?;
    m.add_function(wrap_pyfunction!(focal_plane_exposure, m)?)?;
    m.add_function(wrap_pyfunction!(arithmetic_mean_focal_plane_exposure, m)?)?;
    m.add_function(wrap_pyfunction!(saturation_based_speed_focal_plane_exposure, m)?)?;
    m.add_function(wrap_pyfunction!(saturation_luminance, m)?)?;
    m.add_function(wrap_pyfunction!(exposure_index_values, m)?)?;
    m.add_function(wrap_pyfunction!(exposure_value_100, m)?)?;
    m.add_function(wrap_pyfunction!(photometric_exposure_scale_factor_lagarde2014, m)?)?;
    m.add_function(wrap_pyfunction!(average_luminance, m)?)?;
    m.add_function(wrap_pyfunction!(average_illuminance, m)?)?;
    m.add_function(wrap_pyfunction!(luminance_to_exposure_value, m)?)?;
    m.add_function(wrap_pyfunction!(illuminance_to_exposure_value, m)?)?;
    m.add_function(wrap_pyfunction!(exposure_value_to_luminance, m)?)?;
    m.add_function(wrap_pyfunction!(exposure_value_to_illuminance, m)?)?;
    m.add_function(wrap_pyfunction!(image_distance, m)?)?;
    m.add_function(wrap_pyfunction!(exposure_multipliers, m)?)?;
    m.add_function(wrap_pyfunction!(read_hdri, m)?)?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(develop, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_class::<Results>()?;
    m.add_function(wrap_pyfunction!(_test_panic, m)?)?;
    Ok(())
}
