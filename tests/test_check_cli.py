"""`python -m compare check` end to end: unchanged code holds, a deliberate change is caught.

The reference is the real one (Mitsuba). The deliberate change (the shininess of the scene's
material, in a temporary copy of the scene) moves the heuristic's ΔE against the reference.
"""

from __future__ import annotations

import json

import pytest

from compare.cli import main
from compare.experiment.regression import check_against_baseline, read_baseline, write_baseline

SCENE = """\
name = "check_sphere"
colors = "linear"
[image]
width = 32
height = 32
[camera]
eye = [0, 0, 4]
target = [0, 0, 0]
fov_y_deg = 40
[light_model]
ambient = [0.05, 0.05, 0.05]
[[lights]]
kind = "directional"
direction = [-1, -1, -1]
[[materials]]
name = "plastic"
ambient = [0.6, 0.3, 0.2]
diffuse = [0.6, 0.3, 0.2]
specular = [0.6, 0.6, 0.6]
shininess = 32
[[objects]]
shape = "sphere"
material = "plastic"
radius = 1
tessellation = 16
[sweep]
shading = ["gouraud"]
workflow = ["linear"]
"""


@pytest.fixture
def reference(monkeypatch, tmp_path):
    """A private reference cache, so the test never trusts renders cached by other runs."""
    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    return "mitsuba"


@pytest.fixture
def baseline(tmp_path, reference):
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.run import run_scenes

    scene = tmp_path / "scenes" / "check_sphere.toml"
    scene.parent.mkdir()
    scene.write_text(SCENE)
    settings = ExperimentSettings(quick=True, quick_width=32, quick_spp=64, warmup=0, repeats=1,
                                  include_gl=False)
    summary = run_scenes([scene], out_dir=tmp_path / "run0", settings=settings, progress=False)
    path = tmp_path / "baselines" / "b.json"
    write_baseline(summary, path)
    return path, scene


def test_unchanged_code_holds(baseline, tmp_path, capsys):
    path, _ = baseline
    assert main(["check", "--baseline", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "statistics hold" in out
    assert json.loads((tmp_path / "out" / "check.json").read_text())["moved"] == []


def test_a_changed_shininess_is_caught(baseline, tmp_path, capsys):
    path, scene = baseline
    scene.write_text(SCENE.replace("shininess = 32", "shininess = 1"))
    rc = main(["check", "--baseline", str(path), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 1
    report = json.loads((tmp_path / "out" / "check.json").read_text())
    rows = {(m["scene"], m["variant"], m["mask"], m["statistic"]) for m in report["moved"]}
    # shininess 32 -> 1 turns the highlight into a broad glow in the heuristic (Blinn q = 1) while
    # the reference's Beckmann lobe (α = 0.82) conserves energy: measured +3.2 ΔE00 on the mean of
    # mask "all" against an allowed 0.9 (the mask's noise floor at 64 spp)
    assert ("check_sphere", "gouraud-linear-blinn-t16", "all", "mean") in rows
    assert "check_sphere" in out and "mean" in out and "statistics moved" in out
    assert list((tmp_path / "out" / "moved").glob("check_sphere__*__delta_e.png"))
    # the check's page lists the same moved statistics, and inlines each moved variant's map
    page = (tmp_path / "out" / "index.html").read_text()
    assert f"{len(report['moved'])} of {report['checked']} statistics moved" in page
    assert page.count("<tr>") == len(report["moved"]) + 1
    assert 'src="data:image/png;base64,' in page


def test_update_baseline_keeps_settings_and_then_holds(baseline, tmp_path):
    path, scene = baseline
    scene.write_text(SCENE.replace("shininess = 32", "shininess = 1"))
    assert main(["check", "--baseline", str(path), "--update-baseline", "--out", str(tmp_path / "u")]) == 0
    doc = read_baseline(path)
    assert doc["settings"]["quick_width"] == 32 and doc["provenance"]["git"]
    assert check_against_baseline(path, out_dir=tmp_path / "out").exit_code == 0


def test_bad_input_is_exit_2(tmp_path, capsys):
    assert main(["check", "--baseline", str(tmp_path / "none.json")]) == 2
    assert "baseline file not found" in capsys.readouterr().err
    bad = tmp_path / "b.json"
    bad.write_text(json.dumps({"kind": "compare-baseline", "schema_version": 1,
                               "scenes": [{"name": "x", "file": "x.toml", "variants": {}}]}))
    assert main(["check", "--baseline", str(bad)]) == 2
    assert "x.toml not found" in capsys.readouterr().err
