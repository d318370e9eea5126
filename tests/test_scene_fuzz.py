"""Fuzzing: mutated scenes and meshes load or raise the project's own error, never anything else.

The property, for every file: :func:`compare.scene.load.load_scene` returns a
:class:`~compare.scene.model.Scene` or raises :class:`~compare.core.errors.CompareError` with one
bounded line and no floating-point warning beside it; the CLI exits 0 or 2 and prints no
traceback. The fixed corpus (``tests/data/fuzz/``, made by ``python tests/fuzz_scenes.py
tests/data/fuzz``) holds each case that once broke that promise; hypothesis draws more from
the mutations of ``tests/fuzz_scenes.py``; the ``slow`` run makes 10,000 files.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import warnings
from collections import Counter
from pathlib import Path

import pytest
from fuzz_scenes import SPECIAL_PATHS, corpus, make_case, make_special
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.core.errors import CompareError
from compare.experiment.regression import read_baseline
from compare.scene.load import load_scene
from compare.scene.model import Scene

CORPUS = Path(__file__).resolve().parent / "data" / "fuzz"
ROOT = Path(__file__).resolve().parents[1]
#: The longest line an error may be: SceneError bounds the message (600) and the file and key
#: (160 each) plus the separators.
MAX_LINE = 1000


def outcome(path: Path, reader=load_scene) -> str:
    """``loaded`` or ``error`` for a file that keeps the promise; anything else raises."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        try:
            result = reader(path)
        except CompareError as exc:
            msg = str(exc)
            assert "\n" not in msg and len(msg) <= MAX_LINE, (path, len(msg), msg[:200])
            fp = [w for w in seen if issubclass(w.category, RuntimeWarning)]
            assert not fp, (path, msg, [str(w.message) for w in fp])
            return "error"
    assert result is not None
    if reader is load_scene:
        assert isinstance(result, Scene)
    return "loaded"


# ----------------------------------------------------------------------------- the fixed corpus

def test_the_committed_corpus_is_the_generated_one():
    made = corpus()
    assert sorted(p.name for p in CORPUS.iterdir()) == sorted(made)
    assert all((CORPUS / name).read_bytes() == data for name, data in made.items())


@pytest.mark.parametrize("name", sorted(n for n in corpus() if n.endswith(".toml")))
def test_each_corpus_scene_gives_a_clean_error(name):
    assert outcome(CORPUS / name) == "error"


@pytest.mark.parametrize("name", sorted(n for n in corpus() if n.endswith(".json")))
def test_each_corpus_baseline_gives_a_clean_error(name):
    assert outcome(CORPUS / name, read_baseline) == "error"


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", SPECIAL_PATHS)
def test_special_files_as_scene_and_as_mesh(tmp_path: Path, kind: str):
    """A directory, a FIFO (opening it would block), /dev/zero (never ends), a symlink loop."""
    rel = make_special(tmp_path, kind, ".toml")
    if kind != "long_name":
        assert outcome(tmp_path / rel) == "error"
    mesh = make_special(tmp_path, kind, ".ply")
    scene = tmp_path / "s.toml"
    scene.write_text(f'name = "s"\n[[objects]]\nshape = "mesh"\nfile = "{mesh}"\n')
    assert outcome(scene) == "error"


# ----------------------------------------------------------------------------- hypothesis

@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(rng=st.randoms(use_true_random=False), index=st.integers(0, 10**6))
def test_mutated_scenes_load_or_raise_the_projects_error(tmp_path: Path, rng: random.Random, index: int):
    assert outcome(make_case(rng, tmp_path, index)) in ("loaded", "error")


# ----------------------------------------------------------------------------- the CLI

def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "compare", *args], cwd=cwd, env=env, capture_output=True, check=False,
                          text=True, timeout=120)


CLI_SAMPLE = ("int_310_digits_fov.toml", "nested_arrays_500.toml", "mesh_header_1e12.toml")


