"""Faults around the input, as an operator meets them: each ends in one line on stderr with its
documented exit code (compare.cli: 2 bad input, 3 environment/I/O), and the previous report
stays intact with nothing half-written beside it."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from _permissions import permission_bound_prefix
from _scenes import small_sweep_scene

from compare.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, main

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def scene(tmp_path, monkeypatch):
    """A small sweep scene and a private cache."""
    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    p = tmp_path / "s.toml"
    p.write_text(small_sweep_scene("s"))
    return p


@pytest.fixture
def previous(tmp_path):
    """An earlier report in ``tmp_path/out``, whose bytes a failed run must not change."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "index.html").write_text("previous report")
    return out


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err                       # one line, never a traceback
    return lines[0]


def _siblings(folder: Path) -> list[str]:
    """What lies beside the report: a failed run leaves no staging or old copy (the lock file may stay)."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith((".staging-", ".old-")))


def test_out_naming_a_file_is_refused_before_rendering(scene, tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    assert main(["run", str(scene), "--out", str(notes), "--quick", "--no-progress"]) == EXIT_BAD_INPUT
    line = _one_line(capsys.readouterr().err)
    assert str(notes) in line and "existing file" in line
    assert notes.read_text() == "mine" and _siblings(tmp_path) == []


def test_out_under_a_file_is_an_environment_fault(scene, tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    out = tmp_path / "f" / "report"
    assert main(["run", str(scene), "--out", str(out), "--quick", "--no-progress"]) == EXIT_ENVIRONMENT
    line = _one_line(capsys.readouterr().err)
    assert str(tmp_path / "f") in line and "ENOTDIR" in line and "staging folder" in line


def _cli(args, *, preexec=None, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "compare", *args], capture_output=True, text=True, cwd=REPO,
                          env={**os.environ, **(env or {})}, preexec_fn=preexec, timeout=timeout,
                          check=False)


def _file_size_limit(n_bytes: int):
    def limit():                                      # in the child only, like `ulimit -f`
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))
    return limit


def test_file_size_limit_is_an_environment_fault_and_keeps_the_report(scene, previous, tmp_path,
                                                                     tmp_path_factory):
    # Dr.Jit writes each new kernel to its own cache (under $HOME) and says so on stderr when the
    # limit stops it: a run without the limit first compiles them, so the line below is ours alone
    warm = _cli(["run", str(scene), "--out", str(tmp_path_factory.mktemp("warm") / "out"), "--quick",
                 "--no-progress", "--no-cache"])
    assert warm.returncode == 0, warm.stderr
    # 4 kB: the scene loads and the staging folder is made, the first EXR (> 4 kB) fails (EFBIG)
    r = _cli(["run", str(scene), "--out", str(previous), "--quick", "--no-progress", "--no-cache"],
             preexec=_file_size_limit(4096))
    assert r.returncode == EXIT_ENVIRONMENT, r.stderr
    line = _one_line(r.stderr)
    assert "EFBIG" in line and str(tmp_path) in line
    assert (previous / "index.html").read_text() == "previous report"
    assert sorted(p.name for p in previous.iterdir()) == ["index.html"] and _siblings(tmp_path) == []


@pytest.mark.skipif(permission_bound_prefix() is None,
                    reason="running as root without setpriv: root ignores the permission bits "
                           "this test needs to bind")
def test_unwritable_out_parent_is_an_environment_fault(scene, previous, tmp_path):
    os.chmod(tmp_path, 0o555)                         # the report's folder: no new entries in it
    try:
        r = subprocess.run([*permission_bound_prefix(), sys.executable, "-m", "compare", "run", str(scene),
                            "--out", str(previous), "--quick", "--no-progress", "--no-cache"],
                           capture_output=True, text=True, cwd=REPO, timeout=300, check=False)
    finally:
        os.chmod(tmp_path, 0o755)
    assert r.returncode == EXIT_ENVIRONMENT, r.stderr
    line = _one_line(r.stderr)
    assert "EACCES" in line and str(tmp_path) in line
    assert (previous / "index.html").read_text() == "previous report" and _siblings(tmp_path) == []


def test_unwritable_cache_is_said_once_and_the_run_goes_uncached(scene, tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    out = tmp_path / "out"
    rc = main(["run", str(scene), "--out", str(out), "--quick", "--no-progress",
               "--cache-dir", str(tmp_path / "f" / "cache")])
    assert rc == 0
    err = capsys.readouterr().err
    assert err.count("this run is uncached") == 1 and str(tmp_path / "f" / "cache") in err
    assert json.loads((out / "summary.json").read_text())["settings"]["cache"] is False


def _entries(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".") and p.name != "variants")


def test_tampered_records_and_a_fifo_payload_are_re_rendered_with_notes_on_the_page(scene, tmp_path):
    cache = tmp_path / "cache"
    out = tmp_path / "out"
    first = _cli(["run", str(scene), "--out", str(out), "--quick", "--no-progress"])
    assert first.returncode == 0, first.stderr
    spp = json.loads((out / "summary.json").read_text())["scenes"][0]["reference"]["spp"]
    refs = _entries(cache)
    assert refs
    for e in refs:                                    # one digit of the record, schema still valid
        doc = json.loads((e / "entry.json").read_text())
        doc["record"]["spp"] = doc["record"]["spp"] * 4
        (e / "entry.json").write_text(json.dumps(doc))
    variant = _entries(cache / "variants")[0]
    (variant / "image.exr").unlink()
    os.mkfifo(variant / "image.exr")                  # would block an ordinary open() for ever
    second = _cli(["run", str(scene), "--out", str(out), "--quick", "--no-progress"], timeout=300)
    assert second.returncode == 0, second.stderr
    sc = json.loads((out / "summary.json").read_text())["scenes"][0]
    assert sc["reference"]["spp"] == spp and sc["reference"]["cached"] is False   # re-rendered, not trusted
    notes = sc["notes"]
    edited = [n for n in notes if n.startswith("reference") and "does not match its recorded SHA-256" in n]
    # every tampered entry the run asked for is said once (a step whose time budget depends on
    # the time left has a new key each run and is simply missed, not read)
    assert edited and len(set(edited)) == len(edited) <= len(refs)
    assert any(n.startswith(f"reference (lights, {spp} spp)") for n in edited)     # the headline's entry
    assert any(n.startswith("variant") and "not a regular file (a FIFO)" in n for n in notes)
    page = (out / "index.html").read_text()
    assert "Notes of this run" in page and "a FIFO" in page and "recorded SHA-256" in page
    # replaced: every entry the notes name is whole again, its record the re-rendered one
    from compare.reference import reference_cache
    for e in refs:
        if any(str(e) in n for n in edited):
            assert reference_cache.load(cache, e.name).spp <= spp


SIGNAL_AT = """
import importlib, os, signal, sys
module, where = sys.argv[1].split(":")
run, sig = importlib.import_module(module), getattr(signal, sys.argv[2])
original = getattr(run, where)

