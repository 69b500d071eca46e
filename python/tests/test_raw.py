"""luxcheck.inspect / develop on real files, against facts read by other tools
(ExifTool 12.57 and rawpy/LibRaw 0.22.2, listed in ../shared/data/raw/real/README.md and
../shared/data/SOURCES.md) and against the CLI's own JSON (the binding must return exactly
what `luxcheck inspect --json` prints)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import luxcheck
from conftest import REPO, require


def test_inspect_reads_the_iphone_dng_exposure_exiftool_reports(shared_data):
    path = require(shared_data / "raw" / "exiv2" / "IMG_1361.dng", "exiv2 test DNG")
    md = luxcheck.inspect(path)
    # ExifTool: 1/5556 s, f/1.6, ISO 32, 4.2 mm (SOURCES.md).
    assert md["exposure_time_rational"] == "1/5556"
    assert md["f_number"] == pytest.approx(1.6, rel=1e-12)
    assert md["iso"] == 32
    assert md["focal_length_mm"] == pytest.approx(4.2, rel=1e-12)
    assert md["pixels_decodable"] is False


def test_inspect_and_develop_of_the_nikon_d1_match_exiftool_and_rawpy(shared_data):
    path = require(shared_data / "raw" / "real" / "RAW_NIKON_D1.NEF", "real Nikon D1 NEF")
    md = luxcheck.inspect(str(path))
    # ExifTool: 1/250 s, f/7.6, ISO 200; rawpy: white 4095, BGGR (README of raw/real).
    assert md["exposure_time"] == pytest.approx(1 / 250, rel=1e-12)
    assert md["f_number"] == pytest.approx(7.6, rel=1e-12)
    assert md["iso"] == 200
    assert md["white_level"] == 4095
    assert md["cfa_pattern"] == "BGGR"
    pixels, info = luxcheck.develop(path)
    # rawpy raw_image_visible is 1324×2012; superpixel development halves it.
    assert pixels.shape == (1324 // 2, 2012 // 2, 3) and pixels.dtype == np.float32
    assert info["saturated"].shape == pixels.shape[:2] and info["saturated"].dtype == np.bool_
    assert info["metadata"]["iso"] == 200
    assert info["colourspace"] == "sRGB"
    assert info["white_level"]["level"] == 4095
    assert np.isfinite(pixels).all()
    full, _ = luxcheck.develop(path, demosaic="bilinear", colourspace="ACEScg", white_balance=False, white_level=4000)
    assert full.shape[:2] == (1324, 2012)


def cli() -> Path:
    binary = Path(os.environ.get("LUXCHECK_BIN", REPO / "target" / "release" / "luxcheck"))
    if not binary.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and the luxcheck binary is missing: {binary} (set LUXCHECK_BIN)")
        pytest.skip(f"{binary} not built (cargo build --release)")
    return binary


def test_inspect_returns_what_the_cli_prints(shared_data):
    binary = cli()
    for name in ("raw/exiftool/CanonRaw.cr2", "raw/exiftool/Nikon.nef", "raw/real/canon_eos_6d.dng", "raw/real/CRW.CRW"):
        path = require(shared_data / name, "raw test files")
        out = subprocess.run([str(binary), "inspect", "--json", str(path)], capture_output=True, text=True, check=True)
        assert luxcheck.inspect(path) == json.loads(out.stdout), name


def test_inspect_errors_carry_the_clis_message(tmp_path):
    binary = cli()
    missing = tmp_path / "missing.nef"
    out = subprocess.run([str(binary), "inspect", str(missing)], capture_output=True, text=True)
    assert out.returncode == 2
    with pytest.raises(FileNotFoundError) as e:
        luxcheck.inspect(missing)
    assert out.stderr.strip() == f"error: {e.value}"
