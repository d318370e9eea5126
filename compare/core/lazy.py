"""Lazy public names of a package: a name is imported from its module on first use (PEP 562).

A package's ``__init__`` lists its public names and their modules; importing the package then
imports none of them, so ``import compare`` and the command line's ``--help`` stay light.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, exports: Mapping[str, str], namespace: dict[str, Any]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module-level ``__getattr__`` and ``__dir__`` of ``package``.

    Parameters
    ----------
    package
        The package's name (for the error message).
    exports
        Public name -> the module that defines it.
    namespace
        The package's ``globals()``: ``__dir__`` lists them with the lazy names.
    """
    def __getattr__(name: str) -> Any:
        if name in exports:
            return getattr(importlib.import_module(exports[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(exports))

    return __getattr__, __dir__
