"""Publishing a report directory atomically: stage, swap, recover.

A run writes everything into a staging directory next to ``out_dir``, which replaces
``out_dir`` only when the whole run has succeeded (:func:`publish_dir`); an exception or Ctrl-C
removes the staging directory and leaves the previous report untouched. :func:`recover_dir`
repairs what a crash between the two renames of a swap left behind.
"""

from __future__ import annotations

import os
import shutil
import uuid
from pathlib import Path

#: Prefixes of the sibling directories used by :func:`publish_dir` (hidden, never a report).
STAGING_PREFIX = ".staging-"
OLD_PREFIX = ".old-"


def staging_dir(out_dir: Path) -> Path:
    """A fresh, empty sibling of ``out_dir`` (same file system, so renames are atomic)."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.parent / f"{STAGING_PREFIX}{out_dir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    return tmp


def publish_dir(tmp: Path, out_dir: Path) -> None:
    """Swap the finished ``tmp`` in as ``out_dir``.

    ``os.replace`` cannot replace a non-empty directory, so: rename the old report to a hidden
    sibling, rename ``tmp`` to ``out_dir``, then delete the old one. Each rename is atomic; a
    reader sees either the old report or the new one, except in the instant between the two
    renames, where ``out_dir`` is absent (never half written). :func:`recover_dir` puts the old
    report back if a crash happened in that instant.
    """
    tmp, out_dir = Path(tmp), Path(out_dir)
    old = None
    if out_dir.exists() or out_dir.is_symlink():
        old = out_dir.parent / f"{OLD_PREFIX}{out_dir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        os.rename(out_dir, old)
    try:
        os.rename(tmp, out_dir)
    except BaseException:
        if old is not None:
            os.rename(old, out_dir)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def recover_dir(out_dir: Path) -> None:
    """Restore ``out_dir`` from a hidden old copy left by a crash inside :func:`publish_dir`,
    and remove stale staging directories of dead runs."""
    out_dir = Path(out_dir)
    parent = out_dir.parent
    if not parent.is_dir():
        return
    olds = sorted(parent.glob(f"{OLD_PREFIX}{out_dir.name}-*"), key=lambda p: p.stat().st_mtime)
    if not out_dir.exists() and olds:
        os.rename(olds.pop(), out_dir)
    for p in olds:
        shutil.rmtree(p, ignore_errors=True)
    for p in parent.glob(f"{STAGING_PREFIX}{out_dir.name}-*"):
        pid = p.name[len(STAGING_PREFIX) + len(out_dir.name) + 1:].split("-")[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
