"""A bounded in-memory cache of mesh files and of objects' triangle meshes, keyed by content.

Rendering a scene many times (every variant and timing round of an experiment, the reference's
meshes, repeated ``render_heuristic`` calls) needs the same triangles each time; building them
(parsing a mesh file, tessellating, averaging normals, transforming) can cost far more than
drawing them. A :class:`GeometryCache` keeps three kinds of entries, least recently used first
out once their arrays exceed ``max_bytes``:

-   a mesh file's parsed contents (:mod:`compare.scene.meshfile`), keyed by a BLAKE2b digest of the file's bytes, so an edited file
    is parsed again and two paths holding the same bytes share one entry. The digest of a path
    is remembered with the file's ``(size, mtime_ns, ctime_ns, inode, device)``: while those are
    unchanged the file is not read again; any write changes ``ctime_ns``, so it is re-read;
-   an object's local-frame mesh (tessellation and vertex normals), keyed by the shape's
    parameters (or the file digest and normals mode);
-   an object's world-space mesh, keyed by the local key and the placement.

Cached arrays are read-only (``writeable = False``): every caller shares them.

Ownership: pass a cache explicitly (``render_heuristic(..., geometry_cache=c)``,
``object_mesh(..., cache=c)``) to scope it to a run; where none is passed, the functions use the
process-wide :func:`default_cache` (1 GiB), which is what lets ``load_scene`` followed by
repeated renders parse a mesh file once. ``default_cache().clear()`` empties it.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.errors import SceneError
from compare.scene import files, geometry
from compare.scene.meshfile import MeshData, check_mesh_path, read_mesh_bytes

#: Room for a mesh of a few million triangles (its parsed file, local and world arrays take
#: ~100-150 bytes per triangle, float64 vertices) and for the suite's scenes many times over; an
#: entry above the bound is rebuilt on every call instead of kept.
DEFAULT_MAX_BYTES = 1 << 30


@dataclass
class CacheStats:
    """Counters of a :class:`GeometryCache` (for tests and the benchmark).

    files_parsed: mesh files parsed; file_hits: file look-ups served from memory; meshes_built:
    object meshes made (local or world); mesh_hits: object meshes served from memory; evicted:
    entries dropped to stay under the byte bound.
    """

    files_parsed: int = 0
    file_hits: int = 0
    meshes_built: int = 0
    mesh_hits: int = 0
    evicted: int = 0


def _readonly(*arrays):
    for a in arrays:
        if a is not None:
            a.setflags(write=False)


def _nbytes(value) -> int:
    if isinstance(value, MeshData):
        return value.nbytes
    return int(sum(a.nbytes for a in value if isinstance(a, np.ndarray)))


def zero_normal_vertices(normals: np.ndarray, faces: np.ndarray) -> int:
    """How many drawn vertices have a zero normal: a file's zero normal, or computed normals of
    faces with opposite windings that cancel. OpenGL lights such a vertex with n·l = 0 (ambient
    and emission only), a patch the user may not expect (docs/stability.md)."""
    used = np.zeros(len(normals), dtype=bool)
    used[faces.ravel()] = True
    return int(np.count_nonzero(used & ~normals.any(axis=1)))


class GeometryCache:
    """Mesh files and object meshes, least recently used out beyond ``max_bytes`` (see module notes).

    Parameters
    ----------
    max_bytes
        Bound on the cached arrays' total size in bytes; an entry larger than this is built and
        returned but not kept.
    """

    def __init__(self, max_bytes: int = DEFAULT_MAX_BYTES):
        self.max_bytes = int(max_bytes)
        self.stats = CacheStats()
        self._entries: OrderedDict[tuple, tuple[Any, int]] = OrderedDict()
        self._bytes = 0
        self._digests: dict[str, tuple[tuple, str]] = {}
        self._lock = threading.RLock()

    # -- bookkeeping ------------------------------------------------------------------------------
    @property
    def nbytes(self) -> int:
        """Bytes held by the cached arrays."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
            self._digests.clear()
            self._bytes = 0

    def _get(self, key):
        hit = self._entries.get(key)
        if hit is None:
            return None
        self._entries.move_to_end(key)
        return hit[0]

    def _put(self, key, value) -> None:
        size = _nbytes(value)
        if size > self.max_bytes:
            return
        self._entries[key] = (value, size)
        self._bytes += size
        while self._bytes > self.max_bytes:
            _, (_, s) = self._entries.popitem(last=False)
            self._bytes -= s
            self.stats.evicted += 1

    # -- mesh files -------------------------------------------------------------------------------
    def file_digest(self, path: str | Path, *, file: object = None,
                    key: str | None = None) -> tuple[str, bytes | None]:
        """(BLAKE2b hex digest of the file's bytes, the bytes if they had to be read else None).

        The file is checked and read by :mod:`compare.scene.files` (a regular file of at most
        ``MAX_MESH_BYTES``, never blocking on a FIFO or device); its problems are SceneErrors.
        """
        p = Path(os.path.abspath(path))
        st = files.regular_file(p, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key)
        sig = (st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev)
        with self._lock:
            known = self._digests.get(str(p))
        if known is not None and known[0] == sig:
            return known[1], None
        data = files.read_bytes(p, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key)
        digest = hashlib.blake2b(data, digest_size=20).hexdigest()
        with self._lock:
            self._digests[str(p)] = (sig, digest)
        return digest, data

    def mesh_file(self, path: str | Path, *, file: object = None, key: str | None = None) -> MeshData:
        """The parsed contents of a mesh file (see :func:`compare.scene.meshfile.read_mesh_file`).

        Raises
        ------
        SceneError
            As :func:`compare.scene.meshfile.read_mesh_file`.
        """
        p = check_mesh_path(path, file=file, key=key)
        return self._mesh_file(p, file, key)[1]

    def _mesh_file(self, p: Path, file, key) -> tuple[str, MeshData]:
        digest, data = self.file_digest(p, file=file, key=key)
        ck = ("file", digest, p.suffix.lower())
        with self._lock:
            got = self._get(ck)
            if got is not None:
                self.stats.file_hits += 1
                return digest, got
        if data is None:          # digest known from an earlier stat; entry not held (evicted)
            data = files.read_bytes(p, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key)
            digest = hashlib.blake2b(data, digest_size=20).hexdigest()
            ck = ("file", digest, p.suffix.lower())
        mesh = read_mesh_bytes(data, p, file=file, key=key)
        _readonly(mesh.positions, mesh.normals, mesh.faces)
        with self._lock:
            self.stats.files_parsed += 1
            self._put(ck, mesh)
        return digest, mesh

    # -- object meshes ----------------------------------------------------------------------------
    def local_mesh(self, obj, tessellation: int | None = None, *, file: object = None,
                   key: str | None = None):
        """(positions, normals, faces) of ``obj`` in its local frame, as :func:`compare.scene.geometry.local_mesh`."""
        lk = self._local_key(obj, tessellation, file, key)
        with self._lock:
            got = self._get(lk)
            if got is not None:
                self.stats.mesh_hits += 1
                return got
        if obj.shape == "mesh":
            md = self._mesh_file(Path(obj.file), file, key)[1]
            out = geometry.mesh_local_from(obj, md)
        else:
            out = geometry.local_mesh(obj, tessellation, file=file, key=key)
        out = tuple(np.asarray(a) for a in out)
        _readonly(*out)
        with self._lock:
            self.stats.meshes_built += 1
            self._put(lk, out)
        return out

    def world_mesh(self, obj, tessellation: int | None = None, *, file: object = None,
                   key: str | None = None):
        """(positions, normals, faces, dropped, zero_normals) of ``obj`` in world space, as
        :func:`compare.scene.meshes.object_mesh`: the faces of zero float64 area in the local
        frame (:func:`compare.scene.geometry.zero_area_faces`) are left out, ``dropped`` counts
        them; ``zero_normals`` counts the drawn vertices with a zero normal (:func:`zero_normal_vertices`).

        Raises
        ------
        SceneError
            Every face of the object has zero area (nothing would be drawn).
        """
        lk = self._local_key(obj, tessellation, file, key)
        wk = ("world", lk, tuple(obj.center), tuple(obj.rotation_deg), tuple(obj.scale))
        with self._lock:
            got = self._get(wk)
            if got is not None:
                self.stats.mesh_hits += 1
                return got
        p, n, f = self.local_mesh(obj, tessellation, file=file, key=key)
        flat = geometry.zero_area_faces(p, f)
        dropped = int(np.count_nonzero(flat))
        if dropped and dropped == len(f):
            raise SceneError(f"every one of the {dropped} faces has zero area in float64 (nothing to draw)",
                             file=file, key=key if obj.shape == "mesh" else key and key.rsplit(".", 1)[0])
        pw, nw = geometry.place(obj, p, n)
        faces = np.ascontiguousarray(f[~flat] if dropped else f, dtype=np.int32)
        _readonly(pw, nw, faces)
        out = (pw, nw, faces, dropped, zero_normal_vertices(nw, faces))
        with self._lock:
            self.stats.meshes_built += 1
            self._put(wk, out)
        return out

    def _local_key(self, obj, tessellation, file, key) -> tuple:
        """What the local mesh depends on: the shape's parameters (placement, material, name out)."""
        shape_only = replace(obj, material="", color=None, name="", center=(0.0, 0.0, 0.0),
                             rotation_deg=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0))
        if obj.shape == "mesh":
            p = check_mesh_path(obj.file, file=file, key=key)
            digest = self.file_digest(p, file=file, key=key)[0]
            return ("local", replace(shape_only, file=None, tessellation=0), digest, p.suffix.lower())
        t = obj.tessellation if tessellation is None else int(tessellation)
        return ("local", replace(shape_only, tessellation=t))


_DEFAULT = GeometryCache()


def default_cache() -> GeometryCache:
    """The process-wide cache used where no cache is passed (bounded: 1 GiB of arrays, LRU)."""
    return _DEFAULT
