#!/usr/bin/env python3
"""Geometry-fault sweep (issue #24 item 4): does a run survive a wrong capture, and say so?

Makes synthetic captures of a real panorama with `luxcheck synth` (rectilinear and fisheye
frames, every view with yaw, pitch and roll non-zero), then applies one geometry fault per case
by editing the manifest or the panorama:

* panorama mirrored left-right / up-down (the frames stay those of the true panorama);
* yaw off by 1, 2, 5, 10, 30, 90, 180 degrees (1, 2 and 10 added to locate where detection stops);
* pitch or roll sign flipped;
* the two frames' views swapped;
* lens projection mislabelled (rectilinear <-> equisolid <-> equidistant);
* focal length x0.5 and x2.

Each case is run with `luxcheck run DIR -o OUT --no-plots --bootstrap 100 --method exact
--require-tier A`, with and without `--no-explain`. Per case and frame it records whether the run
wrote results.csv + summary.json + report.html (a lost report is a failure of the sweep; its
error text is kept), the clipped ratio against the unfaulted run's (the truth of that frame and
view), the tier, the verdict and the flags. Checks:

* a faulted frame whose clipped ratio the fault moves out of tier A (|ratio - 1| > 5 %) does not
  pass tier A;
* the flags name the fault: a geometry flag (`misaligned`, `scale_disagrees`, `nd_flat_field`)
  that the unfaulted frame did not raise.

Writes docs/sweeps/geometry_faults.csv and docs/sweeps/geometry_faults.png.

Usage: /work/venv/bin/python scripts/sweep_geometry_faults.py [--luxcheck target/release/luxcheck]
       [--work DIR] [--out docs/sweeps] [--jobs 2]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import OpenEXR

ROOT = Path(__file__).resolve().parent.parent
HDRI = ROOT / "../shared/data/hdri/polyhaven-1k/pedestrian_overpass_1k.hdr"
LUX = 20000.0

# Flags that speak about geometry: a faulted frame is "flagged" when it raises one of these and
# its unfaulted frame did not.
GEOMETRY_FLAGS = ("misaligned", "scale_disagrees", "nd_flat_field")

# Base captures: (name, projection, focal mm, sensor W,H mm, frame W,H px, views).
# Every view has yaw, pitch and roll non-zero, so that sign flips and yaw errors are faults.
BASES = [
    ("rect", "rectilinear", 24.0, "36,24", "360,240", [(30.0, 12.0, 6.0), (200.0, -8.0, -10.0)]),
    ("equisolid", "equisolid", 12.0, "36,36", "300,300", [(60.0, 35.0, 10.0), (250.0, 20.0, -15.0)]),
    ("equidistant", "equidistant", 36.0 / np.pi, "36,36", "300,300", [(120.0, 30.0, -8.0), (300.0, 15.0, 12.0)]),
]

YAW_ERRORS = [1.0, 2.0, 5.0, 10.0, 30.0, 90.0, 180.0]
PROJECTIONS = ["rectilinear", "equisolid", "equidistant"]


def read_exr(path: Path) -> tuple[dict, np.ndarray]:
    with OpenEXR.File(str(path)) as f:
        header = dict(f.header())
        ch = f.channels()
        if "RGB" in ch:
            rgb = np.asarray(ch["RGB"].pixels)
        else:
            rgb = np.stack([np.asarray(ch[c].pixels) for c in "RGB"], axis=-1)
    return header, rgb


def write_exr(path: Path, rgb: np.ndarray) -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb)}).write(str(path))


VIEW_RE = re.compile(r"view = \{ yaw_deg = ([-0-9.e]+), pitch_deg = ([-0-9.e]+), roll_deg = ([-0-9.e]+) \}")
LENS_RE = re.compile(r'lens = \{ projection = "(\w+)", focal_length_mm = ([-0-9.e]+),')


def frames_of(manifest: str) -> list[dict]:
    views = [tuple(float(v) for v in m.groups()) for m in VIEW_RE.finditer(manifest)]
    lenses = [(m.group(1), float(m.group(2))) for m in LENS_RE.finditer(manifest)]
    assert len(views) == len(lenses) and views, manifest
    return [{"view": v, "projection": p, "focal": f} for v, (p, f) in zip(views, lenses)]


def with_frames(manifest: str, frames: list[dict], capture_id: str) -> str:
    """The manifest with each frame's view and lens projection/focal length replaced."""
    views = iter(frames)
    out = VIEW_RE.sub(lambda m: "view = {{ yaw_deg = {:.6g}, pitch_deg = {:.6g}, roll_deg = {:.6g} }}".format(*next(views)["view"]), manifest)
    lenses = iter(frames)

    def lens(m):
        f = next(lenses)
        return f'lens = {{ projection = "{f["projection"]}", focal_length_mm = {f["focal"]!r},'

    out = LENS_RE.sub(lens, out)
    out = re.sub(r'^id = ".*"$', f'id = "{capture_id}"', out, count=1, flags=re.M)
    return out


