"""The scene file's schema, written once: every key's type, default, range and meaning.

:data:`SECTIONS` is a table of :class:`Field` rows, one per key of a scene file. It drives

-   the **defaults** of the model's dataclasses (:mod:`compare.scene.model` reads them with
    :func:`default`), which are OpenGL 2.1's where OpenGL has one (the GL 2.1 specification,
    tables 6.9-6.11: ``GL_LIGHT0``, the default material, the light model);
-   the **validation** of :mod:`compare.scene.load` (each field's ``kind`` and range picks its
    check; rules that tie fields together, such as ``far > near``, stay in the loader);
-   the **tables** of ``docs/scene-reference.md`` (:func:`render_doc`, run by
    ``python -m compare.scene.schema docs/scene-reference.md``; ``tests/test_scene_schema.py``
    fails when the committed document differs from what the table generates).

The tessellation bound per shape (:data:`TESSELLATION_RANGE`) and the bound of a swept
tessellation (:func:`tessellation_range`) are derived from the same rows.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# ------------------------------------------------------------------------------------------------
# Bounds shared by many fields (each with its reason)

MAX_LIGHTS = 8                       # GL_MAX_LIGHTS: the GL 2.1 minimum, what every driver offers
MAX_IMAGE_SIDE = 8192
MAX_IMAGE_PIXELS = 1 << 24           # 16.7 M pixels: a 4096 x 4096 float32 RGB image is 192 MiB
MAX_TRIANGLES = 1 << 24              # per scene: positions + normals of 3x that many vertices ~ 2 GiB
MAX_SHININESS = 1e6                  # OpenGL stops at 128; beyond is the documented extension
MAX_SPOT_EXPONENT = 1e4              # OpenGL stops at 128; beyond is the documented extension
MAX_COLOUR = 1e6                     # over-bright studies use large values; this only catches typos
# Lengths, coordinates and angles: squares and products of such values stay finite in float32
# (1e15^2 = 1e30 < 3.4e38), while the stability study's scene scales (1e-4 .. 1e4) fit easily.
MAX_LENGTH = 1e15
MIN_NEAR = 1.0 / MAX_LENGTH          # 1 / near stays below 1e15, like every other length
# Below 1e-6 degrees 1 / tan(fov / 2) exceeds 1e8 and the projected coordinates of a unit scene
# overflow float32 at the 1e15 lengths allowed above; no lens is that narrow.
MIN_FOV_DEG = 1e-6
# Window depth is (1 - near / d) * far / (far - near): in float32 (a 24-bit significand, like
# GL's 24-bit depth buffer) every point farther than 2^24 * near gets the same depth, so the
# depth test cannot order anything beyond. far / near above 2^24 leaves part of the frustum unsorted.
MAX_FAR_OVER_NEAR = float(1 << 24)
MAX_TESSELLATION = 4096
MAX_SPP = 1 << 20
MAX_SEED = 2**31 - 1
WAVELENGTH_RANGE = (360.0, 830.0)    # the CIE 1931 2° observer tables colour-science ships
NAME_PATTERN = "[a-z0-9_-]+"

SHAPE_KINDS: tuple[str, ...] = ("sphere", "plane", "box", "cylinder", "torus", "mesh")
LIGHT_KINDS: tuple[str, ...] = ("directional", "point", "spot")
SHADING_MODES: tuple[str, ...] = ("flat", "gouraud", "phong")
WORKFLOWS: tuple[str, ...] = ("legacy", "linear")
SPECULAR_MODELS: tuple[str, ...] = ("blinn", "phong")

REQUIRED = object()
"""Default of a key the file must give (``name`` of a material, ``shape`` of an object)."""


@dataclass(frozen=True)
class Field:
    """One key of a scene file.

    Attributes
    ----------
    key
        The TOML key.
    kind
        Which check the loader applies: ``number``, ``integer``, ``bool``, ``choice``,
        ``string``, ``name`` (matches :data:`NAME_PATTERN`), ``point``, ``direction`` (non-zero),
        ``reflectance`` (a colour in [0, MAX_COLOUR]), ``light_colour`` (in [-MAX_COLOUR,
        MAX_COLOUR]), ``vector`` (``n`` numbers in [lo, hi]), ``positive_vector`` (``n`` numbers
        in (0, MAX_LENGTH]), ``cutoff`` (in [0, 90] or exactly 180), ``spectrum``, ``list`` (of
        ``item``, non-empty, no repeats).
    default
        The model's default (:data:`REQUIRED` for keys the file must give; ``None`` for unset
        optional values).
    lo, hi, lo_open, hi_open
        The range of a number or integer (of each component of a vector, of each item of a list).
    choices
        The allowed strings of a ``choice``.
    n
        Components of a vector.
    item
        The field each item of a ``list`` is checked as.
    applies
        The light kinds or shapes that take this key (empty: all of them).
    help
        The meaning, as the documentation's table prints it.
    doc_type, doc_default, doc_range
        What the table prints where the generated text would say less.
    """

    key: str
    kind: str
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    n: int = 3
    item: Field | None = None
    applies: tuple[str, ...] = ()
    help: str = ""
    doc_type: str | None = None
    doc_default: str | None = None
    doc_range: str | None = None


def _pos(key: str, default: float, help: str = "", **kw: Any) -> Field:
    """A positive length: (0, MAX_LENGTH]."""
    return Field(key, "number", default, 0.0, MAX_LENGTH, lo_open=True, help=help, **kw)


def _tess(shape: str, lo: int, help: str) -> Field:
    return Field("tessellation", "integer", 32, lo, MAX_TESSELLATION, applies=(shape,), help=help)


TOP = (
    Field("name", "name", REQUIRED, doc_default="the file's stem", help="also the output folder name"),
    Field("description", "string", "", help="what the scene shows and which heuristic it exposes"),
    Field("colors", "choice", "linear", choices=("linear", "srgb"),
          help="how the file's colour triples are encoded"),
    Field("background", "reflectance", (0.0, 0.0, 0.0),
          help="`glClearColor`; the reference sees the same colour behind the scene"),
)

IMAGE = (
    Field("width", "integer", 320, 1, MAX_IMAGE_SIDE, help="pixels"),
    Field("height", "integer", 240, 1, MAX_IMAGE_SIDE, help="pixels"),
)

CAMERA = (
    Field("eye", "point", (0.0, 0.0, 4.0), help="`gluLookAt` eye"),
    Field("target", "point", (0.0, 0.0, 0.0), doc_range="≠ `eye`", help="`gluLookAt` centre"),
    Field("up", "direction", (0.0, 1.0, 0.0),
          doc_range="non-zero, not parallel to `target - eye` (‖cross‖ > 10⁻⁹ · ‖view‖ · ‖up‖)",
          help="`gluLookAt` up"),
    Field("fov_y_deg", "number", 40.0, MIN_FOV_DEG, 180.0, hi_open=True,
          help="vertical field of view; pixels are square"),
    Field("near", "number", 0.1, MIN_NEAR, MAX_LENGTH, help="near clipping distance"),
    Field("far", "number", 100.0, -MAX_LENGTH, MAX_LENGTH,
          doc_range="(`near`, 2²⁴ · `near`]",
          help="far clipping distance; beyond 2²⁴ · near float32 depth cannot order the frustum"),
)

LIGHT_MODEL = (
    Field("ambient", "light_colour", (0.2, 0.2, 0.2), help="`GL_LIGHT_MODEL_AMBIENT`"),
    Field("local_viewer", "bool", False, help="`GL_LIGHT_MODEL_LOCAL_VIEWER`"),
    Field("two_sided", "bool", False, help="`GL_LIGHT_MODEL_TWO_SIDE`"),
    Field("specular", "choice", "blinn", choices=SPECULAR_MODELS,
          help="`blinn` (n·h, OpenGL) or `phong` (r·v, an option beyond OpenGL)"),
    Field("separate_specular", "bool", False, help="`GL_SEPARATE_SPECULAR_COLOR`"),
)

_POSITIONAL = ("point", "spot")
LIGHT = (
    Field("kind", "choice", "directional", choices=LIGHT_KINDS, help="the kind of light"),
    Field("direction", "direction", (0.0, 0.0, -1.0), applies=("directional",),
          help="the direction the light travels (GL_POSITION = (−direction, 0))"),
    Field("position", "point", (0.0, 0.0, 1.0), applies=_POSITIONAL, help="world space"),
    Field("ambient", "light_colour", (0.0, 0.0, 0.0), help="scaled by attenuation and spot factor, as in OpenGL"),
    Field("diffuse", "light_colour", (1.0, 1.0, 1.0), help="not allowed with `spectrum`"),
    Field("specular", "light_colour", (1.0, 1.0, 1.0), help="not allowed with `spectrum`"),
    Field("attenuation", "vector", (1.0, 0.0, 0.0), 0.0, MAX_LENGTH, applies=_POSITIONAL,
          doc_range="k0, k1, k2 ≥ 0, not all zero", help="1/(k0 + k1·d + k2·d²)"),
    Field("spot_direction", "direction", (0.0, 0.0, -1.0), applies=("spot",), help="the spot's axis"),
    Field("spot_exponent", "number", 0.0, 0.0, MAX_SPOT_EXPONENT, applies=("spot",),
          help="OpenGL stops at 128, larger is an extension"),
    Field("spot_cutoff_deg", "cutoff", 180.0, applies=("spot",), doc_range="[0, 90] or exactly 180",
          help="180 = no cone: a point light"),
    Field("spectrum", "spectrum", None, doc_type="spectrum", help="the reference's emission spectrum (below)"),
    Field("luminance", "number", 1.0, 0.0, MAX_COLOUR, doc_type="number, with `spectrum`",
          help="the spectrum is scaled to CIE Y = `luminance`"),
    Field("stands_for", "name", "", doc_default="unset", doc_range="the name of an object with emission",
          help="a heuristic-only light standing in for that object's area emitter; the reference "
               "renders the emitter instead"),
)

MATERIAL = (
    Field("name", "name", REQUIRED, doc_range=f"`{NAME_PATTERN}`, unique", help="what objects refer to"),
    Field("ambient", "reflectance", (0.2, 0.2, 0.2), help="Ka"),
    Field("diffuse", "reflectance", (0.8, 0.8, 0.8), help="Kd"),
    Field("specular", "reflectance", (0.0, 0.0, 0.0), help="Ks"),
    Field("emission", "reflectance", (0.0, 0.0, 0.0), help="Ke; the reference makes the shape an area emitter"),
    Field("shininess", "number", 0.0, 0.0, MAX_SHININESS, help="OpenGL stops at 128, larger is an extension"),
    Field("reflectance_spectrum", "spectrum", None, doc_type="spectrum",
          help="a reflectance, e.g. `\"ColorChecker N Ohta:dark skin\"`, or an inline table with values in [0, 1]"),
    Field("metal", "bool", False,
          help="the reference's physical material: a rough conductor with a complex index (Fresnel from "
               "Ks), not a dielectric coating over Kd"),
)

OBJECT = (
    Field("shape", "choice", REQUIRED, choices=SHAPE_KINDS, help="the shape (its parameters below)"),
    Field("name", "name", "", doc_default="`<shape><index>` (`sphere0`)", doc_range=f"`{NAME_PATTERN}`, unique",
          help="names the object in reports"),
    Field("material", "name", "default", doc_range="the name of a `[[materials]]` entry or `default`",
          help="the object's material"),
    Field("center", "point", (0.0, 0.0, 0.0), help="translation T"),
    Field("rotation_deg", "vector", (0.0, 0.0, 0.0), -MAX_LENGTH, MAX_LENGTH,
          help="rotation about X, then Y, then Z: R = Rz·Ry·Rx"),
    Field("scale", "positive_vector", (1.0, 1.0, 1.0), help="mirroring would flip front faces"),
    Field("color", "reflectance", None, help="colour material: Ka = Kd = `color`, the rest from `material`"),
)

SHAPE = (
    _pos("radius", 1.0, "poles on local ±Y (sphere); axis local Y (cylinder)", applies=("sphere", "cylinder")),
    _pos("height", 1.0, "along local Y, y ∈ [−h/2, h/2], closed with caps", applies=("cylinder",)),
    Field("size", "positive_vector", (1.0, 1.0), n=2, applies=("plane",),
          help="`[sx, sz]`: a square in the local XZ plane, normal +Y; stored as `(sx, 0, sz)`"),
    Field("size", "positive_vector", (1.0, 1.0, 1.0), applies=("box",), help="full extents, centred"),
    _pos("major_radius", 1.0, "ring radius in the local XZ plane", applies=("torus",)),
    _pos("minor_radius", 0.25, "tube radius", applies=("torus",), doc_range="(0, `major_radius`): a ring torus"),
    _tess("sphere", 3, "segments around; rings = max(2, t // 2); exact sphere normals"),
    _tess("plane", 1, "cells per side"),
    _tess("box", 1, "cells per face edge; each face has its own vertices (flat normals)"),
    _tess("cylinder", 3, "segments around; bands along the axis = max(1, t // 4); caps carry the cap's normal"),
    _tess("torus", 3, "segments around the ring; the tube gets max(3, t // 2)"),
    Field("file", "string", REQUIRED, applies=("mesh",), doc_range="`.ply` or `.obj`, a regular file",
          help="relative to the scene file"),
    Field("normals", "choice", "file", choices=("file", "average", "angle"), applies=("mesh",),
          help="`file`: the file's vertex normals if it has any, else `normals_fallback`; `average`: plain "
               "mean of the unit face normals; `angle`: angle-weighted (Thürmer & Wüthrich 1998, as Mitsuba does)"),
    Field("normals_fallback", "choice", "angle", choices=("average", "angle"), applies=("mesh",),
          help="used when `normals = \"file\"` and the file has none"),
    Field("group", "string", None, applies=("mesh",), doc_default="unset (every face)",
          doc_range="a `g`/`o` name of the OBJ file, as written",
          help="OBJ only: draw the faces written under this group or object name"),
    Field("usemtl", "string", None, applies=("mesh",), doc_default="unset (every face)",
          doc_range="a `usemtl` name of the OBJ file, as written",
          help="OBJ only: draw the faces written with this material (with `group`: both must match)"),
)

FOG = (
    Field("mode", "choice", "none", choices=("none", "linear", "exp", "exp2"),
          doc_default="required when the table is present", help="no `[fog]` table: `none`"),
    Field("color", "reflectance", (0.0, 0.0, 0.0), help="`GL_FOG_COLOR`"),
    Field("density", "number", 1.0, 0.0, MAX_COLOUR, help="`exp`, `exp2`"),
    Field("start", "number", 0.0, -MAX_LENGTH, MAX_LENGTH, help="`linear`"),
    Field("end", "number", 1.0, -MAX_LENGTH, MAX_LENGTH, doc_range="≥ `start` (equal is allowed: a step)",
          help="`linear`"),
    Field("distance", "choice", "eye_z", choices=("eye_z", "radial"),
          help="`eye_z` (OpenGL's default, c = |z_eye|) or `radial` (Euclidean eye distance)"),
    Field("albedo", "number", None, 0.0, 1.0, doc_default="derived: the fog colour",
          help="single-scattering albedo of the reference's scattering medium (the heuristic ignores it); "
               "unset: the fog colour, clipped to [0, 1], per channel"),
    Field("phase_g", "number", 0.0, -0.99, 0.99,
          help="Henyey–Greenstein asymmetry of the reference's medium: 0 = isotropic, > 0 forward scattering"),
)


def _list(key: str, default: tuple, item: Field, help: str, **kw: Any) -> Field:
    return Field(key, "list", default, item=item, help=help, **kw)


SWEEP = (
    _list("shading", SHADING_MODES, Field("shading", "choice", choices=SHADING_MODES), "shading modes"),
    _list("tessellation", (), Field("tessellation", "integer", lo=1, hi=MAX_TESSELLATION),
          "tessellations applied to every object", doc_default="`[]` (each object's own)",
          doc_range=f"each in [lo, {MAX_TESSELLATION}]; lo = 3 if the scene has a sphere, cylinder or torus, "
                    "else 1"),
    _list("specular", (), Field("specular", "choice", choices=SPECULAR_MODELS), "specular models",
          doc_default="`[]` (the light model's)"),
    _list("workflow", WORKFLOWS, Field("workflow", "choice", choices=WORKFLOWS), "colour workflows"),
    _list("reference_spp", (16, 64, 256), Field("reference_spp", "integer", lo=1, hi=MAX_SPP),
          "reference convergence levels"),
)

REFERENCE = (
    Field("spp", "integer", None, 2, MAX_SPP, doc_default="derived", help="spp budget (total over both halves)"),
    _pos("max_time_s", None, "wall-time budget, seconds", doc_default="none"),
    _pos("noise_target_p95", 0.5, "stop when the p95 noise floor (ΔE00) is below this"),
    Field("integrator", "choice", "auto", choices=("auto", "direct", "path", "volpath"),
          help="`auto`: chosen from the scene's features"),
    Field("max_depth", "integer", None, 1, 1024, doc_default="derived", help="path length limit"),
    Field("seed", "integer", 0, 0, MAX_SEED, doc_range="[0, 2³¹ − 1]", help="sampler seed"),
    _pos("point_reference_distance", None, "where k0/k1 point lights are matched to inverse square",
         doc_default="derived"),
    Field("ambient", "choice", "auto", choices=("auto", "environment", "interreflection"),
          help="what OpenGL's ambient stands for in the path-traced steps: `environment` (sky light, kept), "
               "`interreflection` (dropped once interreflection is computed), `auto`: from the geometry"),
)

#: Section name (as in the file: ``""`` is the top level) -> its fields.
SECTIONS: dict[str, tuple[Field, ...]] = {
    "": TOP, "image": IMAGE, "camera": CAMERA, "light_model": LIGHT_MODEL, "lights": LIGHT,
    "materials": MATERIAL, "objects": OBJECT, "shapes": SHAPE, "fog": FOG, "sweep": SWEEP,
    "reference": REFERENCE,
}
#: The top-level keys a file may have: its fields and its tables.
TOP_KEYS: tuple[str, ...] = tuple(f.key for f in TOP) + (
    "image", "camera", "light_model", "lights", "materials", "objects", "fog", "sweep", "reference")


def field(section: str, key: str, applies: str | None = None) -> Field:
    """The row of ``key`` in ``section`` (for a light kind or shape ``applies``)."""
    for f in SECTIONS[section]:
        if f.key == key and (applies is None or not f.applies or applies in f.applies):
            return f
    raise KeyError(f"{section}.{key}" + (f" ({applies})" if applies else ""))


def default(section: str, key: str, applies: str | None = None) -> Any:
    """The default of ``key`` in ``section``: what the model's dataclass field starts with."""
    return field(section, key, applies).default


