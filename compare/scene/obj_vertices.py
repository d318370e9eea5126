"""The vertices an OBJ file's faces share: split by normal and by smoothing group, never merged.

An OBJ face corner names a position and, optionally, a normal of its own; a renderer's vertex
carries both. Corners are therefore given one vertex per distinct (position, normal) pair when
every corner has a normal (the file's normals are drawn as written). When the file gives no
normals, the smoothing groups decide (Wavefront's *Advanced Visualizer* manual, appendix B1,
``s``): faces of one group share the vertex of a position, so the averaged vertex normals are
smooth across them; a face outside any group (``s off``, the format's default) gets vertices of
its own, so it is drawn flat. Vertices keep the order of their first use; positions that are
equal but written twice stay two vertices (nothing is merged by value).
"""

from __future__ import annotations

import numpy as np

from compare.scene.obj import ObjGeometry


def _first_use_ids(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertex id of each corner, corner index of each vertex's first use), ids in first-use order.

    Parameters
    ----------
    key : (C,) int64
        One value per distinct vertex.
    """
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.reshape(-1)], first[order]


def split_vertices(geo: ObjGeometry) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Positions, normals (or None) and flat corner indices of ``geo``'s faces.

    Returns
    -------
    positions : (V', 3) float64
    normals : (V', 3) float64 or None
        The file's normals (as written, not yet normalised), or None when not every corner has one.
    flat : (C,) int64
        Vertex index of each face corner, polygon after polygon.
    """
    cv, cn = geo.corner_v, geo.corner_n
    nv = len(geo.positions)
    if len(cn) and (cn >= 0).all():
        if len(geo.normals) == nv and (cn == cv).all():
            return geo.positions, geo.normals, cv            # "f 1//1 2//2 ...": nothing to split
        ids, src = _first_use_ids(cv * (len(geo.normals) + 1) + cn)
        return geo.positions[cv[src]], geo.normals[cn[src]], ids
    face_of_corner = np.repeat(np.arange(len(geo.face_lengths)), geo.face_lengths)
    smooth = geo.face_smooth[face_of_corner]
    if (smooth > 0).all() and (smooth == smooth[0]).all():
        return geo.positions, None, cv                        # one smoothing group: shared as written
    groups, group_id = np.unique(smooth, return_inverse=True)
    # a face outside every group is a group of its own: ids beyond the groups' range
    sid = np.where(smooth > 0, group_id.reshape(-1), len(groups) + face_of_corner)
    ids, src = _first_use_ids(cv * (len(groups) + len(geo.face_lengths) + 1) + sid)
    return geo.positions[cv[src]], None, ids
