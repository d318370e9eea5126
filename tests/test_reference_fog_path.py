"""``fog_path`` (closed-form homogeneous medium) against independent estimators and closed forms.

* statistical agreement with stock Mitsuba ``volpath`` on a small fog scene (directional and
  point light, the environment, an RGB albedo, a Henyey–Greenstein phase), per channel and per
  image quadrant;
* σt → 0 is stock ``path``; albedo 0 (a pure absorber) is the project's closed-form absorbing
  medium under full transport (``ladder_path`` with a black fog colour);
* single scattering of a point light along one ray equals the numerical quadrature of its
  integral (isotropic and forward-scattering phase, light ahead of and behind the ray);
* extreme σt gives finite images (non-finite values are counted);
* the ``scattering`` step's plan uses it, without the box shape, and records the stock
  integrator the export writes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from _mitsuba_scenes import floor_ball_and_lights
from scipy import integrate

pytestmark = pytest.mark.reference

W, H = 24, 16
LO, HI = np.array([-4.2, -0.1, -6.3]), np.array([4.2, 1.6, 4.3])       # the medium's box


@pytest.fixture(scope="module")
def mi():
    import mitsuba

    from compare.reference import VariantSelector
    from compare.reference.direct_light import register_ladder_direct
    from compare.reference.fog_path import register_fog_path
    mitsuba.set_variant(VariantSelector().choice().variant)
    register_fog_path(mitsuba)
    register_ladder_direct(mitsuba)
    return mitsuba


def _scene(mi, integrator: dict, *, medium: dict | None = None, env: float = 0.0) -> dict:
    """A floor, a blue ball, a directional and a point light; ``medium`` fills the box."""
    T = mi.ScalarTransform4f
    d = {
        "type": "scene", "integrator": integrator,
        "sensor": {"type": "perspective", "fov": 45.0, "fov_axis": "y", "near_clip": 1e-3,
                   "far_clip": 100.0,
                   "to_world": T().look_at(origin=[0, 1, 4], target=[0, 0.4, -3], up=[0, 1, 0]),
                   "sampler": {"type": "independent"},
                   "film": {"type": "hdrfilm", "width": W, "height": H, "pixel_format": "xyza",
                            "component_format": "float32", "rfilter": {"type": "box"}}},
        **floor_ball_and_lights(mi),
    }
    if env:
        d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": [env, env, 1.2 * env]}}
    if medium is not None:
        d["fog"] = medium
        d["sensor"]["medium"] = {"type": "ref", "id": "fog"}
        d["bounds"] = {"type": "cube", "to_world": T().translate(((LO + HI) / 2).tolist()).scale(((HI - LO) / 2).tolist()),
                       "bsdf": {"type": "null"}, "interior": {"type": "ref", "id": "fog"}}
    return d


def _fog_path(sigma_t: float, albedo, g: float = 0.0, max_depth: int = 8, equiangular=(),
              split_depth: int = 1, wavelength_sets: int = 1) -> dict:
    d = {"type": "fog_path", "max_depth": max_depth, "sigma_t": sigma_t, "albedo": albedo,
         "phase_g": g, "box_min": LO.tolist(), "box_max": HI.tolist(), "hide_environment": True,
         "split_depth": split_depth, "wavelength_sets": wavelength_sets}
    if equiangular:
        d["equiangular_points"] = " ".join(repr(float(c)) for p in equiangular for c in p)
    return d


def _renders(mi, d: dict, spp: int, seeds) -> np.ndarray:
    """(n_seeds, H, W, 3) XYZ of independent renders."""
    scene = mi.load_dict(d)
    return np.array([np.array(mi.render(scene, spp=spp, seed=s))[..., :3] for s in seeds], dtype=np.float64)


def _regions(img: np.ndarray) -> np.ndarray:
    """(n, 4, 3): each render's mean per image quadrant and channel."""
    n = img.shape[0]
    q = img.reshape(n, 2, H // 2, 2, W // 2, 3).mean(axis=(2, 4))
    return q.reshape(n, 4, 3)


def _z(a: np.ndarray, b: np.ndarray, atol: float = 0.0) -> np.ndarray:
    """|z|-scores of the difference of the per-region means of two sets of independent renders,
    beyond an allowed absolute difference ``atol`` (inf where the difference exceeds it and
    neither estimator has variance)."""
    ra, rb = _regions(a), _regions(b)
    se = np.sqrt(ra.var(axis=0, ddof=1) / len(ra) + rb.var(axis=0, ddof=1) / len(rb))
    excess = np.maximum(np.abs(ra.mean(axis=0) - rb.mean(axis=0)) - atol, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(excess > 0, excess / se, 0.0)


# 12 region-channel z-scores from 10 renders each (a t-distribution with about 18 degrees of
# freedom): |z| <= 4.5 fails an unbiased pair with probability about 3e-3 over all 12 (t_18 tail
# 2.8e-4 each); a bias of a few per cent of a region's mean shows as |z| of tens here.
Z_MAX = 4.5


ALBEDO = {"type": "rgb", "value": [0.9, 0.8, 0.6]}


@pytest.fixture(scope="module")
def stock_volpath(mi):
    """Ten independent 64-spp renders of the fog scene by stock ``volpath``."""
    medium = {"type": "homogeneous", "sigma_t": 0.3, "albedo": ALBEDO, "phase": {"type": "hg", "g": 0.5}}
    stock_integ = {"type": "volpath", "max_depth": 8, "hide_emitters": True}
    return _renders(mi, _scene(mi, stock_integ, medium=medium, env=0.3), 64, range(10))


@pytest.mark.parametrize("equiangular, split_depth, sets",
                         [((), 1, 1), (((2.5, 1.5, 1.0),), 1, 1), ((), 0, 1), ((), 2, 1), ((), 1, 2)],
                         ids=["exponential", "equiangular", "one-sample-choice", "two-splits",
                              "two-wavelength-sets"])
def test_agrees_with_stock_volpath(mi, stock_volpath, equiangular, split_depth, sets):
    ours = _renders(mi, _scene(mi, _fog_path(0.3, ALBEDO, 0.5, equiangular=equiangular, split_depth=split_depth,
                                             wavelength_sets=sets), env=0.3), 16, range(100, 110))
    z = _z(ours, stock_volpath)
    assert z.max() <= Z_MAX, z
    # and the medium shows: without its in-scattering the image is far darker
    assert _regions(ours).mean() > 1.2 * _regions(_renders(mi, _scene(mi, _fog_path(0.3, 0.0), env=0.3),
                                                            4, range(2))).mean()


def test_vanishing_medium_is_stock_path(mi):
    ours = _renders(mi, _scene(mi, _fog_path(1e-7, 0.8), env=0.3), 16, range(10))
    stock = _renders(mi, _scene(mi, {"type": "path", "max_depth": 8, "hide_emitters": True}, env=0.3),
                     16, range(100, 110))
    # the medium's own light at σt = 1e-7 is below σt·ℓ·L ≈ 1e-7·11·1 (ℓ the box's diagonal,
    # L ≲ 1 the brightest radiance here): 1e-5 allows it with room and hides no visible bias
    assert _z(ours, stock, atol=1e-5).max() <= Z_MAX


def test_pure_absorber_is_the_closed_form_absorbing_medium(mi):
    # ladder_path with no fog colour: every segment attenuated by exp(−σt·ℓ), nothing scattered
    # (its camera segment starts at the eye; the near plane is 1e-3 away: a factor 1 − 4e-4).
    closed = {"type": "ladder_path", "max_depth": 8, "sigma_t": 0.4, "box_min": LO.tolist(),
              "box_max": HI.tolist(), "eye": [0.0, 1.0, 4.0], "view_axis": [0.0, -0.0854, -0.9963]}
    ours = _renders(mi, _scene(mi, _fog_path(0.4, 0.0)), 16, range(10))
    ref = _renders(mi, _scene(mi, closed), 16, range(100, 110))
    assert _z(ours, ref).max() <= Z_MAX


def _single_scattering_quadrature(o, d, light, sigma_t, albedo, g, t_max) -> float:
    """∫₀^t_max e^(−σt·t) σs p(θ) I e^(−σt·r)/r² dt, I = 1: one scattering of a point light."""
    o, d, light = (np.asarray(v, dtype=np.float64) for v in (o, d, light))

    def f(t):
        x = o + t * d
        v = light - x
        r = np.linalg.norm(v)
        cos = float(d @ v) / r
        p = (1 - g * g) / (4 * math.pi * (1 + g * g - 2 * g * cos) ** 1.5)
        return math.exp(-sigma_t * (t + r)) * albedo * sigma_t * p / (r * r)
    c = float((light - o) @ d)          # the peak: the ray's closest point to the light
    pts = [min(max(c, 0.0), t_max)]
    return integrate.quad(f, 0.0, t_max, points=pts, limit=400, epsabs=0, epsrel=1e-9)[0]


def _single_scattering_lanes(mi, light, g: float, equiangular: bool, n: int = 1 << 17, seed: int = 7):
    """``fog_path``'s single scattering of a unit point light along one ray (from the origin
    toward −z) in n independent lanes, and the quadrature of its integral."""
    import drjit as dr
    sigma_t, albedo = 0.5, 0.7
    half = 20.0
    integ = {"type": "fog_path", "max_depth": 2, "sigma_t": sigma_t, "albedo": albedo, "phase_g": g,
             "box_min": [-half] * 3, "box_max": [half] * 3}
    if equiangular:
        integ["equiangular_points"] = " ".join(repr(float(c)) for c in light)
    scene = mi.load_dict({"type": "scene", "integrator": integ,
                          "lamp": {"type": "point", "position": list(light),
                                   "intensity": {"type": "uniform", "value": 1.0}}})
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n)
    o, d = np.zeros(3), np.array([0.0, 0.0, -1.0])
    ray = mi.Ray3f(dr.full(mi.Point3f, 0.0, n), mi.Vector3f(*(float(c) for c in d)))
    ray.wavelengths = type(ray.wavelengths)(550.0)     # inside the uniform spectrum's range
    L, _, _ = scene.integrator().sample(scene, sampler, ray)
    y = np.array(L[0], dtype=np.float64)
    return y, _single_scattering_quadrature(o, d, light, sigma_t, albedo, g, half)


@pytest.mark.parametrize("g,light,equiangular", [(0.0, (1.0, 0.5, -3.0), False), (0.6, (1.0, 0.5, -3.0), False),
                                                 (0.6, (1.0, 0.5, 3.0), False), (0.6, (1.0, 0.5, -3.0), True),
                                                 (0.0, (0.1, 0.0, -3.0), False), (0.0, (0.1, 0.0, -3.0), True)])
def test_single_scattering_of_a_point_light_is_the_quadrature(mi, g, light, equiangular):
    n = 1 << 17
    y, expected = _single_scattering_lanes(mi, light, g, equiangular, n)
    se = y.std(ddof=1) / math.sqrt(n)
    # 4.5 standard errors (2^17 lanes: the sample mean is Gaussian to well within that)
    assert abs(y.mean() - expected) <= 4.5 * se, (y.mean(), expected, se)
    assert se < 0.02 * expected          # the test has the power to see a 10 % error


def test_equiangular_sampling_bounds_the_weights_of_a_ray_passing_by_a_point_light(mi):
    # the ray passes 0.02 from the lamp: the in-scattered light peaks as 1/(D² + s²) over a
    # length ~D, which the exponential density (nearly flat there) samples with relative
    # variance ~1/D; the plans' equiangular share (a tenth of the distances) caps each sample
    # at a few times the mean. Measured (three seeds): standard error 2.4 % of the value and the
    # largest lane 146x the mean without it, 0.72 % and 10x with it
    n, light = 1 << 17, (0.02, 0.0, -3.0)
    plain, expected = _single_scattering_lanes(mi, light, 0.0, False, n)
    ours, _ = _single_scattering_lanes(mi, light, 0.0, True, n)
    se_plain, se = (v.std(ddof=1) / math.sqrt(n) for v in (plain, ours))
    assert abs(ours.mean() - expected) <= 4.5 * se, (ours.mean(), expected, se)
    assert se <= 0.5 * se_plain                       # measured 0.30
    assert ours.max() <= 20 * ours.mean() < plain.max() / 5


@pytest.mark.parametrize("sigma_t", [1e-9, 1e3, 1e30])
def test_extreme_extinction_stays_finite(mi, sigma_t):
    img = _renders(mi, _scene(mi, _fog_path(sigma_t, 0.8), env=0.3), 4, [0])
    assert int((~np.isfinite(img)).sum()) == 0
    if sigma_t >= 1e3:
        # the camera ray ends after ~1/σt: no light reaches the eye (the box's far side is far)
        assert float(img.max()) < 1e-3


def test_scattering_step_plan_uses_fog_path_and_exports_volpath():
    from compare.reference.steps import plan_scattering_stock, plan_step
    from compare.scene.load import load_scene
    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "fog_exp.toml")
    plan = plan_step(scene, "scattering")
    assert plan.integrator == "fog_path"
    assert "fog_boundary" not in plan.scene_dict and "medium" not in plan.scene_dict["sensor"]
    integ = plan.scene_dict["integrator"]
    stock = plan_scattering_stock(scene)
    assert stock.integrator == "volpath" and "fog_boundary" in stock.scene_dict
    assert integ["sigma_t"] == stock.scene_dict["fog"]["sigma_t"]
    assert integ["albedo"] == stock.scene_dict["fog"]["albedo"]
    assert "fog_path" in plan.settings["integrator_reason"]
    assert plan.settings["exported_as"] == "volpath" and "scattering.export" in plan.left_out
    # colour noise from the wavelengths is most of a split fog path's noise: the plan evaluates
    # every path at more than one set of four wavelengths
    assert integ["wavelength_sets"] > 1


