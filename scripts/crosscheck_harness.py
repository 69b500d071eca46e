#!/usr/bin/env python3
"""An independent end-to-end reference for luxcheck's results (issue 11).

Reproduces every row of luxcheck's ``results.csv`` from the capture manifests with a second
implementation of the whole chain, written from the definitions (``docs/reference/method.md``,
``../shared/docs/design.md``), not translated from luxcheck's code:

1. **HDRI** read with OpenEXR (``.hdr`` with colour's ``read_image``).
2. **Calibration** ``scale = lux / E_v``: ``lagarde2016`` is colour-hdri 0.2.6's
   ``upper_hemisphere_illuminance_Lagarde2016`` (the function inside
   ``absolute_luminance_calibration_Lagarde2016``); ``exact`` is the band integral written
   here from its formula: row j covers θ ∈ [jπ/h, (j+1)π/h], its weight is
   ``(sin²θ₁ − sin²θ₀)/2 · 2π/w`` with θ₁ clipped at the horizon (∫cos θ sin θ dθ dφ).
   Luminance weights are row 2 of colour's normalised primary matrix of the colourspace.
3. **View** – this script's own numpy reprojection. World +Y up, −Z forward, panorama pixel
   (row j, column k) centred at θ = (j+½)π/h from the zenith and longitude λ = (k+½)2π/w − π,
   direction (sin θ sin λ, cos θ, −sin θ cos λ). The camera looks along −z with x right and
   y up; R = R_yaw·R_pitch·R_roll with yaw > 0 turning right (towards +X), pitch > 0 up and
   roll > 0 clockwise seen from behind (docs/guide/manifests.md, docs/validation/synth.md).
   Rectilinear r = f tan θ, equidistant r = fθ, equisolid r = 2f sin(θ/2); fisheyes see 90°
   off axis at most. Each frame pixel averages n×n (4×4) bilinear samples of the panorama
   (columns wrap, rows clamp). Valid pixels: every sub-sample has a direction, and the pixel
   is not on the frame's border and all four neighbours are valid (the rule of docs/reference/method.md step 2,
   "pixels on the edge of the view are left out").
4. **Exposure** – colour-hdri's ``saturation_based_speed_focal_plane_exposure`` (ISO 12232:
   2019, H·S/78, 1.0 = saturation) on each calibrated channel with the frame's f-number,
   exposure time and ISO (EXIF unless the manifest overrides them), F = focal length,
   i = 1/(1/F − 1/u) for the focus distance u (default 5 m) or the manifest's image distance,
   T/f_v/θ from the lens (defaults 0.9/0.98/10°), times 2^−nd_stops; each channel clipped at
   1.0 before luminance; a pixel is saturated when any channel reaches 1.0.
5. **Raw frame** – rawpy/LibRaw ``raw_image_visible`` (the crop rule: LibRaw's visible area),
   per-site blacks ``black_level_per_channel[raw_colors_visible]``, ``white_level``; each site
   ``(v − black_site)/(white − black_site)`` (DNG 1.4 §5; LibRaw itself would divide by
   white − *smallest* black); superpixel: each 2×2 quad gives R, mean of the two greens, B
   (a trailing odd row/column is dropped); white balance ``camera_whitebalance`` normalised to
   green; camera → sRGB with LibRaw's ``color_matrix`` (rgb_cam, camera → linear sRGB, rows
   summing to 1, i.e. camera white → sRGB white); then sRGB → the capture's colourspace with
   colour's ``RGB_to_RGB`` when it is not sRGB. A pixel is saturated when any of its four sites
   is at or above the white level. EXIF exposure (33434, 33437, 34855, 37386) is read with a
   TIFF 6.0 / EXIF 2.3 IFD reader written here.
   ``render`` frames (issue 14) are float images, converted from their ``colourspace`` through
   the two normalised primary matrices: ``units = "saturation"`` is clipped at 1.0 per channel
   and taken as is (camera from the manifest, or ``ev100`` − ``exposure_compensation`` as
   N = 1, S = 100, t = 2^-(EV100 − EC) s); ``"luminance"`` (and ``"relative"`` × ``scale``) is put
   through the same exposure model as the prediction with a virtual camera whose saturation is
   4× the render's brightest luminance. Any other frame kind is an error (exit 2), never a skip.
6. **Metrics** – clipped-luminance ratio Σ min(L_pred, 1)/Σ min(L_raw, 1) over valid pixels;
   log2(pred/raw) median over valid pixels unsaturated in both frames and above 1e-4 in both.

Tolerances (each row of results.csv), each 10x the largest difference measured for its column
on the default dataset on 2026-12-22 (log2_p05: 5x), printed by every run beside the margin:

* ``clipped_ratio`` within **1.7e-4** relative (measured 1.745e-5, clean-overcast). Both sides
  read the same f32 pixels and do the same f64 sums, so calibration and exposure agree to
  ~1e-12; what differs is *how* each implementation samples the panorama (sub-sample placement,
  the bilinear kernel at the poles, the fisheye-edge mask). A 1 % error of q, the yaw's sign or
  a black level 60 codes off is outside it (the self-test shows each).
* ``log2_median`` within **3.4e-4** stops (measured 3.43e-5): a median over ~20 000 pixels moves
  by a fraction of the pixel-to-pixel noise when a few edge pixels enter or leave the set.
* ``log2_mean`` within **4.8e-3** (measured 4.85e-4: a mean is pulled by the few pixels that
  differ most), ``log2_mad`` within **1.5e-4** (1.50e-5), ``log2_p95`` within **3.5e-3**
  (3.47e-4), ``log2_p05`` within **0.01** (1.96e-3: the tail with the fewest pixels, where one
  pixel entering or leaving the set moves the quantile most).
* ``ev_exact``/``ev_lagarde2016`` and ``scale`` within **2e-14** relative (measured 2.0e-15: the
  same f32 pixels, f64 sums in a different order); ``f_number``, ``exposure_time``, ``iso``,
  ``nd_stops``, ``lux_measured``, ``q`` within **1e-12** relative (measured 0: exact rationals
  and one formula).
* ``frac_sat_pred``/``frac_sat_raw`` within **one pixel** of the row's valid pixels (measured 0):
  saturation is a threshold, so a pixel whose value differs in the last bits could flip.
* A row luxcheck reports as ``error`` must be one this script cannot compute either, and the
  rows of both sides must match one to one (capture × frame × method).

Usage::

    crosscheck_harness.py [--luxcheck BIN] [--results results.csv] [--write-truth] [MANIFEST|DIR]…

Without ``--results`` it runs ``luxcheck run`` on the inputs (default ``datasets/default``) and
times it. ``--write-truth`` writes ``truth_crosscheck.json`` beside each manifest (the
dataset's expected values, see datasets/README.md). Prints its own wall time beside
luxcheck's; exit 0 when every row is within tolerance, 1 when a row is not, 2 on bad input.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import struct
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")  # colour warns about the missing matplotlib
T_START = time.perf_counter()

import numpy as np  # noqa: E402

try:
    import OpenEXR  # noqa: E402
    import rawpy  # noqa: E402
    import colour  # noqa: E402
    import colour_hdri  # noqa: E402
    from colour_hdri.calibration.absolute_luminance import (  # noqa: E402
        upper_hemisphere_illuminance_Lagarde2016,
    )
except ImportError as exc:  # pragma: no cover - environment problem
    sys.exit(f"crosscheck_harness.py needs scripts/requirements.txt installed: {exc}")

import luxcheck_common as common  # noqa: E402
from luxcheck_common import REPO, read_exr  # noqa: E402

SUPERSAMPLE = 4
NOISE_FLOOR = 1e-4
# Each tolerance is 10x (log2_p05: 5x) the largest difference this script measured for that
# column on the default dataset (2026-12-22, 44 rows; the run prints the measured worst and the
# margin of every column), so a change that moves a column by more than a few times its
# present disagreement fails; the module docstring gives the reasons.
TOL_RATIO = 1.7e-4        # measured 1.745e-5 (clean-overcast)
TOL_LOG2_MEDIAN = 3.4e-4  # measured 3.43e-5
TOL_LOG2_MEAN = 4.8e-3    # measured 4.85e-4
TOL_LOG2_P05 = 1e-2       # measured 1.96e-3 (5x: the tail quantile with fewest pixels)
TOL_LOG2_P95 = 3.5e-3     # measured 3.47e-4
TOL_LOG2_MAD = 1.5e-4     # measured 1.50e-5
TOL_EV = 2e-14            # measured 2.0e-15 (f64 sums of the same f32 pixels in another order)
TOL_EXACT = 1e-12         # measured 0: exact rationals and one formula; 1e-12 allows one rounding
TOL_FRAC_SAT_PIXELS = 1   # measured 0 pixels: at most one pixel may flip at the threshold
TRUTH_NAME = "truth_crosscheck.json"


class BadInput(Exception):
    """A manifest or frame this script cannot check: exit 2 with the message."""


# ----------------------------------------------------------------------------- inputs

def find_manifests(paths: list[Path]) -> list[Path]:
    """Every ``*.toml`` under each folder (sorted, ``target/`` and hidden folders skipped)."""
    out: list[Path] = []
    for p in paths:
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            for q in sorted(p.rglob("*.toml")):
                rel = q.relative_to(p).parts
                if any(part.startswith(".") or part == "target" for part in rel):
                    continue
                out.append(q)
        else:
            raise BadInput(f"{p}: no such file or folder")
    return out


def captures_of(manifest: Path) -> list[dict]:
    doc = tomllib.loads(manifest.read_text())
    if "capture" in doc:
        caps = [doc["capture"]]
    elif "captures" in doc:
        caps = list(doc["captures"])
    else:
        raise BadInput(f"{manifest}: neither [capture] nor [[captures]]")
    for c in caps:
        c.setdefault("id", manifest.stem)
    return caps


def read_float_image(path: Path) -> np.ndarray:
    """(h, w, 3) float64 RGB of an EXR (OpenEXR) or another float image (colour.read_image)."""
    if path.suffix.lower() == ".exr":
        try:
            return read_exr(path, dtype=np.float64)
        except ValueError as exc:  # channels other than RGB, RGBA or Y
            raise BadInput(str(exc)) from exc
    img = np.asarray(colour.read_image(str(path)), dtype=np.float64)
    return img[..., :3]


def colourspace(name: str):
    for key, cs in colour.RGB_COLOURSPACES.items():
        if key.lower() == name.lower():
            return cs
    raise BadInput(f"colourspace {name!r} is not a colour-science RGB colourspace")


def luminance_weights(cs) -> np.ndarray:
    """Row 2 of the normalised primary matrix (SMPTE RP 177), as design.md defines them."""
    return np.asarray(colour.normalised_primary_matrix(cs.primaries, cs.whitepoint)[1], dtype=np.float64)


# ----------------------------------------------------------------------------- EXIF

def read_tiff_exif(path: Path) -> dict:
    """ExposureTime, FNumber, ISO and FocalLength from a TIFF-based raw (TIFF 6.0 IFDs,
    EXIF 2.3 tags 33434/33437/34855/37386 in IFD0 or the EXIF IFD 34665)."""
    data = path.read_bytes()
    e = common.tiff_byte_order(data)
    if e is None:
        return {}

    def ifd(offset):
        tags = {}
        if offset <= 0 or offset + 2 > len(data):
            return tags
        for tag, typ, count, at, size in common.ifd_entries(data, offset, e):
            blob = data[at:at + size]
            if typ in (5, 10) and len(blob) >= 8:
                num, den = struct.unpack_from(e + ("II" if typ == 5 else "ii"), blob, 0)
                tags[tag] = num / den if den else None
            elif typ == 3 and len(blob) >= 2:
                tags[tag] = struct.unpack_from(e + "H", blob, 0)[0]
            elif typ in (4, 13) and len(blob) >= 4:
                tags[tag] = struct.unpack_from(e + "I", blob, 0)[0]
        return tags

    (first,) = struct.unpack_from(e + "I", data, 4)
    tags = ifd(first)
    if 34665 in tags:
        tags.update({k: v for k, v in ifd(tags[34665]).items() if k not in tags or k != 34665})
    out = {}
    for key, tag in (("exposure_time", 33434), ("f_number", 33437), ("iso", 34855), ("focal_length_mm", 37386)):
        if tags.get(tag) is not None:
            out[key] = float(tags[tag])
    return out


def parse_number(v, what: str) -> float:
    if isinstance(v, str):
        if "/" in v:
            a, b = v.split("/", 1)
            return float(a) / float(b)
        return float(v)
    if isinstance(v, (int, float)):
        return float(v)
    raise BadInput(f"{what} = {v!r}: expected a number or a fraction")


# ----------------------------------------------------------------------------- raw frames

def develop_raw(path: Path, working) -> tuple[np.ndarray, np.ndarray]:
    """(h/2, w/2, 3) linear RGB in the working colourspace (1.0 = white level) and the mask
    of pixels with any CFA site at the white level (see the module docstring, step 5)."""
    with rawpy.imread(str(path)) as raw:
        vis = raw.raw_image_visible.astype(np.float64)
        colors = raw.raw_colors_visible.copy()
        desc = raw.color_desc.decode()
        blacks = np.asarray(raw.black_level_per_channel, dtype=np.float64)
        white = float(raw.white_level)
        wb = np.asarray(raw.camera_whitebalance[:3], dtype=np.float64)
        m = np.asarray(raw.color_matrix, dtype=np.float64)[:, :3]
        pattern = raw.raw_pattern
    if desc not in ("RGBG", "RGGB"):
        raise BadInput(f"{path}: CFA colours {desc!r}; this script develops 2×2 RGB Bayer only")
    if pattern is None or np.asarray(pattern).shape != (2, 2):
        raise BadInput(f"{path}: not a 2×2 Bayer CFA")
    h, w = (vis.shape[0] // 2) * 2, (vis.shape[1] // 2) * 2
    vis, colors = vis[:h, :w], colors[:h, :w]
    b = blacks[colors]
    norm = (vis - b) / (white - b)
    at_white = vis >= white
    # colour index → R, G, B (LibRaw numbers the second green 3 in an RGBG description)
    chan = np.where(colors == 3, 1, colors)
    rgb = np.zeros((h // 2, w // 2, 3))
    count = np.zeros((h // 2, w // 2, 3))
    for dy in (0, 1):
        for dx in (0, 1):
            c = chan[dy::2, dx::2]
            v = norm[dy::2, dx::2]
            for k in range(3):
                sel = c == k
                rgb[..., k] += np.where(sel, v, 0.0)
                count[..., k] += sel
    if (count == 0).any():
        raise BadInput(f"{path}: a 2×2 quad lacks a colour; not an RGB Bayer pattern")
    rgb /= count
    sat = at_white[0::2, 0::2] | at_white[0::2, 1::2] | at_white[1::2, 0::2] | at_white[1::2, 1::2]
    if wb[1] > 0 and np.all(wb > 0):
        rgb = rgb * (wb / wb[1])
    if np.allclose(m, 0):
        m = np.eye(3)
    rgb = rgb @ m.T
    srgb = colour.RGB_COLOURSPACES["sRGB"]
    if working.name != srgb.name:
        rgb = colour.RGB_to_RGB(rgb, srgb, working)
    return rgb, sat


# ----------------------------------------------------------------------------- geometry

def rotation(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """Camera → world, R = R_yaw · R_pitch · R_roll (conventions in the module docstring)."""
    a, b, g = math.radians(-yaw_deg), math.radians(pitch_deg), math.radians(-roll_deg)
    r_yaw = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    r_pitch = np.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    r_roll = np.array([[math.cos(g), -math.sin(g), 0], [math.sin(g), math.cos(g), 0], [0, 0, 1]])
    return r_yaw @ r_pitch @ r_roll


def camera_rays(proj: str, f_mm: float, sw: float, sh: float, w: int, h: int, n: int):
    """Unit camera-frame directions of n×n sub-samples of every pixel: (h, w, n*n, 3) and a
    mask of sub-samples that have a direction."""
    off = (np.arange(n) + 0.5) / n
    xs = (np.arange(w)[:, None] + off[None, :]).reshape(-1)  # w*n
    ys = (np.arange(h)[:, None] + off[None, :]).reshape(-1)
    xm = (xs - w / 2) * (sw / w)
    ym = (h / 2 - ys) * (sh / h)
    X, Y = np.meshgrid(xm, ym)  # (h*n, w*n)
    if proj == "rectilinear":
        d = np.stack([X, Y, -np.full_like(X, f_mm)], axis=-1)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        ok = np.ones(X.shape, dtype=bool)
    elif proj in ("equidistant", "equisolid"):
        r = np.hypot(X, Y)
        if proj == "equidistant":
            theta = r / f_mm
        else:
            s = r / (2 * f_mm)
            theta = 2 * np.arcsin(np.clip(s, -1, 1))
            theta = np.where(s > 1, np.inf, theta)
        ok = theta <= math.pi / 2
        phi = np.arctan2(Y, X)
        st = np.sin(np.where(ok, theta, 0))
        d = np.stack([st * np.cos(phi), st * np.sin(phi), -np.cos(np.where(ok, theta, 0))], axis=-1)
    else:
        raise BadInput(f"lens.projection = {proj!r}: expected rectilinear, equidistant or equisolid")
    d = d.reshape(h, n, w, n, 3).transpose(0, 2, 1, 3, 4).reshape(h, w, n * n, 3)
    ok = ok.reshape(h, n, w, n).transpose(0, 2, 1, 3).reshape(h, w, n * n)
    return d, ok


def sample_panorama(pano: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Bilinear samples of the equirectangular panorama along world directions (…, 3)."""
    ph, pw, _ = pano.shape
    theta = np.arccos(np.clip(dirs[..., 1], -1.0, 1.0))
    lam = np.arctan2(dirs[..., 0], -dirs[..., 2])
    col = (lam + math.pi) * pw / (2 * math.pi) - 0.5
    row = theta * ph / math.pi - 0.5
    c0 = np.floor(col)
    r0 = np.floor(row)
    fc = (col - c0)[..., None]
    fr = (row - r0)[..., None]
    c0 = c0.astype(np.int64)
    r0 = r0.astype(np.int64)
    ca, cb = np.mod(c0, pw), np.mod(c0 + 1, pw)
    ra, rb = np.clip(r0, 0, ph - 1), np.clip(r0 + 1, 0, ph - 1)
    top = pano[ra, ca] * (1 - fc) + pano[ra, cb] * fc
    bot = pano[rb, ca] * (1 - fc) + pano[rb, cb] * fc
    return top * (1 - fr) + bot * fr


