"""Translate a :class:`~compare.scene.model.Scene` into a Mitsuba 3 scene description.

The translation is done in two steps so that most of it is plain, testable data:

1.  :func:`plan_scene` (pure, no Mitsuba): a nested ``dict`` in the shape of ``mi.load_dict``'s
    input, using only numbers, strings, lists and three markers that need Mitsuba to build:
    ``{"__transform__": 4x4 list}`` (a ``ScalarTransform4f``), ``{"type": "__mesh__", ...}``
    (an ``mi.Mesh`` from numpy arrays) and the ``glspot`` emitter (a Python plugin, see
    :mod:`compare.reference.spot`). The plan also says which integrator, which compositing and
    what was left out, and it is what the cache hashes and what :mod:`.export` writes as XML.
2.  :func:`build_scene_dict` (needs a variant set): replaces the markers by Mitsuba objects.

Every rule (docs/design.md §5) is listed with its calibration in ``docs/reference.md``; in short:

=======================  =========================================================================
OpenGL term              Mitsuba counterpart
=======================  =========================================================================
directional ``Ld``       ``directional``, irradiance E = π·Ld (Lambert Kd gives Kd·Ld·cosθ)
point, k2 only           ``point``, intensity I = π·Ld/k2 (exact inverse square)
point with k0/k1         ``point``, I = π·Ld·d_ref²/(k0 + k1·d_ref + k2·d_ref²): equal at d_ref
spot                     ``glspot``: I·cos^e(θ)/d² with the hard cutoff, attenuation as point
Kd, Ks, q                ``roughplastic`` (Kd under a Beckmann coating α=√(2/(q+2)), Fresnel of
                         index 1.49, :mod:`.coating`); ``materials.metal``: ``roughconductor``
                         with a complex index fitted to Ks; Ks = 0: ``diffuse``
global + light ambient   hidden ``constant`` environment of radiance = ambient
emission Ke              ``area`` emitter, radiance Ke
fog                      ``volpath`` + a scattering ``homogeneous`` medium (σt: exp density,
                         exp2/linear matched; albedo ``fog.albedo`` or the fog colour; isotropic
                         or HG phase) in the scene's box, :mod:`.scattering_fog`; the ladder's
                         lower fog steps replace it by the closed-form medium of :mod:`.steps`
=======================  =========================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from compare.core.errors import RenderError
from compare.heuristic.lighting import attenuation
from compare.reference.direct_light import register_ladder_direct
from compare.reference.fog_path import register_fog_path
from compare.reference.gl_material import register_gl_material
from compare.reference.spot import register_glspot
from compare.scene import meshes, spectra
from compare.scene.features import scene_features
from compare.scene.model import Light, Scene

from .unit_scale import unit_scaled

#: Bump whenever a rule changes what the reference renders (it is part of the cache key).
TRANSLATION_VERSION = "2"
#: path/volpath depth when the scene does not set ``reference.max_depth``. Mitsuba counts path
#: segments (2 is direct light only), so 8 allows 7 bounces: a 0.5-albedo scene loses the
#: 0.5^7 ≈ 0.8 % of its light that needs more.
DEFAULT_MAX_DEPTH = 8
#: Tessellation of curved shapes with no analytic Mitsuba counterpart (cylinder, torus,
#: non-uniformly scaled sphere): fine enough that the silhouette error is below 1/40 px at
#: typical 32-320 px sizes (sagitta r·(1 - cos(π/256)) ≈ 7.5e-5·r).
FINE_TESSELLATION = 256
#: Mitsuba's film divides ∫L ȳ dλ by MI_CIE_Y_NORMALIZATION⁻¹ = 106.7502594, whereas the CIE 1931
#: table integrates to ∫ȳ dλ = 106.8569 over 360..830 nm (colour-science, trapezoid, 1 nm).
#: Emission spectra normalised by compare.scene.spectra (Y = luminance with the latter) are multiplied
#: by this ratio so that the film sees Y = luminance (measured 1.00095 without it).
MITSUBA_CIE_Y_INTEGRAL = 106.7502593994140625


@dataclass(frozen=True)
class Plan:
    """A translated scene.

    Attributes
    ----------
    scene_dict
        ``mi.load_dict`` input with markers (see module docstring), without sensor sampler spp.
    integrator
        ``"direct"``, ``"path"`` or ``"volpath"``.
    max_depth
        Depth for path/volpath (None for direct).
    shape_ids
        Mitsuba shape id -> index into ``scene.objects`` (ids are the dict keys).
    compositing
        ``"film_alpha"`` (no area emitter, no fog: the environment is hidden and the film's
        alpha gives the coverage), ``"raycast"`` (coverage from a 4x4 ray grid per pixel, when
        area emitters must stay visible or the fog box makes alpha 1) or ``"none"``.
    environment_rgb
        Linear sRGB radiance of the hidden ambient environment (0 if none).
    background_rgb
        ``scene.background`` (linear sRGB), composited behind the objects.
    settings
        JSON-serialisable record of every decision (goes into ``RenderResult.settings``).
    left_out
        Feature -> what could not be mapped, or was not needed, and why.
    """

    scene_dict: dict
    integrator: str
    max_depth: int | None
    shape_ids: dict[str, int]
    compositing: str
    environment_rgb: tuple[float, float, float]
    background_rgb: tuple[float, float, float]
    settings: dict[str, Any]
    left_out: dict[str, str] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------
# Small pure helpers

def look_at_matrix(eye, target, up) -> np.ndarray:
    """Camera-to-world (4, 4) float64 exactly as Mitsuba's ``look_at`` builds it.

    Columns: left = normalize(up × dir), new_up = dir × left, dir = normalize(target - eye),
    eye (Mitsuba ``include/mitsuba/core/transform.h``). Matches gluLookAt's image unmirrored
    (docs/mitsuba.md §3).
    """
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    d = target - eye
    d = d / np.linalg.norm(d)
    left = np.cross(up, d)
    n = np.linalg.norm(left)
    if n == 0:
        raise RenderError("camera: up is parallel to the viewing direction")
    left = left / n
    new_up = np.cross(d, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, new_up, d, eye
    return m


def transform(matrix: np.ndarray) -> dict:
    return {"__transform__": np.asarray(matrix, dtype=np.float64).tolist()}


def blinn_alpha(shininess: float) -> float:
    """Beckmann roughness α = √(2/(q+2)) equivalent to a Blinn exponent q (Walter et al. 2007 §5).

    Mitsuba 0.6 ``microfacet.h::computePhongExponent`` uses the inverse q = 2/α² − 2; Mitsuba
    clamps α to >= 1e-4, so q above 2e8 behaves like q = 2e8.
    """
    return math.sqrt(2.0 / (max(float(shininess), 0.0) + 2.0))


def _clip01(rgb) -> tuple[float, float, float]:
    return tuple(float(min(max(c, 0.0), 1.0)) for c in rgb)  # type: ignore[return-value]


def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(c) for c in v]}


def _spectrum(wl: np.ndarray, values: np.ndarray) -> dict:
    """Mitsuba's ``irregular`` spectrum (linear interpolation, zero outside; 360..830 given)."""
    return {"type": "irregular",
            "wavelengths": ", ".join(f"{w:.6g}" for w in wl),
            "values": ", ".join(f"{v:.9g}" for v in values)}


