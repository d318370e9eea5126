"""Pooled statistics of a per-pixel error map over a mask: raw, noise-corrected, with 95 %
intervals and the reference's noise floor beside them (docs/metrics.md §3).

Statistics: mean, median, p95, p99, max, and the fractions of pixels above 1 and 2 ΔE
(``frac_above_1``, ``frac_above_2``): one and two just-noticeable differences of CIEDE2000, whose
JND is about 1 for hairline-separated patches (Sharma, Wu & Dalal 2005; CIE 142-2001). 2.3 is
the JND of ΔE*ab (CIE 1976; Sharma & Trussell 1997, after Mahy et al. 1994), not of ΔE00: a
CIE 1976 comparison adds ``frac_above_2_3`` (:data:`JND_CIE1976`). Percentiles are numpy's
default linear interpolation
(Hyndman & Fan 1996, definition 7).

The noise floor
---------------
A reference carries two independent halves of its samples. If each half has per-pixel error
e_A, e_B of equal spread σ, the half-vs-half difference has spread √2·σ while the full-sample
reference (their average) has σ/√2: the reference's own error is **half** the half-vs-half ΔE.
The floor of a statistic is therefore that same statistic of ``ΔE(A, B) / 2`` over the same
mask. When only the scalar ``mean``/``p95`` are known, mean and median get ``mean / 2`` and p95,
p99 and max get ``p95 / 2`` (an under-estimate for p99 and max, stated as ``floor_source``).

Corrected values, intervals, resolved
-------------------------------------
The test's ΔE against each half (noise variance 2v) and against the reference (v) extrapolate
each statistic to a noise-free reference (:func:`noise_correction`, SIMEX); its 95 % interval
is the pixel-sampling interval mapped through that correction and widened by the correction's
uncertainty. ``resolved`` is True when the interval lies wholly above the floor's interval:
the test differs from the truth by more than the reference's noise, at 95 %.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STATISTICS = ("mean", "median", "p95", "p99", "max")
THRESHOLDS = (1.0, 2.0)
#: The ΔE*ab (CIE 1976) JND: a threshold only for CIE 1976 maps.
JND_CIE1976 = 2.3


def _frac_key(t: float) -> str:
    """``frac_above_1``, ``frac_above_2``, ``frac_above_2_3``: the one name of each fraction, used
    by every record
    (an underscore, not a dot: a dot in a key breaks JSON-path tools)."""
    return f"frac_above_{t:g}".replace(".", "_")


def _pool_values(v: np.ndarray, thresholds: tuple[float, ...]) -> dict[str, float | None]:
    if v.size == 0:
        return {k: None for k in (*STATISTICS, *map(_frac_key, thresholds))}
    v64 = v.astype(np.float64, copy=False)
    p50, p95, p99 = np.percentile(v64, [50, 95, 99])
    out = {"mean": float(v64.mean()), "median": float(p50), "p95": float(p95), "p99": float(p99),
           "max": float(v64.max())}
    for t in thresholds:
        out[_frac_key(t)] = float(np.count_nonzero(v64 > t)) / v64.size
    return out


#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054


def _rank_interval(sorted_v: np.ndarray, p: float, z: float = Z95) -> tuple[float, float]:
    """Distribution-free interval for the p-quantile: the order statistics at ranks
    N·p ∓ z·√(N·p·(1−p)) (the binomial interval for a quantile, Conover 1999, §3.2),
    on values sorted ascending."""
    n = sorted_v.size
    half = z * np.sqrt(n * p * (1.0 - p))
    lo = int(np.clip(np.floor(n * p - half) - 1, 0, n - 1))
    hi = int(np.clip(np.ceil(n * p + half), 0, n - 1))
    return float(sorted_v[lo]), float(sorted_v[hi])


def _wilson(f: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a proportion f of n (Wilson 1927)."""
    d = 1.0 + z * z / n
    c = (f + z * z / (2 * n)) / d
    h = z * np.sqrt(f * (1.0 - f) / n + z * z / (4 * n * n)) / d
    return float(max(0.0, c - h)), float(min(1.0, c + h))


