"""Property: random *valid* scenes give finite images in both renderers and a
computable ΔE.

Scenes are drawn in the scene-file contract (TOML) and loaded with the real loader, so every
example is valid input by construction of the loader, including grazing, back-facing and
degenerate configurations (zero-length-ish directions excepted: a direction must be non-zero).
The pytest configuration turns a NumericalWarning into an error, so a renderer that *warns*
about non-finite pixels fails too.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.scene.load import load_scene

# Colour components are 0 or at least 1e-6: a component of 1e-202 is valid to the loader but
# underflows float32 (see test_denormal_light_colour below, a known failure).
unit = st.one_of(st.just(0.0), st.floats(1e-6, 1.0))
colour = st.lists(unit, min_size=3, max_size=3)
bright = st.lists(st.one_of(st.just(0.0), st.floats(1e-6, 4.0), st.floats(-0.5, -1e-6)), min_size=3, max_size=3)
coord = st.floats(-3.0, 3.0, allow_nan=False)
vec = st.lists(coord, min_size=3, max_size=3).filter(lambda v: math.sqrt(sum(c * c for c in v)) > 1e-3)
shininess = st.one_of(st.just(0.0), st.floats(1e-4, 1e6, allow_nan=False))


@st.composite
def light(draw):
    kind = draw(st.sampled_from(["directional", "point", "spot"]))
    d = {"kind": kind, "diffuse": draw(bright), "specular": draw(bright), "ambient": draw(colour)}
    if kind == "directional":
        d["direction"] = draw(vec)
    else:
        d["position"] = draw(vec)
        k = draw(st.lists(st.floats(0.0, 2.0, allow_nan=False), min_size=3, max_size=3))
        d["attenuation"] = k if sum(k) > 1e-3 else [1.0, 0.0, 0.0]
    if kind == "spot":
        d["spot_direction"] = draw(vec)
        d["spot_cutoff_deg"] = draw(st.one_of(st.just(180.0), st.floats(0.0, 90.0)))
        d["spot_exponent"] = draw(st.floats(0.0, 128.0))
    return d


@st.composite
def obj(draw):
    shape = draw(st.sampled_from(["sphere", "plane", "box", "cylinder", "torus"]))
    o = {"shape": shape, "material": "m", "center": draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3)),
         "rotation_deg": draw(st.lists(st.floats(-180, 180), min_size=3, max_size=3)), "tessellation": 8}
    if shape in ("sphere", "cylinder"):
        o["radius"] = draw(st.floats(0.1, 1.5))
    if shape == "cylinder":
        o["height"] = draw(st.floats(0.1, 2.0))
    if shape == "plane":
        o["size"] = [draw(st.floats(0.1, 4.0)), draw(st.floats(0.1, 4.0))]
    if shape == "box":
        o["size"] = draw(st.lists(st.floats(0.1, 2.0), min_size=3, max_size=3))
    if shape == "torus":
        o["major_radius"] = draw(st.floats(0.5, 1.5))
        o["minor_radius"] = draw(st.floats(0.05, 0.45))
    return o


@st.composite
def scene_doc(draw):
    doc = {"name": "random", "colors": draw(st.sampled_from(["linear", "srgb"])),
           "image": {"width": 24, "height": 24},
           "camera": {"eye": [0.0, draw(st.floats(-2, 2)), draw(st.floats(3.0, 6.0))], "target": [0.0, 0.0, 0.0],
                      "fov_y_deg": draw(st.floats(20, 70))},
           "light_model": {"ambient": draw(colour), "local_viewer": draw(st.booleans()),
                           "two_sided": draw(st.booleans()), "specular": draw(st.sampled_from(["blinn", "phong"]))},
           "lights": draw(st.lists(light(), min_size=1, max_size=3)),
           "materials": [{"name": "m", "ambient": draw(colour), "diffuse": draw(colour), "specular": draw(colour),
                          "emission": draw(st.one_of(st.just([0.0, 0.0, 0.0]), colour)),
                          "shininess": draw(shininess)}],
           "objects": draw(st.lists(obj(), min_size=1, max_size=3))}
    fog = draw(st.sampled_from(["none", "linear", "exp", "exp2"]))
    if fog != "none":
        start = draw(st.floats(0.0, 5.0))
        doc["fog"] = {"mode": fog, "color": draw(colour), "density": draw(st.floats(0.0, 5.0)),
                      "start": start, "end": start + draw(st.floats(0.0, 5.0))}
    return doc


def _load(doc):
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "random.toml"
        p.write_text(tomli_w.dumps(doc))
        return load_scene(p)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=scene_doc(), shading=st.sampled_from(["flat", "gouraud", "phong"]),
       dtype=st.sampled_from(["float32", "float64"]))
def test_random_scenes_give_finite_heuristic_images_and_delta_e(doc, shading, dtype):
    from compare.heuristic import render_heuristic
    from compare.metrics import compare_images

    scene = _load(doc)
    r = render_heuristic(scene, shading=shading, dtype=dtype)
    assert np.isfinite(r.framebuffer).all() and np.isfinite(r.xyz).all()
    assert r.extras.get("non_finite", 0) == 0
    ref = render_heuristic(scene, shading="phong", dtype="float64")
    cmp = compare_images(ref, r, banding=False, flip=False)
    assert np.isfinite(cmp.maps["delta_e"]).all()
    assert math.isfinite(cmp.stats["all"]["mean"])


@pytest.mark.reference
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=scene_doc())
def test_random_scenes_give_finite_reference_images_and_delta_e(doc):
    from compare.heuristic import render_heuristic
    from compare.metrics import compare_images
    from compare.reference import render_reference

    scene = _load(doc)
    with tempfile.TemporaryDirectory() as cache:
        ref = render_reference(scene, spp=8, seed=0, noise_target_p95=None, cache=False, cache_dir=cache,
                               progress=False)
    assert np.isfinite(ref.xyz).all()
    cmp = compare_images(ref, render_heuristic(scene), banding=False, flip=False)
    assert np.isfinite(cmp.maps["delta_e"]).all()
    assert math.isfinite(cmp.stats["all"]["mean"])


NOTHING_VISIBLE = """\
name = "nothing_visible"
[image]
width = 24
height = 24
[camera]
eye = [0, 0, 3]
target = [0, 0, 0]
fov_y_deg = 20
[[lights]]
kind = "directional"
direction = [0, 0, -1]
[[objects]]
shape = "sphere"
center = [0, 3, 0]
radius = 0.5
tessellation = 8
"""


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_nothing_visible(tmp_path, shading):
    """Found by the property test (the Dr.Jit path raised on an empty frame; fixed in b6ae729)."""
    from compare.heuristic import render_heuristic

    p = tmp_path / "s.toml"
    p.write_text(NOTHING_VISIBLE)
    r = render_heuristic(load_scene(p), shading=shading)
    assert (r.object_id == -1).all() and np.isfinite(r.framebuffer).all()


@pytest.mark.reference
def test_denormal_light_colour(tmp_path):
    from compare.reference import render_reference
    doc = {"name": "tiny_light", "image": {"width": 16, "height": 16},
           "lights": [{"kind": "directional", "direction": [0.0, 0.0, -1.0]},
                      {"kind": "directional", "direction": [0.0, 0.0, 1.0], "diffuse": [0.0, 0.0, 1e-202],
                       "specular": [0.0, 0.0, 0.0]}],
           "objects": [{"shape": "sphere", "radius": 1.0, "tessellation": 8}]}
    scene = _load(doc)
    ref = render_reference(scene, spp=4, seed=0, noise_target_p95=None, cache=False, progress=False)
    assert np.isfinite(ref.xyz).all()
    # the underflowing light is left out, and the result says so
    assert any("float32" in str(v) for v in ref.left_out.values()), ref.left_out
