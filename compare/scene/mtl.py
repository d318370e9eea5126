"""Wavefront MTL material libraries: the Phong terms an OpenGL material has, each checked.

The statements are those of Wavefront's *Advanced Visualizer* manual, appendix B1 ("Material
Library File (.mtl)"): ``newmtl name``, the colours ``Ka`` (ambient), ``Kd`` (diffuse), ``Ks``
(specular) and the common extension ``Ke`` (emission), each ``r g b`` (one value means grey),
the specular exponent ``Ns``, the dissolve ``d`` / transparency ``Tr``, and the illumination
model ``illum`` (0: colour only, 1: diffuse, 2: diffuse and specular; 3-10 add ray-traced
reflection, refraction or transparency). A library is small, so it is read line by line.

Terms the comparator cannot draw (textures ``map_*``, ``bump``, ``disp``, ``refl``, ``Ni``,
``Tf``, ``sharpness``, the PBR extension ``Pr``/``Pm``/...) are kept as the list of what was left
out; a colour written as ``spectral`` or ``xyz``, a number that is not finite or a negative
colour raises :class:`MtlError` naming the line and the statement.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

#: Statements read past (recorded as left out): textures, options, the PBR extension, ...
LEFT_OUT = frozenset({"Ni", "Tf", "sharpness", "map_Ka", "map_Kd", "map_Ks", "map_Ke", "map_Ns", "map_d",
                      "map_Tr", "map_bump", "map_Bump", "bump", "disp", "decal", "refl", "map_refl", "Pr",
                      "Pm", "Ps", "Pc", "Pcr", "aniso", "anisor", "map_Pr", "map_Pm", "map_Ps", "norm",
                      "map_Pc", "map_Pcr", "map_aniso", "map_anisor", "map_norm", "map_RMA", "map_ORM",
                      "map_disp", "map_Ni", "map_Pe", "Pe", "Ns_map", "Kt", "map_Kt", "Km"})
COLOURS = ("Ka", "Kd", "Ks", "Ke")


class MtlError(ValueError):
    """A malformed MTL statement: ``line`` (1-based) and the statement keyword ``key``."""

    def __init__(self, message: str, *, line: int | None = None, key: str | None = None):
        self.line, self.key = line, key
        where = f"line {line}: " if line is not None else ""
        super().__init__(f"{where}{key + ': ' if key else ''}{message}")


@dataclass
class MtlMaterial:
    """One ``newmtl`` entry as written (None: the statement is absent).

    Colours are ``(r, g, b)`` floats >= 0, as the file writes them (linear, as renderers read
    MTL); ``shininess`` is ``Ns``; ``opacity`` is ``d`` (or 1 - ``Tr``); ``left_out`` names the
    statements read past.
    """

    name: str
    line: int
    Ka: tuple[float, float, float] | None = None
    Kd: tuple[float, float, float] | None = None
    Ks: tuple[float, float, float] | None = None
    Ke: tuple[float, float, float] | None = None
    shininess: float | None = None
    opacity: float | None = None
    illum: int | None = None
    left_out: list[str] = field(default_factory=list)


def _number(tok: str, line: int, key: str) -> float:
    try:
        x = float(tok)
    except ValueError:
        raise MtlError(f"{tok[:40]!r} is not a number", line=line, key=key) from None
    if not math.isfinite(x):
        raise MtlError(f"{tok!r}, expected a finite number", line=line, key=key)
    return x


def _colour(args: list[str], line: int, key: str) -> tuple[float, float, float]:
    if args and args[0] in ("spectral", "xyz"):
        raise MtlError(f"'{key} {args[0]} ...' is not supported, expected 'r g b'", line=line, key=key)
    if len(args) not in (1, 3):
        raise MtlError(f"{len(args)} values, expected 'r g b' (or one value for grey)", line=line, key=key)
    rgb = [_number(a, line, key) for a in args]
    if min(rgb) < 0:
        raise MtlError(f"{' '.join(args)}: a negative colour, expected values >= 0", line=line, key=key)
    return tuple(rgb * 3 if len(rgb) == 1 else rgb)  # type: ignore[return-value]


def _apply(mat: MtlMaterial, key: str, args: list[str], line: int) -> None:
    if key in COLOURS:
        setattr(mat, key, _colour(args, line, key))
    elif key == "Ns":
        mat.shininess = _one(args, line, key, 0.0)
    elif key == "d":
        mat.opacity = _one([a for a in args if a != "-halo"], line, key, 0.0, 1.0)
    elif key == "Tr":
        mat.opacity = 1.0 - _one(args, line, key, 0.0, 1.0)
    elif key == "illum":
        x = _one(args, line, key, 0.0, 10.0)
        if x != int(x):
            raise MtlError(f"{args[0]!r}, expected an integer 0..10", line=line, key=key)
        mat.illum = int(x)
    elif key in LEFT_OUT or key.startswith("map_"):
        if key not in mat.left_out:
            mat.left_out.append(key)
    else:
        raise MtlError(f"unknown statement {key[:40]!r} (allowed: newmtl, Ka, Kd, Ks, Ke, Ns, d, Tr, illum "
                       "and the texture/PBR statements, which are read past)", line=line)


def _one(args: list[str], line: int, key: str, lo: float, hi: float = math.inf) -> float:
    if len(args) != 1:
        raise MtlError(f"{len(args)} values, expected one number", line=line, key=key)
    x = _number(args[0], line, key)
    if not lo <= x <= hi:
        raise MtlError(f"{x:g}, expected a number in [{lo:g}, {hi:g}]", line=line, key=key)
    return x


def parse_mtl(data: bytes) -> dict[str, MtlMaterial]:
    """The materials of an MTL library by name (UTF-8, an optional byte-order mark).

    Raises
    ------
    MtlError
        A malformed statement (its line), a statement before any ``newmtl``, a name defined twice.
    """
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MtlError(f"not UTF-8 text (byte {exc.start})") from None
    out: dict[str, MtlMaterial] = {}
    cur: MtlMaterial | None = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        key, args = words[0], words[1:]
        if key == "newmtl":
            name = " ".join(args)
            if not name:
                raise MtlError("a material needs a name", line=lineno, key=key)
            if name in out:
                raise MtlError(f"{name[:40]!r} is defined twice (first on line {out[name].line})",
                               line=lineno, key=key)
            cur = out[name] = MtlMaterial(name, lineno)
        elif cur is None:
            raise MtlError("a statement before any 'newmtl'", line=lineno, key=key)
        else:
            _apply(cur, key, args, lineno)
    return out


def split_names(statement: str) -> list[str]:
    """File names of an ``mtllib`` statement: separated by whitespace, ``\\ `` escaping a space."""
    return [n.replace("\\ ", " ") for n in re.split(r"(?<!\\)\s+", statement.strip()) if n]
