"""Writes luxcheck/_luxcheck.pyi: the signatures below, the docstrings from src/lib.rs's /// comments
(the runtime __doc__). Run after editing a binding's doc comment or signature:

    python python/tools/make_stub.py

python/tests/test_api.py fails when the stub and the module disagree.
"""
import re
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
src = open(HERE / 'src' / 'lib.rs', encoding='utf-8').read()
docs = {}
for m in re.finditer(r'((?:^///.*\n)+)((?:^#\[.*\n)+)^fn (\w+)', src, re.M):
    block, attrs, fname = m.groups()
    if '#[pyfunction]' not in attrs: continue
    nm = re.search(r'name = "(\w+)"', attrs)
    name = nm.group(1) if nm else fname
    lines = [l[4:] if l.startswith('/// ') else l[3:] for l in block.splitlines()]
    docs[name] = "\n".join(lines).strip()
exc = re.search(r'create_exception!\(\s*luxcheck,\s*LuxcheckError,\s*PyException,\s*((?:"[^"]*"\s*)+)\)', src, re.S)
S = {
 "upper_hemisphere_illuminance": '(image: FloatImage, method: Method = "exact", colourspace: Colourspace = "sRGB") -> float',
 "upper_hemisphere_illuminance_Lagarde2016": '(RGB: FloatImage, colourspace: Colourspace = "sRGB") -> float',
 "absolute_luminance_calibration": '(image: _A, measured_illuminance: float, method: Method = "exact", colourspace: Colourspace = "sRGB") -> _A',
 "absolute_luminance_calibration_Lagarde2016": '(RGB: _A, measured_illuminance: float, colourspace: Colourspace = "sRGB") -> _A',
 "luminance_weights": '(colourspace: Colourspace = "sRGB") -> list[float]',
 "q_factor": '(T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float',
 "focal_plane_exposure": '(L: float, A: float, t: float, F: float, i: float, H_f: float, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float',
 "arithmetic_mean_focal_plane_exposure": '(L_a: float, A: float, t: float) -> float',
 "saturation_based_speed_focal_plane_exposure": '(L: float, A: float, t: float, S: float, F: float = 0.05, i: float = 0.050505050505050504, H_f: float = 0, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float',
 "saturation_luminance": '(A: float, t: float, S: float, F: float = 0.05, i: float = 0.050505050505050504, H_f: float = 0, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float',
 "exposure_index_values": '(H_a: float) -> float',
 "exposure_value_100": '(N: float, t: float, S: float) -> float',
 "photometric_exposure_scale_factor_Lagarde2014": '(EV100: float, T: float = 0.9, f_v: float = 0.98, theta: float = 10) -> float',
 "average_luminance": '(N: float, t: float, S: float, k: float = 12.5) -> float',
 "average_illuminance": '(N: float, t: float, S: float, c: float = 250) -> float',
 "luminance_to_exposure_value": '(L: float, S: float, k: float = 12.5) -> float',
 "illuminance_to_exposure_value": '(E: float, S: float, c: float = 250) -> float',
 "exposure_value_to_luminance": '(EV: float, S: float, k: float = 12.5) -> float',
 "exposure_value_to_illuminance": '(EV: float, S: float, c: float = 250) -> float',
 "image_distance": '(F: float, u: float) -> float',
 "exposure_multipliers": '(EV100: float, q: Optional[float] = None, f_over_i_sq: Optional[float] = None) -> list[ExposureMultiplier]',
 "read_hdri": '(path: PathLike) -> npt.NDArray[np.float32]',
 "read_image": '(path: PathLike) -> tuple[npt.NDArray[np.float32], dict[str, Any]]',
 "write_exr": '(path: PathLike, image: FloatImage, colourspace: Colourspace = "sRGB", half: bool = False, attributes: Optional[Mapping[str, str]] = None) -> None',
 "inspect": '(raw_path: PathLike) -> dict[str, Any]',
 "develop": '(raw_path: PathLike, demosaic: Literal["superpixel", "bilinear"] = "superpixel", colourspace: Colourspace = "sRGB", white_balance: bool = True, white_level: Union[int, Literal["auto"], None] = None) -> tuple[npt.NDArray[np.float32], dict[str, Any]]',
 "check": '(paths: Union[PathLike, Sequence[PathLike], None] = None, require_tier: Literal["A", "B", "C"] = "B", methods: Union[Method, Sequence[Method], None] = None, explain: bool = True, seed: int = 29738220, bootstrap: int = 1000, mc_samples: int = 1000, output: Optional[PathLike] = None, plots: bool = False, errors: Literal["raise", "rows"] = "raise") -> Results',
 "compare": '(baseline: Union[Results, PathLike], current: Union[Results, PathLike], tolerance: float = 0.002, abs_tolerance: float = 0.005) -> list[Change]',
 "_test_panic": '(message: str) -> None',
}
# The Results class: its doc comment and its methods' (indented /// blocks in `impl Results`).
cls = re.search(r'((?:^///.*\n)+)#\[pyclass[^\n]*\]\nstruct Results', src, re.M)
class_doc = "\n".join(l[4:] if l.startswith('/// ') else l[3:] for l in cls.group(1).splitlines()).strip()
impl = src[src.index('impl Results {'):]
impl = impl[:impl.index('\n}\n')]
methods = {}
for m in re.finditer(r'((?:^    ///.*\n)+)((?:^    #\[.*\n)*)^    fn (\w+)', impl, re.M):
    block, attrs, fname = m.groups()
    lines = [l[8:] if l.startswith('    /// ') else l[7:] for l in block.splitlines()]
    methods[fname] = ('#[getter]' in attrs, "\n".join(lines).strip())