def keys_for(section: str, applies: str | None = None) -> tuple[str, ...]:
    """The keys of ``section`` that a light kind / shape ``applies`` takes (all when None)."""
    out: list[str] = []
    for f in SECTIONS[section]:
        if (applies is None or not f.applies or applies in f.applies) and f.key not in out:
            out.append(f.key)
    return tuple(out)


#: Allowed ``tessellation`` per shape: curved shapes need >= 3 segments; planes and boxes count
#: subdivisions per side, where 1 is the plain quad.
TESSELLATION_RANGE: dict[str, tuple[int, int]] = {
    f.applies[0]: (int(f.lo), int(f.hi)) for f in SHAPE if f.key == "tessellation"}  # type: ignore[arg-type]


def tessellation_range(shapes: list[str] | tuple[str, ...]) -> tuple[int, int]:
    """The range of a tessellation applied to every object of a scene with these ``shapes``.

    Its lower bound is the strictest object's (3 with any curved shape, else 1); meshes take none.
    """
    los = [TESSELLATION_RANGE[s][0] for s in shapes if s in TESSELLATION_RANGE]
    return max(los, default=1), MAX_TESSELLATION


# ------------------------------------------------------------------------------------------------
# The documentation's tables

_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
_DOC_TYPES = {"number": "number", "integer": "integer", "bool": "bool", "choice": "string", "string": "string",
              "name": "string", "point": "point", "direction": "direction", "reflectance": "material colour",
              "light_colour": "light colour", "cutoff": "number", "spectrum": "spectrum"}


