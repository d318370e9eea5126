"""The stiff and extreme cases of the stability study (docs/design.md §7, docs/stability.md).

Each case is a small scene (40 x 40 px, tessellation 16) written as a *scene file* in the user's
TOML contract (docs/design.md §3) and loaded with :func:`compare.scene.load.load_scene`, so that the
loader's validation is part of what is studied: a case the loader rejects gets the verdict
"rejected (invalid input)" with the loader's message. ``expect_valid`` says what a correct
loader does with the case (``None``: either outcome is acceptable as long as it is clean).

The cases are plain data (:class:`StabilityCase` with a TOML document as nested dicts), so that
the perturbation study can scale every float of the *input* by ``1 + 1e-6`` without knowing the
scene model (:func:`perturb_document`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.errors import InputError

#: Image side of every case: large enough for a sphere, a plane and a silhouette band, small
#: enough for ~25 cases x (4 heuristic + 3 reference renders) in about a minute on 2 cores.
SIZE = 40
#: Mesh density of the curved shapes (the heuristic's cost; the reference uses exact shapes).
TESSELLATION = 16


#: Values the cases use at the upper end of a valid range: 1 (reflectances, the default k0), 1e4
#: (the loader's largest spot exponent) and 1e6 (its largest shininess). :func:`perturb_document`
#: moves them down.
UPPER_BOUNDS = (1.0, 1e4, 1e6)


@dataclass(frozen=True)
class StabilityCase:
    """One case of the study.

    Attributes
    ----------
    name
        Identifier, also the scene's ``name`` (``[a-z0-9_-]+``).
    description
        What is extreme about it, in one sentence.
    document
        The scene file as nested dicts (TOML keys of docs/design.md §3).
    files
        Extra files written beside the scene file (name -> text), e.g. a mesh.
    expect_valid
        ``True``: a valid scene (must render with 0 non-finite pixels); ``False``: invalid input
        that the loader must reject; ``None``: either, as long as it is clean.
    control
        A case that should give the same image (the scale cases: the unit-scale scene); the
        study reports the ΔE00 between the two.
    reference_control
        Also compare the *reference* with the control's reference (the shadowed scale cases:
        Mitsuba's ray offsets against the scene's size).
    referred
        The colour seam of the case's ΔE00 statistics: ``"display"`` or ``"scene"`` (values
        above display white kept: where CIEDE2000 meets its largest chromas).
    """

    name: str
    description: str
    document: dict[str, Any]
    files: dict[str, str] = field(default_factory=dict)
    expect_valid: bool | None = True
    control: str | None = None
    reference_control: bool = False
    referred: str = "display"


# ----------------------------------------------------------------------------- base scenes


def _sphere_scene(name: str, description: str) -> dict[str, Any]:
    """A lit plastic sphere (radius 1 at the origin) seen from z = 4, one directional light."""
    return {
        "name": name,
        "description": description,
        "colors": "linear",
        "image": {"width": SIZE, "height": SIZE},
        "camera": {"eye": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
                   "fov_y_deg": 40.0, "near": 0.1, "far": 100.0},
        "light_model": {"ambient": [0.1, 0.1, 0.1], "local_viewer": False, "two_sided": False,
                        "specular": "blinn"},
        "lights": [{"kind": "directional", "direction": [-1.0, -1.0, -1.0],
                    "diffuse": [1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0]}],
        "materials": [{"name": "plastic", "ambient": [0.7, 0.5, 0.3], "diffuse": [0.7, 0.5, 0.3],
                       "specular": [0.5, 0.5, 0.5], "shininess": 32.0}],
        "objects": [{"shape": "sphere", "material": "plastic", "center": [0.0, 0.0, 0.0],
                     "radius": 1.0, "tessellation": TESSELLATION}],
    }


def _plane_scene(name: str, description: str) -> dict[str, Any]:
    """A 4 x 4 plastic floor (y = 0, tessellation 8: a vertex at the centre) seen from above."""
    doc = _sphere_scene(name, description)
    doc["camera"] = {"eye": [0.0, 3.0, 3.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
                     "fov_y_deg": 50.0, "near": 0.1, "far": 100.0}
    doc["objects"] = [{"shape": "plane", "material": "plastic", "center": [0.0, 0.0, 0.0],
                       "size": [4.0, 4.0], "tessellation": 8}]
    return doc


def _with(doc: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """Return a deep copy of ``doc`` with ``path`` (``"lights.0.diffuse"``) set to ``value``."""
    out = copy.deepcopy(doc)
    keys = path.split(".")
    node: Any = out
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node.setdefault(k, {})
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return out


def _scaled(doc: dict[str, Any], s: float) -> dict[str, Any]:
    """The same picture at scene scale ``s``: every length times s, attenuation made invariant.

    A point light with k2 only gives E ∝ 1/(k2 d²); scaling d by s and k2 by 1/s² keeps the
    image, so any difference to the unit-scale case is numerical.
    """
    out = copy.deepcopy(doc)
    cam = out["camera"]
    cam["eye"] = [v * s for v in cam["eye"]]
    cam["target"] = [v * s for v in cam["target"]]
    cam["near"] *= s
    cam["far"] *= s
    for obj in out["objects"]:
        obj["center"] = [v * s for v in obj["center"]]
        if "radius" in obj:
            obj["radius"] = obj["radius"] * s
        if "size" in obj:
            obj["size"] = [v * s for v in obj["size"]]
    for light in out["lights"]:
        light["position"] = [v * s for v in light["position"]]
        k0, k1, k2 = light["attenuation"]
        light["attenuation"] = [k0, k1 / s, k2 / (s * s)]
    return out


def _point_lit_sphere(name: str, description: str) -> dict[str, Any]:
    doc = _sphere_scene(name, description)
    doc["lights"] = [{"kind": "point", "position": [2.0, 2.0, 3.0], "attenuation": [0.0, 0.0, 1.0 / 17.0],
                      "diffuse": [1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0]}]
    return doc


def _spot(doc: dict[str, Any], cutoff: float, exponent: float,
          direction: tuple[float, float, float] = (0.0, -1.0, 0.0)) -> dict[str, Any]:
    """A spot 3 above the floor's centre; a 30° cone lights a disc of radius 1.7 of the 4 x 4 floor."""
    out = copy.deepcopy(doc)
    out["lights"] = [{"kind": "spot", "position": [0.0, 3.0, 0.0], "attenuation": [1.0, 0.0, 0.0],
                      "spot_direction": list(direction), "spot_cutoff_deg": cutoff,
                      "spot_exponent": exponent, "diffuse": [1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0]}]
    return out


