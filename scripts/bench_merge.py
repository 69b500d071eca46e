#!/usr/bin/env python3
"""Benchmark: merge 7 generated frames of 4000x6000x3 (8-bit sRGB PNG, 1-stop bracket,
f/8, ISO 100, 1/1000 s ... 1/15 s) with luxcheck (compat and robust modes) and with
colour-hdri's `image_stack_to_HDRI` (imageio read + sRGB decoding + Debevec weights), in the
same run, on the same files. Each run is a separate process measured by `/usr/bin/time -v`
(wall time and peak RSS). Prints a table and one JSON line; exits 1 if luxcheck misses its
targets (>= 15x faster than colour-hdri in compat mode, <= 2 GiB peak RSS in both modes).

Heavy (several GB for colour-hdri, a few minutes): run it on purpose, not in CI.

Usage: scripts/bench_merge.py [--luxcheck target/release/luxcheck] [--keep DIR] [--size 4000x6000]
                              [--baseline OLD_BINARY]
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

from luxcheck_common import default_luxcheck, read_exr, require_luxcheck  # noqa: E402

TIMES = [1 / 1000, 1 / 500, 1 / 250, 1 / 125, 1 / 60, 1 / 30, 1 / 15]
N, ISO = 8.0, 100.0


def generate(dir_: Path, h: int, w: int):
    import numpy as np
    from PIL import Image

    rng = np.random.default_rng(1997)
    y = np.linspace(0, 1, h, dtype=np.float32)[:, None]
    x = np.linspace(0, 1, w, dtype=np.float32)[None, :]
    # Average-luminance units (cd/m^2 for K = 12.5): a sky-to-ground gradient over ~10 stops,
    # texture, and a small very bright "sun" that clips in every frame.
    scene = 2.0 ** (12.5 - 10 * y + 0.8 * np.sin(23 * x) * np.cos(17 * y)).astype(np.float32)
    scene = scene * (1 + 0.2 * rng.random((h, w), dtype=np.float32))
    sun = (x - 0.7) ** 2 + (y - 0.15) ** 2 < 0.0004
    scene[sun] = 2.0**24
    tint = np.array([1.0, 0.9, 0.8], dtype=np.float32)
    files = []
    for k, t in enumerate(TIMES):
        a = N * N / t / ISO * 12.5
        lin = np.clip(scene[..., None] * tint / a, 0, 1)
        enc = np.where(lin <= 0.0031308, lin * 12.92, 1.055 * np.power(lin, 1 / 2.4) - 0.055)
        codes = np.round(enc * 255).astype(np.uint8)
        p = dir_ / f"frame{k}.png"
        Image.fromarray(codes, "RGB").save(p, compress_level=1)
        files.append(p)
        del lin, enc, codes
    return files


def colour_hdri_merge(files, out):
    """Runs in a child process (timed from outside)."""
    import numpy as np
    import imageio.v3 as iio
    import colour
    from colour_hdri import ImageStack, image_stack_to_HDRI
    from colour_hdri.utilities import Image, Metadata
    from colour_hdri.utilities.image import _luminance_average_key

    start = time.perf_counter()
    stack = ImageStack()
    for p, t in zip(files, TIMES):
        data = colour.models.eotf_sRGB(iio.imread(p) / 255.0)
        stack.append(Image(str(p), data, Metadata(N, t, ISO)))
    stack.sort(_luminance_average_key)
    hdr = image_stack_to_HDRI(stack)
    seconds = time.perf_counter() - start
    np.save(out, hdr[::97, ::89].astype(np.float32))  # a sparse sample, to check agreement
    Path(str(out) + ".json").write_text(json.dumps({"read_merge_seconds": seconds}))


def timed(cmd):
    """(wall seconds, peak RSS GiB, stdout) of one process under /usr/bin/time -v."""
    proc = subprocess.run(["/usr/bin/time", "-v", *map(str, cmd)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed: {proc.stderr[-2000:]}")
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", proc.stderr)
    h, m, s = wall.groups()
    seconds = (int(h) if h else 0) * 3600 + int(m) * 60 + float(s)
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    return seconds, rss_kb / 1024**2, proc.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--luxcheck", default=default_luxcheck())
    ap.add_argument("--keep", help="keep generated frames in this folder")
    ap.add_argument("--size", default="4000x6000", help="HxW of the frames")
    ap.add_argument("--baseline", help="another luxcheck binary (e.g. an older build) whose robust mode is timed in the same run")
    ap.add_argument("--generate-only", action="store_true", help="write the frames to --keep and stop")
    ap.add_argument("--colour-hdri-child", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.colour_hdri_child:
        *files, out = args.colour_hdri_child
        colour_hdri_merge([Path(f) for f in files], out)
        return 0
    h, w = map(int, args.size.split("x"))
    binary = require_luxcheck(args.luxcheck)
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_merge_"))
    tmp.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    files = sorted(tmp.glob("frame*.png"))
    if len(files) != len(TIMES):
        files = generate(tmp, h, w)
    print(f"{len(files)} frames of {h}x{w}x3 in {tmp} (generated/found in {time.time() - t0:.1f} s)")
    if args.generate_only:
        return 0
    exp = ["--f-number", str(N), "--exposure-time", ",".join(repr(t) for t in TIMES), "--iso", str(ISO)]
    rows = {}  # name -> (process wall s, peak RSS GiB, read+merge s)
    for mode in ("compat", "robust"):
        out = tmp / f"luxcheck-{mode}.exr"
        wall, rss, stdout = timed([binary, "--json", "merge", *files, "-o", out, "--mode", mode, "--response", "srgb", *exp])
        j = json.loads(stdout)
        rows[f"luxcheck {mode}"] = (wall, rss, j["read_seconds"] + j["merge_seconds"], j["write_seconds"])
    if args.baseline:
        out = tmp / "baseline-robust.exr"
        wall, rss, stdout = timed([args.baseline, "--json", "merge", *files, "-o", out, "--mode", "robust", "--response", "srgb", *exp])
        j = json.loads(stdout)
        rows["baseline robust"] = (wall, rss, j["read_seconds"] + j["merge_seconds"], j["write_seconds"])
        import numpy as np

        # Pixels compared bit for bit (headers may differ, e.g. in the recorded output name).
        base, ours = (read_exr(tmp / f, dtype=np.float32) for f in ("baseline-robust.exr", "luxcheck-robust.exr"))
        same = np.array_equal(base.view(np.uint32), ours.view(np.uint32))
        print(f"baseline robust pixels bit-identical to luxcheck robust: {same}")
    ref = tmp / "colour-hdri-sample.npy"
    wall, rss, _ = timed([sys.executable, __file__, "--colour-hdri-child", *files, ref])
    inner = json.loads(Path(str(ref) + ".json").read_text())["read_merge_seconds"]
    rows["colour-hdri image_stack_to_HDRI"] = (wall, rss, inner, 0.0)

    # Agreement of the compat output with colour-hdri on the sampled pixels.
    import numpy as np

    ours = read_exr(tmp / "luxcheck-compat.exr", dtype=np.float32)[::97, ::89].astype(np.float64)
    theirs = np.load(ref).astype(np.float64)
    agreement = float(np.max(np.abs(ours - theirs) / np.abs(theirs)))

    base = rows["colour-hdri image_stack_to_HDRI"]
    print(f"{'run':<32} {'read+merge s':>12} {'speed-up':>9} {'process s':>10} {'EXR write s':>11} {'peak RSS GiB':>13} {'RSS ratio':>10}")
    for name, (wall, rss, inner, write) in rows.items():
        print(f"{name:<32} {inner:>12.2f} {base[2] / inner:>8.1f}x {wall:>10.2f} {write:>11.2f} {rss:>13.3f} {base[1] / rss:>9.1f}x")
    print(f"(process s includes interpreter start-up / EXR writing; colour-hdri writes nothing)")
    print(f"compat vs colour-hdri on sampled pixels: max relative difference {agreement:.2e}")
    report = {name: {"read_merge_seconds": inner, "process_seconds": wall, "exr_write_seconds": write, "peak_rss_gib": rss}
              for name, (wall, rss, inner, write) in rows.items()}
    report.update({"frames": len(files), "height": h, "width": w, "compat_max_rel_diff": agreement,
                   "cpus": os.cpu_count(), "load_average": os.getloadavg()})
    print(json.dumps(report))
    base_t = base[2]
    ok = base_t / rows["luxcheck compat"][2] >= 15 and all(rows[f"luxcheck {m}"][1] <= 2.0 for m in ("compat", "robust"))
    if not args.keep:
        for p in list(tmp.iterdir()):
            p.unlink()
        tmp.rmdir()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
