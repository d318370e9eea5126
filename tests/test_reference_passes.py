"""The stopping rule's use of the time budget, on simulated renders with a simulated clock.

A simulated renderer advances a simulated clock by ``compile_s`` the first time it sees a sample
count (Mitsuba compiles one kernel per count) plus ``rate`` seconds per spp: the budget logic is
then tested deterministically, whatever the machine's load.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.reference.passes import (
    DEFAULT_MAX_SPP,
    PassCostModel,
    PassLog,
    fit_pass_cost,
    run_passes,
)


class SimulatedRenderer:
    """Film = base·(1 + noise), relative noise ``sigma·n^-exponent`` (0.5: Monte Carlo; 0.75:
    a randomised QMC rate); time: ``compile_s`` per new count + ``rate`` s per spp."""

    def __init__(self, sigma: float, exponent: float, rate: float, compile_s: float, shape=(16, 16)):
        self.now = 0.0
        self.sigma, self.exponent, self.rate, self.compile_s = sigma, exponent, rate, compile_s
        self.base = np.full((*shape, 3), 0.4)
        self.seen: set[int] = set()
        self.calls: list[tuple[int, int]] = []

    def clock(self) -> float:
        return self.now

    def __call__(self, n: int, seed: int) -> np.ndarray:
        self.calls.append((n, seed))
        if n not in self.seen:
            self.seen.add(n)
            self.now += self.compile_s
        self.now += self.rate * n
        g = np.random.default_rng(seed)
        return (self.base * (1 + g.normal(0, self.sigma * n ** -self.exponent, self.base.shape))).astype(np.float32)


def _run(r: SimulatedRenderer, **kw):
    args = {"mask": None, "to_xyz": lambda f: f, "seed": 1, "noise_target_p95": 0.5, "max_spp": None,
                "max_time_s": 20.0, "progress": False, "clock": r.clock}
    args.update(kw)
    return run_passes(r, **args)


@pytest.mark.parametrize("accumulate", [False, True])
def test_time_budget_is_used_when_the_target_is_out_of_reach(accumulate):
    # Target unreachable in 20 s: the render must not stop with more than a quarter of the budget
    # unused, and must not overrun it (each pass is predicted from the fitted cost model, which
    # is exact for this renderer once two sizes are known).
    r = SimulatedRenderer(sigma=50.0, exponent=0.5 if accumulate else 0.75, rate=2e-3, compile_s=1.0)
    res = _run(r, accumulate=accumulate, chunk_spp=64)
    assert res.stop_reason.startswith("time budget")
    assert r.now >= 0.75 * 20.0, (r.now, [(p.spp_per_half, p.seconds) for p in res.passes])
    assert r.now <= 20.0 + 1e-9


def test_ldsampler_grows_fresh_passes_then_fills():
    # rate 4e-3 s/spp, compile 1 s, slow QMC rate (error ∝ n^-0.75): after 16 and 64 the fitted
    # rate says 4x is not enough, so the next fresh pass skips ahead to the largest power of 4
    # that fits (1024); then passes no larger than it are added until no pass fits.
    r = SimulatedRenderer(sigma=50.0, exponent=0.75, rate=4e-3, compile_s=1.0)
    res = _run(r)
    sizes = [p.spp_per_half for p in res.passes]
    fresh = [p.spp_per_half for p in res.passes if p.total_spp_per_half == p.spp_per_half]
    assert fresh == [16, 64, 1024]
    fills = sizes[len(fresh):]
    assert fills and max(fills) <= 1024 and res.spp_per_half == 1024 + sum(fills)
    assert r.now >= 0.75 * 20.0


def test_fast_qmc_convergence_skips_ahead_to_the_needed_pass():
    # error ∝ n^-1.5 (as line spectra measured): 16 -> 64 divides p95 by 8; the target 0.05 then
    # needs ~1100 spp, so the third pass is 4096 (the next power of 4), reached in one pass.
    r = SimulatedRenderer(sigma=3.0, exponent=1.5, rate=1e-3, compile_s=0.5)
    res = _run(r, noise_target_p95=0.05)
    assert [p.spp_per_half for p in res.passes] == [16, 64, 4096]
    assert res.stop_reason.startswith("noise target")


def test_filled_passes_are_weighted_by_sample_count():
    # Monte Carlo noise (exponent 0.5) with fresh passes then fills: weighting by count makes the
    # halves' noise that of the total count, sigma/sqrt(total); 256 values per half, so the
    # sample std is within ±15 % at ~4 standard errors.
    r = SimulatedRenderer(sigma=0.2, exponent=0.5, rate=4e-3, compile_s=1.0)
    res = _run(r, noise_target_p95=1e-6)
    assert res.spp_per_half > max(p.spp_per_half for p in res.passes)     # it did fill
    rel = np.concatenate([(res.half_a / r.base - 1).ravel(), (res.half_b / r.base - 1).ravel()])
    assert rel.std() == pytest.approx(0.2 / np.sqrt(res.spp_per_half), rel=0.15)


def test_default_cap_does_not_end_a_render_with_time_but_a_user_cap_does():
    r = SimulatedRenderer(sigma=500.0, exponent=0.5, rate=1e-5, compile_s=0.1)
    res = _run(r, accumulate=True, chunk_spp=64)
    assert 2 * res.spp_per_half > DEFAULT_MAX_SPP and res.stop_reason.startswith("time budget")
    r = SimulatedRenderer(sigma=500.0, exponent=0.5, rate=1e-5, compile_s=0.1)
    res = _run(r, accumulate=True, chunk_spp=64, max_spp=2000)
    assert 2 * res.spp_per_half <= 2000 and res.stop_reason == "spp budget reached"
    # Without any budget the default cap bounds the render.
    r = SimulatedRenderer(sigma=500.0, exponent=0.5, rate=1e-5, compile_s=0.1)
    res = _run(r, accumulate=True, chunk_spp=64, max_time_s=None)
    assert 2 * res.spp_per_half <= DEFAULT_MAX_SPP and res.stop_reason == "spp budget reached"


def test_target_still_stops_first():
    r = SimulatedRenderer(sigma=0.5, exponent=0.75, rate=1e-4, compile_s=0.5)
    res = _run(r)
    assert res.stop_reason.startswith("noise target") and res.noise.p95 <= 0.5


def test_cost_model_separates_compile_from_rate():
    # Two compiling passes of different sizes: slope = rate, intercept = compile time.
    logs = [PassLog(0, 16, 1.0 + 16e-3, 0, 0, 16, 16, True), PassLog(1, 64, 1.0 + 64e-3, 0, 0, 64, 64, True)]
    m = fit_pass_cost(logs)
    assert m.rate == pytest.approx(1e-3) and m.compile_s == pytest.approx(1.0)
    # A warm pass gives the rate directly.
    logs.append(PassLog(2, 64, 64e-3, 0, 0, 128, 64, False))
    m = fit_pass_cost(logs, overhead_s=0.01)
    assert m == PassCostModel(pytest.approx(1e-3), pytest.approx(1.0), 0.01)


def test_cost_model_of_two_different_kernels_is_the_cheaper_pass():
    # A pilot (16 spp, 2 s with its compile) and an adaptive pass that compiled the slot kernel
    # (9 spp, 4.9 s): no slope between two kernels; each time/spp over-estimates the rate, the
    # pilot's least. Taking the adaptive pass's 0.54 s/spp once ended a render with 8 s unused.
    logs = [PassLog(0, 16, 2.0, 0, 0, 16, 16, True, "fresh"), PassLog(1, 9, 4.9, 0, 0, 25, 16, True, "adaptive", True)]
    assert fit_pass_cost(logs).rate == pytest.approx(2.0 / 16)


def test_lower_ladder_steps_pass_on_their_unused_budget(monkeypatch):
    # A stand-in render_plan that takes 1 s per step: each lower step gets the base budget plus
    # what the steps before it left, up to CARRY_SHARE of its own; the headline keeps its own.
    from pathlib import Path

    from compare.reference import render as reference_render
    from compare.reference.render import reference_ladder, rendered_step
    from compare.reference.steps import step_skip_reasons
    from compare.scene.load import load_scene
    sc = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "cornell_box.toml")
    seen = {}

    class Result:
        wall_s, integrator = 1.0, "path"

    def fake(scene, name, **kw):
        seen[name] = kw["max_time_s"]
        return Result()
    monkeypatch.setattr(reference_render, "render_plan", fake)
    reference_ladder(sc, max_time_s=15.0, step_max_time_s=10.0)
    skip = step_skip_reasons(sc)
    lower = [n for n in seen if n != rendered_step(sc, "global")]
    assert seen[rendered_step(sc, "global")] == 15.0 and not skip["model"]
    from compare.reference.render import CARRY_SHARE
    carry, want = 0.0, []
    for _ in lower:
        budget = 10.0 + min(carry, CARRY_SHARE * 10.0)
        want.append(budget)
        carry = budget - 1.0
    assert [seen[n] for n in lower] == want
    assert max(want) == 10.0 * (1 + CARRY_SHARE) and len(lower) >= 3


class SlowingRenderer(SimulatedRenderer):
    """A :class:`SimulatedRenderer` whose rate grows ``factor`` times (3 by default) at
    ``slow_at`` s (another job starts on the machine mid-pass): a pass predicted from the rate
    before it no longer fits."""

    def __init__(self, *args, slow_at: float, factor: float = 3.0, **kw):
        super().__init__(*args, **kw)
        self.slow_at, self.factor = slow_at, factor

    def __call__(self, n, seed):
        if self.now >= self.slow_at:
            self.rate = self.factor * self.base_rate
        return super().__call__(n, seed)


@pytest.mark.parametrize("slow_at", [6.0, 12.0, 17.0])
def test_a_pass_that_no_longer_fits_is_split_and_the_budget_holds(slow_at):
    # Each call pair is predicted from the one before it, so a pass whose rate tripled after it
    # started is cut before the pair that would overrun: the render ends within the budget plus
    # at most one call pair at the new rate (2 calls x 64 spp x 6e-3 s = 0.77 s, 4 % of 20 s),
    # well inside the 10 % the budget allows.
    r = SlowingRenderer(sigma=50.0, exponent=0.5, rate=2e-3, compile_s=0.5, slow_at=slow_at)
    r.base_rate = r.rate
    res = _run(r, accumulate=True, chunk_spp=64)
    assert r.now <= 20.0 * 1.04, (r.now, res.stop_reason)
    assert res.stop_reason.startswith("time budget 20 s")
    assert r.now >= 0.75 * 20.0
    assert res.spp_per_half == sum(p.spp_per_half for p in res.passes)


@pytest.mark.parametrize("rate,slow_at", [(2e-3, 4.0), (2e-3, 9.0), (3e-3, 9.0), (1e-3, 12.0)])
def test_a_pass_that_cannot_be_split_keeps_the_budget_when_the_machine_slows(rate, slow_at):
    # ldsampler passes render each half in one call, so none can be cut short. With the machine
    # a quarter slower than the fitted rate from ``slow_at`` on (a main job's fresh pass took
    # 28 % longer than the cost model predicted), a last fresh pass predicted to just fit ran 8.8 % over here
    # (rate 2e-3) before the margin; with it the render ends within 5 % of the budget (1.1 % at
    # most over these cases), and the margin leaves little of it unused
    r = SlowingRenderer(sigma=50.0, exponent=0.75, rate=rate, compile_s=1.0, slow_at=slow_at,
                        factor=1.25)
    r.base_rate = r.rate
    res = _run(r)
    assert r.now <= 20.0 * 1.05, (r.now, [(p.spp_per_half, p.seconds) for p in res.passes])
    assert r.now >= 0.9 * 20.0, (r.now, res.stop_reason)


def test_the_stop_reason_says_a_pass_was_split():
    # Rate triples at 12 s during the large third pass (16, then 256, then 16x more): the pass
    # is split and the reason says after how many of its call pairs.
    r = SlowingRenderer(sigma=50.0, exponent=0.5, rate=2e-3, compile_s=0.5, slow_at=12.0)
    r.base_rate = r.rate
    res = _run(r, accumulate=True, chunk_spp=64)
    assert "split after" in res.stop_reason, [(p.spp_per_half, p.seconds) for p in res.passes]


@pytest.mark.parametrize("exponent", [0.75, 1.5])
def test_fill_passes_never_raise_the_noise(exponent):
    # At a fast quasi-Monte Carlo rate a small pass has far more variance per sample than the
    # estimate it joins; weighted by count it would raise the noise (r^(1-2α) < 2 + r fails),
    # so it is not rendered. Each later pass's p95 must stay at or below the last fresh one's,
    # within the p95's own sampling spread on 256 pixels (±10 % at ~3 standard errors).
    r = SimulatedRenderer(sigma=3.0, exponent=exponent, rate=4e-3, compile_s=1.0)
    res = _run(r, noise_target_p95=1e-6)
    fresh = [i for i, p in enumerate(res.passes) if p.kind == "fresh"]
    last = res.passes[fresh[-1]].p95
    assert all(p.p95 <= 1.1 * last for p in res.passes[fresh[-1]:]), [(p.kind, p.spp_per_half, p.p95) for p in res.passes]
