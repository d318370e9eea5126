"""Write the translated scene as a Mitsuba 3 XML file, to open the same scene in Mitsuba itself.

The XML is generated from the headline's :class:`~compare.reference.translate.Plan` (the
headline translation, its ambient environment dropped in a closed scene as the ``global`` step
drops it) with stock Mitsuba integrators: ``path`` where :func:`compare.reference.render_reference`
path-traces with the project's ``ladder_path`` (an estimator of the same image, faster to
converge, tested against ``path``), ``volpath`` for fog. Three more differences, each written
into the file as a comment:

-   Meshes are written beside the XML as binary PLY files (``meshes/object_<i>.ply``, positions
    and the heuristic's vertex normals) and loaded with Mitsuba's ``ply`` plugin.
-   The OpenGL spot profile is a Python plugin (``glspot``) that stock Mitsuba lacks. By default
    it is written as Mitsuba's native ``spot`` with the same cutoff and a linear ramp through
    the cos^e half-intensity angle (``beam_width = 2·θ½ − cutoff``, θ½ = acos(0.5^(1/e)));
    ``exact_spot=True`` keeps ``glspot`` (then register it first:
    ``compare.reference.spot.register_glspot(mi)``).
-   The background colour is composited by the comparator after rendering; the XML has none.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from compare.core.errors import InputError
from compare.core.imageio import atomic_write_text
from compare.reference.steps import without_computed_ambient
from compare.reference.translate import TRANSLATION_VERSION, look_at_matrix, plan_scene
from compare.scene.model import Scene

TAGS = {
    "perspective": "sensor", "hdrfilm": "film", "ldsampler": "sampler", "multijitter": "sampler",
    "independent": "sampler", "box": "rfilter",
    "direct": "integrator", "path": "integrator", "volpath": "integrator",
    "directional": "emitter", "point": "emitter", "spot": "emitter", "glspot": "emitter",
    "constant": "emitter", "area": "emitter",
    "sphere": "shape", "cube": "shape", "ply": "shape",
    "diffuse": "bsdf", "blendbsdf": "bsdf", "roughconductor": "bsdf", "twosided": "bsdf",
    "null": "bsdf", "roughplastic": "bsdf", "homogeneous": "medium", "isotropic": "phase", "hg": "phase",
}
POINT_KEYS = ("position", "center")


def _num(x: float) -> str:
    return repr(float(x))


def spot_as_native(em: dict) -> tuple[dict, str]:
    """Mitsuba ``spot`` approximating a ``glspot`` (same cutoff, same half-intensity angle)."""
    e, cutoff = float(em["exponent"]), float(em["cutoff_deg"])
    if e <= 0:
        beam = cutoff
    else:
        half = math.degrees(math.acos(0.5 ** (1.0 / e)))
        beam = min(max(2.0 * half - cutoff, 0.0), cutoff)
    pos = np.asarray(em["position"], dtype=np.float64)
    axis = np.asarray(em["axis"], dtype=np.float64)
    up = np.array([0.0, 1.0, 0.0]) if abs(axis[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    m = look_at_matrix(pos, pos + axis, up)
    note = (f"glspot (cos^{e:g} profile, hard cutoff {cutoff:g} deg) written as Mitsuba's linear "
            f"spot: cutoff {cutoff:g} deg, beam_width {beam:.4g} deg (same half-intensity angle)")
    return ({"type": "spot", "cutoff_angle": cutoff, "beam_width": beam,
             "to_world": {"__transform__": m.tolist()}, "intensity": em["intensity"]}, note)


def _write_ply(path: Path, positions: np.ndarray, normals: np.ndarray | None, faces: np.ndarray) -> None:
    from plyfile import PlyData, PlyElement
    names = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    if normals is not None:
        names += [("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
    v = np.empty(len(positions), dtype=names)
    v["x"], v["y"], v["z"] = positions.T.astype(np.float32)
    if normals is not None:
        v["nx"], v["ny"], v["nz"] = np.asarray(normals).T.astype(np.float32)
    f = np.empty(len(faces), dtype=[("vertex_indices", "i4", (3,))])
    f["vertex_indices"] = faces.astype(np.int32)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(f, "face")]).write(str(tmp))
    tmp.replace(path)


def comment_text(text: str) -> str:
    """``text`` made legal inside an XML comment: XML 1.0 (section 2.5) forbids ``--`` in a
    comment and a ``-`` right before its closing ``-->``, so each ``--`` gets a space between its
    dashes and a trailing ``-`` a space after it."""
    while "--" in text:
        text = text.replace("--", "- -")
    return text + " " if text.endswith("-") else text


class _Writer:
    def __init__(self, out_dir: Path, exact_spot: bool):
        self.out_dir = out_dir
        self.exact_spot = exact_spot
        self.lines: list[str] = []
        self.notes: list[str] = []

    def emit(self, depth: int, text: str) -> None:
        self.lines.append("    " * depth + text)

    def comment(self, depth: int, text: str) -> None:
        """An XML comment of ``text``, which may hold anything a scene name or note holds."""
        self.emit(depth, f"<!-- {comment_text(text)} -->")

    def value(self, depth: int, name: str, v: Any) -> None:
        n = quoteattr(name)
        if isinstance(v, dict):
            self.obj(depth, name, v)
        elif isinstance(v, bool):
            self.emit(depth, f'<boolean name={n} value="{str(v).lower()}"/>')
        elif isinstance(v, int):
            self.emit(depth, f'<integer name={n} value="{v}"/>')
        elif isinstance(v, float):
            self.emit(depth, f'<float name={n} value="{_num(v)}"/>')
        elif isinstance(v, str):
            self.emit(depth, f"<string name={n} value={quoteattr(v)}/>")
        elif isinstance(v, (list, tuple)) and len(v) == 3:
            tag = "point" if name in POINT_KEYS else "vector"
            self.emit(depth, f'<{tag} name={n} value="{", ".join(_num(c) for c in v)}"/>')
        else:
            raise InputError(f"export: cannot write parameter {name!r} = {v!r}")

    def obj(self, depth: int, name: str | None, d: dict, ident: str | None = None) -> None:
        """One plugin dict as XML: a transform, a reference, a colour or spectrum value, a mesh
        written as PLY, or a plugin element with its parameters."""
        t = d.get("type")
        attr = (f" name={quoteattr(name)}" if name else "") + (f" id={quoteattr(ident)}" if ident else "")
        if "__transform__" in d:
            self._transform(depth, attr, d["__transform__"])
        elif t == "ref":
            self.emit(depth, f"<ref{attr} id={quoteattr(d['id'])}/>" if name else f"<ref id={quoteattr(d['id'])}/>")
        elif t == "rgb":
            self.emit(depth, f'<rgb{attr} value="{", ".join(_num(c) for c in d["value"])}"/>')
        elif t == "irregular":
            self._spectrum(depth, attr, d)
        elif t == "__mesh__":
            self._mesh(depth, attr, ident or name, d)
        else:
            if t == "glspot" and not self.exact_spot:
                d, note = spot_as_native(d)
                self.notes.append(note)
                self.comment(depth, note)
                t = "spot"
            self._plugin(depth, attr, t, d)

    def _transform(self, depth: int, attr: str, matrix) -> None:
        m = np.asarray(matrix, dtype=np.float64)
        self.emit(depth, f"<transform{attr}>")
        self.emit(depth + 1, f'<matrix value="{" ".join(_num(x) for x in m.ravel())}"/>')
        self.emit(depth, "</transform>")

    def _spectrum(self, depth: int, attr: str, d: dict) -> None:
        wl = [float(x) for x in d["wavelengths"].split(",")]
        vals = [float(x) for x in d["values"].split(",")]
        pairs = ", ".join(f"{w:g}:{_num(v)}" for w, v in zip(wl, vals))
        self.emit(depth, f'<spectrum{attr} value="{pairs}"/>')

    def _mesh(self, depth: int, attr: str, stem: str, d: dict) -> None:
        rel = Path("meshes") / f"{stem}.ply"
        _write_ply(self.out_dir / rel, np.asarray(d["positions"]), d.get("normals"), np.asarray(d["faces"]))
        self.emit(depth, f'<shape type="ply"{attr}>')
        self.emit(depth + 1, f'<string name="filename" value="{rel.as_posix()}"/>')
        if d.get("normals") is None:
            self.emit(depth + 1, '<boolean name="face_normals" value="true"/>')
        for k, v in d.items():
            if k in ("interior", "exterior"):
                self.value(depth + 1, k, v)
            elif k in ("bsdf", "emitter"):
                self.obj(depth + 1, None, v)
        self.emit(depth, "</shape>")

    def _plugin(self, depth: int, attr: str, t: str, d: dict) -> None:
        tag = TAGS.get(t)
        if tag is None:
            raise InputError(f"export: no XML tag for plugin type {t!r}")
        self.emit(depth, f'<{tag} type="{t}"{attr}>')
        for k, v in d.items():
            if k == "type":
                continue
            # Nested plugins are unnamed in Mitsuba XML except where the parent needs the name.
            if isinstance(v, dict) and v.get("type") == "ref" and k == "medium":
                self.emit(depth + 1, f"<ref id={quoteattr(v['id'])}/>")
            elif isinstance(v, dict) and v.get("type") in TAGS:
                self.obj(depth + 1, None, v)
            else:
                self.value(depth + 1, k, v)
        self.emit(depth, f"</{tag}>")


def export_mitsuba_xml(scene: Scene, out_dir: str | Path, *, spp: int = 256,
                       exact_spot: bool = False, tessellation: int | None = None) -> Path:
    """Write ``<out_dir>/scene.xml`` (+ ``meshes/*.ply``) for ``scene``; return the XML path.

    Parameters
    ----------
    scene
        The scene.
    out_dir
        Target folder (created).
    spp
        The sampler's sample count (``ldsampler``: a power of 4).
    exact_spot
        Keep the ``glspot`` plugin instead of approximating it by Mitsuba's ``spot``.
    tessellation
        As for :func:`compare.reference.render_reference`.
    """
    if not isinstance(spp, int) or spp < 1:
        raise InputError(f"export: spp = {spp!r} must be a positive integer")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # the headline's stock estimator: in a closed scene the ambient environment stood for the
    # interreflection the path tracer computes, so it is dropped there as in the headline
    plan = without_computed_ambient(scene, plan_scene(scene, tessellation=tessellation))
    w = _Writer(out, exact_spot)
    w.emit(0, '<scene version="3.0.0">')
    w.comment(1, f"scene {scene.name!r}, compare translation version {TRANSLATION_VERSION}; "
                 "render with a spectral variant (e.g. llvm_ad_spectral)")
    if any(c != 0 for c in plan.background_rgb) or plan.compositing != "none":
        w.comment(1, f"the comparator composites background {list(plan.background_rgb)} behind "
                     f"the objects ({plan.compositing}); the ambient environment is hidden there")
    d = dict(plan.scene_dict)
    d.pop("type")
    d["sensor"] = dict(d["sensor"], sampler=dict(d["sensor"]["sampler"], sample_count=int(spp)))
    # Media first: shapes and the sensor refer to them by id.
    for key in sorted(d, key=lambda k: 0 if d[k].get("type") == "homogeneous" else 1):
        w.obj(1, None, d[key], ident=key)
    w.emit(0, "</scene>")
    path = out / "scene.xml"
    atomic_write_text(path, "\n".join(w.lines) + "\n")
    return path
