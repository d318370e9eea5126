"""Cross-renderer agreement where the heuristic and the physical model coincide.

A diffuse convex object under a directional light, linear workflow, Phong shading of a fine
mesh: OpenGL's Kd·Ld·max(n·l, 0) is exactly the Lambertian reflection Mitsuba computes for
irradiance π·Ld, so what is left is the tessellation of the silhouette, pixel-area averaging
(the reference) against pixel-centre sampling (the heuristic) and the reference's noise.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from compare.scene.model import ImageSpec, Light, LightModel, Material, Scene, SceneObject

pytestmark = pytest.mark.reference


def test_diffuse_sphere_agrees_with_heuristic():
    from compare.heuristic import render_heuristic
    from compare.metrics import delta_E_CIE2000_XYZ as delta_e00_map
    from compare.reference import VariantSelector, render_reference
    mat = Material(name="c", ambient=(0, 0, 0), diffuse=(0.7, 0.45, 0.2))
    scene = Scene(name="x", image=ImageSpec(64, 64), light_model=LightModel(ambient=(0, 0, 0)),
                  lights=(Light(kind="directional", direction=(-0.5, -0.6, -1.0), specular=(0, 0, 0)),),
                  materials=(mat,), objects=(SceneObject("sphere", material="c", tessellation=128),))
    ref = render_reference(scene, selector=VariantSelector(), cache=False, progress=False,
                           noise_target_p95=0.5, spp=1024)
    test = render_heuristic(scene, shading="phong", workflow="linear")
    both = (ref.object_id == 0) & (test.object_id == 0)
    inner = binary_erosion(both, iterations=2)
    lit = inner & (test.xyz[..., 1] > 0.01)     # the unlit side is black in both: ΔE is 0 there
    de = delta_e00_map(ref.xyz, test.xyz)[lit]
    # The acceptance bound: mean ΔE00 < 0.5 over covered interior pixels. The measured noise
    # floor of the reference (half vs half) is reported with it; the estimate's own noise is
    # about half the half-vs-half figure, so noise alone cannot push the mean past 0.5 unless
    # the noise floor mean exceeds ~1.
    assert ref.noise_floor.mean < 1.0
    assert float(de.mean()) < 0.5, (float(de.mean()), ref.noise_floor)
    # Coverage masks agree away from edges: pixels two or more pixels inside either mask.
    away = binary_erosion(ref.object_id == 0, iterations=1) | binary_erosion(test.object_id == 0, iterations=1)
    outside = binary_erosion(ref.object_id < 0, iterations=1) | binary_erosion(test.object_id < 0, iterations=1)
    assert np.array_equal((ref.object_id == 0)[away], (test.object_id == 0)[away])
    assert np.array_equal((ref.object_id < 0)[outside], (test.object_id < 0)[outside])


@pytest.mark.parametrize("kind", ["spot", "point"])
def test_plane_under_spot_and_point_light_agrees_with_heuristic(kind):
    # Diffuse plane, k2-only attenuation, no ambient, Phong shading (per-fragment lighting of an
    # exactly flat surface): OpenGL's Kd·Ld·(n·l)·spot/(k2 d²) is the physical radiance, so the
    # spot profile, its direction convention and the inverse square are checked end to end.
    from compare.heuristic import render_heuristic
    from compare.metrics import delta_E_CIE2000_XYZ as delta_e00_map
    from compare.reference import VariantSelector, render_reference
    from compare.scene.model import Camera
    mat = Material(name="c", ambient=(0, 0, 0), diffuse=(0.7, 0.6, 0.5))
    spot = {"spot_direction": (-0.2, -1.0, 0.1), "spot_exponent": 6.0, "spot_cutoff_deg": 40.0} if kind == "spot" else {}
    li = Light(kind=kind, position=(0.3, 1.5, 0.2), attenuation=(0.0, 0.0, 0.8), specular=(0, 0, 0), **spot)
    scene = Scene(name="x", image=ImageSpec(48, 48), light_model=LightModel(ambient=(0, 0, 0)),
                  camera=Camera(eye=(0.0, 2.5, 2.5), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)),
                  lights=(li,), materials=(mat,),
                  objects=(SceneObject("plane", material="c", size=(3.0, 1.0, 3.0), tessellation=1),))
    ref = render_reference(scene, selector=VariantSelector(), cache=False, progress=False)
    test = render_heuristic(scene, shading="phong", workflow="linear")
    inner = binary_erosion((ref.object_id == 0) & (test.object_id == 0), iterations=2)
    lit = inner & (test.xyz[..., 1] > 0.005)
    de = delta_e00_map(ref.xyz, test.xyz)[lit]
    # Measured: mean 0.085 (spot) / 0.04 (point) against a noise floor mean of 0.1 / 0.07; the
    # spot's hard cutoff ring (pixels split by the edge, < 5 % of the plate) reaches ΔE ~5,
    # hence the p95 rather than the max.
    assert float(de.mean()) < 0.5
    assert float(np.percentile(de, 95)) < 0.5


def test_object_ids_of_several_shapes_match_the_heuristic():
    # Mitsuba's shape order is not the dict order: the ids must be mapped back explicitly. Three
    # objects of three kinds (analytic sphere, box mesh, plane mesh); away from edges every
    # pixel must name the same object in both renderers (pixel-centre sampling in both).
    from compare.heuristic import render_heuristic
    from compare.reference import VariantSelector, render_reference
    from compare.scene.model import Camera
    mat = Material(name="c", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    scene = Scene(name="ids", image=ImageSpec(48, 36), light_model=LightModel(ambient=(0, 0, 0)),
                  camera=Camera(eye=(0.0, 1.5, 5.0), target=(0.0, 0.0, 0.0)),
                  lights=(Light(kind="directional", direction=(0.0, -1.0, -1.0), specular=(0, 0, 0)),),
                  materials=(mat,),
                  objects=(SceneObject("plane", material="c", center=(0, -1, 0), size=(6, 1, 6)),
                           SceneObject("box", material="c", center=(1.2, -0.4, 0), size=(1, 1.2, 1),
                                       rotation_deg=(0, 30, 0)),
                           SceneObject("sphere", material="c", center=(-1.0, -0.2, 0.3), radius=0.8,
                                       tessellation=128)))
    ref = render_reference(scene, selector=VariantSelector(), spp=8, cache=False, progress=False)
    test = render_heuristic(scene, shading="phong", workflow="linear")
    assert set(np.unique(ref.object_id)) == {-1, 0, 1, 2}
    for k in (-1, 0, 1, 2):
        inside = binary_erosion(test.object_id == k, iterations=1)
        assert np.all(ref.object_id[inside] == k), k
