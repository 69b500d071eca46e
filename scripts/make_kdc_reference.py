#!/usr/bin/env python3
"""Writes tests/fixtures/kdc_rawpy_reference.json: the superpixel development of the real
Kodak DC50 raw (../shared/data/raw/rawpy/RAW_KODAK_DC50.KDC) computed with rawpy/LibRaw,
the independent reference of tests/raw_bad_input.rs's KDC check.

From ``raw_image_visible``, ``black_level_per_channel`` and ``white_level``: each site
(v − black)/(white − black); each 2×2 quad → R, mean of the two greens, B (camera RGB); then
the mean of every 16×16-pixel tile of the 384×256 result per channel, and the whole-frame mean.

    /work/venv/bin/python scripts/make_kdc_reference.py
"""
import json

import numpy as np
import rawpy

from luxcheck_common import REPO, shared_dir

RAWPY = shared_dir("data/raw/rawpy")
if RAWPY is None:
    raise SystemExit("make_kdc_reference.py: ../shared/data/raw/rawpy not found (set LUXCHECK_SHARED)")
SRC = RAWPY / "RAW_KODAK_DC50.KDC"
TILE = 16

with rawpy.imread(str(SRC)) as raw:
    vis = raw.raw_image_visible.astype(np.float64)
    colors = raw.raw_colors_visible.copy()
    blacks = np.asarray(raw.black_level_per_channel, dtype=np.float64)
    white = float(raw.white_level)
    desc = raw.color_desc.decode()
    pattern = raw.raw_pattern.tolist()
b = blacks[colors]
norm = (vis - b) / (white - b)
chan = np.where(colors == 3, 1, colors)
h, w = vis.shape[0] // 2, vis.shape[1] // 2
rgb = np.zeros((h, w, 3))
cnt = np.zeros((h, w, 3))
for dy in (0, 1):
    for dx in (0, 1):
        c = chan[dy:2 * h:2, dx:2 * w:2]
        v = norm[dy:2 * h:2, dx:2 * w:2]
        for k in range(3):
            rgb[..., k] += np.where(c == k, v, 0)
            cnt[..., k] += c == k
rgb /= cnt
ty, tx = h // TILE, w // TILE
tiles = rgb[: ty * TILE, : tx * TILE].reshape(ty, TILE, tx, TILE, 3).mean(axis=(1, 3))
doc = {
    "made_by": "scripts/make_kdc_reference.py (rawpy %s)" % rawpy.__version__,
    "file": "raw/rawpy/RAW_KODAK_DC50.KDC",
    "color_desc": desc,
    "raw_pattern": pattern,
    "black_level_per_channel": blacks.tolist(),
    "white_level": white,
    "width": w,
    "height": h,
    "tile": TILE,
    "channel_means": rgb.reshape(-1, 3).mean(axis=0).tolist(),
    "tile_means": tiles.tolist(),
}
out = REPO / "tests" / "fixtures" / "kdc_rawpy_reference.json"
out.write_text(json.dumps(doc) + "\n")
print(f"wrote {out}: {w}x{h}, channel means {doc['channel_means']}")
