"""Wall-clock timing of a callable: warm-up rounds, then repeated rounds, median and IQR.

Follows pytest-benchmark's habits (docs/design.md §7): never a single run, report
the median and the inter-quartile range, and keep the first call (which pays for JIT tracing and
kernel compilation, e.g. Dr.Jit's LLVM backend) apart from the steady-state rounds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from compare.core.errors import InputError


@dataclass(frozen=True)
class Timing:
    """Statistics of repeated calls of one function.

    Attributes
    ----------
    median_s, iqr_s, min_s, max_s
        Median, inter-quartile range (p75 - p25, numpy's default linear interpolation), minimum
        and maximum of ``samples``, in seconds.
    samples
        Wall time of each timed round (after the warm-up), seconds, in call order.
    first_call_s
        Wall time of the very first call (the first warm-up round), seconds: it includes any
        one-off compile or cache-fill cost. ``first_call_s - median_s`` estimates that cost.
    result
        The return value of the last timed call (not part of equality or ``as_dict``).
    first_result
        The return value of the first call (it may carry one-off costs such as a renderer's
        kernel compile time; not part of equality or ``as_dict``).
    """

    median_s: float
    iqr_s: float
    min_s: float
    max_s: float
    samples: tuple[float, ...]
    first_call_s: float
    result: Any = field(default=None, repr=False, compare=False)
    first_result: Any = field(default=None, repr=False, compare=False)

    @property
    def compile_estimate_s(self) -> float:
        """``max(0, first_call_s - median_s)``: the one-off cost of the first call, seconds."""
        return max(0.0, self.first_call_s - self.median_s)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready statistics (no result)."""
        return {"median_s": self.median_s, "iqr_s": self.iqr_s, "min_s": self.min_s,
                "max_s": self.max_s, "samples": list(self.samples),
                "first_call_s": self.first_call_s}


def summarise_samples(samples: list[float] | tuple[float, ...], first_call_s: float,
                      result: Any = None, first_result: Any = None) -> Timing:
    """Build a :class:`Timing` from measured round times (seconds, at least one)."""
    if len(samples) < 1:
        raise InputError("summarise_samples: need at least one sample")
    a = np.asarray(samples, dtype=np.float64)
    q25, q50, q75 = np.percentile(a, [25.0, 50.0, 75.0])
    return Timing(median_s=float(q50), iqr_s=float(q75 - q25), min_s=float(a.min()),
                  max_s=float(a.max()), samples=tuple(float(s) for s in a),
                  first_call_s=float(first_call_s), result=result, first_result=first_result)


def time_call(fn: Callable[[], Any], warmup: int = 1, repeats: int = 5, *,
              clock: Callable[[], float] = time.perf_counter,
              duration: Callable[[Any], float] | None = None) -> Timing:
    """Time ``fn()``: ``warmup`` untimed rounds, then ``repeats`` timed rounds.

    Parameters
    ----------
    fn
        A callable without arguments; its return value of the last round is kept in
        ``Timing.result``.
    warmup
        Rounds run before timing, >= 0. The first round's time (warm-up or not) is
        ``first_call_s``.
    repeats
        Timed rounds, >= 1 (the report uses 5: docs/design.md §7).
    clock
        A monotonic clock in seconds (``time.perf_counter``); injectable for tests.
    duration
        None: each round's sample is the clock time around ``fn()``. Else a function of the
        round's return value giving the seconds to record instead: a renderer's own
        ``RenderResult.wall_s`` (``lambda r: r.wall_s``) times the render alone, without the
        geometry preparation the call may also do.

    Returns
    -------
    Timing
    """
    if not isinstance(warmup, int) or warmup < 0:
        raise InputError(f"time_call: warmup must be an integer >= 0, got {warmup!r}")
    if not isinstance(repeats, int) or repeats < 1:
        raise InputError(f"time_call: repeats must be an integer >= 1, got {repeats!r}")
    first_call_s: float | None = None
    result = first_result = None
    def one_round():
        t0 = clock()
        out = fn()
        dt = clock() - t0
        return out, (dt if duration is None else float(duration(out)))

    for _ in range(warmup):
        result, dt = one_round()
        if first_call_s is None:
            first_call_s, first_result = dt, result
    samples = []
    for _ in range(repeats):
        result, dt = one_round()
        samples.append(dt)
        if first_call_s is None:           # no warm-up: the first timed round is the first call
            first_call_s, first_result = samples[0], result
    return summarise_samples(samples, first_call_s, result, first_result)
