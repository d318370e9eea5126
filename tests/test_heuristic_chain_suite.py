"""The spectral link on the suite's grey, RGB-only scenes: with every colour neutral, RGB products
are exact, so what is left between the supersampled per-pixel heuristic and the ``model`` step is
the RGB upsampling of greys, the reference's noise and the translation: it must stay below
0.2 ΔE00 (mean over all pixels) for every variant, or the chain books a heuristic shortcut as
"spectral". Slow: renders each scene's ``model`` step at full size (a few seconds each)."""

from __future__ import annotations

from pathlib import Path

import pytest

from compare.analysis.budget import heuristic_terms
from compare.analysis.heuristic_chain import ChainCache, grey_rgb_only
from compare.experiment.plan import plan_variants
from compare.heuristic import render_heuristic
from compare.scene.features import sweep_axes
from compare.scene.load import load_scene

pytestmark = [pytest.mark.slow, pytest.mark.reference]

SCENES = Path(__file__).resolve().parents[1] / "scenes"

#: The acceptance bound: a fifth of the ΔE00 JND, which no heuristic shortcut
#: worth naming stays under on these scenes (their smallest taken link is an order larger).
SPECTRAL_MAX = 0.2


def _grey_scenes():
    return [p for p in sorted(SCENES.glob("*.toml")) if grey_rgb_only(load_scene(p))]


def test_the_suite_has_grey_rgb_only_scenes():
    names = {p.stem for p in _grey_scenes()}
    assert {"diffuse_sphere", "point_attenuation"} <= names


@pytest.mark.parametrize("path", _grey_scenes(), ids=lambda p: p.stem)
def test_no_variant_s_spectral_link_exceeds_a_fifth_of_a_jnd_on_a_grey_rgb_only_scene(path):
    from compare.reference.render import render_step
    scene = load_scene(path)
    model = render_step(scene, "model", seed=int(scene.reference.seed), max_time_s=8.0, cache=True)
    cache = ChainCache()
    for v in plan_variants(scene, sweep_axes(scene)):
        spectral = heuristic_terms(scene, v.settings, render_heuristic(scene, **v.settings), model,
                                   cache=cache)[-1]
        assert spectral.target == "model" and "upsampling" in spectral.effect
        assert spectral.comparison.stats["all"]["mean"] <= SPECTRAL_MAX, v.id
