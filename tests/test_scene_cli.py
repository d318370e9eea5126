"""Bad scene files through the CLI: exit code 2, one line naming the file and key, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from compare.cli import main

GOOD = """name = "ok"
[image]
width = 8
height = 6
[[lights]]
[[objects]]
shape = "sphere"
"""

CASES = [
    ("malformed", "name = \n[image", None),
    ("wrong type", GOOD.replace("width = 8", 'width = "8"'), "image.width"),
    ("nan", GOOD.replace('shape = "sphere"', 'shape = "sphere"\nradius = nan'), "objects[0].radius"),
    ("infinite", GOOD.replace("[[lights]]", "[[lights]]\ndirection = [-inf, 0, 0]"), "lights[0].direction[0]"),
    ("negative shininess", GOOD + '[[materials]]\nname = "m"\nshininess = -1\n', "materials[0].shininess"),
    ("cutoff 120", GOOD.replace("[[lights]]", '[[lights]]\nkind = "spot"\nspot_cutoff_deg = 120'),
     "lights[0].spot_cutoff_deg"),
    ("zero-length direction", GOOD.replace("[[lights]]", "[[lights]]\ndirection = [0, 0, 0]"),
     "lights[0].direction"),
    ("missing mesh", GOOD.replace('shape = "sphere"', 'shape = "mesh"\nfile = "gone.ply"'), "objects[0].file"),
    ("corrupt mesh", GOOD.replace('shape = "sphere"', 'shape = "mesh"\nfile = "bad.ply"'), "objects[0].file"),
    ("huge image", GOOD.replace("width = 8\nheight = 6", "width = 100000\nheight = 100000"), "image.width"),
    ("unknown key", GOOD.replace("[image]", "[image]\ndepth = 3"), "image.depth"),
]


@pytest.mark.parametrize("case,text,key", CASES, ids=[c[0] for c in CASES])
def test_bad_scene_exits_2_with_one_line_and_writes_nothing(tmp_path: Path, capsys, case, text, key):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                       b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0\n")
    out = tmp_path / "out"
    rc = main(["render", str(scene), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("error: ")
    assert str(scene) in err
    if key is not None:
        assert f": {key}: " in err
    assert "Traceback" not in err
    assert not out.exists()          # nothing written, not even the output folder


def test_good_scene_renders(tmp_path: Path, capsys):
    """The control case: the same file without the defect renders and writes its outputs."""
    scene = tmp_path / "ok.toml"
    scene.write_text(GOOD)
    out = tmp_path / "out"
    assert main(["render", str(scene), "--out", str(out)]) == 0
    assert sorted(p.suffix for p in out.iterdir()) == [".exr", ".png"]
