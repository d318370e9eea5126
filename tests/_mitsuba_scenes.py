"""Mitsuba scene-dict pieces the reference's tests write by hand (the same room in several files)."""

from __future__ import annotations

import math

import numpy as np


def floor_ball_and_lights(mi) -> dict:
    """A grey two-sided floor (z from -6 to 2), a blue ball on it, a sun and a point lamp:
    irradiance and intensity π·colour, so that the suite's OpenGL colours 0.6 and 1.2 (k2 = 1)
    light it as a translated scene does."""
    T = mi.ScalarTransform4f
    return {
        "floor": {"type": "rectangle",
                  "to_world": T().translate([0, 0, -2]).rotate([1, 0, 0], -90).scale([4, 4, 1]),
                  "bsdf": {"type": "twosided", "bsdf": {"type": "diffuse",
                                                         "reflectance": {"type": "rgb", "value": [0.5] * 3}}}},
        "ball": {"type": "sphere", "center": [0.5, 0.5, -2.0], "radius": 0.5,
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.15, 0.25, 0.5]}}},
        "sun": {"type": "directional", "direction": (np.array([-0.3, -1, -0.4]) / math.sqrt(1.25)).tolist(),
                "irradiance": {"type": "rgb", "value": [math.pi * 0.6] * 3}},
        "lamp": {"type": "point", "position": [2.5, 1.5, 1.0],
                 "intensity": {"type": "rgb", "value": [math.pi * 1.2] * 3}},
    }
