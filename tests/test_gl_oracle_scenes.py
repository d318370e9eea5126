"""Every scene of the project's scene suite (scenes/*.toml) agrees with Mesa, with the criteria of
tests/test_gl_oracle.py (inner pixels within 1/255, 8-bit exact on >= 99.9 %, coverage identical
away from edges). These scenes exercise what the feature scenes do not: mesh files, colour
material, spectra turned into RGB, several objects and lights as users write them.

Every scene of the suite must be drawable by the GL backend (at most GL_MAX_LIGHTS lights,
checked below): an error from the GL backend is a failure, never a skip.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_gl_oracle import edge_distance, silhouette, to8

from compare import gl
from compare.heuristic import render_heuristic
from compare.heuristic.render import window_triangles
from compare.scene.load import load_scene
from compare.scene.meshes import scene_meshes

pytestmark = pytest.mark.gl

SCENES = sorted((Path(__file__).resolve().parents[1] / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_scene_matches_mesa(path):
    scene = load_scene(path)
    # the suite stays within what OpenGL 2.1 can draw, so Mesa can check every scene
    assert len(scene.lights) <= gl.MAX_LIGHTS, f"{path.name}: more lights than GL_MAX_LIGHTS"
    meshes = scene_meshes(scene)
    far = None
    for shading in ("flat", "gouraud", "phong"):
        g = gl.render_gl(scene, meshes=meshes, shading=shading)
        h = render_heuristic(scene, meshes=meshes, shading=shading)
        if far is None:          # the same geometry for every shading
            far = edge_distance(window_triangles(scene, meshes), *h.shape[::-1]) > 1 / 256
        np.testing.assert_array_equal(h.object_id[far], g.object_id[far])
        inner = (h.object_id >= 0) & (g.object_id >= 0) & ~silhouette(h.object_id) & ~silhouette(g.object_id) & far
        assert inner.any(), "no interior pixel to compare"
        d = np.abs(h.framebuffer - g.framebuffer).max(axis=-1)[inner]
        assert d.max() <= 1 / 255, f"{shading}: max |heuristic - Mesa| = {d.max():.3g}"
        d8 = np.abs(to8(h.framebuffer) - to8(g.framebuffer)).max(axis=-1)[inner]
        assert d8.max() <= 1 and (d8 == 0).mean() >= 0.999, shading
