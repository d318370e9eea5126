"""Record shaping: metric objects (:mod:`compare.metrics`) to the summary's JSON form.

The metrics return objects with nested fields; ``summary.json`` keeps one flat record per mask
and one key per statistic (see docs/report.md). These functions are the only place where that
translation happens.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from compare.core.jsonutil import jsonable
from compare.core.records import Stats

if TYPE_CHECKING:
    from compare.metrics import Comparison


def normalise_stats(stats: Any) -> Stats:
    """Mask -> pooled statistics in the summary's flat form.

    :meth:`compare.metrics.pooling.PooledStats.as_dict` nests the noise floor and the
    "resolved" flags per statistic; the summary keeps them flat (``noise_floor_mean``,
    ``noise_floor_p95``, ``resolved`` = the mean differs from the truth by more than the
    reference's noise at 95 %, ``resolved_stats``) and keep ``ci95``, ``corrected`` and
    ``noise_floor_ci95`` as statistic -> value maps.
    Statistic names are the pooling's own.
    """
    out: Stats = {}
    for mask, st in (jsonable(stats) or {}).items():
        d = {k: v for k, v in st.items() if not isinstance(v, dict)}
        floor = st.get("noise_floor") or {}
        d["noise_floor_mean"] = floor.get("mean")
        d["noise_floor_p95"] = floor.get("p95")
        res = st.get("resolved") or {}
        d["resolved"] = res.get("mean")
        d["resolved_stats"] = res
        # how sure: each statistic's 95 % interval and its noise-corrected value (docs/metrics.md §3)
        d["ci95"] = st.get("ci95") or {}
        d["corrected"] = st.get("corrected") or {}
        d["noise_floor_ci95"] = st.get("noise_floor_ci95") or {}
        out[mask] = d
    return out


def comparison_record(cmp: Comparison) -> dict[str, Any]:
    """The :class:`~compare.core.records.ComparisonFields` of a :class:`compare.metrics.Comparison`, as
    keyword arguments (a variant record is built from them and its own timing fields)."""
    d = cmp.as_dict()
    stats = normalise_stats(cmp.stats)
    # the mean absolute lightness/chroma/hue terms over mask "all", made by the comparison
    split = {k: stats["all"].get(f"mean_abs_{k}") for k in ("dL", "dC", "dH")}
    return {"stats": stats, "split": split, "flip_mean": jsonable(cmp.flip_mean),
            "banding": jsonable(d["banding"]), "gamut": jsonable(d["gamut"]),
            "non_finite": jsonable(d["non_finite"]), "notes": list(d["notes"]),
            "method": d["method"], "referred": d["referred"]}
