"""Oracle tests: the numpy renderer against Mesa's real OpenGL pipeline (OSMesa llvmpipe).

Each scene is drawn by :func:`compare.heuristic.render_heuristic` and by :func:`compare.gl.render_gl`
(fixed function for flat/Gouraud with Blinn specular, a GLSL 1.20 program otherwise) into float
buffers. Criteria (docs/heuristic.md, "Verification"):

* every covered pixel that is not on a silhouette agrees within 1/255 in float (also leaving out
  the pixels whose centre lies within 1/256 px of a projected edge: their coverage may differ, and
  with flat shading a pixel on an interior edge then takes the neighbouring triangle's colour);
* the 8-bit outputs (round-half-even(float32(v)·255), the UNORM8 rule measured in
  docs/opengl.md §6) agree within one level, and exactly on >= 99.9 % of those pixels;
* coverage and object ids agree on every pixel whose centre is farther than 1/256 px from every
  projected triangle edge.

Silhouette pixels (within one pixel of a change of object id, background included, in either
image) are left out of the colour comparison: there a 1/256 px difference in where an edge falls
(both snap to 1/256 px, but from differently rounded float32 window coordinates) or a 24-bit
depth tie decides which surface is seen, which is not a shading difference.

Mesa departures kept out (docs/opengl.md §8): shininess 0 with attenuated or spot lights
(Mesa computes (n·l)^(n·l)), exponents above 128 (rejected by glMaterial/glLight), linear fog with
end == start, lights exactly at a vertex.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from heuristic_cases import CASES, base_scene

from compare import gl
from compare.heuristic import render_heuristic
from compare.heuristic.render import window_triangles
from compare.scene.meshes import scene_meshes
from compare.scene.model import Fog

pytestmark = pytest.mark.gl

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
    """(H, W) distance in px from each pixel centre to the nearest projected triangle edge (row 0 top).

    Only centres within a segment's bounding box grown by one pixel are evaluated (farther ones are
    > 1 px away, which is all the tests need to know); segments are grouped by box size so each
    group is one array operation.
    """
    flat = np.full(H * W, np.inf)
    seg = np.concatenate([win[:, [0, 1], :2], win[:, [1, 2], :2], win[:, [2, 0], :2]]).astype(np.float64)
    a, b = seg[:, 0], seg[:, 1]
    lo = np.floor(np.minimum(a, b)).astype(np.int64) - 1
    hi = np.ceil(np.maximum(a, b)).astype(np.int64) + 1
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [W - 1, H - 1])
    size = hi - lo + 1
    ok = (size > 0).all(axis=1)
    a, b, lo, size = a[ok], b[ok], lo[ok], size[ok]
    g = 1 << np.ceil(np.log2(np.maximum(size, 1))).astype(np.int64)
    key = g[:, 0] * (1 << 20) + g[:, 1]
    for k in np.unique(key):
        gx, gy = int(k >> 20), int(k & ((1 << 20) - 1))
        idx = np.nonzero(key == k)[0]
        oy, ox = np.divmod(np.arange(gx * gy), gx)
        for s0 in range(0, len(idx), max(1, (1 << 20) // (gx * gy))):
            i = idx[s0:s0 + max(1, (1 << 20) // (gx * gy))]
            valid = (ox[None] < size[i, 0, None]) & (oy[None] < size[i, 1, None])
            px = lo[i, 0, None] + ox[None]
            py = lo[i, 1, None] + oy[None]
            X, Y = px + 0.5, py + 0.5
            d = b[i] - a[i]
            L2 = (d * d).sum(1)[:, None]
            t = np.clip(((X - a[i, 0, None]) * d[:, 0, None] + (Y - a[i, 1, None]) * d[:, 1, None])
                        / np.where(L2 > 0, L2, 1), 0, 1)
            dist = np.hypot(X - a[i, 0, None] - t * d[:, 0, None], Y - a[i, 1, None] - t * d[:, 1, None])
            np.minimum.at(flat, (py * W + px)[valid], dist[valid])
    return flat.reshape(H, W)[::-1]          # window y up -> image row 0 at the top


def to8(fb: np.ndarray) -> np.ndarray:
    return np.rint(np.clip(fb.astype(np.float32), 0, 1) * np.float32(255)).astype(np.int16)


_DRJIT = pytest.param("drjit", marks=pytest.mark.drjit)


@pytest.mark.parametrize("backend", ["numpy", _DRJIT])
@pytest.mark.parametrize("name", list(CASES))
def test_matches_mesa(name, backend):
    scene, kw = CASES[name]
    meshes = scene_meshes(scene)
    h = render_heuristic(scene, meshes=meshes, backend=backend, **kw)
    g = gl.render_gl(scene, meshes=meshes, **{k: v for k, v in kw.items() if k != "dtype"})
    # coverage: decided identically wherever no snapped edge can pass through the centre
    # (1/256 px is the snapping grid, docs/opengl.md §6)
    far = edge_distance(window_triangles(scene, meshes), *h.shape[::-1]) > 1 / 256
    assert np.array_equal((h.object_id >= 0)[far], (g.object_id >= 0)[far])
    assert np.array_equal(h.object_id[far], g.object_id[far])
    # colours: also leave out centres within 1/256 px of an edge, where coverage may differ, so that
    # with flat shading a pixel may belong to either neighbouring triangle (a coverage difference)
    inner = ((h.object_id >= 0) & (g.object_id >= 0) & ~silhouette(h.object_id) & ~silhouette(g.object_id)
             & far)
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


def test_render_cli_gl_matches_heuristic(tmp_path, repo_root):
    """`render --renderer gl` writes the same image (oracle tolerance) as `--renderer heuristic`."""
    from compare.cli import main
    from compare.core.imageio import exr_rgb, read_exr
    scene = str(repo_root / "scenes" / "diffuse_sphere.toml")
    for renderer in ("gl", "heuristic"):
        assert main(["render", scene, "--renderer", renderer, "--out", str(tmp_path)]) == 0
    g, gm = read_exr(tmp_path / "diffuse_sphere-gl-gouraud-linear.exr")
    h, _ = read_exr(tmp_path / "diffuse_sphere-heuristic-gouraud-linear.exr")
    assert gm["renderer"] == "gl"
    inner = ~silhouette(h["object_id"].astype(int)) & (h["object_id"] >= 0)
    assert inner.any()
    assert np.abs(exr_rgb(g) - exr_rgb(h))[inner].max() <= 1 / 255


def test_mesa_departure_shininess_zero_is_documented_not_copied():
    """docs/opengl.md §8: with shininess 0 and an attenuated light Mesa uses (n·l)^(n·l) for the
    specular factor; the specification (and this renderer) uses 1 wherever n·l > 0.

    Ours must equal the limit shininess -> 0+ (1e-12: (n·h)^1e-12 = 1 to 1e-10 for n·h > 1e-9),
    and Mesa must differ from it by more than 1/255 somewhere (else the exclusion would be moot).
    """
    mat = replace(base_scene().materials[0], shininess=0.0)
    scene = base_scene(lights=(CASES["point_attenuated"][0].lights[0],), materials=(mat,) + base_scene().materials[1:])
    meshes = scene_meshes(scene)
    ours = render_heuristic(scene, meshes=meshes)
    limit = render_heuristic(replace(scene, materials=(replace(mat, shininess=1e-12),) + scene.materials[1:]),
                             meshes=meshes)
    mesa = gl.render_gl(scene, meshes=meshes)
    inner = (ours.object_id >= 0) & ~silhouette(ours.object_id) & ~silhouette(mesa.object_id)
    assert np.abs(ours.framebuffer - limit.framebuffer)[inner].max() < 1e-5
    assert np.abs(ours.framebuffer - mesa.framebuffer)[inner].max() > 1 / 255
