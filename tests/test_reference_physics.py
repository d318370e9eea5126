"""The top of the effect ladder is physics: light counted once, linear in the emitters, Fresnel.

* every step's image is linear in the scene's emitters (halve every light, the image halves) on
  a fog scene with a spot light, a glossy scene and the Cornell box, and the headline of every
  fog scene of the suite;
* the scattering-fog step agrees with stock Mitsuba ``volpath`` given the same medium, written
  here by hand from the documented rules;
* the coating and metal materials conserve energy (white furnace) and the metal's complex index
  reproduces its reflectance (Fresnel's equations);
* ambient is never both an environment and computed interreflection in one image.
"""

from __future__ import annotations

import dataclasses as dc
import math
from pathlib import Path

import numpy as np
import pytest
from _mitsuba_scenes import floor_ball_and_lights

from compare.scene.load import load_scene
from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject

pytestmark = pytest.mark.reference

ROOT = Path(__file__).resolve().parents[1]
PATH_TRACED = ("path", "volpath", "ladder_path", "fog_path")


@pytest.fixture(scope="module")
def selector():
    from compare.reference import VariantSelector
    return VariantSelector()


def _small(scene: Scene, width: int) -> Scene:
    h = max(8, round(width * scene.image.height / scene.image.width))
    return dc.replace(scene, image=ImageSpec(width, h))


def scaled_emitters(scene: Scene, k: float, *, fog_colour: bool) -> Scene:
    """Every emitter × k: lights (all their colours, a spectrum's luminance), global ambient,
    emission, the background (the environment the camera sees) and, where a step uses it as a
    source (OpenGL's blend), the fog colour. The scattering step's fog colour is an albedo."""
    def mul(v):
        return tuple(k * c for c in v)
    lights = tuple(dc.replace(li, diffuse=mul(li.diffuse), specular=mul(li.specular),
                              ambient=mul(li.ambient), luminance=k * li.luminance) for li in scene.lights)
    materials = tuple(dc.replace(m, emission=mul(m.emission)) for m in scene.materials)
    fog = dc.replace(scene.fog, color=mul(scene.fog.color)) if fog_colour else scene.fog
    return dc.replace(scene, lights=lights, materials=materials, fog=fog, background=mul(scene.background),
                      light_model=dc.replace(scene.light_model, ambient=mul(scene.light_model.ambient)))


def _render(scene, name, selector, spp, seed=0):
    from compare.reference import render_plan
    return render_plan(scene, name, spp=spp, seed=seed, cache=False, progress=False, selector=selector)


def _glossy_with_spot(scene: Scene) -> Scene:
    """The scene with a spot light (its own specular colour) and glossy materials: every step
    of the ladder, the spot lighting the medium, then shows."""
    spot = Light(kind="spot", position=(0.0, 2.5, -3.0), spot_direction=(0.0, -1.0, -0.3),
                 spot_exponent=8.0, spot_cutoff_deg=35.0, attenuation=(0.0, 0.0, 0.5),
                 diffuse=(1.0, 0.9, 0.7), specular=(0.8, 0.8, 0.8))
    materials = tuple(dc.replace(m, specular=(0.5, 0.5, 0.5), shininess=40.0) for m in scene.materials)
    return dc.replace(scene, lights=(*scene.lights, spot), materials=materials)


LINEARITY_SCENES = {
    "fog_exp+spot+gloss": lambda: _glossy_with_spot(load_scene(ROOT / "scenes" / "fog_exp.toml")),
    "shininess_ladder": lambda: load_scene(ROOT / "scenes" / "shininess_ladder.toml"),
    "cornell_box": lambda: load_scene(ROOT / "scenes" / "cornell_box.toml"),
}
#: The default run checks the fog scene's steps whose estimators differ (OpenGL's equation, the
#: coating, full transport through the closed-form medium, the scattering medium); the slow run
#: checks every step of all three scenes (the suite's glossy scene, the Cornell box: closed,
#: ambient dropped), about a minute on 2 cores.
DEFAULT_STEPS = ("model", "coating", "global", "scattering")
SLOW = pytest.mark.slow


