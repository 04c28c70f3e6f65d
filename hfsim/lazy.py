"""Packages whose public names load on first use (PEP 562), so that ``hfsim --help`` and reading
a config load nothing heavy: the one way a package's ``__init__`` does it.

In a package's ``__init__.py``::

    _WHERE, __getattr__, __dir__ = lazy_exports(__name__, {"study": ("run_x", "XResult"), ...})
    __all__ = sorted(_WHERE)

A module is named relative to the package (``"study"``), or with leading dots as a relative
import from it (``"..dataset"``). A name loaded once is kept in the package.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: Mapping[str, Sequence[str]]
                 ) -> tuple[dict[str, str], Callable[[str], object], Callable[[], list[str]]]:
    """``(where, __getattr__, __dir__)`` of the package `package`: `where` maps each exported
    name to its module (`exports` is {module: names})."""
    where = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module if module.startswith(".") else f".{module}", package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where))

    return where, __getattr__, __dir__
