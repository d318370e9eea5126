"""compare.experiment.plan: the sweep product, stable ids, quick-mode shrinking."""

from __future__ import annotations

import itertools
from dataclasses import replace

from compare.experiment.plan import (
    ExperimentSettings,
    plan_variants,
    quick_scene,
    reference_levels,
    variant_id,
)
from compare.scene.features import scene_features, sweep_axes
from compare.scene.model import ImageSpec, Light, Material, ReferenceSettings, Scene, SceneObject, Sweep


def _scene(**kw) -> Scene:
    base = Scene(name="t", image=ImageSpec(320, 240),
                 lights=(Light(kind="point", position=(2.0, 2.0, 2.0)),),
                 materials=(Material(name="m", specular=(1.0, 1.0, 1.0), shininess=20.0),),
                 objects=(SceneObject(shape="sphere", material="m", tessellation=24),),
                 sweep=Sweep(shading=("flat", "gouraud", "phong"), tessellation=(8, 16),
                             specular=("blinn", "phong"), workflow=("legacy", "linear"),
                             reference_spp=(4, 16, 64)),
                 reference=ReferenceSettings(spp=256))
    return replace(base, **kw)


def test_full_product_with_stable_unique_ids():
    s = _scene()
    vs = plan_variants(s, sweep_axes(s))
    # 3 shading x 2 tessellation x 2 specular x 2 workflow: the sweep's full product
    assert len(vs) == 3 * 2 * 2 * 2
    assert len({v.id for v in vs}) == len(vs)
    expected = {variant_id(a, d, c, str(b))
                for a, b, c, d in itertools.product(("flat", "gouraud", "phong"), (8, 16),
                                                    ("blinn", "phong"), ("legacy", "linear"))}
    assert {v.id for v in vs} == expected
    assert "gouraud-linear-blinn-t16" in expected            # the documented id form
    # ids depend on the settings alone: planning again gives the same list in the same order
    assert [v.id for v in plan_variants(s, sweep_axes(s))] == [v.id for v in vs]
    v = next(v for v in vs if v.id == "phong-legacy-phong-t8")
    assert v.settings == {"shading": "phong", "workflow": "legacy", "specular": "phong", "tessellation": 8}


def test_axes_that_cannot_change_the_image_are_dropped():
    # no Ks: the specular axis is dropped by compare.scene.features with a reason
    s = _scene(materials=(Material(name="m"),))
    axes = sweep_axes(s)
    assert "specular" not in axes
    assert "sweep.specular" in scene_features(s).left_out
    vs = plan_variants(s, axes)
    assert len(vs) == 3 * 2 * 2
    assert all(v.settings["specular"] is None and v.label["specular"] == "blinn" for v in vs)


def test_empty_axes_use_the_scenes_own_values_and_gl_variant():
    s = _scene(sweep=Sweep(shading=("gouraud",), workflow=("linear",)))
    vs = plan_variants(s, sweep_axes(s), include_gl=True)
    assert [v.id for v in vs] == ["gouraud-linear-blinn-t24", "gl-gouraud-linear-blinn-t24"]
    assert vs[0].settings["tessellation"] is None          # None = each object's own
    assert vs[1].renderer == "gl"


def test_quick_shrinks_image_and_budget_but_never_enlarges():
    q = ExperimentSettings(quick=True)
    s = quick_scene(_scene(), q)
    assert (s.image.width, s.image.height) == (64, 48)     # aspect 4:3 kept
    assert s.reference.spp == 64
    assert reference_levels(s) == (4, 16)                   # levels below the budget only
    small = quick_scene(_scene(image=ImageSpec(32, 20), reference=ReferenceSettings(spp=8)), q)
    assert (small.image.width, small.image.height) == (32, 20) and small.reference.spp == 8
    assert reference_levels(small) == (4,)
    assert quick_scene(_scene(), ExperimentSettings(quick=False)) == _scene()


def test_a_scene_budget_replaces_the_headline_budget_in_a_full_run_and_caps_a_quick_one():
    full, quick = ExperimentSettings(), ExperimentSettings(quick=True)
    assert full.reference_time_budget(None) == full.reference_max_time_s
    # a path-traced scene that needs longer to bound its intervals may ask for it ...
    assert full.reference_time_budget(45.0) == 45.0
    assert full.reference_time_budget(3.0) == 3.0
    # ... but never beyond a quick run's own budget, and never for the lower steps (they
    # converge without it)
    capped = ExperimentSettings(quick=True, quick_reference_max_time_s=5.0)
    assert capped.reference_time_budget(45.0) == 5.0
    assert capped.reference_time_budget(1.0) == 1.0
    assert full.step_time_budget(45.0) == full.reference_step_max_time_s
    # a quick run (the regression check) has no clock of its own: its renders end by their spp
    # cap, the same on every machine
    assert quick.reference_time_budget(None) is None and quick.step_time_budget(None) is None