def _intervals(v: np.ndarray, thresholds: tuple[float, ...]) -> dict[str, tuple[float, float] | None]:
    """Each statistic's 95 % sampling interval over the pixels (mean: normal; quantiles: order
    statistics; fractions: Wilson; max: none, the value itself). Empty: None."""
    keys = (*STATISTICS, *map(_frac_key, thresholds))
    if v.size == 0:
        return {k: None for k in keys}
    v64 = np.sort(v.astype(np.float64, copy=False))
    n = v64.size
    m = float(v64.mean())
    se = float(v64.std(ddof=1)) / np.sqrt(n) if n > 1 else 0.0
    out: dict[str, tuple[float, float] | None] = {"mean": (m - Z95 * se, m + Z95 * se)}
    for k, p in (("median", 0.5), ("p95", 0.95), ("p99", 0.99)):
        out[k] = _rank_interval(v64, p)
    # The image's own maximum is not a sample quantile of anything: it has no sampling interval,
    # only the noise correction's (below).
    out["max"] = (float(v64[-1]), float(v64[-1]))
    for t in thresholds:
        out[_frac_key(t)] = _wilson(float(np.count_nonzero(v64 > t)) / n, n)
    return out


def _noise_intervals(v: np.ndarray, noise_var: np.ndarray, thresholds: tuple[float, ...]
                     ) -> dict[str, tuple[float, float] | None]:
    """Each statistic's 95 % interval from the reference's per-pixel noise alone.

    ``noise_var`` is each pixel's variance of ΔE(test, R) − ΔE(test, truth) (the noise the
    reference adds to that pixel's value). The mean moves by the mean of those shifts
    (se = √Σvar / N); a quantile by their mean over the pixels that straddle it (the order
    statistics within its binomial rank window, Conover 1999 §3.2: se = √(mean var / W) for a
    window of W pixels); a fraction above t can only change where a pixel lies within 1.96 σ of
    t. The pixels themselves are fixed: with a noise-free reference every interval is a point.
    """
    keys = (*STATISTICS, *map(_frac_key, thresholds))
    if v.size == 0:
        return {k: None for k in keys}
    v64 = v.astype(np.float64, copy=False)
    var = np.asarray(noise_var, dtype=np.float64)
    n = v64.size
    order = np.argsort(v64, kind="stable")
    vs, var_s = v64[order], var[order]
    m = float(v64.mean())
    se = float(np.sqrt(var.sum())) / n
    out: dict[str, tuple[float, float] | None] = {"mean": (m - Z95 * se, m + Z95 * se)}
    for k, p in (("median", 0.5), ("p95", 0.95), ("p99", 0.99)):
        q = float(np.percentile(v64, 100 * p))
        half = Z95 * np.sqrt(n * p * (1.0 - p))
        lo_r = int(np.clip(np.floor(n * p - half) - 1, 0, n - 1))
        hi_r = int(np.clip(np.ceil(n * p + half), lo_r, n - 1))
        w = var_s[lo_r:hi_r + 1]
        se_q = float(np.sqrt(w.mean() / w.size))
        out[k] = (q - Z95 * se_q, q + Z95 * se_q)
    out["max"] = (float(vs[-1]), float(vs[-1]))
    sd = np.sqrt(var)
    for t in thresholds:
        out[_frac_key(t)] = (float(np.count_nonzero(v64 - Z95 * sd > t)) / n,
                             float(np.count_nonzero(v64 + Z95 * sd > t)) / n)
    return out


def _is_fraction(key: str) -> bool:
    return key.startswith("frac_above_")


def noise_correction(raw: float, halves: tuple[float, float], key: str) -> tuple[float, float, float]:
    """Extrapolate a statistic to a noise-free reference from its values against the halves.

    The reference R = (A + B)/2 carries per-pixel noise of variance v; each half carries 2v, and
    the three images share the truth. For a ΔE statistic S (a norm-like measure of test − truth
    − noise), S² grows linearly with the noise variance both where the error dominates
    (S² ≈ S₀² + c·v) and where the noise does (pure Gaussian noise: S ∝ √v), so
    S₀² = 2·S(R)² − S(half)², a linear extrapolation in the noise variance to zero (SIMEX,
    Cook & Stefanski 1994, with the halves as the doubled-noise level). Fractions of pixels are
    extrapolated linearly, S₀ = 2·S(R) − S(half), clipped to [0, 1].

    Returns
    -------
    (corrected, kappa, kappa_spread, model_spread)
        The estimate; the noise term removed (S² units for ΔE statistics, S units for
        fractions, clipped at 0: noise never lowers a statistic on average); half the
        difference between the terms the two halves give on their own (how well the term is
        known); and the distance between this estimate and the linear extrapolant
        2·S(R) − S(half), exact where the error dominates and biased where the noise does: the
        extrapolation's model uncertainty (0 for fractions).
    """
    sa, sb = halves
    if _is_fraction(key):
        ka, kb = sa - raw, sb - raw
        kappa = max(0.0, 0.5 * (ka + kb))
        return float(min(1.0, max(0.0, raw - kappa))), kappa, 0.5 * abs(ka - kb), 0.0
    ka, kb = sa * sa - raw * raw, sb * sb - raw * raw
    kappa = max(0.0, 0.5 * (ka + kb))
    est = float(np.sqrt(max(raw * raw - kappa, 0.0)))
    linear = max(0.0, 2.0 * raw - 0.5 * (sa + sb))
    return est, kappa, 0.5 * abs(ka - kb), abs(est - linear)


