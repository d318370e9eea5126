"""Shared test configuration.

Markers (pyproject.toml): ``slow`` (excluded by default), ``reference`` (Mitsuba), ``gl``
(PyOpenGL + OSMesa), ``browser`` (Debian chromium). The README's set-up installs everything the
default run needs, so a missing component is reported as a skip with the reason and the fix.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def repo_root() -> Path:
    return REPO