def reference_distance(scene: Scene, light: Light) -> float:
    """Where k0/k1 point lights are matched: ``reference.point_reference_distance`` or the
    distance from the light to the centroid of the objects' centres (1 if that is zero)."""
    if scene.reference.point_reference_distance is not None:
        return float(scene.reference.point_reference_distance)
    if not scene.objects:
        return 1.0
    c = np.mean([o.center for o in scene.objects], axis=0)
    d = float(np.linalg.norm(np.asarray(light.position) - c))
    return d if d > 0 else 1.0


def attenuation_scale(scene: Scene, light: Light) -> tuple[float, str | None]:
    """Factor s with intensity I = π·Ld·s, and a note when the falloff cannot match exactly."""
    k0, k1, k2 = (float(k) for k in light.attenuation)
    if k0 == 0.0 and k1 == 0.0:
        return 1.0 / k2, None
    d = reference_distance(scene, light)
    att = 1.0 / float(attenuation(d, (k0, k1, k2)))
    note = (f"attenuation (k0, k1, k2) = ({k0:g}, {k1:g}, {k2:g}) has no physical counterpart: "
            f"the reference is inverse-square, equal to OpenGL at d_ref = {d:.6g}; the falloff "
            "difference elsewhere is measured")
    return d * d / att, note