def faults_for(base: str, projection: str) -> list[tuple[str, str, float | None, object]]:
    """(fault, label, magnitude, edit) per case; edit maps the frame list (or 'mirror_*')."""
    cases: list[tuple[str, str, float | None, object]] = [("none", "unfaulted", 0.0, lambda fr: fr)]
    cases.append(("mirror_lr", "panorama mirrored left-right", None, "mirror_lr"))
    cases.append(("mirror_ud", "panorama mirrored up-down", None, "mirror_ud"))
    for e in YAW_ERRORS:
        cases.append(("yaw", f"yaw +{e:g} deg", e, lambda fr, e=e: [dict(f, view=(f["view"][0] + e, f["view"][1], f["view"][2])) for f in fr]))
    cases.append(("pitch_sign", "pitch sign flipped", None, lambda fr: [dict(f, view=(f["view"][0], -f["view"][1], f["view"][2])) for f in fr]))
    cases.append(("roll_sign", "roll sign flipped", None, lambda fr: [dict(f, view=(f["view"][0], f["view"][1], -f["view"][2])) for f in fr]))
    cases.append(("swap_views", "views of frames 0 and 1 swapped", None, lambda fr: [dict(fr[0], view=fr[1]["view"]), dict(fr[1], view=fr[0]["view"])]))
    for p in PROJECTIONS:
        if p != projection:
            cases.append(("projection", f"projection {projection} labelled {p}", None, lambda fr, p=p: [dict(f, projection=p) for f in fr]))
    for k in (0.5, 2.0):
        cases.append(("focal", f"focal length x{k:g}", k, lambda fr, k=k: [dict(f, focal=f["focal"] * k) for f in fr]))
    return cases


