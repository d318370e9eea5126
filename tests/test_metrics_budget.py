"""compare.analysis.budget on synthetic ladders: pairs, skipped steps, names, noise, the maths.

The images are uniform neutral greys of chosen CIELAB lightness, where CIEDE2000 has a closed
form: with a* = b* = 0 the chroma and hue terms vanish and ΔE00 = |ΔL*| / S_L,
S_L = 1 + 0.015 (L̄ − 50)² / √(20 + (L̄ − 50)²) (CIE 142-2001; Sharma, Wu & Dalal 2005, eq. 17).
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from compare.analysis import budget
from compare.core.colour import D65_XYZ, xyz_to_linear_srgb
from compare.core.errors import InputError
from compare.core.result import NoiseFloor, RenderResult
from compare.metrics import compare_images
from compare.reference.ladder import STEP_NAMES, LadderStep

H, W = 6, 8
#: float32 images and Lab: the ΔE00 maps agree with the closed form to ~1e-4 (the comparison's
#: own float32 error bound), far below any ΔE that matters.
TOL = 1e-3


def grey(L: float, *, floor: NoiseFloor | None = None, renderer: str = "reference") -> RenderResult:
    """A uniform neutral image of CIELAB lightness ``L`` (> 8, the cube-root branch)."""
    Y = ((L + 16.0) / 116.0) ** 3
    xyz = np.broadcast_to(Y * D65_XYZ, (H, W, 3)).astype(np.float32)
    return RenderResult(framebuffer=xyz_to_linear_srgb(xyz).astype(np.float32),
                        object_id=np.zeros((H, W), np.int32), xyz=xyz, wall_s=0.0, settings={},
                        renderer=renderer, noise_floor=floor)


def de00_greys(L1: float, L2: float) -> float:
    Lbar = 0.5 * (L1 + L2)
    SL = 1.0 + 0.015 * (Lbar - 50.0) ** 2 / np.sqrt(20.0 + (Lbar - 50.0) ** 2)
    return abs(L1 - L2) / SL


def ladder(lightness: dict[str, float | None]) -> tuple[LadderStep, ...]:
    """Steps in ladder order; a None lightness is a step not rendered (the previous image)."""
    steps, prev = [], None
    for name in STEP_NAMES:
        if name not in lightness:
            continue
        L = lightness[name]
        if L is None:
            steps.append(LadderStep(name, False, prev.result, reason="scene cannot show it"))
        else:
            steps.append(LadderStep(name, True, grey(L), path_traced=name in ("shadows", "global")))
        prev = steps[-1]
    return tuple(steps)


def test_pairs_join_rendered_steps_and_name_the_skipped_ones():
    lad = ladder({"model": 50, "brdf": None, "lights": 55, "fog": None, "shadows": 45,
                  "global": 48})
    pairs = [(a.name, b.name, skipped) for a, b, skipped in budget.step_pairs(lad)]
    assert pairs == [("model", "lights", ("brdf",)), ("lights", "shadows", ("fog",)),
                     ("shadows", "global", ())]


def test_steps_after_the_last_rendered_one_belong_to_no_pair():
    lad = ladder({"model": 50, "brdf": 53, "lights": None, "shadows": None, "global": None})
    assert [(a.name, b.name) for a, b, _ in budget.step_pairs(lad)] == [("model", "brdf")]


def test_each_term_is_named_by_the_effect_of_its_upper_step_and_measures_that_pair():
    values = {"model": 50.0, "brdf": 58.0, "lights": 52.0, "fog": 40.0, "shadows": 35.0, "global": 38.0}
    terms = budget.error_budget(ladder(values), grey(47.0, renderer="heuristic"))
    assert [t.key for t in terms] == ["heuristic-model", "model-brdf", "brdf-lights", "lights-fog",
                                      "fog-shadows", "shadows-global"]
    assert [t.effect for t in terms] == [
        "spectral vs RGB products (and the translation)", "lobe normalisation",
        "light falloff / ambient / emitters", "fog distance and per-pixel fog", "shadows", "interreflection"]
    chain = [47.0, *values.values()]
    for t, (L1, L2) in zip(terms, itertools.pairwise(chain), strict=True):
        st = t.comparison.stats["all"]
        assert st["mean"] == pytest.approx(de00_greys(L1, L2), abs=TOL), t.key
        assert st["max"] == pytest.approx(st["mean"], abs=TOL)            # uniform images
    # no banding and no FLIP: the budget reads ΔE00 only
    assert all(t.comparison.banding is None and t.comparison.flip_mean is None for t in terms)


def test_the_later_step_is_the_reference_of_each_comparison():
    # the signed CIEDE2000 lightness term is test minus reference: the earlier image is the test
    terms = budget.error_budget(ladder({"model": 50, "brdf": 60}), grey(45.0, renderer="heuristic"))
    dL = [float(np.mean(t.comparison.maps["dL"])) for t in terms]
    assert dL[0] < 0 and dL[1] < 0                      # 45 below 50, 50 below 60


def test_pair_noise_floor_adds_in_quadrature_and_resolves_against_it():
    a = NoiseFloor(0.3, 0.3, np.full((H, W), 0.3, np.float32))
    b = NoiseFloor(0.4, 0.4, np.full((H, W), 0.4, np.float32))
    pair = budget.pair_noise_floor(a, b)
    np.testing.assert_allclose(pair.map, 0.5, rtol=1e-6)               # 3-4-5
    assert budget.pair_noise_floor(None, b) is b and budget.pair_noise_floor(a, None) is a
    assert budget.pair_noise_floor(None, None) is None
    scalar = budget.pair_noise_floor(NoiseFloor(0.3, 0.6), NoiseFloor(0.4, 0.8))
    assert (scalar.mean, scalar.p95, scalar.map) == (pytest.approx(0.5), pytest.approx(1.0), None)

    # a pair differing by ΔE00 ≈ 0.2 with a half-vs-half floor of 0.5 (own error 0.25): unresolved;
    # the same pair 2 L* apart: resolved
    close = budget.compare_pair(grey(50.2, floor=b), grey(50.0, floor=a))
    far = budget.compare_pair(grey(52.0, floor=b), grey(50.0, floor=a))
    for cmp in (close, far):
        assert cmp.stats["all"]["noise_floor"]["mean"] == pytest.approx(0.25, rel=1e-6)
    assert close.stats["all"]["resolved"]["mean"] is False
    assert far.stats["all"]["resolved"]["mean"] is True


def test_a_noiseless_heuristic_against_model_has_the_model_floor():
    floor = NoiseFloor(0.2, 0.2, np.full((H, W), 0.2, np.float32))
    lad = (LadderStep("model", True, grey(50.0, floor=floor)),)
    term = budget.model_term(lad, grey(50.0, renderer="heuristic"))
    assert term.comparison.stats["all"]["noise_floor"]["mean"] == pytest.approx(0.1, rel=1e-6)


def test_triangle_excess_finds_where_ciede2000_breaks_the_bound():
    # Greys 50 -> 52 -> 55: ΔE00 is not a metric; the direct distance exceeds the two steps
    d1, d2, total = de00_greys(50, 52), de00_greys(52, 55), de00_greys(50, 55)
    assert total > d1 + d2 + 0.005                                     # closed form: 0.0107
    terms = budget.error_budget(ladder({"model": 52, "brdf": 55}), grey(50.0, renderer="heuristic"))
    headline = budget.compare_pair(grey(55.0), grey(50.0, renderer="heuristic"))
    ex = budget.triangle_excess(headline.maps["delta_e"], [t.comparison.maps["delta_e"] for t in terms])
    assert ex["n"] == H * W and ex["frac_over"] == 1.0
    assert ex["max_over"] == pytest.approx(total - d1 - d2, abs=TOL)
    # a chain that goes up and back: the headline is far below the sum, nothing over
    terms = budget.error_budget(ladder({"model": 60, "brdf": 50}), grey(50.0, renderer="heuristic"))
    headline = budget.compare_pair(grey(50.0), grey(50.0, renderer="heuristic"))
    ex = budget.triangle_excess(headline.maps["delta_e"], [t.comparison.maps["delta_e"] for t in terms])
    assert ex["frac_over"] == 0.0 and ex["max_over"] == 0.0


def test_triangle_excess_ignores_non_finite_pixels():
    total = np.array([[np.nan, 3.0], [1.0, 2.0]])
    ex = budget.triangle_excess(total, [np.array([[0.0, 1.0], [np.inf, 2.5]])])
    assert ex == {"n": 2, "frac_over": 0.5, "max_over": 2.0}


@pytest.mark.parametrize("steps, message", [
    ((), "empty"),
    ((("brdf", 50),), "start with a rendered 'model'"),
    ((("model", 50), ("bogus", 52)), "not steps of the effect ladder"),
    ((("model", 50), ("lights", 52), ("brdf", 54)), "not in the ladder's order"),
    ((("model", 50), ("brdf", 52), ("brdf", 54)), "not in the ladder's order"),
])
def test_a_malformed_ladder_is_an_input_error(steps, message):
    lad = tuple(LadderStep(n, True, grey(L)) for n, L in steps)
    with pytest.raises(InputError, match=message):
        budget.step_terms(lad)


def test_an_unrendered_model_or_mismatched_sizes_are_input_errors():
    with pytest.raises(InputError, match="not rendered"):
        budget.step_pairs((LadderStep("model", False, grey(50.0), reason="?"),))
    small = grey(50.0)
    big = RenderResult(framebuffer=np.zeros((H + 1, W, 3), np.float32),
                       object_id=np.zeros((H + 1, W), np.int32),
                       xyz=np.zeros((H + 1, W, 3), np.float32), wall_s=0.0, settings={})
    with pytest.raises(InputError, match="different image sizes"):
        budget.step_pairs((LadderStep("model", True, small), LadderStep("brdf", True, big)))
    with pytest.raises(InputError, match="same size"):
        budget.model_term((LadderStep("model", True, small),), big)


def test_every_step_has_an_effect_name():
    assert tuple(budget.EFFECTS) == STEP_NAMES


def test_a_heuristic_against_model_uses_the_model_halves_like_any_comparison():
    # a model step carrying its two halves: the link is compare_images' own comparison of the
    # heuristic with it (noise-corrected from the halves), not a floor-only one
    half_a, half_b = grey(49.0).xyz, grey(51.0).xyz
    model = replace(grey(50.0, floor=NoiseFloor(2.0, 2.0)), extras={"half_a_xyz": half_a, "half_b_xyz": half_b})
    test = grey(55.0, renderer="heuristic")
    term = budget.model_term((LadderStep("model", True, model),), test)
    direct = compare_images(model, test, banding=False, flip=False)
    assert term.comparison.parameters["noise_floor"] == "halves"
    assert term.comparison.stats["all"] == direct.stats["all"]
    # two noisy steps: the floor is the quadrature of both, whatever halves the later one has
    pair = budget.compare_pair(model, grey(45.0, floor=NoiseFloor(1.5, 1.5)))
    assert pair.parameters["noise_floor"] == "scalar"
    assert pair.stats["all"]["noise_floor"]["mean"] == pytest.approx(np.hypot(2.0, 1.5) / 2)
