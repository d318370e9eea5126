"""Feature analysis (compare.scene.features): what a scene uses, what is left out and why."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from compare.scene import meshes
from compare.scene.features import SceneFeatures, scene_features, sweep_axes
from compare.scene.model import Camera, Fog, Light, LightModel, Material, Scene, SceneObject, Sweep

SHINY = Material(name="shiny", specular=(0.2, 0.2, 0.2), shininess=20.0)
MATS = (Material(), SHINY)
FULL_SWEEP = Sweep(shading=("flat", "gouraud", "phong"), tessellation=(4, 16), specular=("blinn", "phong"))


DEFAULT_LIGHTS = (Light(),)


def _s(*objs, lights=DEFAULT_LIGHTS, **kw) -> Scene:
    return Scene(name="t", lights=lights, materials=MATS, objects=objs, sweep=kw.pop("sweep", FULL_SWEEP), **kw)


SPHERE = SceneObject(shape="sphere")
PLANE = SceneObject(shape="plane", center=(0.0, -1.0, 0.0), size=(4.0, 0.0, 4.0))
FLAGS = ("has_fog", "has_specular", "has_emission", "has_attenuation", "has_spot", "has_ambient",
         "needs_interreflection", "uses_spectra")
REASON_KEY = {"has_fog": "fog", "has_specular": "specular", "has_emission": "emission",
              "has_attenuation": "attenuation", "has_spot": "spot", "has_ambient": "ambient",
              "needs_interreflection": "interreflection", "uses_spectra": "spectra"}


@pytest.mark.parametrize("scene,expected", [
    (_s(SPHERE), False),
    (_s(SceneObject(shape="box")), False),
    (_s(SceneObject(shape="cylinder")), False),
    (_s(PLANE), False),
    (_s(SceneObject(shape="torus")), True),                       # non-convex: the ring sees itself
    (_s(SPHERE, PLANE), True),                                    # the floor lights the sphere
    (_s(SceneObject(shape="box", size=(10.0, 10.0, 10.0))), True),  # the camera (0,0,4) is inside
    (_s(SPHERE, replace(PLANE, material="black")), None),         # see below: black objects
], ids=["sphere", "box", "cylinder", "plane", "torus", "sphere+plane", "inside box", "black"])
def test_interreflection_rule(scene, expected):
    if expected is None:
        black = Material(name="black", ambient=(0, 0, 0), diffuse=(0, 0, 0))
        scene = replace(scene, materials=MATS + (black,))
        expected = False                                          # a black floor reflects nothing
    f = scene_features(scene)
    assert f.needs_interreflection is expected
    assert ("interreflection" in f.left_out) is (not expected)


def test_coplanar_tiles_cannot_see_each_other():
    tiles = tuple(SceneObject(shape="plane", rotation_deg=(90.0, 0.0, 0.0), center=(x, 0.0, 0.0)) for x in (-1.0, 1.0))
    assert not scene_features(_s(*tiles)).needs_interreflection
    tilted = (tiles[0], replace(tiles[1], rotation_deg=(80.0, 0.0, 0.0)))
    assert scene_features(_s(*tilted)).needs_interreflection


def test_specular_needs_ks_and_a_specular_light():
    assert not scene_features(_s(SPHERE)).has_specular                       # default material: Ks = 0
    shiny = replace(SPHERE, material="shiny")
    assert scene_features(_s(shiny)).has_specular
    f = scene_features(_s(shiny, lights=(Light(specular=(0.0, 0.0, 0.0)),)))
    assert not f.has_specular and "specular colour" in f.left_out["specular"]
    assert "specular" not in sweep_axes(_s(SPHERE))
    assert "Ks > 0" in scene_features(_s(SPHERE)).left_out["sweep.specular"]
    assert sweep_axes(_s(shiny))["specular"] == ("blinn", "phong")


def test_fog_stage_only_when_fog_can_change_a_pixel():
    assert not scene_features(_s(SPHERE)).has_fog
    assert scene_features(_s(SPHERE, fog=Fog(mode="exp", density=0.1))).has_fog
    f = scene_features(_s(SPHERE, fog=Fog(mode="exp2", density=0.0)))
    assert not f.has_fog and "density 0" in f.left_out["fog"]
    # exp(-0 * c) = 1: the blend keeps the fragment colour exactly, so leaving the stage out is exact.
    assert np.exp(-0.0 * np.array([0.1, 10.0, 1e6])).tolist() == [1.0, 1.0, 1.0]


def test_attenuation_and_spot_only_where_a_light_has_them():
    f = scene_features(_s(SPHERE, lights=(Light(kind="point", position=(0, 2, 2)),)))
    assert not f.has_attenuation and not f.has_spot and f.has_positional
    f = scene_features(_s(SPHERE, lights=(Light(kind="point", position=(0, 2, 2), attenuation=(1, 0.5, 0)),)))
    assert f.has_attenuation
    f = scene_features(_s(SPHERE, lights=(Light(kind="spot", position=(0, 2, 2)),)))   # cutoff 180: no spot
    assert not f.has_spot
    f = scene_features(_s(SPHERE, lights=(Light(kind="spot", position=(0, 2, 2), spot_cutoff_deg=30),)))
    assert f.has_spot
    # A directional light's attenuation is ignored by OpenGL (docs/opengl.md §1).
    f = scene_features(_s(SPHERE, lights=(Light(kind="directional", attenuation=(2, 1, 1)),)))
    assert not f.has_attenuation


def test_ambient_needs_a_light_and_a_material():
    assert scene_features(_s(SPHERE)).has_ambient                          # GL defaults: 0.2 x 0.2
    f = scene_features(_s(SPHERE, light_model=LightModel(ambient=(0, 0, 0))))
    assert not f.has_ambient and "ambient" in f.left_out


def test_left_out_has_a_reason_for_every_absent_feature_and_only_those():
    scenes = [_s(SPHERE), _s(replace(SPHERE, material="shiny"), PLANE, fog=Fog(mode="linear")),
              _s(SceneObject(shape="torus"), lights=(Light(kind="spot", position=(0, 3, 0), spot_cutoff_deg=40,
                                                          attenuation=(0, 0, 1)),))]
    for sc in scenes:
        f = scene_features(sc)
        for flag in FLAGS:
            assert (REASON_KEY[flag] in f.left_out) is (not getattr(f, flag)), flag
            if not getattr(f, flag):
                assert len(f.left_out[REASON_KEY[flag]]) > 10       # a sentence, not a bare key
    assert {x.name for x in fields(SceneFeatures)} >= set(FLAGS)


def _vertex_colours(scene: Scene, mesh) -> np.ndarray:
    """An independent per-vertex Lambert + Blinn evaluation (docs/opengl.md §1), world space."""
    mat = scene.object_material(mesh.object_index)
    out = np.zeros(mesh.positions.shape)
    eye = np.asarray(scene.camera.eye, dtype=float)
    for li in scene.lights:
        if li.is_positional:
            lv = np.asarray(li.position) - mesh.positions
            d = np.linalg.norm(lv, axis=1, keepdims=True)
            lv, att = lv / d, 1.0 / (li.attenuation[0] + li.attenuation[1] * d + li.attenuation[2] * d * d)
        else:
            lv = np.broadcast_to(-np.asarray(li.direction) / np.linalg.norm(li.direction), mesh.positions.shape)
            att = 1.0
        if scene.light_model.local_viewer:
            v = eye - mesh.positions
            v = v / np.linalg.norm(v, axis=1, keepdims=True)
        else:
            v = np.broadcast_to((eye - np.asarray(scene.camera.target)) / np.linalg.norm(eye - np.asarray(scene.camera.target)), mesh.positions.shape)
        h = lv + v
        h = h / np.linalg.norm(h, axis=1, keepdims=True)
        ndl = np.einsum("ij,ij->i", mesh.normals, lv)[:, None]
        ndh = np.maximum(np.einsum("ij,ij->i", mesh.normals, h), 0.0)[:, None]
        spec = np.where(ndl > 0, ndh ** max(mat.shininess, 1e-9), 0.0) * np.asarray(mat.specular)
        out += att * (np.maximum(ndl, 0) * np.asarray(mat.diffuse) + spec)
    return out


def _constant_per_face(scene: Scene) -> bool:
    for m in meshes.scene_meshes(scene, tessellation=3):
        c = _vertex_colours(scene, m)[m.faces]
        if np.abs(c - c[:, :1]).max() > 1e-12:           # float64 rounding of identical expressions
            return False
    return True


@pytest.mark.parametrize("scene,pruned", [
    (_s(replace(SceneObject(shape="box"), material="shiny"), PLANE, lights=(Light(direction=(-1, -2, -3)),)), True),
    (_s(SceneObject(shape="box"), PLANE, lights=(Light(kind="point", position=(1, 2, 3)),)), False),
    (_s(replace(SceneObject(shape="box"), material="shiny"), lights=(Light(direction=(-1, -2, -3)),),
        light_model=LightModel(local_viewer=True)), False),
], ids=["directional", "point", "local viewer"])
def test_shading_and_tessellation_pruned_only_when_faces_are_uniform(scene, pruned):
    """The rule's premise checked directly: pruned exactly when every face's vertex colours agree."""
    axes = sweep_axes(scene)
    assert (axes["shading"] == ("gouraud",)) is pruned
    assert ("tessellation" not in axes) is pruned
    assert _constant_per_face(scene) is pruned
    if pruned:
        assert "sweep.shading" in scene_features(scene).left_out


def test_curved_shapes_keep_every_axis():
    axes = sweep_axes(_s(replace(SPHERE, material="shiny")))
    assert axes["shading"] == FULL_SWEEP.shading and axes["tessellation"] == FULL_SWEEP.tessellation


def test_mesh_objects_drop_tessellation(tmp_path):
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    f = scene_features(_s(SceneObject(shape="mesh", file=tmp_path / "t.obj")))
    assert "tessellation" not in sweep_axes(_s(SceneObject(shape="mesh", file=tmp_path / "t.obj")))
    assert "ignored" in f.left_out["sweep.tessellation"]


def test_radial_fog_keeps_tessellation():
    """GL_EYE_RADIAL_NV fog is computed per vertex (docs/opengl.md §4): subdivision changes it."""
    sc = _s(PLANE, fog=Fog(mode="exp", density=0.2, distance="radial"), camera=Camera(eye=(0, 3, 4)))
    assert "tessellation" in sweep_axes(sc)
