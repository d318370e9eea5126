"""Load and validate a scene file (TOML) into a :class:`~compare.scene.model.Scene`.

Every key's type, default and range comes from the scene schema (:mod:`compare.scene.schema`),
which also generates the tables of ``docs/scene-reference.md``; this module applies it and adds
the rules that tie keys together (``far > near``, a torus's radii, a spectrum replacing a
colour). Unknown keys are rejected. The first problem found raises
:class:`~compare.core.errors.SceneError` with the message ``"<file>: <keypath>: got <value!r>,
expected <range/type>"``, e.g. ``scenes/x.toml: lights[1].spot_cutoff_deg: got 120, expected a
number in [0, 90] or exactly 180``. NaN and infinities (TOML's ``nan``/``inf`` literals) are
rejected everywhere; so are integers beyond float64, nesting deeper than any key uses, and
files that are not regular files (:mod:`compare.scene.files`). Messages are bounded in length.

With ``colors = "srgb"`` every colour triple of the file is decoded once with
:func:`compare.core.colour.srgb_decode` (sign-symmetric); the model always holds linear values.
Colours derived from spectra (:mod:`compare.scene.spectra`) are linear already and are not decoded.
"""

from __future__ import annotations

import itertools
import math
import re
import reprlib
import tomllib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.colour import srgb_decode
from compare.core.errors import InputError, SceneError
from compare.scene import files, meshfile, spectra
from compare.scene import schema as S
from compare.scene.geometry import triangle_count
from compare.scene.geometry_cache import default_cache
from compare.scene.model import (
    Camera,
    Fog,
    ImageSpec,
    Light,
    LightModel,
    Material,
    ReferenceSettings,
    Scene,
    SceneObject,
    SpectrumSpec,
    Sweep,
)
from compare.scene.obj_scene import import_obj
from compare.scene.schema import (  # noqa: F401 - the bounds, importable from the loader as before
    MAX_COLOUR,
    MAX_FAR_OVER_NEAR,
    MAX_IMAGE_PIXELS,
    MAX_IMAGE_SIDE,
    MAX_LENGTH,
    MAX_LIGHTS,
    MAX_SHININESS,
    MAX_SPOT_EXPONENT,
    MAX_TRIANGLES,
    MIN_FOV_DEG,
    MIN_NEAR,
    REQUIRED,
    SHAPE_KINDS,
    WAVELENGTH_RANGE,
    Field,
)

NAME_RE = re.compile(S.NAME_PATTERN)
# Deepest nesting a scene uses: top level > [[lights]] > a light > spectrum table > its list.
# A value nested deeper is refused before any validator (or repr) walks it.
MAX_DEPTH = 6


class _Ctx:
    """The file being read, for error messages."""

    def __init__(self, file: object, base_dir: Path):
        self.file = file
        self.base_dir = base_dir

    def fail(self, key: str, value: Any, expected: str) -> SceneError:
        return SceneError(f"got {_show(value)}, expected {expected}", file=self.file, key=key)


def _make_repr() -> reprlib.Repr:
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxdict, r.maxstring, r.maxlong, r.maxother = 3, 6, 4, 60, 40, 60
    return r


_REPR = _make_repr()


def _show(value: Any) -> str:
    """A bounded repr of a value from the file (reprlib: nested, long or huge values abbreviated)."""
    try:
        s = _REPR.repr(value)
    except (RecursionError, ValueError):        # ValueError: an int beyond the str-conversion limit
        s = f"<{type(value).__name__}>"
    return s if len(s) <= 80 else s[:77] + "..."


def _fmt(x: float) -> str:
    return f"{x:g}"


# ------------------------------------------------------------------------------------------------
# Scalar and triple validators. Each takes the context, the key path and the raw TOML value.

def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite_float(v: Any) -> float | None:
    """``float(v)`` of a TOML number; None for a non-number, NaN, ±inf, or an integer beyond
    float64's range (a 310-digit TOML integer: ``float`` raises OverflowError)."""
    if not _is_number(v):
        return None
    try:
        x = float(v)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def _number(c: _Ctx, key: str, v: Any, lo: float = -MAX_LENGTH, hi: float = MAX_LENGTH, *,
            lo_open: bool = False, hi_open: bool = False, expected: str | None = None) -> float:
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    exp = expected or f"a finite number in {lb}{_fmt(lo)}, {_fmt(hi)}{rb}"
    x = _finite_float(v)
    if x is None:
        raise c.fail(key, v, exp)
    if x < lo or x > hi or (lo_open and x == lo) or (hi_open and x == hi):
        raise c.fail(key, v, exp)
    return x


