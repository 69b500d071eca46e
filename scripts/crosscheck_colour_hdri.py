#!/usr/bin/env python3
"""Cross-check luxcheck against colour-hdri 0.2.6 on the same inputs.

Sections (all run by default; name some to run only those):
  exposure     seeded random camera settings through colour-hdri's ISO 12232 functions
               vs `luxcheck expose --json`
  hemisphere   synthetic arrays written as float EXR (OpenEXR bindings) and the real HDRIs
               in ../shared/data/hdri through `upper_hemisphere_illuminance_Lagarde2016`
               vs `luxcheck illuminance --method lagarde2016 --json`
  calibration  the same images through `absolute_luminance_calibration_Lagarde2016`
               vs `luxcheck calibrate --method lagarde2016 --json`, reading the calibrated
               EXR back and comparing every pixel
(The bracket-merge cross-check lives in scripts/crosscheck_merge.py.)

Tolerances: 1e-9 relative for every scalar (both sides are float64 maths on identical
inputs). Calibrated pixels are stored as float32, so they are compared with colour-hdri's
float64 result at float32 precision: relative error <= 2^-24 (half an ulp) plus 1e-9, and
in addition each stored value must be within one float32 ulp of float32(colour-hdri).

Radiance .hdr files are decoded with imagecodecs (an RGBE decoder independent of the Rust
`image` crate luxcheck uses); EXR files with the OpenEXR bindings.

Usage: python scripts/crosscheck_colour_hdri.py [--luxcheck target/release/luxcheck] [section ...]
Exit status: 0 when every row is within tolerance, 1 otherwise, 2 on a usage/setup error.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore")  # colour's optional-dependency notices

import colour  # noqa: E402
import colour_hdri  # noqa: E402
from colour_hdri.calibration.absolute_luminance import (  # noqa: E402
    absolute_luminance_calibration_Lagarde2016,
    upper_hemisphere_illuminance_Lagarde2016,
)
from colour_hdri.exposure.dsc import q_factor  # noqa: E402
from luxcheck_common import default_luxcheck, luxcheck_json, read_exr, require_luxcheck, shared_dir, write_exr  # noqa: E402

SCALAR_TOL = 1e-9
F32_HALF_ULP = 2.0**-24
PIXEL_TOL = F32_HALF_ULP + 1e-9


class Table:
    """Collects (section, case, reference, luxcheck, relative error, tolerance) rows."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, str, float, float, float, float]] = []

    def add(self, section: str, case: str, reference: float, got: float, tol: float = SCALAR_TOL,
            rel: float | None = None) -> None:
        if rel is None:
            rel = relative_error(got, reference)
        self.rows.append((section, case, float(reference), float(got), float(rel), tol))

    def failures(self) -> list[tuple]:
        return [r for r in self.rows if not (r[4] <= r[5])]

    def print(self) -> None:
        header = f"{'section':<12} {'case':<58} {'colour-hdri':>23} {'luxcheck':>23} {'rel. error':>10} {'tolerance':>9}"
        print(header)
        print("-" * len(header))
        for section, case, ref, got, rel, tol in self.rows:
            flag = "" if rel <= tol else "  FAIL"
            print(f"{section:<12} {case[:58]:<58} {ref:>23.16g} {got:>23.16g} {rel:>10.2e} {tol:>9.1e}{flag}")


def relative_error(got: float, reference: float) -> float:
    if reference == 0.0:
        return 0.0 if got == 0.0 else float("inf")
    return abs(got / reference - 1.0)


def run_json(luxcheck: str, *args: str) -> dict:
    return luxcheck_json(luxcheck, ["--json", *args])


# ---------------------------------------------------------------------------- exposure


