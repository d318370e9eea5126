"""Fog (GL 2.1 §3.10): the blend factor from the fog distance, and the per-fragment blend.

Written on 1-D arrays (numpy or Dr.Jit, see :mod:`.arrays`); colours are 3-tuples or (N, 3) arrays.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .arrays import ops_for

FOG_MODES = ("linear", "exp", "exp2")


def gl_fog_state(fog, color, dtype):
    """The fog parameters as OpenGL stores them: (fog with start/end/density, colour (3,) of ``dtype``).

    ``glFogf`` keeps start, end and density as floats (rounded to float32 when the pipeline is
    float32, as Mesa's state is), and ``glFogfv(GL_FOG_COLOR)`` clamps each component to [0, 1]
    (GL 2.1 §3.10). ``fog``: a :class:`compare.scene.model.Fog`; ``color``: (3,) its colour in the
    workflow's encoding.
    """
    if np.dtype(dtype) == np.float32:
        r = lambda v: float(np.float32(v))
        fog = replace(fog, start=r(fog.start), end=r(fog.end), density=r(fog.density))
    return fog, np.clip(np.asarray(color, dtype=np.float64), 0.0, 1.0).astype(dtype)


def fog_factor(c, mode: str, density: float, start: float, end: float, param=float):
    """Fog factor f in [0, 1] (1 = no fog) for fog distances ``c`` (eye units, >= 0).

    GL 2.1 eqs. 3.24-3.26: linear f = (end - c)/(end - start), exp f = e^(-density·c),
    exp2 f = e^(-(density·c)²), then clamped to [0, 1].

    Linear fog with end == start is a division by zero in the specification; here it is its
    limit, a hard cut: f = 1 for c < end and 0 for c >= end (Mesa instead uses f = c - end,
    docs/opengl.md §4; the oracle tests avoid this case).

    ``param`` converts the scalar parameters (see :func:`.lighting.light_vec`).
    """
    x = ops_for(c)
    if mode == "linear":
        if end == start:
            f = x.where(c < param(end), 1.0, 0.0) + 0.0 * c
        else:
            f = (param(end) - c) * param(1.0 / (end - start))
    elif mode == "exp":
        f = x.exp(-param(density) * c)
    elif mode == "exp2":
        dc = param(density) * c
        f = x.exp(-(dc * dc))
    else:
        raise ValueError(f"unknown fog mode {mode!r}; allowed: {', '.join(FOG_MODES)}")
    return x.minimum(x.maximum(f, 0.0), 1.0)


def apply_fog(color, f, fog_color, param=float):
    """C = f·C_frag + (1 - f)·C_fog per channel; ``color`` (N, 3) array or 3-tuple, ``f`` (N,),
    ``fog_color`` (3,). Not clamped (a float framebuffer keeps the value)."""
    if isinstance(color, np.ndarray):
        f2 = f[..., None]
        return f2 * color + (1 - f2) * np.asarray(fog_color).astype(color.dtype)
    return tuple(f * color[i] + (1.0 - f) * param(fog_color[i]) for i in range(3))
