"""Example: keep your own scenes' ΔE statistics within a baseline, with pytest.

Run it from the repository root (``-p`` loads the plugin; in your own project put
``pytest_plugins = ["compare.testing"]`` in the top-level ``conftest.py`` instead)::

    .venv/bin/python -m pytest -p compare.testing examples/test_my_scenes.py

Make or refresh the baseline of your scenes (small images and spp with ``--quick``)::

    .venv/bin/python -m compare check --baseline baselines/mine.json --update-baseline \\
        --quick --scenes scenes/diffuse_sphere.toml scenes/spot_light.toml

A failing test names the scene and each statistic that moved (baseline, new value, change,
allowed), and writes the new run and PNGs of the ΔE maps to ``_compare_failures/<test name>``
(``--compare-maps-dir`` chooses another folder). See docs/check.md.
"""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "baselines" / "quick.json"       # the committed baseline of the default suite


@pytest.mark.parametrize("scene", ["diffuse_sphere", "spot_light"])
def test_scene_within_baseline(compare_baseline, scene):
    # the fixture re-renders the scene at the baseline's settings and fails if anything moved
    checked = compare_baseline(ROOT / "scenes" / f"{scene}.toml", BASELINE)
    assert checked > 0


def test_direct_call(tmp_path):
    # the same check without the fixture, choosing the folder for the maps yourself
    from compare.testing import assert_within_baseline

    assert assert_within_baseline(ROOT / "scenes" / "diffuse_sphere.toml", BASELINE, maps_dir=tmp_path) > 0