def render_view(pano: np.ndarray, frame: dict, w: int, h: int, n: int = SUPERSAMPLE):
    lens = frame["lens"]
    dirs, ok = camera_rays(lens["projection"], lens["focal_length_mm"], lens["sensor_width_mm"],
                           lens["sensor_height_mm"], w, h, n)
    v = frame.get("view", {})
    rot = rotation(float(v.get("yaw_deg", 0.0)), float(v.get("pitch_deg", 0.0)), float(v.get("roll_deg", 0.0)))
    world = dirs @ rot.T
    samples = sample_panorama(pano, world)
    samples = np.where(ok[..., None], samples, 0.0)
    img = samples.mean(axis=2)
    valid = ok.all(axis=2)
    # leave out the frame's border and any pixel next to one without a direction
    inner = np.zeros_like(valid)
    inner[1:-1, 1:-1] = (valid[1:-1, 1:-1] & valid[:-2, 1:-1] & valid[2:, 1:-1]
                         & valid[1:-1, :-2] & valid[1:-1, 2:])
    return img, inner


# ----------------------------------------------------------------------------- photometry

# The plain render, so check_capture can tell when a self-test has swapped in a faulted one.
_PLAIN_RENDER_VIEW = render_view


def ev_exact(lum: np.ndarray) -> float:
    """Upper-hemisphere illuminance by exact row bands (design.md, method `exact`)."""
    h, w = lum.shape
    t0 = np.arange(h) * math.pi / h
    t1 = np.minimum((np.arange(h) + 1) * math.pi / h, math.pi / 2)
    weight = np.where(t0 < math.pi / 2, (np.sin(t1) ** 2 - np.sin(t0) ** 2) / 2 * 2 * math.pi / w, 0.0)
    upper = weight > 0
    return float(np.sum(weight[upper] * lum[upper].sum(axis=1)))


