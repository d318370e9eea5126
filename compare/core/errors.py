"""Errors and warnings of the comparator.

The CLI catches :class:`CompareError` only and turns it into a message and exit code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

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
