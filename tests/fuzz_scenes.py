"""Mutated scene files and meshes for the fuzzing tests (tests/test_scene_fuzz.py).

Every mutation starts from a scene of the suite (``scenes/*.toml``) or one of its meshes and
breaks it one way: a deleted key, a value of another type, an extreme number (310-digit and
4301-digit integers, 1e308, the smallest denormal, NaN), deep nesting, a long string, a
truncated file, flipped bytes, a mesh with a lying header, float face indices, NaN vertices,
out-of-range indices, or a path that is a directory, a FIFO, ``/dev/zero`` or a name too long.
A mutation is a pure function of a ``random.Random``: the hypothesis strategies draw the
generator, the slow run seeds it with the file's index, so any file can be made again.
"""

from __future__ import annotations

import copy
import os
import random
import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import tomli_w

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
MESH = SCENES / "meshes" / "bumpy_sphere.ply"
BASE_TEXTS = {p.stem: p.read_text(encoding="utf-8") for p in sorted(SCENES.glob("*.toml"))}
BASE_DOCS = {n: tomllib.loads(t) for n, t in BASE_TEXTS.items()}

TRI_PLY = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
           b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
TRI_OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n"

# Values a field should never be given: each is a way real files went wrong.
WEIRD: list[Any] = [
    10**309, -(10**309), 10**400, 2**63, -(2**63) - 1, 2**64, 1e308, -1e308, 5e-324, -5e-324, 1e-320,
    0, -0.0, 1, -1, float("nan"), float("inf"), float("-inf"), True, False, "", "x" * 10_000, "\x00",
    "a\nb", "mono:", "mono:nan", "mono:1e999", "D65", "ColorChecker N Ohta:dark skin", "/dev/zero",
    "../" * 50 + "x.ply", "a" * 300 + ".ply", [], [0], [1, 2], [1, 2, 3, 4], [[1, 2, 3]], ["a", "b", "c"],
    [1e308, 1e308, 1e308], [10**309, 0, 0], {}, {"a": 1}, {"wavelengths_nm": [400], "values": [1]},
    {"wavelengths_nm": [400, 500], "values": [1e-320, 1e-320]}, list(range(1000)),
]