def ev_of(method: str, pano: np.ndarray, cs) -> float:
    if method == "exact":
        return ev_exact(pano @ luminance_weights(cs))
    if method == "lagarde2016":
        return float(upper_hemisphere_illuminance_Lagarde2016(pano, cs))
    raise BadInput(f"method {method!r}: this script knows exact and lagarde2016")


def frame_exposure(frame: dict, exif: dict, where: str) -> dict:
    """f-number, exposure time, ISO (manifest over EXIF), F, i and the lens factors."""
    lens = frame.get("lens", {})
    out = {}
    for key in ("f_number", "exposure_time", "iso"):
        if key in frame:
            out[key] = parse_number(frame[key], f"{where}.{key}")
        elif key in exif:
            out[key] = exif[key]
        else:
            raise BadInput(f"{where}: {key} is neither in the manifest nor in the file's EXIF")
    f_mm = lens.get("focal_length_mm", exif.get("focal_length_mm"))
    if f_mm is None:
        raise BadInput(f"{where}.lens.focal_length_mm: missing (and not in EXIF)")
    if "sensor_width_mm" not in lens or "sensor_height_mm" not in lens:
        raise BadInput(f"{where}.lens: this script needs sensor_width_mm and sensor_height_mm")
    F = float(f_mm) / 1000.0
    if "image_distance_m" in lens:
        i = float(lens["image_distance_m"])
    else:
        u = float(lens.get("focus_distance_m", 5.0))
        i = 1.0 / (1.0 / F - 1.0 / u)
    out.update(F=F, i=i, T=float(lens.get("transmission", 0.9)), f_v=float(lens.get("vignetting", 0.98)),
               theta=float(lens.get("off_axis_deg", 10.0)), focal_length_mm=float(f_mm))
    return out