def _emitter_value(light: Light, scale: float, notes: dict, key: str) -> dict:
    """π·scale times the light's spectrum (Y = luminance) or its diffuse RGB (D65-based)."""
    if light.spectrum is not None:
        wl, v = spectra.emission_samples(light.spectrum, light.luminance)
        grid, xyz_bar = spectra._cmfs()
        ratio = MITSUBA_CIE_Y_INTEGRAL / float(np.trapezoid(xyz_bar[:, 1], grid))
        return _spectrum(wl, v * (math.pi * scale * ratio))
    rgb = tuple(float(c) for c in light.diffuse)
    if min(rgb) < 0:
        notes[f"{key}.negative"] = (
            f"diffuse {rgb} has negative components; no emitter emits negative power, so the "
            "reference clips them to 0")
        rgb = tuple(max(c, 0.0) for c in rgb)
    return _rgb([math.pi * scale * c for c in rgb])


# --------------------------------------------------------------------------------------------
# Parts of the plan

def plan_sensor(scene: Scene) -> dict:
    """``perspective`` sensor matching gluLookAt + gluPerspective, box filter, XYZA float32."""
    cam, img = scene.camera, scene.image
    return {
        "type": "perspective", "fov": float(cam.fov_y_deg), "fov_axis": "y",
        "near_clip": float(cam.near), "far_clip": float(cam.far),
        "to_world": transform(look_at_matrix(cam.eye, cam.target, cam.up)),
        "sampler": {"type": "ldsampler", "sample_count": 16},
        "film": {"type": "hdrfilm", "width": int(img.width), "height": int(img.height),
                 "pixel_format": "xyza", "component_format": "float32",
                 "rfilter": {"type": "box"}},
    }


def plan_light(scene: Scene, index: int, notes: dict) -> dict | None:
    """One emitter for ``scene.lights[index]`` (None for a light that emits nothing)."""
    li = scene.lights[index]
    key = f"lights[{index}]"
    if li.stands_for:
        notes[key] = (f"stands in for the area emitter of object {li.stands_for!r} on the heuristic side "
                      "only: the reference renders that emitter instead")
        return None
    if li.spectrum is None and not any(c > 0 for c in li.diffuse):
        notes[key] = "diffuse colour has no positive component: no emitter"
        return None
    # Mitsuba stores emitter values in float32: a colour whose largest component is below the
    # smallest normal float32 (1.2e-38) becomes 0 there, and an all-zero emitter is refused
    # ("no probability mass found"). Such a light adds nothing the film could hold either.
    if li.spectrum is None and max(li.diffuse) * math.pi < float(np.finfo(np.float32).tiny):
        notes[key] = (f"diffuse colour {tuple(li.diffuse)} is below the float32 range "
                      "(< 1.2e-38): no emitter")
        return None
    if tuple(li.specular) != tuple(li.diffuse) and any(c != 0 for c in li.specular):
        notes[f"{key}.specular"] = (
            f"specular colour {tuple(li.specular)} differs from diffuse {tuple(li.diffuse)}: a "
            "physical light has one spectrum, the reference uses the diffuse colour for both")
    if li.kind == "directional":
        d = np.asarray(li.direction, dtype=np.float64)
        return {"type": "directional", "direction": (d / np.linalg.norm(d)).tolist(),
                "irradiance": _emitter_value(li, 1.0, notes, key)}
    scale, note = attenuation_scale(scene, li)
    if note:
        notes[f"{key}.attenuation"] = note
    value = _emitter_value(li, scale, notes, key)
    if not li.is_spot:
        return {"type": "point", "position": [float(c) for c in li.position], "intensity": value}
    axis = np.asarray(li.spot_direction, dtype=np.float64)
    return {"type": "glspot", "position": [float(c) for c in li.position],
            "axis": (axis / np.linalg.norm(axis)).tolist(),
            "exponent": float(li.spot_exponent),
            "cutoff_deg": float(li.spot_cutoff_deg), "intensity": value}