def _corrected_interval(lo: float, hi: float, kappa: float, spread: float, key: str) -> tuple[float, float]:
    """Map a raw sampling interval through the noise correction, widened by the uncertainty of
    the noise term (``kappa ± Z95·spread``)."""
    k_lo, k_hi = max(0.0, kappa - Z95 * spread), kappa + Z95 * spread
    if _is_fraction(key):
        return float(max(0.0, lo - k_hi)), float(min(1.0, max(0.0, hi - k_lo)))
    return float(np.sqrt(max(lo * lo - k_hi, 0.0))), float(np.sqrt(max(hi * hi - k_lo, 0.0)))


@dataclass(frozen=True)
class PooledStats:
    """Pooled statistics of one error map over one mask, with intervals and the noise floor.

    Attributes
    ----------
    n
        Pixels in the mask.
    values
        Statistic name -> value (None for an empty mask): mean, median, p95, p99, max,
        ``frac_above_1``, ``frac_above_2``: the raw statistic against the (noisy) reference.
    floor
        Same names -> the reference noise floor of that statistic (ΔE of the reference
        against its converged value), or None when no floor is known.
    floor_source
        ``"halves"`` (ΔE between the reference's halves, computed by the comparison itself),
        ``"map"`` (pooled from the floor map), ``"scalar"`` (from NoiseFloor.mean/p95) or None.
    corrected
        Same names -> the statistic against a noise-free reference (:func:`noise_correction`
        from the halves; without halves, the floor removed in quadrature; without a floor,
        the raw value).
    ci95
        Same names -> ``(lo, hi)`` 95 % interval of the statistic against the truth: pixel
        sampling interval mapped through the correction and widened by its uncertainty.
    floor_ci95
        Same names -> ``(lo, hi)`` 95 % sampling interval of the floor (None: scalar floor).
    """

    n: int
    values: dict[str, float | None]
    floor: dict[str, float | None] = field(default_factory=dict)
    floor_source: str | None = None
    corrected: dict[str, float | None] = field(default_factory=dict)
    ci95: dict[str, tuple[float, float] | None] = field(default_factory=dict)
    floor_ci95: dict[str, tuple[float, float] | None] = field(default_factory=dict)

    @property
    def resolved(self) -> dict[str, bool | None]:
        """Statistic name -> True if the test differs from the truth by more than the
        reference's noise at 95 %: the statistic's interval lies wholly above the interval of
        its noise floor (above the floor itself when only a scalar floor is known).
        None: floor or value unknown."""
        out: dict[str, bool | None] = {}
        for k, v in self.values.items():
            f = self.floor.get(k)
            ci = self.ci95.get(k)
            if v is None or f is None or ci is None:
                out[k] = None
                continue
            fci = self.floor_ci95.get(k)
            out[k] = bool(ci[0] > (fci[1] if fci is not None else f))
        return out

    def __getitem__(self, key: str) -> float | None:
        return self.values[key]

    def as_dict(self) -> dict:
        """JSON-ready: ``{"n", <stat>: value, "noise_floor": {...}, "resolved": {...},
        "floor_source", "corrected": {...}, "ci95": {stat: [lo, hi]}, "noise_floor_ci95": {...}}``."""
        def pairs(d):
            return {k: (None if v is None else [float(v[0]), float(v[1])]) for k, v in d.items()}
        return {"n": self.n, **self.values, "noise_floor": dict(self.floor),
                "resolved": self.resolved, "floor_source": self.floor_source,
                "corrected": dict(self.corrected), "ci95": pairs(self.ci95),
                "noise_floor_ci95": pairs(self.floor_ci95)}


