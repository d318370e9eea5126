"""Triangle meshes of the scene's shapes in their local frames, and their placement (no caching).

The cached, scene-level entry points are in :mod:`compare.scene.meshes`; the reference uses
exact shapes.

Every shape is tessellated in its local frame, then placed with the object's transform
``M = T(center) · R(rotation_deg) · S(scale)``, ``R = Rz · Ry · Rx`` (degrees). Positions map by
``M``; normals by the inverse transpose of the linear part, ``(R S)^{-T} = R S^{-1}``, then are
renormalised (OpenGL 2.1 §2.11.3). Faces are counter-clockwise seen from
outside (``GL_CCW`` front faces).

Local frames (Y is "up" for every shape):

-   sphere: centred at the origin, poles on ±Y; ``tessellation`` segments around, ``max(2,
    tessellation // 2)`` rings; vertex normals are the exact sphere normals ``(p - c) / r``.
-   plane: a ``size[0]`` x ``size[2]`` square in y = 0, normal +Y, ``tessellation`` cells per side.
-   box: full extents ``size``, centred; each face a ``tessellation`` x ``tessellation`` grid with
    its own vertices and the face normal (sharp edges).
-   cylinder: axis Y, y in [-height/2, height/2], ``tessellation`` segments around and
    ``max(1, tessellation // 4)`` bands along the axis; radial side normals; closed with caps
    whose vertices carry the cap's flat normal ±Y.
-   torus: axis Y, ``major_radius`` R in the XZ plane, ``minor_radius`` r; ``tessellation``
    segments around the major circle, ``max(3, tessellation // 2)`` around the minor one;
    exact torus normals.
-   mesh: PLY or OBJ (:mod:`compare.scene.meshfile`); polygons are fan-triangulated. Vertex normals are
    the file's when ``normals = "file"`` and the file has them, else recomputed by plain
    (``"average"``: mean of unit face normals) or angle-weighted (``"angle"``: Thürmer &
    Wüthrich 1998, the weighting Mitsuba uses) averaging. Zero-area triangles contribute
    nothing; a vertex without any valid face gets a **zero normal** (never NaN): the renderer
    decides what a zero normal means.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from compare.core.errors import SceneError
from compare.scene import meshfile
from compare.scene.model import SceneObject

# ------------------------------------------------------------------------------------------------
# Small helpers

def _grid_faces(rows: int, cols: int, offset: int = 0) -> np.ndarray:
    """Two triangles per cell of a (rows+1) x (cols+1) vertex grid indexed ``i * (cols+1) + j``.

    Winding: (i, j) -> (i, j+1) -> (i+1, j), which is CCW seen from the side the vector
    (j-axis x i-axis) points to; callers reverse the columns when that side is inward.
    """
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (i * (cols + 1) + j).ravel()
    b = a + (cols + 1)          # (i+1, j)
    c_ = a + 1                  # (i, j+1)
    d = b + 1                   # (i+1, j+1)
    tri = np.concatenate([np.stack([a, c_, b], 1), np.stack([c_, d, b], 1)])
    return (tri + offset).astype(np.int32)


def face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals and areas.

    Parameters
    ----------
    positions : (V, 3) float64
    faces : (F, 3) int

    Returns
    -------
    normals : (F, 3) float64
        Unit normals by the right-hand rule (CCW); zero for a zero-area face.
    areas : (F,) float64
        Triangle areas, in the units of ``positions`` squared.
    """
    p = positions[faces]
    cr = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return meshfile.normalise_rows(cr), 0.5 * np.linalg.norm(cr, axis=1)


