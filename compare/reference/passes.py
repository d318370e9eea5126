"""Progressive rendering in passes, the noise floor and the stopping rule.

Each pass renders **two independent halves** A and B (different seeds of the randomised
low-discrepancy sampler) at ``n`` samples per pixel each; the estimate is (A + B)/2 at 2n spp.
The **noise floor** is ΔE00 between A and B over the covered pixels (pixels whose centre ray
hits an object), its mean and 95th percentile. The full estimate's own error
against the converged image is about half of that (each half has twice its variance).

Stopping rule: start at 16 spp per half and stop when the p95 noise floor is <= the target, or
no pass fits what is left of the time budget, or a cap on spp is reached. With ``ldsampler``
(direct lighting) each pass renders its halves afresh at 4x the previous count or more, as the
measured convergence rate says the target needs (:func:`next_fresh_count`; the sampler only
takes powers of 4, and a randomised QMC estimate converges faster than 1/√n: ΔE p95 0.13 ->
0.009 from 64 to 256 spp, measured on a flat plate, docs/reference.md §4, so one 4n pass beats
four n passes). With ``multijitter`` (path tracing, 1/√n) passes accumulate and the next size is
predicted from the measured p95 (:func:`next_accumulated_count`). When the wanted pass does not
fit the time left, the largest pass that does is rendered (:func:`fill_pass_size`) and added
to the estimate, weighted by sample count, half A to half A and half B to half B.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from compare.core.errors import NumericalWarning
from compare.core.result import NoiseFloor
from compare.metrics.delta_e import delta_E_CIE2000_XYZ

#: ``ldsampler`` rounds every sample count up to a power of 4 (measured, Mitsuba 3.9.1); the
#: same counts (squares) suit ``multijitter``, used for path/volpath.
LD_BASE = 4
START_SPP_PER_HALF = 16
DEFAULT_NOISE_TARGET_P95 = 0.5
#: Total spp (both halves) when neither the caller nor the scene sets a budget.
DEFAULT_MAX_SPP = 8192
#: Accumulating passes above this many spp per half are rendered in calls of this size.
CHUNK_SPP = 64


def power_of_4_at_most(n: float) -> int:
    """Largest power of 4 <= n, at least 4."""
    return max(LD_BASE, LD_BASE ** math.floor(math.log(max(n, 1), LD_BASE) + 1e-9))


def nearest_power_of_4(n: float) -> int:
    """The power of 4 nearest to n in log scale (halfway rounds up), at least 4.

    So requests of 4, 16, 64 total spp give halves of 4, 16, 64 (8, 32, 128 in total): distinct
    and increasing, as a sweep needs.
    """
    return max(LD_BASE, LD_BASE ** math.floor(math.log(max(n, 1), LD_BASE) + 0.5 + 1e-9))


def noise_floor(a_xyz: np.ndarray, b_xyz: np.ndarray, mask: np.ndarray | None) -> tuple[NoiseFloor, int]:
    """ΔE00 between two independent halves over ``mask`` (all pixels if empty or None).

    Returns the :class:`NoiseFloor` (mean, p95, (H, W) float32 map) and the number of pixels
    excluded from the statistics because a half is non-finite there (counted, never repaired).
    """
    de = delta_E_CIE2000_XYZ(a_xyz, b_xyz)       # display-referred, as the comparisons it sits beside
    finite = np.isfinite(de)
    m = np.ones(de.shape, bool) if mask is None or not mask.any() else mask.astype(bool)
    sel = m & finite
    bad = int((m & ~finite).sum())
    if not sel.any():
        return NoiseFloor(float("nan"), float("nan"), de.astype(np.float32)), bad
    vals = de[sel]
    return NoiseFloor(float(vals.mean()), float(np.percentile(vals, 95)), de.astype(np.float32)), bad


@dataclass
class PassLog:
    """One pass: spp per half rendered in it, spp per half in the estimate after it (equal
    unless passes accumulate), seconds (both halves, synchronised), noise floor after it."""

    index: int
    spp_per_half: int
    seconds: float
    mean: float
    p95: float
    total_spp_per_half: int = 0
    call_spp: int = 0                   # spp of each render call of the pass (its kernel)
    new_kernel: bool = False            # the pass compiled a kernel (a call size not seen before)


@dataclass
class PassesResult:
    half_a: np.ndarray                  # (H, W, C) float32 film of half A
    half_b: np.ndarray
    spp_per_half: int                   # samples per pixel in each half of the estimate
    noise: NoiseFloor
    passes: list[PassLog] = field(default_factory=list)
    stop_reason: str = ""
    excluded_nonfinite: int = 0


def chunk_spp_for(pixels: int) -> int:
    """Samples per pixel of one render call in accumulating passes, for an image of ``pixels``.

    Each ``mi.render`` call re-traces the integrator (tens of ms for ``volpath``) and every
    distinct sample count compiles a new kernel (0.6–1.3 s), so calls have one fixed size of
    about 2^23 samples: the largest power of 4 <= 2^23 / pixels, within [64, 4096] (powers of 4
    are squares, which ``multijitter`` renders exactly; other counts it rounds).
    """
    c = power_of_4_at_most((1 << 23) / max(int(pixels), 1))
    return int(min(max(c, CHUNK_SPP), 4096))


def next_accumulated_count(total: int, p95: float, target: float, cap: int,
                           chunk: int = 0) -> int:
    """Samples per half for the next accumulating pass, or 0 if the cap leaves no room.

    Monte Carlo noise falls as n^-1/2 (ΔE is about proportional to the colour error), so the
    total needed is total·(p95/target)², with 20 % margin, at least 2x and at most 16x the
    current total (one noisy p95 must not trigger a huge pass). The new pass's count is a
    power of 4 (a square, which ``multijitter`` renders exactly), or a multiple of ``chunk``
    (default :data:`CHUNK_SPP`, itself a power of 4) when it is at least that.
    """
    chunk = chunk or CHUNK_SPP
    need = total * (p95 / target) ** 2 * 1.2 if target else 4 * total
    need = min(max(need, 2 * total), 16 * total, cap)
    extra = need - total
    if extra < 1:
        return 0
    if extra >= chunk:                     # rendered in calls of `chunk`: one kernel, no recompile
        c = math.ceil(extra / chunk)
        if total + c * chunk > cap:
            c = int((cap - total) // chunk)
        if c >= 1:
            return c * chunk
    # a power of 4: a square (multijitter renders it exactly) that divides Dr.Jit's block of
    # lanes, so no pixel's samples straddle two threads and the image is the same bit for bit
    # from run to run (a count like 225 makes the film's atomic sums order-dependent)
    n = LD_BASE ** math.ceil(math.log(extra, LD_BASE) - 1e-9) if extra > 1 else LD_BASE
    while n > LD_BASE and total + n > cap:
        n //= LD_BASE
    return n if total + n <= cap else 0


def next_fresh_count(logs: list[PassLog], target: float | None, pixels: int, cap: int | None) -> int:
    """Samples per half of the next fresh ``ldsampler`` pass: 4x the last, or the power of 4
    the measured convergence says the target needs (at most 64x the last).

    The rate is measured, not assumed: randomised QMC error falls as n^-α with α from about
    0.75 (shadow and occlusion noise) to well above 1 (line spectra: p95 1.46 -> 0.17 from
    256 to 1024 spp per half, measured on the Wright–Guild scene), so α is fitted to the last
    two fresh passes' p95 and n_needed = n·(p95/target)^(1/α).
    """
    last = logs[-1].spp_per_half
    want = 4 * last
    fresh = [p for p in logs if p.total_spp_per_half == p.spp_per_half]
    if target and len(fresh) >= 2:
        p, q = fresh[-2], fresh[-1]
        if q.spp_per_half > p.spp_per_half and 0 < q.p95 < p.p95 and q.p95 > target:
            alpha = math.log(p.p95 / q.p95) / math.log(q.spp_per_half / p.spp_per_half)
            need = q.spp_per_half * (q.p95 / target) ** (1.0 / alpha)
            while want < need and want < 64 * last:
                want *= LD_BASE
    while want > 4 * last and (want * pixels > MAX_CALL_SAMPLES or (cap is not None and want > cap)):
        want //= LD_BASE
    return want


def pass_calls(n: int, seed: int, chunk: int) -> list[tuple[int, int]]:
    """The ``(spp, seed)`` render calls of one half of a pass of ``n`` spp.

    One call of ``n`` unless ``n`` is a multiple of ``chunk`` larger than it: then ``n / chunk``
    calls of ``chunk`` with seeds ``seed·4096 + j`` (one compiled kernel for all of them; pass
    seeds are < 2^19 for base seeds < 250, so the call seeds stay below 2^31).
    """
    if n <= chunk or n % chunk:
        return [(int(n), int(seed))]
    return [(int(chunk), int(seed) * 4096 + j) for j in range(n // chunk)]


def mean_of_calls(images: list[np.ndarray]) -> np.ndarray:
    """Average of equal-size render calls, summed in call order in float64 (so a distributed
    run that gathers the calls in order gets the serial result bit for bit)."""
    if len(images) == 1:
        return images[0]
    acc = None
    for img in images:
        img = np.asarray(img, dtype=np.float64)
        acc = img if acc is None else acc + img
    return (acc / len(images)).astype(np.float32)


#: Samples (pixels x spp) of one render call above which a pass is split: ``ldsampler`` passes
#: of 4096 spp at 160x120 px (2^26.2 samples) are measured to run in one call; 2^28 leaves
#: headroom below Dr.Jit's 32-bit launch sizes.
MAX_CALL_SAMPLES = 1 << 28
#: Compile time assumed for a sample count not rendered yet, before any has been measured (s).
DEFAULT_COMPILE_S = 1.0


@dataclass(frozen=True)
class PassCostModel:
    """Seconds of a pass of ``n`` spp per half: ``rate·n`` plus ``compile_s`` when the pass
    needs a kernel not compiled yet, plus ``overhead_s`` (the noise statistic between passes).

    Fitted to the passes rendered so far by :func:`fit_pass_cost`.
    """

    rate: float
    compile_s: float
    overhead_s: float

    def predict(self, n: int, new_kernel: bool) -> float:
        return self.rate * n + (self.compile_s if new_kernel else 0.0) + self.overhead_s


def fit_pass_cost(logs: list[PassLog], overhead_s: float = 0.0) -> PassCostModel:
    """Fit :class:`PassCostModel` to the passes so far (at least one).

    A pass that reused compiled kernels gives the rate directly (its seconds / its spp). With
    only compiling passes, two of different sizes give the rate as the slope and the compile
    time as the intercept; a single one gives rate = seconds / spp (compile included: an
    over-estimate, so the next pass is never predicted shorter than it will be).
    """
    warm = [p for p in logs if not p.new_kernel and p.spp_per_half > 0]
    cold = [p for p in logs if p.new_kernel and p.spp_per_half > 0]
    if warm:
        rate = warm[-1].seconds / warm[-1].spp_per_half
        compile_s = max(0.0, cold[-1].seconds - rate * cold[-1].spp_per_half) if cold else DEFAULT_COMPILE_S
        return PassCostModel(rate, compile_s, overhead_s)
    if len(cold) >= 2 and cold[-1].spp_per_half != cold[-2].spp_per_half:
        p, q = cold[-2], cold[-1]
        slope = (q.seconds - p.seconds) / (q.spp_per_half - p.spp_per_half)
        if slope > 0:
            return PassCostModel(slope, max(0.0, q.seconds - slope * q.spp_per_half), overhead_s)
    last = logs[-1]
    return PassCostModel(last.seconds / max(last.spp_per_half, 1), DEFAULT_COMPILE_S, overhead_s)


def fill_pass_size(remaining_s: float, model: PassCostModel, *, accumulate: bool, chunk: int,
                   compiled: set[int], largest: int, room: int | None) -> int:
    """Spp per half of the largest pass that fits ``remaining_s``, or 0 if none does.

    Candidates: for accumulating passes, whole multiples of ``chunk`` (rendered as calls of
    ``chunk``), then the call sizes already compiled; for ``ldsampler``, the powers of 4 up to
    ``largest`` (the last fresh pass; the next one did not fit), a size not compiled yet with its
    compile time.
    ``room`` is what a user's spp cap leaves (None: no cap).
    """
    cands: list[tuple[int, bool]] = []
    if accumulate:
        per_chunk = model.rate * chunk
        c = int((remaining_s - model.overhead_s) // per_chunk) if per_chunk > 0 else 0
        for k in range(max(c, 0), 0, -1):
            cands.append((k * chunk, chunk not in compiled))
            if len(cands) > 4:
                break
        cands += [(s, False) for s in sorted(compiled, reverse=True) if s <= largest]
    else:
        # every power of 4 up to the last fresh pass (one that skipped ahead left some sizes
        # uncompiled: they pay their compile), the larger the better for randomised QMC
        k = LD_BASE ** math.floor(math.log(max(largest, LD_BASE), LD_BASE) + 1e-9)
        while k >= START_SPP_PER_HALF:
            cands.append((k, k not in compiled))
            k //= LD_BASE
    for n, new in cands:
        if room is not None and n > room:
            continue
        if model.predict(n, new) <= remaining_s:
            return n
    return 0


def _serial_calls(render: Callable[[int, int], np.ndarray]):
    return lambda calls: [render(n, s) for n, s in calls]


def run_passes(render: Callable[[int, int], np.ndarray], *, mask: np.ndarray | None,
               to_xyz: Callable[[np.ndarray], np.ndarray], seed: int,
               noise_target_p95: float | None, max_spp: int | None, max_time_s: float | None,
               fixed_spp: int | None = None, progress: bool = False,
               accumulate: bool = False, chunk_spp: int = CHUNK_SPP,
               render_calls: Callable[[list[tuple[int, int]]], list[np.ndarray]] | None = None,
               clock: Callable[[], float] = time.perf_counter) -> PassesResult:
    """Render passes until the noise target or a budget is reached, using the time budget.

    Parameters
    ----------
    render
        ``render(spp_per_half, seed) -> (H, W, C) float32`` film (synchronised).
    mask
        (H, W) bool covered pixels for the noise statistic.
    to_xyz
        Film -> (H, W, 3) XYZ (compositing applied), for the ΔE.
    seed
        Base seed; pass k uses seeds 2·(seed·1000 + k) and that + 1 for its halves.
    noise_target_p95
        Stop when the p95 noise floor is <= this (ΔE00). None: no target (budget only).
    max_spp
        Cap on total spp (both halves), or None for none (then ``max_time_s`` ends the render;
        with neither, :data:`DEFAULT_MAX_SPP` applies).
    max_time_s
        Budget of wall time. A pass predicted (:func:`fit_pass_cost`) to end after it is not
        started; the largest pass that still fits is rendered instead (:func:`fill_pass_size`),
        so the render stops only when no pass fits what is left.
    fixed_spp
        Render exactly one pass with this total spp (rounded to 2 x a power of 4).
    accumulate
        False (``ldsampler``): each pass renders both halves afresh at 4x the previous count
        (16, 64, 256 ...): randomised QMC converges faster than n^-1/2, so one big pass beats
        the average of small ones. When the next 4x pass does not fit the time (or one call's
        size), passes of the sizes already rendered are **added** to the estimate, weighted by
        sample count. True (``multijitter``, path tracing, n^-1/2): each pass adds new samples
        to the halves (weighted by count), its size predicted from the measured p95 by
        :func:`next_accumulated_count`, so little work is thrown away.
    chunk_spp
        Accumulating passes are rendered in calls of this many spp (:func:`chunk_spp_for`).
    render_calls
        ``render_calls([(spp, seed), ...]) -> [film, ...]`` in the same order: renders a
        pass's independent calls at once (e.g. on a Dask cluster). Default: ``render`` in turn.
        The halves are accumulated in call order, so the image does not depend on where the
        calls ran.
    clock
        Seconds now (a test can drive the time budget with a simulated clock).
    """
    from tqdm import tqdm
    t0 = clock()
    calls_fn = render_calls or _serial_calls(render)
    if max_spp is None and max_time_s is None:
        max_spp = DEFAULT_MAX_SPP
    cap = None if max_spp is None else max(max_spp, 2 * LD_BASE) // 2         # per half
    if fixed_spp is not None:
        first = nearest_power_of_4(fixed_spp / 2)
    else:
        first = START_SPP_PER_HALF if cap is None else min(START_SPP_PER_HALF, power_of_4_at_most(cap))
    logs: list[PassLog] = []
    bar = tqdm(desc="reference", unit="pass", file=sys.stderr, disable=not progress, leave=False)
    a = b = None
    noise = None
    bad = 0
    total = 0
    n = first
    filling = False                   # ldsampler: adding passes of rendered sizes to the estimate
    compiled: set[int] = set()        # call sizes whose kernel this render has compiled
    pixels = 0
    overhead = 0.0
    reason = "spp budget reached"
    try:
        k = 0
        while True:
            if k > 0:
                if noise_target_p95 is not None and noise.p95 <= noise_target_p95:
                    reason = f"noise target p95 <= {noise_target_p95:g} reached"
                    break
                room = None if cap is None else cap - total       # spp per half a cap leaves
                if accumulate:
                    want = next_accumulated_count(total, noise.p95, noise_target_p95 or 0.0,
                                                  cap if cap is not None else 1 << 40, chunk_spp)
                elif (not filling and 4 * total * pixels <= MAX_CALL_SAMPLES
                      and (cap is None or 4 * total <= cap)):
                    # a fresh pass replaces the estimate: 4x, or more where the noise measured
                    # so far falls too slowly to reach the target at 4x
                    want = next_fresh_count(logs, noise_target_p95, pixels, cap)
                    if max_time_s is not None:
                        model = fit_pass_cost(logs, overhead)
                        remaining = max_time_s - (clock() - t0)
                        while want > 4 * total and model.predict(want, want not in compiled) > remaining:
                            want //= LD_BASE
                else:
                    filling = True
                    want = max((s for s in compiled if room is None or s <= room), default=0)
                if want <= 0:
                    reason = "spp budget reached"
                    break
                if max_time_s is not None:
                    model = fit_pass_cost(logs, overhead)
                    remaining = max_time_s - (clock() - t0)
                    new = _call_size(want, accumulate and not filling, chunk_spp) not in compiled
                    if model.predict(want, new) > remaining:
                        fill = fill_pass_size(remaining, model, accumulate=accumulate, chunk=chunk_spp,
                                              compiled=compiled, largest=max(compiled), room=room)
                        if fill <= 0:
                            reason = (f"time budget {max_time_s:g} s: no pass fits the remaining "
                                      f"{max(remaining, 0):.3g} s")
                            break
                        if not accumulate:
                            filling = True
                        want = fill
                n = want
            ts = clock()
            base = 2 * (int(seed) * 1000 + k)
            chunk = chunk_spp if accumulate else n        # fresh/filling ldsampler passes: one call
            ca, cb = pass_calls(n, base, chunk), pass_calls(n, base + 1, chunk)
            films = calls_fn(ca + cb)
            na, nb = mean_of_calls(films[:len(ca)]), mean_of_calls(films[len(ca):])
            dt = clock() - ts
            size = ca[0][0]
            new_kernel = size not in compiled
            compiled.add(size)
            pixels = int(np.prod(np.shape(na)[:2]))
            if (accumulate or filling) and a is not None:
                w = total / (total + n)
                a, b = w * a + (1 - w) * na, w * b + (1 - w) * nb
                total += n
            else:
                a, b, total = na, nb, n
            tn = clock()
            noise, bad = noise_floor(to_xyz(a), to_xyz(b), mask)
            overhead = clock() - tn
            logs.append(PassLog(k, n, dt, noise.mean, noise.p95, total, size, new_kernel))
            if fixed_spp is not None:
                reason = "fixed spp"
                break
            elapsed = clock() - t0
            bar.set_postfix_str(f"pass {k + 1}, {2 * total} spp, p95 {noise.p95:.3g}, "
                                f"{elapsed:.1f} s elapsed")
            bar.update(1)
            k += 1
    finally:
        bar.close()
    if bad:
        warnings.warn(f"reference: {bad} covered pixels are non-finite in a half (excluded from "
                      "the noise statistics, kept in the image)", NumericalWarning, stacklevel=2)
    return PassesResult(np.asarray(a, np.float32), np.asarray(b, np.float32), total, noise, logs,
                        reason, bad)


def _call_size(n: int, chunked: bool, chunk: int) -> int:
    """The sample count of the render calls of a pass of ``n`` (its kernel)."""
    return pass_calls(n, 0, chunk if chunked else n)[0][0]