def _far_spot(doc: dict[str, Any]) -> dict[str, Any]:
    """A spot of exponent 1e4 at 1e4 above the floor, its axis θ0 off the floor's centre with
    1e4·log2(cos θ0) = −1023.75: the floor spans ±2e-4 rad around θ0, so s^e = 2^(1e4·log2 s)
    crosses the exponents (−1024, −1023.5] on a band of about a fifth of its pixels."""
    theta = math.acos(2.0 ** (-1023.75 / 1e4))
    out = _spot(doc, 89.999, 1e4, (math.sin(theta), -math.cos(theta), 0.0))
    out["lights"][0]["position"] = [0.0, 1e4, 0.0]
    return out


def _fog(doc: dict[str, Any], **fog: Any) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    out["fog"] = {"color": [0.6, 0.6, 0.7], **fog}
    return out


# A 2 x 2 quad (4 triangles) plus three degenerate triangles: a repeated index, three collinear
# vertices and a zero-area sliver; vertices 4 and 5 carry zero normals.
_DEGENERATE_OBJ = """\
# compare stability study: degenerate triangles and zero normals
v -1 -1 0
v  1 -1 0
v  1  1 0
v -1  1 0
v  0  0 0
v  0.5 0 0
vn 0 0 1
vn 0 0 1
vn 0 0 1
vn 0 0 1
vn 0 0 0
vn 0 0 0
f 1//1 2//2 5//5
f 2//2 3//3 5//5
f 3//3 4//4 5//5
f 4//4 1//1 5//5
f 1//1 1//1 2//2
f 5//5 6//6 2//2
f 3//3 3//3 3//3
"""