def _material_weights(scene: Scene, index: int, has_specular: bool, notes: dict) -> dict:
    """Kd, Ks (clipped to [0, 1]) and the Blinn exponent of object ``index``'s material."""
    m = scene.object_material(index)
    key = f"objects[{index}].material"
    out: dict[str, Any] = {"spectrum": None}
    if m.reflectance_spectrum is not None:
        out["spectrum"] = spectra.spectrum_samples(m.reflectance_spectrum)
        out["kd_max"] = float(out["spectrum"][1].max())
    else:
        out["kd_rgb"] = _clip01(m.diffuse)
        if out["kd_rgb"] != tuple(float(c) for c in m.diffuse):
            notes[f"{key}.diffuse"] = f"Kd {tuple(m.diffuse)} clipped to [0, 1] (a reflectance)"
        out["kd_max"] = max(out["kd_rgb"])
    out["ks_rgb"] = _clip01(m.specular) if has_specular else (0.0, 0.0, 0.0)
    if has_specular and out["ks_rgb"] != tuple(float(c) for c in m.specular):
        notes[f"{key}.specular"] = f"Ks {tuple(m.specular)} clipped to [0, 1] (a reflectance)"
    out["ks_max"] = max(out["ks_rgb"])
    q = float(m.shininess)
    if scene.light_model.specular == "phong":
        q = 4.0 * q          # (r·v)^n ≈ (n·h)^(4n) near the peak (docs/mitsuba.md §2)
    out["q"] = q
    return out


def _diffuse_texture(w: dict, factor: float) -> dict:
    if w["spectrum"] is not None:
        wl, kd_v = w["spectrum"]
        return _spectrum(wl, kd_v * factor)
    return _rgb([c * factor for c in w["kd_rgb"]])


def _conductor_lobe(w: dict, notes: dict, key: str) -> tuple[dict, dict]:
    """The ``brdf`` step's material: Lambert Kd blended with a Fresnel-free Beckmann conductor
    of albedo Ks (the lobe's normalisation only), both scaled to conserve energy."""
    kd_max, ks_max, ks_rgb, q = w["kd_max"], w["ks_max"], w["ks_rgb"], w["q"]
    energy = 1.0
    if kd_max + ks_max > 1.0:
        energy = 1.0 / (kd_max + ks_max)
        notes[f"{key}.energy"] = (
            f"max Kd + max Ks = {kd_max + ks_max:.4g} > 1 reflects more than it receives; the "
            f"reference scales both by {energy:.4g} (energy conservation); the difference is measured")
    wt = ks_max / (kd_max + ks_max)
    record = {"model": "conductor lobe", "weight": wt, "energy_scale": energy}
    cond = {"type": "roughconductor", "distribution": "beckmann", "alpha": blinn_alpha(q),
            "specular_reflectance": _rgb([c * energy / wt for c in ks_rgb])}
    if kd_max == 0.0:
        return cond, record
    return {"type": "blendbsdf", "weight": wt,
            "a": {"type": "diffuse", "reflectance": _diffuse_texture(w, energy / (1.0 - wt))},
            "b": cond}, record


def _fresnel_material(scene: Scene, index: int, w: dict, notes: dict, key: str) -> tuple[dict, dict]:
    """The headline material: a metal's conductor with a complex index, else ``roughplastic``."""
    from .coating import COATING_IOR, metal_bsdf, plastic_bsdf
    alpha = blinn_alpha(w["q"])
    if scene.object_material(index).metal:
        if w["kd_max"] > 0:
            notes[f"{key}.metal_diffuse"] = (f"a metal has no diffuse base: Kd (max {w['kd_max']:.3g}) "
                                             "is left out")
        bsdf, rec = metal_bsdf(w["ks_rgb"], alpha)
        return bsdf, {"model": "metal (rough conductor, complex index)", **rec}
    return (plastic_bsdf(_diffuse_texture(w, 1.0), w["ks_rgb"], alpha),
            {"model": "roughplastic", "int_ior": COATING_IOR})


