"""What render_heuristic leaves out or bounds does not change what it returns.

* ``xyz=False`` drops the XYZ image only: the framebuffer and ids are those of the full call, bit
  for bit, on both backends (the Dr.Jit pixel kernel is a different kernel without the XYZ lanes).
* The Dr.Jit depth buffer covers only the rectangle of the triangles' corners on screen: objects
  in a corner, cut by the frame's edges, or smaller than a pixel give the numpy reference's ids
  exactly (the same integer coverage rules) and its colours to float rounding.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from heuristic_cases import CASES

from compare.core.errors import InputError
from compare.heuristic import render_heuristic
from compare.scene.model import Camera, ImageSpec, SceneObject


@pytest.mark.parametrize("backend", ["numpy", pytest.param("drjit", marks=pytest.mark.drjit)])
@pytest.mark.parametrize("case", ["fog_exp", "legacy_workflow", "phong_shading"])
def test_without_xyz_the_frame_is_unchanged(case, backend):
    scene, kw = CASES[case]
    full = render_heuristic(scene, backend=backend, **kw)
    frame = render_heuristic(scene, backend=backend, xyz=False, **kw)
    assert frame.xyz is None and "xyz" in frame.left_out and "xyz" not in full.left_out
    assert full.xyz is not None
    assert np.ascontiguousarray(frame.framebuffer).tobytes() == np.ascontiguousarray(full.framebuffer).tobytes()
    np.testing.assert_array_equal(frame.object_id, full.object_id)


def test_xyz_must_be_a_bool():
    scene, _ = CASES["directional_diffuse"]
    with pytest.raises(InputError, match="xyz="):
        render_heuristic(scene, xyz="no")


def _placed(center, radius, eye=(0.0, 0.0, 4.0)):
    scene, _ = CASES["directional_diffuse"]
    obj = SceneObject(shape="sphere", material="matte", center=center, radius=radius, tessellation=12)
    return replace(scene, image=ImageSpec(100, 75), objects=(obj,),
                   camera=Camera(eye=eye, target=(0.0, 0.0, 0.0), fov_y_deg=40.0))


# the frame spans about ±1.46 x ±1.09 at the origin's depth (fov 40°, 100x75 px, eye at 4):
# spheres in a corner, across the right and the bottom edge, almost out of frame, sub-pixel.
PLACEMENTS = {"corner": ((-1.2, 0.85, 0.0), 0.25), "right_edge": ((1.4, 0.0, 0.0), 0.5),
              "bottom_edge": ((0.2, -1.1, 0.0), 0.4), "almost_out": ((1.75, 1.3, 0.0), 0.35),
              "sub_pixel": ((0.3, 0.2, 0.0), 0.008)}


@pytest.mark.drjit
@pytest.mark.parametrize("name", list(PLACEMENTS))
def test_depth_buffer_region_matches_the_reference(name):
    scene = _placed(*PLACEMENTS[name])
    ref = render_heuristic(scene, backend="numpy")
    fast = render_heuristic(scene, backend="drjit")
    np.testing.assert_array_equal(fast.object_id, ref.object_id)
    # float rounding of the two backends (see tests/test_heuristic_backends.py for the bound)
    assert np.abs(fast.framebuffer - ref.framebuffer).max() <= 1e-5
    if name != "sub_pixel":
        assert (ref.object_id >= 0).any()
