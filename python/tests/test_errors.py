"""Bad input gives the documented exceptions, with messages that name the argument (or the
file) and say what was expected: ValueError for bad arrays and values, FileNotFoundError for a
missing file, luxcheck.LuxcheckError for the rest (a caught Rust panic included)."""

from __future__ import annotations

import numpy as np
import pytest

import luxcheck


def ones(h=16, w=32, dtype=np.float64):
    return np.ones((h, w, 3), dtype=dtype)


@pytest.mark.parametrize(
    "bad, expected",
    [
        (np.ones((16, 32)), r"image: expected a numpy.ndarray of shape \(height, width, 3\).*got shape \[16, 32\]"),
        (np.ones((16, 32, 4)), r"image: .*got shape \(16, 32, 4\): 4 channels instead of 3"),
        (np.ones((2, 16, 32, 3)), r"image: .*got shape \[2, 16, 32, 3\]"),
        (np.ones((16, 32, 3), dtype=np.int32), r"image: .*dtype float32 or float64; got shape \[16, 32, 3\] and dtype int32"),
        (np.ones((16, 32, 3), dtype=np.float16), r"image: .*and dtype float16"),
        (np.ones((16, 32, 3), dtype=">f8"), r"image: .*dtype >f8"),
        ([[[1.0, 1.0, 1.0]]], r"image: .*got a list"),
        (None, r"image: .*got a NoneType"),
    ],
)
def test_bad_arrays_are_value_errors_naming_the_argument(bad, expected):
    for call in (
        lambda: luxcheck.upper_hemisphere_illuminance(bad),
        lambda: luxcheck.absolute_luminance_calibration(bad, 1000.0),
        lambda: luxcheck.upper_hemisphere_illuminance_Lagarde2016(bad),
    ):
        with pytest.raises(ValueError, match=expected.replace("image:", "(image|RGB):")):
            call()


def test_colour_hdri_names_say_image_for_the_array_argument():
    # The drop-ins keep colour-hdri's parameter name RGB but share the message of the method form.
    with pytest.raises(ValueError, match="image: expected a numpy.ndarray"):
        luxcheck.upper_hemisphere_illuminance_Lagarde2016(np.ones((4, 4)))


def test_nan_above_the_horizon_is_a_value_error_naming_the_pixel():
    for dtype in (np.float32, np.float64):
        a = ones(dtype=dtype)
        a[3, 5, 1] = np.nan
        with pytest.raises(ValueError, match=r"image: pixel \(row 3, column 5, channel 1\) is NaN: expected a finite value"):
            luxcheck.upper_hemisphere_illuminance(a)
        a[3, 5, 1] = np.inf
        with pytest.raises(ValueError, match=r"image: pixel \(row 3, column 5, channel 1\) is inf"):
            luxcheck.absolute_luminance_calibration(a, 100.0)


def test_non_equirectangular_shape_is_a_value_error_for_methods_that_need_2_to_1():
    for method in ("exact", "pixel_centre"):
        with pytest.raises(ValueError, match=rf"image: method `{method}` needs an equirectangular panorama with width = 2 × height; got 30×16"):
            luxcheck.upper_hemisphere_illuminance(ones(16, 30), method)
    assert luxcheck.upper_hemisphere_illuminance(ones(16, 30), "lagarde2016") > 0  # colour-hdri accepts any shape


def test_unknown_method_and_colourspace_are_value_errors():
    with pytest.raises(ValueError, match=r"method: unknown illuminance method `simpson`: expected one of lagarde2016, exact, pixel_centre"):
        luxcheck.upper_hemisphere_illuminance(ones(), "simpson")
    with pytest.raises(ValueError, match=r"colourspace: .*XYZ"):
        luxcheck.upper_hemisphere_illuminance(ones(), "exact", "XYZ")
    with pytest.raises(ValueError, match=r"colourspace: expected a colourspace name"):
        luxcheck.upper_hemisphere_illuminance(ones(), "exact", 42)


def test_calibration_refuses_black_images_and_bad_readings():
    with pytest.raises(ValueError, match=r"image: upper-hemisphere illuminance is 0 lx \(method `exact`\)"):
        luxcheck.absolute_luminance_calibration(np.zeros((16, 32, 3)), 1000.0)
    for lux in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"measured_illuminance: lux = .* is invalid: expected a positive finite number"):
            luxcheck.absolute_luminance_calibration(ones(), lux)
    # colour-hdri's drop-in too (colour-hdri itself would return inf/NaN pixels).
    with pytest.raises(ValueError):
        luxcheck.absolute_luminance_calibration_Lagarde2016(np.zeros((16, 32, 3)), 1000.0)


