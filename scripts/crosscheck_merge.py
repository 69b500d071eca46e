#!/usr/bin/env python3
"""Cross-check `luxcheck merge --mode compat` against colour-hdri's `image_stack_to_HDRI`.

Cases (every weighting function on each):
  * frobisher: colour-hdri's 3-JPEG bracket (f/8, ISO 100, 1/8 s, 1 s, 8 s), sRGB decoding.
    Both sides get the *same decoded pixels*: the JPEGs are decoded once with Pillow (what
    colour-hdri's imageio reader uses) and written as lossless PNGs that luxcheck reads.
    A separate informational row merges the JPEGs directly (zune-jpeg vs libjpeg-turbo).
  * frobisher with the response recovered from the frames on both sides
    (`camera_response_functions_Debevec1997` vs `luxcheck merge --response debevec1997`).
  * synthetic 8-bit stacks with an hdrgen-style polynomial camera response (`.rsp`), applied
    by colour-hdri as `camera_response_functions` sampled at 256 levels (exact at 8-bit codes).
  * synthetic linear float EXR stacks (response linear).

Pass criterion: max |luxcheck − colour-hdri| / |colour-hdri| ≤ 1e-6 over all pixels/channels
(luxcheck writes float32 EXR: 6e-8 rounding; everything else is float64 on both sides).
Exit 1 beyond tolerance, 0 when all pass; skips (exit 0) when ../shared/data is absent
for the frobisher case only.

Usage: scripts/crosscheck_merge.py [--luxcheck target/release/luxcheck]
"""

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402
from PIL import Image as PILImage  # noqa: E402

import colour  # noqa: E402
from colour_hdri import ImageStack, image_stack_to_HDRI  # noqa: E402
from colour_hdri.calibration import camera_response_functions_Debevec1997  # noqa: E402
from colour_hdri.generation import (  # noqa: E402
    double_sigmoid_anchored_function,
    hat_function,
    normal_distribution_function,
    weighting_function_Debevec1997,
)
from colour_hdri.utilities import Image, Metadata  # noqa: E402
from colour_hdri.utilities.image import _luminance_average_key  # noqa: E402
from luxcheck_common import default_luxcheck, luxcheck_json, read_exr, require_luxcheck, write_exr  # noqa: E402
from luxcheck_common import shared_dir  # noqa: E402

TOLERANCE = 1e-6
WEIGHTINGS = {
    "debevec1997": weighting_function_Debevec1997,
    "hat": hat_function,
    "normal": normal_distribution_function,
    "double-sigmoid": double_sigmoid_anchored_function,
}


def colour_hdri_merge(frames, exposures, weighting, cctf=None, crfs=None):
    """frames: float arrays as read (before decoding); exposures: (N, t, S) per frame."""
    stack = ImageStack()
    for data, (n, t, s) in zip(frames, exposures):
        decoded = cctf(data) if cctf is not None else data
        stack.append(Image(None, np.array(decoded, dtype=np.float64), Metadata(n, t, s)))
    # The key ImageStack.from_files sorts by: 1 / average_luminance (darkest first).
    stack.sort(_luminance_average_key)
    return image_stack_to_HDRI(stack, WEIGHTINGS[weighting], crfs)


def luxcheck_merge(binary, files, out, weighting, response, exposures):
    """``luxcheck merge --mode compat`` of ``files`` into ``out``; returns the merged pixels."""
    args = ["--json", "merge", *files, "-o", out, "--mode", "compat", "--weighting", weighting, "--response", response]
    if exposures:  # otherwise luxcheck reads EXIF
        args += ["--f-number", ",".join(str(e[0]) for e in exposures),
                 "--exposure-time", ",".join(repr(e[1]) for e in exposures),
                 "--iso", ",".join(str(e[2]) for e in exposures)]
    luxcheck_json(binary, args)
    return read_exr(out)


def rel_err(ours, ref):
    return float(np.max(np.abs(ours - ref) / np.maximum(np.abs(ref), 1e-300)))


def write_png8(path, codes):
    PILImage.fromarray(codes.astype(np.uint8), "RGB").save(path)