def _paths(d: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path (tuples of keys and indices) of a parsed TOML document."""
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(prefix + (i,))
            out.extend(_paths(v, prefix + (i,)))
    return out


def _parent(doc: Any, path: tuple) -> tuple[Any, Any]:
    for k in path[:-1]:
        doc = doc[k]
    return doc, path[-1]


def _nested(depth: int, leaf: Any, rng: random.Random) -> Any:
    for _ in range(depth):
        leaf = [leaf] if rng.random() < 0.5 else {"a": leaf}
    return leaf


def _weird(rng: random.Random) -> Any:
    kind = rng.random()
    if kind < 0.6:
        return copy.deepcopy(rng.choice(WEIRD))
    if kind < 0.75:
        return _nested(rng.randint(2, 60), rng.choice([1, "x", 1.5]), rng)
    if kind < 0.9:
        return rng.choice([rng.uniform(-1e20, 1e20), rng.randint(-10**20, 10**20), 10 ** rng.randint(1, 330)])
    return "".join(chr(rng.randint(1, 0x2FFF)) for _ in range(rng.randint(0, 40)))


# ----------------------------------------------------------------------------- document mutations

def delete_key(doc: dict, rng: random.Random) -> None:
    paths = _paths(doc)
    if paths:
        parent, k = _parent(doc, rng.choice(paths))
        del parent[k]


def replace_value(doc: dict, rng: random.Random) -> None:
    paths = _paths(doc)
    if paths:
        parent, k = _parent(doc, rng.choice(paths))
        parent[k] = _weird(rng)


def add_unknown_key(doc: dict, rng: random.Random) -> None:
    tables = [p for p in _paths(doc) if isinstance(_parent(doc, p)[0][_parent(doc, p)[1]], dict)]
    target = doc
    if tables and rng.random() < 0.7:
        parent, k = _parent(doc, rng.choice(tables))
        target = parent[k]
    target[rng.choice(["radius", "zz", "kind", "spectrum", "file", "x" * 300, "a\nb"])] = _weird(rng)


def multiply_entries(doc: dict, rng: random.Random) -> None:
    arrays = [k for k, v in doc.items() if isinstance(v, list) and v and isinstance(v[0], dict)]
    if arrays:
        k = rng.choice(arrays)
        doc[k] = doc[k] * rng.choice([2, 9, 50])


def perturb_number(doc: dict, rng: random.Random) -> None:
    """Scale one number by a plausible factor or flip its sign: often still a valid scene."""
    paths = [p for p in _paths(doc) if isinstance(_parent(doc, p)[0][_parent(doc, p)[1]], (int, float))
             and not isinstance(_parent(doc, p)[0][_parent(doc, p)[1]], bool)]
    if paths:
        parent, k = _parent(doc, rng.choice(paths))
        x = parent[k]
        factor = rng.choice([0.5, 0.9, 1.1, 2.0, 10.0, -1.0, 0.0])
        # integers stay integers, exactly (an earlier mutation may have made one of 400 digits)
        parent[k] = x * int(factor * 10) // 10 if isinstance(x, int) else x * factor


DOC_MUTATIONS: tuple[Callable[[dict, random.Random], None], ...] = (
    delete_key, delete_key, replace_value, replace_value, add_unknown_key, multiply_entries,
    perturb_number, perturb_number, perturb_number)


# ----------------------------------------------------------------------------- text mutations

def truncate(text: bytes, rng: random.Random) -> bytes:
    return text[: rng.randint(0, len(text))]


def flip_bytes(text: bytes, rng: random.Random) -> bytes:
    b = bytearray(text)
    for _ in range(rng.randint(1, 8)):
        if b:
            b[rng.randrange(len(b))] = rng.randrange(256)
    return bytes(b)


def insert_number(text: bytes, rng: random.Random) -> bytes:
    """Replace one number literal by a 310- or 4301-digit integer, or by deep nesting."""
    nums = list(re.finditer(rb"(?<=[=\[, ])-?\d+(\.\d+)?(?=[\],\n ])", text))
    if not nums:
        return text
    m = rng.choice(nums)
    n = rng.choice([310, 400, 4300, 4301, 5000])
    new = rng.choice([b"1" + b"0" * (n - 1), b"[" * n + b"]" * n, b"{a=" * (n // 10) + b"1" + b"}" * (n // 10)])
    return text[: m.start()] + new + text[m.end():]


def duplicate_line(text: bytes, rng: random.Random) -> bytes:
    lines = text.split(b"\n")
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])
    return b"\n".join(lines)


TEXT_MUTATIONS: tuple[Callable[[bytes, random.Random], bytes], ...] = (
    truncate, flip_bytes, insert_number, insert_number, duplicate_line)


# ----------------------------------------------------------------------------- mesh mutations

def mesh_bytes(rng: random.Random) -> tuple[str, bytes]:
    """A broken mesh (name with its extension, content) made from the suite's PLY or a small one."""
    base = rng.choice([MESH.read_bytes(), TRI_PLY, TRI_OBJ])
    ext = ".obj" if base is TRI_OBJ else ".ply"
    kind = rng.randrange(9)
    if kind == 0:
        data = base[: rng.randint(0, len(base))]
    elif kind == 1:
        data = flip_bytes(base, rng)
    elif kind == 2:   # a header that claims more than the file holds
        data = re.sub(rb"element (vertex|face) \d+", lambda m: b"element " + m.group(1) + b" "
                      + str(rng.choice([10**12, 10**18, 10**30, 0, 4])).encode(), base, count=1)
    elif kind == 3:   # float face indices
        data = base.replace(b"uchar int vertex_indices", b"uchar float vertex_indices")
    elif kind == 4:   # NaN vertices / out-of-range indices (ASCII)
        data = TRI_PLY.replace(b"0 1 0\n", rng.choice([b"nan 1 0\n", b"inf 0 0\n"])) if rng.random() < 0.5 \
            else TRI_PLY.replace(b"3 0 1 2", rng.choice([b"3 0 1 7", b"3 0 1 -1", b"3 0 1 99999999999"]))
    elif kind == 5:
        data = b""
    elif kind == 6:
        data = TRI_OBJ.replace(b"f 1//1 2//1 3//1", rng.choice([b"f 1 2 9", b"f 1.5 2 3", b"f 1", b"f 0 1 2",
                                                               b"f " + b"1 " * 100000]))
        ext = ".obj"
    elif kind == 7:
        data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 400)))
    else:
        data = base
    return ext, data


