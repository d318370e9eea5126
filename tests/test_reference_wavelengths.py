"""Wavelength sets estimate the image the camera ray's own wavelengths estimate.

``ladder_path`` evaluates every path at two sets of four wavelengths (``ladder_direct`` at one or two), drawn
from the sensor's distribution or, where a light has a line spectrum, from a mixture of it and
the emission, and hand the film the sets' colour through a spectrum at the ray's own four
wavelengths. Each of those steps could bias the colour (a weight that is not 1/pdf, a lane of
the film's matching functions, a mixture normalised wrongly), so each variant's X, Y and Z block
means are compared with the plain estimator's (one set, Mitsuba's own sampling) by Welch's t on
independent renders, as tests/test_reference_path.py compares the path tracers.

Scene: a grey wall and a ball lit by a green monochromatic line (10 nm wide, the suite's
``mono:546.1``) and a smooth RGB lamp.
"""

from __future__ import annotations

import numpy as np
import pytest
from _mitsuba_scenes import floor_ball_and_lights
from test_reference_path import _assert_same_image

from compare.scene import spectra
from compare.scene.model import SpectrumSpec

pytestmark = pytest.mark.reference


@pytest.fixture(scope="module")
def mi_variant():
    import mitsuba as mi

    from compare.reference import VariantSelector
    from compare.reference.direct_light import register_ladder_direct
    mi.set_variant(VariantSelector().choice().variant)
    register_ladder_direct(mi)
    return mi


def _line_light():
    wl, v = spectra.spectrum_samples(SpectrumSpec(kind="monochromatic", wavelength_nm=546.1))
    return wl, v


def _scene(mi, integrator: dict) -> dict:
    T = mi.ScalarTransform4f
    wl, v = _line_light()
    room = floor_ball_and_lights(mi)
    room.pop("sun")
    room["line"] = {"type": "point", "position": [-1.5, 2.0, 0.5],
                    "intensity": {"type": "irregular", "wavelengths": ", ".join(f"{w:g}" for w in wl),
                                  "values": ", ".join(f"{x * 40.0:g}" for x in v)}}
    return {"type": "scene", "integrator": integrator, **room,
            "sensor": {"type": "perspective", "fov": 45,
                       "to_world": T().look_at(origin=[0, 2.5, 3.0], target=[0, 0, -2], up=[0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": 16, "height": 16, "pixel_format": "xyza",
                                "rfilter": {"type": "box"}},
                       "sampler": {"type": "ldsampler", "sample_count": 64}}}


def _emission_props() -> dict:
    wl, v = _line_light()
    return {"wavelength_emission": " ".join(f"{w:g} {x:g}" for w, x in zip(wl, v))}


@pytest.mark.parametrize("sets,count", [("sensor", 2), ("emission", 2), ("emission", 1)])
def test_ladder_direct_wavelength_sets_agree_with_one_set(mi_variant, sets, count):
    # the plans use one set from the emission mixture where a light has a line spectrum
    base = {"type": "ladder_direct", "lighting": "physical", "visibility": True}
    props = {"wavelength_sets": count, **(_emission_props() if sets == "emission" else {})}
    # the line is found by one sensor sample in tens: the plain side needs many samples for its
    # block means' relative error to stay small (the power check of _assert_same_image)
    _assert_same_image(mi_variant, _scene(mi_variant, {**base, **props}), _scene(mi_variant, base),
                       256, f"ladder_direct, {count} set(s) ({sets})")


def test_ladder_path_with_the_emission_mixture_agrees_with_stock_path(mi_variant):
    ours = _scene(mi_variant, {"type": "ladder_path", "max_depth": 4, "eye": [0, 2.5, 3.0],
                               "wavelength_sets": 2, "light_vertex": True, **_emission_props()})
    stock = _scene(mi_variant, {"type": "path", "max_depth": 4, "hide_emitters": False})
    stock["sensor"]["sampler"] = {"type": "multijitter", "sample_count": 64}
    _assert_same_image(mi_variant, ours, stock, 256, "ladder_path with the emission mixture")


def test_the_mixture_finds_the_line(mi_variant):
    # half of the mixture's mass is the emission's: the line's 10 nm hold about half the samples
    mi = mi_variant
    scene = mi.load_dict(_scene(mi, {"type": "ladder_direct", "lighting": "physical",
                                     "wavelength_sets": 2, **_emission_props()}))
    dist = scene.integrator().wavelength_distribution
    lam = np.array(dist.sample(mi.Float(np.linspace(0.0, 1.0, 4001, endpoint=False))))
    share = float(np.mean(np.abs(lam - 546.1) < 5.0))
    # the sensor's own density puts about 2 % there, so the share is 0.5 + 0.5·0.02
    assert 0.49 < share < 0.53, share
