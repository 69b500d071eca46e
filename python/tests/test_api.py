"""The public surface: every name is reachable from the top level and from its submodule, the
stub (_luxcheck.pyi) declares exactly what the native module has, with the same docstrings,
and every function's docstring cites its reference."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import luxcheck
from luxcheck import _luxcheck, harness, image, photometry, raw

STUB = Path(luxcheck.__file__).with_name("_luxcheck.pyi")


def stub_definitions() -> dict[str, ast.AST]:
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    return {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}


def native_functions() -> dict[str, object]:
    return {n: f for n, f in vars(_luxcheck).items() if callable(f) and not isinstance(f, type)}


def results_members() -> dict[str, object]:
    return {n: m for n, m in vars(_luxcheck.Results).items() if not n.startswith("_")}


def test_stub_declares_every_native_function_and_nothing_else():
    stub = {n for n, d in stub_definitions().items() if isinstance(d, ast.FunctionDef)}
    assert stub == set(native_functions())


def test_stub_docstrings_are_the_runtime_docstrings():
    defs = stub_definitions()
    for name, f in native_functions().items():
        assert inspect.cleandoc(ast.get_docstring(defs[name]) or "") == inspect.cleandoc(f.__doc__ or ""), name
    assert inspect.cleandoc(ast.get_docstring(defs["LuxcheckError"])) == inspect.cleandoc(luxcheck.LuxcheckError.__doc__)
    assert inspect.cleandoc(ast.get_docstring(defs["Results"])) == inspect.cleandoc(luxcheck.Results.__doc__)


def test_stub_declares_every_results_member_with_its_docstring():
    stub = {n.name: n for n in defs_of_class("Results") if not n.name.startswith("_")}
    runtime = results_members()
    assert set(stub) == set(runtime)
    for name, member in runtime.items():
        assert inspect.cleandoc(ast.get_docstring(stub[name]) or "") == inspect.cleandoc(member.__doc__ or ""), name


def defs_of_class(name: str) -> list[ast.FunctionDef]:
    return [n for n in stub_definitions()[name].body if isinstance(n, ast.FunctionDef)]


def test_stub_parameters_are_the_runtime_parameters():
    defs = stub_definitions()
    for name, f in native_functions().items():
        runtime = list(inspect.signature(f).parameters)
        stub = [a.arg for a in defs[name].args.args]
        assert stub == runtime, name


def test_every_public_function_cites_a_reference_or_the_library():
    for name, f in native_functions().items():
        if name.startswith("_"):
            continue
        assert "Reference:" in f.__doc__ or "Library:" in f.__doc__, name


def test_submodule_names_are_reachable_from_the_top_level():
    for module in (photometry, image, raw, harness):
        for name in module.__all__:
            assert getattr(luxcheck, name) is getattr(module, name), (module.__name__, name)
            assert name in luxcheck.__all__
    public = {n for n in native_functions() if not n.startswith("_")} | {"Results"}
    exported = set(photometry.__all__) | set(image.__all__) | set(raw.__all__) | set(harness.__all__)
    assert public == exported, public ^ exported


def test_the_issue_lists_api_is_present():
    for name in [
        "upper_hemisphere_illuminance",
        "absolute_luminance_calibration",
        "saturation_based_speed_focal_plane_exposure",
        "exposure_index_values",
        "exposure_value_100",
        "photometric_exposure_scale_factor_Lagarde2014",
        "read_hdri",
        "write_exr",
        "inspect",
        "develop",
        "check",
        "compare",
        "Results",
        "LuxcheckError",
    ]:
        assert hasattr(luxcheck, name), name
    assert luxcheck.METHODS == ["lagarde2016", "exact", "pixel_centre"]
    assert "ACEScg" in luxcheck.COLOURSPACES