def plan_bsdf(scene: Scene, index: int, has_specular: bool, notes: dict, *,
              lobe: str = "fresnel") -> tuple[dict, dict]:
    """BSDF of object ``index`` and a record of its parameters (for ``settings``).

    ``lobe = "fresnel"`` (the headline): :mod:`.coating`'s plastic (or metal); ``"conductor"``
    (the ``brdf`` step): the Fresnel-free conductor lobe. Ks = 0: plain ``diffuse`` for both.
    """
    m = scene.object_material(index)
    key = f"objects[{index}].material"
    w = _material_weights(scene, index, has_specular, notes)
    record = {"kd_max": w["kd_max"], "ks_max": w["ks_max"], "blinn_exponent": w["q"],
              "alpha": blinn_alpha(w["q"]) if w["ks_max"] > 0 else None}
    if w["ks_max"] == 0.0:
        if not has_specular or not m.has_specular:
            notes.setdefault(f"{key}.specular_lobe", "Ks = 0 (or no specular light): plain diffuse")
        bsdf, rec = {"type": "diffuse", "reflectance": _diffuse_texture(w, 1.0)}, {"model": "diffuse"}
    elif lobe == "conductor":
        bsdf, rec = _conductor_lobe(w, notes, key)
    else:
        bsdf, rec = _fresnel_material(scene, index, w, notes, key)
    record.update(rec)
    obj = scene.objects[index]
    if scene.light_model.two_sided or obj.shape in ("plane", "mesh"):
        bsdf = {"type": "twosided", "bsdf": bsdf}
        record["two_sided"] = True
    return bsdf, record


def _uniform_scale(obj) -> float | None:
    s = [abs(float(c)) for c in obj.scale]
    return s[0] if max(s) - min(s) <= 1e-12 * max(s) else None


def plan_shape(scene: Scene, index: int, tessellation: int | None, notes: dict) -> tuple[dict, dict]:
    """Exact geometry: an analytic sphere where possible, else the heuristic's own mesh."""
    obj = scene.objects[index]
    s = _uniform_scale(obj)
    if obj.shape == "sphere" and s is not None and tessellation is None:
        return ({"type": "sphere", "center": [float(c) for c in obj.center],
                 "radius": float(obj.radius) * s}, {"geometry": "analytic sphere"})
    if tessellation is None:
        tessellation = FINE_TESSELLATION if obj.shape in ("sphere", "cylinder", "torus") else None
    mesh = meshes.object_mesh(scene, index, tessellation)
    normals = mesh.normals
    if not np.all(np.isfinite(normals)) or np.any(np.linalg.norm(normals, axis=1) == 0):
        notes[f"objects[{index}].normals"] = (
            "some vertex normals are zero (degenerate vertices): the reference shades this "
            "mesh with face normals")
        normals = None
    return ({"type": "__mesh__", "positions": mesh.positions, "normals": normals,
             "faces": mesh.faces},
            {"geometry": "mesh", "tessellation": tessellation if obj.shape != "mesh" else None,
             "triangles": mesh.n_triangles})


def _scene_bounds(scene: Scene, shapes: dict) -> tuple[np.ndarray, np.ndarray]:
    pts = [np.asarray(scene.camera.eye, dtype=np.float64)]
    for sh in shapes.values():
        if sh["type"] == "sphere":
            c, r = np.asarray(sh["center"]), sh["radius"]
            pts += [c - r, c + r]
        else:
            pts += [sh["positions"].min(axis=0), sh["positions"].max(axis=0)]
    for li in scene.lights:
        if li.is_positional:
            pts.append(np.asarray(li.position, dtype=np.float64))
    pts = np.array(pts)
    return pts.min(axis=0), pts.max(axis=0)