def random_exposures(n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        focal_length_mm = float(rng.choice([8, 14, 24, 35, 50, 85, 135, 200, 400]))
        case = {
            "luminance": float(10 ** rng.uniform(-2, 9)),
            "f_number": float(rng.choice([1.4, 2, 2.8, 4, 5.6, 8, 11, 16, 22]) * rng.uniform(0.95, 1.05)),
            "exposure_time": float(10 ** rng.uniform(np.log10(1 / 8000), np.log10(30))),
            "iso": float(rng.choice([50, 100, 200, 400, 800, 1600, 3200, 6400, 12800])),
            "focal_length_mm": focal_length_mm,
            "flare": float(rng.uniform(0, 0.01)) if k % 3 == 0 else 0.0,
            "transmission": float(rng.uniform(0.5, 1.0)),
            "vignetting": float(rng.uniform(0.5, 1.0)),
            "off_axis_deg": float(rng.uniform(0, 45)),
        }
        if k % 4 == 3:
            case["image_distance_m"] = float(focal_length_mm / 1000 * rng.uniform(1.0, 1.2))
        else:
            case["focus_distance_m"] = float(focal_length_mm / 1000 * rng.uniform(1.5, 20000))
        cases.append(case)
    return cases


def check_exposure(luxcheck: str, table: Table, n: int = 40, seed: int = 12232) -> None:
    for k, c in enumerate(random_exposures(n, seed)):
        F = c["focal_length_mm"] / 1000.0
        args = [
            "expose",
            "--luminance", repr(c["luminance"]),
            "--f-number", repr(c["f_number"]),
            "--exposure-time", repr(c["exposure_time"]),
            "--iso", repr(c["iso"]),
            "--focal-length-mm", repr(c["focal_length_mm"]),
            "--flare-lx-s", repr(c["flare"]),
            "--transmission", repr(c["transmission"]),
            "--vignetting", repr(c["vignetting"]),
            "--off-axis-deg", repr(c["off_axis_deg"]),
        ]
        if "image_distance_m" in c:
            i = c["image_distance_m"]
            args += ["--image-distance-m", repr(i)]
        else:
            u = c["focus_distance_m"]
            i = 1.0 / (1.0 / F - 1.0 / u)  # thin lens, as ISO 12232 / colour-hdri's default
            args += ["--focus-distance-m", repr(u)]
        out = run_json(luxcheck, *args)
        L, A, t, S = c["luminance"], c["f_number"], c["exposure_time"], c["iso"]
        lens = dict(T=c["transmission"], f_v=c["vignetting"], theta=c["off_axis_deg"])
        ev100 = float(colour_hdri.exposure_value_100(A, t, S))
        reference = {
            "q": float(q_factor(**lens)),
            "image_distance_m": i,
            "focal_plane_exposure_lx_s": float(colour_hdri.focal_plane_exposure(L, A, t, F, i, c["flare"], **lens)),
            "normalised_exposure": float(
                colour_hdri.saturation_based_speed_focal_plane_exposure(L, A, t, S, F, i, c["flare"], **lens)
            ),
            "ev100": ev100,
            "lagarde2014_scale": float(colour_hdri.photometric_exposure_scale_factor_Lagarde2014(ev100, **lens)),
            "average_luminance_cd_m2": float(colour_hdri.average_luminance(A, t, S)),
            "average_illuminance_lx": float(colour_hdri.average_illuminance(A, t, S)),
        }
        label = f"#{k} f/{A:.3g} {t:.3g}s ISO{S:g} {c['focal_length_mm']:g}mm"
        for key, ref in reference.items():
            table.add("exposure", f"{label} {key}", ref, out[key])
        # Saturation luminance has no colour-hdri function: its defining property is that
        # colour-hdri's H_SBS of it is exactly 1 (skipped when flare alone saturates).
        if out["saturation_luminance_cd_m2"] > 0:
            h_sat = float(colour_hdri.saturation_based_speed_focal_plane_exposure(
                out["saturation_luminance_cd_m2"], A, t, S, F, i, c["flare"], **lens))
            table.add("exposure", f"{label} H_SBS(saturation_luminance)", 1.0, h_sat)


# ---------------------------------------------------------------------------- images


def pattern(h: int, w: int) -> np.ndarray:
    j, k, c = np.meshgrid(np.arange(h), np.arange(w), np.arange(3), indexing="ij")
    return 1 + 0.5 * np.sin(2 * np.pi * k / w) + 0.25 * np.cos(np.pi * j / h) + 0.1 * c


def synthetic_images(seed: int = 2016) -> list[tuple[str, np.ndarray]]:
    """float32 arrays: the oracle's pattern, seeded random skies, one sun, non-2:1 shapes."""
    rng = np.random.default_rng(seed)
    images = []
    for h, w in [(3, 6), (15, 30), (16, 32), (64, 128), (257, 514)]:
        images.append((f"pattern {h}x{w}", pattern(h, w)))
    for h, w in [(16, 32), (101, 202), (512, 1024), (100, 300), (64, 32)]:
        images.append((f"lognormal {h}x{w}", rng.lognormal(0.0, 1.5, size=(h, w, 3))))
    sun = rng.uniform(0.01, 0.1, size=(128, 256, 3))
    sun[20, 77] = [4.0e5, 3.8e5, 3.5e5]
    images.append(("sun 128x256", sun))
    return [(name, a.astype(np.float32)) for name, a in images]


def read_exr_rgb(path: Path) -> np.ndarray:
    return read_exr(path, dtype=np.float32)


def read_hdri(path: Path) -> np.ndarray:
    if path.suffix.lower() == ".exr":
        return read_exr_rgb(path)
    import imagecodecs

    return imagecodecs.imread(str(path)).astype(np.float32)[..., :3]


def real_images() -> list[tuple[str, Path]]:
    hdri = shared_dir("data/hdri")
    if hdri is None:
        print("SKIP real HDRIs: ../shared/data/hdri not found (set LUXCHECK_SHARED)")
        return []
    files = sorted(hdri.glob("polyhaven-1k/*.hdr")) + sorted(hdri.glob("openexr-ilm/*.exr")) + [hdri / "spot1Lux.hdr"]
    return [(str(p.relative_to(hdri)), p) for p in files if p.exists()]


def all_inputs(workdir: Path) -> list[tuple[str, Path, np.ndarray]]:
    inputs = []
    for name, rgb in synthetic_images():
        path = workdir / (name.replace(" ", "_") + ".exr")
        write_exr(path, rgb)
        inputs.append((name, path, rgb))
    for name, path in real_images():
        inputs.append((name, path, read_hdri(path)))
    return inputs


COLOURSPACES = [("sRGB", "sRGB"), ("ACEScg", "ACEScg")]


def check_hemisphere(luxcheck: str, table: Table, inputs) -> None:
    for name, path, rgb in inputs:
        for cs_name, cs_flag in COLOURSPACES:
            if cs_name != "sRGB" and not name.startswith(("pattern", "lognormal 16")):
                continue  # one colourspace is enough for the rest
            reference = float(upper_hemisphere_illuminance_Lagarde2016(
                rgb.astype(np.float64), colour.RGB_COLOURSPACES[cs_name]))
            out = run_json(luxcheck, "illuminance", str(path), "--method", "lagarde2016", "--colourspace", cs_flag)
            table.add("hemisphere", f"{name} {cs_name} E_v", reference, out["illuminance_lux"])


def check_calibration(luxcheck: str, table: Table, inputs, workdir: Path, lux: float = 12000.0) -> None:
    for name, path, rgb in inputs:
        rgb64 = rgb.astype(np.float64)
        E = float(upper_hemisphere_illuminance_Lagarde2016(rgb64))
        if not E > 0:
            continue  # colour-hdri would divide by zero; luxcheck refuses (tested in Rust)
        output = workdir / "calibrated.exr"
        out = run_json(luxcheck, "calibrate", str(path), "--lux", repr(lux), "--method", "lagarde2016",
                       "-o", str(output))
        table.add("calibration", f"{name} illuminance_before", E, out["illuminance_before_lux"])
        table.add("calibration", f"{name} scale", lux / E, out["scale"])
        reference = absolute_luminance_calibration_Lagarde2016(rgb64, lux)
        stored = read_exr_rgb(output)
        if stored.shape != reference.shape:
            table.add("calibration", f"{name} shape {stored.shape}", 1.0, float("inf"))
            continue
        nonzero = reference != 0
        rel = np.zeros_like(reference)
        rel[nonzero] = np.abs(stored[nonzero].astype(np.float64) / reference[nonzero] - 1.0)
        rel[~nonzero] = np.where(stored[~nonzero] == 0, 0.0, np.inf)
        worst = np.unravel_index(np.argmax(rel), rel.shape)
        table.add("calibration", f"{name} pixels (worst, f32 storage)", float(reference[worst]),
                  float(stored[worst]), tol=PIXEL_TOL, rel=float(rel[worst]))
        ulps = np.abs(stored.view(np.int32).astype(np.int64)
                      - reference.astype(np.float32).view(np.int32).astype(np.int64))
        table.add("calibration", f"{name} pixels > 1 f32 ulp from colour-hdri", 0.0, float((ulps > 1).sum()),
                  tol=0.0, rel=float((ulps > 1).sum()))


# ---------------------------------------------------------------------------- main

SECTIONS = ("exposure", "hemisphere", "calibration")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--luxcheck", default=default_luxcheck(),
                        help="luxcheck binary (default: target/release/luxcheck)")
    parser.add_argument("sections", nargs="*", metavar="SECTION",
                        help=f"sections to run: {', '.join(SECTIONS)} (default: all)")
    args = parser.parse_args()
    unknown = [s for s in args.sections if s not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)}: choose from {', '.join(SECTIONS)}")
    sections = args.sections or list(SECTIONS)
    require_luxcheck(args.luxcheck)

    started = time.perf_counter()
    table = Table()
    with tempfile.TemporaryDirectory(prefix="luxcheck-crosscheck-") as tmp:
        workdir = Path(tmp)
        if "exposure" in sections:
            check_exposure(args.luxcheck, table)
        if "hemisphere" in sections or "calibration" in sections:
            inputs = all_inputs(workdir)
            if "hemisphere" in sections:
                check_hemisphere(args.luxcheck, table, inputs)
            if "calibration" in sections:
                check_calibration(args.luxcheck, table, inputs, workdir)
    table.print()
    failures = table.failures()
    scalar = [r for r in table.rows if r[5] == SCALAR_TOL]
    worst = max(scalar, key=lambda r: r[4]) if scalar else None
    print()
    print(f"{len(table.rows)} rows, {len(failures)} beyond tolerance, {time.perf_counter() - started:.1f} s")
    if worst:
        print(f"worst scalar relative error: {worst[4]:.3e} ({worst[0]}: {worst[1]})")
    pixel_rows = [r for r in table.rows if r[5] == PIXEL_TOL]
    if pixel_rows:
        print(f"worst calibrated-pixel relative error: {max(r[4] for r in pixel_rows):.3e} "
              f"(float32 storage bound {F32_HALF_ULP:.3e})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