def test_the_scattering_plan_samples_distances_toward_every_positional_light(tmp_path):
    from compare.reference.steps import plan_step
    from compare.scene.load import load_scene
    fog_exp = Path(__file__).resolve().parents[1] / "scenes" / "fog_exp.toml"
    text = fog_exp.read_text()
    lights = ('[[lights]]\nkind = "point"\nposition = [0.3, 1.1, -2]\ndiffuse = [1, 0.9, 0.8]\n\n'
              '[[lights]]\nkind = "spot"\nposition = [-0.5, 1.4, -4]\nspot_direction = [0, -1, -0.3]\n'
              'spot_cutoff_deg = 30\ndiffuse = [1, 1, 1]\n\n[[materials]]')
    path = tmp_path / "fog_lamps.toml"
    path.write_text(text.replace("[[materials]]", lights, 1))
    integ = plan_step(load_scene(path), "scattering").scene_dict["integrator"]
    points = [float(c) for c in integ["equiangular_points"].split()]
    assert points == [0.3, 1.1, -2.0, -0.5, 1.4, -4.0]
    # the suite's fog scenes have a directional light only: nothing to draw toward
    plain = plan_step(load_scene(fog_exp), "scattering")
    assert "equiangular_points" not in plain.scene_dict["integrator"]


