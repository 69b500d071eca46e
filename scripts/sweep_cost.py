#!/usr/bin/env python3
"""How the cost of `luxcheck run` grows (issue 12, part 4): wall time, CPU time (user + system)
and peak RSS of one `luxcheck run` against

* the frame's megapixels (1, 6, 24, 45 MP) at a fixed HDRI (4096x2048), and
* the HDRI's width (2K, 4K, 8K, 16K) at a fixed frame (3000x2000, 6 MP),

with the **read floor** of the same inputs on the same chart: rawpy decoding the DNG
(`raw_image` copied out) plus OpenEXR reading the HDRI's RGB, in a separate Python process
(its wall time measured inside, interpreter start-up excluded; its peak RSS by /usr/bin/time).

Each capture is one view (yaw 0, pitch 10) of `luxcheck synth --scene cie-clear`, generated
into `--data` (outside git) when absent; synthesis is slow at 45 MP and 16K (minutes each).
Every measurement is a separate process under `/usr/bin/time`, with the 1-minute load average
before it. Writes `<out>/cost_growth.csv` and the chart as `cost_growth.svg` and `.png`
(drawn with Pillow and by hand as SVG; no matplotlib). `--no-explain` passes `--no-explain` to
`run` (the csv says so).

Usage: scripts/sweep_cost.py [--luxcheck target/release/luxcheck] [--data target/bench-data/sweep]
                             [--out docs/sweeps] [--no-explain] [--only NAME,...]
"""

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from luxcheck_common import REPO, default_luxcheck, run_luxcheck

# (name, HDRI height, frame W, frame H, which sweeps the point belongs to)
POINTS = [
    ("h2048_f1", 2048, 1224, 816, ("frame",)),
    ("h2048_f6", 2048, 3000, 2000, ("frame", "hdri")),
    ("h2048_f24", 2048, 6000, 4000, ("frame",)),
    ("h2048_f45", 2048, 8256, 5504, ("frame",)),
    ("h1024_f6", 1024, 3000, 2000, ("hdri",)),
    ("h4096_f6", 4096, 3000, 2000, ("hdri",)),
    ("h8192_f6", 8192, 3000, 2000, ("hdri",)),
]

FLOOR_CHILD = r"""
import sys, time, json
sys.path.insert(0, sys.argv[1])
import numpy as np, OpenEXR, rawpy
from luxcheck_common import read_exr
dngs, exr = sys.argv[2:-1], sys.argv[-1]
t0 = time.perf_counter(); c0 = time.process_time()
for d in dngs:
    with rawpy.imread(d) as raw:
        _ = raw.raw_image.copy()
rgb = read_exr(exr, dtype=np.float32)
assert rgb.size > 0
print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}))
"""