def h_sbs(L: np.ndarray, e: dict) -> np.ndarray:
    """ISO 12232:2019 normalised sensor exposure (1.0 = saturation), colour-hdri."""
    return np.asarray(colour_hdri.saturation_based_speed_focal_plane_exposure(
        L, e["f_number"], e["exposure_time"], e["iso"], e["F"], e["i"], 0.0, e["T"], e["f_v"], e["theta"]),
        dtype=np.float64)


def q_factor(e: dict) -> float:
    return math.pi / 4 * e["T"] * e["f_v"] * math.cos(math.radians(e["theta"])) ** 4


# ----------------------------------------------------------------------------- metrics

def metrics(pred_rgb: np.ndarray, raw_rgb: np.ndarray, raw_sat: np.ndarray, valid: np.ndarray, wts: np.ndarray) -> dict:
    clipped = np.minimum(pred_rgb, 1.0)
    pred_sat = (pred_rgb >= 1.0).any(axis=-1)
    lp = clipped @ wts
    lr = raw_rgb @ wts
    pred_sat |= lp >= 1.0
    raw_sat = raw_sat | (lr >= 1.0)
    v = valid & np.isfinite(lp) & np.isfinite(lr)
    n = int(v.sum())
    ratio = float(np.minimum(lp[v], 1.0).sum() / np.minimum(lr[v], 1.0).sum())
    sel = v & ~pred_sat & ~raw_sat & (lp > NOISE_FLOOR) & (lr > NOISE_FLOOR)
    l2 = np.log2(lp[sel] / lr[sel])
    return {
        "clipped_ratio": ratio,
        "log2_median": float(np.median(l2)) if l2.size else float("nan"),
        "log2_mean": float(l2.mean()) if l2.size else float("nan"),
        # R type 8 quantiles (Hyndman & Fan 1996) = numpy's "median_unbiased"
        "log2_p05": float(np.quantile(l2, 0.05, method="median_unbiased")) if l2.size else float("nan"),
        "log2_p95": float(np.quantile(l2, 0.95, method="median_unbiased")) if l2.size else float("nan"),
        "log2_mad": float(np.median(np.abs(l2 - np.median(l2)))) if l2.size else float("nan"),
        "frac_sat_pred": float(pred_sat[v].sum() / n),
        "frac_sat_raw": float(raw_sat[v].sum() / n),
        "n_valid": n,
        "n_log2": int(sel.sum()),
    }


