"""The files a scene names (the scene file itself, its meshes), checked before anything reads them.

A path from a scene file can be anything: a directory, a FIFO that blocks the first ``open``
forever, ``/dev/zero`` that never ends, a name longer than the file system allows, a NUL byte,
a PLY header that claims 10¹² vertices in a 1 KB file (checked by
:func:`compare.scene.meshfile.check_ply_header` with these functions and the reader's own header
parser). Each check here turns one of those into
a :class:`~compare.core.errors.SceneError` naming the file and the key *before* the file is opened:
:func:`regular_file` uses :func:`os.stat` (which never blocks), and :func:`read_bytes` opens
with ``O_NONBLOCK`` and re-checks the open descriptor, so a file swapped for a FIFO between the
two calls still cannot block.

The limits are Linux's (``NAME_MAX`` = 255 bytes per component, ``PATH_MAX`` = 4096 bytes with
the terminating NUL; ``limits.h``): a longer path fails in the kernel with ``ENAMETOOLONG``,
which is reported here with the limit instead.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from compare.core.errors import SceneError

NAME_MAX = 255
PATH_MAX = 4095
#: The suite's largest scene file is 4 KB; 16 MiB leaves room for generated scenes with
#: thousands of objects and still refuses a multi-gigabyte file before reading it.
MAX_SCENE_BYTES = 16 << 20
#: A binary PLY of the 2²⁴ triangles a scene may hold is about 400 MB; 1 GiB is beyond that.
MAX_MESH_BYTES = 1 << 30
#: Only this much of a PLY is read to check its header (real headers are a few hundred bytes).
MAX_PLY_HEADER = 64 << 10

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def check_path_length(path: Path, *, what: str, file: object = None, key: str | None = None) -> None:
    """Refuse a path the kernel would refuse: a NUL byte, a component over 255 bytes, over 4095 in all."""
    text = str(path)
    if "\x00" in text:
        raise SceneError(f"got {text!r}: a {what} path cannot contain a NUL byte", file=file, key=key)
    raw = os.fsencode(text)
    if len(raw) > PATH_MAX:
        raise SceneError(f"got a {len(raw)}-byte path, expected a {what} path of at most {PATH_MAX} bytes",
                         file=file, key=key)
    longest = max(raw.split(b"/"), key=len)
    if len(longest) > NAME_MAX:
        raise SceneError(f"got a path with a {len(longest)}-byte component, expected a {what} path whose "
                         f"every component is at most {NAME_MAX} bytes", file=file, key=key)


def regular_file(path: Path, *, what: str, max_bytes: int, file: object = None,
                 key: str | None = None) -> os.stat_result:
    """``os.stat`` of ``path`` if it is a regular file of at most ``max_bytes``; else a SceneError.

    ``what`` names the file in messages ("scene file", "mesh file"). ``file``/``key`` are where
    the path came from (``None`` for a path given on the command line: then ``path`` itself is
    the file the message names).
    """
    where = {"file": file if file is not None else path, "key": key}
    shown = f"got {str(path)!r}: " if file is not None else ""
    check_path_length(path, what=what, **where)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise SceneError(f"{shown}{what} not found", **where) from None
    except NotADirectoryError:
        raise SceneError(f"{shown}{what} not found (a parent of it is not a directory)", **where) from None
    except OSError as exc:
        raise SceneError(f"{shown}cannot read the {what}: {exc.strerror}", **where) from None
    if not stat.S_ISREG(st.st_mode):
        raise SceneError(f"{shown}is {_kind(st.st_mode)}, expected a regular {what}", **where)
    if st.st_size > max_bytes:
        raise SceneError(f"{shown}is {st.st_size} bytes, expected a {what} of at most {max_bytes} bytes",
                         **where)
    return st


def read_bytes(path: Path, *, what: str, max_bytes: int, file: object = None,
               key: str | None = None, limit: int | None = None) -> bytes:
    """The bytes of a regular file (at most ``limit`` of them), never blocking on a FIFO or device."""
    regular_file(path, what=what, max_bytes=max_bytes, file=file, key=key)
    where = {"file": file if file is not None else path, "key": key}
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise SceneError(f"cannot read the {what}: {exc.strerror}", **where) from None
    try:
        st = os.fstat(fd)
        # the path may have been replaced between stat and open: check what was opened
        if not stat.S_ISREG(st.st_mode) or st.st_size > max_bytes:
            raise SceneError(f"changed while it was read; expected a regular {what} of at most "
                             f"{max_bytes} bytes", **where)
        with os.fdopen(fd, "rb") as f:
            fd = -1
            return f.read(st.st_size if limit is None else min(limit, st.st_size))
    except OSError as exc:
        raise SceneError(f"cannot read the {what}: {exc.strerror}", **where) from None
    finally:
        if fd >= 0:
            os.close(fd)
