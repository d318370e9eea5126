"""Reference passes on Dask equal the serial render bit for bit (same seeds, calls in order).

Two clusters: a ``LocalCluster`` on loopback, and a ``dask scheduler`` plus a ``dask worker``
started here as separate processes on 127.0.0.1 (stopped at the end, every wait bounded).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from compare.scene.load import load_scene
from compare.scene.model import ImageSpec

ROOT = Path(__file__).resolve().parents[1]


def _scene():
    # path traced (interreflection), so passes accumulate in several calls: 24x24 px, a target
    # it cannot reach and a cap of 1024 spp give passes of 16, 256 and 240 spp per half
    sc = load_scene(ROOT / "scenes" / "cornell_box.toml")
    return replace(sc, image=ImageSpec(24, 24))


def _render(**kw):
    from compare.reference import render_reference
    return render_reference(_scene(), spp=1024, noise_target_p95=1e-3, seed=3, cache=False,
                            progress=False, **kw)


@pytest.fixture(scope="module")
def serial():
    return _render()


def _assert_identical(a, b):
    assert a.integrator in ("path", "ladder_path") and len(a.extras["passes"]) >= 2
    assert a.spp == b.spp and [p["spp_per_half"] for p in a.extras["passes"]] == \
        [p["spp_per_half"] for p in b.extras["passes"]]
    for k in ("half_a_xyz", "half_b_xyz"):
        assert np.array_equal(a.extras[k], b.extras[k])
    assert np.array_equal(a.xyz, b.xyz)


def test_local_cluster_equals_serial(serial):
    from compare.core.distributed import local_cluster
    with local_cluster(2) as cluster:
        _assert_identical(serial, _render(scheduler=cluster.scheduler_address))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout_s: float) -> None:
    from dask.distributed import Client
    with Client(address, timeout="20s") as c:
        c.wait_for_workers(n, timeout=timeout_s)


def test_separate_scheduler_and_worker_equal_serial(serial, tmp_path):
    dask = Path(sys.executable).with_name("dask")
    # dask[distributed] is a dependency, and its scheduler/worker commands install with it
    assert dask.exists(), f"{dask}: the dask command is missing (pip install 'dask[distributed]')"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    # the worker must import this checkout's compare, not another installed copy
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker")]  # noqa: SIM115 - closed in finally
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=logs[0], stderr=subprocess.STDOUT, env=env,
                              cwd=tmp_path)]
    try:
        time.sleep(1.0)
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nthreads", "1", "--nworkers", "1",
                                       "--host", "127.0.0.1", "--no-dashboard"],
                                      stdout=logs[1], stderr=subprocess.STDOUT, env=env, cwd=tmp_path))
        _wait_for_workers(address, 1, timeout_s=60)
        _assert_identical(serial, _render(scheduler=address))
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        for f in logs:
            f.close()
