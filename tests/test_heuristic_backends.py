"""The two pixel-stage backends of render_heuristic (numpy reference, Dr.Jit LLVM) agree.

Both evaluate the same kernels (compare.heuristic.lighting/fog on numpy or Dr.Jit arrays) and the
same integer coverage rules, so object ids must match exactly and colours to float rounding:
LLVM may contract a·b + c into one FMA and Dr.Jit evaluates exp/pow with its own polynomials,
each worth a few float32 ulps (observed max 3e-7 on these scenes); 1e-5 leaves a 30× margin and is
still 400× below one 8-bit level.

This holds for well-conditioned scenes. Where the input makes a decision depend on the last bit
(e.g. the stability study's point light lying in the lit surface: the sign of n·l is rounding noise
and an attenuation of 1/d² amplifies it), the two backends may differ like float32 and float64 do.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from heuristic_cases import CASES

from compare.core.errors import NumericalWarning
from compare.heuristic import render_heuristic
from compare.scene.meshes import scene_meshes
from compare.scene.model import Light, SceneObject

pytestmark = pytest.mark.drjit


@pytest.mark.parametrize("name", list(CASES))
def test_numpy_and_drjit_agree(name):
    scene, kw = CASES[name]
    meshes = scene_meshes(scene)
    a = render_heuristic(scene, meshes=meshes, backend="numpy", **kw)
    b = render_heuristic(scene, meshes=meshes, backend="drjit", kernel_timing=True, **kw)
    np.testing.assert_array_equal(a.object_id, b.object_id)
    assert np.abs(a.framebuffer - b.framebuffer).max() <= 1e-5
    assert np.abs(a.xyz - b.xyz).max() <= 1e-5
    assert a.settings == b.settings
    assert b.extras["backend"] == "drjit" and b.extras["compile_s"] >= 0 and b.extras["kernels"] > 0


def test_drjit_counts_non_finite_like_numpy():
    scene, _ = CASES["directional_diffuse"]
    objs = (SceneObject(shape="plane", material="shiny", size=(2, 1, 2), rotation_deg=(90, 0, 0), tessellation=2),)
    L = Light(kind="point", position=(0.0, 0.0, 0.0), ambient=(0.5, 0.5, 0.5), attenuation=(0.0, 0.0, 1.0))
    s = replace(scene, objects=objs, lights=(L,))
    counts = []
    for backend in ("numpy", "drjit"):
        with pytest.warns(NumericalWarning):
            r = render_heuristic(s, clamp=False, shading="flat", backend=backend)
        counts.append(r.extras["non_finite"])
    assert counts[0] == counts[1] > 0


def test_unknown_backend_is_an_input_error():
    from compare.core.errors import InputError
    scene, _ = CASES["directional_diffuse"]
    with pytest.raises(InputError, match="allowed"):
        render_heuristic(scene, backend="cuda")


def test_auto_falls_back_to_numpy_without_llvm(repo_root):
    """A machine without a usable LLVM renders with the numpy backend (checked in a subprocess:
    Dr.Jit picks its LLVM library once per process)."""
    import os
    import subprocess
    import sys
    code = ("from compare.scene.load import load_scene; from compare.heuristic import render_heuristic;"
            "r = render_heuristic(load_scene('scenes/diffuse_sphere.toml'));"
            "print(r.extras['backend'], int((r.object_id >= 0).sum()))")
    env = dict(os.environ, DRJIT_LIBLLVM_PATH="/nonexistent")
    out = subprocess.run([sys.executable, "-c", code], cwd=repo_root, env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout.split()
    assert out[0] == "numpy" and int(out[1]) > 0


def test_hidden_back_faces_are_skipped_without_changing_the_image():
    """The Dr.Jit visibility skips back faces whose nearest possible depth is behind everything in
    their bounding box (a maximum-depth pyramid). Scene: a torus and a box interpenetrating (back
    faces hidden at every pyramid level) before a front-facing wall that covers the whole image;
    between them, back faces that are visible although a front face (the wall, farther) covers
    their every pixel: a finely tessellated plane facing away, and a back-facing plane drawn first
    exactly where a front-facing one is drawn (equal depths: GL_LESS keeps the first drawn, the
    back face). Ids must equal the numpy reference's exactly."""
    from heuristic_cases import base_scene

    from compare.scene.model import ImageSpec
    objs = (SceneObject(shape="plane", material="matte", size=(0.6, 0.0, 0.6), rotation_deg=(-90.0, 0.0, 0.0),
                        center=(-0.9, 0.6, 0.2), tessellation=3),
            SceneObject(shape="plane", material="shiny", size=(0.6, 0.0, 0.6), rotation_deg=(90.0, 0.0, 0.0),
                        center=(-0.9, 0.6, 0.2), tessellation=3),
            SceneObject(shape="torus", material="shiny", major_radius=0.8, minor_radius=0.3, tessellation=48,
                        rotation_deg=(60.0, 0.0, 20.0)),
            SceneObject(shape="box", material="matte", size=(0.7, 0.7, 0.7), center=(0.5, -0.3, 0.2),
                        rotation_deg=(30.0, 40.0, 0.0), tessellation=4),
            SceneObject(shape="plane", material="matte", size=(0.8, 0.0, 0.8), rotation_deg=(-90.0, 0.0, 0.0),
                        center=(0.9, 0.7, -0.5), tessellation=24),
            SceneObject(shape="plane", material="matte", size=(12.0, 0.0, 12.0), rotation_deg=(90.0, 0.0, 0.0),
                        center=(0.0, 0.0, -1.5), tessellation=8))
    scene = replace(base_scene(objects=objs), image=ImageSpec(160, 120))
    meshes = scene_meshes(scene)
    a = render_heuristic(scene, meshes=meshes, backend="numpy")
    b = render_heuristic(scene, meshes=meshes, backend="drjit")
    np.testing.assert_array_equal(a.object_id, b.object_id)
    assert np.abs(a.framebuffer - b.framebuffer).max() <= 1e-5
    assert b.extras["back_faces_skipped"] > 100 and b.extras["back_rows"] > 0
    assert (a.object_id == 0).sum() > 100 and (a.object_id == 4).sum() > 100   # back faces seen
    assert (a.object_id == -1).sum() == 0                                       # the wall covers all
