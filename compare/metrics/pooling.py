"""Pooled statistics of a per-pixel error map over a mask, each with the noise floor beside it.

Statistics (DESIGN.md §6): mean, median, p95, p99, max, and the fractions of pixels above
1 ΔE (the conventional CIEDE2000 JND for hairline-separated patches) and above 2.3
(colour-science's ``JND_CIE1976``, Mahy et al. 1994). Percentiles are numpy's default
linear interpolation (Hyndman & Fan 1996, definition 7).

The noise floor
---------------
A reference carries the ΔE00 map between two independent halves of its samples
(:class:`compare.result.NoiseFloor`). If each half has per-pixel error e_A, e_B of equal spread
σ, the half-vs-half difference has spread √2·σ while the full-sample reference (their average)
has σ/√2: the reference's own error is **half** the half-vs-half ΔE. The floor of a statistic
is therefore that same statistic of ``map / 2`` over the same mask. When only the scalar
``mean``/``p95`` are known, mean and median get ``mean / 2`` and p95, p99 and max get
``p95 / 2`` (an under-estimate for p99 and max, stated in the output as ``floor_source``).
A statistic at or below its floor is ``resolved: False``: the comparison cannot tell that
error from the reference's noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STATISTICS = ("mean", "median", "p95", "p99", "max")
THRESHOLDS = (1.0, 2.3)


def _frac_key(t: float) -> str:
    """``frac_above_1``, ``frac_above_2_3``: the one name of each fraction, used by every record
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


@dataclass(frozen=True)
class PooledStats:
    """Pooled statistics of one error map over one mask.

    Attributes
    ----------
    n
        Pixels in the mask.
    values
        Statistic name -> value (None for an empty mask): mean, median, p95, p99, max,
        ``frac_above_1``, ``frac_above_2_3``.
    floor
        Same names -> the reference noise floor of that statistic (ΔE of the reference
        against its converged value), or None when no floor is known.
    floor_source
        ``"map"`` (pooled from the floor map), ``"scalar"`` (from NoiseFloor.mean/p95) or None.
    """

    n: int
    values: dict[str, float | None]
    floor: dict[str, float | None] = field(default_factory=dict)
    floor_source: str | None = None

    @property
    def resolved(self) -> dict[str, bool | None]:
        """Statistic name -> True if it lies above its noise floor (None: floor or value unknown)."""
        out: dict[str, bool | None] = {}
        for k, v in self.values.items():
            f = self.floor.get(k)
            out[k] = None if (v is None or f is None) else bool(v > f)
        return out

    def __getitem__(self, key: str) -> float | None:
        return self.values[key]

    def as_dict(self) -> dict:
        """JSON-ready: ``{"n", <stat>: value, "noise_floor": {...}, "resolved": {...}, "floor_source"}``."""
        return {"n": self.n, **self.values, "noise_floor": dict(self.floor),
                "resolved": self.resolved, "floor_source": self.floor_source}


def pool(values: np.ndarray, mask: np.ndarray, *, floor_map: np.ndarray | None = None,
         floor_scalar: tuple[float, float] | None = None,
         thresholds: tuple[float, ...] = THRESHOLDS) -> PooledStats:
    """Pool an error map over a mask, with the noise floor of each statistic.

    Parameters
    ----------
    values
        (H, W) float error map (ΔE), finite wherever ``mask`` is True.
    mask
        (H, W) bool region.
    floor_map
        (H, W) half-vs-half ΔE00 map of the reference (NoiseFloor.map); the floor is the
        statistic of ``floor_map / 2`` over the mask (module docstring).
    floor_scalar
        ``(mean, p95)`` of the half-vs-half ΔE00 when there is no map; ignored if ``floor_map``.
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
    if floor_map is not None:
        floor = _pool_values(0.5 * np.asarray(floor_map, dtype=np.float64)[mask], thresholds)
        return PooledStats(int(v.size), stats, floor, "map")
    if floor_scalar is not None:
        m, p95 = (0.5 * float(x) for x in floor_scalar)
        floor = {"mean": m, "median": m, "p95": p95, "p99": p95, "max": p95}
        floor.update({_frac_key(t): None for t in thresholds})
        return PooledStats(int(v.size), stats, floor, "scalar")
    return PooledStats(int(v.size), stats)
