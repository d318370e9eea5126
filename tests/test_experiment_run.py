"""The runner: the directory swap (publish), JSON conversion (jsonutil), record shaping, serial == Dask."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from _scenes import small_sweep_scene

from compare.core.jsonutil import jsonable
from compare.experiment.publish import OLD_PREFIX, STAGING_PREFIX, publish_dir, recover_dir, staging_dir
from compare.experiment.stats_records import normalise_stats


def _tree(d):
    return {p.relative_to(d).as_posix(): p.read_text() for p in sorted(d.rglob("*")) if p.is_file()}


def test_publish_replaces_whole_directory(tmp_path):
    out = tmp_path / "latest"
    out.mkdir()
    (out / "old.txt").write_text("old")
    new = staging_dir(out)
    assert new.parent == out.parent and new.name.startswith(STAGING_PREFIX)
    (new / "index.html").write_text("new")
    publish_dir(new, out)
    assert _tree(out) == {"index.html": "new"}          # nothing of the old report survives
    # nothing but the report and its publishers' lock file
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock-latest", "latest"]


def test_publish_into_missing_directory(tmp_path):
    out = tmp_path / "reports" / "latest"
    new = staging_dir(out)
    (new / "a").write_text("1")
    publish_dir(new, out)
    assert _tree(out) == {"a": "1"}


def test_recover_restores_old_report_and_removes_dead_staging(tmp_path):
    out = tmp_path / "latest"
    old = tmp_path / f"{OLD_PREFIX}latest-{2 ** 22 + 1}-abcd"   # a crash between the two renames
    old.mkdir()
    (old / "index.html").write_text("previous")
    # a staging dir of a process that no longer exists (pid 2**22 + 1 is above Linux's pid_max
    # default of 4194304, so it cannot be alive)
    dead = tmp_path / f"{STAGING_PREFIX}latest-{2 ** 22 + 1}-ffff"
    dead.mkdir()
    live = tmp_path / f"{STAGING_PREFIX}latest-{os.getpid()}-eeee"   # ours: kept
    live.mkdir()
    recover_dir(out)
    assert _tree(out) == {"index.html": "previous"}
    assert not old.exists() and not dead.exists() and live.exists()


def test_jsonable_never_emits_nan():
    d = jsonable({"a": np.float32(1.5), "b": float("nan"), "c": np.int64(3), "d": np.array([1.0]),
                  "e": [np.inf, np.bool_(True)]})
    assert d == {"a": 1.5, "b": None, "c": 3, "e": [None, True]}
    json.dumps(d, allow_nan=False)


def test_normalise_stats_flattens_pooled_stats():
    from compare.metrics.pooling import pool
    v = np.array([[0.0, 1.0], [2.0, 3.0]])
    st = pool(v, np.ones((2, 2), bool), floor_scalar=(1.0, 2.0))
    out = normalise_stats({"all": st})["all"]
    # floor mean 0.5: half of the half-vs-half mean (compare.metrics.pooling)
    assert out["mean"] == 1.5 and out["noise_floor_mean"] == 0.5 and out["noise_floor_p95"] == 1.0
    assert out["frac_above_2"] == 0.25 and out["frac_above_1"] == 0.5
    # four pixels cannot tell a mean of 1.5 from a floor of 0.5 at 95 %; 400 of them can
    assert out["resolved"] is False
    st = pool(np.tile(v, (10, 10)), np.ones((20, 20), bool), floor_scalar=(1.0, 2.0))
    assert normalise_stats({"all": st})["all"]["resolved"] is True


SCENE = small_sweep_scene("dask_id")


@pytest.mark.reference
@pytest.mark.slow
def test_dask_scheduler_gives_the_serial_results(tmp_path, monkeypatch):
    from compare.experiment.run import run_scenes
    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    p = tmp_path / "s.toml"
    p.write_text(SCENE)
    a = run_scenes([p], quick=True, out_dir=tmp_path / "serial", progress=False)
    b = run_scenes([p], quick=True, out_dir=tmp_path / "dask", progress=False, scheduler="local")

    def errors(s):
        return {v["id"]: v["stats"] for v in s["scenes"][0]["variants"]}
    # timings differ run to run; the images and their errors must not (seeds are explicit)
    assert errors(a) == errors(b)


def test_interrupt_wrapped_by_an_extension_is_recognised():
    from compare.commands.run import interrupted

    def wrapped():
        try:
            raise KeyboardInterrupt("signal 15")
        except KeyboardInterrupt as ki:
            raise ValueError("buffer format") from ki
    with pytest.raises(ValueError) as info:
        wrapped()
    assert interrupted(info.value)
    assert not interrupted(ValueError("plain"))
    assert interrupted(KeyboardInterrupt())


@pytest.mark.reference
def test_cancelled_run_publishes_nothing(tmp_path, repo_root):
    from compare.experiment.run import run_scenes
    out = tmp_path / "latest"
    out.mkdir()
    (out / "index.html").write_text("previous")
    calls = []

    def cancel():          # a stop request that arrives after the first two checkpoints
        calls.append(1)
        return len(calls) > 2
    with pytest.raises(KeyboardInterrupt):
        run_scenes([repo_root / "scenes" / "diffuse_sphere.toml"], quick=True, out_dir=out,
                   progress=False, cancel=cancel, cache=False)
    assert _tree(out) == {"index.html": "previous"}
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock-latest", "latest"]   # and the lock file


def test_bad_scene_fails_before_rendering_with_a_named_error(tmp_path, capsys):
    from compare.cli import main
    good = tmp_path / "good.toml"
    good.write_text(SCENE)
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENE.replace('name = "dask_id"', 'name = "bad"').replace("width = 24", "width = -5"))
    out = tmp_path / "out"
    rc = main(["run", str(good), str(bad), "--out", str(out), "--quick", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "bad.toml" in err and "image.width" in err and "Traceback" not in err
    assert sorted(tmp_path.iterdir()) == sorted([good, bad])   # nothing written, no staging left


def test_rebuild_without_summary_is_an_input_error(tmp_path, capsys):
    from compare.cli import main
    rc = main(["report", "--rebuild", "--out", str(tmp_path)])
    assert rc == 2 and "summary.json" in capsys.readouterr().err