def zero_area_faces(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Which faces have exactly zero area in float64: a repeated vertex, or exactly collinear ones.

    Such faces cover nothing (a Mitsuba mesh shows nothing there), yet the rasterizer's 1/256 px
    snapping can give them a pixel whose barycentrics are E / 0; they are dropped where meshes are
    built (:meth:`compare.scene.geometry_cache.GeometryCache.world_mesh`), counted, and reported.

    positions : (V, 3) float64 in the mesh's own frame (where a file's collinear vertices are
    exactly collinear); faces : (F, 3) int. Returns (F,) bool, True where (p1 − p0) × (p2 − p0) = 0.
    """
    p = positions[faces]
    cr = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return ~(cr != 0).any(axis=1)


def vertex_normals(positions: np.ndarray, faces: np.ndarray, weighting: str = "angle") -> np.ndarray:
    """Vertex normals by averaging the normals of the faces around each vertex.

    Parameters
    ----------
    positions : (V, 3) float64
    faces : (F, 3) int
    weighting : {"average", "angle"}
        ``"average"``: plain mean of unit face normals (Gouraud 1971, as the seed describes);
        ``"angle"``: each face weighted by its interior angle at the vertex (Thürmer & Wüthrich,
        "Computing vertex normals from polygonal facets", JGT 3(1), 1998).

    Returns
    -------
    (V, 3) float64
        Unit normals; zero for a vertex without a face of non-zero area.
    """
    if weighting not in ("average", "angle"):
        raise ValueError(f"weighting {weighting!r}: allowed 'average', 'angle'")
    fn, area = face_normals(positions, faces)
    valid = area > 0.0
    acc = np.zeros_like(positions, dtype=np.float64)
    for k in range(3):
        if weighting == "average":
            w = valid.astype(np.float64)
        else:
            p0 = positions[faces[:, k]]
            e1 = positions[faces[:, (k + 1) % 3]] - p0
            e2 = positions[faces[:, (k + 2) % 3]] - p0
            # atan2(|e1 x e2|, e1.e2) is accurate for all angles, unlike acos of a normalised dot.
            w = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), np.einsum("ij,ij->i", e1, e2))
            w = np.where(valid, w, 0.0)
        np.add.at(acc, faces[:, k], fn * w[:, None])
    return meshfile.normalise_rows(acc)


def rotation_matrix(rotation_deg) -> np.ndarray:
    """``R = Rz · Ry · Rx`` (X applied first), angles in degrees; (3, 3) float64."""
    ax, ay, az = (math.radians(float(a)) for a in rotation_deg)
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def place(obj: SceneObject, p: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local (V, 3) positions and normals -> world space by ``obj``'s transform (normals renormalised)."""
    r = rotation_matrix(obj.rotation_deg)
    s = np.asarray(obj.scale, dtype=np.float64)
    pw = (p * s) @ r.T + np.asarray(obj.center, dtype=np.float64)
    nw = meshfile.normalise_rows((n / s) @ r.T)
    return pw, nw


# ------------------------------------------------------------------------------------------------
# Shapes in their local frames: each returns (positions (V,3), normals (V,3), faces (F,3) int32)

