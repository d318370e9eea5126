"""Fog (GL 2.1 §3.10): the blend factor from the fog distance, and the per-fragment blend."""

from __future__ import annotations

import numpy as np


def fog_factor(c: np.ndarray, mode: str, density: float, start: float, end: float) -> np.ndarray:
    """Fog factor f in [0, 1] (1 = no fog) for fog distances ``c`` (eye units, >= 0).

    GL 2.1 eqs. 3.24-3.26: linear f = (end - c)/(end - start), exp f = e^(-density·c),
    exp2 f = e^(-(density·c)²), then clamped to [0, 1].

    Linear fog with end == start is a division by zero in the specification; here it is its
    limit, a hard cut: f = 1 for c < end and 0 for c >= end (Mesa instead uses f = c - end,
    research/opengl.md §4; the oracle tests avoid this case).
    """
    dt = c.dtype.type
    if mode == "linear":
        if end == start:
            f = np.where(c < dt(end), dt(1), dt(0))
        else:
            f = (dt(end) - c) / dt(end - start)
    elif mode == "exp":
        f = np.exp(-dt(density) * c)
    elif mode == "exp2":
        f = np.exp(-np.square(dt(density) * c))
    else:
        raise ValueError(f"unknown fog mode {mode!r}; allowed: linear, exp, exp2")
    return np.clip(f, dt(0), dt(1))


def apply_fog(color: np.ndarray, f: np.ndarray, fog_color: np.ndarray) -> np.ndarray:
    """C = f·C_frag + (1 - f)·C_fog; ``color`` (N, 3), ``f`` (N,), ``fog_color`` (3,). Not clamped."""
    f = f[..., None]
    return f * color + (1 - f) * fog_color.astype(color.dtype)