def _integer(c: _Ctx, key: str, v: Any, lo: int, hi: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        raise c.fail(key, v, f"an integer in [{lo}, {hi}]")
    return int(v)


def _bool(c: _Ctx, key: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise c.fail(key, v, "true or false")
    return v


def _choice(c: _Ctx, key: str, v: Any, allowed: tuple[str, ...]) -> str:
    if not isinstance(v, str) or v not in allowed:
        raise c.fail(key, v, "one of " + ", ".join(repr(a) for a in allowed))
    return v


def _string(c: _Ctx, key: str, v: Any) -> str:
    if not isinstance(v, str):
        raise c.fail(key, v, "a string")
    return v


def _name(c: _Ctx, key: str, v: Any) -> str:
    if not isinstance(v, str) or not NAME_RE.fullmatch(v):
        raise c.fail(key, v, "a name matching [a-z0-9_-]+")
    return v


def _vec(c: _Ctx, key: str, v: Any, n: int = 3, *, lo: float = -MAX_LENGTH, hi: float = MAX_LENGTH,
         what: str = f"finite numbers in [-{MAX_LENGTH:g}, {MAX_LENGTH:g}]") -> tuple[float, ...]:
    exp = f"a list of {n} {what}"
    if not isinstance(v, list) or len(v) != n:
        raise c.fail(key, v, exp)
    out = []
    for i, x in enumerate(v):
        f = _finite_float(x)
        if f is None or not lo <= f <= hi:
            raise c.fail(f"{key}[{i}]", x, exp)
        out.append(f)
    return tuple(out)


def _point(c: _Ctx, key: str, v: Any) -> tuple[float, float, float]:
    return _vec(c, key, v)  # type: ignore[return-value]


def _direction(c: _Ctx, key: str, v: Any) -> tuple[float, float, float]:
    d = _vec(c, key, v)
    if max(abs(x) for x in d) == 0.0:
        raise c.fail(key, v, "a direction of non-zero length")
    return exact_direction_scale(d)


def exact_direction_scale(d: tuple[float, ...]) -> tuple[float, float, float]:
    """The direction ``d`` scaled by the power of two that puts its largest |component| in [1, 2).

    A power of two scales exactly: the direction is unchanged to the last bit (and a direction
    already in that range, such as (−1, −1, −1), is returned as given), while its length lands in
    [1, 2√3). Every renderer then normalises it without under- or overflow, in float32 too: a
    length of 10⁻³⁰⁰ is 0 in float32 and its square 0 in float64 (``np.linalg.norm``), so such
    a light would silently vanish from both renderers alike (docs/stability.md).

    d : (3,) finite floats, not all zero. Returns (3,) floats, max |component| in [1, 2).
    """
    _, e = math.frexp(max(abs(x) for x in d))      # max|d| = m·2^e with m in [0.5, 1)
    return tuple(math.ldexp(x, 1 - e) for x in d)  # type: ignore[return-value]


def _reflectance(c: _Ctx, key: str, v: Any) -> tuple[float, float, float]:
    return _vec(c, key, v, lo=0.0, hi=MAX_COLOUR,  # type: ignore[return-value]
                what=f"finite numbers in [0, {_fmt(MAX_COLOUR)}] (material colours cannot be negative)")


def _light_colour(c: _Ctx, key: str, v: Any) -> tuple[float, float, float]:
    # Negative light colours are allowed: out-of-gamut lights (a spectral line's linear sRGB) are
    # a stability case.
    return _vec(c, key, v, lo=-MAX_COLOUR, hi=MAX_COLOUR,  # type: ignore[return-value]
                what=f"finite numbers in [-{_fmt(MAX_COLOUR)}, {_fmt(MAX_COLOUR)}]")


def _table(c: _Ctx, key: str, v: Any, allowed: tuple[str, ...], *, what: str = "") -> dict:
    if not isinstance(v, dict):
        raise c.fail(key, v, "a table")
    for k in v:
        if k not in allowed:
            sub = f"{key}.{k}" if key else k
            extra = f" ({what})" if what else ""
            raise SceneError(f"unknown key{extra}; allowed keys: {', '.join(allowed)}",
                             file=c.file, key=sub)
    return v


def _list(c: _Ctx, key: str, v: Any, *, nonempty: bool = False) -> list:
    if not isinstance(v, list) or (nonempty and not v):
        raise c.fail(key, v, "a non-empty list" if nonempty else "a list")
    return v


# ------------------------------------------------------------------------------------------------
# Spectra

def _spectrum(c: _Ctx, key: str, v: Any, role: str) -> SpectrumSpec:
    if isinstance(v, str):
        if v.startswith("mono:"):
            try:
                wl = float(v[5:])
            except ValueError:
                raise c.fail(key, v, "'mono:<wavelength nm>' with a number in [360, 830]") from None
            _number(c, key, wl, *WAVELENGTH_RANGE, expected="'mono:<wavelength nm>' in [360, 830]")
            spec = SpectrumSpec(kind="monochromatic", wavelength_nm=wl)
        elif v:
            spec = SpectrumSpec(kind="named", name=v)
        else:
            raise c.fail(key, v, "a spectrum name, 'mono:<nm>' or a table {wavelengths_nm, values}")
    elif isinstance(v, dict):
        _table(c, key, v, ("wavelengths_nm", "values"))
        for k in ("wavelengths_nm", "values"):
            if k not in v:
                raise SceneError("missing key of a sampled spectrum", file=c.file, key=f"{key}.{k}")
        wl = _list(c, f"{key}.wavelengths_nm", v["wavelengths_nm"], nonempty=True)
        vals = _list(c, f"{key}.values", v["values"], nonempty=True)
        wl_f = tuple(_number(c, f"{key}.wavelengths_nm[{i}]", x, *WAVELENGTH_RANGE) for i, x in enumerate(wl))
        vals_f = tuple(_number(c, f"{key}.values[{i}]", x, 0.0, MAX_COLOUR) for i, x in enumerate(vals))
        if len(wl_f) != len(vals_f) or len(wl_f) < 2:
            raise c.fail(f"{key}.values", vals, f"{len(wl_f)} values (one per wavelength, at least 2)")
        if any(b <= a for a, b in itertools.pairwise(wl_f)):
            raise c.fail(f"{key}.wavelengths_nm", wl, "strictly increasing wavelengths")
        spec = SpectrumSpec(kind="sampled", wavelengths_nm=wl_f, values=vals_f)
    else:
        raise c.fail(key, v, "a spectrum name, 'mono:<nm>' or a table {wavelengths_nm, values}")
    try:
        with np.errstate(all="ignore"):    # a non-finite result is refused below, with its key
            spectra.validate_spectrum(spec, role)
    except InputError as exc:
        raise SceneError(f"got {_show(v)}: {exc}", file=c.file, key=key) from None
    return spec


def _spectral_rgb(c: _Ctx, key: str, v: Any, fn: Callable[[], tuple]) -> tuple[float, float, float]:
    try:
        # Over/underflow in the normalisation (values near 1e-320 or 1e300) gives NaN or Inf,
        # refused below with the key: numpy's own warning would only repeat it without the key.
        with np.errstate(all="ignore"):
            rgb = tuple(float(x) for x in fn())
    except InputError as exc:
        raise SceneError(f"got {_show(v)}: {exc}", file=c.file, key=key) from None
    if len(rgb) != 3 or not all(math.isfinite(x) for x in rgb):
        raise SceneError(f"got {_show(v)}: its linear sRGB is not finite (the spectrum's values are too "
                         "small or too large to normalise in float64)", file=c.file, key=key)
    return rgb  # type: ignore[return-value]


# ------------------------------------------------------------------------------------------------
# Sections

def _positive_vector(c: _Ctx, key: str, f: Field, v: Any) -> tuple[float, ...]:
    out = _vec(c, key, v, f.n, lo=0.0, what=f"finite numbers in (0, {MAX_LENGTH:g}]")
    if min(out) <= 0.0:
        raise c.fail(key, v, f"a list of {f.n} finite numbers > 0")
    return out


def _cutoff(c: _Ctx, key: str, f: Field, v: Any) -> float:
    x = _finite_float(v)
    if x is None or not (0 <= x <= 90 or x == 180):
        raise c.fail(key, v, "a number in [0, 90] or exactly 180")
    return x


#: Schema kind -> its check ``(ctx, key path, schema row, value) -> the checked value``.
_CHECKS: dict[str, Callable[[_Ctx, str, Field, Any], Any]] = {
    "number": lambda c, key, f, v: _number(c, key, v, f.lo, f.hi, lo_open=f.lo_open, hi_open=f.hi_open),
    "integer": lambda c, key, f, v: _integer(c, key, v, int(f.lo), int(f.hi)),
    "bool": lambda c, key, f, v: _bool(c, key, v),
    "choice": lambda c, key, f, v: _choice(c, key, v, f.choices),
    "string": lambda c, key, f, v: _string(c, key, v),
    "name": lambda c, key, f, v: _name(c, key, v),
    "point": lambda c, key, f, v: _point(c, key, v),
    "direction": lambda c, key, f, v: _direction(c, key, v),
    "reflectance": lambda c, key, f, v: _reflectance(c, key, v),
    "light_colour": lambda c, key, f, v: _light_colour(c, key, v),
    "vector": lambda c, key, f, v: _vec(c, key, v, f.n, lo=f.lo, hi=f.hi,
                                        what=f"finite numbers in [{_fmt(f.lo)}, {_fmt(f.hi)}]"),
    "positive_vector": _positive_vector,
    "cutoff": _cutoff,
    "list": lambda c, key, f, v: _values(c, key, v, lambda kk, x: _check(c, kk, f.item, x)),
}


def _check(c: _Ctx, key: str, f: Field, v: Any) -> Any:
    """The value ``v`` of key path ``key`` checked as the schema row ``f`` says."""
    check = _CHECKS.get(f.kind)
    if check is None:
        raise AssertionError(f"schema kind {f.kind!r} of {key} has no check")
    return check(c, key, f, v)


def _fields(c: _Ctx, prefix: str, d: dict, fields: tuple[Field, ...], *, applies: str | None = None,
            skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """Every schema row of ``fields`` (that ``applies`` takes): the file's checked value or the default.

    Spectra and the keys in ``skip`` are the caller's: they depend on other keys.
    """
    out: dict[str, Any] = {}
    for f in fields:
        if f.kind == "spectrum" or f.key in skip or f.key in out or (f.applies and applies not in f.applies):
            continue
        key = f"{prefix}.{f.key}" if prefix else f.key
        if f.key in d:
            out[f.key] = _check(c, key, f, d[f.key])
        elif f.default is REQUIRED:
            raise SceneError("missing key", file=c.file, key=key)
        else:
            out[f.key] = f.default
    return out


def _image(c: _Ctx, d: Any) -> ImageSpec:
    d = _table(c, "image", d, S.keys_for("image"))
    v = _fields(c, "image", d, S.IMAGE)
    if v["width"] * v["height"] > MAX_IMAGE_PIXELS:
        raise c.fail("image", v, f"width*height <= {MAX_IMAGE_PIXELS}")
    return ImageSpec(**v)


def _camera(c: _Ctx, d: Any) -> Camera:
    d = _table(c, "camera", d, S.keys_for("camera"))
    v = _fields(c, "camera", d, S.CAMERA)
    near, far = v["near"], v["far"]
    if not far > near:
        raise c.fail("camera.far", far, f"a number > near ({_fmt(near)})")
    if far > MAX_FAR_OVER_NEAR * near:
        raise c.fail("camera.far", far, f"a number in (near, 2^24 * near] = ({_fmt(near)}, "
                     f"{_fmt(MAX_FAR_OVER_NEAR * near)}] (float32 depth cannot order a deeper frustum)")
    eye, target, up = v["eye"], v["target"], v["up"]
    view = np.subtract(target, eye)
    if float(np.linalg.norm(view)) == 0.0:
        raise c.fail("camera.target", list(target), "a point different from camera.eye")
    cross = float(np.linalg.norm(np.cross(view, up)))
    # Relative threshold: gluLookAt normalises cross(view, up); below ~1e-9 of the product of the
    # lengths the side vector is rounding noise and the camera's roll is undefined.
    if cross <= 1e-9 * float(np.linalg.norm(view)) * float(np.linalg.norm(up)):
        raise c.fail("camera.up", list(up), "a direction not parallel to target - eye")
    return Camera(**v)


def _light_model(c: _Ctx, d: Any) -> LightModel:
    d = _table(c, "light_model", d, S.keys_for("light_model"))
    return LightModel(**_fields(c, "light_model", d, S.LIGHT_MODEL))


def _light(c: _Ctx, i: int, d: Any) -> tuple[Light, set[str]]:
    key = f"lights[{i}]"
    if not isinstance(d, dict):
        raise c.fail(key, d, "a table")
    kind = _check(c, f"{key}.kind", S.field("lights", "kind"), d.get("kind", S.default("lights", "kind")))
    _table(c, key, d, S.keys_for("lights", kind), what=f"not used by a {kind} light")
    k = lambda name: f"{key}.{name}"
    kw = _fields(c, key, d, S.LIGHT, applies=kind, skip=("luminance",))
    colour_keys = {n for n in ("ambient", "diffuse", "specular") if n in d}
    if kind != "directional" and max(kw["attenuation"]) <= 0.0:
        raise c.fail(k("attenuation"), list(kw["attenuation"]), "k0, k1, k2 >= 0, not all zero")
    if "luminance" in d and "spectrum" not in d:
        raise c.fail(k("luminance"), d["luminance"], "no luminance without a spectrum (it scales the spectrum)")
    if "spectrum" in d:
        for name in ("diffuse", "specular"):
            if name in d:
                raise c.fail(k(name), d[name], "no diffuse/specular colour on a light with a spectrum "
                             "(they are derived from the spectrum)")
        spec = _spectrum(c, k("spectrum"), d["spectrum"], "emission")
        lum = _fields(c, key, d, S.LIGHT, applies=kind)["luminance"]
        rgb = _spectral_rgb(c, k("spectrum"), d["spectrum"], lambda: spectra.emission_linear_srgb(spec, lum))
        kw.update(spectrum=spec, luminance=lum, diffuse=rgb, specular=rgb)
    return Light(**kw), colour_keys


def _material(c: _Ctx, i: int, d: Any) -> tuple[Material, set[str]]:
    key = f"materials[{i}]"
    d = _table(c, key, d, S.keys_for("materials"))
    if "name" not in d:
        raise SceneError("missing key: every material needs a name", file=c.file, key=f"{key}.name")
    kw = _fields(c, key, d, S.MATERIAL)
    colour_keys = {n for n in ("ambient", "diffuse", "specular", "emission") if n in d}
    if "reflectance_spectrum" in d:
        for name in ("ambient", "diffuse"):
            if name in d:
                raise c.fail(f"{key}.{name}", d[name], "no ambient/diffuse on a material with a "
                             "reflectance_spectrum (they are derived from the spectrum)")
        rk = f"{key}.reflectance_spectrum"
        spec = _spectrum(c, rk, d["reflectance_spectrum"], "reflectance")
        rgb = _spectral_rgb(c, rk, d["reflectance_spectrum"], lambda: spectra.reflectance_linear_srgb(spec))
        kw.update(reflectance_spectrum=spec, ambient=rgb, diffuse=rgb)
    return Material(**kw), colour_keys


def _object(c: _Ctx, i: int, d: Any, materials: set[str]) -> SceneObject:
    key = f"objects[{i}]"
    if not isinstance(d, dict):
        raise c.fail(key, d, "a table")
    if "shape" not in d:
        raise SceneError("missing key; allowed shapes: " + ", ".join(SHAPE_KINDS), file=c.file,
                         key=f"{key}.shape")
    shape = _check(c, f"{key}.shape", S.field("objects", "shape"), d["shape"])
    _table(c, key, d, S.keys_for("objects") + S.keys_for("shapes", shape), what=f"not a parameter of a {shape}")
    k = lambda name: f"{key}.{name}"
    kw = _fields(c, key, d, S.OBJECT, skip=("name",))
    kw["name"] = _name(c, k("name"), d["name"]) if "name" in d else f"{shape}{i}"
    if kw["material"] not in materials:
        raise c.fail(k("material"), kw["material"], "the name of a [[materials]] entry or 'default' "
                     f"(defined: {', '.join(sorted(materials))})")
    if shape == "mesh" and "file" not in d:
        raise SceneError("missing key: a mesh needs file = \"<path>.ply|.obj\"", file=c.file, key=k("file"))
    kw.update(_fields(c, key, d, S.SHAPE, applies=shape, skip=("file",)))
    if shape == "plane":
        # A plane is a square in its local XZ plane: size = [sx, sz], stored as (sx, 0, sz).
        sx, sz = kw["size"]
        kw["size"] = (sx, 0.0, sz)
    if shape == "torus" and not kw["minor_radius"] < kw["major_radius"]:
        raise c.fail(k("minor_radius"), kw["minor_radius"],
                     f"a number in (0, major_radius = {_fmt(kw['major_radius'])}) (a ring torus)")
    if shape == "mesh":
        kw["file"] = _mesh_file(c, k("file"), d["file"])
        _mesh_part(c, key, kw)
    return SceneObject(**kw)


def _mesh_part(c: _Ctx, key: str, kw: dict) -> None:
    """``group``/``usemtl`` are OBJ-only and must select at least one face of the file."""
    group, usemtl = kw.get("group"), kw.get("usemtl")
    if group is None and usemtl is None:
        return
    which = "group" if group is not None else "usemtl"
    if kw["file"].suffix.lower() != ".obj":
        raise c.fail(f"{key}.{which}", kw[which], "no group/usemtl on a PLY mesh (OBJ files only)")
    md = default_cache().mesh_file(kw["file"], file=c.file, key=f"{key}.file")
    if not md.part_faces(group, usemtl).any():
        have = sorted({g if which == "group" else str(m) for g, m in md.parts})
        raise c.fail(f"{key}.{which}", kw[which], f"a {which} of {kw['file'].name} that holds faces "
                     f"(it has: {', '.join(have[:12])}{', ...' if len(have) > 12 else ''})")


def _mesh_file(c: _Ctx, key: str, v: Any) -> Path:
    """The mesh path, checked before the reader opens it, then parsed (a bad mesh fails at load)."""
    rel = _string(c, key, v)
    files.check_path_length(Path(rel), what="mesh file", file=c.file, key=key)
    path = c.base_dir / rel
    # Parse now so a missing or corrupt file fails at load, before any output is written. The
    # path is checked first (length, kind, size; a PLY's header): the reader must never open
    # a FIFO, a device or a directory, nor allocate what a lying header claims. The parsed mesh
    # stays in the process-wide geometry cache: the renders that follow do not parse it again.
    if path.suffix.lower() in (".ply", ".obj"):
        files.regular_file(path, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=c.file, key=key)
        if path.suffix.lower() == ".ply":
            meshfile.check_ply_header(path, file=c.file, key=key)
    with np.errstate(all="ignore"):    # non-finite coordinates are refused by the reader itself
        default_cache().mesh_file(path, file=c.file, key=key)
    return path


def _fog(c: _Ctx, d: Any) -> Fog:
    d = _table(c, "fog", d, S.keys_for("fog"))
    if "mode" not in d:
        raise SceneError("missing key: a [fog] table needs mode = 'none' | 'linear' | 'exp' | 'exp2'",
                         file=c.file, key="fog.mode")
    fog = Fog(**_fields(c, "fog", d, S.FOG))
    if fog.end < fog.start:
        raise c.fail("fog.end", d.get("end", fog.end), f"a number >= start ({_fmt(fog.start)}); equal is allowed")
    return fog


def _values(c: _Ctx, key: str, v: Any, convert: Callable[[str, Any], Any]) -> tuple:
    lst = _list(c, key, v, nonempty=True)
    out = tuple(convert(f"{key}[{i}]", x) for i, x in enumerate(lst))
    if len(set(out)) != len(out):
        raise c.fail(key, v, "a list without repeated values")
    return out


def _sweep(c: _Ctx, d: Any, objects: list[SceneObject]) -> Sweep:
    d = _table(c, "sweep", d, S.keys_for("sweep"))
    # A swept tessellation applies to every object: its lower bound is the strictest object's.
    lo, hi = S.tessellation_range([o.shape for o in objects])
    rows = tuple(replace(f, item=replace(f.item, lo=lo, hi=hi)) if f.key == "tessellation" and f.item else f
                 for f in S.SWEEP)
    return Sweep(**_fields(c, "sweep", d, rows))


def _reference(c: _Ctx, d: Any) -> ReferenceSettings:
    d = _table(c, "reference", d, S.keys_for("reference"))
    return ReferenceSettings(**_fields(c, "reference", d, S.REFERENCE))


def _check_triangles(c: _Ctx, objects: list[SceneObject], sweep: Sweep) -> None:
    """Refuse scenes whose tessellated meshes would exhaust memory (like a 10^5 x 10^5 image)."""

    def total(t: int | None) -> tuple[int, int]:
        n = 0
        for i, o in enumerate(objects):
            if o.shape == "mesh":
                md = default_cache().mesh_file(o.file)                     # parsed once, at _object
                n += int(md.part_faces(o.group, o.usemtl).sum())
            else:
                n += triangle_count(o.shape, o.tessellation if t is None else t)
            if n > MAX_TRIANGLES:
                return n, i
        return n, -1

    n, i = total(None)
    if i >= 0:
        raise c.fail(f"objects[{i}].tessellation", objects[i].tessellation,
                     f"a tessellation that keeps the scene under {MAX_TRIANGLES} triangles (reached {n})")
    if sweep.tessellation:
        n, i = total(max(sweep.tessellation))
        if i >= 0:
            raise c.fail("sweep.tessellation", list(sweep.tessellation),
                         f"values that keep the scene under {MAX_TRIANGLES} triangles (the largest reaches {n})")


def _decode(rgb: tuple[float, ...]) -> tuple[float, float, float]:
    return tuple(float(x) for x in srgb_decode(np.asarray(rgb, dtype=np.float64)))  # type: ignore[return-value]


def _decode_fields(obj: Any, names: set[str] | tuple[str, ...]) -> Any:
    from dataclasses import replace
    return replace(obj, **{n: _decode(getattr(obj, n)) for n in names})


# ------------------------------------------------------------------------------------------------
# Entry points

def _check_depth(c: _Ctx, data: dict) -> None:
    """Refuse values nested deeper than :data:`MAX_DEPTH` (iteratively: no recursion to exhaust)."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        v, key, depth = stack.pop()
        if isinstance(v, dict):
            items = [(f"{key}.{k}" if key else str(k), x) for k, x in v.items()]
        elif isinstance(v, list):
            items = [(f"{key}[{i}]", x) for i, x in enumerate(v)]
        else:
            continue
        if depth >= MAX_DEPTH:
            raise SceneError(f"nested more than {MAX_DEPTH} levels deep; no scene field nests deeper",
                             file=c.file, key=key)
        stack.extend((x, k, depth + 1) for k, x in items)


def _build(data: dict, c: _Ctx, default_name: str | None) -> Scene:
    _table(c, "", data, S.TOP_KEYS)
    if "name" in data:
        name = _name(c, "name", data["name"])
    elif default_name is not None and NAME_RE.fullmatch(default_name):
        name = default_name
    else:
        raise SceneError(f"missing key (the file name {_show(default_name)} is not a valid default); "
                         f"expected a name matching {S.NAME_PATTERN}", file=c.file, key="name")
    top = _fields(c, "", data, S.TOP, skip=("name",))
    srgb = top["colors"] == "srgb"
    background = top["background"]
    image = _image(c, data.get("image", {}))
    camera = _camera(c, data.get("camera", {}))
    light_model = _light_model(c, data.get("light_model", {}))

    lights = []
    raw_lights = _list(c, "lights", data.get("lights", []))
    if len(raw_lights) > MAX_LIGHTS:
        raise c.fail("lights", f"{len(raw_lights)} lights", f"at most {MAX_LIGHTS} lights (GL_MAX_LIGHTS)")
    for i, d in enumerate(raw_lights):
        light, ck = _light(c, i, d)
        lights.append(_decode_fields(light, ck) if srgb else light)

    materials = []
    seen: set[str] = set()
    for i, d in enumerate(_list(c, "materials", data.get("materials", []))):
        mat, ck = _material(c, i, d)
        if mat.name in seen:
            raise c.fail(f"materials[{i}].name", mat.name, "a name not used by another material")
        seen.add(mat.name)
        materials.append(_decode_fields(mat, ck) if srgb else mat)
    if "default" not in seen:
        materials.append(Material())          # OpenGL's default material
        seen.add("default")

    objects = []
    names: set[str] = set()
    for i, d in enumerate(_list(c, "objects", data.get("objects", []))):
        obj = _object(c, i, d, seen)
        if obj.name in names:
            raise c.fail(f"objects[{i}].name", obj.name, "a name not used by another object")
        names.add(obj.name)
        objects.append(_decode_fields(obj, ("color",)) if srgb and obj.color is not None else obj)

    for i, li in enumerate(lights):
        if li.stands_for and li.stands_for not in names:
            raise c.fail(f"lights[{i}].stands_for", li.stands_for,
                         f"the name of an object (defined: {', '.join(sorted(names)) or 'none'})")
    fog = _fog(c, data["fog"]) if "fog" in data else Fog()
    sweep = _sweep(c, data.get("sweep", {}), objects)
    _check_triangles(c, objects, sweep)
    reference = _reference(c, data.get("reference", {}))

    if srgb:
        background = _decode(background)
        light_model = _decode_fields(light_model, ("ambient",))
        fog = _decode_fields(fog, ("color",))

    return Scene(name=name, description=top["description"], colors=top["colors"], background=background,
                 image=image, camera=camera, light_model=light_model, lights=tuple(lights),
                 materials=tuple(materials), objects=tuple(objects), fog=fog, sweep=sweep, reference=reference,
                 source=c.file if isinstance(c.file, Path) else None)


def loads_scene(text: str, source: str | Path | None = None, *, base_dir: str | Path | None = None) -> Scene:
    """Parse and validate a scene from TOML text.

    Parameters
    ----------
    text
        The TOML document.
    source
        Where it came from, for messages and as the default ``name`` (its stem) and the base of
        relative mesh paths; ``None`` for text with no file ("<string>", paths relative to
        ``base_dir`` or the working directory).
    base_dir
        Directory relative mesh paths are resolved against (default: the source's folder).

    Raises
    ------
    SceneError
        The first invalid field: ``"<file>: <keypath>: got <value>, expected <range>"``.
    """
    file: object = Path(source) if source is not None else "<string>"
    if base_dir is None:
        base_dir = Path(source).parent if source is not None else Path(".")
    c = _Ctx(file, Path(base_dir))
    if not isinstance(text, str):
        raise SceneError(f"got {type(text).__name__}, expected TOML text (str)", file=file)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"malformed TOML: {exc}", file=file) from None
    except ValueError as exc:
        # tomllib converts integer literals with int(): one over 4300 digits hits CPython's limit
        # on int/str conversion (CVE-2020-10735) and raises a plain ValueError without a position
        long = re.search(r"[0-9_]{4301,}", text)
        if long is None:
            raise SceneError(f"malformed TOML: {exc}", file=file) from None
        line = text.count("\n", 0, long.start()) + 1
        raise SceneError(f"malformed TOML: line {line}: a number literal of {len(long.group())} digits, "
                         "expected at most 4300 digits (Python's limit on integer conversion)",
                         file=file) from None
    except RecursionError:
        raise SceneError(f"malformed TOML: arrays or tables nested too deeply to parse; a scene nests at "
                         f"most {MAX_DEPTH} levels", file=file) from None
    _check_depth(c, data)
    default_name = Path(source).stem if source is not None else None
    return _build(data, c, default_name)


def scene_document(data: dict, source: Path, *, base_dir: Path | None = None) -> Scene:
    """Validate a scene given as the parsed form of a TOML file (what an importer builds)."""
    c = _Ctx(source, Path(base_dir) if base_dir is not None else source.parent)
    _check_depth(c, data)
    return _build(data, c, source.stem)


def load_scene(path: str | Path) -> Scene:
    """Load, validate and return the scene in the TOML (or Wavefront OBJ) file ``path``.

    A ``.obj`` file is imported with its MTL materials by :mod:`compare.scene.obj_scene` (the
    defaults it chooses are in the scene's description).

    Raises
    ------
    SceneError
        The file is missing, unreadable, not UTF-8, malformed TOML, or a field is invalid; the
        message names the file, the key path, the value and the allowed range.
    """
    p = Path(path)
    if p.suffix.lower() == ".obj":
        return scene_document(import_obj(p).document, p)
    raw = files.read_bytes(p, what="scene file", max_bytes=files.MAX_SCENE_BYTES)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"not UTF-8 text (byte {exc.start}): TOML files are UTF-8", file=p) from None
    return loads_scene(text, p)
