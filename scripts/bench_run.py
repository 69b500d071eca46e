#!/usr/bin/env python3
"""Benchmark of issue 12: `luxcheck run` on a realistic capture (an 8192x4096 ZIP EXR and two
6000x4000 DNGs, made by `luxcheck synth`) against baselines measured in the same run:

* the **read floor** - rawpy decoding both DNGs (`raw_image` copied out) plus OpenEXR reading
  the HDRI's R, G, B into numpy, in one Python process (interpreter start-up excluded, which
  favours the baseline);
* the **independent Python pipeline** - `scripts/crosscheck_harness.py` (issue 11) computing
  every row of the same capture with numpy/rawpy/colour-hdri (its "independent chain" seconds,
  reading luxcheck's results.csv so that luxcheck is not run twice);
* `luxcheck illuminance` / `calibrate` of the HDRI rewritten as an uncompressed RGB f32 EXR,
  against OpenEXR reading that file and OpenEXR + colour-hdri's
  `upper_hemisphere_illuminance_Lagarde2016` on it; `calibrate` writes its output once with
  `--compression none` and once with the default ZIP.

Every luxcheck measurement is a separate process under `/usr/bin/time` (wall seconds, peak
RSS). Each measurement is repeated `--repeat` times, interleaved with its baseline, and the
median is reported with the 1-minute load average before it (the machine is shared: compare
ratios, not seconds). Prints a table and writes one JSON object (`--json-out`). Exits 1 if a
target is missed (issue 21: run <= 3x the read floor, peak RSS <= 1.2 GB, calibrate
--compression none <= 2x and ZIP <= 4x the read of the uncompressed file; issue 12: >= 10x the
independent pipeline, illuminance <= 2x the read of the uncompressed file, >= 10x OpenEXR +
colour-hdri, peak RSS <= 150 MB).

Heavy (a 50 MB EXR, 96 MB of DNGs, minutes): run it on purpose, not in CI.

Usage: scripts/bench_run.py [--luxcheck target/release/luxcheck] [--data target/bench-data/c8k] [--repeat 3]
                            [--skip-python-pipeline] [--json-out FILE]
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

from luxcheck_common import REPO, default_luxcheck, read_exr, run_luxcheck, write_exr  # noqa: E402

SYNTH = ["--scene", "cie-clear", "--height", "4096", "--view", "0,10,0", "--view", "120,30,0",
         "--frame-size", "6000,4000"]


def load():
    return os.getloadavg()[0]


CPU = {}


def timed(cmd, name=None):
    """(wall s, peak RSS MB, stdout) of one process under /usr/bin/time; its CPU seconds
    (user + system) are appended to CPU[name] (default: the subcommand)."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as tf:
        proc = subprocess.run(["/usr/bin/time", "-f", "%e %M %U %S", "-o", tf.name, *cmd], capture_output=True, text=True)
        if proc.returncode not in (0, 1):
            raise SystemExit(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.strip()}")
        wall, rss_kb, user, system = tf.read().split()[-4:]
    CPU.setdefault(name or cmd[1], []).append(float(user) + float(system))
    return float(wall), float(rss_kb) / 1024.0, proc.stdout


def cpu_timed(name, f, *a):
    """Wall seconds of f(*a) in this process; its CPU seconds go to CPU[name]."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = f(*a)
    CPU.setdefault(name, []).append(time.process_time() - c0)
    return time.perf_counter() - t0, out


def read_floor(dngs, exr):
    """Seconds for rawpy to decode every DNG and OpenEXR to read the HDRI's RGB (in-process)."""
    import numpy as np
    import OpenEXR
    import rawpy

    t0 = time.perf_counter()
    for d in dngs:
        with rawpy.imread(str(d)) as raw:
            _ = raw.raw_image.copy()
    rgb = read_exr_rgb(exr)
    assert rgb.size > 0 and np.isfinite(rgb[0, 0]).all()
    return time.perf_counter() - t0


def read_exr_rgb(path):
    import numpy as np

    return read_exr(path, dtype=np.float32)


