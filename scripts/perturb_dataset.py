#!/usr/bin/env python3
"""Copies a dataset folder and perturbs one stage's input, to show that
crosscheck_harness.py fails when luxcheck computes with a wrong value (issue 11).

    perturb_dataset.py SRC DEST yaw-sign|q-1pct|black-level [--capture ID] [--frame N] [--codes 20]

* ``yaw-sign``: every frame's yaw_deg is negated (luxcheck then looks the other way round).
* ``q-1pct``: every frame gets ``lens.transmission = 0.909`` (ISO default 0.9 × 1.01), so
  luxcheck's q is 1 % high.
* ``black-level``: one frame's DNG BlackLevel tag (50714) is raised by ``--codes``.

Then run luxcheck on DEST and ``crosscheck_harness.py SRC --results DEST_RESULTS`` to compare
its rows with the independent chain run on the unperturbed SRC.
"""
import argparse
import re
import shutil
import struct
import sys
from pathlib import Path

from luxcheck_common import TIFF_TYPE_SIZES, ifd_entries, next_ifd, tiff_byte_order


def patch_black_level(dng: Path, codes: int) -> tuple[int, int]:
    data = bytearray(dng.read_bytes())
    e = tiff_byte_order(data) or ">"
    offset = struct.unpack_from(e + "I", data, 4)[0]
    seen = []
    while offset:
        for tag, typ, count, at, _ in ifd_entries(data, offset, e):
            if tag == 330:  # SubIFDs
                seen += [struct.unpack_from(e + "I", data, at)[0]] if count == 1 else []
            if tag == 50714:
                fmt = {3: "H", 4: "I"}.get(typ)
                if fmt is None:  # RATIONAL
                    old = struct.unpack_from(e + "II", data, at)
                    new = (old[0] + codes * old[1], old[1])
                    for k in range(count):
                        struct.pack_into(e + "II", data, at + 8 * k, *new)
                    dng.write_bytes(data)
                    return old[0] // old[1], new[0] // new[1]
                old = struct.unpack_from(e + fmt, data, at)[0]
                for k in range(count):
                    struct.pack_into(e + fmt, data, at + TIFF_TYPE_SIZES[typ] * k, old + codes)
                dng.write_bytes(data)
                return old, old + codes
        offset = next_ifd(data, offset, e)
        if not offset and seen:
            offset = seen.pop()
    sys.exit(f"{dng}: no BlackLevel tag")


def perturb(src: Path, dest: Path, what: str, capture: str = "bias-1.14", frame: int = 0, codes: int = 20) -> str:
    """Copies ``src`` to ``dest`` and applies one perturbation; returns what was done."""
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(src, dest)
    for man in sorted(dest.rglob("*.toml")):
        text = man.read_text()
        if what == "yaw-sign":
            text = re.sub(r"yaw_deg = (-?)([0-9.]+)", lambda m: f"yaw_deg = {'' if m.group(1) else '-'}{m.group(2)}", text)
        elif what == "q-1pct":
            text = text.replace("lens = { ", "lens = { transmission = 0.909, ")
        man.write_text(text)
    if what == "black-level":
        dng = sorted((dest / capture / "frames").glob("*.dng"))[frame]
        old, new = patch_black_level(dng, codes)
        return f"{dng}: BlackLevel {old} -> {new}"
    return what


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("src", type=Path)
    ap.add_argument("dest", type=Path)
    ap.add_argument("what", choices=["yaw-sign", "q-1pct", "black-level"])
    ap.add_argument("--capture", default="bias-1.14")
    ap.add_argument("--frame", type=int, default=0)
    ap.add_argument("--codes", type=int, default=20)
    a = ap.parse_args()
    print(perturb(a.src, a.dest, a.what, a.capture, a.frame, a.codes))


if __name__ == "__main__":
    main()
