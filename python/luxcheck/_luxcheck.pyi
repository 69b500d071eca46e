"""Type stub of luxcheck's native module (PyO3). The docstrings are the functions' runtime
__doc__ (python/tests/test_api.py holds them equal); they cite the references the Rust
library's doc comments cite."""

from os import PathLike as _PathLike
from pathlib import Path
from typing import Any, Literal, Mapping, Optional, Protocol, Sequence, TypedDict, TypeVar, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, _PathLike[str]]
FloatImage = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
_A = TypeVar("_A", npt.NDArray[np.float32], npt.NDArray[np.float64])
Method = Literal["exact", "lagarde2016", "pixel_centre"]

class _NamedColourspace(Protocol):
    """Any object with a ``name`` naming a known colourspace, e.g. ``colour.RGB_Colourspace``."""

    name: str

Colourspace = Union[str, _NamedColourspace]

class ExposureMultiplier(TypedDict):
    name: str
    formula: str
    multiplier: float

class Change(TypedDict):
    row: str
    metric: str
    baseline: str
    current: str
    why: str

__version__: str
METHODS: list[str]
COLOURSPACES: list[str]

class LuxcheckError(Exception):
    """An error of luxcheck that is neither a missing file (FileNotFoundError) nor bad input (ValueError): an I/O failure while writing, a decoder crash, or an internal error (a bug; a Rust panic is caught and raised as this, never an abort)."""

class Results:
    """The results of checking capture manifests (what `luxcheck run` writes to a report folder):
    `rows` (one dict per capture × frame × method, keyed by results.csv's columns, values typed:
    float, int, str, or None for an empty cell), `summary` (the summary.json object),
    `to_pandas()`, `write_report(dir)`, `status` and `output`.
    """

    @property
    def rows(self) -> list[dict[str, Union[float, int, str, None]]]:
        """One dict per result row, keyed by results.csv's columns in order (`columns`); each
        value is the cell the CSV writes, typed: float, int, str, or None for an empty cell.
        """

    @property
    def columns(self) -> list[str]:
        """results.csv's column names, in order (luxcheck::results::columns::COLUMNS)."""

    @property
    def summary(self) -> dict[str, Any]:
        """The run summary: the object summary.json holds (tool, started, seconds, inputs,
        parameters, counts, rows with their flags' evidence, explanations and timings, and the
        rows' checksum `rows_crc32c`).
        """

    @property
    def status(self) -> Literal["error", "failed", "inconclusive", "passed"]:
        """How the run came out, worst first: "error" (a capture could not be checked), "failed"
        (a row's tier is worse than required), "inconclusive", or "passed".
        """

    @property
    def output(self) -> Optional[Path]:
        """The run folder given as check(output=…), or None (the run went to a temporary folder,
        removed afterwards).
        """

    def to_pandas(self) -> Any:
        """The rows as a pandas.DataFrame with results.csv's columns (needs pandas)."""

    def write_report(self, dir: PathLike) -> None:
        """Writes the report folder `luxcheck run` writes (results.csv, summary.json, summary.md,
        junit.xml, run-level plots, report.html) into dir, created if missing; the files are
        staged and renamed into place, so an error leaves dir as it was.
        """

    def __len__(self) -> int: ...

def upper_hemisphere_illuminance(image: FloatImage, method: Method = "exact", colourspace: Colourspace = "sRGB") -> float:
    """Upper-hemisphere illuminance E_v of an equirectangular panorama (lx when the pixels are
    cd/m²): E_v = ∫ L(θ, φ) cos θ dω over the upper hemisphere, θ from the zenith, L from linear
    RGB with the colourspace's luminance weights (SMPTE RP 177-1993).

    Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
    Panoramic HDRI. SIGGRAPH 2016 course notes. method="lagarde2016" is colour-hdri 0.2.6's
    upper_hemisphere_illuminance_Lagarde2016 to rounding (row edges, biased low ~1/height);
    "exact" integrates each row band exactly (needs width = 2 × height); "pixel_centre" is the
    midpoint rule (needs width = 2 × height). Library: luxcheck::photometry::hemisphere.
    """

def upper_hemisphere_illuminance_Lagarde2016(RGB: FloatImage, colourspace: Colourspace = "sRGB") -> float:
    """colour-hdri's upper_hemisphere_illuminance_Lagarde2016(RGB, colourspace): the same as
    upper_hemisphere_illuminance(RGB, "lagarde2016", colourspace), under colour-hdri's name and
    argument order.

    Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
    Panoramic HDRI. SIGGRAPH 2016 course notes.
    """