def test_a_scene_that_forces_volpath_keeps_it_in_the_scattering_step():
    import dataclasses as dc

    from compare.reference.steps import plan_step
    from compare.scene.load import load_scene
    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "fog_exp.toml")
    forced = dc.replace(scene, reference=dc.replace(scene.reference, integrator="volpath"))
    plan = plan_step(forced, "scattering")
    assert plan.integrator == "volpath" and "fog_boundary" in plan.scene_dict
    assert "scene file" in plan.settings["integrator_reason"]


def test_a_scalar_variant_renders_the_scattering_step_with_stock_volpath():
    # fog_path is a JIT plugin; the scalar fallback keeps the step, with volpath
    import dataclasses as dc

    from compare.reference import VariantSelector, render_plan
    from compare.scene.load import load_scene
    from compare.scene.model import ImageSpec
    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "fog_exp.toml")
    scene = dc.replace(scene, image=ImageSpec(6, 4))
    import mitsuba
    try:
        r = render_plan(scene, "scattering", spp=2, cache=False, selector=VariantSelector(prefer="scalar_spectral"))
    finally:
        mitsuba.set_variant(VariantSelector().choice().variant)     # as the other tests expect
    assert r.integrator == "volpath" and "scalar" in r.settings["integrator_reason"]
    assert int(r.extras["nonfinite"]) == 0