def _assert_halves(full: np.ndarray, half: np.ndarray, what: str) -> None:
    # The same seed draws the same paths: a linear estimator gives exactly half (halving is
    # exact in binary floating point); 1e-5 of the brightest pixel allows for reassociated sums
    # in the JIT. The acceptance bound, 0.5 ± 0.03 on the mean, follows from it.
    ratio = float(half[..., 1].mean() / full[..., 1].mean())
    assert abs(ratio - 0.5) <= 0.03, f"{what}: mean ratio {ratio}"
    dev = float(np.abs(half - 0.5 * full).max() / np.abs(full).max())
    assert dev <= 1e-5, f"{what}: max |half − full/2| = {dev:.3g} of the brightest pixel"


def _check_linear(selector, name: str, steps) -> None:
    from compare.reference.ladder import STEP_NAMES
    from compare.reference.steps import step_skip_reasons
    scene = _small(LINEARITY_SCENES[name](), 16)
    skip = step_skip_reasons(scene)
    rendered = [s for s in STEP_NAMES if not skip[s] and s in steps]
    assert len(rendered) >= min(4, len(steps))
    for s in rendered:
        full = _render(scene, s, selector, 4).xyz
        half = _render(scaled_emitters(scene, 0.5, fog_colour=s != "scattering"), s, selector, 4).xyz
        _assert_halves(full, half, f"{name}/{s}")


def test_fog_scene_steps_are_linear_in_the_emitters(selector):
    _check_linear(selector, "fog_exp+spot+gloss", DEFAULT_STEPS)


@SLOW
@pytest.mark.parametrize("name", list(LINEARITY_SCENES))
def test_every_step_is_linear_in_the_emitters(selector, name):
    from compare.reference.ladder import STEP_NAMES
    _check_linear(selector, name, STEP_NAMES)


@pytest.mark.parametrize("name", ["fog_exp", "fog_exp2", "fog_linear"])
def test_every_fog_scene_headline_is_linear_in_its_emitters(selector, name):
    from compare.reference.render import rendered_step
    scene = _small(load_scene(ROOT / "scenes" / f"{name}.toml"), 24)
    assert rendered_step(scene, "scattering") == "scattering"
    full = _render(scene, "scattering", selector, 8)
    assert full.integrator == "fog_path"
    half = _render(scaled_emitters(scene, 0.5, fog_colour=False), "scattering", selector, 8)
    _assert_halves(full.xyz, half.xyz, name)


# ------------------------------------------------------------------ scattering fog = volpath

