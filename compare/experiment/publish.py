"""Publishing a report directory atomically: stage, swap, recover, one publisher at a time.

A run writes everything into a staging directory next to ``out_dir``, which replaces
``out_dir`` only when the whole run has succeeded (:func:`publish_dir`); an exception or Ctrl-C
removes the staging directory and leaves the previous report untouched. :func:`recover_dir`
repairs what a crash between the two renames of a swap left behind.

Two runs may publish to the same ``out_dir``: both :func:`recover_dir` and :func:`publish_dir`
hold an exclusive ``fcntl.flock`` on the sibling lock file ``.lock-<name>`` (:func:`publisher_lock`),
so a swap is never seen half done by another publisher, and recovery touches only the
``.old-*``/``.staging-*`` siblings of processes that no longer exist. The lock file stays (an
empty file; removing it would let a third process lock a different inode).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import stat
import uuid
from collections.abc import Iterator
from pathlib import Path

from compare.core.errors import InputError

#: Prefixes of the sibling directories used by :func:`publish_dir` (hidden, never a report).
STAGING_PREFIX = ".staging-"
OLD_PREFIX = ".old-"
LOCK_PREFIX = ".lock-"


def check_out_dir(out_dir: Path) -> None:
    """Refuse an ``out_dir`` that names something other than a directory, before any work.

    Raises
    ------
    InputError
        ``out_dir`` exists (or is a dangling symbolic link) and is not a directory: a report
        would silently replace the user's file.
    """

    out_dir = Path(out_dir)
    if out_dir.is_symlink() and not out_dir.exists():
        raise InputError(f"{out_dir}: --out is a dangling symbolic link, not a report directory")
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: --out names an existing file, not a report directory "
                         "(a report is a folder; choose another path)")


def staging_dir(out_dir: Path) -> Path:
    """A fresh, empty sibling of ``out_dir`` (same file system, so renames are atomic)."""
    out_dir = Path(out_dir)
    _make_parent(out_dir)
    tmp = out_dir.parent / f"{STAGING_PREFIX}{out_dir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    return tmp


def _make_parent(out_dir: Path) -> None:
    """Create ``out_dir``'s parent; a file in its place is ``ENOTDIR`` (``mkdir`` would say "File exists")."""
    parent = out_dir.parent
    if parent.exists() and not parent.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(parent))
    parent.mkdir(parents=True, exist_ok=True)


@contextlib.contextmanager
def publisher_lock(out_dir: Path) -> Iterator[None]:
    """Hold the exclusive lock of ``out_dir``'s publishers (blocks until it is free).

    ``flock`` locks belong to the open file: the kernel releases them when the holder exits or
    is killed, so a crashed publisher never leaves the folder locked.
    """
    out_dir = Path(out_dir)
    _make_parent(out_dir)
    fd = os.open(out_dir.parent / f"{LOCK_PREFIX}{out_dir.name}", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                    # releases the lock


def publish_dir(tmp: Path, out_dir: Path) -> None:
    """Swap the finished ``tmp`` in as ``out_dir``, under :func:`publisher_lock`.

    ``os.replace`` cannot replace a non-empty directory, so: rename the old report to a hidden
    sibling, rename ``tmp`` to ``out_dir``, then delete the old one. Each rename is atomic; a
    reader sees either the old report or the new one, except in the instant between the two
    renames, where ``out_dir`` is absent (never half written). :func:`recover_dir` puts the old
    report back if a crash happened in that instant.

    Raises
    ------
    OSError
        A rename failed (the old report is back in place). An old copy that cannot be removed
        (an immutable file) is left to the next :func:`recover_dir`: the new report is in place.
    """
    tmp, out_dir = Path(tmp), Path(out_dir)
    with publisher_lock(out_dir):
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
            with contextlib.suppress(OSError):
                remove_tree(old)


def remove_tree(path: Path) -> None:
    """Remove the directory ``path`` (or a link or file in its place), read-only parts included.

    A report copied from a read-only medium keeps its modes: a folder without write permission
    cannot have its entries unlinked until it is made writable again (by its owner).

    Raises
    ------
    OSError
        Something in ``path`` could not be removed even after making it writable.
    """
    path = Path(path)
    if path.is_symlink() or not path.is_dir():
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        return

    def make_writable_and_retry(func, name, exc_info):
        parent = os.path.dirname(name)
        for p in (parent, name):
            with contextlib.suppress(OSError):
                mode = os.lstat(p).st_mode
                if stat.S_ISDIR(mode):
                    os.chmod(p, mode | stat.S_IWUSR | stat.S_IXUSR | stat.S_IRUSR)
        try:
            func(name)
        except FileNotFoundError:
            pass

    shutil.rmtree(path, onerror=make_writable_and_retry)


def _owner_pid(name: str, prefix: str, out_name: str) -> int | None:
    """The process id in ``<prefix><out_name>-<pid>-<random>``, None if the name has none."""
    rest = name[len(prefix) + len(out_name) + 1:]
    pid = rest.split("-")[0]
    return int(pid) if pid.isdigit() and rest.count("-") == 1 else None


def _leftovers(parent: Path, prefix: str, out_name: str) -> list[Path]:
    """The ``<prefix><out_name>-<pid>-*`` siblings whose process is dead, oldest first."""
    found = []
    for p in parent.glob(f"{prefix}{out_name}-*"):
        pid = _owner_pid(p.name, prefix, out_name)
        if pid is not None and not _alive(pid):
            with contextlib.suppress(FileNotFoundError):
                found.append((p.lstat().st_mtime, p))
    return [p for _, p in sorted(found)]


def recover_dir(out_dir: Path) -> None:
    """Restore ``out_dir`` from a hidden old copy left by a crash inside :func:`publish_dir`,
    and remove the old copies and staging directories of dead processes (under the lock)."""
    out_dir = Path(out_dir)
    parent = out_dir.parent
    if not parent.is_dir():
        return
    with publisher_lock(out_dir):
        olds = _leftovers(parent, OLD_PREFIX, out_dir.name)
        if not out_dir.exists() and not out_dir.is_symlink() and olds:
            os.rename(olds.pop(), out_dir)
        for p in olds + _leftovers(parent, STAGING_PREFIX, out_dir.name):
            remove_tree(p)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
