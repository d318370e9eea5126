"""The intervals, noise-corrected values and ``resolved`` checked against renders.

Forty trials, each a fresh reference (two independent halves, 128 spp in all) of a small
directly-lit sphere, at about the project's noise target (half-vs-half p95 ≈ 0.7 ΔE00 here), and
a truth rendered with 16x the samples (half-vs-half p95 ≈ 0.3). Per trial:

* null: the test is an independent render of the same reference (another seed): the test
  differs from the truth by about the reference's own noise, so ``resolved`` must be False in
  >= 95 % of trials;
* power: the test is the truth brightened by 2 % (ΔE00 ≈ 0.44 on the sphere's grey): resolved
  in >= 95 %;
* coverage: each interval must contain the statistic of the test against the 16x truth in
  >= 90 % of trials.

With 40 trials one failure is 2.5 %: the assertions allow 2 false positives (5 %), 2 misses, and
4 misses of coverage (10 %). The measured rates are in docs/metrics.md §3.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from compare.scene.model import ImageSpec, Light, LightModel, Material, Scene, SceneObject

TRIALS = 40
SPP = 128
HEADLINE = ("mean", "median", "p95")
COVERED = ("mean", "median", "p95", "p99", "max", "frac_above_1")


def _scene(px: int = 48) -> Scene:
    mat = Material(name="g", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    return Scene(name="validation", image=ImageSpec(px, px), light_model=LightModel(ambient=(0, 0, 0)),
                 lights=(Light(kind="directional", direction=(-1.0, -1.0, -1.0), specular=(0, 0, 0)),),
                 materials=(mat,), objects=(SceneObject("sphere", material="g"),))


@pytest.fixture(scope="module")
def trials():
    from compare.metrics import compare_images
    from compare.reference import VariantSelector, render_reference
    sel = VariantSelector()
    sc = _scene()
    truth = render_reference(sc, spp=16 * SPP, seed=9999, cache=False, progress=False, selector=sel)
    bright = replace(truth, xyz=(truth.xyz * 1.02).astype(np.float32))
    out = []
    for i in range(TRIALS):
        ref = render_reference(sc, spp=SPP, seed=2 * i + 1, cache=False, progress=False, selector=sel)
        test = render_reference(sc, spp=SPP, seed=2 * i + 2, cache=False, progress=False, selector=sel)
        kw = {"banding": False, "flip": False}
        out.append({
            "null": compare_images(ref, test, **kw).stats,
            "power": compare_images(ref, bright, **kw).stats,
            "null_truth": compare_images(truth, test, noise_floor=0.0, **kw).stats,
            "power_truth": compare_images(truth, bright, noise_floor=0.0, **kw).stats,
        })
    return out


@pytest.mark.parametrize("mask", ["interior", "all"])
def test_an_independent_render_is_not_resolved(trials, mask):
    for stat in (*HEADLINE, "max"):
        fp = sum(bool(t["null"][mask]["resolved"][stat]) for t in trials)
        assert fp <= 2, (mask, stat, fp)


@pytest.mark.parametrize("mask", ["interior", "all"])
def test_a_two_percent_brighter_truth_is_resolved(trials, mask):
    stats = ("mean", "p95") if mask == "all" else HEADLINE     # 'all' is mostly black background
    for stat in stats:
        hits = sum(bool(t["power"][mask]["resolved"][stat]) for t in trials)
        assert hits >= TRIALS - 2, (mask, stat, hits)


@pytest.mark.parametrize("case", ["null", "power"])
def test_intervals_contain_the_value_against_the_converged_truth(trials, case):
    for stat in COVERED:
        inside = 0
        for t in trials:
            lo, hi = t[case]["interior"]["ci95"][stat]
            inside += lo <= t[f"{case}_truth"]["interior"][stat] <= hi
        assert inside >= TRIALS - 4, (case, stat, inside)


def test_corrected_value_is_closer_to_the_truth_than_the_raw_one(trials):
    # The bias the correction removes: for the independent render, the raw mean against the
    # noisy reference is ~sqrt(2) x the value against the truth; the corrected one is not.
    raw = np.array([t["null"]["interior"]["mean"] for t in trials])
    cor = np.array([t["null"]["interior"]["corrected"]["mean"] for t in trials])
    true = np.array([t["null_truth"]["interior"]["mean"] for t in trials])
    assert np.abs(cor - true).mean() < 0.5 * np.abs(raw - true).mean()


def test_scene_referred_comparison_gets_a_scene_referred_floor():
    # An over-range reference (Y = 2, every linear sRGB channel > 1): display-referred, both
    # halves clip to white and the floor is 0; scene-referred, the halves' difference is kept.
    from compare.metrics import compare_images
    rng = np.random.default_rng(5)
    truth = np.full((16, 16, 3), 2.0) * np.array([0.9505, 1.0, 1.089])
    a = truth * (1 + rng.normal(0, 0.02, truth.shape))
    b = truth * (1 + rng.normal(0, 0.02, truth.shape))
    ref = 0.5 * (a + b)
    kw = {"banding": False, "flip": False, "reference_halves": (a, b)}
    disp = compare_images(ref, truth, **kw)
    scene = compare_images(ref, truth, referred="scene", **kw)
    assert disp.stats["all"]["noise_floor"]["mean"] == 0.0
    assert scene.stats["all"]["noise_floor"]["mean"] > 0.3 and scene.stats["all"]["floor_source"] == "halves"
    assert scene.stats["all"]["resolved"]["mean"] is False
