"""Shared test configuration, and the parts a machine may lack.

Markers (pyproject.toml): ``slow`` (excluded by default), ``reference`` (renders with Mitsuba,
a hard dependency: never skipped), and one marker per optional part: ``gl`` (PyOpenGL + OSMesa),
``drjit`` (Dr.Jit's LLVM backend, LLVM >= 16), ``browser`` (Debian chromium). A test marked
with a part that this machine lacks is skipped with the reason and the fix, unless the part is
named in ``--require`` (``.ci/run`` names them all): then it fails, so CI cannot pass by
skipping. A part a test discovers missing only at run time goes through the ``parts`` fixture
(``parts.missing(part, why)``), which decides the same way. ``reference`` in ``--require`` is
the reference's fast variant (Mitsuba's LLVM backend); without it the reference tests still run,
on the scalar variant.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

REPO = Path(__file__).resolve().parents[1]

#: Part -> how to install it (the message of a skip or a failure).
PARTS = {
    "gl": "install Debian libosmesa6 (OSMesa) and PyOpenGL",
    "reference": "install LLVM >= 16 for Mitsuba's llvm_ad_spectral (Debian: libllvm19)",
    "drjit": "install LLVM >= 16 for Dr.Jit (Debian: libllvm19)",
    "browser": "install Debian chromium (/usr/bin/chromium)",
}
#: Parts probed before each test marked with them (``reference`` is probed by its own test).
MARKED_PARTS = ("gl", "drjit", "browser")


def pytest_addoption(parser):
    parser.addoption("--require", default="", metavar="PARTS",
                     help="comma-separated parts (gl,reference,drjit,browser) whose absence fails the "
                          "tests that need them instead of skipping them")


def pytest_configure(config):
    required = {p.strip() for p in config.getoption("--require").split(",") if p.strip()}
    unknown = required - set(PARTS)
    if unknown:
        raise pytest.UsageError(f"--require: unknown part(s) {sorted(unknown)}; known: {','.join(PARTS)}")
    config.required_parts = frozenset(required)


@functools.cache
def available(part: str) -> tuple[bool, str]:
    """(True, "") when ``part`` works on this machine, else (False, why). Probed once a session."""
    if part == "gl":
        from compare import gl
        return gl.gl_available()
    if part == "drjit":
        from compare.core.llvm import drjit_llvm_usable
        return drjit_llvm_usable()
    if part == "browser":
        from _report_cdp import CHROMIUM
        return os.access(CHROMIUM, os.X_OK), f"{CHROMIUM} is not an executable"
    if part == "reference":
        from compare.reference.variant import run_probe
        p = run_probe()
        return p.llvm, f"no usable LLVM: {p.detail.get('llvm')}"
    raise KeyError(part)


class Parts:
    """``parts.missing(part, why)``: skip, or fail when ``--require`` names ``part``."""

    def __init__(self, config):
        self.required = config.required_parts

    def missing(self, part: str, why: str):
        msg = f"{part} unavailable: {why}; {PARTS[part]}"
        if part in self.required:
            pytest.fail(f"required part missing (--require): {msg}", pytrace=False)
        pytest.skip(msg)

    def need(self, part: str) -> None:
        ok, why = available(part)
        if not ok:
            self.missing(part, why)


def pytest_runtest_setup(item):
    parts = Parts(item.config)
    for part in MARKED_PARTS:
        if item.get_closest_marker(part) is not None:
            parts.need(part)


@pytest.fixture
def parts(request) -> Parts:
    return Parts(request.config)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def repo_root() -> Path:
    return REPO
