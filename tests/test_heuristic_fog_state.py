"""The fog parameters as OpenGL stores them (GL 2.1 §3.10): the state Mesa renders with."""

from __future__ import annotations

import numpy as np

from compare.heuristic.fog import gl_fog_state
from compare.scene.model import Fog


def test_fog_colour_is_clamped_and_parameters_are_float32():
    fog = Fog(mode="linear", color=(2.0, 0.5, 0.25), start=0.1, end=3.0000001)
    got, colour = gl_fog_state(fog, np.array(fog.color), np.float32)
    assert colour.tolist() == [1.0, 0.5, 0.25] and colour.dtype == np.float32   # glFogfv clamps
    # glFogf stores floats: 0.1 and 3.0000001 as their nearest float32 (3.0000001 -> 3.0)
    assert got.start == float(np.float32(0.1)) != 0.1 and got.end == 3.0
    got64, _ = gl_fog_state(fog, np.array(fog.color), np.float64)
    assert (got64.start, got64.end) == (0.1, 3.0000001)       # the float64 study pipeline keeps them