def fog_sigma_t(scene: Scene) -> tuple[float, str]:
    """σt (1/scene unit) of the homogeneous medium, and how it was chosen.

    ``exp``: σt = density (exactly OpenGL's f = exp(-density·z) along z). ``exp2`` and
    ``linear`` have no medium with that transmittance law; σt is chosen so that the
    transmittance exp(-σt·z_ref) equals OpenGL's f at z_ref = distance from the eye to the
    centroid of the objects' centres.
    """
    fog = scene.fog
    if fog.mode == "exp":
        return float(fog.density), "exp: σt = density"
    eye = np.asarray(scene.camera.eye, dtype=np.float64)
    c = np.mean([o.center for o in scene.objects], axis=0) if scene.objects else eye + 1
    z = max(float(np.linalg.norm(c - eye)), 1e-6)
    if fog.mode == "exp2":
        f = math.exp(-(fog.density * z) ** 2)
    else:
        f = (fog.end - z) / (fog.end - fog.start) if fog.end != fog.start else 0.0
    f = min(max(f, 1e-6), 1.0)     # f = 0 would need σt = ∞; 1e-6 is black to 8 bits
    return -math.log(f) / z, (f"{fog.mode}: σt matches OpenGL's f = {f:.4g} at z_ref = {z:.4g} "
                             "(eye to the objects' centroid); elsewhere the falloff differs")


def choose_integrator(scene: Scene) -> tuple[str, str]:
    """``direct`` / ``path`` / ``volpath`` from what the scene needs, and why."""
    f = scene_features(scene)
    forced = scene.reference.integrator
    if forced != "auto":
        if forced != "volpath" and f.has_fog:
            raise RenderError(f"reference.integrator = {forced!r} cannot render fog: use 'volpath' or 'auto'")
        return forced, "reference.integrator in the scene file"
    if f.has_fog:
        return "volpath", "the scene has fog: a participating medium needs volpath"
    if f.needs_interreflection:
        return "path", "light can reach the camera after more than one bounce"
    return "direct", f.left_out.get("interreflection", "no interreflection is possible")


def choose_sampler(integrator: str) -> str:
    """``ldsampler`` for ``direct``, ``multijitter`` for ``path``/``volpath``.

    Measured with the noise floor and against a 16k-spp reference (docs/reference.md §4): for
    direct lighting the low-discrepancy sampler is far ahead (p95 ΔE00 0.13 vs 0.87 for
    multijitter at 64 spp on a flat plate, docs/mitsuba.md §5), but on path-traced and
    volumetric scenes it stalls at high sample counts (Cornell box 32², 4096 spp per half: p95
    half-vs-half 3.7 ldsampler, 2.2 independent, 1.8 multijitter; fog_exp 1024 spp: 6.7, 4.1,
    3.4), while multijitter stays ahead of the independent sampler at every count tried.
    """
    return "ldsampler" if integrator == "direct" else "multijitter"


# --------------------------------------------------------------------------------------------
# The whole plan

