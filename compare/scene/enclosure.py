"""Is a scene open or closed? What OpenGL's ambient term stands for, decided from the geometry.

OpenGL's ambient term (GL 2.1 §2.14.1) is a stand-in: in an open scene it plays the sky's light,
in a closed one the light that walls send each other. A path-traced reference computes the
latter, so counting ambient there as well would count the same light twice. The scene's
``reference.ambient`` says which it is; ``auto`` decides from the geometry with
:func:`open_sky_fraction`: the fraction of the hemisphere above the surfaces the camera sees
that no object covers (Monte Carlo over cosine-weighted directions, as ambient occlusion is
defined: Zhukov, Iones & Kronin 1998). A scene whose visible surfaces see on average less than
:data:`CLOSED_BELOW` of open sky is closed.
"""

from __future__ import annotations

import math

import numpy as np

from compare.scene import meshes
from compare.scene.model import Scene

#: A scene is closed when its visible surfaces see less open sky than this, on average (cosine
#: weighted). Half is the neutral point: more than half of the light a surface receives from a
#: uniform surrounding then comes from other surfaces, not from the sky. The suite's scenes lie
#: far from it (floors under a few spheres see ≥ 0.85; the Cornell box with its open front 0.26).
CLOSED_BELOW = 0.5
#: Tessellation of curved shapes for the probe: the covered solid angle of a 16-segment sphere
#: is within 2 % of the exact sphere's (area of the inscribed polyhedron).
PROBE_TESSELLATION = 16


def _triangles(scene: Scene) -> np.ndarray:
    """(T, 3, 3) float64 world-space triangles of every object at the probe's tessellation."""
    tris = []
    for i, obj in enumerate(scene.objects):
        # flat shapes are exact with one cell per face; a mesh is its own
        t = None if obj.shape == "mesh" else 1 if obj.shape in ("plane", "box") else PROBE_TESSELLATION
        m = meshes.object_mesh(scene, i, t)
        tris.append(m.positions[m.faces])
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def _hit_distance(origins: np.ndarray, dirs: np.ndarray, tris: np.ndarray,
                  chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit distance (R,) of rays (R, 3)+(R, 3) against two-sided triangles (inf on a
    miss) and the index (R,) of the triangle hit.

    Möller & Trumbore (1997), vectorised over rays × triangles in chunks of rays.
    """
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    out = np.full(len(origins), np.inf)
    which = np.zeros(len(origins), dtype=np.int64)
    for a in range(0, len(origins), chunk):
        o, d = origins[a:a + chunk, None, :], dirs[a:a + chunk, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("rtk,tk->rt", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o - v0[None]
            u = np.einsum("rtk,rtk->rt", s, p) * inv
            q = np.cross(s, e1[None])
            v = np.einsum("rtk,rtk->rt", d, q) * inv
            t = np.einsum("rtk,tk->rt", q, e2) * inv
            ok = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
        t = np.where(ok, t, np.inf)
        which[a:a + chunk] = np.argmin(t, axis=1)
        out[a:a + chunk] = t.min(axis=1)
    return out, which


def _camera_rays(scene: Scene, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n², 3) origins and unit directions through an n × n grid of pixel positions."""
    cam = scene.camera
    eye = np.asarray(cam.eye, float)
    fwd = np.asarray(cam.target, float) - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, np.asarray(cam.up, float))
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    h = math.tan(math.radians(cam.fov_y_deg) / 2)
    w = h * scene.image.width / scene.image.height
    s = (np.arange(n) + 0.5) / n * 2 - 1
    x, y = np.meshgrid(s * w, -s * h)
    d = fwd[None] + x.reshape(-1, 1) * right[None] + y.reshape(-1, 1) * up[None]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.repeat(eye[None], len(d), axis=0), d


def _cosine_directions(normals: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """(P, k, 3) cosine-distributed unit directions about each of (P, 3) unit normals."""
    u1, u2 = rng.random((2, len(normals), k))
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    local = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], axis=-1)
    a = np.where(np.abs(normals[:, :1]) > 0.9, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    t = np.cross(normals, a)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(normals, t)
    return (local[..., :1] * t[:, None] + local[..., 1:2] * b[:, None] + local[..., 2:] * normals[:, None])


def open_sky_fraction(scene: Scene, *, grid: int = 12, directions: int = 32, seed: int = 0) -> float:
    """Mean cosine-weighted fraction of open sky over the surfaces the camera sees, in [0, 1].

    Parameters
    ----------
    scene
        The scene.
    grid
        Camera rays per image side (``grid²`` probe points where they hit).
    directions
        Cosine-distributed directions per probe point (the estimate's standard error is
        ≤ 0.5/√(grid²·directions) ≈ 0.01 with the defaults).
    seed
        Seed of the directions (the answer is deterministic).

    Returns
    -------
    float
        1 when the camera sees no surface (nothing can be enclosed).
    """
    tris = _triangles(scene)
    if not len(tris):
        return 1.0
    o, d = _camera_rays(scene, grid)
    t, tri = _hit_distance(o, d, tris)
    hit = np.isfinite(t)
    if not hit.any():
        return 1.0
    p = o[hit] + t[hit, None] * d[hit]
    n = _facing_normals(tris[tri[hit]], d[hit])
    dirs = _cosine_directions(n, directions, np.random.default_rng(seed))
    origins = np.repeat(p + 1e-4 * n, directions, axis=0)
    free = ~np.isfinite(_hit_distance(origins, dirs.reshape(-1, 3), tris)[0])
    return float(free.mean())


def _facing_normals(tris: np.ndarray, view: np.ndarray) -> np.ndarray:
    """(P, 3) unit normals of (P, 3, 3) triangles, turned towards the viewer (two-sided)."""
    fn = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    return np.where(np.einsum("pk,pk->p", fn, view)[:, None] > 0, -fn, fn)


def ambient_role(scene: Scene) -> tuple[str, str]:
    """``"environment"`` or ``"interreflection"``: what the scene's ambient term stands for, and why.

    ``reference.ambient`` when the scene sets it, else from :func:`open_sky_fraction`.
    """
    asked = scene.reference.ambient
    if asked != "auto":
        return asked, f"reference.ambient = {asked!r} in the scene file"
    sky = open_sky_fraction(scene)
    if sky < CLOSED_BELOW:
        return "interreflection", (f"closed scene: the visible surfaces see {sky:.0%} open sky "
                                   f"(< {CLOSED_BELOW:.0%}): ambient stands for interreflection")
    return "environment", (f"open scene: the visible surfaces see {sky:.0%} open sky "
                           f"(≥ {CLOSED_BELOW:.0%}): ambient is sky light")
