#!/usr/bin/env python3
"""Cross-check luxcheck's render frames, camera model and geometry against Mitsuba 3.

Mitsuba 3 (PyPI `mitsuba`, variant `scalar_rgb`, CPU) renders a real HDRI, calibrated to
absolute luminance with colour-hdri (`absolute_luminance_calibration_Lagarde2016`), as an
`envmap` emitter through a `perspective` sensor (box filter, so a pixel is the mean over its
footprint) for 4 views (yaw/pitch/roll, two with roll != 0) x 3 focal lengths. Mitsuba 3.9 has no
fisheye sensor (`fisheye` is not a plugin; its sensors are perspective, thinlens,
orthographic, radiancemeter, irradiancemeter, distant, batch), so there is no fisheye case.

Each render's RGB (cd/m^2) gets the realtime-engine exposure of Lagarde & de Rousiers 2014
section 4.3: pixel = L / (1.2 * 2^EV100), written as float EXR, and luxcheck runs a manifest
of `render` frames (`units = "saturation"`, `ev100`, lens focused at infinity:
`image_distance_m` = focal length). luxcheck predicts H*S/78 with q = pi/4*T*f_v*cos^4(theta)
(ISO defaults, 0.65157) and (F/i)^2 = 1, so its prediction is q*(F/i)^2/0.65 = 1.00242 times the
engine's pixel values. The check, per frame, with method `lagarde2016` (colour-hdri's integrator,
the one the envmap was calibrated with):

  clipped ratio (luxcheck)  ==  sum Y(min(k*R, 1)) / sum Y(min(R, 1))   within 0.5 %

computed on the same render R (interior pixels, as luxcheck leaves out the 1-pixel border),
k = q*(F/i)^2/0.65, Y = sRGB luminance weights. This checks calibration, exposure and geometry
(a view mapped differently would compare other sky) against an independent renderer. Also:
the per-pixel log2 MAD must stay small (< 0.05, stated below) and `misaligned` must not fire.

Missing factor: the same renders written as L / 2^EV100 (the 1.2 left out, as Unreal 5 does)
must read 1/1.2 of that (within 0.5 % of the same-render formula with k/1.2), fail tier B, and
the row's explanation must name `missing_saturation_factor`.

Axis convention (marker test, below, and docs/validation/mitsuba-axes.md): with an identity envmap
transform, Mitsuba's panorama centre column is seen along world +Z and columns increase to
the image's right when looking along +Z with +Y up; luxcheck's centre column is -Z. So luxcheck
direction (x, y, z) is Mitsuba (-x, y, -z) (180 deg about +Y), and a luxcheck view R
(R_yaw R_pitch R_roll) is Mitsuba look_at(target = M R (0,0,-1), up = M R (0,1,0)),
M = diag(-1, 1, -1). The marker test renders coloured markers and checks their pixel positions
against the pinhole formula for yaw, pitch and roll views (tolerance 1 px). Mitsuba's envmap
rows run pole to pole (row j of h at zenith angle pi j/(h-1); luxcheck: pi (j+1/2)/h), measured
by `row_mapping_test`; the script hands Mitsuba h+1 rows at its row centres (`mitsuba_rows`).
Uncorrected, that half-row shift reads +0.13 % on this HDRI.

Time: 15-21 s wall at load average 10-13 on the 2-core machine (about 8 s of it rendering).

Usage: scripts/crosscheck_mitsuba.py --luxcheck target/release/luxcheck [--dataset-out DIR]
       [--spp 16] [--keep DIR]
Exit 0 when every check passes, 1 otherwise.
"""

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402

import colour  # noqa: E402
from colour_hdri import absolute_luminance_calibration_Lagarde2016  # noqa: E402

import mitsuba as mi  # noqa: E402
from luxcheck_common import REPO, default_luxcheck, read_exr, run_luxcheck, write_exr  # noqa: E402

mi.set_variant("scalar_rgb")

