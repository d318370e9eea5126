"""Per-vertex lighting against Mesa's fixed function, thousands of independent cases per draw.

docs/opengl.md §10: GL_POINTS of size 1 at pixel centres under an orthographic projection give
one lit vertex per pixel, so the lighting equation is compared with no rasterization involved.
Positions are given in eye space (identity modelview, lights set under identity), normals are
random and unnormalised (GL_NORMALIZE), every light parameter is random within OpenGL's limits.

Tolerance 2e-5: Mesa's lighting runs in float32 with polynomial pow/exp2 (rel. error <= 1.2e-5,
docs/opengl.md §7; measured <= 8.5e-6 against float64); our float32 kernels add ~1e-6. Shininess is
kept > 0 (Mesa's shininess-0 departure, §8.1).
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from compare.gl.context import FloatContext
from compare.heuristic.lighting import EyeLight, PointMaterial, light_points, normalize

pytestmark = pytest.mark.gl

N = 64                       # N×N points per draw


def random_config(rng):
    nl = int(rng.integers(1, 4))
    lights = []
    for _ in range(nl):
        kind = rng.choice(["directional", "point", "spot"])
        if kind == "directional":
            pos = np.append(rng.normal(size=3), 0.0)
        else:
            pos = np.append(rng.uniform([-10, -10, -15], [74, 74, 10]), 1.0)
        k = (rng.uniform(0.2, 1.5), rng.uniform(0, 0.05), rng.uniform(0, 1e-3)) if kind != "directional" else (1, 0, 0)
        spot = kind == "spot"
        target = np.array([32.0, 32.0, -10.0]) + rng.normal(scale=10, size=3)
        sd = (target - pos[:3]) if spot else np.array([0.0, 0.0, -1.0])
        lights.append({"pos": pos, "amb": rng.uniform(0, 0.3, 3), "dif": rng.uniform(0, 1.2, 3), "spe": rng.uniform(0, 1, 3),
                           "k": np.array(k), "sd": sd, "se": float(rng.uniform(0, 40)) if spot else 0.0,
                           "cut": float(rng.uniform(10, 90)) if spot else 180.0})
    mat = {"amb": rng.uniform(0, 1, 3), "dif": rng.uniform(0, 1, 3), "spe": rng.uniform(0, 1, 3),
               "emi": rng.uniform(0, 0.2, 3), "shin": float(rng.uniform(0.5, 128))}
    model = {"amb": rng.uniform(0, 0.3, 3), "local": bool(rng.integers(0, 2)), "separate": bool(rng.integers(0, 2))}
    return lights, mat, model


def draw_points(P, n, lights, mat, model):
    with FloatContext(N, N) as ctx:
        GL = ctx.GL
        v4 = lambda c, a=1.0: (ctypes.c_float * 4)(*[float(x) for x in c], a)
        GL.glViewport(0, 0, N, N)
        GL.glClearColor(0, 0, 0, 0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT)
        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadIdentity()
        GL.glOrtho(0, N, 0, N, 0.0, 30.0)
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadIdentity()
        GL.glEnable(GL.GL_NORMALIZE)
        GL.glEnable(GL.GL_LIGHTING)
        GL.glPointSize(1.0)
        GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, v4(model["amb"]))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(model["local"]))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL,
                         GL.GL_SEPARATE_SPECULAR_COLOR if model["separate"] else GL.GL_SINGLE_COLOR)
        for i, L in enumerate(lights):
            li = GL.GL_LIGHT0 + i
            GL.glEnable(li)
            GL.glLightfv(li, GL.GL_POSITION, v4(L["pos"][:3], L["pos"][3]))
            GL.glLightfv(li, GL.GL_AMBIENT, v4(L["amb"]))
            GL.glLightfv(li, GL.GL_DIFFUSE, v4(L["dif"]))
            GL.glLightfv(li, GL.GL_SPECULAR, v4(L["spe"]))
            for pname, v in zip((GL.GL_CONSTANT_ATTENUATION, GL.GL_LINEAR_ATTENUATION,
                                 GL.GL_QUADRATIC_ATTENUATION), L["k"]):
                GL.glLightf(li, pname, float(v))
            GL.glLightfv(li, GL.GL_SPOT_DIRECTION, (ctypes.c_float * 3)(*map(float, L["sd"])))
            GL.glLightf(li, GL.GL_SPOT_EXPONENT, L["se"])
            GL.glLightf(li, GL.GL_SPOT_CUTOFF, L["cut"])
        for pname, key in ((GL.GL_AMBIENT, "amb"), (GL.GL_DIFFUSE, "dif"), (GL.GL_SPECULAR, "spe"),
                           (GL.GL_EMISSION, "emi")):
            GL.glMaterialfv(GL.GL_FRONT_AND_BACK, pname, v4(mat[key]))
        GL.glMaterialf(GL.GL_FRONT_AND_BACK, GL.GL_SHININESS, mat["shin"])
        GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
        GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
        Pf, nf = np.ascontiguousarray(P, np.float32), np.ascontiguousarray(n, np.float32)
        GL.glVertexPointer(3, GL.GL_FLOAT, 0, Pf)
        GL.glNormalPointer(GL.GL_FLOAT, 0, nf)
        GL.glDrawArrays(GL.GL_POINTS, 0, len(Pf))
        return ctx.read()[::-1, :, :3].reshape(-1, 3)      # bottom row first: the order of P


@pytest.mark.parametrize("seed", range(12))
def test_vertex_lighting_matches_mesa(seed):
    rng = np.random.default_rng(1000 + seed)
    lights, mat, model = random_config(rng)
    yy, xx = np.mgrid[0:N, 0:N]
    P = np.stack([xx.ravel() + 0.5, yy.ravel() + 0.5, rng.uniform(-20, -1, N * N)], -1).astype(np.float32)
    n = (rng.normal(size=(N * N, 3)) * rng.uniform(0.2, 3.0, (N * N, 1))).astype(np.float32)
    mesa = draw_points(P, n, lights, mat, model)
    f32 = np.float32
    eye = tuple(EyeLight(position=L["pos"].astype(f32), ambient=L["amb"].astype(f32), diffuse=L["dif"].astype(f32),
                         specular=L["spe"].astype(f32), attenuation=L["k"].astype(f32),
                         spot_direction=normalize(L["sd"][None].astype(f32))[0], spot_exponent=L["se"],
                         cos_cutoff=max(float(np.cos(np.radians(L["cut"]))), 0.0), is_spot=L["cut"] != 180.0)
                for L in lights)
    m = PointMaterial(*(np.tile(mat[k].astype(f32), (N * N, 1)) for k in ("amb", "dif", "spe", "emi")),
                      np.full(N * N, mat["shin"], f32))
    prim, sec = light_points(P, n, m, eye, scene_ambient=model["amb"].astype(f32), local_viewer=model["local"],
                             specular="blinn", separate_specular=model["separate"], clamp=True)
    ours = prim + sec
    err = np.abs(ours - mesa).max(-1)
    assert np.isfinite(mesa).all()
    assert err.max() <= 2e-5, f"max {err.max():.2e} at {int(err.argmax())}"   # observed <= 7.1e-6
    assert np.median(err) < 1e-6                # most points agree to float32 rounding
