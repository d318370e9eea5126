"""The heuristic side of the error budget: which links a variant takes, in which order, and that
each link is the ΔE00 between the two heuristic images it joins (computed here independently,
with colour-science's CIEDE2000 on the heuristic renderer's own images)."""

from __future__ import annotations

import itertools

import colour
import numpy as np
import pytest

from compare.analysis import budget
from compare.analysis.heuristic_chain import (
    AREA_SAMPLES,
    FINE_TESSELLATION,
    HEURISTIC_LINKS,
    ChainCache,
    box_downsample,
    chain_settings,
    grey_rgb_only,
    render_chain_image,
    spectral_effect,
    spectral_kind,
)
from compare.core.colour import D65_XYZ, linear_srgb_to_xyz, xyz_to_linear_srgb
from compare.core.errors import InputError
from compare.heuristic import render_heuristic
from compare.scene.load import loads_scene

GREY_SPHERE = """
name = "grey_sphere"
colors = "linear"
[image]
width = 48
height = 36
[light_model]
ambient = [0, 0, 0]
[[lights]]
kind = "directional"
direction = [-1, -1, -1]
specular = [0, 0, 0]
[[materials]]
name = "grey"
ambient = [0, 0, 0]
diffuse = [0.5, 0.5, 0.5]
specular = [0, 0, 0]
[[objects]]
shape = "sphere"
material = "grey"
tessellation = 8
"""

GOURAUD = {"shading": "gouraud", "workflow": "linear", "specular": None, "tessellation": None}


def _scene(text: str = GREY_SPHERE):
    return loads_scene(text)


def de00_colour_science(xyz_ref: np.ndarray, xyz_test: np.ndarray) -> np.ndarray:
    """ΔE00 of two display-referred images by colour-science (an implementation independent of
    compare.metrics): linear sRGB clipped to [0, 1], Lab against the one display white."""
    def lab(xyz):
        rgb = np.clip(xyz_to_linear_srgb(np.asarray(xyz, np.float64)), 0.0, 1.0)
        return colour.XYZ_to_Lab(linear_srgb_to_xyz(rgb), illuminant=colour.XYZ_to_xy(D65_XYZ))
    return colour.delta_E(lab(xyz_ref), lab(xyz_test), method="CIE 2000")


def test_the_gouraud_variant_s_interpolation_link_is_its_own_gouraud_vs_phong_difference():
    scene = _scene()
    gouraud = render_heuristic(scene, **GOURAUD)
    phong = render_heuristic(scene, **{**GOURAUD, "shading": "phong"})
    own = de00_colour_science(phong.xyz, gouraud.xyz)
    # the model step stands in as the chain's last image itself: the test is about the links
    last = render_chain_image(scene, chain_settings(scene, GOURAUD)[-1][1])
    terms = budget.heuristic_terms(scene, GOURAUD, gouraud, last)
    interp = terms[0]
    assert (interp.source, interp.target) == ("heuristic", "perpixel")
    # a coarse (8-segment) sphere: interpolation is a visible error, so the check is not vacuous
    assert own.mean() > 0.5
    # float32 images vs colour-science's float64 Lab: agreement to ~1e-5 per pixel; 1e-3 bounds it
    np.testing.assert_allclose(interp.comparison.maps["delta_e"], own, atol=1e-3)
    assert interp.comparison.stats["all"]["mean"] == pytest.approx(own.mean(), abs=1e-4)


def test_each_link_joins_consecutive_heuristic_images_and_the_last_one_reaches_model():
    scene = _scene()
    settings = {"shading": "flat", "workflow": "legacy", "specular": None, "tessellation": 8}
    entries = chain_settings(scene, settings)
    assert [n for n, _ in entries] == ["heuristic", "perpixel", "fine", "linear", "area"]
    images = [render_chain_image(scene, s) for _, s in entries]
    model = images[-1]
    terms = budget.heuristic_terms(scene, settings, images[0], model)
    assert [t.key for t in terms] == ["heuristic-perpixel", "perpixel-fine", "fine-linear", "linear-area",
                                      "area-model"]
    assert terms[1].skipped == () and terms[2].skipped == ("lobe",)        # the scene's lobe already
    for t, (a, b) in zip(terms[:-1], itertools.pairwise(images), strict=True):
        np.testing.assert_allclose(t.comparison.maps["delta_e"], de00_colour_science(b.xyz, a.xyz), atol=1e-3)
    assert terms[-1].comparison.stats["all"]["mean"] == 0.0              # model is the last image here
    assert budget.link_group("perpixel") == "heuristic" and budget.link_group("model") == "spectral"
    assert budget.link_group("global") == "physical"


@pytest.mark.parametrize(("settings", "absent"), [
    # specular None: the scene's own lobe (Blinn), so no lobe link unless a variant asks for another
    ({}, {"lobe"}),
    ({"shading": "phong"}, {"perpixel", "lobe"}),                          # already per pixel
    ({"tessellation": FINE_TESSELLATION}, {"fine", "lobe"}),               # already fine
    ({"tessellation": 2 * FINE_TESSELLATION}, {"fine", "lobe"}),           # finer: kept, not coarsened
    ({"specular": "phong"}, set()),                                        # another lobe than the scene's
    ({"specular": "blinn"}, {"lobe"}),                                     # the scene's own lobe, named
    ({"workflow": "linear", "clamp": False}, {"linear", "lobe"}),          # already linear and unclamped
])
def test_a_link_the_variant_does_not_take_is_absent(settings, absent):
    s = {**GOURAUD, "tessellation": 8, **settings}
    names = [n for n, _ in chain_settings(_scene(), s)][1:]
    assert names == [lk.name for lk in HEURISTIC_LINKS if lk.name not in absent]