def with_signal(*args, **kwargs):       # the signal lands while this step runs
    os.kill(os.getpid(), sig)
    return original(*args, **kwargs)

setattr(run, where, with_signal)
from compare.cli import main
sys.exit(main(sys.argv[3:]))
"""


BEFORE, DURING = "compare.experiment.summary_file:write_summary", "compare.experiment.run:publish_dir"


# one run each (about 6 s): the two signals at both moments in the slow run
@pytest.mark.parametrize("where, code, sig", [
    (BEFORE, 130, "SIGINT"), (DURING, 0, "SIGTERM"),
    pytest.param(BEFORE, 130, "SIGTERM", marks=pytest.mark.slow),
    pytest.param(DURING, 0, "SIGINT", marks=pytest.mark.slow)])
def test_a_signal_before_publication_exits_130_and_after_it_0(scene, previous, tmp_path, sig, where, code):
    r = subprocess.run([sys.executable, "-c", SIGNAL_AT, where, sig, "run", str(scene), "--out", str(previous),
                        "--quick", "--no-progress"], capture_output=True, text=True, cwd=REPO, timeout=300,
                       check=False)
    assert r.returncode == code, r.stderr
    page = (previous / "index.html").read_text()
    if code == 130:                       # the previous report, whole
        assert page == "previous report" and "interrupted" in _one_line(r.stderr)
    else:                                 # the new report, whole, and the signal said
        assert page != "previous report" and (previous / "summary.json").exists()
        assert "arrived while the outputs were being published" in r.stderr
    assert _siblings(tmp_path) == []


def _baseline(tmp_path: Path, scene: Path, name: str, variants: dict) -> Path:
    path = tmp_path / "b.json"
    from compare.experiment.regression import write_baseline
    write_baseline({"schema_version": 1, "provenance": {"git": {"commit": "abc"}}, "settings": {"quick": True},
                    "scenes": [{"name": name, "file": str(scene), "reference": {"noise_floor": {"mean": 0.1, "p95": 0.2}},
                                "variants": variants}]}, path)
    return path


def test_check_of_a_baseline_without_statistics_cannot_pass(scene, tmp_path, capsys):
    path = _baseline(tmp_path, scene, "s", [])
    assert main(["check", "--baseline", str(path), "--out", str(tmp_path / "c"), "--no-progress"]) == EXIT_BAD_INPUT
    assert "holds no statistics to compare" in _one_line(capsys.readouterr().err)


def test_check_names_a_scene_whose_file_now_names_another(scene, tmp_path, capsys):
    v = [{"id": "gouraud-linear-blinn-t12", "stats": {"all": {"mean": 1.0, "p95": 2.0, "n": 400}}}]
    path = _baseline(tmp_path, scene, "old_name", v)
    assert main(["check", "--baseline", str(path), "--out", str(tmp_path / "c"), "--no-progress"]) == EXIT_BAD_INPUT
    line = _one_line(capsys.readouterr().err)
    assert "'old_name'" in line and "'s'" in line


@pytest.mark.slow
def test_two_concurrent_runs_on_one_out_both_publish_whole(scene, previous, tmp_path):
    # through the CLI: before the lock, run B's recovery took run A's old copy and A lost its report
    env = {**os.environ, "COMPARE_CACHE_DIR": str(tmp_path / "cache")}
    cmd = [sys.executable, "-m", "compare", "run", str(scene), "--out", str(previous), "--quick", "--no-progress"]
    procs = [subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = [(p.communicate(timeout=600), p.returncode) for p in procs]
    assert [rc for _, rc in results] == [0, 0], [err for (_, err), _ in results]
    assert json.loads((previous / "summary.json").read_text())["scenes"][0]["name"] == "s"
    assert _siblings(tmp_path) == []
