"""compare.timing: statistics of repeated calls, checked with an injected clock."""

from __future__ import annotations

import statistics

import pytest

from compare.errors import InputError
from compare.timing import time_call


class _ScriptedClock:
    """A clock whose successive call pairs (t0, t1) yield the given durations."""

    def __init__(self, durations):
        self.times = []
        t = 0.0
        for d in durations:
            self.times += [t, t + d]
            t += d + 1.0
        self.i = 0

    def __call__(self):
        v = self.times[self.i]
        self.i += 1
        return v


def test_median_iqr_match_textbook_values():
    # warm-up 7 s (a compile), then 1, 2, 3, 4, 100 s: median 3; quartiles by linear
    # interpolation (Hyndman & Fan type 7, numpy's default) are 2 and 4, so IQR = 2.
    calls = []
    clock = _ScriptedClock([7.0, 1.0, 2.0, 3.0, 4.0, 100.0])
    t = time_call(lambda: calls.append(1) or len(calls), warmup=1, repeats=5, clock=clock)
    assert len(calls) == 6
    assert t.result == 6                      # the last call's return value is kept
    assert t.first_result == 1                # and the first (warm-up) call's
    assert t.samples == (1.0, 2.0, 3.0, 4.0, 100.0)
    assert t.median_s == statistics.median(t.samples) == 3.0
    q = statistics.quantiles(t.samples, n=4, method="inclusive")   # same type-7 definition
    assert t.iqr_s == pytest.approx(q[2] - q[0]) and t.iqr_s == 2.0
    assert (t.min_s, t.max_s) == (1.0, 100.0)
    assert t.first_call_s == 7.0
    assert t.compile_estimate_s == 4.0


def test_no_warmup_first_call_is_first_sample():
    t = time_call(lambda: None, warmup=0, repeats=3, clock=_ScriptedClock([5.0, 1.0, 1.0]))
    assert t.first_call_s == 5.0 and t.median_s == 1.0


def test_real_clock_measures_sleep():
    import time
    # time.sleep(d) sleeps at least d (Python docs); 10 ms keeps the test fast
    t = time_call(lambda: time.sleep(0.01), warmup=1, repeats=5)
    assert t.min_s >= 0.01
    assert len(t.samples) == 5


@pytest.mark.parametrize("kw", [{"warmup": -1}, {"repeats": 0}, {"repeats": 2.5}])
def test_bad_arguments_raise_input_error(kw):
    with pytest.raises(InputError):
        time_call(lambda: None, **kw)
