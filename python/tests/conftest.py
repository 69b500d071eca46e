"""Shared fixtures of the Python package's tests: where the reference data is, and the rule
for missing data (a skip outside CI, recorded in $LUXCHECK_SKIP_LOG; a failure under CI=true,
as in the Rust tests and the cross-check scripts)."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("LUXCHECK_SHARED", REPO.parent / "shared"))

# colour-science warns once that matplotlib-backed plotting is unavailable; not a test concern.
warnings.filterwarnings("ignore", module="colour")


def require(path: Path, why: str) -> Path:
    """``path`` if it exists; otherwise skip (outside CI) or fail (CI=true), naming it."""
    if path.exists():
        return path
    message = f"{path} not found ({why}); put the shared data beside the checkout or set LUXCHECK_SHARED"
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true and reference data is missing: {message}")
    log = os.environ.get("LUXCHECK_SKIP_LOG")
    if log:
        with open(log, "a", encoding="utf-8") as f:
            f.write(f"python/tests: {message}\n")
    pytest.skip(message)


@pytest.fixture(scope="session")
def oracle() -> dict:
    path = require(SHARED / "oracle" / "colour_hdri_reference.json", "colour-hdri reference values")
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    return require(SHARED / "data", "reference data")


def pattern(h: int, w: int) -> np.ndarray:
    """The oracle's pattern image (its "pattern" key): P(j, k, c) = 1 + 0.5 sin(2πk/w) +
    0.25 cos(πj/h) + 0.1 c, float64."""
    j, k, c = np.meshgrid(np.arange(h), np.arange(w), np.arange(3), indexing="ij")
    return 1 + 0.5 * np.sin(2 * np.pi * k / w) + 0.25 * np.cos(np.pi * j / h) + 0.1 * c


def relative_error(got: float, reference: float) -> float:
    return abs(got - reference) / abs(reference) if reference != 0 else abs(got)
