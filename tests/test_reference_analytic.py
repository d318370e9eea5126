"""Analytic tests of the Mitsuba reference translation (docs/design.md §9).

Each test renders a tiny scene whose radiance is known in closed form and compares pixels with
it. Tolerances are stated with the measured noise floor or calibration error that sets them.
All images are 24-48 px and a few hundred spp at most (each render well under a second).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare.core.colour import SRGB_TO_XYZ
from compare.scene.model import (
    Camera,
    Fog,
    ImageSpec,
    Light,
    LightModel,
    Material,
    Scene,
    SceneObject,
    SpectrumSpec,
)

pytestmark = pytest.mark.reference

WHITE_XYZ = SRGB_TO_XYZ.sum(axis=1)


@pytest.fixture(scope="module")
def selector():
    from compare.reference import VariantSelector
    return VariantSelector()


def render(scene, selector, **kw):
    # These tests calibrate the headline translation (the ladder's ``global`` step) itself, so
    # they render that step even where a lower step would stand for it.
    from compare.reference import render_plan
    kw.setdefault("cache", False)
    kw.setdefault("progress", False)
    return render_plan(scene, "global", selector=selector, **kw)


NO_FOG = Fog()


def top_down_scene(lights, material, *, size=4.0, height=3.0, px=32, fog=NO_FOG, fov=60.0,
                   near=0.1, ambient=(0.0, 0.0, 0.0)):
    """A plane y = 0 (normal +Y, side ``size``) seen from (0, height, 0) looking down."""
    return Scene(
        name="t", image=ImageSpec(px, px),
        camera=Camera(eye=(0.0, height, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0),
                      fov_y_deg=fov, near=near, far=100.0),
        light_model=LightModel(ambient=ambient), lights=tuple(lights),
        materials=(material,), objects=(SceneObject("plane", material=material.name,
                                                    size=(size, 1.0, size), tessellation=1),),
        fog=fog)


def pixel_rays(scene):
    """World-space unit ray directions (H, W, 3) through pixel centres (gluPerspective)."""
    cam, W, H = scene.camera, scene.image.width, scene.image.height
    eye, tgt, up = (np.asarray(v, float) for v in (cam.eye, cam.target, cam.up))
    f = (tgt - eye) / np.linalg.norm(tgt - eye)
    s = np.cross(f, up); s /= np.linalg.norm(s)
    u = np.cross(s, f)
    t = math.tan(math.radians(cam.fov_y_deg) / 2)
    x = (2 * (np.arange(W) + 0.5) / W - 1) * t * W / H
    y = (1 - 2 * (np.arange(H) + 0.5) / H) * t
    d = x[None, :, None] * s + y[:, None, None] * u + f
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def interior(mask):
    """Pixels whose 3x3 neighbourhood is covered: no silhouette (partial-coverage) pixels."""
    from scipy.ndimage import binary_erosion
    return binary_erosion(mask, iterations=1)


def plane_points(scene):
    """Hit points (H, W, 3) on y = 0 and ray lengths (H, W) from the eye."""
    eye = np.asarray(scene.camera.eye, float)
    d = pixel_rays(scene)
    t = -eye[1] / d[..., 1]
    return eye + t[..., None] * d, t


def test_lambert_plane_directional(selector):
    # Kd·Ld·cosθ: light travelling at 60° from the normal, Kd = 0.5 grey, Ld = 1.
    light = Light(kind="directional", direction=(math.sin(math.radians(60)), -math.cos(math.radians(60)), 0.0),
                  specular=(0, 0, 0))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    r = render(top_down_scene([light], mat), selector, spp=128)
    assert r.integrator == "direct" and r.variant.endswith("spectral")
    inner = r.object_id[4:-4, 4:-4] == 0
    assert inner.all()
    rgb = r.framebuffer[4:-4, 4:-4]
    # Mitsuba's D65 x CIE tables are neutral to 2.1e-4 (docs/mitsuba.md §1) and a flat
    # ldsampler plate at 64 spp/half has per-pixel noise < 1e-3: 2e-3 absolute bounds both.
    np.testing.assert_allclose(rgb, 0.25, atol=2e-3)
    assert abs(float(rgb.mean()) - 0.25) < 5e-4      # the mean averages the noise away


def test_white_light_on_white_surface_is_neutral(selector):
    from compare.metrics import delta_E_CIE2000_XYZ as delta_e00_map
    light = Light(kind="directional", direction=(0.0, -1.0, 0.0), specular=(0, 0, 0))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(1.0, 1.0, 1.0))
    r = render(top_down_scene([light], mat, px=24), selector, spp=128)
    mean = r.xyz[r.object_id == 0].mean(axis=0)
    de = float(delta_e00_map(mean[None, None], WHITE_XYZ[None, None])[0, 0])
    # The acceptance bound: neutral to ΔE00 < 0.05 (Mitsuba's own white is ΔE 0.01 off). The
    # colour of the mean is tested: per pixel, spectral noise at 64 spp/half is ΔE ~0.07.
    assert de < 0.05


def test_point_light_inverse_square(selector):
    # k2-only point light at height h above the plane: L = Kd·Ld·cosθ/(k2·d²), cosθ = h/d.
    h, k2 = 1.5, 0.5
    light = Light(kind="point", position=(0.0, h, 0.0), attenuation=(0.0, 0.0, k2), specular=(0, 0, 0))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0.8, 0.8, 0.8))
    scene = top_down_scene([light], mat, px=32)
    r = render(scene, selector, spp=128)
    p, _ = plane_points(scene)
    d2 = p[..., 0] ** 2 + h ** 2 + p[..., 2] ** 2
    model = 0.8 * (h / np.sqrt(d2)) / (k2 * d2)
    y = r.xyz[..., 1]
    inner = r.object_id == 0
    rel = np.abs(y[inner] / model[inner] - 1)
    # The film averages each pixel's area, the model is the pixel-centre value: the curvature of
    # 1/d³ over a pixel (~0.07 units here) is worth up to ~0.5 %; noise is < 0.2 %.
    assert float(np.percentile(rel, 95)) < 0.006
    assert float(rel.mean()) < 0.003


def test_point_light_k0_k1_matched_at_reference_distance(selector):
    from compare.reference.translate import attenuation_scale
    li = Light(kind="point", position=(0.0, 2.0, 0.0), attenuation=(1.0, 0.5, 0.25))
    scene = top_down_scene([li], Material(name="m"))
    s, note = attenuation_scale(scene, li)
    d = 2.0                                      # light to the centroid of the objects (origin)
    # I/d² must equal π·Ld/(k0 + k1 d + k2 d²) there (π folded in by the caller): an identity.
    assert s / d ** 2 == pytest.approx(1.0 / (1.0 + 0.5 * d + 0.25 * d * d), rel=1e-12)
    assert "d_ref = 2" in note


@pytest.mark.parametrize("exponent, cutoff", [(8.0, 30.0), (0.0, 25.0)])
def test_spot_profile_cos_power_with_hard_cutoff(selector, exponent, cutoff):
    h = 1.5
    light = Light(kind="spot", position=(0.0, h, 0.0), spot_direction=(0.0, -1.0, 0.0),
                  spot_exponent=exponent, spot_cutoff_deg=cutoff, attenuation=(0.0, 0.0, 1.0),
                  specular=(0, 0, 0))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(1.0, 1.0, 1.0))
    scene = top_down_scene([light], mat, px=48, height=2.0)
    r = render(scene, selector, spp=32)
    p, _ = plane_points(scene)
    r2 = p[..., 0] ** 2 + p[..., 2] ** 2
    d2 = r2 + h * h
    cos = h / np.sqrt(d2)
    cc = math.cos(math.radians(cutoff))
    model = np.where(cos >= cc, cos ** exponent, 0.0) * cos / d2
    y = r.xyz[..., 1]
    # Pixels more than ~1 px (0.09 units) from the cutoff circle: the hard edge splits pixels.
    radius = h * math.tan(math.radians(cutoff))
    far = np.abs(np.sqrt(r2) - radius) > 0.12
    inside, outside = far & (cos >= cc), far & (cos < cc)
    # Area average vs pixel-centre value of a smooth cos^e·cos/d² profile: < 1 % here.
    np.testing.assert_allclose(y[inside], model[inside], rtol=0.01)
    assert float(np.abs(y[outside]).max()) == 0.0     # the hard cutoff is exact


def test_furnace_white_sphere_in_uniform_environment(selector):
    # A white Lambertian sphere in a constant environment L reflects exactly L (white furnace).
    mat = Material(name="w", ambient=(1.0, 1.0, 1.0), diffuse=(1.0, 1.0, 1.0))
    scene = Scene(name="f", image=ImageSpec(32, 32), light_model=LightModel(ambient=(0.5, 0.5, 0.5)),
                  materials=(mat,), objects=(SceneObject("sphere", material="w"),))
    r = render(scene, selector, spp=128)
    inner = interior(r.object_id == 0)
    y = r.xyz[..., 1][inner]
    # Environment sampling of a uniform sky is noisy per pixel (cosine vs uniform sampling);
    # the mean over ~200 pixels x 128 spp is within 1 % (measured spread 0.2 %).
    assert float(y.mean()) == pytest.approx(0.5, rel=0.01)
    assert r.left_out.get("ambient.model")
    # The environment is hidden from the camera: the background stays black.
    from scipy.ndimage import binary_dilation
    far = ~binary_dilation(r.object_id >= 0, iterations=2)
    assert float(np.abs(r.xyz[far]).max()) < 1e-6


def test_emitter_seen_directly(selector):
    mat = Material(name="e", ambient=(0, 0, 0), diffuse=(0, 0, 0), emission=(0.6, 0.3, 0.1))
    scene = Scene(name="e", image=ImageSpec(24, 24), light_model=LightModel(ambient=(0, 0, 0)),
                  materials=(mat,), objects=(SceneObject("sphere", material="e"),))
    r = render(scene, selector, spp=32)
    rgb = r.framebuffer[interior(r.object_id == 0)]
    # An RGB radiance is upsampled to a D65-based spectrum and read back through the CIE tables:
    # round trip measured within 1.3e-3 for an area emitter (docs/mitsuba.md §1).
    np.testing.assert_allclose(rgb.mean(axis=0), (0.6, 0.3, 0.1), atol=3e-3)


def test_fog_with_a_black_fog_colour_is_beer_lambert(selector):
    # An emitting plane seen through the closed-form medium with fog colour 0 (no source
    # radiance): L = Ke·exp(-σ·t), t the distance from the eye (not from the near plane where
    # Mitsuba's rays start). Closed form (no free-flight sampling): the mean over the plate is
    # within pixel-area averaging (< 1e-3) plus the D65 round trip (2e-4) of it, every pixel
    # within 5 standard deviations of the wavelength-sampling noise (≈ 2e-3 per pixel at 32 spp).
    sigma = 0.3
    mat = Material(name="e", ambient=(0, 0, 0), diffuse=(0, 0, 0), emission=(0.8, 0.8, 0.8))
    scene = top_down_scene([], mat, px=24, height=3.0, near=0.01,
                           fog=Fog(mode="exp", density=sigma, albedo=0.0, color=(0.0, 0.0, 0.0)))
    r = render(scene, selector, spp=32)
    assert r.integrator == "ladder_path"
    _, t = plane_points(scene)
    model = 0.8 * np.exp(-sigma * t)
    ratio = (r.xyz[..., 1] / model)[interior(r.object_id == 0)]
    assert abs(float(ratio.mean()) - 1.0) < 2e-3
    assert float(np.abs(ratio - 1.0).max()) < 1e-2


def test_named_spectrum_light_has_requested_luminance(selector):
    # A light given as illuminant A with luminance 1 must light a white plate to Y = cosθ = 1,
    # with the chromaticity of illuminant A (CIE 15:2004: x = 0.44757, y = 0.40745).
    import colour
    light = Light(kind="directional", direction=(0.0, -1.0, 0.0), specular=(0, 0, 0),
                  spectrum=SpectrumSpec(kind="named", name="A"), luminance=1.0)
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(1.0, 1.0, 1.0))
    r = render(top_down_scene([light], mat, px=24), selector, spp=128)
    xyz = r.xyz[r.object_id == 0].mean(axis=0)
    # Mitsuba's CIE tables and colour-science's differ by ~1e-4 (normalisation corrected).
    assert xyz[1] == pytest.approx(1.0, abs=2e-3)
    np.testing.assert_allclose(colour.XYZ_to_xy(xyz), (0.44757, 0.40745), atol=1e-3)


def test_monochromatic_light_is_out_of_gamut(selector):
    from compare.scene import spectra
    spec = SpectrumSpec(kind="monochromatic", wavelength_nm=546.1)
    light = Light(kind="directional", direction=(0.0, -1.0, 0.0), specular=(0, 0, 0),
                  spectrum=spec, luminance=1.0, diffuse=spectra.emission_linear_srgb(spec))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(1.0, 1.0, 1.0))
    r = render(top_down_scene([light], mat, px=24), selector, spp=512)
    rgb = r.framebuffer[r.object_id == 0].mean(axis=0)
    # The heuristic's colour of the line (same 5 nm band) must be what the reference shows. A
    # 10 nm band caught by few of the 4 wavelengths per sample is noisy: 2 % of the green value.
    np.testing.assert_allclose(rgb, spectra.emission_linear_srgb(spec), atol=0.03)
    assert rgb[0] < 0 and rgb[2] < 0


def test_background_colour_is_composited(selector):
    mat = Material(name="w", ambient=(0.5, 0.5, 0.5), diffuse=(0.5, 0.5, 0.5))
    scene = Scene(name="b", image=ImageSpec(24, 24), background=(0.2, 0.4, 0.6),
                  light_model=LightModel(ambient=(0.3, 0.3, 0.3)), materials=(mat,),
                  objects=(SceneObject("sphere", material="w", radius=0.5),))
    r = render(scene, selector, spp=8)
    from scipy.ndimage import binary_dilation
    far = ~binary_dilation(r.object_id >= 0, iterations=2)      # pixels wholly outside the sphere
    # film_alpha compositing is exact where alpha = 0: float32 rounding only.
    np.testing.assert_allclose(r.framebuffer[far], np.broadcast_to((0.2, 0.4, 0.6), r.framebuffer[far].shape),
                               atol=1e-5)
