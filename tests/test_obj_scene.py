"""OBJ/MTL scenes: the reader against an independent line parser, the edge cases of an OBJ
loader's test models, the MTL mapping, the stand-in light of an emitter, the TOML round trip."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from compare.core.errors import SceneError
from compare.scene.load import load_scene
from compare.scene.meshfile import read_mesh_bytes
from compare.scene.obj_scene import emitter_light, obj_scene_toml

DATA = Path(__file__).resolve().parent / "data"
MODELS = sorted((DATA / "obj").glob("*.obj"))
CORNELL = DATA / "cornell" / "CornellBox-Original.obj"

#: The models that must fail, with the line the message names (read off each file by hand).
BAD = {
    "catmark_torus_creases0.obj": "line 62: f: normal index 1: the file defines no normals",
    "invalid-face-definition.obj": "line 15: f: 1 corners",
    "invalid-relative-texture-index.obj": "line 2: f: vertex index 1: the file defines no vertices",
    "invalid-relative-vertex-index.obj": "line 1: f: vertex index -4",
    "issue-140-zero-face-idx.obj": "line 16: f: vertex index 0 is not an OBJ index",
    "smoothing-group-two-squares.obj": "line 21: f: normal index 1",
    # "1.#IND": '#' starts a comment, leaving "v 1." with one coordinate
    "test-nan.obj": "line 14: v: 1 numbers",
    "issue-356-leading-spaces-newmtl.obj": "no faces",
    "line-prim.obj": "no faces",
    "points-prim.obj": "no faces",
}


def naive_triangle_count(text: str) -> int:
    """An independent count: sum of (corners - 2) over the 'f' lines, comments stripped."""
    n = 0
    for line in text.splitlines():
        words = line.split("#", 1)[0].split()
        if words and words[0] == "f":
            n += len(words) - 3
    return n


@pytest.mark.parametrize("path", MODELS, ids=[p.name for p in MODELS])
def test_every_model_of_the_loader_suite_loads_or_fails_with_file_and_line(path: Path):
    if path.name in BAD:
        with pytest.raises(SceneError) as info:
            load_scene(path)
        msg = str(info.value)
        assert msg.startswith(str(path)) and BAD[path.name] in msg and "\n" not in msg
        return
    scene = load_scene(path)
    text = path.read_bytes().decode("utf-8", "replace")
    md = read_mesh_bytes(path.read_bytes(), path)
    assert len(md.faces) == naive_triangle_count(text)
    # every face belongs to exactly one object of the scene
    assert sum(int(md.part_faces(o.group, o.usemtl).sum()) for o in scene.objects) == len(md.faces)


def test_the_cornell_box_maps_its_mtl():
    scene = load_scene(CORNELL)
    by_name = {o.name: scene.object_material(i) for i, o in enumerate(scene.objects)}
    assert by_name["leftwall"].diffuse == (0.63, 0.065, 0.05)        # the MTL's Kd, linear as written
    assert by_name["leftwall"].ambient == (0.63, 0.065, 0.05)
    assert by_name["shortbox"].specular == (0.725, 0.71, 0.68) and by_name["shortbox"].shininess == 200
    assert by_name["light"].emission == (17.0, 12.0, 4.0)
    (light,) = scene.lights
    assert light.kind == "spot" and light.stands_for == "light"
    # the light quad spans x -0.24..0.23, z -0.22..0.16 at y = 1.98, wound to face down
    np.testing.assert_allclose(light.position, (-0.005, 1.98, -0.03), atol=1e-12)
    np.testing.assert_allclose(light.spot_direction, (0, -1, 0), atol=1e-12)
    area = 0.47 * 0.38
    np.testing.assert_allclose(light.diffuse, np.array([17, 12, 4]) * area / math.pi, rtol=1e-12)
    assert "Ni" in scene.description                                 # left out, and said so


def test_the_stand_in_light_is_the_far_field_of_a_lambertian_disc():
    """On the axis of a disc of radius R and radiance L, a Lambertian surface facing it receives
    E = π·L·R²/(R² + d²) (the view-factor integral), so it sends out Kd·E/π = Kd·L·R²/(R² + d²).
    OpenGL gives the stand-in Kd·Ld/d² (attenuation 1/d², spot and Lambert cosines 1 on the
    axis): with Ld = L·A/π = L·R² the two agree up to the factor 1 + R²/d² -> 1 far away."""
    n = 256
    phi = np.linspace(0, 2 * np.pi, n + 1)
    ring = np.stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)], 1)[:-1]      # radius 1 in XZ
    tri = np.stack([np.zeros((n, 3)), ring, np.roll(ring, -1, 0)], 1)           # wound to face -Y
    light = emitter_light(tri, [2.0, 2.0, 2.0], "disc")
    assert light["spot_direction"] == pytest.approx([0, -1, 0])
    assert light["position"] == pytest.approx([0, 0, 0], abs=1e-12)
    r2 = 0.5 * n * math.sin(2 * math.pi / n) / math.pi          # the n-gon as the disc of its area
    for d in (10.0, 100.0, 1000.0):
        exact = 2.0 * r2 / (r2 + d * d)
        stand_in = light["diffuse"][0] / d**2
        # the n-gon differs from its disc by O(1/n²) in the near field only: far away the
        # ratio is the analytic 1 + R²/d² to rounding
        assert stand_in / exact == pytest.approx(1 + r2 / d**2, rel=1e-3 / d**2)


def test_smoothing_groups_share_normals_and_s_off_is_flat(tmp_path: Path):
    """Two unit squares meeting at a 90° fold: inside one smoothing group the fold's vertices get
    the mean of the two face normals (+Z and -X), (-1, 0, 1)/√2; with 's off' each face keeps its own."""
    body = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 -1\nv 0 1 -1\n"
    faces = "f 1 2 3 4\nf 5 1 4 6\n"
    for smooth, expect_shared in (("s 1\n", True), ("s off\n", False), ("", False)):
        p = tmp_path / f"fold{len(smooth)}.obj"
        p.write_text(body + smooth + faces)
        scene = load_scene(p)
        from compare.scene.meshes import object_mesh
        m = object_mesh(scene, 0)
        on_fold = np.isclose(m.positions[:, 0], 0) & np.isclose(m.positions[:, 2], 0)
        if expect_shared:
            assert on_fold.sum() == 2 and len(m.positions) == 6
            np.testing.assert_allclose(m.normals[on_fold], np.tile([-1, 0, 1], (2, 1)) / math.sqrt(2), atol=1e-12)
        else:
            assert on_fold.sum() == 4 and len(m.positions) == 8
            face_normals = {tuple(np.round(n, 12)) for n in m.normals[on_fold]}
            assert face_normals == {(0.0, 0.0, 1.0), (-1.0, 0.0, 0.0)}


def test_vertices_are_neither_merged_nor_reordered(tmp_path: Path):
    p = tmp_path / "dup.obj"
    # two triangles written with duplicate positions; the second uses vertices in reverse order
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\ns 1\nf 1 2 3\nf 4 5 6\n")
    md = read_mesh_bytes(p.read_bytes(), p)
    np.testing.assert_array_equal(md.positions, np.loadtxt(p, usecols=(1, 2, 3), max_rows=6))
    np.testing.assert_array_equal(md.faces, [[0, 1, 2], [3, 4, 5]])


def test_corner_normals_and_negative_indices(tmp_path: Path):
    p = tmp_path / "q.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 2\nvt 0 0\nf -4/-1/-1 -3/1/1 -2//1\n"
                 .replace("-2//1", "-2/1/-1"))
    md = read_mesh_bytes(p.read_bytes(), p)
    np.testing.assert_array_equal(md.faces, [[0, 1, 2]])
    np.testing.assert_array_equal(md.normals, np.tile([0, 0, 1.0], (3, 1)))


@pytest.mark.parametrize("text,needle", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2 3\n", "line 4: f: corners written with different"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.5\n", "line 4: f: '3.5' is not an integer"),
    ("v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", "line 2: v: 'x' is not a number"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: f: vertex index 4 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nbogus 1\nf 1 2 3\n", "line 4: unknown statement 'bogus'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nv nan 0 0\n", "line 5: v: non-finite"),
])
def test_malformed_obj_names_the_line_and_statement(tmp_path: Path, text, needle):
    p = tmp_path / "bad.obj"
    p.write_text(text)
    with pytest.raises(SceneError, match=re.escape(needle)):
        load_scene(p)


def test_malformed_mtl_names_its_file_line_and_key(tmp_path: Path):
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 0.5 0.5\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    with pytest.raises(SceneError, match=r"m\.mtl: line 2: Kd: 2 values"):
        load_scene(tmp_path / "m.obj")


def test_illum_and_dissolve_are_mapped_or_recorded(tmp_path: Path):
    (tmp_path / "m.mtl").write_text("newmtl flat\nillum 0\nKd 0.2 0.4 0.6\nnewmtl matte\nillum 1\nKs 1 1 1\n"
                                    "newmtl glass\nillum 7\nd 0.5\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                    "usemtl flat\nf 1 2 3\nusemtl matte\nf 1 2 3\nusemtl glass\nf 1 2 3\n")
    scene = load_scene(tmp_path / "m.obj")
    flat, matte = (scene.material(n) for n in ("flat", "matte"))
    assert scene.material("glass").specular == (0, 0, 0)          # the MTL gives no Ks: OpenGL default
    assert flat.emission == (0.2, 0.4, 0.6) and flat.diffuse == (0, 0, 0)
    assert matte.specular == (0, 0, 0)
    assert "illum 7 read as 2" in scene.description and "opacity 0.5 left out" in scene.description


def test_import_writes_an_equivalent_editable_scene(tmp_path: Path, capsys):
    out = tmp_path / "sub" / "cornell.toml"
    out.parent.mkdir()
    assert main(["import", str(CORNELL), "--out", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# Imported from CornellBox-Original.obj") and "stands_for" in text
    from_toml, from_obj = load_scene(out), load_scene(CORNELL)
    assert replace(from_toml, source=None, objects=()) == replace(from_obj, source=None, objects=())
    for a, b in zip(from_toml.objects, from_obj.objects, strict=True):
        assert a.file.resolve() == b.file.resolve() and replace(a, file=None) == replace(b, file=None)
    assert main(["import", str(CORNELL), "--out", str(out)]) == 2                    # exists
    assert "exists" in capsys.readouterr().err


def test_toml_text_keeps_the_obj_path_relative(tmp_path: Path):
    text = obj_scene_toml(CORNELL, tmp_path / "x.toml")
    rel = re.search(r'file = "([^"]+)"', text).group(1)
    assert (tmp_path / rel).resolve() == CORNELL.resolve()


def test_group_on_a_ply_mesh_and_unknown_group_are_refused(tmp_path: Path):
    obj = tmp_path / "t.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\ng a\nf 1 2 3\n")
    scene = f'[[objects]]\nshape = "mesh"\nfile = "{obj.name}"\ngroup = "b"\n'
    (tmp_path / "s.toml").write_text(scene)
    with pytest.raises(SceneError, match=r"objects\[0\]\.group: got 'b', expected a group of t\.obj.*it has: a"):
        load_scene(tmp_path / "s.toml")
    (tmp_path / "s2.toml").write_text('[[lights]]\nstands_for = "nothing"\n')
    with pytest.raises(SceneError, match=r"lights\[0\]\.stands_for"):
        load_scene(tmp_path / "s2.toml")


def test_the_reference_skips_the_stand_in_and_keeps_the_area_emitter():
    from compare.reference.translate import plan_scene
    plan = plan_scene(load_scene(CORNELL))
    emitters = [k for k, v in plan.scene_dict.items() if isinstance(v, dict) and "emitter" in v]
    assert len(emitters) == 1
    assert not any(k.startswith("light_") for k in plan.scene_dict)
    assert "stands in for the area emitter" in repr(plan.settings) + repr(plan.left_out)


def _mean_rgb(result, index: int) -> np.ndarray:
    from compare.core.colour import xyz_to_linear_srgb
    mask = result.object_id == index
    assert mask.sum() >= 4
    return xyz_to_linear_srgb(result.xyz)[mask].mean(axis=0)


def test_the_cornell_box_heuristic_is_lit_by_the_stand_in_and_its_red_wall_is_red():
    import compare
    scene = load_scene(CORNELL)
    scene = replace(scene, image=replace(scene.image, width=64, height=48))
    names = [o.name for o in scene.objects]
    lit = compare.render_heuristic(scene)
    unlit = compare.render_heuristic(replace(scene, lights=()))
    red = _mean_rgb(lit, names.index("leftwall"))
    assert red[0] > 3 * red[1] and red[0] > 3 * red[2]
    # what the stand-in adds to the (near-white) floor has the emitter's colour, Ke = 17:12:4;
    # below its centre it is Kd·Ld/d² = 0.725·(17·0.1786/π)/1.98² = 0.18 in red, less off-centre
    added = _mean_rgb(lit, names.index("floor")) - _mean_rgb(unlit, names.index("floor"))
    assert 0.02 < added[0] < 0.18 and added[0] > added[1] > added[2] > 0


@pytest.mark.reference
def test_the_cornell_box_reference_is_lit_by_its_area_emitter_and_its_red_wall_is_red(tmp_path):
    import compare
    scene = load_scene(CORNELL)
    scene = replace(scene, image=replace(scene.image, width=48, height=36))
    names = [o.name for o in scene.objects]
    ref = compare.render_reference(scene, spp=32, cache_dir=tmp_path)
    red = _mean_rgb(ref, names.index("leftwall"))
    # the wall sees only the area emitter (and the ambient environment through the open side)
    assert red[0] > 3 * red[1] and red[0] > 3 * red[2]
    assert _mean_rgb(ref, names.index("light")).min() > 1.0            # the emitter seen directly: Ke


def test_a_file_without_emitters_gets_a_recorded_headlight():
    scene = load_scene(DATA / "obj" / "no_material.obj")
    (light,) = scene.lights
    view = np.subtract(scene.camera.target, scene.camera.eye)
    assert light.kind == "directional" and not light.stands_for
    np.testing.assert_allclose(light.direction, view / np.linalg.norm(view), atol=1e-12)
    assert "headlight" in scene.description and "camera framing the bounding box" in scene.description


def test_positions_are_the_correctly_rounded_values_of_the_text():
    """The bulk conversion against Python's float() (correctly rounded): exact for the 6-9
    significant digits exporters write, within one ulp for 17 digits."""
    from compare.scene.obj import parse_obj
    rng = np.random.default_rng(11)
    vals = rng.standard_normal((300, 3)) * 10.0 ** rng.integers(-6, 6, (300, 3))
    for fmt, ulps in (("%.6f", 0), ("%.8e", 0), ("%.9g", 0), ("%.17g", 1)):
        text = "".join("v " + " ".join(fmt % x for x in row) + "\n" for row in vals) + "f 1 2 3\n"
        got = parse_obj(text.encode()).positions
        expected = np.array([[float(fmt % x) for x in row] for row in vals])
        if ulps:
            np.testing.assert_array_max_ulp(got, expected, maxulp=ulps)
        else:
            np.testing.assert_array_equal(got, expected)
