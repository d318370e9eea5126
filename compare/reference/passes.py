"""Progressive rendering in passes, the noise floor and the stopping rule.

Each pass renders **two independent halves** A and B (different seeds of the randomised
low-discrepancy sampler) at ``n`` samples per pixel each; the estimate is (A + B)/2 at 2n spp.
The **noise floor** is ΔE00 between A and B over the covered pixels (pixels whose centre ray
hits an object), its mean and 95th percentile (DESIGN.md §5). The full estimate's own error
against the converged image is about half of that (each half has twice its variance).

Stopping rule: start at 16 spp per half and stop when the p95 noise floor is <= the target, or
the next pass would exceed the spp budget or the time budget (predicted from the last pass).
With ``ldsampler`` (direct lighting) each pass renders its halves afresh at 4x the previous count
(the sampler only takes powers of 4, and a randomised QMC estimate converges faster than 1/√n:
ΔE p95 0.13 -> 0.009 from 64 to 256 spp, research/mitsuba.md §5, so one 4n pass beats four n
passes). With ``multijitter`` (path tracing, 1/√n) passes accumulate and the next size is
predicted from the measured p95 (:func:`next_accumulated_count`).
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from compare.errors import NumericalWarning
from compare.metrics.delta_e import delta_E_CIE2000_XYZ
from compare.result import NoiseFloor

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
    return max(LD_BASE, LD_BASE ** int(math.floor(math.log(max(n, 1), LD_BASE) + 1e-9)))


def nearest_power_of_4(n: float) -> int:
    """The power of 4 nearest to n in log scale (halfway rounds up), at least 4.

    So requests of 4, 16, 64 total spp give halves of 4, 16, 64 (8, 32, 128 in total): distinct
    and increasing, as a sweep needs.
    """
    return max(LD_BASE, LD_BASE ** int(math.floor(math.log(max(n, 1), LD_BASE) + 0.5 + 1e-9)))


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
    perfect square, which ``multijitter`` renders exactly, or a multiple of ``chunk``
    (default :data:`CHUNK_SPP`) when it is at least that.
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
    m = math.ceil(math.sqrt(extra))
    if total + m * m > cap:
        m = math.isqrt(int(cap - total))
    return m * m if m >= 1 else 0


def render_chunked(render: Callable[[int, int], np.ndarray], n: int, seed: int,
                   chunk: int = CHUNK_SPP) -> np.ndarray:
    """``render(n, seed)``, as ``n / chunk`` equal calls when n is a multiple of ``chunk``.

    Mitsuba compiles a new kernel for every distinct sample count (measured 0.6–1.3 s each for
    ``multijitter`` here); calls of one fixed size reuse one kernel. Seeds ``seed·4096 + j``
    keep every call independent (pass seeds are < 2^19 for base seeds < 250).
    """
    if n <= chunk or n % chunk:
        return render(n, seed)
    k = n // chunk
    acc = None
    for j in range(k):
        img = render(chunk, int(seed) * 4096 + j).astype(np.float64)
        acc = img if acc is None else acc + img
    return (acc / k).astype(np.float32)


def run_passes(render: Callable[[int, int], np.ndarray], *, mask: np.ndarray | None,
               to_xyz: Callable[[np.ndarray], np.ndarray], seed: int,
               noise_target_p95: float | None, max_spp: int, max_time_s: float | None,
               fixed_spp: int | None = None, progress: bool = True,
               accumulate: bool = False, chunk_spp: int = CHUNK_SPP) -> PassesResult:
    """Render passes until the noise target or a budget is reached.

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
        Budget of total spp (both halves).
    max_time_s
        Budget of wall time; a pass predicted to end after it is not started.
    fixed_spp
        Render exactly one pass with this total spp (rounded to 2 x a power of 4).
    accumulate
        False (``ldsampler``): each pass renders both halves afresh at 4x the previous count
        (16, 64, 256 ...): randomised QMC converges faster than n^-1/2, so one big pass beats
        the average of small ones. True (``multijitter``, path tracing, n^-1/2): each pass adds
        new samples to the halves (weighted by count), its size predicted from the measured p95
        by :func:`next_accumulated_count`, so little work is thrown away.
    chunk_spp
        Accumulating passes are rendered in calls of this many spp (:func:`chunk_spp_for`).
    """
    from tqdm import tqdm
    t0 = time.perf_counter()
    cap = max(max_spp, 2 * LD_BASE) // 2                       # per half
    if fixed_spp is not None:
        first = nearest_power_of_4(fixed_spp / 2)
    else:
        first = min(START_SPP_PER_HALF, power_of_4_at_most(cap))
    logs: list[PassLog] = []
    bar = tqdm(desc="reference", unit="pass", file=sys.stderr, disable=not progress, leave=False)
    a = b = None
    noise = None
    bad = 0
    total = 0
    n = first
    reason = "spp budget reached"
    try:
        k = 0
        while n > 0:
            if logs and max_time_s is not None:
                predicted = logs[-1].seconds * (n / logs[-1].spp_per_half)
                if time.perf_counter() - t0 + predicted > max_time_s:
                    reason = f"time budget {max_time_s:g} s: the next pass would take ~{predicted:.3g} s"
                    break
            ts = time.perf_counter()
            base = 2 * (int(seed) * 1000 + k)
            if accumulate:
                na = render_chunked(render, n, base, chunk_spp)
                nb = render_chunked(render, n, base + 1, chunk_spp)
            else:
                na, nb = render(n, base), render(n, base + 1)
            dt = time.perf_counter() - ts
            if accumulate and a is not None:
                w = total / (total + n)
                a, b = w * a + (1 - w) * na, w * b + (1 - w) * nb
                total += n
            else:
                a, b, total = na, nb, n
            noise, bad = noise_floor(to_xyz(a), to_xyz(b), mask)
            logs.append(PassLog(k, n, dt, noise.mean, noise.p95, total))
            if fixed_spp is not None:
                reason = "fixed spp"
                break
            if noise_target_p95 is not None and noise.p95 <= noise_target_p95:
                reason = f"noise target p95 <= {noise_target_p95:g} reached"
                break
            if accumulate:
                n = next_accumulated_count(total, noise.p95, noise_target_p95 or 0.0, cap, chunk_spp)
            else:
                n = total * LD_BASE if total * LD_BASE <= cap else 0
            elapsed = time.perf_counter() - t0
            eta = dt * n / logs[-1].spp_per_half
            bar.set_postfix_str(f"pass {k + 1}, {2 * total} spp, p95 {noise.p95:.3g}, "
                                f"{elapsed:.1f} s elapsed, next pass ~{eta:.1f} s")
            bar.update(1)
            k += 1
    finally:
        bar.close()
    if bad:
        warnings.warn(f"reference: {bad} covered pixels are non-finite in a half (excluded from "
                      "the noise statistics, kept in the image)", NumericalWarning, stacklevel=2)
    return PassesResult(a.astype(np.float32), b.astype(np.float32), total, noise, logs, reason, bad)
