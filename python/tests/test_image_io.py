"""luxcheck.read_hdri / read_image / write_exr against independent readers: the OpenEXR
Python package (the reference implementation's bindings) and imagecodecs (Radiance RGBE).

Tolerances: exact (0 ulp) for EXR float and half samples — both sides store and decode the
same IEEE bits; Radiance RGBE is compared exactly too when both decoders use the same
mantissa convention, which the test asserts rather than assumes."""

from __future__ import annotations

import numpy as np
import pytest

import OpenEXR

import luxcheck


def read_with_openexr(path) -> np.ndarray:
    with OpenEXR.File(str(path)) as f:
        channels = f.channels()
        for packed in ("RGB", "RGBA"):
            if packed in channels:
                return channels[packed].pixels[..., :3]
        return np.stack([channels[c].pixels for c in "RGB"], axis=-1)


def header_of(path) -> dict:
    with OpenEXR.File(str(path)) as f:
        return dict(f.header())


def test_write_exr_float_round_trips_through_openexr_bit_for_bit(tmp_path):
    rng = np.random.default_rng(1)
    rgb = rng.lognormal(0, 3, size=(37, 74, 3)).astype(np.float32)
    path = tmp_path / "x.exr"
    luxcheck.write_exr(path, rgb, "ACEScg", attributes={"note": "written by a test"})
    stored = read_with_openexr(path)
    assert stored.dtype == np.float32
    np.testing.assert_array_equal(stored, rgb)
    header = header_of(path)
    assert header["luxcheck:colourspace"] == "ACEScg"
    assert header["note"] == "written by a test"
    # and luxcheck reads back the same bits and the colourspace it recorded
    back, info = luxcheck.read_image(path)
    np.testing.assert_array_equal(back, rgb)
    assert info["colourspace"] == "ACEScg"
    assert info["attributes"]["note"] == "written by a test"


def test_write_exr_half_stores_numpys_float16_rounding(tmp_path):
    rng = np.random.default_rng(2)
    rgb = rng.uniform(0, 60000, size=(8, 16, 3))
    path = tmp_path / "h.exr"
    luxcheck.write_exr(path, rgb, half=True)
    stored = read_with_openexr(path)
    assert stored.dtype == np.float16
    # float64 input is rounded to float32 first, then to half (round to nearest even).
    np.testing.assert_array_equal(stored, rgb.astype(np.float32).astype(np.float16))


@pytest.mark.parametrize("name,constant", [("none", "NO_COMPRESSION"), ("rle", "RLE_COMPRESSION"),
                                           ("zips", "ZIPS_COMPRESSION"), ("zip", "ZIP_COMPRESSION"),
                                           ("piz", "PIZ_COMPRESSION")])
def test_write_exr_in_each_compression_is_read_bit_for_bit_by_openexr(tmp_path, name, constant):
    rgb = np.random.default_rng(4).lognormal(0, 3, size=(37, 74, 3)).astype(np.float32)
    rgb[20:] = 0  # a black half, so every compression (RLE too) stores compressed blocks
    path = tmp_path / f"{name}.exr"
    luxcheck.write_exr(path, rgb, compression=name.upper())
    assert header_of(path)["compression"] == getattr(OpenEXR, constant)
    np.testing.assert_array_equal(read_with_openexr(path), rgb)


def test_write_exr_of_float64_stores_the_float32_rounding(tmp_path):
    rgb = np.random.default_rng(3).lognormal(size=(4, 8, 3))
    path = tmp_path / "d.exr"
    luxcheck.write_exr(path, rgb)
    np.testing.assert_array_equal(read_with_openexr(path), rgb.astype(np.float32))


def test_read_hdri_of_openexr_samples_equals_openexr(shared_data):
    folder = shared_data / "hdri" / "openexr-ilm"
    files = sorted(folder.glob("*.exr"))
    if not files:
        pytest.fail(f"no EXR in {folder}")
    for path in files:
        got = luxcheck.read_hdri(path)
        reference = read_with_openexr(path).astype(np.float32)
        assert got.dtype == np.float32 and got.shape == reference.shape, path
        np.testing.assert_array_equal(got, reference, err_msg=str(path))


def test_read_hdri_of_radiance_files_equals_imagecodecs(shared_data):
    import imagecodecs

    files = sorted((shared_data / "hdri" / "polyhaven-1k").glob("*.hdr"))
    if not files:
        pytest.fail("no .hdr in polyhaven-1k")
    for path in files:
        got = luxcheck.read_hdri(path)
        reference = imagecodecs.imread(str(path)).astype(np.float32)[..., :3]
        assert got.shape == reference.shape, path
        np.testing.assert_array_equal(got, reference, err_msg=str(path))
