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
from compare.reference.adaptive import (
    GROWTH,
    MIN_GAIN,
    MIN_GAIN_SLOTS,
    allocate_extra,
    expected_gain,
    slot_order,
)

#: ``ldsampler`` rounds every sample count up to a power of 4 (measured, Mitsuba 3.9.1); the
#: same counts (squares) suit ``multijitter``, used for path/volpath.
LD_BASE = 4
START_SPP_PER_HALF = 16
DEFAULT_NOISE_TARGET_P95 = 0.5
#: Total spp (both halves) when neither the caller nor the scene sets a budget.
DEFAULT_MAX_SPP = 8192
#: Accumulating passes above this many spp per half are rendered in calls of this size.
CHUNK_SPP = 64
#: Channels of the reference film (X, Y, Z, alpha: ``xyza``), as the pixel renderer sums them.
FILM_CHANNELS = 4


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
    """One pass: spp per half rendered in it (an adaptive pass: its pixel-samples / pixels, the
    full-frame equivalent), spp per half in the estimate after it (equal unless passes
    accumulate; with adaptive passes the mean over pixels), seconds (both halves,
    synchronised), noise floor after it."""

    index: int
    spp_per_half: float
    seconds: float
    mean: float
    p95: float
    total_spp_per_half: int = 0
    call_spp: int = 0                   # spp of each render call of the pass (its kernel)
    new_kernel: bool = False            # the pass compiled a kernel (a call size not seen before)
    kind: str = ""                      # "fresh", "add" or "adaptive" (only the noisy tiles)
    slots: bool = False                 # rendered by the pixel renderer (its one kernel; every adaptive pass)


@dataclass
class PassesResult:
    half_a: np.ndarray                  # (H, W, C) float32 film of half A
    half_b: np.ndarray
    spp_per_half: int                   # samples per pixel in each half (mean over pixels)
    noise: NoiseFloor
    passes: list[PassLog] = field(default_factory=list)
    stop_reason: str = ""
    excluded_nonfinite: int = 0
    spp_map: np.ndarray | None = None   # (H, W) int64 samples per pixel in each half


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
    alpha = qmc_rate(logs)
    if target and alpha is not None and logs[-1].p95 > target:
        q = logs[-1]
        need = q.spp_per_half * (q.p95 / target) ** (1.0 / alpha)
        while want < need and want < 64 * last:
            want *= LD_BASE
    while want > 4 * last and (want * pixels > MAX_CALL_SAMPLES or (cap is not None and want > cap)):
        want //= LD_BASE
    return want


def qmc_rate(logs: list[PassLog]) -> float | None:
    """α of p95 ∝ n^-α fitted to the last two fresh passes (None: fewer, or no decrease)."""
    fresh = [p for p in logs if p.total_spp_per_half == p.spp_per_half]
    if len(fresh) < 2:
        return None
    p, q = fresh[-2], fresh[-1]
    if not (q.spp_per_half > p.spp_per_half and 0 < q.p95 < p.p95):
        return None
    return math.log(p.p95 / q.p95) / math.log(q.spp_per_half / p.spp_per_half)


#: The rate assumed for a fill pass before two fresh passes have measured one (randomised QMC
#: on shadow and occlusion noise, the slowest measured here).
DEFAULT_QMC_RATE = 0.75


