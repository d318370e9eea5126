"""Rasterizer, clipping and transforms: fill rule, snapping, depth order, perspective, near plane.

Expected coverages are the llvmpipe measurements of docs/opengl.md §6 and the GL 2.1
definitions (§2.11, §3.5.1); the clipping cases are checked against Mesa in test_gl_oracle.py
(``near_plane_clipping``) and here against analytic identities.

Tolerances: float64 arithmetic on coordinates of magnitude <= ~30 (1e-12 absolute is a few hundred
ulps of such values, covering the products and divisions involved); 1e-14/1e-15 for unit-scale values.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.heuristic.clip import clip_triangles
from compare.heuristic.raster import barycentrics, perspective_weights, rasterize
from compare.heuristic.transform import look_at, perspective, viewport


def tri_win(*pts, z=0.5):
    return np.array([[[x, y, z] for x, y in pts]], dtype=np.float64)


def test_rectangle_covers_left_and_bottom_edges():
    """[2.5, 5.5]² covers pixels 2..4 in x and y: centres on the left/bottom edges are in (llvmpipe)."""
    a, b, c, d = (2.5, 2.5), (5.5, 2.5), (5.5, 5.5), (2.5, 5.5)
    win = np.concatenate([tri_win(a, b, c), tri_win(a, c, d)])
    cov = rasterize(win, 8, 8) >= 0
    expect = np.zeros((8, 8), bool)
    expect[2:5, 2:5] = True
    np.testing.assert_array_equal(cov, expect)


def test_right_triangle_36_pixels_hypotenuse_out():
    """(0.5,0.5),(8.5,0.5),(0.5,8.5): row 0 and column 0 in, centres on the hypotenuse out: 36 px."""
    cov = rasterize(tri_win((0.5, 0.5), (8.5, 0.5), (0.5, 8.5)), 10, 10) >= 0
    assert cov.sum() == 36 and cov[0, :8].all() and cov[:8, 0].all()
    yy, xx = np.nonzero(cov)
    assert (xx + yy < 8).all()


def test_winding_does_not_change_coverage():
    p = [(0.5, 0.5), (8.5, 0.5), (0.5, 8.5)]
    ccw = rasterize(tri_win(*p), 10, 10) >= 0
    cw = rasterize(tri_win(p[0], p[2], p[1]), 10, 10) >= 0
    np.testing.assert_array_equal(ccw, cw)


@pytest.mark.parametrize("offset, covered", [(1 / 520, True), (1 / 500, False)])
def test_subpixel_snapping_1_256(offset, covered):
    """A left edge at 2.5 + δ still covers centre 2.5 for δ < 1/512 (snapped to 1/256 px)."""
    x = 2.5 + offset
    win = np.concatenate([tri_win((x, 0.2), (6.3, 0.2), (6.3, 6.7)), tri_win((x, 0.2), (6.3, 6.7), (x, 6.7))])
    cov = rasterize(win, 8, 8) >= 0
    assert bool(cov[3, 2]) is covered


def test_shared_edges_cover_each_pixel_once(rng):
    """A triangulated grid with random interior vertices: every centre covered exactly once."""
    n = 6
    g = np.stack(np.meshgrid(np.linspace(0, 24, n + 1), np.linspace(0, 24, n + 1)), -1)
    g[1:-1, 1:-1] += rng.uniform(-1.5, 1.5, g[1:-1, 1:-1].shape)
    tris = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = g[i, j], g[i, j + 1], g[i + 1, j + 1], g[i + 1, j]
            tris += [[a, b, c], [a, c, d]]
    win = np.concatenate([np.array(tris), np.full((len(tris), 3, 1), 0.5)], -1)
    total = np.zeros((24, 24), int)
    for k in range(len(win)):                       # one triangle at a time: count coverage
        total += rasterize(win[k:k + 1], 24, 24) >= 0
    assert (total == 1).all()


def test_depth_less_keeps_nearest_then_first_drawn():
    far = tri_win((0, 0), (8, 0), (0, 8), z=0.7)
    near = tri_win((0, 0), (8, 0), (0, 8), z=0.3)
    assert (rasterize(np.concatenate([far, near]), 4, 4)[:2, :2] == 1).all()
    assert (rasterize(np.concatenate([near, far]), 4, 4)[:2, :2] == 0).all()
    tie = np.concatenate([far, far])
    assert (rasterize(tie, 4, 4)[:2, :2] == 0).all()    # equal depth: GL_LESS keeps the first


def test_far_plane_discards_fragments_beyond_depth_one():
    assert (rasterize(tri_win((0, 0), (8, 0), (0, 8), z=1.0 + 1e-6), 4, 4) < 0).all()


def test_barycentrics_reproduce_the_centre(rng):
    win = tri_win((0.3, 0.7), (9.2, 1.1), (2.4, 8.9))
    tri = rasterize(win, 10, 10)
    py, px = np.nonzero(tri >= 0)
    lam = barycentrics(win, tri[py, px], px, py)
    np.testing.assert_allclose(lam.sum(1), 1, atol=1e-12)
    pos = lam @ win[0, :, :2]
    np.testing.assert_allclose(pos, np.stack([px + 0.5, py + 0.5], 1), atol=1e-12)


def test_perspective_weights_recover_eye_space_midpoint():
    """A segment from z=-1 to z=-3: its screen midpoint maps to the eye point at z = -1.5 (1/z is affine)."""
    lam = np.array([[0.5, 0.5, 0.0]])
    w = np.array([[1.0, 3.0, 2.0]])
    b = perspective_weights(lam, w)
    z = b @ np.array([-1.0, -3.0, -2.0])
    assert z[0] == pytest.approx(-1.5, abs=1e-15)


def test_look_at_and_perspective_map_target_to_centre():
    V = look_at((1.0, 2.0, 5.0), (0.0, 0.5, 0.0), (0.0, 1.0, 0.0))
    t = V @ np.array([0.0, 0.5, 0.0, 1.0])
    np.testing.assert_allclose(t[:2], 0, atol=1e-14)
    assert t[2] == pytest.approx(-np.linalg.norm([1.0, 1.5, 5.0]), abs=1e-14)
    np.testing.assert_allclose(V[:3, :3] @ V[:3, :3].T, np.eye(3), atol=1e-14)
    P = perspective(60.0, 2.0, 0.5, 50.0)
    for z, ndc in ((-0.5, -1.0), (-50.0, 1.0)):
        c = P @ np.array([0.0, 0.0, z, 1.0])
        assert c[2] / c[3] == pytest.approx(ndc, abs=1e-12)
    top = P @ np.array([0.0, np.tan(np.radians(30)) * 4, -4.0, 1.0])
    assert top[1] / top[3] == pytest.approx(1.0, abs=1e-12)
    vp = viewport(64, 32)
    np.testing.assert_allclose(vp @ [-1, -1, -1, 1], [0, 0, 0, 1])
    np.testing.assert_allclose(vp @ [1, 1, 1, 1], [64, 32, 1, 1])


def test_clip_near_plane_keeps_inside_part_and_bary_is_consistent():
    P = perspective(60.0, 1.0, 1.0, 10.0)
    eye = np.array([[-1.0, -1.0, -3.0], [1.0, -1.0, -3.0], [0.0, -1.0, 2.0]])      # last vertex behind the eye
    clip = (np.concatenate([eye, np.ones((3, 1))], 1) @ P.T)[None]
    tc, parent, B = clip_triangles(clip)
    assert len(tc) >= 1 and (parent == 0).all()
    assert (tc[..., 2] + tc[..., 3] >= -1e-12).all()                      # inside the near plane
    np.testing.assert_allclose(np.einsum("tij,jc->tic", B, clip[0]), tc, atol=1e-12)
    np.testing.assert_allclose(B.sum(-1), 1, atol=1e-12)


def test_clip_triangle_behind_camera_is_dropped():
    P = perspective(60.0, 1.0, 0.1, 10.0)
    eye = np.array([[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 2.0]])
    clip = (np.concatenate([eye, np.ones((3, 1))], 1) @ P.T)[None]
    tc, _parent, _B = clip_triangles(clip)
    assert len(tc) == 0


def test_large_triangle_crossing_guard_band_keeps_coverage():
    """A triangle far larger than the screen: the guard band cut leaves the visible part whole."""
    P = perspective(60.0, 1.0, 0.1, 100.0)
    eye = np.array([[-1e4, -1e4, -5.0], [1e4, -1e4, -5.0], [0.0, 1e4, -5.0]])
    clip = (np.concatenate([eye, np.ones((3, 1))], 1) @ P.T)[None]
    tc, _parent, _B = clip_triangles(clip)
    ndc = tc[..., :3] / tc[..., 3:]
    win = ndc * [8, 8, 0.5] + [8, 8, 0.5]
    assert (rasterize(win, 16, 16) >= 0).all()


def test_apply_equals_homogeneous_product(rng):
    from compare.heuristic.transform import apply
    p = rng.normal(size=(50, 3))
    m = rng.normal(size=(4, 4))
    full = np.concatenate([p, np.ones((50, 1))], 1) @ m.T
    np.testing.assert_allclose(apply(m, p, 4), full, atol=1e-12)
    np.testing.assert_allclose(apply(m[:3, :3], p, 3), p @ m[:3, :3].T, atol=1e-12)
