"""The docstring examples of the formula modules are part of the specification: they must run.

Every module listed here must have examples: a module whose doctests attempt nothing fails, so
an example deleted by mistake (or a module that never had one) cannot pass unnoticed.
"""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["compare.core.colour"] + [f"compare.metrics.{name}" for name in (
    "lab", "delta_e", "masks", "pooling", "banding", "encoding", "flip", "comparison")]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no docstring examples"
    assert result.failed == 0


def test_a_module_without_examples_fails_the_check():
    """The check above would catch a module with no examples: doctest reports 0 attempted."""
    import types
    empty = types.ModuleType("no_examples", "A module docstring without any example.")
    assert doctest.testmod(empty).attempted == 0
