#!/usr/bin/env python3
"""Cross-check luxcheck's EXR writer against the OpenEXR library (Python OpenEXR 3.5), in every
compression luxcheck writes (none, rle, zips, zip, piz).

luxcheck makes the NONE, ZIPS and ZIP blocks itself (OpenEXR's byte-split + delta predictor,
deflated by libdeflate; src/image/exr_write.rs `scanline_chunks`); RLE and PIZ come from the
`exr` crate's compressors. This script checks that OpenEXR reads those files back
bit-identically:

1. numpy makes random float32 pixels (for the half case: values already exactly
   representable as half), written by OpenEXR as an uncompressed float EXR;
2. `luxcheck illuminance` gives that image's illuminance E, and
   `luxcheck calibrate --lux E --compression C` rescales it by E / E = 1 exactly and writes an
   EXR (float, or `--half`) in compression C;
3. OpenEXR reads the output: its compression must be C, the channels B, G, R of the expected
   pixel type, chromaticities present, and every sample bit-identical to the input.

Pixels: random floats in [1e-3, 10], and at 601×401 also a smooth gradient with a black lower
half (which every compression shrinks). Sizes: 601×401 (many blocks, last one partial), 17×3
(one partial block), 2×1 (1×1 has no
upper-hemisphere illuminance to calibrate against; tests/exr_write.rs covers 1×1). The
illuminance method is `exact` for 2:1 images, else `lagarde2016`.

Exit 1 on any mismatch, 0 when all pass.

Usage: scripts/crosscheck_exr_write.py [--luxcheck target/release/luxcheck]
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import OpenEXR

from luxcheck_common import default_luxcheck, luxcheck_json, require_luxcheck
SIZES = [(601, 401), (17, 3), (2, 1)]
COMPRESSIONS = {
    "none": OpenEXR.NO_COMPRESSION,
    "rle": OpenEXR.RLE_COMPRESSION,
    "zips": OpenEXR.ZIPS_COMPRESSION,
    "zip": OpenEXR.ZIP_COMPRESSION,
    "piz": OpenEXR.PIZ_COMPRESSION,
}


def run(cmd):
    """``cmd`` = [luxcheck, arguments…] with ``--json``: its JSON object (raises when it fails)."""
    return luxcheck_json(cmd[0], cmd[1:])


def check(binary, tmp, width, height, half, compression, rng, smooth=False):
    if smooth:
        # A sky-like gradient with a black lower half: every compression shrinks it, so the
        # compressed path (not the stored-raw fallback) is what OpenEXR reads back.
        y, x = np.mgrid[0:height, 0:width].astype(np.float32)
        pixels = np.stack([(1 + 0.01 * x + 0.02 * y) * (c + 1) / 3 for c in range(3)], axis=-1).astype(np.float32)
        pixels[height // 2:] = 0
    else:
        pixels = (rng.random((height, width, 3)) * 10 + 1e-3).astype(np.float32)
    if half:
        pixels = pixels.astype(np.float16).astype(np.float32)
    kind = "smooth" if smooth else "random"
    src = tmp / f"in_{kind}_{width}x{height}.exr"
    out = tmp / f"out_{kind}_{width}x{height}_{'half' if half else 'float'}_{compression}.exr"
    OpenEXR.File({"compression": OpenEXR.NO_COMPRESSION}, {"RGB": pixels}).write(str(src))
    method = "exact" if width == 2 * height else "lagarde2016"
    lux = run([binary, "illuminance", str(src), "--method", method, "--json", "-q"])["illuminance_lux"]
    cmd = [binary, "calibrate", str(src), "--method", method, "--lux", repr(lux), "-o", str(out), "--compression", compression, "--json", "-q"]
    run(cmd + (["--half"] if half else []))

    problems = []
    f = OpenEXR.File(str(out), separate_channels=True)
    header = f.header()
    if header.get("compression") != COMPRESSIONS[compression]:
        problems.append(f"compression {header.get('compression')}, expected {compression}")
    if "chromaticities" not in header:
        problems.append("no chromaticities attribute")
    channels = f.channels()
    if sorted(channels) != ["B", "G", "R"]:
        problems.append(f"channels {sorted(channels)}, expected B, G, R")
    else:
        want = np.float16 if half else np.float32
        for c, name in enumerate("RGB"):
            got = channels[name].pixels
            if got.dtype != want:
                problems.append(f"{name} is {got.dtype}, expected {np.dtype(want)}")
                continue
            expected = pixels[:, :, c].astype(want)
            bits = np.uint16 if half else np.uint32
            if got.shape != expected.shape or not np.array_equal(got.view(bits), expected.view(bits)):
                n = int(np.sum(got.view(bits) != expected.view(bits))) if got.shape == expected.shape else -1
                problems.append(f"{name}: {n} sample(s) differ")
    label = f"{kind} {width}×{height} {'half' if half else 'float'} {compression}"
    print(f"{label:29} {'ok' if not problems else 'FAIL: ' + '; '.join(problems)}")
    return not problems


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--luxcheck", default=default_luxcheck())
    args = ap.parse_args()
    require_luxcheck(args.luxcheck)
    rng = np.random.default_rng(20261216)
    ok = True
    with tempfile.TemporaryDirectory() as d:
        for width, height in SIZES:
            for half in (False, True):
                for compression in COMPRESSIONS:
                    ok &= check(args.luxcheck, Path(d), width, height, half, compression, rng)
                    if (width, height) == SIZES[0]:
                        ok &= check(args.luxcheck, Path(d), width, height, half, compression, rng, smooth=True)
    print("exr write cross-check:", "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
