"""Errors and warnings of the comparator.

The CLI turns a :class:`CompareError` (bad input) into a one-line message and exit code 2, and
an :class:`OSError` (the environment: permissions, a full disk, ``ulimit -f``, a missing folder)
into a one-line message naming the path and the operation (:func:`os_error_line`) and exit
code 3; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import contextlib
import errno as errno_
from collections.abc import Iterator

#: Longest message, file name and key path an error prints (characters). A file can hold a
#: 100,000-character string or a 4,096-byte path; the one-line message keeps both ends of it.
MAX_MESSAGE = 600
MAX_WHERE = 160


def shorten(text: str, limit: int) -> str:
    """``text`` on one line (line breaks escaped) and cut to at most ``limit`` characters,
    keeping its head and tail around ``...``."""
    text = text.replace("\r", "\\r").replace("\n", "\\n")
    if len(text) <= limit:
        return text
    keep = max(limit - 3, 2)
    return text[: keep - keep // 3] + "..." + text[len(text) - keep // 3:]


class CompareError(Exception):
    """Base class of every error the comparator raises on purpose."""


class SceneError(CompareError, ValueError):
    """A scene file or field is invalid.

    The message names the file, the key path (``lights[1].spot_cutoff_deg``), the value and the
    allowed range; each part is shortened (:func:`shorten`) so that the message stays one
    bounded line whatever the file holds.
    """

    def __init__(self, message: str, *, file: object = None, key: str | None = None):
        self.file = file
        self.key = key
        where = f"{shorten(str(file), MAX_WHERE)}: " if file is not None else ""
        what = f"{shorten(key, MAX_WHERE)}: " if key else ""
        super().__init__(f"{where}{what}{shorten(message, MAX_MESSAGE)}")


class InputError(CompareError, ValueError):
    """A function or CLI argument is invalid (shape, range, missing file)."""


class RenderError(CompareError, RuntimeError):
    """A renderer failed."""


class ReferenceUnavailableError(RenderError):
    """Mitsuba 3 or a spectral variant is not available on this machine."""


class CacheError(CompareError):
    """A cache entry is unreadable; callers re-render instead of trusting it."""


class CompareWarning(UserWarning):
    """Base class of the comparator's warnings."""


class NumericalWarning(CompareWarning, RuntimeWarning):
    """Non-finite values were seen (they are counted, never silently replaced)."""


class VariantWarning(CompareWarning):
    """The reference fell back to a slower Mitsuba variant; the message says why and how to fix it."""


#: The attribute :func:`io_operation` sets on an :class:`OSError`: what was being done.
OPERATION_ATTR = "compare_operation"


@contextlib.contextmanager
def io_operation(what: str) -> Iterator[None]:
    """Name the operation of any :class:`OSError` raised inside the block (``"write the report"``).

    The innermost name wins: an error already named by a nested block keeps its name.
    """
    try:
        yield
    except OSError as exc:
        if not getattr(exc, OPERATION_ATTR, None):
            with contextlib.suppress(AttributeError, TypeError):
                setattr(exc, OPERATION_ATTR, what)
        raise


def _innermost_function(exc: BaseException) -> str | None:
    tb, name = exc.__traceback__, None
    while tb is not None:
        name = tb.tb_frame.f_code.co_name
        tb = tb.tb_next
    return name


def os_error_line(exc: OSError) -> str:
    """One bounded line for an environment fault: the path(s), the system's reason, the operation.

    E.g. ``/srv/out: Permission denied (EACCES) while creating the staging folder``; the error
    number's symbolic name lets a script tell ``EFBIG`` (``ulimit -f``) from ``ENOSPC``.
    """
    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    where = " -> ".join(shorten(p, MAX_WHERE) for p in paths) or "(no path)"
    reason = exc.strerror or str(exc) or type(exc).__name__
    code = errno_.errorcode.get(exc.errno or -1)
    what = getattr(exc, OPERATION_ATTR, None)
    if not what:
        func = _innermost_function(exc)
        what = f"in {func}()" if func else "during an I/O operation"
    else:
        what = f"while trying to {what}"
    return shorten(f"{where}: {reason}{f' ({code})' if code else ''} {what}", MAX_MESSAGE)
