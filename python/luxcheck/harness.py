"""Checking capture manifests (luxcheck::run): ``check`` and ``compare``.

Not bound yet: the run pipeline still lives in the command line (``luxcheck run``,
``luxcheck compare``); these functions come when it moves into the library.
"""

__all__: list = []