def doc_number(x: float) -> str:
    """A bound as the documentation prints it: 10⁶, 2²⁰, 1e-06 -> 10⁻⁶, 0.25."""
    if x != 0 and float(x).is_integer() and abs(x) >= 1 << 16 and (int(abs(x)) & (int(abs(x)) - 1)) == 0:
        return ("−" if x < 0 else "") + "2" + str(int(abs(x)).bit_length() - 1).translate(_SUPERSCRIPT)
    power = f"{x:.0e}"
    if x != 0 and abs(x) >= 1e4 and float(power) == x and power.lstrip("-").startswith("1e"):
        text = power
    elif float(x).is_integer():
        text = str(int(x))
    else:
        text = f"{x:g}"
    m = re.fullmatch(r"(-?)1e([+-])0*(\d+)", text)
    if m:
        return ("−" if m.group(1) else "") + "10" + ("-" if m.group(2) == "-" else "").translate(
            _SUPERSCRIPT) + m.group(3).translate(_SUPERSCRIPT)
    return text.replace("-", "−")


def _doc_value(v: Any) -> str:
    if v is REQUIRED:
        return "required"
    if v is None:
        return "none"
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, tuple):
        return "`[" + ", ".join(_doc_scalar(x) for x in v) + "]`" if v else "`[]`"
    return _doc_scalar(v)


