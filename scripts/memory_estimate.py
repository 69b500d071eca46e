#!/usr/bin/env python3
"""Issue 22: `luxcheck run`'s memory estimate of a capture against its measured peak RSS.

For each capture folder (made by `luxcheck synth`, e.g. as scripts/bench_run.py and
scripts/sweep_cost.py make them), with the explanation on and off:

* the estimate: what `run --max-memory 1K` reports in the capture's error row (`needs an
  estimated X of memory (...)`: the estimate plus the process's base, from the headers only);
* the peak: `/usr/bin/time -f %M` (maximum resident set size) of a plain `run` of the capture.

Prints one line per capture and setting, estimate / peak, and exits 1 when one is off by more
than `--tolerance` (default 20 %). Heavy on large captures (minutes): run it on purpose.

Usage: scripts/memory_estimate.py CAPTURE_DIR... [--luxcheck target/release/luxcheck] [--json-out F]
"""

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
UNITS = {"MiB": 2**20, "GiB": 2**30}


def estimate(lux, manifest, extra, out):
    subprocess.run([lux, "run", manifest, "-o", out, "--max-memory", "1K", "--quiet", *extra], capture_output=True, text=True)
    text = (Path(out) / "results.csv").read_text()
    m = re.search(r"needs an estimated ([0-9.]+) (MiB|GiB) of memory \(([^)]*)\)", text)
    if not m:
        raise SystemExit(f"{manifest}: no estimate in the error row: {text[-400:]}")
    return float(m.group(1)) * UNITS[m.group(2)], m.group(3)


def peak(lux, manifest, extra, out):
    with tempfile.NamedTemporaryFile("r", suffix=".time") as tf:
        p = subprocess.run(["/usr/bin/time", "-f", "%M %e", "-o", tf.name, lux, "run", manifest, "-o", out, "--quiet", *extra], capture_output=True, text=True)
        if p.returncode not in (0, 1, 4):
            raise SystemExit(f"{manifest}: run exited {p.returncode}: {p.stderr[-400:]}")
        kb, wall = tf.read().split()[-2:]
    return float(kb) * 1024, float(wall)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("captures", nargs="+", type=Path)
    ap.add_argument("--luxcheck", default=str(REPO / "target/release/luxcheck"))
    ap.add_argument("--tolerance", type=float, default=0.20)
    ap.add_argument("--no-explain-only", action="store_true")
    ap.add_argument("--json-out", type=Path)
    a = ap.parse_args()
    results, bad = [], 0
    with tempfile.TemporaryDirectory() as work:
        for cap in a.captures:
            manifest = str(cap / "capture.toml")
            for extra in ([["--no-explain"]] if a.no_explain_only else [[], ["--no-explain"]]):
                n = len(results)
                est, what = estimate(a.luxcheck, manifest, extra, f"{work}/e{n}")
                rss, wall = peak(a.luxcheck, manifest, extra, f"{work}/p{n}")
                ratio = est / rss
                ok = abs(ratio - 1) <= a.tolerance
                bad += not ok
                results.append({"capture": cap.name, "what": what, "estimate_mib": est / 2**20, "peak_rss_mib": rss / 2**20, "estimate_over_peak": ratio, "wall_s": wall, "within_tolerance": ok})
                print(f"{cap.name:12s} {what:70s} estimate {est / 2**20:8.0f} MiB  peak {rss / 2**20:8.0f} MiB  ratio {ratio:5.2f} {'ok' if ok else 'OFF'}  ({wall:.0f} s)", flush=True)
    if a.json_out:
        a.json_out.write_text(json.dumps(results, indent=2))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
