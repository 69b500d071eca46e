"""Checking capture manifests (luxcheck::run) and comparing runs (luxcheck::report::regression).

* :func:`check` — ``luxcheck run`` as a function: the manifests' captures checked on the
  library, the results returned as a :class:`Results` (rows keyed by ``results.csv``'s columns,
  ``.summary``, ``.to_pandas()``, ``.write_report(dir)``);
* :func:`compare` — ``luxcheck compare BASELINE CURRENT``: the changes between two runs.
"""

from ._luxcheck import Results, check, compare

__all__ = ["Results", "check", "compare"]
