"""Making permission bits bind in a test subprocess, also when the tests run as root."""

from __future__ import annotations

import os
import shutil

#: Root ignores permission bits through these capabilities; without them it meets them as anyone.
ROOT_OVERRIDES = "-dac_override,-dac_read_search,-fowner"


def permission_bound_prefix() -> list[str] | None:
    """The command prefix under which a subprocess meets file permission bits: none for a
    normal user, ``setpriv`` dropping root's override capabilities for root, None where root
    has no ``setpriv`` (the bits cannot be made to bind)."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        return None
    return ["setpriv", f"--bounding-set={ROOT_OVERRIDES}", "--"]
