"""Geometry (compare.scene.geometry): analytic identities of the tessellated shapes, normals and mesh files."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from compare.core.errors import SceneError
from compare.scene import geometry as g
from compare.scene import meshes
from compare.scene.model import Scene, SceneObject

REPO = Path(__file__).resolve().parents[1]
BLOB = REPO / "scenes" / "meshes" / "bumpy_sphere.ply"


def _scene(*objs: SceneObject) -> Scene:
    return Scene(name="t", objects=objs)


def _area(m) -> float:
    return float(g.face_normals(m.positions, m.faces)[1].sum())


def _volume(m) -> float:
    """Divergence theorem: V = (1/3) Σ_f A_f (n_f · c_f); positive iff the faces wind outward."""
    n, a = g.face_normals(m.positions, m.faces)
    c = m.positions[m.faces].mean(axis=1)
    return float(np.sum(a * np.einsum("ij,ij->i", n, c)) / 3.0)


# ------------------------------------------------------------------------------------------------

def test_sphere_vertices_on_sphere_with_exact_normals():
    obj = SceneObject(shape="sphere", center=(1.0, -2.0, 0.5), radius=1.7, tessellation=24,
                      rotation_deg=(10.0, 20.0, 30.0))
    m = meshes.object_mesh(_scene(obj), 0)
    d = m.positions - np.array(obj.center)
    # 1e-12: float64 trig + one rotation; the construction is exact up to rounding.
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.7, rtol=1e-12)
    np.testing.assert_allclose(m.normals, d / 1.7, atol=1e-12)
    assert m.faces.dtype == np.int32 and m.positions.dtype == np.float64


def test_nonuniform_scale_gives_ellipsoid_normals():
    """Normals by inverse transpose: an ellipsoid's normal is ∝ (x/a², y/b², z/c²)."""
    s = np.array([1.0, 2.0, 0.5])
    m = meshes.object_mesh(_scene(SceneObject(shape="sphere", radius=1.0, scale=tuple(s), tessellation=16)), 0)
    want = m.positions / s ** 2
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(m.normals, want, atol=1e-12)   # same rounding argument as above


@pytest.mark.parametrize("obj,exact", [
    (SceneObject(shape="sphere", radius=1.3), 4.0 * math.pi * 1.3 ** 2),
    (SceneObject(shape="torus", major_radius=1.0, minor_radius=0.3), 4.0 * math.pi ** 2 * 1.0 * 0.3),
    (SceneObject(shape="cylinder", radius=0.8, height=1.5), 2 * math.pi * 0.8 * 1.5 + 2 * math.pi * 0.8 ** 2),
], ids=["sphere", "torus", "cylinder"])
def test_area_converges_at_second_order(obj, exact):
    """A polygon inscribed in a circle loses area ∝ 1/n²: doubling n divides the error by ~4."""
    errs = [abs(_area(meshes.object_mesh(_scene(obj), 0, tessellation=n)) - exact) / exact for n in (16, 32, 64, 128)]
    ratios = [a / b for a, b in itertools.pairwise(errs)]
    # The leading term gives 4 exactly; the next order (1/n⁴) moves the ratio by < 10 % from n = 16 on.
    assert all(3.6 < r < 4.4 for r in ratios), ratios
    assert errs[-1] < 1e-3


@pytest.mark.parametrize("obj", [
    SceneObject(shape="sphere", tessellation=12),
    SceneObject(shape="box", size=(1.0, 2.0, 3.0), tessellation=3, rotation_deg=(30, 40, 50), scale=(1, 2, 0.5)),
    SceneObject(shape="cylinder", radius=0.5, height=2.0, tessellation=9, center=(3, 0, 1)),
    SceneObject(shape="torus", major_radius=2.0, minor_radius=0.5, tessellation=10, rotation_deg=(90, 0, 0)),
], ids=["sphere", "box", "cylinder", "torus"])
def test_closed_meshes_wind_outward(obj):
    m = meshes.object_mesh(_scene(obj), 0)
    assert _volume(m) > 0
    fn, area = g.face_normals(m.positions, m.faces)
    assert area.min() > 0                              # no zero-area triangles (pole rows included)
    # Every face agrees with its vertex normals about which side is outside.
    assert (np.einsum("ij,ij->i", fn, m.normals[m.faces].mean(axis=1)) > 0).all()


def test_box_volume_is_exact_under_any_transform():
    obj = SceneObject(shape="box", size=(1.0, 2.0, 3.0), tessellation=2, rotation_deg=(30, 40, 50), scale=(1, 2, 0.5))
    # Flat faces: the divergence-theorem volume is exact, 1*2*3 * det(S) = 6; 1e-12 for rounding.
    assert _volume(meshes.object_mesh(_scene(obj), 0)) == pytest.approx(6.0, rel=1e-12)