SPECIAL_PATHS = ("directory", "fifo", "dev_zero", "missing", "loop", "long_name")


def make_special(folder: Path, kind: str, ext: str = ".ply") -> str:
    """A path (relative to ``folder``) that is not a regular file, created in ``folder``."""
    name = f"special_{kind}{ext}"
    p = folder / name
    if kind == "directory":
        p.mkdir(exist_ok=True)
    elif kind == "fifo":
        if not p.exists():
            os.mkfifo(p)
    elif kind == "dev_zero":
        if not p.is_symlink():
            p.symlink_to("/dev/zero")
    elif kind == "loop":
        if not p.is_symlink():
            p.symlink_to(name)
    elif kind == "long_name":
        return "a" * 300 + ext
    return name


# ----------------------------------------------------------------------------- one fuzzed file

def make_case(rng: random.Random, folder: Path, index: int) -> Path:
    """Write one mutated scene (and any mesh it names) into ``folder``; return the scene's path."""
    name = rng.choice(sorted(BASE_TEXTS))
    doc = copy.deepcopy(BASE_DOCS[name])
    choice = rng.random()
    meshes = folder / "meshes"                 # the suite's relative mesh paths resolve here too
    if not meshes.is_symlink():
        meshes.symlink_to(MESH.parent)
    mesh_objects = [o for o in doc.get("objects", []) if o.get("shape") == "mesh"]
    if choice < 0.15 or (choice < 0.3 and mesh_objects):
        # a mesh object whose file is broken, or is not a regular file
        objs = doc.setdefault("objects", [])
        if not mesh_objects:
            objs.append({"shape": "mesh", "file": ""})
            mesh_objects = [objs[-1]]
        if rng.random() < 0.3:
            rel = make_special(folder, rng.choice(SPECIAL_PATHS), rng.choice([".ply", ".obj"]))
        else:
            ext, data = mesh_bytes(rng)
            rel = f"mesh{index}{ext}"
            (folder / rel).write_bytes(data)
        rng.choice(mesh_objects)["file"] = rel
    elif choice < 0.7:
        for _ in range(rng.randint(1, 3)):
            rng.choice(DOC_MUTATIONS)(doc, rng)
    try:
        text = tomli_w.dumps(doc).encode()
    except (ValueError, TypeError, RecursionError):    # tomli_w refuses some values (NaN keys, depth)
        text = BASE_TEXTS[name].encode()
    if choice >= 0.7:
        text = rng.choice(TEXT_MUTATIONS)(BASE_TEXTS[name].encode(), rng)
    path = folder / f"case{index}.toml"
    path.write_bytes(text)
    return path


# ----------------------------------------------------------------------------- the fixed corpus

def _sphere(extra_top: str = "", extra_object: str = "", section: str = "") -> str:
    return (f'name = "fuzz"\n{extra_top}[image]\nwidth = 8\nheight = 6\n[[lights]]\n[[objects]]\n'
            f'shape = "sphere"\n{extra_object}{section}')