M = {
 "rows": 'list[dict[str, Union[float, int, str, None]]]',
 "columns": 'list[str]',
 "summary": 'dict[str, Any]',
 "status": 'Literal["error", "failed", "inconclusive", "passed"]',
 "output": 'Optional[Path]',
 "to_pandas": '(self) -> Any',
 "write_report": '(self, dir: PathLike) -> None',
}
assert set(methods) == set(M), set(methods) ^ set(M)
missing = set(docs) ^ set(S)
assert not missing, missing
out = ['''"""Type stub of luxcheck's native module (PyO3). The docstrings are the functions' runtime
__doc__ (python/tests/test_api.py holds them equal); they cite the references the Rust
library's doc comments cite."""

from os import PathLike as _PathLike
from pathlib import Path
from typing import Any, Literal, Mapping, Optional, Protocol, Sequence, TypedDict, TypeVar, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, _PathLike[str]]
FloatImage = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
_A = TypeVar("_A", npt.NDArray[np.float32], npt.NDArray[np.float64])
Method = Literal["exact", "lagarde2016", "pixel_centre"]

class _NamedColourspace(Protocol):
    """Any object with a ``name`` naming a known colourspace, e.g. ``colour.RGB_Colourspace``."""

    name: str

Colourspace = Union[str, _NamedColourspace]

class ExposureMultiplier(TypedDict):
    name: str
    formula: str
    multiplier: float

class Change(TypedDict):
    row: str
    metric: str
    baseline: str
    current: str
    why: str

__version__: str
METHODS: list[str]
COLOURSPACES: list[str]

class LuxcheckError(Exception):
    """''' + "".join(re.findall(r'"([^"]*)"', exc.group(1))).replace('\\\n     ', '').replace('\\\n', '') + '''"""
''']
def indent(doc, n):
    """The docstring body indented by n, closing quotes on their own line when it has several."""
    pad = ' ' * n
    body = doc.replace('\\', '\\\\').replace('\n', '\n' + pad).replace('\n' + pad + '\n', '\n\n')
    return body + ('\n' + pad if '\n' in doc else '')

out.append('\nclass Results:\n    """' + indent(class_doc, 4) + '"""\n')
for name, (getter, doc) in methods.items():
    if getter:
        out.append(f'\n    @property\n    def {name}(self) -> {M[name]}:\n        """' + indent(doc, 8) + '"""\n')
    else:
        out.append(f'\n    def {name}{M[name]}:\n        """' + indent(doc, 8) + '"""\n')
out.append('\n    def __len__(self) -> int: ...\n')
for name, sig in S.items():
    doc = docs[name].replace('\\', '\\\\')
    out.append(f'\ndef {name}{sig}:\n    """' + doc.replace('\n', '\n    ').replace('\n    \n', '\n\n') + '\n    """\n')
open(HERE / 'luxcheck' / '_luxcheck.pyi', 'w', encoding='utf-8').write("".join(out))
print(len(docs))