def pool(values: np.ndarray, mask: np.ndarray, *, floor_map: np.ndarray | None = None,
         floor_scalar: tuple[float, float] | None = None,
         half_values: tuple[np.ndarray, np.ndarray] | None = None,
         halves_map: np.ndarray | None = None,
         thresholds: tuple[float, ...] = THRESHOLDS) -> PooledStats:
    """Pool an error map over a mask, with intervals, noise-corrected values and the floor.

    Parameters
    ----------
    values
        (H, W) float error map (ΔE of the test against the reference), finite wherever
        ``mask`` is True.
    mask
        (H, W) bool region.
    floor_map
        (H, W) half-vs-half ΔE00 map of the reference (NoiseFloor.map); the floor is the
        statistic of ``floor_map / 2`` over the mask (module docstring).
    floor_scalar
        ``(mean, p95)`` of the half-vs-half ΔE00 when there is no map; ignored if ``floor_map``.
    half_values
        (H, W) ΔE maps of the test against each half of the reference: they give the noise
        correction (:func:`noise_correction`) and its uncertainty.
    halves_map
        (H, W) ΔE between the halves in the comparison's own method and referral (scene- or
        display-referred); replaces ``floor_map`` for the floor (``floor_source: "halves"``).
    thresholds
        ΔE thresholds for the ``frac_above_<t>`` fractions.

    Returns
    -------
    PooledStats

    Examples
    --------
    >>> s = pool(np.array([[0.0, 1.0], [2.0, 3.0]]), np.ones((2, 2), bool))
    >>> s["mean"], s["median"], s["max"], s["frac_above_1"]
    (1.5, 1.5, 3.0, 0.5)
    """
    mask = np.asarray(mask, dtype=bool)
    v = np.asarray(values)[mask]
    stats = _pool_values(v, thresholds)
    raw_ci = _intervals(v, thresholds)
    floor: dict[str, float | None] = {}
    floor_ci: dict[str, tuple[float, float] | None] = {}
    source = None
    fmap = halves_map if halves_map is not None else floor_map
    if fmap is not None:
        fv = 0.5 * np.asarray(fmap, dtype=np.float64)[mask]
        floor, floor_ci = _pool_values(fv, thresholds), _intervals(fv, thresholds)
        source = "halves" if halves_map is not None else "map"
    elif floor_scalar is not None:
        m, p95 = (0.5 * float(x) for x in floor_scalar)
        floor = {"mean": m, "median": m, "p95": p95, "p99": p95, "max": p95}
        floor.update({_frac_key(t): None for t in thresholds})
        floor_ci = {k: None for k in floor}
        source = "scalar"
    corrected: dict[str, float | None] = {}
    ci: dict[str, tuple[float, float] | None] = {}
    half_stats = None
    if half_values is not None:
        ha, hb = (np.asarray(h, dtype=np.float64)[mask] for h in half_values)
        half_stats = [_pool_values(ha, thresholds), _pool_values(hb, thresholds)]
        # ΔE(T, A) − ΔE(T, B) carries twice the noise variance of each half, four times that
        # of R: a per-pixel estimate of the noise R adds to the test's ΔE
        raw_ci = _noise_intervals(v, 0.25 * (ha - hb) ** 2, thresholds)
    elif fmap is not None:
        # no halves: the reference's own error ΔE(R, truth) ≈ half-vs-half / 2 bounds the shift
        raw_ci = _noise_intervals(v, (0.5 * np.asarray(fmap, dtype=np.float64)[mask]) ** 2, thresholds)
    for k, raw in stats.items():
        if raw is None or raw_ci[k] is None:
            corrected[k], ci[k] = None, None
            continue
        model = 0.0
        if half_stats is not None and half_stats[0][k] is not None:
            est, kappa, spread, model = noise_correction(raw, (half_stats[0][k], half_stats[1][k]), k)
        elif floor.get(k) is not None:
            # no halves: remove the floor in quadrature (a model: independent noise adds so)
            f = float(floor[k])
            kappa, spread = (f if _is_fraction(k) else f * f), 0.0
            est = (max(0.0, raw - kappa) if _is_fraction(k) else float(np.sqrt(max(raw * raw - kappa, 0.0))))
        else:
            est, kappa, spread = raw, 0.0, 0.0
        corrected[k] = float(est)
        if k == "max" and floor.get(k) is not None:
            # One pixel's value: no sampling interval and no smooth extrapolation. ΔE is close
            # to a distance, so |ΔE(T, truth) − ΔE(T, R)| <= ΔE(R, truth) per pixel (the
            # triangle bound), and the largest ΔE(R, truth) is estimated by the floor's max,
            # itself an extreme value that varies between realisations: twice it is the margin.
            f = float(floor[k])
            lo, hi = max(0.0, raw - 2.0 * f), raw + 2.0 * f
        else:
            lo, hi = _corrected_interval(*raw_ci[k], kappa, spread, k)
            lo, hi = max(0.0, lo - model), hi + model
        # The correction is a model: where some pixels' error is pure noise (bias ∝ √v) and
        # others' is not (∝ v), extrapolating from v and 2v removes only part of the bias
        # (measured: about half, docs/metrics.md §3). So the interval spans the raw value and
        # 1.5x the correction on the other side of the estimate.
        c = abs(raw - est)
        ci[k] = (max(0.0, min(lo, est - 1.5 * c)), max(hi, est + c))
    return PooledStats(int(v.size), stats, floor, source, corrected, ci, floor_ci)
