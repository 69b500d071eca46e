"""luxcheck for Python: luxcheck's library (Rust) called on numpy arrays, with colour-hdri's
names where a counterpart exists.

Submodules:

* :mod:`luxcheck.photometry` — upper-hemisphere illuminance and Lagarde 2016 calibration,
  the ISO 12232:2019 exposure model, EV, Lagarde 2014 exposure scale, meter equations;
* :mod:`luxcheck.image` — ``read_hdri``, ``read_image``, ``write_exr``;
* :mod:`luxcheck.raw` — ``inspect`` and ``develop`` of raw frames;
* :mod:`luxcheck.harness` — checking capture manifests as ``luxcheck run`` does (``check``,
  returning ``Results``) and the regression gate of ``luxcheck compare`` (``compare``).

Every public name of the submodules is also here at the top level. Errors:
``FileNotFoundError`` (a missing file), ``ValueError`` (bad input: a value, an array's shape,
dtype or pixels, a file's content) and :class:`LuxcheckError` (everything else, including a
caught Rust panic).
"""

from ._luxcheck import COLOURSPACES, METHODS, LuxcheckError, __version__
from .photometry import *  # noqa: F401,F403
from .photometry import __all__ as _photometry_all
from .image import *  # noqa: F401,F403
from .image import __all__ as _image_all
from .raw import *  # noqa: F401,F403
from .raw import __all__ as _raw_all
from .harness import *  # noqa: F401,F403
from .harness import __all__ as _harness_all
from . import harness, image, photometry, raw

__all__ = [
    "COLOURSPACES",
    "METHODS",
    "LuxcheckError",
    "__version__",
    "harness",
    "image",
    "photometry",
    "raw",
    *_photometry_all,
    *_image_all,
    *_raw_all,
    *_harness_all,
]
