"""Numbers as text, for every table the package writes (HTML pages, Markdown, ``moved.txt``).

One formatter, so a statistic reads the same on the report, the stability page and a check's
table: ``digits`` significant figures, an en dash for a missing value, ``yes``/``no`` for
booleans, durations with a unit.
"""

from __future__ import annotations

from typing import Any

#: Shown for a value that is missing (None): a statistic of an empty mask, a step not run.
MISSING = "–"


def fmt(x: Any, digits: int = 3) -> str:
    """A number with ``digits`` significant figures (integers and numbers of ``digits`` or more
    integer digits in full); None as an en dash; booleans as yes/no; anything else as ``str``."""
    if x is None:
        return MISSING
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if x == 0.0:
            return "0"
        return f"{x:.{digits}g}" if abs(x) < 10 ** digits else f"{x:.0f}"
    return str(x)


def fmt_s(seconds: Any) -> str:
    """A duration in s, ms or µs, whichever keeps 3 significant figures readable; None as a dash."""
    if seconds is None:
        return MISSING
    s = float(seconds)
    if s < 1e-3:
        return f"{s * 1e6:.3g} µs"
    if s < 1.0:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s"
