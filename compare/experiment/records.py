"""Record shaping: metric objects (:mod:`compare.metrics`) to the summary's JSON form.

The metrics return objects with nested fields; ``summary.json`` keeps one flat record per mask
and one key per statistic (see docs/report.md). These functions are the only place where that
translation happens.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from compare.jsonutil import jsonable


def normalise_stats(stats: Any) -> dict[str, dict[str, Any]]:
    """Mask -> pooled statistics in the summary's flat form.

    :meth:`compare.metrics.pooling.PooledStats.as_dict` nests the noise floor and the
    "resolved" flags per statistic; the summary keeps them flat (``noise_floor_mean``,
    ``noise_floor_p95``, ``resolved`` = the mean is above its floor) and renames
    ``frac_above_2.3`` to ``frac_above_2_3`` (a dot in a key breaks JSON-path tools).
    """
    out: dict[str, dict[str, Any]] = {}
    for mask, st in (jsonable(stats) or {}).items():
        if not isinstance(st, dict):
            continue
        d = {str(k).replace(".", "_"): v for k, v in st.items() if not isinstance(v, dict)}
        floor = st.get("noise_floor")
        if isinstance(floor, dict):
            d["noise_floor_mean"] = floor.get("mean")
            d["noise_floor_p95"] = floor.get("p95")
        res = st.get("resolved")
        if isinstance(res, dict):
            d["resolved"] = res.get("mean")
            d["resolved_stats"] = {str(k).replace(".", "_"): v for k, v in res.items()}
        out[str(mask)] = d
    return out


def comparison_record(cmp) -> dict[str, Any]:
    """The JSON part of a :class:`compare.metrics.Comparison`: stats per mask, ΔL/ΔC/ΔH split,
    FLIP mean, banding summary (see docs/report.md)."""
    d = cmp.as_dict() if hasattr(cmp, "as_dict") else {}
    maps = cmp.maps
    out: dict[str, Any] = {"stats": normalise_stats(cmp.stats)}
    split = d.get("split")
    st_all = out["stats"].get("all") or {}
    if split is None and "mean_abs_dL" in st_all:
        split = {k: st_all.get(f"mean_abs_{k}") for k in ("dL", "dC", "dH")}
    if split is None:
        # mean absolute lightness/chroma/hue terms over the finite pixels of the whole image
        split = {}
        for k in ("dL", "dC", "dH"):
            if k in maps:
                v = np.abs(np.asarray(maps[k], dtype=np.float64))
                v = v[np.isfinite(v)]
                split[k] = float(v.mean()) if v.size else None
    out["split"] = jsonable(split)
    flip = d.get("flip_mean")
    if flip is None and isinstance(d.get("flip"), dict):
        flip = d["flip"].get("mean")
    if flip is None and "flip" in maps:
        f = np.asarray(maps["flip"], dtype=np.float64)
        f = f[np.isfinite(f)]
        flip = float(f.mean()) if f.size else None
    out["flip_mean"] = jsonable(flip)
    banding = d.get("banding", getattr(cmp, "banding", None))
    out["banding"] = jsonable(banding) if banding is not None else None
    for key in ("gamut", "non_finite", "notes", "referred", "method"):
        if key in d:
            out[key] = jsonable(d[key])
    return out
