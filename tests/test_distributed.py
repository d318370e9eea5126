"""compare.core.distributed: serial and Dask back ends give the same results, in order."""

from __future__ import annotations

import math
import operator
from functools import partial

import pytest

from compare.core.distributed import map_tasks
from compare.core.errors import InputError


def test_serial_keeps_order():
    assert map_tasks(math.sqrt, [9.0, 1.0, 4.0]) == [3.0, 1.0, 2.0]
    assert map_tasks(math.sqrt, []) == []


@pytest.mark.parametrize("kwargs, message", [
    ({"scheduler": ""}, "scheduler must be"),
    ({"scheduler": 5}, "scheduler must be"),
    ({"processes": 0}, "processes must be"),
])
def test_bad_arguments(kwargs, message):
    with pytest.raises(InputError, match=message):
        map_tasks(math.sqrt, [1.0], **kwargs)


def test_unreachable_scheduler_is_a_clear_error(monkeypatch):
    # port 9 (discard) on loopback: nothing listens; Dask retries until the timeout (1 s here)
    import compare.core.distributed
    monkeypatch.setattr(compare.core.distributed, "CONNECT_TIMEOUT_S", 1)
    with pytest.raises(InputError, match="cannot connect to a Dask scheduler"):
        map_tasks(math.sqrt, [1.0], scheduler="tcp://127.0.0.1:9")


@pytest.fixture(scope="module")
def cluster():
    from compare.core.distributed import local_cluster

    with local_cluster(2) as c:
        yield c


def test_existing_scheduler_by_address(cluster):
    items = list(range(20))
    assert map_tasks(partial(operator.mul, 3), items, scheduler=cluster.scheduler_address) == [3 * i for i in items]


def test_worker_errors_come_back_unchanged(cluster):
    with pytest.raises(ValueError, match="math domain error"):
        map_tasks(math.sqrt, [1.0, -1.0], scheduler=cluster.scheduler_address)


def test_stability_study_is_identical_under_dask(cluster):
    """The heuristic renders are deterministic: a Dask run must equal the serial one exactly."""
    from compare.stability.study import run_stability

    names = ["baseline", "zero_half_vector", "degenerate_mesh", "invalid_spot_cutoff_120"]
    serial = run_stability(names, spp=())
    dask = run_stability(names, spp=(), scheduler=cluster.scheduler_address)
    strip = lambda cases: [{k: v for k, v in c.items() if k != "wall_s"} for c in cases]
    assert strip(dask["cases"]) == strip(serial["cases"])


def test_local_cluster_listens_on_loopback_only(cluster):
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    http = cluster.scheduler.http_server
    assert http is None or all(sock.getsockname()[0] == "127.0.0.1" for sock in http._sockets.values())


def test_scheduler_session_passes_addresses_through():
    from compare.core.distributed import scheduler_session

    with scheduler_session(None) as s:
        assert s is None
    with scheduler_session("tcp://127.0.0.1:8786") as s:
        assert s == "tcp://127.0.0.1:8786"


def test_local_cluster_equals_serial():
    # scheduler="local" starts (and closes) its own 2-process cluster on 127.0.0.1
    items = [0.25 * i for i in range(8)]
    assert map_tasks(math.exp, items, scheduler="local") == [math.exp(x) for x in items]


def test_run_scenes_under_dask_equals_serial(tmp_path, repo_root, monkeypatch, cluster):
    """The main job: every pooled statistic of a Dask run equals the serial run's."""
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.run import run_scenes
    from compare.reference import render_reference  # noqa: F401

    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    scene = repo_root / "scenes" / "diffuse_sphere.toml"
    st = ExperimentSettings(quick=True, quick_width=32, quick_spp=16, warmup=0, repeats=1, include_gl=False)
    a = run_scenes([scene], out_dir=tmp_path / "serial", settings=st, progress=False)
    b = run_scenes([scene], out_dir=tmp_path / "dask", settings=st, progress=False,
                   scheduler=cluster.scheduler_address)
    sa = {v["id"]: v["stats"] for v in a["scenes"][0]["variants"]}
    sb = {v["id"]: v["stats"] for v in b["scenes"][0]["variants"]}
    assert sa == sb and len(sa) > 1