def _sliver_obj(n_exact: int = 60, n_near: int = 400) -> str:
    """A 3 x 3 quad behind ``n_exact`` exactly collinear and ``n_near`` nearly collinear triangles.

    The exact ones lie on diagonals through dyadic coordinates, so (p1 − p0) × (p2 − p0) is 0 in
    float64 and the mesh builder drops them. The near ones cross the image (~38 px long) with
    their middle vertex 1e-9 off the line: a float area of ~1e-7 px², while the 1/256 px snapping
    moves the vertices off the line by up to 1/512 px and so covers a pixel centre now and then
    (~0.07 per sliver), where float barycentrics E / area reached ±10¹¹. The normals differ per
    vertex, so that Gouraud colours differ along each sliver.
    """
    lines = ["# compare stability study: collinear slivers",
             "v -1.5 -1.5 0", "v 1.5 -1.5 0", "v 1.5 1.5 0", "v -1.5 1.5 0",
             "vn 0 0 1", "vn 0.6 0 0.8", "vn 0 0.6 0.8"]
    faces = ["f 1//1 2//1 3//1", "f 1//1 3//1 4//1"]
    v = 4
    for i in range(n_exact):
        a = -1.25 + i / 32.0                    # dyadic: a ± 0.25, a ± 0.5 are exact
        lines += [f"v {a!r} {a - 0.5!r} 0.01", f"v {a + 0.25!r} {a - 0.25!r} 0.01", f"v {a + 0.5!r} {a!r} 0.01"]
        faces.append(f"f {v + 1}//1 {v + 2}//2 {v + 3}//3")
        v += 3
    for i in range(n_near):
        x0 = -1.3 + 2.6 * i / n_near
        x2, t = x0 + 0.3, 0.37                  # the middle vertex at parameter t, 1e-9 off the line
        xm, ym = x0 + t * (x2 - x0) + 1e-9, -1.4 + t * 2.8
        lines += [f"v {x0!r} -1.4 0.02", f"v {xm!r} {ym!r} 0.02", f"v {x2!r} 1.4 0.02"]
        faces.append(f"f {v + 1}//1 {v + 2}//2 {v + 3}//3")
        v += 3
    return "\n".join(lines + faces) + "\n"


def _sliver_scene(name: str, description: str) -> dict[str, Any]:
    doc = _sphere_scene(name, description)
    doc["objects"] = [{"shape": "mesh", "material": "plastic", "file": "slivers.obj", "normals": "file",
                       "center": [0.0, 0.0, 0.0], "rotation_deg": [0.0, 0.0, 7.0]}]
    doc["lights"][0]["direction"] = [-0.3, -0.2, -1.0]
    return doc


def _shadow_scene(name: str, description: str) -> dict[str, Any]:
    """A sphere resting on a floor, lit from above by a point light: a contact shadow."""
    doc = _sphere_scene(name, description)
    doc["camera"] = {"eye": [0.0, 1.5, 3.0], "target": [0.0, 0.4, 0.0], "up": [0.0, 1.0, 0.0],
                     "fov_y_deg": 40.0, "near": 0.1, "far": 100.0}
    doc["lights"] = [{"kind": "point", "position": [1.0, 3.0, 1.0], "attenuation": [0.0, 0.0, 1.0 / 11.0],
                      "diffuse": [1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0]}]
    doc["objects"] = [{"shape": "plane", "material": "plastic", "center": [0.0, 0.0, 0.0],
                       "size": [4.0, 4.0], "tessellation": 8},
                      {"shape": "sphere", "material": "plastic", "center": [0.0, 0.5, 0.0],
                       "radius": 0.5, "tessellation": TESSELLATION}]
    return doc


def _mesh_scene(name: str, description: str) -> dict[str, Any]:
    doc = _sphere_scene(name, description)
    doc["objects"] = [{"shape": "mesh", "material": "plastic", "file": "degenerate.obj",
                       "normals": "file", "center": [0.0, 0.0, 0.0],
                       "rotation_deg": [-20.0, 30.0, 0.0]}]
    return doc


# ----------------------------------------------------------------------------- the cases


