"""Clipping of triangles in homogeneous clip space (GL 2.1 §2.12), carrying barycentric weights.

Triangles are clipped (Sutherland–Hodgman) against the near plane z >= -w and against a guard
band |x|, |y| <= G·w. Only the near plane changes the image: the guard band keeps window
coordinates small enough for exact 64-bit fixed-point edge functions (G·w is far outside the
viewport, so it never cuts a visible pixel), and the far plane is applied per fragment by the
rasterizer (z_w <= 1), which is equivalent because z_ndc is affine in window space.

Each output vertex carries its weights over the parent triangle's three vertices, so any
vertex attribute a is recovered as ``B @ a_parent`` and perspective-correct interpolation over
the clipped triangle equals interpolation over the parent (attributes are linear in clip space).
"""

from __future__ import annotations

import numpy as np

GUARD_BAND = 16.0


def _plane_distances(clip: np.ndarray) -> np.ndarray:
    """(..., 4) clip coords -> (..., 5) signed distances to near, x±, y± planes (>= 0 inside)."""
    x, y, z, w = clip[..., 0], clip[..., 1], clip[..., 2], clip[..., 3]
    g = GUARD_BAND * w
    return np.stack([z + w, g - x, g + x, g - y, g + y], axis=-1)


def _clip_polygon(verts: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    for p in range(5):
        if not verts:
            break
        out = []
        for i, (ca, ba) in enumerate(verts):
            cb, bb = verts[(i + 1) % len(verts)]
            da, db = _plane_distances(ca)[p], _plane_distances(cb)[p]
            if da >= 0:
                out.append((ca, ba))
            if (da >= 0) != (db >= 0):
                t = da / (da - db)
                out.append((ca + t * (cb - ca), ba + t * (bb - ba)))
        verts = out
    return verts


def _clip_list(clip: np.ndarray, todo: np.ndarray):
    """Sutherland–Hodgman on the triangles ``todo`` of (T, 3, 4) ``clip``; fan-triangulated output."""
    cs, ps, bs = [], [], []
    c64 = clip.astype(np.float64)
    for t in todo:
        poly = _clip_polygon([(c64[t, i], np.eye(3)[i]) for i in range(3)])
        for i in range(1, len(poly) - 1):          # fan, keeps the polygon's winding
            tri = (poly[0], poly[i], poly[i + 1])
            cs.append(np.stack([v[0] for v in tri]))
            bs.append(np.stack([v[1] for v in tri]))
            ps.append(t)
    return (np.array(cs, dtype=clip.dtype).reshape(-1, 3, 4), np.array(ps, dtype=np.int64),
            np.array(bs, dtype=clip.dtype).reshape(-1, 3, 3))


def classify_faces(clip_v: np.ndarray, faces: np.ndarray):
    """Split faces into (inside, culled, to clip) boolean masks from per-vertex plane tests.

    clip_v : (V, 4) clip-space vertices; faces : (F, 3). A face is culled when all three vertices
    are outside one plane, inside when no vertex is outside any plane.
    """
    # one bit per plane, from the same distances as _plane_distances (written out: no (V, 5) stack)
    x, y, z, w = (np.ascontiguousarray(clip_v[:, k]) for k in range(4))
    g = GUARD_BAND * w
    bits = (z + w < 0).view(np.uint8).copy()
    for k, d in enumerate((g - x, g + x, g - y, g + y), 1):
        bits |= (d < 0).view(np.uint8) << k
    if not bits.any():                 # the common case: every vertex inside, no per-face gather
        inside = np.ones(len(faces), dtype=bool)
        return inside, ~inside, ~inside
    b = bits[faces]
    any_out = b[:, 0] | b[:, 1] | b[:, 2]
    all_out = b[:, 0] & b[:, 1] & b[:, 2]
    inside = any_out == 0
    culled = all_out != 0
    return inside, culled, ~inside & ~culled


def clip_triangles(clip: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip triangles given by their vertices' clip coordinates.

    Parameters
    ----------
    clip : (T, 3, 4) clip-space vertices, any float dtype.

    Returns
    -------
    tri_clip : (T', 3, 4) clip coordinates of the output triangles (same dtype), in draw order.
    parent : (T',) int64 index of the input triangle each output triangle comes from.
    bary : (T', 3, 3) weights of each output vertex over its parent's vertices (identity for
        triangles that needed no clipping).
    """
    T = clip.shape[0]
    inside, _culled, todo = classify_faces(clip.reshape(-1, 4), np.arange(3 * T).reshape(T, 3))
    keep = np.nonzero(inside)[0]
    eye3 = np.eye(3, dtype=clip.dtype)
    tc, pc, bc = _clip_list(clip, np.nonzero(todo)[0])
    tri_clip = np.concatenate([clip[keep], tc])
    parent = np.concatenate([keep, pc]).astype(np.int64)
    bary = np.concatenate([np.broadcast_to(eye3, (len(keep), 3, 3)), bc]).astype(clip.dtype)
    order = np.argsort(parent, kind="stable")       # draw order: GL_LESS keeps the first of equal depths
    return tri_clip[order], parent[order], bary[order]


def clip_faces(clip_v: np.ndarray, faces: np.ndarray):
    """Clip an indexed mesh; the common case (nothing crosses a plane) costs no per-corner copies.

    Returns
    -------
    keep : (K,) int64 faces passed through unchanged; extra_clip (C, 3, 4), extra_parent (C,),
    extra_bary (C, 3, 3): triangles produced by clipping the faces that cross a plane.
    """
    inside, _culled, todo = classify_faces(clip_v, faces)
    keep = np.nonzero(inside)[0]
    todo_idx = np.nonzero(todo)[0]
    if len(todo_idx) == 0:
        dt = clip_v.dtype
        return keep, np.zeros((0, 3, 4), dt), np.zeros(0, np.int64), np.zeros((0, 3, 3), dt)
    tc, pc, bc = _clip_list(clip_v[faces[todo_idx]], np.arange(len(todo_idx)))
    return keep, tc, todo_idx[pc], bc