def _doc_scalar(x: Any) -> str:
    if isinstance(x, str):
        return f'"{x}"'
    return f"{x:g}" if isinstance(x, float) else str(x)


def _doc_type(f: Field) -> str:
    if f.doc_type:
        return f.doc_type
    if f.kind in ("vector", "positive_vector"):
        return f"{f.n} numbers"
    if f.kind == "list":
        return "list of " + ("integers" if f.item and f.item.kind == "integer" else "strings")
    return _DOC_TYPES[f.kind]


def _doc_interval(f: Field) -> str:
    lo, hi = f.lo, f.hi
    if lo is None or hi is None:
        return ""
    if lo == 0.0 and f.lo_open and hi == MAX_LENGTH:
        return "> 0"
    if lo == -MAX_LENGTH and hi == MAX_LENGTH:
        return "finite"
    return f"{'(' if f.lo_open else '['}{doc_number(lo)}, {doc_number(hi)}{')' if f.hi_open else ']'}"


def _doc_range(f: Field) -> str:
    if f.doc_range:
        return f.doc_range
    if f.kind in ("choice",):
        return ", ".join(f"`{c}`" for c in f.choices)
    if f.kind == "name":
        return f"`{NAME_PATTERN}`"
    if f.kind == "reflectance":
        return f"[0, {doc_number(MAX_COLOUR)}]"
    if f.kind == "light_colour":
        return f"[−{doc_number(MAX_COLOUR)}, {doc_number(MAX_COLOUR)}]"
    if f.kind == "point":
        return "finite"
    if f.kind == "direction":
        return "non-zero length"
    if f.kind == "positive_vector":
        return "each > 0"
    if f.kind == "vector":
        return "each " + _doc_interval(f)
    if f.kind == "list" and f.item is not None:
        inner = _doc_range(f.item)
        return ("each of " if f.item.kind == "choice" else "each in ") + inner
    return _doc_interval(f)


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def table(section: str) -> str:
    """The markdown table of ``section`` (``""``: the top level; ``lights``/``shapes`` add a column)."""
    fields = SECTIONS[section]
    extra = {"lights": "kinds", "shapes": "shapes"}.get(section)
    head = ["key"] + ([extra] if extra else []) + ["type", "default", "range", "meaning"]
    lines = [_row(head), "|" + "---|" * len(head)]
    for f in fields:
        cells = [f"`{f.key}`"]
        if extra:
            cells.append(", ".join(f.applies) if f.applies else "all")
        default = f.doc_default if f.doc_default is not None else _doc_value(f.default)
        cells += [_doc_type(f), default, _doc_range(f), f.help]
        lines.append(_row(cells))
    return "\n".join(lines)


_BLOCK = re.compile(r"(<!-- schema:(?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- /schema -->)", re.DOTALL)


def render_doc(text: str) -> str:
    """``text`` with every ``<!-- schema:NAME -->`` ... ``<!-- /schema -->`` block regenerated."""
    def sub(m: re.Match) -> str:
        name = m.group("name")
        section = "" if name == "top" else name
        return f"{m.group(1)}{table(section)}\n{m.group(4)}"

    return _BLOCK.sub(sub, text)


def main(argv: list[str]) -> int:
    """``python -m compare.scene.schema DOC [--check]``: rewrite (or check) DOC's generated tables."""
    if not argv or len(argv) > 2:
        print("usage: python -m compare.scene.schema docs/scene-reference.md [--check]", file=sys.stderr)
        return 2
    path = Path(argv[0])
    text = path.read_text(encoding="utf-8")
    new = render_doc(text)
    if "--check" in argv[1:]:
        if new != text:
            print(f"{path}: tables differ from compare/scene/schema.py; regenerate with "
                  f"python -m compare.scene.schema {path}", file=sys.stderr)
            return 1
        return 0
    if new != text:
        path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