# ----------------------------------------------------------------------------- fault model

def fault_model_ratio(declared: dict | None, pred: np.ndarray, truth_pred: np.ndarray, frame: dict, e: dict,
                      valid: np.ndarray, wts: np.ndarray):
    """The ratio the injected faults imply, noise-free: the raw frame modelled from this
    script's own prediction and the faults `luxcheck synth` *declares* in truth.json (what it
    injected, not what it computed): raw = pred · bias / (1 + meter_error) · (1 + c ρ²) · cos⁴θ
    + H_f·S/78 per channel, clipped at 1 (ρ = 1 at the frame's corners, θ off the optical axis,
    both at pixel centres), where the raw frame is modelled from ``truth_pred``, the prediction
    calibrated by the exact band integral (the synthetic scenes are made so that it equals the
    closed-form E), and the ratio is taken against ``pred`` of the row's method. None, with the reason, where no such formula exists (a clipped
    HDRI: the true scene is not in the folder)."""
    if declared is None:
        return None, "no truth.json: not a synthetic capture"
    f = declared.get("faults", {})
    if declared.get("hdri_clip") is not None:
        return None, "HDRI clipped: the unclipped scene needed for the raw frame is not in the folder"
    if f.get("transmission") is not None or f.get("early_clip") is not None:
        return None, "transmission/early-clip faults are not modelled here"
    h, w = pred.shape[:2]
    lens = frame["lens"]
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    xm = (xs - w / 2) * lens["sensor_width_mm"] / w
    ym = (ys - h / 2) * lens["sensor_height_mm"] / h
    rad = np.hypot(xm, ym)
    factor = np.full((h, w), float(f.get("bias", 1.0)) / (1.0 + float(declared.get("meter_error", 0.0))))
    nd = f.get("nd")
    if nd and nd.get("flat_field_c"):
        factor *= 1.0 + nd["flat_field_c"] * (rad / np.hypot(lens["sensor_width_mm"] / 2, lens["sensor_height_mm"] / 2)) ** 2
    if f.get("cos4_vignetting"):
        if lens.get("projection", "rectilinear") != "rectilinear":
            return None, "cos⁴ model written for rectilinear lenses only"
        factor *= np.cos(np.arctan(rad / lens["focal_length_mm"])) ** 4
    offset = float(f.get("flare_lux_seconds", 0.0)) * e["iso"] / 78.0
    raw = np.minimum(truth_pred * factor[..., None] + offset, 1.0)
    lp = np.minimum(pred, 1.0) @ wts
    lr = raw @ wts
    return float(np.minimum(lp[valid], 1).sum() / np.minimum(lr[valid], 1).sum()), "analytic fault model"


# ----------------------------------------------------------------------------- one capture

def load_frame(frame: dict, base: Path, working, where: str):
    """(rgb, saturated, exif, kind) of a frame: a camera raw or a render (issue 14)."""
    kinds = [k for k in ("raw", "render") if k in frame]
    if len(kinds) != 1:
        known = {"raw", "render"}
        raise BadInput(f"{where}: frame kind not understood (keys {sorted(frame)}); "
                       f"this script checks exactly one of {sorted(known)} per frame")
    kind = kinds[0]
    path = base / frame[kind]
    if kind == "raw":
        rgb, sat = develop_raw(path, working)
        return rgb, sat, read_tiff_exif(path), kind
    units = frame.get("units")
    img = read_float_image(path)
    frame_cs = colourspace(frame["colourspace"]) if "colourspace" in frame else working
    if frame_cs.name != working.name:
        # through the two normalised primary matrices (keeps luminance), as issue 14 defines it
        m = np.linalg.inv(colour.normalised_primary_matrix(working.primaries, working.whitepoint)) @ \
            colour.normalised_primary_matrix(frame_cs.primaries, frame_cs.whitepoint)
        img = img @ m.T
    camera = {}
    if units == "saturation":
        img = np.minimum(img, 1.0)
        if "ev100" in frame:
            ev = parse_number(frame["ev100"], f"{where}.ev100") - parse_number(frame.get("exposure_compensation", 0.0), f"{where}.exposure_compensation")
            # N = 1, S = 100, t = 2^-(EV100 - EC) s: the camera luxcheck documents
            # (docs/guide/renderers.md), so the f_number/exposure_time/iso columns compare exactly
            camera = {"f_number": 1.0, "exposure_time": 2.0 ** -ev, "iso": 100.0}
        sat = (img >= 1.0).any(axis=-1)
    elif units in ("luminance", "relative"):
        if units == "relative":
            if "scale" not in frame:
                raise BadInput(f"{where}.scale: units = relative needs a scale")
            img = img * parse_number(frame["scale"], f"{where}.scale")
        l_max = float((img @ luminance_weights(working)).max())
        if not l_max > 0:
            raise BadInput(f"{where}.render: the frame is black")
        # a virtual camera whose saturation is 4x the render's brightest pixel (issue 14):
        # S = 100, t = 1 s, N² = 4 L_max · 100 / 78; both frames are exposed through it
        camera = {"f_number": math.sqrt(4.0 * l_max * 100.0 / 78.0), "exposure_time": 1.0, "iso": 100.0}
        sat = np.zeros(img.shape[:2], dtype=bool)
    else:
        raise BadInput(f"{where}.units = {units!r}: expected saturation, luminance or relative")
    return img, sat, camera, f"render:{units}"