@pytest.mark.timeout(300)
def test_cli_exits_2_with_one_line_and_no_traceback(tmp_path: Path):
    """A sample through the real CLI (a subprocess each: the default run stays quick)."""
    for name in CLI_SAMPLE:
        r = _cli("render", str(CORPUS / name), "--renderer", "heuristic", "--out", str(tmp_path / "out"),
                 cwd=tmp_path)
        assert r.returncode == 2 and "Traceback" not in r.stderr, (name, r.stderr[-2000:])
        assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("error: ")
    r = _cli("check", "--baseline", str(CORPUS / "baseline_nested_100000.json"), "--out", str(tmp_path / "c"),
             cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists() and not (tmp_path / "c").exists()


@pytest.mark.parametrize("name", sorted(n for n in corpus() if n.endswith((".toml", ".json"))))
def test_every_corpus_file_exits_2_from_the_cli(tmp_path: Path, capsys, name: str):
    """The whole corpus through ``compare.cli.main`` in this process (an exception other than the
    project's would propagate and fail here, as a traceback would in a shell)."""
    from compare.cli import main

    if name.endswith(".json"):
        args = ["check", "--baseline", str(CORPUS / name), "--out", str(tmp_path / "out")]
    else:
        args = ["render", str(CORPUS / name), "--renderer", "heuristic", "--out", str(tmp_path / "out")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ") and len(err) <= MAX_LINE + 8
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- the long run

FILES = int(os.environ.get("COMPARE_FUZZ_FILES", "10000"))
CLI_FILES = int(os.environ.get("COMPARE_FUZZ_CLI_FILES", "60"))


@pytest.mark.slow
@pytest.mark.timeout(7200)
def test_ten_thousand_mutated_files(tmp_path: Path):
    """≥ 10,000 files, seeded by their index (any one can be made again with make_case); counts in
    docs/stability.md. A sample also goes through the CLI (``export``: loads and translates, no render)."""
    counts: Counter = Counter()
    for i in range(FILES):
        folder = tmp_path / f"d{i // 500}"
        folder.mkdir(exist_ok=True)
        path = make_case(random.Random(i), folder, i)
        try:
            counts[outcome(path)] += 1
        except AssertionError:
            counts["broken promise"] += 1
            raise
        except Exception:                    # noqa: BLE001 - a traceback is what this test counts
            counts["traceback"] += 1
            raise AssertionError(f"file {i} ({path.read_bytes()[:300]!r}) raised") from None
    cli: Counter = Counter()
    for i in random.Random(0).sample(range(FILES), CLI_FILES):
        folder = tmp_path / "cli"
        folder.mkdir(exist_ok=True)
        path = make_case(random.Random(i), folder, i)
        r = _cli("export", str(path), "--out", str(folder / f"out{i}"), cwd=folder)
        cli[r.returncode] += 1
        assert r.returncode in (0, 2) and "Traceback" not in r.stderr, (i, r.stderr[-2000:])
    report = {"files": FILES, "loaded": counts["loaded"], "clean_errors": counts["error"],
              "tracebacks": counts["traceback"], "cli_files": CLI_FILES, "cli_exit_codes": dict(cli)}
    print("fuzz:", json.dumps(report))
    assert counts["loaded"] + counts["error"] == FILES


# ----------------------------------------------------------------------------- baselines

def _small_baseline() -> dict:
    doc = json.loads((ROOT / "baselines" / "quick.json").read_text())
    sc = doc["scenes"][0]
    sc["variants"] = dict(list(sc["variants"].items())[:2])
    return {**doc, "scenes": [sc]}


SMALL_BASELINE = _small_baseline()


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(rng=st.randoms(use_true_random=False))
def test_mutated_baselines_read_or_raise_the_projects_error(tmp_path: Path, rng: random.Random):
    """The suite's baseline (one scene, two variants) with keys deleted or values replaced."""
    from fuzz_scenes import delete_key, replace_value

    doc = json.loads(json.dumps(SMALL_BASELINE))
    for _ in range(rng.randint(1, 3)):
        rng.choice([delete_key, replace_value])(doc, rng)
    p = tmp_path / "b.json"
    try:
        p.write_text(json.dumps(doc))
    except (ValueError, RecursionError):       # json refuses some values (circular, too deep)
        return
    assert outcome(p, read_baseline) in ("loaded", "error")