def fill_lowers_noise(m: float, total: float, alpha: float) -> bool:
    """Whether adding an independent pass of ``m`` spp to an estimate of ``total``, weighted by
    sample count, lowers its variance, when one pass of n has variance ∝ n^-2α.

    Variance after = (N²·v(N) + m²·v(m)) / (N + m)² < v(N) ⟺ r^(1−2α) < 2 + r with r = m/N.
    Always true at the Monte Carlo rate (α = 1/2); at α = 0.75 a pass of a sixteenth of the
    estimate raises it (4 > 2.06), so a fast-converging quasi-Monte Carlo estimate must not be
    filled with small passes (a 16-spp pass added to 256 took a line-spectrum scene's p95 from
    1.83 to 5.66).
    """
    if m <= 0 or total <= 0:
        return m > 0
    r = m / total
    return r ** (1.0 - 2.0 * alpha) < 2.0 + r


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
#: A pass that renders each half in one call (``ldsampler``'s fresh and fill passes) cannot be
#: cut short, so it must be predicted to fit this many times over. The cost model's line through
#: two cold passes (32 spp in 2.56 s, 128 in 3.71 s: each time part compilation) predicted 8.3 s
#: for a main job's 512-spp fresh pass, with 8.7 s of a 15 s budget left; it took 10.6 s, and
#: the render ended 13 % over. Passes of many calls are cut between calls instead
#: (:func:`run_pairs_within`).
UNSPLIT_PASS_MARGIN = 1.25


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
    same_kernel = len(cold) >= 2 and cold[-1].slots == cold[-2].slots
    if same_kernel and cold[-1].spp_per_half != cold[-2].spp_per_half:
        p, q = cold[-2], cold[-1]
        slope = (q.seconds - p.seconds) / (q.spp_per_half - p.spp_per_half)
        if slope > 0:
            return PassCostModel(slope, max(0.0, q.seconds - slope * q.spp_per_half), overhead_s)
    # every pass so far compiled a kernel (the pilot's, the adaptive slots' one): each one's
    # seconds/spp over-estimates the rate, the lowest the least (taking the last instead, a
    # 9-spp adaptive pass that compiled for 3 s once stopped phong_vs_blinn with 8 s left)
    best = min(cold or logs, key=lambda p: p.seconds / max(p.spp_per_half, 1))
    return PassCostModel(best.seconds / max(best.spp_per_half, 1), DEFAULT_COMPILE_S, overhead_s)


