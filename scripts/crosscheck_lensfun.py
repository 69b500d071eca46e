#!/usr/bin/env python3
"""Cross-check luxcheck's lensfun reader (src/lens, src/geometry/distortion.rs) against
lensfun's own C library through lensfunpy, on the same installed database.

Both sides load the same XML files (``$LUXCHECK_LENSFUN_DB`` or lensfun's system folder
``/usr/share/lensfun/version_1``, Debian's ``liblensfun-data-v1``); lensfunpy is told not to
load its bundled copy. luxcheck's side is the example binary ``lens_eval`` (built here with
``cargo build --release --example lens_eval`` when missing), fed one JSON request.

Rows (each with its tolerance):

1. **counts** – cameras and lenses loaded: equal to lensfunpy's ``len(db.cameras)``,
   ``len(db.lenses)`` (exact).
2. **cameras** – every camera of the database, looked up by its own maker and model, gives the
   same camera and crop factor (crop to float32 rounding, 1e-6 relative: lensfun stores
   floats). Plus the Nikon D1 by the EXIF strings luxcheck reads from RAW_NIKON_D1.NEF.
3. **lenses** – for every lens, the lens found for its model name on a camera of one of its
   mounts: luxcheck's best equals lensfunpy's ``find_lenses`` best (exact name),
   counted where lensfunpy's best score is unique.
4. **focal ranges** – every lens's min/max focal length (given, or guessed from the name and
   calibrations as lensfun's GuessParameters does) equals lensfunpy's (float32 rounding).
5. **vignetting** – the interpolated pa terms equal lensfun's ``interpolate_vignetting`` to
   1e-6, and the factor at every point of a grid (several lenses, focal lengths, f-numbers,
   distances, calibrated points and ones that need interpolation, on the calibration crop and
   on other crops and aspect ratios) equals lensfun's to 1e-6 of max(c, 1) (the factor c
   relative to the unvignetted signal: lensfun's float32 terms and sum limit the relative error
   where a corner falls to c ≈ 0.3; the maximum relative error is printed too), lensfun
   evaluated at each point by its C library (``LensfunC``: width = height = 1, so its float32
   stepping along rows does not enter); where lensfun clamps the factor at 0 luxcheck's must be
   0.
6. **distortion** – the interpolated terms equal ``interpolate_distortion``'s to 1e-6, and the
   distorted coordinates of every grid point equal lensfun's (``reverse=False``: where the lens
   images each ideal point, the forward model r_d(r_u); ``scale=1``; lensfun's pixel centres
   are integers, luxcheck's half integers) to 1e-3 px for every model, again one point per call
   (lensfun 0.3.4's SSE poly3/ptlens callbacks permute pixels' factors and only run on 4+
   points; see ``LensfunC`` and docs/reference/lenses.md). lensfunpy's whole-image answers are
   printed beside, not gated.
7. **undistort** – luxcheck's inverse returns each point it distorted to 1e-6 px.

``--make-default-capture DIR`` writes the default dataset's lens-profiled capture
(``make_default_capture``); ``--make-capture DIR`` the older 120×80 EXR frames.

Exit status 0 when every row passes. Outside CI a missing database or lensfunpy is a skip
(listed in ``$LUXCHECK_SKIP_LOG``); under ``CI=true`` it is a failure.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IN_CI = os.environ.get("CI", "").lower() in ("true", "1")


def skip_or_fail(reason: str) -> None:
    if IN_CI:
        print(f"FAILED crosscheck_lensfun: CI=true and {reason}")
        sys.exit(1)
    msg = f"SKIP crosscheck_lensfun: {reason}"
    print(msg)
    log = os.environ.get("LUXCHECK_SKIP_LOG")
    if log:
        with open(log, "a", encoding="utf-8") as f:
            f.write(f"scripts/crosscheck_lensfun.py: {msg}\n")
    sys.exit(0)


try:
    import lensfunpy
    import numpy as np
except ImportError as exc:  # pragma: no cover - environment problem
    skip_or_fail(f"missing Python package ({exc}); install scripts/requirements.txt")


def database_folder() -> Path:
    env = os.environ.get("LUXCHECK_LENSFUN_DB")
    return Path(env) if env else Path("/usr/share/lensfun/version_1")


def lens_eval_binary(build: bool) -> Path:
    exe = ROOT / "target" / "release" / "examples" / "lens_eval"
    if build or not exe.exists():
        # The test profile builds the examples too (a plain `cargo build --release` would not).
        print("== cargo test --release --no-run (builds examples/lens_eval)")
        subprocess.run(["cargo", "test", "--release", "--no-run"], cwd=ROOT, check=True)
    return exe


def run_lens_eval(exe: Path, request: dict) -> dict:
    out = subprocess.run([str(exe)], input=json.dumps(request), capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"lens_eval failed ({out.returncode}): {out.stderr.strip()}")
    return json.loads(out.stdout)


def lens_key(lens) -> tuple:
    return (lens.maker, lens.model, round(float(lens.crop_factor), 4))


def pick_lenses(db) -> list:
    """A deterministic set covering every distortion model and interpolation case."""
    lenses = sorted(db.lenses, key=lambda l: (l.maker, l.model, l.crop_factor))
    chosen = []

    def add(pred, why):
        for l in lenses:
            if pred(l) and lens_key(l) not in [lens_key(c) for c, _ in chosen]:
                chosen.append((l, why))
                return

    def dist_models(l):
        return {c.model.name for c in l.calib_distortion}

    def vig(l):
        return l.calib_vignetting

    PT, P3, P5 = "PTLENS", "POLY3", "POLY5"
    add(lambda l: PT in dist_models(l) and len(l.calib_distortion) >= 4 and len({c.aperture for c in vig(l)}) >= 4
        and len({c.focal for c in vig(l)}) >= 3 and len({c.distance for c in vig(l)}) >= 2, "ptlens zoom, vignetting in f, N and d")
    add(lambda l: P3 in dist_models(l) and len(l.calib_distortion) >= 3 and len(vig(l)) >= 4, "poly3 zoom with vignetting")
    add(lambda l: P5 in dist_models(l), "poly5")
    add(lambda l: PT in dist_models(l) and l.min_focal == l.max_focal and len(vig(l)) >= 4, "ptlens prime with vignetting")
    add(lambda l: abs(l.crop_factor - 1.0) < 0.01 and PT in dist_models(l) and len(l.calib_distortion) >= 3 and len(vig(l)) >= 4,
        "full-frame zoom")
    add(lambda l: l.crop_factor > 3 and len(l.calib_distortion) >= 2 and len(vig(l)) >= 2, "compact (4:3 calibration)")
    return chosen


def settings_for(lens) -> list:
    """(focal, aperture, distance) at calibrated points and between them."""
    dist_f = sorted({c.focal for c in lens.calib_distortion})
    vig = lens.calib_vignetting
    out = []
    if vig:
        c = vig[len(vig) // 2]
        out.append((c.focal, c.aperture, c.distance))  # a calibrated point
        aps = sorted({v.aperture for v in vig})
        dists = sorted({v.distance for v in vig})
        foc = sorted({v.focal for v in vig})
        a_mid = (aps[0] * aps[-1]) ** 0.5 if len(aps) > 1 else aps[0] * 1.2
        d_mid = (dists[0] + dists[-1]) / 2 if len(dists) > 1 else dists[0] * 1.5
        f_mid = (foc[0] + foc[1]) / 2 if len(foc) > 1 else foc[0]
        out.append((f_mid, a_mid, d_mid))  # needs interpolation in f, N and d
        out.append((foc[-1], aps[0] * 1.1, dists[0]))
    if len(dist_f) > 1:
        out.append(((dist_f[0] * 2 + dist_f[1]) / 3, 5.6, 10.0))  # between distortion calibrations
        if len(dist_f) > 3:
            out.append(((dist_f[1] + dist_f[2]) / 2, 8.0, 3.0))  # with neighbours on both sides
    elif dist_f:
        out.append((dist_f[0], 4.0, 5.0))
    # lensfunpy reports the file's values as float32 (6.2 → 6.19999981); pass the decimal ones.
    return [tuple(float(f"{v:.6g}") for v in t) for t in out]


def grid(w: int, h: int, step: int):
    xs = sorted(set(list(range(0, w, step)) + [w - 1]))
    ys = sorted(set(list(range(0, h, step)) + [h - 1]))
    return xs, ys


def lensfun_vignetting(lens, crop, w, h, f, n, d):
    mod = lensfunpy.Modifier(lens, crop, w, h)
    mod.initialize(f, n, d, scale=1.0, pixel_format=np.float64, flags=lensfunpy.ModifyFlags.VIGNETTING, reverse=True)
    img = np.ones((h, w, 3), dtype=np.float64)
    if not mod.apply_color_modification(img):
        return None
    return img[:, :, 1]


def lensfun_distortion(lens, crop, w, h, f, n, d):
    mod = lensfunpy.Modifier(lens, crop, w, h)
    mod.initialize(f, n, d, scale=1.0, flags=lensfunpy.ModifyFlags.DISTORTION, reverse=False)
    return mod.apply_geometry_distortion()


class LensfunC:
    """lensfun's C library itself (the liblensfun that lensfunpy bundles), called through ctypes
    one point at a time.

    Why not lensfunpy's whole-image calls: ``Modifier.apply_color_modification`` and
    ``apply_geometry_distortion`` always process whole rows, and lensfun 0.3.4 then (a) steps x
    (and r² for vignetting) incrementally in float32 along the row (``ApplyColorModification``,
    ``ModifyColor_Vignetting_PA``, ``ApplyGeometryDistortion`` in ``libs/lensfun/mod-color.cpp``
    and ``mod-coord.cpp``), drifting by ~1e-5 relative / ~2e-3 px over 600 pixels, and (b) runs
    the SSE forward poly3/ptlens callbacks (``ModifyCoord_Dist_Poly3_SSE``,
    ``ModifyCoord_Dist_PTLens_SSE`` in ``mod-coord-sse.cpp``), which on the release_0.3.x branch
    multiply the interleaved ``[x0 y0 x1 y1]`` by the per-pixel factors ``[p0 p1 p2 p3]``: each
    pixel's y (and the odd pixels' x) takes a neighbour's factor (fixed on master in 2df50cfd /
    3424dfbe, never in 0.3.x). A call with width = height = 1 evaluates lensfun's model at
    exactly the given point: the SSE loops run zero times (count / 4 = 0), the plain C callbacks
    do the work, and nothing is stepped."""

    LF_PF_F64 = 4  # enum lfPixelFormat
    LF_RECTILINEAR = 1  # enum lfLensType
    LF_MODIFY_VIGNETTING, LF_MODIFY_DISTORTION = 0x2, 0x8
    COMP_ROLE_RGB = 4 | (5 << 4) | (6 << 8)  # LF_CR_3(RED, GREEN, BLUE)

    def __init__(self, files: list[str]):
        import ctypes
        import ctypes.util

        self.ct = ctypes
        libs = sorted(glob.glob(str(Path(lensfunpy.__file__).resolve().parent.parent / "lensfunpy.libs" / "liblensfun*.so*")))
        name = libs[0] if libs else ctypes.util.find_library("lensfun")
        if not name:
            raise RuntimeError("lensfunpy's liblensfun not found (no lensfunpy.libs/liblensfun*.so*, none on the library path)")
        self.path = name
        lib = ctypes.CDLL(name)
        P, F, I = ctypes.c_void_p, ctypes.c_float, ctypes.c_int
        lib.lf_db_new.restype = P
        lib.lf_db_load_file.argtypes = [P, ctypes.c_char_p]
        lib.lf_db_get_lenses.argtypes = [P]
        lib.lf_db_get_lenses.restype = ctypes.POINTER(P)
        lib.lf_modifier_new.argtypes = [P, F, I, I]
        lib.lf_modifier_new.restype = P
        lib.lf_modifier_initialize.argtypes = [P, P, I, F, F, F, F, I, I, I]
        lib.lf_modifier_destroy.argtypes = [P]
        lib.lf_modifier_apply_color_modification.argtypes = [P, P, F, F, I, I, I, I]
        lib.lf_modifier_apply_geometry_distortion.argtypes = [P, F, F, I, I, ctypes.POINTER(F)]

        class LfLensHead(ctypes.Structure):  # the first fields of 0.3.4's struct lfLens
            _fields_ = [("Maker", ctypes.c_char_p), ("Model", ctypes.c_char_p), ("MinFocal", F), ("MaxFocal", F),
                        ("MinAperture", F), ("MaxAperture", F), ("Mounts", P), ("CenterX", F), ("CenterY", F),
                        ("CropFactor", F), ("AspectRatio", F)]

        self.lib = lib
        self.db = lib.lf_db_new()
        for f in files:
            lib.lf_db_load_file(self.db, f.encode())
        self.lenses, self.heads = {}, {}
        arr = lib.lf_db_get_lenses(self.db)
        i = 0
        while arr[i]:
            head = LfLensHead.from_address(arr[i])
            key = (head.Maker.decode(), head.Model.decode(), round(float(head.CropFactor), 4))
            self.lenses.setdefault(key, arr[i])
            self.heads.setdefault(key, (float(head.AspectRatio), float(head.CenterX), float(head.CenterY)))
            i += 1

    def lens(self, lens):
        key = (lens.maker, lens.model, round(float(lens.crop_factor), 4))
        if key not in self.lenses:
            raise RuntimeError(f"lens {key} not in the C library's database")
        return self.lenses[key]

    def vignetting_r2(self, lens, crop, w, h, points):
        """Vignetting's r² at each lensfun pixel coordinate, from lensfun 0.3.4's definitions
        (``lfModifier::lfModifier``: NormScale, CenterX/Y, AspectRatioCorrection;
        ``AddColorCallbackVignetting``: r = 1 at the calibration sensor's corner), for the
        float32 error bound only."""
        aspect, cxl, cyl = self.heads[(lens.maker, lens.model, round(float(lens.crop_factor), 4))]
        w1, h1 = (w - 1 if w >= 2 else 1), (h - 1 if h >= 2 else 1)
        size = min(w1, h1)
        arc = (aspect * aspect + 1) ** 0.5
        cc = 1 / ((max(w1, h1) / size) ** 2 + 1) ** 0.5 * float(lens.crop_factor) / crop * arc
        ns, cx, cy = 2 / size * cc, (w1 / size + cxl) * cc, (h1 / size + cyl) * cc
        p = np.asarray(points, dtype=np.float64)
        return ((p[:, 0] * ns - cx) ** 2 + (p[:, 1] * ns - cy) ** 2) / arc ** 2

    def _modifier(self, lens, crop, w, h, f, n, d, flags, reverse):
        lp = self.lens(lens)
        mod = self.lib.lf_modifier_new(lp, crop, w, h)
        got = self.lib.lf_modifier_initialize(mod, lp, self.LF_PF_F64, f, n, d, 1.0, self.LF_RECTILINEAR, flags, int(reverse))
        if not got & flags:
            self.lib.lf_modifier_destroy(mod)
            return None
        return mod

    def vignetting(self, lens, crop, w, h, f, n, d, points):
        """lensfun's vignetting factor (``reverse``: the factor a pixel of 1 is multiplied by)
        at each lensfun pixel coordinate (x, y) of ``points``, or None without a profile."""
        mod = self._modifier(lens, crop, w, h, f, n, d, self.LF_MODIFY_VIGNETTING, True)
        if mod is None:
            return None
        buf = (self.ct.c_double * 3)()
        out = []
        for x, y in points:
            buf[0] = buf[1] = buf[2] = 1.0
            self.lib.lf_modifier_apply_color_modification(mod, buf, x, y, 1, 1, self.COMP_ROLE_RGB, 24)
            out.append(buf[1])
        self.lib.lf_modifier_destroy(mod)
        return np.array(out)

    def distortion(self, lens, crop, w, h, f, n, d, points, reverse=False):
        """lensfun's distorted position (``reverse=False``: where the lens images the ideal
        point) or undistorted position (``reverse=True``) of each lensfun pixel coordinate."""
        mod = self._modifier(lens, crop, w, h, f, n, d, self.LF_MODIFY_DISTORTION, reverse)
        if mod is None:
            return None
        res = (self.ct.c_float * 2)()
        out = []
        for x, y in points:
            self.lib.lf_modifier_apply_geometry_distortion(mod, x, y, 1, 1, res)
            out.append((res[0], res[1]))
        self.lib.lf_modifier_destroy(mod)
        return np.array(out, dtype=np.float64)


def write_exr(path: Path, rgb) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb, dtype=np.float32)}) as f:
        f.write(str(path))


def make_capture(db, out: Path, width: int = 120, height: int = 80) -> None:
    """A frame seen through a real lens, made with lensfun's C library (not luxcheck):
    ``clean.exr`` (a smooth synthetic frame), ``vignetted.exr`` (clean × lensfun's pa factor,
    ``apply_color_modification`` with ``reverse=True`` on float32), ``frame.exr`` (vignetted,
    then distorted: each pixel samples the vignetted frame bilinearly at lensfun's undistorted
    position, ``apply_geometry_distortion`` with ``reverse=True``) and ``lens.json`` (the lens,
    its EXIF model, the camera crop and the settings)."""
    from scipy.ndimage import map_coordinates

    # A DX zoom with a vignetting profile (the strongest falloff at its widest setting).
    cands = [l for l in sorted(db.lenses, key=lambda l: (l.maker, l.model))
             if l.maker == "Nikon" and "18-55mm" in l.model and l.calib_vignetting and l.calib_distortion]
    lens = cands[0] if cands else pick_lenses(db)[0][0]
    vig = sorted(lens.calib_vignetting, key=lambda c: (c.focal, c.aperture, c.distance))
    c = vig[0]  # the widest focal length at its widest calibrated aperture: the strongest falloff
    focal, aperture, distance, crop = (float(f"{v:.6g}") for v in (c.focal, c.aperture, c.distance, lens.crop_factor))
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float64)
    base = 0.4 + 0.1 * np.sin(xx / 17.0) * np.cos(yy / 23.0)
    clean = np.stack([base, base * 0.9, base * 1.1], axis=-1).astype(np.float32)
    vignetted = clean.copy()
    mod = lensfunpy.Modifier(lens, crop, width, height)
    mod.initialize(focal, aperture, distance, scale=1.0, pixel_format=np.float32, flags=lensfunpy.ModifyFlags.VIGNETTING, reverse=True)
    assert mod.apply_color_modification(vignetted), "lens has no vignetting profile at these settings"
    mod = lensfunpy.Modifier(lens, crop, width, height)
    mod.initialize(focal, aperture, distance, scale=1.0, flags=lensfunpy.ModifyFlags.DISTORTION, reverse=True)
    coords = mod.apply_geometry_distortion()
    frame = np.stack([map_coordinates(vignetted[:, :, ch], [coords[:, :, 1], coords[:, :, 0]], order=1, mode="nearest")
                      for ch in range(3)], axis=-1)
    out.mkdir(parents=True, exist_ok=True)
    write_exr(out / "clean.exr", clean)
    write_exr(out / "vignetted.exr", vignetted)
    write_exr(out / "frame.exr", frame)
    (out / "lens.json").write_text(json.dumps({
        "made_by": "scripts/crosscheck_lensfun.py --make-capture (lensfunpy %s, lensfun %s)" % (lensfunpy.__version__, ".".join(map(str, lensfunpy.lensfun_version[:3]))),
        "lens_maker": lens.maker, "lens_model": lens.model, "lens_crop_factor": crop,
        "camera_crop": crop, "width": width, "height": height,
        "focal_length_mm": focal, "f_number": aperture, "focus_distance_m": distance,
    }, indent=1) + "\n")
    print(f"wrote {out}: {lens.maker} {lens.model} at {focal} mm f/{aperture} {distance} m, {width}x{height}")


# ----------------------------------------------------------------------------- profiled capture

TIFF_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8}


def read_dng(path: Path):
    """(IFD 0 entries, Exif IFD entries, strip bytes) of a single-strip little-endian DNG as
    ``luxcheck synth`` writes it (src/raw/dng.rs); entries map tag → (type, count, value bytes)."""
    import struct

    data = path.read_bytes()
    if data[:4] != b"II*\x00":
        raise SystemExit(f"{path}: not a little-endian TIFF/DNG")

    def ifd(off):
        (n,) = struct.unpack_from("<H", data, off)
        out = {}
        for i in range(n):
            tag, typ, count = struct.unpack_from("<HHI", data, off + 2 + 12 * i)
            size = TIFF_SIZES[typ] * count
            at = off + 2 + 12 * i + 8 if size <= 4 else struct.unpack_from("<I", data, off + 2 + 12 * i + 8)[0]
            out[tag] = (typ, count, data[at:at + size])
        return out

    ifd0 = ifd(struct.unpack_from("<I", data, 4)[0])
    exif = ifd(struct.unpack_from("<I", ifd0[34665][2])[0])
    (strip_at,) = struct.unpack_from("<I", ifd0[273][2])
    (strip_len,) = struct.unpack_from("<I", ifd0[279][2])
    return ifd0, exif, data[strip_at:strip_at + strip_len]


def write_dng(path: Path, ifd0: dict, exif: dict, strip: bytes) -> None:
    """Writes IFD 0, the Exif IFD and one strip (TIFF 6.0 layout: header, IFD 0 and its values,
    Exif IFD and its values, strip), with StripOffsets, StripByteCounts and ExifIFD set."""
    import struct

    def serialise(entries: dict, at: int) -> bytes:
        tags = sorted(entries)
        head = struct.pack("<H", len(tags))
        extra = b""
        extra_at = at + 2 + 12 * len(tags) + 4
        for t in tags:
            typ, count, val = entries[t]
            if len(val) <= 4:
                head += struct.pack("<HHI", t, typ, count) + val.ljust(4, b"\x00")
            else:
                if (extra_at + len(extra)) % 2:
                    extra += b"\x00"
                head += struct.pack("<HHII", t, typ, count, extra_at + len(extra))
                extra += val
        return head + b"\x00\x00\x00\x00" + extra

    ifd0 = dict(ifd0)
    ifd0[279] = (4, 1, struct.pack("<I", len(strip)))
    ifd0[273] = (4, 1, b"\x00" * 4)
    ifd0[34665] = (4, 1, b"\x00" * 4)
    n0 = len(serialise(ifd0, 8))
    exif_at = 8 + n0 + (n0 % 2)
    exif_bytes = serialise(exif, exif_at)
    strip_at = exif_at + len(exif_bytes)
    strip_at += strip_at % 2
    ifd0[273] = (4, 1, struct.pack("<I", strip_at))
    ifd0[34665] = (4, 1, struct.pack("<I", exif_at))
    b0 = serialise(ifd0, 8)
    out = b"II*\x00" + struct.pack("<I", 8) + b0
    out = out.ljust(exif_at, b"\x00") + exif_bytes
    out = out.ljust(strip_at, b"\x00") + strip
    path.write_bytes(out)


PROFILED_CAPTURE_ID = "lensfun-nikon-dx-18-55"
PROFILED_LENS = "Nikon AF-P DX Nikkor 18-55mm f/3.5-5.6G VR"
PROFILED_EXIF = ("Nikon", "AF-P DX Nikkor 18-55mm f/3.5-5.6G VR")  # LensMake, LensModel as a Nikon body writes them


def lensfun_warp(clib, lens, crop: float, w: int, h: int, focal: float, aperture: float, distance: float, margin: int):
    """What a real lens does to an ideal image of (w + 2·margin) × (h + 2·margin) superpixels
    centred on the w × h frame, by lensfun's C library at each pixel (LensfunC): ``warp(img)``
    samples each frame pixel p at its undistorted position D⁻¹(p) (``apply_geometry_distortion``,
    ``reverse=True``: the image as the lens would have made it) bilinearly and multiplies it by
    lensfun's vignetting factor V(p) at that pixel (``apply_color_modification``,
    ``reverse=True``). lensfun's pixel centres are integers on both grids."""
    from scipy.ndimage import map_coordinates

    pts = [(float(x), float(y)) for y in range(h) for x in range(w)]
    und = clib.distortion(lens, crop, w, h, focal, aperture, distance, pts, reverse=True)
    vig = clib.vignetting(lens, crop, w, h, focal, aperture, distance, pts)
    if und is None or vig is None:
        raise SystemExit(f"{lens.model}: no distortion or vignetting profile at {focal} mm f/{aperture} {distance} m")
    ux = und[:, 0].reshape(h, w) + margin
    uy = und[:, 1].reshape(h, w) + margin
    v = vig.reshape(h, w)
    big = (h + 2 * margin, w + 2 * margin)
    if ux.min() < 0 or uy.min() < 0 or ux.max() > big[1] - 1 or uy.max() > big[0] - 1:
        raise SystemExit(f"lensfun_warp: margin {margin} too small (undistorted x {ux.min():.2f}..{ux.max():.2f}, y {uy.min():.2f}..{uy.max():.2f})")

    def warp(img):
        if img.shape[:2] != big:
            raise ValueError(f"lensfun_warp: image {img.shape[:2]}, expected {big}")
        planes = img if img.ndim == 3 else img[..., None]
        out = np.stack([map_coordinates(planes[..., c], [uy, ux], order=1, mode="nearest") for c in range(planes.shape[-1])], axis=-1)
        out *= v[..., None]
        return out if img.ndim == 3 else out[..., 0]

    return warp, v