def test_image_distance_refuses_a_focus_closer_than_the_focal_length():
    with pytest.raises(ValueError, match="focus_distance = 0.01 is invalid: expected a distance greater than the focal length"):
        luxcheck.image_distance(0.05, 0.01)


def test_missing_files_are_file_not_found_errors_naming_the_file(tmp_path):
    missing = tmp_path / "nope.exr"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        luxcheck.read_hdri(missing)
    with pytest.raises(FileNotFoundError, match=str(missing)):
        luxcheck.read_image(str(missing))
    with pytest.raises(FileNotFoundError, match=str(missing)):
        luxcheck.inspect(missing)
    with pytest.raises(FileNotFoundError, match=str(missing)):
        luxcheck.develop(missing)


def test_files_that_are_not_images_or_raws_are_value_errors(tmp_path):
    junk = tmp_path / "junk.exr"
    junk.write_bytes(b"GIF89a this is not an HDR image")
    with pytest.raises(ValueError, match=rf"{junk}: cannot decode: not an OpenEXR, Radiance .hdr, TIFF, PNG or JPEG file \(it starts with bytes 47 49 46 38"):
        luxcheck.read_hdri(junk)
    empty = tmp_path / "empty.cr2"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match=rf"{empty}: file is empty"):
        luxcheck.inspect(empty)
    with pytest.raises(ValueError, match=rf"{empty}: file is empty"):
        luxcheck.develop(empty)
    truncated = tmp_path / "truncated.exr"
    truncated.write_bytes(bytes([0x76, 0x2F, 0x31, 0x01, 2, 0, 0, 0]))
    with pytest.raises(ValueError, match=str(truncated)):
        luxcheck.read_hdri(truncated)


def test_a_directory_is_not_an_image(tmp_path):
    with pytest.raises(ValueError, match=rf"{tmp_path}: is a directory"):
        luxcheck.read_hdri(tmp_path)


def test_develop_arguments_are_checked():
    with pytest.raises(ValueError, match="demosaic: unknown demosaic method `ahd`"):
        luxcheck.develop("whatever.dng", demosaic="ahd")
    with pytest.raises(ValueError, match=r"white_level: white level 0: expected a raw code N with 0 < N ≤ 65535"):
        luxcheck.develop("whatever.dng", white_level=0)
    with pytest.raises(ValueError, match=r"white_level: white level `brightest`"):
        luxcheck.develop("whatever.dng", white_level="brightest")


def test_write_exr_refuses_what_it_cannot_store(tmp_path):
    a = ones()
    a[0, 0, 0] = 1e6
    out = tmp_path / "big.exr"
    with pytest.raises(ValueError, match=r"cannot write: 1 value\(s\) exceed the half-float range ±65504"):
        luxcheck.write_exr(out, a, half=True)
    assert not out.exists()  # nothing written
    a[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"non-finite pixel value"):
        luxcheck.write_exr(out, a)
    with pytest.raises(ValueError, match="image: expected a numpy.ndarray"):
        luxcheck.write_exr(out, np.ones((4, 4)))
    with pytest.raises(ValueError, match=r"compression: b44 is lossy"):
        luxcheck.write_exr(out, ones(), compression="b44")
    assert not out.exists()


def test_write_into_a_missing_folder_is_a_luxcheck_or_file_not_found_error(tmp_path):
    with pytest.raises((FileNotFoundError, luxcheck.LuxcheckError), match=str(tmp_path / "no" / "such")):
        luxcheck.write_exr(tmp_path / "no" / "such" / "dir.exr", ones())


def test_a_rust_panic_becomes_luxcheck_error_and_python_goes_on():
    from luxcheck import _luxcheck

    with pytest.raises(luxcheck.LuxcheckError, match="internal error \\(a bug in luxcheck.*\\): deliberate panic"):
        _luxcheck._test_panic("deliberate panic")
    # The interpreter is intact and the library still answers.
    assert luxcheck.upper_hemisphere_illuminance(ones(), "exact") == pytest.approx(np.pi, rel=1e-12)
    assert issubclass(luxcheck.LuxcheckError, Exception)
