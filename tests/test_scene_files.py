"""The files a scene names are checked before they are opened: kind, length, size, PLY header."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import pytest

from compare.cli import main
from compare.core.errors import SceneError
from compare.scene.load import load_scene, loads_scene

SPHERE = 'name = "t"\n[[lights]]\n[[objects]]\nshape = "sphere"\n'
PLY_HEAD = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            b"element face 1\nproperty list uchar %s vertex_indices\nend_header\n")
PLY_BODY = b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"


def _mesh_scene(tmp_path: Path, name: str) -> Path:
    f = tmp_path / "s.toml"
    f.write_text(f'name = "t"\n[[objects]]\nshape = "mesh"\nfile = "{name}"\n')
    return f


def test_a_directory_is_reported_as_a_directory(tmp_path: Path):
    with pytest.raises(SceneError, match="is a directory, expected a regular scene file"):
        load_scene(tmp_path)


@pytest.mark.timeout(20)
def test_a_fifo_is_refused_without_opening_it(tmp_path: Path):
    """Opening a FIFO with no writer blocks forever: the test would hang, not fail, without the stat."""
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(SceneError, match="is a FIFO"):
        load_scene(fifo)
    os.mkfifo(tmp_path / "pipe.ply")
    with pytest.raises(SceneError, match="is a FIFO") as info:
        load_scene(_mesh_scene(tmp_path, "pipe.ply"))
    assert info.value.key == "objects[0].file"


@pytest.mark.timeout(20)
def test_a_device_is_refused(tmp_path: Path):
    """/dev/zero never ends: reading it whole would exhaust memory."""
    with pytest.raises(SceneError, match="is a character device"):
        load_scene("/dev/zero")
    (tmp_path / "zero.ply").symlink_to("/dev/zero")
    with pytest.raises(SceneError, match="is a character device"):
        load_scene(_mesh_scene(tmp_path, "zero.ply"))


def test_float_face_indices_are_refused_not_truncated(tmp_path: Path):
    (tmp_path / "int.ply").write_bytes(PLY_HEAD % b"int" + PLY_BODY)
    assert load_scene(_mesh_scene(tmp_path, "int.ply")).objects[0].shape == "mesh"   # the control
    (tmp_path / "float.ply").write_bytes(PLY_HEAD % b"float" + b"0 0 0\n1 0 0\n0 1 0\n3 0.4 1.6 2.2\n")
    with pytest.raises(SceneError, match="face indices of type 'float', expected an integer type"):
        load_scene(_mesh_scene(tmp_path, "float.ply"))


@pytest.mark.parametrize("fmt", [b"ascii 1.0", b"binary_little_endian 1.0"])
def test_a_header_claiming_more_elements_than_the_file_holds(tmp_path: Path, fmt: bytes):
    head = (b"ply\nformat " + fmt + b"\nelement vertex 1000000000000\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    (tmp_path / "liar.ply").write_bytes(head + b"\x00" * 64)
    with pytest.raises(SceneError, match="header claims 1000000000000 vertex elements"):
        load_scene(_mesh_scene(tmp_path, "liar.ply"))


def test_a_tiny_spectrum_gives_its_error_and_no_numpy_warning(recwarn):
    text = SPHERE.replace("[[lights]]", "[[lights]]\nspectrum = {wavelengths_nm = [400, 500], values = [1e-320, 1e-320]}")
    warnings.simplefilter("always")
    with pytest.raises(SceneError, match="lights\\[0\\].spectrum: .*not finite"):
        loads_scene(text)
    assert [str(w.message) for w in recwarn] == []


def test_long_values_give_a_bounded_message():
    """A 100,000-character spectrum name made a 101 KB message; it stays one short line."""
    text = SPHERE.replace("[[lights]]", '[[lights]]\nspectrum = "' + "x" * 100_000 + '"')
    with pytest.raises(SceneError) as info:
        loads_scene(text, "s.toml")
    assert str(info.value).startswith("s.toml: lights[0].spectrum: got 'xxx")
    assert len(str(info.value)) <= 700 and "\n" not in str(info.value)


@pytest.mark.parametrize("kind", ["directory", "fifo"])
def test_cli_says_what_the_scene_path_is(tmp_path: Path, capsys, kind: str):
    path = tmp_path / "scene.toml"
    path.mkdir() if kind == "directory" else os.mkfifo(path)
    rc = main(["render", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert ("is a directory" if kind == "directory" else "is a FIFO") in err
    assert not (tmp_path / "out").exists()
