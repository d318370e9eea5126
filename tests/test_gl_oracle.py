"""Oracle tests: the numpy renderer against Mesa's real OpenGL pipeline (OSMesa llvmpipe).

Each scene is drawn by :func:`compare.heuristic.render_heuristic` and by :func:`compare.gl.render_gl`
(fixed function for flat/Gouraud with Blinn specular, a GLSL 1.20 program otherwise) into float
buffers. Criteria (issue 2 item 5):

* every covered pixel that is not on a silhouette agrees within 1/255 in float;
* the 8-bit outputs (round-half-even(float32(v)·255), the UNORM8 rule measured in
  research/opengl.md §6) agree within one level, and exactly on >= 99.9 % of those pixels;
* coverage and object ids agree on every pixel whose centre is farther than 1/256 px from every
  projected triangle edge.

Silhouette pixels (within one pixel of a change of object id, background included, in either
image) are left out of the colour comparison: there a 1/256 px difference in where an edge falls
(both snap to 1/256 px, but from differently rounded float32 window coordinates) or a 24-bit
depth tie decides which surface is seen, which is not a shading difference.

Mesa departures kept out (research/opengl.md §8): shininess 0 with attenuated or spot lights
(Mesa computes (n·l)^(n·l)), exponents above 128 (rejected by glMaterial/glLight), linear fog with
end == start, lights exactly at a vertex.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from compare.geometry import scene_meshes
from compare.heuristic import render_heuristic
from compare.heuristic.render import window_triangles
from compare.scene.model import (Camera, Fog, ImageSpec, Light, LightModel, Material, Scene,
                                 SceneObject)

gl = pytest.importorskip("compare.gl")
_ok, _why = gl.gl_available()
pytestmark = [pytest.mark.gl, pytest.mark.skipif(not _ok, reason=f"OSMesa unavailable: {_why}; "
                                                "install Debian libosmesa6")]

SHINY = Material(name="shiny", ambient=(0.3, 0.25, 0.2), diffuse=(0.7, 0.35, 0.2),
                 specular=(0.8, 0.8, 0.8), emission=(0.0, 0.0, 0.0), shininess=24.0)
MATTE = Material(name="matte", ambient=(0.2, 0.3, 0.25), diffuse=(0.25, 0.6, 0.4),
                 specular=(0.0, 0.0, 0.0), shininess=1.0)
SUN = Light(kind="directional", direction=(-0.6, -0.8, -1.0), diffuse=(0.9, 0.85, 0.8),
            specular=(1.0, 1.0, 1.0))
POINT = Light(kind="point", position=(1.5, 1.2, 2.5), ambient=(0.1, 0.05, 0.05), diffuse=(1.0, 0.9, 0.7),
              specular=(0.9, 0.9, 0.9), attenuation=(0.4, 0.15, 0.05))
SPOT = Light(kind="spot", position=(-1.0, 2.5, 2.0), spot_direction=(0.35, -0.75, -0.6),
             spot_exponent=6.0, spot_cutoff_deg=24.0, ambient=(0.05, 0.05, 0.1),
             diffuse=(0.6, 0.7, 1.0), specular=(0.7, 0.7, 0.9), attenuation=(0.6, 0.05, 0.02))


def base_scene(**kw) -> Scene:
    """One sphere under the sun, 160×128 px; keyword arguments replace Scene fields."""
    s = Scene(name="oracle", image=ImageSpec(160, 128),
              camera=Camera(eye=(0.3, 0.5, 4.0), target=(0.0, 0.0, 0.0), fov_y_deg=38.0),
              light_model=LightModel(ambient=(0.1, 0.1, 0.12)),
              lights=(SUN,), materials=(SHINY, MATTE),
              objects=(SceneObject(shape="sphere", material="shiny", radius=1.0, tessellation=24),))
    return replace(s, **kw)


def two_planes(**kw) -> Scene:
    """A plane facing the camera and one whose back the camera sees (for two-sided lighting)."""
    objs = (SceneObject(shape="plane", material="shiny", center=(-0.8, 0.0, 0.0), size=(1.4, 1, 1.4),
                        rotation_deg=(70.0, 20.0, 0.0), tessellation=3),
            SceneObject(shape="plane", material="matte", center=(0.9, 0.0, -0.3), size=(1.4, 1, 1.4),
                        rotation_deg=(-110.0, -25.0, 0.0), tessellation=3))
    return base_scene(objects=objs, **kw)


def combined() -> Scene:
    """Three lights of different kinds, fog, two-sided lighting, three shapes."""
    objs = (SceneObject(shape="sphere", material="shiny", center=(-0.6, 0.1, 0.0), radius=0.8, tessellation=20),
            SceneObject(shape="box", material="matte", center=(1.0, -0.2, -0.6), size=(0.9, 0.9, 0.9),
                        rotation_deg=(20.0, 35.0, 0.0), tessellation=2),
            SceneObject(shape="plane", material="shiny", center=(0.3, -1.1, -0.5), size=(4.0, 1, 3.0),
                        rotation_deg=(-8.0, 0.0, 0.0), tessellation=4, color=(0.5, 0.6, 0.7)))
    return base_scene(image=ImageSpec(192, 144), objects=objs, lights=(SUN, POINT, SPOT),
                      light_model=LightModel(ambient=(0.08, 0.08, 0.1), two_sided=True, local_viewer=True),
                      fog=Fog(mode="exp", color=(0.5, 0.55, 0.65), density=0.12))


def near_clip() -> Scene:
    """A floor that crosses the near plane and extends behind the camera, and a box behind it."""
    objs = (SceneObject(shape="plane", material="shiny", center=(0.0, -0.6, 0.0), size=(12.0, 1, 12.0),
                        tessellation=3),
            SceneObject(shape="box", material="matte", center=(0.0, 0.0, 6.0), size=(1.0, 1.0, 1.0)),
            SceneObject(shape="sphere", material="matte", center=(0.4, -0.1, -1.5), radius=0.5, tessellation=16))
    return base_scene(objects=objs, lights=(POINT,),
                      camera=Camera(eye=(0.0, -0.35, 2.0), target=(0.0, -0.5, -3.0), near=0.5, far=30.0))


# name -> (scene, render keyword arguments): one feature at a time, then several together.
CASES = {
    "directional_diffuse": (base_scene(materials=(MATTE, SHINY),
                                       objects=(SceneObject(shape="sphere", material="matte", tessellation=24),)), {}),
    "point_attenuated": (base_scene(lights=(POINT,)), {}),
    "point_unattenuated": (base_scene(lights=(replace(POINT, attenuation=(1.0, 0.0, 0.0)),)), {}),
    "spot": (base_scene(lights=(SPOT,)), {}),
    "spot_wide_exponent0": (base_scene(lights=(replace(SPOT, spot_cutoff_deg=90.0, spot_exponent=0.0),)), {}),
    "spot_cutoff_180_is_point": (base_scene(lights=(replace(SPOT, spot_cutoff_deg=180.0),)), {}),
    "global_ambient_emission": (base_scene(lights=(), light_model=LightModel(ambient=(0.4, 0.3, 0.2)),
                                           materials=(replace(SHINY, emission=(0.1, 0.0, 0.2)), MATTE)), {}),
    "blinn_shininess_128": (base_scene(materials=(replace(SHINY, shininess=128.0), MATTE)), {}),
    "local_viewer": (base_scene(lights=(SUN, POINT), light_model=LightModel(local_viewer=True)), {}),
    "separate_specular": (base_scene(lights=(SUN, SPOT), light_model=LightModel(separate_specular=True)), {}),
    "two_sided": (two_planes(lights=(SUN, POINT), light_model=LightModel(two_sided=True)), {}),
    "one_sided_back": (two_planes(lights=(SUN, POINT)), {}),
    "overbright_clamped": (base_scene(lights=(replace(SUN, diffuse=(3.0, 2.0, 1.5)),)), {}),
    "overbright_unclamped": (base_scene(lights=(replace(SUN, diffuse=(3.0, 2.0, 1.5)),)), {"clamp": False}),
    "flat": (base_scene(lights=(SUN, POINT)), {"shading": "flat"}),
    "phong_shading": (base_scene(lights=(SUN, SPOT)), {"shading": "phong"}),
    "phong_specular_rv": (base_scene(lights=(SUN, POINT)), {"specular": "phong"}),
    "fog_linear": (base_scene(fog=Fog(mode="linear", color=(0.6, 0.6, 0.7), start=2.5, end=5.5)), {}),
    "fog_exp": (base_scene(fog=Fog(mode="exp", color=(0.6, 0.6, 0.7), density=0.2)), {}),
    "fog_exp2": (base_scene(fog=Fog(mode="exp2", color=(0.6, 0.6, 0.7), density=0.25)), {}),
    "fog_radial": (base_scene(fog=Fog(mode="exp", color=(0.6, 0.6, 0.7), density=0.2, distance="radial")), {}),
    "legacy_workflow": (base_scene(lights=(SUN, POINT), fog=Fog(mode="exp", color=(0.5, 0.5, 0.6), density=0.1)),
                        {"workflow": "legacy"}),
    "float64": (base_scene(lights=(SUN, SPOT)), {"dtype": "float64"}),
    "near_plane_clipping": (near_clip(), {}),
    "combined_gouraud": (combined(), {}),
    "combined_flat": (combined(), {"shading": "flat"}),
    "combined_phong": (combined(), {"shading": "phong"}),
}


def silhouette(oid: np.ndarray) -> np.ndarray:
    """(H, W) True where any 8-neighbour has a different object id (background = -1)."""
    p = np.pad(oid, 1, mode="edge")
    H, W = oid.shape
    out = np.zeros(oid.shape, dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out |= p[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] != oid
    return out


def edge_distance(win: np.ndarray, W: int, H: int) -> np.ndarray:
    """(H, W) distance in px from each pixel centre to the nearest projected triangle edge (row 0 top)."""
    dist = np.full((H, W), np.inf)
    seg = np.concatenate([win[:, [0, 1], :2], win[:, [1, 2], :2], win[:, [2, 0], :2]]).astype(np.float64)
    for (ax, ay), (bx, by) in seg:
        x0, x1 = int(max(0, np.floor(min(ax, bx)) - 1)), int(min(W - 1, np.ceil(max(ax, bx)) + 1))
        y0, y1 = int(max(0, np.floor(min(ay, by)) - 1)), int(min(H - 1, np.ceil(max(ay, by)) + 1))
        if x0 > x1 or y0 > y1:
            continue
        X, Y = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        dx, dy = bx - ax, by - ay
        L2 = dx * dx + dy * dy
        t = np.clip(((X - ax) * dx + (Y - ay) * dy) / L2, 0, 1) if L2 > 0 else np.zeros_like(X)
        d = np.hypot(X - ax - t * dx, Y - ay - t * dy)
        sub = dist[y0:y1 + 1, x0:x1 + 1]
        np.minimum(sub, d, out=sub)
    return dist[::-1]          # window y up -> image row 0 at the top


def to8(fb: np.ndarray) -> np.ndarray:
    return np.rint(np.clip(fb.astype(np.float32), 0, 1) * np.float32(255)).astype(np.int16)


@pytest.mark.parametrize("name", list(CASES))
def test_matches_mesa(name):
    scene, kw = CASES[name]
    meshes = scene_meshes(scene)
    h = render_heuristic(scene, meshes=meshes, **kw)
    g = gl.render_gl(scene, meshes=meshes, **{k: v for k, v in kw.items() if k != "dtype"})
    # coverage: decided identically wherever no snapped edge can pass through the centre
    # (1/256 px is the snapping grid, research/opengl.md §6)
    far = edge_distance(window_triangles(scene, meshes), *h.shape[::-1]) > 1 / 256
    assert np.array_equal((h.object_id >= 0)[far], (g.object_id >= 0)[far])
    assert np.array_equal(h.object_id[far], g.object_id[far])
    inner = (h.object_id >= 0) & (g.object_id >= 0) & ~silhouette(h.object_id) & ~silhouette(g.object_id)
    assert inner.sum() > 0.15 * inner.size, "the scene must cover enough pixels to test something"
    d = np.abs(h.framebuffer - g.framebuffer).max(axis=-1)[inner]
    assert np.isfinite(d).all()
    assert d.max() <= 1 / 255, f"max |heuristic - Mesa| = {d.max():.3g} > 1/255"
    d8 = np.abs(to8(h.framebuffer) - to8(g.framebuffer)).max(axis=-1)[inner]
    assert d8.max() <= 1
    assert (d8 == 0).mean() >= 0.999, f"{int((d8 != 0).sum())} of {d8.size} pixels differ by one level"


def test_background_is_clear_colour_without_fog():
    """glClear is not fogged (GL 2.1 §3.10): uncovered pixels hold scene.background exactly."""
    scene = base_scene(background=(0.2, 0.3, 0.4), fog=Fog(mode="exp", color=(1.0, 0.0, 0.0), density=0.5))
    meshes = scene_meshes(scene)
    h = render_heuristic(scene, meshes=meshes)
    g = gl.render_gl(scene, meshes=meshes)
    bg = (h.object_id < 0) & (g.object_id < 0)
    assert bg.any()
    np.testing.assert_array_equal(h.framebuffer[bg], g.framebuffer[bg])
    np.testing.assert_array_equal(h.framebuffer[bg], np.float32([0.2, 0.3, 0.4])[None].repeat(bg.sum(), 0))