def fill_pass_size(remaining_s: float, model: PassCostModel, *, accumulate: bool, chunk: int,
                   compiled: set[int], largest: int, room: int | None,
                   total: int = 0, alpha: float | None = None) -> int:
    """Spp per half of the largest pass that fits ``remaining_s``, or 0 if none does.

    Candidates: for accumulating passes, whole multiples of ``chunk`` (rendered as calls of
    ``chunk``), then the call sizes already compiled; for ``ldsampler``, the powers of 4 up to
    ``largest`` (the last fresh pass; the next one did not fit), a size not compiled yet with its
    compile time.
    ``room`` is what a user's spp cap leaves (None: no cap). For ``ldsampler``, a size that
    would raise the noise of the estimate of ``total`` spp at the measured rate ``alpha``
    (:func:`fill_lowers_noise`; default :data:`DEFAULT_QMC_RATE`) is not a candidate.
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
        rate = DEFAULT_QMC_RATE if alpha is None else alpha
        while k >= START_SPP_PER_HALF:
            if fill_lowers_noise(k, total, rate):
                cands.append((k, k not in compiled))
            k //= LD_BASE
    for n, new in cands:
        if room is not None and n > room:
            continue
        if model.predict(n, new) <= remaining_s:
            return n
    return 0


#: Pixel-samples (pixels x spp) of one adaptive render call, per half: 2^21, about 0.7–1.5 s of
#: path tracing here, so a pass cut short by the budget wastes little of it, while the per-call
#: cost (tracing the integrator, tens of ms) stays small.
ADAPTIVE_CALL_SAMPLES = 1 << 21
#: Fewest pixel-samples per half of the partial call pair that may end a slot pass on the budget
#: (below, the per-call cost, tens of ms, is more than the samples' worth).
MIN_PARTIAL_CALL_SAMPLES = 1 << 16


@dataclass
class HalfSums:
    """Per-pixel sums of the samples of the two independent halves, and their count.

    Every pixel has its own sample count (equal in both halves, so each pixel's halves stay
    independent estimates of the same mean at the same count); the estimate of each half is
    its per-pixel mean, sum / count.

    Attributes
    ----------
    sum_a, sum_b
        (P, C) float64 sums of the film values of the samples of half A / B (P = H·W pixels).
    count
        (P,) float64 samples per pixel in each half.
    shape
        (H, W, C) of the film.
    """

    sum_a: np.ndarray
    sum_b: np.ndarray
    count: np.ndarray
    shape: tuple[int, ...]

    @classmethod
    def empty(cls, shape: tuple[int, ...]) -> HalfSums:
        """No samples yet in a film of ``shape`` (H, W, C)."""
        p, c = int(np.prod(shape[:2])), shape[2]
        return cls(np.zeros((p, c)), np.zeros((p, c)), np.zeros(p), tuple(shape))

    @classmethod
    def of_films(cls, film_a: np.ndarray, film_b: np.ndarray, n: float) -> HalfSums:
        """Sums of two uniform films of ``n`` spp per pixel each."""
        shape = tuple(np.shape(film_a))
        p, c = int(np.prod(shape[:2])), shape[2]
        fa = np.asarray(film_a, np.float64).reshape(p, c)
        fb = np.asarray(film_b, np.float64).reshape(p, c)
        return cls(fa * n, fb * n, np.full(p, float(n)), shape)

    def add_films(self, film_a: np.ndarray, film_b: np.ndarray, n: float) -> None:
        """Add a uniform pass of ``n`` spp per pixel to each half."""
        p, c = self.sum_a.shape
        self.sum_a += np.asarray(film_a, np.float64).reshape(p, c) * n
        self.sum_b += np.asarray(film_b, np.float64).reshape(p, c) * n
        self.count += n

    def add_sums(self, sums_a: np.ndarray, sums_b: np.ndarray, counts: np.ndarray) -> None:
        """Add per-pixel sums of the same pixels and counts (``counts`` (P,)) to each half."""
        self.sum_a += sums_a
        self.sum_b += sums_b
        self.count += counts

    def halves(self) -> tuple[np.ndarray, np.ndarray]:
        """The (H, W, C) float32 per-pixel means of half A and half B."""
        n = np.maximum(self.count, 1.0)[:, None]
        return ((self.sum_a / n).reshape(self.shape).astype(np.float32),
                (self.sum_b / n).reshape(self.shape).astype(np.float32))

    def count_map(self) -> np.ndarray:
        """(H, W) int64 samples per pixel in each half."""
        return np.rint(self.count).astype(np.int64).reshape(self.shape[:2])

    @property
    def mean_count(self) -> float:
        return float(self.count.mean())


@dataclass
class _Pass:
    """What a pass renders: ``kind`` "fresh" (replaces the estimate), "add" (uniform, added) or
    "adaptive" (only the pixels in ``pixels``, :mod:`.adaptive`); ``n`` spp per half (for
    "adaptive", the full-frame equivalent: pixel-samples / pixels)."""

    kind: str
    n: float
    chunk: int = 0
    pixels: np.ndarray | None = None        # adaptive: (M,) flat pixel indices, one slot each
    slot_spp: int = 0


@dataclass
class _State:
    """What the loop knows between passes."""

    logs: list[PassLog] = field(default_factory=list)
    compiled: set[int] = field(default_factory=set)   # mi.render call sizes compiled
    slot_kernel: bool = False                          # the adaptive renderer has compiled
    sums: HalfSums | None = None
    noise: NoiseFloor | None = None
    bad: int = 0
    pixels: int = 0
    overhead: float = 0.0
    filling: bool = False
    sample_rate: float = 0.0          # seconds per pixel-sample per half, the last pass

    @property
    def total(self) -> int:
        return 0 if self.sums is None else round(self.sums.mean_count)


def run_pairs_within(samples: list[int], execute: Callable[[int, int], None], *,
                     deadline: float | None, first_s: float, clock: Callable[[], float],
                     batch: int = 1) -> tuple[int, float | None]:
    """Run the pairs of render calls of a pass (one call per half each) in batches of ``batch``
    while each batch is predicted to end by ``deadline``; returns how many pairs ran and the
    seconds per pixel-sample per half the last batch took (None if none ran).

    The first batch is predicted to take ``first_s`` (the fitted cost model); each later one
    the seconds per sample the batch before it measured, times its samples (the cost model
    refitted after every batch: a machine whose load rose mid-pass is seen at once).

    Parameters
    ----------
    samples
        Pixel-samples per half of each pair (length = pairs in the pass).
    execute
        ``execute(i, j)`` renders and accumulates pairs ``i..j-1``.
    deadline
        Clock time the last batch must end by (None: no time budget).
    """
    done, rate = 0, None
    while done < len(samples):
        stop = min(done + max(batch, 1), len(samples))
        s = float(sum(samples[done:stop]))
        predicted = first_s if rate is None else rate * s
        if deadline is not None and clock() + predicted > deadline:
            break
        ts = clock()
        execute(done, stop)
        rate = (clock() - ts) / max(s, 1.0)
        done = stop
    return done, rate


def _serial_calls(render: Callable[[int, int], np.ndarray]):
    return lambda calls: [render(n, s) for n, s in calls]


def _plan_uniform(st: _State, *, accumulate: bool, target: float | None, cap: int | None,
                  chunk_spp: int, max_time_s: float | None, remaining: float) -> _Pass | str:
    """The next full-frame pass, or the stop reason (the rules of the module docstring)."""
    room = None if cap is None else cap - st.total               # spp per half a cap leaves
    noise, total, compiled = st.noise, st.total, st.compiled
    model = fit_pass_cost(st.logs, st.overhead)
    # a pass of one call per half cannot be split: it must fit with a margin
    fits_in = remaining if accumulate else remaining / UNSPLIT_PASS_MARGIN
    kind = "add"
    if accumulate:
        want = next_accumulated_count(total, noise.p95, target or 0.0,
                                      cap if cap is not None else 1 << 40, chunk_spp)
    elif (not st.filling and 4 * total * st.pixels <= MAX_CALL_SAMPLES
          and (cap is None or 4 * total <= cap)):
        # a fresh pass replaces the estimate: 4x, or more where the noise measured so far
        # falls too slowly to reach the target at 4x
        kind = "fresh"
        want = next_fresh_count(st.logs, target, st.pixels, cap)
        if max_time_s is not None:
            while want > 4 * total and model.predict(want, want not in compiled) > fits_in:
                want //= LD_BASE
    else:
        st.filling = True
        want = max((s for s in compiled if room is None or s <= room), default=0)
    if want <= 0:
        return "spp budget reached"
    if max_time_s is not None:
        new = _call_size(want, accumulate and not st.filling, chunk_spp) not in compiled
        if model.predict(want, new) > fits_in:
            fill = fill_pass_size(fits_in, model, accumulate=accumulate, chunk=chunk_spp,
                                  compiled=compiled, largest=max(compiled), room=room,
                                  total=total, alpha=qmc_rate(st.logs))
            if fill <= 0:
                return _no_pass_fits(max_time_s, remaining)
            if not accumulate:
                st.filling = True
            kind, want = "add", fill
    return _Pass(kind, want, chunk_spp if accumulate else want)


def _render_uniform(st: _State, p: _Pass, k: int, seed: int, calls_fn, *, deadline, first_s,
                    clock, batch_all: bool) -> tuple[int, int]:
    """Render the full-frame pass ``p`` as pairs of calls into ``st.sums``; (pairs run, pairs)."""
    base = 2 * (int(seed) * 1000 + k)
    n = int(p.n)
    ca, cb = pass_calls(n, base, p.chunk), pass_calls(n, base + 1, p.chunk)
    size = ca[0][0]
    fresh = p.kind == "fresh" or st.sums is None
    parts: list[tuple[np.ndarray, np.ndarray]] = []

    def execute(i: int, j: int) -> None:
        films = calls_fn([c for pair in zip(ca[i:j], cb[i:j]) for c in pair])
        parts.extend(zip(films[0::2], films[1::2]))
        if not fresh:          # added passes accumulate call by call, in call order
            for fa, fb in parts[i:j]:
                st.sums.add_films(fa, fb, size)

    pixels = st.pixels or 1
    done, _ = run_pairs_within([size * pixels] * len(ca), execute, deadline=deadline, first_s=first_s,
                               clock=clock, batch=len(ca) if batch_all else 1)
    if fresh and done:
        na = mean_of_calls([fa for fa, _ in parts])
        nb = mean_of_calls([fb for _, fb in parts])
        st.sums = HalfSums.of_films(na, nb, size * done)
    return done, len(ca)


def _render_adaptive(st: _State, p: _Pass, k: int, seed: int, pixel_calls, *, deadline,
                     first_s, clock, batch_all: bool) -> tuple[int, int]:
    """Render the adaptive pass ``p`` (its pixel slots, both halves) into ``st.sums``.

    Calls hold :data:`ADAPTIVE_CALL_SAMPLES` pixel-samples, fewer where the time left at the
    last pass's rate would not fit one pair of that size (down to 2^16): the pass's end is then
    cut finer instead of left unused.
    """
    call = ADAPTIVE_CALL_SAMPLES
    if deadline is not None and st.sample_rate > 0:
        fits = 0.9 * (deadline - clock() - (first_s if not st.slot_kernel else 0.0)) / (2 * st.sample_rate)
        call = int(min(call, max(fits, 1 << 16)))
    per_call = max(1, call // p.slot_spp)
    chunks = [p.pixels[i:i + per_call] for i in range(0, len(p.pixels), per_call)]
    if st.slot_kernel and st.sample_rate > 0 and chunks:      # measured, not the model's
        first_s = 2 * st.sample_rate * len(chunks[0]) * p.slot_spp
    base = 2 * (int(seed) * 1000 + k)

    def execute(i: int, j: int) -> None:
        calls = [(chunks[c], p.slot_spp, (base + h) * 4096 + c) for c in range(i, j) for h in (0, 1)]
        out = pixel_calls(calls)
        for (sa, na), (sb, nb) in zip(out[0::2], out[1::2]):   # in call order: same image anywhere
            if not np.array_equal(na, nb):
                raise AssertionError("adaptive halves got different sample counts")
            st.sums.add_sums(sa, sb, na)

    done, rate = run_pairs_within([len(c) * p.slot_spp for c in chunks], execute, deadline=deadline,
                                  first_s=first_s, clock=clock, batch=len(chunks) if batch_all else 1)
    st.slot_kernel = True
    if 0 < done < len(chunks) and not batch_all and rate:
        # the pair that did not fit whole: as many of its slots as the time left holds, at the
        # rate this pass measured (a call pair of 2^21 pixel-samples each is 7 s of the Cornell
        # box at 256 px, too coarse a step to end a budget on)
        fit = int(0.9 * (deadline - clock()) / (rate * p.slot_spp))
        if fit * p.slot_spp >= MIN_PARTIAL_CALL_SAMPLES:
            part = chunks[done][:fit]
            chunks[done] = part
            execute(done, done + 1)
            return done + len(part) / max(per_call, 1), len(chunks)
    return done, len(chunks)


def _plan_adaptive(st: _State, *, target: float, cap: int | None, mask, tile: int,
                   slot_spp: int, max_time_s: float | None, remaining: float,
                   uniform: bool = False) -> _Pass | str:
    """The next adaptive pass (pixel slots where the noise is), or the stop reason.

    Its size (pixel-samples per half) follows the accumulating rule (the total the measured p95
    needs, at most :data:`.adaptive.GROWTH` x the current total), less where the time left
    allows less; :func:`.adaptive.allocate_extra` spreads it over the noisy tiles, or with
    ``uniform`` every pixel gets the same whole number of slots (a plain pass on the pixel
    renderer's kernel, kind "add").
    """
    total = st.sums.mean_count
    # no target (a budget only): grow by the most a pass may
    need = total * (st.noise.p95 / target) ** 2 * 1.2 if target else math.inf
    want = min(max(need, 2 * total), GROWTH * total) - total
    if max_time_s is not None:
        model = fit_pass_cost(st.logs, st.overhead)
        compile_s = 0.0 if st.slot_kernel else model.compile_s
        want = min(want, (remaining - model.overhead_s - compile_s) / max(model.rate, 1e-12))
        if want * st.pixels < slot_spp:
            return _no_pass_fits(max_time_s, remaining)
    if uniform:
        per_pixel = int(want // slot_spp) * slot_spp
        if cap is not None:
            per_pixel = min(per_pixel, max(cap - int(st.sums.count.max()), 0) // slot_spp * slot_spp)
        if per_pixel > 0:
            extra = np.full(st.sums.count.shape, per_pixel, np.int64)
            return _Pass("add", float(per_pixel), pixels=slot_order(extra, slot_spp), slot_spp=slot_spp)
        if not target:
            return _no_pass_fits(max_time_s, remaining) if max_time_s is not None else "spp budget reached"
        # less time left than one slot per pixel: the slots it pays for go where the noise is
    extra = allocate_extra(st.sums.count_map(), st.noise.map, mask, target,
                           budget=want * st.pixels, tile=tile, step=slot_spp, cap=cap)
    if not extra.any():
        return ("spp budget reached" if max_time_s is None or want >= 1 else
                _no_pass_fits(max_time_s, remaining))
    pixels = slot_order(extra, slot_spp)
    return _Pass("adaptive", float(extra.sum()) / extra.size, pixels=pixels, slot_spp=slot_spp)


def _adaptive_pays(st: _State, mask, target: float, tile: int, remaining: float | None,
                   slots: bool = False) -> bool:
    """Whether the next pass should be adaptive (:func:`.adaptive.expected_gain`).

    The gain G must reach :data:`.adaptive.MIN_GAIN` (:data:`.adaptive.MIN_GAIN_SLOTS` where
    ``slots``: the plain passes are slots of the same kernel), and under a time budget the time
    it saves, about ``remaining``·(1 − 1/G), must exceed the compilation of the slot kernel where it is
    not compiled yet. Until a pass has reused a kernel that compilation is bounded by the first
    pass's whole time (it compiled the same integrator), afterwards :func:`fit_pass_cost`
    separates it. Measured in the main job (256 px, 15 s, cold) without this rule: spot_light
    spent 8 s of its 15 on a first adaptive pass and stopped at p95 1.11 after 92 spp (0.46
    after 736 spp plain): at gain 1.13 with 12 s left it saves about 1.4 s, less than its 2.7 s
    pilot.
    """
    gain = expected_gain(st.sums.count_map(), st.noise.map, mask, target, tile)
    if gain < (MIN_GAIN_SLOTS if slots else MIN_GAIN):
        return False
    if remaining is None or st.slot_kernel or not st.logs:
        return True
    warm = any(not p.new_kernel for p in st.logs)
    compile_s = fit_pass_cost(st.logs, st.overhead).compile_s if warm else st.logs[0].seconds
    return remaining * (1.0 - 1.0 / gain) > compile_s


def _measure(st: _State, to_xyz, mask, clock) -> None:
    a, b = st.sums.halves()
    tn = clock()
    st.noise, st.bad = noise_floor(to_xyz(a), to_xyz(b), mask)
    st.overhead = clock() - tn


def run_passes(render: Callable[[int, int], np.ndarray], *, mask: np.ndarray | None,
               to_xyz: Callable[[np.ndarray], np.ndarray], seed: int,
               noise_target_p95: float | None, max_spp: int | None, max_time_s: float | None,
               fixed_spp: int | None = None, progress: bool = False,
               accumulate: bool = False, chunk_spp: int = CHUNK_SPP,
               render_calls: Callable[[list[tuple[int, int]]], list[np.ndarray]] | None = None,
               render_pixels: Callable[[np.ndarray, int, int], tuple[np.ndarray, np.ndarray]] | None = None,
               render_pixel_calls: Callable[[list], list] | None = None,
               adaptive_tile: int = 8, adaptive_after_spp: int = 16, slots_only: bool = False,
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
        with neither, :data:`DEFAULT_MAX_SPP` applies). With adaptive passes, a cap per pixel.
    max_time_s
        Budget of wall time. A pass predicted (:func:`fit_pass_cost`) to end after it is not
        started; the largest pass that still fits is rendered instead (:func:`fill_pass_size`);
        a pass's calls are rendered in pairs (one per half), each predicted from the one
        before it, and the pass is cut short (split) before a pair that would end past the
        budget (:func:`run_pairs_within`): the render ends within the budget, and the stop
        reason says which rule ended it.
    fixed_spp
        Render exactly one pass with this total spp (rounded to 2 x a power of 4).
    accumulate
        False (``ldsampler``): each pass renders both halves afresh at 4x the previous count
        (16, 64, 256 ...); when the next one does not fit, passes of the sizes already rendered
        are **added**, weighted by sample count. True (``multijitter``, path tracing): each
        pass adds samples, its size predicted from the measured p95
        (:func:`next_accumulated_count`).
    chunk_spp
        Accumulating passes are rendered in calls of this many spp (:func:`chunk_spp_for`).
    render_calls
        ``render_calls([(spp, seed), ...]) -> [film, ...]`` in the same order: renders a
        pass's independent calls at once (e.g. on a Dask cluster); a pass is then one batch
        (it is split only between passes). Default: ``render`` in turn.
    render_pixels
        ``render_pixels(pixels, spp, seed) -> (sums (P, C) float64, counts (P,))``: ``spp``
        samples in each of the (M,) flat pixel indices (a pixel may repeat), summed per pixel.
        Given with ``accumulate``, once the estimate has ``adaptive_after_spp`` spp per half,
        further passes render only the tiles of ``adaptive_tile`` px whose noise is above the
        target, in proportion to their need (:mod:`.adaptive`).
    render_pixel_calls
        ``render_pixel_calls([(pixels, spp, seed), ...]) -> [(sums, counts), ...]``: the
        adaptive calls of a pass at once (Dask), as ``render_calls``; default ``render_pixels``
        in turn.
    slots_only
        Where passes may go adaptive, render the pilot and the plain passes on the pixel
        renderer too (every pixel the same number of 16-spp slots), so that one kernel serves
        the whole render: ``mi.render`` compiles a kernel per distinct sample count and the
        pixel renderer one of its own (each 1.5–3.6 s of a 15-s budget here). For samplers
        whose sets keep their quality when split into 16-spp slots (``ldsampler``), not for
        ``multijitter``.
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
    pixel_calls = render_pixel_calls or (None if render_pixels is None else
                                         (lambda calls: [render_pixels(*c) for c in calls]))
    adaptive = accumulate and pixel_calls is not None and noise_target_p95 is not None
    # a fixed-spp render too (the report's convergence levels), so that it reuses the kernel
    # its scene's headline compiled
    slots = (accumulate and pixel_calls is not None and slots_only and mask is not None
             and first >= LD_BASE)
    st = _State()
    bar = tqdm(desc="reference", unit="pass", file=sys.stderr, disable=not progress, leave=False)
    reason = "spp budget reached"
    try:
        k = 0
        while True:
            # the first pass always runs (it measures the cost); later ones end by the deadline,
            # which leaves time for the noise statistic after the last
            deadline = None if max_time_s is None or k == 0 else t0 + max_time_s - st.overhead
            remaining = 0.0 if max_time_s is None else t0 + max_time_s - st.overhead - clock()
            if k == 0:
                p = _first_pass(st, first, mask if slots else None, accumulate, chunk_spp)
            elif noise_target_p95 is not None and st.noise.p95 <= noise_target_p95:
                reason = f"noise target p95 <= {noise_target_p95:g} reached"
                break
            elif (pays := adaptive and st.total >= adaptive_after_spp and _adaptive_pays(
                    st, mask, noise_target_p95, adaptive_tile, None if max_time_s is None else remaining,
                    slots=slots)) or slots:
                # slot passes: where the noise is, or (a plain pass) every pixel alike
                p = _plan_adaptive(st, target=noise_target_p95, cap=cap, mask=mask,
                                   tile=adaptive_tile, slot_spp=START_SPP_PER_HALF,
                                   max_time_s=max_time_s, remaining=remaining, uniform=not pays)
            else:
                p = _plan_uniform(st, accumulate=accumulate, target=noise_target_p95, cap=cap,
                                  chunk_spp=chunk_spp, max_time_s=max_time_s, remaining=remaining)
            if isinstance(p, str):
                reason = p
                break
            model = fit_pass_cost(st.logs, st.overhead) if st.logs else None
            ts = clock()
            if p.pixels is not None:
                size, new_kernel = p.slot_spp, not st.slot_kernel
                first_s = 0.0 if model is None else model.predict(
                    min(p.n, ADAPTIVE_CALL_SAMPLES / max(st.pixels, 1)), new_kernel)
                done, of = _render_adaptive(st, p, k, seed, pixel_calls, deadline=deadline,
                                            first_s=first_s, clock=clock,
                                            batch_all=render_pixel_calls is not None)
            else:
                size = pass_calls(int(p.n), 0, p.chunk)[0][0]
                new_kernel = size not in st.compiled
                first_s = 0.0 if model is None else model.predict(size, new_kernel)
                done, of = _render_uniform(st, p, k, seed, calls_fn, deadline=deadline,
                                           first_s=first_s, clock=clock,
                                           batch_all=render_calls is not None)
                st.compiled.add(size)
                st.pixels = int(np.prod(st.sums.shape[:2])) if st.sums is not None else 0
            dt = clock() - ts
            if done == 0:
                reason = _no_pass_fits(max_time_s, remaining)
                break
            n_done = p.n * done / of if p.pixels is not None else int(p.n) * done // of
            if not new_kernel and n_done > 0:
                st.sample_rate = dt / (2 * n_done * max(st.pixels, 1))
            _measure(st, to_xyz, mask, clock)
            st.logs.append(PassLog(k, n_done, dt, st.noise.mean, st.noise.p95, st.total, size,
                                   new_kernel, p.kind, p.pixels is not None))
            if fixed_spp is not None:
                reason = "fixed spp"
                break
            if done < of:
                reason = _split_reason(max_time_s, k, done, of)
                break
            bar.set_postfix_str(f"pass {k + 1}, {2 * st.total} spp, p95 {st.noise.p95:.3g}, "
                                f"{clock() - t0:.1f} s elapsed")
            bar.update(1)
            k += 1
    finally:
        bar.close()
    if st.bad:
        warnings.warn(f"reference: {st.bad} covered pixels are non-finite in a half (excluded from "
                      "the noise statistics, kept in the image)", NumericalWarning, stacklevel=2)
    a, b = st.sums.halves()
    return PassesResult(a, b, st.total, st.noise, st.logs, reason, st.bad,
                        spp_map=st.sums.count_map())


def _first_pass(st: _State, first: int, slot_mask, accumulate: bool, chunk_spp: int) -> _Pass:
    """The first pass (it always runs: it measures the cost), ``first`` spp per half; with
    ``slot_mask`` (the (H, W) coverage mask) on the pixel renderer, every pixel the same slots,
    the estimate's sums set up for them."""
    if slot_mask is None:
        return _Pass("fresh", first, chunk_spp if accumulate else first)
    st.sums = HalfSums.empty((*np.shape(slot_mask), FILM_CHANNELS))
    st.pixels = int(np.prod(np.shape(slot_mask)))
    slot = min(first, START_SPP_PER_HALF)
    pilot = np.full(st.pixels, first, np.int64)
    return _Pass("fresh", float(first), pixels=slot_order(pilot, slot), slot_spp=slot)


def _no_pass_fits(max_time_s: float, remaining: float) -> str:
    """The stop reason where the time left holds no pass."""
    return f"time budget {max_time_s:g} s: no pass fits the remaining {max(remaining, 0):.3g} s"


def _split_reason(max_time_s: float, k: int, done: float, of: int) -> str:
    """The stop reason of pass ``k`` cut short after ``done`` of its ``of`` call pairs (a
    fraction: part of the next one rendered in what the time left held)."""
    whole = int(done)
    part = "" if done == whole else f" and {done - whole:.0%} of the next, what the time left held"
    return (f"time budget {max_time_s:g} s: pass {k + 1} split after {whole} of {of} "
            f"call pairs{part} (the next was predicted to end past the budget)")


def _call_size(n: int, chunked: bool, chunk: int) -> int:
    """The sample count of the render calls of a pass of ``n`` (its kernel)."""
    return pass_calls(n, 0, chunk if chunked else n)[0][0]
