"""Errors and warnings of the comparator.

The CLI catches :class:`CompareError` only and turns it into a message and exit code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class CompareError(Exception):
    """Base class of every error the comparator raises on purpose."""


class SceneError(CompareError, ValueError):
    """A scene file or field is invalid.

    The message names the file, the key path (``lights[1].spot_cutoff_deg``), the value and the
    allowed range.
    """

    def __init__(self, message: str, *, file: object = None, key: str | None = None):
        self.file = file
        self.key = key
        where = f"{file}: " if file is not None else ""
        what = f"{key}: " if key else ""
        super().__init__(f"{where}{what}{message}")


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


class DomainWarning(CompareWarning):
    """A value is valid but outside a formula's design range (e.g. L* > 100)."""


class VariantWarning(CompareWarning):
    """The reference fell back to a slower Mitsuba variant; the message says why and how to fix it."""
