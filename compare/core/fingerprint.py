"""Content hashes of the package's own source, for cache keys.

A cached result is only valid for the code that made it: a change to a renderer that keeps its
version constants (``TRANSLATION_VERSION``) must still invalidate its cached images.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]     # compare/, not compare/core/


def source_fingerprint(parts: Iterable[str] = ("",)) -> str:
    """sha256 over the relative path and bytes of every ``*.py`` file under ``compare/<part>``.

    Parameters
    ----------
    parts
        Files or folders relative to the package root (``""`` is the whole package), e.g.
        ``("reference", "spectra.py")``. Files are hashed in sorted order, so the digest does not
        depend on the file system's listing order.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    files: set[Path] = set()
    for part in parts:
        p = PACKAGE_ROOT / part
        files.update(p.rglob("*.py") if p.is_dir() else [p])
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(f.relative_to(PACKAGE_ROOT).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()
