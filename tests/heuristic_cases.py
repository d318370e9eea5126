"""Scenes shared by the heuristic renderer's tests: one feature at a time, then several together.

Used by tests/test_gl_oracle.py (against Mesa) and tests/test_heuristic_backends.py (numpy vs
Dr.Jit). Each entry of ``CASES`` is (scene, render keyword arguments).
"""

from __future__ import annotations

from dataclasses import replace

from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject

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
    "near_plane_clipping_flat": (near_clip(), {"shading": "flat"}),
    "near_plane_clipping_phong": (near_clip(), {"shading": "phong"}),
    "combined_gouraud": (combined(), {}),
    "combined_flat": (combined(), {"shading": "flat"}),
    "combined_phong": (combined(), {"shading": "phong"}),
}
