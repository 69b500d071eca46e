"""How the package is built: its version is the root crate's, and the extension is one abi3
module (CPython's stable ABI, ≥ 3.9) with its stub and py.typed marker beside it."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import luxcheck
from luxcheck import _luxcheck
from conftest import REPO


def package_version(cargo_toml: Path) -> str:
    """The [package] version of a Cargo.toml (read as text: tomllib is Python ≥ 3.11)."""
    text = cargo_toml.read_text(encoding="utf-8")
    section = re.search(r"^\[package\]\s*$(.*?)(?=^\[|\Z)", text, re.M | re.S)
    assert section, f"{cargo_toml}: no [package] section"
    version = re.search(r'^version\s*=\s*"([^"]+)"', section.group(1), re.M)
    assert version, f"{cargo_toml}: no version in [package]"
    return version.group(1)


def test_extension_crate_version_equals_the_root_crate_version():
    root = package_version(REPO / "Cargo.toml")
    extension = package_version(REPO / "python" / "Cargo.toml")
    assert extension == root, f"python/Cargo.toml says {extension}, Cargo.toml says {root}: keep them equal"


def test_installed_package_carries_the_root_crate_version():
    root = package_version(REPO / "Cargo.toml")
    assert luxcheck.__version__ == root
    assert importlib.metadata.version("luxcheck") == root


def test_extension_is_an_abi3_module_with_stub_and_marker():
    path = Path(_luxcheck.__file__)
    assert path.name.endswith(".abi3.so") or path.suffix == ".pyd", path.name
    package = Path(luxcheck.__file__).parent
    assert (package / "py.typed").exists()
    assert (package / "_luxcheck.pyi").exists()
