"""Fuzzing OBJ/MTL scenes: mutated files load or raise the project's own one-line error.

The property is the TOML fuzz target's (tests/test_scene_fuzz.py): ``load_scene`` returns a
scene or raises :class:`~compare.core.errors.CompareError` with one bounded line and no
floating-point warning. Hypothesis mutates the loader-suite models and the Cornell box (their
OBJ and their MTL) line by line: a token replaced by a weird value, a line deleted, duplicated
or truncated, bytes flipped.
"""

from __future__ import annotations

import random
import shutil
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_scene_fuzz import outcome

DATA = Path(__file__).resolve().parent / "data"
BASES = [DATA / "cornell" / "CornellBox-Original.obj", DATA / "obj" / "cube.obj",
         DATA / "obj" / "issue-138.obj", DATA / "obj" / "map-bump.obj"]
WEIRD = ["nan", "-nan", "inf", "-inf", "1e999", "-1e999", "0", "-0", "-1", "-99999999", "99999999999999999999",
         "1.5", "1e3", "//", "/", "1//", "/1/", "1/2/3/4", "\x00", "\ufeff", "f", "v", "vn", "usemtl", "s", "g",
         "mtllib", "newmtl", "Kd", "illum", "x" * 5000, "", "#", "\\", "0x10", "1_000", "+1", ".", "-.", "1e-400"]


def mutate(text: str, rng: random.Random) -> str:
    """One to four edits of ``text``'s lines (each a pure function of ``rng``)."""
    lines = text.splitlines() or [""]
    for _ in range(rng.randint(1, 4)):
        i = rng.randrange(len(lines))
        words = lines[i].split() or [""]
        kind = rng.randrange(6)
        if kind == 0:
            words[rng.randrange(len(words))] = rng.choice(WEIRD)
            lines[i] = " ".join(words)
        elif kind == 1 and len(lines) > 1:
            del lines[i]
        elif kind == 2:
            lines.insert(i, lines[i])
        elif kind == 3:
            lines[i] = lines[i][: rng.randrange(len(lines[i]) + 1)]
        elif kind == 4:
            lines.insert(i, " ".join(rng.choice(WEIRD) for _ in range(rng.randint(1, 5))))
        else:
            b = bytearray(lines[i].encode("utf-8", "surrogateescape"))
            if b:
                b[rng.randrange(len(b))] = rng.randrange(256)
            lines[i] = b.decode("utf-8", "surrogateescape")
    return "\n".join(lines) + rng.choice(["\n", "", "\r\n"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), base=st.sampled_from(BASES), which=st.sampled_from(["obj", "mtl"]))
def test_mutated_obj_and_mtl_load_or_fail_cleanly(tmp_path_factory, seed, base, which):
    rng = random.Random(seed)
    folder = tmp_path_factory.mktemp("fuzz")
    for f in base.parent.glob(base.stem.split("-")[0] + "*"):
        shutil.copy(f, folder / f.name)
    obj = folder / base.name
    mtls = sorted(folder.glob("*.mtl"))
    target = obj if which == "obj" or not mtls else rng.choice(mtls)
    text = target.read_bytes().decode("utf-8", "surrogateescape")
    target.write_bytes(mutate(text, rng).encode("utf-8", "surrogateescape"))
    assert outcome(obj) in ("loaded", "error")
