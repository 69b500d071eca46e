"""luxcheck.photometry against colour-hdri 0.2.6 and the oracle.

References: ../shared/oracle/colour_hdri_reference.json (values computed with colour-science
0.4.7 / colour-hdri 0.2.6, and for "exact" an independent numpy row-band integral), and
colour-hdri itself called here on seeded random inputs.

Tolerance: 1e-9 relative for every scalar (the compat-mode maths agrees to ~1e-14; 1e-9
leaves room for summation order over 10⁶ pixels and nothing more). Calibrated pixels:
float64 input 1e-12 relative (one product vs colour-hdri's divide-then-multiply, 2 ulp);
float32 input 2⁻²⁴ relative (+ the 1e-9 of the scale), the documented storage bound of a
product rounded once to float32.
"""

from __future__ import annotations

import numpy as np
import pytest

import colour
import colour_hdri
from colour_hdri.calibration.absolute_luminance import upper_hemisphere_illuminance_Lagarde2016 as hdri_ev
from colour_hdri.exposure.dsc import q_factor as hdri_q_factor

import luxcheck
from conftest import pattern, relative_error

REL = 1e-9
F32_STORAGE = 2.0**-24


def image_of(name: str, h: int, w: int) -> np.ndarray:
    return np.ones((h, w, 3)) if name == "ones" else pattern(h, w)


# ------------------------------------------------------------------- hemisphere: oracle


def synthetic_cases(oracle):
    for case in oracle["hemisphere_synthetic"]:
        for key in ("lagarde2016", "exact", "lagarde2016_acescg", "exact_acescg"):
            if key in case:
                yield case, key


def test_upper_hemisphere_illuminance_matches_every_oracle_synthetic_case(oracle):
    checked = 0
    for case, key in synthetic_cases(oracle):
        method, _, cs = key.partition("_")
        colourspace = "ACEScg" if cs == "acescg" else "sRGB"
        rgb = image_of(case["image"], case["height"], case["width"])
        reference = case[key]
        for dtype in (np.float64, np.float32):
            if dtype == np.float32 and case["image"] == "pattern":
                continue  # the oracle's pattern is float64; float32 rounding moves it by ~1e-8
            a = rgb.astype(dtype)
            if method == "exact" and case["width"] != 2 * case["height"]:
                # The oracle's numpy integral accepts any shape; luxcheck's exact method
                # refuses a panorama that is not 2:1 instead of guessing (design.md).
                with pytest.raises(ValueError, match="width = 2 × height"):
                    luxcheck.upper_hemisphere_illuminance(a, method, colourspace)
                continue
            got = luxcheck.upper_hemisphere_illuminance(a, method, colourspace)
            if abs(reference) < 1e-15:  # h ≤ 3: colour-hdri's rounding residue (cos(π/2) ≈ 6e-17)
                assert abs(got - reference) < 1e-15, (case, key, got)
            else:
                assert relative_error(got, reference) < REL, (case, key, got, reference)
            checked += 1
    assert checked >= 30


def test_lagarde2016_drop_in_names_equal_the_method_form(oracle):
    case = oracle["hemisphere_synthetic"][1]  # pattern 16×32
    rgb = pattern(case["height"], case["width"])
    assert luxcheck.upper_hemisphere_illuminance_Lagarde2016(rgb) == luxcheck.upper_hemisphere_illuminance(
        rgb, "lagarde2016"
    )
    assert relative_error(luxcheck.upper_hemisphere_illuminance_Lagarde2016(rgb), case["lagarde2016"]) < REL
    acescg = colour.RGB_COLOURSPACES["ACEScg"]
    got = luxcheck.upper_hemisphere_illuminance_Lagarde2016(rgb, acescg)
    assert relative_error(got, case["lagarde2016_acescg"]) < REL


def test_calibration_of_ones_4x8_at_500_lx_is_the_oracle_value(oracle):
    # colour-hdri's docstring example; every pixel becomes the same value.
    out = luxcheck.absolute_luminance_calibration(np.ones((4, 8, 3)), 500, "lagarde2016")
    assert out.dtype == np.float64 and out.shape == (4, 8, 3)
    assert np.all(np.abs(out / oracle["calibration_ones_4x8_500lx"] - 1) < REL)
    out = luxcheck.absolute_luminance_calibration_Lagarde2016(np.ones((4, 8, 3)), 500)
    assert np.all(np.abs(out / oracle["calibration_ones_4x8_500lx"] - 1) < REL)


