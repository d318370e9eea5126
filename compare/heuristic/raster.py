"""Vectorised z-buffer rasterizer: pixel-centre sampling, top-left rule, GL_LESS, exact integers.

Coverage follows llvmpipe (research/opengl.md §6): window positions are snapped to 1/256 px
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

import numpy as np

SUBPIXEL = 256                 # llvmpipe FIXED_ORDER 8
_CHUNK = 1 << 21               # candidate fragments per array operation (~100 MB of temporaries)
_TRI_BITS = 31
_EMPTY = np.iinfo(np.int64).max


def snap(win_xy: np.ndarray) -> np.ndarray:
    """(..., 2) window coordinates in px -> int64 fixed point in 1/256 px (round to nearest even)."""
    return np.rint(win_xy.astype(np.float64) * SUBPIXEL).astype(np.int64)


def _edge_coeffs(X: np.ndarray, Y: np.ndarray):
    """Edge k (opposite vertex k, counter-clockwise) as E_k(p) = a_k·px + b_k·py + c_k, (T, 3) each."""
    i, j = (1, 2, 0), (2, 0, 1)
    xa, ya, xb, yb = X[:, i], Y[:, i], X[:, j], Y[:, j]
    a = -(yb - ya)
    b = xb - xa
    c = (yb - ya) * xa - (xb - xa) * ya
    return a, b, c


def signed_area2(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Twice the signed window-space area (> 0: counter-clockwise in y-up window space = front face)."""
    return (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])