def colour_hdri_illuminance(path):
    """OpenEXR read + colour-hdri's Lagarde 2016 illuminance, seconds (in-process)."""
    from colour_hdri.calibration.absolute_luminance import upper_hemisphere_illuminance_Lagarde2016

    t0 = time.perf_counter()
    rgb = read_exr_rgb(path)
    e = upper_hemisphere_illuminance_Lagarde2016(rgb)
    return time.perf_counter() - t0, float(e)


def write_uncompressed(src, dst):
    write_exr(dst, read_exr_rgb(src), compression="none")


def median(xs):
    return statistics.median(xs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--luxcheck", default=default_luxcheck())
    ap.add_argument("--data", type=Path, default=REPO / "target/bench-data/c8k",
                    help="capture folder (made with `luxcheck synth` if absent)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-python-pipeline", action="store_true")
    ap.add_argument("--json-out", type=Path)
    args = ap.parse_args()
    lux = args.luxcheck
    data = args.data
    manifest = data / "capture.toml"
    if not manifest.is_file():
        run_luxcheck(lux, ["synth", *SYNTH, "-o", data, "--quiet"])
    hdri = data / "scene.exr"
    dngs = sorted((data / "frames").glob("*.dng"))
    flat = data / "scene_uncompressed.exr"
    if not flat.is_file():
        write_uncompressed(hdri, flat)
    out = Path(tempfile.mkdtemp(prefix="bench_run_"))
    res = {"load_before": load(), "runs": []}

    floor, run, run_rss, run_load = [], [], [], []
    ill, ill_rss, flat_read, chdri, cal, cal_rss, cal_none = [], [], [], [], [], [], []
    for i in range(args.repeat):
        run_load.append(load())
        floor.append(cpu_timed("read_floor", read_floor, dngs, hdri)[0])
        t, rss, _ = timed([lux, "run", str(manifest), "-o", str(out / f"run{i}"), "--quiet"])
        run.append(t)
        run_rss.append(rss)
        flat_read.append(cpu_timed("uncompressed_read", read_exr_rgb, flat)[0])
        t, rss, _ = timed([lux, "illuminance", str(flat), "--method", "lagarde2016", "--json"])
        ill.append(t)
        ill_rss.append(rss)
        t, _ = cpu_timed("openexr_colour_hdri", colour_hdri_illuminance, flat)
        chdri.append(t)
        t, rss, _ = timed([lux, "calibrate", str(flat), "--lux", "20000", "-o", str(out / "cal.exr"), "--json"])
        cal.append(t)
        cal_rss.append(rss)
        t, rss, _ = timed([lux, "calibrate", str(flat), "--lux", "20000", "-o", str(out / "cal_none.exr"),
                           "--compression", "none", "--json"], name="calibrate_none")
        cal_none.append(t)
        cal_rss.append(rss)
        print(f"repeat {i + 1}/{args.repeat}: load {run_load[-1]:.1f}  floor {floor[-1]:.2f} s  run {run[-1]:.2f} s "
              f"({run_rss[-1]:.0f} MB)  illuminance {ill[-1]:.3f} s  file read {flat_read[-1]:.3f} s  "
              f"colour-hdri {chdri[-1]:.2f} s  calibrate {cal[-1]:.2f} s (none {cal_none[-1]:.2f} s)", flush=True)

    summary = json.loads((out / "run0" / "summary.json").read_text())
    timings = summary["rows"][0].get("timings", {})
    pipeline = None
    if not args.skip_python_pipeline:
        wall, rss, stdout = timed([sys.executable, str(REPO / "scripts/crosscheck_harness.py"), str(manifest),
                                   "--results", str(out / "run0" / "results.csv")])
        CPU["python_pipeline"] = CPU.pop(str(REPO / "scripts/crosscheck_harness.py"))
        m = re.search(r"independent chain ([0-9.]+) s", stdout)
        pipeline = float(m.group(1)) if m else wall
        res["python_pipeline_peak_rss_mb"] = rss
        res["crosscheck_stdout_tail"] = stdout.strip().splitlines()[-6:]

    t = {
        "read_floor_s": median(floor), "run_s": median(run), "run_peak_rss_mb": max(run_rss),
        "illuminance_s": median(ill), "illuminance_peak_rss_mb": max(ill_rss), "uncompressed_read_s": median(flat_read),
        "openexr_colour_hdri_s": median(chdri), "calibrate_s": median(cal), "calibrate_none_s": median(cal_none), "calibrate_peak_rss_mb": max(cal_rss),
        "python_pipeline_s": pipeline, "load_avg_1min": run_load, "load_after": load(),
        "stage_timings_first_run": timings,
        "cpu_s": {k: median(v) for k, v in CPU.items()},
    }
    c = t["cpu_s"]
    targets = [
        ("run / read floor", t["run_s"] / t["read_floor_s"], "<=", 3.0),
        ("run peak RSS, GB", t["run_peak_rss_mb"] / 1024, "<=", 1.2),
        ("illuminance / uncompressed read", t["illuminance_s"] / t["uncompressed_read_s"], "<=", 2.0),
        ("OpenEXR+colour-hdri / illuminance", t["openexr_colour_hdri_s"] / t["illuminance_s"], ">=", 10.0),
        ("illuminance peak RSS, MB", t["illuminance_peak_rss_mb"], "<=", 150.0),
        ("calibrate --compression none / uncompressed read", t["calibrate_none_s"] / t["uncompressed_read_s"], "<=", 2.0),
        ("calibrate (ZIP) / uncompressed read", t["calibrate_s"] / t["uncompressed_read_s"], "<=", 4.0),
    ]
    if pipeline is not None:
        targets.append(("Python pipeline / run", pipeline / t["run_s"], ">=", 10.0))
    # The same ratios in CPU seconds (user + system): on a machine shared with other builds,
    # wall time measures the queue as much as the work.
    cpu_ratios = [
        ("CPU: run / read floor", c["run"] / c["read_floor"]),
        ("CPU: illuminance / uncompressed read", c["illuminance"] / c["uncompressed_read"]),
        ("CPU: OpenEXR+colour-hdri / illuminance", c["openexr_colour_hdri"] / c["illuminance"]),
        ("CPU: calibrate --compression none / uncompressed read", c["calibrate_none"] / c["uncompressed_read"]),
        ("CPU: calibrate (ZIP) / uncompressed read", c["calibrate"] / c["uncompressed_read"]),
    ]
    if "python_pipeline" in c:
        cpu_ratios.append(("CPU: Python pipeline / run", c["python_pipeline"] / c["run"]))
    print(f"\nmedians of {args.repeat} (load average {', '.join(f'{x:.1f}' for x in run_load)}; after {t['load_after']:.1f}):")
    for k, v in t.items():
        if isinstance(v, float):
            print(f"  {k:<28} {v:10.3f}")
    print("stage timings of the first run (s): " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(timings.items(), key=lambda kv: -kv[1])))
    missed = []
    print("\ntargets (issues 12 and 21):")
    for name, value, op, bound in targets:
        ok = value <= bound if op == "<=" else value >= bound
        print(f"  {name:<52} {value:8.2f}  target {op} {bound:g}  {'met' if ok else 'MISSED'}")
        if not ok:
            missed.append(name)
    for name, value in cpu_ratios:
        print(f"  {name:<36} {value:8.2f}  (CPU seconds {c})" if name.endswith("floor") else f"  {name:<36} {value:8.2f}")
    res["cpu_ratios"] = dict(cpu_ratios)
    res.update(t)
    res["targets"] = [{"name": n, "value": v, "op": o, "bound": b} for n, v, o, b in targets]
    res["missed"] = missed
    if args.json_out:
        args.json_out.write_text(json.dumps(res, indent=1))
    print(json.dumps({k: res[k] for k in ("read_floor_s", "run_s", "run_peak_rss_mb", "python_pipeline_s", "missed")}))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