def test_real_hdris_illuminance_matches_the_oracle(oracle, shared_data):
    for case in oracle["hemisphere_real"]:
        path = shared_data / case["file"]
        if not path.exists():
            pytest.fail(f"{path} listed by the oracle is missing")
        rgb = luxcheck.read_hdri(path)
        assert rgb.shape == (case["height"], case["width"], 3) and rgb.dtype == np.float32
        for method in ("lagarde2016", "exact"):
            got = luxcheck.upper_hemisphere_illuminance(rgb, method)
            assert relative_error(got, case[method]) < REL, (case["file"], method, got)


# ---------------------------------------------------------- hemisphere: colour-hdri live


def random_images(seed: int = 20):
    rng = np.random.default_rng(seed)
    for h, w in [(16, 32), (101, 202), (256, 512), (37, 91), (64, 32)]:
        yield h, w, rng.lognormal(0.0, 1.5, size=(h, w, 3))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_lagarde2016_equals_colour_hdri_on_random_arrays_of_any_shape(dtype):
    for h, w, rgb in random_images():
        a = rgb.astype(dtype)
        reference = hdri_ev(a)  # colour-hdri widens float32 to float64 as luxcheck does
        assert relative_error(luxcheck.upper_hemisphere_illuminance(a, "lagarde2016"), reference) < REL, (h, w)
        for name in ("ACEScg", "ITU-R BT.2020", "Adobe RGB (1998)"):
            cs = colour.RGB_COLOURSPACES[name]
            got = luxcheck.upper_hemisphere_illuminance_Lagarde2016(a, cs)
            assert relative_error(got, hdri_ev(a, cs)) < REL, (h, w, name)


def test_calibration_equals_colour_hdri_on_random_arrays():
    for h, w, rgb in random_images(seed=2016):
        reference = colour_hdri.absolute_luminance_calibration_Lagarde2016(rgb, 12000.0)
        got = luxcheck.absolute_luminance_calibration_Lagarde2016(rgb, 12000.0)
        assert got.dtype == np.float64
        np.testing.assert_allclose(got, reference, rtol=1e-12, atol=0)
        got32 = luxcheck.absolute_luminance_calibration(rgb.astype(np.float32), 12000.0, "lagarde2016")
        assert got32.dtype == np.float32
        reference32 = colour_hdri.absolute_luminance_calibration_Lagarde2016(rgb.astype(np.float32), 12000.0)
        np.testing.assert_allclose(got32, reference32, rtol=F32_STORAGE + REL, atol=0)


def test_calibrated_image_has_the_measured_illuminance_by_every_method():
    rgb = pattern(64, 128)
    for method in luxcheck.METHODS:
        out = luxcheck.absolute_luminance_calibration(rgb, 3500.0, method)
        assert relative_error(luxcheck.upper_hemisphere_illuminance(out, method), 3500.0) < REL, method


def test_strided_and_reversed_views_give_the_contiguous_result():
    rng = np.random.default_rng(7)
    big = rng.lognormal(size=(128, 512, 4)).astype(np.float32)
    view = big[::2, ::2, :3]  # (64, 256, 3), non-contiguous: read in place, no copy
    assert not view.flags.c_contiguous
    contiguous = np.ascontiguousarray(view)
    for method in luxcheck.METHODS:
        if method != "lagarde2016":
            view2, cont2 = view[:, :128], contiguous[:, :128]  # 64×128: 2:1
        else:
            view2, cont2 = view, contiguous
        assert luxcheck.upper_hemisphere_illuminance(view2, method) == pytest.approx(
            luxcheck.upper_hemisphere_illuminance(cont2, method), rel=1e-12
        )
    flipped = contiguous[:, ::-1]  # negative stride: the same sum of each row
    assert luxcheck.upper_hemisphere_illuminance(flipped, "lagarde2016") == pytest.approx(
        hdri_ev(flipped), rel=REL
    )
    fortran = np.asfortranarray(contiguous)
    assert luxcheck.upper_hemisphere_illuminance(fortran, "lagarde2016") == pytest.approx(
        hdri_ev(contiguous), rel=REL
    )


def test_luminance_weights_are_colour_sciences(oracle):
    for name, weights in oracle["luminance_weights"].items():
        np.testing.assert_allclose(luxcheck.luminance_weights(name), weights, rtol=1e-12)
    # and from colour-science itself, for a colourspace object
    cs = colour.RGB_COLOURSPACES["Display P3"]
    reference = colour.RGB_luminance(np.eye(3), cs.primaries, cs.whitepoint)
    np.testing.assert_allclose(luxcheck.luminance_weights(cs), reference, rtol=1e-12)


# ------------------------------------------------------------------------- exposure


