"""The translation plan (pure, no rendering): rules of docs/design.md §5 as identities."""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject


def scene(**kw):
    base = {"name": "t", "image": ImageSpec(16, 16), "light_model": LightModel(ambient=(0, 0, 0)),
                "lights": (Light(kind="directional", direction=(0.0, 0.0, -1.0), specular=(0, 0, 0)),),
                "materials": (Material(name="m", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5)),),
                "objects": (SceneObject("sphere", material="m"),)}
    base.update(kw)
    return Scene(**base)


def test_leaves_out_what_the_scene_does_not_use():
    from compare.reference.translate import plan_scene
    p = plan_scene(scene())
    d = p.scene_dict
    assert p.integrator == "direct" and p.max_depth is None
    assert "fog" not in d and "fog_boundary" not in d and "ambient_environment" not in d
    assert d["object_0"]["bsdf"]["type"] == "diffuse"          # Ks = 0: no specular lobe
    assert d["object_0"]["type"] == "sphere"                     # exact geometry
    assert p.settings["sampler"] == "ldsampler" and p.compositing == "none"
    assert {"fog", "specular", "emission", "spot"} <= set(p.left_out)


def test_interreflection_and_fog_choose_path_and_volpath():
    from compare.reference.translate import DEFAULT_MAX_DEPTH, plan_scene
    two = (SceneObject("sphere", material="m"),
           SceneObject("plane", material="m", center=(0, -1, 0), size=(4, 1, 4)))
    p = plan_scene(scene(objects=two))
    assert p.integrator == "path" and p.max_depth == DEFAULT_MAX_DEPTH
    assert p.settings["sampler"] == "multijitter"
    assert p.scene_dict["object_1"]["bsdf"]["type"] == "twosided"   # open surface
    p = plan_scene(scene(fog=Fog(mode="exp", density=0.2)))
    assert p.integrator == "volpath" and p.scene_dict["fog"]["sigma_t"] == 0.2
    assert p.scene_dict["sensor"]["medium"] == {"type": "ref", "id": "fog"}


def test_irradiance_and_intensity_calibration():
    from compare.reference.translate import plan_scene
    lights = (Light(kind="directional", direction=(0.0, 0.0, -2.0), diffuse=(0.5, 0.25, 1.0)),
              Light(kind="point", position=(0.0, 0.0, 3.0), attenuation=(0.0, 0.0, 0.5)))
    d = plan_scene(scene(lights=lights)).scene_dict
    np.testing.assert_allclose(d["light_0"]["irradiance"]["value"], np.pi * np.array([0.5, 0.25, 1.0]))
    np.testing.assert_allclose(d["light_0"]["direction"], (0.0, 0.0, -1.0))
    np.testing.assert_allclose(d["light_1"]["intensity"]["value"], [np.pi / 0.5] * 3)


def test_blend_weights_conserve_energy_and_match_blinn():
    """The brdf step's conductor lobe (the headline's material is the coating, below)."""
    from compare.reference.translate import blinn_alpha, plan_bsdf
    m = Material(name="m", ambient=(0, 0, 0), diffuse=(0.6, 0.3, 0.1), specular=(0.3, 0.3, 0.3),
                 shininess=30.0)
    sc = scene(materials=(m,), lights=(Light(kind="directional", direction=(0, 0, -1)),))
    notes: dict = {}
    b, _ = plan_bsdf(sc, 0, True, notes, lobe="conductor")
    assert b["type"] == "blendbsdf"
    w = b["weight"]
    assert w == pytest.approx(0.3 / 0.9)
    # (1 - w)·Kd/(1 - w) = Kd and w·Ks/w = Ks: the blend reproduces both lobes' albedos exactly.
    np.testing.assert_allclose((1 - w) * np.array(b["a"]["reflectance"]["value"]), (0.6, 0.3, 0.1))
    np.testing.assert_allclose(w * np.array(b["b"]["specular_reflectance"]["value"]), (0.3, 0.3, 0.3))
    assert b["b"]["alpha"] == pytest.approx(math.sqrt(2 / 32)) == blinn_alpha(30.0)
    assert blinn_alpha(2 / 0.2 ** 2 - 2) == pytest.approx(0.2)        # q = 2/α² − 2 inverse
    # Kd + Ks > 1: both scaled by 1/(max Kd + max Ks), recorded.
    hot = Material(name="m", ambient=(0, 0, 0), diffuse=(0.9, 0.9, 0.9), specular=(0.6, 0.6, 0.6),
                   shininess=10.0)
    sc = scene(materials=(hot,), lights=(Light(kind="directional", direction=(0, 0, -1)),))
    notes = {}
    _, rec = plan_bsdf(sc, 0, True, notes, lobe="conductor")
    assert rec["energy_scale"] == pytest.approx(1 / 1.5) and "objects[0].material.energy" in notes


