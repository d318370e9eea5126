"""Feature analysis: what a scene uses, so the renderers and the report can leave the rest out.

docs/design.md §7 ("leave out what a scene does not need"): no fog stage and no medium without fog, no
specular work where every Ks is 0, no attenuation or spot code for lights that have none, the
``direct`` integrator where later bounces cannot add light, no sweep axis that cannot change the
image, no report section for a feature the scene lacks. Every decision is recorded in
``left_out`` (feature -> reason) so a run can say what it skipped and why.

The rules are conservative: a feature is reported *absent* only when its absence is provable
from the scene description (e.g. a specular term with Ks = 0 everywhere is exactly zero); when in
doubt the feature is kept. The rules are listed in ``docs/scene-reference.md`` ("Feature analysis").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from compare.scene.geometry import rotation_matrix
from compare.scene.model import Scene

#: Shapes whose every face is flat, with per-face vertex normals (see :mod:`compare.scene.geometry`).
FLAT_SHAPES = ("plane", "box")
#: Shapes that are convex and closed: one of them alone cannot see itself from outside.
CONVEX_SHAPES = ("sphere", "box", "cylinder")


@dataclass(frozen=True)
class SceneFeatures:
    """What one scene uses.

    Attributes
    ----------
    has_fog
        Fog is enabled and can change a pixel (exp/exp2 with density 0 cannot).
    has_specular
        Some object's effective material has Ks > 0 and some light has a non-zero specular colour.
    has_emission
        Some object's effective material has Ke > 0.
    has_attenuation
        Some point/spot light has attenuation other than (1, 0, 0).
    has_spot
        Some light is a spot with cutoff != 180.
    has_ambient
        Global or per-light ambient is non-zero and some object has Ka > 0.
    needs_interreflection
        Light can reach the camera after more than one bounce (a ``path`` integrator is needed).
    uses_spectra
        Some light has an emission spectrum or some used material a reflectance spectrum.
    has_positional
        Some light is a point or spot light.
    left_out
        Feature or sweep axis -> reason it is left out (only absent features appear).
    """

    has_fog: bool
    has_specular: bool
    has_emission: bool
    has_attenuation: bool
    has_spot: bool
    has_ambient: bool
    needs_interreflection: bool
    uses_spectra: bool
    has_positional: bool = False
    left_out: Mapping[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-serialisable form (booleans plus ``left_out``)."""
        return {
            "has_fog": self.has_fog, "has_specular": self.has_specular,
            "has_emission": self.has_emission, "has_attenuation": self.has_attenuation,
            "has_spot": self.has_spot, "has_ambient": self.has_ambient,
            "needs_interreflection": self.needs_interreflection,
            "uses_spectra": self.uses_spectra, "has_positional": self.has_positional,
            "left_out": dict(self.left_out),
        }


def _nonzero(v) -> bool:
    # Light colours may be negative (out-of-gamut studies): a negative component still lights.
    return any(c != 0.0 for c in v)


def _lit(scene: Scene) -> bool:
    return any(_nonzero(li.diffuse) or _nonzero(li.specular) for li in scene.lights)


def _fog_active(scene: Scene) -> tuple[bool, str]:
    fog = scene.fog
    if not fog.enabled:
        return False, "scene has no fog (fog.mode = 'none'): no fog stage, no medium"
    if fog.mode in ("exp", "exp2") and fog.density == 0.0:
        return False, f"fog.mode = {fog.mode!r} with density 0 gives f = 1 everywhere: no fog stage"
    return True, ""


def _reflecting(scene: Scene, i: int) -> bool:
    m = scene.object_material(i)
    return _nonzero(m.diffuse) or _nonzero(m.specular)


def _camera_inside(scene: Scene, i: int) -> bool:
    """Conservative: is the eye inside object ``i``'s (scaled) bounding sphere?"""
    obj = scene.objects[i]
    eye = scene.camera.eye
    d = sum((e - c) ** 2 for e, c in zip(eye, obj.center)) ** 0.5
    s = max(abs(x) for x in obj.scale)
    if obj.shape == "sphere":
        r = obj.radius
    elif obj.shape == "box":
        r = 0.5 * sum(x * x for x in obj.size) ** 0.5
    elif obj.shape == "cylinder":
        r = (obj.radius ** 2 + (0.5 * obj.height) ** 2) ** 0.5
    else:
        return True
    return d <= r * s