def synthetic_scene(rng, h=48, w=64):
    # Log-uniform radiance over 6 decades plus a few very bright and very dark pixels.
    x = 10 ** rng.uniform(-3, 3, size=(h, w, 3))
    x[0, :4] = 1e6
    x[1, :4] = 1e-7
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--luxcheck", default=default_luxcheck())
    args = ap.parse_args()
    binary = require_luxcheck(args.luxcheck)
    rows = []  # (case, weighting, max rel error, gated)
    rng = np.random.default_rng(20261214)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # --- frobisher -------------------------------------------------------------------
        fro = shared_dir("data/brackets/frobisher/frobisher_001")
        if fro is not None:
            jpgs = [fro / f"IMG_26{i:02d}.jpg" for i in (0, 1, 2)]
            exposures = [(8.0, 0.125, 100.0), (8.0, 1.0, 100.0), (8.0, 8.0, 100.0)]
            codes = [np.asarray(PILImage.open(p).convert("RGB")) for p in jpgs]
            pngs = []
            for p, c in zip(jpgs, codes):
                q = tmp / (p.stem + ".png")
                write_png8(q, c)
                pngs.append(q)
            frames = [c / 255.0 for c in codes]
            for wname in WEIGHTINGS:
                ref = colour_hdri_merge(frames, exposures, wname, cctf=colour.models.eotf_sRGB)
                ours = luxcheck_merge(binary, pngs, tmp / "fro.exr", wname, "srgb", exposures)
                rows.append(("frobisher (same decoded pixels)", wname, rel_err(ours, ref), True))
            # Response recovered from the frames (camera_response_functions_Debevec1997), then the
            # merge with those CRFs, on both sides.
            stack = ImageStack()
            for data, (n, t, s_) in zip(frames, exposures):
                stack.append(Image(None, np.array(data, dtype=np.float64), Metadata(n, t, s_)))
            stack.sort(_luminance_average_key)
            crfs = camera_response_functions_Debevec1997(stack)
            for wname in WEIGHTINGS:
                ref = colour_hdri_merge(frames, exposures, wname, crfs=crfs)
                ours = luxcheck_merge(binary, pngs, tmp / "fro_crf.exr", wname, "debevec1997", exposures)
                rows.append(("frobisher, response recovered (Debevec 1997)", wname, rel_err(ours, ref), True))
            ref = colour_hdri_merge(frames, exposures, "debevec1997", cctf=colour.models.eotf_sRGB)
            ours = luxcheck_merge(binary, jpgs, tmp / "froj.exr", "debevec1997", "srgb", [])
            diff = np.abs(ours - ref) / ref
            rows.append((f"frobisher JPEGs decoded by each (info: median {np.median(diff):.1e}, p99 {np.percentile(diff, 99):.1e})",
                         "debevec1997", rel_err(ours, ref), False))
        else:
            print("SKIP frobisher case: ../shared/data/brackets/frobisher/frobisher_001 not found (set LUXCHECK_SHARED)")

        # --- synthetic 8-bit with a polynomial camera response ------------------------------
        rsp = tmp / "synthetic.rsp"
        coeffs = [[2.48363666666666, -2.57911666666665, 1.00832766666665, 0.0852399666666787, 0.00191103299999811],
                  [0.3, 0.7, 0.0], [1.2, -0.5, 0.3, 0.0]]
        rsp.write_text("".join(f"{len(c) - 1} " + " ".join(repr(v) for v in c) + "\n" for c in coeffs))
        samples = np.linspace(0, 1, 256)
        crfs = np.stack([np.polyval(c, samples) for c in coeffs], axis=-1)
        scene = synthetic_scene(rng)
        exposures = [(4.0, t, 100.0) for t in (1 / 1000, 1 / 125, 1 / 15, 0.5, 4.0)]
        order = rng.permutation(len(exposures))  # luxcheck must sort them itself
        files, frames8 = [], []
        for k in order:
            n, t, s = exposures[k]
            lin = np.clip(scene * t * s / (12.5 * n * n), 0, 1)
            # Invert the response numerically onto the 8-bit code grid (nearest code).
            codes = np.stack([np.abs(crfs[None, :, c] - lin[..., c].reshape(-1, 1)).argmin(1).reshape(lin.shape[:2])
                              for c in range(3)], axis=-1)
            q = tmp / f"syn8_{k}.png"
            write_png8(q, codes)
            files.append(q)
            frames8.append(codes / 255.0)
        exp_in_file_order = [exposures[k] for k in order]
        for wname in WEIGHTINGS:
            ref = colour_hdri_merge(frames8, exp_in_file_order, wname, crfs=crfs)
            ours = luxcheck_merge(binary, files, tmp / "syn8.exr", wname, str(rsp), exp_in_file_order)
            rows.append(("synthetic 8-bit, polynomial CRF", wname, rel_err(ours, ref), True))

        # --- synthetic linear float EXR ------------------------------------------------------
        files, framesf = [], []
        for k, (n, t, s) in enumerate(exposures):
            lin = np.clip(scene * t * s / (12.5 * n * n), 0, 1.2).astype(np.float32)
            q = tmp / f"synf_{k}.exr"
            write_exr(q, lin)
            files.append(q)
            framesf.append(lin.astype(np.float64))
        for wname in WEIGHTINGS:
            ref = colour_hdri_merge(framesf, exposures, wname)
            ours = luxcheck_merge(binary, files, tmp / "synf.exr", wname, "linear", exposures)
            rows.append(("synthetic float EXR, linear", wname, rel_err(ours, ref), True))

    width = max(len(r[0]) for r in rows)
    print(f"{'case':<{width}}  {'weighting':<15} {'max rel err':>12}  result")
    failed = 0
    for case, wname, err, gated in rows:
        ok = err <= TOLERANCE
        failed += gated and not ok
        verdict = ("pass" if ok else "FAIL") if gated else "info"
        print(f"{case:<{width}}  {wname:<15} {err:>12.3e}  {verdict}")
    print(f"tolerance {TOLERANCE:g} relative; {failed} gated row(s) beyond it")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
