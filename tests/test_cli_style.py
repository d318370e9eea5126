"""One CLI style: shared options, the library's ranges in argparse, plain help, a fast --help,
and library functions that draw no progress unless asked."""

from __future__ import annotations

import argparse
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

from compare.cli import COMMANDS, build_parser, main
from compare.commands.options import progress_enabled, scene_files

#: Commands that render (and so take the shared options); export only writes a file.
RENDERING = ("render", "run", "report", "stability", "check")
SHARED = {"--cache-dir", "--no-cache", "--seed", "--progress", "--no-progress"}
#: render draws one image in-process: there is no parallel work to schedule.
SCHEDULED = ("run", "report", "stability", "check")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _options(p: argparse.ArgumentParser) -> set[str]:
    return {s for a in p._actions for s in a.option_strings}


@pytest.mark.parametrize("name", RENDERING)
def test_every_rendering_command_has_the_shared_options(name):
    opts = _options(_subparsers()[name])
    assert SHARED <= opts, SHARED - opts
    assert ("--scheduler" in opts) == (name in SCHEDULED)


def test_help_is_plain_prose():
    # no reST markup from module docstrings: double back-quotes, roles, literal blocks
    for name, p in _subparsers().items():
        text = p.format_help()
        assert "``" not in text and not re.search(r":(func|mod|class|data):", text), name
        assert "::" not in text, name


def test_render_spp_1_fails_in_argparse_with_the_library_range(tmp_path, capsys):
    from compare.core.bounds import MIN_REFERENCE_SPP
    rc = main(["render", str(tmp_path / "absent.toml"), "--renderer", "reference", "--spp", "1",
               "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    # argparse's usage error (exit 2) before the (absent) scene is even looked at
    assert rc == 2 and "usage:" in err and f">= {MIN_REFERENCE_SPP}" in err
    assert not (tmp_path / "out").exists()


def test_the_library_refuses_what_argparse_refuses():
    from compare.core.bounds import MIN_REFERENCE_SPP
    from compare.core.errors import InputError
    from compare.reference.render import _check_request
    with pytest.raises(InputError, match=f">= {MIN_REFERENCE_SPP}"):
        _check_request(MIN_REFERENCE_SPP - 1, None, None)
    _check_request(MIN_REFERENCE_SPP, None, None)


def test_tessellation_range_comes_from_the_scene_schema(capsys):
    from compare.scene.schema import MAX_TESSELLATION
    assert main(["render", "x.toml", "--tessellation", str(MAX_TESSELLATION + 1)]) == 2
    assert str(MAX_TESSELLATION) in capsys.readouterr().err
    assert main(["render", "x.toml", "--tessellation", "0"]) == 2


def test_progress_defaults_to_whether_stderr_is_a_terminal(monkeypatch):
    p = _subparsers()["run"]
    for tty in (True, False):
        monkeypatch.setattr(sys.stderr, "isatty", lambda tty=tty: tty)
        assert progress_enabled(p.parse_args(["a.toml", "--out", "o"])) is tty
        assert progress_enabled(p.parse_args(["a.toml", "--out", "o", "--progress"])) is True
        assert progress_enabled(p.parse_args(["a.toml", "--out", "o", "--no-progress"])) is False


def test_scenes_means_files_and_folders_in_report_and_check(tmp_path):
    d = tmp_path / "suite"
    d.mkdir()
    for n in ("b", "a"):
        (d / f"{n}.toml").write_text("")
    (d / "notes.txt").write_text("")
    single = tmp_path / "c.toml"
    single.write_text("")
    assert scene_files([str(d), str(single)]) == [d / "a.toml", d / "b.toml", single]
    for name in ("report", "check"):
        action = next(a for a in _subparsers()[name]._actions if "--scenes" in a.option_strings)
        assert action.nargs == "+", name
    from compare.core.errors import InputError
    with pytest.raises(InputError, match="no such scene file or folder"):
        scene_files([str(tmp_path / "nope")])


def test_library_functions_draw_no_progress_by_default():
    from compare.experiment.regression import check_against_baseline
    from compare.experiment.run import run_scenes
    from compare.reference import render_reference
    from compare.reference.passes import run_passes
    from compare.stability.study import run_stability
    for fn in (render_reference, run_passes, run_scenes, check_against_baseline, run_stability):
        assert inspect.signature(fn).parameters["progress"].default is False, fn.__qualname__


def test_help_imports_nothing_that_computes():
    """``--help`` must not import colour-science, Mitsuba, matplotlib or numpy (it took 1.3 s when it
    imported colour-science for a list of case names); the time itself depends on the machine."""
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "compare", "--help"], cwd=root,
                       capture_output=True, text=True, timeout=60, check=True)
    imported = {line.split("|")[-1].strip() for line in r.stderr.splitlines() if line.startswith("import time:")}
    heavy = {m for m in imported if m.split(".")[0] in ("colour", "mitsuba", "drjit", "matplotlib", "numpy", "dask")}
    assert not heavy, sorted(heavy)
    assert "render" in r.stdout and all(c in r.stdout for c in COMMANDS)


@pytest.mark.parametrize("name", COMMANDS)
def test_every_option_of_every_command_says_what_it_does(name):
    missing = [a.dest for a in _subparsers()[name]._actions
               if not isinstance(a, argparse._HelpAction) and not (a.help or "").strip()]
    assert not missing, f"{name}: options without help: {missing}"


def test_choices_come_from_the_schema_and_the_ladder():
    from compare.reference.ladder import STEP_NAMES
    from compare.scene.schema import SHADING_MODES, SPECULAR_MODELS, WORKFLOWS
    actions = {a.dest: a for a in _subparsers()["render"]._actions}
    assert tuple(actions["shading"].choices) == SHADING_MODES
    assert tuple(actions["workflow"].choices) == WORKFLOWS
    assert tuple(actions["specular"].choices) == SPECULAR_MODELS
    assert tuple(actions["up_to"].choices) == STEP_NAMES


@pytest.mark.parametrize("name", ("run", "report", "check"))
def test_every_multi_scene_command_takes_scenes(name):
    assert "--scenes" in _options(_subparsers()[name])


def test_run_takes_scene_folders_positionally_or_through_scenes(tmp_path, capsys):
    # an empty folder is refused the same way through both spellings, before anything renders
    for argv in (["run", str(tmp_path), "--out", str(tmp_path / "o")],
                 ["run", "--scenes", str(tmp_path), "--out", str(tmp_path / "o")]):
        assert main(argv) == 2
        assert "no scene files" in capsys.readouterr().err
    assert main(["run", "--out", str(tmp_path / "o")]) == 2
    assert "no scenes given" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