def _fog_box_scene() -> Scene:
    floor = Material(name="floor", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    ball = Material(name="ball", ambient=(0, 0, 0), diffuse=(0.15, 0.25, 0.5))
    return Scene(
        name="fogbox", image=ImageSpec(24, 16),
        camera=Camera(eye=(0.0, 1.0, 4.0), target=(0.0, 0.4, -3.0), up=(0.0, 1.0, 0.0), fov_y_deg=45.0,
                      near=0.1, far=100.0),
        light_model=LightModel(ambient=(0.0, 0.0, 0.0)),
        lights=(Light(kind="directional", direction=(-0.3, -1.0, -0.4), diffuse=(0.6, 0.6, 0.6),
                      specular=(0, 0, 0)),
                Light(kind="point", position=(2.5, 1.5, 1.0), attenuation=(0.0, 0.0, 1.0),
                      diffuse=(1.2, 1.2, 1.2), specular=(0, 0, 0))),
        materials=(floor, ball),
        objects=(SceneObject("plane", material="floor", center=(0.0, 0.0, -2.0), size=(8.0, 1.0, 8.0)),
                 SceneObject("sphere", material="ball", center=(0.5, 0.5, -2.0), radius=0.5)),
        fog=Fog(mode="exp", density=0.15, color=(0.0, 0.0, 0.0), albedo=0.8))


def _stock_volpath_dict(mi, spp: int) -> dict:
    """The same scene written for stock ``volpath`` from the documented rules: σt = density,
    the box of camera, objects and positional lights grown by 5 % (+1e-3 of its largest side),
    irradiance and intensity π·colour (k2 = 1), the plane two-sided."""
    T = mi.ScalarTransform4f
    lo, hi = np.array([-4.0, 0.0, -6.0]), np.array([4.0, 1.5, 4.0])      # floor, lamp, eye
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * 1.05 + 1e-3 * 10.0
    medium = {"type": "homogeneous", "sigma_t": 0.15, "albedo": 0.8, "phase": {"type": "isotropic"}}
    return {
        "type": "scene", "integrator": {"type": "volpath", "max_depth": 8}, "fog": medium,
        "sensor": {"type": "perspective", "fov": 45.0, "fov_axis": "y", "near_clip": 0.1, "far_clip": 100.0,
                   "to_world": T().look_at(origin=[0, 1, 4], target=[0, 0.4, -3], up=[0, 1, 0]),
                   "medium": {"type": "ref", "id": "fog"},
                   "sampler": {"type": "multijitter", "sample_count": spp},
                   "film": {"type": "hdrfilm", "width": 24, "height": 16, "pixel_format": "xyza",
                            "component_format": "float32", "rfilter": {"type": "box"}}},
        "bounds": {"type": "cube", "to_world": T().translate(centre.tolist()).scale(half.tolist()),
                   "bsdf": {"type": "null"}, "interior": {"type": "ref", "id": "fog"}},
        **floor_ball_and_lights(mi),
    }


def test_scattering_step_agrees_with_stock_volpath(selector):
    import mitsuba as mi
    scene = _fog_box_scene()
    seeds = range(6)
    ours = np.array([float(_render(scene, "scattering", selector, 32, seed=s).xyz[..., 1].mean())
                     for s in seeds])
    mi.set_variant(selector.choice().variant)
    stock_scene = mi.load_dict(_stock_volpath_dict(mi, 32))
    stock = np.array([float(np.array(mi.render(stock_scene, spp=32, seed=1000 + s))[..., 1].mean())
                      for s in seeds])
    se = math.sqrt(ours.var(ddof=1) / len(ours) + stock.var(ddof=1) / len(stock))
    assert abs(ours.mean() - stock.mean()) <= 4 * se, (ours.mean(), stock.mean(), se)
    # and it is not the blend: with a black fog colour the step below only absorbs, so the
    # light scattered in the medium is what the scattering step adds
    blend = float(_render(scene, "global", selector, 32).xyz[..., 1].mean())
    assert abs(blend - stock.mean()) > 20 * se


def test_scattering_medium_takes_the_documented_albedo_and_phase():
    from compare.reference.scattering_fog import scattering_medium
    scene = _fog_box_scene()
    medium, rec = scattering_medium(scene, 0.15)
    assert medium["albedo"] == 0.8 and medium["phase"] == {"type": "isotropic"}
    derived = dc.replace(scene, fog=dc.replace(scene.fog, albedo=None, color=(0.6, 1.4, -0.1), phase_g=0.4))
    medium, rec = scattering_medium(derived, 0.15)
    assert medium["albedo"]["value"] == [0.6, 1.0, 0.0]       # the fog colour, clipped to [0, 1]
    assert "fog colour" in rec["albedo_rule"] and rec["phase"] == "hg"
    assert medium["phase"] == {"type": "hg", "g": 0.4}


# ---------------------------------------------------------------------- Fresnel and coating

def _albedo(mi, bsdf: dict, cos_i: float, n: int = 1 << 16):
    """Directional albedo of ``bsdf`` at incidence cos θ = cos_i, two ways: BSDF sampling
    (mean weight) and uniform hemisphere sampling of f·cos; each with its standard error."""
    import drjit as dr
    b = mi.load_dict(bsdf)
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.n = mi.Normal3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(si.n)
    si.wi = mi.Vector3f(float(math.sqrt(1 - cos_i ** 2)), 0.0, float(cos_i))
    si.wavelengths = mi.Spectrum(550.0)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(7, n)
    _, w = b.sample(mi.BSDFContext(), si, sampler.next_1d(), sampler.next_2d())
    ws = np.array(w)[0]
    f = np.array(b.eval(mi.BSDFContext(), si, mi.warp.square_to_uniform_hemisphere(sampler.next_2d())))[0]
    fu = f * 2 * math.pi
    return ws.mean(), ws.std() / math.sqrt(n), fu.mean(), fu.std() / math.sqrt(n)


@pytest.mark.parametrize("q", [2.0, 30.0, 500.0])
def test_white_furnace_of_the_coating_and_the_metal(selector, q):
    # A white coated plastic (Kd = 1, Ks = 1) and a white metal never reflect more than they
    # receive (albedo ≤ 1 within 4 standard errors), and the BSDF's sampling weights estimate
    # the same albedo as its eval does (an unbiased estimator in both the NEE and the
    # continuation of a path tracer).
    import mitsuba as mi

    from compare.reference.coating import metal_bsdf, plastic_bsdf
    from compare.reference.translate import blinn_alpha
    mi.set_variant(selector.choice().variant)
    alpha = blinn_alpha(q)
    white = {"type": "rgb", "value": [1.0, 1.0, 1.0]}
    for name, bsdf in (("plastic", plastic_bsdf(white, (1.0, 1.0, 1.0), alpha)),
                       ("metal", metal_bsdf((0.98, 0.98, 0.98), alpha)[0])):
        for cos_i in (1.0, 0.5, 0.15):
            a_s, se_s, a_u, se_u = _albedo(mi, bsdf, cos_i)
            assert a_s <= 1 + 4 * se_s and a_u <= 1 + 4 * se_u, (name, q, cos_i, a_s, a_u)
            assert abs(a_s - a_u) <= 4 * math.hypot(se_s, se_u) + 2e-3, (name, q, cos_i, a_s, a_u)


@pytest.mark.parametrize("r", [0.04, 0.3, 0.6, 0.91, 0.98])
def test_metal_index_reproduces_its_reflectance_by_fresnel(selector, r):
    # Gulbrandsen's fit: the exact conductor Fresnel reflectance (Mitsuba's own
    # fresnel_conductor) at normal incidence is r, and reaches 1 at grazing incidence (after
    # the dip of bright metals near 85°, so the test looks at cos θ = 1e-6).
    import mitsuba as mi

    from compare.reference.coating import conductor_f0, metal_index
    mi.set_variant(selector.choice().variant)
    n, k = metal_index(r)
    assert conductor_f0(n, k) == pytest.approx(r, rel=1e-9)
    eta = mi.Complex2f(n, k) if hasattr(mi, "Complex2f") else complex(n, k)
    f_normal = float(np.array(mi.fresnel_conductor(mi.Float(1.0), eta))[0])
    f_grazing = float(np.array(mi.fresnel_conductor(mi.Float(1e-6), eta))[0])
    assert f_normal == pytest.approx(r, rel=1e-5)
    assert f_grazing > 0.999


# ---------------------------------------------------------------- ambient counted once

def _box_around_camera() -> Scene:
    m = Material(name="w", ambient=(0.2, 0.2, 0.2), diffuse=(0.6, 0.6, 0.6))
    return Scene(name="inside", image=ImageSpec(16, 16), camera=Camera(eye=(0.0, 0.0, 0.5)),
                 light_model=LightModel(ambient=(0.2, 0.2, 0.2)),
                 lights=(Light(kind="point", position=(0.0, 0.5, 0.0)),), materials=(m,),
                 objects=(SceneObject("box", material="w", size=(3.0, 3.0, 3.0)),))


def test_open_sky_fraction_of_a_closed_box_and_of_an_open_plate():
    from compare.scene.enclosure import ambient_role, open_sky_fraction
    inside = _box_around_camera()
    assert open_sky_fraction(inside) == 0.0           # every direction hits a wall
    assert ambient_role(inside)[0] == "interreflection"
    plate = dc.replace(inside, camera=Camera(eye=(0.0, 3.0, 0.1), target=(0.0, 0.0, 0.0)),
                       objects=(SceneObject("plane", material="w", size=(2.0, 1.0, 2.0)),))
    assert open_sky_fraction(plate) == 1.0             # a plate alone sees only sky
    forced = dc.replace(inside, reference=dc.replace(inside.reference, ambient="environment"))
    assert ambient_role(forced)[0] == "environment"


@pytest.mark.parametrize("path", sorted((ROOT / "scenes").glob("*.toml")), ids=lambda p: p.stem)
def test_ambient_is_never_both_an_environment_and_computed_interreflection(path):
    from compare.reference.steps import plan_step
    scene = load_scene(path)
    for step in ("global", "scattering"):
        plan = plan_step(scene, step)
        if plan.integrator not in PATH_TRACED or "ambient_environment" not in plan.scene_dict:
            continue
        assert plan.settings["ambient_role"] == "environment", (step, plan.settings.get("ambient_role_reason"))
    if path.stem == "cornell_box":
        plan = plan_step(scene, "global")
        assert plan.settings["ambient_role"] == "interreflection"
        assert "ambient_environment" not in plan.scene_dict and "ambient" in plan.left_out
        assert "ambient_environment" in plan_step(scene, "shadows").scene_dict   # no interreflection there