def _stiff_cases() -> list[StabilityCase]:
    """The stiff and extreme inputs of the first study (docs/stability.md)."""
    sph, pl = _sphere_scene, _plane_scene
    return [
        StabilityCase("baseline", "an ordinary lit plastic sphere (the control case)",
                      sph("baseline", "control")),
        StabilityCase("shininess_0", "shininess exactly 0 with Ks > 0: specular term 1 wherever n·l > 0",
                      _with(sph("shininess_0", ""), "materials.0.shininess", 0.0)),
        StabilityCase("shininess_1e-4", "shininess -> 0: (n·h)^1e-4 ≈ 1 except exactly 0 for n·h <= 0",
                      _with(sph("shininess_1e-4", ""), "materials.0.shininess", 1e-4)),
        StabilityCase("shininess_1e6", "shininess 10^6: a sub-pixel highlight, pow underflow",
                      _with(sph("shininess_1e6", ""), "materials.0.shininess", 1e6)),
        StabilityCase("grazing_light", "light at 0.057° above a floor: n·l = 1e-3",
                      _with(pl("grazing_light", ""), "lights.0.direction", [1.0, -1e-3, 0.0])),
        StabilityCase("backfacing_light", "light from below a one-sided floor: n·l < 0 everywhere seen",
                      _with(pl("backfacing_light", ""), "lights.0.direction", [0.0, 1.0, 0.0])),
        StabilityCase("zero_half_vector", "l = -v (light straight towards the camera, infinite viewer): "
                      "h = l + v = 0 at silhouette vertices whose normals face away",
                      _with(sph("zero_half_vector", ""), "lights.0.direction", [0.0, 0.0, 1.0])),
        StabilityCase("point_light_on_surface", "point light on the floor's centre vertex, k0 = k1 = 0: "
                      "d -> 0, 1/(k2 d²) -> inf and l = normalize(0)",
                      _with(pl("point_light_on_surface", ""), "lights",
                            [{"kind": "point", "position": [0.0, 0.0, 0.0], "attenuation": [0.0, 0.0, 1.0],
                              "diffuse": [1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0]}])),
        StabilityCase("scale_unit", "a point-lit sphere at unit scale (control of the scale cases)",
                      _point_lit_sphere("scale_unit", "")),
        StabilityCase("scale_1e-4", "the point-lit sphere scaled by 1e-4 (lengths ~1e-4, k2 ~ 6e6)",
                      _scaled(_point_lit_sphere("scale_1e-4", ""), 1e-4), control="scale_unit"),
        StabilityCase("scale_1e4", "the point-lit sphere scaled by 1e4 (lengths ~1e4, k2 ~ 6e-10)",
                      _scaled(_point_lit_sphere("scale_1e4", ""), 1e4), control="scale_unit"),
        StabilityCase("degenerate_mesh", "a mesh with a repeated-index, a collinear and a point triangle "
                      "and zero vertex normals", _mesh_scene("degenerate_mesh", ""),
                      files={"degenerate.obj": _DEGENERATE_OBJ}),
        StabilityCase("spot_cutoff_0", "spot cutoff 0°: the cone is empty (strict test cos 0 < s)",
                      _spot(pl("spot_cutoff_0", ""), 0.0, 0.0)),
        StabilityCase("spot_cutoff_90", "spot cutoff 90° tilted to x: a half-space whose edge (cos cutoff = 0) "
                      "crosses the floor at x = -0.6", _spot(pl("spot_cutoff_90", ""), 90.0, 0.0, (1.0, -0.2, 0.0))),
        StabilityCase("spot_cutoff_180", "spot cutoff 180°: no spot (a point light)",
                      _spot(pl("spot_cutoff_180", ""), 180.0, 0.0)),
        StabilityCase("spot_exponent_0", "spot exponent 0 inside a 30° cone: a hard-edged disc",
                      _spot(pl("spot_exponent_0", ""), 30.0, 0.0)),
        StabilityCase("spot_exponent_1e4", "spot exponent 10^4 (the loader's maximum): (cos)^1e4, a pinpoint, "
                      "pow underflow", _spot(pl("spot_exponent_1e4", ""), 30.0, 1e4)),
        StabilityCase("fog_end_equals_start", "linear fog with end = start: (end - z)/(end - start) = x/0",
                      _fog(sph("fog_end_equals_start", ""), mode="linear", start=4.0, end=4.0),
                      expect_valid=None),
        StabilityCase("fog_density_1e3", "exponential fog of density 10^3: exp(-4000) underflows to 0",
                      _fog(sph("fog_density_1e3", ""), mode="exp", density=1e3)),
        StabilityCase("fog_exp2_density_1e3", "exp2 fog of density 10^3: exp(-(4000)²)",
                      _fog(sph("fog_exp2_density_1e3", ""), mode="exp2", density=1e3)),
        StabilityCase("overbright_100x", "a light 100 times over-bright: clamping and L* >> 100",
                      _with(_with(sph("overbright_100x", ""), "lights.0.diffuse", [100.0, 100.0, 100.0]),
                            "lights.0.specular", [100.0, 100.0, 100.0])),
        StabilityCase("negative_light_colour", "an out-of-gamut light colour (negative linear sRGB red)",
                      _with(sph("negative_light_colour", ""), "lights.0.diffuse", [-0.2, 1.0, 0.4]),
                      expect_valid=None),
        StabilityCase("monochromatic_light", "a 520 nm line light: its linear sRGB has a negative red",
                      _with(sph("monochromatic_light", ""), "lights",
                            [{"kind": "directional", "direction": [-1.0, -1.0, -1.0],
                              "spectrum": "mono:520"}]),
                      expect_valid=None),
        StabilityCase("near_black", "a near-black scene: light 1e-4, no ambient (L* ~ 0.1, the Lab toe)",
                      _with(_with(_with(sph("near_black", ""), "lights.0.diffuse", [1e-4, 1e-4, 1e-4]),
                                  "lights.0.specular", [1e-4, 1e-4, 1e-4]),
                            "light_model.ambient", [0.0, 0.0, 0.0])),
    ]