HDRI = REPO / "datasets/default/polyhaven-royal-esplanade/scene.exr"
LUX = 20000.0
# Engine constants (Lagarde & de Rousiers 2014 section 4.3): q = 0.65, saturation factor 78/(100 q) = 1.2.
ENGINE_Q = 0.65
SATURATION_FACTOR = 78.0 / (100.0 * ENGINE_Q)
# luxcheck's default lens: ISO 12232 T = 0.9, f_v = 0.98, theta = 10 deg.
Q_LENS = math.pi / 4.0 * 0.9 * 0.98 * math.cos(math.radians(10.0)) ** 4
SRGB_Y = np.array([0.2126390058715103, 0.7151686787677559, 0.07219231536073371])
# Tolerances: the 0.5 % on the clipped ratio; MAD of log2(pred/render) below 0.05 stops
# (sampling noise of 16 spp and bilinear-vs-bilinear lookup differences are ~0.01; a view mapped
# to the wrong part of the sky gives > 0.3 on this HDRI).
RATIO_TOL = 0.005
MAD_TOL = 0.05
MARKER_TOL_PX = 1.0
# Frames: 4 views x 3 focal lengths on a 36 x 24 mm sensor, 240 x 160 px.
VIEWS = [(0.0, 10.0, 0.0), (90.0, 30.0, 0.0), (-120.0, 5.0, 25.0), (200.0, 45.0, -40.0)]
FOCALS = [18.0, 35.0, 70.0]
SENSOR = (36.0, 24.0)
SIZE = (240, 160)
EV100 = 13.0