def test_plane_faces_point_up_and_have_the_right_area():
    obj = SceneObject(shape="plane", size=(2.0, 0.0, 3.0), tessellation=4)
    m = meshes.object_mesh(_scene(obj), 0)
    fn, area = g.face_normals(m.positions, m.faces)
    np.testing.assert_allclose(fn, np.tile([0, 1, 0], (len(fn), 1)), atol=1e-15)
    assert area.sum() == pytest.approx(6.0, rel=1e-14)
    assert m.n_triangles == 2 * 4 * 4


@pytest.mark.parametrize("shape", ["sphere", "plane", "box", "cylinder", "torus"])
def test_triangle_count_predicts_the_mesh(shape):
    """The loader's memory guard counts triangles without building meshes: it must agree."""
    for t in (3, 4, 5, 8, 17, 64):
        m = meshes.object_mesh(_scene(SceneObject(shape=shape, minor_radius=0.25)), 0, tessellation=t)
        assert m.n_triangles == g.triangle_count(shape, t), t


def test_cylinder_caps_have_flat_normals():
    m = meshes.object_mesh(_scene(SceneObject(shape="cylinder", radius=1.0, height=2.0, tessellation=8)), 0)
    top = m.positions[:, 1] == 1.0
    capn = m.normals[top & (np.abs(m.normals[:, 1]) == 1.0)]
    assert len(capn) == 9 and (capn == [0, 1, 0]).all()   # centre + 8 ring vertices


def _octahedron():
    p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return p, f


def _cube_shared():
    """Unit cube with 8 shared vertices, each square split into 2 triangles (corners see 1 or 2)."""
    p = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float) - 0.5
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return p, f


def test_angle_and_average_agree_on_a_regular_mesh():
    p, f = _octahedron()
    assert _volume(meshes.TriangleMesh(p, p, f, 0)) > 0
    for w in ("average", "angle"):
        # Every vertex sees four congruent faces: both weightings give the exact vertex direction.
        np.testing.assert_allclose(g.vertex_normals(p, f, w), p, atol=1e-15)


def test_angle_weighting_is_independent_of_the_triangulation():
    """Thürmer & Wüthrich (1998): at a cube corner each square contributes 90° in total, so the
    angle-weighted normal is (±1,±1,±1)/√3 whatever the split; the plain average counts a square
    twice where it is split at that corner and leans towards it."""
    p, f = _cube_shared()
    want = np.sign(p) / math.sqrt(3)
    np.testing.assert_allclose(g.vertex_normals(p, f, "angle"), want, atol=1e-15)
    avg = g.vertex_normals(p, f, "average")
    dev = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", avg, want), -1, 1)))
    assert dev.max() > 5.0         # a corner with 2+1+1 triangles leans ~10° (not a rounding effect)


def test_degenerate_triangles_give_zero_not_nan():
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [5, 5, 5]], dtype=float)
    f = np.array([[0, 1, 2], [0, 1, 3]])      # a zero-area sliver and one good triangle; vertex 4 unused
    for w in ("average", "angle"):
        n = g.vertex_normals(p, f, w)
        assert np.isfinite(n).all()
        np.testing.assert_array_equal(n[2], 0.0)     # only on the zero-area face
        np.testing.assert_array_equal(n[4], 0.0)     # on no face
        np.testing.assert_allclose(n[0], [0, 0, 1], atol=1e-15)


# ------------------------------------------------------------------------------------------------
# Mesh files

def _write_ply(path: Path, p, f, n=None, text=True, comments=()):
    from plyfile import PlyData, PlyElement
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4")] + ([("nx", "f4"), ("ny", "f4"), ("nz", "f4")] if n is not None else [])
    v = np.empty(len(p), dtype=fields)
    for i, k in enumerate("xyz"):
        v[k] = p[:, i]
        if n is not None:
            v["n" + k] = n[:, i]
    fe = np.empty(len(f), dtype=[("vertex_indices", "i4", (3,))])
    fe["vertex_indices"] = f
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(fe, "face")], text=text,
            comments=list(comments)).write(str(path))


@pytest.mark.parametrize("text", [True, False], ids=["ascii", "binary"])
def test_ply_with_and_without_normals(tmp_path: Path, text):
    p, f = _octahedron()
    _write_ply(tmp_path / "a.ply", p, f, n=-p, text=text)   # deliberately inverted normals in the file
    _write_ply(tmp_path / "b.ply", p, f, text=text)
    ma = meshes.object_mesh(_scene(SceneObject(shape="mesh", file=tmp_path / "a.ply")), 0)
    mb = meshes.object_mesh(_scene(SceneObject(shape="mesh", file=tmp_path / "b.ply")), 0)
    np.testing.assert_allclose(ma.normals, -p, atol=1e-7)     # the file's normals are used (float32 file)
    np.testing.assert_allclose(mb.normals, p, atol=1e-7)      # recomputed (angle) when the file has none
    mr = meshes.object_mesh(_scene(SceneObject(shape="mesh", file=tmp_path / "a.ply", normals="average")), 0)
    np.testing.assert_allclose(mr.normals, p, atol=1e-7)      # recompute on request