def plan_scene(scene: Scene, *, tessellation: int | None = None) -> Plan:
    """Translate ``scene`` by the rules of docs/design.md §5 (pure; no Mitsuba import).

    Parameters
    ----------
    scene
        A validated scene. All colours are linear sRGB (decoded once by the loader, whatever
        workflow the heuristic side uses).
    tessellation
        Use this tessellation for every object instead of exact geometry (a study option); the
        default None means analytic spheres and :data:`FINE_TESSELLATION` for other curves.
    """
    scene, unit_scale = unit_scaled(scene)       # the same image at a size Mitsuba's offsets suit
    features = scene_features(scene)
    notes: dict[str, str] = {}
    integrator, why = choose_integrator(scene)
    max_depth = None
    if integrator != "direct":
        max_depth = int(scene.reference.max_depth or DEFAULT_MAX_DEPTH)

    d: dict[str, Any] = {"type": "scene"}
    shapes, shape_ids, shape_records, bsdf_records = {}, {}, {}, {}
    for i, obj in enumerate(scene.objects):
        sh, rec = plan_shape(scene, i, tessellation, notes)
        bsdf, brec = plan_bsdf(scene, i, features.has_specular, notes)
        sh["bsdf"] = bsdf
        mat = scene.object_material(i)
        if mat.has_emission:
            ke = tuple(max(float(c), 0.0) for c in mat.emission)   # radiance may exceed 1
            if min(mat.emission) < 0:
                notes[f"objects[{i}].material.emission"] = (
                    f"Ke {tuple(mat.emission)} has negative components: clipped to 0 for the "
                    "area emitter (no surface emits negative power)")
            sh["emitter"] = {"type": "area", "radiance": _rgb(ke)}
        sid = f"object_{i}"
        shapes[sid], shape_ids[sid] = sh, i
        shape_records[sid], bsdf_records[sid] = rec, brec

    lights = {}
    for i in range(len(scene.lights)):
        em = plan_light(scene, i, notes)
        if em is not None:
            lights[f"light_{i}"] = em

    # Ambient: only what a constant environment can express.
    env = np.asarray(scene.light_model.ambient, dtype=np.float64).copy()
    for i, li in enumerate(scene.lights):
        if any(c != 0 for c in li.ambient):
            if li.kind == "directional" or (not li.is_attenuated and not li.is_spot):
                env += np.asarray(li.ambient, dtype=np.float64)
            else:
                notes[f"lights[{i}].ambient"] = (
                    "per-light ambient of an attenuated or spot light varies with position in "
                    "OpenGL; a constant environment cannot express it: left out")
    if (env < 0).any():
        notes["light_model.ambient"] = (
            f"the ambient sum {tuple(float(c) for c in env)} has negative components: OpenGL "
            "subtracts them, no environment emits negative radiance: clipped to 0 in the reference")
    env = np.maximum(env, 0.0)
    env_rgb = tuple(float(c) for c in env)
    has_env = features.has_ambient and max(env_rgb) > 0
    if has_env:
        lights["ambient_environment"] = {"type": "constant", "radiance": _rgb(env_rgb)}
        notes["ambient.model"] = (
            "OpenGL adds Ka·ambient everywhere; the hidden constant environment gives "
            "Kd·ambient on unoccluded Lambertian points and less where occluded: Ka vs Kd and "
            "occlusion are measured differences")
    elif max(env_rgb) > 0:
        notes["ambient"] = features.left_out.get("ambient", "no object has Ka > 0")

    fog_rec = None
    if features.has_fog:
        sigma, rule = fog_sigma_t(scene)
        lo, hi = _scene_bounds(scene, shapes)
        centre, half = (lo + hi) / 2, (hi - lo) / 2 * 1.05 + 1e-3 * max(float(np.max(hi - lo)), 1.0)
        from .scattering_fog import scattering_medium
        d["fog"], medium_rec = scattering_medium(scene, sigma)
        m = np.diag([*half, 1.0])
        m[:3, 3] = centre
        shapes["fog_boundary"] = {"type": "cube", "to_world": transform(m),
                                  "bsdf": {"type": "null"},
                                  "interior": {"type": "ref", "id": "fog"}}
        fog_rec = {"sigma_t": sigma, "rule": rule, **medium_rec,
                   "boundary_half_extent": half.tolist()}
        notes["fog.color"] = (
            "OpenGL blends towards a constant fog colour; the medium attenuates along the ray and "
            f"in-scatters the scene's own lights ({medium_rec['albedo_rule']}): measured")
        notes["fog.distance"] = (
            f"OpenGL uses {scene.fog.distance} distance, the medium the ray length; the light's "
            "path to the surface is attenuated too: measured")
        if scene.fog.mode != "exp":
            notes["fog.mode"] = rule

    sensor = plan_sensor(scene)
    sampler = choose_sampler(integrator)
    sensor["sampler"]["type"] = sampler
    if features.has_fog:
        sensor["medium"] = {"type": "ref", "id": "fog"}
    d["sensor"] = sensor
    d.update(lights)
    d.update(shapes)

    has_area = any("emitter" in s for s in shapes.values())
    bg = tuple(float(c) for c in scene.background)
    needs_comp = has_env or any(c != 0 for c in bg)
    if not needs_comp:
        compositing = "none"
    elif has_area or features.has_fog:
        compositing = "raycast"
    else:
        compositing = "film_alpha"
    integ: dict[str, Any] = {"type": integrator}
    if max_depth is not None:
        integ["max_depth"] = max_depth
    if compositing == "film_alpha":
        integ["hide_emitters"] = True
    d["integrator"] = integ

    settings = {
        "translation_version": TRANSLATION_VERSION,
        "integrator": integrator, "integrator_reason": why, "max_depth": max_depth,
        "sampler": sampler, "rfilter": "box", "film": "xyza float32",
        "compositing": compositing, "environment_rgb": list(env_rgb),
        "background_rgb": list(bg), "shapes": shape_records, "bsdfs": bsdf_records,
        "fog": fog_rec, "tessellation_override": tessellation,
        "point_reference_distance": {
            f"lights[{i}]": reference_distance(scene, li) for i, li in enumerate(scene.lights)
            if li.is_positional and li.is_attenuated},
    }
    if unit_scale != 1.0:
        settings["unit_scale"] = unit_scale      # absent at 1: the plans of such scenes are unchanged
    left = {k: v for k, v in features.left_out.items() if not k.startswith("sweep.")}
    left.update(notes)
    return Plan(scene_dict=d, integrator=integrator, max_depth=max_depth, shape_ids=shape_ids,
                compositing=compositing, environment_rgb=env_rgb, background_rgb=bg,
                settings=settings, left_out=left)


