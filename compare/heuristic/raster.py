"""Vectorised z-buffer rasterizer: pixel-centre sampling, top-left rule, GL_LESS, exact integers.

Coverage follows llvmpipe (docs/opengl.md §6): window positions are snapped to 1/256 px
(``FIXED_ORDER 8``), samples sit at pixel centres (x + 0.5, y + 0.5), and a centre exactly on an
edge belongs to the triangle only if the edge is a *left* or *bottom* edge in GL window
coordinates (y up). Edge functions are evaluated in int64 on the snapped positions, so the rule
is decided exactly. Depth is the window z interpolated linearly in screen space; the nearest
fragment wins and, among equal depths, the first triangle drawn (GL_LESS).

Candidates are generated per triangle over its pixel bounding box, grouping triangles by
power-of-two box size so each group is one dense array operation; groups are chunked to bound
memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare.heuristic.arrays import ops_for

SUBPIXEL = 256                 # llvmpipe FIXED_ORDER 8
_CHUNK = 1 << 21               # candidate fragments per array operation (~100 MB of temporaries)
_TRI_BITS = 31
_EMPTY = np.iinfo(np.int64).max


def snap(win_xy: np.ndarray) -> np.ndarray:
    """(..., 2) window coordinates in px -> int64 fixed point in 1/256 px (round to nearest even)."""
    return np.rint(win_xy.astype(np.float64) * SUBPIXEL).astype(np.int64)


@dataclass(frozen=True)
class EdgeSetup:
    """Snapped triangles' integer edge functions, counter-clockwise, with the top-left bias.

    ``area2`` : twice the signed snapped area (> 0: counter-clockwise in y-up window space, a
    front face); ``a``, ``b``, ``c``, ``incl`` : 3-lists, edge k (opposite vertex k) as
    E_k(p) = a_k·px + b_k·py + c_k in 1/256 px units, signs flipped for clockwise triangles so that
    inside <=> E_k + incl_k > 0 for every k; ``incl_k`` is 1 on a left or bottom edge (top-left rule).
    """

    area2: object
    a: list
    b: list
    c: list
    incl: list


def edge_setup(X, Y, ops) -> EdgeSetup:
    """The triangle setup both backends share: orientation and the top-left rule (module notes).

    X, Y : 3-lists of integer arrays (numpy int64 or Dr.Jit Int64), the snapped corners in
    1/256 px; ``ops``: :func:`compare.heuristic.arrays.ops_for` of them.
    """
    A = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
    one, zero = A * 0 + 1, A * 0
    # Flip every clockwise triangle's edge functions (E/A, so the weights and depth, are unchanged).
    sgn = ops.where(A > 0, one, -one)
    a, b, c, incl = [], [], [], []
    for i, j in ((1, 2), (2, 0), (0, 1)):
        ak = -(Y[j] - Y[i]) * sgn
        bk = (X[j] - X[i]) * sgn
        a.append(ak)
        b.append(bk)
        c.append(((Y[j] - Y[i]) * X[i] - (X[j] - X[i]) * Y[i]) * sgn)
        # y-up window space: a CCW edge runs along (dx, dy) = (b, -a); it owns the centres on it
        # if it is a left edge (dy < 0) or a bottom edge (dy == 0, dx > 0).
        incl.append(ops.where((-ak < 0) | ((ak == 0) & (bk > 0)), one, zero))
    return EdgeSetup(area2=A, a=a, b=b, c=c, incl=incl)


def signed_area2(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Twice the signed window-space area (> 0: counter-clockwise in y-up window space = front face)."""
    return (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])


@dataclass(frozen=True)
class TriangleSetup:
    """Per-triangle rasterization data of the triangles that can produce fragments.

    tri : (L,) int64 index into the input triangles; x0, y0 : (L,) first pixel of the clipped
    bounding box; bw, bh : (L,) its size in px; base : (L, 3) int64 edge values at the box's first
    centre with the top-left bias folded in (inside <=> E > 0); stepx, stepy : (L, 3) int64 edge
    increments per pixel; incl : (L, 3) the bias (1 on left/bottom edges); zw : (L, 3) float64 window
    z of the vertices; abs_area2 : (L,) float64 twice the snapped area.
    """

    tri: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    bw: np.ndarray
    bh: np.ndarray
    base: np.ndarray
    stepx: np.ndarray
    stepy: np.ndarray
    incl: np.ndarray
    zw: np.ndarray
    abs_area2: np.ndarray