def check_capture(cap: dict, manifest: Path, methods: list[str]) -> dict:
    """Every (frame, method) → independently computed values; errors as strings."""
    base = manifest.parent
    cid = cap["id"]
    out: dict = {}
    truth_path = base / "truth.json"
    declared = json.loads(truth_path.read_text()) if truth_path.is_file() else None
    if declared is not None and declared.get("id") != cid:
        declared = None
    if declared is not None and "lens_profile" in declared and render_view is _PLAIN_RENDER_VIEW:
        # A frame made through a real lens's lensfun profile: the expected frame is the ideal
        # view warped and vignetted by lensfun's C library (crosscheck_lensfun.py), not luxcheck.
        try:
            import crosscheck_lensfun
        except (ImportError, SystemExit) as exc:
            return {(cid, None, m): {"error": f"{manifest}: its lens profile needs lensfunpy ({exc})"} for m in methods}
        return crosscheck_lensfun.profiled_check(sys.modules[__name__], cap, manifest, methods)
    try:
        cs = colourspace(cap.get("colourspace", "sRGB"))
        wts = luminance_weights(cs)
        pano = read_float_image(base / cap["hdri"])
        lux = parse_number(cap["lux"], f"{manifest}: capture.lux")
        evs = {m: ev_of(m, pano, cs) for m in methods}
    except (BadInput, KeyError, OSError) as exc:
        for m in methods:
            out[(cid, None, m)] = {"error": f"{manifest}: {exc}"}
        return out
    for idx, frame in enumerate(cap.get("frames", [])):
        where = f"{manifest}: capture {cid} frames[{idx}]"
        rgb, sat, exif, kind = load_frame(frame, base, cs, where)
        if kind.startswith("render"):
            frame = {**frame, **exif}  # the render's camera (ev100 or virtual) fills in
        e = frame_exposure(frame, exif, where)
        h, w = rgb.shape[:2]
        view, valid = render_view(pano, frame, w, h)
        nd = float(frame.get("nd_stops", 0.0))
        if kind in ("render:luminance", "render:relative"):
            rgb = h_sbs(rgb, e) * 2.0 ** -nd
        truth_pred = h_sbs(view * (lux / ev_exact(pano @ wts)), e) * 2.0 ** -nd
        for m in methods:
            scale = lux / evs[m]
            pred = h_sbs(view * scale, e) * 2.0 ** -nd
            r = metrics(pred, rgb, sat, valid, wts)
            r["fault_model_ratio"], r["fault_model"] = fault_model_ratio(declared, pred, truth_pred, frame, e, valid, wts) if kind == "raw" else (None, "render frame")
            r.update(ev=evs[m], scale=scale, lux=lux, q=q_factor(e), f_number=e["f_number"],
                     exposure_time=e["exposure_time"], iso=e["iso"], nd_stops=nd, kind=kind)
            out[(cid, idx, m)] = r
    return out


# ----------------------------------------------------------------------------- comparison

def fnum(s: str) -> float:
    return float(s) if s not in ("", None) else float("nan")


def rel(a: float, b: float) -> float:
    if math.isnan(a) and math.isnan(b):
        return 0.0
    if b == 0:
        return abs(a)
    return abs(a / b - 1.0)


def compare_rows(ours: dict, rows: list[dict]) -> tuple[list[dict], list[str]]:
    """One report line per row, and the failures."""
    lines, failures = [], []
    theirs = {}
    for r in rows:
        key = (r["capture_id"], int(r["frame"]) if r["frame"] not in ("", None) else None, r["method"])
        theirs[key] = r
    keys = sorted(set(ours) | set(theirs), key=lambda k: (k[0], -1 if k[1] is None else k[1], k[2]))
    for key in keys:
        o, t = ours.get(key), theirs.get(key)
        name = f"{key[0]} frame {key[1]} {key[2]}"
        if o is None:
            failures.append(f"{name}: in results.csv but not computed here")
            continue
        if t is None:
            failures.append(f"{name}: computed here but missing from results.csv")
            continue
        if "error" in o or t.get("verdict") == "error":
            if "error" in o and t.get("verdict") == "error":
                lines.append({"row": name, "status": "both error"})
            else:
                failures.append(f"{name}: luxcheck {t.get('verdict')} {t.get('error', '')!r}, here {o.get('error', 'computed')!r}")
            continue
        def dabs(col):
            a, b = fnum(t[col]), o[col]
            return 0.0 if math.isnan(a) and math.isnan(b) else abs(a - b)

        checks = [
            ("clipped_ratio", rel(fnum(t["clipped_ratio"]), o["clipped_ratio"]), TOL_RATIO),
            ("log2_median", dabs("log2_median"), TOL_LOG2_MEDIAN),
            ("log2_mean", dabs("log2_mean"), TOL_LOG2_MEAN),
            ("log2_p05", dabs("log2_p05"), TOL_LOG2_P05),
            ("log2_p95", dabs("log2_p95"), TOL_LOG2_P95),
            ("log2_mad", dabs("log2_mad"), TOL_LOG2_MAD),
            ("ev", rel(fnum(t["ev_exact" if key[2] == "exact" else "ev_lagarde2016"]), o["ev"]), TOL_EV),
            ("scale", rel(fnum(t["scale"]), o["scale"]), TOL_EV),
            ("lux_measured", rel(fnum(t["lux_measured"]), o["lux"]), TOL_EXACT),
            ("f_number", rel(fnum(t["f_number"]), o["f_number"]), TOL_EXACT),
            ("exposure_time", rel(fnum(t["exposure_time"]), o["exposure_time"]), TOL_EXACT),
            ("iso", rel(fnum(t["iso"]), o["iso"]), TOL_EXACT),
            ("nd_stops", abs(fnum(t["nd_stops"]) - o["nd_stops"]), TOL_EXACT),
            ("q", rel(fnum(t["q"]), o["q"]), TOL_EXACT),
            ("frac_sat_pred", abs(fnum(t["frac_sat_pred"]) - o["frac_sat_pred"]), TOL_FRAC_SAT_PIXELS / o["n_valid"]),
            ("frac_sat_raw", abs(fnum(t["frac_sat_raw"]) - o["frac_sat_raw"]), TOL_FRAC_SAT_PIXELS / o["n_valid"]),
        ]
        bad = [(n, d, tol) for n, d, tol in checks if not (d <= tol)]
        lines.append({"row": name, "ratio": fnum(t["clipped_ratio"]), "ours": o["clipped_ratio"],
                      "d_ratio": checks[0][1], "d_log2": checks[1][1], "bad": bad, "checks": checks})
        for n, d, tol in bad:
            tv = t.get({"ev": "ev_exact" if key[2] == "exact" else "ev_lagarde2016", "lux_measured": "lux_measured"}.get(n, n))
            ov = o.get({"lux_measured": "lux"}.get(n, n))
            failures.append(f"{name}: {n} luxcheck {tv} vs independent {ov} (difference {d:.3e} > tolerance {tol:g})")
    return lines, failures


def sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def write_truth(manifest: Path, caps: list[dict], ours: dict) -> Path:
    """truth_crosscheck.json beside the manifest: the independent route's values per frame."""
    base = manifest.parent
    entries = []
    for cap in caps:
        frames = []
        for idx, frame in enumerate(cap.get("frames", [])):
            per = {}
            for (cid, fi, m), r in ours.items():
                if cid == cap["id"] and fi == idx and "error" not in r:
                    per[m] = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                              for k, v in r.items() if k in ("clipped_ratio", "log2_median", "log2_mean", "frac_sat_pred",
                                                               "frac_sat_raw", "n_valid", "n_log2", "ev", "scale",
                                                               "fault_model_ratio", "fault_model")}
            kind = "raw" if "raw" in frame else "render"
            frames.append({"frame": idx, kind: frame[kind], "sha256": sha256(base / frame[kind]), "methods": per})
        entries.append({"id": cap["id"], "hdri": cap["hdri"], "hdri_sha256": sha256(base / cap["hdri"]), "frames": frames})
    doc = {
        "made_by": "scripts/crosscheck_harness.py --write-truth (independent of luxcheck's code)",
        "route": "OpenEXR + colour-hdri 0.2.6 calibration and ISO 12232 exposure, numpy reprojection "
                 f"({SUPERSAMPLE}x{SUPERSAMPLE} bilinear), rawpy/LibRaw raw_image_visible, superpixel",
        "versions": {"colour-hdri": colour_hdri.__version__, "colour-science": colour.__version__,
                     "rawpy": rawpy.__version__, "numpy": np.__version__},
        "captures": entries,
    }
    path = base / TRUTH_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=2) + "\n")
    os.replace(tmp, path)
    return path


def harness_run(luxcheck: str, inputs: list[Path], out: Path, methods: list[str]) -> subprocess.CompletedProcess:
    """``luxcheck run`` of ``inputs`` into ``out`` as this script compares it: no plots, no
    explanation stage (neither changes a compared column), the given methods."""
    return common.run_luxcheck(luxcheck, ["run", *inputs, "-o", out, "--no-plots", "--no-explain", "--quiet",
                                          "--method", ",".join(methods)], ok=None)


def read_rows(out: Path) -> list[dict] | None:
    """The rows of ``out/results.csv``; None when luxcheck wrote none."""
    results = out / "results.csv"
    return list(csv.DictReader(results.open(newline=""))) if results.is_file() else None


SELFTESTS = [
    # (perturbation, arguments, rows that must fail, rows that must still pass)
    ("yaw-sign", {}, ["polyhaven-royal-esplanade frame 1", "polyhaven-venice-sunset frame 1"], ["bias-1.14 frame 0"]),
    ("q-1pct", {}, ["bias-1.14 frame 0", "clean-overcast frame 1", "vignetting-cos4 frame 0"], []),
    ("black-level", {"capture": "bias-1.14", "frame": 0, "codes": 60}, ["bias-1.14 frame 0"], ["bias-1.14 frame 1"]),
]


