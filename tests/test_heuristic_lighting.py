"""The lighting kernels against analytic values of the OpenGL 2.1 equation (§2.14.1).

Tolerances: the kernels run in float64 here and are compared with closed forms of values <= 1, so
1e-15..1e-13 (a few float64 ulps after a dozen operations, pow included) is all the rounding there is.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.heuristic.lighting import (
    EyeLight,
    PointMaterial,
    attenuation,
    light_points,
    normalize,
    specular_blinn,
    specular_phong,
    spot_factor,
)


def mat(n, a=(0.2, 0.2, 0.2), d=(0.8, 0.8, 0.8), s=(0.0, 0.0, 0.0), e=(0.0, 0.0, 0.0), q=0.0, dt=np.float64):
    f = lambda c: np.tile(np.asarray(c, dtype=dt), (n, 1))
    return PointMaterial(f(a), f(d), f(s), f(e), np.full(n, q, dtype=dt))


def light(pos, a=(0, 0, 0), d=(1, 1, 1), s=(1, 1, 1), k=(1, 0, 0), sd=(0, 0, -1), se=0.0, cut=180.0, dt=np.float64):
    c = max(np.cos(np.radians(cut)), 0.0) if cut != 180 else -1.0
    return EyeLight(np.asarray(pos, dtype=dt), np.asarray(a, dtype=dt), np.asarray(d, dtype=dt),
                    np.asarray(s, dtype=dt), np.asarray(k, dtype=dt), normalize(np.asarray(sd, dtype=dt)[None])[0],
                    float(se), float(c), cut != 180)


def run(P, n, m, lights, **kw):
    kw.setdefault("scene_ambient", np.zeros(3))
    kw.setdefault("local_viewer", False)
    return light_points(np.asarray(P, float), np.asarray(n, float), m, tuple(lights), **kw)


def test_lambert_directional_is_kd_ld_cos(rng):
    """Directional light, no ambient: colour = Kd·Ld·max(cos θ, 0) exactly (Lambert)."""
    N = 200
    n = normalize(rng.normal(size=(N, 3)))
    P = rng.uniform(-3, 3, size=(N, 3)) - [0, 0, 6]
    L = normalize(np.array([[0.3, 0.5, 0.8]]))[0]
    prim, _ = run(P, n * rng.uniform(0.1, 5, (N, 1)), mat(N, a=(0, 0, 0), d=(0.5, 0.4, 0.3)),
                  [light(np.append(L * 7.0, 0.0), d=(0.9, 0.8, 1.0))])
    expect = np.maximum(n @ L, 0)[:, None] * np.array([0.45, 0.32, 0.3])
    np.testing.assert_allclose(prim, expect, rtol=0, atol=1e-14)   # float64 rounding only


def test_attenuation_scales_ambient_and_diffuse():
    """att = 1/(k0 + k1 d + k2 d²) multiplies the per-light ambient too (GL 2.1 eq. 2.5)."""
    P = np.array([[0.0, 0.0, -3.0]])
    n = np.array([[0.0, 0.0, 1.0]])
    k = (0.5, 0.25, 0.125)
    prim, _ = run(P, n, mat(1, a=(0.5, 0.5, 0.5), d=(0.5, 0.5, 0.5)),
                  [light((0, 0, 1, 1), a=(0.2, 0.2, 0.2), d=(1, 1, 1), k=k)])
    d = 4.0
    att = 1 / (k[0] + k[1] * d + k[2] * d * d)
    np.testing.assert_allclose(prim[0], att * (0.5 * 0.2 + 1.0 * 0.5), atol=1e-15)
    assert attenuation(np.array([4.0]), np.array(k))[0] == pytest.approx(att, abs=0)


def test_directional_light_ignores_attenuation():
    P, n = np.array([[0.0, 0.0, -3.0]]), np.array([[0.0, 0.0, 1.0]])
    a, _ = run(P, n, mat(1), [light((0, 0, 1, 0), k=(4, 3, 2))])
    b, _ = run(P, n, mat(1), [light((0, 0, 1, 0))])
    np.testing.assert_array_equal(a, b)


def test_spot_cutoff_is_strict_and_exponent_is_pow():
    """spot = s^e for s > cos(cutoff), 0 at and beyond the cutoff (Mesa's SLT, docs/opengl.md §1)."""
    c = np.cos(np.radians(30.0))
    s = np.array([1.0, 0.95, np.nextafter(c, 2), c, 0.5, -0.2])
    got = spot_factor(s, c, 3.0)
    np.testing.assert_allclose(got, [1.0, 0.95 ** 3, np.nextafter(c, 2) ** 3, 0.0, 0.0, 0.0], atol=1e-15)


def test_global_ambient_and_emission_without_lights():
    prim, sec = run(np.zeros((1, 3)) - [0, 0, 2], [[0, 0, 1]], mat(1, a=(0.5, 0.25, 1.0), e=(0.1, 0.0, 0.2)), [],
                    scene_ambient=np.array([0.4, 0.4, 0.2]))
    np.testing.assert_allclose(prim[0], [0.1 + 0.2, 0.1, 0.2 + 0.2], atol=1e-15)
    assert not sec.any()


def test_blinn_half_vector_and_gate():
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    v = np.array([0.0, 0.0, 1.0])
    l = normalize(np.array([[0.0, 0.6, 0.8], [0.0, 0.6, -0.8]]))     # second: below the horizon
    h = normalize(l[:1] + v)
    got = specular_blinn(n, l, v, np.array([10.0, 10.0]))
    np.testing.assert_allclose(got, [h[0, 2] ** 10, 0.0], atol=1e-15)


def test_phong_rv_equals_cos_2theta_when_light_at_viewer():
    """l = v at angle θ from n: r·v = cos 2θ (reflection identity), n·h = cos θ."""
    th = np.radians(np.array([5.0, 20.0, 40.0]))
    l = np.stack([np.sin(th), 0 * th, np.cos(th)], 1)
    n = np.tile([0.0, 0.0, 1.0], (3, 1))
    got = specular_phong(n, l, l, np.ones(3))
    np.testing.assert_allclose(got, np.cos(2 * th), atol=1e-15)
    np.testing.assert_allclose(specular_blinn(n, l, l, np.ones(3)), np.cos(th), atol=1e-15)


def test_shininess_zero_is_one_when_lit():
    """0^0 = 1: with shininess 0 the specular factor is 1 whenever n·l > 0 (the specification)."""
    n = np.array([[0.0, 0.0, 1.0]])
    l = normalize(np.array([[1.0, 0.0, 0.01]]))
    v = normalize(np.array([-1.0, 0.0, 0.01]))      # n·h = 0 exactly
    assert specular_blinn(n, l, v, np.array([0.0]))[0] == 1.0


def test_zero_half_vector_gives_no_specular():
    n = normalize(np.array([[0.3, 0.0, 1.0]]))
    l = np.array([[0.0, 0.0, -1.0]])
    v = np.array([0.0, 0.0, 1.0])                    # l = -v
    got = specular_blinn(n, l, v, np.array([5.0]))
    assert got[0] == 0.0 and np.isfinite(got).all()


def test_zero_normal_gives_ambient_and_emission_only():
    prim, _ = run([[0, 0, -2]], [[0, 0, 0]], mat(1, a=(0.5, 0.5, 0.5), s=(1, 1, 1), e=(0.1, 0.1, 0.1), q=8),
                  [light((0, 0, 1, 0), a=(0.2, 0.2, 0.2))], scene_ambient=np.array([0.2, 0.2, 0.2]))
    np.testing.assert_allclose(prim[0], 0.1 + 0.5 * 0.2 + 0.5 * 0.2, atol=1e-15)


def test_light_at_the_point_is_finite_and_clamps():
    """d = 0, k0 = 0: att = +inf; a black term stays 0, an ambient term saturates to 1 when clamped."""
    P, n = np.array([[0.0, 0.0, -2.0]]), np.array([[0.0, 0.0, 1.0]])
    L0 = light((0, 0, -2, 1), a=(0, 0, 0), k=(0, 0, 1))
    prim, _ = run(P, n, mat(1, a=(0.3, 0.3, 0.3)), [L0])
    assert np.isfinite(prim).all() and (prim == 0).all()
    L1 = light((0, 0, -2, 1), a=(0.5, 0, 0), k=(0, 0, 1))
    prim, _ = run(P, n, mat(1, a=(0.3, 0.3, 0.3)), [L1])
    np.testing.assert_array_equal(prim[0], [1.0, 0.0, 0.0])
    prim, _ = run(P, n, mat(1, a=(0.3, 0.3, 0.3)), [L1], clamp=False)
    assert prim[0, 0] == np.inf and prim[0, 1] == 0.0   # counted by the renderer, never replaced


def test_separate_specular_moves_specular_to_secondary(rng):
    N = 50
    P = rng.uniform(-1, 1, (N, 3)) - [0, 0, 5]
    n = normalize(rng.normal(size=(N, 3)))
    m = mat(N, s=(0.9, 0.8, 0.7), q=12)
    Ls = [light((1, 2, 3, 0), s=(0.5, 0.5, 0.5)), light((0, 1, 0, 1), k=(1, 0.1, 0))]
    single, _ = run(P, n, m, Ls, clamp=False)
    prim, sec = run(P, n, m, Ls, clamp=False, separate_specular=True)
    np.testing.assert_allclose(prim + sec, single, atol=1e-14)
    assert (sec > 0).any()


def test_local_viewer_uses_direction_to_eye():
    """Local viewer: v = normalize(-P); with the light at the eye, h = v = l, so n·h = n·l."""
    P = np.array([[1.0, 0.5, -3.0]])
    n = normalize(np.array([[0.2, 0.1, 1.0]]))
    m = mat(1, a=(0, 0, 0), d=(0, 0, 0), s=(1, 1, 1), q=7)
    prim, _ = run(P, n, m, [light((0, 0, 0, 1), d=(0, 0, 0))], local_viewer=True)
    nl = float(n[0] @ normalize(-P)[0])
    np.testing.assert_allclose(prim[0], nl ** 7, rtol=1e-13)


def test_float32_stays_float32():
    P = np.zeros((4, 3), np.float32) - np.float32([0, 0, 3])
    n = np.tile(np.float32([0, 0, 1]), (4, 1))
    prim, sec = light_points(P, n, mat(4, dt=np.float32), (light((0, 0, 1, 0), dt=np.float32),),
                             scene_ambient=np.float32([0.2] * 3), local_viewer=False)
    assert prim.dtype == np.float32 and sec.dtype == np.float32