def _coplanar_planes(scene: Scene, idx: list[int]) -> bool:
    """True when all objects ``idx`` are planes lying in one common plane (they cannot see each other)."""

    planes = []
    for i in idx:
        obj = scene.objects[i]
        if obj.shape != "plane":
            return False
        n = rotation_matrix(obj.rotation_deg) @ (0.0, 1.0, 0.0)
        planes.append((n, float(n @ obj.center)))
    n0, d0 = planes[0]
    # 1e-9: rotations by the same angles agree to rounding (~1e-16); anything larger is a real tilt.
    return all(abs(abs(float(n @ n0)) - 1.0) < 1e-9 and abs(d * float(n @ n0) - d0) < 1e-9
               for n, d in planes[1:])


def _interreflection(scene: Scene) -> tuple[bool, str]:
    refl = [i for i in range(len(scene.objects)) if _reflecting(scene, i)]
    if not refl:
        return False, "no object reflects light (Kd = Ks = 0 everywhere): direct integration"
    if len(refl) >= 2:
        if _coplanar_planes(scene, refl):
            return False, "every reflecting object is a plane in one common plane: none sees another"
        return True, ""
    i = refl[0]
    shape = scene.objects[i].shape
    if shape == "plane":
        return False, "a single plane cannot see itself: direct integration"
    if shape in CONVEX_SHAPES and not _camera_inside(scene, i):
        return False, (f"a single convex {shape} seen from outside cannot see itself "
                       "(ambient is a hidden constant environment): direct integration")
    return True, ""


def _lighting_uniform_on_flat_faces(scene: Scene, has_specular: bool) -> bool:
    """True when every light's contribution is constant across a flat face.

    Directional lights with an infinite viewer give constant l, h and attenuation on a face of
    constant normal; positional lights, spots and a local viewer (h varies) do not.
    """
    if any(li.is_positional for li in scene.lights if _nonzero(li.diffuse) or _nonzero(li.specular)
           or _nonzero(li.ambient)):
        return False
    return not (scene.light_model.local_viewer and has_specular)


def _sweep(scene: Scene, f: dict) -> tuple[dict[str, tuple], dict[str, str]]:
    sw = scene.sweep
    axes: dict[str, tuple] = {
        "shading": tuple(sw.shading),
        "tessellation": tuple(sw.tessellation),
        "specular": tuple(sw.specular),
        "workflow": tuple(sw.workflow),
        "reference_spp": tuple(sw.reference_spp),
    }
    why: dict[str, str] = {}
    shapes = {o.shape for o in scene.objects}
    all_flat = bool(scene.objects) and shapes <= set(FLAT_SHAPES)
    uniform = _lighting_uniform_on_flat_faces(scene, f["has_specular"])
    radial_fog = f["has_fog"] and scene.fog.distance == "radial"

    if axes["specular"] and not f["has_specular"]:
        why["sweep.specular"] = "no lit object has Ks > 0: the specular model cannot change the image"
        del axes["specular"]

    if len(axes["shading"]) > 1 and all_flat and uniform and not radial_fog:
        keep = "gouraud" if "gouraud" in axes["shading"] else axes["shading"][0]
        why["sweep.shading"] = (
            "only flat faces (plane/box) under directional light with an infinite viewer: every "
            f"face has one colour, so flat, Gouraud and Phong agree; kept {keep!r}")
        axes["shading"] = (keep,)

    if axes["tessellation"]:
        curved = shapes & {"sphere", "cylinder", "torus"}
        if not curved:
            if shapes <= {"mesh"} or not scene.objects:
                why["sweep.tessellation"] = "mesh objects use the file's triangles: tessellation is ignored"
                del axes["tessellation"]
            elif uniform and not radial_fog:
                why["sweep.tessellation"] = (
                    "flat faces only (plane/box/mesh) with lighting constant across each face "
                    "(directional lights, infinite viewer, eye-z fog): subdivision cannot change the image")
                del axes["tessellation"]

    return axes, why