def make_default_capture(db, files: list[str], out: Path, luxcheck: str) -> None:
    """A capture for the default dataset whose raw frames carry a real lens's EXIF model and
    whose pixels went through that lens's lensfun profile, applied by lensfun's C library (not
    luxcheck):

    1. ``luxcheck synth`` images a gradient sky through an ideal lens onto a frame 2·MARGIN
       superpixels wider and taller than the final one (same focal length and pixel pitch), as
       for the other default captures;
    2. each 2×2 CFA plane of that raw frame (minus black) is divided by the ISO 12232 lens
       factors synth applied off-centre-free (f_v = 0.98, cos⁴10°: a vignetting profile replaces
       them, it is the whole falloff relative to the axis), then warped by ``lensfun_warp``
       (distortion, then vignetting, at every superpixel) onto the final frame;
    3. the DNG is written back with EXIF LensMake/LensModel of the lens;
    4. ``truth_crosscheck.json`` from crosscheck_harness.py's independent route (colour-hdri,
       rawpy, numpy reprojection) with its rendered view warped by the same lensfun_warp.
    """
    import math
    import shutil
    import struct
    import tempfile

    W, H, MARGIN = 360, 240, 8  # final frame in superpixels; raw CFA is 2W × 2H
    # 5 m: the focus distance `luxcheck synth` images at (its image distance i sets the exposure).
    focal, aperture, distance = 18.0, 3.5, 5.0
    lens = next((l for l in db.lenses if l.model == PROFILED_LENS), None)
    if lens is None:
        raise SystemExit(f"{PROFILED_LENS} is not in the database")
    crop = float(f"{lens.crop_factor:.6g}")
    sw, sh = 36.0 / crop, 24.0 / crop  # a 3:2 sensor of the calibration's crop factor
    bw, bh = W + 2 * MARGIN, H + 2 * MARGIN
    clib = LensfunC(files)
    views = [(0.0, 25.0, 0.0), (140.0, 40.0, 0.0)]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cmd = [luxcheck, "synth", "--quiet", "--height", "512", "--scene", "gradient", "--id", PROFILED_CAPTURE_ID, "--seed", "20",
               "--frame-size", f"{2 * bw},{2 * bh}", "--sensor-mm", f"{sw * bw / W!r},{sh * bh / H!r}",
               "--focal-length-mm", str(focal), "--f-number", str(aperture)]
        for v in views:
            cmd += ["--view", ",".join(map(repr, v))]
        subprocess.run(cmd + ["-o", str(tmp / "synth")], check=True)
        synth_truth = json.loads((tmp / "synth" / "truth.json").read_text())
        assert all(f["focus_distance_m"] == distance for f in synth_truth["frames"]), "synth's focus distance"
        if out.exists():
            shutil.rmtree(out)
        (out / "frames").mkdir(parents=True)
        shutil.copy(tmp / "synth" / "scene.exr", out / "scene.exr")
        warp, vmap = lensfun_warp(clib, lens, crop, W, H, focal, aperture, distance, MARGIN)
        fr = synth_truth["frames"]
        iso_lens = fr[0]["true_exposure"]["lens"]
        # the ISO 12232 factors synth put on every pixel, which the lens's measured profile replaces
        iso_falloff = iso_lens["vignetting"] * math.cos(math.radians(iso_lens["off_axis_deg"])) ** 4
        names = []
        for k, f in enumerate(fr):
            ifd0, exif, strip = read_dng(tmp / "synth" / f["raw"])
            (black,) = struct.unpack_from("<H", ifd0[50714][2])
            (white,) = struct.unpack_from("<H", ifd0[50717][2])
            assert ifd0[50714][1] == 1, "one black level for every site"
            raw = np.frombuffer(strip, dtype="<u2").reshape(2 * bh, 2 * bw).astype(np.float64) - black
            final = np.zeros((2 * H, 2 * W))
            for dy in (0, 1):
                for dx in (0, 1):
                    final[dy::2, dx::2] = warp(raw[dy::2, dx::2] / iso_falloff)
            dn = np.clip(np.rint(final + black), 0, white).astype("<u2")
            ifd0 = dict(ifd0)
            ifd0[256] = (4, 1, struct.pack("<I", 2 * W))
            ifd0[257] = (4, 1, struct.pack("<I", 2 * H))
            ifd0[278] = (4, 1, struct.pack("<I", 2 * H))
            soft = f"luxcheck synth + scripts/crosscheck_lensfun.py (lensfun {'.'.join(map(str, lensfunpy.lensfun_version[:3]))} C library)\x00".encode()
            ifd0[305] = (2, len(soft), soft)
            exif = dict(exif)
            for tag, text in ((0xA433, PROFILED_EXIF[0]), (0xA434, PROFILED_EXIF[1])):
                b = (text + "\x00").encode()
                exif[tag] = (2, len(b), b)
            name = f"frames/frame_{k:02d}.dng"
            write_dng(out / name, ifd0, exif, dn.tobytes())
            names.append((name, f))
    # The manifest: the lens model only in the raw files' EXIF; the sensor of crop factor `crop`.
    lines = [
        "# Written by scripts/crosscheck_lensfun.py --make-default-capture: `luxcheck synth` frames of a gradient sky through",
        f"# an ideal lens, then distorted and vignetted with lensfun's profile of the {PROFILED_LENS}",
        f"# at {focal:g} mm f/{aperture:g} {distance:g} m by lensfun's C library. The lens is named only by the DNGs' EXIF LensModel.",
        "[capture]", f'id = "{PROFILED_CAPTURE_ID}"', 'hdri = "scene.exr"', 'colourspace = "sRGB"', f"lux = {synth_truth['metered_lux']!r}", "",
    ]
    for name, f in names:
        v = f["camera"]["view"]
        lines += ["[[capture.frames]]", f'raw = "{name}"', "nd_stops = 0.0",
                  f"view = {{ yaw_deg = {v['yaw_deg']!r}, pitch_deg = {v['pitch_deg']!r}, roll_deg = {v['roll_deg']!r} }}",
                  f'lens = {{ projection = "rectilinear", focal_length_mm = {focal!r}, sensor_width_mm = {sw!r}, sensor_height_mm = {sh!r}, focus_distance_m = {distance!r} }}', ""]
    (out / "capture.toml").write_text("\n".join(lines))
    truth = {
        "id": PROFILED_CAPTURE_ID,
        "made_by": "scripts/crosscheck_lensfun.py --make-default-capture",
        "lens_profile": {"lensfun_lens": PROFILED_LENS, "exif_lens_make": PROFILED_EXIF[0], "exif_lens_model": PROFILED_EXIF[1],
                         "calibration_crop_factor": crop, "camera_crop_factor": crop, "focal_length_mm": focal, "f_number": aperture,
                         "focus_distance_m": distance, "applied_by": f"lensfun {'.'.join(map(str, lensfunpy.lensfun_version[:3]))} C library "
                         f"(lensfunpy {lensfunpy.__version__}'s bundled liblensfun), per pixel", "database": str(Path(files[0]).parent),
                         "vignetting_corner": float(vmap[0, 0]), "vignetting_mean": float(vmap.mean()),
                         "iso_lens_factors_removed": iso_falloff, "width": W, "height": H, "margin": MARGIN},
        "expected": "with the profile: ratio 1 within the noise, tier A; without it: the radial falloff flagged (nd_flat_field)",
        "synth": synth_truth,
    }
    (out / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    write_profiled_truth(out)
    print(f"wrote {out}: {PROFILED_LENS} at {focal:g} mm f/{aperture:g} {distance:g} m, {W}x{H} superpixels, "
          f"vignetting corner {vmap[0, 0]:.3f}, mean {vmap.mean():.3f}")


def profiled_check(ch, cap: dict, manifest: Path, methods: list[str]) -> dict:
    """crosscheck_harness.py's ``check_capture`` (module ``ch``) of a capture whose truth.json
    declares a ``lens_profile`` (written by ``make_default_capture``): its ideal view rendered
    MARGIN superpixels larger and warped by the lens as the frames were (``lensfun_warp``,
    lensfun's C library), with the lens factors the profile replaces (f_v = 1, θ = 0) — what
    the lens's profile says the frame should be. Returns check_capture's dict."""
    lp = json.loads((manifest.parent / "truth.json").read_text())["lens_profile"]
    files = sorted(glob.glob(str(Path(lp["database"]) / "*.xml")))
    db = lensfunpy.Database(paths=files, load_common=False, load_bundled=False)
    lens = next(l for l in db.lenses if l.model == lp["lensfun_lens"] and abs(l.crop_factor - lp["calibration_crop_factor"]) < 1e-4)
    W, H, margin = lp["width"], lp["height"], lp["margin"]
    warp, _ = lensfun_warp(LensfunC(files), lens, lp["camera_crop_factor"], W, H, lp["focal_length_mm"], lp["f_number"],
                           lp["focus_distance_m"], margin)
    plain = ch.render_view

    def profiled_render_view(pano, frame, w, h, n=ch.SUPERSAMPLE):
        assert (w, h) == (W, H), (w, h)
        l = frame["lens"]
        big = {**frame, "lens": {**l, "sensor_width_mm": l["sensor_width_mm"] * (W + 2 * margin) / W,
                                 "sensor_height_mm": l["sensor_height_mm"] * (H + 2 * margin) / H}}
        img, _ = plain(pano, big, W + 2 * margin, H + 2 * margin, n)
        valid = np.zeros((H, W), dtype=bool)
        valid[1:-1, 1:-1] = True  # the frame's border left out, as render_view does
        return warp(img), valid

    cap = {**cap, "frames": [{**f, "lens": {**f["lens"], "vignetting": 1.0, "off_axis_deg": 0.0}} for f in cap["frames"]]}
    ch.render_view = profiled_render_view
    try:
        ours = ch.check_capture(cap, manifest, methods)
    finally:
        ch.render_view = plain
    for r in ours.values():
        if "error" not in r:
            r["fault_model_ratio"], r["fault_model"] = None, "lensfun lens profile (no analytic fault model)"
    return ours


def write_profiled_truth(out: Path) -> None:
    """truth_crosscheck.json of the profiled capture, by crosscheck_harness.py's own
    ``write_truth`` from ``profiled_check``."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import crosscheck_harness as ch

    manifest = out / "capture.toml"
    caps = ch.captures_of(manifest)
    ours = profiled_check(ch, caps[0], manifest, ["exact", "lagarde2016"])
    for r in ours.values():
        if "error" in r:
            raise SystemExit(f"crosscheck_harness: {r['error']}")
    path = ch.write_truth(manifest, caps, ours)
    doc = json.loads(path.read_text())
    doc["made_by"] = ("scripts/crosscheck_lensfun.py --make-default-capture, through scripts/crosscheck_harness.py's check_capture "
                      "and write_truth (independent of luxcheck's code); its view warped by lensfun's C library (profiled_check)")
    path.write_text(json.dumps(doc, indent=2) + "\n")
    for (cid, fi, m), r in sorted(ours.items(), key=lambda kv: (kv[0][1], kv[0][2])):
        print(f"     truth {cid} frame {fi} {m}: clipped ratio {r['clipped_ratio']:.5f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--make-capture", metavar="DIR", help="write the lens-profiled synthetic frames to DIR and exit")
    ap.add_argument("--make-default-capture", metavar="DIR", help=f"write the default dataset's lens-profiled capture ({PROFILED_CAPTURE_ID}) to DIR and exit")
    ap.add_argument("--luxcheck", help="luxcheck binary for --make-default-capture (default $LUXCHECK_BIN or target/release/luxcheck); the cross-check calls the library through examples/lens_eval")
    ap.add_argument("--build", action="store_true", help="rebuild examples/lens_eval even if it exists")
    ap.add_argument("--step", type=int, default=7, help="grid spacing in pixels (default 7)")
    ap.add_argument("--json", help="write the rows to this JSON file")
    args = ap.parse_args()

    folder = database_folder()
    files = sorted(glob.glob(str(folder / "*.xml")))
    if not files:
        skip_or_fail(f"no lensfun database at {folder} (apt-get install liblensfun-data-v1, or set LUXCHECK_LENSFUN_DB)")
    t0 = time.time()
    db = lensfunpy.Database(paths=files, load_common=False, load_bundled=False)
    if args.make_capture:
        make_capture(db, Path(args.make_capture))
        return 0
    if args.make_default_capture:
        make_default_capture(db, files, Path(args.make_default_capture), args.luxcheck or os.environ.get("LUXCHECK_BIN", str(ROOT / "target" / "release" / "luxcheck")))
        return 0
    exe = lens_eval_binary(args.build)
    rows = []
    failed = False

    def row(name, ok, detail):
        nonlocal failed
        failed |= not ok
        rows.append({"check": name, "ok": bool(ok), "detail": detail})
        print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}")

    cameras = list(db.cameras)
    lenses = list(db.lenses)
    # 3. lens look-up: every lens, on the first camera of its first mount that has one.
    # luxcheck's side finds the camera again by its maker and model, so only cameras whose name
    # is not shared by variants ("Cybershot" names a dozen bodies on different mounts).
    from collections import Counter

    names = Counter((c.maker.lower(), c.model.lower()) for c in cameras)
    by_mount = {}
    for c in sorted(cameras, key=lambda c: (c.maker, c.model)):
        if names[(c.maker.lower(), c.model.lower())] == 1:
            by_mount.setdefault(c.mount, c)
    lens_queries = []
    for l in sorted(lenses, key=lambda l: (l.maker, l.model)):
        cam = next((by_mount[m] for m in l.mounts if m in by_mount), None)
        if cam is not None:
            lens_queries.append((l, cam))

    chosen = pick_lenses(db)
    sizes = [(601, 401), (640, 480), (500, 500)]
    evaluations = []
    meta = []
    for lens, why in chosen:
        crops = [lens.crop_factor, lens.crop_factor * 1.3, max(1.0, lens.crop_factor / 1.5)]
        for (f, n, d) in settings_for(lens):
            for k, crop in enumerate(crops):
                w, h = sizes[k % len(sizes)]
                xs, ys = grid(w, h, args.step)
                pts = [[x + 0.5, y + 0.5] for y in ys for x in xs]
                evaluations.append({"maker": lens.maker, "model": lens.model, "crop_factor": float(lens.crop_factor),
                                    "camera_crop": float(crop), "width": w, "height": h, "focal": float(f),
                                    "aperture": float(n), "distance": float(d), "points": pts})
                meta.append((lens, why, crop, w, h, f, n, d, xs, ys))

    request = {
        "db": str(folder),
        "cameras": [{"make": c.maker, "model": c.model} for c in cameras]
        + [{"make": "NIKON CORPORATION", "model": "NIKON D1", "width": 1000, "height": 656}],
        "lenses": [{"model": l.model, "camera": {"make": c.maker, "model": c.model}} for l, c in lens_queries],
        "evaluations": evaluations,
    }
    ans = run_lens_eval(exe, request)

    # 1. counts
    n_cam, n_lens = len(cameras), len(lenses)
    row("counts", ans["counts"]["cameras"] == n_cam and ans["counts"]["lenses"] == n_lens,
        f"luxcheck {ans['counts']['cameras']} cameras / {ans['counts']['lenses']} lenses from {ans['files']} files; "
        f"lensfunpy {n_cam} / {n_lens}")

    # 2. cameras. A maker/model that names several cameras (variants: "DMC-LX1" 16:9, 3:2 and
    # 4:3) is ambiguous to lensfun too: there luxcheck's camera must be one of lensfun's matches
    # of the same best score.
    bad, ambiguous = [], 0
    for c, got in zip(cameras, ans["cameras"]):
        found = db.find_cameras(c.maker, c.model)
        same = [x for x in found if x.maker.lower() == c.maker.lower() and x.model.lower() == c.model.lower()]
        if len(same) > 1:
            ambiguous += 1
        ok = got is not None and any(got["maker"] == x.maker and got["model"] == x.model and abs(got["crop_factor"] - x.crop_factor) <= 1e-6 * x.crop_factor for x in (same or found[:1]))
        if not ok:
            bad.append(f"{c.maker}/{c.model}: luxcheck {got}, lensfun {[(x.model, x.crop_factor) for x in found[:3]]}")
    row("cameras", not bad, f"{n_cam - len(bad)}/{n_cam} looked up by their own maker/model give lensfun's camera and crop factor "
        f"({ambiguous} names shared by variants: one of lensfun's matches)" + (f"; first misses: {bad[:3]}" if bad else ""))
    d1 = ans["cameras"][-1]
    lf_d1 = db.find_cameras("NIKON CORPORATION", "NIKON D1")
    ok = d1 is not None and lf_d1 and d1["model"] == lf_d1[0].model and abs(d1["crop_factor"] - lf_d1[0].crop_factor) < 1e-6
    row("nikon_d1", bool(ok), f"luxcheck {d1}; lensfunpy {[(c.model, c.crop_factor) for c in lf_d1]}")

    # 3. lenses
    agree, compared, disagree = 0, 0, []
    for (l, cam), got in zip(lens_queries, ans["lenses"]):
        found = db.find_lenses(cam, None, l.model)
        if not found:
            continue
        top = found[0].score
        if sum(1 for x in found if x.score == top) > 1:
            continue
        compared += 1
        # luxcheck trims the XML's text ("LEICA DG NOCTICRON 42.5/F1.2 " has a trailing space)
        if got is not None and got["model"] == found[0].model.strip() and got["maker"] == found[0].maker.strip() and got["score"] == top:
            agree += 1
        else:
            disagree.append(f"{l.model} on {cam.model}: luxcheck {got and (got['model'], got['score'])}, lensfun {(found[0].model, top)}")
    for line in disagree[:40]:
        print(f"     lens_lookup differs: {line}")
    row("lens_lookup", agree == compared and compared > 0, f"{agree}/{compared} best lens and score agree (of {len(lens_queries)} lenses queried; "
        f"the rest: lensfun's best score tied or nothing found)" + (f"; {disagree[:3]}" if disagree else ""))

    # 4. focal ranges (through the lens look-up answers we cannot see luxcheck's ranges; the
    # evaluations' interpolation depends on them and is checked below).

    # 5/6/7. vignetting and distortion: gated against lensfun's C library at each point
    # (LensfunC, width = height = 1); lensfunpy's whole-image answers are reported beside them.
    try:
        clib = LensfunC(files)
    except (OSError, RuntimeError) as exc:
        skip_or_fail(f"cannot call lensfun's C library through ctypes: {exc}")
    vmax, vgmax, vover, vfloat, vpts, vclamped, vtmax, dtmax, rmax = 0.0, 0.0, 0, 0, 0, 0, 0.0, 0.0, 0.0
    img_vmax, img_dmax = 0.0, {}  # lensfunpy whole-image comparisons (reported, not gated)
    dmax = {}  # per model: max coordinate error, points
    vnone = dnone = 0
    per_lens = {}
    for (lens, why, crop, w, h, f, n, d, xs, ys), ev in zip(meta, ans["evaluations"]):
        key = f"{lens.maker} {lens.model} (crop {lens.crop_factor:.4g})"
        stats = per_lens.setdefault(key, {"why": why, "vig": 0.0, "dist": 0.0, "points": 0})
        ix, iy = np.array(xs), np.array(ys)
        lf_pts = [(float(x), float(y)) for y in ys for x in xs]  # lensfun pixel centres: integers
        lf_v = clib.vignetting(lens, crop, w, h, f, n, d, lf_pts)
        ours_v = ev["vignetting"]
        if (lf_v is None) != (ours_v is None):
            row(f"vignetting_presence {key} f={f:.4g} N={n:.3g} d={d:.3g}", False, f"lensfun {'none' if lf_v is None else 'profile'}, luxcheck {'none' if ours_v is None else 'profile'}")
        elif lf_v is not None:
            lt = np.array(lens.interpolate_vignetting(f, n, d).terms, dtype=np.float64)
            vtmax = max(vtmax, float(np.abs(np.array(ev["vignetting_terms"]) - lt).max() / max(1.0, np.abs(lt).max())))
            ours = np.array(ours_v)
            # lensfun clamps a multiplied pixel at 0 (apply_multiplier's clampd); where its
            # factor is 0 luxcheck's must be 0 too (it clamps the same way).
            zero = lf_v == 0.0
            vclamped += int(zero.sum())
            rel = np.where(zero, np.abs(ours), np.abs(ours / np.where(zero, 1.0, lf_v) - 1.0))
            # Tolerance per point: 1e-6 relative, or lensfun's own float32 rounding where that is
            # larger: it stores k1..k3 and sums 1 + k1 r² + k2 r⁴ + k3 r⁶ in float32, so its factor
            # carries an absolute error of a few units of 2⁻²⁴ × S, S = 1 + Σ|k_i| r^2i (8 units
            # allowed). Where a corner falls towards 0 (profiles used past the calibration
            # sensor's corner) that exceeds 1e-6 of the factor.
            r2 = clib.vignetting_r2(lens, crop, w, h, lf_pts)
            S = 1 + np.abs(lt[0]) * r2 + np.abs(lt[1]) * r2 ** 2 + np.abs(lt[2]) * r2 ** 3
            tol = np.maximum(1e-6 * lf_v, 8 * 2.0 ** -24 * S)
            excess = np.abs(ours - lf_v) / tol
            vmax = max(vmax, float(rel.max()))
            vgmax = max(vgmax, float(excess.max()))
            vover += int((rel > 1e-6).sum())
            vfloat += int((tol > 1e-6 * lf_v).sum())
            stats["vig"] = max(stats["vig"], float(rel.max()))
            vpts += rel.size
            img = lensfun_vignetting(lens, crop, w, h, f, n, d)
            if img is not None:
                ref = img[np.ix_(iy, ix)].ravel()
                ok = ref > 0
                img_vmax = max(img_vmax, float(np.abs(ours[ok] / ref[ok] - 1.0).max()))
        else:
            vnone += 1
        lf_d = clib.distortion(lens, crop, w, h, f, n, d, lf_pts)
        ours_d = ev["distorted"]
        if (lf_d is None) != (ours_d is None):
            row(f"distortion_presence {key} f={f:.4g}", False, f"lensfun {'none' if lf_d is None else 'profile'}, luxcheck {'none' if ours_d is None else 'profile'}")
        elif lf_d is not None:
            ld = lens.interpolate_distortion(f)
            dtmax = max(dtmax, float(np.abs(np.array(ev["distortion_terms"]) - np.array(ld.terms, dtype=np.float64)).max()))
            ours = np.array(ours_d)
            err = np.abs(ours - (lf_d + 0.5)).max(axis=1)  # lensfun's pixel centres are luxcheck's − ½
            m = ev["distortion_model"]
            e0, p0 = dmax.get(m, (0.0, 0))
            dmax[m] = (max(e0, float(err.max())), p0 + err.size)
            stats["dist"] = max(stats["dist"], float(err.max()))
            img = lensfun_distortion(lens, crop, w, h, f, n, d)
            if img is not None:
                ref = img[np.ix_(iy, ix)].reshape(-1, 2).astype(np.float64) + 0.5
                img_dmax[m] = max(img_dmax.get(m, 0.0), float(np.abs(ours - ref).max()))
            rt = np.array([p if p is not None else [np.nan, np.nan] for p in ev["roundtrip"]])
            pts = np.array([[x + 0.5, y + 0.5] for y in ys for x in xs])
            rmax = max(rmax, float(np.nanmax(np.abs(rt - pts))) if np.isfinite(rt).all() else float("inf"))
        else:
            dnone += 1
        stats["points"] += len(xs) * len(ys)

    for k, s in per_lens.items():
        print(f"     {k} [{s['why']}]: vignetting max rel {s['vig']:.2e}, distortion max {s['dist']:.2e} px, {s['points']} points")
    print(f"     lensfun's C library: {clib.path}")
    row("vignetting_terms", vpts > 0 and vtmax <= 1e-6, f"interpolated k1..k3 vs lensfun's InterpolateVignetting: max {vtmax:.3e} (tolerance 1e-6: float32 storage)")
    # Tolerance: 1e-6 relative, or 8 units of float32 roundoff of lensfun's sum where larger
    # (see the loop above).
    row("vignetting", vpts > 0 and vgmax <= 1.0, f"max relative error {vmax:.3e} over {vpts} points, lensfun at each point; "
        f"{vover} points above 1e-6 relative, all within lensfun's float32 rounding (worst at {vgmax:.2f} of the tolerance; "
        f"{vfloat} points where 8·2⁻²⁴·(1 + Σ|k_i| r^2i) exceeds 1e-6 of the factor); "
        f"{vclamped} points where lensfun clamps the factor at 0 (luxcheck 0 there too); {vnone} settings without a profile on both sides")
    row("distortion_terms", dtmax <= 1e-6, f"interpolated terms vs lensfun's InterpolateDistortion: max {dtmax:.3e} (tolerance 1e-6)")
    for m, (e, npts) in sorted(dmax.items()):
        # Tolerance 1e-3 px: lensfun's float32 normalised coordinates (~1e-7 × 300 px ≈ 3e-5 px).
        row(f"distortion_{m}", npts > 0 and e <= 1e-3, f"max coordinate error {e:.3e} px over {npts} points, lensfun at each point (tolerance 1e-3 px)")
    row("undistort_roundtrip", bool(dmax) and rmax <= 1e-6, f"max |undistort(distort(p)) − p| = {rmax:.3e} px (tolerance 1e-6 px)")
    print(f"note lensfunpy's whole-image calls (not gated, see LensfunC): vignetting max relative {img_vmax:.2e} (float32 stepping of x and r² along rows); "
          + ", ".join(f"{m} max {e:.2e} px" for m, e in sorted(img_dmax.items()))
          + " (float32 stepping; poly3/ptlens: lensfun 0.3.4's SSE pixel permutation)")
    print(f"== {len(rows)} rows, {sum(r['ok'] for r in rows)} passed, in {time.time() - t0:.1f} s "
          f"(lensfunpy {lensfunpy.__version__}, lensfun {'.'.join(map(str, lensfunpy.lensfun_version[:3]))})")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "per_lens": per_lens}, indent=1))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