def selftest(luxcheck: str, dataset: Path, ours: dict, methods: list[str]) -> list[str]:
    """Runs luxcheck on perturbed copies of the default dataset (scripts/perturb_dataset.py)
    and requires this comparison to fail exactly where the perturbation acts: the proof that
    the cross-check can fail. Returns the problems (empty when every perturbation was caught)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import perturb_dataset as pd  # noqa: E402

    problems = []
    with tempfile.TemporaryDirectory(prefix="crosscheck_selftest_") as tmp:
        for what, kw, must_fail, must_pass in SELFTESTS:
            dest = Path(tmp) / what
            pd.perturb(dataset, dest, what, **kw)
            out = Path(tmp) / f"out-{what}"
            harness_run(luxcheck, [dest], out, methods)
            rows = read_rows(out)
            if rows is None:
                problems.append(f"perturbation {what}: luxcheck wrote no results.csv")
                continue
            _, failures = compare_rows(ours, rows)
            failed_rows = {f.split(":")[0].rsplit(" ", 1)[0] for f in failures}
            missed = [r for r in must_fail if r not in failed_rows]
            spurious = [r for r in must_pass if r in failed_rows]
            worst = max((float(f.split("difference ")[1].split(" ")[0]) for f in failures if ": clipped_ratio " in f), default=0.0)
            print(f"selftest {what:<12} {kw or ''}: {len(failures)} values beyond tolerance in {len(failed_rows)} rows, "
                  f"worst clipped-ratio difference {100 * worst:.2f} %"
                  + ("" if not (missed or spurious) else f"  <-- missed {missed} spurious {spurious}"))
            if missed:
                problems.append(f"perturbation {what} was not detected on {missed}")
            if spurious:
                problems.append(f"perturbation {what} made unaffected rows fail: {spurious}")
    return problems


def ev100_variant(luxcheck: str, dataset: Path, methods: list[str]) -> list[str]:
    """The render capture again with its camera as ``ev100 = 13`` (frame 0) and ``ev100 = 14``,
    ``exposure_compensation = 1`` (frame 1) instead of f/1, 1/8192 s, ISO 100: the ``ev100`` key
    is read as docs/guide/renderers.md says (N = 1, S = 100, t = 2^-(EV100 - EC) s) on both sides,
    and every column, f_number/exposure_time/iso included, agrees. Returns the problems."""
    settings = 'f_number = 1.0\nexposure_time = "1/8192"\niso = 100\n'
    with tempfile.TemporaryDirectory(prefix="crosscheck_ev100_") as tmp:
        dest = Path(tmp) / "render-mitsuba"
        shutil.copytree(dataset / "render-mitsuba", dest)
        manifest = dest / "capture.toml"
        text = manifest.read_text()
        if text.count(settings) != 2:
            return [f"{manifest}: expected two frames with the camera {settings!r}"]
        text = text.replace(settings, "ev100 = 13.0\n", 1).replace(settings, "ev100 = 14.0\nexposure_compensation = 1.0\n", 1)
        manifest.write_text(text)
        out = Path(tmp) / "out"
        harness_run(luxcheck, [dest], out, methods)
        rows = read_rows(out)
        if rows is None:
            return ["ev100 variant: luxcheck wrote no results.csv"]
        ours: dict = {}
        for cap in captures_of(manifest):
            ours.update(check_capture(cap, manifest, methods))
        lines, failures = compare_rows(ours, rows)
        print(f"ev100 variant of render-mitsuba: {len(lines)} rows, {len(failures)} values beyond tolerance")
        return [f"ev100 variant: {f}" for f in failures]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("inputs", nargs="*", type=Path, help="manifests or folders (default datasets/default)")
    ap.add_argument("--luxcheck", default=common.default_luxcheck())
    ap.add_argument("--results", type=Path, help="compare with this results.csv instead of running luxcheck")
    ap.add_argument("--write-truth", action="store_true", help=f"write {TRUTH_NAME} beside each manifest")
    ap.add_argument("--methods", default="exact,lagarde2016")
    ap.add_argument("--no-selftest", action="store_true",
                    help="skip the perturbation self-test (run by default on datasets/default without --results)")
    args = ap.parse_args()
    inputs = args.inputs or [REPO / "datasets" / "default"]
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]

    lux_seconds = None
    if args.results is None:
        tmp = tempfile.mkdtemp(prefix="crosscheck_harness_")
        t0 = time.perf_counter()
        proc = harness_run(args.luxcheck, inputs, Path(tmp), methods)
        lux_seconds = time.perf_counter() - t0
        if proc.returncode not in (0, 1):
            print(f"luxcheck run exited {proc.returncode}: {proc.stderr.strip()}", file=sys.stderr)
        results = Path(tmp) / "results.csv"
        if not results.is_file():
            print(f"FAILED: luxcheck wrote no results.csv ({' '.join(proc.args)})", file=sys.stderr)
            return 1
    else:
        results = args.results
    rows = list(csv.DictReader(results.open(newline="")))

    t_compute = time.perf_counter()
    ours: dict = {}
    try:
        manifests = find_manifests(inputs)
        for man in manifests:
            caps = captures_of(man)
            got: dict = {}
            for cap in caps:
                got.update(check_capture(cap, man, methods))
            ours.update(got)
            if args.write_truth:
                print(f"wrote {write_truth(man, caps, got).relative_to(REPO) if REPO in man.parents else write_truth(man, caps, got)}")
    except BadInput as exc:
        print(f"FAILED (bad input): {exc}", file=sys.stderr)
        return 2
    compute_seconds = time.perf_counter() - t_compute

    lines, failures = compare_rows(ours, rows)
    worst: dict = {}
    print(f"{'row':<48} {'luxcheck':>10} {'independent':>12} {'rel Δratio':>9} {'Δlog2 med':>9}")
    for ln in lines:
        if "ours" not in ln:
            print(f"{ln['row']:<48} {ln['status']}")
            continue
        flag = "" if not ln["bad"] else "  <-- " + ", ".join(n for n, _, _ in ln["bad"])
        print(f"{ln['row']:<48} {ln['ratio']:>10.5f} {ln['ours']:>12.5f} {ln['d_ratio']:>9.2e} {ln['d_log2']:>9.2e}{flag}")
        cap = ln["row"].split(" frame ")[0]
        worst[cap] = max(worst.get(cap, 0.0), ln["d_ratio"])
    print("\nworst clipped-ratio agreement per capture:")
    for cap, d in sorted(worst.items()):
        print(f"  {cap:<40} {d:.2e} relative")
    # Each tolerance against the largest difference measured for its column in this run: the
    # margin a tolerance leaves (tolerance / worst) is what it can hide.
    per_column: dict = {}
    for ln in lines:
        for n, d, tol in ln.get("checks", []):
            if not math.isnan(d):
                w, _ = per_column.get(n, (0.0, tol))
                per_column[n] = (max(w, d), tol)
    print("\nworst difference per column (tolerance, tolerance / worst):")
    for n, (w, tol) in per_column.items():
        margin = f"{tol / w:.0f}x" if w > 0 else "exact"
        print(f"  {n:<16} {w:.3e}  (tolerance {tol:g}, {margin})")
    wall = time.perf_counter() - T_START
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lux_txt = f"{lux_seconds:.2f} s" if lux_seconds is not None else "not run (--results)"
    print(f"\ncrosscheck_harness.py: {len(lines)} rows, wall time {wall:.2f} s (independent chain {compute_seconds:.2f} s); "
          f"luxcheck run {lux_txt}; load average {load:.2f}")
    if failures:
        print(f"\nFAILED: {len(failures)} value(s) beyond tolerance:")
        for f in failures:
            print(f"  {f}")
        return 1
    default = REPO / "datasets" / "default"
    if not args.no_selftest and args.results is None and [p.resolve() for p in inputs] == [default]:
        t0 = time.perf_counter()
        problems = selftest(args.luxcheck, default, ours, methods) + ev100_variant(args.luxcheck, default, methods)
        print(f"selftest: {time.perf_counter() - t0:.2f} s")
        if problems:
            print("FAILED: the cross-check did not catch a perturbed stage:\n  " + "\n  ".join(problems))
            return 1
    print(f"OK: every row within tolerance (ratio {TOL_RATIO:g} relative, log2 median {TOL_LOG2_MEDIAN:g} stops)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
