#!/usr/bin/env python3
"""Independent truth of the `bias-1.14-saturated` capture, and a cross-check of luxcheck on it.

The capture (datasets/default/bias-1.14-saturated, made by scripts/make_default_dataset.sh) is
a gradient sky L(θ) = a + b cos θ imaged at a shutter time long enough that much of each frame
saturates, by a camera whose signal is 1/1.14 of what the calibrated HDRI predicts. This script
computes, from its own forward model written here in numpy (no luxcheck code), what a correct
comparison must find for each frame:

* ``clipped_ratio`` = Σ min(pred, 1) / Σ min(raw, 1) over the compared pixels, with the raw
  frame clipped per CFA site as the sensor clips it (noise-free);
* ``scale_unclipped`` = the prediction/raw scale over pixels unsaturated in both frames. The
  forward model makes raw = pred / 1.14 at every unsaturated site, so it is 1.14 exactly;
* ``frac_sat_pred``, ``frac_sat_raw``: shares of the compared pixels that saturate.

Forward model (each step from its definition, not from luxcheck):

1. Camera: rectilinear pinhole, focal length f, sensor W × H mm; a developed pixel is a 2×2
   superpixel of the RGGB CFA (R, mean of the two G, B). Pixel (i, j), y down, sees the camera
   direction (u, v, −f) with u = (x − w/2)·pitch, v = (h/2 − y)·pitch (camera x right, y up,
   looking along −z). Pitch p tilts the camera up about its x axis, so the world "up"
   component of the direction is v cos p + f sin p (yaw does not change a sky that depends on
   the zenith angle only; roll is 0 here). cos θ = that component / |d|.
2. Each pixel (prediction) or CFA site (raw) integrates the sky over its footprint: the mean of
   4 × 4 point samples (the same supersampling count as the camera and the harness).
3. ISO 12232:2019 saturation-based exposure: H_SBS = q L t (F/i)² S / (78 A²), with the ISO
   default lens factor q = π T f_v cos⁴θ₀ / 4 (T = 0.9, f_v = 0.98, θ₀ = 10°) and the thin-lens
   image distance i = 1 / (1/F − 1/u), u = 5 m. 1.0 = saturation.
4. Calibration: the manifest's lux equals the sky's exact upper-hemisphere illuminance
   E = π a + 2π b / 3 (checked below), so the calibrated prediction is the true sky.
5. Raw frame: every site is bias × H_SBS, bias = 1/1.14, clipped at 1.0 per site; a developed
   pixel is saturated when any of its four sites is. Luminance with the sRGB weights
   (0.2126, 0.7152, 0.0722) of the developed R, G, B.
6. Compared pixels: the frame minus its one-pixel border (a pixel needs its four neighbours
   inside the view).

With ``--write`` the truth goes to ``truth_independent.json`` in the capture folder (committed;
``tests/saturation_verdict.rs`` reads it). Without it, the committed file is checked against a
fresh computation (exactly: the model is deterministic), and with ``--luxcheck BIN`` luxcheck is
run on the capture and its numbers are compared with the truth:

| quantity | tolerance | why |
|---|---|---|
| clipped_ratio | 0.3 % | shot noise (σ ≈ 0.6 % per site near full well) moves which sites clip; panorama discretisation < 1e-4 |
| scale_unclipped | 0.5 % | noise of the tile fit; the unclipped pixels lie ≥ 12 % below raw saturation, so clipping cannot bias them |
| frac_sat_pred, frac_sat_raw | 0.01 absolute | noise at the saturation boundary |

Exit status: 0 when everything agrees, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from luxcheck_common import REPO as ROOT
from luxcheck_common import run_luxcheck
CAPTURE = ROOT / "datasets" / "default" / "bias-1.14-saturated"
TRUTH_FILE = "truth_independent.json"

# The capture's definition (the arguments scripts/make_default_dataset.sh gives `luxcheck synth`).
GRADIENT_A = 3000.0  # cd/m²
GRADIENT_B = 3000.0  # cd/m² (a = b: the steepest gradient, L from 0 at the nadir to 2a at the zenith)
BIAS = 1.0 / 1.14
F_NUMBER = 8.0
EXPOSURE_TIME = (1, 38)  # s; not a marked third-stop value, so the budget has no shutter-rounding term
ISO = 100.0
FOCUS_DISTANCE_M = 5.0
SENSOR_SITES = (360, 240)  # CFA sites; the developed frame is half of each
SUPERSAMPLE = 4
LUMA = np.array([0.2126390058715103, 0.7151686787677559, 0.07219231536073371])  # sRGB, from its primaries


def exact_illuminance(a: float, b: float) -> float:
    """∫ (a + b cos θ) cos θ dω over the upper hemisphere = π a + 2π b / 3."""
    return math.pi * a + 2.0 * math.pi * b / 3.0


def gain(focal_length_m: float) -> float:
    """H_SBS per cd/m² (ISO 12232:2019 with the standard's default lens factor)."""
    q = math.pi * 0.9 * 0.98 * math.cos(math.radians(10.0)) ** 4 / 4.0
    i = 1.0 / (1.0 / focal_length_m - 1.0 / FOCUS_DISTANCE_M)
    t = EXPOSURE_TIME[0] / EXPOSURE_TIME[1]
    return q * t * (focal_length_m / i) ** 2 / F_NUMBER**2 * ISO / 78.0


def mean_cos_theta(width: int, height: int, sensor_mm: tuple[float, float], f_mm: float, pitch_deg: float) -> np.ndarray:
    """Mean over 4×4 samples per pixel of cos θ (zenith angle) seen by each pixel, (height, width)."""
    n = SUPERSAMPLE
    px_w, px_h = sensor_mm[0] / width, sensor_mm[1] / height
    offsets = (np.arange(n) + 0.5) / n
    xs = (np.arange(width)[:, None] + offsets[None, :]).reshape(-1)  # sample x, pixel-major
    ys = (np.arange(height)[:, None] + offsets[None, :]).reshape(-1)
    u = (xs - width / 2.0) * px_w
    v = (height / 2.0 - ys) * px_h
    uu, vv = np.meshgrid(u, v)  # (height·n, width·n)
    p = math.radians(pitch_deg)
    up = vv * math.cos(p) + f_mm * math.sin(p)
    cos_t = up / np.sqrt(uu**2 + vv**2 + f_mm**2)
    return cos_t.reshape(height, n, width, n).mean(axis=(1, 3))


def frame_truth(frame: dict) -> dict:
    lens, view = frame["lens"], frame["view"]
    sensor = (lens["sensor_width_mm"], lens["sensor_height_mm"])
    f_mm = lens["focal_length_mm"]
    assert view["roll_deg"] == 0.0, "the model handles roll 0 only"
    k = gain(f_mm / 1000.0)
    sw, sh = SENSOR_SITES
    dw, dh = sw // 2, sh // 2
    # Prediction on the developed grid; a grey sky, so every channel equals the luminance.
    pred = k * (GRADIENT_A + GRADIENT_B * mean_cos_theta(dw, dh, sensor, f_mm, view["pitch_deg"]))
    # Raw sites on the CFA grid, clipped per site; RGGB superpixels.
    sites = np.minimum(BIAS * k * (GRADIENT_A + GRADIENT_B * mean_cos_theta(sw, sh, sensor, f_mm, view["pitch_deg"])), 1.0)
    r, g1, g2, b = sites[0::2, 0::2], sites[0::2, 1::2], sites[1::2, 0::2], sites[1::2, 1::2]
    raw = LUMA[0] * r + LUMA[1] * 0.5 * (g1 + g2) + LUMA[2] * b
    raw_sat = (r >= 1.0) | (g1 >= 1.0) | (g2 >= 1.0) | (b >= 1.0)
    inner = (slice(1, dh - 1), slice(1, dw - 1))
    p, rw, rs = pred[inner], raw[inner], raw_sat[inner]
    ps = p >= 1.0
    both_unsat = ~ps & ~rs
    return {
        "raw": frame["raw"],
        "pitch_deg": view["pitch_deg"],
        "clipped_ratio": float(np.minimum(p, 1.0).sum() / np.minimum(rw, 1.0).sum()),
        "scale_unclipped": 1.0 / BIAS,
        "frac_sat_pred": float(ps.mean()),
        "frac_sat_raw": float(rs.mean()),
        "frac_unsaturated_both": float(both_unsat.mean()),
        "pred_over_raw_unsaturated_pixels": float(p[both_unsat].sum() / rw[both_unsat].sum()),
        "n_compared": int(p.size),
    }


def compute(capture: Path) -> dict:
    manifest = tomllib.loads((capture / "capture.toml").read_text())["capture"]
    lux = manifest["lux"]
    e = exact_illuminance(GRADIENT_A, GRADIENT_B)
    if abs(lux / e - 1.0) > 1e-12:
        raise SystemExit(f"{capture}/capture.toml: lux {lux} is not the gradient sky's exact E {e}: the capture is not the one this model describes")
    return {
        "capture": manifest["id"],
        "model": "scripts/crosscheck_saturated_bias.py (numpy forward model, see its docstring)",
        "scene": {"kind": "gradient", "a": GRADIENT_A, "b": GRADIENT_B, "exact_lux": e},
        "bias": BIAS,
        "f_number": F_NUMBER,
        "exposure_time": EXPOSURE_TIME[0] / EXPOSURE_TIME[1],
        "exposure_time_rational": list(EXPOSURE_TIME),
        "iso": ISO,
        "frames": [frame_truth(f) for f in manifest["frames"]],
    }


def compare_with_luxcheck(luxcheck: str, capture: Path, truth: dict) -> list[str]:
    problems = []
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        proc = run_luxcheck(luxcheck, ["run", capture, "--quiet", "--no-plots", "--method", "exact", "-o", out], ok=None)
        print(f"luxcheck run: exit {proc.returncode} in {time.perf_counter() - t0:.1f} s")
        if proc.returncode != 1:
            problems.append(f"luxcheck run exit code {proc.returncode}, expected 1 (the capture fails --require-tier B)\n{proc.stderr}")
        summary = json.loads((Path(out) / "summary.json").read_text())
    rows = {r["frame"]: r for r in summary["rows"]}
    for i, ft in enumerate(truth["frames"]):
        r = rows.get(i)
        if r is None:
            problems.append(f"frame {i}: no row")
            continue
        checks = [
            ("clipped_ratio", r.get("clipped_ratio"), ft["clipped_ratio"], 0.003, True),
            ("scale_unclipped", r.get("scale_unclipped"), ft["scale_unclipped"], 0.005, True),
            ("frac_sat_pred", r.get("frac_sat_pred"), ft["frac_sat_pred"], 0.01, False),
            ("frac_sat_raw", r.get("frac_sat_raw"), ft["frac_sat_raw"], 0.01, False),
        ]
        for name, got, want, tol, relative in checks:
            if got is None:
                problems.append(f"frame {i} {name}: missing")
                continue
            err = abs(got / want - 1.0) if relative else abs(got - want)
            status = "ok" if err <= tol else "FAIL"
            print(f"frame {i} {name:16s} luxcheck {got:.5f} truth {want:.5f} {'rel' if relative else 'abs'} err {err:.2e} (tol {tol}) {status}")
            if err > tol:
                problems.append(f"frame {i} {name}: luxcheck {got} vs truth {want}")
        kinds = [f["kind"] for f in r["flags"]]
        if "saturation_masks_error" not in kinds or "within_uncertainty" in kinds or r["verdict"] != "fail":
            problems.append(f"frame {i}: verdict {r['verdict']} flags {kinds}: expected fail with saturation_masks_error and no within_uncertainty")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--luxcheck", help="luxcheck binary to cross-check")
    ap.add_argument("--capture", type=Path, default=CAPTURE)
    ap.add_argument("--write", action="store_true", help=f"write {TRUTH_FILE} into the capture folder")
    args = ap.parse_args()
    truth = compute(args.capture)
    for ft in truth["frames"]:
        print(f"{ft['raw']}: clipped_ratio {ft['clipped_ratio']:.5f}, scale_unclipped {ft['scale_unclipped']:.5f}, saturated pred {ft['frac_sat_pred']:.3f} raw {ft['frac_sat_raw']:.3f}")
    path = args.capture / TRUTH_FILE
    if args.write:
        path.write_text(json.dumps(truth, indent=2) + "\n")
        print(f"wrote {path}")
        return 0
    problems = []
    committed = json.loads(path.read_text())
    if committed != json.loads(json.dumps(truth)):
        problems.append(f"{path} differs from a fresh computation: regenerate it with --write")
    if args.luxcheck:
        problems += compare_with_luxcheck(args.luxcheck, args.capture, truth)
    for p in problems:
        print("FAILED:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