def test_obj_quads_and_corner_normals(tmp_path: Path):
    (tmp_path / "q.obj").write_text(
        "# a unit quad in z=0\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n")
    m = meshes.object_mesh(_scene(SceneObject(shape="mesh", file=tmp_path / "q.obj")), 0)
    assert m.n_triangles == 2 and _area(m) == pytest.approx(1.0, rel=1e-15)
    np.testing.assert_array_equal(m.normals, np.tile([0, 0, 1.0], (4, 1)))


@pytest.mark.parametrize("content", [b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n",
                                     b"not a ply file at all", b""], ids=["truncated", "garbage", "empty"])
def test_corrupt_ply_is_a_scene_error(tmp_path: Path, content):
    (tmp_path / "c.ply").write_bytes(content)
    with pytest.raises(SceneError) as info:
        g.read_mesh_file(tmp_path / "c.ply", file="s.toml", key="objects[2].file")
    assert str(info.value).startswith("s.toml: objects[2].file: got ")


def test_obj_index_out_of_range_is_a_scene_error(tmp_path: Path):
    (tmp_path / "c.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    with pytest.raises(SceneError, match="out of range"):
        g.read_mesh_file(tmp_path / "c.obj", key="objects[0].file")


def test_non_finite_mesh_is_a_scene_error(tmp_path: Path):
    (tmp_path / "n.obj").write_text("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(SceneError, match="non-finite"):
        g.read_mesh_file(tmp_path / "n.obj")


# ------------------------------------------------------------------------------------------------
# The committed bumpy sphere: regenerated here, so its provenance is this code

def icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere: an icosahedron with each triangle split in 4, ``level`` times."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
         [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(x, float) / np.linalg.norm(x) for x in v]
    for _ in range(level):
        cache: dict[tuple[int, int], int] = {}

        def mid(a, b, cache=cache):
            k = (min(a, b), max(a, b))
            if k not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[k] = len(verts) - 1
            return cache[k]
        f = [tri for a, b, c in f for tri in
             ([a, mid(a, b), mid(c, a)], [b, mid(b, c), mid(a, b)], [c, mid(c, a), mid(b, c)],
              [mid(a, b), mid(b, c), mid(c, a)])]
    return np.array(verts), np.array(f, dtype=np.int32)


def bumpy_sphere() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Level-4 icosphere displaced radially by 1 + 0.12·sin(3x)·sin(3y)·sin(3z); angle-weighted normals."""
    d, f = icosphere(4)
    p = d * (1.0 + 0.12 * np.sin(3 * d[:, :1]) * np.sin(3 * d[:, 1:2]) * np.sin(3 * d[:, 2:3]))
    return p, g.vertex_normals(p, f, "angle"), f


def test_committed_bumpy_sphere_matches_its_generator():
    p, n, f = bumpy_sphere()
    fp, fn, ff = g.read_mesh_file(BLOB)
    np.testing.assert_array_equal(ff, f)
    # 1e-6: the file stores float32 (7 significant digits).
    np.testing.assert_allclose(fp, p, atol=1e-6)
    np.testing.assert_allclose(fn, n, atol=1e-6)
    assert BLOB.stat().st_size < 200_000
    m = meshes.TriangleMesh(fp, fn, ff, 0)
    assert _volume(m) > 0 and g.face_normals(fp, ff)[1].min() > 0


if __name__ == "__main__":          # regenerate scenes/meshes/bumpy_sphere.ply
    p, n, f = bumpy_sphere()
    _write_ply(BLOB, p, n=n, f=f, text=False,
               comments=["bumpy sphere: generated by tests/test_geometry.py bumpy_sphere()"])


# ------------------------------------------------------------------------------------------------
# Property: any placement keeps closed meshes outward and normals unit (or exactly zero)

from hypothesis import given, settings
from hypothesis import strategies as st

_angles = st.tuples(*[st.floats(-360, 360)] * 3)
_scales = st.tuples(*[st.floats(0.01, 100)] * 3)


@settings(max_examples=40, deadline=None)
@given(shape=st.sampled_from(["sphere", "box", "cylinder", "torus"]), rot=_angles, scale=_scales,
       centre=st.tuples(*[st.floats(-1e3, 1e3)] * 3), t=st.integers(3, 12))
def test_any_placement_keeps_meshes_outward(shape, rot, scale, centre, t):
    obj = SceneObject(shape=shape, rotation_deg=rot, scale=scale, center=centre, tessellation=t)
    m = meshes.object_mesh(_scene(obj), 0)
    c = np.asarray(centre)
    # Outwardness about the object's own centre (the divergence theorem is translation invariant,
    # but a 1e3 offset would cost digits); det(S) > 0 keeps the sign.
    local = meshes.TriangleMesh(m.positions - c, m.normals, m.faces, 0)
    assert _volume(local) > 0
    lens = np.linalg.norm(m.normals, axis=1)
    assert np.isfinite(m.normals).all()
    np.testing.assert_allclose(lens, 1.0, rtol=1e-12)       # exact shapes have no zero normals