def test_exposure_functions_match_every_oracle_case(oracle):
    for case in oracle["exposure"]:
        p = case["input"]
        lens = dict(T=p["transmission"], f_v=p["vignetting"], theta=p["off_axis_deg"])
        L, A, t, S = p["luminance"], p["f_number"], p["exposure_time"], p["iso"]
        F, i, H_f = p["focal_length_m"], p["image_distance_m"], p["H_f"]
        assert relative_error(luxcheck.q_factor(**lens), case["q"]) < REL
        assert relative_error(luxcheck.focal_plane_exposure(L, A, t, F, i, H_f, **lens), case["focal_plane_exposure"]) < REL
        got = luxcheck.saturation_based_speed_focal_plane_exposure(L, A, t, S, F, i, H_f, **lens)
        assert relative_error(got, case["normalised_exposure"]) < REL
        assert relative_error(luxcheck.exposure_value_100(A, t, S), case["ev100"]) < REL
        assert relative_error(luxcheck.saturation_luminance(A, t, S, F, i, H_f, **lens), case["saturation_luminance"]) < REL
        got = luxcheck.photometric_exposure_scale_factor_Lagarde2014(case["ev100"], **lens)
        assert relative_error(got, case["lagarde2014_scale"]) < REL
        assert relative_error(luxcheck.average_luminance(A, t, S), case["average_luminance"]) < REL
        assert relative_error(luxcheck.average_illuminance(A, t, S), case["average_illuminance"]) < REL
        if "focus_distance_m" in p:
            assert relative_error(luxcheck.image_distance(F, p["focus_distance_m"]), i) < REL


def random_settings(n: int = 60, seed: int = 12232):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield dict(
            L=float(10 ** rng.uniform(-2, 9)),
            A=float(rng.choice([1.4, 2, 2.8, 4, 5.6, 8, 11, 16, 22])),
            t=float(10 ** rng.uniform(-4, 1)),
            S=float(rng.choice([50, 100, 200, 400, 800, 3200, 12800])),
            F=float(rng.uniform(0.008, 0.3)),
            i=float(rng.uniform(0.008, 0.31)),
            H_f=float(rng.uniform(0, 0.01)),
            T=float(rng.uniform(0.5, 1.0)),
            f_v=float(rng.uniform(0.5, 1.0)),
            theta=float(rng.uniform(-30, 30)),
        )


def test_exposure_functions_equal_colour_hdri_on_random_settings():
    E = colour_hdri.exposure
    for s in random_settings():
        L, A, t, S, F, i, H_f, T, f_v, theta = s.values()
        lens = dict(T=T, f_v=f_v, theta=theta)
        pairs = [
            (luxcheck.q_factor(T, f_v, theta), hdri_q_factor(T, f_v, theta)),
            (luxcheck.focal_plane_exposure(L, A, t, F, i, H_f, T, f_v, theta), E.focal_plane_exposure(L, A, t, F, i, H_f, T, f_v, theta)),
            (
                luxcheck.saturation_based_speed_focal_plane_exposure(L, A, t, S, F, i, H_f, **lens),
                E.saturation_based_speed_focal_plane_exposure(L, A, t, S, F, i, H_f, **lens),
            ),
            (luxcheck.exposure_index_values(L * 1e-4), E.exposure_index_values(L * 1e-4)),
            (luxcheck.exposure_value_100(A, t, S), E.exposure_value_100(A, t, S)),
            (
                luxcheck.photometric_exposure_scale_factor_Lagarde2014(L * 1e-8, **lens),
                E.photometric_exposure_scale_factor_Lagarde2014(L * 1e-8, **lens),
            ),
            (luxcheck.average_luminance(A, t, S), E.average_luminance(A, t, S)),
            (luxcheck.average_luminance(A, t, S, 14), E.average_luminance(A, t, S, 14)),
            (luxcheck.average_illuminance(A, t, S), E.average_illuminance(A, t, S)),
            (luxcheck.average_illuminance(A, t, S, 340), E.average_illuminance(A, t, S, 340)),
            (luxcheck.luminance_to_exposure_value(L, S), E.luminance_to_exposure_value(L, S)),
            (luxcheck.luminance_to_exposure_value(L, S, 14), E.luminance_to_exposure_value(L, S, 14)),
            (luxcheck.illuminance_to_exposure_value(L, S), E.illuminance_to_exposure_value(L, S)),
            (luxcheck.illuminance_to_exposure_value(L, S, 340), E.illuminance_to_exposure_value(L, S, 340)),
        ]
        for k, (got, reference) in enumerate(pairs):
            assert relative_error(got, float(reference)) < REL, (k, s, got, reference)
        # The inverses luxcheck adds (no colour-hdri counterpart) invert colour-hdri's functions.
        ev = float(E.luminance_to_exposure_value(L, S))
        assert relative_error(luxcheck.exposure_value_to_luminance(ev, S), L) < REL
        ev = float(E.illuminance_to_exposure_value(L, S, 340))
        assert relative_error(luxcheck.exposure_value_to_illuminance(ev, S, 340), L) < REL
        # Saturation luminance is where colour-hdri's normalised exposure reaches 1.
        if 78 / S > H_f:
            L_sat = luxcheck.saturation_luminance(A, t, S, F, i, H_f, **lens)
            assert relative_error(float(E.saturation_based_speed_focal_plane_exposure(L_sat, A, t, S, F, i, H_f, **lens)), 1.0) < REL