def specular_parts(scene: Scene) -> tuple[bool, bool]:
    """(some object's material has Ks > 0, some light has a non-zero specular colour)."""
    any_ks = any(scene.object_material(i).has_specular for i in range(len(scene.objects)))
    return any_ks, any(_nonzero(li.specular) for li in scene.lights)


def has_specular_term(scene: Scene) -> bool:
    """Whether OpenGL's specular term can be non-zero anywhere in ``scene`` (Ks·Ls ≠ 0 for some
    object and light): the one rule the heuristic's kernels and the reference's plan both use."""
    any_ks, spec_lights = specular_parts(scene)
    return any_ks and spec_lights


def _analyse(scene: Scene) -> tuple[dict, dict[str, str], dict[str, tuple]]:
    left: dict[str, str] = {}
    lit = _lit(scene)
    n = len(scene.objects)
    mats = [scene.object_material(i) for i in range(n)]

    has_fog, why = _fog_active(scene)
    if not has_fog:
        left["fog"] = why

    any_ks = specular_parts(scene)[0]
    has_specular = has_specular_term(scene)
    if not has_specular:
        left["specular"] = ("every object has Ks = 0: no specular term" if not any_ks
                            else "no light has a non-zero specular colour: no specular term")

    has_emission = any(m.has_emission for m in mats)
    if not has_emission:
        left["emission"] = "no object has Ke > 0: no area emitters"

    has_positional = any(li.is_positional for li in scene.lights)
    has_attenuation = any(li.is_attenuated for li in scene.lights)
    if not has_attenuation:
        left["attenuation"] = ("no point/spot light has attenuation other than (1, 0, 0)"
                               if has_positional else "no point or spot lights")
    has_spot = any(li.is_spot for li in scene.lights)
    if not has_spot:
        left["spot"] = "no light is a spot with cutoff != 180"

    amb_light = _nonzero(scene.light_model.ambient) or any(_nonzero(li.ambient) for li in scene.lights)
    has_ambient = amb_light and any(_nonzero(m.ambient) for m in mats)
    if not has_ambient:
        left["ambient"] = ("global and per-light ambient are zero: no constant environment" if not amb_light
                           else "every object has Ka = 0: no ambient term")

    needs_path, why = _interreflection(scene)
    if not needs_path:
        left["interreflection"] = why

    uses_spectra = (any(li.spectrum is not None for li in scene.lights)
                    or any(m.reflectance_spectrum is not None for m in mats))
    if not uses_spectra:
        left["spectra"] = "no light or material names a spectrum: RGB upsampling only"

    if not lit:
        left["lights"] = "no light has a non-zero diffuse or specular colour: ambient and emission only"

    f = {"has_fog": has_fog, "has_specular": has_specular, "has_emission": has_emission,
             "has_attenuation": has_attenuation, "has_spot": has_spot, "has_ambient": has_ambient,
             "needs_interreflection": needs_path, "uses_spectra": uses_spectra, "has_positional": has_positional}
    axes, sweep_why = _sweep(scene, f)
    left.update(sweep_why)
    return f, left, axes


def scene_features(scene: Scene) -> SceneFeatures:
    """Analyse ``scene`` and return what it uses, with reasons for everything left out.

    Parameters
    ----------
    scene
        A validated :class:`~compare.scene.model.Scene`.

    Returns
    -------
    SceneFeatures
        Booleans per feature plus ``left_out`` (feature or ``sweep.<axis>`` -> reason).
    """
    f, left, _ = _analyse(scene)
    return SceneFeatures(**f, left_out=left)


def sweep_axes(scene: Scene) -> dict[str, tuple]:
    """The scene's sweep with the axes that cannot change the image removed.

    Returns
    -------
    dict
        Axis name (``shading``, ``tessellation``, ``specular``, ``workflow``,
        ``reference_spp``) -> tuple of values. A removed axis is absent (or, for ``shading``,
        reduced to one value); ``scene_features(scene).left_out["sweep.<axis>"]`` says why. An
        empty tuple means "the scene's own value only".
    """
    return _analyse(scene)[2]
