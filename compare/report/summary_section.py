"""The page's summary: scenes ranked by the default variant's headline ΔE00, how sure, and a
paragraph of findings (context for ``report.html.j2``).

A scene's *headline* is the default variant's (Gouraud, linear workflow) mean ΔE00 over all
pixels against the converged reference, with its 95 % interval and *resolved* flag (the interval
lies above the reference's own noise; docs/metrics.md §3). The best variant is chosen only among
resolved differences: an unresolved one cannot be told from the reference, so it cannot be
ranked against the others; the summary counts those instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from compare.core.textfmt import fmt, fmt_s
from compare.report.budget_section import largest_effect, largest_resolved_link
from compare.report.html import Markup, anchor

DEFAULT_VARIANT_PREFIX = "gouraud-linear-"
#: Renderers whose variants are ranked (the heuristic and the OpenGL oracle).
RANKED = ("heuristic", "gl")


def _all(rec: dict | None) -> dict:
    return ((rec or {}).get("stats") or {}).get("all") or {}


def _finite(x) -> bool:
    return x is not None and bool(np.isfinite(x))


def ranked_variants(scene: dict) -> list[dict]:
    """The scene's heuristic/GL variants with a finite mean ΔE00."""
    return [v for v in scene.get("variants", []) if v.get("renderer") in RANKED and _finite(_all(v).get("mean"))]


def default_variant(scene: dict) -> dict | None:
    """The first heuristic variant whose id starts with :data:`DEFAULT_VARIANT_PREFIX`."""
    return next((v for v in ranked_variants(scene)
                 if v["id"].startswith(DEFAULT_VARIANT_PREFIX) and v["renderer"] == "heuristic"), None)


def worst_variant(scene: dict) -> dict | None:
    hv = ranked_variants(scene)
    return max(hv, key=lambda v: _all(v)["mean"]) if hv else None


def best_resolved_variant(scene: dict) -> dict | None:
    """The lowest mean ΔE00 among variants whose difference from the truth is resolved."""
    hv = [v for v in ranked_variants(scene) if _all(v).get("resolved") is True]
    return min(hv, key=lambda v: _all(v)["mean"]) if hv else None


def interval_markup(st: dict, key: str = "mean") -> Markup | str:
    """``value [lo, hi]`` of statistic ``key`` of a pooled-statistics dict, or the bare value."""
    v = st.get(key)
    ci = (st.get("ci95") or {}).get(key)
    if v is None:
        return "–"
    if not ci or ci[0] is None or ci[1] is None:
        return fmt(v)
    return Markup('{} <span class="ci">[{}, {}]</span>').format(fmt(v), fmt(ci[0]), fmt(ci[1]))


def resolved_mark(st: dict) -> Markup:
    """✓ resolved, ≈ not resolved (within the reference's noise), – unknown."""
    r = st.get("resolved")
    if r is True:
        return Markup('<span class="good" title="resolved: out of the reference noise">✓</span>')
    if r is False:
        return Markup('<span class="muted" title="not resolved: within the reference noise">≈ noise</span>')
    return Markup("–")


def headline(scene: dict) -> float:
    """The ranking key: the default variant's mean ΔE00 (−inf when there is none: ranked last)."""
    d = default_variant(scene)
    return _all(d)["mean"] if d else -np.inf


def ranked_scenes(scenes: list[dict]) -> list[dict]:
    """The scenes, largest headline ΔE00 first (stable for ties: the summary's order)."""
    return sorted(scenes, key=lambda s: -headline(s))


def _variant_cell(v: dict | None) -> Markup | str:
    if not v:
        return "–"
    return Markup('<span class="vid">{}</span> {}').format(v["id"], fmt(_all(v)["mean"]))


def summary_row(rank: int, s: dict) -> list:
    """One ranked row: scene, default's mean [interval] and resolved mark, worst, best resolved,
    largest resolved effect, the reference's noise floor p95 and time (cached marked)."""
    ref = s["reference"]
    d = default_variant(s)
    dst = _all(d)
    best = best_resolved_variant(s)
    n_unres = sum(1 for v in ranked_variants(s) if _all(v).get("resolved") is False)
    effect = largest_effect(s, d)
    best_cell = _variant_cell(best)
    if n_unres:
        best_cell = Markup('{}<br><span class="ci">{} within noise</span>').format(best_cell, n_unres)
    return [rank, Markup('<a href="#{}">{}</a>').format(anchor(s["name"]), s["name"]),
            interval_markup(dst) if d else "–", resolved_mark(dst) if d else "–",
            _variant_cell(worst_variant(s)), best_cell,
            effect or "–",
            (ref.get("noise_floor") or {}).get("p95"),
            f"{fmt(ref.get('spp'))} spp · {fmt_s(ref.get('wall_s'))}" + (" (cached)" if ref.get("cached") else ""),
            len(ranked_variants(s))]


SUMMARY_HEAD = ["#", "scene", "default mean ΔE00 [95 %]", "resolved", "worst variant", "best resolved variant",
                "largest resolved effect", "noise p95 (half vs half)", "reference", "n"]


def findings(scenes: list[dict]) -> str:
    """A short paragraph of what the run found, generated from the records."""
    ranked = [s for s in ranked_scenes(scenes) if default_variant(s)]
    if not ranked:
        return "No scene has a default (Gouraud, linear) variant with a finite error; nothing is ranked."
    top, low = ranked[0], ranked[-1]
    jnd = sum(1 for s in ranked if headline(s) > 1.0)
    unres = [s["name"] for s in ranked if _all(default_variant(s)).get("resolved") is False]
    parts = [(f"The default variant (Gouraud, linear) is furthest from the reference in {top['name']} "
             f"(mean ΔE00 {fmt(headline(top))}) and closest in {low['name']} ({fmt(headline(low))}); "
             f"its mean exceeds one just-noticeable difference (ΔE00 = 1) in {jnd} of {len(ranked)} scenes.")]
    effects: dict[str, int] = {}
    for s in ranked:
        link = largest_resolved_link(s, default_variant(s))
        if link:
            effects[link["effect"]] = effects.get(link["effect"], 0) + 1
    if effects:
        e, n = max(effects.items(), key=lambda kv: (kv[1], kv[0]))
        parts.append(f"The largest resolved effect of its error budget is {e} in {n} of {len(ranked)} scenes.")
    gains = []
    for s in ranked:
        b, d = best_resolved_variant(s), default_variant(s)
        if b and b is not d and _all(d)["mean"] > 0:
            gains.append((1 - _all(b)["mean"] / _all(d)["mean"], s["name"], b["id"]))
    if gains:
        g, name, vid = max(gains)
        parts.append(f"The largest gain over the default is in {name}: {vid} lowers the mean by {100 * g:.0f} %.")
    if unres:
        parts.append("The default's difference is within the reference's noise (not resolved) in "
                     + ", ".join(unres) + ".")
    return " ".join(parts)


def summary_context(scenes: list[dict]) -> dict[str, Any]:
    """``rows`` (ranked), ``head`` and ``findings`` of the summary."""
    return {"rows": [summary_row(i + 1, s) for i, s in enumerate(ranked_scenes(scenes))],
            "head": SUMMARY_HEAD, "findings": findings(scenes)}
