"""``ladder_path``, the headline's path tracer, estimates the same image as Mitsuba's stock ``path``.

Both are unbiased estimators of the same light transport, so their means agree within their
Monte Carlo errors, region by region: the images are cut into blocks and every block's mean
over independent renders is compared with Welch's t-test (the standard error of each side
measured from its own renders). A bias that lives in one part of the image, such as an emitter seen
only in a mirror (reached through a Dirac lobe, which next-event estimation cannot sample),
shows there even when the image mean hides it.

Scenes: the suite's Cornell box (closed, one point light, interreflection), its
ambient-occlusion scene (a constant environment) and emissive neighbours (an area emitter),
each as the ``global`` step's plan, small; and a hand-made box with a mirror floor reflecting
an emissive sphere, under a point light and a sky.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest

from compare.scene.load import load_scene
from compare.scene.model import ImageSpec

pytestmark = pytest.mark.reference

ROOT = Path(__file__).resolve().parents[1]
SEEDS = 12
BLOCKS = 4
#: Family-wise false-alarm rate of one comparison (all blocks): each block's |t| is compared
#: with Student's t quantile at α/(2·blocks) for its Welch–Satterthwaite degrees of freedom
#: (the standard errors come from twelve renders a side, so the normal quantile would be too
#: tight). At 22 degrees of freedom the bound is about 5.0; a missing mirror image of the emitter
#: or Russian roulette without its 1/q weight sit at 9-40 standard errors.
FAMILY_ALPHA = 1e-3
SHAPE_TYPES = ("sphere", "rectangle", "cube", "disk", "cylinder", "ply", "obj", "serialized")


@pytest.fixture(scope="module")
def mi_variant():
    import mitsuba as mi

    from compare.reference import VariantSelector
    mi.set_variant(VariantSelector().choice().variant)
    return mi


def _block_means(img: np.ndarray) -> np.ndarray:
    """(3·B·B,) mean of each colour channel over each block of an (H, W, C) film: the colour
    as well as the light, since ``ladder_path`` evaluates its own wavelengths and hands the film
    their colour (a wrong weight or matching function shows in X or Z before Y)."""
    h, w = img.shape[:2]
    ys, xs = h // BLOCKS, w // BLOCKS
    c = img[: ys * BLOCKS, : xs * BLOCKS, :3]
    return c.reshape(BLOCKS, ys, BLOCKS, xs, 3).mean(axis=(1, 3)).ravel()


def _seen_environment(mi, scene_dict: dict) -> dict | None:
    """The scene with its environment as the only emitter, seen by camera rays only (None
    without one): rendered with the same seed as stock ``path``, whose camera samples that
    miss add the environment (ladder_path's add nothing), it gives what to take away."""
    env = {k: v for k, v in scene_dict.items() if isinstance(v, dict) and v.get("type") == "constant"}
    if not env:
        return None
    shapes = {}
    for k, v in scene_dict.items():
        if isinstance(v, dict):
            if k not in ("sensor", "integrator") and "emitter" in v or v.get("type") in SHAPE_TYPES:
                shapes[k] = {kk: vv for kk, vv in v.items() if kk != "emitter"}
        elif isinstance(v, mi.Shape):
            assert not v.is_emitter(), k
            shapes[k] = v
    return {"type": "scene", "sensor": scene_dict["sensor"], **env, **shapes,
            "integrator": {"type": "path", "max_depth": 1, "hide_emitters": False}}


def _renders(mi, scene_dict: dict, spp: int, seed0: int) -> np.ndarray:
    scene = mi.load_dict(scene_dict)
    seen = _seen_environment(mi, scene_dict) if scene_dict["integrator"]["type"] == "path" else None
    env = None if seen is None else mi.load_dict(seen)
    out = []
    for s in range(SEEDS):
        img = np.array(mi.render(scene, spp=spp, seed=seed0 + s))
        if env is not None:
            img = img - np.array(mi.render(env, spp=spp, seed=seed0 + s))
        out.append(_block_means(img))
    return np.array(out)


def _assert_same_image(mi, ours: dict, stock: dict, spp: int, what: str) -> None:
    a = _renders(mi, ours, spp, 0)
    b = _renders(mi, stock, spp, 1000)
    from scipy import stats
    va, vb = a.var(axis=0, ddof=1) / SEEDS, b.var(axis=0, ddof=1) / SEEDS
    se = np.sqrt(va + vb)
    diff = a.mean(axis=0) - b.mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        dof = (va + vb) ** 2 / (va ** 2 / (SEEDS - 1) + vb ** 2 / (SEEDS - 1))
    bound = stats.t.ppf(1.0 - FAMILY_ALPHA / (2 * diff.size), np.where(np.isfinite(dof), dof, SEEDS - 1))
    # a block without noise on both sides (no light there) must agree to float rounding
    z = np.where(se > 0, diff / np.maximum(se, 1e-30), np.where(np.abs(diff) < 1e-6, 0.0, np.inf))
    assert bool((np.abs(z) <= bound).all()), f"{what}: block t {np.round(z, 2)}, bounds {np.round(bound, 1)}"
    # the test has power: the blocks' relative standard error is small against the effects
    # it must see (a missing bounce or emitter changes a block by tens of percent)
    lit = b.mean(axis=0) > 1e-3
    assert float(np.median(se[lit] / b.mean(axis=0)[lit])) < 0.02, what


def _suite_dicts(mi, name: str, width: int, spp: int) -> tuple[dict, dict]:
    from compare.reference.steps import plan_step
    from compare.reference.translate import build_scene_dict, plan_scene
    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    h = max(8, round(width * scene.image.height / scene.image.width))
    scene = dc.replace(scene, image=ImageSpec(width, h))
    plan = plan_step(scene, "global")
    assert plan_scene(scene).integrator == "path"
    assert plan.integrator == "ladder_path"
    props = plan.scene_dict["integrator"]
    # the shipped estimator: light-path vertices and two wavelength sets
    assert props["light_vertex"] and props["wavelength_sets"] == 2
    ours = build_scene_dict(mi, plan, spp)
    # stock path on the same plan, emitters seen directly shown (as ladder_path shows them),
    # with the export's sampler: stock path under ldsampler is itself off on the
    # ambient-occlusion scene (image mean 0.37774 ± 0.00011 against 0.37854 ± 0.00010 under
    # multijitter, 24 renders of 64 spp; ladder_path gives 0.37855 / 0.37854 / 0.37862 under
    # ldsampler / multijitter / independent)
    sensor = dict(ours["sensor"], sampler=dict(ours["sensor"]["sampler"], type="multijitter"))
    stock = dict(ours, sensor=sensor, integrator={"type": "path", "max_depth": int(plan.max_depth),
                                                  "hide_emitters": False})
    return ours, stock


@pytest.mark.parametrize("name", ["cornell_box", "ambient_occlusion", "emissive_neighbours", "spot_light"])
def test_ladder_path_agrees_with_stock_path_on_suite_scenes(mi_variant, name):
    ours, stock = _suite_dicts(mi_variant, name, 24, 64)
    _assert_same_image(mi_variant, ours, stock, 64, name)


def _mirror_box(mi, integrator: dict) -> dict:
    """A mirror floor reflecting an emissive sphere, a diffuse back wall, a point light, a sky."""
    T = mi.ScalarTransform4f
    grey = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.6, 0.6, 0.6]}}
    return {
        "type": "scene", "integrator": integrator,
        "sensor": {"type": "perspective", "fov": 50,
                   "to_world": T().look_at(origin=[0, 2.2, 3.0], target=[0, 0, -0.5], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 24, "height": 24, "pixel_format": "rgba",
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "multijitter", "sample_count": 64}},
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(4),
                  "bsdf": {"type": "conductor", "material": "none"}},
        "wall": {"type": "rectangle", "to_world": T().translate([0, 2, -2]).scale(4), "bsdf": grey},
        "ball": {"type": "sphere", "center": [0, 0.8, -0.5], "radius": 0.35, "bsdf": grey,
                 "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [4.0, 3.0, 2.0]}}},
        "lamp": {"type": "point", "position": [1.5, 2.5, 1.0],
                 "intensity": {"type": "rgb", "value": [3.0, 3.0, 3.0]}},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": [0.2, 0.25, 0.3]}},
    }


def test_ladder_path_sees_an_emitter_in_a_mirror(mi_variant):
    # The emissive ball seen in the mirror floor is reached through a Dirac lobe only: next-event
    # estimation cannot sample it, so the continued path must count it.
    from compare.reference.direct_light import register_ladder_direct
    register_ladder_direct(mi_variant)
    ours = _mirror_box(mi_variant, {"type": "ladder_path", "max_depth": 6, "eye": [0, 2.2, 3.0],
                                    "light_vertex": True, "wavelength_sets": 2})
    stock = _mirror_box(mi_variant, {"type": "path", "max_depth": 6, "hide_emitters": False})
    _assert_same_image(mi_variant, ours, stock, 64, "mirror box")
