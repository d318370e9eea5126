"""Provenance of a record: package versions, git state, machine, start time.

Every record the package writes (``summary.json``, ``stability.json``, baselines) says what made
it, so a number can be traced to the code and the machine that measured it; timings are only
comparable on the same machine. A low module: records of every layer import it.
"""

from __future__ import annotations

import os
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import Any

#: Distributions whose versions are recorded (the real components of the pipeline).
PACKAGES = ("compare-shading", "numpy", "colour-science", "mitsuba", "drjit", "OpenEXR",
            "matplotlib", "flip-evaluator", "PyOpenGL", "dask", "tqdm", "jsonschema")


def package_versions() -> dict[str, str | None]:
    """Installed version of each of :data:`PACKAGES` (None when not installed)."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_state(repo: Path | None = None) -> dict[str, Any]:
    """``{"commit": sha or None, "dirty": bool or None}`` of the repository holding this package."""
    repo = repo or Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        st = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=10, check=True).stdout
        return {"commit": sha, "dirty": bool(st.strip())}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


def machine() -> dict[str, Any]:
    """Host description: CPU timings are only comparable on the same machine."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:
        n = os.cpu_count()
    return {"node": platform.node(), "system": platform.system(), "release": platform.release(),
            "machine": platform.machine(), "cpu": cpu, "cpus": n,
            "python": platform.python_version()}


def provenance(started: float) -> dict[str, Any]:
    """Package versions, git commit and dirty flag, machine, start time (UTC, ISO 8601)."""
    return {"packages": package_versions(), "git": git_state(), "machine": machine(),
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
            "command": os.environ.get("COMPARE_COMMAND")}