def run(cmd: list[str], timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def make_base(luxcheck: str, work: Path, base) -> Path:
    name, projection, focal, sensor, size, views = base
    d = work / "captures" / f"{name}-none"
    if (d / "capture.toml").is_file():
        return d
    cmd = [luxcheck, "synth", "--quiet", "--hdri", str(HDRI), "--lux", str(LUX), "--id", f"{name}-none",
           "--projection", projection, "--focal-length-mm", repr(focal), "--sensor-mm", sensor, "--frame-size", size, "--seed", "7", "-o", str(d)]
    for v in views:
        cmd += ["--view", ",".join(f"{x:g}" for x in v)]
    p = run(cmd)
    if p.returncode != 0:
        sys.exit(f"synth failed for {name}: {p.stderr}")
    return d


def make_case(base_dir: Path, work: Path, case_id: str, edit) -> Path:
    d = work / "captures" / case_id
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    # Hard links, not symlinks: a manifest's inputs must stay inside its folder, and a symlink
    # to the base capture resolves outside it (luxcheck refuses that, as it should).
    (d / "frames").mkdir()
    for f in (base_dir / "frames").iterdir():
        os.link(f, d / "frames" / f.name)
    manifest = (base_dir / "capture.toml").read_text()
    if isinstance(edit, str):
        _, rgb = read_exr(base_dir / "scene.exr")
        rgb = rgb[:, ::-1] if edit == "mirror_lr" else rgb[::-1, :]
        write_exr(d / "scene.exr", rgb)
        text = with_frames(manifest, frames_of(manifest), case_id)
    else:
        os.link(base_dir / "scene.exr", d / "scene.exr")
        text = with_frames(manifest, edit(frames_of(manifest)), case_id)
    (d / "capture.toml").write_text(text)
    return d


def run_case(luxcheck: str, capture: Path, out: Path, explain: bool) -> dict:
    if out.exists():
        shutil.rmtree(out)
    cmd = [luxcheck, "run", "--quiet", "--no-plots", "--bootstrap", "100", "--method", "exact", "--require-tier", "A", "-o", str(out), str(capture)]
    if not explain:
        cmd.append("--no-explain")
    t0 = time.monotonic()
    p = run(cmd)
    seconds = time.monotonic() - t0
    files = {f: (out / f).is_file() for f in ("results.csv", "summary.json", "report.html")}
    result = {"exit": p.returncode, "seconds": seconds, "files": files, "stderr": p.stderr.strip(), "rows": []}
    if files["summary.json"]:
        result["rows"] = json.loads((out / "summary.json").read_text())["rows"]
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--luxcheck", default=str(ROOT / "target/release/luxcheck"))
    ap.add_argument("--work", type=Path, default=None, help="working folder (default: a temporary one)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs/sweeps")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--replot", action="store_true", help="only redraw the PNG from OUT/geometry_faults.csv")
    args = ap.parse_args()
    if args.replot:
        plot(read_csv(args.out / "geometry_faults.csv"), args.out / "geometry_faults.png")
        return 0
    work = args.work or Path(tempfile.mkdtemp(prefix="geometry-faults-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"working in {work}", file=sys.stderr)

    jobs = []  # (base name, projection, fault, label, magnitude, case dir)
    for base in BASES:
        base_dir = make_base(args.luxcheck, work, base)
        for fault, label, magnitude, edit in faults_for(base[0], base[1]):
            slug = re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-")
            case_id = f"{base[0]}-none" if fault == "none" else f"{base[0]}-{slug}"
            case_dir = base_dir if fault == "none" else make_case(base_dir, work, case_id, edit)
            jobs.append((base[0], base[1], fault, label, magnitude, case_dir))

    def go(job_explain):
        job, explain = job_explain
        out = work / "runs" / ("explain" if explain else "no-explain") / job[5].name
        return job, explain, run_case(args.luxcheck, job[5], out, explain)

    results = []
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for job, explain, res in pool.map(go, [(j, e) for j in jobs for e in (True, False)]):
            results.append((job, explain, res))
            print(f"{job[5].name:48s} explain={explain!s:5s} exit {res['exit']} {res['seconds']:.1f} s", file=sys.stderr)

    # Truth: the unfaulted run of the same base and stage, per frame.
    truth = {}
    for job, explain, res in results:
        if job[2] == "none":
            for r in res["rows"]:
                truth[(job[0], explain, r["frame"])] = r
    rows = []
    problems = []
    for job, explain, res in results:
        base, projection, fault, label, magnitude, case_dir = job
        report_ok = all(res["files"].values())
        if not report_ok:
            problems.append(f"{case_dir.name} (explain={explain}): report lost, exit {res['exit']}: {res['stderr'][-400:]}")
        frame_rows = res["rows"] or [{"frame": None}]
        for r in frame_rows:
            t = truth.get((base, explain, r.get("frame")), {})
            flags = [f["kind"] for f in r.get("flags") or []]
            truth_flags = {f["kind"] for f in t.get("flags") or []}
            new_geometry = sorted(set(flags) & set(GEOMETRY_FLAGS) - truth_flags)
            ratio, ratio_truth = r.get("clipped_ratio"), t.get("clipped_ratio")
            change = ratio / ratio_truth - 1.0 if ratio is not None and ratio_truth else None
            moved_out_of_a = ratio is not None and abs(ratio - 1.0) > 0.05
            passes_a = r.get("verdict") == "pass"
            ex = r.get("explain") or {}
            rows.append({
                "base": base,
                "projection": projection,
                "fault": fault,
                "case": label,
                "magnitude": "" if magnitude is None else magnitude,
                "explain": explain,
                "frame": r.get("frame"),
                "report_written": report_ok,
                "exit_code": res["exit"],
                "clipped_ratio": ratio,
                "clipped_ratio_truth": ratio_truth,
                "ratio_change": change,
                "scale_unclipped": r.get("scale_unclipped"),
                "frac_sat_pred": r.get("frac_sat_pred"),
                "frac_sat_raw": r.get("frac_sat_raw"),
                "tier": r.get("tier"),
                "verdict": r.get("verdict"),
                "flags": ";".join(flags),
                "geometry_flags_new": ";".join(new_geometry),
                "flagged": fault != "none" and bool(new_geometry),
                "moved_out_of_a": moved_out_of_a,
                "out_of_a_but_passes_a": fault != "none" and moved_out_of_a and passes_a,
                "model": ex.get("model"),
                "not_identifiable": ";".join(n["model"] for n in ex.get("not_identifiable") or []),
                "error": r.get("error") or ("" if report_ok else res["stderr"][-300:]),
            })
            if rows[-1]["out_of_a_but_passes_a"]:
                problems.append(f"{case_dir.name} frame {r.get('frame')} explain={explain}: ratio {ratio:.4f} out of tier A but passes tier A")
            if "saturation_masks_error" in flags and (r.get("frac_sat_pred") or 0) == 0 and (r.get("frac_sat_raw") or 0) == 0:
                problems.append(f"{case_dir.name} frame {r.get('frame')}: saturation_masks_error with 0 saturated pixels")

    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "geometry_faults.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    plot(rows, args.out / "geometry_faults.png")
    summary(rows)
    for p in problems:
        print("PROBLEM:", p)
    return 1 if problems else 0


def read_csv(path: Path) -> list[dict]:
    """The sweep's CSV with its numbers and booleans typed again."""
    out = []
    for r in csv.DictReader(open(path)):
        for k in ("magnitude", "clipped_ratio", "clipped_ratio_truth", "ratio_change", "scale_unclipped", "frac_sat_pred", "frac_sat_raw"):
            r[k] = float(r[k]) if r[k] not in ("", "None") else None
        for k in ("explain", "report_written", "flagged", "moved_out_of_a", "out_of_a_but_passes_a"):
            r[k] = r[k] == "True"
        r["tier"] = r["tier"] or None
        out.append(r)
    return out


def summary(rows: list[dict]) -> None:
    """Per fault and base: flagged frames, tiers, reports written."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["case"], r["base"]), []).append(r)
    print(f"{'case':40s} {'base':12s} flagged(explain/no) tiers(explain | no-explain) reports")
    for (case, base), rs in groups.items():
        ex = [r for r in rs if r["explain"]]
        ne = [r for r in rs if not r["explain"]]
        fl = f"{sum(r['flagged'] for r in ex)}/{len(ex)} {sum(r['flagged'] for r in ne)}/{len(ne)}"
        tiers = ",".join(str(r["tier"]) for r in ex) + " | " + ",".join(str(r["tier"]) for r in ne)
        print(f"{case:40s} {base:12s} {fl:20s} {tiers:30s} {all(r['report_written'] for r in rs)}")


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(14, 6), gridspec_kw={"width_ratios": [1, 1.6]})
    # Left: yaw error against |ratio change| per base and frame. Marker: circle = `misaligned`
    # raised, triangle = another geometry flag only (scale_disagrees, nd_flat_field), cross =
    # none; runs with the explanation stage are drawn at 1.08 × the yaw error so that both show.
    colours = {"rect": "tab:blue", "equisolid": "tab:orange", "equidistant": "tab:green"}
    seen = set()
    for r in rows:
        if r["fault"] != "yaw" or r["ratio_change"] is None:
            continue
        new = r["geometry_flags_new"].split(";") if r["geometry_flags_new"] else []
        kind = "misaligned" if "misaligned" in new else ("other geometry flag" if new else "not flagged")
        marker = {"misaligned": "o", "other geometry flag": "^", "not flagged": "x"}[kind]
        x = r["magnitude"] * (1.08 if r["explain"] else 1.0)
        label = f"{r['base']}: {kind}"
        ax1.scatter([x], [abs(r["ratio_change"]) + 1e-5], marker=marker, s=36, color=colours[r["base"]], label=None if label in seen else label)
        seen.add(label)
    ax1.axhline(0.05, color="grey", ls="--", lw=1)
    ax1.text(1, 0.055, "tier A bound (5 %)", color="grey", fontsize=8)
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    ax1.set_xlabel("yaw error, degrees")
    ax1.set_ylabel("|clipped ratio / unfaulted − 1| (+1e-5)")
    ax1.set_title("Yaw errors: where detection stops (right of a pair: with explain)")
    ax1.legend(fontsize=6, loc="lower right")
    # Right: every fault case, share of frames flagged (explain / no explain) and worst tier.
    cases = []
    for r in rows:
        key = (r["case"], r["base"])
        if r["fault"] != "none" and key not in cases:
            cases.append(key)
    tier_rank = {"A": 0, "B": 1, "C": 2, "fail": 3, "inconclusive": 4, None: 5}
    ys = np.arange(len(cases))
    for off, explain, c in ((-0.2, True, "tab:purple"), (0.2, False, "tab:gray")):
        share = []
        for case, base in cases:
            rs = [r for r in rows if r["case"] == case and r["base"] == base and r["explain"] == explain]
            share.append(sum(r["flagged"] for r in rs) / max(len(rs), 1))
        ax2.barh(ys + off, share, height=0.4, color=c, label="explain" if explain else "--no-explain")
    for y, (case, base) in zip(ys, cases):
        rs = [r for r in rows if r["case"] == case and r["base"] == base]
        worst_a = [r for r in rs if r["tier"] == "A"]
        txt = f"tiers {','.join(sorted({str(r['tier']) for r in rs}, key=lambda t: tier_rank.get(t, 5)))}"
        if not all(r["report_written"] for r in rs):
            txt += " REPORT LOST"
        ax2.text(1.02, y, txt + (f" ({len(worst_a)} frame-runs tier A)" if worst_a else ""), va="center", fontsize=6)
    ax2.set_yticks(ys, [f"{b}: {c}" for c, b in cases], fontsize=6)
    ax2.set_xlim(0, 1.6)
    ax2.set_xticks([0, 0.5, 1.0])
    ax2.set_xlabel("share of frames flagged by a new geometry flag")
    ax2.invert_yaxis()
    ax2.legend(fontsize=7, loc="lower right")
    ax2.set_title("Every fault case")
    fig.suptitle("luxcheck geometry-fault sweep (scripts/sweep_geometry_faults.py)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
