"""The docstring examples of compare.metrics are part of the specification: they must run."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["lab", "delta_e", "masks", "pooling", "banding", "encoding", "flip", "comparison"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(f"compare.metrics.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
