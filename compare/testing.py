"""pytest integration: assert that a scene's ΔE statistics stay within a baseline (docs/check.md).

Enable it in your ``conftest.py``::

    pytest_plugins = ["compare.testing"]

and write tests such as::

    def test_my_sphere(compare_baseline):
        compare_baseline("scenes/my_sphere.toml", "baselines/mine.json")

or call :func:`assert_within_baseline` directly. A failing assertion names the scene, each
statistic that moved, by how much and what was allowed, and writes the new run and PNGs of the ΔE
maps of every variant that moved into ``maps_dir`` (the fixture uses
``--compare-maps-dir``/``<rootdir>/_compare_failures/<test name>``). Baselines are made with
``python -m compare check --baseline FILE --update-baseline --scenes SCENE ...``.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest


def _scene_entry(baseline: dict, baseline_path: Path, scene_path: Path) -> dict:
    target = scene_path.resolve()
    for sc in baseline["scenes"]:
        if (baseline_path.parent / sc["file"]).resolve() == target:
            return sc
    from compare.scene.load import load_scene

    name = load_scene(scene_path).name
    for sc in baseline["scenes"]:
        if sc["name"] == name:
            return sc
    pytest.fail(f"{scene_path}: scene {name!r} is not in the baseline {baseline_path} "
                f"(it has {[s['name'] for s in baseline['scenes']]}); add it with "
                f"`python -m compare check --baseline {baseline_path} --update-baseline --scenes ...`",
                pytrace=False)


def assert_within_baseline(scene_path: str | os.PathLike, baseline_path: str | os.PathLike, *,
                           maps_dir: str | os.PathLike, cache: bool = True) -> int:
    """Re-run one scene at the baseline's settings; fail the test if a statistic moved.

    Parameters
    ----------
    scene_path
        The scene file (it must be in the baseline, matched by path, else by scene name).
    baseline_path
        The baseline JSON (``python -m compare check --update-baseline`` writes one).
    maps_dir
        Where the run, ``moved.txt`` and the ΔE map PNGs go; removed again when nothing moved
        (unless it existed before).
    cache
        Reuse the reference render cache.

    Returns
    -------
    int
        The number of statistics checked (all held).

    Raises
    ------
    pytest.fail.Exception
        When something moved, with the table of moved statistics in the message.
    """
    from compare.experiment.regression import check_against_baseline, moved_table, read_baseline

    baseline_path = Path(baseline_path)
    scene_path = Path(scene_path)
    entry = _scene_entry(read_baseline(baseline_path), baseline_path, scene_path)
    maps_dir = Path(maps_dir)
    existed = maps_dir.exists()
    result = check_against_baseline(baseline_path, out_dir=maps_dir, cache=cache, scenes=[entry["name"]])
    if not result.exit_code and not existed:
        # nothing moved: leave no folder behind (the maps are only kept for failures)
        shutil.rmtree(maps_dir, ignore_errors=True)
    if result.exit_code:
        pytest.fail(f"scene {entry['name']!r} ({scene_path}): {len(result.moved)} of {result.checked} "
                    f"ΔE statistics moved beyond the baseline {baseline_path}\n\n"
                    f"{moved_table(result.moved)}\nΔE maps and the new run: {Path(maps_dir).resolve()}",
                    pytrace=False)
    return result.checked


def pytest_addoption(parser) -> None:
    parser.addoption("--compare-maps-dir", default=None,
                     help="compare.testing: folder for the ΔE maps of failing baseline checks "
                          "(default: <rootdir>/_compare_failures)")


@pytest.fixture
def compare_baseline(request):
    """A callable ``(scene_path, baseline_path) -> statistics checked`` that fails the test when a
    statistic moved, writing its maps to ``<maps dir>/<test name>``."""
    root = request.config.getoption("--compare-maps-dir") or (Path(str(request.config.rootpath)) /
                                                              "_compare_failures")
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.name)

    def check(scene_path, baseline_path, *, cache: bool = True) -> int:
        return assert_within_baseline(scene_path, baseline_path, maps_dir=Path(root) / safe, cache=cache)

    yield check
    try:
        Path(root).rmdir()          # only succeeds when no test left maps there
    except OSError:
        pass