def absolute_luminance_calibration(image: _A, measured_illuminance: float, method: Method = "exact", colourspace: Colourspace = "sRGB") -> _A:
    """Absolute luminance calibration (Lagarde 2016): RGB_abs = RGB · E_measured / E_v(RGB), so that
    the returned panorama's upper-hemisphere illuminance equals measured_illuminance (lx).

    Returns a new array of the input's dtype: float32 products are formed in f64 and rounded
    once to f32 (relative error ≤ 2⁻²⁴ per pixel), float64 ones stay f64. A black image (E_v ≤ 0)
    or a non-positive measured_illuminance is a ValueError, not inf/NaN.

    Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
    Panoramic HDRI. SIGGRAPH 2016 course notes; colour-hdri 0.2.6
    absolute_luminance_calibration_Lagarde2016 (method="lagarde2016").
    """

def absolute_luminance_calibration_Lagarde2016(RGB: _A, measured_illuminance: float, colourspace: Colourspace = "sRGB") -> _A:
    """colour-hdri's absolute_luminance_calibration_Lagarde2016(RGB, measured_illuminance,
    colourspace): absolute_luminance_calibration with method="lagarde2016", under colour-hdri's
    name and argument order.

    Reference: Lagarde, S., Lachambre, S. & Jover, C. (2016). An Artist-Friendly Workflow for
    Panoramic HDRI. SIGGRAPH 2016 course notes.
    """

def luminance_weights(colourspace: Colourspace = "sRGB") -> list[float]:
    """Luminance weights (Y of R, G, B) of a linear RGB colourspace: the middle row of its
    normalised primary matrix.

    Reference: SMPTE RP 177-1993, Derivation of Basic Television Color Equations; primaries and
    whitepoints as colour-science 0.4.7 spells them.
    """

