"""Camera transforms as pure functions returning matrices (``gluLookAt``, ``gluPerspective``, viewport).

Every matrix is a (4, 4) array acting on column vectors, ``x' = M @ x``, like OpenGL's
column-major matrices read mathematically. Nothing here touches GL state.
"""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def look_at(eye, target, up, dtype=np.float64) -> np.ndarray:
    """World -> eye matrix of ``gluLookAt(eye, target, up)``.

    Parameters
    ----------
    eye, target, up : (3,) world-space position, position and direction.

    Returns
    -------
    (4, 4) rigid transform; the eye sits at the origin looking down -z with ``up`` towards +y.

    Notes
    -----
    GLU 1.3 ``gluLookAt``: f = normalize(target - eye), s = f × up, u = s × f, rows (s, u, -f),
    then a translation by -eye. ``s`` is normalised (GLU normalises ``s`` as well, since
    Mesa's GLU 9; older GLU left it unnormalised for non-orthogonal ``up``).
    """
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    f = _unit(target - eye)
    s = _unit(np.cross(f, up))
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m.astype(dtype)


def perspective(fov_y_deg: float, aspect: float, near: float, far: float, dtype=np.float64) -> np.ndarray:
    """Eye -> clip matrix of ``gluPerspective`` (GLU 1.3), i.e. ``glFrustum`` with a symmetric frustum.

    Parameters
    ----------
    fov_y_deg : vertical field of view in degrees, (0, 180).
    aspect : width / height of the image (square pixels).
    near, far : positive distances to the clip planes, near < far.

    Returns
    -------
    (4, 4) projection; clip w = -z_eye.
    """
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(dtype)


def viewport(width: int, height: int, dtype=np.float64) -> np.ndarray:
    """NDC -> window matrix of ``glViewport(0, 0, width, height)`` and ``glDepthRange(0, 1)``.

    GL 2.1 §2.11.1: x_w = (x_ndc + 1)·w/2, y_w = (y_ndc + 1)·h/2, z_w = (z_ndc + 1)/2.
    Window y points up (row 0 of the image is the *top*, i.e. y_w in [h-1, h]).
    """
    m = np.diag([width / 2.0, height / 2.0, 0.5, 1.0])
    m[:3, 3] = (width / 2.0, height / 2.0, 0.5)
    return m.astype(dtype)


def normal_matrix(modelview: np.ndarray) -> np.ndarray:
    """(3, 3) inverse transpose of the modelview's upper-left 3×3 (GL 2.1 §2.11.3)."""
    return np.linalg.inv(np.asarray(modelview, dtype=np.float64)[:3, :3]).T.astype(modelview.dtype)


def apply(m: np.ndarray, p: np.ndarray, rows: int) -> np.ndarray:
    """The first ``rows`` rows of ``m @ (p, 1)`` for (N, 3) points ``p`` (``m`` (4, 4) affine or
    projective; or (3, 3), then without the translation column), dtype of ``p``.

    Written out per output column: a (N, 3) @ (3, 3) product through BLAS costs ~20× more.
    """
    m = np.asarray(m, dtype=p.dtype)
    out = np.empty((len(p), rows), dtype=p.dtype)
    cols = [np.ascontiguousarray(p[:, k]) for k in range(3)]     # strided reads once, not per row
    for r in range(rows):
        v = cols[0] * m[r, 0] + cols[1] * m[r, 1] + cols[2] * m[r, 2]
        out[:, r] = v + m[r, 3] if m.shape[1] == 4 else v
    return out