def _unwatched_cases() -> list[StabilityCase]:
    """Where the first study did not look: degenerate meshes, underflow, overflow, scale."""
    sph, pl = _sphere_scene, _plane_scene
    return [
        StabilityCase("collinear_slivers", "60 exactly collinear triangles (dropped at load) and 400 slivers "
                      "of float area ~1e-7 px² that snapping gives pixels: the clamped framebuffer stays in [0, 1]",
                      _sliver_scene("collinear_slivers", ""), files={"slivers.obj": _sliver_obj()}),
        StabilityCase("spot_exponent_1e4_cutoff_89_999", "spot exponent 10^4 at cutoff 89.999°, 10^4 above "
                      "the floor with its axis 21.33° off it: s^e ≈ 2^-1023.75 across the floor, where "
                      "Dr.Jit's float64 exp2 returned -inf (and -inf times a zero ambient NaN)",
                      _far_spot(pl("spot_exponent_1e4_cutoff_89_999", ""))),
        StabilityCase("tiny_direction", "a light direction of length 1.7e-300: 0 in float32 and in "
                      "np.linalg.norm; must render as the baseline's (-1, -1, -1)",
                      _with(sph("tiny_direction", ""), "lights.0.direction", [-1e-300, -1e-300, -1e-300]),
                      control="baseline"),
        StabilityCase("bright_red_k2_1e-15", "a red point light with k2 = 1e-15 (linear values ~1e14): "
                      "scene-referred C* ~ 1e7, where C*^7 overflows float32",
                      _with(_point_lit_sphere("bright_red_k2_1e-15", ""), "lights.0",
                            {"kind": "point", "position": [2.0, 2.0, 3.0], "attenuation": [0.0, 0.0, 1e-15],
                             "diffuse": [1.0, 0.0, 0.0], "specular": [1.0, 0.0, 0.0]}),
                      referred="scene"),
        StabilityCase("shadow_unit", "a sphere resting on a floor under a point light: a contact shadow "
                      "(control of the shadowed scale cases)", _shadow_scene("shadow_unit", "")),
        StabilityCase("shadow_1e-6", "the shadowed scene scaled by 1e-6: Mitsuba's ray offset is "
                      "ε·(1 + |p|), ~1e2 times the scene unless the translation rescales it",
                      _scaled(_shadow_scene("shadow_1e-6", ""), 1e-6), control="shadow_unit",
                      reference_control=True),
        StabilityCase("shadow_1e6", "the shadowed scene scaled by 1e6",
                      _scaled(_shadow_scene("shadow_1e6", ""), 1e6), control="shadow_unit",
                      reference_control=True),
        StabilityCase("fog_colour_above_1", "fog colour (2, 0.5, 0.25): OpenGL clamps GL_FOG_COLOR to "
                      "[0, 1] (Mesa's value: the fog blends towards (1, 0.5, 0.25))",
                      _with(_fog(sph("fog_colour_above_1", ""), mode="exp", density=0.3),
                            "fog.color", [2.0, 0.5, 0.25])),
    ]