def corpus() -> dict[str, bytes]:
    """The fixed corpus (file name -> bytes): each case that once ended in a traceback, or in an
    unbounded message, a warning beside an error, or an accepted file that renders nothing."""
    big = "1" + "0" * 309
    mesh = lambda f: _sphere().replace('shape = "sphere"\n', f'shape = "mesh"\nfile = "{f}"\n')
    return {
        "int_310_digits_background.toml": _sphere(f"background = [{big}, 0, 0]\n").encode(),
        "int_310_digits_fov.toml": _sphere(section=f"[camera]\nfov_y_deg = {big}\n").encode(),
        "int_310_digits_cutoff.toml": _sphere().replace("[[lights]]\n", f'[[lights]]\nkind = "spot"\n'
                                                          f"spot_cutoff_deg = {big}\n").encode(),
        "int_4301_digits_width.toml": _sphere().replace("width = 8", "width = 1" + "0" * 4300).encode(),
        "nested_arrays_500.toml": _sphere("background = " + "[" * 500 + "]" * 500 + "\n").encode(),
        "nested_inline_tables_340.toml": _sphere("background = " + "{a=" * 340 + "1" + "}" * 340 + "\n").encode(),
        "nested_arrays_50.toml": _sphere("background = " + "[" * 50 + "]" * 50 + "\n").encode(),
        "mesh_name_300_bytes.toml": mesh("a" * 300 + ".ply").encode(),
        "mesh_path_5000_bytes.toml": mesh(("a" * 200 + "/") * 25 + "x.ply").encode(),
        "mesh_path_nul.toml": mesh("a\\u0000.ply").encode(),
        "spectrum_name_100000.toml": _sphere().replace("[[lights]]\n", '[[lights]]\nspectrum = "'
                                                          + "x" * 100_000 + '"\n').encode(),
        "spectrum_tiny.toml": _sphere().replace("[[lights]]\n", "[[lights]]\nspectrum = { wavelengths_nm = "
                                                  "[400, 500], values = [1e-320, 1e-320] }\n").encode(),
        "fov_1e-320.toml": _sphere(section="[camera]\nfov_y_deg = 1e-320\n").encode(),
        "far_near_1e30.toml": _sphere(section="[camera]\nnear = 1e-15\nfar = 1e15\n").encode(),
        "mesh_float_indices.toml": mesh("float_indices.ply").encode(),
        "float_indices.ply": TRI_PLY.replace(b"uchar int", b"uchar float").replace(b"3 0 1 2", b"3 0.4 1.6 2.2"),
        "mesh_header_1e12.toml": mesh("header_1e12.ply").encode(),
        "header_1e12.ply": TRI_PLY.replace(b"element vertex 3", b"element vertex 1000000000000"),
        "mesh_nan_vertex.toml": mesh("nan_vertex.ply").encode(),
        "nan_vertex.ply": TRI_PLY.replace(b"0 1 0\n", b"nan 1 0\n"),
        "mesh_index_out_of_range.toml": mesh("index_out_of_range.obj").encode(),
        "index_out_of_range.obj": TRI_OBJ.replace(b"f 1//1 2//1 3//1", b"f 1 2 9"),
        "mesh_empty.toml": mesh("empty.ply").encode(),
        "empty.ply": b"",
        "not_utf8.toml": b'name = "\xff"\n',
        "truncated.toml": _sphere().encode()[:23],
        # baselines of the wrong shape (check --baseline)
        "baseline_scene_is_a_number.json": b'{"schema_version": 1, "kind": "compare-baseline", "scenes": [1]}',
        "baseline_variants_list.json": (b'{"schema_version": 1, "kind": "compare-baseline", "scenes": '
                                        b'[{"name": "s", "file": "s.toml", "variants": []}]}'),
        "baseline_mean_5.json": (b'{"schema_version": 1, "kind": "compare-baseline", "scenes": [{"name": "s", '
                                 b'"file": "s.toml", "variants": {"v": {"all": {"mean": 5}}}}]}'),
        "baseline_file_5.json": (b'{"schema_version": 1, "kind": "compare-baseline", "scenes": '
                                 b'[{"name": "s", "file": 5, "variants": {}}]}'),
        "baseline_settings_5.json": (b'{"schema_version": 1, "kind": "compare-baseline", "settings": 5, '
                                     b'"scenes": [{"name": "s", "file": "s.toml", "variants": {}}]}'),
        "baseline_nested_100000.json": b'{"kind": "compare-baseline", "scenes": ' + b"[" * 100_000,
        "baseline_int_5001_digits.json": (b'{"schema_version": 1, "kind": "compare-baseline", "scenes": [{"name": '
                                          b'"s", "file": "s.toml", "variants": {"v": {"all": {"mean": {"value": 1'
                                          + b"0" * 5000 + b', "tolerance": {"abs": 1}}}}}}]}'),
        "baseline_value_401_digits.json": (b'{"schema_version": 1, "kind": "compare-baseline", "scenes": [{"name": '
                                           b'"s", "file": "s.toml", "variants": {"v": {"all": {"mean": {"value": 1'
                                           + b"0" * 400 + b', "tolerance": {"abs": 1}}}}}}]}'),
    }


def write_corpus(folder: Path) -> None:
    """Write :func:`corpus` into ``folder`` (``python tests/fuzz_scenes.py tests/data/fuzz``)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in corpus().items():
        (folder / name).write_bytes(data)


if __name__ == "__main__":
    import sys
    write_corpus(Path(sys.argv[1]))