def test_the_chain_ends_in_the_same_image_for_every_variant():
    scene = _scene()
    ends = {repr(sorted(chain_settings(scene, {**GOURAUD, **v})[-1][1].items()))
            for v in ({}, {"shading": "flat"}, {"workflow": "legacy"}, {"tessellation": 4}, {"specular": "phong"})}
    assert ends == {repr(sorted({"shading": "phong", "workflow": "linear", "specular": "blinn",
                                 "tessellation": FINE_TESSELLATION, "clamp": False,
                                 "area_samples": AREA_SAMPLES}.items()))}


def test_a_mesh_only_scene_has_no_tessellation_link(tmp_path):
    ply = tmp_path / "tri.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                   "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                   "end_header\n-1 -1 0\n1 -1 0\n0 1 0\n3 0 1 2\n")
    text = GREY_SPHERE.replace('shape = "sphere"', f'shape = "mesh"\nfile = "{ply}"').replace("tessellation = 8\n", "")
    names = [n for n, _ in chain_settings(_scene(text), GOURAUD)]
    assert "fine" not in names and "perpixel" in names


def test_pixel_area_sampling_is_the_box_mean_of_the_supersampled_image():
    v = np.arange(2 * 3 * 4 * 3 * 1, dtype=np.float32).reshape(2 * 3, 4 * 3, 1)
    got = box_downsample(v, 3)
    assert got.shape == (2, 4, 1)
    assert got[1, 2, 0] == pytest.approx(v[3:6, 6:9, 0].mean())
    # on a flat-lit plane's interior every sample of a pixel has the pixel's colour: the area
    # image equals the centre-sampled one there, and its object ids are the pixel centres'
    plane = GREY_SPHERE.replace('shape = "sphere"', 'shape = "plane"\nsize = [3, 3]\nrotation_deg = [90, 0, 0]')
    scene = _scene(plane)
    flat = {**GOURAUD, "shading": "phong", "clamp": False, "area_samples": 1}
    centre = render_chain_image(scene, flat)
    area = render_chain_image(scene, {**flat, "area_samples": AREA_SAMPLES})
    np.testing.assert_array_equal(area.object_id, centre.object_id)
    inside = np.zeros_like(centre.object_id, dtype=bool)
    inside[1:-1, 1:-1] = (centre.object_id[1:-1, 1:-1] >= 0)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inside[1:-1, 1:-1] &= centre.object_id[1 + dy:centre.object_id.shape[0] - 1 + dy,
                                                   1 + dx:centre.object_id.shape[1] - 1 + dx] >= 0
    assert inside.sum() > 100
    # directional light on a plane under Phong shading: one colour; float32 sums of 25 samples
    np.testing.assert_allclose(area.xyz[inside], centre.xyz[inside], rtol=1e-5)


def test_the_spectral_link_is_named_by_the_scene_s_colours():
    grey = _scene()
    assert spectral_kind(grey) == "upsampling"
    assert "upsampling uncertainty" in spectral_effect(grey) and "Jakob & Hanika 2019" in spectral_effect(grey)
    named = _scene(GREY_SPHERE.replace('specular = [0, 0, 0]\n[[materials]]', 'spectrum = "A"\n[[materials]]'))
    assert spectral_kind(named) == "spectra" and "named spectra" in spectral_effect(named)
    assert grey_rgb_only(grey) and not grey_rgb_only(named)
    assert not grey_rgb_only(_scene(GREY_SPHERE.replace("diffuse = [0.5, 0.5, 0.5]", "diffuse = [0.5, 0.5, 0.4]")))


def test_a_shared_cache_gives_the_same_links_and_renders_shared_images_once():
    scene = _scene()
    calls = []

    def render(sc, s):
        calls.append(ChainCache.key(s))
        return render_chain_image(sc, s)
    cache = ChainCache()
    v1, v2 = GOURAUD, {**GOURAUD, "shading": "flat"}
    model = render_chain_image(scene, chain_settings(scene, v1)[-1][1])
    fresh = [budget.heuristic_terms(scene, v, render_heuristic(scene, **v), model) for v in (v1, v2)]
    shared = [budget.heuristic_terms(scene, v, render_heuristic(scene, **v), model, render=render, cache=cache)
              for v in (v1, v2)]
    for a, b in zip(fresh, shared, strict=True):
        assert [t.key for t in a] == [t.key for t in b]
        for ta, tb in zip(a, b, strict=True):
            np.testing.assert_array_equal(ta.comparison.maps["delta_e"], tb.comparison.maps["delta_e"])
    assert len(calls) == len(set(calls))          # each image rendered once for both variants


def test_unknown_variant_settings_are_an_input_error():
    with pytest.raises(InputError, match="not settings of the heuristic chain"):
        chain_settings(_scene(), {**GOURAUD, "dtype": "float64"})


def test_error_budget_with_the_scene_and_settings_is_the_whole_chain():
    from compare.reference.ladder import LadderStep
    scene = _scene()
    gouraud = render_heuristic(scene, **GOURAUD)
    last = render_chain_image(scene, chain_settings(scene, GOURAUD)[-1][1])
    ladder = (LadderStep("model", True, last),)
    full = budget.error_budget(ladder, gouraud, scene=scene, settings=GOURAUD)
    assert [t.key for t in full] == ["heuristic-perpixel", "perpixel-fine", "fine-linear", "linear-area",
                                     "area-model"]
    # without them: one link that holds every shortcut at once, bounded by the chain (triangle)
    (single,) = budget.error_budget(ladder, gouraud)
    assert single.key == "heuristic-model"
    # CIEDE2000 breaks the per-pixel bound by fractions of a per cent (docs/metrics.md §8): 1 % margin
    assert single.comparison.stats["all"]["mean"] <= 1.01 * sum(t.comparison.stats["all"]["mean"] for t in full)
