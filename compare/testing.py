"""pytest integration: assert that a scene's ΔE statistics stay within a baseline (docs/check.md).

Enable it in your ``conftest.py``::

    pytest_plugins = ["compare.testing"]

and write tests such as::

    def test_my_sphere(compare_baseline):
        compare_baseline("scenes/my_sphere.toml", "baselines/mine.json")

or call :func:`assert_within_baseline` directly. For another renderer's output,
:func:`assert_image_within_reference` (fixture ``compare_reference``) renders the scene's
reference at the image's size and fails when a ΔE00 statistic exceeds its bound::

    def test_my_renderer(compare_reference):
        compare_reference("scenes/my_sphere.toml", "out/my_sphere.png", mean=2.0, p95=5.0)
 A failing assertion names the scene, each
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


def assert_image_within_reference(scene_path: str | os.PathLike, image_path: str | os.PathLike, *,
                                  mean: float | None = None, p95: float | None = None, max: float | None = None,
                                  spp: int | None = None, referred: str = "display",
                                  cache_dir: str | os.PathLike | None = None) -> dict:
    """Fail the test unless ``image_path`` is within the given ΔE00 bounds of the scene's reference.

    Each bound applies to the noise-corrected statistic over all pixels (the reference's two
    halves give the correction, so a bound tighter than the reference's own noise is still
    meaningful); the failure message gives each statistic, its 95 % interval and the noise floor.

    Returns
    -------
    dict
        :meth:`compare.analysis.image_diff.ImageDiff.summary` of the pair.
    """
    from compare.core.image_files import read_image
    from compare.experiment.renderer_diff import diff_against_reference
    image = read_image(image_path)
    diff, _ = diff_against_reference(scene_path, image, referred=referred, spp=spp, cache_dir=cache_dir,
                                     cambi=False)
    stats = diff.comparison.stats["all"]
    over = []
    for key, bound in (("mean", mean), ("p95", p95), ("max", max)):
        if bound is None:
            continue
        value = (stats.get("corrected") or {}).get(key)
        value = stats[key] if value is None else value
        if value > bound:
            ci = (stats.get("ci95") or {}).get(key)
            floor = (stats.get("noise_floor") or {}).get(key)
            over.append(f"{key} {value:.3f} > {bound:g} (95 % interval {ci}, noise floor {floor})")
    if over:
        pytest.fail(f"{image_path} vs the reference of {scene_path}: ΔE00 " + "; ".join(over), pytrace=False)
    return diff.summary()


@pytest.fixture
def compare_reference():
    """:func:`assert_image_within_reference` as a fixture."""
    return assert_image_within_reference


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