def setup_triangles(win: np.ndarray, width: int, height: int) -> TriangleSetup:
    """Snap, orient and bound triangles for rasterization (see the module notes for the rules).

    win : (T, 3, 3) window coordinates (x, y px with y up, z) in draw order.
    """
    if win.shape[0] >= 1 << _TRI_BITS:
        raise ValueError(f"too many triangles ({win.shape[0]}); at most {1 << _TRI_BITS}")
    XY = snap(win[..., :2])
    X, Y = XY[..., 0], XY[..., 1]
    es = edge_setup([X[:, k] for k in range(3)], [Y[:, k] for k in range(3)], ops_for(X))
    A = es.area2
    a, b, c, incl = (np.stack(v, axis=1) for v in (es.a, es.b, es.c, es.incl))
    half = SUBPIXEL // 2
    x0 = -((-(X.min(1) - half)) // SUBPIXEL)        # ceil((xmin - 1/2) px): first centre >= xmin
    x1 = (X.max(1) - half) // SUBPIXEL
    y0 = -((-(Y.min(1) - half)) // SUBPIXEL)
    y1 = (Y.max(1) - half) // SUBPIXEL
    x0, y0 = np.maximum(x0, 0), np.maximum(y0, 0)
    x1, y1 = np.minimum(x1, width - 1), np.minimum(y1, height - 1)
    bw, bh = x1 - x0 + 1, y1 - y0 + 1
    live = np.nonzero((A != 0) & (bw > 0) & (bh > 0))[0]   # zero-area triangles produce no fragments
    a, b, c, incl = a[live], b[live], c[live], incl[live]
    x0, y0 = x0[live], y0[live]
    px0, py0 = x0 * SUBPIXEL + half, y0 * SUBPIXEL + half
    return TriangleSetup(tri=live, x0=x0, y0=y0, bw=bw[live], bh=bh[live],
                         base=a * px0[:, None] + b * py0[:, None] + c + incl,
                         stepx=a * SUBPIXEL, stepy=b * SUBPIXEL, incl=incl,
                         zw=win[live, :, 2].astype(np.float64), abs_area2=np.abs(A[live]).astype(np.float64))


def rasterize(win: np.ndarray, width: int, height: int) -> np.ndarray:
    """Resolve visibility: the triangle seen at each pixel centre (numpy).

    Parameters
    ----------
    win : (T, 3, 3) window coordinates (x, y in px with y up, z in [0, 1]) of T triangles in draw order.
    width, height : framebuffer size in px.

    Returns
    -------
    (height, width) int64 triangle index per pixel, -1 where nothing covers the centre; row 0 is
    window y = 0 (the *bottom*; flip for an image with row 0 at the top).
    """
    zbuf = np.full(width * height, _EMPTY, dtype=np.int64)
    if win.shape[0] == 0:
        return np.full((height, width), -1, dtype=np.int64)
    S = setup_triangles(win, width, height)
    gw = 1 << np.ceil(np.log2(S.bw)).astype(np.int64)
    gh = 1 << np.ceil(np.log2(S.bh)).astype(np.int64)
    gkey = gw * (1 << 20) + gh
    for key in np.unique(gkey):
        gx, gy = int(key >> 20), int(key & ((1 << 20) - 1))
        tris = np.nonzero(gkey == key)[0]
        oy, ox = np.divmod(np.arange(gx * gy, dtype=np.int64), gx)
        per = max(1, _CHUNK // (gx * gy))
        for s0 in range(0, len(tris), per):
            t = tris[s0:s0 + per]
            inside = (ox[None, :] < S.bw[t, None]) & (oy[None, :] < S.bh[t, None])
            E = []
            for k in range(3):
                e = S.base[t, k, None] + S.stepx[t, k, None] * ox[None, :] + S.stepy[t, k, None] * oy[None, :]
                inside &= e > 0
                E.append(e)
            ti, ci = np.nonzero(inside)
            if len(ti) == 0:
                continue
            tt = t[ti]
            # depth from the snapped plane: window z is affine in screen space
            z = sum((E[k][ti, ci] - S.incl[tt, k]).astype(np.float64) * S.zw[tt, k] for k in range(3))
            z = z / S.abs_area2[tt]
            ok = (z <= 1.0) & (z >= -1e-7)          # depth clipping (far plane; near up to rounding)
            zf = np.clip(z[ok], 0.0, 1.0).astype(np.float32)
            keyv = (zf.view(np.int32).astype(np.int64) << _TRI_BITS) | S.tri[tt[ok]]
            pix = (S.y0[tt[ok]] + oy[ci[ok]]) * width + S.x0[tt[ok]] + ox[ci[ok]]
            np.minimum.at(zbuf, pix, keyv)
    tri = np.where(zbuf == _EMPTY, -1, zbuf & ((1 << _TRI_BITS) - 1))
    return tri.reshape(height, width)


#: The float barycentrics of an unsnapped triangle are used where their error from the 1/256 px
#: snapping is below about 1/64: each corner moves by up to 1/512 px per axis, which changes an
#: edge value by up to ~ L_max / 256 (L_max the longest edge, px) against twice the area A2, so
#: the weights err by ~ L_max / (256 |A2|). Above 1/64 (a triangle thinner than 1/4 px, such as a
#: collinear sliver that snapping gave an area) the float weights are E / A2 with A2 ≈ 0 and
#: reach ±10¹¹; there the exact weights of the snapped triangle are used (docs/stability.md).
SNAP_WEIGHT_ERROR = 1.0 / 64.0


def pixel_weights(X, Y, PX, PY, ops):
    """Screen-space barycentrics (λ0, λ1, λ2) of pixel centres, never outside the snapped triangle.

    Attributes are interpolated from the *unsnapped* window positions, as llvmpipe's float plane
    equations do (snapped weights differ from Mesa's by up to ~2e-4 in colour on 4 px triangles,
    unsnapped ones agree to ~1e-5), except where the snapping error of those weights exceeds
    :data:`SNAP_WEIGHT_ERROR`, where the exact weights of the snapped triangle (the one coverage
    was decided on) are used. Negative weights (a centre the snapped triangle covers and the
    unsnapped one does not) are set to 0, so that every colour is a convex combination of its
    triangle's vertex colours: a clamped framebuffer is in [0, 1] by construction. Written once
    for both backends (``ops``: :func:`compare.heuristic.arrays.ops_for`).

    Parameters
    ----------
    X, Y : 3-lists of (N,) float64 window coordinates (px, y up) of each pixel's triangle's corners.
    PX, PY : (N,) float64 pixel centres (px + 0.5, py + 0.5).
    ops : the array namespace of the arrays.

    Returns
    -------
    3-list of (N,) float64 weights ≥ 0, not normalised (their sum is 1 up to the clipped
    negatives; :func:`perspective_weights` normalises).
    """
    sub = float(SUBPIXEL)
    edges = ((1, 2), (2, 0), (0, 1))

    def edge_values(x, y, px, py):
        e = [(x[j] - x[i]) * (py - y[i]) - (y[j] - y[i]) * (px - x[i]) for i, j in edges]
        a2 = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        return e, a2

    E, A2 = edge_values(X, Y, PX, PY)
    longest2 = None
    for i, j in edges:
        dx, dy = X[j] - X[i], Y[j] - Y[i]
        d2 = dx * dx + dy * dy
        longest2 = d2 if longest2 is None else ops.maximum(longest2, d2)
    # L_max / (256 |A2|) > SNAP_WEIGHT_ERROR without a square root or a division
    bound = SUBPIXEL * SNAP_WEIGHT_ERROR
    use_snapped = longest2 > (bound * bound) * (A2 * A2)
    # integers below 2^41 (positions below 2^20 subpixels): exact in float64
    Es, A2s = edge_values([ops.rint(x * sub) for x in X], [ops.rint(y * sub) for y in Y], PX * sub, PY * sub)
    A2u = ops.where(use_snapped, A2s, A2)
    inv = ops.divide(1.0, ops.where(A2u != 0, A2u, 1.0))
    return [ops.maximum(ops.where(use_snapped, es, e) * inv, 0.0) for e, es in zip(E, Es)]


def barycentrics(win: np.ndarray, tri: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Screen-space barycentrics of pixel centres in their triangles (numpy; see :func:`pixel_weights`).

    Parameters
    ----------
    win : (T, 3, 3) window coordinates as given to :func:`rasterize`.
    tri : (N,) triangle index per sample; px, py : (N,) integer pixel coordinates (y up).

    Returns
    -------
    (N, 3) float64 weights in [0, 1] summing to 1.
    """
    w = win[tri][..., :2].astype(np.float64)
    X = [w[:, k, 0] for k in range(3)]
    Y = [w[:, k, 1] for k in range(3)]
    PX = px.astype(np.float64) + 0.5
    PY = py.astype(np.float64) + 0.5
    lam = np.stack(pixel_weights(X, Y, PX, PY, ops_for(PX)), axis=1)
    return lam / lam.sum(axis=1, keepdims=True)


def perspective_weights(lam: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Perspective-correct weights, GL 2.1 eq. 3.6: (λ_i / w_i) / Σ_k (λ_k / w_k).

    lam : (N, 3) screen-space barycentrics; w : (N, 3) clip w of the triangle's vertices (> 0).
    """
    q = lam / w
    return q / q.sum(axis=1, keepdims=True)
