"""compare.core.timing: statistics of repeated calls, checked with an injected clock."""

from __future__ import annotations

import statistics

import pytest

from compare.core.errors import InputError
from compare.core.timing import time_call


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


def test_duration_records_the_callee_s_own_time_not_the_call_s():
    """A renderer that prepares geometry (1 s, first call only) then renders (its own wall_s):
    the samples are the renders alone, the clock time around the call is not used."""
    from types import SimpleNamespace
    renders = iter([0.5, 0.1, 0.2, 0.3])
    clock = _ScriptedClock([1.5, 0.1, 0.2, 0.3])          # call times: preparation + render
    t = time_call(lambda: SimpleNamespace(wall_s=next(renders)), warmup=1, repeats=3, clock=clock,
                  duration=lambda r: r.wall_s)
    assert t.samples == (0.1, 0.2, 0.3) and t.first_call_s == 0.5 and t.result.wall_s == 0.3


def test_experiment_variants_are_timed_by_their_render_time_with_preparation_apart(tmp_path, monkeypatch):
    """The runner's variant task records each call's own ``RenderResult.wall_s`` (the render alone)
    and the first call's geometry preparation as ``prepare_s`` beside it."""
    from dataclasses import replace
    from pathlib import Path

    import compare.experiment.tasks
    from compare.experiment.plan import Variant
    from compare.experiment.tasks import variant_task
    from compare.scene.load import load_scene
    from compare.scene.model import ImageSpec

    real = compare.heuristic.render_heuristic
    scripted = iter([0.5, 0.125, 0.25, 0.375])

    def render(scene, **kw):          # the real render, with a known render time
        return replace(real(scene, **kw), wall_s=next(scripted))

    monkeypatch.setattr(compare.experiment.tasks, "render_heuristic", render)
    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "ply_mesh.toml")
    scene = replace(scene, image=ImageSpec(32, 24))
    ref = real(scene, backend="numpy", dtype="float64")
    v = Variant(id="gouraud", renderer="heuristic", settings={"shading": "gouraud", "backend": "numpy"})
    out = variant_task({"scene": scene, "variant": v, "reference": ref, "warmup": 1, "repeats": 3,
                        "dir": str(tmp_path), "rel": "s", "cache_dir": None, "code": "x"})
    rec = out.record
    assert out.outcome == "ok"
    assert rec.samples_s == [0.125, 0.25, 0.375] and rec.wall_s == 0.25 and rec.first_call_s == 0.5
    assert rec.prepare_s is not None and rec.prepare_s > 0 and rec.prepare_s_last_call is not None
