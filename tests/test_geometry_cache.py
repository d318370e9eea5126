"""compare.scene.geometry_cache: a mesh file parsed once, an edited one parsed again, bounded memory."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from compare.scene import geometry as g
from compare.scene import meshes
from compare.scene.geometry_cache import GeometryCache, default_cache
from compare.scene.load import load_scene
from compare.scene.model import Scene, SceneObject

REPO = Path(__file__).resolve().parents[1]
BLOB = REPO / "scenes" / "meshes" / "bumpy_sphere.ply"

TRIANGLE = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")


def _mesh_scene(path: Path, n: int = 1, **kw) -> Scene:
    return Scene(name="t", objects=tuple(SceneObject(shape="mesh", file=path, center=(float(i), 0.0, 0.0), **kw)
                                         for i in range(n)))


def test_a_shared_mesh_file_is_parsed_once_by_load_scene(tmp_path: Path, monkeypatch):
    """Many objects on one file: one parse at load, none when the meshes are built and rebuilt.
    Every parse is counted at the parser itself, cached or not."""
    import compare.scene.meshfile
    parses = []
    real_parse = compare.scene.meshfile.read_mesh_bytes

    def counting_parse(*a, **kw):
        parses.append(1)
        return real_parse(*a, **kw)

    monkeypatch.setattr(compare.scene.meshfile, "read_mesh_bytes", counting_parse)
    monkeypatch.setattr("compare.scene.geometry_cache.read_mesh_bytes", counting_parse)
    # content of its own (a comment naming this run), so no earlier test's parse is reused
    (tmp_path / "m.ply").write_bytes(BLOB.read_bytes().replace(b"\ncomment ", f"\ncomment {tmp_path} ".encode(), 1))
    n = 60
    (tmp_path / "s.toml").write_text("".join(f'[[objects]]\nshape = "mesh"\nfile = "m.ply"\ncenter = [{i}, 0, 0]\n'
                                             for i in range(n)))
    cache = default_cache()
    before = cache.stats.files_parsed
    scene = load_scene(tmp_path / "s.toml")
    assert cache.stats.files_parsed - before == 1 and len(parses) == 1
    built = meshes.scene_meshes(scene)
    again = meshes.scene_meshes(scene)
    assert cache.stats.files_parsed - before == 1 and len(parses) == 1
    # one local mesh (normals from the file), one world mesh per placement; served, not rebuilt
    assert all(a.positions is b.positions for a, b in zip(built, again))
    np.testing.assert_allclose(built[7].positions - built[0].positions, np.tile([7.0, 0, 0], (2562, 1)),
                               atol=1e-12)


def test_an_edited_mesh_file_is_read_again(tmp_path: Path):
    path = tmp_path / "t.ply"
    path.write_bytes(TRIANGLE)
    cache = GeometryCache()
    first = meshes.object_mesh(_mesh_scene(path), 0, cache=cache)
    np.testing.assert_array_equal(first.positions[1], [1, 0, 0])
    # Same size, same mtime: only the content (and so the inode's change time) differs.
    st = os.stat(path)
    time.sleep(0.01)
    path.write_bytes(TRIANGLE.replace(b"1 0 0\n", b"2 0 0\n"))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert os.stat(path).st_size == st.st_size
    second = meshes.object_mesh(_mesh_scene(path), 0, cache=cache)
    np.testing.assert_array_equal(second.positions[1], [2, 0, 0])
    assert cache.stats.files_parsed == 2
    # and back: the first content is still cached under its digest, so no third parse
    path.write_bytes(TRIANGLE)
    third = meshes.object_mesh(_mesh_scene(path), 0, cache=cache)
    np.testing.assert_array_equal(third.positions[1], [1, 0, 0])
    assert cache.stats.files_parsed == 2


def test_cached_meshes_equal_freshly_built_ones_and_are_read_only():
    cache = GeometryCache()
    for obj in (SceneObject(shape="sphere", radius=0.7, tessellation=12, center=(1, 2, 3), rotation_deg=(10, 20, 30)),
                SceneObject(shape="torus", scale=(1, 2, 0.5)),
                SceneObject(shape="mesh", file=BLOB, normals="angle", scale=(2, 1, 1))):
        m = meshes.object_mesh(Scene(name="t", objects=(obj,)), 0, cache=cache)
        p, n, f = g.local_mesh(obj)
        pw, nw = g.place(obj, p, n)
        np.testing.assert_array_equal(m.positions, pw)
        np.testing.assert_array_equal(m.normals, nw)
        np.testing.assert_array_equal(m.faces, f)
        with pytest.raises(ValueError):
            m.positions[0, 0] = 1.0


def test_settings_that_change_the_triangles_get_their_own_entries():
    cache = GeometryCache()
    obj = SceneObject(shape="sphere", tessellation=8)
    scene = Scene(name="t", objects=(obj, SceneObject(shape="sphere", tessellation=8, material="other")))
    a = meshes.object_mesh(scene, 0, cache=cache)
    b = meshes.object_mesh(scene, 1, cache=cache)                 # only the material differs: shared
    c = meshes.object_mesh(scene, 0, tessellation=16, cache=cache)
    assert a.positions is b.positions and a.object_index == 0 and b.object_index == 1
    assert c.n_triangles > a.n_triangles
    ma = meshes.object_mesh(_mesh_scene(BLOB, normals="file"), 0, cache=cache)
    mb = meshes.object_mesh(_mesh_scene(BLOB, normals="average"), 0, cache=cache)
    assert not np.array_equal(ma.normals, mb.normals)
    assert ma.positions is not mb.positions and np.array_equal(ma.positions, mb.positions)


def test_the_cache_stays_under_its_byte_bound():
    sizes = []
    cache = GeometryCache(max_bytes=200_000)
    for t in (16, 24, 32, 40, 48, 56, 64):
        meshes.object_mesh(Scene(name="t", objects=(SceneObject(shape="sphere", tessellation=t),)), 0, cache=cache)
        sizes.append(cache.nbytes)
        assert cache.nbytes <= 200_000
    assert cache.stats.evicted > 0
    # an entry larger than the bound is built and returned, not kept
    small = GeometryCache(max_bytes=1000)
    m = meshes.object_mesh(Scene(name="t", objects=(SceneObject(shape="sphere", tessellation=64),)), 0, cache=small)
    assert m.n_triangles > 0 and small.nbytes == 0


def test_render_heuristic_reports_preparation_apart_and_reuses_the_meshes(tmp_path: Path):
    from compare.heuristic import render_heuristic
    (tmp_path / "m.ply").write_bytes(BLOB.read_bytes())
    scene = _mesh_scene(tmp_path / "m.ply")
    scene = Scene(name="t", image=type(scene.image)(32, 24), objects=scene.objects)
    cache = GeometryCache()
    r1 = render_heuristic(scene, backend="numpy", geometry_cache=cache)
    r2 = render_heuristic(scene, backend="numpy", geometry_cache=cache)
    assert cache.stats.files_parsed == 1 and cache.stats.mesh_hits >= 1
    assert r1.extras["prepare_s"] > 0 and r2.extras["prepare_s"] < r1.extras["prepare_s"]
    np.testing.assert_array_equal(r1.framebuffer, r2.framebuffer)


def test_the_reference_translation_uses_the_same_meshes():
    from compare.reference.translate import plan_shape
    scene = _mesh_scene(BLOB)
    shape, _ = plan_shape(scene, 0, None, {})
    assert shape["positions"] is meshes.object_mesh(scene, 0).positions


def test_cancelling_windings_and_zero_area_faces(tmp_path):
    """Two triangles of one flat quad wound oppositely: their normals cancel at the shared
    vertices (a warning says so); a third, exactly collinear face has zero area and is dropped."""
    import warnings

    from compare.core.errors import NumericalWarning
    from compare.scene.geometry_cache import GeometryCache
    from compare.scene.meshes import scene_meshes
    from compare.scene.model import Material, Scene, SceneObject

    obj_file = tmp_path / "wound.obj"
    # one smoothing group: the faces share their vertices (without it an OBJ is drawn flat)
    obj_file.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 2 0\ns 1\n"
                        "f 1 2 3\nf 1 4 3\nf 1 3 5\n", encoding="utf-8")
    obj = SceneObject(shape="mesh", file=obj_file, normals="angle")
    _, _, f, dropped, zero_normals = GeometryCache().world_mesh(obj, key="objects[0].file")
    assert dropped == 1 and f.shape == (2, 3)          # (0,0), (1,1), (2,2) are collinear
    assert zero_normals == 2                           # vertices 1 and 3: +z and -z cancel
    scene = Scene(name="w", objects=(obj,), materials=(Material(),))
    for _ in range(2):                                 # warned on every call, cached or not
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            scene_meshes(scene, cache=GeometryCache())
        msgs = [str(w.message) for w in caught if issubclass(w.category, NumericalWarning)]
        assert len(msgs) == 1 and "objects[0].file: 2 drawn vertices have a zero normal" in msgs[0]
