"""Ranges and defaults of call arguments that both the library and the CLI use.

(The scene file's ranges, tessellation included, are in :mod:`compare.scene.schema`.)

A light module (no numpy): the library's own checks and the CLI's argparse types read the same
numbers, so ``render --spp 1`` fails in argparse with the range the renderer would give.
"""

from __future__ import annotations

#: A reference render has two independent halves (their difference is its noise floor), each of
#: at least one sample per pixel.
MIN_REFERENCE_SPP = 2

#: Default reference sample counts of the stability study's convergence slope.
STABILITY_SPP = (4, 16, 64)
#: Default heuristic shading modes of the stability study.
STABILITY_SHADINGS = ("gouraud", "phong")