def rasterize(win: np.ndarray, width: int, height: int) -> np.ndarray:
    """Resolve visibility: the triangle seen at each pixel centre.

    Parameters
    ----------
    win : (T, 3, 3) window coordinates (x, y in px with y up, z in [0, 1]) of T triangles in draw order.
    width, height : framebuffer size in px.

    Returns
    -------
    (height, width) int64 triangle index per pixel, -1 where nothing covers the centre; row 0 is
    window y = 0 (the *bottom*; flip for an image with row 0 at the top).
    """
    T = win.shape[0]
    if T >= 1 << _TRI_BITS:
        raise ValueError(f"too many triangles ({T}); at most {1 << _TRI_BITS}")
    zbuf = np.full(width * height, _EMPTY, dtype=np.int64)
    if T == 0:
        return np.full((height, width), -1, dtype=np.int64)
    XY = snap(win[..., :2])
    X, Y = XY[..., 0], XY[..., 1]
    A = signed_area2(X, Y)
    s = np.sign(A)
    live = A != 0                                   # zero-area triangles produce no fragments
    # Make every triangle counter-clockwise for the inclusion test by flipping the sign of its
    # edge functions (E/A, and so the barycentrics and depth, is unchanged).
    a, b, c = _edge_coeffs(X, Y)
    a, b, c = a * s[:, None], b * s[:, None], c * s[:, None]
    # Top-left rule in y-up window space: with CCW winding the edge direction is (b, -a)... here
    # (dx, dy) = s·(xb - xa, yb - ya) = (b, -a); left edge: dy < 0; bottom edge: dy == 0, dx > 0.
    incl = ((-a < 0) | ((a == 0) & (b > 0))).astype(np.int64)
    half = SUBPIXEL // 2
    x0 = -((-(X.min(1) - half)) // SUBPIXEL)        # ceil((xmin - 1/2) px): first centre >= xmin
    x1 = (X.max(1) - half) // SUBPIXEL
    y0 = -((-(Y.min(1) - half)) // SUBPIXEL)
    y1 = (Y.max(1) - half) // SUBPIXEL
    x0, y0 = np.maximum(x0, 0), np.maximum(y0, 0)
    x1, y1 = np.minimum(x1, width - 1), np.minimum(y1, height - 1)
    bw, bh = x1 - x0 + 1, y1 - y0 + 1
    live &= (bw > 0) & (bh > 0)
    # Edge value at the bounding box's first pixel centre, with the inclusion bias folded in so
    # that "inside" is simply E > 0 (edge functions are integers).
    px0, py0 = x0 * SUBPIXEL + half, y0 * SUBPIXEL + half
    base = a * px0[:, None] + b * py0[:, None] + c + incl
    stepx, stepy = a * SUBPIXEL, b * SUBPIXEL
    zw = win[..., 2].astype(np.float64)
    Af = A.astype(np.float64)
    gw = 1 << np.ceil(np.log2(np.maximum(bw, 1))).astype(np.int64)
    gh = 1 << np.ceil(np.log2(np.maximum(bh, 1))).astype(np.int64)
    gkey = np.where(live, gw * (1 << 20) + gh, -1)
    for key in np.unique(gkey[gkey >= 0]):
        gx, gy = int(key >> 20), int(key & ((1 << 20) - 1))
        tris = np.nonzero(gkey == key)[0]
        oy, ox = np.divmod(np.arange(gx * gy, dtype=np.int64), gx)
        per = max(1, _CHUNK // (gx * gy))
        for s0 in range(0, len(tris), per):
            t = tris[s0:s0 + per]
            inside = (ox[None, :] < bw[t, None]) & (oy[None, :] < bh[t, None])
            E = []
            for k in range(3):
                e = base[t, k, None] + stepx[t, k, None] * ox[None, :] + stepy[t, k, None] * oy[None, :]
                inside &= e > 0
                E.append(e)
            ti, ci = np.nonzero(inside)
            if len(ti) == 0:
                continue
            tt = t[ti]
            # depth from the snapped plane: window z is affine in screen space
            e0 = (E[0][ti, ci] - incl[tt, 0]).astype(np.float64)
            e1 = (E[1][ti, ci] - incl[tt, 1]).astype(np.float64)
            e2 = (E[2][ti, ci] - incl[tt, 2]).astype(np.float64)
            z = (e0 * zw[tt, 0] + e1 * zw[tt, 1] + e2 * zw[tt, 2]) / (Af[tt] * s[tt])
            ok = (z <= 1.0) & (z >= -1e-7)          # depth clipping (far plane; near up to rounding)
            zf = np.clip(z[ok], 0.0, 1.0).astype(np.float32)
            keyv = (zf.view(np.int32).astype(np.int64) << _TRI_BITS) | tt[ok]
            pix = (y0[tt[ok]] + oy[ci[ok]]) * width + x0[tt[ok]] + ox[ci[ok]]
            np.minimum.at(zbuf, pix, keyv)
    tri = np.where(zbuf == _EMPTY, -1, zbuf & ((1 << _TRI_BITS) - 1))
    return tri.reshape(height, width)


def barycentrics(win: np.ndarray, tri: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Screen-space barycentrics (λ0, λ1, λ2) of pixel centres in their triangles.

    Coverage is decided on snapped positions, but attributes are interpolated from the unsnapped
    window positions, as llvmpipe's float plane equations do (snapped barycentrics differ from
    Mesa's by up to ~2e-4 in colour on 4 px triangles; unsnapped ones agree to ~1e-5).

    Parameters
    ----------
    win : (T, 3, 3) window coordinates as given to :func:`rasterize`.
    tri : (N,) triangle index per sample; px, py : (N,) integer pixel coordinates (y up).

    Returns
    -------
    (N, 3) float64 weights summing to 1.
    """
    w = win[tri][..., :2].astype(np.float64)
    X, Y = w[..., 0], w[..., 1]
    a, b, c = _edge_coeffs(X, Y)
    PX = (px + 0.5)[:, None]
    PY = (py + 0.5)[:, None]
    E = a * PX + b * PY + c
    return E / signed_area2(X, Y)[:, None]


def perspective_weights(lam: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Perspective-correct weights, GL 2.1 eq. 3.6: (λ_i / w_i) / Σ_k (λ_k / w_k).

    lam : (N, 3) screen-space barycentrics; w : (N, 3) clip w of the triangle's vertices (> 0).
    """
    q = lam / w
    return q / q.sum(axis=1, keepdims=True)