def test_exposure_defaults_are_colour_hdris():
    # Same defaults: call both with the fewest arguments colour-hdri allows.
    E = colour_hdri.exposure
    assert luxcheck.q_factor() == pytest.approx(float(hdri_q_factor()), rel=1e-15)
    assert luxcheck.saturation_based_speed_focal_plane_exposure(4000, 8, 1 / 250, 400) == pytest.approx(
        float(E.saturation_based_speed_focal_plane_exposure(4000, 8, 1 / 250, 400)), rel=1e-15
    )
    assert luxcheck.photometric_exposure_scale_factor_Lagarde2014(11.965784284662087) == pytest.approx(
        float(E.photometric_exposure_scale_factor_Lagarde2014(11.965784284662087)), rel=1e-15
    )
    assert luxcheck.average_luminance(8, 1, 100) == float(E.average_luminance(8, 1, 100)) == 8.0
    assert luxcheck.average_illuminance(8, 1, 100) == float(E.average_illuminance(8, 1, 100)) == 160.0
    assert luxcheck.luminance_to_exposure_value(0.125, 100) == 0.0
    assert luxcheck.illuminance_to_exposure_value(2.5, 100) == 0.0


def test_arithmetic_mean_focal_plane_exposure_equals_colour_hdri():
    reference = float(colour_hdri.exposure.arithmetic_mean_focal_plane_exposure(4000, 8, 1 / 250))
    assert relative_error(luxcheck.arithmetic_mean_focal_plane_exposure(4000, 8, 1 / 250), reference) < REL
    rng = np.random.default_rng(7)
    for L, A, t in zip(rng.uniform(1, 1e5, 20), rng.uniform(1, 22, 20), rng.uniform(1e-4, 1, 20)):
        reference = float(colour_hdri.exposure.arithmetic_mean_focal_plane_exposure(L, A, t))
        assert relative_error(luxcheck.arithmetic_mean_focal_plane_exposure(L, A, t), reference) < REL


def test_arithmetic_mean_focal_plane_exposure_uses_the_exact_lens_factor_not_0_65():
    # ISO 12232:2019 §4 with q = π T f_v cos⁴θ / 4 (T = 0.9, f_v = 0.98, θ = 10°) computed by
    # hand, not the standard's rounded q = 0.65 (0.242 % lower). Tolerance: a few ulps.
    q = np.pi * 0.9 * 0.98 * np.cos(np.radians(10)) ** 4 / 4
    assert relative_error(luxcheck.arithmetic_mean_focal_plane_exposure(4000, 8, 1 / 250), q * 4000 / 250 / 64) < 1e-15
    assert relative_error(luxcheck.arithmetic_mean_focal_plane_exposure(4000, 8, 1 / 250), 0.65 * 4000 / 250 / 64) > 2e-3


def test_exposure_multipliers_are_the_expose_commands_conventions():
    m = {c["name"]: c["multiplier"] for c in luxcheck.exposure_multipliers(11.965784284662087)}
    # colour-hdri's Lagarde 2014 scale is the "lens q" convention.
    reference = float(colour_hdri.exposure.photometric_exposure_scale_factor_Lagarde2014(11.965784284662087))
    assert relative_error(m["lagarde2014_lens_q"], reference) < REL
    # Unreal 5: 1 / 2^EV100, average luminance (K = 12.5): 100 / (12.5 · 2^EV100), by hand.
    assert relative_error(m["unreal5"], 2.0**-11.965784284662087) < REL
    assert relative_error(m["average_luminance_k12.5"], 8.0 * 2.0**-11.965784284662087) < REL
    # ISO 12232 with the default lens equals colour-hdri's H_SBS per cd/m² at S = 100, N²/t = 2^EV.
    N, S = 1.0, 100.0
    t = 2.0**-11.965784284662087
    per_nit = float(colour_hdri.exposure.saturation_based_speed_focal_plane_exposure(1.0, N, t, S))
    assert relative_error(m["iso12232_sbs_lens"], per_nit) < REL