def timed(cmd):
    """(wall s, CPU s, peak RSS MB, stdout) of one process under /usr/bin/time."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as tf:
        proc = subprocess.run(["/usr/bin/time", "-f", "%e %M %U %S", "-o", tf.name, *cmd],
                              capture_output=True, text=True)
        if proc.returncode not in (0, 1, 4):
            raise SystemExit(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
        wall, rss_kb, user, system = tf.read().split()[-4:]
    return float(wall), float(user) + float(system), float(rss_kb) / 1024.0, proc.stdout


def synth(lux, data, name, h, fw, fh):
    folder = data / name
    if not (folder / "capture.toml").is_file():
        run_luxcheck(lux, ["synth", "--scene", "cie-clear", "--height", h, "--view", "0,10,0",
                           "--frame-size", f"{fw},{fh}", "-o", folder, "--quiet"])
    return folder


def measure(lux, folder, no_explain, out):
    dngs = sorted(str(p) for p in (folder / "frames").glob("*.dng"))
    hdri = str(folder / "scene.exr")
    load_floor = os.getloadavg()[0]
    _, _, floor_rss, stdout = timed([sys.executable, "-c", FLOOR_CHILD, str(REPO / "scripts"), *dngs, hdri])
    floor = json.loads(stdout.strip().splitlines()[-1])
    load_run = os.getloadavg()[0]
    cmd = [lux, "run", str(folder / "capture.toml"), "-o", str(out), "--quiet"]
    if no_explain:
        cmd.append("--no-explain")
    wall, cpu, rss, _ = timed(cmd)
    summary = json.loads((out / "summary.json").read_text())
    timings = summary["rows"][0].get("timings", {})
    return {
        "floor_wall_s": floor["wall"], "floor_cpu_s": floor["cpu"], "floor_peak_rss_mb": floor_rss,
        "run_wall_s": wall, "run_cpu_s": cpu, "run_peak_rss_mb": rss,
        "load_before_floor": load_floor, "load_before_run": load_run,
        "largest_stage": max(timings.items(), key=lambda kv: kv[1])[0] if timings else "",
        "timings": json.dumps(timings, sort_keys=True),
    }


# --- a chart drawn twice with the same primitives: SVG text and a Pillow image -------------

class Canvas:
    def __init__(self, w, h):
        from PIL import Image, ImageDraw, ImageFont
        self.w, self.h = w, h
        self.svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
                    f'viewBox="0 0 {w} {h}" font-family="sans-serif">',
                    f'<rect width="{w}" height="{h}" fill="white"/>']
        self.img = Image.new("RGB", (w, h), "white")
        self.draw = ImageDraw.Draw(self.img)
        try:
            self.font = ImageFont.truetype("DejaVuSans.ttf", 13)
        except OSError:
            self.font = ImageFont.load_default()

    def line(self, pts, colour="#000", width=1, dash=False):
        d = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
        extra = ' stroke-dasharray="5,4"' if dash else ""
        self.svg.append(f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="{width}"{extra}/>')
        if dash:
            for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
                n = max(1, int(math.hypot(x1 - x0, y1 - y0) / 9))
                for k in range(n):
                    a, b = k / n, (k + 0.55) / n
                    self.draw.line([(x0 + a * (x1 - x0), y0 + a * (y1 - y0)),
                                    (x0 + b * (x1 - x0), y0 + b * (y1 - y0))], fill=colour, width=width)
        else:
            self.draw.line(pts, fill=colour, width=width)

    def dot(self, x, y, colour, r=3.5):
        self.svg.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{r}" fill="{colour}"/>')
        self.draw.ellipse([x - r, y - r, x + r, y + r], fill=colour)

    def text(self, x, y, s, anchor="start", size=13, colour="#000"):
        esc = s.replace("&", "&amp;").replace("<", "&lt;")
        self.svg.append(f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" text-anchor="{anchor}" '
                        f'fill="{colour}">{esc}</text>')
        pil_anchor = {"start": "ls", "middle": "ms", "end": "rs"}[anchor]
        self.draw.text((x, y), s, fill=colour, font=self.font, anchor=pil_anchor)

    def save(self, stem):
        Path(f"{stem}.svg").write_text("\n".join(self.svg + ["</svg>"]) + "\n")
        self.img.save(f"{stem}.png")


def panel(cv, x0, y0, w, h, title, xlabel, ylabel, series, xticks):
    """Log-log panel: series = [(label, colour, dashed, [(x, y), ...])]."""
    xs = [x for _, _, _, pts in series for x, _ in pts]
    ys = [y for _, _, _, pts in series for _, y in pts if y > 0]
    lx0, lx1 = math.log10(min(xs)) - 0.08, math.log10(max(xs)) + 0.08
    ly0, ly1 = math.floor(math.log10(min(ys))), math.ceil(math.log10(max(ys)))
    if ly1 == ly0:
        ly1 += 1
    X = lambda v: x0 + (math.log10(v) - lx0) / (lx1 - lx0) * w
    Y = lambda v: y0 + h - (math.log10(v) - ly0) / (ly1 - ly0) * h
    cv.line([(x0, y0), (x0, y0 + h), (x0 + w, y0 + h)], "#000")
    for e in range(ly0, ly1 + 1):
        yy = Y(10 ** e)
        cv.line([(x0, yy), (x0 + w, yy)], "#ddd")
        cv.text(x0 - 6, yy + 4, f"{10 ** e:g}", anchor="end", size=11)
    for v, label in xticks:
        xx = X(v)
        cv.line([(xx, y0 + h), (xx, y0 + h + 5)], "#000")
        cv.text(xx, y0 + h + 18, label, anchor="middle", size=11)
    cv.text(x0 + w / 2, y0 - 10, title, anchor="middle", size=14)
    cv.text(x0 + w / 2, y0 + h + 36, xlabel, anchor="middle", size=12)
    cv.text(x0 - 46, y0 - 10, ylabel, anchor="start", size=12)
    for i, (label, colour, dashed, pts) in enumerate(series):
        pts = sorted(p for p in pts if p[1] > 0)
        cv.line([(X(a), Y(b)) for a, b in pts], colour, 2, dash=dashed)
        for a, b in pts:
            cv.dot(X(a), Y(b), colour)
        ly = y0 + 16 + 17 * i
        cv.line([(x0 + 12, ly - 4), (x0 + 36, ly - 4)], colour, 2, dash=dashed)
        cv.text(x0 + 42, ly, label, size=11)


def chart(rows, stem, note):
    cv = Canvas(1100, 860)
    cv.text(550, 24, "How the cost of `luxcheck run` grows (one view, cie-clear; read floor = rawpy + OpenEXR)",
            anchor="middle", size=15)
    cv.text(550, 44, note, anchor="middle", size=11, colour="#444")
    frame = [r for r in rows if "frame" in r["sweeps"]]
    hdri = [r for r in rows if "hdri" in r["sweeps"]]

    def series(rs, key, kind):
        if kind == "time":
            return [
                ("run, wall s", "#1f77b4", False, [(r[key], r["run_wall_s"]) for r in rs]),
                ("run, CPU s", "#ff7f0e", False, [(r[key], r["run_cpu_s"]) for r in rs]),
                ("read floor, wall s", "#2ca02c", True, [(r[key], r["floor_wall_s"]) for r in rs]),
                ("read floor, CPU s", "#9467bd", True, [(r[key], r["floor_cpu_s"]) for r in rs]),
            ]
        return [
            ("run, peak RSS MB", "#1f77b4", False, [(r[key], r["run_peak_rss_mb"]) for r in rs]),
            ("read floor, peak RSS MB", "#2ca02c", True, [(r[key], r["floor_peak_rss_mb"]) for r in rs]),
        ]

    mp_ticks = [(r["frame_mp"], f"{r['frame_mp']:.0f}") for r in frame]
    w_ticks = [(r["hdri_width"], f"{r['hdri_width'] // 1024}K") for r in hdri]
    fixed_hdri = f"{frame[0]['hdri_width']}x{frame[0]['hdri_width'] // 2}" if frame else "?"
    fixed_frame = f"{hdri[0]['frame_w']}x{hdri[0]['frame_h']}" if hdri else "?"
    if frame:
        panel(cv, 90, 100, 420, 280, f"time vs frame size (HDRI {fixed_hdri})", "frame megapixels", "s",
              series(frame, "frame_mp", "time"), mp_ticks)
        panel(cv, 90, 520, 420, 250, f"peak RSS vs frame size (HDRI {fixed_hdri})", "frame megapixels", "MB",
              series(frame, "frame_mp", "rss"), mp_ticks)
    if hdri:
        panel(cv, 630, 100, 420, 280, f"time vs HDRI width (frame {fixed_frame})", "HDRI width", "s",
              series(hdri, "hdri_width", "time"), w_ticks)
        panel(cv, 630, 520, 420, 250, f"peak RSS vs HDRI width (frame {fixed_frame})", "HDRI width", "MB",
              series(hdri, "hdri_width", "rss"), w_ticks)
    cv.save(stem)


FIELDS = ["name", "sweeps", "hdri_width", "hdri_height", "frame_w", "frame_h", "frame_mp", "explain",
          "run_wall_s", "run_cpu_s", "run_peak_rss_mb", "floor_wall_s", "floor_cpu_s", "floor_peak_rss_mb",
          "run_over_floor_wall", "run_over_floor_cpu", "load_before_floor", "load_before_run",
          "largest_stage", "timings"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--luxcheck", default=default_luxcheck())
    ap.add_argument("--data", type=Path, default=REPO / "target/bench-data/sweep")
    ap.add_argument("--out", type=Path, default=REPO / "docs/sweeps")
    ap.add_argument("--no-explain", action="store_true")
    ap.add_argument("--only", help="comma-separated point names to (re)measure; the others are kept from the csv")
    ap.add_argument("--chart-only", action="store_true", help="redraw the chart from the csv")
    args = ap.parse_args()
    csv_path = args.out / "cost_growth.csv"
    rows = {}
    if csv_path.is_file():
        with csv_path.open() as f:
            for r in csv.DictReader(f):
                for k in FIELDS[2:7]:
                    r[k] = float(r[k]) if k == "frame_mp" else int(r[k])
                for k in FIELDS[8:18]:
                    r[k] = float(r[k])
                r["sweeps"] = tuple(r["sweeps"].split("+"))
                rows[r["name"]] = r
    only = set(args.only.split(",")) if args.only else None
    if not args.chart_only:
        args.data.mkdir(parents=True, exist_ok=True)
        runs = Path(tempfile.mkdtemp(prefix="sweep_cost_"))
        for name, h, fw, fh, sweeps in POINTS:
            if only is not None and name not in only:
                continue
            folder = synth(args.luxcheck, args.data, name, h, fw, fh)
            m = measure(args.luxcheck, folder, args.no_explain, runs / name)
            r = {"name": name, "sweeps": sweeps, "hdri_width": 2 * h, "hdri_height": h, "frame_w": fw,
                 "frame_h": fh, "frame_mp": round(fw * fh / 1e6, 1), "explain": not args.no_explain, **m}
            r["run_over_floor_wall"] = r["run_wall_s"] / r["floor_wall_s"]
            r["run_over_floor_cpu"] = r["run_cpu_s"] / r["floor_cpu_s"]
            rows[name] = r
            print(f"{name}: run {r['run_wall_s']:.2f} s wall, {r['run_cpu_s']:.2f} CPU s, "
                  f"{r['run_peak_rss_mb']:.0f} MB; floor {r['floor_wall_s']:.2f} s, {r['floor_cpu_s']:.2f} CPU s, "
                  f"{r['floor_peak_rss_mb']:.0f} MB; load {r['load_before_run']:.1f}; largest stage "
                  f"{r['largest_stage']}", flush=True)
            args.out.mkdir(parents=True, exist_ok=True)
            with csv_path.open("w", newline="") as f:
                wr = csv.DictWriter(f, FIELDS, extrasaction="ignore")
                wr.writeheader()
                for rr in sorted(rows.values(), key=lambda x: (x["hdri_width"], x["frame_mp"])):
                    wr.writerow({**rr, "sweeps": "+".join(rr["sweeps"])})
    ordered = sorted(rows.values(), key=lambda x: (x["hdri_width"], x["frame_mp"]))
    loads = [r["load_before_run"] for r in ordered]
    note = (f"2 shared cores, load average {min(loads):.1f}-{max(loads):.1f}; "
            f"explanation {'on' if all(str(r['explain']) == 'True' for r in ordered) else 'off for some points (see csv)'}"
            f", plots on; log-log axes") if ordered else ""
    if ordered:
        chart(ordered, str(args.out / "cost_growth"), note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
