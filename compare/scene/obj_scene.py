"""A Wavefront OBJ file with its MTL library as a scene: what a model viewer would show.

:func:`import_obj` builds the scene *document* (the parsed form of a TOML scene file) and the
notes that say what it chose and what it left out; :func:`compare.scene.load.load_scene` validates
it with the TOML loader's own checks (:func:`compare.scene.load.scene_document`), and :func:`obj_scene_toml`
writes it as an editable TOML file that keeps pointing at the OBJ. Both routes give the same
:class:`~compare.scene.model.Scene`.

The mapping (each rule recorded in the scene's description when it applies):

-   every (``g``/``o`` name, ``usemtl``) part of the file becomes one mesh object selecting its
    faces (``group``, ``usemtl``); names are made lowercase ``[a-z0-9_-]`` and unique;
-   MTL ``Ka``, ``Kd``, ``Ks``, ``Ke``, ``Ns`` become the material's ambient, diffuse, specular,
    emission and shininess (MTL colours are read as linear RGB, as renderers do); a term the MTL
    omits takes OpenGL's default; ``illum 0`` (colour only, no lighting) is drawn as emission
    ``Kd``; ``illum 1`` drops the specular term; ``illum`` 3-10 (ray-traced reflection and
    transparency), ``d``/``Tr`` < opaque and texture maps are left out, each named;
-   an emissive surface is an area emitter in the reference (the translation's rule for
    ``Ke``). OpenGL emission lights nothing else, so for the heuristic each emissive part also
    gets a **spot light at its area centroid, aimed along its mean normal, exponent 1, cutoff
    90°, attenuation 1/d²**, diffuse = specular = ``Ke·A/π`` where A is its area projected on
    that normal. That is the far field of a Lambertian emitter of radiance ``Ke`` exactly:
    its radiant intensity is ``I(θ) = Ke·A·cos θ``, and a Lambertian surface (BRDF ``Kd/π``) at
    distance d receives ``Kd·Ke·A·cos θ_e·cos θ/(π·d²)`` — OpenGL's ``Kd·Ld·spot·cos θ/d²``
    with the values above. Near the emitter (d comparable to its size) the two differ: that
    difference is part of what the comparison measures. The light has ``stands_for`` set, so the
    reference skips it and renders the area emitter instead;
-   with no emissive surface, one directional light travelling along the view direction (a
    viewer's headlight);
-   the camera looks down -Z at the centre of the bounding box from the distance where the
    bounding sphere fits the vertical field of view (40°), ``near``/``far`` bracket the sphere;
    the image is the schema's default size.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.core.errors import SceneError
from compare.scene import files
from compare.scene import schema as S
from compare.scene.geometry_cache import default_cache
from compare.scene.meshfile import MeshData
from compare.scene.mtl import MtlError, parse_mtl, split_names


@dataclass(frozen=True)
class ImportedScene:
    """An OBJ scene: ``document`` (a TOML scene's parsed form) and ``notes`` (each choice made)."""

    document: dict
    notes: tuple[str, ...]


def _slug(name: str, used: set[str], fallback: str) -> str:
    """``name`` as a scene name (lowercase ``[a-z0-9_-]``), made unique among ``used``."""
    base = re.sub(r"[^a-z0-9_-]+", "_", name.lower()).strip("_") or fallback
    out, k = base, 2
    while out in used:
        out, k = f"{base}_{k}", k + 1
    used.add(out)
    return out


def _read_mtl(obj_path: Path, mesh: MeshData, notes: list[str]) -> dict:
    """The materials of the first existing library each ``mtllib`` statement names."""
    out: dict = {}
    for statement in mesh.obj_mtllibs:
        names = [statement.strip()] + split_names(statement)
        found = [obj_path.parent / n for n in dict.fromkeys(names) if (obj_path.parent / n).is_file()]
        if not found:
            notes.append(f"mtllib {statement!r}: no such file beside the OBJ; its materials are OpenGL's default")
            continue
        mtl = found[0]
        data = files.read_bytes(mtl, what="MTL file", max_bytes=files.MAX_SCENE_BYTES)
        try:
            lib = parse_mtl(data)
        except MtlError as exc:
            raise SceneError(str(exc), file=mtl) from None
        for name, m in lib.items():
            out.setdefault(name, m)
    return out


def _material(m, slug: str, notes: list[str]) -> dict:
    """A ``[[materials]]`` table of an MTL entry, by the rules of the module notes."""
    d: dict = {"name": slug}
    for key, term in (("ambient", "Ka"), ("diffuse", "Kd"), ("specular", "Ks"), ("emission", "Ke")):
        value = getattr(m, term)
        if value is not None:
            d[key] = [float(c) for c in value]
    if m.shininess is not None:
        d["shininess"] = min(float(m.shininess), S.MAX_SHININESS)
        if d["shininess"] > 128:
            notes.append(f"material {m.name!r}: Ns {d['shininess']:g} above OpenGL's 128 (the heuristic's "
                         "documented extension; Mesa would refuse it)")
    illum = m.illum
    if illum == 0:
        d["emission"] = d.get("diffuse", list(S.default("materials", "diffuse")))
        d["ambient"] = d["diffuse"] = d["specular"] = [0.0, 0.0, 0.0]
        notes.append(f"material {m.name!r}: illum 0 (colour only) drawn as emission Kd; the reference "
                     "makes it an area emitter")
    elif illum == 1:
        if any(d.get("specular", [0.0])):
            notes.append(f"material {m.name!r}: illum 1 (no specular): Ks dropped")
        d["specular"] = [0.0, 0.0, 0.0]
    elif illum is not None and illum > 2:
        notes.append(f"material {m.name!r}: illum {illum} read as 2 (its ray-traced reflection/"
                     "transparency is left out)")
    if m.opacity is not None and m.opacity < 1.0:
        notes.append(f"material {m.name!r}: d/Tr opacity {m.opacity:g} left out (drawn opaque)")
    return d


def _left_out_terms(lib: dict, used: dict) -> str | None:
    """One note for the MTL terms read past, each with how many used materials write it."""
    count: dict[str, int] = {}
    for name in used:
        for term in lib[name].left_out:
            count[term] = count.get(term, 0) + 1
    if not count:
        return None
    return "MTL terms left out: " + ", ".join(f"{t} ({n} material{'s' if n > 1 else ''})" for t, n in count.items())


def _triangles(mesh: MeshData, group: str, usemtl: str) -> np.ndarray:
    """(T, 3, 3) float64 corner positions of one part's triangles."""
    return mesh.positions[mesh.faces[mesh.part_faces(group, usemtl)]]


def emitter_light(tri: np.ndarray, emission: list[float], name: str) -> dict:
    """The heuristic's stand-in spot light of an emissive part (see the module notes).

    Parameters
    ----------
    tri : (T, 3, 3) float64
        The part's triangles, world space (counter-clockwise seen from the emitting side).
    emission : length-3
        Ke, linear RGB radiance.
    """
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    vector_area = 0.5 * cross.sum(axis=0)                   # Σ A_t n_t
    projected = float(np.linalg.norm(vector_area))
    centroid = (tri.mean(axis=1) * area[:, None]).sum(axis=0) / max(float(area.sum()), 1e-300)
    axis = vector_area / projected if projected > 0 else np.array([0.0, -1.0, 0.0])
    power = [float(c) * projected / math.pi for c in emission]
    return {"kind": "spot", "position": [float(c) for c in centroid], "spot_direction": [float(c) for c in axis],
            "spot_exponent": 1.0, "spot_cutoff_deg": 90.0, "attenuation": [0.0, 0.0, 1.0],
            "diffuse": power, "specular": power, "stands_for": name}


def frame_camera(lo: np.ndarray, hi: np.ndarray, fov_y_deg: float) -> dict:
    """A camera on +Z looking at the bounding box's centre, its bounding sphere filling the view."""
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    dist = radius / math.sin(math.radians(fov_y_deg) / 2)
    near = max((dist - radius) * 0.5, dist * 1e-4)
    return {"eye": [float(centre[0]), float(centre[1]), float(centre[2] + dist)],
            "target": [float(c) for c in centre], "up": [0.0, 1.0, 0.0], "fov_y_deg": fov_y_deg,
            "near": near, "far": (dist + radius) * 1.5}


def import_obj(path: str | Path, *, mesh_path: str | None = None) -> ImportedScene:
    """The scene document of an OBJ file and its MTL (see the module notes).

    Parameters
    ----------
    path
        The ``.obj`` file.
    mesh_path
        How the document's objects name the OBJ (default: its file name, for a document beside it).

    Raises
    ------
    SceneError
        The OBJ or an MTL is unreadable or malformed (naming the file, the line and the statement).
    """
    p = Path(path)
    mesh = default_cache().mesh_file(p, file=p)
    notes: list[str] = []
    lib = _read_mtl(p, mesh, notes)
    if mesh.obj_ignored:
        notes.append("read past: " + ", ".join(f"{k} x{n}" for k, n in mesh.obj_ignored))
    used_m: set[str] = {"default"}
    mat_slug = {name: _slug(name, used_m, "material") for name in lib if any(m == name for _, m in mesh.parts)}
    materials = [_material(lib[n], s, notes) for n, s in mat_slug.items()]
    terms = _left_out_terms(lib, mat_slug)
    if terms:
        notes.append(terms)
    missing = sorted({m for _, m in mesh.parts if m and m not in lib})
    if missing:
        notes.append(f"usemtl {', '.join(missing[:8])}: not in any MTL; drawn with OpenGL's default material")
    objects, lights, used_o = [], [], set()
    emission = {d["name"]: d.get("emission", [0.0, 0.0, 0.0]) for d in materials}
    for group, usemtl in mesh.parts:
        name = _slug(group if sum(g == group for g, _ in mesh.parts) == 1 else f"{group}_{usemtl}", used_o, "part")
        material = mat_slug.get(usemtl, "default")
        objects.append({"shape": "mesh", "name": name, "file": mesh_path or p.name, "group": group,
                        "usemtl": usemtl, "material": material})
        if max(emission.get(material, [0.0])) > 0:
            lights.append(emitter_light(_triangles(mesh, group, usemtl), emission[material], name))
    if len(lights) > S.MAX_LIGHTS:
        lights.sort(key=lambda d: -sum(d["diffuse"]))
        notes.append(f"{len(lights)} emissive parts: the heuristic gets stand-in lights for the "
                     f"{S.MAX_LIGHTS} most powerful (GL_MAX_LIGHTS); the reference renders every emitter")
        lights = lights[:S.MAX_LIGHTS]
    fov = float(S.default("camera", "fov_y_deg"))
    camera = frame_camera(mesh.positions.min(axis=0), mesh.positions.max(axis=0), fov)
    if lights:
        notes.append("each emissive part lights the heuristic through a stand-in spot light (its area "
                     "centroid, mean normal, cos profile, 1/d², Ke·A/π); the reference renders the area emitter")
    else:
        view = np.subtract(camera["target"], camera["eye"])
        lights.append({"kind": "directional", "direction": [float(c) for c in view / np.linalg.norm(view)]})
        notes.append("no emissive surface: one directional headlight along the view direction")
    w, h = S.default("image", "width"), S.default("image", "height")
    notes.append(f"camera framing the bounding box from +Z (fov {fov:g}°), image {w}x{h}, colours read as linear")
    doc = {"name": _slug(p.stem, set(), "obj_scene"), "colors": "linear",
           "description": f"Imported from {p.name}: " + "; ".join(notes),
           "image": {"width": w, "height": h}, "camera": camera, "lights": lights,
           "materials": materials, "objects": objects}
    return ImportedScene(doc, tuple(notes))


def obj_scene_toml(path: str | Path, out: str | Path) -> str:
    """The TOML text of :func:`import_obj`'s document, written for the file ``out``.

    The objects point at the OBJ by a path relative to ``out``'s folder; the notes are comments.
    """
    import tomli_w
    p, o = Path(path), Path(out)
    rel = os.path.relpath(p.resolve(), o.resolve().parent)
    imp = import_obj(p, mesh_path=rel)
    head = "".join(f"# {line}\n" for line in (f"Imported from {p.name} by 'compare import'.", *imp.notes))
    return head + tomli_w.dumps(imp.document)