def sphere_local(radius: float, tessellation: int):
    """Lat-long sphere, poles on ±Y; pole rows are single triangles (no zero-area faces)."""
    seg, rings = int(tessellation), max(2, int(tessellation) // 2)
    theta = np.linspace(0.0, math.pi, rings + 1)           # from +Y down to -Y
    phi = np.linspace(0.0, 2.0 * math.pi, seg + 1)         # seam duplicated for clean indexing
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    # Exact pole and seam values: sin(pi) is 1.2e-16, not 0; the seam must coincide with phi = 0.
    st = np.sin(th)
    st[0], st[-1] = 0.0, 0.0
    cp, sp = np.cos(ph), np.sin(ph)
    cp[:, -1], sp[:, -1] = 1.0, 0.0
    n = np.stack([st * cp, np.cos(th), -st * sp], axis=-1).reshape(-1, 3)
    n[: seg + 1] = (0.0, 1.0, 0.0)
    n[-(seg + 1):] = (0.0, -1.0, 0.0)
    # theta runs down and phi clockwise seen from +Y, so the grid's (i,j)->(i,j+1)->(i+1,j)
    # winding is inward: reverse it.
    faces = _grid_faces(rings, seg)[:, ::-1]
    # Drop the degenerate half of each pole cell: at the top, (i=0,j)-(i=0,j+1) coincide.
    p = n * radius
    _, area = face_normals(p, faces)
    faces = faces[area > 0.0]
    return p, n, faces


def plane_local(sx: float, sz: float, tessellation: int):
    """Square in y = 0, normal +Y."""
    k = int(tessellation)
    x = np.linspace(-0.5 * sx, 0.5 * sx, k + 1)
    z = np.linspace(0.5 * sz, -0.5 * sz, k + 1)
    zz, xx = np.meshgrid(z, x, indexing="ij")              # i along -Z, j along +X
    p = np.stack([xx, np.zeros_like(xx), zz], axis=-1).reshape(-1, 3)
    n = np.tile([0.0, 1.0, 0.0], (p.shape[0], 1))
    # Grid faces wind (i,j)->(i,j+1)->(i+1,j): +X then -Z, and X x (-Z) = +Y: outward.
    return p, n, _grid_faces(k, k)


def box_local(size, tessellation: int):
    """Axis-aligned box of full extents ``size``; six grids with flat normals."""
    hx, hy, hz = (0.5 * float(s) for s in size)
    k = int(tessellation)
    ps, ns, fs = [], [], []
    base = 0
    u = np.linspace(-1.0, 1.0, k + 1)
    uu, vv = np.meshgrid(u, u, indexing="ij")              # i -> second axis (b), j -> first axis (a)
    # (normal, a, b): a x b = normal, so (i,j)->(i,j+1)->(i+1,j) (a then b) is CCW from outside.
    frames = [((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
              ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
              ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0))]
    half = np.array([hx, hy, hz])
    for nrm, a, b in frames:
        nrm, a, b = (np.asarray(x, dtype=np.float64) for x in (nrm, a, b))
        p = (nrm[None, None] + vv[..., None] * a + uu[..., None] * b) * half
        ps.append(p.reshape(-1, 3))
        ns.append(np.tile(nrm, ((k + 1) ** 2, 1)))
        fs.append(_grid_faces(k, k, base))
        base += (k + 1) ** 2
    return np.concatenate(ps), np.concatenate(ns), np.concatenate(fs).astype(np.int32)


def cylinder_local(radius: float, height: float, tessellation: int):
    """Closed cylinder, axis Y; caps have their own vertices with flat normals ±Y."""
    seg = int(tessellation)
    bands = max(1, seg // 4)
    phi = np.linspace(0.0, 2.0 * math.pi, seg + 1)
    cp, sp = np.cos(phi), -np.sin(phi)
    cp[-1], sp[-1] = 1.0, 0.0
    y = np.linspace(0.5 * height, -0.5 * height, bands + 1)  # i goes down
    yy, cc = np.meshgrid(y, cp, indexing="ij")
    _, ss = np.meshgrid(y, sp, indexing="ij")
    side_n = np.stack([cc, np.zeros_like(cc), ss], -1).reshape(-1, 3)
    side_p = side_n * radius
    side_p[:, 1] = yy.ravel()
    side_f = _grid_faces(bands, seg)[:, ::-1]      # y runs down: reverse to wind outward
    ps, ns, fs = [side_p], [side_n], [side_f]
    base = side_p.shape[0]
    ring = np.stack([cp[:-1] * radius, np.zeros(seg), sp[:-1] * radius], -1)
    for sign in (1.0, -1.0):
        p = np.concatenate([[[0.0, 0.5 * height * sign, 0.0]], ring + [0.0, 0.5 * height * sign, 0.0]])
        n = np.tile([0.0, sign, 0.0], (seg + 1, 1))
        j = np.arange(seg)
        nxt = (j + 1) % seg
        # Ring runs with phi, which is clockwise seen from +Y (z = -sin phi): centre, j, j+1 is CCW
        # from +Y; the bottom cap takes the reverse order.
        f = np.stack([np.zeros(seg, int), 1 + j, 1 + nxt], 1) if sign > 0 else \
            np.stack([np.zeros(seg, int), 1 + nxt, 1 + j], 1)
        ps.append(p)
        ns.append(n)
        fs.append(f + base)
        base += seg + 1
    return np.concatenate(ps), np.concatenate(ns), np.concatenate(fs).astype(np.int32)


def torus_local(major: float, minor: float, tessellation: int):
    """Ring torus, axis Y; exact normals."""
    seg, tube = int(tessellation), max(3, int(tessellation) // 2)
    u = np.linspace(0.0, 2.0 * math.pi, seg + 1)
    v = np.linspace(0.0, 2.0 * math.pi, tube + 1)
    vv, uu = np.meshgrid(v, u, indexing="ij")            # i: around the tube, j: around the ring
    cu, su, cv, sv = np.cos(uu), np.sin(uu), np.cos(vv), np.sin(vv)
    cu[:, -1], su[:, -1], cv[-1], sv[-1] = 1.0, 0.0, 1.0, 0.0
    n = np.stack([cv * cu, sv, -cv * su], -1).reshape(-1, 3)
    ring = np.stack([cu, np.zeros_like(cu), -su], -1).reshape(-1, 3)
    p = ring * major + n * minor
    return p, n, _grid_faces(tube, seg)


# ------------------------------------------------------------------------------------------------
# Mesh files

def read_mesh_file(path: str | Path, *, file: object = None, key: str | None = None):
    """Read a PLY or OBJ mesh, uncached (:func:`compare.scene.meshfile.read_mesh_file`).

    Returns
    -------
    positions : (V, 3) float64
        Local-frame vertex positions (finite).
    normals : (V, 3) float64 or None
        The file's vertex normals, unit length (zero where the file has a zero normal), or None.
    faces : (F, 3) int32
        Fan-triangulated polygons.

    Raises
    ------
    SceneError
        Missing, unreadable or corrupt file, non-finite coordinates, indices out of range, no faces.
    """
    md = meshfile.read_mesh_file(path, file=file, key=key)
    return md.positions, md.normals, md.faces


def select_part(md: meshfile.MeshData, group: str | None, usemtl: str | None):
    """(positions, normals or None, faces) of the triangles of ``md`` in ``group``/``usemtl``.

    The vertices the selected triangles use are kept in their file order and renumbered; with no
    selection the arrays are returned as they are.
    """
    if group is None and usemtl is None:
        return md.positions, md.normals, md.faces
    faces = md.faces[md.part_faces(group, usemtl)]
    used = np.zeros(len(md.positions), dtype=bool)
    used[faces.reshape(-1)] = True
    new_index = np.cumsum(used) - 1
    nrm = None if md.normals is None else md.normals[used]
    return md.positions[used], nrm, new_index[faces].astype(np.int32)


def mesh_local_from(obj: SceneObject, md: meshfile.MeshData):
    """A mesh object's local positions, normals (chosen by ``obj.normals``) and faces, from its file's data."""
    pos, nrm, faces = select_part(md, obj.group, obj.usemtl)
    if obj.normals == "file" and nrm is not None:
        return pos, nrm, faces
    weighting = obj.normals if obj.normals != "file" else obj.normals_fallback
    return pos, vertex_normals(pos, faces, weighting), faces


def mesh_local(obj: SceneObject, *, file: object = None, key: str | None = None):
    """A mesh object's local positions, normals (chosen by ``obj.normals``) and faces (file read, uncached)."""
    return mesh_local_from(obj, meshfile.read_mesh_file(obj.file, file=file, key=key))


# ------------------------------------------------------------------------------------------------
# Public entry points

def triangle_count(shape: str, tessellation: int) -> int:
    """Number of triangles :func:`local_mesh` makes for a built-in ``shape`` (not ``mesh``).

    Used by the loader to refuse scenes whose meshes would not fit in memory before any work.
    """
    t = int(tessellation)
    if shape == "sphere":
        return 2 * t * (max(2, t // 2) - 1)          # the pole rows lose their degenerate halves
    if shape == "plane":
        return 2 * t * t
    if shape == "box":
        return 12 * t * t
    if shape == "cylinder":
        return 2 * t * max(1, t // 4) + 2 * t
    if shape == "torus":
        return 2 * t * max(3, t // 2)
    raise ValueError(f"shape {shape!r}: allowed sphere, plane, box, cylinder, torus")


def local_mesh(obj: SceneObject, tessellation: int | None = None, *, file: object = None,
               key: str | None = None):
    """(positions, normals, faces) of ``obj`` in its local frame; ``tessellation`` overrides its own."""
    t = obj.tessellation if tessellation is None else int(tessellation)
    if obj.shape == "sphere":
        return sphere_local(obj.radius, max(3, t))
    if obj.shape == "plane":
        return plane_local(obj.size[0], obj.size[2], max(1, t))
    if obj.shape == "box":
        return box_local(obj.size, max(1, t))
    if obj.shape == "cylinder":
        return cylinder_local(obj.radius, obj.height, max(3, t))
    if obj.shape == "torus":
        return torus_local(obj.major_radius, obj.minor_radius, max(3, t))
    if obj.shape == "mesh":
        return mesh_local(obj, file=file, key=key)
    raise SceneError(f"got {obj.shape!r}, expected one of sphere, plane, box, cylinder, torus, mesh",
                     file=file, key=key and key.rsplit(".", 1)[0] + ".shape")
