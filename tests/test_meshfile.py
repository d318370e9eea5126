"""compare.scene.meshfile: the numpy PLY reader against plyfile (an independent implementation), and bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from compare.core.errors import SceneError
from compare.scene.meshfile import fan_triangulate, read_mesh_file

RNG = np.random.default_rng(7)


def _vertices(n: int, normals: bool, extra: bool) -> np.ndarray:
    fields = [("x", "f4"), ("y", "f8"), ("z", "f4")]
    if normals:
        fields += [("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
    if extra:                                   # properties the reader must step over
        fields += [("red", "u1"), ("confidence", "i2")]
    v = np.zeros(n, dtype=fields)
    for name in v.dtype.names:
        v[name] = RNG.uniform(-3, 3, n) if v.dtype[name].kind == "f" else RNG.integers(0, 100, n)
    return v


def _faces(polys, index_type="i4", count_type="u1", extra=False) -> PlyElement:
    fields = [("vertex_indices", "O")] + ([("flags", "u2")] if extra else [])
    f = np.empty(len(polys), dtype=fields)
    f["vertex_indices"] = [np.asarray(p, dtype=index_type) for p in polys]
    if extra:
        f["flags"] = np.arange(len(polys))
    return PlyElement.describe(f, "face", len_types={"vertex_indices": count_type},
                               val_types={"vertex_indices": index_type})


def _write(path: Path, text: bool, byte_order: str = "<", n_vertices=50, polys=None, normals=True,
           extra=False, index_type="i4", count_type="u1") -> Path:
    v = _vertices(n_vertices, normals, extra)
    if polys is None:
        polys = [RNG.choice(n_vertices, 3, replace=False) for _ in range(80)]
    els = [PlyElement.describe(v, "vertex"), _faces(polys, index_type, count_type, extra)]
    if extra:                                   # an element the reader does not need, between the two
        m = np.zeros(2, dtype=[("ambient_red", "u1"), ("shine", "f4")])
        els.insert(1, PlyElement.describe(m, "material"))
    PlyData(els, text=text, byte_order=byte_order, comments=["written by plyfile"]).write(str(path))
    return path


def _plyfile_mesh(path: Path):
    ply = PlyData.read(str(path))
    v = ply["vertex"].data
    pos = np.stack([np.asarray(v[c], dtype=np.float64) for c in "xyz"], 1)
    flat = np.concatenate([np.asarray(r, dtype=np.int64) for r in ply["face"].data["vertex_indices"]])
    lengths = np.array([len(r) for r in ply["face"].data["vertex_indices"]])
    nrm = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("nx", "ny", "nz")], 1) \
        if "nx" in v.dtype.names else None
    return pos, nrm, fan_triangulate(flat, lengths)


CASES = {
    "ascii": {"text": True},
    "binary-le": {"text": False},
    "binary-be": {"text": False, "byte_order": ">"},
    "ascii-extra-elements-and-properties": {"text": True, "extra": True},
    "binary-extra-elements-and-properties": {"text": False, "extra": True},
    "binary-uint-indices-ushort-counts": {"text": False, "index_type": "u4", "count_type": "u2"},
    "ascii-no-normals": {"text": True, "normals": False},
    "ascii-quads-and-pentagons": {"text": True, "polys": [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9, 10, 11]]},
    "binary-quads-only": {"text": False, "polys": [[0, 1, 2, 3], [4, 5, 6, 7]]},
    "binary-mixed-polygons": {"text": False, "polys": [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9, 10, 11]]},
}


@pytest.mark.parametrize("case", list(CASES))
def test_reader_agrees_with_plyfile(tmp_path: Path, case):
    path = _write(tmp_path / "m.ply", **CASES[case])
    ours = read_mesh_file(path)
    pos, nrm, faces = _plyfile_mesh(path)
    # float32 in the file -> float64 exactly in both readers; ASCII is printed with repr precision
    np.testing.assert_array_equal(ours.positions, pos)
    np.testing.assert_array_equal(ours.faces, faces)
    if nrm is None:
        assert ours.normals is None
    else:
        unit = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        np.testing.assert_allclose(ours.normals, unit, rtol=0, atol=1e-15)


def test_fan_triangulation_of_a_quad_and_a_pentagon():
    t = fan_triangulate(np.array([0, 1, 2, 3, 10, 11, 12, 13, 14]), np.array([4, 5]))
    np.testing.assert_array_equal(t, [[0, 1, 2], [0, 2, 3], [10, 11, 12], [10, 12, 13], [10, 13, 14]])


HEADER = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
FACE = b"element face 1\nproperty list uchar int vertex_indices\nend_header\n"
VERTS = b"0 0 0\n1 0 0\n0 1 0\n"

BAD = {
    "no magic": (b"plx\n" + HEADER[4:] + FACE + VERTS + b"3 0 1 2\n", "not a PLY file"),
    "no end_header": (HEADER, "end_header"),
    "unsupported format": (HEADER.replace(b"ascii 1.0", b"binary_middle_endian 1.0") + FACE, "unsupported PLY format"),
    "unknown type": (HEADER.replace(b"float z", b"flaot z") + FACE + VERTS + b"3 0 1 2\n", "header line 6"),
    "float index type": (HEADER + FACE.replace(b"uchar int", b"uchar float") + VERTS + b"3 0 1 2\n",
                         "must have an integer type"),
    "float count type": (HEADER + FACE.replace(b"uchar int", b"float int") + VERTS + b"3 0 1 2\n",
                         "integer type"),
    "float index value": (HEADER + FACE + VERTS + b"3 0 1.5 2\n", "'1.5' is not an integer"),
    "float-looking integer": (HEADER + FACE + VERTS + b"3 0 1.0 2\n", "'1.0' is not an integer"),
    "row too long": (HEADER + FACE + b"0 0 0 7\n1 0 0\n0 1 0\n" + b"3 0 1 2\n", "row 0: 4 values, expected 3"),
    "list longer than its row": (HEADER + FACE + VERTS + b"4 0 1 2\n", "declares 4 values"),
    "truncated ascii": (HEADER + FACE + VERTS, "truncated"),
    "not a number": (HEADER + FACE + b"0 0 zero\n1 0 0\n0 1 0\n3 0 1 2\n", "'zero' is not a number"),
    "index out of range": (HEADER + FACE + VERTS + b"3 0 1 3\n", "out of range 0..2"),
    "negative index": (HEADER + FACE + VERTS + b"3 0 -1 2\n", "out of range"),
    "two-vertex face": (HEADER + FACE + VERTS + b"2 0 1\n", "a face with 2 vertices"),
    "nan coordinate": (HEADER + FACE + b"0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n", "non-finite"),
    "no faces element": (HEADER + b"end_header\n" + VERTS, "no 'face' element"),
    "no z": (HEADER.replace(b"property float z\n", b"") + FACE + b"0 0\n1 0\n0 1\n3 0 1 2\n", "'z'"),
    "truncated binary": (HEADER.replace(b"ascii", b"binary_little_endian") + FACE
                         + np.zeros(5, "<f4").tobytes(), "truncated"),
    "huge element count": (HEADER.replace(b"ascii", b"binary_little_endian").replace(b"vertex 3", b"vertex 99999999999")
                           + FACE + np.zeros(9, "<f4").tobytes(), "truncated"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_ply_is_a_scene_error_naming_the_file_and_the_problem(tmp_path: Path, case):
    content, fragment = BAD[case]
    (tmp_path / "bad.ply").write_bytes(content)
    with pytest.raises(SceneError) as info:
        read_mesh_file(tmp_path / "bad.ply", file="s.toml", key="objects[0].file")
    msg = str(info.value)
    assert msg.startswith("s.toml: objects[0].file: got ") and "bad.ply" in msg
    assert fragment in msg


def test_a_float_index_is_refused_in_binary_too(tmp_path: Path):
    """A binary file declaring float indices: refused from the header, not truncated to 0, 1, 2."""
    body = np.zeros(9, "<f4").tobytes() + b"\x03" + np.array([0.0, 1.0, 2.0], "<f4").tobytes()
    (tmp_path / "f.ply").write_bytes(HEADER.replace(b"ascii", b"binary_little_endian")
                                     + FACE.replace(b"uchar int", b"uchar float") + body)
    with pytest.raises(SceneError, match="integer type"):
        read_mesh_file(tmp_path / "f.ply")


def test_crlf_ascii_and_blank_trailing_lines(tmp_path: Path):
    (tmp_path / "w.ply").write_bytes((HEADER + FACE + VERTS + b"3 0 1 2\n\n\n").replace(b"\n", b"\r\n"))
    m = read_mesh_file(tmp_path / "w.ply")
    np.testing.assert_array_equal(m.faces, [[0, 1, 2]])
    np.testing.assert_array_equal(m.positions, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
