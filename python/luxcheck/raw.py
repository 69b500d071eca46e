"""Raw frames (luxcheck::raw): exposure metadata (``inspect``) and linear development
(``develop``) of CR2, CR3, NEF, ARW, DNG, RAF, RW2, ORF, … files."""

from ._luxcheck import develop, inspect

__all__ = ["develop", "inspect"]