def _invalid_cases() -> list[StabilityCase]:
    """Invalid input: the loader must reject each with a message naming the key."""
    sph, pl = _sphere_scene, _plane_scene
    return [
        StabilityCase("invalid_spot_cutoff_120", "spot cutoff 120° (OpenGL allows [0, 90] or 180)",
                      _spot(pl("invalid_spot_cutoff_120", ""), 120.0, 0.0), expect_valid=False),
        StabilityCase("invalid_negative_shininess", "shininess -1 (must be >= 0)",
                      _with(sph("invalid_negative_shininess", ""), "materials.0.shininess", -1.0),
                      expect_valid=False),
        StabilityCase("invalid_nan_colour", "a NaN in a light colour",
                      _with(sph("invalid_nan_colour", ""), "lights.0.diffuse", [math.nan, 1.0, 1.0]),
                      expect_valid=False),
    ]


def _cases() -> list[StabilityCase]:
    cases = _stiff_cases() + _unwatched_cases() + _invalid_cases()
    for c in cases:
        c.document["description"] = c.description
    return cases


#: All cases, in report order.
CASES: tuple[StabilityCase, ...] = tuple(_cases())


def case_names() -> tuple[str, ...]:
    return tuple(c.name for c in CASES)


def get_case(name: str) -> StabilityCase:
    """Return the case called ``name``; :class:`compare.core.errors.InputError` lists the valid names."""

    for c in CASES:
        if c.name == name:
            return c
    raise InputError(f"unknown stability case {name!r}; valid cases: {', '.join(case_names())}")


def perturb_document(doc: dict[str, Any], rel: float, rng: np.random.Generator,
                     skip: Callable[[tuple[str, ...]], bool] | None = None) -> dict[str, Any]:
    """Multiply every float of ``doc`` by ``1 + rel·σ`` with a random sign σ = ±1 per value.

    Integers (image size, tessellation), strings and booleans are left alone, and so are zeros
    (a relative perturbation of 0 is 0); values in :data:`UPPER_BOUNDS` move down. ``skip(path)`` may exclude
    keys. The signs come from ``rng`` (seeded by the caller: the study is reproducible).
    """
    def walk(node: Any, path: tuple[str, ...]) -> Any:
        if isinstance(node, dict):
            return {k: walk(v, path + (k,)) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(v, path + (str(i),)) for i, v in enumerate(node)]
        if isinstance(node, float) and not isinstance(node, bool) and math.isfinite(node):
            if skip is not None and skip(path):
                return node
            sign = float(rng.choice((-1.0, 1.0)))
            if node in UPPER_BOUNDS:
                # Move inwards so that the perturbed file stays valid (see UPPER_BOUNDS).
                sign = -1.0
            return node * (1.0 + rel * sign)
        return node

    return walk(doc, ())


def write_case(case: StabilityCase, directory: Path, document: dict[str, Any] | None = None) -> Path:
    """Write the case's scene file (and its extra files) into ``directory``; return the TOML path."""
    import tomli_w

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for fname, text in case.files.items():
        (directory / fname).write_text(text, encoding="utf-8")
    path = directory / f"{case.name}.toml"
    path.write_text(tomli_w.dumps(document if document is not None else case.document), encoding="utf-8")
    return path
