"""One publisher at a time: concurrent publishes to one folder lose nothing; recovery takes only
the leftovers of dead processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest
from _permissions import permission_bound_prefix

from compare.experiment.publish import OLD_PREFIX, recover_dir

#: A pid above Linux's default pid_max (4194304): no such process can exist.
DEAD_PID = 2 ** 22 + 1

WORKER = textwrap.dedent("""
    import json, os, sys
    from pathlib import Path
    from compare.experiment.publish import publish_dir, publisher_lock, recover_dir, staging_dir
    out, n = Path(sys.argv[1]), int(sys.argv[2])
    failures, torn = [], 0
    for i in range(n):
        try:
            recover_dir(out)
            tmp = staging_dir(out)
            (tmp / "part1").write_text(f"{os.getpid()}-{i}")
            (tmp / "part2").write_text(f"{os.getpid()}-{i}")
            publish_dir(tmp, out)
            # between publishes (the lock held, as a publisher holds it) the folder is one
            # whole report: both parts of the same publish
            with publisher_lock(out):
                torn += (out / "part1").read_text() != (out / "part2").read_text()
        except Exception as exc:
            failures.append(f"{type(exc).__name__}: {exc}")
    print(json.dumps({"failures": failures, "torn": torn}))
""")


def _race(tmp_path, n: int) -> None:
    out = tmp_path / "latest"
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    procs = [subprocess.Popen([sys.executable, "-c", WORKER, str(out), str(n)], stdout=subprocess.PIPE,
                              text=True, env=env) for _ in range(2)]
    results = [json.loads(p.communicate(timeout=600)[0]) for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert [r["failures"] for r in results] == [[], []]      # every one of the 2 n publishes succeeded
    assert [r["torn"] for r in results] == [0, 0]
    # the last publish stands whole, and no sibling but the lock file is left
    assert (out / "part1").read_text() == (out / "part2").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock-latest", "latest"]


def test_two_publishers_lose_nothing(tmp_path):
    # 2 x 60 publishes take about 2 s; unlocked, the original swap failed about 1 in 10 of them
    # ("Directory not empty"), so 120 cycles would have shown failures with near certainty
    _race(tmp_path, 60)


@pytest.mark.slow
def test_two_publishers_lose_nothing_500(tmp_path):
    _race(tmp_path, 500)


def test_recovery_leaves_a_live_process_leftovers(tmp_path):
    out = tmp_path / "latest"
    out.mkdir()
    live_old = tmp_path / f"{OLD_PREFIX}latest-{os.getpid()}-abcd"
    live_old.mkdir()
    dead_old = tmp_path / f"{OLD_PREFIX}latest-{DEAD_PID}-abcd"
    dead_old.mkdir()
    other = tmp_path / f"{OLD_PREFIX}latest-b-{DEAD_PID}-abcd"      # belongs to "latest-b"
    other.mkdir()
    recover_dir(out)
    assert live_old.exists() and not dead_old.exists() and other.exists()


PUBLISH = textwrap.dedent("""
    import sys
    from pathlib import Path
    from compare.experiment.publish import publish_dir, staging_dir
    out = Path(sys.argv[1])
    new = staging_dir(out)
    (new / "index.html").write_text("new")
    publish_dir(new, out)
""")



def test_publish_removes_a_read_only_old_report(tmp_path):
    out = tmp_path / "latest"
    (out / "sub").mkdir(parents=True)
    (out / "sub" / "f").write_text("x")
    os.chmod(out / "sub", 0o555)                  # its entries cannot be unlinked as they are
    os.chmod(out, 0o555)
    # as root, permission bits bind only without the override capabilities
    drop = permission_bound_prefix() or []
    r = subprocess.run([*drop, sys.executable, "-c", PUBLISH, str(out)], capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": os.getcwd()}, timeout=60, check=False)
    assert r.returncode == 0, r.stderr
    assert (out / "index.html").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock-latest", "latest"]   # no .old-* left
