"""compare.testing in a user's own suite: passes when unchanged, fails readably with maps written."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SCENE = """\
name = "user_sphere"
colors = "linear"
[image]
width = 32
height = 32
[camera]
eye = [0, 0, 4]
target = [0, 0, 0]
fov_y_deg = 40
[[lights]]
kind = "directional"
direction = [-1, -1, -1]
[[materials]]
name = "plastic"
diffuse = [0.6, 0.3, 0.2]
specular = [0.6, 0.6, 0.6]
shininess = 32
[[objects]]
shape = "sphere"
material = "plastic"
tessellation = 16
[sweep]
shading = ["gouraud"]
workflow = ["linear"]
"""

USER_TEST = textwrap.dedent('''
    def test_user_sphere(compare_baseline):
        assert compare_baseline("scenes/user_sphere.toml", "baselines/mine.json") > 0
''')


@pytest.fixture
def user_suite(tmp_path, monkeypatch):
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.regression import write_baseline
    from compare.experiment.run import run_scenes

    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    from compare.reference import render_reference  # noqa: F401
    suite = tmp_path / "suite"
    (suite / "scenes").mkdir(parents=True)
    (suite / "scenes" / "user_sphere.toml").write_text(SCENE)
    settings = ExperimentSettings(quick=True, quick_width=32, quick_spp=64, warmup=0, repeats=1, include_gl=False)
    summary = run_scenes([suite / "scenes" / "user_sphere.toml"], out_dir=tmp_path / "run0", settings=settings,
                         progress=False)
    write_baseline(summary, suite / "baselines" / "mine.json")
    (suite / "conftest.py").write_text('pytest_plugins = ["compare.testing"]\n')
    (suite / "test_user.py").write_text(USER_TEST)
    return suite


def _pytest(suite, maps):
    # the user's suite must import this checkout's compare, not another installed copy
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "COMPARE_CACHE_DIR": os.environ["COMPARE_CACHE_DIR"],
           "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(suite),
                           "--compare-maps-dir", str(maps)], cwd=suite, capture_output=True, text=True,
                          env=env, timeout=300, check=False)


def test_plugin_passes_then_fails_readably(user_suite, tmp_path):
    maps = tmp_path / "maps"
    ok = _pytest(user_suite, maps)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    scene = user_suite / "scenes" / "user_sphere.toml"
    scene.write_text(SCENE.replace("shininess = 32", "shininess = 1"))
    bad = _pytest(user_suite, maps)
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert "scene 'user_sphere'" in bad.stdout and "ΔE statistics moved" in bad.stdout
    assert "gouraud-linear-blinn-t16" in bad.stdout and "mean" in bad.stdout
    assert list((maps / "test_user_sphere" / "moved").glob("user_sphere__*__delta_e.png"))