def test_headline_material_is_a_coated_plastic_or_a_metal():
    from compare.reference.coating import COATING_IOR
    from compare.reference.translate import blinn_alpha, plan_scene
    m = Material(name="m", ambient=(0, 0, 0), diffuse=(0.6, 0.3, 0.1), specular=(0.3, 0.3, 0.3),
                 shininess=30.0)
    light = (Light(kind="directional", direction=(0, 0, -1)),)
    b = plan_scene(scene(materials=(m,), lights=light)).scene_dict["object_0"]["bsdf"]
    assert b["type"] == "roughplastic" and b["distribution"] == "beckmann"
    assert b["alpha"] == blinn_alpha(30.0) and b["int_ior"] == COATING_IOR
    assert b["diffuse_reflectance"]["value"] == [0.6, 0.3, 0.1]
    metal = Material(name="m", diffuse=(0, 0, 0), specular=(0.9, 0.6, 0.3), shininess=30.0, metal=True)
    b = plan_scene(scene(materials=(metal,), lights=light)).scene_dict["object_0"]["bsdf"]
    assert b["type"] == "roughconductor" and b["k"] > 0
    np.testing.assert_allclose(b["specular_reflectance"]["value"], (1.0, 0.6 / 0.9, 0.3 / 0.9))


def test_fog_sigma_matches_opengl_at_the_reference_depth():
    from compare.reference.translate import fog_sigma_t
    cam = Camera(eye=(0.0, 0.0, 4.0))
    z = 4.0                                      # eye to the object centroid (origin)
    s, _ = fog_sigma_t(scene(camera=cam, fog=Fog(mode="exp2", density=0.2)))
    assert math.exp(-s * z) == pytest.approx(math.exp(-(0.2 * z) ** 2))
    s, _ = fog_sigma_t(scene(camera=cam, fog=Fog(mode="linear", start=1.0, end=9.0)))
    assert math.exp(-s * z) == pytest.approx((9.0 - z) / 8.0)


def test_camera_matrix_is_mitsubas_look_at():
    import mitsuba as mi

    from compare.reference.translate import look_at_matrix
    mi.set_variant("scalar_rgb")
    want = np.array(mi.ScalarTransform4f().look_at([1, 2, 3], [0, 0.5, 0], [0, 1, 0]).matrix)
    np.testing.assert_allclose(look_at_matrix((1, 2, 3), (0, 0.5, 0), (0, 1, 0)), want, atol=1e-6)


def test_ambient_goes_to_a_hidden_environment():
    from compare.reference.translate import plan_scene
    m = Material(name="m", ambient=(0.2, 0.2, 0.2), diffuse=(0.5, 0.5, 0.5))
    lights = (Light(kind="directional", direction=(0, 0, -1), ambient=(0.1, 0.1, 0.1)),
              Light(kind="point", position=(0, 0, 3), attenuation=(0, 0, 1), ambient=(0.3, 0.3, 0.3)))
    p = plan_scene(scene(materials=(m,), lights=lights, light_model=LightModel(ambient=(0.2, 0.2, 0.2))))
    env = p.scene_dict["ambient_environment"]
    np.testing.assert_allclose(env["radiance"]["value"], (0.3, 0.3, 0.3))   # global + directional's
    assert "lights[1].ambient" in p.left_out and p.compositing == "film_alpha"
    assert p.scene_dict["integrator"]["hide_emitters"] is True


def test_negative_global_ambient_is_noted_where_it_is_clipped():
    from compare.reference.translate import plan_scene
    m = Material(name="m", ambient=(0.2, 0.2, 0.2), diffuse=(0.5, 0.5, 0.5))
    p = plan_scene(scene(materials=(m,), light_model=LightModel(ambient=(-0.1, 0.2, 0.2))))
    assert "negative" in p.left_out["light_model.ambient"]
    np.testing.assert_allclose(p.scene_dict["ambient_environment"]["radiance"]["value"], (0.0, 0.2, 0.2))


def test_small_scenes_are_rescaled_exactly_and_keep_their_image():
    """A scene of size 1e-6 is planned at a size >= 8 by a power of two: every length times k,
    k2 / k² (the inverse-square light's intensity is 1/k2 at the new unit); unit scenes unchanged."""
    from compare.reference.translate import plan_scene
    from compare.reference.unit_scale import scaled_scene, scene_extent, unit_scale_factor
    base = scene(lights=(Light(kind="point", position=(1, 2, 3), attenuation=(0, 0, 0.5)),))
    assert unit_scale_factor(base) == 1.0 and "unit_scale" not in plan_scene(base).settings
    tiny = scaled_scene(base, 2.0 ** -20)                     # the same scene at ~1e-6
    k = unit_scale_factor(tiny)
    assert math.log2(k).is_integer() and 8 <= k * scene_extent(tiny) < 16
    p_tiny, p_base = plan_scene(tiny), plan_scene(scaled_scene(base, k * 2.0 ** -20))
    assert p_tiny.settings["unit_scale"] == k
    assert p_tiny.scene_dict["light_0"] == p_base.scene_dict["light_0"]     # exact: powers of two
    assert scaled_scene(tiny, 1.0) is tiny
