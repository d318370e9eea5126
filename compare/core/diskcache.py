"""The on-disk, content-addressed cache shared by the reference renders and the measured variants.

One key builder (:func:`cache_key`), one atomic writer (:func:`write_entry`), one validating
reader (:func:`read_entry`) and one clean-up of killed writes (:func:`remove_stale_tmp`).

An entry is a directory ``<root>/<key>/`` holding its payload files (EXR images) and
``entry.json``::

    {"format": 3, "key": "<key>", "files": {"image.exr": "<sha256>", ...},
     "record_sha256": "<sha256 of the record's canonical JSON>", "record": {...}}

The writer fills a temporary sibling ``.tmp-<key>-<pid>-<random>/`` and renames it onto
``<key>`` (one :func:`os.rename`: an entry is complete or absent). The reader trusts an entry
only when ``entry.json`` parses, its envelope and its ``record`` match their JSON Schemas, the
record's canonical JSON (:func:`compare.core.jsonutil.canonical_json`) has the SHA-256 the
envelope recorded (an edited digit is caught, not reported), and every payload file has its
recorded SHA-256. Only regular files of bounded size are read (:func:`read_regular`): a FIFO, a
device or a symbolic link in place of an entry's file is refused without being opened for
reading, so it can neither hang the run nor feed it ``/dev/zero``. Anything else raises
:class:`~compare.core.errors.CacheError`, and the caller re-renders and overwrites the entry. A
``record.json`` that parses but is ``{}`` is therefore refused, not trusted.

A writer killed between ``mkdir`` and ``rename`` leaves its ``.tmp-*`` directory behind;
:func:`remove_stale_tmp` removes those older than :data:`STALE_TMP_S` at the next run (a younger
one may belong to a process that is still writing).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import shutil
import stat
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.errors import CacheError, shorten
from compare.core.jsonutil import canonical_json, jsonable

FORMAT = 3
ENTRY_FILE = "entry.json"
TMP_PREFIX = ".tmp-"
#: Largest ``entry.json`` read (bytes): a record is a few kB (a variant's statistics); 64 MiB
#: leaves room for a record with per-pass logs while refusing a file that would exhaust memory.
MAX_RECORD_BYTES = 64 << 20
#: Largest payload file hashed (bytes): an EXR of the schema's largest image (16384 x 16384)
#: with the 12 float32 channels of a reference entry is 12.9 GB; 16 GiB bounds a read of a
#: file grown without limit (a link to a growing log) while accepting every real entry.
MAX_PAYLOAD_BYTES = 16 << 30
#: A write of one entry copies two EXRs of at most a few hundred MB: seconds. An hour-old
#: temporary directory belongs to a writer that was killed, not to one still writing.
STALE_TMP_S = 3600.0

ENVELOPE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "required": ["format", "key", "files", "record_sha256", "record"],
    "properties": {
        "format": {"const": FORMAT},
        "key": {"type": "string", "pattern": "^[0-9a-f]{16,64}$"},
        "files": {"type": "object", "minProperties": 1,
                  "propertyNames": {"pattern": "^[A-Za-z0-9_][A-Za-z0-9_.-]*$"},
                  "additionalProperties": {"type": "string", "pattern": "^[0-9a-f]{64}$"}},
        "record_sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"},
        "record": {"type": "object"},
    },
}



def default_cache_dir() -> Path:
    """``$COMPARE_CACHE_DIR`` or ``~/.cache/compare-shading``."""
    env = os.environ.get("COMPARE_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "compare-shading"


def unwritable_reason(root: Path) -> str | None:
    """None when entries can be written under ``root`` (created if missing), else why not.

    Probes with a real write (a temporary file, removed at once): permission bits say nothing
    to root, and a read-only mount or a full disk only shows on writing.
    """
    root = Path(root)
    probe = root / f"{TMP_PREFIX}probe-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        root.mkdir(parents=True, exist_ok=True)
        with open(probe, "wb") as f:
            f.write(b"probe")
        probe.unlink()
    except OSError as exc:
        with contextlib.suppress(OSError):
            probe.unlink()
        return f"{exc.strerror or exc}" + (f" ({exc.filename})" if exc.filename else "")
    return None


def cache_key(parts: dict[str, Any], *arrays: np.ndarray) -> str:
    """SHA-256 hex (64 digits) of the canonical JSON of ``parts`` followed by each array's bytes.

    ``parts`` may hold dataclasses, paths, numpy values (:func:`compare.core.jsonutil.canonical_json`);
    each array enters with its dtype and shape, so equal bytes of another shape differ.
    """
    h = hashlib.sha256(canonical_json(parts).encode())
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Entry:
    """A trusted cache entry: its ``record`` and the paths of its payload files by name."""

    key: str
    record: dict[str, Any]
    files: dict[str, Path]


def record_digest(record: dict[str, Any]) -> str:
    """SHA-256 hex of the canonical JSON of ``record`` (sorted keys, no spaces)."""
    return hashlib.sha256(canonical_json(record).encode()).hexdigest()


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _open_regular(path: Path, max_bytes: int) -> int:
    """A read-only descriptor of ``path`` if it is a regular file (not a link) of at most ``max_bytes``.

    ``O_NOFOLLOW`` refuses a symbolic link and ``O_NONBLOCK`` keeps a FIFO from blocking the open
    (a FIFO without a writer would hang it); the kind is then checked on the open file itself.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise CacheError(f"{path}: not a regular file ({_kind(st.st_mode)}); not read")
        if st.st_size > max_bytes:
            raise CacheError(f"{path}: {st.st_size} bytes, more than the {max_bytes} a cache file may have")
        return fd
    except BaseException:
        os.close(fd)
        raise


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISDIR, "a directory"), (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def read_regular(path: Path, max_bytes: int) -> bytes:
    """The bytes of ``path``, a regular file of at most ``max_bytes`` (never a FIFO, device or link).

    Raises
    ------
    CacheError
        ``path`` is missing, a symbolic link, not a regular file, or larger than ``max_bytes``.
    """
    try:
        fd = _open_regular(path, max_bytes)
    except OSError as exc:
        raise CacheError(f"{path}: cache file unreadable ({_reason(exc)})") from None
    with os.fdopen(fd, "rb") as f:
        return f.read(max_bytes + 1)


def regular_sha256(path: Path, max_bytes: int = MAX_PAYLOAD_BYTES) -> str:
    """SHA-256 hex of the regular file ``path`` (the checks of :func:`read_regular`), read in blocks."""
    try:
        fd = _open_regular(path, max_bytes)
    except OSError as exc:
        raise CacheError(f"{path}: cache file unreadable ({_reason(exc)})") from None
    h = hashlib.sha256()
    with os.fdopen(fd, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ELOOP:
        return "a symbolic link, not followed"
    return exc.strerror or str(exc)


def write_entry(root: Path, key: str, files: dict[str, Path | bytes | Callable[[Path], None]],
                record: dict[str, Any]) -> bool:
    """Store ``files`` and ``record`` as entry ``key``, atomically.

    ``files`` maps each payload name to a source path (copied), bytes, or a function that writes
    the file at the path it is given (e.g. an EXR writer).

    Returns False when the entry could not be written (a full disk, a read-only cache): the
    cache is an optimisation and never fails a run. An existing entry under ``key`` (invalid, or
    written meanwhile by another process) is replaced. Stale ``.tmp-*`` of killed writes in
    ``root`` are removed first (:func:`remove_stale_tmp`): a write follows a miss, the moment
    to clear them (one directory listing).
    """
    root = Path(root)
    remove_stale_tmp(root)
    tmp = root / f"{TMP_PREFIX}{key}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        tmp.mkdir(parents=True)
        digests = {}
        for name, src in files.items():
            if isinstance(src, bytes):
                (tmp / name).write_bytes(src)
            elif callable(src):
                src(tmp / name)
            else:
                shutil.copyfile(src, tmp / name)
            digests[name] = _sha256(tmp / name)
        # hashed as it will read back: JSON turns tuples into lists and numpy values into numbers
        plain = json.loads(json.dumps(jsonable(record, arrays="list", nonfinite="keep"), allow_nan=True))
        envelope = {"format": FORMAT, "key": key, "files": digests, "record_sha256": record_digest(plain),
                    "record": plain}
        (tmp / ENTRY_FILE).write_text(json.dumps(envelope, allow_nan=True))
        final = root / key
        if final.exists() or final.is_symlink():
            _remove(final)
        os.rename(tmp, final)
        return True
    except OSError:
        _remove(tmp)
        return False
    except BaseException:
        _remove(tmp)
        raise


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


def _first_violation(doc: Any, schema: dict[str, Any]) -> str | None:
    import jsonschema
    from jsonschema.exceptions import best_match

    error = best_match(jsonschema.Draft202012Validator(schema).iter_errors(doc))
    if error is None:
        return None
    return f"{shorten(error.json_path, 120)}: {shorten(error.message, 200)}"


def read_entry(root: Path, key: str, record_schema: dict[str, Any],
               required_files: tuple[str, ...] = ()) -> Entry | None:
    """The entry ``key`` if it can be trusted, None if there is none.

    Raises
    ------
    CacheError
        The entry exists but its ``entry.json`` is missing or does not parse, its envelope or
        ``record`` violates its schema (the message names the JSON path), a file of
        ``required_files`` is not in it, or a payload file is missing or does not match its
        recorded SHA-256 (truncated or altered).
    """
    d = Path(root) / key
    if not d.exists() and not d.is_symlink():
        return None
    if d.is_symlink() or not d.is_dir():
        raise CacheError(f"{d}: a cache entry must be a directory, not a link or a file")
    side = d / ENTRY_FILE
    try:
        doc = json.loads(read_regular(side, MAX_RECORD_BYTES).decode("utf-8"))
    except (ValueError, RecursionError) as exc:
        raise CacheError(f"{side}: unreadable cache entry ({shorten(str(exc), 200)})") from None
    problem = _first_violation(doc, ENVELOPE_SCHEMA)
    if problem is None and doc["key"] != key:
        problem = f"$.key: {doc['key']!r} is not the entry's key"
    if problem is None:
        problem = _first_violation(doc["record"], record_schema)
        problem = problem and problem.replace("$", "$.record", 1)
    if problem is None and record_digest(doc["record"]) != doc["record_sha256"]:
        problem = "$.record: does not match its recorded SHA-256 (edited or damaged)"
    if problem is None:
        missing = [n for n in required_files if n not in doc["files"]]
        problem = f"$.files: lacks {missing}" if missing else None
    if problem is not None:
        raise CacheError(f"{side}: invalid cache entry: {problem}")
    paths = {}
    for name, digest in doc["files"].items():
        p = d / name
        if regular_sha256(p) != digest:
            raise CacheError(f"{p}: cache file does not match its recorded SHA-256 (truncated or altered)")
        paths[name] = p
    return Entry(key=key, record=doc["record"], files=paths)


def remove_stale_tmp(root: Path, max_age_s: float = STALE_TMP_S, *, now: float | None = None) -> list[Path]:
    """Remove ``.tmp-*`` files and directories in ``root`` older than ``max_age_s``; return them.

    Age is the time since the last modification (``st_mtime``) of the path or of anything
    directly in it: a writer that is still copying keeps touching its files, a killed one does not.
    """
    root = Path(root)
    now = time.time() if now is None else now
    removed = []
    try:
        candidates = list(root.glob(f"{TMP_PREFIX}*"))
    except OSError:
        return removed
    for p in candidates:
        try:
            times = [p.lstat().st_mtime]
            if p.is_dir() and not p.is_symlink():
                times += [c.lstat().st_mtime for c in p.iterdir()]
            age = now - max(times)
        except OSError:
            continue
        if age > max_age_s:
            _remove(p)
            removed.append(p)
    return removed
