"""Per-pixel geometry of the reference by ray casting: object ids and coverage.

``object_id`` is the index into ``scene.objects`` of the shape hit by the ray through the pixel
**centre** ((i + 0.5, j + 0.5), as OpenGL samples), -1 on a miss (docs/mitsuba.md §5,
``exp14_raycast``). Mitsuba shape ids are mapped back to object indices explicitly through the
ids the translation gave each shape (``object_<i>``); the order of ``scene.shapes()`` is not the
dict order.

``coverage`` is the fraction of a k x k grid of rays per pixel that hits an object; it stands in
for the film's alpha where that alpha is unusable (visible area emitters, fog boundary box).
"""

from __future__ import annotations

import numpy as np


def _pixel_positions(width: int, height: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Film positions in [0, 1]² of a k x k grid of sub-pixel centres, (H*W*k*k,) each, row-major."""
    jj, ii = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    s = (np.arange(k) + 0.5) / k
    sy, sx = np.meshgrid(s, s, indexing="ij")
    x = (ii[:, :, None, None] + sx[None, None]) / width
    y = (jj[:, :, None, None] + sy[None, None]) / height
    return x.ravel(), y.ravel()


def cast(mi, mscene, shape_ids: dict[str, int], width: int, height: int, k: int = 1):
    """Cast k*k rays per pixel through the first sensor.

    Returns
    -------
    ids : (H, W, k*k) int32
        Object index hit (-1: miss, including the fog boundary box).
    t : (H, W, k*k) float64
        Ray distance to the hit (from the near-plane origin), inf on a true miss.
    """
    import drjit as dr
    x, y = _pixel_positions(width, height, k)
    sensor = mscene.sensors()[0]
    shapes = list(mscene.shapes())
    index_of = [shape_ids.get(sh.id(), -1) for sh in shapes]
    if mi.variant().startswith("scalar"):
        ids = np.full(x.size, -1, dtype=np.int32)
        t = np.full(x.size, np.inf)
        lookup = {sh.id(): idx for sh, idx in zip(shapes, index_of)}
        for n in range(x.size):
            ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(x[n], y[n]), mi.Point2f(0.5))
            si = mscene.ray_intersect(ray)
            if si.is_valid():
                ids[n] = lookup.get(si.shape.id(), -1)
                t[n] = float(si.t)
    else:
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(x.astype(np.float32), y.astype(np.float32)),
                                   mi.Point2f(0.5))
        si = mscene.ray_intersect(ray)
        hit = np.array(dr.reinterpret_array(mi.UInt32, si.shape))
        registry = np.array(dr.reinterpret_array(mi.UInt32, mscene.shapes_dr()))
        ids = _map_ids(hit, registry, np.asarray(index_of, dtype=np.int32))
        valid = np.array(si.is_valid())
        t = np.where(valid, np.array(si.t, dtype=np.float64), np.inf)
    return ids.reshape(height, width, k * k), t.reshape(height, width, k * k)


def _map_ids(hit: np.ndarray, registry: np.ndarray, index_of: np.ndarray) -> np.ndarray:
    out = np.full(hit.shape, -1, dtype=np.int32)
    for r, idx in zip(registry, index_of):
        out[hit == r] = idx
    return out


def object_id_map(mi, mscene, shape_ids: dict[str, int], width: int, height: int) -> np.ndarray:
    """(H, W) int32 object index at each pixel centre, -1 for background."""
    ids, _ = cast(mi, mscene, shape_ids, width, height, 1)
    return ids[:, :, 0]


def coverage_maps(mi, mscene, shape_ids: dict[str, int], width: int, height: int,
                  sigma_t: float | None = None, k: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Coverage and background transmittance from a k x k ray grid per pixel.

    Returns
    -------
    coverage : (H, W) float32 in [0, 1]
        Fraction of rays that hit an object.
    miss_transmittance : (H, W) float32 in [0, 1]
        Mean over the rays of [miss]·exp(-σt·t_exit): how much of the environment the film
        shows in the pixel (t_exit is the distance to the fog boundary; 1 per miss without fog).
    """
    ids, t = cast(mi, mscene, shape_ids, width, height, k)
    miss = ids < 0
    if sigma_t:
        tr = np.where(np.isfinite(t), np.exp(-sigma_t * np.where(np.isfinite(t), t, 0.0)), 1.0)
    else:
        tr = np.ones_like(t)
    cov = 1.0 - miss.mean(axis=2)
    return cov.astype(np.float32), (miss * tr).mean(axis=2).astype(np.float32)
