"""Helpers every luxcheck script shares: reading and writing EXR files, running the luxcheck
binary, and finding the shared reference data.

One definition each, so that the cross-checks cannot drift apart in how they read an image
(packed or separate channels, a lone Y channel), how they report a failed luxcheck command, or
where they look for ``../shared``.

Import it from a script in this folder with ``from luxcheck_common import …`` (Python puts the
script's own folder first on ``sys.path``).
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
"""The checkout this script belongs to."""

DEFAULT_LUXCHECK = REPO / "target" / "release" / "luxcheck"
"""The binary the scripts use unless ``--luxcheck`` or ``$LUXCHECK_BIN`` names another."""


def default_luxcheck() -> str:
    """``$LUXCHECK_BIN`` (what ``scripts/test.sh`` exports), else the release build of this checkout."""
    return os.environ.get("LUXCHECK_BIN", str(DEFAULT_LUXCHECK))


# ----------------------------------------------------------------------------- EXR


def read_exr(path: Path | str, dtype=np.float64, with_header: bool = False):
    """(h, w, 3) RGB of the first part of an OpenEXR file, read with the OpenEXR library.

    Takes packed ``RGB``/``RGBA`` or separate ``R``, ``G``, ``B`` channels (alpha dropped); a
    file with only ``Y`` becomes grey (Y in all three channels), as luxcheck's reader does.
    Values are converted to ``dtype``. With ``with_header`` returns ``(rgb, header dict)``.
    A file without those channels raises ``ValueError`` naming the file and its channels.
    """
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        header = dict(f.header()) if with_header else None
        ch = f.channels()
        rgb = None
        for packed in ("RGB", "RGBA"):
            if packed in ch:
                # No copy when the file's type is dtype already (the benchmarks time this read).
                rgb = np.asarray(ch[packed].pixels, dtype=dtype)
                if rgb.shape[-1] > 3:
                    rgb = np.ascontiguousarray(rgb[..., :3])
                break
        if rgb is None and all(c in ch for c in "RGB"):
            rgb = np.stack([np.asarray(ch[c].pixels, dtype=dtype) for c in "RGB"], axis=-1)
        if rgb is None and "Y" in ch:
            y = np.asarray(ch["Y"].pixels, dtype=dtype)
            rgb = np.stack([y, y, y], axis=-1)
        if rgb is None:
            raise ValueError(f"{path}: EXR has channels {sorted(ch)}, expected RGB, RGBA or Y")
    return (rgb, header) if with_header else rgb


def write_exr(path: Path | str, rgb: np.ndarray, compression: str = "zip") -> None:
    """Writes (h, w, 3) ``rgb`` as a float32 scanline OpenEXR file with channels R, G, B;
    ``compression`` is ``"zip"`` (OpenEXR's ZIP, 16 lines a block) or ``"none"``."""
    import OpenEXR

    codes = {"zip": OpenEXR.ZIP_COMPRESSION, "none": OpenEXR.NO_COMPRESSION}
    header = {"compression": codes[compression], "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb, dtype=np.float32)}) as f:
        f.write(str(path))


# ----------------------------------------------------------------------------- luxcheck


class LuxcheckFailed(RuntimeError):
    """A luxcheck command exited with a code the caller did not accept."""


def require_luxcheck(luxcheck: str | Path) -> Path:
    """``luxcheck`` as a Path; exits 2 with a message naming it when there is no such file."""
    path = Path(luxcheck)
    if not path.is_file():
        raise SystemExit(f"error: luxcheck binary not found at {path} (cargo build --release, or pass --luxcheck)")
    return path


def run_luxcheck(luxcheck: str | Path, args, ok=(0,), cwd=None) -> subprocess.CompletedProcess:
    """Runs ``luxcheck ARGS…`` (in ``cwd``, default this process's folder) with stdout and
    stderr captured as text and returns the process.

    An exit code not in ``ok`` raises :class:`LuxcheckFailed` naming the command line, the code
    and luxcheck's stderr; ``ok=None`` accepts any code (the caller inspects ``returncode``).
    """
    cmd = [str(luxcheck), *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    if ok is not None and proc.returncode not in ok:
        raise LuxcheckFailed(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.strip()}")
    return proc


def luxcheck_json(luxcheck: str | Path, args, ok=(0,)) -> dict:
    """:func:`run_luxcheck` of a command that prints one JSON object (``--json``); returns it,
    or ``{}`` when the command printed nothing."""
    out = run_luxcheck(luxcheck, args, ok).stdout
    return json.loads(out) if out.strip() else {}


# ----------------------------------------------------------------------------- TIFF / DNG

TIFF_TYPE_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8, 13: 4}
"""Bytes per value of each TIFF 6.0 field type (13 = IFD, TIFF Technical Note 1)."""


def tiff_byte_order(data: bytes) -> str | None:
    """``struct`` byte order of a TIFF file: ``"<"`` for ``II``, ``">"`` for ``MM``, else None."""
    return {b"II": "<", b"MM": ">"}.get(bytes(data[:2]))


def ifd_entries(data: bytes, offset: int, e: str):
    """Yields (tag, type, count, at, size) for each 12-byte entry of the TIFF 6.0 IFD at
    ``offset`` (byte order ``e``): ``at`` is where the value's ``size`` bytes start, inside the
    entry when they fit in 4 bytes, else at the offset the entry holds."""
    (n,) = struct.unpack_from(e + "H", data, offset)
    for i in range(n):
        base = offset + 2 + 12 * i
        tag, typ, count = struct.unpack_from(e + "HHI", data, base)
        size = TIFF_TYPE_SIZES.get(typ, 1) * count
        at = base + 8 if size <= 4 else struct.unpack_from(e + "I", data, base + 8)[0]
        yield tag, typ, count, at, size


def next_ifd(data: bytes, offset: int, e: str) -> int:
    """Offset of the IFD that follows the one at ``offset`` (0: none)."""
    (n,) = struct.unpack_from(e + "H", data, offset)
    return struct.unpack_from(e + "I", data, offset + 2 + 12 * n)[0]


# ----------------------------------------------------------------------------- shared data


def shared_dir(sub: str = "data") -> Path | None:
    """The shared reference folder ``sub`` (default ``data``) of ``$LUXCHECK_SHARED``, else of
    ``../shared`` beside the checkout (what ``scripts/test.sh`` checks).

    Returns None when it is missing, so the caller can skip with a ``SKIP …`` line; under
    ``CI=true`` a missing folder is an error instead (``SystemExit`` naming the path), because
    there a skipped reference would hide a failure.
    """
    base = Path(os.environ["LUXCHECK_SHARED"]) if os.environ.get("LUXCHECK_SHARED") else REPO.parent / "shared"
    folder = base / sub if sub else base
    if folder.is_dir():
        return folder
    if os.environ.get("CI") == "true":
        raise SystemExit(f"FAILED: CI=true and the reference data {folder} is missing "
                         "(put the shared data beside the checkout, ../shared, or set LUXCHECK_SHARED)")
    return None
