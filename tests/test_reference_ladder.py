"""The reference's effect ladder: API, step choice, and calibrations that render.

Each calibration renders a small image at low spp and checks it against an analytic value
(OpenGL's equation, the Beckmann lobe's peak, the fog blend) or against a stock Mitsuba plugin
(agreement within 4 standard errors estimated from independent seeds).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from compare.core.colour import SRGB_TO_XYZ
from compare.core.errors import InputError
from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject

pytestmark = pytest.mark.reference

ROOT = Path(__file__).resolve().parents[1]
#: Y of linear sRGB white (the film's display white), to turn an RGB formula into Y.
WHITE_Y = float(SRGB_TO_XYZ[1].sum())


@pytest.fixture(scope="module")
def selector():
    from compare.reference import VariantSelector
    return VariantSelector()


def step(scene, name, selector, **kw):
    from compare.reference import render_plan
    kw.setdefault("cache", False)
    kw.setdefault("progress", False)
    return render_plan(scene, name, selector=selector, **kw)


def plane_scene(lights, material, *, eye=(0.0, 3.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0),
                px=16, fov=60.0, size=4.0, light_model=None, fog=None, near=0.1):
    return Scene(
        name="p", image=ImageSpec(px, px),
        camera=Camera(eye=eye, target=target, up=up, fov_y_deg=fov, near=near, far=1e4),
        light_model=light_model or LightModel(ambient=(0.0, 0.0, 0.0)), lights=tuple(lights),
        materials=(material,),
        objects=(SceneObject("plane", material=material.name, size=(size, 1.0, size), tessellation=1),),
        fog=fog or Fog())


def sphere_scene(lights, material, *, px=24, ambient=(0.0, 0.0, 0.0), objects=None):
    return Scene(name="s", image=ImageSpec(px, px), camera=Camera(eye=(0.0, 0.0, 4.0)),
                 light_model=LightModel(ambient=ambient), lights=tuple(lights), materials=(material,),
                 objects=objects or (SceneObject("sphere", material=material.name),))


def interior(mask):
    from scipy.ndimage import binary_erosion
    return binary_erosion(mask, iterations=1)


# ------------------------------------------------------------------------------------ the API

def test_ladder_has_every_step_in_order_and_skips_with_reasons(selector):
    from compare.reference import reference_ladder
    from compare.reference.ladder import STEP_NAMES
    mat = Material(name="g", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    scene = sphere_scene([Light(kind="directional", direction=(-1.0, -1.0, -1.0), specular=(0, 0, 0))],
                         mat, px=12)
    ladder = reference_ladder(scene, selector=selector, spp=8, cache=False, progress=False)
    assert tuple(s.name for s in ladder) == STEP_NAMES
    assert ladder[0].rendered and ladder[0].result.settings["ladder_step"] == "model"
    # one diffuse convex sphere under a directional light: nothing above the model can show
    for prev, s in itertools.pairwise(ladder):
        assert not s.rendered and s.result is prev.result and s.reason
    by_name = {s.name: s for s in ladder}
    assert "specular" in by_name["brdf"].reason and "specular" in by_name["coating"].reason
    assert "fog" in by_name["fog"].reason and "fog" in by_name["scattering"].reason
    assert not any(s.path_traced for s in ladder)


def test_render_reference_up_to_renders_that_step_and_caches_it_apart(selector, tmp_path):
    from compare import render_reference
    mat = Material(name="g", ambient=(0.2, 0.2, 0.2), diffuse=(0.5, 0.5, 0.5), specular=(0.3, 0.3, 0.3),
                   shininess=20.0)
    scene = sphere_scene([Light(kind="point", position=(2.0, 2.0, 3.0))], mat, px=12, ambient=(0.2, 0.2, 0.2))
    kw = {"selector": selector, "spp": 8, "cache_dir": tmp_path, "progress": False}
    model = render_reference(scene, up_to="model", **kw)
    brdf = render_reference(scene, up_to="brdf", **kw)
    lights = render_reference(scene, up_to="lights", **kw)
    assert [r.settings["ladder_step"] for r in (model, brdf, lights)] == ["model", "brdf", "lights"]
    keys = {r.extras["cache"]["key"] for r in (model, brdf, lights)}
    assert len(keys) == 3
    again = render_reference(scene, up_to="brdf", **kw)
    assert again.extras["cache"]["hit"] and np.array_equal(again.xyz, brdf.xyz)
    # the default is the headline reference; one sphere cannot shadow itself, so the lights
    # step stands for shadows and global
    assert render_reference(scene, **kw).settings["ladder_step"] == "lights"
    with pytest.raises(InputError, match="model, brdf, coating, lights, fog, shadows, global, scattering"):
        render_reference(scene, up_to="colour", **kw)


def test_render_cli_refuses_an_unknown_step(tmp_path, capsys):
    from compare.cli import main
    rc = main(["render", str(ROOT / "scenes" / "diffuse_sphere.toml"), "--renderer", "reference",
               "--up-to", "nope", "--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err
    from compare.reference.ladder import STEP_NAMES
    assert "nope" in err and all(repr(name) in err for name in STEP_NAMES)      # argparse lists the choices
    assert not list(tmp_path.iterdir())


def test_render_cli_writes_the_step_it_was_asked_for(tmp_path):
    import json

    from compare.cli import main
    from compare.core.imageio import read_exr
    rc = main(["render", str(ROOT / "scenes" / "point_attenuation.toml"), "--renderer", "reference",
               "--up-to", "model", "--spp", "8", "--no-cache", "--out", str(tmp_path)])
    assert rc == 0
    _, meta = read_exr(tmp_path / "point_attenuation-reference-model.exr")
    assert json.loads(meta["settings"])["ladder_step"] == "model"


# ------------------------------------------------------------------------- lobe calibration

@pytest.mark.parametrize("specular,q,theta_deg", [("blinn", 30.0, 20.0), ("blinn", 128.0, 8.0),
                                                  ("phong", 12.0, 25.0)])
def test_model_lobe_is_opengls_unnormalised_lobe(selector, specular, q, theta_deg):
    # Infinite viewer looking straight down, directional light at θ from the normal: n·h = cos(θ/2)
    # (Blinn) or r·v = cos θ (Phong) is the same on the whole plate, so every pixel is
    # Ks·Ld·lobe (Kd = 0). 1 %: spectral round trip of a neutral colour is ~2e-4 (measured).
    th = math.radians(theta_deg)
    light = Light(kind="directional", direction=(math.sin(th), -math.cos(th), 0.0), diffuse=(0.8, 0.8, 0.8),
                  specular=(0.8, 0.8, 0.8))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0.6, 0.6, 0.6), shininess=q)
    scene = plane_scene([light], mat, light_model=LightModel(ambient=(0, 0, 0), specular=specular))
    r = step(scene, "model", selector, spp=32)
    lobe = math.cos(th / 2) ** q if specular == "blinn" else math.cos(th) ** q
    expected = 0.6 * 0.8 * lobe * WHITE_Y
    y = r.xyz[..., 1][r.object_id == 0]
    assert abs(float(y.mean()) / expected - 1.0) < 0.01
    assert float(np.abs(y / expected - 1.0).max()) < 0.02    # per pixel: wavelength noise only


@pytest.mark.parametrize("q,theta_deg", [(30.0, 0.0), (30.0, 40.0), (128.0, 25.0)])
def test_brdf_lobe_exceeds_opengls_by_the_normalisation(selector, q, theta_deg):
    # Camera on the mirror direction of a directional light, narrow field of view: every pixel
    # sees n·h ≈ 1. OpenGL gives Ks·Ld there; the Beckmann lobe of α = √(2/(q+2)) gives
    # Ks·Ld·D·G/(4 cos θ)·π = Ks·Ld·(q+2)/(8 cos θ) (G = 1 at these angles for Smith-Beckmann).
    th = math.radians(theta_deg)
    light = Light(kind="directional", direction=(math.sin(th), -math.cos(th), 0.0), diffuse=(0.8, 0.8, 0.8),
                  specular=(0.8, 0.8, 0.8))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0.4, 0.4, 0.4), shininess=q)
    eye = (3.0 * math.sin(th), 3.0 * math.cos(th), 0.0)
    up = (0.0, 0.0, -1.0) if theta_deg == 0 else (0.0, 1.0, 0.0)
    scene = plane_scene([light], mat, eye=eye, up=up, fov=0.5, px=8,
                        light_model=LightModel(ambient=(0, 0, 0), local_viewer=True))
    model = step(scene, "model", selector, spp=32).xyz[..., 1]
    brdf = step(scene, "brdf", selector, spp=32).xyz[..., 1]
    assert abs(float(model.mean()) / (0.4 * 0.8 * WHITE_Y) - 1.0) < 0.01
    ratio = float(brdf.mean() / model.mean())
    assert abs(ratio / ((q + 2) / (8 * math.cos(th))) - 1.0) < 0.03


# ---------------------------------------------------------------------------------------- fog

def _emitting_plane_scene(mode_distance, *, eye_height=1.0, px=24):
    # An emitting plate (Kd = 0: no light paths) seen along its length: only the camera ray's
    # fog remains, L = f·Ke + (1 − f)·C_fog.
    mat = Material(name="e", ambient=(0, 0, 0), diffuse=(0, 0, 0), emission=(0.9, 0.9, 0.9))
    fog = Fog(mode="exp", density=0.3, color=(0.3, 0.3, 0.3), distance=mode_distance)
    return plane_scene([], mat, eye=(0.0, eye_height, 0.0), target=(0.0, eye_height - 0.1, -1.0),
                       up=(0.0, 1.0, 0.0), fov=40.0, px=px, size=400.0, fog=fog, near=0.01)


def _plane_distances(scene):
    """Per pixel: eye-to-plane distance (radial) and |z_eye| for rays through pixel centres."""
    cam, W, H = scene.camera, scene.image.width, scene.image.height
    eye, tgt, up = (np.asarray(v, float) for v in (cam.eye, cam.target, cam.up))
    f = (tgt - eye) / np.linalg.norm(tgt - eye)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    t = math.tan(math.radians(cam.fov_y_deg) / 2)
    x = (2 * (np.arange(W) + 0.5) / W - 1) * t * W / H
    y = (1 - 2 * (np.arange(H) + 0.5) / H) * t
    d = x[None, :, None] * s + y[:, None, None] * u + f
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    with np.errstate(divide="ignore"):
        r = np.where(d[..., 1] < 0, -eye[1] / d[..., 1], np.inf)
    return r, r * (d @ f)


def test_fog_step_is_opengls_blend_with_radial_distance_and_reaches_the_fog_colour(selector):
    scene = _emitting_plane_scene("radial")
    fog = step(scene, "fog", selector, spp=32)
    model = step(scene, "model", selector, spp=32)
    radial, eye_z = _plane_distances(scene)
    hit = interior(fog.object_id == 0)
    # exp fog, radial distance: the medium's closed form is OpenGL's blend exactly (2 %: the
    # distance varies across a pixel near the horizon; spectral noise ~1e-3)
    for r in (fog, model):
        f = np.exp(-0.3 * radial)
        expected = (f * 0.9 + (1 - f) * 0.3) * WHITE_Y
        assert np.abs(r.xyz[..., 1][hit] / expected[hit] - 1).max() < 0.02
    # far away the fog step sees the fog colour itself
    # (f < 0.005 puts the blend within 1 % above the fog colour; 1 % more for spectral noise)
    far = hit & (radial > 18)
    assert far.any()
    assert np.abs(fog.xyz[..., 1][far] / (0.3 * WHITE_Y) - 1).max() < 0.02
    # eye-z fog in the model step agrees with the radial fog step only where the modes agree:
    # on the view axis (|z_eye| = radial), not towards the image corners
    eyez = step(_emitting_plane_scene("eye_z"), "model", selector, spp=32).xyz[..., 1]
    with np.errstate(invalid="ignore"):            # inf - inf where the rays miss
        centre = hit & (np.abs(radial - eye_z) < 1e-3 * radial)
        corner = hit & (np.abs(radial - eye_z) > 0.05 * radial) & (radial < 8)
    assert centre.any() and corner.any()
    y = fog.xyz[..., 1]
    assert np.abs(eyez[centre] / y[centre] - 1).max() < 0.01
    assert np.abs(eyez[corner] / y[corner] - 1).min() > 0.01


# ----------------------------------------------------------- agreement with stock plugins

def _seed_means(scene, name, selector, seeds, spp):
    """Mean Y over the interior of the object, one value per independent seed."""
    out = []
    for s in seeds:
        r = step(scene, name, selector, spp=spp, seed=s)
        m = interior(r.object_id >= 0)
        out.append(float(r.xyz[..., 1][m].mean()))
    return np.array(out)


def _stock_direct_means(scene, selector, seeds, spp, lobe="fresnel"):
    """As :func:`_seed_means`, rendered by Mitsuba's own ``direct`` integrator (no fog), with
    the headline's materials or (``lobe="conductor"``) the brdf step's conductor lobe."""
    import mitsuba as mi

    from compare.reference.object_ids import object_id_map
    from compare.reference.steps import plan_shadows_stock
    from compare.reference.translate import build_scene_dict, plan_bsdf, plan_scene
    mi.set_variant(selector.choice().variant)
    base = plan_scene(scene)
    if lobe != "fresnel":
        d = dict(base.scene_dict)
        for sid, i in base.shape_ids.items():
            d[sid] = dict(d[sid], bsdf=plan_bsdf(scene, i, True, {}, lobe=lobe)[0])
        base = dataclasses.replace(base, scene_dict=d)
    plan = plan_shadows_stock(scene, base)
    mscene = mi.load_dict(build_scene_dict(mi, plan, spp))
    W, H = scene.image.width, scene.image.height
    m = interior(object_id_map(mi, mscene, plan.shape_ids, W, H) >= 0)
    return np.array([float(np.array(mi.render(mscene, spp=spp, seed=1000 + s))[..., 1][m].mean())
                     for s in seeds])


def _agree(a, b):
    se = math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return abs(a.mean() - b.mean()) <= 4 * se + 1e-6 * abs(b.mean())


def test_unshadowed_integrator_and_gl_plugins_agree_with_stock_direct_on_a_convex_object(selector):
    # One sphere (convex: visibility cannot matter), Lambertian, a directional and a k2-only
    # point light, no ambient: model (gl_blinn, glspot as a point, ladder_direct "gl"), lights
    # and shadows (stock BSDF and emitters, ladder_direct "physical" without and with shadow
    # rays) and Mitsuba's direct estimate the same image.
    mat = Material(name="g", ambient=(0, 0, 0), diffuse=(0.6, 0.6, 0.6))
    lights = [Light(kind="directional", direction=(-1.0, -0.5, -1.0), diffuse=(0.5, 0.5, 0.5), specular=(0, 0, 0)),
              Light(kind="point", position=(2.0, 1.0, 2.5), attenuation=(0.0, 0.0, 0.5), specular=(0, 0, 0))]
    scene = sphere_scene(lights, mat, px=16)
    seeds = range(6)
    stock = _stock_direct_means(scene, selector, seeds, 16)
    for name in ("model", "lights", "shadows"):
        assert _agree(_seed_means(scene, name, selector, seeds, 8), stock), name


def test_environment_and_glossy_lobe_agree_with_stock_direct(selector):
    # Glossy blend BSDF under a constant ambient environment and a point light, one sphere:
    # the unshadowed integrator samples the environment through the BSDF, Mitsuba's direct
    # by MIS; the estimates agree within 4 standard errors.
    mat = Material(name="g", ambient=(0.5, 0.5, 0.5), diffuse=(0.5, 0.5, 0.5), specular=(0.3, 0.3, 0.3),
                   shininess=20.0)
    scene = sphere_scene([Light(kind="point", position=(2.0, 1.0, 3.0))], mat, px=16, ambient=(0.3, 0.3, 0.3))
    seeds = range(6)
    assert _agree(_seed_means(scene, "lights", selector, seeds, 8),
                  _stock_direct_means(scene, selector, seeds, 16))


def test_shadow_rays_agree_with_stock_direct(selector):
    # Two spheres, one shadowing the other, an ambient environment: the shadows step, without
    # fog and with a medium of negligible density (σt = 1e-7, colour 0: the fog scenes' code
    # path), against Mitsuba's direct on the same scene without fog.
    mat = Material(name="g", ambient=(0.5, 0.5, 0.5), diffuse=(0.5, 0.5, 0.5))
    objs = (SceneObject("sphere", material="g", radius=0.7, center=(0.0, 0.0, 0.0)),
            SceneObject("sphere", material="g", radius=0.4, center=(0.9, 0.9, 0.6)))
    scene = sphere_scene([Light(kind="point", position=(3.0, 3.0, 2.0), specular=(0, 0, 0))], mat, px=16,
                         ambient=(0.3, 0.3, 0.3), objects=objs)
    foggy = dataclasses.replace(scene, fog=Fog(mode="exp", density=1e-7, color=(0.0, 0.0, 0.0)))
    seeds = range(6)
    stock = _stock_direct_means(scene, selector, seeds, 16)
    unshadowed = _seed_means(scene, "lights", selector, seeds, 8)
    assert _agree(_seed_means(scene, "shadows", selector, seeds, 8), stock)
    assert _agree(_seed_means(foggy, "shadows", selector, seeds, 8), stock)
    assert unshadowed.mean() > stock.mean() * 1.01     # the shadow is there to be missed


# ------------------------------------------------------------ end to end: model vs heuristic

@pytest.mark.parametrize("name", ["diffuse_sphere", "point_attenuation"])
def test_model_matches_heuristic_phong_on_neutral_scenes(selector, name):
    # The model step is OpenGL's own equation; for neutral colours spectral and RGB products
    # agree, so heuristic Phong (fine tessellation, linear workflow) matches it. 0.3 ΔE00 mean
    # over interior pixels is the target; measured ~0.05 at the suite sizes.
    from compare import load_scene, render_heuristic
    from compare.metrics.delta_e import delta_E_CIE2000_XYZ
    from compare.metrics.masks import region_masks
    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    scene = dataclasses.replace(scene, image=ImageSpec(64, 48))
    ref = step(scene, "model", selector, spp=64)
    heu = render_heuristic(scene, shading="phong", workflow="linear", tessellation=256)
    valid = np.isfinite(ref.xyz).all(-1) & np.isfinite(heu.xyz).all(-1)
    m = region_masks(ref.object_id, heu.object_id, valid)["interior"]
    assert m.sum() > 100
    assert float(delta_E_CIE2000_XYZ(ref.xyz, heu.xyz)[m].mean()) <= 0.3


def test_fog_scene_global_path_tracer_agrees_with_stock_path(selector):
    # The global step of a fog scene is our path tracer (closed-form medium on every segment).
    # With a medium of negligible density (σt = 1e-7, colour 0) it must estimate what Mitsuba's
    # path estimates: two spheres that see each other, a point light and an ambient environment.
    mat = Material(name="g", ambient=(0.5, 0.5, 0.5), diffuse=(0.7, 0.7, 0.7), specular=(0.2, 0.2, 0.2),
                   shininess=10.0)
    objs = (SceneObject("sphere", material="g", radius=0.7, center=(-0.4, 0.0, 0.0)),
            SceneObject("sphere", material="g", radius=0.5, center=(0.8, 0.3, 0.2)))
    scene = sphere_scene([Light(kind="point", position=(1.0, 3.0, 3.0))], mat, px=16, ambient=(0.2, 0.2, 0.2),
                         objects=objs)
    foggy = dataclasses.replace(scene, fog=Fog(mode="exp", density=1e-7, color=(0.0, 0.0, 0.0)))
    seeds = range(6)
    # 64 spp: the coated spheres' glossy interreflection has a heavy-tailed per-image mean at
    # 16 spp (stock path's 6-seed mean measured 0.6 % low there, agreeing at 64)
    ours = _seed_means(foggy, "global", selector, seeds, 64)
    stock = _seed_means(scene, "global", selector, seeds, 64)
    direct = _seed_means(scene, "shadows", selector, seeds, 16)
    assert step(foggy, "global", selector, spp=4).integrator == "ladder_path"
    assert _agree(ours, stock)
    # interreflection is there to be found: +0.57 % measured between the coated spheres, the
    # means' standard errors are ≤ 0.05 %, so 0.3 % is > 5 standard errors from both
    assert stock.mean() > direct.mean() * 1.003


def test_fog_scene_global_reaches_the_fog_colour_far_away(selector):
    # Full transport keeps the fog step's medium: far along an emitting plate the image is the
    # fog colour, not black (an absorbing medium would fade it to black).
    scene = _emitting_plane_scene("radial")
    r = step(scene, "global", selector, spp=16)
    radial, _ = _plane_distances(scene)
    far = interior(r.object_id == 0) & (radial > 18)
    assert far.any()
    assert np.abs(r.xyz[..., 1][far] / (0.3 * WHITE_Y) - 1).max() < 0.02


def test_lights_step_keeps_opengls_fog_blend_until_the_fog_step(selector):
    # The lights step changes the emitters only: on a scene whose emitters already agree with
    # OpenGL's (an emitting plate, no lights) it equals the model step, eye-z fog blend included.
    scene = _emitting_plane_scene("eye_z")
    model = step(scene, "model", selector, spp=16).xyz[..., 1]
    lights = step(scene, "lights", selector, spp=16).xyz[..., 1]
    hit = np.isfinite(model) & (model > 0)
    # emission radiance is the same D65-based spectrum in both steps; 1e-2 bounds the wavelength
    # noise of two independent 16-spp renders per pixel
    assert np.abs(lights[hit] / model[hit] - 1).max() < 1e-2


def test_model_is_opengls_sum_with_attenuation_spot_ambient_and_emission(selector):
    # A plate seen from above under an attenuated spot (k0, k1, k2 all non-zero, cos^2, 50°
    # cutoff) with its own ambient colour, a global ambient and an emission: every pixel is
    # Ke + Ka·A + att·spot·(Ka·La + Kd·Ld·(n·l)) (GL 2.1 §2.14.1) at its centre, to 1 % (pixel-area
    # averaging of a smooth function at 32 px, wavelength noise) away from the cutoff ring.
    k = (0.5, 0.3, 0.2)
    pos = np.array([0.4, 1.5, -0.3])
    axis = np.array([0.0, -1.0, 0.2]) / np.linalg.norm([0.0, -1.0, 0.2])
    light = Light(kind="spot", position=tuple(pos), spot_direction=tuple(axis), spot_exponent=2.0,
                  spot_cutoff_deg=50.0, attenuation=k, diffuse=(0.9, 0.9, 0.9), specular=(0, 0, 0),
                  ambient=(0.3, 0.3, 0.3))
    mat = Material(name="m", ambient=(0.4, 0.4, 0.4), diffuse=(0.7, 0.7, 0.7), emission=(0.05, 0.05, 0.05))
    scene = plane_scene([light], mat, px=32, light_model=LightModel(ambient=(0.1, 0.1, 0.1)))
    r = step(scene, "model", selector, spp=32)
    cam = scene.camera
    eye = np.asarray(cam.eye, float)
    f = -np.asarray([0.0, 1.0, 0.0])
    s_ = np.cross(f, cam.up)
    s_ /= np.linalg.norm(s_)
    u = np.cross(s_, f)
    t = math.tan(math.radians(cam.fov_y_deg) / 2)
    n = scene.image.width
    x = (2 * (np.arange(n) + 0.5) / n - 1) * t
    d = x[None, :, None] * s_ + x[::-1][:, None, None] * u + f
    p = eye + (eye[1] / -d[..., 1])[..., None] * d
    v = pos - p
    dist = np.linalg.norm(v, axis=-1)
    ldir = v / dist[..., None]
    cos_s = -(ldir @ axis)
    spot = np.where(cos_s >= math.cos(math.radians(50.0)), np.maximum(cos_s, 0) ** 2, 0.0)
    att = spot / (k[0] + k[1] * dist + k[2] * dist ** 2)
    expected = (0.05 + 0.4 * 0.1 + att * (0.4 * 0.3 + 0.7 * 0.9 * np.maximum(ldir[..., 1], 0))) * WHITE_Y
    ring = np.abs(cos_s - math.cos(math.radians(50.0))) < 0.03
    m = interior(r.object_id == 0) & ~ring
    assert m.sum() > 300 and (spot[m] == 0).any() and (spot[m] > 0).any()
    assert np.abs(r.xyz[..., 1][m] / expected[m] - 1).max() < 0.01


def test_step_skip_reasons_follow_what_the_scene_can_show():
    from compare.reference.steps import step_skip_reasons
    plain = Material(name="m", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    k2_only = Light(kind="point", position=(0.0, 2.0, 2.0), attenuation=(0.0, 0.0, 1.0), specular=(0, 0, 0))
    base = sphere_scene([k2_only], plain)
    skip = step_skip_reasons(base)
    assert not skip["model"] and all(skip[s] for s in ("brdf", "lights", "fog", "shadows", "global"))
    # each feature turns its own step on
    glossy = dataclasses.replace(plain, specular=(0.5, 0.5, 0.5), shininess=20.0)
    assert not step_skip_reasons(sphere_scene([dataclasses.replace(k2_only, specular=(1, 1, 1))], glossy))["brdf"]
    assert not step_skip_reasons(sphere_scene([dataclasses.replace(k2_only, attenuation=(1.0, 0.0, 0.0))],
                                              plain))["lights"]
    ambient = dataclasses.replace(plain, ambient=(0.2, 0.2, 0.2))
    assert not step_skip_reasons(sphere_scene([k2_only], ambient, ambient=(0.2, 0.2, 0.2)))["lights"]
    assert not step_skip_reasons(dataclasses.replace(base, fog=Fog(mode="exp", density=0.1)))["fog"]
    two = (SceneObject("sphere", material="m", center=(-1.0, 0.0, 0.0)),
           SceneObject("sphere", material="m", center=(1.5, 0.0, 0.0)))
    both = step_skip_reasons(sphere_scene([k2_only], plain, objects=two))
    assert not both["shadows"] and not both["global"]


def test_model_weights_diffuse_and_specular_by_the_lights_own_colours(selector):
    # OpenGL's per-light diffuse and specular colours: Kd·Ld·(n·l) + Ks·Ls·(n·h)^q with Ld ≠ Ls
    # (a uniform plate, as in the lobe test; 1 %: wavelength noise of neutral colours).
    th = math.radians(30.0)
    light = Light(kind="directional", direction=(math.sin(th), -math.cos(th), 0.0), diffuse=(0.3, 0.3, 0.3),
                  specular=(1.0, 1.0, 1.0))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5), specular=(0.6, 0.6, 0.6), shininess=10.0)
    r = step(plane_scene([light], mat), "model", selector, spp=32)
    expected = (0.5 * 0.3 * math.cos(th) + 0.6 * 1.0 * math.cos(th / 2) ** 10) * WHITE_Y
    y = r.xyz[..., 1][r.object_id == 0]
    assert abs(float(y.mean()) / expected - 1) < 0.01


@pytest.mark.parametrize("two_sided", [False, True])
def test_model_lights_back_faces_as_opengl_does(selector, two_sided):
    # A plate seen from below, lit from above: one-sided lighting keeps the front normal on the
    # back face (lit), two-sided lighting flips it (unlit but for ambient). The heuristic
    # renderer (Phong shading, linear workflow) is the independent implementation; neutral
    # colours, so mean ΔE00 over interior pixels <= 0.3 (measured ~0.05 on front faces).
    from compare import render_heuristic
    from compare.metrics.delta_e import delta_E_CIE2000_XYZ
    light = Light(kind="point", position=(0.3, 2.0, 0.2), attenuation=(1.0, 0.0, 0.0))
    mat = Material(name="m", ambient=(0.3, 0.3, 0.3), diffuse=(0.6, 0.6, 0.6), specular=(0.3, 0.3, 0.3),
                   shininess=16.0)
    scene = plane_scene([light], mat, eye=(0.0, -3.0, 0.0), up=(0.0, 0.0, 1.0), px=24,
                        light_model=LightModel(ambient=(0.2, 0.2, 0.2), two_sided=two_sided))
    ref = step(scene, "model", selector, spp=32)
    heu = render_heuristic(scene, shading="phong", workflow="linear")
    m = interior((ref.object_id == 0) & (heu.object_id == 0))
    assert m.sum() > 200
    assert float(delta_E_CIE2000_XYZ(ref.xyz, heu.xyz)[m].mean()) <= 0.3
    lit = float(ref.xyz[..., 1][m].mean()) > 0.1
    assert lit is (not two_sided)


def test_brdf_step_plugins_agree_with_stock_direct_on_a_glossy_sphere(selector):
    # gl_attributes (a stock blend BSDF with OpenGL's Ka/Ke), glspot as a k2-only point light
    # and ladder_direct "gl": on a glossy sphere with no ambient and no emission the brdf step
    # is the physical image, so it must agree with Mitsuba's direct within 4 standard errors.
    mat = Material(name="g", ambient=(0, 0, 0), diffuse=(0.4, 0.4, 0.4), specular=(0.4, 0.4, 0.4), shininess=40.0)
    light = Light(kind="point", position=(2.0, 1.5, 3.0), attenuation=(0.0, 0.0, 0.25))
    scene = sphere_scene([light], mat, px=16)
    seeds = range(6)
    assert _agree(_seed_means(scene, "brdf", selector, seeds, 8),
                  _stock_direct_means(scene, selector, seeds, 16, lobe="conductor"))


def test_coating_step_agrees_with_stock_roughplastic_under_stock_direct(selector):
    # The coating step (gl_attributes around the headline's roughplastic, OpenGL's lights by
    # ladder_direct "gl") on the glossy sphere of the brdf test: with no ambient and no emission
    # it is the physical image of a coated plastic, so Mitsuba's direct with its own
    # roughplastic must agree within 4 standard errors; the Fresnel-weighted coating reflects
    # far less than the conductor lobe of albedo Ks (a coating of index 1.49 reflects 4 % at
    # normal incidence), so the two steps must differ.
    mat = Material(name="g", ambient=(0, 0, 0), diffuse=(0.4, 0.4, 0.4), specular=(0.4, 0.4, 0.4), shininess=40.0)
    light = Light(kind="point", position=(2.0, 1.5, 3.0), attenuation=(0.0, 0.0, 0.25))
    scene = sphere_scene([light], mat, px=16)
    seeds = range(6)
    coating = _seed_means(scene, "coating", selector, seeds, 8)
    assert _agree(coating, _stock_direct_means(scene, selector, seeds, 16))
    assert coating.mean() < 0.9 * _seed_means(scene, "brdf", selector, seeds, 8).mean()
