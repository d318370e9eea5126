"""World-space triangle meshes of a scene's objects, built once and served from a cache.

The shapes are built by :mod:`compare.scene.geometry`; :mod:`compare.scene.geometry_cache`
keeps what was built. This module is the entry point the renderers use.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from compare.core.errors import NumericalWarning
from compare.scene.geometry_cache import GeometryCache, default_cache
from compare.scene.model import Scene


@dataclass(frozen=True)
class TriangleMesh:
    """One object's triangles in world space.

    Attributes
    ----------
    positions
        (V, 3) float64 world-space vertex positions.
    normals
        (V, 3) float64 world-space unit vertex normals, or exactly zero for a degenerate vertex.
    faces
        (F, 3) int32 vertex indices, counter-clockwise seen from outside.
    object_index
        Index of the object in ``scene.objects``.
    dropped_faces
        Faces of zero float64 area left out when the mesh was built
        (:func:`compare.scene.geometry.zero_area_faces`).
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    object_index: int
    dropped_faces: int = 0

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])


def object_mesh(scene: Scene, index: int, tessellation: int | None = None, *,
                cache: GeometryCache | None = None) -> TriangleMesh:
    """World-space triangle mesh of ``scene.objects[index]``, built once and then served from ``cache``.

    Parameters
    ----------
    scene
        The scene.
    index
        Object index.
    tessellation
        Overrides the object's ``tessellation`` (ignored by mesh objects).
    cache
        Where built meshes are kept (:class:`compare.scene.geometry_cache.GeometryCache`); None: the
        process-wide :func:`compare.scene.geometry_cache.default_cache`.

    Returns
    -------
    TriangleMesh
        Positions/normals (V, 3) float64 in world space, faces (F, 3) int32 CCW from outside (the
        zero-area ones left out and counted in ``dropped_faces``); the arrays are read-only
        (shared through the cache).
    """
    cache = default_cache() if cache is None else cache
    obj = scene.objects[index]
    pw, nw, f, dropped, zero_normals = cache.world_mesh(obj, tessellation, file=scene.source,
                                                        key=f"objects[{index}].file")
    if zero_normals:
        # on every call, not once per build: what a caller records must not depend on the cache
        key = f"objects[{index}].file" if obj.shape == "mesh" else f"objects[{index}]"
        where = f"{scene.source}: {key}" if scene.source is not None else key
        warnings.warn(f"{where}: {zero_normals} drawn vertices have a zero normal (a zero normal in the "
                      "file, or faces of opposite winding that cancel): lit by ambient and emission only",
                      NumericalWarning, stacklevel=3)
    return TriangleMesh(positions=pw, normals=nw, faces=f, object_index=index, dropped_faces=dropped)


def scene_meshes(scene: Scene, tessellation: int | None = None, *,
                 cache: GeometryCache | None = None) -> tuple[TriangleMesh, ...]:
    """World-space meshes of every object of ``scene``, in order (see :func:`object_mesh`)."""
    return tuple(object_mesh(scene, i, tessellation, cache=cache) for i in range(len(scene.objects)))