# --------------------------------------------------------------------------------------------
# Building Mitsuba objects (variant must be set)

def _build_mesh(mi, name: str, spec: dict, built_children: dict):
    V = np.asarray(spec["positions"], dtype=np.float64)
    F = np.asarray(spec["faces"], dtype=np.int64)
    N = spec.get("normals")
    props = mi.Properties()
    for k, v in built_children.items():
        props[k] = v
    mesh = mi.Mesh(name, vertex_count=len(V), face_count=len(F), props=props,
                   has_vertex_normals=N is not None)
    p = mi.traverse(mesh)
    # The buffers' own types: mi.Float in JIT variants, dynamic ArrayXf/ArrayXu in scalar ones.
    p["vertex_positions"] = type(p["vertex_positions"])(V.astype(np.float32).ravel())
    p["faces"] = type(p["faces"])(F.astype(np.uint32).ravel())
    if N is not None:
        p["vertex_normals"] = type(p["vertex_normals"])(np.asarray(N, dtype=np.float32).ravel())
    p.update()
    return mesh


def build_value(mi, value, name: str = ""):
    """Replace plan markers by Mitsuba objects, recursively."""
    if isinstance(value, dict):
        if "__transform__" in value:
            return mi.ScalarTransform4f(np.asarray(value["__transform__"], dtype=np.float64))
        if value.get("type") == "__mesh__":
            children = {k: mi.load_dict(build_value(mi, v, k)) for k, v in value.items()
                        if k in ("bsdf", "emitter", "interior", "exterior")}
            return _build_mesh(mi, name, value, children)
        return {k: build_value(mi, v, k) for k, v in value.items()}
    return value


def build_scene_dict(mi, plan: Plan, spp: int) -> dict:
    """The ``mi.load_dict`` input for ``plan`` with the sampler set to ``spp`` per pixel."""
    register_glspot(mi)
    register_gl_material(mi)
    register_ladder_direct(mi)
    register_fog_path(mi)
    d = build_value(mi, plan.scene_dict)
    d["sensor"]["sampler"]["sample_count"] = int(spp)
    return d


def plan_fingerprint(plan: Plan) -> dict:
    """A JSON-serialisable, deterministic stand-in for the plan (meshes by content hash)."""
    import hashlib

    def enc(v):
        if isinstance(v, np.ndarray):
            a = np.ascontiguousarray(v)
            return {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "shape": list(a.shape),
                    "dtype": str(a.dtype)}
        if isinstance(v, dict):
            return {k: enc(x) for k, x in sorted(v.items())}
        if isinstance(v, (list, tuple)):
            return [enc(x) for x in v]
        return v
    return {"scene_dict": enc(plan.scene_dict), "compositing": plan.compositing,
            "background_rgb": list(plan.background_rgb)}