def q_factor(T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float:
    """Lens factor q = π T f_v cos⁴θ / 4 (θ in degrees): transmission and vignetting attenuation.

    Reference: ISO 12232:2019 §4, eq. 2; colour-hdri q_factor.
    """

def focal_plane_exposure(L: float, A: float, t: float, F: float, i: float, H_f: float, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float:
    """Focal plane exposure H = q L t F² / (A² i²) + H_f in lx·s, for scene luminance L (cd/m²),
    f-number A, exposure time t (s), focal length F and image distance i (m), flare H_f (lx·s).

    Reference: ISO 12232:2019 §4, eq. 1; colour-hdri focal_plane_exposure.
    """

def arithmetic_mean_focal_plane_exposure(L_a: float, A: float, t: float) -> float:
    """Arithmetic mean focal plane exposure H_a = q L_a t / A² (lx·s) of a camera focused at
    infinity, without flare, q = q_factor() = 0.6515748… (ISO 12232 rounds it to 0.65).

    Reference: ISO 12232:2019 §4; colour-hdri arithmetic_mean_focal_plane_exposure.
    """

def saturation_based_speed_focal_plane_exposure(L: float, A: float, t: float, S: float, F: float = 0.05, i: float = 0.050505050505050504, H_f: float = 0, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float:
    """Saturation-based-speed focal plane exposure H_SBS = H · S / 78 (1.0 = saturation), flare
    added to H before scaling. Defaults: a 50 mm lens focused at 5 m, no flare.

    Reference: ISO 12232:2019 §6.2 (S_sat = 78 / H_sat); colour-hdri
    saturation_based_speed_focal_plane_exposure.
    """

def saturation_luminance(A: float, t: float, S: float, F: float = 0.05, i: float = 0.050505050505050504, H_f: float = 0, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float:
    """Luminance (cd/m²) whose saturation-based-speed exposure is exactly 1 (the sensor clips):
    L_sat = (78 / S − H_f) A² i² / (q t F²).

    Reference: ISO 12232:2019 §6.2 solved for L (no colour-hdri counterpart).
    """

def exposure_index_values(H_a: float) -> float:
    """Exposure index EI = 10 / H_a of an arithmetic mean focal plane exposure H_a (lx·s).

    Reference: ISO 12232:2019 §4; colour-hdri exposure_index_values.
    """

def exposure_value_100(N: float, t: float, S: float) -> float:
    """Exposure value at ISO 100: EV100 = log2(N² / t) − log2(S / 100).

    Reference: Lagarde, S. & de Rousiers, C. (2014). Moving Frostbite to Physically Based
    Rendering 3.0, §4.3; colour-hdri exposure_value_100.
    """

def photometric_exposure_scale_factor_Lagarde2014(EV100: float, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float:
    """Photometric exposure scale 1 / (78 / (100 q) · 2^EV100), q from T, f_v, θ: multiplying
    absolute luminance by it maps an ISO 100 exposure's saturation luminance to 1.0.

    Reference: Lagarde, S. & de Rousiers, C. (2014). Moving Frostbite to Physically Based
    Rendering 3.0, §4.3; colour-hdri photometric_exposure_scale_factor_Lagarde2014.
    """

def average_luminance(N: float, t: float, S: float, k: float = 12.5) -> float:
    """Average scene luminance a reflected-light meter exposes for: L = N² k / (t S), cd/m².

    Reference: ISO 2720:1974 (k = 12.5); colour-hdri average_luminance.
    """

def average_illuminance(N: float, t: float, S: float, c: float = 250) -> float:
    """Average illuminance an incident-light meter exposes for: E = N² c / (t S), lx.

    Reference: ISO 2720:1974 (c = 250); colour-hdri average_illuminance.
    """

def luminance_to_exposure_value(L: float, S: float, k: float = 12.5) -> float:
    """Exposure value of a luminance: EV = log2(L S / k).

    Reference: ISO 2720:1974 (k = 12.5); colour-hdri luminance_to_exposure_value.
    """

def illuminance_to_exposure_value(E: float, S: float, c: float = 250) -> float:
    """Exposure value of an illuminance: EV = log2(E S / c).

    Reference: ISO 2720:1974 (c = 250); colour-hdri illuminance_to_exposure_value.
    """

def exposure_value_to_luminance(EV: float, S: float, k: float = 12.5) -> float:
    """Luminance of an exposure value: L = k 2^EV / S (inverse of luminance_to_exposure_value).

    Reference: ISO 2720:1974 (k = 12.5).
    """

def exposure_value_to_illuminance(EV: float, S: float, c: float = 250) -> float:
    """Illuminance of an exposure value: E = c 2^EV / S (inverse of illuminance_to_exposure_value).

    Reference: ISO 2720:1974 (c = 250).
    """

def image_distance(F: float, u: float) -> float:
    """Image distance of a thin lens of focal length F focused at distance u (metres):
    i = 1 / (1/F − 1/u). A ValueError unless u > F > 0.

    Reference: the thin-lens equation (ISO 12232:2019 §4 uses i in eq. 1).
    """

def exposure_multipliers(EV100: float, q: Optional[float] = None, f_over_i_sq: Optional[float] = None) -> list[ExposureMultiplier]:
    """Every renderer convention's exposure multiplier at EV100 (pixel = L × multiplier), for a
    lens of factor q and (F/i)² = f_over_i_sq, as `luxcheck expose` lists them: a list of dicts
    with keys name, formula, multiplier. Defaults (None): q = q_factor() and the (F/i)² of a
    50 mm lens focused at 5 m.

    Reference: ISO 12232:2019 §6.2 (saturation-based speed); Lagarde & de Rousiers (2014) §4.3;
    ISO 2720:1974 (average luminance).
    """

def read_hdri(path: PathLike) -> npt.NDArray[np.float32]:
    """Reads an HDR image by its content (OpenEXR, Radiance .hdr; TIFF/PNG/JPEG as stored values
    in [0, 1]) as a float32 array of shape (height, width, 3), row 0 at the top. A
    single-channel file is expanded to R = G = B. Non-finite pixels are a ValueError naming the
    first one; a missing file is FileNotFoundError.

    Library: luxcheck::image::read_image (OpenEXR via the exr crate, Radiance RGBE via image).
    """

def read_image(path: PathLike) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
    """Reads an image as read_hdri does and returns (pixels, info): info has the colourspace
    (from the file's luxcheck:colourspace or chromaticities attribute, else sRGB) and the
    file's string attributes.

    Library: luxcheck::image::read_image.
    """

def write_exr(path: PathLike, image: FloatImage, colourspace: Colourspace = "sRGB", half: bool = False, attributes: Optional[Mapping[str, str]] = None, compression: Literal["none", "rle", "zips", "zip", "piz"] = "zip") -> None:
    """Writes image (any (height, width, 3) float32/float64 array; float64 is rounded to float32)
    as an OpenEXR file: RGB scanlines, `compression` (OpenEXR's name: "none", "rle", "zips",
    "zip" (the default), "piz"; lossy ones are a ValueError), written atomically, the colourspace
    recorded as the luxcheck:colourspace and chromaticities attributes, `attributes` (str → str)
    as string attributes. half=True stores 16-bit half floats and fails (writing nothing) when a
    value exceeds ±65504. Non-finite pixels are a ValueError.

    Library: luxcheck::image::write_exr_compressed (exr crate; libdeflate for ZIP/ZIPS).
    """

def inspect(raw_path: PathLike) -> dict[str, Any]:
    """Exposure metadata and sensor layout of a raw frame (CR2, CR3, NEF, ARW, DNG, RAF, RW2, ORF, …)
    or a JPEG/PNG/TIFF: the dict `luxcheck inspect --json FILE` prints (f_number,
    exposure_time, iso, focal_length_mm, width, height, black_level, white_level, cfa_pattern,
    warnings, the exact rationals, and the full `metadata`).

    Reference: Exif 2.32 (tags 0x829A, 0x829D, 0x8827, 0x8830–0x8835, 0x920A); rawler's decoders.
    Library: luxcheck::raw::inspect::inspect_report.
    """

def develop(raw_path: PathLike, demosaic: Literal["superpixel", "bilinear"] = "superpixel", colourspace: Colourspace = "sRGB", white_balance: bool = True, white_level: Union[int, Literal["auto"], None] = None) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
    """Develops a raw frame to linear RGB: per-site (v − black)/(white − black) (1.0 = white
    level), active-area crop, demosaic ("superpixel": half size, exact; "bilinear": full size),
    the file's white balance unless white_balance=False, camera RGB → XYZ → the colourspace.

    Returns (pixels, info): pixels float32 (height, width, 3); info has "saturated" (a bool
    array (height, width): any CFA site at or above the white level), "metadata" (the frame's
    metadata as inspect's "metadata"), "white_level" (the level used, its source and the clipping
    plateaus found), "attributes" (the EXR attributes `luxcheck develop` writes), "colourspace"
    and "warnings". white_level: None (the file's), a raw code, or "auto".

    Reference: Adobe DNG Specification 1.4 §6 (linearisation); luxcheck::raw::develop.
    """

def check(paths: Union[PathLike, Sequence[PathLike], None] = None, require_tier: Literal["A", "B", "C"] = "B", methods: Union[Method, Sequence[Method], None] = None, explain: bool = True, seed: int = 29738220, bootstrap: int = 1000, mc_samples: int = 1000, output: Optional[PathLike] = None, plots: bool = False, errors: Literal["raise", "rows"] = "raise") -> Results:
    """Checks capture manifests as `luxcheck run` does (calibrate each HDRI to its lux reading,
    image it through the ISO 12232 camera model with each raw frame's settings, compare with the
    frame, explain the disagreement) and returns the Results.

    paths: a manifest (*.toml), a folder of them, a list of those, or None for the bundled
    dataset (datasets/ in the current folder or the source checkout). methods: a name or a list
    (default exact and lagarde2016). require_tier: the worst tier that passes (A ≤ 5 %, B ≤ 10 %,
    C ≤ 25 %). seed, bootstrap, mc_samples, explain: as `luxcheck run`'s --seed, --bootstrap,
    --mc-samples, --no-explain. output: the run folder (journal, report); None runs in a
    temporary folder removed afterwards. plots: per-frame plots (needs output). errors="raise":
    a capture that could not be checked (a broken manifest, a missing or unreadable file) is a
    ValueError listing every such capture, with the Results as its `results` attribute;
    errors="rows" returns them as rows with verdict "error", as the CLI reports them. A path
    that does not exist is FileNotFoundError; a folder without manifests, or an output folder
    holding another run's journal, is ValueError.

    Reference: Lagarde et al. (2016) calibration; ISO 12232:2019 §6.2 exposure. Library:
    luxcheck::run::run.
    """

def compare(baseline: Union[Results, PathLike], current: Union[Results, PathLike], tolerance: float = 0.002, abs_tolerance: float = 0.005) -> list[Change]:
    """The regression gate of `luxcheck compare BASELINE CURRENT`: the result rows of two runs
    matched by capture, frame and method, every results.csv column compared by its rule
    (relative ≤ tolerance for ratios, scales and illuminances; absolute ≤ abs_tolerance for log2
    statistics and fractions; exact for inputs; any difference for text). Returns the changes, a
    list of dicts with keys row, metric, baseline, current, why (empty: no change). baseline and
    current: a Results, a run folder or a summary.json.

    Library: luxcheck::report::regression::compare_runs.
    """

def _test_panic(message: str) -> None:
    """Panics inside the machinery every binding calls through, so that the tests can show a
    Rust panic is raised as LuxcheckError (and the interpreter goes on). Not public API.
    """