def rotation(yaw, pitch, roll):
    """luxcheck's view rotation R = R_yaw R_pitch R_roll (src/geometry/mod.rs conventions):
    yaw > 0 turns the -Z forward axis towards +X, pitch > 0 tilts it up (+Y), roll > 0 leans
    the camera's up vector to the right (+x)."""
    def rx(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def ry(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    def rz(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    return ry(-math.radians(yaw)) @ rx(math.radians(pitch)) @ rz(-math.radians(roll))


M_LUX_TO_MITSUBA = np.diag([-1.0, 1.0, -1.0])


def mitsuba_camera(yaw, pitch, roll):
    r = M_LUX_TO_MITSUBA @ rotation(yaw, pitch, roll)
    fwd, up = r @ np.array([0.0, 0.0, -1.0]), r @ np.array([0.0, 1.0, 0.0])
    return mi.ScalarTransform4f().look_at(origin=[0, 0, 0], target=[float(v) for v in fwd], up=[float(v) for v in up])


def mitsuba_rows(env_rgb):
    """Mitsuba's envmap puts the centres of its first and last rows at the poles (row j' of
    h' rows at zenith angle pi j'/(h'-1); measured by `row_mapping_test`), luxcheck's at
    pi (j + 1/2)/h. Mitsuba gets h + 1 rows holding luxcheck's bilinear value at its row
    centres: the mean of rows j'-1 and j' (the pole rows repeat the first and last row)."""
    mid = 0.5 * (env_rgb[:-1] + env_rgb[1:])
    return np.concatenate([env_rgb[:1], mid, env_rgb[-1:]], axis=0)


def render(env_rgb, view, focal_mm, size, spp, seed=0, luxcheck_rows=True):
    """Mitsuba render of the luxcheck-convention panorama `env_rgb` (converted with
    `mitsuba_rows` unless `luxcheck_rows` is False) through a luxcheck view and focal length."""
    if luxcheck_rows:
        env_rgb = mitsuba_rows(env_rgb)
    fov = math.degrees(2.0 * math.atan(SENSOR[0] / 2.0 / focal_mm))
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 1},
        "env": {"type": "envmap", "bitmap": mi.Bitmap(env_rgb.astype(np.float32))},
        "sensor": {
            "type": "perspective", "fov": fov, "fov_axis": "x", "to_world": mitsuba_camera(*view),
            "film": {"type": "hdrfilm", "width": size[0], "height": size[1], "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "stratified", "sample_count": spp, "seed": seed},
        },
    })
    return np.array(mi.render(scene), dtype=np.float64)[..., :3]


def pixel_of(direction, view, focal_mm, size):
    """Where a luxcheck-world direction lands in a rectilinear frame (pinhole, image x right,
    y down, optical axis at the centre)."""
    d = rotation(*view).T @ direction
    if d[2] >= 0:
        return None
    f_px = focal_mm / (SENSOR[0] / size[0])
    return size[0] / 2 + f_px * d[0] / -d[2], size[1] / 2 - f_px * d[1] / -d[2]


def lux_direction(theta_deg, lam_deg):
    t, l = math.radians(theta_deg), math.radians(lam_deg)
    return np.array([math.sin(t) * math.sin(l), math.cos(t), -math.sin(t) * math.cos(l)])


def marker_test():
    """Coloured markers at known (zenith angle, longitude) of a luxcheck-convention panorama;
    their centroids in Mitsuba renders must sit where the pinhole formula puts them."""
    h, w = 512, 1024
    env = np.full((h, w, 3), 0.01)
    markers = {0: (90.0, 0.0), 1: (90.0, 30.0), 2: (70.0, 0.0)}  # red, green, blue
    for ch, (theta, lam) in markers.items():
        c, r = (lam + 180.0) / 360.0 * w, theta / 180.0 * h  # panorama pixel-edge coordinates
        env[int(round(r)) - 2:int(round(r)) + 2, int(round(c)) - 2:int(round(c)) + 2, ch] = 1000.0
    worst, lines = 0.0, []
    for view in [(0.0, 0.0, 0.0), (20.0, 0.0, 0.0), (0.0, 15.0, 0.0), (10.0, 5.0, 30.0)]:
        img = render(env, view, 24.0, (192, 128), 16)
        for ch, (theta, lam) in markers.items():
            # marker centre: the block spans rows/cols [n-2, n+2), centre at n (edge coordinates)
            r0 = int(round(theta / 180.0 * h)); c0 = int(round((lam + 180.0) / 360.0 * w))
            direction = lux_direction(r0 / h * 180.0, c0 / w * 360.0 - 180.0)
            expected = pixel_of(direction, view, 24.0, (192, 128))
            m = img[..., ch] > 50.0 * np.median(img[..., ch]) + 1e-3
            ys, xs = np.nonzero(m)
            if expected is None or len(xs) == 0:
                lines.append(f"  marker {ch} view {view}: expected {expected}, found {len(xs)} pixels")
                worst = math.inf
                continue
            wts = img[ys, xs, ch]
            got = ((xs + 0.5) @ wts / wts.sum(), (ys + 0.5) @ wts / wts.sum())
            err = math.hypot(got[0] - expected[0], got[1] - expected[1])
            worst = max(worst, err)
            lines.append(f"  marker {'RGB'[ch]} view yaw/pitch/roll {view}: expected ({expected[0]:.2f}, {expected[1]:.2f}) px, Mitsuba ({got[0]:.2f}, {got[1]:.2f}) px, |d| = {err:.2f}")
    return worst, lines


def row_mapping_test():
    """A panorama whose value is its rows' zenith angle (luxcheck convention), given to Mitsuba
    as is: the rendered value minus the true zenith angle of each pixel's direction is
    (90 deg - theta)/h if Mitsuba's rows run pole-to-pole (theta_j = pi j/(h-1)), 0 if they
    follow luxcheck. Returns (measured mean difference, that prediction), degrees."""
    h, w = 512, 1024
    theta_rows = (np.arange(h) + 0.5) / h * 180.0
    env = np.repeat(np.repeat(theta_rows[:, None, None], w, 1), 3, 2)
    view, focal, size = (0.0, 10.0, 0.0), 35.0, (120, 80)
    img = render(env, view, focal, size, 16, luxcheck_rows=False)
    f_px = focal / (SENSOR[0] / size[0])
    ys, xs = np.mgrid[0:size[1], 0:size[0]] + 0.5
    d = np.stack([(xs - size[0] / 2) / f_px, -(ys - size[1] / 2) / f_px, -np.ones_like(xs)], -1) @ rotation(*view).T
    theta = np.degrees(np.arccos(d[..., 1] / np.linalg.norm(d, axis=-1)))
    return float((img[..., 0] - theta).mean()), float(((90.0 - theta) / h).mean())


def expected_ratio(render_sat, k):
    """Clipped-luminance ratio pred/render when pred = k * render per channel, both clipped at 1
    per channel, over luxcheck's valid pixels (the 1-pixel border is left out)."""
    r = render_sat[1:-1, 1:-1]
    return float((np.minimum(k * r, 1.0) @ SRGB_Y).sum() / (np.minimum(r, 1.0) @ SRGB_Y).sum())


def frame_toml(file, view, focal, settings=False):
    """A render frame; its camera is `ev100`, or with `settings` the equivalent N = 1, S = 100,
    t = 2^-EV100 s (what luxcheck uses for `ev100`)."""
    camera = f'f_number = 1.0\nexposure_time = "1/{2 ** EV100:.0f}"\niso = 100\n' if settings else f"ev100 = {EV100}\n"
    return (f'[[capture.frames]]\nrender = "{file}"\nunits = "saturation"\n{camera}'
            f'view = {{ yaw_deg = {view[0]}, pitch_deg = {view[1]}, roll_deg = {view[2]} }}\n'
            f'lens = {{ projection = "rectilinear", focal_length_mm = {focal}, sensor_width_mm = {SENSOR[0]}, '
            f'sensor_height_mm = {SENSOR[1]}, image_distance_m = {focal / 1000.0} }}\n\n')


def write_capture(folder, cid, scene_rgb, frames, settings=False):
    """frames: (file name, view, focal, pixels in saturation units)."""
    (folder / "frames").mkdir(parents=True, exist_ok=True)
    write_exr(folder / "scene.exr", scene_rgb)
    text = (f"# Render capture written by scripts/crosscheck_mitsuba.py: Mitsuba 3 renders of the colour-hdri-calibrated\n"
            f"# HDRI with pixel = L / (1.2 * 2^EV100); the truth (expected ratio per frame) is in truth.json.\n"
            f'[capture]\nid = "{cid}"\nhdri = "scene.exr"\ncolourspace = "sRGB"\nlux = {LUX}\n\n')
    for name, view, focal, px in frames:
        write_exr(folder / "frames" / name, px)
        text += frame_toml(f"frames/{name}", view, focal, settings)
    (folder / "capture.toml").write_text(text)


def run_rows(luxcheck, manifest, out):
    """``luxcheck run`` of ``manifest`` into ``out`` (exit 1, a failed tier, is a result); the
    rows of its summary.json."""
    run_luxcheck(luxcheck, ["--quiet", "run", manifest, "-o", out, "--no-plots", "--method", "exact,lagarde2016"], ok=(0, 1))
    return json.loads((out / "summary.json").read_text())["rows"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--luxcheck", default=default_luxcheck())
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--dataset-out", type=Path, help="also write a two-frame render capture here (the default dataset's)")
    ap.add_argument("--keep", type=Path, help="keep the work folder here")
    args = ap.parse_args()
    t0 = time.time()
    ok = True

    worst, lines = marker_test()
    print(f"marker test (axis mapping, tolerance {MARKER_TOL_PX} px): worst {worst:.2f} px")
    print("\n".join(lines))
    if not worst <= MARKER_TOL_PX:
        print("FAIL: Mitsuba markers are not where the mapping puts them")
        ok = False

    measured, pole_to_pole = row_mapping_test()
    print(f"row mapping: Mitsuba reads zenith angle + {measured:.5f} deg on average; pole-to-pole rows predict "
          f"+{pole_to_pole:.5f}, luxcheck's rows 0 (tolerance 10 %)")
    if not abs(measured - pole_to_pole) <= 0.1 * abs(pole_to_pole):
        print("FAIL: Mitsuba's envmap rows are not pole-to-pole; mitsuba_rows() is wrong")
        ok = False

    scene = read_exr(HDRI)
    calibrated = absolute_luminance_calibration_Lagarde2016(scene, LUX)
    work = Path(tempfile.mkdtemp(prefix="luxcheck-mitsuba-"))
    try:
        frames, missing, truth = [], [], {}
        t_render = time.time()
        for vi, view in enumerate(VIEWS):
            for focal in FOCALS:
                luminance = render(calibrated, view, focal, SIZE, args.spp, seed=vi * 7 + int(focal))
                engine = luminance / (SATURATION_FACTOR * 2.0 ** EV100)
                no_factor = luminance / 2.0 ** EV100
                name = f"v{vi}_f{int(focal)}"
                frames.append((f"{name}.exr", view, focal, engine))
                missing.append((f"{name}_no1.2.exr", view, focal, no_factor))
                k = Q_LENS * 1.0 / ENGINE_Q
                truth[name] = {"engine": expected_ratio(engine, k), "missing": expected_ratio(no_factor, k / SATURATION_FACTOR),
                               "clipped_pixels": int((engine > 1.0).any(axis=-1).sum()),
                               "missing_clipped_pixels": int((no_factor > 1.0).any(axis=-1).sum())}
        t_render = time.time() - t_render
        write_capture(work / "engine", "mitsuba-engine", scene, frames)
        write_capture(work / "missing", "mitsuba-missing-1.2", scene, missing)
        rows = run_rows(args.luxcheck, work / "engine" / "capture.toml", work / "out-engine")
        rows += run_rows(args.luxcheck, work / "missing" / "capture.toml", work / "out-missing")

        print(f"\nMitsuba {mi.__version__} scalar_rgb, {len(frames)} views x 2 exposures, {SIZE[0]}x{SIZE[1]} px, {args.spp} spp, "
              f"EV100 {EV100}; k = q(F/i)^2/0.65 = {Q_LENS / ENGINE_Q:.6f}")
        print(f"{'frame':<10} {'yaw/pitch/roll':<18} {'F mm':>5} {'expected':>9} {'luxcheck':>9} {'rel':>9} {'exact':>9} {'log2MAD':>8} {'clipped px':>10}  tier  convention")
        by_file = {}
        for r in rows:
            if r.get("method") in ("lagarde2016", "exact"):
                by_file.setdefault(Path(r.get("raw") or "").name, {})[r["method"]] = r
        results = []
        for kind, lst in (("engine", frames), ("missing", missing)):
            for name, view, focal, _ in lst:
                key = name[:-4].replace("_no1.2", "")
                row = by_file.get(name, {}).get("lagarde2016")
                exact = by_file.get(name, {}).get("exact")
                expected = truth[key][kind]
                if row is None or row.get("clipped_ratio") is None:
                    print(f"FAIL: no luxcheck row for {name}: {row and row.get('error')}")
                    ok = False
                    continue
                got = row["clipped_ratio"]
                rel = got / expected - 1.0
                flags = [f["kind"] for f in row.get("flags", [])]
                conv = ((row.get("explain") or {}).get("convention") or {}).get("name", "—")
                print(f"{name[:-4]:<10} {str(view):<18} {focal:>5.0f} {expected:>9.5f} {got:>9.5f} {rel:>+9.2e} {exact['clipped_ratio']:>9.5f} "
                      f"{row['log2_mad']:>8.4f} {truth[key]['clipped_pixels'] if kind == 'engine' else '':>10}  {row['tier']:<4}  {conv}")
                results.append({"frame": name, "kind": kind, "view": view, "focal_mm": focal, "expected": expected, "luxcheck": got,
                                "luxcheck_exact": exact["clipped_ratio"], "rel": rel, "log2_mad": row["log2_mad"], "tier": row["tier"],
                                "verdict": row["verdict"], "convention": conv, "flags": flags})
                if not abs(rel) <= RATIO_TOL:
                    print(f"  FAIL: ratio off by {rel:+.3%} (tolerance {RATIO_TOL:.1%})")
                    ok = False
                if not row["log2_mad"] <= MAD_TOL or "misaligned" in flags:
                    print(f"  FAIL: structure in the ratio map (log2 MAD {row['log2_mad']:.4f}, flags {flags})")
                    ok = False
                if kind == "engine" and truth[key]["clipped_pixels"] > 0 and "render_clipped" not in flags:
                    print("  FAIL: clipped render pixels not reported (render_clipped)")
                    ok = False
                if kind == "missing":
                    if row["tier"] in ("A", "B") or row["verdict"] != "fail":
                        print(f"  FAIL: the missing-1.2 render passed tier B ({row['tier']}, {row['verdict']})")
                        ok = False
                    if "missing_saturation_factor" not in conv:
                        print(f"  FAIL: the explanation does not name the missing saturation factor ({conv})")
                        ok = False
        engine_rows = [r for r in results if r["kind"] == "engine"]
        miss_rows = [r for r in results if r["kind"] == "missing"]
        if engine_rows and miss_rows:
            pairs = [m["luxcheck"] / e["luxcheck"] for e, m in zip(engine_rows, miss_rows)]
            print(f"\nmissing-1.2 / engine ratio: {min(pairs):.5f} – {max(pairs):.5f} (1/1.2 = {1 / 1.2:.5f}; clipping moves it)")
            for e, m in zip(engine_rows, miss_rows):
                key = e["frame"][:-4]
                # Without clipped pixels in either render the two ratios differ by exactly the factor.
                no_clip = truth[key]["clipped_pixels"] == 0 and truth[key]["missing_clipped_pixels"] == 0
                if no_clip and not abs(m["luxcheck"] / e["luxcheck"] * SATURATION_FACTOR - 1.0) <= RATIO_TOL:
                    print(f"  FAIL: {key}: missing-1.2 / engine = {m['luxcheck'] / e['luxcheck']:.5f}, not 1/1.2")
                    ok = False
        if args.dataset_out:
            out = args.dataset_out
            if out.exists():
                shutil.rmtree(out)
            chosen = [f for f in frames if f[0] in ("v0_f35.exr", "v2_f18.exr")]
            # The dataset's frames give the camera as f-number, time and ISO (EV100 13 = f/1,
            # 1/8192 s, ISO 100); the ev100 key itself is exercised by the runs above.
            write_capture(out, "render-mitsuba", scene, chosen, settings=True)
            (out / "truth.json").write_text(json.dumps({
                "id": "render-mitsuba", "source": "scripts/crosscheck_mitsuba.py (Mitsuba %s scalar_rgb, %d spp)" % (mi.__version__, args.spp),
                "hdri": "scene.exr (polyhaven-royal-esplanade's), calibrated by colour-hdri to %g lx for Mitsuba" % LUX,
                "convention": "pixel = L / (1.2 * 2^EV100), EV100 %g" % EV100,
                "k": Q_LENS / ENGINE_Q,
                "frames": [{"render": "frames/" + f[0], "view": f[1], "focal_length_mm": f[2],
                            "expected_clipped_ratio": truth[f[0][:-4]]["engine"],
                            "clipped_pixels": truth[f[0][:-4]]["clipped_pixels"]} for f in chosen],
            }, indent=2) + "\n")
            print(f"wrote the render capture to {out}")
        print(f"\nrender time {t_render:.1f} s; total {time.time() - t0:.1f} s; load average {os.getloadavg()[0]:.2f}")
        if args.keep:
            if args.keep.exists():
                shutil.rmtree(args.keep)
            shutil.copytree(work, args.keep)
            (args.keep / "results.json").write_text(json.dumps(results, indent=2))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
